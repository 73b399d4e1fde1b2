//! What the model gives the planners at one tick: an axis [`Target`], the [`MotionSample`] of
//! the sea state and kinematics, and the [`Ramp`] that scales it in and out.

use format::axes::PerAxis;
use wave::{DOF_COUNT, ShipMotion};

/// An axis target: position (m or rad) and velocity (m/s or rad/s) at the end of the tick.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Target {
    /// Position, m or rad.
    pub position: f64,
    /// Velocity, m/s or rad/s.
    pub velocity: f64,
}

/// The model's motion at one tick, before the ramp.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotionSample {
    /// Sea time, s (0 when the ramp-in starts).
    pub t_s: f64,
    /// Ship motion Y (eq. 17), body frame.
    pub ship: ShipMotion,
    /// Terminal position L (eqs. 18-22), link frame.
    pub terminal_position: [f64; DOF_COUNT],
    /// d/dt of `terminal_position`.
    pub terminal_velocity: [f64; DOF_COUNT],
    /// Scaled axis targets (eqs. 23-25).
    pub targets: PerAxis<Target>,
}

impl MotionSample {
    /// The sample of the sea state `state` and its kinematics tick `k` (the axis targets'
    /// positions and velocities; accelerations are the planners' business).
    pub fn of(state: &wave::SeaState, k: &kinematics::Tick) -> MotionSample {
        let t = |x: wave::Kinematic| Target {
            position: x.position,
            velocity: x.velocity,
        };
        MotionSample {
            t_s: state.t_s,
            ship: state.ship,
            terminal_position: k.terminal.position,
            terminal_velocity: k.terminal.velocity,
            targets: PerAxis([
                t(k.targets.level),
                t(k.targets.lift),
                t(k.targets.swing),
                t(k.targets.rotary),
            ]),
        }
    }
}

/// Ramp factor r in [0, 1] that scales the motion's deviation from neutral, and dr/dt (1/s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ramp {
    /// r(u) = (1 - cos(pi u)) / 2.
    pub r: f64,
    /// dr/dt, 1/s.
    pub dr_dt: f64,
}

impl Ramp {
    /// No motion.
    pub const OFF: Ramp = Ramp { r: 0.0, dr_dt: 0.0 };
    /// Full motion.
    pub const FULL: Ramp = Ramp { r: 1.0, dr_dt: 0.0 };

    /// The envelope at parameter `u` (clamped to [0, 1]) moving at `du_dt` (1/s).
    pub fn at(u: f64, du_dt: f64) -> Ramp {
        use std::f64::consts::PI;
        let u = u.clamp(0.0, 1.0);
        Ramp {
            r: 0.5 * (1.0 - (PI * u).cos()),
            dr_dt: 0.5 * PI * (PI * u).sin() * du_dt,
        }
    }
}
