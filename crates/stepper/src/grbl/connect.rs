//! The synchronous commands of connect and setup: a line and its `ok`, status queries outside
//! the stream, the soft reset and banner, and what the link knows of its two axes.

use std::time::Duration;

use super::reader::Event;
use super::{
    ExpectedSetting, GrblAxis, GrblDriver, GrblSettings, GrblState, GrblStatus, GrblUnits,
    SOFT_RESET, STATUS_QUERY, codes, expected_settings, grbl_axes, settings,
};
use crate::axis::Axis;
use crate::driver::DriverError;
use crate::transport::Transport;

#[derive(Debug, Clone)]
pub(super) struct Linked {
    pub(super) letters: [GrblAxis; 2],
    pub(super) units: [GrblUnits; 2],
    /// Vector speed below which the lag is not observable, microsteps/s.
    pub(super) min_speed_usteps_per_s: f64,
    /// Each axis's rate limit, microsteps/s: a report that moved an axis much faster was
    /// garbled on the line ([`GrblDriver::implausible_jump`]).
    pub(super) max_rate_usteps_per_s: [f64; 2],
    /// Each axis's neutral, GRBL units (mm or deg): the `G92` of a connect without homing.
    pub(super) neutral_units: [f64; 2],
    /// Where each axis stands after GRBL's `$H`, GRBL units: its lower switch plus the pull-off
    /// (`None`: no travel ends, never homed by GRBL).
    pub(super) homed_units: [Option<f64>; 2],
}

/// How long a status query outside the stream (connect, `query`) waits before it asks again, s.
const QUERY_RETRY_S: f64 = 0.25;

fn refused(e: impl std::fmt::Display) -> DriverError {
    DriverError::Refused(e.to_string())
}

impl<T: Transport> GrblDriver<T> {
    pub(super) fn send_line(&mut self, line: &str) -> Result<(), DriverError> {
        tracing::trace!(target: "grbl::wire", "{} > {line}", self.wire_name);
        let mut bytes = Vec::with_capacity(line.len() + 1);
        bytes.extend_from_slice(line.as_bytes());
        bytes.push(b'\n');
        self.transport.send(&bytes)?;
        self.stream.counter.sent(bytes.len());
        Ok(())
    }

    /// Sends `line` and waits for its `ok`; `error:N` and `ALARM:N` are errors. Settings lines
    /// that arrive meanwhile are collected into `settings`.
    pub(super) fn command(
        &mut self,
        line: &str,
        settings: Option<&mut GrblSettings>,
    ) -> Result<(), DriverError> {
        self.command_within(line, settings, self.config.timeouts.reply_timeout_s)
    }

    /// [`command`](Self::command) waiting at most `timeout_s` for its answer.
    pub(super) fn command_within(
        &mut self,
        line: &str,
        mut settings: Option<&mut GrblSettings>,
        timeout_s: f64,
    ) -> Result<(), DriverError> {
        self.send_line(line)?;
        let deadline = self.now_s() + timeout_s;
        loop {
            match self.next_event(deadline)? {
                Some(Event::Ok) => return Ok(()),
                Some(Event::Error(c)) => {
                    return Err(DriverError::Controller(format!(
                        "GRBL refused `{line}`: {}",
                        codes::describe_error(c)
                    )));
                }
                Some(Event::Alarm(c)) => {
                    return Err(DriverError::Controller(codes::describe_alarm(c)));
                }
                Some(Event::Setting(n, v)) => {
                    if let Some(s) = settings.as_deref_mut() {
                        s.push((n, v));
                    }
                }
                Some(Event::Banner(b)) => {
                    return Err(DriverError::Controller(format!(
                        "GRBL reset itself (banner `Grbl {b}`) while answering `{line}`"
                    )));
                }
                Some(Event::Status) => {}
                None => {
                    return Err(DriverError::Dead(format!(
                        "GRBL did not answer `{line}` within {timeout_s} s"
                    )));
                }
            }
        }
    }

    /// Sends `?` and waits for a report.
    pub(super) fn query_status(&mut self) -> Result<GrblStatus, DriverError> {
        let wait_s = self.config.dead_after_s.max(0.5);
        let deadline = self.now_s() + wait_s;
        // A report lost or garbled on the line (no checksum; seen from grbl-sim at connect) is
        // asked for again every QUERY_RETRY_S until the deadline.
        loop {
            self.reports.poll_sent_s = Some(self.now_s());
            self.transport.send(&[STATUS_QUERY])?;
            let round = (self.now_s() + QUERY_RETRY_S).min(deadline);
            let reported = loop {
                match self.next_event(round)? {
                    Some(Event::Status) => break true,
                    Some(Event::Alarm(c)) => {
                        return Err(DriverError::Controller(codes::describe_alarm(c)));
                    }
                    Some(_) => {}
                    None => break false,
                }
            };
            if reported {
                break;
            }
            if self.now_s() >= deadline {
                return Err(DriverError::Dead(format!(
                    "GRBL sent no status report within {wait_s} s"
                )));
            }
        }
        self.reports.fresh = false;
        self.reports.last_status.ok_or_else(|| {
            DriverError::Dead("GRBL sent a status report before the axes were known".into())
        })
    }

    /// Soft reset, banner (version checked), quiet, state; unlock where allowed.
    pub(super) fn reset_and_identify(&mut self) -> Result<(), DriverError> {
        // Drop whatever is waiting (a power-up banner, old answers).
        self.pump(Duration::from_millis(50))?;
        self.reader.events.clear();
        self.stream.counter.clear();
        let start = self.now_s();
        let deadline = start + self.config.timeouts.connect_timeout_s;
        let mut next_reset = start;
        let banner = loop {
            let now = self.now_s();
            if now >= deadline {
                return Err(DriverError::Dead(format!(
                    "no GRBL banner within {} s of a soft reset (0x18)",
                    self.config.timeouts.connect_timeout_s
                )));
            }
            if now >= next_reset {
                self.transport.send(&[SOFT_RESET])?;
                next_reset = now + 1.0;
            }
            if let Some(Event::Banner(b)) = self.next_event(next_reset.min(deadline))? {
                break b;
            }
        };
        let version = banner.split_whitespace().next().unwrap_or("").to_string();
        if !version.starts_with("1.1") {
            return Err(DriverError::Refused(format!(
                "the controller answered `Grbl {banner}`; this driver speaks GRBL 1.1"
            )));
        }
        self.reader.version = Some(version);
        // A second banner may follow (a power-up one overtaken by our reset): wait for quiet.
        let mut quiet_until = self.now_s() + 0.2;
        while self.now_s() < quiet_until {
            if let Some(Event::Banner(_)) = self.next_event(quiet_until)? {
                quiet_until = self.now_s() + 0.2;
            }
        }
        self.reader.events.clear();
        self.stream.counter.clear();
        let st = self.query_state()?;
        if st == GrblState::Alarm {
            if self.config.homing.is_some() {
                // GRBL's own homing clears its alarm lock: `$H` follows in the homing phase.
                return Ok(());
            }
            if !self.config.allow_unlock {
                return Err(DriverError::Refused(format!(
                    "GRBL is in its alarm lock after a reset ({}); home it or allow `$X` \
                     (allow_unlock, only with homing off)",
                    self.reader.last_message.as_deref().unwrap_or("no message")
                )));
            }
            self.command("$X", None)?;
        }
        Ok(())
    }

    /// GRBL's state from a fresh report (before the axes are known).
    pub(super) fn query_state(&mut self) -> Result<GrblState, DriverError> {
        let deadline = self.now_s() + self.config.timeouts.reply_timeout_s;
        self.transport.send(&[STATUS_QUERY])?;
        let mut got = None;
        while got.is_none() {
            let Some(e) = self.next_event(deadline)? else {
                return Err(DriverError::Dead(format!(
                    "GRBL sent no status report within {} s of `?`",
                    self.config.timeouts.reply_timeout_s
                )));
            };
            if e == Event::Status {
                got = Some(());
            }
        }
        // on_status keeps no state before connect; read it from the last line parsed.
        Ok(self.reports.state_seen.unwrap_or(GrblState::Idle))
    }

    /// `G92 X.. Y..`: the present position declared as `at` (GRBL units) on the two axes, with
    /// the decimals that resolve one step.
    pub(super) fn g92_line(&self, link: &Linked, at: [f64; 2]) -> String {
        let mut g92 = String::from("G92");
        for i in 0..2 {
            g92.push_str(&format!(
                " {}{:.*}",
                link.letters[i].letter(),
                link.units[i].decimals,
                at[i]
            ));
        }
        g92
    }

    pub(super) fn link_for(
        &self,
        axes: [&Axis; 2],
    ) -> Result<(Linked, Vec<ExpectedSetting>), DriverError> {
        self.config
            .validate()
            .map_err(|e| DriverError::Refused(e.to_string()))?;
        let letters = grbl_axes(self.config.axis_letters).map_err(refused)?;
        let expected = expected_settings(
            axes,
            self.config.axis_letters,
            self.config.settings_options(),
        )
        .map_err(refused)?;
        let units = axes.map(GrblUnits::of);
        let max_rate = f64::from(axes[0].max_rate_usteps_per_s())
            .hypot(f64::from(axes[1].max_rate_usteps_per_s()));
        Ok((
            Linked {
                letters,
                units,
                min_speed_usteps_per_s: 0.01 * max_rate,
                max_rate_usteps_per_s: axes.map(|a| f64::from(a.max_rate_usteps_per_s())),
                neutral_units: [0, 1].map(|i| units[i].to_units(axes[i].neutral_usteps() as f64)),
                homed_units: [0, 1].map(|i| {
                    settings::homed_position_usteps(axes[i]).map(|u| units[i].to_units(u as f64))
                }),
            },
            expected,
        ))
    }
}
