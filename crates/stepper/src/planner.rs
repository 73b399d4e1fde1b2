//! Per-axis microstep planner: follows a moving target under travel, speed and acceleration
//! limits, exactly in integer microsteps, without hunting.
//!
//! # Model
//! Time is the tick index `k`, the tick period `dt` is fixed at construction (integer
//! nanoseconds, so no clock is read and no float drift builds up). The output is an integer
//! microstep position `n_k` per tick; the controller is commanded to be at `n_k` at the end of
//! tick `k`, moving at the step rate `r_k = ceil(|d_k| / dt)` with `d_k = n_k - n_{k-1}`. The
//! limits are enforced on these quantised values:
//!
//! - speed: `|d_k| <= D = floor(floor(vmax) * dt)` microsteps per tick, hence `r_k <= floor(vmax)`,
//! - acceleration: `|d_k - d_{k-1}| <= A = floor(floor(amax) * dt^2)` microsteps per tick^2,
//! - travel: `min <= n_k <= max` (not on a continuous axis),
//!
//! with `vmax`, `amax`, `min`, `max` the axis limits in microsteps ([`crate::axis::Axis`] rounds
//! them inwards). `A >= 1` is required ([`PlannerError::TickTooShort`]): a tick so short that the
//! acceleration limit allows less than one microstep per tick^2 cannot change speed at all in whole
//! microsteps. For the paper platform that is a tick rate of at most 200 Hz (level, lift) and
//! 244 Hz (swing, rotary); the serial link allows far less anyway (docs/protocol.md).
//!
//! # Rule
//! Each tick gets the target position `P` (fractional microsteps) and velocity `V` (microsteps per
//! tick) for the end of the tick, the exact feed-forward from the kinematics. Assuming the target
//! then keeps its velocity, the planner picks the integer `d_k` that closes the gap as fast as
//! possible while a full-deceleration stop relative to the target (discrete braking distance
//! `S(w) = sum_{i>=1} max(0, w - i A)`) still ends within half a microstep of it; then it clamps
//! `d_k` to the speed and acceleration limits and to the largest move from which a stop before the
//! travel end is still possible. Near the target this reduces to `n_k = floor(P + 1/2)`, the
//! nearest microstep (a deadbeat follower).
//!
//! # Guarantees (tested by property tests in this module)
//! - The three limits above are never exceeded, for any target sequence (including NaN, which is
//!   treated as "hold"), from any start at rest inside travel. The travel clamp is exact integer
//!   arithmetic; it keeps the invariant "a stop within travel is reachable", so the clamp interval
//!   is never empty.
//! - No hunting: for a stationary target the output comes to rest at `floor(P + 1/2)` and stays
//!   there with zero steps per tick; on the way there it never reverses direction (starting at
//!   rest).
//! - Tracking: if the output is on target (`n = floor(P + 1/2)`) and the target moves with
//!   `|ΔP| <= D - 1` and `|ΔΔP| <= A - 2` microsteps per tick (tick^2) and `V` agrees with `ΔP`
//!   to within `A/2 - 1`, it stays on target: the error is at most 1/2 microstep, the quantisation
//!   floor. (`round(P)` moves by at most `ΔP + 1` and changes speed by at most `ΔΔP + 2`.) From an
//!   arbitrary start, it gets on target after a time-optimal bang-coast-bang transient.
//! - An infeasible target is followed at the limits; [`PlannerOutput::on_target`] is false and
//!   [`PlannerOutput::limits`] says which limit was active. The output never leaves the travel.
//!
//! # What was taken from where
//! - LinuxCNC `stepgen.c` (position mode, `update_freq`): feed-forward of the commanded velocity,
//!   extrapolating the command to where it will be when the velocity match completes, and ramping
//!   at the acceleration limit otherwise. Not taken: its real-valued velocity state and
//!   "correct half the error per period" term, which is where its hunting near the target comes
//!   from; here the state is integer and the final approach is deadbeat to the nearest microstep.
//! - LinuxCNC `limit3.comp`: the decision structure (compute the stopping distance, decide whether
//!   the travel limit or the input is the goal, accelerate toward the goal unless that would
//!   overshoot, and brake otherwise) and the lesson of its `smooth_steps` fix, that a continuous
//!   stopping-distance formula in a discrete loop oscillates around the goal. Here the stopping
//!   distance is the exact discrete sum, so the braking curve is reached exactly.
//! - Ruckig: the formulation as a time-optimal second-order (here jerk-unlimited) state-to-state
//!   problem toward a target with non-zero velocity, re-solved every cycle from the current state,
//!   and the "brake first if the current state cannot be continued within limits" idea, which
//!   here becomes the travel invariant.
//!
//! The planner does not allocate, read a clock or use std.

use core::time::Duration;

use crate::axis::Axis;

/// Errors constructing a [`Planner`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PlannerError {
    /// The tick period is zero or larger than 10 s.
    #[error("tick period {period_ns} ns is outside 1 ns .. 10 s")]
    BadTickPeriod {
        /// The period given, ns.
        period_ns: u128,
    },
    /// The acceleration limit allows less than one microstep per tick^2 (or the speed limit less
    /// than one microstep per tick).
    #[error(
        "tick period {period_s} s too short: acceleration limit gives {accel_usteps_per_tick2} \
         microsteps/tick^2 and speed limit {speed_usteps_per_tick} microsteps/tick, both must be \
         >= 1; lower the tick rate to at most {max_tick_rate_hz:.1} Hz"
    )]
    TickTooShort {
        /// The tick period, s.
        period_s: f64,
        /// `amax * dt^2`, microsteps per tick^2.
        accel_usteps_per_tick2: f64,
        /// `vmax * dt`, microsteps per tick.
        speed_usteps_per_tick: f64,
        /// The highest tick rate at which both are >= 1, Hz.
        max_tick_rate_hz: f64,
    },
    /// The start position is outside the axis travel.
    #[error("start position {position_usteps} microsteps outside travel {min} .. {max}")]
    StartOutsideTravel {
        /// Start, microsteps.
        position_usteps: i64,
        /// Lower end, microsteps.
        min: i64,
        /// Upper end, microsteps.
        max: i64,
    },
}

/// Integer limits of one axis for one tick period.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TickLimits {
    /// Tick period, ns.
    pub period_ns: u64,
    /// Maximum microsteps per tick, `D`.
    pub max_usteps_per_tick: i64,
    /// Maximum change of microsteps per tick from one tick to the next, `A`.
    pub max_usteps_per_tick2: i64,
    /// Lower travel end, microsteps (`None`: continuous).
    pub travel_min_usteps: Option<i64>,
    /// Upper travel end, microsteps (`None`: continuous).
    pub travel_max_usteps: Option<i64>,
}

impl TickLimits {
    /// Derives the integer limits of `axis` for ticks of `period`.
    pub fn new(axis: &Axis, period: Duration) -> Result<Self, PlannerError> {
        let period_ns = period.as_nanos();
        if period_ns == 0 || period_ns > 10_000_000_000 {
            return Err(PlannerError::BadTickPeriod { period_ns });
        }
        let rate = u128::from(axis.max_rate_usteps_per_s());
        let accel = u128::from(axis.max_accel_usteps_per_s2());
        let d = rate * period_ns / 1_000_000_000;
        let a = accel * period_ns * period_ns / 1_000_000_000_000_000_000;
        if d < 1 || a < 1 {
            let period_s = period_ns as f64 * 1e-9;
            let max_tick_rate_hz = (accel as f64).sqrt().min(rate as f64);
            return Err(PlannerError::TickTooShort {
                period_s,
                accel_usteps_per_tick2: accel as f64 * period_s * period_s,
                speed_usteps_per_tick: rate as f64 * period_s,
                max_tick_rate_hz,
            });
        }
        Ok(Self {
            period_ns: period_ns as u64,
            max_usteps_per_tick: d as i64,
            max_usteps_per_tick2: a as i64,
            travel_min_usteps: axis.travel_min_usteps(),
            travel_max_usteps: axis.travel_max_usteps(),
        })
    }

    /// Step rate that covers `usteps` microsteps in one tick: `ceil(|usteps| / dt)`, microsteps/s.
    pub fn rate_for(&self, usteps: i64) -> u32 {
        let n = u128::from(usteps.unsigned_abs()) * 1_000_000_000;
        let p = u128::from(self.period_ns);
        n.div_ceil(p).min(u128::from(u32::MAX)) as u32
    }
}

/// Which limit shaped this tick's output.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LimitFlags {
    /// The speed limit clamped the move.
    pub speed: bool,
    /// The acceleration limit clamped the move.
    pub accel: bool,
    /// The travel (or the stop-before-travel-end constraint) clamped the move.
    pub travel: bool,
    /// The target itself was outside travel and was clamped to it.
    pub target_outside_travel: bool,
}

impl LimitFlags {
    /// Any limit active.
    pub fn any(self) -> bool {
        self.speed || self.accel || self.travel || self.target_outside_travel
    }
}

/// One tick of planner output.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PlannerOutput {
    /// Commanded absolute position at the end of the tick, microsteps.
    pub position_usteps: i64,
    /// Microsteps moved this tick, signed (`d_k`).
    pub usteps_this_tick: i64,
    /// Step rate to command, microsteps/s (`ceil(|d_k| / dt)`).
    pub step_rate_usteps_per_s: u32,
    /// Whether the output is the nearest microstep to the (travel-clamped) target.
    pub on_target: bool,
    /// Limits that were active.
    pub limits: LimitFlags,
}

/// The per-axis planner. See the module docs for the rule and its guarantees.
#[derive(Debug, Clone)]
pub struct Planner {
    limits: TickLimits,
    position: i64,
    velocity: i64,
    usteps_per_unit: f64,
    period_s: f64,
}

/// Discrete braking distance: microsteps still covered when braking from `w >= 0` microsteps per
/// tick by `a` per tick, `S(w) = sum_{i>=1} max(0, w - i a)`.
fn brake_distance(w: i64, a: i64) -> i128 {
    if w <= 0 {
        return 0;
    }
    let (w, a) = (i128::from(w), i128::from(a));
    let m = (w - 1) / a;
    m * w - a * m * (m + 1) / 2
}

/// `F(w) = w + S(w)`: distance covered by a move of `w` this tick followed by a full stop.
fn move_and_stop(w: i64, a: i64) -> i128 {
    i128::from(w) + brake_distance(w, a)
}

/// Real-valued inverse of `F` (piecewise linear, increasing) for `h >= 0`.
fn move_and_stop_inv(h: f64, a: f64) -> f64 {
    if h <= 0.0 {
        return 0.0;
    }
    let m = ((1.0 + 8.0 * h / a).sqrt() - 1.0) * 0.5;
    let m = m.floor().max(0.0);
    h / (m + 1.0) + a * m * 0.5
}

/// Largest integer `w` in `0..=cap` with `F(w) <= gap` (`gap >= 0`), exact.
fn largest_stoppable(gap: i64, a: i64, cap: i64) -> i64 {
    let mut w = (move_and_stop_inv(gap as f64, a as f64).floor() as i64).clamp(0, cap);
    while w < cap && move_and_stop(w + 1, a) <= i128::from(gap) {
        w += 1;
    }
    while w > 0 && move_and_stop(w, a) > i128::from(gap) {
        w -= 1;
    }
    w
}

impl Planner {
    /// A planner for `axis` with ticks of `period`, at rest at `start_usteps`.
    pub fn new(axis: &Axis, period: Duration, start_usteps: i64) -> Result<Self, PlannerError> {
        let limits = TickLimits::new(axis, period)?;
        let mut planner = Self::from_limits(limits, start_usteps)?;
        planner.usteps_per_unit = axis.usteps_per_unit();
        Ok(planner)
    }

    /// A planner with explicit integer limits, at rest at `start_usteps`. Refuses `D < 1`,
    /// `A < 1`, a zero period and a start outside travel. Without an axis there is no SI scale:
    /// [`Planner::step`] then takes microsteps and microsteps/s.
    pub fn from_limits(limits: TickLimits, start_usteps: i64) -> Result<Self, PlannerError> {
        if limits.period_ns == 0 {
            return Err(PlannerError::BadTickPeriod { period_ns: 0 });
        }
        if limits.max_usteps_per_tick < 1 || limits.max_usteps_per_tick2 < 1 {
            let period_s = limits.period_ns as f64 * 1e-9;
            return Err(PlannerError::TickTooShort {
                period_s,
                accel_usteps_per_tick2: limits.max_usteps_per_tick2 as f64,
                speed_usteps_per_tick: limits.max_usteps_per_tick as f64,
                max_tick_rate_hz: 0.0,
            });
        }
        let outside = match (limits.travel_min_usteps, limits.travel_max_usteps) {
            (Some(min), Some(max)) if start_usteps < min || start_usteps > max => Some((min, max)),
            _ => None,
        };
        if let Some((min, max)) = outside {
            return Err(PlannerError::StartOutsideTravel {
                position_usteps: start_usteps,
                min,
                max,
            });
        }
        Ok(Self {
            limits,
            position: start_usteps,
            velocity: 0,
            usteps_per_unit: 1.0,
            period_s: limits.period_ns as f64 * 1e-9,
        })
    }

    /// The integer limits in use.
    pub fn limits(&self) -> &TickLimits {
        &self.limits
    }

    /// Current commanded position, microsteps.
    pub fn position_usteps(&self) -> i64 {
        self.position
    }

    /// Microsteps moved in the last tick.
    pub fn usteps_per_tick(&self) -> i64 {
        self.velocity
    }

    /// Puts the planner at rest at `position_usteps` (e.g. from controller feedback after a stop).
    /// The position is clamped into travel.
    pub fn reset(&mut self, position_usteps: i64) {
        let mut p = position_usteps;
        if let Some(min) = self.limits.travel_min_usteps {
            p = p.max(min);
        }
        if let Some(max) = self.limits.travel_max_usteps {
            p = p.min(max);
        }
        self.position = p;
        self.velocity = 0;
    }

    /// One tick with the target in SI: position (m or rad) and velocity (m/s or rad/s) at the end
    /// of the tick.
    pub fn step(&mut self, target_m_or_rad: f64, target_m_or_rad_per_s: f64) -> PlannerOutput {
        let p = target_m_or_rad * self.usteps_per_unit;
        let v = target_m_or_rad_per_s * self.usteps_per_unit * self.period_s;
        self.step_usteps(p, v)
    }

    /// One tick with the target in microsteps: position (microsteps, fractional) and velocity
    /// (microsteps per tick) at the end of the tick. A non-finite input holds the current target
    /// (position: stay; velocity: 0).
    pub fn step_usteps(
        &mut self,
        target_usteps: f64,
        target_usteps_per_tick: f64,
    ) -> PlannerOutput {
        let lim = self.limits;
        let (n, d, a, dmax) = (
            self.position,
            self.velocity,
            lim.max_usteps_per_tick2,
            lim.max_usteps_per_tick,
        );
        let mut flags = LimitFlags::default();
        let (p, v) =
            target_within_travel(&lim, n, target_usteps, target_usteps_per_tick, &mut flags);

        // Desired move: close the gap, relative to a target moving at v, as fast as a stop within
        // half a microstep of it allows (module docs, "Rule").
        let q = p - n as f64 - v;
        let af = a as f64;
        let desired = if q >= 0.0 {
            (v + move_and_stop_inv(q + 0.5, af)).floor()
        } else {
            (v - move_and_stop_inv(0.5 - q, af)).floor() + 1.0
        };
        let desired = desired.clamp(-(dmax as f64) - a as f64, dmax as f64 + a as f64) as i64;

        let step = bounded_step(&lim, n, d, desired, &mut flags);
        self.position = n + step;
        self.velocity = step;
        let nearest = (p + 0.5).floor();
        PlannerOutput {
            position_usteps: self.position,
            usteps_this_tick: step,
            step_rate_usteps_per_s: lim.rate_for(step),
            on_target: self.position as f64 == nearest,
            limits: flags,
        }
    }
}

/// The target as the rule uses it (`step_usteps`): position `p`, microsteps, and speed `v`,
/// microsteps/tick; a non-finite target is the present position `n` at rest, one outside the
/// travel is its end at rest (flagged), and the speed is within what the axis can do at all.
fn target_within_travel(
    lim: &TickLimits,
    n: i64,
    target_usteps: f64,
    target_usteps_per_tick: f64,
    flags: &mut LimitFlags,
) -> (f64, f64) {
    let dmax = lim.max_usteps_per_tick;
    let mut p = if target_usteps.is_finite() {
        target_usteps
    } else {
        n as f64
    };
    let mut v = if target_usteps_per_tick.is_finite() {
        target_usteps_per_tick
    } else {
        0.0
    };
    if let Some(max) = lim.travel_max_usteps.filter(|&m| p > m as f64) {
        p = max as f64;
        v = 0.0;
        flags.target_outside_travel = true;
    }
    if let Some(min) = lim.travel_min_usteps.filter(|&m| p < m as f64) {
        p = min as f64;
        v = 0.0;
        flags.target_outside_travel = true;
    }
    // Keep the extrapolation within what the axis can do at all.
    v = v.clamp(-(dmax as f64), dmax as f64);
    (p, v)
}

/// The step of this tick, microsteps: `desired` within the exact integer bounds of
/// acceleration, speed and travel from position `n` at speed `d` (microsteps/tick), the bound
/// that held it flagged.
fn bounded_step(lim: &TickLimits, n: i64, d: i64, desired: i64, flags: &mut LimitFlags) -> i64 {
    let (a, dmax) = (lim.max_usteps_per_tick2, lim.max_usteps_per_tick);
    // Exact integer bounds.
    let mut hi = (d + a).min(dmax);
    let mut lo = (d - a).max(-dmax);
    let hi_reason = if d + a <= dmax { 0 } else { 1 }; // 0 accel, 1 speed
    let lo_reason = if d - a >= -dmax { 0 } else { 1 };
    let mut hi_travel = false;
    let mut lo_travel = false;
    if let Some(max) = lim.travel_max_usteps {
        let gap = max - n;
        let t = if gap >= 0 {
            largest_stoppable(gap, a, dmax)
        } else {
            0
        };
        if t < hi {
            hi = t;
            hi_travel = true;
        }
    }
    if let Some(min) = lim.travel_min_usteps {
        let gap = n - min;
        let t = if gap >= 0 {
            -largest_stoppable(gap, a, dmax)
        } else {
            0
        };
        if t > lo {
            lo = t;
            lo_travel = true;
        }
    }
    if lo > hi {
        // Only reachable from a start outside the braking invariant (reset() outside travel
        // or moving): acceleration wins, travel is recovered as fast as possible.
        flags.travel = true;
        if desired >= d { d + a } else { d - a }.clamp(-dmax, dmax)
    } else if desired > hi {
        if hi_travel {
            flags.travel = true;
        } else if hi_reason == 0 {
            flags.accel = true;
        } else {
            flags.speed = true;
        }
        hi
    } else if desired < lo {
        if lo_travel {
            flags.travel = true;
        } else if lo_reason == 0 {
            flags.accel = true;
        } else {
            flags.speed = true;
        }
        lo
    } else {
        desired
    }
}

/// A point-to-point move from rest to rest (start-up positioning and parking): the planner driven
/// with a stationary integer goal, which makes it a time-optimal discrete trapezoid (accelerate at
/// `A`, coast at `D`, brake on the exact discrete braking curve) that ends exactly on the goal with
/// zero speed, within all limits.
#[derive(Debug, Clone)]
pub struct PointToPoint {
    planner: Planner,
    goal_usteps: i64,
    done: bool,
}

impl PointToPoint {
    /// A move of `axis` from rest at `start_usteps` to `goal_usteps` (clamped into travel) with
    /// ticks of `period`.
    pub fn new(
        axis: &Axis,
        period: Duration,
        start_usteps: i64,
        goal_usteps: i64,
    ) -> Result<Self, PlannerError> {
        let mut planner = Planner::new(axis, period, start_usteps)?;
        let mut goal = goal_usteps;
        if let Some(min) = planner.limits.travel_min_usteps {
            goal = goal.max(min);
        }
        if let Some(max) = planner.limits.travel_max_usteps {
            goal = goal.min(max);
        }
        planner.reset(start_usteps);
        Ok(Self {
            planner,
            goal_usteps: goal,
            done: start_usteps == goal,
        })
    }

    /// The goal, microsteps (after clamping into travel).
    pub fn goal_usteps(&self) -> i64 {
        self.goal_usteps
    }

    /// Continuous-time trapezoid duration for this distance, s: `L/v + v/a` if the speed limit is
    /// reached (`L >= v^2/a`), else `2 sqrt(L/a)`. The discrete move takes at most two ticks more
    /// per phase boundary (see the tests).
    pub fn nominal_duration_s(&self) -> f64 {
        let l = self.limits();
        let dt = l.period_ns as f64 * 1e-9;
        let dist = (self.goal_usteps - self.planner.position_usteps()).unsigned_abs() as f64;
        let v = l.max_usteps_per_tick as f64 / dt;
        let a = l.max_usteps_per_tick2 as f64 / (dt * dt);
        if dist >= v * v / a {
            dist / v + v / a
        } else {
            2.0 * (dist / a).sqrt()
        }
    }

    /// The integer limits in use.
    pub fn limits(&self) -> &TickLimits {
        self.planner.limits()
    }

    /// Whether the move has ended (at the goal, at rest).
    pub fn is_done(&self) -> bool {
        self.done
    }

    /// The next tick's command, or `None` once at the goal at rest.
    pub fn next_tick(&mut self) -> Option<PlannerOutput> {
        if self.done {
            return None;
        }
        let out = self.planner.step_usteps(self.goal_usteps as f64, 0.0);
        if out.position_usteps == self.goal_usteps && out.usteps_this_tick == 0 {
            self.done = true;
            return None;
        }
        Some(out)
    }
}

impl Iterator for PointToPoint {
    type Item = PlannerOutput;
    fn next(&mut self) -> Option<PlannerOutput> {
        self.next_tick()
    }
}

#[cfg(test)]
mod tests;
