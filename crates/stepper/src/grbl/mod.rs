//! The GRBL 1.1 driver (design section 8, issue 11): a [`Driver`] for a GRBL board (an Arduino
//! Uno with a CNC shield) that drives two platform axes.
//!
//! # What goes over the line
//! - **Connect**: soft reset (0x18), wait for the `Grbl 1.1x` banner (another version is
//!   refused), `?` for the state, `$X` only if the state is `Alarm` and
//!   [`GrblConfig::allow_unlock`] says so, `$$` compared with [`expected_settings`] (a mismatch
//!   is refused with the exact `$N=value` lines that fix it; nothing is written), then `G92` to
//!   declare the present position neutral ([`GrblConfig::declare_neutral`], for
//!   `home = "none"`; G92 lives in RAM, never in EEPROM).
//! - **Streaming**: one absolute jog segment `$J=G90 G21 X.. Y.. F..` per
//!   [`GrblConfig::segment_s`] toward the newest target, with the feed that covers the segment
//!   in one segment period, scaled by the lag controller. Character counting keeps the bytes
//!   awaiting `ok` within [`GrblConfig::rx_limit_bytes`] (<= 127 of GRBL's 128); a segment that
//!   does not fit is left out and counted, and the next one goes to the newer target.
//!   [`Driver::send_tick`] never waits for the line.
//! - **Feedback**: `?` at [`GrblConfig::poll_hz`], at most one outstanding; each report's
//!   machine position (`$10=3`: MPos and buffer state) minus GRBL's work offset is converted to
//!   the platform's microsteps. [`Driver::finish_tick`] reads what has arrived and returns
//!   [`TickReply::Feedback`] for a fresh report, else [`TickReply::Pending`].
//! - **Stop**: feed hold `!` then jog cancel 0x85 (GRBL decelerates and flushes its planner);
//!   **emergency stop**: soft reset 0x18, confirmed by the banner.
//!
//! # Why jog segments, not `G1`
//! A jog segment is planned and blended by GRBL's look-ahead exactly like a `G1` move, but jog
//! motion can be cancelled at once with 0x85: GRBL decelerates within its acceleration limit,
//! drops everything queued and returns to `Idle` with its position, its G92 offset and its
//! modal state intact. Stopping a `G1` stream needs a feed hold and then a soft reset to drop
//! the queue, which clears the G92 offset (the platform's position reference), and a reset
//! while moving raises `ALARM:3` (position uncertain). Jogs are also checked against GRBL's
//! soft limits as a refused line (`error:15`) rather than an alarm.
//!
//! # Timing: lead, lag and their control
//! GRBL's planner must always hold enough motion to stop within it (at 16 mm/s and 50 mm/s^2
//! that is 2.56 mm, 0.16 s of motion), or it slows down and falls behind. With one segment per
//! 20 ms tick, 15 planner blocks hold only 0.3 s; the firmware then alternated between starving
//! and a full planner, and on this machine's simulator a full planner with a full receive buffer
//! froze it (shared/peers/grbl/README.md). So the driver sends one segment per
//! [`GrblConfig::segment_s`] (0.1 s: chord error of a 50 mm/s^2 motion at most
//! `a T^2 / 8` = 62 um) and aims to keep [`GrblConfig::lead_s`] (0.5 s, five blocks) queued.
//!
//! The daemon hands over targets planned `lead_s` ahead of the tick ([`GrblDriver::lead_s`]).
//! The driver measures the **lag**, the time from handing a target over to GRBL reaching it:
//! each report's position is matched to the stream of targets (the nearest point of the
//! target polyline, the time nearest the previous estimate where the stream passes one place
//! twice) and the difference of the times is smoothed. The lag is held at `lead_s` by scaling
//! the feeds by `1 + kp e + ki integral(e dt)`, `e = lag - lead_s` (a PI loop: `lag_gain_per_s`,
//! `lag_integral_gain_per_s2`), within +/- `max_feed_correction`: a
//! controller that runs early is slowed down until it holds the lead queued, one that runs late
//! is sped up. The **following error** is the target for the report's time (the one handed over
//! `lead_s` before it) minus the reported position, per axis.
//!
//! Faults ([`DriverError`], each ends a run with exit 3): `ALARM:N` or `error:N`
//! ([`DriverError::Controller`], named with its meaning from [`codes`]), no status report
//! within [`GrblConfig::dead_after_s`], a lag beyond [`GrblConfig::max_lag_s`], a position
//! frozen for [`GrblConfig::stall_s`] while the targets move ([`DriverError::Dead`]), motion
//! GRBL accepted and did not make (queued jogs dropped, [`DROPPED_BLOCKS`]; at rest away from
//! the last accepted target, [`DROPPED_SHORT_USTEPS`]), a banner in mid-run (the board reset
//! itself). Not a fault: `error:8` to a jog segment, where GRBL's
//! planner ran dry as the segment arrived and it runs its queue as a cycle; the stream is held
//! until GRBL is idle again (a dry restart, bounded by [`GrblTimeouts::stop_timeout_s`]); and one
//! refused jog segment between two answered ones, a line garbled on the way
//! ([`REFUSED_IN_A_ROW_FAULT`]).

pub mod codes;
mod connect;
mod counters;
mod feedback;
mod homing;
mod jog;
mod lag;
mod reader;
pub mod settings;
mod setup;
pub mod status;
mod stop;
pub mod stream;

use std::time::Duration;

pub use counters::GrblCounters;
pub use feedback::GrblStatus;
pub use settings::{
    ExpectedSetting, GrblAxis, GrblHoming, GrblSettings, GrblUnits, SettingMismatch, SettingsError,
    SettingsOptions, compare_settings, expected_settings, grbl_axes, homed_position_usteps,
    parse_setting_line, parse_settings,
};
pub use status::{BufferState, GrblState, StatusParseError, StatusReport, parse_status};
pub use stream::{
    CharCounter, GrblBandwidthError, GrblTraffic, TargetHistory, TimedTarget, check_grbl_bandwidth,
    grbl_traffic, segment_feed_per_min,
};

use crate::axis::Axis;
use crate::clock::SharedClock;
use crate::driver::{ControllerReport, Driver, DriverError, DriverKind, DriverStats, TickReply};
use crate::protocol::{AxisMove, AxisSlot, Feedback};
use crate::transport::Transport;
use connect::Linked;
use feedback::Reports;
use homing::HomingCycle;
use jog::JogStream;
use lag::LagControl;
use reader::{Event, Reader};
use stop::SettleWait;

/// Refused jog segments in a row (no `ok` between) that end a stream as a fault.
///
/// GRBL's line has no checksum, so a byte changed on the way (line noise; on this machine's
/// simulator a data race, docs/controllers.md "Lines garbled by the simulator") turns a jog
/// line into one GRBL refuses: a `$J=` that lost its `$` is G-code in the Jog state
/// (`error:9`), a lost digit a malformed number (`error:2`). A refused jog does not move, and
/// the next segment goes to the newer absolute target, so one is warned and counted in
/// `errors`; a second in a row is a fault, as is any `error:15` (a target outside GRBL's soft
/// limits is the platform's travel set wrong, not noise). A driver that sent bad lines would
/// have every line refused and fault within two segment periods.
pub const REFUSED_IN_A_ROW_FAULT: u32 = 2;

/// Queued jog segments that cannot all run between two status reports: at one segment per
/// [`GrblConfig::segment_s`] (0.1 s) and a feed at most 1.5 times the planned one, three take
/// at least 0.2 s, four reports at 20 Hz. A planner that goes from this many to none between
/// two reports, with GRBL short of the last segment it accepted by more than
/// [`DROPPED_SHORT_USTEPS`], dropped them: GRBL does that only on a jog cancel or a reset, and
/// its position then no longer follows the absolute targets. A fault
/// ([`DriverError::Controller`]), named at once rather than as the growing lag it becomes.
/// Seen on grbl-sim with its clock at real time (CI, 2026-12-15: 4 queued segments gone within
/// 60 ms, GRBL `Idle` 1.8 degrees short, and the lag it left grew to a lag fault 16 s later);
/// docs/controllers.md, "Lines garbled by the simulator".
pub const DROPPED_BLOCKS: u16 = 3;

/// How far short of its last accepted segment GRBL must be for [`DROPPED_BLOCKS`], and for a
/// board at rest off its plan (docs/controllers.md, "Lines garbled by the simulator"),
/// microsteps (the rounding of a target to GRBL's steps is under one).
pub const DROPPED_SHORT_USTEPS: f64 = 10.0;

/// GRBL's serial receive buffer on an Uno, bytes (`Bf:..,128` when it is empty).
const RX_BUFFER_BYTES: u16 = 128;

/// How long after a stop a line counted in flight, with GRBL's receive buffer empty, is taken
/// for one whose answer was lost (a garbled `ok`), s: a line takes 3 ms at 115200 baud.
const LOST_ANSWER_S: f64 = 0.2;

/// Rounds of writing and reading back that `platformd grbl-setup` makes before it gives up
/// ([`GrblDriver::setup`]).
pub const SETUP_ROUNDS: u32 = 3;

/// Soft reset (Ctrl-X): GRBL stops at once and restarts, printing its banner.
pub const SOFT_RESET: u8 = 0x18;
/// Jog cancel: decelerate, drop the queued jog motion, return to `Idle`.
pub const JOG_CANCEL: u8 = 0x85;
/// Feed hold: decelerate to a stop (cancels a jog).
pub const FEED_HOLD: u8 = b'!';
/// Real-time cycle start / resume (leaves a completed feed hold with nothing queued).
pub const CYCLE_START: u8 = b'~';
/// Status report request.
pub const STATUS_QUERY: u8 = b'?';

/// How the driver talks to one GRBL board. Times in seconds, rates in Hz.
#[derive(Debug, Clone, PartialEq)]
pub struct GrblConfig {
    /// GRBL axis letters of the controller's two platform axes, in slot order (default
    /// `['X', 'Y']`; config `axes = { level = "X", lift = "Y" }`).
    pub axis_letters: [char; 2],
    /// Lead time, s: how far ahead of the tick the daemon plans the targets it hands over, and
    /// the lag the driver holds GRBL at (default 0.5 s, about five planner blocks).
    pub lead_s: f64,
    /// Segment period, s: one jog segment per period, whatever the tick (default 0.1 s).
    pub segment_s: f64,
    /// Status poll rate, Hz (default 20).
    pub poll_hz: f64,
    /// Fault when the measured lag exceeds this, s (default 1.5 s).
    pub max_lag_s: f64,
    /// Fault when no status report arrived for this long, s (default 1.0 s).
    pub dead_after_s: f64,
    /// Fault when the reported position has not changed for this long while the targets moved,
    /// s (default 1.0 s; must exceed `lead_s`).
    pub stall_s: f64,
    /// Clear GRBL's alarm lock with `$X` after the connect reset (default false: an alarm
    /// after reset refuses the connect; set it only with homing disabled, `home = "none"`).
    pub allow_unlock: bool,
    /// Expect GRBL's soft limits on (`$20=1`, `$22=1`; only with homed axes). Default false.
    pub soft_limits: bool,
    /// At connect, declare the present position neutral with `G92` (`home = "none"`: the
    /// operator set the axes at neutral). Default true; not done where GRBL homes (`homing`),
    /// whose `$H` is followed by the `G92` of the homed position instead.
    pub declare_neutral: bool,
    /// GRBL's own homing cycle (`home = "grbl"`): `$22`-`$27` expected at connect, the alarm
    /// lock after a reset left for `$H` to clear, and [`Driver::home`] runs `$H`. Default none.
    pub homing: Option<GrblHoming>,
    /// Bytes allowed awaiting `ok` (character counting), at most 127 (default 127).
    pub rx_limit_bytes: usize,
    /// Proportional gain of the lag controller: feed correction per second of lag error
    /// (default 0.8 /s).
    pub lag_gain_per_s: f64,
    /// Integral gain of the lag controller: feed correction per second of lag error and second
    /// of time (default 0.16 /s^2; with the proportional gain a critically damped loop with a
    /// natural frequency of 0.4 rad/s). It removes the steady lag error of a controller whose
    /// clock runs slow or fast.
    pub lag_integral_gain_per_s2: f64,
    /// Largest feed correction, fraction (default 0.5: feeds 0.5 .. 1.5 x; GRBL still caps each
    /// axis at its `$11N` rate).
    pub max_feed_correction: f64,
    /// How long connect, commands, stops and emergency stops wait.
    pub timeouts: GrblTimeouts,
}

/// How long a GRBL link waits for each kind of answer.
#[derive(Debug, Clone, PartialEq)]
pub struct GrblTimeouts {
    /// How long connect waits for the banner, resending the reset every second, s (default 5).
    pub connect_timeout_s: f64,
    /// How long a `$` or G-code command at connect or setup waits for its `ok`, s (default 2).
    pub reply_timeout_s: f64,
    /// How long a stop waits for GRBL to report `Idle`, s (default 5).
    pub stop_timeout_s: f64,
    /// How long one emergency-stop attempt waits for the banner, s (default 0.5).
    pub estop_confirm_s: f64,
}

impl Default for GrblConfig {
    fn default() -> Self {
        Self {
            axis_letters: ['X', 'Y'],
            lead_s: 0.5,
            segment_s: 0.1,
            poll_hz: 20.0,
            max_lag_s: 1.5,
            dead_after_s: 1.0,
            stall_s: 1.0,
            allow_unlock: false,
            soft_limits: false,
            declare_neutral: true,
            homing: None,
            rx_limit_bytes: 127,
            lag_gain_per_s: 0.8,
            lag_integral_gain_per_s2: 0.16,
            max_feed_correction: 0.5,
            timeouts: GrblTimeouts {
                connect_timeout_s: 5.0,
                reply_timeout_s: 2.0,
                stop_timeout_s: 5.0,
                estop_confirm_s: 0.5,
            },
        }
    }
}

/// A GRBL driver setting out of its range (`[controllers.X.grbl]`); the text names the key.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum GrblConfigError {
    /// A time, rate or bound that must be finite and > 0.
    #[error("GRBL {key} must be finite and > 0, got {value}")]
    NotPositive {
        /// The key.
        key: &'static str,
        /// Its value.
        value: f64,
    },
    /// A gain that must be finite and >= 0.
    #[error("GRBL {key} must be finite and >= 0, got {value}")]
    Negative {
        /// The key.
        key: &'static str,
        /// Its value.
        value: f64,
    },
    /// `max_feed_correction` outside 0 .. 0.9.
    #[error("GRBL max_feed_correction must be in 0 .. 0.9, got {0}")]
    FeedCorrection(f64),
    /// The lead does not exceed one segment.
    #[error("GRBL lead_s ({lead_s}) must exceed segment_s ({segment_s})")]
    LeadWithinSegment {
        /// Lead time, s.
        lead_s: f64,
        /// Segment length, s.
        segment_s: f64,
    },
    /// A fault bound within the lead time.
    #[error("GRBL max_lag_s ({max_lag_s}) and stall_s ({stall_s}) must exceed lead_s ({lead_s})")]
    BoundWithinLead {
        /// Lag bound, s.
        max_lag_s: f64,
        /// Stall bound, s.
        stall_s: f64,
        /// Lead time, s.
        lead_s: f64,
    },
    /// The receive-buffer budget outside 40 .. 127 bytes.
    #[error("GRBL rx_limit_bytes must be 40 .. 127, got {0}")]
    RxLimit(usize),
}

impl GrblConfig {
    /// Checks the numbers (all finite and positive, `stall_s > lead_s`, `max_lag_s > lead_s`,
    /// `lead_s > segment_s`); the text names the offending key.
    pub fn validate(&self) -> Result<(), GrblConfigError> {
        let pos = [
            ("lead_s", self.lead_s),
            ("segment_s", self.segment_s),
            ("poll_hz", self.poll_hz),
            ("max_lag_s", self.max_lag_s),
            ("dead_after_s", self.dead_after_s),
            ("stall_s", self.stall_s),
            ("connect_timeout_s", self.timeouts.connect_timeout_s),
            ("reply_timeout_s", self.timeouts.reply_timeout_s),
            ("stop_timeout_s", self.timeouts.stop_timeout_s),
            ("estop_confirm_s", self.timeouts.estop_confirm_s),
        ];
        for (k, v) in pos {
            if !(v.is_finite() && v > 0.0) {
                return Err(GrblConfigError::NotPositive { key: k, value: v });
            }
        }
        for (k, v) in [
            ("lag_gain_per_s", self.lag_gain_per_s),
            ("lag_integral_gain_per_s2", self.lag_integral_gain_per_s2),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(GrblConfigError::Negative { key: k, value: v });
            }
        }
        if !(0.0..0.9).contains(&self.max_feed_correction) {
            return Err(GrblConfigError::FeedCorrection(self.max_feed_correction));
        }
        if self.lead_s <= self.segment_s {
            return Err(GrblConfigError::LeadWithinSegment {
                lead_s: self.lead_s,
                segment_s: self.segment_s,
            });
        }
        if self.max_lag_s <= self.lead_s || self.stall_s <= self.lead_s {
            return Err(GrblConfigError::BoundWithinLead {
                max_lag_s: self.max_lag_s,
                stall_s: self.stall_s,
                lead_s: self.lead_s,
            });
        }
        if !(40..=127).contains(&self.rx_limit_bytes) {
            return Err(GrblConfigError::RxLimit(self.rx_limit_bytes));
        }
        Ok(())
    }

    /// The options that shape [`expected_settings`].
    pub fn settings_options(&self) -> SettingsOptions {
        SettingsOptions {
            soft_limits: self.soft_limits,
            homing: self.homing,
        }
    }
}

/// A GRBL 1.1 board driving two platform axes over `T`.
pub struct GrblDriver<T: Transport> {
    transport: T,
    /// The line's name in wire traces (`grbl::wire` at trace level), e.g. its port.
    wire_name: String,
    config: GrblConfig,
    clock: SharedClock,
    linked: Option<Linked>,
    /// What arrives from GRBL: the receive buffer, its classified lines, what GRBL said.
    reader: Reader,
    /// The jog stream and its character counting.
    stream: JogStream,
    /// Status reports and what they tell of GRBL.
    reports: Reports,
    /// The lag estimate and its controller.
    lag: LagControl,
    counters: GrblCounters,
    fault: Option<String>,
    /// The latest report for the log, until taken.
    report: Option<ControllerReport>,
    /// GRBL's `$H` under way.
    homing: Option<HomingCycle>,
    /// The slots GRBL homed since the last reset (their feedback says `HOMED`).
    homed: [bool; 2],
}

impl<T: Transport> std::fmt::Debug for GrblDriver<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GrblDriver")
            .field("version", &self.reader.version)
            .field("last_status", &self.reports.last_status)
            .field("counters", &self.counters)
            .finish_non_exhaustive()
    }
}

fn secs(d: Duration) -> f64 {
    d.as_secs_f64()
}

impl<T: Transport> GrblDriver<T> {
    /// A driver on `transport` (nothing is sent until [`Driver::connect`]); time from `clock`.
    pub fn new(transport: T, config: GrblConfig, clock: SharedClock) -> Self {
        let stream = JogStream::new(&config);
        Self {
            transport,
            wire_name: String::new(),
            config,
            clock,
            linked: None,
            reader: Reader::new(),
            stream,
            reports: Reports::default(),
            lag: LagControl::new(),
            counters: GrblCounters::default(),
            fault: None,
            report: None,
            homing: None,
            homed: [false; 2],
        }
    }

    /// Names the line in wire traces: with `RUST_LOG=grbl::wire=trace` every line sent
    /// (`>`) and received (`<`) is traced under this name (the daemon gives the controller and
    /// its port).
    pub fn with_wire_name(mut self, name: impl Into<String>) -> Self {
        self.wire_name = name.into();
        self
    }

    /// The configuration.
    pub fn config(&self) -> &GrblConfig {
        &self.config
    }

    /// The lead time the daemon must plan its targets ahead by, s.
    pub fn lead_s(&self) -> f64 {
        self.config.lead_s
    }

    /// GRBL's version from its banner (`1.1h`), once connected.
    pub fn version(&self) -> Option<&str> {
        self.reader.version.as_deref()
    }

    /// The latest status report with the lag and following error derived from it.
    pub fn last_status(&self) -> Option<&GrblStatus> {
        self.reports.last_status.as_ref()
    }

    /// The code of the last `error:N` GRBL answered (also those expected, as after a stop).
    pub fn last_error(&self) -> Option<u16> {
        self.reader.last_error
    }

    /// The last `[MSG:...]` GRBL printed.
    pub fn last_message(&self) -> Option<&str> {
        self.reader.last_message.as_deref()
    }

    /// Counters so far.
    pub fn counters(&self) -> &GrblCounters {
        &self.counters
    }

    /// The feed scale the lag controller applies now (1 = as planned).
    pub fn feed_scale(&self) -> f64 {
        self.lag.feed_scale
    }

    /// Bytes sent and not yet answered.
    pub fn in_flight_bytes(&self) -> usize {
        self.stream.counter.bytes()
    }

    /// The transport, for tests.
    pub fn transport_mut(&mut self) -> &mut T {
        &mut self.transport
    }

    fn now_s(&self) -> f64 {
        secs(self.clock.now())
    }

    fn fail(&mut self, e: DriverError) -> DriverError {
        if self.fault.is_none() {
            self.fault = Some(e.to_string());
        }
        e
    }

    fn sticky(&self) -> Result<(), DriverError> {
        match &self.fault {
            Some(f) => Err(DriverError::Dead(format!("GRBL link faulted earlier: {f}"))),
            None => Ok(()),
        }
    }
}

impl<T: Transport> Driver for GrblDriver<T> {
    fn kind(&self) -> DriverKind {
        DriverKind::Grbl
    }

    fn connect(&mut self, axes: [&Axis; 2]) -> Result<Feedback, DriverError> {
        let (link, expected) = self.link_for(axes)?;
        self.fault = None;
        self.reset_and_identify()?;
        let mismatches = self.settings_mismatches(&expected)?;
        if !mismatches.is_empty() {
            let names = format!(
                "{} on {}, {} on {}",
                axes[0].name(),
                link.letters[0].letter(),
                axes[1].name(),
                link.letters[1].letter()
            );
            let what: Vec<String> = mismatches.iter().map(|m| m.to_string()).collect();
            let fix: Vec<String> = mismatches.iter().map(SettingMismatch::fix_line).collect();
            return Err(DriverError::Refused(format!(
                "GRBL {} settings do not fit the axes ({names}): {}. Write them with `platformd grbl-setup`, or send these lines:\n{}",
                self.reader.version.as_deref().unwrap_or("1.1"),
                what.join("; "),
                fix.join("\n")
            )));
        }
        self.homing = None;
        self.homed = [false; 2];
        // Where GRBL homes, its position means nothing until `$H` (and in its alarm lock GRBL
        // refuses G-code): the G92 follows the homing cycle.
        if self.config.declare_neutral && self.config.homing.is_none() {
            let g92 = self.g92_line(&link, link.neutral_units);
            self.command(&g92, None)?;
        }
        self.linked = Some(link);
        let st = self.query_status()?;
        self.reset_stream(self.now_s(), st.position_usteps);
        Ok(self.feedback())
    }

    fn send_tick(&mut self, moves: [AxisMove; 2]) -> Result<(), DriverError> {
        self.sticky()?;
        if self.linked.is_none() {
            return Err(DriverError::Refused(
                "GRBL: send_tick before connect".into(),
            ));
        }
        if self.homing.is_some() {
            return Err(DriverError::Refused(
                "GRBL: send_tick while its homing cycle runs".into(),
            ));
        }
        let now = self.now_s();
        if !self.stream.ticking {
            // The first tick after connect, stop or estop: time starts now (the daemon may have
            // spent a while between connect and its first tick), so neither the dead-line bound
            // nor the first segment's feed counts that pause.
            self.reset_stream(now, self.stream.last_sent.map_or([0.0; 2], |l| l.usteps));
            self.stream.ticking = true;
            if let Some(l) = self.stream.last_sent.as_mut() {
                l.t_s = now - self.config.segment_s;
            }
        }
        let target = moves.map(|m| f64::from(m.target_usteps));
        self.stream.history.push(TimedTarget {
            t_s: now,
            usteps: target,
        });
        let r = (|| {
            self.poll_if_due(now)?;
            if now >= self.stream.next_segment_s {
                self.stream.next_segment_s += self.config.segment_s;
                if self.stream.next_segment_s <= now {
                    self.stream.next_segment_s = now + self.config.segment_s;
                }
                self.emit_segment(now, target)?;
            }
            Ok(())
        })();
        r.map_err(|e| self.fail(e))
    }

    fn finish_tick(&mut self) -> Result<TickReply, DriverError> {
        self.sticky()?;
        let r = (|| {
            self.pump(Duration::ZERO)?;
            self.stream_events()?;
            let now = self.now_s();
            self.check_dry_restart(now)?;
            self.check_health(now)?;
            Ok(())
        })();
        r.map_err(|e| self.fail(e))?;
        if std::mem::take(&mut self.reports.fresh) {
            Ok(TickReply::Feedback(self.feedback()))
        } else {
            Ok(TickReply::Pending)
        }
    }

    fn query(&mut self) -> Result<Feedback, DriverError> {
        self.sticky()?;
        if self.homing.is_some() {
            // GRBL answers no `?` inside its homing cycle: the cycle's own answer is awaited.
            return self.poll_homing().map_err(|e| self.fail(e));
        }
        self.query_status().map_err(|e| self.fail(e))?;
        Ok(self.feedback())
    }

    fn home(&mut self, slot: AxisSlot, rate_usteps_per_s: u32) -> Result<(), DriverError> {
        // The seek rate is GRBL's `$25`, written by grbl-setup from the same homing speed.
        let _ = rate_usteps_per_s;
        self.sticky()?;
        self.start_homing(slot).map_err(|e| self.fail(e))
    }

    fn stop(&mut self) -> Result<(), DriverError> {
        if self.homing.is_some() {
            // Inside `$H` GRBL ignores a feed hold; only a reset stops its cycle ("Only system
            // reset works", motion_control.c), leaving it in ALARM:6 until the next `$H`.
            return self.estop();
        }
        // Already at rest with nothing in flight (a parked run): a feed hold would only put an
        // idle GRBL into Hold, from which `$SLP` is refused.
        if self.stream.counter.lines() == 0
            && self.reports.last_status.map(|s| s.state) == Some(GrblState::Idle)
        {
            return Ok(());
        }
        self.transport.send(&[FEED_HOLD])?;
        self.transport.send(&[JOG_CANCEL])?;
        let stop_sent_s = self.now_s();
        let wait = SettleWait {
            goal: "come to rest",
            after: "a feed hold and jog cancel",
            poll_s: 0.05,
            nap: Duration::from_millis(5),
            // Answers to segments still in flight (ok, or error:8 from a jog that reached GRBL
            // while it held) are expected here.
            refused: None,
        };
        self.settle(&wait, |d, reported| {
            // A line counted in flight holds the wait until answered, unless GRBL's receive
            // buffer reads empty well after the stop (any line sent before it has arrived by
            // then): its answer was lost on the way, and waiting for it would never end.
            let unanswered = d.stream.counter.lines() != 0
                && !(d.now_s() - stop_sent_s >= LOST_ANSWER_S
                    && d.reports
                        .last_status
                        .and_then(|s| s.buffer)
                        .is_some_and(|b| b.rx_bytes_free >= RX_BUFFER_BYTES));
            if !reported || unanswered {
                return Ok(false);
            }
            match d
                .reports
                .last_status
                .map(|s| s.state)
                .or(d.reports.state_seen)
            {
                Some(GrblState::Idle) => return Ok(true),
                // A segment parsed after the cancel started a new jog: cancel it too.
                Some(GrblState::Jog) => d.transport.send(&[JOG_CANCEL])?,
                // A hold that completed with nothing queued (the jogs cancelled, no line in
                // flight): resuming it only returns GRBL to Idle.
                Some(GrblState::Hold { complete: true }) => {
                    d.transport.send(&[JOG_CANCEL])?;
                    d.transport.send(&[CYCLE_START])?;
                }
                _ => {}
            }
            Ok(false)
        })?;
        let now = self.now_s();
        let pos = self
            .reports
            .last_status
            .map_or([0.0; 2], |s| s.position_usteps);
        self.reset_stream(now, pos);
        Ok(())
    }

    fn estop(&mut self) -> Result<(), DriverError> {
        self.homing = None;
        self.homed = [false; 2];
        self.transport.send(&[SOFT_RESET])?;
        let deadline = self.now_s() + self.config.timeouts.estop_confirm_s;
        loop {
            match self.next_event(deadline)? {
                Some(Event::Banner(_)) => break,
                Some(_) => {}
                None => {
                    return Err(DriverError::Dead(format!(
                        "GRBL did not confirm the soft reset (no banner within {} s)",
                        self.config.timeouts.estop_confirm_s
                    )));
                }
            }
        }
        self.stream.counter.clear();
        self.reader.events.clear();
        self.reports.poll_sent_s = None;
        let now = self.now_s();
        let pos = self
            .reports
            .last_status
            .map_or([0.0; 2], |s| s.position_usteps);
        self.reset_stream(now, pos);
        Ok(())
    }

    fn disable(&mut self) -> Result<(), DriverError> {
        // Sleep mode de-energises the steppers until the next reset (connect resets). GRBL
        // answers only once its receive buffer has drained, and an `ok` may be taken for an
        // earlier line's: the confirmation is a status report in the Sleep state.
        // A feed hold that GRBL handled after the jog cancel leaves an idle GRBL in Hold, where
        // `$SLP` is refused: resume it first (after `stop` nothing is queued, so the resume
        // only returns it to Idle).
        self.transport.send(&[CYCLE_START])?;
        self.send_line("$SLP")?;
        let wait = SettleWait {
            goal: "report Sleep",
            after: "`$SLP`",
            poll_s: 0.1,
            nap: Duration::from_millis(1),
            refused: Some("$SLP"),
        };
        self.settle(&wait, |d, reported| {
            match d.reports.last_status.map(|s| s.state) {
                Some(GrblState::Sleep) => Ok(true),
                // Still in a completed hold: the resume came in the same pass as the feed hold of
                // the stop, which GRBL ignores by design (protocol.c: a cycle start "at the same
                // time as the hold commands" does not resume), or it was lost. Resume again, once
                // per fresh report; the `$SLP` waits in GRBL's buffer until it leaves the hold.
                Some(GrblState::Hold { complete: true }) if reported => {
                    d.transport.send(&[CYCLE_START])?;
                    Ok(false)
                }
                _ => Ok(false),
            }
        })
    }

    fn take_report(&mut self) -> Option<ControllerReport> {
        self.report.take()
    }

    fn stats(&self) -> DriverStats {
        DriverStats {
            retransmits: 0,
            frames_sent: self.counters.segments_sent,
            lag_s: self.lag.lag_s,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::axis::paper_platform;
    use crate::clock::{Clock, ManualClock};
    use crate::protocol::AxisStatus;
    use crate::transport::TransportError;
    use std::sync::{Arc, Mutex};

    /// A scripted GRBL: a banner for a reset, the expected `$$`, `ok` to every line (unless
    /// told to stay silent), and status reports at a position the test sets.
    #[derive(Clone, Default)]
    struct Fake {
        inner: Arc<Mutex<FakeState>>,
    }

    #[derive(Default)]
    struct FakeState {
        out: Vec<u8>,
        line: Vec<u8>,
        dump: String,
        mpos: [f64; 2],
        silent: bool,
        /// The state the status reports give (None: Idle).
        state: Option<&'static str>,
        /// Jog lines still to answer with `error:{refuse_code}` (8 when unset).
        refuse_jogs: u32,
        refuse_code: Option<u16>,
        /// `$N=value` lines still to answer with `error:1` (as if garbled on the way).
        refuse_settings: u32,
        /// `$$` dumps still to send with `$100` garbled to 250.
        garble_dumps: u32,
        /// Resumes (`~`) still to ignore while in `Hold:0`.
        resumes_ignored: u32,
        /// Resumes (`~`) received.
        resumes: u32,
        /// `$SLP` received: once out of any hold, the reports say `Sleep`.
        sleep_requested: bool,
        /// Free planner blocks the reports give (None: 15, empty).
        blocks_free: Option<u16>,
        /// Jog lines still to take without their `ok` reaching the driver (lost on the line).
        lose_oks: u32,
        /// The next status report gives this position instead (a report garbled on the line).
        glitch: Option<[f64; 2]>,
        lines: Vec<String>,
        /// `$H`: reads that find nothing before its answer (GRBL answers nothing while homing).
        home_polls: u32,
        /// `$H`'s answer (None: `ok`, which puts the machine at `home_mpos`, Idle).
        home_answer: Option<&'static str>,
        /// Where `$H`'s `ok` leaves the machine, mm.
        home_mpos: [f64; 2],
        /// Reads left before `$H` is answered, while it runs.
        pending_home: Option<u32>,
        /// `?` received while `$H` ran.
        queries_while_homing: u32,
        /// `G92` sets the work offset (else it stays 0).
        track_g92: bool,
        wco: [f64; 2],
    }

    impl Transport for Fake {
        fn send(&mut self, bytes: &[u8]) -> Result<(), TransportError> {
            let mut s = self.inner.lock().map_err(|_| TransportError::TimedOut)?;
            for &b in bytes {
                match b {
                    SOFT_RESET => {
                        if s.pending_home.take().is_some() {
                            s.out.extend_from_slice(b"ALARM:6\r\n");
                            s.state = Some("Alarm");
                        }
                        s.out.extend_from_slice(b"\r\nGrbl 1.1h ['$' for help]\r\n");
                    }
                    CYCLE_START => {
                        s.resumes += 1;
                        if s.resumes_ignored > 0 {
                            s.resumes_ignored -= 1;
                        } else if s.state == Some("Hold:0") {
                            s.state = None;
                        }
                    }
                    FEED_HOLD | JOG_CANCEL => {}
                    STATUS_QUERY if s.pending_home.is_some() => s.queries_while_homing += 1,
                    STATUS_QUERY => {
                        let state = match (s.state, s.sleep_requested) {
                            (Some(st), _) => st,
                            (None, true) => "Sleep",
                            (None, false) => "Idle",
                        };
                        let r = format!(
                            "<{}|MPos:{:.3},{:.3},0.000|Bf:{},128|FS:0,0|WCO:{:.3},{:.3},0.000>\r\n",
                            state,
                            s.glitch.map_or(s.mpos[0], |g| g[0]),
                            s.glitch.take().map_or(s.mpos[1], |g| g[1]),
                            s.blocks_free.unwrap_or(15),
                            s.wco[0],
                            s.wco[1]
                        );
                        s.out.extend_from_slice(r.as_bytes());
                    }
                    b'\n' => {
                        let l = String::from_utf8_lossy(&s.line).to_string();
                        s.line.clear();
                        if l == "$$" {
                            let mut d = s.dump.clone();
                            if s.garble_dumps > 0 {
                                s.garble_dumps -= 1;
                                d = d.replace("$100=800.000", "$100=250.000");
                            }
                            s.out.extend_from_slice(d.as_bytes());
                        }
                        let setting = (l != "$$").then(|| parse_setting_line(&l)).flatten();
                        if l == "$SLP" {
                            s.sleep_requested = true;
                        }
                        if let Some((n, _)) = setting {
                            if s.refuse_settings > 0 {
                                s.refuse_settings -= 1;
                                s.out.extend_from_slice(b"error:1\r\n");
                            } else {
                                // Stored: the dump's line for $n becomes this one.
                                let key = format!("${n}=");
                                let mut dump: Vec<String> = s
                                    .dump
                                    .lines()
                                    .filter(|d| !d.starts_with(&key))
                                    .map(str::to_string)
                                    .collect();
                                dump.push(l.clone());
                                s.dump = dump.iter().map(|d| format!("{d}\r\n")).collect();
                                s.out.extend_from_slice(b"ok\r\n");
                            }
                        } else if s.refuse_jogs > 0 && l.starts_with("$J=") {
                            s.refuse_jogs -= 1;
                            let e = format!("error:{}\r\n", s.refuse_code.unwrap_or(8));
                            s.out.extend_from_slice(e.as_bytes());
                        } else if s.lose_oks > 0 && l.starts_with("$J=") {
                            s.lose_oks -= 1;
                        } else if l == "$H" {
                            s.pending_home = Some(s.home_polls);
                        } else if !(s.silent && l.starts_with("$J=")) {
                            if s.track_g92 && l.starts_with("G92") {
                                for w in l.split_whitespace().skip(1) {
                                    let i = usize::from(w.starts_with('Y'));
                                    let v: f64 = w[1..].parse().expect("a G92 number");
                                    s.wco[i] = s.mpos[i] - v;
                                }
                            }
                            s.out.extend_from_slice(b"ok\r\n");
                        }
                        s.lines.push(l);
                    }
                    _ => s.line.push(b),
                }
            }
            Ok(())
        }

        fn recv(&mut self, buf: &mut [u8], _timeout: Duration) -> Result<usize, TransportError> {
            let mut s = self.inner.lock().map_err(|_| TransportError::TimedOut)?;
            match s.pending_home {
                Some(0) if s.out.is_empty() => {
                    s.pending_home = None;
                    match s.home_answer {
                        Some(a) => {
                            s.out.extend_from_slice(a.as_bytes());
                            s.state = Some("Alarm");
                        }
                        None => {
                            s.out.extend_from_slice(b"ok\r\n");
                            s.mpos = s.home_mpos;
                            s.state = None;
                        }
                    }
                }
                Some(n) if s.out.is_empty() => s.pending_home = Some(n - 1),
                _ => {}
            }
            if s.out.is_empty() {
                return Err(TransportError::TimedOut);
            }
            let n = s.out.len().min(buf.len());
            buf[..n].copy_from_slice(&s.out[..n]);
            s.out.drain(..n);
            Ok(n)
        }
    }

    fn rig(config: GrblConfig) -> (GrblDriver<Fake>, Fake, ManualClock, [Axis; 2]) {
        let p = paper_platform();
        let axes = [
            p[0].validate().expect("valid"),
            p[1].validate().expect("valid"),
        ];
        let fake = Fake::default();
        {
            let mut s = fake.inner.lock().expect("lock");
            let exp = expected_settings(
                [&axes[0], &axes[1]],
                config.axis_letters,
                config.settings_options(),
            )
            .expect("fits");
            s.dump = exp.iter().map(|e| e.fix_line() + "\r\n").collect();
        }
        let clock = ManualClock::new();
        let d = GrblDriver::new(fake.clone(), config, Arc::new(clock.clone()));
        (d, fake, clock, axes)
    }

    fn moves(t: [f64; 2]) -> [AxisMove; 2] {
        t.map(|u| AxisMove {
            target_usteps: u as i32,
            rate_usteps_per_s: 0,
        })
    }

    #[test]
    fn connect_declares_neutral_and_a_frozen_controller_is_a_fault() {
        let (mut d, fake, clock, axes) = rig(GrblConfig::default());
        let fb = d.connect([&axes[0], &axes[1]]).expect("connect");
        // The fake's work offset stays 0, so the reported position is the machine's: 0.
        assert_eq!(fb.positions_usteps, [0, 0]);
        let lines = fake.inner.lock().expect("lock").lines.clone();
        assert!(lines.contains(&"$$".to_string()));
        assert!(
            lines.contains(&"G92 X200.000 Y37.500".to_string()),
            "{lines:?}"
        );
        // Targets move at 5 mm/s (4000 usteps/s) on level; the fake never moves and says Idle:
        // the board at rest off its plan, the stall or the lag bound must end the stream
        // within stall_s + lead_s + a little.
        let start = clock.now();
        let mut err = None;
        for i in 0..500 {
            let t = f64::from(i) * 0.02;
            let r = d
                .send_tick(moves([4000.0 * t, 0.0]))
                .and_then(|()| d.finish_tick());
            if let Err(e) = r {
                err = Some(e);
                break;
            }
            clock.advance(Duration::from_millis(20));
        }
        let after = (clock.now() - start).as_secs_f64();
        let err = err.expect("a fault");
        assert!(matches!(err, DriverError::Dead(_)), "{err:?}");
        assert!(after <= 1.0 + 0.5 + 0.2, "fault after {after} s: {err}");
        // Once faulted, streaming calls fail; the segments were real jog lines.
        assert!(d.send_tick(moves([0.0, 0.0])).is_err());
        let lines = fake.inner.lock().expect("lock").lines.clone();
        assert!(
            lines.iter().any(|l| l.starts_with("$J=G90 G21 X")),
            "{lines:?}"
        );
    }

    #[test]
    fn a_pause_between_connect_and_the_first_tick_is_not_a_dead_line() {
        let (mut d, fake, clock, axes) = rig(GrblConfig::default());
        d.connect([&axes[0], &axes[1]]).expect("connect");
        clock.advance(Duration::from_secs(5));
        for i in 0..100 {
            let t = f64::from(i) * 0.02;
            fake.inner.lock().expect("lock").mpos = [0.5 * t, 0.0];
            d.send_tick(moves([400.0 * t, 0.0])).expect("send");
            d.finish_tick()
                .expect("no fault: the fake answers and follows");
            clock.advance(Duration::from_millis(20));
        }
        // The first moving segment's feed covers one period, not the pause: 0.5 mm/s ~ 30 mm/min.
        let lines = fake.inner.lock().expect("lock").lines.clone();
        let first = lines
            .iter()
            .find(|l| l.starts_with("$J="))
            .expect("a segment");
        let feed: f64 = first
            .rsplit('F')
            .next()
            .and_then(|f| f.parse().ok())
            .expect("feed");
        assert!(feed > 10.0, "{first}");
    }

    // Each parsed report is handed to the log once, numbered, in GRBL's units (800 steps/mm on
    // level and lift), with the following error of the status it came from.
    #[test]
    fn each_report_is_taken_once_in_grbl_units() {
        let (mut d, fake, clock, axes) = rig(GrblConfig::default());
        d.connect([&axes[0], &axes[1]]).expect("connect");
        let connect_report = d.take_report().expect("connect's own report");
        assert_eq!(connect_report.units, ["mm", "mm"]);
        // The fake's work offset stays 0: the platform position is the machine's.
        assert_eq!(connect_report.position, [0.0, 0.0]);
        assert_eq!(d.take_report(), None, "taken once");
        let mut taken = Vec::new();
        for i in 0..100 {
            let t = f64::from(i) * 0.02;
            fake.inner.lock().expect("lock").mpos = [0.5 * t, 0.0];
            d.send_tick(moves([400.0 * t, 0.0])).expect("send");
            d.finish_tick().expect("no fault");
            if let Some(r) = d.take_report() {
                let st = d.last_status().expect("a status");
                let fe = st
                    .following_error_usteps
                    .map(|f| [f[0] / 800.0, f[1] / 800.0]);
                assert_eq!(r.following_error, fe);
                assert_eq!(r.state, "Idle");
                assert_eq!(r.machine_position, st.mpos_units);
                taken.push(r);
            }
            clock.advance(Duration::from_millis(20));
        }
        // 2 s at 20 Hz: about 40 reports, numbered without a gap after the connect's.
        assert!(taken.len() >= 35, "{}", taken.len());
        for (k, r) in taken.iter().enumerate() {
            assert_eq!(r.n, connect_report.n + 1 + k as u64);
        }
        assert!(taken.iter().any(|r| r.following_error.is_some()));
    }

    #[test]
    fn a_silent_controller_fills_the_buffer_and_segments_are_skipped_not_waited_for() {
        let (mut d, fake, clock, axes) = rig(GrblConfig::default());
        d.connect([&axes[0], &axes[1]]).expect("connect");
        fake.inner.lock().expect("lock").silent = true;
        for i in 0..40 {
            let t = f64::from(i) * 0.02;
            // The fake follows, so only the missing `ok`s matter here.
            fake.inner.lock().expect("lock").mpos = [4000.0 * t / 800.0, 0.0];
            d.send_tick(moves([4000.0 * t, 0.0]))
                .expect("send never blocks");
            let _ = d.finish_tick().expect("no fault yet");
            assert!(d.in_flight_bytes() <= 127);
            clock.advance(Duration::from_millis(20));
        }
        let c = d.counters();
        // 0.8 s = 8 segment periods: the first without motion (target = position), then
        // 32-byte lines (`$J=G90 G21 X0.500 Y0.000 F300.0`): three fit in 127 bytes, the other
        // four are skipped.
        assert_eq!(c.segments_idle, 1, "{c:?}");
        assert_eq!(c.segments_sent, 3, "{c:?}");
        assert_eq!(c.segments_skipped, 4, "{c:?}");
        assert_eq!(c.max_in_flight_bytes, 96, "{c:?}");
    }

    /// Streams 4000 usteps/s on level (the fake follows) for `ticks` ticks of 20 ms; at tick
    /// `refuse_at` the next jog is answered `error:8` and the reports say `state` until tick
    /// `idle_at`. Returns the first fault and the tick it came at.
    fn stream_through_a_dry_restart(
        state: &'static str,
        refuse_at: u32,
        idle_at: u32,
        ticks: u32,
    ) -> (GrblDriver<Fake>, Fake, Option<(u32, DriverError)>) {
        let (mut d, fake, clock, axes) = rig(GrblConfig::default());
        d.connect([&axes[0], &axes[1]]).expect("connect");
        for i in 0..ticks {
            let t = f64::from(i) * 0.02;
            {
                let mut s = fake.inner.lock().expect("lock");
                s.mpos = [4000.0 * t / 800.0, 0.0];
                if i == refuse_at {
                    s.refuse_jogs = 1;
                    s.state = Some(state);
                }
                if i == idle_at {
                    s.state = None;
                }
            }
            if let Err(e) = d
                .send_tick(moves([4000.0 * t, 0.0]))
                .and_then(|()| d.finish_tick())
            {
                return (d, fake, Some((i, e)));
            }
            clock.advance(Duration::from_millis(20));
        }
        (d, fake, None)
    }

    // GRBL ran its queue as a cycle after its planner ran dry (`Run`, every `$J=` refused with
    // error:8): the stream is held, not faulted, and resumes once GRBL reports Idle.
    #[test]
    fn a_dry_restart_holds_the_stream_until_grbl_is_idle_again() {
        let (mut d, fake, fault) = stream_through_a_dry_restart("Run", 25, 60, 150);
        assert!(fault.is_none(), "{fault:?}");
        let c = d.counters();
        assert_eq!(c.dry_restarts, 1, "{c:?}");
        assert_eq!(c.segments_refused, 1, "{c:?}");
        // Run from 0.5 s to 1.2 s: about six of the 0.1 s segment periods are held.
        assert!((5..=8).contains(&c.segments_held), "{c:?}");
        // Streaming resumed: jog lines after the refused one, the last one near the end.
        let lines = fake.inner.lock().expect("lock").lines.clone();
        let jogs: Vec<&String> = lines.iter().filter(|l| l.starts_with("$J=")).collect();
        assert_eq!(jogs.len() as u64, c.segments_sent, "{c:?}");
        assert!(c.segments_sent >= 12, "{c:?}");
        let x_last: f64 = jogs
            .last()
            .and_then(|l| l.split(['X', ' ']).nth(3))
            .and_then(|x| x.parse().ok())
            .expect("an X word");
        // Targets reach 4000 * 2.98 s / 800 = 14.9 mm (the driver plans no lead itself).
        assert!(x_last > 14.0, "{jogs:?}");
        assert_eq!(d.take_report().map(|r| r.counts.dry_restarts), Some(1));
    }

    // A hold that never ends (a feed-hold button pressed) is a fault, within stop_timeout_s.
    #[test]
    fn a_dry_restart_that_never_returns_to_idle_is_a_fault() {
        let (_d, _fake, fault) = stream_through_a_dry_restart("Hold:0", 25, u32::MAX, 1000);
        let (tick, e) = fault.expect("a fault");
        let text = e.to_string();
        assert!(matches!(e, DriverError::Dead(_)), "{e:?}");
        assert!(text.contains("error:8") && text.contains("Hold"), "{text}");
        // Refused at 0.5 s, bound 5 s: the fault comes at about 5.5 s.
        let at_s = f64::from(tick) * 0.02;
        assert!((5.4..=5.8).contains(&at_s), "fault at {at_s} s: {text}");
    }

    /// Streams a level target rising at 4000 usteps/s (5 mm/s) that stops at tick 49 (4.9 mm,
    /// 3920 usteps), for 80 ticks of 20 ms, with the fake set by `board(tick, fake)` before
    /// each tick. Returns the first fault.
    fn stream_level_then(board: impl Fn(u16, &mut FakeState)) -> Option<DriverError> {
        let (mut d, fake, clock, axes) = rig(GrblConfig::default());
        d.connect([&axes[0], &axes[1]]).expect("connect");
        for i in 0..80u16 {
            let t = f64::from(i) * 0.02;
            board(i, &mut fake.inner.lock().expect("lock"));
            let target = 4000.0 * t.min(0.98);
            if let Err(e) = d
                .send_tick(moves([target, 0.0]))
                .and_then(|()| d.finish_tick())
            {
                return Some(e);
            }
            clock.advance(Duration::from_millis(20));
        }
        None
    }

    /// The fake at the newest target with 4 segments queued for 50 ticks, to 4.9 mm; then the
    /// planner reads empty, with the fake at `at_tick_50_mm`, for 30 more (nothing more is sent
    /// once the targets stop). Returns the first fault.
    fn stream_then_empty_planner(at_tick_50_mm: f64) -> Option<DriverError> {
        stream_level_then(|i, s| {
            if i < 50 {
                s.mpos = [4000.0 * f64::from(i) * 0.02 / 800.0, 0.0];
                s.blocks_free = Some(11);
            } else {
                s.mpos = [at_tick_50_mm, 0.0];
                s.blocks_free = Some(15);
            }
        })
    }

    // Four queued segments gone between two reports with GRBL 1.6 mm short of the last one it
    // accepted: dropped motion, a fault named at once. All of them run (GRBL at their end): no
    // fault.
    #[test]
    fn a_planner_emptied_short_of_its_segments_is_dropped_motion() {
        let e = stream_then_empty_planner(3.0).expect("a fault");
        let text = e.to_string();
        assert!(matches!(e, DriverError::Controller(_)), "{e:?}");
        assert!(text.contains("dropped its queued motion"), "{text}");
        let none = stream_then_empty_planner(4.9);
        assert!(none.is_none(), "{none:?}");
    }

    /// As [`stream_then_empty_planner`] for 50 ticks, then GRBL runs its planner out one block
    /// per tick (`Jog`, as it decelerates to the end of its queue) and rests `Idle` at
    /// `rest_mm` for 30 more ticks, with its last lines (ticks 45-49) unanswered where
    /// `unanswered`. Returns the first fault.
    fn stream_then_rest(rest_mm: f64, unanswered: bool) -> Option<DriverError> {
        stream_level_then(|i, s| {
            let free = (11 + i.saturating_sub(49)).min(15);
            s.blocks_free = Some(free);
            s.state = (free < 15).then_some("Jog");
            s.mpos = if i < 50 {
                [4000.0 * f64::from(i) * 0.02 / 800.0, 0.0]
            } else {
                [rest_mm, 0.0]
            };
            s.silent = unanswered && i >= 45;
        })
    }

    // GRBL ran its queue out slowly and rests 0.3 mm (240 microsteps) short of the last
    // segment it accepted (seen on grbl-sim in CI, 2026-12-15: 215 microsteps, the stall fault
    // a second later): named at once. At that segment's target, or with a line of ours still
    // unanswered (GRBL may not have parsed it yet): no fault.
    #[test]
    fn a_board_at_rest_off_its_last_accepted_target_is_a_fault() {
        let e = stream_then_rest(4.6, false).expect("a fault");
        let text = e.to_string();
        assert!(matches!(e, DriverError::Dead(_)), "{e:?}");
        assert!(
            text.contains("came to rest off its plan") && text.contains("240 and 0 microsteps"),
            "{text}"
        );
        let at_target = stream_then_rest(4.9, false);
        assert!(at_target.is_none(), "{at_target:?}");
        let unanswered = stream_then_rest(4.6, true);
        assert!(
            !unanswered
                .as_ref()
                .is_some_and(|e| e.to_string().contains("came to rest")),
            "{unanswered:?}"
        );
    }

    /// A board whose `$100` is GRBL's default (250 steps/mm, not 800), and whose first
    /// `refused` setting lines are answered `error:1`: what `setup` returns.
    fn setup_with_refused_lines(refused: u32) -> (Result<Vec<String>, DriverError>, Vec<String>) {
        let (mut d, fake, _clock, axes) = rig(GrblConfig::default());
        {
            let mut s = fake.inner.lock().expect("lock");
            s.dump = s.dump.replace("$100=800.000", "$100=250.000");
            s.refuse_settings = refused;
        }
        let r = d.setup([&axes[0], &axes[1]]);
        let lines = fake.inner.lock().expect("lock").lines.clone();
        (r, lines)
    }

    // A jog's `ok` lost on the line leaves a line counted in flight for good. With GRBL at rest
    // and its receive buffer empty, a stop no longer waits for that answer (it waited until
    // stop_timeout_s and was not confirmed: seen on grbl-sim in CI, 2026-12-15, at the park).
    #[test]
    fn a_stop_is_confirmed_after_a_lost_ok() {
        let (mut d, fake, clock, axes) = rig(GrblConfig::default());
        d.connect([&axes[0], &axes[1]]).expect("connect");
        fake.inner.lock().expect("lock").lose_oks = 1;
        for i in 0..40u16 {
            let t = f64::from(i) * 0.02;
            fake.inner.lock().expect("lock").mpos = [4000.0 * t.min(0.3) / 800.0, 0.0];
            d.send_tick(moves([4000.0 * t.min(0.3), 0.0]))
                .and_then(|()| d.finish_tick())
                .expect("streams");
            clock.advance(Duration::from_millis(20));
        }
        assert!(d.in_flight_bytes() > 0, "the lost ok's line is counted");
        d.stop().expect("stop confirmed");
    }

    /// A connected board left in `Hold:0` (a feed hold after the axes had stopped) that ignores
    /// its first `ignored` resumes: what `disable` returns, and the resumes sent.
    fn disable_from_a_hold(ignored: u32) -> (Result<(), DriverError>, u32) {
        let (mut d, fake, _clock, axes) = rig(GrblConfig::default());
        d.connect([&axes[0], &axes[1]]).expect("connect");
        {
            let mut s = fake.inner.lock().expect("lock");
            s.state = Some("Hold:0");
            s.resumes_ignored = ignored;
        }
        let r = d.disable();
        let resumes = fake.inner.lock().expect("lock").resumes;
        (r, resumes)
    }

    // GRBL ignores a resume that arrives with the stop's feed hold: the disable resumes again
    // on the next report in Hold:0, and the `$SLP` then puts it to sleep.
    #[test]
    fn disable_resumes_a_hold_again_until_grbl_sleeps() {
        let (r, resumes) = disable_from_a_hold(1);
        r.expect("Sleep confirmed");
        assert_eq!(resumes, 2);
        let (r, resumes) = disable_from_a_hold(0);
        r.expect("Sleep confirmed");
        assert_eq!(resumes, 1);
        // A hold that never ends is not confirmed, within stop_timeout_s.
        let (r, resumes) = disable_from_a_hold(u32::MAX);
        let text = r.expect_err("not confirmed").to_string();
        assert!(text.contains("Sleep") && text.contains("Hold"), "{text}");
        assert!(resumes > 10, "{resumes}");
    }

    // One garbled `$$` dump is read again, not refused; a board set wrong says so twice and is.
    #[test]
    fn connect_reads_a_differing_dump_twice() {
        let (mut d, fake, _clock, axes) = rig(GrblConfig::default());
        fake.inner.lock().expect("lock").garble_dumps = 1;
        d.connect([&axes[0], &axes[1]]).expect("connect");
        let (mut d, fake, _clock, axes) = rig(GrblConfig::default());
        fake.inner.lock().expect("lock").garble_dumps = 2;
        let text = d
            .connect([&axes[0], &axes[1]])
            .expect_err("refused")
            .to_string();
        assert!(text.contains("$100=800.000"), "{text}");
        let lines = fake.inner.lock().expect("lock").lines.clone();
        assert_eq!(lines.iter().filter(|l| *l == "$$").count(), 2, "{lines:?}");
    }

    // A setting line refused once (garbled on the way) is written again after the read-back.
    #[test]
    fn setup_writes_a_refused_setting_line_again() {
        let (r, lines) = setup_with_refused_lines(1);
        assert_eq!(r.expect("setup"), vec!["$100=800.000".to_string()]);
        let writes = lines.iter().filter(|l| *l == "$100=800.000").count();
        assert_eq!(writes, 2, "{lines:?}");
        // Nothing else was written: the other settings read back right.
        assert_eq!(
            lines
                .iter()
                .filter(|l| l.starts_with('$') && l.contains('='))
                .count(),
            2,
            "{lines:?}"
        );
    }

    // A board that refuses every write is refused after the last round, saying what differs
    // and what GRBL answered.
    #[test]
    fn setup_gives_up_after_its_rounds_and_says_why() {
        let (r, lines) = setup_with_refused_lines(u32::MAX);
        let text = r.expect_err("refused").to_string();
        assert!(
            text.contains("3 times") && text.contains("$100") && text.contains("error:1"),
            "{text}"
        );
        let writes = lines.iter().filter(|l| *l == "$100=800.000").count();
        assert_eq!(writes as u32, SETUP_ROUNDS, "{lines:?}");
    }

    /// Streams 4000 usteps/s on level for 100 ticks of 20 ms (the fake follows); the jog lines
    /// sent after tick 50 are answered `error:code`, `refused` of them. Returns the driver, the
    /// fake and the first fault.
    fn stream_with_refused_jogs(
        code: u16,
        refused: u32,
    ) -> (GrblDriver<Fake>, Fake, Option<DriverError>) {
        let (mut d, fake, clock, axes) = rig(GrblConfig::default());
        d.connect([&axes[0], &axes[1]]).expect("connect");
        for i in 0..100 {
            let t = f64::from(i) * 0.02;
            {
                let mut s = fake.inner.lock().expect("lock");
                s.mpos = [4000.0 * t / 800.0, 0.0];
                if i == 50 {
                    s.refuse_jogs = refused;
                    s.refuse_code = Some(code);
                }
            }
            if let Err(e) = d
                .send_tick(moves([4000.0 * t, 0.0]))
                .and_then(|()| d.finish_tick())
            {
                return (d, fake, Some(e));
            }
            clock.advance(Duration::from_millis(20));
        }
        (d, fake, None)
    }

    // One jog line GRBL refused between answered ones (a `$J=` that lost its `$` on the way is
    // G-code in Jog, error:9) is warned and counted; the stream goes on to the newer targets.
    #[test]
    fn one_refused_jog_segment_is_counted_and_the_stream_goes_on() {
        let (mut d, fake, fault) = stream_with_refused_jogs(9, 1);
        assert!(fault.is_none(), "{fault:?}");
        let c = d.counters();
        assert_eq!(c.errors, 1, "{c:?}");
        assert_eq!(c.dry_restarts, 0, "{c:?}");
        let lines = fake.inner.lock().expect("lock").lines.clone();
        let jogs: Vec<&String> = lines.iter().filter(|l| l.starts_with("$J=")).collect();
        assert_eq!(jogs.len() as u64, c.segments_sent, "{c:?}");
        // Segments went on after the refused one (at 1.0 s of 2.0 s, one per 0.1 s).
        assert!(c.segments_sent >= 18, "{c:?}");
        assert_eq!(d.take_report().map(|r| r.counts.errors), Some(1));
    }

    // Two refused in a row is no longer noise: a driver sending bad lines faults at once.
    #[test]
    fn two_refused_jog_segments_in_a_row_are_a_fault() {
        let (_d, _fake, fault) = stream_with_refused_jogs(9, 2);
        let e = fault.expect("a fault");
        let text = e.to_string();
        assert!(matches!(e, DriverError::Controller(_)), "{e:?}");
        assert!(
            text.contains("2 jog segments in a row") && text.contains("error:9"),
            "{text}"
        );
    }

    // A target outside GRBL's soft limits is the travel set wrong: the first refusal faults.
    #[test]
    fn a_jog_outside_the_soft_limits_is_a_fault_at_once() {
        let (_d, _fake, fault) = stream_with_refused_jogs(codes::TRAVEL_EXCEEDED, 1);
        let e = fault.expect("a fault");
        let text = e.to_string();
        assert!(
            text.contains("refused a jog segment") && text.contains("error:15"),
            "{text}"
        );
    }

    // A report with a digit changed on the line still parses; one that moves an axis further
    // than twice its rate allows is counted as unparsed and never becomes the feedback.
    #[test]
    fn a_garbled_report_that_still_parses_is_not_taken() {
        let (mut d, fake, clock, axes) = rig(GrblConfig::default());
        d.connect([&axes[0], &axes[1]]).expect("connect");
        let mut seen = Vec::new();
        for i in 0..100 {
            let t = f64::from(i) * 0.02;
            {
                let mut s = fake.inner.lock().expect("lock");
                s.mpos = [0.5 * t, 0.0];
                if i == 50 {
                    // 78 mm off on lift, as seen from grbl-sim.
                    s.glitch = Some([0.5 * t, 78.0]);
                }
            }
            d.send_tick(moves([400.0 * t, 0.0])).expect("send");
            let r = d.finish_tick().expect("no fault");
            if let TickReply::Feedback(fb) = r {
                seen.push(fb.positions_usteps);
            }
            clock.advance(Duration::from_millis(20));
        }
        let c = d.counters();
        assert_eq!(c.reports_unparsed, 1, "{c:?}");
        assert!(c.reports_parsed >= 35, "{c:?}");
        // Lift stays at 0 in every feedback (78 mm would be 62 400 microsteps).
        assert!(seen.iter().all(|p| p[1] == 0), "{seen:?}");
    }

    // A change that persists (two reports in a row that agree) is GRBL's word: taken after
    // one rejection, so a wrong reference cannot make every later report look garbled.
    #[test]
    fn a_jump_that_persists_is_taken_after_one_report() {
        let (mut d, fake, clock, axes) = rig(GrblConfig::default());
        d.connect([&axes[0], &axes[1]]).expect("connect");
        for i in 0..100 {
            let t = f64::from(i) * 0.02;
            // Lift jumps by 50 mm at tick 50 and stays there.
            let lift_mm = if i >= 50 { 50.0 } else { 0.0 };
            fake.inner.lock().expect("lock").mpos = [0.5 * t, lift_mm];
            d.send_tick(moves([400.0 * t, 0.0])).expect("send");
            d.finish_tick().expect("no fault");
            clock.advance(Duration::from_millis(20));
        }
        assert_eq!(d.counters().reports_unparsed, 1, "{:?}", d.counters());
        let lift = d.last_status().expect("status").position_usteps[1];
        assert_eq!(lift, 50.0 * 800.0);
    }

    /// GRBL homes both of controller A's axes (level X, lift Y) at a seek rate of 480 mm/min.
    fn homing_config() -> GrblConfig {
        GrblConfig {
            homing: Some(GrblHoming {
                slots: [true, true],
                seek_per_min: 480.0,
            }),
            ..GrblConfig::default()
        }
    }

    /// A board set up for homing, in its alarm lock, whose `$H` is answered after `polls` empty
    /// reads with `answer` (None: `ok`, leaving the machine 1 mm above the switches of its 400
    /// and 75 mm travels, as GRBL sets it: -$13N + $27). Connected, both slots asked to home.
    fn homing_board(
        polls: u32,
        answer: Option<&'static str>,
    ) -> (GrblDriver<Fake>, Fake, ManualClock) {
        let (mut d, fake, clock, axes) = rig(homing_config());
        {
            let mut s = fake.inner.lock().expect("lock");
            s.state = Some("Alarm");
            s.mpos = [12.0, 3.0];
            s.track_g92 = true;
            s.home_polls = polls;
            s.home_answer = answer;
            s.home_mpos = [-399.0, -74.0];
        }
        d.connect([&axes[0], &axes[1]])
            .expect("connect in the alarm lock, which $H clears");
        d.home(AxisSlot::One, 1).expect("home level");
        d.home(AxisSlot::Two, 1).expect("home lift");
        (d, fake, clock)
    }

    /// Queries every 20 ms until a fault or `HOMED` on slot 1; returns the feedbacks seen.
    fn query_until_homed(
        d: &mut GrblDriver<Fake>,
        clock: &ManualClock,
    ) -> Result<Vec<Feedback>, DriverError> {
        let mut seen = Vec::new();
        for _ in 0..200 {
            let fb = d.query()?;
            seen.push(fb);
            if fb.status[0].has(AxisStatus::HOMED) {
                break;
            }
            clock.advance(Duration::from_millis(20));
        }
        Ok(seen)
    }

    // `home = "grbl"`: connect leaves the alarm lock and the position alone, one `$H` homes both
    // slots, no `?` is sent while it runs (GRBL answers none inside its cycle), and after its
    // `ok` the G92 declares each axis 1 mm (the pull-off, 800 steps) above its lower switch at
    // travel_min = 0 mm.
    #[test]
    fn grbl_homing_sends_one_dollar_h_then_declares_the_pulled_off_position() {
        let (mut d, fake, clock) = homing_board(10, None);
        let seen = query_until_homed(&mut d, &clock).expect("homes");
        let (last, running) = seen.split_last().expect("feedback");
        assert!(running.len() >= 10, "{seen:?}");
        for fb in running {
            for st in fb.status {
                assert!(
                    st.has(AxisStatus::HOMING) && !st.has(AxisStatus::HOMED),
                    "{fb:?}"
                );
                assert!(!st.has(AxisStatus::ESTOP), "{fb:?}");
            }
        }
        assert_eq!(last.positions_usteps, [800, 800]);
        for st in last.status {
            assert!(
                st.has(AxisStatus::HOMED) && !st.has(AxisStatus::HOMING),
                "{last:?}"
            );
        }
        let p = paper_platform();
        for a in &p[..2] {
            let a = a.validate().expect("valid");
            assert_eq!(homed_position_usteps(&a), Some(800));
        }
        let s = fake.inner.lock().expect("lock");
        assert_eq!(s.queries_while_homing, 0);
        let lines = &s.lines;
        assert_eq!(lines.iter().filter(|l| *l == "$H").count(), 1, "{lines:?}");
        assert!(!lines.iter().any(|l| l == "$X"), "{lines:?}");
        let g92: Vec<&String> = lines.iter().filter(|l| l.starts_with("G92")).collect();
        assert_eq!(g92, ["G92 X1.000 Y1.000"], "{lines:?}");
        drop(s);
        // Homed stays said; the stream then starts from the homed position.
        let fb = d.query().expect("query");
        assert!(fb.status[1].has(AxisStatus::HOMED), "{fb:?}");
        d.send_tick(moves([900.0, 800.0])).expect("streams");
        d.finish_tick().expect("no fault");
    }

    // A failed cycle (ALARM:6-9, then GRBL's `ok` and banner) is a controller fault naming the
    // alarm and its meaning; the link stays faulted.
    #[test]
    fn grbl_homing_alarms_are_faults_named_by_their_meaning() {
        for (code, words) in [
            (6, "the homing cycle was reset"),
            (7, "the safety door opened"),
            (8, "pulling off did not release the limit switch"),
            (9, "no limit switch found"),
        ] {
            let answer: &'static str = Box::leak(
                format!("ALARM:{code}\r\nok\r\n\r\nGrbl 1.1h ['$' for help]\r\n").into_boxed_str(),
            );
            let (mut d, _fake, clock) = homing_board(3, Some(answer));
            let e = query_until_homed(&mut d, &clock).expect_err("a fault");
            let text = e.to_string();
            assert!(matches!(e, DriverError::Controller(_)), "{e:?}");
            assert!(
                text.contains(&format!("ALARM:{code}")) && text.contains(words),
                "{text}"
            );
            assert!(d.query().is_err(), "sticky");
        }
        // `$H` refused: homing off on the board.
        let (mut d, _fake, clock) = homing_board(0, Some("error:5\r\n"));
        let text = query_until_homed(&mut d, &clock)
            .expect_err("refused")
            .to_string();
        assert!(
            text.contains("refused `$H`") && text.contains("error:5"),
            "{text}"
        );
    }

    // A stop while `$H` runs is a soft reset (GRBL ignores a feed hold in its cycle), confirmed
    // by the banner; queries are then status queries again.
    #[test]
    fn a_stop_while_grbl_homes_is_a_confirmed_soft_reset() {
        let (mut d, fake, _clock) = homing_board(1000, None);
        d.query().expect("homing");
        d.stop().expect("the reset is confirmed");
        let fb = d.query().expect("a status report");
        assert!(
            fb.status[0].has(AxisStatus::ESTOP),
            "Alarm after ALARM:6: {fb:?}"
        );
        assert!(!fb.status[0].has(AxisStatus::HOMING), "{fb:?}");
        assert_eq!(fake.inner.lock().expect("lock").pending_home, None);
    }

    // A board not set up for homing is refused at connect with the lines of $22-$27; a driver
    // without GRBL homing refuses to home.
    #[test]
    fn homing_needs_22_to_27_and_a_homing_config() {
        let (mut d, fake, _clock, axes) = rig(GrblConfig::default());
        assert!(matches!(
            d.home(AxisSlot::One, 100),
            Err(DriverError::Refused(_))
        ));
        let dump = fake.inner.lock().expect("lock").dump.clone();
        let mut d = GrblDriver::new(fake.clone(), homing_config(), Arc::new(ManualClock::new()));
        fake.inner.lock().expect("lock").dump = dump;
        let text = d
            .connect([&axes[0], &axes[1]])
            .expect_err("refused")
            .to_string();
        // 480 mm/min seek (8 mm/s, half the 16 mm/s limit), a tenth of it to locate, X and Y
        // (bits 0 and 1) toward their lower switch, GRBL's debounce and pull-off.
        for line in [
            "$22=1",
            "$23=3",
            "$24=48.000",
            "$25=480.000",
            "$26=250",
            "$27=1.000",
        ] {
            assert!(text.lines().any(|l| l == line), "{line} missing: {text}");
        }
    }
}
