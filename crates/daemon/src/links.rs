//! The link layer: the two controllers behind their [`Driver`]s, one [`Links::exchange`] per
//! tick that puts both frames on their wires before reading either answer, and the stops that
//! end a run (each reported per controller, so the summary says truthfully which confirmed).

use format::axes::{ControllerId, PerAxis, PerController};
use std::time::Duration;
use stepper::axis::Axis;
use stepper::driver::{
    ControllerReport, Driver, DriverError, DriverKind, TickReply, estop_until_confirmed,
};
use stepper::protocol::{AxisMove, Feedback};

/// A driver call that failed, with the controller it failed on.
#[derive(Debug, thiserror::Error)]
#[error("{controller}: {error}")]
pub struct LinkFault {
    /// Which controller.
    pub controller: ControllerId,
    /// What failed.
    pub error: DriverError,
}

/// How each controller took a stop: confirmed, or the error of the last attempt; and for each
/// controller whose stop was not confirmed, how the emergency stop that followed it went.
#[derive(Debug)]
pub struct StopReport {
    /// Per controller: Ok when the controller confirmed.
    pub results: PerController<Result<(), DriverError>>,
    /// Per controller: None when its stop was confirmed (or it was an emergency stop already);
    /// else the emergency stop sent instead, repeated until confirmed or
    /// [`stepper::driver::ESTOP_CONFIRM_WITHIN`] had passed: Ok when it was confirmed.
    pub fallback: PerController<Option<Result<(), DriverError>>>,
}

impl StopReport {
    /// Whether every controller confirmed the stop it was sent first.
    pub fn all_confirmed(&self) -> bool {
        self.results.iter().all(|(_, r)| r.is_ok())
    }

    /// Whether every controller ended confirmed stopped: its stop, or the emergency stop that
    /// followed an unconfirmed one.
    pub fn all_stopped(&self) -> bool {
        self.results
            .iter()
            .zip(self.fallback.iter())
            .all(|((_, r), (_, f))| r.is_ok() || matches!(f, Some(Ok(()))))
    }

    /// `A confirmed, B not confirmed (no valid reply ...)`, and for a controller whose stop was
    /// not confirmed, `; emergency stop of B: confirmed` (or `NOT confirmed (...)`).
    pub fn describe(&self) -> String {
        let parts: Vec<String> = self
            .results
            .iter()
            .map(|(c, r)| match r {
                Ok(()) => format!("{} confirmed", c.name()),
                Err(e) => format!("{} NOT confirmed ({e})", c.name()),
            })
            .collect();
        let mut text = parts.join(", ");
        for (c, f) in self.fallback.iter() {
            match f {
                None => {}
                Some(Ok(())) => {
                    text.push_str(&format!("; emergency stop of {}: confirmed", c.name()))
                }
                Some(Err(e)) => text.push_str(&format!(
                    "; emergency stop of {}: NOT confirmed ({e})",
                    c.name()
                )),
            }
        }
        text
    }
}

/// The controller pair.
pub struct Links<D: Driver> {
    drivers: PerController<D>,
}

impl<D: Driver> Links<D> {
    /// The pair (A: level + lift, B: swing + rotary).
    pub fn new(drivers: PerController<D>) -> Self {
        Self { drivers }
    }

    /// Connects both controllers for their axes (identify, verify, configure, enable) and
    /// returns the positions they report, microsteps.
    pub fn connect(&mut self, axes: &PerAxis<Axis>) -> Result<PerAxis<i64>, LinkFault> {
        let mut positions = PerAxis([0i64; 4]);
        for (c, d) in self.drivers.iter_mut() {
            let fb = d.connect(axes.of(c)).map_err(|error| LinkFault {
                controller: c,
                error,
            })?;
            store_positions(&mut positions, c, &fb);
        }
        Ok(positions)
    }

    /// One tick: both frames out, then both answers in (with pipelined drivers, the answers to
    /// the previous tick's frames, read as the new ones are sent). Allocation-free.
    pub fn exchange(
        &mut self,
        moves: &PerAxis<AxisMove>,
    ) -> Result<PerController<TickReply>, LinkFault> {
        for (c, d) in self.drivers.iter_mut() {
            let [a, b] = moves.of(c);
            d.send_tick([*a, *b]).map_err(|error| LinkFault {
                controller: c,
                error,
            })?;
        }
        let mut replies = PerController([TickReply::Pending; 2]);
        for ((c, d), r) in self.drivers.iter_mut().zip(replies.0.iter_mut()) {
            *r = d.finish_tick().map_err(|error| LinkFault {
                controller: c,
                error,
            })?;
        }
        Ok(replies)
    }

    /// The status report each driver took since the last call, in [`ControllerId::ALL`]
    /// order (polled controllers: GRBL; the native driver has none). Allocation-free.
    pub fn take_reports(&mut self) -> [Option<ControllerReport>; 2] {
        let mut out = [None; 2];
        for ((_, d), o) in self.drivers.iter_mut().zip(out.iter_mut()) {
            *o = d.take_report();
        }
        out
    }

    /// Positions now, waiting for both answers.
    pub fn query(&mut self) -> Result<PerAxis<i64>, LinkFault> {
        let mut positions = PerAxis([0i64; 4]);
        for (c, d) in self.drivers.iter_mut() {
            let fb = d.query().map_err(|error| LinkFault {
                controller: c,
                error,
            })?;
            store_positions(&mut positions, c, &fb);
        }
        Ok(positions)
    }

    /// Starts homing `axis` toward its lower switch at `rate_usteps_per_s` (`HM`).
    pub fn home(
        &mut self,
        axis: format::axes::AxisId,
        rate_usteps_per_s: u32,
    ) -> Result<(), LinkFault> {
        let c = axis.controller();
        let slot = if c.axes()[0] == axis {
            stepper::protocol::AxisSlot::One
        } else {
            stepper::protocol::AxisSlot::Two
        };
        self.drivers[c]
            .home(slot, rate_usteps_per_s)
            .map_err(|error| LinkFault {
                controller: c,
                error,
            })
    }

    /// Positions and status of both controllers without moving them (the homing phase's
    /// tick): a reply missing after its retries is [`TickReply::Missed`], as in
    /// [`Links::exchange`], and the client turns a run of them into a fault.
    pub fn poll(&mut self) -> Result<PerController<TickReply>, LinkFault> {
        let mut replies = PerController([TickReply::Pending; 2]);
        for ((c, d), r) in self.drivers.iter_mut().zip(replies.0.iter_mut()) {
            *r = match d.query() {
                Ok(fb) => TickReply::Feedback(fb),
                Err(DriverError::Native(stepper::controller::ControllerError::NoReply {
                    attempts,
                })) => TickReply::Missed { attempts },
                Err(error) => {
                    return Err(LinkFault {
                        controller: c,
                        error,
                    });
                }
            };
        }
        Ok(replies)
    }

    /// Decelerating stop, then the drivers disabled, on both controllers; a controller that
    /// confirms neither is sent the emergency stop, repeated until it confirms or
    /// [`stepper::driver::ESTOP_CONFIRM_WITHIN`] has passed (reported in
    /// [`StopReport::fallback`]).
    pub fn stop_and_disable(&mut self) -> StopReport {
        let results = PerController::from_fn(|c| {
            let d = &mut self.drivers[c];
            d.stop().and_then(|()| d.disable())
        });
        self.estop_unconfirmed(results)
    }

    /// Decelerating stop on both controllers; the drivers stay enabled (holding). A controller
    /// that does not confirm is sent the emergency stop, repeated until it confirms or
    /// [`stepper::driver::ESTOP_CONFIRM_WITHIN`] has passed (reported in
    /// [`StopReport::fallback`]).
    pub fn stop(&mut self) -> StopReport {
        let results = PerController::from_fn(|c| self.drivers[c].stop());
        self.estop_unconfirmed(results)
    }

    /// Every stop ends confirmed or said not to be: each controller whose stop in `results`
    /// was not confirmed is sent the emergency stop, repeated until confirmed or
    /// [`stepper::driver::ESTOP_CONFIRM_WITHIN`] has passed, as on a fault (a controller that
    /// did not confirm a decelerating stop may still be moving, or holding a feed, with its
    /// drivers on).
    fn estop_unconfirmed(&mut self, results: PerController<Result<(), DriverError>>) -> StopReport {
        let fallback = PerController::from_fn(|c| {
            results[c].as_ref().err().map(|_| {
                estop_until_confirmed(&mut self.drivers[c], stepper::driver::ESTOP_CONFIRM_WITHIN)
            })
        });
        StopReport { results, fallback }
    }

    /// Emergency stop on both controllers, each repeated until confirmed or `within` has passed
    /// (a controller that froze may come back and must not run on).
    pub fn estop(&mut self, within: Duration) -> StopReport {
        StopReport {
            results: PerController::from_fn(|c| {
                estop_until_confirmed(&mut self.drivers[c], within)
            }),
            fallback: PerController([None, None]),
        }
    }

    /// The drivers in use.
    pub fn kinds(&self) -> PerController<DriverKind> {
        PerController::from_fn(|c| self.drivers[c].kind())
    }

    /// The largest execution lag a driver measures (a streaming controller trails its
    /// targets), s; 0 where none is measured.
    pub fn max_lag_s(&self) -> f64 {
        self.drivers
            .iter()
            .filter_map(|(_, d)| d.stats().lag_s)
            .fold(0.0, f64::max)
    }

    /// Retransmissions on both links so far.
    pub fn retransmits(&self) -> u64 {
        self.drivers
            .iter()
            .map(|(_, d)| d.stats().retransmits)
            .sum()
    }
}

fn store_positions(positions: &mut PerAxis<i64>, c: ControllerId, fb: &Feedback) {
    for (a, p) in c.axes().into_iter().zip(fb.positions_usteps) {
        positions[a] = i64::from(p);
    }
}
