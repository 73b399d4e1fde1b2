//! The host side of the protocol: [`Controller`], a client of one two-axis controller over a
//! [`Transport`], with retransmission within the call and fault detection.
//!
//! Every call sends one command with a fresh sequence number and waits for the reply that echoes
//! it. A missing reply (no line within [`LinkConfig::reply_timeout`]), a corrupt reply (bad CRC,
//! garbage) or an `ER 01` (the controller saw a corrupt command) triggers a retransmission of the
//! same line with the same sequence number, up to [`LinkConfig::retries`] times; all commands are
//! idempotent, so a duplicate is harmless. Replies with another sequence number (late replies to
//! an earlier attempt) are counted and discarded. A call that exhausts its retries fails with
//! [`ControllerError::NoReply`]; [`LinkConfig::fault_after`] such calls in a row put the link in
//! the fault state ([`ControllerError::Fault`]) until [`Controller::clear_fault`]. A disconnect
//! ([`crate::transport::TransportError::Disconnected`]) is reported at once and is permanent.
//!
//! Time comes from an injected [`Clock`] ([`Controller::with_clock`]): reply timeouts are
//! measured on it, and a wait that ends empty on a simulated clock moves that clock to the
//! timeout (a silent peer costs its timeout in simulated time as it would on a real line; see
//! [`Clock::peer_wait`]).

use std::sync::Arc;
use std::time::Duration;

use crate::clock::{Clock, SharedClock, SystemClock};

use crate::axis::Axis;
use crate::protocol::{
    Assembled, AxisMove, AxisSlot, Command, DecodeError, ErrorCode, Feedback, Identity,
    LineAssembler, MAX_LINE, Reply, WireTravel, decode_reply, encode_command,
};
use crate::transport::{Transport, TransportError};

/// How long a controller may take to start its answer (docs/protocol.md, section 6).
pub const ANSWER_ALLOWANCE: Duration = Duration::from_millis(2);

/// Timing of the link.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LinkConfig {
    /// How long to wait for the reply to one attempt; at least
    /// [`LinkConfig::min_reply_timeout`] for the link's baud rate.
    pub reply_timeout: Duration,
    /// Retransmissions per call after the first attempt.
    pub retries: u32,
    /// Consecutive failed calls that make a fault.
    pub fault_after: u32,
}

impl Default for LinkConfig {
    /// 20 ms per attempt, 2 retries, fault after 3 failed calls in a row.
    fn default() -> Self {
        Self {
            reply_timeout: Duration::from_millis(20),
            retries: 2,
            fault_after: 3,
        }
    }
}

impl LinkConfig {
    /// The shortest sensible `reply_timeout` for an exchange of `bytes` at `baud`: the time to
    /// send the command and receive the reply (`bytes.total() * 10 / baud`) plus the
    /// controller's 2 ms answer allowance (docs/protocol.md, section 6). At 9600 baud a paper
    /// move-to exchange (67 bytes) needs 72 ms, more than the 20 ms default.
    pub fn min_reply_timeout(baud: u32, bytes: crate::bandwidth::TickBytes) -> Duration {
        Self::min_reply_timeout_with(baud, bytes, ANSWER_ALLOWANCE)
    }

    /// [`LinkConfig::min_reply_timeout`] for a controller that promises to answer within
    /// `answer` (a faster one than the protocol requires, for high tick rates).
    pub fn min_reply_timeout_with(
        baud: u32,
        bytes: crate::bandwidth::TickBytes,
        answer: Duration,
    ) -> Duration {
        crate::bandwidth::wire_time(baud, bytes.total()) + answer
    }

    /// Timing for one call per tick of `tick_period`: the attempts share the tick, so
    /// `reply_timeout = tick_period / (retries + 1)`; check it against
    /// [`LinkConfig::min_reply_timeout`].
    pub fn for_tick(tick_period: Duration, retries: u32, fault_after: u32) -> Self {
        Self {
            reply_timeout: tick_period / (retries + 1),
            retries,
            fault_after,
        }
    }
}

/// Counters of the link since construction.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LinkStats {
    /// Calls made (commands with a fresh sequence number).
    pub calls: u64,
    /// Lines sent, retransmissions included.
    pub lines_sent: u64,
    /// Retransmissions.
    pub retransmits: u64,
    /// Attempts that timed out.
    pub timeouts: u64,
    /// Replies rejected as corrupt (CRC, framing, garbage) or `ER 01`.
    pub corrupt_replies: u64,
    /// Replies with another sequence number, discarded.
    pub stale_replies: u64,
    /// Numbered errors received.
    pub device_errors: u64,
    /// Calls that exhausted their retries.
    pub failed_calls: u64,
    /// Current run of failed calls.
    pub consecutive_failed_calls: u32,
}

/// State of the link.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LinkState {
    /// Working.
    Up,
    /// Too many failed calls in a row; cleared by [`Controller::clear_fault`].
    Faulted,
    /// The transport reported a disconnect.
    Disconnected,
}

/// Errors of a controller call.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ControllerError {
    /// The port is gone (unplugged, peer closed).
    #[error("controller disconnected: {detail}")]
    Disconnected {
        /// What the OS said.
        detail: String,
    },
    /// No valid reply after all attempts of this call.
    #[error("no valid reply after {attempts} attempts")]
    NoReply {
        /// Attempts made.
        attempts: u32,
    },
    /// The link is in the fault state after a run of failed calls.
    #[error("controller link fault after {consecutive_failed_calls} failed calls in a row")]
    Fault {
        /// Length of the run.
        consecutive_failed_calls: u32,
    },
    /// The controller answered with a numbered error.
    #[error("controller error {code:?} (ER {number:02}) on axis {axis}")]
    Device {
        /// The error.
        code: ErrorCode,
        /// Its number.
        number: u8,
        /// Axis 1 or 2, or 0.
        axis: u8,
    },
    /// A valid reply of the wrong kind for the command.
    #[error("unexpected reply {reply:?} to {command}")]
    UnexpectedReply {
        /// The command's mnemonic.
        command: &'static str,
        /// What came back.
        reply: Reply,
    },
    /// A value does not fit the protocol (e.g. a position beyond i32).
    #[error("value out of protocol range: {what} = {value}")]
    OutOfRange {
        /// Which value.
        what: &'static str,
        /// The value.
        value: i64,
    },
    /// Another transport error.
    #[error(transparent)]
    Transport(TransportError),
}

/// A client of one two-axis controller.
pub struct Controller<T: Transport> {
    transport: T,
    config: LinkConfig,
    clock: SharedClock,
    seq: u8,
    asm: LineAssembler,
    stats: LinkStats,
    state: LinkState,
}

impl<T: Transport + std::fmt::Debug> std::fmt::Debug for Controller<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Controller")
            .field("transport", &self.transport)
            .field("config", &self.config)
            .field("simulated_time", &self.clock.is_simulated())
            .field("seq", &self.seq)
            .field("stats", &self.stats)
            .field("state", &self.state)
            .finish()
    }
}

enum Attempt {
    Done(Reply),
    Retry,
}

/// A command sent by [`Controller::send_move`] whose reply has not been read yet. Holds the
/// encoded line for retransmission; no heap.
#[derive(Debug, Clone, Copy)]
pub struct PendingCall {
    line: [u8; MAX_LINE],
    len: usize,
    /// On the controller's clock.
    sent_at: Duration,
    sent: bool,
}

impl<T: Transport> Controller<T> {
    /// A client on `transport` with `config` timing, timed on the machine's monotonic clock.
    pub fn new(transport: T, config: LinkConfig) -> Self {
        Self::with_clock(transport, config, Arc::new(SystemClock::start()))
    }

    /// A client on `transport` with `config` timing, timed on `clock` (the run's clock: real,
    /// or simulated under `--fast` and in tests).
    pub fn with_clock(transport: T, config: LinkConfig, clock: SharedClock) -> Self {
        Self {
            transport,
            config,
            clock,
            seq: 0,
            asm: LineAssembler::new(),
            stats: LinkStats::default(),
            state: LinkState::Up,
        }
    }

    /// Link counters.
    pub fn stats(&self) -> &LinkStats {
        &self.stats
    }

    /// Link state.
    pub fn state(&self) -> LinkState {
        self.state
    }

    /// The timing in use.
    pub fn config(&self) -> &LinkConfig {
        &self.config
    }

    /// Changes the timing.
    pub fn set_config(&mut self, config: LinkConfig) {
        self.config = config;
    }

    /// The transport.
    pub fn transport_mut(&mut self) -> &mut T {
        &mut self.transport
    }

    /// Leaves the fault state (not a disconnect) and resets the failure run.
    pub fn clear_fault(&mut self) {
        if self.state == LinkState::Faulted {
            self.state = LinkState::Up;
        }
        self.stats.consecutive_failed_calls = 0;
        self.asm.clear();
    }

    /// `ID`: the controller's identity.
    pub fn identify(&mut self) -> Result<Identity, ControllerError> {
        match self.call(&Command::Identify)? {
            Reply::Identity(id) => Ok(id),
            reply => Err(ControllerError::UnexpectedReply {
                command: "ID",
                reply,
            }),
        }
    }

    /// `CF`: configures one axis's soft travel and rate limit.
    pub fn configure_axis(
        &mut self,
        axis: AxisSlot,
        travel: WireTravel,
        max_rate_usteps_per_s: u32,
    ) -> Result<(), ControllerError> {
        self.expect_ok(
            &Command::ConfigureAxis {
                axis,
                travel,
                max_rate_usteps_per_s,
            },
            "CF",
        )
    }

    /// `CF` from an axis definition: its travel (continuous or not) and speed limit.
    pub fn configure_from(&mut self, slot: AxisSlot, axis: &Axis) -> Result<(), ControllerError> {
        let travel = match (axis.travel_min_usteps(), axis.travel_max_usteps()) {
            (Some(lo), Some(hi)) => WireTravel::Limited {
                min_usteps: to_i32("travel min", lo)?,
                max_usteps: to_i32("travel max", hi)?,
            },
            _ => WireTravel::Continuous,
        };
        self.configure_axis(slot, travel, axis.max_rate_usteps_per_s())
    }

    /// `MV`: both axes' absolute targets and rates for this tick; returns the positions and
    /// status the controller had when the frame arrived (before the new targets took effect).
    pub fn move_to(&mut self, moves: [AxisMove; 2]) -> Result<Feedback, ControllerError> {
        self.expect_position(&Command::MoveTo(moves), "MV")
    }

    /// `MV` from planner outputs (positions as i64, checked to fit i32).
    pub fn move_to_usteps(
        &mut self,
        targets_usteps: [i64; 2],
        rates_usteps_per_s: [u32; 2],
    ) -> Result<Feedback, ControllerError> {
        let mut moves = [AxisMove::default(); 2];
        for i in 0..2 {
            moves[i] = AxisMove {
                target_usteps: to_i32("target", targets_usteps[i])?,
                rate_usteps_per_s: rates_usteps_per_s[i],
            };
        }
        self.move_to(moves)
    }

    /// `QP`: positions and status.
    pub fn query(&mut self) -> Result<Feedback, ControllerError> {
        self.expect_position(&Command::Query, "QP")
    }

    /// `ST`: stop both axes where they are.
    pub fn stop(&mut self) -> Result<(), ControllerError> {
        self.expect_ok(&Command::Stop, "ST")
    }

    /// `ES`: emergency stop (latched until [`Controller::enable`]`(true)`).
    pub fn estop(&mut self) -> Result<(), ControllerError> {
        self.expect_ok(&Command::EmergencyStop, "ES")
    }

    /// `HM`: start homing `axis` toward its lower switch at `rate_usteps_per_s`; poll
    /// [`Controller::query`] for [`crate::protocol::AxisStatus::HOMED`].
    pub fn home(&mut self, axis: AxisSlot, rate_usteps_per_s: u32) -> Result<(), ControllerError> {
        self.expect_ok(
            &Command::Home {
                axis,
                rate_usteps_per_s,
            },
            "HM",
        )
    }

    /// `EN`: enable or disable both drivers.
    pub fn enable(&mut self, on: bool) -> Result<(), ControllerError> {
        self.expect_ok(&Command::Enable(on), "EN")
    }

    fn expect_ok(&mut self, cmd: &Command, name: &'static str) -> Result<(), ControllerError> {
        match self.call(cmd)? {
            Reply::Ok => Ok(()),
            reply => Err(ControllerError::UnexpectedReply {
                command: name,
                reply,
            }),
        }
    }

    fn expect_position(
        &mut self,
        cmd: &Command,
        name: &'static str,
    ) -> Result<Feedback, ControllerError> {
        match self.call(cmd)? {
            Reply::Position(fb) => Ok(fb),
            reply => Err(ControllerError::UnexpectedReply {
                command: name,
                reply,
            }),
        }
    }

    /// Sends `cmd` and returns its reply, retransmitting within the call (module docs).
    pub fn call(&mut self, cmd: &Command) -> Result<Reply, ControllerError> {
        let pending = self.begin(cmd)?;
        self.finish(&pending)
    }

    /// Sends an `MV` frame without waiting for its reply, so that a host driving several
    /// controllers can put every frame on its wire before reading any reply (the replies wait in
    /// the ports' buffers). Finish it with [`finish_move`](Self::finish_move); retransmissions
    /// happen there. No heap allocation.
    pub fn send_move(&mut self, moves: [AxisMove; 2]) -> Result<PendingCall, ControllerError> {
        self.begin(&Command::MoveTo(moves))
    }

    /// Waits for the reply to a frame sent by [`send_move`](Self::send_move), retransmitting a
    /// missing or corrupt one as [`call`](Self::call) does; the reply timeout counts from the
    /// first send.
    pub fn finish_move(&mut self, pending: &PendingCall) -> Result<Feedback, ControllerError> {
        match self.finish(pending)? {
            Reply::Position(fb) => Ok(fb),
            reply => Err(ControllerError::UnexpectedReply {
                command: "MV",
                reply,
            }),
        }
    }

    /// [`finish_move`](Self::finish_move) for an answer read a tick after its frame (the
    /// pipelined exchange): where the frame's reply timeout has passed, the first attempt still
    /// waits one reply timeout from now before it retransmits, so an answer that is merely late
    /// (the controller, its line or this machine busy) is taken rather than retransmitted; a
    /// failed call then costs the tick its attempts' reply timeouts, as an unpipelined one does.
    pub fn finish_move_late(&mut self, pending: &PendingCall) -> Result<Feedback, ControllerError> {
        let deadline = (pending.sent_at + self.config.reply_timeout)
            .max(self.clock.now() + self.config.reply_timeout);
        match self.finish_by(pending, deadline)? {
            Reply::Position(fb) => Ok(fb),
            reply => Err(ControllerError::UnexpectedReply {
                command: "MV",
                reply,
            }),
        }
    }

    /// Checks the link, numbers and encodes `cmd`, and sends it once.
    fn begin(&mut self, cmd: &Command) -> Result<PendingCall, ControllerError> {
        match self.state {
            LinkState::Up => {}
            LinkState::Faulted => {
                return Err(ControllerError::Fault {
                    consecutive_failed_calls: self.stats.consecutive_failed_calls,
                });
            }
            LinkState::Disconnected => {
                return Err(ControllerError::Disconnected {
                    detail: "link already disconnected".into(),
                });
            }
        }
        self.seq = self.seq.wrapping_add(1);
        self.stats.calls += 1;
        let mut line = [0u8; MAX_LINE];
        let len =
            encode_command(self.seq, cmd, &mut line).map_err(|_| ControllerError::OutOfRange {
                what: "line length",
                value: MAX_LINE as i64,
            })?;
        let sent = self.send_line(&line[..len])?;
        Ok(PendingCall {
            line,
            len,
            sent_at: self.clock.now(),
            sent,
        })
    }

    /// Waits for the reply to `pending` and retransmits as configured; keeps the counters.
    fn finish(&mut self, pending: &PendingCall) -> Result<Reply, ControllerError> {
        self.finish_by(pending, pending.sent_at + self.config.reply_timeout)
    }

    /// [`Controller::finish`] with the first attempt's wait ending at `first_deadline`.
    fn finish_by(
        &mut self,
        pending: &PendingCall,
        first_deadline: Duration,
    ) -> Result<Reply, ControllerError> {
        let attempts = 1 + self.config.retries;
        for attempt in 0..attempts {
            let outcome = if attempt == 0 {
                if pending.sent {
                    self.await_reply(first_deadline)?
                } else {
                    Attempt::Retry
                }
            } else {
                self.stats.retransmits += 1;
                self.attempt(&pending.line[..pending.len])?
            };
            if let Attempt::Done(reply) = outcome {
                self.stats.consecutive_failed_calls = 0;
                if let Reply::Error { code, axis } = reply {
                    self.stats.device_errors += 1;
                    return Err(ControllerError::Device {
                        code,
                        number: code.number(),
                        axis,
                    });
                }
                return Ok(reply);
            }
        }
        self.stats.failed_calls += 1;
        self.stats.consecutive_failed_calls += 1;
        if self.stats.consecutive_failed_calls >= self.config.fault_after {
            self.state = LinkState::Faulted;
            return Err(ControllerError::Fault {
                consecutive_failed_calls: self.stats.consecutive_failed_calls,
            });
        }
        Err(ControllerError::NoReply { attempts })
    }

    fn disconnected(&mut self, detail: String) -> ControllerError {
        self.state = LinkState::Disconnected;
        ControllerError::Disconnected { detail }
    }

    /// One send and its wait.
    fn attempt(&mut self, line: &[u8]) -> Result<Attempt, ControllerError> {
        if !self.send_line(line)? {
            return Ok(Attempt::Retry);
        }
        self.await_reply(self.clock.now() + self.config.reply_timeout)
    }

    /// Sends one line; Ok(false) if the write timed out (counted).
    fn send_line(&mut self, line: &[u8]) -> Result<bool, ControllerError> {
        self.stats.lines_sent += 1;
        match self.transport.send(line) {
            Ok(()) => Ok(true),
            Err(TransportError::TimedOut) => {
                self.stats.timeouts += 1;
                Ok(false)
            }
            Err(TransportError::Disconnected { detail }) => Err(self.disconnected(detail)),
            Err(e) => Err(ControllerError::Transport(e)),
        }
    }

    /// Reads until the reply to the current sequence number, a corrupt reply, or `deadline`.
    /// It reads at least once even when the deadline has passed: a reply that arrived while the
    /// host waited on another controller is in the port's buffer and counts.
    fn await_reply(&mut self, deadline: Duration) -> Result<Attempt, ControllerError> {
        let mut buf = [0u8; 128];
        let mut first = true;
        loop {
            if self.clock.now() >= deadline && !first {
                self.stats.timeouts += 1;
                return Ok(Attempt::Retry);
            }
            let wait = self.clock.peer_wait(deadline).max(Duration::from_micros(1));
            first = false;
            let n = match self.transport.recv(&mut buf, wait) {
                Ok(n) => n,
                Err(TransportError::TimedOut) => {
                    // On a simulated clock nothing moved time while the read waited: the peer
                    // stayed silent for the clock's patience, so it is silent until the deadline.
                    if self.clock.is_simulated() {
                        self.clock.sleep_until(deadline);
                    }
                    continue;
                }
                Err(TransportError::Disconnected { detail }) => {
                    return Err(self.disconnected(detail));
                }
                Err(e) => return Err(ControllerError::Transport(e)),
            };
            let mut outcome = None;
            for &b in &buf[..n] {
                let decoded = match self.asm.push(b) {
                    Assembled::Pending => continue,
                    Assembled::Dropped(e) => Err(e),
                    Assembled::Line(l) => decode_reply(l),
                };
                if outcome.is_some() {
                    // Already have this attempt's answer: a further line in the same read is a
                    // duplicate (the answer to a retransmission) or stale.
                    if decoded.is_ok() {
                        self.stats.stale_replies += 1;
                    }
                    continue;
                }
                match decoded {
                    Ok((Some(s), reply)) if s == self.seq => {
                        if matches!(
                            reply,
                            Reply::Error {
                                code: ErrorCode::Checksum,
                                ..
                            }
                        ) {
                            self.stats.corrupt_replies += 1;
                            outcome = Some(Attempt::Retry);
                        } else {
                            outcome = Some(Attempt::Done(reply));
                        }
                    }
                    Ok((
                        None,
                        Reply::Error {
                            code: ErrorCode::Checksum,
                            ..
                        },
                    )) => {
                        self.stats.corrupt_replies += 1;
                        outcome = Some(Attempt::Retry);
                    }
                    Ok(_) => self.stats.stale_replies += 1,
                    Err(DecodeError::Garbage) | Err(_) => {
                        self.stats.corrupt_replies += 1;
                        outcome = Some(Attempt::Retry);
                    }
                }
            }
            if let Some(o) = outcome {
                return Ok(o);
            }
        }
    }
}

fn to_i32(what: &'static str, v: i64) -> Result<i32, ControllerError> {
    i32::try_from(v).map_err(|_| ControllerError::OutOfRange { what, value: v })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bandwidth::TickBytes;

    #[test]
    fn reply_timeout_covers_the_wire_time() {
        let b = TickBytes {
            command: 37,
            reply: 30,
        };
        // 670 bits at 9600 baud = 69.8 ms, + 2 ms.
        assert_eq!(
            LinkConfig::min_reply_timeout(9600, b),
            Duration::from_micros(69_792 + 2000)
        );
        assert_eq!(
            LinkConfig::for_tick(Duration::from_millis(30), 2, 3).reply_timeout,
            Duration::from_millis(10)
        );
    }

    /// A client on a manual clock against an in-memory virtual controller on the same clock.
    fn on_manual_clock() -> (
        Controller<crate::virtual_controller::InMemoryController>,
        crate::virtual_controller::InMemoryHandle,
        crate::clock::ManualClock,
    ) {
        use crate::virtual_controller::{InMemoryController, VirtualConfig};
        let clock = crate::clock::ManualClock::new();
        let [level, lift, ..] = crate::axis::paper_platform();
        let (level, lift) = (
            level.validate().expect("level"),
            lift.validate().expect("lift"),
        );
        let mut config = VirtualConfig::for_axes("mem", &level, &lift);
        config.clock = Arc::new(clock.clone());
        let (line, handle) = InMemoryController::new(config).expect("controller");
        let link = LinkConfig {
            reply_timeout: Duration::from_millis(10),
            retries: 2,
            fault_after: 2,
        };
        (
            Controller::with_clock(line, link, Arc::new(clock.clone())),
            handle,
            clock,
        )
    }

    #[test]
    fn an_answer_costs_no_simulated_time() {
        let (mut ctl, _, clock) = on_manual_clock();
        assert_eq!(ctl.identify().expect("ID").name(), "mem");
        ctl.query().expect("QP");
        assert_eq!(clock.now(), Duration::ZERO);
        assert_eq!(ctl.stats().timeouts, 0);
    }

    #[test]
    fn a_silent_controller_costs_each_reply_timeout_in_simulated_time() {
        use crate::virtual_controller::Fault;
        let (mut ctl, handle, clock) = on_manual_clock();
        handle.inject(Fault::Stall);
        // Three attempts of 10 ms each, measured on the manual clock, not in wall time.
        assert!(matches!(
            ctl.query(),
            Err(ControllerError::NoReply { attempts: 3 })
        ));
        assert_eq!(clock.now(), Duration::from_millis(30));
        assert_eq!((ctl.stats().timeouts, ctl.stats().retransmits), (3, 2));
        // The second failed call in a row is the fault (fault_after = 2).
        assert!(matches!(ctl.query(), Err(ControllerError::Fault { .. })));
        assert_eq!(clock.now(), Duration::from_millis(60));
        assert_eq!(ctl.state(), LinkState::Faulted);
    }

    #[test]
    fn a_dropped_reply_is_sent_again_after_one_timeout() {
        use crate::virtual_controller::Fault;
        let (mut ctl, handle, clock) = on_manual_clock();
        ctl.identify().expect("ID");
        handle.inject(Fault::DropReplies(1));
        ctl.query().expect("QP after one retransmission");
        assert_eq!(clock.now(), Duration::from_millis(10));
        assert_eq!((ctl.stats().timeouts, ctl.stats().retransmits), (1, 1));
        // A corrupt reply is seen at once: retransmitted without waiting out the timeout.
        handle.inject(Fault::CorruptReplies(1));
        ctl.query().expect("QP after a corrupt reply");
        assert_eq!(clock.now(), Duration::from_millis(10));
        assert_eq!(ctl.stats().corrupt_replies, 1);
        assert_eq!(ctl.stats().retransmits, 2);
    }
}
