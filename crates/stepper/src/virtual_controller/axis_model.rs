//! One axis of the virtual controller: its step counter and, behind it, the virtual plant
//! ([`super::plant`]) when the axis has one.

use super::VirtualAxis;
use super::plant::{PLANT_STEP_NS, PlantAxis, PlantState};
use crate::protocol::{AxisStatus, WireTravel};

#[derive(Debug, Clone)]
pub(super) struct AxisModel {
    pub(super) phys: VirtualAxis,
    pub(super) configured: Option<(WireTravel, u32)>,
    pub(super) physical: i64,
    /// counter = physical - origin
    pub(super) origin: i64,
    pub(super) target: i64,
    pub(super) rate: u32,
    pub(super) rate_clamped: bool,
    /// Fractional steps, in units of 1e-9 microstep.
    pub(super) accum: u128,
    pub(super) homing: Option<u32>,
    pub(super) homed: bool,
    /// The lower switch never trips ([`super::Fault::DeadSwitches`]).
    pub(super) dead_min: bool,
    /// The virtual plant (None: ideal, the plate is where the counter says).
    pub(super) plant: Option<PlantRun>,
}

impl AxisModel {
    pub(super) fn switch_min(&self) -> Option<i64> {
        self.phys.switch_min_usteps.filter(|_| !self.dead_min)
    }

    pub(super) fn counter(&self) -> i64 {
        self.physical - self.origin
    }

    /// Where the limit switches see the axis: the plate (microsteps, physical).
    fn true_position(&self) -> f64 {
        match &self.plant {
            Some(p) => p.state.plate,
            None => self.physical as f64,
        }
    }

    pub(super) fn at_min(&self) -> bool {
        let x = self.true_position();
        self.switch_min().is_some_and(|s| x <= s as f64)
    }

    pub(super) fn at_max(&self) -> bool {
        let x = self.true_position();
        self.phys.switch_max_usteps.is_some_and(|s| x >= s as f64)
    }

    pub(super) fn halt(&mut self) {
        self.target = self.counter();
        self.homing = None;
        self.accum = 0;
        if let Some(p) = &mut self.plant {
            p.slipping = false;
            p.pull_off = false;
            p.frame_rate = 0.0;
        }
    }

    /// Moves the axis from model time `t0_ns` to `t1_ns` (elapsed `t1_ns - t0_ns`).
    pub(super) fn advance(&mut self, t0_ns: u64, t1_ns: u64, running: bool) {
        if self.plant.is_some() {
            self.advance_plant(t0_ns, t1_ns, running);
        } else {
            self.advance_ideal(u128::from(t1_ns.saturating_sub(t0_ns)), running);
        }
    }

    /// The direction, rate and remaining microsteps of the step train (0 rate: standing).
    fn motion(&self) -> (i64, u32, u128) {
        let pull_off = self.plant.as_ref().is_some_and(|p| p.pull_off);
        match self.homing {
            Some(rate) if pull_off => (1i64, rate, u128::MAX),
            Some(rate) => (-1i64, rate, u128::MAX),
            None => {
                let gap = self.target - self.counter();
                (gap.signum(), self.rate, u128::from(gap.unsigned_abs()))
            }
        }
    }

    /// The ideal axis: the counter's exact integration, switches on the counter's position.
    fn advance_ideal(&mut self, elapsed_ns: u128, running: bool) {
        if !running {
            self.accum = 0;
            return;
        }
        let (dir, rate, remaining) = self.motion();
        if dir == 0 || rate == 0 {
            self.accum = 0;
            return;
        }
        self.accum += u128::from(rate) * elapsed_ns;
        let steps = (self.accum / 1_000_000_000).min(remaining);
        self.accum -= steps * 1_000_000_000;
        if steps == remaining {
            self.accum = 0;
        }
        let steps = i64::try_from(steps).unwrap_or(i64::MAX);
        let mut next = self.physical.saturating_add(dir.saturating_mul(steps));
        if let Some(s) = self.switch_min().filter(|&s| dir < 0 && next <= s) {
            next = s;
            self.physical = next;
            if self.homing.is_some() {
                // The switch is the reference: from now on counter == physical.
                self.origin = 0;
                self.homed = true;
            }
            self.halt();
            return;
        }
        if let Some(s) = self
            .phys
            .switch_max_usteps
            .filter(|&s| dir > 0 && next >= s)
        {
            next = s;
            self.physical = next;
            self.halt();
            return;
        }
        self.physical = next;
    }

    /// The step train's position with the step in progress, microsteps (physical).
    pub(super) fn train(&self) -> f64 {
        let (dir, _, _) = self.motion();
        self.physical as f64 + dir as f64 * (self.accum as f64 * 1e-9)
    }

    /// The counter's integration over `elapsed_ns` without the switches (the plant's path
    /// checks them on the plate): the same integer arithmetic as [`Self::advance_ideal`], so
    /// the counter does not depend on how the time is cut.
    fn step_train(&mut self, elapsed_ns: u128, running: bool) {
        let (dir, rate, remaining) = self.motion();
        if !running || dir == 0 || rate == 0 {
            self.accum = 0;
            return;
        }
        self.accum += u128::from(rate) * elapsed_ns;
        let steps = (self.accum / 1_000_000_000).min(remaining);
        self.accum -= steps * 1_000_000_000;
        if steps == remaining {
            self.accum = 0;
        }
        let steps = i64::try_from(steps).unwrap_or(i64::MAX);
        self.physical = self.physical.saturating_add(dir.saturating_mul(steps));
    }

    /// The axis with a plant: the counter integrates as on the ideal axis, the shaft follows
    /// it unless the motor slips, and the plate is stepped on its grid
    /// ([`PLANT_STEP_NS`]); the switches act on the plate at each grid point.
    fn advance_plant(&mut self, t0_ns: u64, t1_ns: u64, running: bool) {
        let mut t = t0_ns;
        while t < t1_ns {
            let q = self.train();
            let (dir, rate, _) = self.motion();
            let moving = running && dir != 0 && rate != 0;
            let Some(p) = &mut self.plant else { return };
            let next_grid = p.grid_ns + PLANT_STEP_NS;
            if !moving && next_grid <= t1_ns && p.at_rest(q - p.lost) {
                // Nothing moves: jump to the last grid point before t1 at once.
                p.grid_ns += (t1_ns - p.grid_ns) / PLANT_STEP_NS * PLANT_STEP_NS;
                p.t_ns = p.grid_ns;
                t = p.grid_ns;
                continue;
            }
            let end = next_grid.min(t1_ns);
            self.step_train(u128::from(end - t), running);
            let q_end = self.train();
            let Some(p) = &mut self.plant else { return };
            if p.slipping {
                p.lost += q_end - q;
            }
            p.t_ns = end;
            if end == next_grid {
                let shaft = q_end - p.lost;
                self.grid_step(shaft, dir);
            }
            t = end;
        }
    }

    /// One grid step of the plant with the shaft at `shaft`, and the switches on the plate
    /// while the train moves toward them (`dir`). Homing with a plant backs off the lower
    /// switch once it trips, at the homing rate, and latches where it releases: the counter
    /// reads the switch position there (a homing cycle with pull-off; the plate is then off
    /// the switch with the backlash taken up toward the travel, so the first move up moves it).
    fn grid_step(&mut self, shaft: f64, dir: i64) {
        let Some(p) = &mut self.plant else { return };
        p.state = p.axis.grid_step(&p.state, shaft);
        p.grid_ns += PLANT_STEP_NS;
        p.settle();
        let (x, pull_off) = (p.state.plate, p.pull_off);
        let min = self.switch_min();
        let max = (self.phys.switch_max_usteps).filter(|&s| dir > 0 && x >= s as f64);
        match (min, self.homing.is_some(), pull_off) {
            (Some(s), true, false) if x <= s as f64 => {
                self.accum = 0;
                if let Some(p) = &mut self.plant {
                    p.pull_off = true;
                }
            }
            (Some(s), true, true) if x > s as f64 => {
                // The switch is the reference: the counter reads its position from now on.
                self.origin = self.physical - s;
                self.homed = true;
                self.halt();
            }
            (Some(s), false, _) if dir < 0 && x <= s as f64 => self.halt(),
            _ if max.is_some() => self.halt(),
            _ => {}
        }
    }

    /// A new commanded signed step rate at model time (a move-to frame, or the start of homing
    /// with `homing`): the pull-out check of [`PlantAxis::slips`]. The rate change is taken over
    /// the frame's own duration, its distance over its rate (the time the rate is meant to
    /// hold: one tick for a streamed frame, whatever the line's jitter), or over the time since
    /// the last frame for a frame that stops the axis. A homing run starts at once at its
    /// (slow) rate, as a motor does below its start-stop rate: only the rate is checked.
    pub(super) fn frame(&mut self, signed_rate: f64, homing: bool) {
        let gap = (self.target - self.counter()).unsigned_abs() as f64;
        let Some(p) = &mut self.plant else { return };
        let dt_s = if signed_rate != 0.0 && gap > 0.0 {
            gap / signed_rate.abs()
        } else {
            p.t_ns.saturating_sub(p.frame_ns) as f64 * 1e-9
        };
        let previous = if homing { signed_rate } else { p.frame_rate };
        p.slipping = p.axis.slips(signed_rate, previous, dt_s);
        p.frame_rate = signed_rate;
        p.frame_ns = p.t_ns;
    }

    /// Shaft, plate and lost microsteps (physical) at the model's time; the plate as of the
    /// last grid point.
    pub(super) fn true_state(&self) -> (f64, f64, f64) {
        match &self.plant {
            Some(p) => (self.train() - p.lost, p.state.plate, p.lost),
            None => {
                let x = self.physical as f64;
                (x, x, 0.0)
            }
        }
    }

    /// The plate at the model's time (microsteps, physical): the grid state stepped to it,
    /// without committing the step.
    pub(super) fn plate_now(&self) -> f64 {
        match &self.plant {
            Some(p) if p.t_ns > p.grid_ns => {
                let dt_s = (p.t_ns - p.grid_ns) as f64 * 1e-9;
                p.axis.step(&p.state, self.train() - p.lost, dt_s).plate
            }
            Some(p) => p.state.plate,
            None => self.physical as f64,
        }
    }

    pub(super) fn status(&self, enabled: bool, estop: bool) -> AxisStatus {
        let mut s = 0u8;
        if enabled {
            s |= AxisStatus::ENABLED;
        }
        if self.homing.is_some() || (enabled && self.target != self.counter()) {
            s |= AxisStatus::MOVING;
        }
        if self.homed {
            s |= AxisStatus::HOMED;
        }
        if self.at_min() {
            s |= AxisStatus::LIMIT_MIN;
        }
        if self.at_max() {
            s |= AxisStatus::LIMIT_MAX;
        }
        if self.rate_clamped {
            s |= AxisStatus::RATE_CLAMPED;
        }
        if estop {
            s |= AxisStatus::ESTOP;
        }
        if self.homing.is_some() {
            s |= AxisStatus::HOMING;
        }
        AxisStatus(s)
    }
}

/// The plant of one axis while it runs: its parameters, its state at the last grid point, and
/// what the pull-out check and the shaft need.
#[derive(Debug, Clone)]
pub(super) struct PlantRun {
    axis: PlantAxis,
    state: PlantState,
    /// Time of the last grid point, ns (model time).
    grid_ns: u64,
    /// Model time the train has been integrated to, ns.
    t_ns: u64,
    /// Steps issued while the motor slipped (counter - shaft), microsteps.
    lost: f64,
    /// The motor slips until the next frame.
    slipping: bool,
    /// Homing backs off the tripped lower switch.
    pull_off: bool,
    /// The last frame's signed step rate, microsteps/s, and its time, ns.
    frame_rate: f64,
    frame_ns: u64,
}

impl PlantRun {
    /// A plant at rest at `position` (microsteps) at model time `t_ns`.
    pub(super) fn new(axis: PlantAxis, position: f64, t_ns: u64) -> Self {
        Self {
            axis,
            state: PlantState::at_rest(position),
            grid_ns: t_ns,
            t_ns,
            lost: 0.0,
            slipping: false,
            pull_off: false,
            frame_rate: 0.0,
            frame_ns: t_ns,
        }
    }

    /// True when grid steps with the shaft standing at `shaft` leave the state as it is (a
    /// fixed point), so they can be skipped.
    fn at_rest(&self, shaft: f64) -> bool {
        self.state.velocity == 0.0 && self.axis.grid_step(&self.state, shaft) == self.state
    }

    /// A mode that has rung down below a billionth of a microstep is put at rest exactly, so
    /// that an idle axis costs nothing ([`Self::at_rest`]).
    fn settle(&mut self) {
        let s = &mut self.state;
        if !s.stuck && s.velocity.abs() < 1e-9 && (s.plate - s.gear).abs() < 1e-9 {
            s.plate = s.gear;
            s.velocity = 0.0;
            s.stuck = true;
        }
    }
}
