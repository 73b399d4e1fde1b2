//! The motion sensor on the plate, wired into a run (`[sensor]`, `docs/sensor.md`): its input
//! ([`rig::sensor::SensorInput`]) drained every tick into `/platform/measured`, each sample
//! compared with the controllers' counters by the [`crate::divergence`] monitor, and under
//! `--simulate` the virtual sensor ([`rig::sensor::VirtualSensor`]) observing the virtual plant's
//! true plate and writing its records on a pseudo-terminal (a serial `[sensor]`) or to the input's
//! UDP address, so the daemon reads it through the path real hardware takes.
//!
//! On simulated time (`--fast`) each tick waits (at most [`SYNC_WAIT`] of wall time) until the
//! virtual sensor has emitted every sample due and the input has decoded them, as the terminal
//! chain does: a sample is never late, or silent, for scheduling's sake.

use crate::divergence::{Divergence, DivergenceConfig, DivergenceFault, Verdict};
use crate::log::LogSender;
use format::axes::{AxisId, AxisKind, PerAxis};
use format::{Level, SensorFormat, TickRecord};
use plan::input::{InputError, Located};
use rig::sensor::{
    PlateFn, PtyEndpoint, SensorConfig, SensorEndpoint, SensorError, SensorEvent, SensorInput,
    SensorSection, VirtualSensor,
};
use serde::Deserialize;
use std::path::Path;
use std::time::Duration;
use stepper::clock::SharedClock;
use toml::Spanned;

/// Longest wall time a tick on simulated time waits for the virtual sensor and the input.
pub const SYNC_WAIT: Duration = Duration::from_secs(1);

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
        let sim = sensor.sim;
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

/// Why the sensor ends a run (exit 3, every controller emergency-stopped).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SensorFault {
    /// Measured and counted positions parted.
    #[error("motion sensor: {0}")]
    Divergence(DivergenceFault),
    /// The sensor went silent and `silent_is_fault` is set.
    #[error(
        "motion sensor silent for {silent_s:.2} s (bound {bound_s:.2} s, sensor.silent_is_fault = true)"
    )]
    Silent {
        /// How long it had been silent, s.
        silent_s: f64,
        /// The bound, s.
        bound_s: f64,
    },
}

/// The running sensor of a run: input, monitor and (simulation) the virtual sensor.
pub struct SensorLink {
    input: SensorInput,
    virtual_sensor: Option<VirtualSensor>,
    /// Held open while the virtual sensor writes to it.
    _pty: Option<PtyEndpoint>,
    monitor: Divergence,
    silent_is_fault: bool,
    silent_bound_s: f64,
    simulated_time: bool,
    samples: u64,
    logged_dropped: u64,
    drifts: u64,
    sync_timeouts: u64,
}

impl std::fmt::Debug for SensorLink {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SensorLink")
            .field("virtual", &self.virtual_sensor.is_some())
            .field("samples", &self.samples)
            .finish()
    }
}

impl SensorLink {
    /// Starts the input of `setup` and, when `plate` is given (`--simulate`: the virtual
    /// plant's true plate, m or rad, at the clock's time), the virtual sensor feeding it: a serial
    /// `[sensor]` is replaced by a pseudo-terminal, a UDP one by a loopback port of the input's
    /// own. `period` and `continuous` size the monitor's history and say which axes wrap.
    pub fn start(
        setup: &SensorSetup,
        plate: Option<PlateFn>,
        clock: &SharedClock,
        start_unix_ns: u64,
        period: Duration,
        continuous: PerAxis<bool>,
    ) -> Result<SensorLink, SensorError> {
        let mut config = setup.sensor.clone();
        let mut pty = None;
        let mut virtual_sensor = None;
        let input = match (plate, &config.input) {
            (Some(plate), SensorEndpoint::Serial { baud, .. }) => {
                let baud = *baud;
                let (s, p) = VirtualSensor::on_pty(&config, clock.clone(), start_unix_ns, plate)?;
                config.input = SensorEndpoint::Serial {
                    port: p.path.clone(),
                    baud,
                };
                virtual_sensor = Some(s);
                pty = Some(p);
                SensorInput::start(&config, clock.clone(), start_unix_ns)?
            }
            (Some(plate), SensorEndpoint::Udp(_)) => {
                config.input = SensorEndpoint::Udp(([127, 0, 0, 1], 0).into());
                let input = SensorInput::start(&config, clock.clone(), start_unix_ns)?;
                let to = input.local_addr().ok_or_else(|| {
                    SensorError::Output("the input has no UDP address".into())
                })?;
                virtual_sensor = Some(VirtualSensor::on_udp(
                    &config,
                    clock.clone(),
                    start_unix_ns,
                    plate,
                    to,
                )?);
                input
            }
            (None, _) => SensorInput::start(&config, clock.clone(), start_unix_ns)?,
        };
        // The history covers the sensor's latency and the hold time with room to spare.
        let span_s = 2.0 + config.latency_ms / 1e3 + setup.divergence.hold_s;
        let history_ticks = (span_s / period.as_secs_f64().max(1e-6)).ceil() as usize + 2;
        Ok(SensorLink {
            input,
            virtual_sensor,
            _pty: pty,
            monitor: Divergence::new(setup.divergence, continuous, history_ticks),
            silent_is_fault: config.silent_is_fault,
            silent_bound_s: config.silent_ms / 1e3,
            simulated_time: clock.is_simulated(),
            samples: 0,
            logged_dropped: 0,
            drifts: 0,
            sync_timeouts: 0,
        })
    }

    /// One tick, after the controllers' replies are in `record`: their counters into the
    /// monitor, then every sample that arrived into `/platform/measured` and the monitor, bad
    /// records and silences as warnings. A divergence (or a silence, with `silent_is_fault`)
    /// past its bound is the run's fault.
    pub fn tick(
        &mut self,
        deadline: Duration,
        record: &TickRecord,
        log: &LogSender,
    ) -> Result<(), SensorFault> {
        let deadline_ns = u64::try_from(deadline.as_nanos()).unwrap_or(u64::MAX);
        let counted = PerAxis::from_fn(|a: AxisId| record.axes[a.index()].feedback_position);
        self.monitor.on_counters(deadline.as_secs_f64(), counted);
        if self.simulated_time
            && let Some(v) = &self.virtual_sensor
            && !rig::sensor::wait_caught_up(v, &self.input, SYNC_WAIT)
        {
            self.sync_timeouts += 1;
        }
        let mut fault = None;
        for e in self.input.drain() {
            match e {
                SensorEvent::Sample(m) => {
                    self.samples += 1;
                    let verdict = self.monitor.on_sample(m.observed_t_s, &m.axes.0);
                    if !log.measured(m) {
                        self.logged_dropped += 1;
                    }
                    match verdict {
                        Verdict::Fine => {}
                        Verdict::Drift {
                            axis,
                            mean_si,
                            bound_si,
                        } => {
                            self.drifts += 1;
                            let (mean, unit) = axis.display(mean_si);
                            log.event(
                                deadline_ns,
                                Level::Warning,
                                format!(
                                    "motion sensor: {} drifts from its count: measured minus commanded averages {mean:.3} {unit} (bound {:.3} {unit}): a slow slip, or the mount's zero",
                                    axis.name(),
                                    axis.display(bound_si).0
                                ),
                            );
                        }
                        Verdict::Fault(f) => {
                            fault.get_or_insert(SensorFault::Divergence(f));
                        }
                    }
                }
                SensorEvent::Bad {
                    arrival_unix_ns: _,
                    record,
                } => {
                    log.event(
                        deadline_ns,
                        Level::Warning,
                        format!("motion sensor: bad record ignored: {record}"),
                    );
                }
                SensorEvent::Silent {
                    since_unix_ns,
                    at_unix_ns,
                } => {
                    let silent_s = at_unix_ns.saturating_sub(since_unix_ns) as f64 / 1e9;
                    if self.silent_is_fault {
                        fault.get_or_insert(SensorFault::Silent {
                            silent_s,
                            bound_s: self.silent_bound_s,
                        });
                    } else {
                        log.event(
                            deadline_ns,
                            Level::Warning,
                            format!(
                                "motion sensor: no valid record for {silent_s:.2} s (bound {:.2} s)",
                                self.silent_bound_s
                            ),
                        );
                    }
                }
            }
        }
        fault.map_or(Ok(()), Err)
    }

    /// Stops the threads; the summary's lines.
    pub fn stop(self) -> Vec<String> {
        let mut lines = Vec::new();
        let m = &self.monitor;
        let s = self.input.stop();
        let max: Vec<String> = AxisId::ALL
            .into_iter()
            .filter(|a| m.config().bound[*a].is_some())
            .map(|a| {
                let (v, unit) = a.display(m.max_abs_diff_si[a]);
                format!("{} {v:.3} {unit}", a.name())
            })
            .collect();
        lines.push(format!(
            "motion sensor: {} samples ({} bad records, {} silences, {} dropped), {} compared with the counters, largest |measured - commanded|: {}",
            s.records,
            s.bad_records,
            s.silences,
            s.dropped + self.logged_dropped,
            m.compared,
            if max.is_empty() { "none".to_string() } else { max.join(", ") }
        ));
        if let Some(v) = self.virtual_sensor {
            let vs = v.stop();
            lines.push(format!(
                "virtual sensor: {} samples emitted, {} failed writes",
                vs.emitted, vs.failed
            ));
        }
        if self.sync_timeouts > 0 {
            lines.push(format!(
                "motion sensor: {} tick(s) stopped waiting for the virtual sensor after {} s",
                self.sync_timeouts,
                SYNC_WAIT.as_secs_f64()
            ));
        }
        lines
    }
}
