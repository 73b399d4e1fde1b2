//! Runs `TickEvaluator::step` and the plain reference (a cos and a sin per term) a given number
//! of times at N bins, for instruction counts under `valgrind --tool=callgrind`, which are
//! repeatable where wall time on a loaded machine is not (docs/PERFORMANCE.md). The difference
//! of two runs with different counts, divided by the difference of the counts, is the cost of
//! one call without the set-up.
//!
//! `cargo run --release -p wave --example tick_count -- BINS TICK_CALLS REFERENCE_CALLS`

use std::hint::black_box;
use wave::{Band, Components, Encounter, ModelConfig, TickEvaluator, evaluate_reference};

fn main() {
    let arg = |i: usize, default: usize| {
        std::env::args()
            .nth(i)
            .and_then(|a| a.parse().ok())
            .unwrap_or(default)
    };
    let (n, ticks, references) = (arg(1, 256), arg(2, 100_000), arg(3, 1_000));
    // The benchmark's plan (crates/wave/benches/wave.rs): the paper example over 0.05-0.40
    // rad/s in n bins, exact encounter.
    let mut c = ModelConfig::paper_example();
    c.band = Band {
        omega_min_rad_s: 0.05,
        omega_max_rad_s: 0.40,
        d_omega_rad_s: 0.35 / n as f64,
        jitter: false,
    };
    c.encounter = Encounter::Exact;
    let components = Components::plan(&c).expect("the paper example plans");
    let mut tick = TickEvaluator::new(&components, 0.0, 0.01, wave::eval::DEFAULT_REANCHOR_TICKS);
    for _ in 0..ticks {
        black_box(tick.step());
    }
    let mut t = 0.0;
    for _ in 0..references {
        t += 0.01;
        black_box(evaluate_reference(&components, black_box(t)));
    }
    println!(
        "{} bins: {ticks} ticks, {references} reference calls",
        components.len()
    );
}
