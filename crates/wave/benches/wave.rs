//! Criterion benchmarks of the model's hot paths, each against a baseline in the same run:
//! - one 6-DOF evaluation (position, velocity, acceleration of the wave and six DOFs) at
//!   N = 35, 256, 1024 bins: `Evaluator` (uniform grid: bin recurrence; non-uniform: one
//!   sin/cos per bin), `TickEvaluator::step`, and the plain reference (a cos and a sin per term);
//! - 24 h at 100 Hz of all seven position series: chirp-z FFT against direct summation.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use wave::{
    Band, Components, Encounter, Evaluator, ModelConfig, TickEvaluator, evaluate_reference,
    synthesize_direct, synthesize_fft,
};

fn plan(n: usize, encounter: Encounter) -> Components {
    let mut c = ModelConfig::paper_example();
    c.band = Band {
        omega_min_rad_s: 0.05,
        omega_max_rad_s: 0.40,
        d_omega_rad_s: 0.35 / n as f64,
        jitter: false,
    };
    c.encounter = encounter;
    Components::plan(&c).expect("plans")
}

fn evaluation(c: &mut Criterion) {
    let mut g = c.benchmark_group("eval_6dof");
    for n in [35usize, 256, 1024] {
        let uniform = plan(n, Encounter::Paper);
        let exact = plan(n, Encounter::Exact);
        let mut e = Evaluator::new(&uniform);
        let mut t = 0.0;
        g.bench_with_input(BenchmarkId::new("evaluator_uniform", n), &n, |b, _| {
            b.iter(|| {
                t += 0.01;
                black_box(e.evaluate(black_box(t)))
            })
        });
        let mut e = Evaluator::new(&exact);
        g.bench_with_input(BenchmarkId::new("evaluator_sincos", n), &n, |b, _| {
            b.iter(|| {
                t += 0.01;
                black_box(e.evaluate(black_box(t)))
            })
        });
        let mut tick = TickEvaluator::new(&exact, 0.0, 0.01, wave::eval::DEFAULT_REANCHOR_TICKS);
        g.bench_with_input(BenchmarkId::new("tick_evaluator", n), &n, |b, _| {
            b.iter(|| black_box(tick.step()))
        });
        g.bench_with_input(BenchmarkId::new("reference", n), &n, |b, _| {
            b.iter(|| {
                t += 0.01;
                black_box(evaluate_reference(&uniform, black_box(t)))
            })
        });
    }
    g.finish();
}

fn synthesis(c: &mut Criterion) {
    let mut g = c.benchmark_group("synth_24h_100hz");
    g.sample_size(10);
    let components = plan(35, Encounter::Paper);
    let samples = 24 * 3600 * 100;
    g.bench_function("fft", |b| {
        b.iter(|| black_box(synthesize_fft(&components, 0.0, 100.0, samples)))
    });
    g.bench_function("direct", |b| {
        b.iter(|| black_box(synthesize_direct(&components, 0.0, 100.0, samples)))
    });
    g.finish();
}

criterion_group!(benches, evaluation, synthesis);
criterion_main!(benches);
