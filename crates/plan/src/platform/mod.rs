//! The platform the daemon drives: its four axes (from `stepper`, the one place the built-in
//! paper platform is defined) and their limits as the kinematics sees them; the platform
//! config's `[axes]` and `[homing]` tables ([`AxesSection`], [`HomingSection`]) and how each
//! axis is homed ([`HomingConfig`]); and, for `--simulate`, the virtual plant behind each axis
//! (`[plant.NAME]`, [`plant`]).

pub mod plant;
mod section;

pub use section::{AxesSection, AxisHoming, HomeMode, HomingConfig, HomingSection};

use kinematics::{AngularAxisLimits, LinearAxisLimits, PlatformLimits};
use stepper::axis::AxisConfig;

/// The four axes in the order level, lift, swing, rotary.
#[derive(Debug, Clone, PartialEq)]
pub struct Platform {
    /// Level, lift, swing, rotary.
    pub axes: [AxisConfig; 4],
}

impl Platform {
    /// The paper's platform with the documented defaults of `stepper::axis::paper_platform`.
    pub fn builtin() -> Platform {
        Platform {
            axes: stepper::axis::paper_platform(),
        }
    }

    /// The axes' limits for the kinematics fit (same SI numbers, other names).
    pub fn limits(&self) -> PlatformLimits {
        let linear = |a: &AxisConfig| LinearAxisLimits {
            min_m: a.travel_min_m_or_rad,
            max_m: a.travel_max_m_or_rad,
            neutral_m: a.neutral_m_or_rad,
            max_speed_mps: a.max_speed_m_or_rad_per_s,
            max_accel_mps2: a.max_accel_m_or_rad_per_s2,
        };
        let angular = |a: &AxisConfig| AngularAxisLimits {
            min_rad: a.travel_min_m_or_rad,
            max_rad: a.travel_max_m_or_rad,
            neutral_rad: a.neutral_m_or_rad,
            max_speed_radps: a.max_speed_m_or_rad_per_s,
            max_accel_radps2: a.max_accel_m_or_rad_per_s2,
            continuous: a.continuous,
        };
        let [level, lift, swing, rotary] = &self.axes;
        PlatformLimits {
            level: linear(level),
            lift: linear(lift),
            swing: angular(swing),
            rotary: angular(rotary),
        }
    }
}
