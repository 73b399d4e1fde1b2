//! The run's lifecycle: its phases and the pure transitions between them, as functions of time
//! and events, with no I/O.

pub use format::Phase;
pub use plan::sample::Ramp;

/// How the lifecycle itself ends a run (faults end it from outside).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LifeEnd {
    /// The park move reached neutral.
    Parked,
    /// A second stop request (or any during homing): stop the axes at once.
    StoppedAtOnce,
    /// Homing did not end within its timeout (a fault: the runner e-stops).
    HomingTimedOut,
}

/// What an input did to the lifecycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Change {
    /// Nothing changed.
    None,
    /// The run entered this phase.
    Entered(Phase),
    /// The run ends.
    End(LifeEnd),
}

/// The run's timeline (docs/daemon.md, "Timeline"):
///
/// [`homing`](Lifecycle::homing_first) -> `move-to-start` -> `ramp-in` (sea time 0 .. ramp_s) -> `run` (`--duration-s D` long, at full
/// motion) -> `ramp-out` (ramp_s long) -> `park` -> end. So a run of duration D moves the
/// platform for D + 2 ramp_s of sea time. `ramp_s = 0` jumps (the planners still enforce every
/// limit). A first stop request ramps out from the ramp factor reached (or parks, before the
/// motion started); a second one ends the run at once.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lifecycle {
    phase: Phase,
    ramp_s: f64,
    duration_s: Option<f64>,
    stop_requests: u32,
    /// Sea time at which the run phase began.
    run_from_s: Option<f64>,
    /// Ramp-out start: sea time and envelope parameter then.
    ramp_out_from: Option<(f64, f64)>,
    u: f64,
    /// How long homing may take, s (homing phase only).
    homing_timeout_s: f64,
}

impl Lifecycle {
    /// A run about to move to its start pose. `ramp_s >= 0` and `duration_s >= 0` (finite) are
    /// checked by setup.
    pub fn new(ramp_s: f64, duration_s: Option<f64>) -> Lifecycle {
        Lifecycle {
            phase: Phase::MoveToStart,
            ramp_s: ramp_s.max(0.0),
            duration_s,
            stop_requests: 0,
            run_from_s: None,
            ramp_out_from: None,
            u: 0.0,
            homing_timeout_s: 0.0,
        }
    }

    /// The same run, homing first: it starts in [`Phase::Homing`], which must end within
    /// `timeout_s` (s, from the first homing tick).
    pub fn homing_first(mut self, timeout_s: f64) -> Lifecycle {
        self.phase = Phase::Homing;
        self.homing_timeout_s = timeout_s;
        self
    }

    /// A homing tick `elapsed_s` after homing began; `all_homed` once every homed axis reports
    /// `HOMED` at its switch. Enters move-to-start when all are homed; ends the run
    /// ([`LifeEnd::HomingTimedOut`]) once the timeout has passed without. Outside homing: no
    /// change.
    pub fn on_homing(&mut self, elapsed_s: f64, all_homed: bool) -> Change {
        match self.phase {
            Phase::Homing if all_homed => self.enter(Phase::MoveToStart),
            Phase::Homing if elapsed_s >= self.homing_timeout_s => {
                Change::End(LifeEnd::HomingTimedOut)
            }
            _ => Change::None,
        }
    }

    /// The current phase.
    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// Whether the motion phases (ramp-in, run, ramp-out) are on: the model drives the axes.
    pub fn in_motion(&self) -> bool {
        matches!(self.phase, Phase::RampIn | Phase::Run | Phase::RampOut)
    }

    /// Whether a stop was requested (or the duration reached).
    pub fn stopping(&self) -> bool {
        self.stop_requests > 0 || self.ramp_out_from.is_some() || self.phase == Phase::Park
    }

    /// A stop that is not an operator's request (a log fault): ramps out or parks like a first
    /// request, and never ends the run at once.
    pub fn on_soft_stop(&mut self, sea_t_s: f64) -> Change {
        self.begin_stop(sea_t_s)
    }

    /// A stop request (SIGTERM, SIGINT) at sea time `sea_t_s`: the first ramps
    /// out (in motion) or parks (moving to start); one during ramp-out or park changes nothing;
    /// the second request ends the run at once.
    pub fn on_stop_request(&mut self, sea_t_s: f64) -> Change {
        self.stop_requests += 1;
        if self.stop_requests >= 2 {
            return Change::End(LifeEnd::StoppedAtOnce);
        }
        self.begin_stop(sea_t_s)
    }

    fn begin_stop(&mut self, sea_t_s: f64) -> Change {
        match self.phase {
            Phase::RampIn | Phase::Run => {
                self.ramp_out_from = Some((sea_t_s, self.u));
                self.enter(Phase::RampOut)
            }
            Phase::MoveToStart => self.enter(Phase::Park),
            // An axis that is not homed yet has no trusted position to park to: stop where
            // the axes are.
            Phase::Homing => Change::End(LifeEnd::StoppedAtOnce),
            Phase::RampOut | Phase::Park => Change::None,
        }
    }

    fn enter(&mut self, p: Phase) -> Change {
        self.phase = p;
        Change::Entered(p)
    }

    /// The point-to-point move of `move-to-start` or `park` reached its goal.
    pub fn on_goal_reached(&mut self) -> Change {
        match self.phase {
            Phase::MoveToStart if self.stop_requests > 0 => self.enter(Phase::Park),
            Phase::MoveToStart => {
                self.u = 0.0;
                self.enter(Phase::RampIn)
            }
            Phase::Park => Change::End(LifeEnd::Parked),
            _ => Change::None,
        }
    }

    /// The motion at sea time `t` (s, from the start of the ramp-in): the ramp to apply to this
    /// tick's targets and what changed. Outside the motion phases: [`Ramp::OFF`].
    pub fn on_sea_time(&mut self, t: f64) -> (Ramp, Change) {
        if !self.in_motion() {
            return (Ramp::OFF, Change::None);
        }
        let mut change = Change::None;
        if self.ramp_out_from.is_none() {
            self.u = self.ramp_in_u(t);
            if self.u >= 1.0 && self.phase == Phase::RampIn {
                self.run_from_s = Some(t);
                change = self.enter(Phase::Run);
            }
            if let (Some(d), Some(t0)) = (self.duration_s, self.run_from_s)
                && t >= t0 + d
            {
                change = self.begin_stop(t);
            }
        }
        match self.ramp_out_from {
            None => {
                let du = if self.u < 1.0 { 1.0 / self.ramp_s } else { 0.0 };
                (Ramp::at(self.u, du), change)
            }
            Some((t0, u0)) => {
                self.u = if self.ramp_s > 0.0 {
                    (u0 - (t - t0) / self.ramp_s).max(0.0)
                } else {
                    0.0
                };
                let du = if self.u > 0.0 {
                    -1.0 / self.ramp_s
                } else {
                    0.0
                };
                if self.u <= 0.0 {
                    change = self.enter(Phase::Park);
                }
                (Ramp::at(self.u, du), change)
            }
        }
    }

    fn ramp_in_u(&self, t: f64) -> f64 {
        if self.ramp_s > 0.0 {
            (t / self.ramp_s).clamp(0.0, 1.0)
        } else {
            1.0
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const ALL: [Phase; 6] = [
        Phase::Homing,
        Phase::MoveToStart,
        Phase::RampIn,
        Phase::Run,
        Phase::RampOut,
        Phase::Park,
    ];

    /// A lifecycle driven into `phase` through its own transitions.
    fn in_phase(phase: Phase, ramp_s: f64) -> Lifecycle {
        let mut l = Lifecycle::new(ramp_s, None).homing_first(30.0);
        let mut t = 0.0;
        while l.phase() != phase {
            match l.phase() {
                Phase::Homing => {
                    l.on_homing(1.0, true);
                }
                Phase::MoveToStart => {
                    l.on_goal_reached();
                }
                Phase::RampIn | Phase::Run if phase == Phase::RampOut || phase == Phase::Park => {
                    if l.phase() == Phase::Run || phase == Phase::RampOut {
                        l.on_stop_request(t);
                        // Forget the request: the tests count their own.
                        l.stop_requests = 0;
                    } else {
                        t += 0.5;
                        l.on_sea_time(t);
                    }
                }
                Phase::RampIn => {
                    t += 0.5;
                    l.on_sea_time(t);
                }
                Phase::RampOut => {
                    t += 0.5;
                    l.on_sea_time(t);
                }
                _ => unreachable!("cannot reach {phase:?}"),
            }
        }
        l
    }

    #[test]
    fn every_phase_on_a_first_stop_request() {
        let expect = [
            (Phase::Homing, Change::End(LifeEnd::StoppedAtOnce)),
            (Phase::MoveToStart, Change::Entered(Phase::Park)),
            (Phase::RampIn, Change::Entered(Phase::RampOut)),
            (Phase::Run, Change::Entered(Phase::RampOut)),
            (Phase::RampOut, Change::None),
            (Phase::Park, Change::None),
        ];
        for (p, c) in expect {
            let mut l = in_phase(p, 2.0);
            assert_eq!(l.on_stop_request(0.0), c, "{p:?}");
            assert!(l.stopping());
        }
    }

    #[test]
    fn every_phase_on_a_second_stop_request_ends_at_once() {
        for p in ALL {
            let mut l = in_phase(p, 2.0);
            l.on_stop_request(0.0);
            assert_eq!(
                l.on_stop_request(0.0),
                Change::End(LifeEnd::StoppedAtOnce),
                "{p:?}"
            );
        }
    }

    #[test]
    fn every_phase_on_goal_reached() {
        let expect = [
            (Phase::Homing, Change::None),
            (Phase::MoveToStart, Change::Entered(Phase::RampIn)),
            (Phase::RampIn, Change::None),
            (Phase::Run, Change::None),
            (Phase::RampOut, Change::None),
            (Phase::Park, Change::End(LifeEnd::Parked)),
        ];
        for (p, c) in expect {
            let mut l = in_phase(p, 2.0);
            assert_eq!(l.on_goal_reached(), c, "{p:?}");
        }
    }

    #[test]
    fn every_phase_on_homing() {
        // Only the homing phase reacts: all homed -> move-to-start; not homed in time -> end.
        for p in ALL {
            let mut l = in_phase(p, 2.0);
            let (done, late) = (
                l.on_homing(1.0, true),
                in_phase(p, 2.0).on_homing(30.0, false),
            );
            if p == Phase::Homing {
                assert_eq!(done, Change::Entered(Phase::MoveToStart));
                assert_eq!(late, Change::End(LifeEnd::HomingTimedOut));
            } else {
                assert_eq!((done, late), (Change::None, Change::None), "{p:?}");
            }
        }
    }

    #[test]
    fn homing_waits_until_its_timeout_then_ends() {
        let mut l = Lifecycle::new(2.0, Some(1.0)).homing_first(5.0);
        assert!(!l.in_motion() && !l.stopping());
        assert_eq!(l.on_goal_reached(), Change::None);
        assert_eq!(l.on_sea_time(3.0), (Ramp::OFF, Change::None));
        assert_eq!(l.on_homing(4.99, false), Change::None);
        assert_eq!(l.phase(), Phase::Homing);
        assert_eq!(
            l.on_homing(5.0, false),
            Change::End(LifeEnd::HomingTimedOut)
        );
        // Homed on the last tick in time: the run goes on through the whole timeline.
        let mut l = Lifecycle::new(2.0, Some(1.0)).homing_first(5.0);
        assert_eq!(l.on_homing(4.99, true), Change::Entered(Phase::MoveToStart));
        assert_eq!(l.on_goal_reached(), Change::Entered(Phase::RampIn));
        // A second homing report changes nothing once homed.
        assert_eq!(l.on_homing(10.0, false), Change::None);
    }

    #[test]
    fn a_stop_while_moving_to_start_parks_after_the_move() {
        let mut l = Lifecycle::new(2.0, None);
        assert_eq!(l.on_stop_request(0.0), Change::Entered(Phase::Park));
        assert_eq!(l.on_goal_reached(), Change::End(LifeEnd::Parked));
    }

    #[test]
    fn outside_motion_the_ramp_is_off() {
        for p in [Phase::Homing, Phase::MoveToStart, Phase::Park] {
            let mut l = in_phase(p, 2.0);
            assert_eq!(l.on_sea_time(1.0), (Ramp::OFF, Change::None));
        }
    }

    #[test]
    fn full_timeline_with_its_ramps() {
        let mut l = Lifecycle::new(2.0, Some(3.0));
        assert_eq!(l.on_goal_reached(), Change::Entered(Phase::RampIn));
        let (r, c) = l.on_sea_time(1.0);
        // u = 1/2: r = 1/2, dr/dt = pi/2 * sin(pi/2) / 2 s.
        assert!((r.r - 0.5).abs() < 1e-15 && (r.dr_dt - std::f64::consts::PI / 4.0).abs() < 1e-15);
        assert_eq!(c, Change::None);
        assert_eq!(
            l.on_sea_time(2.0),
            (Ramp::FULL, Change::Entered(Phase::Run))
        );
        // The run phase lasts the duration: 2 s .. 5 s.
        assert_eq!(l.on_sea_time(4.9).1, Change::None);
        let (r, c) = l.on_sea_time(5.0);
        assert_eq!(c, Change::Entered(Phase::RampOut));
        assert!((r.r - 1.0).abs() < 1e-15);
        let (r, c) = l.on_sea_time(6.0);
        assert!((r.r - 0.5).abs() < 1e-15 && r.dr_dt < 0.0);
        assert_eq!(c, Change::None);
        assert_eq!(
            l.on_sea_time(7.0),
            (Ramp::OFF, Change::Entered(Phase::Park))
        );
        assert_eq!(l.on_goal_reached(), Change::End(LifeEnd::Parked));
    }

    #[test]
    fn a_stop_during_the_ramp_in_ramps_out_from_the_factor_reached() {
        let mut l = Lifecycle::new(4.0, Some(100.0));
        l.on_goal_reached();
        l.on_sea_time(1.0);
        assert_eq!(l.on_stop_request(1.0), Change::Entered(Phase::RampOut));
        // u = 1/4 at the request; the ramp-out takes 1 s from there.
        let (r, c) = l.on_sea_time(1.5);
        assert_eq!(c, Change::None);
        assert!((r.r - Ramp::at(0.125, 0.0).r).abs() < 1e-15);
        let (r, c) = l.on_sea_time(2.0);
        assert_eq!((r, c), (Ramp::OFF, Change::Entered(Phase::Park)));
    }

    #[test]
    fn a_duration_shorter_than_the_ramps_still_ramps_fully() {
        let mut l = Lifecycle::new(4.0, Some(1.0));
        l.on_goal_reached();
        assert_eq!(l.on_sea_time(1.0).1, Change::None);
        assert_eq!(l.on_sea_time(4.0).1, Change::Entered(Phase::Run));
        assert_eq!(l.on_sea_time(5.0).1, Change::Entered(Phase::RampOut));
        assert_eq!(l.on_sea_time(9.0).1, Change::Entered(Phase::Park));
    }

    #[test]
    fn zero_ramp_and_zero_duration_end() {
        let mut l = Lifecycle::new(0.0, Some(0.0));
        l.on_goal_reached();
        let (r, c) = l.on_sea_time(0.0);
        assert_eq!(r, Ramp::OFF);
        assert_eq!(c, Change::Entered(Phase::Park));
        let mut l = Lifecycle::new(0.0, Some(3.0));
        l.on_goal_reached();
        assert_eq!(
            l.on_sea_time(0.0),
            (Ramp::FULL, Change::Entered(Phase::Run))
        );
        assert_eq!(
            l.on_sea_time(3.0),
            (Ramp::OFF, Change::Entered(Phase::Park))
        );
    }

    #[test]
    fn every_valid_timeline_ends() {
        for ramp_s in [0.0, 0.02, 1.0, 10.0] {
            for d in [0.0, 0.01, 0.5, 3.0, 20.0] {
                let mut l = Lifecycle::new(ramp_s, Some(d));
                l.on_goal_reached();
                let mut t = 0.0;
                let mut ticks = 0;
                while l.in_motion() {
                    l.on_sea_time(t);
                    t += 0.02;
                    ticks += 1;
                    assert!(ticks < 10_000, "ramp {ramp_s} duration {d} never ends");
                }
                assert_eq!(l.phase(), Phase::Park);
            }
        }
    }

    #[test]
    fn ramp_envelope_has_its_closed_form() {
        // r(u) = (1 - cos(pi u)) / 2: r(0) = 0, r(1) = 1, r(1/2) = 1/2, dr/du(1/2) = pi/2.
        assert_eq!(Ramp::at(0.0, 1.0).r, 0.0);
        assert_eq!(Ramp::at(1.0, 1.0).r, 1.0);
        assert!((Ramp::at(0.5, 1.0).dr_dt - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
        assert_eq!(Ramp::at(2.0, 1.0).r, 1.0);
    }
}
