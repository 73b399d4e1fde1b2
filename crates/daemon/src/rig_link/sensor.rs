//! The motion sensor on the plate, wired into a run (`[sensor]`, `docs/sensor.md`): its input
//! ([`rig::sensor::SensorInput`]) drained every tick into `/platform/measured`, each sample
//! compared with the controllers' counters by the [`rig::sensor::divergence`] monitor, and under
//! `--simulate` the virtual sensor ([`rig::sensor::VirtualSensor`]) observing the virtual plant's
//! true plate and writing its records on a pseudo-terminal (a serial `[sensor]`) or to the input's
//! UDP address, so the daemon reads it through the path real hardware takes.
//!
//! On simulated time (`--fast`) each tick waits (at most [`SYNC_WAIT`] of wall time) until the
//! virtual sensor has emitted every sample due and the input has decoded them, as the terminal
//! chain does: a sample is never late, or silent, for scheduling's sake.

use crate::log::LogSender;
use format::axes::{AxisId, PerAxis};
use format::{Level, TickRecord};
use rig::sensor::divergence::{Divergence, DivergenceFault, Verdict};
use rig::sensor::{
    PlateFn, PtyEndpoint, SensorEndpoint, SensorError, SensorEvent, SensorInput, SensorSetup,
    VirtualSensor,
};
use std::time::Duration;
use stepper::clock::SharedClock;

/// Longest wall time a tick on simulated time waits for the virtual sensor and the input.
pub const SYNC_WAIT: Duration = Duration::from_secs(1);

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
                let to = input
                    .local_addr()
                    .ok_or_else(|| SensorError::Output("the input has no UDP address".into()))?;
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
        loop {
            // One at a time: the iterator would hold the input borrowed across the match.
            let Some(e) = self.input.drain().next() else {
                break;
            };
            match e {
                SensorEvent::Sample(m) => {
                    if let Some(f) = self.take_sample(m, deadline_ns, log) {
                        fault.get_or_insert(f);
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

    /// One sample into the log and the monitor; the fault it makes, if any.
    fn take_sample(
        &mut self,
        m: format::MeasuredMsg,
        deadline_ns: u64,
        log: &LogSender,
    ) -> Option<SensorFault> {
        self.samples += 1;
        let verdict = self.monitor.on_sample(m.observed_t_s, &m.axes.0);
        if !log.measured(m) {
            self.logged_dropped += 1;
        }
        match verdict {
            Verdict::Fine => None,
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
                None
            }
            Verdict::Fault(f) => Some(SensorFault::Divergence(f)),
        }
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
