//! Status reports: polling, the feedback they give, the lag and following error derived from
//! them, the health checks (dead line, lag bound, stall) and the report for the log.

use super::{BufferState, GrblDriver, GrblState, STATUS_QUERY, StatusReport};
use crate::driver::{ControllerReport, DriverError, DriverKind};
use crate::protocol::{AxisStatus, Feedback};
use crate::transport::Transport;

/// The latest status report, converted, with what the driver derived from it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GrblStatus {
    /// Clock time the report describes (when its `?` was sent), s.
    pub t_s: f64,
    /// GRBL's state.
    pub state: GrblState,
    /// Platform positions (GRBL work position), microsteps.
    pub position_usteps: [f64; 2],
    /// GRBL machine positions of the two axes, mm or deg.
    pub mpos_units: [f64; 2],
    /// GRBL's feed, mm/min or deg/min.
    pub feed_per_min: Option<f64>,
    /// GRBL's free planner blocks and receive-buffer bytes.
    pub buffer: Option<BufferState>,
    /// Bytes sent and not yet answered when the report was read.
    pub in_flight_bytes: usize,
    /// This report's own lag, s, where the stream moved enough to tell.
    pub lag_raw_s: Option<f64>,
    /// The smoothed lag estimate after this report, s.
    pub lag_s: Option<f64>,
    /// Target at the report's time minus reported position, microsteps, while streaming.
    pub following_error_usteps: Option<[f64; 2]>,
}

/// What the status reports told of GRBL, and when the next is due.
#[derive(Debug, Default)]
pub(super) struct Reports {
    pub(super) last_status: Option<GrblStatus>,
    pub(super) state_seen: Option<GrblState>,
    pub(super) fresh: bool,
    pub(super) wco: [f64; 3],
    pub(super) poll_sent_s: Option<f64>,
    pub(super) next_poll_s: f64,
    pub(super) last_report_s: f64,
    /// The last report taken for garbled: (time, position), microsteps.
    pub(super) rejected: Option<(f64, [f64; 2])>,
    pub(super) last_moved: Option<(f64, [f64; 2])>,
}

impl<T: Transport> GrblDriver<T> {
    /// How far a report may move an axis from the last one, microsteps: twice its rate limit
    /// over the time between the polls plus 0.1 s (a reply's own delay on the line), and 10
    /// microsteps. GRBL's status reports carry no checksum, and one with a digit changed
    /// still parses (seen from grbl-sim: a lift reported at 111.5 mm between two reports at
    /// 33.7 and 33.5 mm); such a report must not become the feedback.
    ///
    /// A report that is far from the last one taken but near the one rejected before it is
    /// taken: two in a row that agree are GRBL's word (a work offset that changed, say), not
    /// noise, so one wrong reference cannot make every later report look garbled.
    pub(super) fn implausible_jump(&self, pos: [f64; 2], t_s: f64) -> Option<String> {
        let prev = self.reports.last_status?;
        let why = self.jump_from(prev.t_s, prev.position_usteps, pos, t_s)?;
        match self.reports.rejected {
            Some((t0, p0)) if self.jump_from(t0, p0, pos, t_s).is_none() => None,
            _ => Some(why),
        }
    }

    /// Why `pos` at `t_s` cannot follow `from` at `t0_s`, if it cannot.
    pub(super) fn jump_from(
        &self,
        t0_s: f64,
        from: [f64; 2],
        pos: [f64; 2],
        t_s: f64,
    ) -> Option<String> {
        let link = self.linked.as_ref()?;
        let dt = (t_s - t0_s).max(0.0) + 0.1;
        (0..2).find_map(|i| {
            let moved = (pos[i] - from[i]).abs();
            let bound = 2.0 * link.max_rate_usteps_per_s[i] * dt + 10.0;
            (moved > bound).then(|| {
                format!(
                    "axis {} moved {moved:.0} microsteps in {:.3} s, more than the {bound:.0} its rate allows",
                    link.letters[i].letter(),
                    dt - 0.1
                )
            })
        })
    }

    /// A report taken as GRBL's word: its state and work offset are kept, and it counts.
    pub(super) fn accept_report(&mut self, state: GrblState, wco: [f64; 3], now: f64) {
        self.reports.state_seen = Some(state);
        self.reports.wco = wco;
        self.reports.last_report_s = now;
        self.counters.reports_parsed += 1;
    }

    /// Takes a parsed report: the feedback, the lag and the following error; `Err` (the
    /// report is not used) where it cannot be true ([`GrblDriver::implausible_jump`]).
    pub(super) fn on_status(&mut self, r: &StatusReport) -> Result<(), String> {
        let now = self.now_s();
        let t = self.reports.poll_sent_s.take().unwrap_or(now);
        let wco = r.wco.unwrap_or(self.reports.wco);
        let mpos = match (r.mpos, r.wpos) {
            (Some(m), _) => m,
            (None, Some(w)) => [w[0] + wco[0], w[1] + wco[1], w[2] + wco[2]],
            (None, None) => return Err("no position".into()), // parse_status refuses this
        };
        let Some(link) = &self.linked else {
            self.accept_report(r.state, wco, now);
            self.reports.fresh = true;
            return Ok(());
        };
        let mut mpos_units = [0.0; 2];
        let mut pos = [0.0; 2];
        for i in 0..2 {
            let g = link.letters[i].index();
            mpos_units[i] = mpos[g];
            pos[i] = link.units[i].to_usteps(mpos[g] - wco[g]);
        }
        let min_speed = link.min_speed_usteps_per_s;
        if self.stream.streaming
            && let Some(why) = self.implausible_jump(pos, t)
        {
            self.reports.rejected = Some((t, pos));
            return Err(why);
        }
        self.reports.rejected = None;
        self.accept_report(r.state, wco, now);
        let mut status = GrblStatus {
            t_s: t,
            state: r.state,
            position_usteps: pos,
            mpos_units,
            feed_per_min: r.feed_per_min,
            buffer: r.buffer,
            in_flight_bytes: self.stream.counter.bytes(),
            lag_raw_s: None,
            lag_s: self.lag.lag_s,
            following_error_usteps: None,
        };
        if self.stream.streaming {
            self.on_stream_status(r.state, t, pos, min_speed, &mut status);
        }
        self.reports.last_status = Some(status);
        self.report = Some(self.report_of(&status));
        self.reports.fresh = true;
        Ok(())
    }

    /// The part of [`on_status`](Self::on_status) that only a stream has: the following
    /// error, the lag and its control, dropped motion and the stall watch, for the report at
    /// `t` (s) at `pos` (microsteps); `min_speed` is the link's, microsteps/s.
    fn on_stream_status(
        &mut self,
        state: GrblState,
        t: f64,
        pos: [f64; 2],
        min_speed: f64,
        status: &mut GrblStatus,
    ) {
        let c = &self.config;
        if let Some(target) = self.stream.history.at(t - c.lead_s) {
            let fe = [target[0] - pos[0], target[1] - pos[1]];
            status.following_error_usteps = Some(fe);
            self.counters.following_sq_sum_usteps2[0] += fe[0] * fe[0];
            self.counters.following_sq_sum_usteps2[1] += fe[1] * fe[1];
            self.counters.following_n += 1;
        }
        let hint = t - self.lag.lag_s.unwrap_or(c.lead_s);
        let window_start = t - c.max_lag_s - c.stall_s;
        let matched = self
            .stream
            .history
            .match_position(pos, window_start, t, hint, 2.0)
            .filter(|m| m.speed_usteps_per_s >= min_speed);
        if let Some(m) = matched {
            let raw = t - m.t_s;
            status.lag_raw_s = Some(raw);
            let lag = self.lag.update(raw, t, c);
            status.lag_s = Some(lag);
            self.counters.lag_n += 1;
            self.counters.lag_sum_s += lag;
            self.counters.max_lag_s = self.counters.max_lag_s.max(lag);
        }
        self.check_dropped_motion(state, status.buffer, pos);
        // Stall: the position frozen for stall_s while the targets moved.
        match self.reports.last_moved {
            Some((_, p)) if (pos[0] - p[0]).abs() < 1.5 && (pos[1] - p[1]).abs() < 1.5 => {}
            _ => self.reports.last_moved = Some((t, pos)),
        }
    }

    /// `status` for the log, in GRBL's units.
    pub(super) fn report_of(&self, status: &GrblStatus) -> ControllerReport {
        let units = self.linked.as_ref().map(|l| &l.units);
        let to_units = |i: usize, v: f64| units.map_or(v, |u| u[i].to_units(v));
        ControllerReport {
            driver: DriverKind::Grbl,
            n: self.counters.reports_parsed,
            t_s: status.t_s,
            state: status.state.name(),
            planner_blocks_free: status.buffer.map(|b| b.planner_blocks_free),
            rx_bytes_free: status.buffer.map(|b| b.rx_bytes_free),
            in_flight_bytes: u32::try_from(status.in_flight_bytes).unwrap_or(u32::MAX),
            feed_per_min: status.feed_per_min,
            units: units.map_or(["?"; 2], |u| [u[0].unit, u[1].unit]),
            machine_position: status.mpos_units,
            position: [
                to_units(0, status.position_usteps[0]),
                to_units(1, status.position_usteps[1]),
            ],
            following_error: status
                .following_error_usteps
                .map(|fe| [to_units(0, fe[0]), to_units(1, fe[1])]),
            lag_raw_s: status.lag_raw_s,
            lag_s: status.lag_s,
            feed_scale: self.lag.feed_scale,
            counts: crate::driver::ReportCounts {
                reports_unparsed: self.counters.reports_unparsed,
                errors: self.counters.errors,
                segments_skipped: self.counters.segments_skipped,
                dry_restarts: self.counters.dry_restarts,
            },
        }
    }

    pub(super) fn poll_if_due(&mut self, now: f64) -> Result<(), DriverError> {
        if now < self.reports.next_poll_s {
            return Ok(());
        }
        let period = 1.0 / self.config.poll_hz;
        // At most one `?` outstanding; one unanswered for two periods is given up.
        if self
            .reports
            .poll_sent_s
            .is_some_and(|sent| now - sent < 2.0 * period)
        {
            return Ok(());
        }
        self.transport.send(&[STATUS_QUERY])?;
        self.reports.poll_sent_s = Some(now);
        self.reports.next_poll_s += period;
        if self.reports.next_poll_s < now {
            self.reports.next_poll_s = now + period;
        }
        Ok(())
    }

    /// Dead line, lag bound and stall.
    pub(super) fn check_health(&mut self, now: f64) -> Result<(), DriverError> {
        if let Some(e) = self.stream.dropped_motion.take() {
            return Err(e);
        }
        let c = &self.config;
        let silent = now - self.reports.last_report_s;
        if silent > c.dead_after_s {
            return Err(DriverError::Dead(format!(
                "no status report from GRBL for {silent:.2} s (bound {} s, polled at {} Hz)",
                c.dead_after_s, c.poll_hz
            )));
        }
        if let Some(lag) = self.lag.lag_s.filter(|lag| *lag > c.max_lag_s) {
            return Err(DriverError::Dead(format!(
                "GRBL runs {lag:.2} s behind its targets (bound {} s)",
                c.max_lag_s
            )));
        }
        let stalled = match (self.reports.last_moved, self.reports.last_status) {
            (Some((since, p)), Some(st)) if st.t_s - since > c.stall_s => Some((since, p, st)),
            _ => None,
        };
        if let Some((since, p, st)) = stalled {
            // Did the targets of the stall window move away from where GRBL stands?
            let mut moved = 0.0f64;
            let mut t = since;
            while t <= st.t_s {
                if let Some(q) = self.stream.history.at(t) {
                    moved = moved.max((q[0] - p[0]).abs()).max((q[1] - p[1]).abs());
                }
                t += 0.05;
            }
            if moved > 10.0 {
                let feed = st.feed_per_min.map_or("?".to_string(), |f| format!("{f}"));
                return Err(DriverError::Dead(format!(
                    "GRBL stopped following: its position has not changed for {:.2} s (state {}, feed {feed}/min) while its targets moved up to {moved:.0} microsteps away",
                    st.t_s - since,
                    st.state.name()
                )));
            }
        }
        Ok(())
    }

    pub(super) fn feedback(&self) -> Feedback {
        let Some(st) = &self.reports.last_status else {
            return Feedback {
                positions_usteps: [0; 2],
                status: [AxisStatus(0); 2],
            };
        };
        let mut flags = 0u8;
        if st.state != GrblState::Sleep {
            flags |= AxisStatus::ENABLED;
        }
        if st.state.is_moving() {
            flags |= AxisStatus::MOVING;
        }
        if st.state == GrblState::Alarm {
            flags |= AxisStatus::ESTOP;
        }
        if st.state == GrblState::Home {
            flags |= AxisStatus::HOMING;
        }
        if self.homing.is_some() {
            // `$H` runs: GRBL reports nothing, and the alarm lock it clears is no stop.
            flags = (flags | AxisStatus::ENABLED | AxisStatus::MOVING | AxisStatus::HOMING)
                & !AxisStatus::ESTOP;
        }
        let to_i32 = |v: f64| {
            let r = v.round();
            if r >= f64::from(i32::MAX) {
                i32::MAX
            } else if r <= f64::from(i32::MIN) {
                i32::MIN
            } else {
                r as i32
            }
        };
        Feedback {
            positions_usteps: st.position_usteps.map(to_i32),
            status: [0, 1].map(|i| {
                AxisStatus(if self.homed[i] {
                    flags | AxisStatus::HOMED
                } else {
                    flags
                })
            }),
        }
    }
}
