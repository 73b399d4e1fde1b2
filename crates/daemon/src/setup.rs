//! Setup: the platform config validated once into one [`Setup`] (axes, planners, tick period,
//! bandwidth, reply timeouts), so that nothing is validated or built twice. Every refusal is an
//! [`InputError`] (exit status 2) naming the config file and key.

use crate::config::Config;
use crate::controllers::DriverConfig;
use format::axes::{AxisId, ControllerId, PerAxis, PerController};
use plan::input::InputError;
use std::path::{Path, PathBuf};
use std::time::Duration;
use stepper::axis::Axis;
use stepper::bandwidth::{DEFAULT_MARGIN, check_bandwidth, tick_bytes_for};
use stepper::controller::LinkConfig;
use stepper::grbl::GrblConfig;
use stepper::planner::Planner;

/// One controller's link, validated.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkSetup {
    /// Device path.
    pub port: String,
    /// Baud rate.
    pub baud: u32,
    /// Timing of its calls: attempts share the tick, each at least the wire time plus the
    /// controller's answer allowance ([`LinkConfig::min_reply_timeout`]).
    pub link: LinkConfig,
    /// Wire time of one exchange plus the answer allowance.
    pub min_reply_timeout: Duration,
    /// Wire time of one exchange (the tick's frame out, its ack back) at `baud`.
    pub wire_time: Duration,
    /// How long the controller may take to start its answer (`answer_ms`).
    pub answer_allowance: Duration,
    /// The driver and its own settings.
    pub driver: DriverConfig,
    /// Each tick's answer is read at the next tick (`link.pipeline`, for a driver that
    /// [can](DriverConfig::can_pipeline)).
    pub pipeline: bool,
}

/// The platform config, validated: what a run needs, built once.
#[derive(Debug, Clone)]
pub struct Setup {
    /// The config's path as messages name it.
    pub config_path: PathBuf,
    /// Tick period.
    pub period: Duration,
    /// Tick rate, Hz.
    pub tick_hz: f64,
    /// Ramp-in and ramp-out time, s.
    pub ramp_s: f64,
    /// The validated axes.
    pub axes: PerAxis<Axis>,
    /// A planner per axis at neutral, checked at this tick; runs clone and reset them.
    pub planners: PerAxis<Planner>,
    /// The two links.
    pub links: PerController<LinkSetup>,
    /// What setup changed from the config and why (logged at start).
    pub notes: Vec<String>,
    /// Which axes are homed before move-to-start, how fast, and the phase's timeout
    /// (`crate::homing`; [`crate::homing::Homing::none`] with `--no-home`).
    pub homing: crate::homing::Homing,
    /// The virtual plant behind each axis under `--simulate` (`[plant.NAME]`, SI).
    pub plant: PerAxis<stepper::virtual_controller::PlantParams>,
}

impl Setup {
    /// Validates `config` (read from `config.path`, or built in).
    pub fn new(config: &Config) -> Result<Setup, InputError> {
        let config_path = config
            .path
            .clone()
            .unwrap_or_else(|| PathBuf::from("(built-in platform config)"));
        let err = |msg: String| InputError::file(&config_path, msg);
        let period = tick_period(config.tick_hz).map_err(|m| err(format!("tick_hz: {m}")))?;
        let (axes, planners) = axes_and_planners(config, period, &err)?;
        let mut notes = Vec::new();
        let mut links = Vec::with_capacity(2);
        for c in ControllerId::ALL {
            let port = &config.controllers[c.index()];
            let key = format!("controllers.{}", c.key());
            if let Some(g) = port.driver.grbl() {
                check_grbl(&axes, c, port.baud, g).map_err(|m| err(format!("{key}: {m}")))?;
            }
            let bytes = tick_bytes_for(axes.of(c));
            check_bandwidth(port.baud, config.tick_hz, bytes, DEFAULT_MARGIN)
                .map_err(|e| err(format!("{key}.baud / tick_hz: {e}")))?;
            let min = LinkConfig::min_reply_timeout_with(port.baud, bytes, port.answer_allowance);
            let link = derive_link(period, min, config.link.retries, config.link.fault_after).ok_or_else(
                || {
                    err(format!(
                        "{key}.baud / tick_hz: one exchange needs {:.2} ms ({} bytes at {} baud plus the {} ms answer allowance, answer_ms), longer than the {:.2} ms tick",
                        min.as_secs_f64() * 1e3,
                        bytes.total(),
                        port.baud,
                        port.answer_allowance.as_secs_f64() * 1e3,
                        period.as_secs_f64() * 1e3
                    ))
                },
            )?;
            if link.retries < config.link.retries {
                notes.push(format!(
                    "{key}: {} retries per tick instead of {}: each attempt needs {:.1} ms at {} baud and the tick is {:.1} ms",
                    link.retries,
                    config.link.retries,
                    min.as_secs_f64() * 1e3,
                    port.baud,
                    period.as_secs_f64() * 1e3
                ));
            }
            links.push(LinkSetup {
                port: port.port.clone(),
                baud: port.baud,
                link,
                min_reply_timeout: min,
                wire_time: min.saturating_sub(port.answer_allowance),
                answer_allowance: port.answer_allowance,
                driver: port.driver.clone(),
                pipeline: config.link.pipeline && port.driver.can_pipeline(),
            });
        }
        let homing = crate::homing::Homing::derive(&config.homing, &axes);
        give_grbl_homing(&mut links, &homing, &axes);
        Ok(Setup {
            homing,
            config_path,
            period,
            tick_hz: config.tick_hz,
            ramp_s: config.ramp_s,
            axes,
            planners,
            links: PerController(to_array(links)),
            notes,
            plant: config.plant,
        })
    }

    /// No axis homed (`--no-home`): neither by `HM` nor by a GRBL board's own cycle, whose
    /// settings are then not expected either.
    pub fn without_homing(&mut self) {
        self.homing = crate::homing::Homing::none();
        for l in self.links.0.iter_mut() {
            if let DriverConfig::Grbl(g) = &mut l.driver {
                g.homing = None;
            }
        }
    }

    /// The config's path as messages name it.
    pub fn config_path(&self) -> &Path {
        &self.config_path
    }
}

/// The config's axes, validated, and a planner for each at the tick `period`.
fn axes_and_planners(
    config: &Config,
    period: Duration,
    err: &impl Fn(String) -> InputError,
) -> Result<(PerAxis<Axis>, PerAxis<Planner>), InputError> {
    let mut axes = Vec::with_capacity(4);
    let mut planners = Vec::with_capacity(4);
    for (id, cfg) in AxisId::ALL.into_iter().zip(&config.platform.axes) {
        let axis = cfg.validate().map_err(|e| err(format!("axes.{id}: {e}")))?;
        let planner = Planner::new(&axis, period, axis.neutral_usteps()).map_err(|e| {
            err(format!(
                "tick_hz = {}: axis {id} cannot be planned at this tick: {e}",
                config.tick_hz
            ))
        })?;
        axes.push(axis);
        planners.push(planner);
    }
    Ok((PerAxis(to_array(axes)), PerAxis(to_array(planners))))
}

/// Hands each GRBL board its own homing cycle (`$22`-`$27`, `$H`) where `homing` homes one of
/// its axes with `home = "grbl"`, so that `grbl-setup` writes and connect verifies them.
fn give_grbl_homing(links: &mut [LinkSetup], homing: &crate::homing::Homing, axes: &PerAxis<Axis>) {
    for (c, l) in ControllerId::ALL.into_iter().zip(links.iter_mut()) {
        if let DriverConfig::Grbl(g) = &mut l.driver {
            g.homing = homing.grbl_homing(c, axes);
        }
    }
}

impl LinkSetup {
    /// How long the answer to a tick's frame has from the frame's send before it is
    /// retransmitted: pipelined, the whole `period` (it is read at the next tick) plus one
    /// reply timeout that the next tick waits for a late one
    /// (`stepper::controller::Controller::finish_move_late`); else one attempt's reply
    /// timeout.
    pub fn first_answer_within(&self, period: Duration) -> Duration {
        if self.pipeline {
            period + self.link.reply_timeout
        } else {
            self.link.reply_timeout
        }
    }

    /// What the first attempt allows beyond the wire time and the answer allowance
    /// ([`LinkSetup::first_answer_within`] minus [`LinkSetup::min_reply_timeout`]): the room
    /// left for the serial drivers' and both ends' scheduling before a retransmission.
    pub fn margin(&self, period: Duration) -> Duration {
        self.first_answer_within(period)
            .saturating_sub(self.min_reply_timeout)
    }
}

/// Why a GRBL controller's settings cannot stream its axes.
#[derive(Debug, thiserror::Error)]
enum GrblSetupError {
    /// A `[controllers.X.grbl]` value.
    #[error(transparent)]
    Config(#[from] stepper::grbl::GrblConfigError),
    /// The `axes` letters.
    #[error("axes: {0}")]
    Axes(#[from] stepper::grbl::SettingsError),
    /// The stream does not fit the line or the receive buffer.
    #[error("baud / grbl: {0}")]
    Bandwidth(#[from] stepper::grbl::GrblBandwidthError),
}

/// GRBL's streaming of `c`'s axes fits its line and receive buffer (segments every
/// `segment_s`, status polled at `poll_hz`, margin 2).
fn check_grbl(
    axes: &PerAxis<Axis>,
    c: ControllerId,
    baud: u32,
    g: &GrblConfig,
) -> Result<(), GrblSetupError> {
    g.validate()?;
    let letters = stepper::grbl::grbl_axes(g.axis_letters)?;
    let traffic = stepper::grbl::grbl_traffic(axes.of(c), letters);
    stepper::grbl::check_grbl_bandwidth(
        traffic,
        baud,
        1.0 / g.segment_s,
        g.poll_hz,
        g.lead_s,
        DEFAULT_MARGIN,
    )?;
    Ok(())
}

/// Why a tick rate gives no usable period.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum TickRateError {
    /// Not finite, or not positive.
    #[error("{tick_hz} is out of range: allowed 0 < tick_hz <= 1000000")]
    NotPositive {
        /// The rate given, Hz.
        tick_hz: f64,
    },
    /// A period beyond what the loop takes (shorter than 1 us or longer than an hour).
    #[error("{tick_hz} is out of range: allowed 1/3600 <= tick_hz <= 1000000")]
    OutOfRange {
        /// The rate given, Hz.
        tick_hz: f64,
    },
}

/// The tick period of `tick_hz`, or why it has none (not finite, not positive, beyond what a
/// `Duration` holds, or shorter than a microsecond).
pub fn tick_period(tick_hz: f64) -> Result<Duration, TickRateError> {
    if !(tick_hz.is_finite() && tick_hz > 0.0) {
        return Err(TickRateError::NotPositive { tick_hz });
    }
    match Duration::try_from_secs_f64(1.0 / tick_hz) {
        Ok(p) if p >= Duration::from_micros(1) && p <= Duration::from_secs(3600) => Ok(p),
        _ => Err(TickRateError::OutOfRange { tick_hz }),
    }
}

/// Link timing for calls that share a tick of `period`, each attempt at least `min`: the
/// configured retries where they fit, fewer where they do not; None if not even one attempt
/// fits.
pub fn derive_link(
    period: Duration,
    min: Duration,
    retries: u32,
    fault_after: u32,
) -> Option<LinkConfig> {
    let fit = (period.as_nanos() / min.as_nanos().max(1)) as u32;
    if fit == 0 {
        return None;
    }
    let attempts = (retries + 1).min(fit);
    Some(LinkConfig::for_tick(period, attempts - 1, fault_after))
}

fn to_array<T, const N: usize>(v: Vec<T>) -> [T; N] {
    match v.try_into() {
        Ok(a) => a,
        Err(_) => unreachable!("built with exactly {N} items"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtin_config_gets_timeouts_that_cover_the_wire() {
        let s = Setup::new(&Config::builtin()).expect("built-in config is valid");
        for (_, l) in s.links.iter() {
            // 50 Hz, 115200 baud: a paper exchange is 67 bytes = 5.8 ms + 2 ms; two attempts
            // of 10 ms fit the 20 ms tick, three of 6.7 ms would not.
            assert!(l.link.reply_timeout >= l.min_reply_timeout);
            assert_eq!(l.link.retries, 1);
            assert_eq!(l.link.reply_timeout, Duration::from_millis(10));
        }
        assert_eq!(s.notes.len(), 2, "{:?}", s.notes);
    }

    #[test]
    fn tick_rates_without_a_period_are_refused() {
        for hz in [0.0, -1.0, 1e-20, f64::NAN, f64::INFINITY, 1e7] {
            assert!(tick_period(hz).is_err(), "{hz}");
        }
        assert_eq!(tick_period(50.0), Ok(Duration::from_millis(20)));
    }

    #[test]
    fn derived_retries_fit_the_tick() {
        let ms = Duration::from_millis;
        let l = derive_link(ms(20), ms(8), 2, 3).expect("fits");
        assert_eq!((l.retries, l.reply_timeout), (1, ms(10)));
        let l = derive_link(ms(30), ms(8), 2, 3).expect("fits");
        assert_eq!((l.retries, l.reply_timeout), (2, ms(10)));
        assert!(derive_link(ms(5), ms(8), 2, 3).is_none());
    }
}
