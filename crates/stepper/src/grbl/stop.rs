//! The wait of a stop or a disable.

use std::time::Duration;

use super::reader::Event;
use super::{GrblDriver, STATUS_QUERY, codes};
use crate::driver::DriverError;
use crate::transport::Transport;

/// What a stop or a disable waits for ([`GrblDriver::settle`]).
pub(super) struct SettleWait {
    /// What GRBL must do, for the timeout's text (`come to rest`).
    pub(super) goal: &'static str,
    /// What was sent, for the timeout's text.
    pub(super) after: &'static str,
    /// Status poll period while waiting, s.
    pub(super) poll_s: f64,
    /// Simulated time's step per round.
    pub(super) nap: Duration,
    /// The command whose `error:N` answer ends the wait as a fault (None: errors expected).
    pub(super) refused: Option<&'static str>,
}

impl<T: Transport> GrblDriver<T> {
    /// The wait of a stop or a disable: polls `?` every `wait.poll_s` and reads what arrives
    /// until `settled(self, a report came in this round)` says GRBL got there, or faults after
    /// [`GrblTimeouts::stop_timeout_s`]. An `ALARM:N` ends the wait as a fault; `error:N` does
    /// too where `wait.refused` names the command it would answer.
    ///
    /// [`GrblTimeouts::stop_timeout_s`]: super::GrblTimeouts::stop_timeout_s
    pub(super) fn settle(
        &mut self,
        wait: &SettleWait,
        mut settled: impl FnMut(&mut Self, bool) -> Result<bool, DriverError>,
    ) -> Result<(), DriverError> {
        let deadline = self.now_s() + self.config.timeouts.stop_timeout_s;
        let mut next_query = self.now_s();
        loop {
            let now = self.now_s();
            if now >= deadline {
                let st = self
                    .reports
                    .last_status
                    .map_or("no report", |s| s.state.name());
                return Err(DriverError::Dead(format!(
                    "GRBL did not {} within {} s of {} (last state {st})",
                    wait.goal, self.config.timeouts.stop_timeout_s, wait.after
                )));
            }
            if now >= next_query {
                self.reports.poll_sent_s = Some(now);
                self.transport.send(&[STATUS_QUERY])?;
                next_query = now + wait.poll_s;
            }
            self.pump(Duration::from_millis(10))?;
            let mut reported = false;
            while let Some(e) = self.reader.events.pop_front() {
                match e {
                    Event::Alarm(c) => {
                        return Err(DriverError::Controller(codes::describe_alarm(c)));
                    }
                    Event::Error(c) => {
                        if let Some(cmd) = wait.refused {
                            return Err(DriverError::Controller(format!(
                                "GRBL refused `{cmd}`: {}",
                                codes::describe_error(c)
                            )));
                        }
                    }
                    Event::Status => reported = true,
                    _ => {}
                }
            }
            if settled(self, reported)? {
                return Ok(());
            }
            if self.clock.is_simulated() {
                self.clock.sleep_until(self.clock.now() + wait.nap);
            }
        }
    }
}
