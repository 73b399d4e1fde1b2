//! Axis definitions: SI units <-> integer microsteps, and the paper's platform (design section 5).
//!
//! Positions are SI inside: metres for a [`AxisKind::Linear`] axis, radians for a
//! [`AxisKind::Rotary`] one. Field names carry `m_or_rad` because one struct serves both kinds;
//! which one applies is fixed by [`AxisConfig::transmission`].
//!
//! One microstep of a motor with `full_steps_per_rev` full steps and microstep division `k` is
//! `1 / (full_steps_per_rev * k)` of a motor revolution. Through the transmission that is
//! - lead screw: `lead_m_per_rev / (full_steps_per_rev * k)` metres,
//! - gear (ratio `g` motor revolutions per output revolution): `2 pi / (g * full_steps_per_rev * k)`
//!   radians.
//!
//! The paper platform ([`paper_platform`]) with 200 full steps, division 20, 5 mm lead and a 180:1
//! worm has a resolution of 1.25 um per microstep on level and lift and 0.0005 deg (8.73 urad) per
//! microstep on swing and rotary.

use core::f64::consts::PI;

/// The microstep divisions the platform's controllers can be set to (paper section IV).
pub const MICROSTEP_DIVISIONS: [u32; 8] = [5, 10, 20, 25, 40, 50, 100, 125];

/// Errors in an axis definition. Each variant carries the offending values.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum AxisError {
    /// The microstep division is not one the controllers support.
    #[error(
        "microstep division {value} is not supported; allowed: {}",
        MicrostepDivision::allowed_text()
    )]
    InvalidMicrostepDivision {
        /// The refused division.
        value: u32,
    },
    /// A numeric field is not finite or not strictly positive where it must be.
    #[error("axis `{axis}`: {field} must be finite and > 0, got {value}")]
    NotPositive {
        /// Axis name.
        axis: String,
        /// Field name.
        field: &'static str,
        /// The value given.
        value: f64,
    },
    /// The travel range is empty or not finite.
    #[error("axis `{axis}`: travel {min} .. {max} is empty or not finite")]
    BadTravel {
        /// Axis name.
        axis: String,
        /// Lower end (m or rad).
        min: f64,
        /// Upper end (m or rad).
        max: f64,
    },
    /// The neutral position lies outside the travel.
    #[error("axis `{axis}`: neutral {neutral} outside travel {min} .. {max}")]
    NeutralOutsideTravel {
        /// Axis name.
        axis: String,
        /// Neutral (m or rad).
        neutral: f64,
        /// Lower end (m or rad).
        min: f64,
        /// Upper end (m or rad).
        max: f64,
    },
    /// A linear axis was given a gear, or a rotary one a lead screw.
    #[error("axis `{axis}`: a {kind:?} axis cannot use this transmission")]
    TransmissionMismatch {
        /// Axis name.
        axis: String,
        /// Kind of the axis.
        kind: AxisKind,
    },
    /// The travel in microsteps does not fit the wire protocol's signed 32-bit position.
    #[error("axis `{axis}`: travel end {usteps} microsteps does not fit in i32")]
    TravelTooLarge {
        /// Axis name.
        axis: String,
        /// Offending end, microsteps.
        usteps: f64,
    },
}

/// A microstep division the controllers accept: one of [`MICROSTEP_DIVISIONS`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct MicrostepDivision(u32);

impl MicrostepDivision {
    /// Accepts `value` if it is one of [`MICROSTEP_DIVISIONS`] (microsteps per full step).
    pub fn new(value: u32) -> Result<Self, AxisError> {
        if MICROSTEP_DIVISIONS.contains(&value) {
            Ok(Self(value))
        } else {
            Err(AxisError::InvalidMicrostepDivision { value })
        }
    }

    /// [`MICROSTEP_DIVISIONS`] as messages list them: `5, 10, 20, ...`.
    pub fn allowed_text() -> String {
        MICROSTEP_DIVISIONS.map(|d| d.to_string()).join(", ")
    }

    /// Microsteps per full step.
    pub fn get(self) -> u32 {
        self.0
    }
}

impl TryFrom<u32> for MicrostepDivision {
    type Error = AxisError;
    fn try_from(value: u32) -> Result<Self, AxisError> {
        Self::new(value)
    }
}

/// Whether an axis moves along a line (positions in m) or turns (positions in rad).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AxisKind {
    /// Positions in metres.
    Linear,
    /// Positions in radians.
    Rotary,
}

/// How a motor revolution becomes output motion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Transmission {
    /// Lead screw: the carriage advances `lead_m_per_rev` metres per motor revolution (linear axis).
    LeadScrew {
        /// Lead, m per motor revolution.
        lead_m_per_rev: f64,
    },
    /// Reduction gear (e.g. a worm): `ratio` motor revolutions per output revolution (rotary axis).
    Gear {
        /// Motor revolutions per output revolution (dimensionless, > 0).
        ratio: f64,
    },
}

impl Transmission {
    /// The axis kind this transmission drives.
    pub fn kind(self) -> AxisKind {
        match self {
            Transmission::LeadScrew { .. } => AxisKind::Linear,
            Transmission::Gear { .. } => AxisKind::Rotary,
        }
    }

    /// Output motion per motor revolution: m (lead screw) or rad (gear).
    pub fn output_per_motor_rev_m_or_rad(self) -> f64 {
        match self {
            Transmission::LeadScrew { lead_m_per_rev } => lead_m_per_rev,
            Transmission::Gear { ratio } => 2.0 * PI / ratio,
        }
    }
}

/// One axis of the platform, as configured. Plain public fields in SI (m or rad, s); build a
/// checked [`Axis`] with [`AxisConfig::validate`].
#[derive(Debug, Clone, PartialEq)]
pub struct AxisConfig {
    /// Axis name (`level`, `lift`, `swing`, `rotary`).
    pub name: String,
    /// Motor to output coupling; fixes the kind (linear: m, rotary: rad).
    pub transmission: Transmission,
    /// A continuous axis (the rotary table) has no travel ends: the planner does not limit its
    /// position, the controller has no limit switches on it, and `travel_*` only describe the
    /// nominal range (for display).
    pub continuous: bool,
    /// Lower end of travel, m or rad.
    pub travel_min_m_or_rad: f64,
    /// Upper end of travel, m or rad.
    pub travel_max_m_or_rad: f64,
    /// Neutral (rest) position, m or rad; where start-up positioning goes and parking returns.
    pub neutral_m_or_rad: f64,
    /// Speed limit, m/s or rad/s.
    pub max_speed_m_or_rad_per_s: f64,
    /// Acceleration limit, m/s^2 or rad/s^2.
    pub max_accel_m_or_rad_per_s2: f64,
    /// Motor full steps per revolution (200 for a 1.8 deg motor).
    pub full_steps_per_rev: u32,
    /// Microsteps per full step.
    pub microstep_division: MicrostepDivision,
}

/// Default lead of the level and lift screws, m per motor revolution (5 mm).
pub const DEFAULT_LEAD_M_PER_REV: f64 = 0.005;
/// Default worm reduction of swing and rotary, motor revolutions per output revolution (180:1).
pub const DEFAULT_GEAR_RATIO: f64 = 180.0;
/// Default microstep division (20).
pub const DEFAULT_MICROSTEP_DIVISION: u32 = 20;
/// Default linear acceleration limit, m/s^2 (50 mm/s^2).
pub const DEFAULT_LINEAR_ACCEL_M_PER_S2: f64 = 0.050;
/// Default angular acceleration limit, rad/s^2 (30 deg/s^2).
pub const DEFAULT_ANGULAR_ACCEL_RAD_PER_S2: f64 = 30.0 * PI / 180.0;
/// Motor full steps per revolution (1.8 deg motors).
pub const DEFAULT_FULL_STEPS_PER_REV: u32 = 200;

/// The four axes of the paper's platform (section IV, design section 5) in the order
/// level, lift, swing, rotary, with the documented defaults for what the paper leaves open:
/// 5 mm lead, 180:1 worm, division 20, 50 mm/s^2 and 30 deg/s^2.
///
/// | axis | travel | neutral | max speed | max accel |
/// |---|---|---|---|---|
/// | level | 0 .. 0.400 m | 0.200 m | 0.016 m/s | 0.050 m/s^2 |
/// | lift | 0 .. 0.075 m | 0.0375 m | 0.016 m/s | 0.050 m/s^2 |
/// | swing | -15 .. +15 deg | 0 | 8 deg/s | 30 deg/s^2 |
/// | rotary | 0 .. 360 deg, continuous | 0 | 8 deg/s | 30 deg/s^2 |
pub fn paper_platform() -> [AxisConfig; 4] {
    let deg = PI / 180.0;
    let div = MicrostepDivision(DEFAULT_MICROSTEP_DIVISION);
    let lead = Transmission::LeadScrew {
        lead_m_per_rev: DEFAULT_LEAD_M_PER_REV,
    };
    let gear = Transmission::Gear {
        ratio: DEFAULT_GEAR_RATIO,
    };
    let linear = |name: &str, max_m: f64, neutral_m: f64| AxisConfig {
        name: name.to_string(),
        transmission: lead,
        continuous: false,
        travel_min_m_or_rad: 0.0,
        travel_max_m_or_rad: max_m,
        neutral_m_or_rad: neutral_m,
        max_speed_m_or_rad_per_s: 0.016,
        max_accel_m_or_rad_per_s2: DEFAULT_LINEAR_ACCEL_M_PER_S2,
        full_steps_per_rev: DEFAULT_FULL_STEPS_PER_REV,
        microstep_division: div,
    };
    let rotary = |name: &str, min: f64, max: f64, continuous: bool| AxisConfig {
        name: name.to_string(),
        transmission: gear,
        continuous,
        travel_min_m_or_rad: min,
        travel_max_m_or_rad: max,
        neutral_m_or_rad: 0.0,
        max_speed_m_or_rad_per_s: 8.0 * deg,
        max_accel_m_or_rad_per_s2: DEFAULT_ANGULAR_ACCEL_RAD_PER_S2,
        full_steps_per_rev: DEFAULT_FULL_STEPS_PER_REV,
        microstep_division: div,
    };
    [
        linear("level", 0.400, 0.200),
        linear("lift", 0.075, 0.0375),
        rotary("swing", -15.0 * deg, 15.0 * deg, false),
        rotary("rotary", 0.0, 360.0 * deg, true),
    ]
}

/// Which axes of [`paper_platform`] each controller drives: controller A = level + lift,
/// controller B = swing + rotary (indices into the array).
pub const PAPER_CONTROLLERS: [[usize; 2]; 2] = [[0, 1], [2, 3]];

impl AxisConfig {
    /// The axis kind, fixed by the transmission.
    pub fn kind(&self) -> AxisKind {
        self.transmission.kind()
    }

    /// Checks the SI values (positive speeds, acceleration, steps and transmission; a travel
    /// `min < max` holding neutral; a continuous axis rotary): the travel `(min, max)`, m or rad.
    fn check_si(&self) -> Result<(f64, f64), AxisError> {
        let positive = |field: &'static str, value: f64| {
            if value.is_finite() && value > 0.0 {
                Ok(())
            } else {
                Err(AxisError::NotPositive {
                    axis: self.name.clone(),
                    field,
                    value,
                })
            }
        };
        match self.transmission {
            Transmission::LeadScrew { lead_m_per_rev } => {
                positive("lead_m_per_rev", lead_m_per_rev)?;
            }
            Transmission::Gear { ratio } => positive("gear ratio", ratio)?,
        }
        if self.continuous && self.kind() == AxisKind::Linear {
            return Err(AxisError::TransmissionMismatch {
                axis: self.name.clone(),
                kind: AxisKind::Linear,
            });
        }
        positive("max_speed_m_or_rad_per_s", self.max_speed_m_or_rad_per_s)?;
        positive("max_accel_m_or_rad_per_s2", self.max_accel_m_or_rad_per_s2)?;
        positive("full_steps_per_rev", f64::from(self.full_steps_per_rev))?;
        let (min, max) = (self.travel_min_m_or_rad, self.travel_max_m_or_rad);
        if !(min.is_finite() && max.is_finite() && min < max) {
            return Err(AxisError::BadTravel {
                axis: self.name.clone(),
                min,
                max,
            });
        }
        if !(self.neutral_m_or_rad >= min && self.neutral_m_or_rad <= max) {
            return Err(AxisError::NeutralOutsideTravel {
                axis: self.name.clone(),
                neutral: self.neutral_m_or_rad,
                min,
                max,
            });
        }
        Ok((min, max))
    }

    /// Checks the definition and derives the microstep scale.
    pub fn validate(&self) -> Result<Axis, AxisError> {
        let (min, max) = self.check_si()?;
        let usteps_per_rev =
            f64::from(self.full_steps_per_rev) * f64::from(self.microstep_division.get());
        let usteps_per_unit = usteps_per_rev / self.transmission.output_per_motor_rev_m_or_rad();
        // Round inwards, but treat values within 1e-9 (relative) of an integer as that integer,
        // so that e.g. -15 deg * 2000/deg = -29999.999999999996 is -30000, not -29999.
        let snap = |x: f64| {
            let r = x.round();
            if (x - r).abs() <= 1e-9 * r.abs().max(1.0) {
                r
            } else {
                x
            }
        };
        let travel_min_usteps = snap(min * usteps_per_unit).ceil();
        let travel_max_usteps = snap(max * usteps_per_unit).floor();
        for end in [travel_min_usteps, travel_max_usteps] {
            if end.abs() > f64::from(i32::MAX) {
                return Err(AxisError::TravelTooLarge {
                    axis: self.name.clone(),
                    usteps: end,
                });
            }
        }
        let max_rate = snap(self.max_speed_m_or_rad_per_s * usteps_per_unit).floor();
        let max_accel = snap(self.max_accel_m_or_rad_per_s2 * usteps_per_unit).floor();
        if max_rate < 1.0 || max_rate > f64::from(i32::MAX) {
            return Err(AxisError::NotPositive {
                axis: self.name.clone(),
                field: "max speed in microsteps/s (>= 1, < 2^31)",
                value: max_rate,
            });
        }
        if !(1.0..=1e15).contains(&max_accel) {
            return Err(AxisError::NotPositive {
                axis: self.name.clone(),
                field: "max acceleration in microsteps/s^2 (>= 1)",
                value: max_accel,
            });
        }
        Ok(Axis {
            config: self.clone(),
            usteps_per_unit,
            travel_min_usteps: travel_min_usteps as i64,
            travel_max_usteps: travel_max_usteps as i64,
            max_rate_usteps_per_s: max_rate as u32,
            max_accel_usteps_per_s2: max_accel as u64,
        })
    }
}

/// A checked axis with its microstep scale. Integer limits are rounded inwards (travel) and
/// down (speed, acceleration), so that staying within them in microsteps stays within the SI
/// limits.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    config: AxisConfig,
    usteps_per_unit: f64,
    travel_min_usteps: i64,
    travel_max_usteps: i64,
    max_rate_usteps_per_s: u32,
    max_accel_usteps_per_s2: u64,
}

impl Axis {
    /// The definition this axis was built from.
    pub fn config(&self) -> &AxisConfig {
        &self.config
    }

    /// Axis name.
    pub fn name(&self) -> &str {
        &self.config.name
    }

    /// Whether the axis is continuous (no travel ends).
    pub fn is_continuous(&self) -> bool {
        self.config.continuous
    }

    /// Microsteps per metre (linear) or per radian (rotary).
    pub fn usteps_per_unit(&self) -> f64 {
        self.usteps_per_unit
    }

    /// Resolution: m (linear) or rad (rotary) per microstep.
    pub fn resolution_m_or_rad(&self) -> f64 {
        1.0 / self.usteps_per_unit
    }

    /// SI position (m or rad) to fractional microsteps, `x * usteps_per_unit`.
    pub fn to_usteps_f64(&self, x_m_or_rad: f64) -> f64 {
        x_m_or_rad * self.usteps_per_unit
    }

    /// SI position (m or rad) to the nearest microstep (saturating at the i64 range).
    pub fn to_usteps(&self, x_m_or_rad: f64) -> i64 {
        (x_m_or_rad * self.usteps_per_unit).round() as i64
    }

    /// Microsteps to SI position (m or rad).
    pub fn from_usteps(&self, usteps: i64) -> f64 {
        usteps as f64 / self.usteps_per_unit
    }

    /// Lower travel end, microsteps (rounded up); `None` on a continuous axis.
    pub fn travel_min_usteps(&self) -> Option<i64> {
        (!self.config.continuous).then_some(self.travel_min_usteps)
    }

    /// Upper travel end, microsteps (rounded down); `None` on a continuous axis.
    pub fn travel_max_usteps(&self) -> Option<i64> {
        (!self.config.continuous).then_some(self.travel_max_usteps)
    }

    /// Nominal range ends in microsteps, also on a continuous axis (where they only describe
    /// one turn).
    pub fn nominal_range_usteps(&self) -> (i64, i64) {
        (self.travel_min_usteps, self.travel_max_usteps)
    }

    /// Neutral position, nearest microstep.
    pub fn neutral_usteps(&self) -> i64 {
        self.to_usteps(self.config.neutral_m_or_rad)
    }

    /// Speed limit, microsteps/s (rounded down).
    pub fn max_rate_usteps_per_s(&self) -> u32 {
        self.max_rate_usteps_per_s
    }

    /// Acceleration limit, microsteps/s^2 (rounded down).
    pub fn max_accel_usteps_per_s2(&self) -> u64 {
        self.max_accel_usteps_per_s2
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_the_eight_divisions_are_accepted() {
        for v in 0..=200u32 {
            let ok = MicrostepDivision::new(v).is_ok();
            assert_eq!(ok, [5, 10, 20, 25, 40, 50, 100, 125].contains(&v), "{v}");
        }
        assert_eq!(
            MicrostepDivision::new(16),
            Err(AxisError::InvalidMicrostepDivision { value: 16 })
        );
    }

    #[test]
    fn paper_resolutions_follow_from_lead_gear_and_division() {
        let axes = paper_platform().map(|a| a.validate().expect("paper axes are valid"));
        // level: 200 * 20 microsteps per 5 mm -> 800 per mm, 1.25 um each.
        assert!((axes[0].resolution_m_or_rad() - 1.25e-6).abs() < 1e-15);
        assert_eq!(axes[0].travel_max_usteps(), Some(320_000));
        assert_eq!(axes[0].neutral_usteps(), 160_000);
        assert_eq!(axes[0].max_rate_usteps_per_s(), 12_800);
        assert_eq!(axes[0].max_accel_usteps_per_s2(), 40_000);
        assert_eq!(axes[1].travel_max_usteps(), Some(60_000));
        assert_eq!(axes[1].neutral_usteps(), 30_000);
        // swing: 200 * 20 * 180 = 720000 microsteps per turn -> 2000 per degree.
        let per_deg = axes[2].usteps_per_unit() * PI / 180.0;
        assert!((per_deg - 2000.0).abs() < 1e-9);
        assert_eq!(axes[2].travel_min_usteps(), Some(-30_000));
        assert_eq!(axes[2].travel_max_usteps(), Some(30_000));
        assert_eq!(axes[2].max_rate_usteps_per_s(), 16_000);
        assert_eq!(axes[2].max_accel_usteps_per_s2(), 60_000);
        assert!(axes[3].is_continuous());
        assert_eq!(axes[3].travel_max_usteps(), None);
        assert_eq!(axes[3].nominal_range_usteps(), (0, 720_000));
    }

    #[test]
    fn round_trip_is_within_half_a_microstep() {
        let axis = paper_platform()[0].validate().expect("valid");
        for i in 0..1000 {
            let x = 0.4 * f64::from(i) / 1000.0 + 1.234e-7;
            let back = axis.from_usteps(axis.to_usteps(x));
            assert!((back - x).abs() <= 0.5 * axis.resolution_m_or_rad() + 1e-15);
        }
    }

    #[test]
    fn bad_definitions_are_refused_with_the_value() {
        let mut a = paper_platform()[0].clone();
        a.travel_min_m_or_rad = 0.5;
        assert!(matches!(a.validate(), Err(AxisError::BadTravel { .. })));
        let mut b = paper_platform()[1].clone();
        b.neutral_m_or_rad = 0.2;
        assert!(matches!(
            b.validate(),
            Err(AxisError::NeutralOutsideTravel { .. })
        ));
        let mut c = paper_platform()[2].clone();
        c.max_speed_m_or_rad_per_s = f64::NAN;
        assert!(matches!(c.validate(), Err(AxisError::NotPositive { .. })));
        let mut d = paper_platform()[0].clone();
        d.continuous = true;
        assert!(matches!(
            d.validate(),
            Err(AxisError::TransmissionMismatch { .. })
        ));
    }
}
