//! The sensor's mount: which sensor quantity measures which platform DOF, with which sign and
//! zero ([`Mount`]), mapped forward (sensor to platform, [`Mapper`]) and back (platform to the
//! sensor's quantities, for the virtual sensor: [`Mount::to_quantities`]).
//!
//! # The map
//!
//! For an axis measured by quantity q (SI: rad or m):
//!
//! axis = neutral + sign (q - zero)
//!
//! where `neutral` is the axis's neutral position (m or rad, the platform config's), `sign` is
//! +1 or -1 and `zero` is what the sensor reads with the platform at neutral. So a platform at
//! neutral reads its neutral whatever the sensor's own zero; the lift's neutral is mid-travel,
//! and heave (zero at rest) reads as that. Heading is continuous on the rotary: q - zero is
//! taken into (-pi, pi] on the first sample and unwrapped sample to sample after
//! ([`HeadingUnwrap`]), so a turn through north never reads as a jump of 2 pi.
//!
//! # Defaults
//!
//! Where the format carries the quantity: roll -> swing (+1: the sensor's x axis along the
//! swing axis's positive direction, so the marine roll, right-hand about x, turns with swing),
//! heading -> rotary (-1 for PASHR: heading turns clockwise seen from above, the rotary
//! counter-clockwise; +1 for WitMotion, whose yaw is right-hand about its z axis, up), heave ->
//! lift (+1, both up). Level is not measured by default; TSS1 carries no heading and WitMotion
//! no heave, so those axes are unmeasured there. Zero 0 for every axis.

use format::SensorFormat;
use format::SensorQuantities;
use format::axes::{AxisId, AxisKind, PerAxis};
use std::f64::consts::{PI, TAU};

/// A sensor quantity that measures a position.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    /// Roll, rad.
    Roll,
    /// Pitch, rad.
    Pitch,
    /// Heading (PASHR) or yaw (WitMotion), rad.
    Heading,
    /// Heave, m.
    Heave,
}

impl Quantity {
    /// Every quantity.
    pub const ALL: [Quantity; 4] = [
        Quantity::Roll,
        Quantity::Pitch,
        Quantity::Heading,
        Quantity::Heave,
    ];

    /// Its name in the config.
    pub fn name(self) -> &'static str {
        match self {
            Quantity::Roll => "roll",
            Quantity::Pitch => "pitch",
            Quantity::Heading => "heading",
            Quantity::Heave => "heave",
        }
    }

    /// The quantity named `name` (`yaw` is heading).
    pub fn from_name(name: &str) -> Option<Quantity> {
        if name == "yaw" {
            return Some(Quantity::Heading);
        }
        Quantity::ALL.into_iter().find(|q| q.name() == name)
    }

    /// An angle (rad), not a length (m).
    pub fn is_angle(self) -> bool {
        self != Quantity::Heave
    }

    /// Its value in a sample.
    pub fn of(self, q: &SensorQuantities) -> Option<f64> {
        match self {
            Quantity::Roll => q.roll_rad,
            Quantity::Pitch => q.pitch_rad,
            Quantity::Heading => q.heading_rad,
            Quantity::Heave => q.heave_m,
        }
    }

    fn set(self, q: &mut SensorQuantities, v: f64) {
        let slot = match self {
            Quantity::Roll => &mut q.roll_rad,
            Quantity::Pitch => &mut q.pitch_rad,
            Quantity::Heading => &mut q.heading_rad,
            Quantity::Heave => &mut q.heave_m,
        };
        if slot.is_none() {
            *slot = Some(v);
        }
    }
}

/// How one axis is measured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisMount {
    /// The quantity that measures it.
    pub quantity: Quantity,
    /// +1 or -1.
    pub sign: f64,
    /// What the sensor reads with the platform at neutral, rad or m.
    pub zero: f64,
}

/// The whole mount: per axis, the quantity that measures it (or none), and the axes' neutral
/// positions (m or rad).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mount {
    /// Per axis, how it is measured.
    pub axes: PerAxis<Option<AxisMount>>,
    /// Per axis, its neutral position, m or rad.
    pub neutral: PerAxis<f64>,
}

/// The default quantity and sign of `axis` for `format` (module docs), if any.
pub fn default_axis(format: SensorFormat, axis: AxisId) -> Option<(Quantity, f64)> {
    let (q, sign) = match axis {
        AxisId::Swing => (Quantity::Roll, 1.0),
        AxisId::Rotary if format == SensorFormat::Witmotion => (Quantity::Heading, 1.0),
        AxisId::Rotary => (Quantity::Heading, -1.0),
        AxisId::Lift => (Quantity::Heave, 1.0),
        AxisId::Level => return None,
    };
    super::carries(format, q).then_some((q, sign))
}

/// Whether quantity `q` can measure `axis` (angles measure angular axes, heave linear ones).
pub fn fits(axis: AxisId, q: Quantity) -> bool {
    (axis.kind() == AxisKind::Angular) == q.is_angle()
}

impl Mount {
    /// The default mount of `format` (module docs) on axes whose neutral positions are
    /// `neutral` (m or rad).
    pub fn default_for(format: SensorFormat, neutral: PerAxis<f64>) -> Mount {
        Mount {
            axes: PerAxis::from_fn(|a| {
                default_axis(format, a).map(|(quantity, sign)| AxisMount {
                    quantity,
                    sign,
                    zero: 0.0,
                })
            }),
            neutral,
        }
    }

    /// The sensor quantities that read the platform at `plate` (m or rad per axis) through this
    /// mount: the inverse of the map, q = zero + sign (axis - neutral). A quantity no axis
    /// maps is `None`; one mapped by two axes takes the first's.
    pub fn to_quantities(&self, plate: &PerAxis<f64>) -> SensorQuantities {
        let mut q = SensorQuantities::default();
        for (axis, m) in self.axes.iter() {
            if let Some(m) = m {
                m.quantity
                    .set(&mut q, m.zero + m.sign * (plate[axis] - self.neutral[axis]));
            }
        }
        q
    }
}

/// Keeps a heading continuous: each value is taken within pi of the one before.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct HeadingUnwrap {
    last: Option<f64>,
}

/// `x` in (-pi, pi].
pub fn wrap_pi(x: f64) -> f64 {
    let y = (x + PI).rem_euclid(TAU) - PI;
    if y == -PI { PI } else { y }
}

impl HeadingUnwrap {
    /// `rel` (rad, any branch) on the branch nearest the last value; the first in (-pi, pi].
    pub fn unwrap(&mut self, rel: f64) -> f64 {
        let v = match self.last {
            None => wrap_pi(rel),
            Some(last) => last + wrap_pi(rel - last),
        };
        self.last = Some(v);
        v
    }
}

/// The forward map with its state (the heading's unwrapping).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mapper {
    /// The mount.
    pub mount: Mount,
    unwrap: HeadingUnwrap,
}

impl Mapper {
    /// A mapper at the start of a stream.
    pub fn new(mount: Mount) -> Mapper {
        Mapper {
            mount,
            unwrap: HeadingUnwrap::default(),
        }
    }

    /// The platform DOFs a sample measures (m or rad per axis; `None` where unmeasured or the
    /// record lacks the quantity).
    pub fn map(&mut self, q: &SensorQuantities) -> PerAxis<Option<f64>> {
        let mut heading = None;
        let mut out = PerAxis([None; 4]);
        for (axis, m) in self.mount.axes.iter() {
            let Some(m) = m else { continue };
            let Some(v) = m.quantity.of(q) else { continue };
            let rel = if m.quantity == Quantity::Heading {
                *heading.get_or_insert_with(|| self.unwrap.unwrap(v - m.zero))
            } else {
                v - m.zero
            };
            out[axis] = Some(self.mount.neutral[axis] + m.sign * rel);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn neutral() -> PerAxis<f64> {
        PerAxis([0.2, 0.0375, 0.0, 0.0])
    }

    #[test]
    fn defaults_per_format() {
        let m = Mount::default_for(SensorFormat::Tss1, neutral());
        assert_eq!(m.axes[AxisId::Rotary], None, "TSS1 has no heading");
        assert_eq!(m.axes[AxisId::Level], None);
        assert_eq!(
            m.axes[AxisId::Swing].map(|a| a.quantity),
            Some(Quantity::Roll)
        );
        let m = Mount::default_for(SensorFormat::Witmotion, neutral());
        assert_eq!(m.axes[AxisId::Lift], None, "WitMotion has no heave");
        assert_eq!(m.axes[AxisId::Rotary].map(|a| a.sign), Some(1.0));
        let m = Mount::default_for(SensorFormat::Pashr, neutral());
        assert_eq!(m.axes[AxisId::Rotary].map(|a| a.sign), Some(-1.0));
    }

    // At neutral the sensor reads zero and the map gives the neutral back (lift mid-travel);
    // a swing of 3 deg, a rotary turn of 10 deg and a lift of 10 mm go through and back.
    #[test]
    fn forward_and_back() {
        let mount = Mount::default_for(SensorFormat::Pashr, neutral());
        let mut m = Mapper::new(mount);
        let q = mount.to_quantities(&neutral());
        assert_eq!(
            (q.roll_rad, q.heading_rad, q.heave_m, q.pitch_rad),
            (Some(0.0), Some(0.0), Some(0.0), None)
        );
        assert_eq!(m.map(&q).0, [None, Some(0.0375), Some(0.0), Some(0.0)]);
        let plate = PerAxis([0.2, 0.0475, 3f64.to_radians(), 10f64.to_radians()]);
        let q = mount.to_quantities(&plate);
        assert!((q.heading_rad.expect("h") + 10f64.to_radians()).abs() < 1e-15);
        let back = m.map(&q);
        for a in [AxisId::Lift, AxisId::Swing, AxisId::Rotary] {
            assert!((back[a].expect("measured") - plate[a]).abs() < 1e-12, "{a}");
        }
    }

    // Heading across north: 359 deg, 1 deg, 3 deg is a turn of +4 deg of heading, -4 deg on
    // the rotary (sign -1), not a jump of a turn; and ten whole turns stay continuous.
    #[test]
    fn heading_unwraps() {
        let mut m = Mapper::new(Mount::default_for(SensorFormat::Pashr, neutral()));
        let at = |m: &mut Mapper, deg: f64| {
            let q = SensorQuantities {
                heading_rad: Some(deg.to_radians()),
                ..SensorQuantities::default()
            };
            m.map(&q)[AxisId::Rotary].expect("rotary").to_degrees()
        };
        assert!((at(&mut m, 359.0) - 1.0).abs() < 1e-9);
        assert!((at(&mut m, 1.0) + 1.0).abs() < 1e-9);
        assert!((at(&mut m, 3.0) + 3.0).abs() < 1e-9);
        let mut m = Mapper::new(Mount::default_for(SensorFormat::Pashr, neutral()));
        for k in 0..=3600 {
            let turned = f64::from(k);
            let r = at(&mut m, turned.rem_euclid(360.0));
            assert!((r + turned).abs() < 1e-9, "{k}: {r}");
        }
        assert_eq!(wrap_pi(-PI), PI);
        assert!((wrap_pi(3.0 * PI) - PI).abs() < 1e-12);
    }
}
