//! `[plant.NAME]`: the virtual plant of each axis under `--simulate` (and the same tables in
//! `platformd sim-controller --plant FILE`), in the axis's lab units (`_mm` on level and lift,
//! `_deg` on swing and rotary), converted to SI and checked; every error is located (file,
//! line, column, key, allowed range). No table: the ideal plant. The model is
//! [`stepper::virtual_controller::plant`]'s.

use crate::input::{InputError, Located, from_toml};
use format::axes::{AxisId, PerAxis};
use serde::Deserialize;
use std::path::Path;
use stepper::virtual_controller::plant::{DEFAULT_DAMPING_RATIO, MAX_NATURAL_HZ};
use stepper::virtual_controller::{Mode, PlantParams, PullOut};
use toml::Spanned;

/// Largest backlash and dead band, mm or deg.
pub const MAX_PLAY: f64 = 10.0;
/// Largest damping ratio.
pub const MAX_DAMPING: f64 = 10.0;
/// Largest pull-out speed, mm/s or deg/s.
pub const MAX_PULLOUT_SPEED: f64 = 1000.0;
/// Largest pull-out acceleration, mm/s^2 or deg/s^2.
pub const MAX_PULLOUT_ACCEL: f64 = 100_000.0;

/// `[plant]` of the platform config (or of a `--plant` file): one optional table per axis.
#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct PlantSection {
    level: Option<RawLinear>,
    lift: Option<RawLinear>,
    swing: Option<RawAngular>,
    rotary: Option<RawAngular>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawLinear {
    backlash_mm: Option<Spanned<f64>>,
    deadband_mm: Option<Spanned<f64>>,
    natural_hz: Option<Spanned<f64>>,
    damping: Option<Spanned<f64>>,
    pullout_speed_mm_s: Option<Spanned<f64>>,
    pullout_accel_mm_s2: Option<Spanned<f64>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawAngular {
    backlash_deg: Option<Spanned<f64>>,
    deadband_deg: Option<Spanned<f64>>,
    natural_hz: Option<Spanned<f64>>,
    damping: Option<Spanned<f64>>,
    pullout_speed_deg_s: Option<Spanned<f64>>,
    pullout_accel_deg_s2: Option<Spanned<f64>>,
}

/// One axis's keys, whichever its unit: the values, their key names and the unit's SI factor.
struct Keys<'a> {
    values: [&'a Option<Spanned<f64>>; 6],
    names: [&'static str; 6],
    unit: &'static str,
    to_si: f64,
}

impl RawLinear {
    fn keys(&self) -> Keys<'_> {
        Keys {
            values: [
                &self.backlash_mm,
                &self.deadband_mm,
                &self.natural_hz,
                &self.damping,
                &self.pullout_speed_mm_s,
                &self.pullout_accel_mm_s2,
            ],
            names: [
                "backlash_mm",
                "deadband_mm",
                "natural_hz",
                "damping",
                "pullout_speed_mm_s",
                "pullout_accel_mm_s2",
            ],
            unit: "mm",
            to_si: 1e-3,
        }
    }
}

impl RawAngular {
    fn keys(&self) -> Keys<'_> {
        Keys {
            values: [
                &self.backlash_deg,
                &self.deadband_deg,
                &self.natural_hz,
                &self.damping,
                &self.pullout_speed_deg_s,
                &self.pullout_accel_deg_s2,
            ],
            names: [
                "backlash_deg",
                "deadband_deg",
                "natural_hz",
                "damping",
                "pullout_speed_deg_s",
                "pullout_accel_deg_s2",
            ],
            unit: "deg",
            to_si: std::f64::consts::PI / 180.0,
        }
    }
}

impl PlantSection {
    /// Every axis's plant in SI (the ideal plant where there is no table).
    pub fn resolve(&self, path: &Path, text: &str) -> Result<PerAxis<PlantParams>, InputError> {
        let at = Located::new(path, text);
        let keys = [
            self.level.as_ref().map(RawLinear::keys),
            self.lift.as_ref().map(RawLinear::keys),
            self.swing.as_ref().map(RawAngular::keys),
            self.rotary.as_ref().map(RawAngular::keys),
        ];
        let mut out = PerAxis::<PlantParams>::default();
        for (id, k) in AxisId::ALL.into_iter().zip(keys) {
            if let Some(k) = k {
                out.0[id.index()] = axis_params(&at, id, &k)?;
            }
        }
        Ok(out)
    }
}

/// One value within `lo ..= hi` (`lo` itself excluded when `open_lo`), or None when absent.
fn ranged(
    at: &Located<'_>,
    v: &Option<Spanned<f64>>,
    key: &str,
    (lo, open_lo, hi): (f64, bool, f64),
    unit: &str,
) -> Result<Option<f64>, InputError> {
    let Some(s) = v else { return Ok(None) };
    let x = *s.get_ref();
    let ok = x.is_finite() && (if open_lo { x > lo } else { x >= lo }) && x <= hi;
    if ok {
        return Ok(Some(x));
    }
    let range = if open_lo {
        format!("{lo} < {key} <= {hi}")
    } else {
        format!("{lo} to {hi}")
    };
    let unit = if unit.is_empty() {
        String::new()
    } else {
        format!(" {unit}")
    };
    Err(at.err(
        s.span(),
        key,
        format!("{x} is out of range: allowed {range}{unit}"),
    ))
}

fn axis_params(at: &Located<'_>, id: AxisId, k: &Keys<'_>) -> Result<PlantParams, InputError> {
    let key = |i: usize| format!("plant.{}.{}", id.name(), k.names[i]);
    let u = k.unit;
    let play = (0.0, false, MAX_PLAY);
    let backlash = ranged(at, k.values[0], &key(0), play, u)?.unwrap_or(0.0);
    let deadband = ranged(at, k.values[1], &key(1), play, u)?.unwrap_or(0.0);
    let natural_hz = ranged(at, k.values[2], &key(2), (0.0, true, MAX_NATURAL_HZ), "Hz")?;
    let damping = ranged(at, k.values[3], &key(3), (0.0, true, MAX_DAMPING), "")?;
    let speed_unit = format!("{u}/s");
    let accel_unit = format!("{u}/s^2");
    let speed = ranged(
        at,
        k.values[4],
        &key(4),
        (0.0, true, MAX_PULLOUT_SPEED),
        &speed_unit,
    )?;
    let accel = ranged(
        at,
        k.values[5],
        &key(5),
        (0.0, true, MAX_PULLOUT_ACCEL),
        &accel_unit,
    )?;
    if let (None, Some(s)) = (natural_hz, k.values[3]) {
        return Err(at.err(
            s.span(),
            &key(3),
            format!(
                "a damping ratio needs the mode's {} (0 < natural_hz <= {MAX_NATURAL_HZ})",
                key(2)
            ),
        ));
    }
    let mode = natural_hz.map(|f| Mode {
        natural_hz: f,
        damping_ratio: damping.unwrap_or(DEFAULT_DAMPING_RATIO),
    });
    let pullout = (speed.is_some() || accel.is_some()).then(|| PullOut {
        speed_m_or_rad_per_s: speed.map_or(f64::INFINITY, |v| v * k.to_si),
        accel_m_or_rad_per_s2: accel.map_or(f64::INFINITY, |v| v * k.to_si),
    });
    Ok(PlantParams {
        backlash_m_or_rad: backlash * k.to_si,
        deadband_m_or_rad: deadband * k.to_si,
        mode,
        pullout,
    })
}

/// A `--plant FILE`: only `[plant.NAME]` tables.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct PlantFile {
    #[serde(default)]
    plant: PlantSection,
}

/// Reads and checks a `--plant FILE` (`platformd sim-controller`): the same `[plant.NAME]`
/// tables as the platform config, nothing else.
pub fn load_plant_file(path: &Path) -> Result<PerAxis<PlantParams>, InputError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| InputError::file(path, format!("cannot read the plant file: {e}")))?;
    parse_plant_file(path, &text)
}

/// As [`load_plant_file`], for `text` read from `path`.
pub fn parse_plant_file(path: &Path, text: &str) -> Result<PerAxis<PlantParams>, InputError> {
    let raw: PlantFile = toml::from_str(text).map_err(|e| from_toml(path, text, &e))?;
    raw.plant.resolve(path, text)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(t: &str) -> Result<PerAxis<PlantParams>, InputError> {
        parse_plant_file(Path::new("plant.toml"), t)
    }

    #[test]
    fn no_table_is_the_ideal_plant() {
        let p = parse("").expect("ok");
        assert!(p.values().all(PlantParams::is_ideal));
    }

    #[test]
    fn keys_reach_si() {
        let p = parse(
            "[plant.swing]\nbacklash_deg = 0.1\nnatural_hz = 8\ndamping = 0.05\n[plant.lift]\npullout_speed_mm_s = 10\ndeadband_mm = 0.02\n",
        )
        .expect("ok");
        let s = p.0[AxisId::Swing.index()];
        assert!((s.backlash_m_or_rad - 0.1f64.to_radians()).abs() < 1e-15);
        assert_eq!(
            s.mode,
            Some(Mode {
                natural_hz: 8.0,
                damping_ratio: 0.05
            })
        );
        let l = p.0[AxisId::Lift.index()];
        assert!((l.deadband_m_or_rad - 2e-5).abs() < 1e-18);
        let po = l.pullout.expect("pull-out");
        assert!((po.speed_m_or_rad_per_s - 0.010).abs() < 1e-15);
        assert!(po.accel_m_or_rad_per_s2.is_infinite());
        assert!(p.0[AxisId::Level.index()].is_ideal());
        let m = parse("[plant.level]\nnatural_hz = 3\n").expect("ok").0[0].mode;
        assert_eq!(m.map(|m| m.damping_ratio), Some(DEFAULT_DAMPING_RATIO));
    }

    #[test]
    fn bad_values_are_located() {
        let e = parse("[plant.swing]\nbacklash_deg = -0.1\n").expect_err("negative");
        assert_eq!(
            (e.key.as_deref(), e.line_col),
            (Some("plant.swing.backlash_deg"), Some((2, 16)))
        );
        assert!(e.message.contains("0 to 10 deg"), "{e}");
        let e = parse("[plant.lift]\nnatural_hz = 500\n").expect_err("too stiff");
        assert_eq!(e.key.as_deref(), Some("plant.lift.natural_hz"), "{e}");
        assert!(e.message.contains("<= 200 Hz"), "{e}");
        let e = parse("[plant.lift]\ndamping = 0.2\n").expect_err("no mode");
        assert!(e.message.contains("natural_hz"), "{e}");
        let e = parse("\n[plant.swing]\nbacklash_mm = 0.1\n").expect_err("wrong unit");
        assert_eq!(e.line_col.map(|l| l.0), Some(3), "{e}");
        assert!(e.message.contains("backlash_deg"), "{e}");
        let e = parse("[plant.roll]\nbacklash_deg = 0.1\n").expect_err("no such axis");
        assert!(e.message.contains("roll"), "{e}");
        let e = parse("[plant.rotary]\npullout_accel_deg_s2 = 0\n").expect_err("zero");
        assert_eq!(e.key.as_deref(), Some("plant.rotary.pullout_accel_deg_s2"));
        assert!(
            parse("[axes.level]\n").is_err(),
            "a plant file has only [plant]"
        );
        let e = parse("[plant.level]\nbacklash_mm = nan\n").expect_err("nan");
        assert!(e.message.contains("out of range"), "{e}");
    }
}
