//! What the motion sensor on the terminal plate measured, as the log holds it
//! (`/platform/measured`): one record per decoded sensor sample, with its arrival time, the
//! sensor's own time where the format carries one, the decoded quantities in SI and the platform
//! DOFs they measure through the sensor's mount (`docs/sensor.md`).

use crate::axes::PerAxis;
use crate::msg::Axes;
use serde::{Deserialize, Serialize};
use std::fmt;

/// The wire formats a motion sensor may speak (`[sensor] format`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SensorFormat {
    /// Teledyne TSS1: the 27-character heave, roll and pitch record most MRUs emit.
    Tss1,
    /// NMEA 0183 `$PASHR` (heading, roll, pitch, heave, with a UTC time and a checksum).
    Pashr,
    /// WitMotion WT901-family binary packets (acceleration, angular rate, angle).
    Witmotion,
}

impl SensorFormat {
    /// Every format.
    pub const ALL: [SensorFormat; 3] = [
        SensorFormat::Tss1,
        SensorFormat::Pashr,
        SensorFormat::Witmotion,
    ];

    /// Its name in the config and the log (`tss1`, `pashr`, `witmotion`).
    pub fn name(self) -> &'static str {
        match self {
            SensorFormat::Tss1 => "tss1",
            SensorFormat::Pashr => "pashr",
            SensorFormat::Witmotion => "witmotion",
        }
    }

    /// The format with that name.
    pub fn from_name(name: &str) -> Option<SensorFormat> {
        SensorFormat::ALL.into_iter().find(|f| f.name() == name)
    }
}

impl fmt::Display for SensorFormat {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The quantities one sensor sample carries, SI, in the sensor's own frame and sign convention
/// as its format defines them (`docs/sensor.md` has each format's table). `None`: the format
/// (or this record) does not carry it.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct SensorQuantities {
    /// Roll, rad, positive as the format defines it (TSS1: port up).
    pub roll_rad: Option<f64>,
    /// Pitch, rad (positive bow up).
    pub pitch_rad: Option<f64>,
    /// Heading or yaw, rad (PASHR: true heading; WitMotion: the angle packet's yaw).
    pub heading_rad: Option<f64>,
    /// Heave, m (TSS1 and PASHR: positive up).
    pub heave_m: Option<f64>,
    /// Acceleration along the sensor's x, y, z axes, m/s² (WitMotion), or TSS1's sway
    /// acceleration in x and its heave acceleration in z.
    pub accel_mps2: [Option<f64>; 3],
    /// Angular rate about the sensor's x, y, z axes, rad/s (WitMotion).
    pub rate_rad_s: [Option<f64>; 3],
}

/// One decoded sensor sample (`/platform/measured`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MeasuredMsg {
    /// When the record's last byte was read, Unix ns (the log time of the message).
    pub arrival_unix_ns: u64,
    /// The same instant on the run's clock, s since the start of the run.
    pub arrival_t_s: f64,
    /// When the sensor observed the plate on the run's clock, s: the arrival minus the sensor's
    /// configured latency (`[sensor] latency_ms`).
    pub observed_t_s: f64,
    /// The sensor's own time stamp, s of its clock (PASHR: seconds of the UTC day), `None`
    /// where the format carries none.
    pub sensor_time_s: Option<f64>,
    /// The record's format.
    pub format: SensorFormat,
    /// The sensor's status as its format states it (TSS1's letter, PASHR's quality flags),
    /// `None` where it has none.
    pub status: Option<String>,
    /// The decoded quantities, SI.
    pub quantities: SensorQuantities,
    /// The platform DOFs the mount maps the quantities to: m for linear axes, rad for angular
    /// ones, in the platform's axis coordinates (the same as `/platform/feedback`'s
    /// `position`); `None` for an axis the sensor does not measure.
    pub axes: Axes<Option<f64>>,
}

impl MeasuredMsg {
    /// The measured DOFs, per axis.
    pub fn positions(&self) -> &PerAxis<Option<f64>> {
        &self.axes.0
    }
}
