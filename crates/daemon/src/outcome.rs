//! How a run ends, typed: each [`Ending`] owns its [`ExitStatus`], so the exit status is decided
//! in one place.

use format::axes::AxisId;
use std::fmt;

/// The process exit statuses (README, docs/daemon.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum ExitStatus {
    /// Parked at neutral, axes stopped and disabled, log complete.
    Done = 0,
    /// An unexpected error (the message says what).
    Failure = 1,
    /// Bad input: profile, config or command line; nothing started, no log.
    BadInput = 2,
    /// A controller fault: link, device error, limit switch, disconnect, refused controller.
    ControllerFault = 3,
    /// The log could not be written (the motion was ramped out and parked).
    LogFault = 4,
    /// Stopped at once by a second stop request.
    StoppedAtOnce = 5,
}

impl ExitStatus {
    /// The status as the process returns it.
    pub fn code(self) -> u8 {
        self as u8
    }
}

impl From<ExitStatus> for std::process::ExitCode {
    fn from(s: ExitStatus) -> Self {
        std::process::ExitCode::from(s.code())
    }
}

/// How a run ended.
#[derive(Debug, Clone, PartialEq)]
pub enum Ending {
    /// Ramped out and parked at neutral (reported positions checked), stopped and disabled.
    Parked,
    /// Parked, but stopping or disabling was not confirmed.
    StopNotConfirmed {
        /// Which controllers confirmed.
        stop: String,
    },
    /// A second stop request stopped the axes where they were.
    StoppedAtOnce {
        /// Which controllers confirmed.
        stop: String,
    },
    /// A stop request during homing stopped the axes where they were: an axis that is not
    /// homed has no trusted position to park to.
    StoppedWhileHoming {
        /// Which controllers confirmed.
        stop: String,
    },
    /// A controller fault; every controller was sent an emergency stop.
    ControllerFault {
        /// What failed, and where.
        fault: String,
        /// Which controllers confirmed the emergency stop.
        estop: String,
    },
    /// A limit switch tripped.
    LimitSwitch {
        /// The axis.
        axis: AxisId,
        /// Its status flags.
        status: u8,
        /// Which controllers confirmed the emergency stop.
        estop: String,
    },
    /// The log could not be written; the motion was ramped out and parked.
    LogFault {
        /// What the logger reported.
        error: String,
        /// How the axes were left.
        stop: String,
    },
}

impl Ending {
    /// The exit status this ending gives.
    pub fn exit_status(&self) -> ExitStatus {
        match self {
            Ending::Parked => ExitStatus::Done,
            Ending::StopNotConfirmed { .. }
            | Ending::ControllerFault { .. }
            | Ending::LimitSwitch { .. } => ExitStatus::ControllerFault,
            Ending::StoppedAtOnce { .. } | Ending::StoppedWhileHoming { .. } => {
                ExitStatus::StoppedAtOnce
            }
            Ending::LogFault { .. } => ExitStatus::LogFault,
        }
    }
}

impl fmt::Display for Ending {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Ending::Parked => f.write_str("parked at neutral, axes stopped"),
            Ending::StopNotConfirmed { stop } => {
                write!(f, "parked, but the stop was not confirmed: {stop}")
            }
            Ending::StoppedAtOnce { stop } => write!(
                f,
                "second stop request: axes stopped at once, not parked (stop: {stop})"
            ),
            Ending::StoppedWhileHoming { stop } => write!(
                f,
                "stop request while homing: axes stopped where they are and disabled, not parked (an axis not yet homed has no trusted position to park to; stop: {stop})"
            ),
            Ending::ControllerFault { fault, estop } => {
                write!(f, "fault: {fault}; emergency stop: {estop}")
            }
            Ending::LimitSwitch {
                axis,
                status,
                estop,
            } => write!(
                f,
                "fault: limit switch on {axis} (status 0x{status:02x}); emergency stop: {estop}"
            ),
            Ending::LogFault { error, stop } if stop.starts_with("while homing") => {
                write!(f, "log fault: {error}; the axes were, {stop}")
            }
            Ending::LogFault { error, stop } => write!(
                f,
                "log fault: {error}; the motion was ramped out and parked ({stop})"
            ),
        }
    }
}

/// A controller could not be reached or set up outside a run (`platformd grbl-setup`): exit
/// status 3.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct ControllerFailure(pub String);
