//! Terminal kinematics: turns the ship's 6-DOF motion into the laser terminal's motion and the
//! four axis targets of the motion platform (paper eqs. 18-25, design sections 4 and 5).
//!
//! **Depends on** `wave` for its types only; never on `stepper` or any crate above it, and it
//! never does I/O, reads a clock or allocates per tick.
//!
//! # Overview
//!
//! Data flows one way, and only the fit runs before the start:
//!
//! ```text
//! wave::ShipMotion (B, eq. 18, body frame)
//!   -> Mapper::map        -> Pose { TerminalMotion L (eqs. 19-22), PlatformMotion S (eqs. 23-25) }
//!   -> Plan::targets      -> AxisTargets { level, lift, swing, rotary }
//! fit(mapper, limits, scale config, run of ShipMotion) -> Plan (+ FitReport), once per plan
//! ```
//!
//! - [`Mount`] says where the terminal sits (body frame, m), where its link points
//!   (`link_bearing_rad`) and which [`KinematicsMode`] reduces 6 DOF to 4: `Exact` (rigid body,
//!   default) or `Paper` (eqs. 20-25 as printed). [`Mapper`] is the validated, `Copy` per-tick
//!   map built from it.
//! - [`PlatformLimits`] holds the travel, speed and acceleration of the four axes as plain data
//!   ([`LinearAxisLimits`], [`AngularAxisLimits`]).
//! - [`ScaleConfig`] chooses the translation factor ([`Translation::Auto`] or `Fixed`), the
//!   margin and the treatment of the angles ([`RotationMode`]).
//! - [`fit`] takes a planned run of ship-motion samples that the caller evaluated (this crate
//!   does no I/O and does not evaluate the wave model), picks the factors, refuses what cannot
//!   fit with a typed [`Error`], and returns a [`Plan`] with its [`FitReport`].
//! - [`Plan::tick`] gives terminal motion, platform motion and axis targets for one sample,
//!   each value with its exact velocity and acceleration. It allocates nothing.
//!
//! Units are SI throughout (m, rad, s). Frames: the ship's body frame (x bow, y port, z up) for
//! input and the link frame (body frame turned by the link bearing about z) for output; see
//! `docs/kinematics.md` for the derivation of `Exact` mode and the sign notes on eqs. 21 and 25.
//!
//! # Example
//!
//! ```
//! use kinematics::{
//!     fit, AngularAxisLimits, KinematicsMode, LinearAxisLimits, Mapper, Mount, PlatformLimits,
//!     ScaleConfig,
//! };
//! use wave::ShipMotion;
//!
//! let mapper = Mapper::new(Mount {
//!     x_m: 10.0, y_m: 0.0, z_m: 5.0, link_bearing_rad: 0.0, mode: KinematicsMode::Exact,
//! })?;
//! let linear = |max_m: f64| LinearAxisLimits {
//!     min_m: 0.0, max_m, neutral_m: max_m / 2.0, max_speed_mps: 0.016, max_accel_mps2: 0.05,
//! };
//! let limits = PlatformLimits {
//!     level: linear(0.4),
//!     lift: linear(0.075),
//!     swing: AngularAxisLimits {
//!         min_rad: -15f64.to_radians(), max_rad: 15f64.to_radians(), neutral_rad: 0.0,
//!         max_speed_radps: 8f64.to_radians(), max_accel_radps2: 30f64.to_radians(),
//!         continuous: false,
//!     },
//!     rotary: AngularAxisLimits {
//!         min_rad: 0.0, max_rad: 360f64.to_radians(), neutral_rad: 180f64.to_radians(),
//!         max_speed_radps: 8f64.to_radians(), max_accel_radps2: 30f64.to_radians(),
//!         continuous: true,
//!     },
//! };
//! // The caller evaluates the wave model; here: 1 m of heave and 2 deg of pitch at 0.5 rad/s.
//! let w: f64 = 0.5;
//! let ship = |t: f64| {
//!     let mut m = ShipMotion::default();
//!     for (i, amp) in [(2, 1.0), (4, 2f64.to_radians())] {
//!         m.position[i] = amp * (w * t).sin();
//!         m.velocity[i] = amp * w * (w * t).cos();
//!         m.acceleration[i] = -amp * w * w * (w * t).sin();
//!     }
//!     m
//! };
//! let period_s = 2.0 * std::f64::consts::PI / w;
//! let run = (0..1000).map(|n| ship(n as f64 * period_s / 1000.0));
//!
//! let plan = fit(&mapper, &limits, &ScaleConfig::default(), run)?;
//! println!("{}", plan.report()); // says which limit decided the factor
//! assert!(plan.translation_factor() < 1.0);
//!
//! let tick = plan.tick(&ship(1.0))?;
//! assert!((tick.targets.level.position - 0.2).abs() < 1e-9); // no sideways motion
//! assert!(tick.targets.lift.velocity.abs() <= 0.016);
//! # Ok::<(), kinematics::Error>(())
//! ```

mod config;
mod error;
mod fit;
mod limits;
mod map;

pub use config::{KinematicsMode, Mount, RotationMode, ScaleConfig, Translation};
pub use error::Error;
pub use fit::{
    AxisFit, AxisPositions, AxisTargets, FactorFit, FitReport, LimitRef, Plan, QuantityFit, Tick,
    TickPosition, fit,
};
pub use limits::{AngularAxisLimits, Axis, LinearAxisLimits, PlatformLimits, Quantity};
pub use map::{Mapper, PlatformMotion, PlatformPosition, Pose, PosePosition, TerminalMotion};
