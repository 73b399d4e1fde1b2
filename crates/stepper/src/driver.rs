//! The controller-driver layer (design section 8): what the daemon asks of any two-axis
//! controller, whatever it speaks on the wire.
//!
//! A [`Driver`] turns planned motion (absolute microstep targets and step rates per tick, one
//! [`AxisMove`] per axis) into bytes, and bytes back into positions and states. Everything above
//! it (planning, limits, ramps, park, faults, the log) is the same for every driver. Positions
//! are the platform's microsteps on both sides of the trait; a driver whose controller counts in
//! other units (GRBL's mm and degrees) converts inside.
//!
//! A tick is two calls, so a host driving two controllers puts both frames on their wires before
//! it reads either answer: [`Driver::send_tick`] writes without waiting for an answer, and
//! [`Driver::finish_tick`] collects what came back within the tick.
//!
//! Drivers: [`NativeDriver`] (this project's protocol, `docs/protocol.md`); GRBL 1.1 follows.

use std::time::Duration;

use crate::axis::Axis;
use crate::controller::{Controller, ControllerError, LinkState};
use crate::protocol::{AxisMove, AxisSlot, Feedback, Identity, PROTOCOL_VERSION};
use crate::transport::{Transport, TransportError};

/// Which driver a controller runs (`[controllers.X] driver = "..."` in the platform config).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum DriverKind {
    /// This project's protocol (`docs/protocol.md`).
    #[default]
    Native,
    /// GRBL 1.1 (G-code jog segments, `?` status reports).
    Grbl,
}

impl DriverKind {
    /// The name used in configs and logs: `native` or `grbl`.
    pub fn name(self) -> &'static str {
        match self {
            DriverKind::Native => "native",
            DriverKind::Grbl => "grbl",
        }
    }

    /// Whether the daemon can home an axis through this driver with the protocol's `HM` (a GRBL
    /// board runs its own cycle instead, `$H`: `home = "grbl"`, [`Driver::home`]).
    pub fn homes_with_hm(self) -> bool {
        match self {
            DriverKind::Native => true,
            DriverKind::Grbl => false,
        }
    }
}

/// What one tick's exchange brought back.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TickReply {
    /// Fresh positions and status (native: the ack of this tick's frame, or of the previous
    /// tick's when [pipelined](NativeDriver::pipelined); GRBL: the latest status report,
    /// converted to microsteps).
    Feedback(Feedback),
    /// The controller did not answer this tick's frame after all retries; the next frame
    /// carries absolute targets, so the run may go on with the last feedback. A run of these
    /// becomes [`DriverError`] from the driver itself.
    Missed {
        /// Attempts made.
        attempts: u32,
    },
    /// Nothing new this tick, and nothing was expected (a driver that polls status at its own
    /// rate between ticks).
    Pending,
}

/// Counters a driver keeps, for the run summary.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct DriverStats {
    /// Retransmitted frames.
    pub retransmits: u64,
    /// Frames or segments sent.
    pub frames_sent: u64,
    /// The controller's execution lag behind the streamed motion, s, where the driver
    /// measures one (GRBL).
    pub lag_s: Option<f64>,
}

/// One status report a controller sent because it was polled (GRBL's `?`), with what the
/// driver derived from it: the daemon logs each one (`/controller/a/status`). Positions in the
/// controller's units (GRBL: mm on a linear axis, degrees on an angular one), per slot.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ControllerReport {
    /// The driver that made it.
    pub driver: DriverKind,
    /// Reports parsed on this link so far, this one included (a gap in the log's sequence is a
    /// report superseded within one tick).
    pub n: u64,
    /// Clock time the report describes (when its poll was sent), s, on the run's clock.
    pub t_s: f64,
    /// The controller's state as it names it (`Idle`, `Jog`, `Hold`, `Alarm`, ...).
    pub state: &'static str,
    /// Free planner blocks, if reported.
    pub planner_blocks_free: Option<u16>,
    /// Free bytes of the controller's receive buffer, if reported.
    pub rx_bytes_free: Option<u16>,
    /// Bytes sent and not yet answered when the report was read.
    pub in_flight_bytes: u32,
    /// The controller's feed, units/min, if reported.
    pub feed_per_min: Option<f64>,
    /// The unit of each slot's positions: `mm` or `deg`.
    pub units: [&'static str; 2],
    /// Machine position (GRBL `MPos`), mm or deg.
    pub machine_position: [f64; 2],
    /// Platform position (machine position minus the work offset), mm or deg.
    pub position: [f64; 2],
    /// Target at the report's time minus `position`, mm or deg, while streaming.
    pub following_error: Option<[f64; 2]>,
    /// This report's own lag, s, where the stream moved enough to tell.
    pub lag_raw_s: Option<f64>,
    /// The smoothed lag estimate after this report, s.
    pub lag_s: Option<f64>,
    /// Feed scale the lag controller applies after this report (1 = as planned).
    pub feed_scale: f64,
    /// The link's counters so far.
    pub counts: ReportCounts,
}

/// A polled controller's link counters so far, as each of its status reports carries them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ReportCounts {
    /// Reports that did not parse on this link so far.
    pub reports_unparsed: u64,
    /// `error:N` answers on this link so far, but for those held in dry restarts.
    pub errors: u64,
    /// Segments left out so far because the receive buffer was full.
    pub segments_skipped: u64,
    /// Dry restarts so far: GRBL ran its queued jog as a cycle (`error:8`) and the stream
    /// was held until it was idle again.
    pub dry_restarts: u64,
}

/// Why a driver call failed. Every variant ends a run as a controller fault (exit 3).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum DriverError {
    /// The native protocol's client failed (no reply, link fault, device error, disconnect).
    #[error(transparent)]
    Native(#[from] ControllerError),
    /// The byte link failed.
    #[error(transparent)]
    Transport(#[from] TransportError),
    /// The controller is not the one the config describes (version, wiring, settings); the
    /// text says what was seen and what fixes it.
    #[error("{0}")]
    Refused(String),
    /// The controller reported a fault in its own words (an alarm, a numbered error); the text
    /// names it with its meaning.
    #[error("{0}")]
    Controller(String),
    /// The controller stopped answering or following within the stated bound.
    #[error("{0}")]
    Dead(String),
}

/// One controller with two axes, whatever its protocol.
pub trait Driver {
    /// Which driver this is, for the log.
    fn kind(&self) -> DriverKind;

    /// Identifies the controller, checks that it is the one that drives `axes` (slot 1, slot 2)
    /// and that its version and settings fit them, configures what is configured at every start,
    /// enables the drivers, and returns the positions it reports, microsteps.
    fn connect(&mut self, axes: [&Axis; 2]) -> Result<Feedback, DriverError>;

    /// Puts this tick's targets on the wire without waiting for an answer.
    fn send_tick(&mut self, moves: [AxisMove; 2]) -> Result<(), DriverError>;

    /// Collects the answer to the last [`send_tick`](Self::send_tick), waiting at most within
    /// the tick.
    fn finish_tick(&mut self) -> Result<TickReply, DriverError>;

    /// Positions and status now, waiting for the answer.
    fn query(&mut self) -> Result<Feedback, DriverError>;

    /// Decelerating stop where the axes are; the drivers stay enabled.
    fn stop(&mut self) -> Result<(), DriverError>;

    /// Emergency stop: the controller stops at once and latches. Must be tried even after the
    /// link has faulted (a controller that stopped answering may still hear it); `Ok` means the
    /// controller confirmed it.
    fn estop(&mut self) -> Result<(), DriverError>;

    /// Disables (de-energises) the axes' drivers.
    fn disable(&mut self) -> Result<(), DriverError>;

    /// Starts homing the axis in `slot` toward its lower limit switch at `rate_usteps_per_s`
    /// (`HM`); progress shows in [`Driver::query`]'s status (`HOMING`, then `HOMED`). A driver
    /// whose controller cannot home refuses.
    fn home(&mut self, slot: AxisSlot, rate_usteps_per_s: u32) -> Result<(), DriverError> {
        let _ = rate_usteps_per_s;
        Err(DriverError::Refused(format!(
            "the {} driver cannot home axis {}",
            self.kind().name(),
            slot.number()
        )))
    }

    /// Counters so far.
    fn stats(&self) -> DriverStats;

    /// The status report that arrived since the last call, if any (drivers that poll their
    /// controller: GRBL); the native driver's feedback is its ack, so it has none.
    fn take_report(&mut self) -> Option<ControllerReport> {
        None
    }
}

/// The native protocol's driver: a [`Controller`] client, unchanged on the wire.
#[derive(Debug)]
pub struct NativeDriver<T: Transport> {
    controller: Controller<T>,
    sent: Option<crate::controller::PendingCall>,
    expected_name: Option<String>,
    /// Read each tick's answer at the next tick's [`Driver::send_tick`] ([`NativeDriver::pipelined`]).
    pipelined: bool,
    /// Pipelined: the answer to the frame before the last, read by the last `send_tick`.
    previous: TickReply,
}

impl<T: Transport> NativeDriver<T> {
    /// A driver over the client `controller`.
    pub fn new(controller: Controller<T>) -> Self {
        Self {
            controller,
            sent: None,
            expected_name: None,
            pipelined: false,
            previous: TickReply::Pending,
        }
    }

    /// Pipelined ticks: [`Driver::send_tick`] first reads the answer to the previous tick's
    /// frame (which has had the whole tick to arrive, so it normally waits in the port's
    /// buffer), then sends the new frame; [`Driver::finish_tick`] returns that answer without
    /// waiting. The tick then never waits on the round trip, at the price of feedback one
    /// tick older (the answer to frame n-1 reports where the axes were when it arrived, about
    /// the target of frame n-2) and a limit switch seen a tick later. An answer not there yet is
    /// waited for up to one reply timeout before it is retransmitted
    /// ([`Controller::finish_move_late`]); a missing one is retransmitted, counted and turned
    /// into a fault as in the unpipelined exchange. Every
    /// other call drops the frame in flight (its late answer is discarded as stale).
    pub fn pipelined(mut self, on: bool) -> Self {
        self.pipelined = on;
        self
    }

    /// The answer to the frame in flight, waiting for it and retransmitting as configured;
    /// [`TickReply::Pending`] when none is in flight.
    fn collect(&mut self) -> Result<TickReply, DriverError> {
        let Some(sent) = self.sent.take() else {
            return Ok(TickReply::Pending);
        };
        let answer = if self.pipelined {
            self.controller.finish_move_late(&sent)
        } else {
            self.controller.finish_move(&sent)
        };
        match answer {
            Ok(fb) => Ok(TickReply::Feedback(fb)),
            Err(ControllerError::NoReply { attempts }) => Ok(TickReply::Missed { attempts }),
            Err(e) => Err(e.into()),
        }
    }

    /// Forgets the frame in flight before a call that is not a tick: the controller numbers
    /// its answers, so the late answer is read and discarded as stale.
    fn drop_in_flight(&mut self) {
        self.sent = None;
        self.previous = TickReply::Pending;
    }

    /// Refuse a controller whose `ID` reports another name than `name` (ports swapped, the
    /// wrong board on the port).
    pub fn expecting_name(mut self, name: Option<String>) -> Self {
        self.expected_name = name;
        self
    }

    /// The client, for counters and tests.
    pub fn controller(&self) -> &Controller<T> {
        &self.controller
    }

    /// The client, mutably.
    pub fn controller_mut(&mut self) -> &mut Controller<T> {
        &mut self.controller
    }

    /// The identity the controller reported, checked against the axes it must drive and the
    /// name expected on this port.
    fn check_identity(&self, id: &Identity) -> Result<(), DriverError> {
        if let Some(want) = &self.expected_name
            && id.name() != want
        {
            return Err(DriverError::Refused(format!(
                "identifies as {}, the config expects {want} on this port: check the wiring",
                id.name()
            )));
        }
        if id.protocol_version != PROTOCOL_VERSION {
            return Err(DriverError::Refused(format!(
                "controller {} speaks protocol version {}, this daemon speaks {}",
                id.name(),
                id.protocol_version,
                PROTOCOL_VERSION
            )));
        }
        if id.axes != 2 {
            return Err(DriverError::Refused(format!(
                "controller {} reports {} axes, a platform controller drives 2",
                id.name(),
                id.axes
            )));
        }
        Ok(())
    }
}

impl<T: Transport> Driver for NativeDriver<T> {
    fn kind(&self) -> DriverKind {
        DriverKind::Native
    }

    fn connect(&mut self, axes: [&Axis; 2]) -> Result<Feedback, DriverError> {
        self.drop_in_flight();
        let id = self.controller.identify()?;
        self.check_identity(&id)?;
        for slot in AxisSlot::BOTH {
            self.controller.configure_from(slot, axes[slot.index()])?;
        }
        self.controller.enable(true)?;
        Ok(self.controller.query()?)
    }

    fn send_tick(&mut self, moves: [AxisMove; 2]) -> Result<(), DriverError> {
        if self.pipelined {
            self.previous = self.collect()?;
        }
        self.sent = Some(self.controller.send_move(moves)?);
        Ok(())
    }

    fn finish_tick(&mut self) -> Result<TickReply, DriverError> {
        if self.pipelined {
            return Ok(std::mem::replace(&mut self.previous, TickReply::Pending));
        }
        self.collect()
    }

    fn query(&mut self) -> Result<Feedback, DriverError> {
        self.drop_in_flight();
        Ok(self.controller.query()?)
    }

    fn stop(&mut self) -> Result<(), DriverError> {
        self.drop_in_flight();
        Ok(self.controller.stop()?)
    }

    fn estop(&mut self) -> Result<(), DriverError> {
        self.drop_in_flight();
        // A faulted link refuses calls; an emergency stop must still go out.
        if self.controller.state() == LinkState::Faulted {
            self.controller.clear_fault();
        }
        Ok(self.controller.estop()?)
    }

    fn disable(&mut self) -> Result<(), DriverError> {
        self.drop_in_flight();
        Ok(self.controller.enable(false)?)
    }

    fn home(&mut self, slot: AxisSlot, rate_usteps_per_s: u32) -> Result<(), DriverError> {
        self.drop_in_flight();
        Ok(self.controller.home(slot, rate_usteps_per_s)?)
    }

    fn stats(&self) -> DriverStats {
        let s = self.controller.stats();
        DriverStats {
            retransmits: s.retransmits,
            frames_sent: s.lines_sent,
            lag_s: None,
        }
    }
}

/// How long [`estop_until_confirmed`] keeps trying by default: longer than the 2 s freezes a
/// loaded machine or a stalled USB adapter shows, short enough that an operator sees the fault.
pub const ESTOP_CONFIRM_WITHIN: Duration = Duration::from_secs(3);

/// Sends an emergency stop to `driver` again and again until it is confirmed or `within` has
/// passed in wall time (a frozen controller that comes back must hear it, whatever clock the run
/// is on); returns the last error when none was confirmed.
pub fn estop_until_confirmed(driver: &mut dyn Driver, within: Duration) -> Result<(), DriverError> {
    let until = std::time::Instant::now() + within;
    loop {
        match driver.estop() {
            Ok(()) => return Ok(()),
            Err(e) => {
                if std::time::Instant::now() >= until {
                    return Err(e);
                }
                std::thread::sleep(Duration::from_millis(20));
            }
        }
    }
}

impl<D: Driver + ?Sized> Driver for Box<D> {
    fn kind(&self) -> DriverKind {
        (**self).kind()
    }
    fn connect(&mut self, axes: [&Axis; 2]) -> Result<Feedback, DriverError> {
        (**self).connect(axes)
    }
    fn send_tick(&mut self, moves: [AxisMove; 2]) -> Result<(), DriverError> {
        (**self).send_tick(moves)
    }
    fn finish_tick(&mut self) -> Result<TickReply, DriverError> {
        (**self).finish_tick()
    }
    fn query(&mut self) -> Result<Feedback, DriverError> {
        (**self).query()
    }
    fn stop(&mut self) -> Result<(), DriverError> {
        (**self).stop()
    }
    fn estop(&mut self) -> Result<(), DriverError> {
        (**self).estop()
    }
    fn disable(&mut self) -> Result<(), DriverError> {
        (**self).disable()
    }
    fn home(&mut self, slot: AxisSlot, rate_usteps_per_s: u32) -> Result<(), DriverError> {
        (**self).home(slot, rate_usteps_per_s)
    }
    fn stats(&self) -> DriverStats {
        (**self).stats()
    }
    fn take_report(&mut self) -> Option<ControllerReport> {
        (**self).take_report()
    }
}
