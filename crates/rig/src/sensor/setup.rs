//! `[sensor]` with its `[sensor.divergence]`: the sensor's config ([`SensorConfig`]) and the
//! divergence monitor's bounds derived from it ([`DivergenceConfig`]), validated with located
//! errors.

use super::divergence::DivergenceConfig;
use super::{SensorConfig, SensorSection};
use format::SensorFormat;
use format::axes::{AxisId, AxisKind, PerAxis};
use plan::input::{InputError, Located};
use serde::Deserialize;
use std::path::Path;
use toml::Spanned;

/// Default allowance for backlash in the divergence bound, deg (angular axes).
pub const DEFAULT_BACKLASH_DEG: f64 = 0.1;
/// Default allowance for backlash in the divergence bound, mm (linear axes).
pub const DEFAULT_BACKLASH_MM: f64 = 0.5;
/// A real sensor's noise when `[sensor.divergence]` states none, deg 1 sigma (a marine MRU's
/// roll and pitch accuracy is 0.01-0.05 deg).
pub const DEFAULT_NOISE_DEG: f64 = 0.03;
/// A real sensor's heave noise when none is stated, mm 1 sigma.
pub const DEFAULT_NOISE_MM: f64 = 2.0;
/// How many sigmas of noise the bound allows.
pub const NOISE_SIGMAS: f64 = 6.0;

/// The resolution of a format's angles (deg) and heave (mm): TSS1 and PASHR carry 0.01 deg and
/// 1 cm; WitMotion's angle is an int16 of 180 deg and it carries no heave.
pub fn format_quantum(format: SensorFormat) -> (f64, f64) {
    match format {
        SensorFormat::Tss1 | SensorFormat::Pashr => (0.01, 10.0),
        SensorFormat::Witmotion => (180.0 / 32768.0, 0.0),
    }
}

/// `[sensor.divergence]` as written: every key optional.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DivergenceSection {
    bound_deg: Option<Spanned<f64>>,
    bound_mm: Option<Spanned<f64>>,
    noise_deg: Option<Spanned<f64>>,
    noise_mm: Option<Spanned<f64>>,
    backlash_deg: Option<Spanned<f64>>,
    backlash_mm: Option<Spanned<f64>>,
    hold_s: Option<Spanned<f64>>,
    lag_ms: Option<Spanned<f64>>,
    drift_window_s: Option<Spanned<f64>>,
    fault: Option<bool>,
}

/// `[sensor]` as the platform config holds it.
pub type SensorTable = Spanned<SensorSection<Spanned<DivergenceSection>>>;

/// The validated `[sensor]` with its divergence bounds.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorSetup {
    /// The sensor: endpoint, format, mount, latency, silence, `[sensor.sim]`.
    pub sensor: SensorConfig,
    /// The monitor's bounds (SI), derived as [`SensorSetup::from_section`] says.
    pub divergence: DivergenceConfig,
}

impl SensorSetup {
    /// Validates `[sensor]` (`raw`, from `text` read from `path`); `neutral` holds the axes'
    /// neutral positions (m or rad). Each measured axis is watched with the bound
    /// `bound_deg`/`bound_mm` when given, else `6 x noise + quantum / 2 + backlash`: the noise
    /// the sensor states (`noise_*`, default `[sensor.sim]`'s under simulation, else 0.03 deg
    /// and 2 mm), half the format's resolution plus `[sensor.sim]`'s quantum, and the backlash
    /// allowance (`backlash_*`, 0.1 deg and 0.5 mm).
    pub fn from_section(
        raw: &SensorTable,
        path: &Path,
        text: &str,
        neutral: PerAxis<f64>,
    ) -> Result<SensorSetup, InputError> {
        let sensor = SensorConfig::from_section(raw, path, text, neutral)?;
        let empty = DivergenceSection::default();
        let d = raw
            .get_ref()
            .divergence
            .as_ref()
            .map_or(&empty, |s| s.get_ref());
        let l = Located::new(path, text);
        let at_least = |v: &Option<Spanned<f64>>, key: &str, default: f64, min: f64| {
            let x = l.finite(v, key, default)?;
            match v {
                Some(s) if x < min => Err(l.err(
                    s.span(),
                    key,
                    format!("{x} is out of range: allowed >= {min}"),
                )),
                _ => Ok(x),
            }
        };
        let key = |k: &str| format!("sensor.divergence.{k}");
        let sim = sensor.sim;
        let [noise_deg, noise_mm, backlash_deg, backlash_mm] = allowances(d, &at_least, sim)?;
        let (q_deg, q_mm) = format_quantum(sensor.format);
        let q_deg = q_deg + sim.map_or(0.0, |s| s.quantum_deg);
        let q_mm = q_mm + sim.map_or(0.0, |s| s.quantum_mm);
        let derived_deg = NOISE_SIGMAS * noise_deg + q_deg / 2.0 + backlash_deg;
        let derived_mm = NOISE_SIGMAS * noise_mm + q_mm / 2.0 + backlash_mm;
        let bound_deg = l.positive(&d.bound_deg, &key("bound_deg"), derived_deg)?;
        let bound_mm = l.positive(&d.bound_mm, &key("bound_mm"), derived_mm)?;
        let default = DivergenceConfig::default();
        let divergence = DivergenceConfig {
            bound: PerAxis::from_fn(|a: AxisId| {
                sensor.mount.axes[a].map(|_| match a.kind() {
                    AxisKind::Angular => bound_deg.to_radians(),
                    AxisKind::Linear => bound_mm / 1e3,
                })
            }),
            hold_s: l.positive(&d.hold_s, &key("hold_s"), default.hold_s)?,
            lag_allowance_s: at_least(
                &d.lag_ms,
                &key("lag_ms"),
                default.lag_allowance_s * 1e3,
                0.0,
            )? / 1e3,
            drift_window_s: l.positive(
                &d.drift_window_s,
                &key("drift_window_s"),
                default.drift_window_s,
            )?,
            fault: d.fault.unwrap_or(true),
        };
        Ok(SensorSetup { sensor, divergence })
    }
}

/// `[sensor.divergence]`'s noise and backlash allowances: deg, mm, deg, mm.
fn allowances(
    d: &DivergenceSection,
    at_least: &impl Fn(&Option<Spanned<f64>>, &str, f64, f64) -> Result<f64, InputError>,
    sim: Option<super::SensorSim>,
) -> Result<[f64; 4], InputError> {
    let key = |k: &str| format!("sensor.divergence.{k}");
    let noise_deg = at_least(
        &d.noise_deg,
        &key("noise_deg"),
        sim.map_or(DEFAULT_NOISE_DEG, |s| s.noise_deg),
        0.0,
    )?;
    let noise_mm = at_least(
        &d.noise_mm,
        &key("noise_mm"),
        sim.map_or(DEFAULT_NOISE_MM, |s| s.noise_mm),
        0.0,
    )?;
    let backlash_deg = at_least(
        &d.backlash_deg,
        &key("backlash_deg"),
        DEFAULT_BACKLASH_DEG,
        0.0,
    )?;
    let backlash_mm = at_least(
        &d.backlash_mm,
        &key("backlash_mm"),
        DEFAULT_BACKLASH_MM,
        0.0,
    )?;
    Ok([noise_deg, noise_mm, backlash_deg, backlash_mm])
}
