//! Planner tests: the integer helpers against naive derivations, then property tests of the
//! guarantees in the module docs (limits, no hunting, tracking, infeasible targets).

use super::*;
use crate::axis::paper_platform;
use proptest::prelude::*;

/// Checks every limit on one tick; returns a description of the first violation.
struct LimitChecker {
    lim: TickLimits,
    prev_position: i64,
    prev_step: i64,
}

impl LimitChecker {
    fn new(lim: TickLimits, start: i64) -> Self {
        Self {
            lim,
            prev_position: start,
            prev_step: 0,
        }
    }

    fn check(&mut self, out: &PlannerOutput) -> Result<(), String> {
        let d = out.position_usteps - self.prev_position;
        if d != out.usteps_this_tick {
            return Err(format!("step {d} != reported {}", out.usteps_this_tick));
        }
        if d.abs() > self.lim.max_usteps_per_tick {
            return Err(format!("speed {d} > {}", self.lim.max_usteps_per_tick));
        }
        if (d - self.prev_step).abs() > self.lim.max_usteps_per_tick2 {
            return Err(format!(
                "accel {} -> {d} exceeds {}",
                self.prev_step, self.lim.max_usteps_per_tick2
            ));
        }
        let p = out.position_usteps;
        if let Some(max) = self.lim.travel_max_usteps.filter(|&m| p > m) {
            return Err(format!("position {p} > max {max}"));
        }
        if let Some(min) = self.lim.travel_min_usteps.filter(|&m| p < m) {
            return Err(format!("position {p} < min {min}"));
        }
        // The commanded rate covers the step within the tick and never exceeds the rate limit
        // D / dt (rationally: rate * dt >= |d|, rate <= D / dt rounded up).
        let rate = u128::from(out.step_rate_usteps_per_s);
        let covered = rate * u128::from(self.lim.period_ns);
        if covered < u128::from(d.unsigned_abs()) * 1_000_000_000 {
            return Err(format!("rate {rate} does not cover {d} in one tick"));
        }
        let dmax = u128::from(self.lim.max_usteps_per_tick.unsigned_abs()) * 1_000_000_000;
        if rate > dmax.div_ceil(u128::from(self.lim.period_ns)) {
            return Err(format!("rate {rate} above the speed limit"));
        }
        self.prev_position = out.position_usteps;
        self.prev_step = d;
        Ok(())
    }
}

fn limits(d: i64, a: i64, travel: Option<(i64, i64)>, period_ns: u64) -> TickLimits {
    TickLimits {
        period_ns,
        max_usteps_per_tick: d,
        max_usteps_per_tick2: a,
        travel_min_usteps: travel.map(|t| t.0),
        travel_max_usteps: travel.map(|t| t.1),
    }
}

// S(w) = sum_{i>=1} max(0, w - i a), summed term by term.
fn naive_brake(w: i64, a: i64) -> i128 {
    let mut s = 0i128;
    let mut v = w - a;
    while v > 0 {
        s += i128::from(v);
        v -= a;
    }
    s
}

#[test]
fn brake_distance_matches_the_term_by_term_sum() {
    for a in 1..20 {
        for w in -3..300 {
            assert_eq!(brake_distance(w, a), naive_brake(w, a), "w={w} a={a}");
        }
    }
}

#[test]
fn largest_stoppable_matches_a_linear_search() {
    for a in 1..12 {
        for gap in 0..2000 {
            let mut best = 0;
            for w in 0..=500 {
                if i128::from(w) + naive_brake(w, a) <= i128::from(gap) {
                    best = w;
                }
            }
            assert_eq!(largest_stoppable(gap, a, 500), best, "gap={gap} a={a}");
        }
    }
}

#[test]
fn tick_limits_of_the_paper_platform_at_100_hz() {
    let axes = paper_platform().map(|a| a.validate().expect("valid"));
    let l = TickLimits::new(&axes[0], Duration::from_millis(10)).expect("ok");
    // 12800 usteps/s * 10 ms = 128; 40000 usteps/s^2 * (10 ms)^2 = 4.
    assert_eq!((l.max_usteps_per_tick, l.max_usteps_per_tick2), (128, 4));
    let s = TickLimits::new(&axes[2], Duration::from_millis(10)).expect("ok");
    assert_eq!((s.max_usteps_per_tick, s.max_usteps_per_tick2), (160, 6));
    assert_eq!(l.rate_for(128), 12_800);
    assert_eq!(l.rate_for(-3), 300);
    // 1 kHz: 40000 * 1e-6 = 0.04 usteps/tick^2 < 1: refused, with the highest usable rate.
    match TickLimits::new(&axes[0], Duration::from_millis(1)) {
        Err(PlannerError::TickTooShort {
            max_tick_rate_hz, ..
        }) => assert!((max_tick_rate_hz - 200.0).abs() < 1e-9),
        other => panic!("expected TickTooShort, got {other:?}"),
    }
}

#[test]
fn point_to_point_parks_every_paper_axis_within_limits() {
    let axes = paper_platform().map(|a| a.validate().expect("valid"));
    let period = Duration::from_millis(20);
    for axis in &axes {
        let (lo, hi) = axis.nominal_range_usteps();
        for (start, goal) in [(lo, hi), (hi, axis.neutral_usteps()), (lo + 7, lo + 8)] {
            let mut mv = PointToPoint::new(axis, period, start, goal).expect("valid");
            let mut chk = LimitChecker::new(*mv.limits(), start);
            let nominal_ticks = mv.nominal_duration_s() / 0.020;
            let mut ticks = 0u32;
            let mut last = start;
            let mut dir = 0i64;
            for out in mv.by_ref() {
                chk.check(&out).expect("limits");
                let s = out.usteps_this_tick.signum();
                assert!(dir == 0 || s == 0 || s == dir, "direction flip");
                if s != 0 {
                    dir = s;
                }
                last = out.position_usteps;
                ticks += 1;
                assert!(ticks < 100_000);
            }
            assert_eq!(last, goal, "{}: ends on the goal", axis.name());
            // Discrete trapezoid: at most a few ticks beyond the continuous one (rounding of the
            // phase boundaries and the final partial step).
            assert!(
                f64::from(ticks) <= nominal_ticks + 4.0,
                "{}: {ticks} ticks vs nominal {nominal_ticks}",
                axis.name()
            );
        }
    }
}

/// 10^6 ticks of adversarial targets per case, on the paper axes at 50 Hz and on tight limits.
#[test]
fn limits_hold_over_a_million_ticks_of_random_targets() {
    use rand_like::Lcg;
    let cases = [
        limits(128, 4, Some((0, 320_000)), 10_000_000),
        limits(3, 1, Some((-50, 50)), 5_000_000),
        limits(1000, 37, None, 20_000_000),
    ];
    for (ci, lim) in cases.into_iter().enumerate() {
        let start = lim.travel_min_usteps.unwrap_or(0);
        let mut planner = Planner::from_limits(lim, start).expect("valid");
        let mut chk = LimitChecker::new(lim, start);
        let mut rng = Lcg(0x9E37_79B9_7F4A_7C15 ^ ci as u64);
        let span = lim
            .travel_max_usteps
            .zip(lim.travel_min_usteps)
            .map_or(1e6, |(hi, lo)| (hi - lo) as f64);
        let mut target = 0.0f64;
        let mut vel = 0.0f64;
        for k in 0..1_000_000u32 {
            // Every 200 ticks pick a new regime: jump, ramp beyond travel, fast sine, NaN.
            if k % 200 == 0 {
                target = (rng.unit() * 1.6 - 0.3) * span;
                vel = (rng.unit() - 0.5) * 4.0 * lim.max_usteps_per_tick as f64;
            }
            let regime = (k / 200) % 4;
            let (p, v) = match regime {
                0 => (target, 0.0),
                1 => {
                    target += vel;
                    (target, vel)
                }
                2 => {
                    let w = 0.05;
                    let amp = span * 0.7;
                    let t = f64::from(k);
                    (amp * (w * t).sin(), amp * w * (w * t).cos())
                }
                _ => {
                    if k % 7 == 0 {
                        (f64::NAN, f64::INFINITY)
                    } else {
                        (target, vel)
                    }
                }
            };
            let out = planner.step_usteps(p, v);
            if let Err(e) = chk.check(&out) {
                panic!("case {ci} tick {k}: {e}");
            }
        }
    }
}

/// A tiny deterministic generator for the long test (proptest drives the rest).
mod rand_like {
    pub struct Lcg(pub u64);
    impl Lcg {
        pub fn unit(&mut self) -> f64 {
            self.0 = self
                .0
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
    }
}

fn arb_limits() -> impl Strategy<Value = TickLimits> {
    (
        1i64..400,
        1i64..60,
        prop::option::of((-200_000i64..0, 1i64..200_000)),
        prop::sample::select(vec![5_000_000u64, 10_000_000, 16_666_667, 20_000_000]),
    )
        .prop_map(|(d, a, t, p)| limits(d, a, t, p))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    /// Limits hold for arbitrary target sequences (piecewise random jumps and velocities).
    #[test]
    fn limits_hold_for_arbitrary_targets(
        lim in arb_limits(),
        start_frac in 0.0f64..1.0,
        targets in prop::collection::vec((-1e6f64..1e6, -1e3f64..1e3, 1u32..400), 1..30),
    ) {
        let (lo, hi) = (lim.travel_min_usteps.unwrap_or(-1_000_000), lim.travel_max_usteps.unwrap_or(1_000_000));
        let start = lo + ((hi - lo) as f64 * start_frac) as i64;
        let mut planner = Planner::from_limits(lim, start).expect("valid");
        let mut chk = LimitChecker::new(lim, start);
        for (p, v, ticks) in targets {
            let mut p = p;
            for _ in 0..ticks {
                p += v;
                let out = planner.step_usteps(p, v);
                prop_assert!(chk.check(&out).is_ok(), "{:?}", chk.check(&out));
            }
        }
    }

    /// No hunting: from rest, a stationary target is reached without reversing and then held with
    /// zero steps per tick, at the nearest microstep.
    #[test]
    fn stationary_target_ends_at_rest_without_reversal(
        lim in arb_limits(),
        start_frac in 0.0f64..1.0,
        target_frac in -0.2f64..1.2,
        frac in 0.0f64..1.0,
    ) {
        let (lo, hi) = (lim.travel_min_usteps.unwrap_or(-100_000), lim.travel_max_usteps.unwrap_or(100_000));
        let start = lo + ((hi - lo) as f64 * start_frac) as i64;
        let target = (lo as f64 + (hi - lo) as f64 * target_frac).floor() + frac;
        let mut planner = Planner::from_limits(lim, start).expect("valid");
        let mut chk = LimitChecker::new(lim, start);
        let mut dir = 0i64;
        let mut rest_ticks = 0u32;
        let nearest = (target + 0.5).floor() as i64;
        let expected = if lim.travel_min_usteps.is_some() { nearest.clamp(lo, hi) } else { nearest };
        let mut k = 0u32;
        while rest_ticks < 200 {
            let out = planner.step_usteps(target, 0.0);
            prop_assert!(chk.check(&out).is_ok());
            let s = out.usteps_this_tick.signum();
            prop_assert!(dir == 0 || s == 0 || s == dir, "direction flip at tick {}", k);
            if s != 0 {
                dir = s;
                prop_assert_eq!(rest_ticks, 0, "moved again after coming to rest");
            } else if out.position_usteps == expected {
                rest_ticks += 1;
            }
            k += 1;
            prop_assert!(k < 1_000_000, "did not converge");
        }
        prop_assert_eq!(planner.position_usteps(), expected);
    }

    /// Tracking: a feasible target (|ΔP| <= D - 1, |ΔΔP| <= A - 2, V exact) is followed on the
    /// nearest microstep (error <= 1/2) after the transient, for a sum of two sines.
    #[test]
    fn feasible_target_is_tracked_to_half_a_microstep(
        d in 20i64..400,
        a in 3i64..60,
        amp_frac in 0.05f64..1.0,
        w_frac in 0.05f64..1.0,
        phase in 0.0f64..core::f64::consts::TAU,
        second in 0.0f64..0.3,
    ) {
        let lim = limits(d, a, Some((-2_000_000, 2_000_000)), 10_000_000);
        // P(t) = c1 sin(w t + phase) + c2 sin(3 w t); choose w, c so that peak |V| <= D - 1 and
        // peak |acceleration| <= A - 2 (per tick, per tick^2), with some margin for the
        // difference between derivative and finite difference.
        let vmax = (d - 1) as f64 * 0.95;
        let amax = (a - 2).max(1) as f64 * 0.9;
        let w = w_frac * (amax / vmax).min(0.5);
        let c_total = (vmax / w).min(amax / (w * w)) * amp_frac;
        // c1 w + 3 c2 w <= vmax and c1 w^2 + 9 c2 w^2 <= amax with c1 + 9 c2 = c_total.
        let c2 = c_total * second / 9.0;
        let c1 = c_total - 9.0 * c2;
        let pos = |t: f64| c1 * (w * t + phase).sin() + c2 * (3.0 * w * t).sin();
        let vel = |t: f64| c1 * w * (w * t + phase).cos() + 3.0 * c2 * w * (3.0 * w * t).cos();
        let start = (pos(0.0) + 0.5).floor() as i64;
        let mut planner = Planner::from_limits(lim, start).expect("valid");
        let mut chk = LimitChecker::new(lim, start);
        // Transient: from rest to the target's speed takes at most D/A ticks of acceleration,
        // then the position gap closes at the same rate; 4 D / A + 20 ticks is ample.
        let settle = (4 * d / a + 20) as u32;
        for k in 1..20_000u32 {
            let t = f64::from(k);
            let out = planner.step_usteps(pos(t), vel(t));
            prop_assert!(chk.check(&out).is_ok());
            if k > settle {
                let err = out.position_usteps as f64 - pos(t);
                prop_assert!(out.on_target, "tick {}: off target by {}", k, err);
                prop_assert!(err.abs() <= 0.5 + 1e-9);
            }
        }
    }

    /// An infeasible target (twice the speed limit) is followed at the limits, flagged, within
    /// travel, and tracked again once it is feasible.
    #[test]
    fn infeasible_target_is_flagged_and_recovered(
        d in 5i64..300,
        a in 1i64..40,
        amp in 1000.0f64..50_000.0,
    ) {
        let lim = limits(d, a, Some((-40_000, 40_000)), 10_000_000);
        let w = 2.0 * d as f64 / amp;
        let mut planner = Planner::from_limits(lim, 0).expect("valid");
        let mut chk = LimitChecker::new(lim, 0);
        let mut flagged = 0u32;
        for k in 1..5000u32 {
            let t = f64::from(k);
            let out = planner.step_usteps(amp * (w * t).sin(), amp * w * (w * t).cos());
            prop_assert!(chk.check(&out).is_ok());
            if !out.on_target {
                flagged += 1;
            }
        }
        prop_assert!(flagged > 0, "an infeasible target must be reported");
        // Then the target stops: the planner comes back on target and stays.
        let mut on = 0u32;
        for _ in 0..200_000u32 {
            let out = planner.step_usteps(1234.25, 0.0);
            prop_assert!(chk.check(&out).is_ok());
            if out.on_target && out.usteps_this_tick == 0 { on += 1 } else { prop_assert_eq!(on, 0) }
            if on > 50 { break; }
        }
        prop_assert!(on > 50);
        prop_assert_eq!(planner.position_usteps(), 1234);
    }
}
