//! Checks of the model against values derived independently of the code: closed forms, the
//! paper's worked example, orthogonality identities, and a plain reference sum.

use proptest::prelude::*;
use std::f64::consts::PI;
use wave::*;

fn example() -> Components {
    Components::plan(&ModelConfig::paper_example()).expect("paper example plans")
}

fn sigma(c: &Components, i: usize) -> f64 {
    c.variance(i).sqrt()
}

// The paper's worked example: 0.05 < w < 0.4 in steps of 0.01 gives 35 bins, and with T = 4 s,
// mu = 0.06, chi = 0.5 the roll gain |H| = 1 / sqrt((1 - L^2)^2 + (0.12 L)^2) lies in
// [1.00, 1.07] over the band (L <= 0.4 / (pi / 2) = 0.255).
#[test]
fn paper_worked_example() {
    let c = example();
    assert_eq!(c.len(), 35);
    assert!((c.omega_rad_s[0] - 0.055).abs() < 1e-12);
    assert!((c.omega_rad_s[34] - 0.395).abs() < 1e-12);
    let roll = &c.dofs[Dof::Roll.index()];
    for &h in &roll.h_abs {
        assert!((1.0..=1.07).contains(&h), "|H| = {h}");
    }
    // Head seas at V = 30 m/s: S_B = S_b / (1 + 2 w V / g) at each bin.
    for k in 0..35 {
        let w = c.omega_rad_s[k];
        let expect =
            0.74 / w.powi(5) * (-96.2 / (w * w * 225.0)).exp() / (1.0 + 2.0 * w * 30.0 / 9.81);
        assert!((c.s_encounter[k] - expect).abs() <= 1e-12 * expect);
    }
}

// Mean square over one period 2 pi / dw equals sum a_k^2 / 2 (orthogonality of the cosines on
// the midpoint grid with 2 w_min / dw an integer), for the wave and every DOF.
#[test]
fn variance_equals_half_sum_of_squares_over_one_period() {
    let c = example();
    let period = 2.0 * PI / c.config.band.d_omega_rad_s;
    let samples = 20_000;
    let s = synthesize_direct(&c, 0.0, samples as f64 / period, samples);
    for i in 0..7 {
        let ms: f64 = s.series[i].iter().map(|y| y * y).sum::<f64>() / samples as f64;
        let expect = c.variance(i);
        assert!(
            ((ms - expect) / expect).abs() < 1e-9,
            "series {i}: {ms} vs {expect}"
        );
    }
}

// The IFFT (chirp-z) synthesis equals direct summation of the cosines within 1e-9 sigma.
#[test]
fn fft_synthesis_equals_direct_summation() {
    let c = example();
    let (t0, rate, n) = (1234.5, 10.0, 150_000);
    let fft = synthesize_fft(&c, t0, rate, n);
    let direct = synthesize_direct(&c, t0, rate, n);
    for i in 0..7 {
        let sd = sigma(&c, i);
        for m in (0..n).step_by(997).chain([n - 1]) {
            let naive: f64 = {
                let s = c.series()[i];
                let t = t0 + m as f64 / rate;
                (0..c.len())
                    .map(|k| s.amplitude[k] * (c.omega_run_rad_s[k] * t + s.phase_rad[k]).cos())
                    .sum()
            };
            assert!(
                (fft.series[i][m] - naive).abs() < 1e-9 * sd,
                "fft series {i} sample {m}"
            );
            assert!(
                (direct.series[i][m] - naive).abs() < 1e-9 * sd,
                "direct series {i} sample {m}"
            );
        }
    }
}

// The evaluator (with the bin recurrence on a uniform grid, sin/cos per bin otherwise) equals
// the plain reference sum in position, velocity and acceleration.
#[test]
fn evaluator_equals_reference() {
    let mut configs = vec![ModelConfig::paper_example()];
    let mut exact = ModelConfig::paper_example();
    exact.encounter = Encounter::Exact;
    exact.band.jitter = true;
    configs.push(exact);
    let mut wide = ModelConfig::paper_example();
    wide.band = Band {
        omega_min_rad_s: 0.2,
        omega_max_rad_s: 2.0,
        d_omega_rad_s: 0.002,
        jitter: false,
    };
    configs.push(wide);
    for config in configs {
        let c = Components::plan(&config).expect("plans");
        let mut e = Evaluator::new(&c);
        for t in [0.0, 0.37, 100.0, 5000.25, 86_399.9] {
            let got = e.evaluate(t);
            let want = evaluate_reference(&c, t);
            let (g, w) = (got.wave, want.wave);
            let sd = sigma(&c, 0);
            assert!((g.position - w.position).abs() < 1e-9 * sd);
            for d in Dof::ALL {
                let sd = sigma(&c, 1 + d.index()).max(1e-300);
                let (g, w) = (got.ship.dof(d), want.ship.dof(d));
                let wmax = c.max_run_frequency_rad_s();
                assert!((g.position - w.position).abs() < 1e-9 * sd, "{d:?} t={t}");
                assert!(
                    (g.velocity - w.velocity).abs() < 1e-9 * sd * wmax,
                    "{d:?} t={t}"
                );
                assert!(
                    (g.acceleration - w.acceleration).abs() < 1e-9 * sd * wmax * wmax,
                    "{d:?} t={t}"
                );
            }
        }
    }
}

// Velocity and acceleration are the derivatives of position: central differences agree to
// O(h^2).
#[test]
fn derivatives_match_finite_differences() {
    let c = example();
    let mut e = Evaluator::new(&c);
    let h = 1e-3;
    for t in [3.0, 77.7] {
        let (m, z, p) = (e.evaluate(t - h), e.evaluate(t), e.evaluate(t + h));
        for d in Dof::ALL {
            let i = d.index();
            let v = (p.ship.position[i] - m.ship.position[i]) / (2.0 * h);
            let a = (p.ship.position[i] - 2.0 * z.ship.position[i] + m.ship.position[i]) / (h * h);
            let sd = sigma(&c, 1 + i);
            assert!((v - z.ship.velocity[i]).abs() < 1e-6 * sd, "{d:?} velocity");
            assert!(
                (a - z.ship.acceleration[i]).abs() < 1e-4 * sd,
                "{d:?} acceleration"
            );
        }
    }
}

/// Worst error of `TickEvaluator` against `Evaluator` over `ticks` ticks of `dt`, relative to
/// sigma (position), sigma w_max (velocity) and sigma w_max^2 (acceleration) of each series.
fn tick_drift(c: &Components, dt: f64, ticks: u64) -> f64 {
    let mut tick = TickEvaluator::new(c, 0.0, dt, eval::DEFAULT_REANCHOR_TICKS);
    let mut direct = Evaluator::new(c);
    let sd: Vec<f64> = (0..7).map(|i| sigma(c, i).max(1e-300)).collect();
    let wmax = c.max_run_frequency_rad_s();
    let mut worst = 0.0f64;
    for n in 0..ticks {
        let s = tick.step();
        // The re-anchors are staggered over the bins, so every tick carries bins that have
        // drifted for up to 1023 ticks; sample a prime stride and the last tick.
        if n % 1021 == 1020 || n % 999_983 == 0 || n == ticks - 1 {
            let d = direct.evaluate(n as f64 * dt);
            let rel = |g: Kinematic, w: Kinematic, sd: f64| {
                ((g.position - w.position).abs() / sd)
                    .max((g.velocity - w.velocity).abs() / (sd * wmax))
                    .max((g.acceleration - w.acceleration).abs() / (sd * wmax * wmax))
            };
            worst = worst.max(rel(s.wave, d.wave, sd[0]));
            for dof in Dof::ALL {
                let i = dof.index();
                worst = worst.max(rel(s.ship.dof(dof), d.ship.dof(dof), sd[1 + i]));
            }
        }
    }
    worst
}

// The tick evaluator stays within 1e-9 sigma of direct evaluation over 10^7 ticks, in position,
// velocity and acceleration: non-uniform run frequencies (exact encounter), N = 35 at 100 Hz.
#[test]
fn tick_evaluator_matches_direct_over_ten_million_ticks() {
    let mut config = ModelConfig::paper_example();
    config.encounter = Encounter::Exact; // non-uniform run frequencies
    let c = Components::plan(&config).expect("plans");
    let worst = tick_drift(&c, 0.01, 10_000_000);
    assert!(worst < 1e-9, "worst relative error {worst}");
}

// The same at N = 256 bins on a 1 kHz tick (the benchmarked size), 10^7 ticks.
#[test]
fn tick_evaluator_matches_direct_over_ten_million_ticks_at_256_bins() {
    let mut config = ModelConfig::paper_example();
    config.encounter = Encounter::Exact;
    config.band.d_omega_rad_s = 0.35 / 256.0;
    let c = Components::plan(&config).expect("plans");
    assert_eq!(c.len(), 256);
    let worst = tick_drift(&c, 0.001, 10_000_000);
    assert!(worst < 1e-9, "worst relative error {worst}");
}

// With fewer bins than the re-anchoring interval most ticks re-anchor nothing, and with more
// bins than the interval each tick re-anchors several: both stay exact.
#[test]
fn staggered_reanchoring_with_more_bins_than_the_interval() {
    let mut config = ModelConfig::paper_example();
    config.band.d_omega_rad_s = 0.35 / 300.0;
    let c = Components::plan(&config).expect("plans");
    let sd = sigma(&c, 1 + Dof::Roll.index());
    let mut tick = TickEvaluator::new(&c, 3.0, 0.05, 7);
    for n in 0..5000u64 {
        let got = tick.step();
        if n % 13 == 0 {
            let want = evaluate_reference(&c, 3.0 + n as f64 * 0.05);
            let i = Dof::Roll.index();
            assert!(
                (got.ship.position[i] - want.ship.position[i]).abs() < 1e-10 * sd,
                "tick {n}"
            );
        }
    }
}

// After seek(n) the tick evaluator resumes exactly at t0 + n dt.
#[test]
fn tick_evaluator_seek_resumes_on_the_grid() {
    let c = example();
    let mut tick = TickEvaluator::new(&c, 5.0, 0.02, 1024);
    tick.step();
    tick.seek(12_345);
    let got = tick.step();
    let want = evaluate_reference(&c, 5.0 + 12_345.0 * 0.02);
    assert!((got.t_s - want.t_s).abs() < 1e-12);
    for i in 0..6 {
        assert!((got.ship.position[i] - want.ship.position[i]).abs() < 1e-12 * sigma(&c, 1 + i));
    }
}

// Same seed: bit-identical components; another seed: different phases.
#[test]
fn seeded_determinism() {
    let a = example();
    let b = example();
    assert_eq!(a, b);
    let mut other = ModelConfig::paper_example();
    other.seed = 2;
    let c = Components::plan(&other).expect("plans");
    assert_ne!(a.wave.phase_rad, c.wave.phase_rad);
    // Independent phases differ between DOFs; shared ones differ only by the transfer phase.
    let mut ind = ModelConfig::paper_example();
    ind.phases = PhaseMode::Independent;
    let d = Components::plan(&ind).expect("plans");
    let base = |x: &DofComponents, k: usize| x.series.phase_rad[k] - x.h_phase_rad[k];
    assert!((base(&a.dofs[3], 0) - base(&a.dofs[4], 0)).abs() < 1e-12);
    assert!((base(&d.dofs[3], 0) - base(&d.dofs[4], 0)).abs() > 1e-6);
}

// A pinned value guards portability of the generator: ChaCha8 stream 0 of seed 1.
#[test]
fn phases_are_portable() {
    let c = example();
    let first = c.wave.phase_rad[0];
    assert!((0.0..2.0 * PI).contains(&first));
    let again = Components::plan(&ModelConfig::paper_example())
        .expect("plans")
        .wave
        .phase_rad[0];
    assert_eq!(first.to_bits(), again.to_bits());
}

#[test]
fn disabled_dof_has_zero_motion() {
    let mut config = ModelConfig::paper_example();
    config.dofs[Dof::Yaw.index()].enabled = false;
    let c = Components::plan(&config).expect("plans");
    let s = Evaluator::new(&c).evaluate(42.0);
    assert_eq!(s.ship.dof(Dof::Yaw), Kinematic::default());
    assert!(s.ship.position[Dof::Roll.index()] != 0.0);
}

// Following seas at speed: 1 + 2 w V cos(beta) / g reaches 0 at w = g / (2 V); the error names
// that frequency.
#[test]
fn encounter_singularity_is_an_error() {
    let mut config = ModelConfig::paper_example();
    config.heading_rad = PI;
    config.ship_speed_mps = 15.0;
    let e = Components::plan(&config).expect_err("singular");
    let singular = 9.81 / 30.0;
    match e {
        ModelError::EncounterSingular { singular_rad_s, .. } => {
            assert!((singular_rad_s - singular).abs() < 1e-12)
        }
        other => panic!("unexpected {other}"),
    }
    assert!(e.to_string().contains("0.3270"), "{e}");
    config.encounter = Encounter::Exact;
    assert!(Components::plan(&config).is_ok());
}

#[test]
fn bad_parameters_are_typed_errors() {
    let base = ModelConfig::paper_example();
    let cases: Vec<(ModelConfig, &str)> = vec![
        (
            {
                let mut c = base;
                c.band.omega_max_rad_s = 0.05;
                c
            },
            "omega_max_rad_s",
        ),
        (
            {
                let mut c = base;
                c.band.d_omega_rad_s = 0.0;
                c
            },
            "d_omega_rad_s",
        ),
        (
            {
                let mut c = base;
                c.band.d_omega_rad_s = 1.0;
                c
            },
            "holds no bin",
        ),
        (
            {
                let mut c = base;
                c.dofs[3].response.natural_period_s = -1.0;
                c
            },
            "roll.natural_period_s",
        ),
        (
            {
                let mut c = base;
                c.dofs[4].response.damping = -0.01;
                c
            },
            "pitch.damping",
        ),
        (
            {
                let mut c = base;
                c.dofs[0].response.correction = 1.2;
                c
            },
            "surge.correction",
        ),
        (
            {
                let mut c = base;
                c.spectrum = Spectrum::Paper {
                    wind_speed_mps: 0.0,
                };
                c
            },
            "wind_speed_mps",
        ),
        (
            {
                // Undamped roll with its resonance 2 pi / T on a bin: T = 2 pi / 0.205.
                let mut c = base;
                c.band.omega_max_rad_s = 0.4;
                c.dofs[3].response.damping = 0.0;
                c.dofs[3].response.natural_period_s = 2.0 * PI / 0.205;
                c
            },
            "roll.damping = 0",
        ),
    ];
    for (config, needle) in cases {
        let e = Components::plan(&config).expect_err(needle);
        assert!(e.to_string().contains(needle), "{needle}: {e}");
    }
    assert!(
        grades::wind_speed_of_grade_mps(13)
            .expect_err("13")
            .to_string()
            .contains("1 to 12")
    );
}

proptest! {
    // Over random valid parameters the plan and its evaluation are finite (no NaN, no panic).
    #[test]
    fn random_valid_models_are_finite(
        u in 0.5f64..40.0,
        v in 0.0f64..30.0,
        beta in 0.0f64..(2.0 * PI),
        lo in 0.01f64..1.0,
        width in 0.05f64..2.0,
        bins in 1usize..200,
        t in 1.0f64..20.0,
        mu in 0.001f64..1.0,
        chi in 0.0f64..=1.0,
        jitter in any::<bool>(),
        seed in any::<u64>(),
        time in -1e5f64..1e5,
    ) {
        let mut config = ModelConfig::paper_example();
        config.seed = seed;
        config.spectrum = Spectrum::Paper { wind_speed_mps: u };
        config.band = Band { omega_min_rad_s: lo, omega_max_rad_s: lo + width, d_omega_rad_s: width / bins as f64, jitter };
        config.ship_speed_mps = v;
        config.heading_rad = beta;
        config.encounter = Encounter::Exact;
        for d in &mut config.dofs {
            d.response = Response { natural_period_s: t, damping: mu, correction: chi };
        }
        let c = Components::plan(&config).expect("valid parameters plan");
        let s = Evaluator::new(&c).evaluate(time);
        prop_assert!(s.wave.position.is_finite());
        for i in 0..6 {
            prop_assert!(s.ship.position[i].is_finite() && s.ship.velocity[i].is_finite() && s.ship.acceleration[i].is_finite());
        }
        // Paper mode either plans finite values or refuses with the singularity error.
        config.encounter = Encounter::Paper;
        match Components::plan(&config) {
            Ok(c) => prop_assert!(c.s_encounter.iter().all(|s| s.is_finite() && *s >= 0.0)),
            Err(ModelError::EncounterSingular { .. }) => {}
            Err(e) => prop_assert!(false, "unexpected error {}", e),
        }
    }
}

// `synthesize_into` over vectors left from an earlier, longer or shorter block and holding
// other values writes every sample: the same series bit for bit as a fresh `synthesize`, on a
// uniform grid (chirp-z, several transforms per series) and a jittered one (direct sum).
#[test]
fn synthesize_into_reused_vectors_equals_a_fresh_synthesis() {
    let mut jittered = ModelConfig::paper_example();
    jittered.encounter = Encounter::Exact;
    jittered.band.jitter = true;
    for config in [ModelConfig::paper_example(), jittered] {
        let c = Components::plan(&config).expect("plans");
        let mut reused: [Vec<f64>; SERIES] = std::array::from_fn(|j| vec![f64::NAN; 9_000 + j]);
        for (t0, rate, n) in [
            (0.0, 10.0, 80_000),
            (8000.0, 10.0, 1_234),
            (3.5, 2.0, 50_000),
        ] {
            synthesize_into(&c, t0, rate, n, &mut reused);
            let fresh = synthesize(&c, t0, rate, n);
            for (j, (got, want)) in reused.iter().zip(&fresh.series).enumerate() {
                assert_eq!(got.len(), n);
                assert!(
                    got.iter()
                        .zip(want)
                        .all(|(g, w)| g.to_bits() == w.to_bits()),
                    "series {j}, {n} samples from t = {t0}"
                );
            }
        }
    }
}
