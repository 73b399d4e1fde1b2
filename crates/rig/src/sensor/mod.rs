//! The motion sensor on the terminal plate: what the platform really does, measured (issue 23).
//! Its wire formats decoded and encoded ([`tss1`], [`witmotion`], and `$PASHR` through
//! [`crate::nmea`]), a stream decoder that turns any byte stream of one format into samples and
//! counted bad records ([`stream`]), the mount that says which sensor quantity measures which
//! platform DOF ([`mount`]), the `[sensor]` config section ([`config`]), the input thread that
//! reads a serial port or UDP socket into [`format::MeasuredMsg`]s ([`input`]), and the virtual
//! sensor of a simulation that observes the true plate and speaks a format on a pty or UDP
//! ([`virtual_sensor`]). `docs/sensor.md` has the formats' field tables with their sources, and
//! the mounting.
//!
//! # Units
//!
//! Every decoded quantity is SI in the sensor's own frame and sign convention
//! ([`format::SensorQuantities`]): rad, m, m/s², rad/s. The mount maps them to the platform's
//! axis coordinates (m for level and lift, rad for swing and rotary, as `/platform/feedback`).
//!
//! # Bad input
//!
//! A decoder never panics and never ends a run: a record that does not decode is a
//! [`BadRecord`] (its reason and its first [`BAD_BYTES_KEPT`] bytes, hex), counted; the first
//! [`BAD_RECORDS_KEPT`] are kept for the caller to log.

use format::{SensorFormat, SensorQuantities};
use std::fmt;

pub mod config;
pub mod divergence;
pub mod input;
pub mod mount;
mod setup;
pub mod stream;
pub mod tss1;
pub mod virtual_sensor;
pub mod witmotion;

pub use config::{SensorConfig, SensorEndpoint, SensorSection, SensorSim};
pub use input::{SensorError, SensorEvent, SensorInput, SensorStats};
pub use mount::{AxisMount, HeadingUnwrap, Mapper, Mount, Quantity};
pub use setup::{DivergenceSection, SensorSetup, SensorTable};
pub use stream::{Decoded, StreamDecoder};
pub use virtual_sensor::{PlateFn, PtyEndpoint, VirtualSensor, VirtualSensorStats, wait_caught_up};

/// Bad records kept with their bytes for the caller to log (the rest are only counted).
pub const BAD_RECORDS_KEPT: usize = 5;
/// Bytes of one bad record kept (a longer run of garbage is cut here).
pub const BAD_BYTES_KEPT: usize = 32;

/// One decoded sensor sample, before the mount: fixed size, `Copy` (decoding never allocates).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SensorSample {
    /// The quantities, SI, in the sensor's own frame and signs.
    pub quantities: SensorQuantities,
    /// The sensor's own time stamp, s of its clock (PASHR: seconds of the UTC day).
    pub sensor_time_s: Option<f64>,
    /// The sensor's status as its format states it.
    pub status: SensorStatus,
}

/// A sensor's status as its format carries it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SensorStatus {
    /// The format carries none (WitMotion).
    #[default]
    None,
    /// TSS1's status letter (`U u G g H h F f`).
    Tss1(tss1::Tss1Status),
    /// PASHR's aiding flag `d` and IMU flag `e`.
    Pashr {
        /// Aiding flag (0 none, 1 GNSS, 2 GNSS and GAMS).
        aiding: u8,
        /// IMU flag (0 out, 1 satisfactory).
        imu: u8,
    },
}

impl SensorStatus {
    /// The status as the log holds it: TSS1's letter (`"F"`), PASHR's flags
    /// (`"aiding 1, imu 1"`), `None` where the format has none.
    pub fn to_log(self) -> Option<String> {
        match self {
            SensorStatus::None => None,
            SensorStatus::Tss1(s) => Some(char::from(s.letter()).to_string()),
            SensorStatus::Pashr { aiding, imu } => Some(format!("aiding {aiding}, imu {imu}")),
        }
    }
}

/// Why a record was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BadReason {
    /// TSS1: not the fixed 27-byte layout, or a field that does not read.
    Tss1(tss1::Tss1Error),
    /// PASHR: framing, checksum or a field (the NMEA parser's verdict).
    Pashr,
    /// WitMotion: bytes that are not part of any packet with a valid checksum.
    Witmotion,
    /// A line longer than any record of the format.
    TooLong,
}

impl fmt::Display for BadReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            BadReason::Tss1(e) => write!(f, "TSS1: {e}"),
            BadReason::Pashr => {
                f.write_str("not a valid $PASHR sentence (framing, checksum or a field)")
            }
            BadReason::Witmotion => {
                f.write_str("WitMotion: bytes outside any packet with a valid checksum")
            }
            BadReason::TooLong => f.write_str("a line longer than any record of the format"),
        }
    }
}

/// A record that did not decode: why, and its first bytes.
#[derive(Clone, Copy, PartialEq, Eq)]
pub struct BadRecord {
    /// Why.
    pub reason: BadReason,
    /// Its length, bytes (may exceed what is kept).
    pub len: usize,
    bytes: [u8; BAD_BYTES_KEPT],
}

impl BadRecord {
    /// A bad record of `bytes` (the first [`BAD_BYTES_KEPT`] kept).
    pub fn new(reason: BadReason, bytes: &[u8]) -> BadRecord {
        BadRecord::with_len(reason, bytes, bytes.len())
    }

    /// A bad record `len` bytes long whose first bytes are `first` (at most
    /// [`BAD_BYTES_KEPT`] of them are kept).
    pub fn with_len(reason: BadReason, first: &[u8], len: usize) -> BadRecord {
        let mut kept = [0; BAD_BYTES_KEPT];
        let n = first.len().min(BAD_BYTES_KEPT).min(len);
        kept[..n].copy_from_slice(&first[..n]);
        BadRecord {
            reason,
            len: len.max(n),
            bytes: kept,
        }
    }

    /// The bytes kept.
    pub fn bytes(&self) -> &[u8] {
        &self.bytes[..self.len.min(BAD_BYTES_KEPT)]
    }

    /// The bytes kept as upper-case hexadecimal pairs separated by spaces (`3A 30 30`), with
    /// `...` when the record was longer.
    pub fn hex(&self) -> String {
        let mut s = String::with_capacity(3 * BAD_BYTES_KEPT + 3);
        for (i, b) in self.bytes().iter().enumerate() {
            if i > 0 {
                s.push(' ');
            }
            let h = crate::nmea::hex_digits(*b);
            s.push(char::from(h[0]));
            s.push(char::from(h[1]));
        }
        if self.len > BAD_BYTES_KEPT {
            s.push_str(" ...");
        }
        s
    }
}

impl fmt::Debug for BadRecord {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "BadRecord({}, {} bytes: {})",
            self.reason,
            self.len,
            self.hex()
        )
    }
}

impl fmt::Display for BadRecord {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} ({} bytes: {})", self.reason, self.len, self.hex())
    }
}

/// Which quantities a format carries as positions the mount can use.
pub fn carries(format: SensorFormat, q: Quantity) -> bool {
    !matches!(
        (format, q),
        (SensorFormat::Tss1, Quantity::Heading) | (SensorFormat::Witmotion, Quantity::Heave)
    )
}
