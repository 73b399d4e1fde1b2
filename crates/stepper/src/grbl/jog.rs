//! The jog stream: one segment per period toward the newest target, character counting,
//! the answers to the segments, dry restarts and motion GRBL accepted and did not make.

use std::collections::VecDeque;

use super::lag::LagControl;
use super::reader::Event;
use super::{
    BufferState, CharCounter, DROPPED_BLOCKS, DROPPED_SHORT_USTEPS, GrblConfig, GrblDriver,
    GrblState, REFUSED_IN_A_ROW_FAULT, TargetHistory, TimedTarget, codes, segment_feed_per_min,
    stream,
};
use crate::driver::DriverError;
use crate::transport::Transport;
use stream::LineBuf;

/// A dry restart under way: GRBL answered a jog segment with `error:8`.
#[derive(Debug, Clone, Copy)]
pub(super) struct DryRestart {
    since_s: f64,
    /// Status reports parsed when the `error:8` arrived: only a later one tells the state after.
    reports_at: u64,
}

/// Planner blocks of GRBL on an Uno (`Bf:15,...` when its planner is empty).
const PLANNER_BLOCKS: u16 = 15;

/// Jog targets awaiting an answer that the driver keeps, to know the target of each `ok`
/// (GRBL's 128-byte buffer holds three or four jog lines; the rest of a longer queue would be
/// left untracked rather than allocated for in the stream).
const SENT_TARGETS_MAX: usize = 16;

/// The jog stream: what was sent, what is awaiting its answer and the targets handed over.
pub(super) struct JogStream {
    /// Bytes and lines sent and not yet answered (character counting).
    pub(super) counter: CharCounter,
    /// The targets handed over, with their times.
    pub(super) history: TargetHistory,
    /// The jog line being written.
    pub(super) line: LineBuf,
    pub(super) next_segment_s: f64,
    pub(super) last_sent: Option<TimedTarget>,
    pub(super) streaming: bool,
    pub(super) ticking: bool,
    pub(super) dry_restart: Option<DryRestart>,
    /// Jog segments refused since the last `ok` (see [`REFUSED_IN_A_ROW_FAULT`]).
    pub(super) refused_in_row: u32,
    /// Targets of the jog segments awaiting an answer, in order, microsteps.
    pub(super) sent_targets: VecDeque<[f64; 2]>,
    /// Target of the last jog segment GRBL accepted (`ok`), microsteps.
    pub(super) last_accepted: Option<[f64; 2]>,
    /// Motion GRBL accepted and did not make ([`GrblDriver::check_dropped_motion`]): the
    /// fault for the next health check.
    pub(super) dropped_motion: Option<DriverError>,
}

impl JogStream {
    /// An idle stream for `config`.
    pub(super) fn new(config: &GrblConfig) -> Self {
        let keep = config.max_lag_s + config.stall_s + config.lead_s + 1.0;
        let rx_limit = config.rx_limit_bytes;
        Self {
            counter: CharCounter::new(rx_limit),
            history: TargetHistory::new(keep),
            line: LineBuf::default(),
            next_segment_s: 0.0,
            last_sent: None,
            streaming: false,
            ticking: false,
            dry_restart: None,
            refused_in_row: 0,
            sent_targets: VecDeque::with_capacity(SENT_TARGETS_MAX),
            last_accepted: None,
            dropped_motion: None,
        }
    }

    /// Starts the stream over at `now` from `pos`, microsteps.
    fn reset(&mut self, now: f64, pos: [f64; 2]) {
        self.history.clear();
        self.history.push(TimedTarget {
            t_s: now,
            usteps: pos,
        });
        self.last_sent = Some(TimedTarget {
            t_s: now,
            usteps: pos,
        });
        self.next_segment_s = now;
        self.ticking = false;
        self.dry_restart = None;
        self.refused_in_row = 0;
        self.sent_targets.clear();
        self.last_accepted = None;
        self.dropped_motion = None;
        self.streaming = false;
    }
}

impl<T: Transport> GrblDriver<T> {
    /// `error:8` to a jog segment while streaming. GRBL 1.1 appends a `$J=` that arrives in
    /// Jog state without starting the stepper; if the stepper ran out of blocks while that
    /// line was being parsed, the cycle-stop that follows puts GRBL in Idle with the block
    /// queued, its auto cycle start runs the queue as a cycle (`Run`), and every `$J=` until it
    /// is idle again is refused with `error:8` (protocol.c, jog.c). What GRBL then executes is
    /// the jog segments it had already accepted, so the stream is held, not faulted, until a
    /// later report shows Idle or Jog with every line answered; past
    /// [`GrblTimeouts::stop_timeout_s`](super::GrblTimeouts::stop_timeout_s) it is a fault (`check_dry_restart`).
    pub(super) fn on_dry_restart(&mut self) {
        self.counters.segments_refused += 1;
        if self.stream.dry_restart.is_none() {
            self.counters.dry_restarts += 1;
            tracing::warn!(
                "GRBL's planner ran dry as a jog segment arrived: it runs its queued jog as a \
                 cycle and refused the segment (error:8); holding the stream until it is idle"
            );
            self.stream.dry_restart = Some(DryRestart {
                since_s: self.now_s(),
                reports_at: self.counters.reports_parsed,
            });
        }
    }

    /// Ends a dry restart once GRBL is back in Idle or Jog with every line answered (the next
    /// segment then covers the way from its reported position in one period, capped by
    /// GRBL at its `$11N` rates), or faults when that takes longer than `stop_timeout_s`.
    pub(super) fn check_dry_restart(&mut self, now: f64) -> Result<(), DriverError> {
        let Some(r) = self.stream.dry_restart else {
            return Ok(());
        };
        let state = self.reports.last_status.map(|s| s.state);
        let answered =
            self.stream.counter.lines() == 0 && self.counters.reports_parsed > r.reports_at;
        if answered && matches!(state, Some(GrblState::Idle | GrblState::Jog)) {
            let pos = self
                .reports
                .last_status
                .map_or([0.0; 2], |s| s.position_usteps);
            self.stream.last_sent = Some(TimedTarget {
                t_s: now - self.config.segment_s,
                usteps: pos,
            });
            self.stream.dry_restart = None;
            return Ok(());
        }
        if now - r.since_s > self.config.timeouts.stop_timeout_s {
            return Err(DriverError::Dead(format!(
                "GRBL ran its queued jog as a cycle after its planner ran dry (error:8) and was \
                 not idle again within {} s (state {})",
                self.config.timeouts.stop_timeout_s,
                state.map_or("no report", |s| s.name())
            )));
        }
        Ok(())
    }

    /// Starts the stream, the report times and the lag controller over at `now` from `pos`,
    /// microsteps.
    pub(super) fn reset_stream(&mut self, now: f64, pos: [f64; 2]) {
        self.stream.reset(now, pos);
        self.reports.next_poll_s = now;
        self.reports.last_report_s = now;
        self.lag = LagControl::new();
        self.reports.last_moved = None;
    }

    pub(super) fn emit_segment(&mut self, now: f64, target: [f64; 2]) -> Result<(), DriverError> {
        let Some(link) = &self.linked else {
            return Ok(());
        };
        if self.stream.dry_restart.is_some() {
            self.counters.segments_held += 1;
            return Ok(());
        }
        let last = self.stream.last_sent.unwrap_or(TimedTarget {
            t_s: now,
            usteps: target,
        });
        if (target[0] - last.usteps[0]).abs() < 0.5 && (target[1] - last.usteps[1]).abs() < 0.5 {
            // No motion this period: an implicit empty segment, so the next one's feed is
            // computed over one period, not over the whole rest.
            self.stream.last_sent = Some(TimedTarget {
                t_s: now,
                usteps: last.usteps,
            });
            self.counters.segments_idle += 1;
            return Ok(());
        }
        let from = [
            link.units[0].to_units(last.usteps[0]),
            link.units[1].to_units(last.usteps[1]),
        ];
        let to = [
            link.units[0].to_units(target[0]),
            link.units[1].to_units(target[1]),
        ];
        let feed = segment_feed_per_min(from, to, now - last.t_s, self.lag.feed_scale);
        let len = stream::write_jog_line(
            &mut self.stream.line,
            link.letters,
            [&link.units[0], &link.units[1]],
            to,
            feed,
        )
        .map_err(|_| DriverError::Refused("a jog line does not fit 128 bytes".into()))?;
        if !self.stream.counter.fits(len) {
            self.counters.segments_skipped += 1;
            return Ok(());
        }
        tracing::trace!(
            target: "grbl::wire",
            "{} > {}",
            self.wire_name,
            String::from_utf8_lossy(self.stream.line.as_bytes()).trim_end()
        );
        self.transport.send(self.stream.line.as_bytes())?;
        self.stream.counter.sent(len);
        if self.stream.sent_targets.len() < SENT_TARGETS_MAX {
            self.stream.sent_targets.push_back(target);
        }
        self.counters.segments_sent += 1;
        self.counters.max_in_flight_bytes = self
            .counters
            .max_in_flight_bytes
            .max(self.stream.counter.bytes());
        self.stream.last_sent = Some(TimedTarget {
            t_s: now,
            usteps: target,
        });
        self.stream.streaming = true;
        Ok(())
    }

    /// Handles the events the streaming path sees; the first fault ends it.
    pub(super) fn stream_events(&mut self) -> Result<(), DriverError> {
        while let Some(e) = self.reader.events.pop_front() {
            match e {
                Event::Ok => self.stream.refused_in_row = 0,
                Event::Status | Event::Setting(..) => {}
                // Counted and held by `on_dry_restart`.
                Event::Error(codes::IDLE_ERROR) if self.stream.dry_restart.is_some() => {}
                Event::Error(c) => {
                    self.stream.refused_in_row += 1;
                    if c == codes::TRAVEL_EXCEEDED
                        || self.stream.refused_in_row >= REFUSED_IN_A_ROW_FAULT
                    {
                        return Err(DriverError::Controller(format!(
                            "GRBL refused {}: {}",
                            if self.stream.refused_in_row > 1 {
                                format!("{} jog segments in a row", self.stream.refused_in_row)
                            } else {
                                "a jog segment".to_string()
                            },
                            codes::describe_error(c)
                        )));
                    }
                    tracing::warn!(
                        "GRBL refused one jog segment ({}): taken for a line garbled on the way; \
                         the next segment goes to the newer target",
                        codes::describe_error(c)
                    );
                }
                Event::Alarm(c) => return Err(DriverError::Controller(codes::describe_alarm(c))),
                Event::Banner(b) => {
                    return Err(DriverError::Controller(format!(
                        "GRBL reset itself mid-run (banner `Grbl {b}`)"
                    )));
                }
            }
        }
        Ok(())
    }

    /// Notes motion GRBL accepted and did not make, in two forms (a fault at the next health
    /// check). A planner that went from [`DROPPED_BLOCKS`] or more queued jogs to none between
    /// two reports with GRBL short of the last segment it accepted: the queued motion was
    /// dropped. And GRBL at rest (`Idle`, its planner empty, no line of ours unanswered) in two
    /// reports in a row at the same position, away from the last segment it accepted: GRBL plans
    /// each jog from where its plan ended, so at rest it stands at the last accepted target to
    /// within a step, and a board that does not has lost count of its own steps or ran a line
    /// changed on the way; either way the next absolute target would be made from a position
    /// that is not the reported one. Called with each report while streaming, before it
    /// becomes `last_status`.
    pub(super) fn check_dropped_motion(
        &mut self,
        state: GrblState,
        buffer: Option<BufferState>,
        pos: [f64; 2],
    ) {
        let queued = |b: Option<BufferState>| {
            b.map(|b| PLANNER_BLOCKS.saturating_sub(b.planner_blocks_free))
        };
        if self.stream.dry_restart.is_some() || self.stream.dropped_motion.is_some() {
            return;
        }
        let (Some(0), Some(end)) = (queued(buffer), self.stream.last_accepted) else {
            return;
        };
        let short = [(end[0] - pos[0]).abs(), (end[1] - pos[1]).abs()];
        if short.iter().all(|s| *s <= DROPPED_SHORT_USTEPS) {
            return;
        }
        let at_rest = |state: GrblState, buffer: Option<BufferState>, in_flight: usize| {
            state == GrblState::Idle && queued(buffer) == Some(0) && in_flight == 0
        };
        let before = self.reports.last_status;
        if at_rest(state, buffer, self.stream.counter.bytes())
            && before.is_some_and(|b| {
                at_rest(b.state, b.buffer, b.in_flight_bytes)
                    && (b.position_usteps[0] - pos[0]).abs() < 1.5
                    && (b.position_usteps[1] - pos[1]).abs() < 1.5
            })
        {
            self.stream.dropped_motion = Some(DriverError::Dead(format!(
                "GRBL came to rest off its plan: Idle with nothing queued, {:.0} and {:.0} \
                 microsteps from the last jog target it accepted (at rest GRBL stands at that \
                 target: it lost count of its steps or ran a line changed on the way)",
                short[0], short[1]
            )));
            return;
        }
        let Some(before) = queued(before.and_then(|s| s.buffer)) else {
            return;
        };
        if before >= DROPPED_BLOCKS {
            self.stream.dropped_motion = Some(DriverError::Controller(format!(
                "GRBL dropped its queued motion: its planner went from {before} queued jog \
                 segments to none between two reports, {:.0} and {:.0} microsteps short of the \
                 last segment it accepted (only a jog cancel or a reset drops queued motion, and \
                 a run sends neither)",
                short[0], short[1]
            )));
        }
    }
}
