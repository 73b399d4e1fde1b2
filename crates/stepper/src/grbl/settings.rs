//! GRBL `$` settings for the axes a controller drives: what they must be (computed from the
//! drive train), the `$$` dump parsed, the two compared, and the exact `$N=value` lines that fix
//! a mismatch.
//!
//! Units: GRBL counts a linear axis in mm and an angular one in degrees that it calls "mm"
//! (steps/deg, deg/min, deg/s^2). [`GrblUnits`] converts between those and the platform's
//! microsteps.

use core::f64::consts::PI;

use crate::axis::{Axis, AxisKind};

/// GRBL's documented ceiling for the step rate of one axis on a 16 MHz AVR, steps/s.
pub const GRBL_MAX_STEP_RATE_HZ: f64 = 30_000.0;

/// One of GRBL's three axes a platform axis is wired to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GrblAxis {
    /// X: settings `$100`, `$110`, `$120`, `$130`.
    X,
    /// Y: settings `$101`, `$111`, `$121`, `$131`.
    Y,
    /// Z: settings `$102`, `$112`, `$122`, `$132`.
    Z,
}

impl GrblAxis {
    /// From a config letter (`X`, `Y`, `Z`, either case); `None` for anything else.
    pub fn from_letter(c: char) -> Option<Self> {
        match c.to_ascii_uppercase() {
            'X' => Some(GrblAxis::X),
            'Y' => Some(GrblAxis::Y),
            'Z' => Some(GrblAxis::Z),
            _ => None,
        }
    }

    /// The G-code letter.
    pub fn letter(self) -> char {
        match self {
            GrblAxis::X => 'X',
            GrblAxis::Y => 'Y',
            GrblAxis::Z => 'Z',
        }
    }

    /// 0, 1, 2: the axis' place in status reports and the last digit of its settings.
    pub fn index(self) -> usize {
        match self {
            GrblAxis::X => 0,
            GrblAxis::Y => 1,
            GrblAxis::Z => 2,
        }
    }
}

/// How one platform axis looks to GRBL.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GrblUnits {
    /// GRBL units per SI unit: 1000 (mm per m) or 180/pi (deg per rad).
    pub units_per_si: f64,
    /// Microsteps (= GRBL steps) per GRBL unit: steps/mm or steps/deg (`$100`-`$102`).
    pub steps_per_unit: f64,
    /// Decimals that resolve one step when positions are written (3 for 800 steps/mm, 4 for
    /// 2000 steps/deg).
    pub decimals: usize,
    /// `mm` or `deg`, for messages.
    pub unit: &'static str,
}

impl GrblUnits {
    /// The GRBL units of `axis`: every microstep of the platform is one GRBL step.
    pub fn of(axis: &Axis) -> Self {
        let (units_per_si, unit) = match axis.config().kind() {
            AxisKind::Linear => (1000.0, "mm"),
            AxisKind::Rotary => (180.0 / PI, "deg"),
        };
        let steps_per_unit = axis.usteps_per_unit() / units_per_si;
        // Smallest number of decimals whose last digit is finer than one step.
        let mut decimals = 0;
        while decimals < 6 && 10f64.powi(-(decimals as i32)) >= 1.0 / steps_per_unit {
            decimals += 1;
        }
        Self {
            units_per_si,
            steps_per_unit,
            decimals,
            unit,
        }
    }

    /// Microsteps to GRBL units (mm or deg).
    pub fn to_units(&self, usteps: f64) -> f64 {
        usteps / self.steps_per_unit
    }

    /// GRBL units (mm or deg) to fractional microsteps.
    pub fn to_usteps(&self, units: f64) -> f64 {
        units * self.steps_per_unit
    }
}

/// One `$` setting as it must be.
#[derive(Debug, Clone, PartialEq)]
pub struct ExpectedSetting {
    /// Setting number (`$100` -> 100).
    pub number: u16,
    /// Value in GRBL's units (steps/mm, mm/min, mm/s^2, mm; deg for angular axes; flags as
    /// integers).
    pub value: f64,
    /// Decimals GRBL prints it with (0 for integer settings, 3 for floats).
    pub decimals: usize,
    /// What it is, with its unit, for messages (`level steps/mm`).
    pub what: String,
}

impl ExpectedSetting {
    /// The line that sets it: `$100=800.000`.
    pub fn fix_line(&self) -> String {
        format!("${}={:.*}", self.number, self.decimals, self.value)
    }

    /// Whether `seen` (as GRBL printed it) is this value: within half a unit of the last
    /// printed decimal, plus f32 storage rounding.
    pub fn matches(&self, seen: f64) -> bool {
        let tol = 0.5 * 10f64.powi(-(self.decimals as i32)) + 1e-7 * self.value.abs();
        (seen - self.value).abs() <= tol
    }
}

/// A setting that is not as it must be.
#[derive(Debug, Clone, PartialEq)]
pub struct SettingMismatch {
    /// What it must be.
    pub expected: ExpectedSetting,
    /// What `$$` said; `None` when the dump lacks it.
    pub seen: Option<f64>,
}

impl SettingMismatch {
    /// The line that fixes it.
    pub fn fix_line(&self) -> String {
        self.expected.fix_line()
    }
}

impl core::fmt::Display for SettingMismatch {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self.seen {
            Some(v) => write!(
                f,
                "${} ({}) is {v}, must be {:.*}",
                self.expected.number,
                self.expected.what,
                self.expected.decimals,
                self.expected.value
            ),
            None => write!(
                f,
                "${} ({}) is missing, must be {:.*}",
                self.expected.number,
                self.expected.what,
                self.expected.decimals,
                self.expected.value
            ),
        }
    }
}

/// Why settings cannot be computed for the axes.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SettingsError {
    /// An axis letter is not X, Y or Z.
    #[error("GRBL axis letter `{0}` is not X, Y or Z")]
    BadLetter(char),
    /// Both platform axes were mapped to one GRBL axis.
    #[error("both axes are mapped to GRBL axis {0}")]
    SameLetter(char),
    /// Soft limits were asked for on a controller with a continuous axis (GRBL's soft limits
    /// apply to all its axes at once).
    #[error(
        "GRBL soft limits ($20=1) cannot be used with the continuous axis `{0}` on the same controller"
    )]
    SoftLimitsOnContinuous(String),
    /// GRBL homing was asked for on a continuous axis, which has no switch.
    #[error("GRBL cannot home the continuous axis `{0}`: it has no travel ends and no switch")]
    HomingContinuous(String),
    /// A homing seek rate that is not finite and positive, or above an axis's rate.
    #[error("GRBL homing seek rate {0} units/min must be > 0 and within the homed axes' rates")]
    HomingRate(f64),
    /// The axis' top speed needs a step rate above what GRBL generates.
    #[error(
        "axis `{axis}` needs {steps_per_s:.0} steps/s at its top speed; GRBL generates at most {max:.0}"
    )]
    StepRate {
        /// Axis name.
        axis: String,
        /// Needed step rate, steps/s.
        steps_per_s: f64,
        /// GRBL's ceiling, steps/s.
        max: f64,
    },
}

/// GRBL's homing pull-off (`$27`), GRBL units (mm, or degrees on an angular axis): GRBL's
/// default, which clears a common microswitch's hysteresis. After `$H` a homed axis rests this far
/// above its lower switch ([`homed_position_usteps`]).
pub const HOMING_PULLOFF_UNITS: f64 = 1.0;

/// GRBL's homing switch debounce (`$26`), ms: GRBL's default.
pub const HOMING_DEBOUNCE_MS: u32 = 250;

/// The locate feed (`$24`) as a share of the seek rate (`$25`): GRBL finds the switch at the
/// seek rate, pulls off and finds it again at this slower feed, for a repeatable trip point
/// (GRBL's defaults: 25 of 500 mm/min; a tenth keeps the locate pass, at most five pull-offs
/// long, within seconds).
pub const HOMING_LOCATE_SHARE: f64 = 0.1;

/// GRBL's own homing cycle on one controller (`home = "grbl"`, `$H`): what `$22`-`$27` must say.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GrblHoming {
    /// Which of the controller's two slots GRBL homes, each toward its lower switch.
    pub slots: [bool; 2],
    /// Seek rate (`$25`), GRBL units/min (mm/min, or deg/min): the slowest homing speed of the
    /// homed axes (GRBL has one seek rate for all of them).
    pub seek_per_min: f64,
}

/// Where a homed axis stands after GRBL's `$H`, microsteps: its lower switch (`travel_min`)
/// plus GRBL's pull-off ([`HOMING_PULLOFF_UNITS`]); `None` for an axis without travel ends.
pub fn homed_position_usteps(axis: &Axis) -> Option<i64> {
    let pulloff = GrblUnits::of(axis).to_usteps(HOMING_PULLOFF_UNITS).round() as i64;
    axis.travel_min_usteps().map(|lo| lo + pulloff)
}

/// Options that change the expected settings.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SettingsOptions {
    /// GRBL's soft limits on (`$20=1`, which GRBL allows only with homing, `$22=1`): only
    /// meaningful when GRBL homes the axes (`home = "grbl"`), since GRBL's travel is counted
    /// from the homing switch. Default off.
    pub soft_limits: bool,
    /// GRBL's homing cycle (`$22=1` and `$23`-`$27`), when GRBL homes the axes. Default none.
    pub homing: Option<GrblHoming>,
}

/// Checks the letters: each X, Y or Z, and distinct.
pub fn grbl_axes(letters: [char; 2]) -> Result<[GrblAxis; 2], SettingsError> {
    let a = GrblAxis::from_letter(letters[0]).ok_or(SettingsError::BadLetter(letters[0]))?;
    let b = GrblAxis::from_letter(letters[1]).ok_or(SettingsError::BadLetter(letters[1]))?;
    if a == b {
        return Err(SettingsError::SameLetter(a.letter()));
    }
    Ok([a, b])
}

/// The `$` settings a GRBL board must hold to drive `axes` wired to `letters`, in setting
/// order:
///
/// | setting | value | why |
/// |---|---|---|
/// | `$1` | 255 | motors stay energised when idle (the lift holds its load) |
/// | `$10` | 3 | status reports carry the machine position and the buffer state |
/// | `$13` | 0 | reports in mm (and degrees) |
/// | `$20` | 0 or 1 | soft limits, [`SettingsOptions::soft_limits`] |
/// | `$22` | 1 | with GRBL homing, or soft limits (GRBL requires homing for them) |
/// | `$23` | mask | with GRBL homing: the homed axes home toward their lower switch |
/// | `$24` | seek x [`HOMING_LOCATE_SHARE`] | with GRBL homing: locate feed, units/min |
/// | `$25` | [`GrblHoming::seek_per_min`] | with GRBL homing: seek rate, units/min |
/// | `$26` | [`HOMING_DEBOUNCE_MS`] | with GRBL homing: switch debounce, ms |
/// | `$27` | [`HOMING_PULLOFF_UNITS`] | with GRBL homing: pull-off, mm or deg |
/// | `$10N` | usteps_per_unit / units_per_si | steps/mm or steps/deg |
/// | `$11N` | max speed x 60 | mm/min or deg/min |
/// | `$12N` | max acceleration | mm/s^2 or deg/s^2 |
/// | `$13N` | travel max - travel min | mm or deg |
///
/// GRBL's limits are set equal to the axis limits: the daemon plans within them, and GRBL's
/// are the second line of defence.
pub fn expected_settings(
    axes: [&Axis; 2],
    letters: [char; 2],
    options: SettingsOptions,
) -> Result<Vec<ExpectedSetting>, SettingsError> {
    let grbl = grbl_axes(letters)?;
    let continuous = axes.iter().find(|a| a.is_continuous());
    if let (true, Some(a)) = (options.soft_limits, continuous) {
        return Err(SettingsError::SoftLimitsOnContinuous(a.name().to_string()));
    }
    let flag = |number: u16, value: u32, what: &str| ExpectedSetting {
        number,
        value: f64::from(value),
        decimals: 0,
        what: what.to_string(),
    };
    let mut out = vec![
        flag(1, 255, "step idle delay, 255 = motors always on"),
        flag(
            10,
            3,
            "status report mask, 3 = machine position + buffer state",
        ),
        flag(13, 0, "report inches, 0 = mm"),
        flag(20, u32::from(options.soft_limits), "soft limits"),
    ];
    if let Some(h) = options.homing {
        out.extend(homing_settings(axes, grbl, h)?);
    } else if options.soft_limits {
        out.push(flag(22, 1, "homing cycle, needed by soft limits"));
    }
    let mut per_axis = Vec::new();
    for (axis, g) in axes.iter().zip(grbl) {
        let u = GrblUnits::of(axis);
        let c = axis.config();
        let i = g.index() as u16;
        let name = axis.name();
        let steps_per_s = c.max_speed_m_or_rad_per_s * axis.usteps_per_unit();
        if steps_per_s > GRBL_MAX_STEP_RATE_HZ {
            return Err(SettingsError::StepRate {
                axis: name.to_string(),
                steps_per_s,
                max: GRBL_MAX_STEP_RATE_HZ,
            });
        }
        let float = |number: u16, value: f64, what: String| ExpectedSetting {
            number,
            value,
            decimals: 3,
            what,
        };
        per_axis.push(float(
            100 + i,
            u.steps_per_unit,
            format!("{name} steps/{}", u.unit),
        ));
        per_axis.push(float(
            110 + i,
            c.max_speed_m_or_rad_per_s * u.units_per_si * 60.0,
            format!("{name} max rate, {}/min", u.unit),
        ));
        per_axis.push(float(
            120 + i,
            c.max_accel_m_or_rad_per_s2 * u.units_per_si,
            format!("{name} acceleration, {}/s^2", u.unit),
        ));
        per_axis.push(float(
            130 + i,
            (c.travel_max_m_or_rad - c.travel_min_m_or_rad) * u.units_per_si,
            format!("{name} max travel, {}", u.unit),
        ));
    }
    per_axis.sort_by_key(|s| s.number);
    out.extend(per_axis);
    Ok(out)
}

/// `$22`-`$27` for GRBL's homing cycle `h` on `axes` wired to `grbl`.
fn homing_settings(
    axes: [&Axis; 2],
    grbl: [GrblAxis; 2],
    h: GrblHoming,
) -> Result<Vec<ExpectedSetting>, SettingsError> {
    let mut mask = 0u32;
    let mut letters = String::new();
    for i in 0..2 {
        if !h.slots[i] {
            continue;
        }
        if axes[i].is_continuous() {
            return Err(SettingsError::HomingContinuous(axes[i].name().to_string()));
        }
        let rate_per_min =
            axes[i].config().max_speed_m_or_rad_per_s * GrblUnits::of(axes[i]).units_per_si * 60.0;
        if !(h.seek_per_min.is_finite()
            && h.seek_per_min > 0.0
            && h.seek_per_min <= rate_per_min * (1.0 + 1e-9))
        {
            return Err(SettingsError::HomingRate(h.seek_per_min));
        }
        mask |= 1 << grbl[i].index();
        letters.push(grbl[i].letter());
    }
    let setting = |number: u16, value: f64, decimals: usize, what: String| ExpectedSetting {
        number,
        value,
        decimals,
        what,
    };
    Ok(vec![
        setting(22, 1.0, 0, "homing cycle, 1 = on ($H)".into()),
        setting(
            23,
            f64::from(mask),
            0,
            format!("homing direction mask, {letters} toward the lower switch"),
        ),
        setting(
            24,
            h.seek_per_min * HOMING_LOCATE_SHARE,
            3,
            "homing locate feed, units/min".into(),
        ),
        setting(25, h.seek_per_min, 3, "homing seek rate, units/min".into()),
        setting(
            26,
            f64::from(HOMING_DEBOUNCE_MS),
            0,
            "homing switch debounce, ms".into(),
        ),
        setting(
            27,
            HOMING_PULLOFF_UNITS,
            3,
            "homing pull-off, mm or deg".into(),
        ),
    ])
}

/// A `$$` dump: `(number, value)` pairs in the order received.
pub type GrblSettings = Vec<(u16, f64)>;

/// Parses one `$N=value` line of a `$$` dump; `None` for any other line.
pub fn parse_setting_line(line: &str) -> Option<(u16, f64)> {
    let rest = line.trim().strip_prefix('$')?;
    let (n, v) = rest.split_once('=')?;
    let n: u16 = n.parse().ok()?;
    let v: f64 = v.trim().parse().ok()?;
    v.is_finite().then_some((n, v))
}

/// Parses a whole `$$` dump (other lines, such as `ok`, are ignored).
pub fn parse_settings(text: &str) -> GrblSettings {
    text.lines().filter_map(parse_setting_line).collect()
}

/// The settings in `seen` that differ from `expected` (or are missing), in `expected`'s order.
pub fn compare_settings(seen: &[(u16, f64)], expected: &[ExpectedSetting]) -> Vec<SettingMismatch> {
    expected
        .iter()
        .filter_map(|e| {
            let v = seen
                .iter()
                .rev()
                .find(|(n, _)| *n == e.number)
                .map(|(_, v)| *v);
            match v {
                Some(v) if e.matches(v) => None,
                _ => Some(SettingMismatch {
                    expected: e.clone(),
                    seen: v,
                }),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::axis::paper_platform;

    fn paper() -> [Axis; 4] {
        paper_platform().map(|a| a.validate().expect("paper axes are valid"))
    }

    fn value(s: &[ExpectedSetting], n: u16) -> f64 {
        s.iter()
            .find(|e| e.number == n)
            .map(|e| e.value)
            .expect("present")
    }

    #[test]
    fn paper_drive_train_gives_the_hand_computed_settings() {
        let p = paper();
        // Controller A: level on X, lift on Y. 200 full steps x 20 microsteps per 5 mm
        // = 800 steps/mm; 16 mm/s = 960 mm/min; 50 mm/s^2; travel 400 and 75 mm.
        let a = expected_settings([&p[0], &p[1]], ['X', 'Y'], SettingsOptions::default())
            .expect("fits");
        for (n, v) in [
            (1, 255.0),
            (10, 3.0),
            (13, 0.0),
            (20, 0.0),
            (100, 800.0),
            (101, 800.0),
            (110, 960.0),
            (111, 960.0),
            (120, 50.0),
            (121, 50.0),
            (130, 400.0),
            (131, 75.0),
        ] {
            assert!(
                (value(&a, n) - v).abs() < 1e-9,
                "${n}: {} != {v}",
                value(&a, n)
            );
        }
        assert_eq!(a.len(), 12);
        // Controller B: swing on Y, rotary on Z. 200 x 20 x 180 = 720000 steps per turn
        // = 2000 steps/deg; 8 deg/s = 480 deg/min; 30 deg/s^2; travel 30 and 360 deg.
        let b = expected_settings([&p[2], &p[3]], ['Y', 'Z'], SettingsOptions::default())
            .expect("fits");
        for (n, v) in [
            (101, 2000.0),
            (102, 2000.0),
            (111, 480.0),
            (112, 480.0),
            (121, 30.0),
            (122, 30.0),
            (131, 30.0),
            (132, 360.0),
        ] {
            assert!(
                (value(&b, n) - v).abs() < 1e-9,
                "${n}: {} != {v}",
                value(&b, n)
            );
        }
        assert!(b.iter().all(|e| e.number != 100));
        // Lines as GRBL takes and prints them.
        let fix: Vec<String> = a.iter().map(ExpectedSetting::fix_line).collect();
        assert_eq!(fix[0], "$1=255");
        assert!(fix.contains(&"$100=800.000".to_string()));
        assert!(fix.contains(&"$131=75.000".to_string()));
    }

    /// The settings table of docs/controllers.md holds exactly these lines.
    #[test]
    fn the_controllers_doc_table_matches() {
        let doc = include_str!("../../../../docs/controllers.md");
        let p = paper();
        let opts = SettingsOptions::default();
        let a = expected_settings([&p[0], &p[1]], ['X', 'Y'], opts).expect("fits");
        let b = expected_settings([&p[2], &p[3]], ['X', 'Y'], opts).expect("fits");
        for (ea, eb) in a.iter().zip(&b) {
            assert_eq!(ea.number, eb.number);
            let row_end = format!("| `{}` | `{}` |", ea.fix_line(), eb.fix_line());
            assert!(
                doc.lines()
                    .any(|l| l.starts_with(&format!("| `${}` |", ea.number))
                        && l.ends_with(&row_end)),
                "docs/controllers.md lacks the row for ${} ending {row_end}",
                ea.number
            );
        }
    }

    // GRBL homing: $22-$27 in setting order after $20, the direction mask the homed letters'
    // bits (GRBL's axis index), a tenth of the seek rate to locate, GRBL's debounce and pull-off;
    // a continuous axis cannot be homed; the homed position is the switch plus the pull-off.
    #[test]
    fn grbl_homing_settings_and_position() {
        let p = paper();
        let opts = |slots| SettingsOptions {
            soft_limits: false,
            homing: Some(GrblHoming {
                slots,
                seek_per_min: 480.0,
            }),
        };
        let a = expected_settings([&p[0], &p[1]], ['X', 'Y'], opts([true, true])).expect("fits");
        let numbers: Vec<u16> = a.iter().map(|e| e.number).take(10).collect();
        assert_eq!(numbers, [1, 10, 13, 20, 22, 23, 24, 25, 26, 27]);
        for (n, v) in [
            (22, 1.0),
            (23, 3.0),
            (24, 48.0),
            (25, 480.0),
            (26, 250.0),
            (27, 1.0),
        ] {
            assert!((value(&a, n) - v).abs() < 1e-9, "${n}: {}", value(&a, n));
        }
        // Swing on Z (bit 2) homed, rotary on X not: mask 4.
        let b = expected_settings([&p[2], &p[3]], ['Z', 'X'], opts([true, false])).expect("fits");
        assert_eq!(value(&b, 23), 4.0);
        assert!(b.iter().any(|e| e.fix_line() == "$26=250"));
        assert!(matches!(
            expected_settings([&p[2], &p[3]], ['Y', 'Z'], opts([false, true])),
            Err(SettingsError::HomingContinuous(_))
        ));
        // 480 deg/min is the swing's 8 deg/s limit: 481 is above it.
        let too_fast = SettingsOptions {
            homing: Some(GrblHoming {
                slots: [true, false],
                seek_per_min: 481.0,
            }),
            ..SettingsOptions::default()
        };
        assert!(matches!(
            expected_settings([&p[2], &p[3]], ['Y', 'Z'], too_fast),
            Err(SettingsError::HomingRate(_))
        ));
        // Level: 0 mm + 1 mm x 800 steps/mm; swing: -15 deg + 1 deg x 2000 steps/deg.
        assert_eq!(homed_position_usteps(&p[0]), Some(800));
        assert_eq!(homed_position_usteps(&p[2]), Some(-28_000));
        assert_eq!(homed_position_usteps(&p[3]), None);
    }

    #[test]
    fn units_and_decimals_resolve_one_step() {
        let p = paper();
        let level = GrblUnits::of(&p[0]);
        assert_eq!((level.decimals, level.unit), (3, "mm"));
        assert!((level.to_units(160_000.0) - 200.0).abs() < 1e-12);
        let swing = GrblUnits::of(&p[2]);
        assert_eq!((swing.decimals, swing.unit), (4, "deg"));
        assert!((swing.to_usteps(-15.0) + 30_000.0).abs() < 1e-6);
    }

    #[test]
    fn bad_mappings_and_impossible_axes_are_refused() {
        let p = paper();
        let opts = SettingsOptions::default();
        assert_eq!(
            expected_settings([&p[0], &p[1]], ['X', 'x'], opts),
            Err(SettingsError::SameLetter('X'))
        );
        assert_eq!(
            expected_settings([&p[0], &p[1]], ['X', 'A'], opts),
            Err(SettingsError::BadLetter('A'))
        );
        assert!(matches!(
            expected_settings(
                [&p[2], &p[3]],
                ['X', 'Y'],
                SettingsOptions {
                    soft_limits: true,
                    ..SettingsOptions::default()
                }
            ),
            Err(SettingsError::SoftLimitsOnContinuous(_))
        ));
        let soft = expected_settings(
            [&p[0], &p[1]],
            ['X', 'Y'],
            SettingsOptions {
                soft_limits: true,
                ..SettingsOptions::default()
            },
        )
        .expect("fits");
        assert_eq!(value(&soft, 20), 1.0);
        assert_eq!(value(&soft, 22), 1.0);
        // 40 mm/s at 800 steps/mm = 32 kHz: above GRBL's 30 kHz.
        let mut fast = paper_platform()[0].clone();
        fast.max_speed_m_or_rad_per_s = 0.040;
        let fast = fast.validate().expect("valid axis");
        assert!(matches!(
            expected_settings([&fast, &p[1]], ['X', 'Y'], opts),
            Err(SettingsError::StepRate { .. })
        ));
    }

    #[test]
    fn a_default_dump_is_compared_line_by_line() {
        // The start of the dump of a fresh grbl-sim (defaults.h, DEFAULTS_GENERIC).
        let dump = "$0=10\r\n$1=25\r\n$2=0\r\n$3=0\r\n$10=1\r\n$13=0\r\n$20=0\r\n$22=0\r\n\
                    $100=250.000\r\n$101=250.000\r\n$102=250.000\r\n$110=500.000\r\n\
                    $111=500.000\r\n$112=500.000\r\n$120=10.000\r\n$121=10.000\r\n\
                    $122=10.000\r\n$130=200.000\r\n$131=200.000\r\n$132=200.000\r\nok\r\n";
        let seen = parse_settings(dump);
        assert_eq!(seen.len(), 20);
        assert_eq!(seen[0], (0, 10.0));
        let p = paper();
        let exp = expected_settings([&p[0], &p[1]], ['X', 'Y'], SettingsOptions::default())
            .expect("fits");
        let fixes: Vec<String> = compare_settings(&seen, &exp)
            .iter()
            .map(SettingMismatch::fix_line)
            .collect();
        assert_eq!(
            fixes,
            [
                "$1=255",
                "$10=3",
                "$100=800.000",
                "$101=800.000",
                "$110=960.000",
                "$111=960.000",
                "$120=50.000",
                "$121=50.000",
                "$130=400.000",
                "$131=75.000",
            ]
        );
        // After the fixes, nothing is left; a missing setting is reported as missing.
        let mut fixed = seen.clone();
        fixed.extend(fixes.iter().filter_map(|l| parse_setting_line(l)));
        assert!(compare_settings(&fixed, &exp).is_empty());
        let missing = compare_settings(&[], &exp[..1]);
        assert_eq!(missing[0].seen, None);
        assert!(missing[0].to_string().contains("missing"));
        // GRBL prints 3 decimals of an f32: 799.9996 still reads as 800.000.
        assert!(exp[4].matches(800.0004));
        assert!(!exp[4].matches(800.001));
        assert_eq!(parse_setting_line("$N0="), None);
        assert_eq!(parse_setting_line("ok"), None);
    }
}
