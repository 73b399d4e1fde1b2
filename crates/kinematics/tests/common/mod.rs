//! Shared test helpers: platform limits, mounts, and ship motion as sums of sinusoids with
//! closed-form derivatives (an independent stand-in for the wave model).
#![allow(dead_code)]

use kinematics::{
    AngularAxisLimits, KinematicsMode, LinearAxisLimits, Mapper, Mount, PlatformLimits,
};
use proptest::prelude::*;
use wave::ShipMotion;

/// The paper's platform (design section 5), built here so the tests do not depend on `stepper`.
pub fn paper_limits() -> PlatformLimits {
    PlatformLimits {
        level: LinearAxisLimits {
            min_m: 0.0,
            max_m: 0.4,
            neutral_m: 0.2,
            max_speed_mps: 0.016,
            max_accel_mps2: 0.05,
        },
        lift: LinearAxisLimits {
            min_m: 0.0,
            max_m: 0.075,
            neutral_m: 0.0375,
            max_speed_mps: 0.016,
            max_accel_mps2: 0.05,
        },
        swing: AngularAxisLimits {
            min_rad: (-15f64).to_radians(),
            max_rad: 15f64.to_radians(),
            neutral_rad: 0.0,
            max_speed_radps: 8f64.to_radians(),
            max_accel_radps2: 30f64.to_radians(),
            continuous: false,
        },
        rotary: AngularAxisLimits {
            min_rad: 0.0,
            max_rad: 360f64.to_radians(),
            neutral_rad: 180f64.to_radians(),
            max_speed_radps: 8f64.to_radians(),
            max_accel_radps2: 30f64.to_radians(),
            continuous: true,
        },
    }
}

pub fn mount(x: f64, y: f64, z: f64, bearing_rad: f64, mode: KinematicsMode) -> Mount {
    Mount {
        x_m: x,
        y_m: y,
        z_m: z,
        link_bearing_rad: bearing_rad,
        mode,
    }
}

pub fn mapper(x: f64, y: f64, z: f64, bearing_rad: f64, mode: KinematicsMode) -> Mapper {
    Mapper::new(mount(x, y, z, bearing_rad, mode)).expect("finite mount")
}

/// A static pose: the given 6-DOF position, zero velocity and acceleration.
pub fn pose(position: [f64; 6]) -> ShipMotion {
    ShipMotion {
        position,
        ..ShipMotion::default()
    }
}

/// One sinusoid a cos(w t + phi) on one DOF.
#[derive(Debug, Clone, Copy)]
pub struct Sine {
    pub dof: usize,
    pub amp: f64,
    pub omega: f64,
    pub phase: f64,
}

/// Ship motion as a sum of sinusoids, with exact derivatives.
#[derive(Debug, Clone)]
pub struct Sines(pub Vec<Sine>);

impl Sines {
    pub fn at(&self, t: f64) -> ShipMotion {
        let mut m = ShipMotion::default();
        for s in &self.0 {
            let arg = s.omega * t + s.phase;
            m.position[s.dof] += s.amp * arg.cos();
            m.velocity[s.dof] += -s.amp * s.omega * arg.sin();
            m.acceleration[s.dof] += -s.amp * s.omega * s.omega * arg.cos();
        }
        m
    }

    /// `n` equally spaced samples over `[0, duration_s)`.
    pub fn run(&self, duration_s: f64, n: usize) -> Vec<ShipMotion> {
        (0..n)
            .map(|i| self.at(duration_s * i as f64 / n as f64))
            .collect()
    }
}

/// Random sinusoid sums: up to 3 components per DOF, translations up to `max_m` m, angles up to
/// `max_rad` rad, frequencies 0.05-1.5 rad/s.
pub fn sines(max_m: f64, max_rad: f64) -> impl Strategy<Value = Sines> {
    prop::collection::vec(
        (
            0usize..6,
            0.0..1.0f64,
            0.05..1.5f64,
            0.0..std::f64::consts::TAU,
        ),
        1..12,
    )
    .prop_map(move |v| {
        Sines(
            v.into_iter()
                .map(|(dof, a, omega, phase)| Sine {
                    dof,
                    amp: a * if dof < 3 { max_m } else { max_rad },
                    omega,
                    phase,
                })
                .collect(),
        )
    })
}
