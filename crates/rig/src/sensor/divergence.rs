//! The divergence monitor: what the motion sensor measured against what the controllers count
//! (the daemon feeds it every tick and every sample, `docs/sensor.md`).
//!
//! An open-loop stepper that stalls, loses steps or jams keeps counting as if it moved; the
//! motion sensor on the plate does not. Each measured sample (at its observation time, the
//! arrival minus the sensor's latency) is compared with the controllers' counters (the positions
//! they reported with each tick's ack) interpolated to the same instant. The difference may
//! exceed the axis's bound for a moment (noise, a jolt); past the bound for longer than
//! [`DivergenceConfig::hold_s`] it is a fault that ends the run with every controller
//! emergency-stopped (exit 3). A mean difference creeping toward the bound is a drift: a warning,
//! once per episode.
//!
//! The bound widens with the axis's speed by [`DivergenceConfig::lag_allowance_s`]: a plate
//! that trails its motor by a few milliseconds (compliance, an unstated sensor latency) at
//! 8 deg/s differs by far more than the sensor's noise without anything being wrong.
//!
//! No allocation per tick or sample: the counter history is a ring allocated at the start.

use format::axes::{AxisId, PerAxis};

/// The monitor's bounds (`[sensor.divergence]`), SI (m for linear axes, rad for angular ones).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DivergenceConfig {
    /// Per axis, the largest |measured - counted| that is not a divergence, m or rad; `None`:
    /// the axis is not watched.
    pub bound: PerAxis<Option<f64>>,
    /// How long the difference must stay past the bound to be a fault, s.
    pub hold_s: f64,
    /// The bound grows by |velocity| x this, s (an unmodelled lag between motor and plate).
    pub lag_allowance_s: f64,
    /// Time constant of the mean difference the drift warning watches, s.
    pub drift_window_s: f64,
    /// A fault ends the run (false: a warning only).
    pub fault: bool,
}

impl Default for DivergenceConfig {
    fn default() -> Self {
        DivergenceConfig {
            bound: PerAxis([None; 4]),
            hold_s: DEFAULT_HOLD_S,
            lag_allowance_s: DEFAULT_LAG_ALLOWANCE_S,
            drift_window_s: DEFAULT_DRIFT_WINDOW_S,
            fault: true,
        }
    }
}

/// [`DivergenceConfig::hold_s`]'s default, s.
pub const DEFAULT_HOLD_S: f64 = 0.5;
/// [`DivergenceConfig::lag_allowance_s`]'s default, s: two 50 Hz ticks.
pub const DEFAULT_LAG_ALLOWANCE_S: f64 = 0.04;
/// [`DivergenceConfig::drift_window_s`]'s default, s.
pub const DEFAULT_DRIFT_WINDOW_S: f64 = 10.0;

/// The measured and counted positions parted for longer than the hold time.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error(
    "{axis} measured {measured:.2} {unit}, commanded (the controller's count) {counted:.2} {unit} \
     for {for_s:.2} s (bound {bound:.2} {unit}): lost steps or a jam",
    axis = axis.name(),
    measured = axis.display(*measured_si).0,
    counted = axis.display(*counted_si).0,
    bound = axis.display(*bound_si).0,
    unit = axis.display(0.0).1,
)]
pub struct DivergenceFault {
    /// The axis.
    pub axis: AxisId,
    /// What the sensor measured, m or rad.
    pub measured_si: f64,
    /// What the controller counted at the same instant, m or rad.
    pub counted_si: f64,
    /// The bound at that instant (speed allowance included), m or rad.
    pub bound_si: f64,
    /// How long the difference has been past the bound, s.
    pub for_s: f64,
}

/// What one sample gave.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Verdict {
    /// Within the bounds (or not comparable: before the history, an unwatched axis).
    Fine,
    /// The mean difference on an axis passed half its bound (reported once per episode).
    Drift {
        /// The axis.
        axis: AxisId,
        /// The mean difference, m or rad.
        mean_si: f64,
        /// The bound, m or rad.
        bound_si: f64,
    },
    /// Past the bound for longer than the hold time.
    Fault(DivergenceFault),
}

#[derive(Debug, Clone, Copy, Default)]
struct AxisWatch {
    /// Observation time the difference first went past the bound, s.
    over_since_s: Option<f64>,
    /// Exponentially weighted mean of the difference, m or rad.
    mean_si: f64,
    /// Observation time of the last sample, s.
    last_s: Option<f64>,
    /// A drift warning was given and the mean has not come back under a quarter bound.
    drifting: bool,
    /// A fault was given (a warning-only monitor reports each episode once).
    faulted: bool,
}

/// The monitor (see the module doc).
#[derive(Debug, Clone)]
pub struct Divergence {
    config: DivergenceConfig,
    /// Whether each axis is continuous (its difference wraps at a full turn).
    continuous: PerAxis<bool>,
    /// (time s, counted positions) per tick, oldest first from `head`.
    ring: Vec<(f64, PerAxis<f64>)>,
    head: usize,
    len: usize,
    watch: PerAxis<AxisWatch>,
    /// Samples older than the history (not compared).
    pub too_old: u64,
    /// Samples compared.
    pub compared: u64,
    /// Largest |difference| seen per axis, m or rad.
    pub max_abs_diff_si: PerAxis<f64>,
}

impl Divergence {
    /// A monitor keeping `history_ticks` ticks of counters (at least 2); `continuous` axes
    /// compare modulo a full turn.
    pub fn new(config: DivergenceConfig, continuous: PerAxis<bool>, history_ticks: usize) -> Self {
        let cap = history_ticks.max(2);
        Divergence {
            config,
            continuous,
            ring: vec![(0.0, PerAxis([0.0; 4])); cap],
            head: 0,
            len: 0,
            watch: PerAxis([AxisWatch::default(); 4]),
            too_old: 0,
            compared: 0,
            max_abs_diff_si: PerAxis([0.0; 4]),
        }
    }

    /// The configuration.
    pub fn config(&self) -> &DivergenceConfig {
        &self.config
    }

    /// Records the counters the controllers reported at `t_s` (the tick's deadline, s since the
    /// start). Times must not go backwards.
    pub fn on_counters(&mut self, t_s: f64, counted_si: PerAxis<f64>) {
        let cap = self.ring.len();
        if self.len == cap {
            self.ring[self.head] = (t_s, counted_si);
            self.head = (self.head + 1) % cap;
        } else {
            self.ring[(self.head + self.len) % cap] = (t_s, counted_si);
            self.len += 1;
        }
    }

    fn at(&self, i: usize) -> &(f64, PerAxis<f64>) {
        &self.ring[(self.head + i) % self.ring.len()]
    }

    /// The counted position and velocity of `axis` at `t_s`, interpolated between ticks (held
    /// after the last one); None before the history.
    fn counted_at(&self, axis: AxisId, t_s: f64) -> Option<(f64, f64)> {
        if self.len == 0 || t_s < self.at(0).0 {
            return None;
        }
        let i = axis.index();
        // The newest tick at or before t_s (the history is short: a linear scan from the end).
        let mut k = self.len - 1;
        while k > 0 && self.at(k).0 > t_s {
            k -= 1;
        }
        let (t0, p0) = *self.at(k);
        if k + 1 < self.len {
            let (t1, p1) = *self.at(k + 1);
            let v = (p1.0[i] - p0.0[i]) / (t1 - t0).max(1e-12);
            return Some((p0.0[i] + v * (t_s - t0), v));
        }
        let v = if k > 0 {
            let (tp, pp) = *self.at(k - 1);
            (p0.0[i] - pp.0[i]) / (t0 - tp).max(1e-12)
        } else {
            0.0
        };
        Some((p0.0[i], v))
    }

    /// Compares one sample observed at `observed_t_s` (s since the start) with the counters.
    /// The first axis past its hold time is the fault; otherwise the first new drift.
    pub fn on_sample(&mut self, observed_t_s: f64, measured_si: &PerAxis<Option<f64>>) -> Verdict {
        let mut verdict = Verdict::Fine;
        let mut any = false;
        for a in AxisId::ALL {
            let (Some(bound), Some(m)) = (self.config.bound[a], measured_si[a]) else {
                continue;
            };
            let Some((counted, v)) = self.counted_at(a, observed_t_s) else {
                self.too_old += 1;
                continue;
            };
            any = true;
            let mut d = m - counted;
            if self.continuous[a] {
                d = wrap_pi(d);
            }
            let max = &mut self.max_abs_diff_si.0[a.index()];
            *max = max.max(d.abs());
            let bound_now = bound + v.abs() * self.config.lag_allowance_s;
            let w = &mut self.watch.0[a.index()];
            let dt = w.last_s.map_or(0.0, |l| (observed_t_s - l).max(0.0));
            w.last_s = Some(observed_t_s);
            let alpha = (dt / self.config.drift_window_s.max(1e-9)).min(1.0);
            w.mean_si += alpha * (d - w.mean_si);
            if d.abs() > bound_now {
                let since = *w.over_since_s.get_or_insert(observed_t_s);
                let for_s = observed_t_s - since;
                if for_s >= self.config.hold_s && !w.faulted {
                    w.faulted = !self.config.fault;
                    if !matches!(verdict, Verdict::Fault(_)) {
                        verdict = Verdict::Fault(DivergenceFault {
                            axis: a,
                            measured_si: m,
                            counted_si: counted,
                            bound_si: bound_now,
                            for_s,
                        });
                    }
                }
            } else {
                w.over_since_s = None;
                w.faulted = false;
            }
            if w.mean_si.abs() > bound / 2.0 && !w.drifting {
                w.drifting = true;
                if verdict == Verdict::Fine {
                    verdict = Verdict::Drift {
                        axis: a,
                        mean_si: w.mean_si,
                        bound_si: bound,
                    };
                }
            } else if w.mean_si.abs() < bound / 4.0 {
                w.drifting = false;
            }
        }
        if any {
            self.compared += 1;
        }
        verdict
    }
}

/// `x` wrapped into (-pi, pi].
fn wrap_pi(x: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    let r = x.rem_euclid(tau);
    if r > std::f64::consts::PI { r - tau } else { r }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn swing_only(bound_rad: f64) -> DivergenceConfig {
        DivergenceConfig {
            bound: PerAxis([None, None, Some(bound_rad), None]),
            ..DivergenceConfig::default()
        }
    }

    fn measured(swing: f64) -> PerAxis<Option<f64>> {
        PerAxis([None, None, Some(swing), None])
    }

    fn counters(swing: f64) -> PerAxis<f64> {
        PerAxis([0.0, 0.0, swing, 0.0])
    }

    /// A plate that follows a sine exactly (sampled between ticks) is never a divergence, and
    /// the interpolated counters match it to the interpolation's own error.
    #[test]
    fn a_plate_that_follows_is_fine() {
        let mut d = Divergence::new(swing_only(0.002), PerAxis([false; 4]), 100);
        let f = |t: f64| 0.1 * (2.0 * std::f64::consts::PI * 0.1 * t).sin();
        for n in 0..2000 {
            let t = n as f64 * 0.02;
            d.on_counters(t, counters(f(t)));
            // Sampled 7 ms after the tick, 3 ms of latency already subtracted.
            let obs = t - 0.013;
            if obs > 0.0 {
                assert_eq!(d.on_sample(obs, &measured(f(obs))), Verdict::Fine, "t {t}");
            }
        }
        assert!(d.compared > 1900);
        // Linear interpolation error of a sine: A w^2 h^2 / 8.
        let w = 2.0 * std::f64::consts::PI * 0.1;
        assert!(d.max_abs_diff_si[AxisId::Swing] <= 0.1 * w * w * 0.02 * 0.02 / 8.0 * 1.01);
    }

    /// A stall: the counter keeps moving, the plate stays. The fault comes once the difference
    /// has been past the bound for the hold time, naming both values.
    #[test]
    fn a_stall_is_a_fault_after_the_hold_time() {
        let cfg = swing_only(0.01);
        let mut d = Divergence::new(cfg, PerAxis([false; 4]), 100);
        let v = 0.1; // rad/s
        let mut fault_at = None;
        for n in 0..200 {
            let t = n as f64 * 0.02;
            d.on_counters(t, counters(v * t));
            let plate = if t < 1.0 { v * t } else { v * 1.0 };
            if let Verdict::Fault(f) = d.on_sample(t, &measured(plate)) {
                fault_at = Some((t, f));
                break;
            }
        }
        let (t, f) = fault_at.expect("a fault");
        // Past the bound when v (t - 1) > bound + v lag => t > 1 + 0.1 + 0.04; then the hold.
        let over = 1.0 + 0.01 / v + cfg.lag_allowance_s;
        assert!(
            t >= over + cfg.hold_s - 0.02 && t <= over + cfg.hold_s + 0.04,
            "{t}"
        );
        assert_eq!(f.axis, AxisId::Swing);
        assert!(f.counted_si > f.measured_si);
        let text = f.to_string();
        assert!(
            text.starts_with("swing measured 5.73 deg, commanded"),
            "{text}"
        );
        assert!(text.ends_with("lost steps or a jam"), "{text}");
    }

    /// A jolt shorter than the hold time is not a fault.
    #[test]
    fn a_short_excursion_is_not_a_fault() {
        let mut d = Divergence::new(swing_only(0.01), PerAxis([false; 4]), 100);
        for n in 0..200 {
            let t = n as f64 * 0.02;
            d.on_counters(t, counters(0.0));
            let jolt = if (1.0..1.3).contains(&t) { 0.05 } else { 0.0 };
            assert!(!matches!(
                d.on_sample(t, &measured(jolt)),
                Verdict::Fault(_)
            ));
        }
    }

    /// A constant offset of 0.6 bound is a drift (once), never a fault.
    #[test]
    fn an_offset_is_a_drift_warning_once() {
        let mut d = Divergence::new(swing_only(0.01), PerAxis([false; 4]), 100);
        let mut drifts = 0;
        for n in 0..5000 {
            let t = n as f64 * 0.02;
            d.on_counters(t, counters(0.0));
            match d.on_sample(t, &measured(0.006)) {
                Verdict::Drift { axis, .. } => {
                    assert_eq!(axis, AxisId::Swing);
                    drifts += 1;
                }
                Verdict::Fault(f) => panic!("{f}"),
                Verdict::Fine => {}
            }
        }
        assert_eq!(drifts, 1);
    }

    /// A continuous axis compares modulo a full turn: a heading one turn off is no divergence.
    #[test]
    fn a_continuous_axis_wraps() {
        let cfg = DivergenceConfig {
            bound: PerAxis([None, None, None, Some(0.01)]),
            ..DivergenceConfig::default()
        };
        let mut d = Divergence::new(cfg, PerAxis([false, false, false, true]), 10);
        for n in 0..100 {
            let t = n as f64 * 0.02;
            d.on_counters(t, PerAxis([0.0, 0.0, 0.0, 3.1]));
            let m = PerAxis([None, None, None, Some(3.1 - std::f64::consts::TAU)]);
            assert_eq!(d.on_sample(t, &m), Verdict::Fine);
        }
        assert!(d.max_abs_diff_si[AxisId::Rotary] < 1e-9);
    }

    /// Samples older than the history are counted, not compared.
    #[test]
    fn samples_before_the_history_are_not_compared() {
        let mut d = Divergence::new(swing_only(0.01), PerAxis([false; 4]), 4);
        for n in 0..10 {
            d.on_counters(n as f64 * 0.02, counters(0.0));
        }
        assert_eq!(d.on_sample(0.01, &measured(1.0)), Verdict::Fine);
        assert_eq!(d.too_old, 1);
        assert_eq!(d.compared, 0);
    }
}
