//! GRBL's own homing cycle (`home = "grbl"`): `$H`, its answer read without status reports, then
//! the homed position declared with `G92`.
//!
//! GRBL runs `$H` as one blocking routine (`limits_go_home` in `limits.c`): it seeks each axis of
//! its compiled cycles to its switch at `$25`, pulls off by `$27`, locates the switch again at
//! `$24` and pulls off once more. Inside that routine it never runs its real-time loop ("no time
//! to run protocol_execute_realtime() in this loop"), so a `?` is answered only once the cycle is
//! over: the driver sends none while homing and waits for the `$H`'s answer, which the daemon's
//! homing timeout bounds. A failed cycle prints `ALARM:6`-`ALARM:9` (reset, door, pull-off,
//! switch not found), then `ok`, then the banner; it is a fault named with the alarm's meaning.
//! After `ok` GRBL is `Idle`, its machine position set from the switch; the driver then declares
//! the platform position with `G92`: a homed axis at its lower switch plus the pull-off
//! ([`super::settings::homed_position_usteps`]), an axis GRBL does not home (the continuous rotary)
//! at neutral, as at a connect without homing.

use super::reader::Event;
use super::{GrblDriver, GrblState, codes};
use crate::driver::DriverError;
use crate::protocol::{AxisSlot, Feedback};
use crate::transport::Transport;

/// A `$H` sent and not yet answered.
#[derive(Debug, Clone, Copy)]
pub(super) struct HomingCycle {
    /// Clock time the `$H` was sent, s.
    pub(super) sent_s: f64,
}

impl<T: Transport> GrblDriver<T> {
    /// Starts GRBL's homing cycle for `slot`: one `$H` homes every axis of the firmware's cycle,
    /// so the second slot's call while it runs (or once homed) sends nothing.
    pub(super) fn start_homing(&mut self, slot: AxisSlot) -> Result<(), DriverError> {
        let homed_by_grbl = self.config.homing.is_some_and(|h| h.slots[slot.index()]);
        if !homed_by_grbl {
            return Err(DriverError::Refused(format!(
                "GRBL: axis {} is not homed by GRBL's cycle (its home is not \"grbl\")",
                slot.number()
            )));
        }
        if self.linked.is_none() {
            return Err(DriverError::Refused("GRBL: home before connect".into()));
        }
        if self.homing.is_some() || self.homed[slot.index()] {
            return Ok(());
        }
        self.homed = [false; 2];
        self.send_line("$H")?;
        self.homing = Some(HomingCycle {
            sent_s: self.now_s(),
        });
        Ok(())
    }

    /// While `$H` runs: reads what arrived without waiting. Its `ok` ends the cycle
    /// ([`finish_homing`](Self::finish_homing)); `ALARM:N`, `error:N` or a banner is a fault.
    /// Until then the feedback is the last position with `HOMING` set.
    pub(super) fn poll_homing(&mut self) -> Result<Feedback, DriverError> {
        self.pump(std::time::Duration::ZERO)?;
        while let Some(e) = self.reader.events.pop_front() {
            let since_s = self.homing.map_or(0.0, |h| self.now_s() - h.sent_s);
            match e {
                Event::Ok => {
                    self.homing = None;
                    self.finish_homing()?;
                    return Ok(self.feedback());
                }
                Event::Alarm(c) => {
                    self.homing = None;
                    return Err(DriverError::Controller(format!(
                        "GRBL's homing cycle failed {since_s:.2} s after `$H`: {}",
                        codes::describe_alarm(c)
                    )));
                }
                Event::Error(c) => {
                    self.homing = None;
                    return Err(DriverError::Controller(format!(
                        "GRBL refused `$H`: {}",
                        codes::describe_error(c)
                    )));
                }
                Event::Banner(b) => {
                    self.homing = None;
                    return Err(DriverError::Controller(format!(
                        "GRBL reset itself during its homing cycle (banner `Grbl {b}`)"
                    )));
                }
                Event::Status | Event::Setting(..) => {}
            }
        }
        Ok(self.feedback())
    }

    /// After `$H`'s `ok`: GRBL must be `Idle`; then `G92` declares the homed axes at their switch
    /// plus the pull-off and any other axis at neutral, and a fresh report gives the positions.
    fn finish_homing(&mut self) -> Result<(), DriverError> {
        let st = self.query_status()?;
        if st.state != GrblState::Idle {
            return Err(DriverError::Controller(format!(
                "GRBL answered `$H` with ok but reports {}, not Idle",
                st.state.name()
            )));
        }
        let Some(link) = self.linked.clone() else {
            return Err(DriverError::Refused("GRBL: home before connect".into()));
        };
        let slots = self.config.homing.map_or([false; 2], |h| h.slots);
        let at = [0, 1].map(|i| {
            link.homed_units[i]
                .filter(|_| slots[i])
                .unwrap_or(link.neutral_units[i])
        });
        let g92 = self.g92_line(&link, at);
        self.command(&g92, None)?;
        let st = self.query_status()?;
        self.homed = slots;
        self.reset_stream(self.now_s(), st.position_usteps);
        Ok(())
    }
}
