//! Reading GRBL's line: the receive buffer, each line classified into an [`Event`], and what
//! GRBL said on the way (version, last message, last error).

use std::collections::VecDeque;
use std::time::Duration;

use super::{GrblDriver, codes, parse_setting_line, parse_status};
use crate::driver::DriverError;
use crate::transport::{Transport, TransportError};

/// One line from GRBL, classified.
#[derive(Debug, Clone, PartialEq)]
pub(super) enum Event {
    Ok,
    Error(u16),
    Alarm(u16),
    Banner(String),
    Setting(u16, f64),
    Status,
}

/// What arrives from GRBL: the receive buffer, its classified lines, and what GRBL said.
pub(super) struct Reader {
    pub(super) rx: Vec<u8>,
    pub(super) events: VecDeque<Event>,
    pub(super) version: Option<String>,
    pub(super) last_message: Option<String>,
    pub(super) last_error: Option<u16>,
}

impl Reader {
    /// An empty reader (its buffers allocated once, here).
    pub(super) fn new() -> Self {
        Self {
            rx: Vec::with_capacity(1024),
            events: VecDeque::with_capacity(64),
            version: None,
            last_message: None,
            last_error: None,
        }
    }
}

impl<T: Transport> GrblDriver<T> {
    /// Reads what arrives within `timeout` (then whatever else is waiting) and handles every
    /// complete line.
    pub(super) fn pump(&mut self, timeout: Duration) -> Result<(), DriverError> {
        let mut buf = [0u8; 512];
        let mut wait = timeout;
        for _ in 0..32 {
            match self.transport.recv(&mut buf, wait) {
                Ok(n) => {
                    self.reader.rx.extend_from_slice(&buf[..n]);
                    wait = Duration::ZERO;
                }
                Err(TransportError::TimedOut) => break,
                Err(e) => return Err(DriverError::Transport(e)),
            }
        }
        self.handle_lines();
        Ok(())
    }

    pub(super) fn handle_lines(&mut self) {
        let mut start = 0;
        while let Some(off) = self.reader.rx[start..].iter().position(|&b| b == b'\n') {
            let end = start + off;
            // Copy the line out of the receive buffer (no allocation), then handle it.
            let mut line = [0u8; 256];
            let n = (end - start).min(line.len());
            line[..n].copy_from_slice(&self.reader.rx[start..start + n]);
            start = end + 1;
            match core::str::from_utf8(&line[..n]) {
                Ok(text) => {
                    let text = text.trim();
                    if !text.is_empty() {
                        self.handle_line(text);
                    }
                }
                Err(_) => {
                    if line[..n].first() == Some(&b'<') {
                        self.counters.reports_unparsed += 1;
                    }
                }
            }
        }
        self.reader.rx.drain(..start);
        // A line longer than any GRBL sends is noise: drop it rather than grow.
        if self.reader.rx.len() > 512 {
            self.reader.rx.clear();
        }
    }

    pub(super) fn handle_line(&mut self, line: &str) {
        tracing::trace!(target: "grbl::wire", "{} < {line}", self.wire_name);
        let event = if line == "ok" {
            self.stream.counter.answered();
            self.counters.oks += 1;
            if let Some(t) = self.stream.sent_targets.pop_front() {
                self.stream.last_accepted = Some(t);
            }
            Some(Event::Ok)
        } else if let Some(code) = line.strip_prefix("error:") {
            self.stream.counter.answered();
            self.stream.sent_targets.pop_front();
            let code = code.trim().parse().unwrap_or(0);
            self.reader.last_error = Some(code);
            if self.stream.streaming && code == codes::IDLE_ERROR {
                self.on_dry_restart();
            } else {
                self.counters.errors += 1;
                tracing::warn!("{}", codes::describe_error(code));
            }
            Some(Event::Error(code))
        } else if let Some(code) = line.strip_prefix("ALARM:") {
            Some(Event::Alarm(code.trim().parse().unwrap_or(0)))
        } else if line.starts_with('<') {
            match parse_status(line) {
                Ok(r) => match self.on_status(&r) {
                    Ok(()) => Some(Event::Status),
                    Err(why) => {
                        self.counters.reports_unparsed += 1;
                        tracing::warn!("GRBL status report taken for garbled ({why}): `{line}`");
                        None
                    }
                },
                Err(e) => {
                    self.counters.reports_unparsed += 1;
                    tracing::warn!("{e}");
                    None
                }
            }
        } else if let Some(rest) = line.strip_prefix("Grbl ") {
            Some(Event::Banner(rest.to_string()))
        } else if let Some(msg) = line.strip_prefix("[MSG:") {
            self.reader.last_message = Some(msg.trim_end_matches(']').to_string());
            None
        } else {
            parse_setting_line(line).map(|(n, v)| Event::Setting(n, v))
        };
        if let Some(e) = event {
            if self.reader.events.len() >= 256 {
                self.reader.events.pop_front();
            }
            self.reader.events.push_back(e);
        }
    }

    /// Takes the next event, pumping the line until `deadline_s`.
    pub(super) fn next_event(&mut self, deadline_s: f64) -> Result<Option<Event>, DriverError> {
        loop {
            if let Some(e) = self.reader.events.pop_front() {
                return Ok(Some(e));
            }
            let left = deadline_s - self.now_s();
            if left <= 0.0 {
                return Ok(None);
            }
            self.pump(Duration::from_secs_f64(left.min(0.05)))?;
            if self.clock.is_simulated() {
                self.clock
                    .sleep_until(self.clock.now() + Duration::from_millis(1));
            }
        }
    }
}
