//! Homing (docs/daemon.md, "Homing"): before move-to-start, every axis whose config says
//! `home = "lower-switch"` runs to its lower limit switch with the protocol's `HM`; the
//! controller stops there and sets the counter to the switch position, which the platform config
//! places at the axis's `travel_min` (the switch is the lower travel end). After homing the
//! counter means `travel_min`, so move-to-start no longer trusts a counter from power-up.
//! An axis with `home = "grbl"` is homed by its GRBL board's own cycle (`$H`,
//! docs/controllers.md, "Homing a GRBL board"): the board seeks the switch, pulls off by its
//! `$27`, and the driver declares the axis at `travel_min` plus that pull-off.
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
use stepper::grbl::{GrblHoming, GrblUnits};
use stepper::protocol::AxisStatus;

/// The homing speed when none is given: this share of the axis's speed limit.
pub const DEFAULT_HOME_SPEED_SHARE: f64 = 0.5;

/// Added to the computed default timeout, s: the controllers' start and a loaded machine.
pub const TIMEOUT_MARGIN_S: f64 = 5.0;

/// One homed axis, as setup derived it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct HomeAxis {
    /// `HM` rate, microsteps/s (at most the configured rate the controller accepts); for GRBL's
    /// cycle, the axis's homing speed, of which its board's seek rate (`$25`) is the slowest.
    pub rate_usteps_per_s: u32,
    /// Where the counter must read after homing, microsteps: `travel_min` (`HM`), or
    /// `travel_min` plus GRBL's pull-off (`$H`, `stepper::grbl::homed_position_usteps`).
    pub home_usteps: i64,
    /// Homed by its GRBL board's own cycle (`home = "grbl"`), not by `HM`.
    pub grbl: bool,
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
            let (Some(lo), Some(hi)) = (axis.travel_min_usteps(), axis.travel_max_usteps()) else {
                return None;
            };
            let grbl = match h.mode {
                HomeMode::LowerSwitch => false,
                HomeMode::Grbl => true,
                HomeMode::None => return None,
            };
            let speed = h
                .speed_m_or_rad_per_s
                .unwrap_or(DEFAULT_HOME_SPEED_SHARE * axis.config().max_speed_m_or_rad_per_s);
            let rate = (speed * axis.usteps_per_unit()).ceil().max(1.0);
            let rate = (rate.min(f64::from(u32::MAX)) as u32).min(axis.max_rate_usteps_per_s());
            // The worst start is the far travel end.
            longest_s = longest_s.max((hi - lo) as f64 / f64::from(rate.max(1)));
            let home_usteps = if grbl {
                stepper::grbl::homed_position_usteps(axis).unwrap_or(lo)
            } else {
                lo
            };
            Some(HomeAxis {
                rate_usteps_per_s: rate,
                home_usteps,
                grbl,
            })
        });
        // A GRBL board seeks all its homed axes at the slowest one's rate (one `$25`).
        let mut h = Homing {
            axes: homed,
            timeout: Duration::ZERO,
        };
        for c in ControllerId::ALL {
            let Some(g) = h.grbl_homing(c, axes) else {
                continue;
            };
            for a in c.axes() {
                let (Some(_), Some(lo), Some(hi)) = (
                    h.axes[a].filter(|h| h.grbl),
                    axes[a].travel_min_usteps(),
                    axes[a].travel_max_usteps(),
                ) else {
                    continue;
                };
                let seek_usteps_per_s =
                    g.seek_per_min / 60.0 * GrblUnits::of(&axes[a]).steps_per_unit;
                longest_s = longest_s.max((hi - lo) as f64 / seek_usteps_per_s.max(1.0));
            }
        }
        let timeout_s = config
            .timeout_s
            .unwrap_or_else(|| default_timeout(longest_s));
        h.timeout = Duration::try_from_secs_f64(timeout_s).unwrap_or(Duration::MAX);
        h
    }

    /// GRBL's homing cycle on controller `c` (`$22`-`$27` for its board, written by `platformd
    /// grbl-setup`), where one of its axes has `home = "grbl"`: those slots, and the seek rate of
    /// the slowest one's homing speed in GRBL units/min (mm or deg per minute).
    pub fn grbl_homing(&self, c: ControllerId, axes: &PerAxis<Axis>) -> Option<GrblHoming> {
        let slots = c.axes().map(|a| self.axes[a].is_some_and(|h| h.grbl));
        let seek_per_min = c
            .axes()
            .into_iter()
            .filter_map(|a| {
                let h = self.axes[a].filter(|h| h.grbl)?;
                let u = GrblUnits::of(&axes[a]);
                Some(f64::from(h.rate_usteps_per_s) / u.steps_per_unit * 60.0)
            })
            .reduce(f64::min)?;
        Some(GrblHoming {
            slots,
            seek_per_min,
        })
    }

    /// The same homing with GRBL's cycle done by `HM` to `travel_min` (`--simulate`: the native
    /// virtual controllers, which have switches, stand in for GRBL boards).
    pub fn simulated(mut self, axes: &PerAxis<Axis>) -> Homing {
        for (a, h) in self.axes.iter_mut() {
            if let Some(h) = h.as_mut().filter(|h| h.grbl) {
                h.grbl = false;
                h.home_usteps = axes[a].travel_min_usteps().unwrap_or(h.home_usteps);
            }
        }
        self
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
                    let speed = f64::from(h.rate_usteps_per_s) / axes[a].usteps_per_unit() * k;
                    if h.grbl {
                        format!(
                            "{a} by its GRBL board's $H at {speed:.3} {unit}/s, to {:.3} {unit} (its lower switch plus the {} {unit} pull-off)",
                            axes[a].from_usteps(h.home_usteps) * k,
                            stepper::grbl::settings::HOMING_PULLOFF_UNITS
                        )
                    } else {
                        format!("{a} to its lower switch at {speed:.3} {unit}/s")
                    }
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

/// Refuses homing that the controllers' drivers cannot do (exit status 2, naming the key):
/// `home = "grbl"` on a native controller; on a GRBL board, an axis homed with `HM` (the native
/// protocol's, which GRBL does not speak; not under `simulate`, where native virtual controllers
/// stand in), or an axis with switches left out beside one GRBL homes (one `$H` homes every axis
/// of the board's cycle, so they home together: docs/controllers.md, "Homing a GRBL board").
pub fn check_drivers(
    homing: &Homing,
    drivers: [DriverKind; 2],
    axes: &PerAxis<Axis>,
    config_path: &std::path::Path,
    simulate: bool,
) -> Result<(), InputError> {
    let refuse = |msg: String| Err(InputError::file(config_path, msg));
    for c in ControllerId::ALL {
        let kind = drivers[c.index()];
        let by_grbl = c.axes().map(|a| homing.axes[a].is_some_and(|h| h.grbl));
        for (slot, a) in c.axes().into_iter().enumerate() {
            let homed = homing.axes[a].is_some();
            match kind {
                DriverKind::Native if by_grbl[slot] => {
                    return refuse(format!(
                        "axes.{a}.home: \"grbl\" runs a GRBL board's own homing cycle, and controller {} has driver = \"native\": allowed \"lower-switch\" or \"none\"",
                        c.key()
                    ));
                }
                DriverKind::Grbl if simulate => {}
                DriverKind::Grbl if homed && !by_grbl[slot] => {
                    return refuse(format!(
                        "axes.{a}.home: \"lower-switch\" (the default for an axis with travel ends) is the native protocol's HM, which controller {}'s GRBL board does not speak: set axes.{a}.home = \"grbl\" (GRBL's own cycle, $H, with the switches wired and `platformd grbl-setup` run), or \"none\" with the axes set at neutral by hand, or run with --no-home",
                        c.key()
                    ));
                }
                DriverKind::Grbl
                    if !homed && by_grbl.contains(&true) && !axes[a].is_continuous() =>
                {
                    return refuse(format!(
                        "axes.{a}.home: \"none\" beside \"grbl\" on controller {}: GRBL's $H homes every axis of the board's homing cycle, so axes with switches on one board home together: set axes.{a}.home = \"grbl\"",
                        c.key()
                    ));
                }
                _ => {}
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
    // GRBL's position is its printed machine position minus its printed work offset, each to
    // the decimals that resolve one step: within a microstep of the declared one.
    let slack = i64::from(home.grbl);
    if (usteps - home.home_usteps).abs() > slack {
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
            grbl: false,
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

    fn modes(m: [HomeMode; 4]) -> HomingConfig {
        HomingConfig {
            axes: m.map(|mode| plan::platform::AxisHoming {
                mode,
                speed_m_or_rad_per_s: None,
            }),
            timeout_s: None,
        }
    }

    // `home = "grbl"` on controller A's level and lift and B's swing: each ends 1 mm (1 deg) of
    // pull-off above travel_min (800 steps/mm: 800; 2000 steps/deg from -15 deg: -28000), each
    // board's seek rate is its slowest homing speed (half the limit: 8 mm/s = 480 mm/min, 4
    // deg/s = 240 deg/min), and the timeout is the level's 400 mm at 8 mm/s: 1.5 x 50 + 5 s.
    #[test]
    fn grbl_homed_axes_end_at_the_pull_off_and_give_their_boards_settings() {
        use HomeMode::{Grbl, None as NoHome};
        let axes = axes();
        let h = Homing::derive(&modes([Grbl, Grbl, Grbl, NoHome]), &axes);
        let homes = h.axes.0.map(|a| a.map(|a| (a.home_usteps, a.grbl)));
        assert_eq!(
            homes,
            [
                Some((800, true)),
                Some((800, true)),
                Some((-28_000, true)),
                None
            ]
        );
        assert!((h.timeout.as_secs_f64() - 80.0).abs() < 1e-3, "{h:?}");
        let a = h
            .grbl_homing(ControllerId::A, &axes)
            .expect("A homes by GRBL");
        assert_eq!(a.slots, [true, true]);
        assert!((a.seek_per_min - 480.0).abs() < 1e-9, "{a:?}");
        let b = h
            .grbl_homing(ControllerId::B, &axes)
            .expect("B homes by GRBL");
        assert_eq!(b.slots, [true, false]);
        assert!((b.seek_per_min - 240.0).abs() < 1e-9, "{b:?}");
        assert!(
            h.describe(&axes)
                .contains("level by its GRBL board's $H at 8.000 mm/s, to 1.000 mm")
        );
        // GRBL's two printed numbers give the position within a microstep.
        let home = h.axes[AxisId::Level];
        let homed = AxisStatus::ENABLED | AxisStatus::HOMED;
        assert_eq!(
            axis_state(AxisId::Level, home, 801, homed),
            Ok(AxisHomingState::Homed)
        );
        assert!(axis_state(AxisId::Level, home, 802, homed).is_err());
        // Simulated: HM to travel_min by the virtual controllers.
        let sim = h.simulated(&axes);
        assert_eq!(
            sim.axes[AxisId::Swing].map(|a| (a.home_usteps, a.grbl)),
            Some((-30_000, false))
        );
        assert_eq!(sim.grbl_homing(ControllerId::A, &axes), None);
        // Native homing never asks a GRBL board for its cycle.
        let native = Homing::derive(&modes([HomeMode::LowerSwitch; 4]), &axes);
        assert_eq!(native.grbl_homing(ControllerId::A, &axes), None);
    }

    #[test]
    fn homing_modes_must_fit_the_drivers() {
        use DriverKind::{Grbl as G, Native as N};
        use HomeMode::{Grbl, LowerSwitch, None as NoHome};
        let axes = axes();
        let p = std::path::Path::new("p.toml");
        let check = |m, drivers, simulate| {
            check_drivers(
                &Homing::derive(&modes(m), &axes),
                drivers,
                &axes,
                p,
                simulate,
            )
        };
        // HM on a GRBL board: refused, naming the key and the ways out.
        let e = check([LowerSwitch, LowerSwitch, NoHome, NoHome], [G, N], false).expect_err("HM");
        assert!(
            e.message.contains("axes.level.home") && e.message.contains("\"grbl\""),
            "{e}"
        );
        assert!(e.message.contains("--no-home"), "{e}");
        // ... but simulated, the native virtual controllers home.
        check([LowerSwitch, LowerSwitch, NoHome, NoHome], [G, N], true).expect("simulated");
        // GRBL's cycle on a native controller: refused, simulated or not.
        let e = check([NoHome, NoHome, Grbl, NoHome], [G, N], true).expect_err("native");
        assert!(e.message.contains("axes.swing.home"), "{e}");
        // One $H homes the board's whole cycle: level "grbl" with lift "none" is refused; the
        // continuous rotary beside a GRBL-homed swing is not.
        let e = check([Grbl, NoHome, NoHome, NoHome], [G, N], false).expect_err("half");
        assert!(e.message.contains("axes.lift.home"), "{e}");
        check([Grbl, Grbl, Grbl, NoHome], [G, G], false).expect("both boards by GRBL");
        check(
            [LowerSwitch, LowerSwitch, LowerSwitch, NoHome],
            [N, N],
            false,
        )
        .expect("native");
        check_drivers(&Homing::none(), [G, G], &axes, p, false).expect("none");
    }

    // `home = "grbl"` parses on an axis with switches, is refused with its place on the
    // continuous rotary, and the allowed modes name it.
    #[test]
    fn home_grbl_is_a_homing_mode_of_the_config() {
        use crate::config::Config;
        let p = std::path::Path::new("p.toml");
        let c = Config::parse(p, "[axes.level]\nhome = \"grbl\"\n").expect("ok");
        assert_eq!(c.homing.axes[0].mode, HomeMode::Grbl);
        let e = Config::parse(p, "[axes.rotary]\nhome = \"grbl\"\n").expect_err("no switch");
        assert_eq!(
            (e.key.as_deref(), e.line_col.map(|l| l.0)),
            (Some("axes.rotary.home"), Some(2))
        );
        let e = Config::parse(p, "[axes.lift]\nhome = \"$H\"\n").expect_err("no mode");
        assert!(
            e.message.contains("\"lower-switch\", \"grbl\" or \"none\""),
            "{e}"
        );
    }
}
