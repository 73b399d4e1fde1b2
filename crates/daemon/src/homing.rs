//! Homing (docs/daemon.md, "Homing"): before move-to-start, every axis whose config says
//! `home = "lower-switch"` runs to its lower limit switch with the protocol's `HM`; the
//! controller stops there and sets the counter to the switch position, which the platform config
//! places at the axis's `travel_min` (the switch is the lower travel end). After homing the
//! counter means `travel_min`, so move-to-start no longer trusts a counter from power-up.
//!
//! The config part (`plan::platform::AxisHoming`, [`HomingConfig`]) is `plan`'s (`[axes]` and
//! `[homing]` of the platform config); [`Homing`] is what
//! setup derives (rates in microsteps/s, the home position, the timeout); [`HomingRun`] is the
//! runner's progress through the phase, a pure function of the replies.

use format::axes::{AxisId, ControllerId, PerAxis};
use plan::input::InputError;
use plan::platform::{HomeMode, HomingConfig};
use std::time::Duration;
use stepper::axis::Axis;
use stepper::driver::DriverKind;
use stepper::protocol::AxisStatus;

/// The homing speed when none is given: this share of the axis's speed limit.
pub const DEFAULT_HOME_SPEED_SHARE: f64 = 0.5;

/// Added to the computed default timeout, s: the controllers' start and a loaded machine.
pub const TIMEOUT_MARGIN_S: f64 = 5.0;

/// One homed axis, as setup derived it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct HomeAxis {
    /// `HM` rate, microsteps/s (at most the configured rate the controller accepts).
    pub rate_usteps_per_s: u32,
    /// Where the counter must read after homing: `travel_min`, microsteps.
    pub home_usteps: i64,
}

/// The homing a run does, derived once by setup.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Homing {
    /// Per axis: homed (Some) or not.
    pub axes: PerAxis<Option<HomeAxis>>,
    /// How long the homing phase may take.
    pub timeout: Duration,
}

impl Homing {
    /// No axis homed (`--no-home`, benches).
    pub fn none() -> Homing {
        Homing {
            axes: PerAxis([None; 4]),
            timeout: Duration::ZERO,
        }
    }

    /// Whether any axis is homed.
    pub fn any(&self) -> bool {
        self.axes.iter().any(|(_, h)| h.is_some())
    }

    /// Rates and home positions for `axes` as `config` asks. Config parsing has checked that a
    /// homed axis has travel ends and a speed within its limit.
    pub fn derive(config: &HomingConfig, axes: &PerAxis<Axis>) -> Homing {
        let mut longest_s: f64 = 0.0;
        let homed = PerAxis::from_fn(|a| {
            let h = config.axes[a.index()];
            let axis = &axes[a];
            let (HomeMode::LowerSwitch, Some(lo), Some(hi)) =
                (h.mode, axis.travel_min_usteps(), axis.travel_max_usteps())
            else {
                return None;
            };
            let speed = h
                .speed_m_or_rad_per_s
                .unwrap_or(DEFAULT_HOME_SPEED_SHARE * axis.config().max_speed_m_or_rad_per_s);
            let rate = (speed * axis.usteps_per_unit()).ceil().max(1.0);
            let rate = (rate.min(f64::from(u32::MAX)) as u32).min(axis.max_rate_usteps_per_s());
            // The worst start is the far travel end.
            longest_s = longest_s.max((hi - lo) as f64 / f64::from(rate.max(1)));
            Some(HomeAxis {
                rate_usteps_per_s: rate,
                home_usteps: lo,
            })
        });
        let timeout_s = config
            .timeout_s
            .unwrap_or_else(|| default_timeout(longest_s));
        Homing {
            axes: homed,
            timeout: Duration::try_from_secs_f64(timeout_s).unwrap_or(Duration::MAX),
        }
    }

    /// What setup tells the log about homing.
    pub fn describe(&self, axes: &PerAxis<Axis>) -> String {
        if !self.any() {
            return "homing: none".into();
        }
        let parts: Vec<String> = self
            .axes
            .iter()
            .map(|(a, h)| match h {
                Some(h) => {
                    let (unit, k) = a.kind().display();
                    format!(
                        "{a} to its lower switch at {:.3} {unit}/s",
                        f64::from(h.rate_usteps_per_s) / axes[a].usteps_per_unit() * k
                    )
                }
                None => format!("{a} not homed"),
            })
            .collect();
        format!(
            "homing: {}; timeout {:.1} s",
            parts.join(", "),
            self.timeout.as_secs_f64()
        )
    }
}

/// The default `[homing] timeout_s` for a slowest crossing of `longest_s` (the longest travel
/// at its homing speed): 1.5 times that plus [`TIMEOUT_MARGIN_S`].
pub fn default_timeout(longest_s: f64) -> f64 {
    1.5 * longest_s + TIMEOUT_MARGIN_S
}

/// Refuses homing on a controller whose driver cannot home (GRBL: homing needs switches that
/// `$22` enables and the simulator lacks; `docs/controllers.md`). Exit status 2.
pub fn check_drivers(
    homing: &Homing,
    drivers: [DriverKind; 2],
    config_path: &std::path::Path,
) -> Result<(), InputError> {
    for c in ControllerId::ALL {
        if drivers[c.index()].homes_with_hm() {
            continue;
        }
        for a in c.axes() {
            if homing.axes[a].is_some() {
                return Err(InputError::file(
                    config_path,
                    format!(
                        "axes.{a}.home: \"lower-switch\" (the default for an axis with travel ends) cannot be done by controller {}'s GRBL driver, which does not home; home the board yourself and set axes.{a}.home = \"none\", or run with --no-home",
                        c.key()
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// The runner's progress through the homing phase.
#[derive(Debug, Clone, Copy, Default)]
pub struct HomingRun {
    /// When the `HM` commands went out (clock time), once they did.
    pub started_at: Option<Duration>,
    /// Which homed axes have reported `HOMED` with homing over.
    pub done: PerAxis<bool>,
}

/// What one homing tick's feedback says about axis `a`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AxisHomingState {
    /// Still running to the switch.
    Running,
    /// Homed: at the switch, counter reset.
    Homed,
    /// Not homed (this axis is not homed in this run).
    NotHomed,
}

/// Why homing failed on an axis (a controller fault: exit 3).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum HomingError {
    /// The upper switch tripped while homing down.
    #[error("{axis}: upper limit switch while homing (status 0x{status:02x})")]
    UpperSwitch {
        /// The axis.
        axis: AxisId,
        /// Its status flags.
        status: u8,
    },
    /// Homing ended without `HOMED` (cancelled, or a controller that lost it).
    #[error("{axis}: homing ended without HOMED (status 0x{status:02x})")]
    NotHomed {
        /// The axis.
        axis: AxisId,
        /// Its status flags.
        status: u8,
    },
    /// Homed, but the counter does not read `travel_min`: the switch is not where the config
    /// puts the lower travel end.
    #[error(
        "{axis}: homed, but its counter reads {usteps} microsteps where its lower switch is travel_min = {home_usteps} microsteps: check the controller's switch position against axes.{axis}.travel_min"
    )]
    WrongHome {
        /// The axis.
        axis: AxisId,
        /// Reported counter.
        usteps: i64,
        /// Expected.
        home_usteps: i64,
    },
    /// An axis that is not homed hit a limit switch.
    #[error("{axis}: limit switch while the other axes home (status 0x{status:02x})")]
    Switch {
        /// The axis.
        axis: AxisId,
        /// Its status flags.
        status: u8,
    },
}

/// Classifies one axis's feedback during homing (after `HM` went out).
pub fn axis_state(
    axis: AxisId,
    home: Option<HomeAxis>,
    usteps: i64,
    status: u8,
) -> Result<AxisHomingState, HomingError> {
    let s = AxisStatus(status);
    let Some(home) = home else {
        if status & (AxisStatus::LIMIT_MIN | AxisStatus::LIMIT_MAX) != 0 {
            return Err(HomingError::Switch { axis, status });
        }
        return Ok(AxisHomingState::NotHomed);
    };
    if s.has(AxisStatus::LIMIT_MAX) {
        return Err(HomingError::UpperSwitch { axis, status });
    }
    if s.has(AxisStatus::HOMING) {
        return Ok(AxisHomingState::Running);
    }
    if !s.has(AxisStatus::HOMED) {
        return Err(HomingError::NotHomed { axis, status });
    }
    if usteps != home.home_usteps {
        return Err(HomingError::WrongHome {
            axis,
            usteps,
            home_usteps: home.home_usteps,
        });
    }
    Ok(AxisHomingState::Homed)
}

#[cfg(test)]
mod tests {
    use super::*;
    use plan::platform::Platform;

    fn axes() -> PerAxis<Axis> {
        let p = Platform::builtin();
        PerAxis::from_fn(|a| p.axes[a.index()].validate().expect("axis"))
    }

    #[test]
    fn builtin_homes_every_axis_with_a_lower_switch() {
        let axes = axes();
        let cfg = HomingConfig::builtin(PerAxis::from_fn(|a| axes[a].is_continuous()).0);
        let h = Homing::derive(&cfg, &axes);
        assert!(h.axes[AxisId::Rotary].is_none());
        for a in [AxisId::Level, AxisId::Lift, AxisId::Swing] {
            let home = h.axes[a].expect("homed");
            assert_eq!(Some(home.home_usteps), axes[a].travel_min_usteps());
            // Half the speed limit, rounded up to a whole microstep per second.
            let want = (0.5 * axes[a].config().max_speed_m_or_rad_per_s * axes[a].usteps_per_unit())
                .ceil() as u32;
            assert_eq!(home.rate_usteps_per_s, want, "{a}");
        }
        // The level crosses 400 mm at 8 mm/s in 50 s: 1.5 x 50 + 5 = 80 s.
        assert!((h.timeout.as_secs_f64() - 80.0).abs() < 1e-3, "{h:?}");
    }

    #[test]
    fn feedback_during_homing_is_classified() {
        let home = Some(HomeAxis {
            rate_usteps_per_s: 100,
            home_usteps: -500,
        });
        let a = AxisId::Swing;
        let running = AxisStatus::ENABLED | AxisStatus::MOVING | AxisStatus::HOMING;
        assert_eq!(
            axis_state(a, home, 0, running),
            Ok(AxisHomingState::Running)
        );
        let at = AxisStatus::ENABLED | AxisStatus::HOMED | AxisStatus::LIMIT_MIN;
        assert_eq!(axis_state(a, home, -500, at), Ok(AxisHomingState::Homed));
        assert!(matches!(
            axis_state(a, home, -499, at),
            Err(HomingError::WrongHome { usteps: -499, .. })
        ));
        assert!(matches!(
            axis_state(a, home, 0, AxisStatus::ENABLED),
            Err(HomingError::NotHomed { .. })
        ));
        assert!(matches!(
            axis_state(a, home, 0, running | AxisStatus::LIMIT_MAX),
            Err(HomingError::UpperSwitch { .. })
        ));
        assert_eq!(
            axis_state(AxisId::Rotary, None, 7, AxisStatus::ENABLED),
            Ok(AxisHomingState::NotHomed)
        );
        assert!(axis_state(AxisId::Rotary, None, 7, AxisStatus::LIMIT_MIN).is_err());
    }

    #[test]
    fn grbl_controllers_cannot_home() {
        let axes = axes();
        let cfg = HomingConfig::builtin([false, false, false, true]);
        let h = Homing::derive(&cfg, &axes);
        let p = std::path::Path::new("p.toml");
        let e = check_drivers(&h, [DriverKind::Grbl, DriverKind::Native], p).expect_err("grbl");
        assert!(e.message.contains("axes.level.home"), "{e}");
        assert!(e.message.contains("--no-home"), "{e}");
        check_drivers(&h, [DriverKind::Native, DriverKind::Native], p).expect("native homes");
        check_drivers(&Homing::none(), [DriverKind::Grbl, DriverKind::Grbl], p).expect("none");
    }
}
