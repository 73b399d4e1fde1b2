//! Evaluation of the planned sums (eqs. 15 and 17) with exact derivatives.
//!
//! Each series is Y(t) = sum_k c_k cos(w_k t + phi_k) = sum_k A_k cos(w_k t) - B_k sin(w_k t)
//! with A_k = c_k cos phi_k, B_k = c_k sin phi_k; then Y' = -sum_k w_k (A_k sin + B_k cos) and
//! Y'' = -sum_k w_k^2 (A_k cos - B_k sin). All seven series share the frequencies, so the
//! phasors e^{j w_k t} are computed once per evaluation:
//! - [`Evaluator`] at any t: by the recurrence e^{j w_{k+1} t} = e^{j w_k t} e^{j dw t} on a
//!   uniform grid (re-anchored with an exact sin/cos every [`K_ANCHOR`] bins), by one sin/cos
//!   per bin otherwise;
//! - [`TickEvaluator`] on a fixed tick: by the recurrence e^{j w_k (n+1) dt} =
//!   e^{j w_k n dt} e^{j w_k dt}, re-anchored exactly every `reanchor_ticks` ticks.
//!
//! Neither allocates after construction; both do O(7 N) work per call.

use crate::plan::Components;
use crate::{DOF_COUNT, Kinematic, SeaState, ShipMotion};

/// The recurrence over bins is re-anchored with an exact sin/cos every this many bins.
pub const K_ANCHOR: usize = 64;

/// Number of series evaluated together: the wave and the six DOFs.
pub const SERIES: usize = 1 + DOF_COUNT;

/// Lanes per bin: the seven series padded to eight, so each bin's coefficients are one
/// contiguous block that the compiler turns into straight vector arithmetic.
const LANES: usize = 8;

/// Coefficients of the seven series, interleaved by bin (`a[k * LANES + j]` is series j at bin
/// k), with the per-bin phasor scratch. Shared by both evaluators.
#[derive(Debug, Clone)]
struct Kernel {
    n: usize,
    omega: Vec<f64>,
    omega2: Vec<f64>,
    /// c cos phi and c sin phi of series j at bin k, at `k * LANES + j` (lane 7 is zero).
    a: Vec<f64>,
    b: Vec<f64>,
    // Scratch, one entry per bin: cos(w_k t), sin(w_k t).
    c: Vec<f64>,
    s: Vec<f64>,
}

impl Kernel {
    fn new(components: &Components) -> Kernel {
        let n = components.len();
        let mut a = vec![0.0; LANES * n];
        let mut b = vec![0.0; LANES * n];
        for (j, series) in components.series().iter().enumerate() {
            for (k, (c, p)) in series.amplitude.iter().zip(&series.phase_rad).enumerate() {
                a[k * LANES + j] = c * p.cos();
                b[k * LANES + j] = c * p.sin();
            }
        }
        let omega = components.omega_run_rad_s.clone();
        let omega2 = omega.iter().map(|w| w * w).collect();
        Kernel {
            n,
            omega,
            omega2,
            a,
            b,
            c: vec![0.0; n],
            s: vec![0.0; n],
        }
    }

    /// Sums all series from the phasor scratch: with p = A cos - B sin and q = A sin + B cos,
    /// Y = sum p, Y' = -sum w q, Y'' = -sum w^2 p.
    fn accumulate(&mut self, t_s: f64) -> SeaState {
        let mut pos = [0.0f64; LANES];
        let mut vel = [0.0f64; LANES];
        let mut acc = [0.0f64; LANES];
        for (k, (a, b)) in self
            .a
            .chunks_exact(LANES)
            .zip(self.b.chunks_exact(LANES))
            .enumerate()
        {
            let (c, s, w, w2) = (self.c[k], self.s[k], self.omega[k], self.omega2[k]);
            for j in 0..LANES {
                let p = a[j] * c - b[j] * s;
                let q = a[j] * s + b[j] * c;
                pos[j] += p;
                vel[j] += w * q;
                acc[j] += w2 * p;
            }
        }
        let kin = |j: usize| Kinematic {
            position: pos[j],
            velocity: -vel[j],
            acceleration: -acc[j],
        };
        let mut ship = ShipMotion::default();
        for i in 0..DOF_COUNT {
            let k = kin(1 + i);
            ship.position[i] = k.position;
            ship.velocity[i] = k.velocity;
            ship.acceleration[i] = k.acceleration;
        }
        SeaState {
            t_s,
            wave: kin(0),
            ship,
        }
    }
}

/// Evaluates the wave and the six DOFs at any time t (s), exactly (analytic derivatives).
#[derive(Debug, Clone)]
pub struct Evaluator {
    kernel: Kernel,
    uniform: Option<(f64, f64)>,
}

impl Evaluator {
    /// Precomputes the coefficients of `components`; allocates only here.
    pub fn new(components: &Components) -> Evaluator {
        Evaluator {
            kernel: Kernel::new(components),
            uniform: components.uniform_grid(),
        }
    }

    /// The sea state at `t_s`: wave elevation X(t) (eq. 15) and ship motion Y(t) (eq. 17) with
    /// their first and second time derivatives. No heap allocation.
    pub fn evaluate(&mut self, t_s: f64) -> SeaState {
        let k = &mut self.kernel;
        match self.uniform {
            Some((w0, dw)) => {
                let (rs, rc) = (dw * t_s).sin_cos();
                let (mut zr, mut zi) = (0.0, 0.0);
                for i in 0..k.n {
                    if i % K_ANCHOR == 0 {
                        let (si, ci) = ((w0 + i as f64 * dw) * t_s).sin_cos();
                        (zr, zi) = (ci, si);
                    }
                    k.c[i] = zr;
                    k.s[i] = zi;
                    (zr, zi) = (zr * rc - zi * rs, zr * rs + zi * rc);
                }
            }
            None => {
                for i in 0..k.n {
                    let (si, ci) = (k.omega[i] * t_s).sin_cos();
                    k.c[i] = ci;
                    k.s[i] = si;
                }
            }
        }
        k.accumulate(t_s)
    }
}

/// Evaluates on a fixed tick t_n = t0 + n dt by advancing each phasor with one complex
/// multiplication per bin, re-anchoring with exact sin/cos every `reanchor_ticks` ticks so the
/// rounding drift stays below 1e-12 of the amplitude. Same output as [`Evaluator`] within
/// 1e-9 sigma (tested over 10^7 ticks).
#[derive(Debug, Clone)]
pub struct TickEvaluator {
    kernel: Kernel,
    t0_s: f64,
    dt_s: f64,
    tick: u64,
    reanchor_ticks: u64,
    force_anchor: bool,
    // Per-bin step e^{j w_k dt}.
    step_c: Vec<f64>,
    step_s: Vec<f64>,
}

/// Default re-anchoring interval of [`TickEvaluator`], ticks.
pub const DEFAULT_REANCHOR_TICKS: u64 = 1024;

impl TickEvaluator {
    /// An evaluator whose first [`step`](Self::step) returns the state at `t0_s`, then every
    /// `dt_s` seconds. `reanchor_ticks` >= 1.
    pub fn new(
        components: &Components,
        t0_s: f64,
        dt_s: f64,
        reanchor_ticks: u64,
    ) -> TickEvaluator {
        let kernel = Kernel::new(components);
        let (step_s, step_c) = kernel.omega.iter().map(|w| (w * dt_s).sin_cos()).unzip();
        TickEvaluator {
            kernel,
            t0_s,
            dt_s,
            tick: 0,
            reanchor_ticks: reanchor_ticks.max(1),
            force_anchor: true,
            step_c,
            step_s,
        }
    }

    /// Time of the state the next call returns, s.
    pub fn next_t_s(&self) -> f64 {
        self.t0_s + self.tick as f64 * self.dt_s
    }

    /// Jumps to tick `tick` (after skipped ticks): the next [`step`](Self::step) returns the
    /// state at t0 + tick dt, re-anchored exactly. No heap allocation.
    pub fn seek(&mut self, tick: u64) {
        if tick != self.tick {
            self.tick = tick;
            self.force_anchor = true;
        }
    }

    /// The state at the current tick, then advances one tick. No heap allocation.
    pub fn step(&mut self) -> SeaState {
        let t = self.next_t_s();
        let k = &mut self.kernel;
        if self.force_anchor || self.tick.is_multiple_of(self.reanchor_ticks) {
            self.force_anchor = false;
            for i in 0..k.n {
                let (si, ci) = (k.omega[i] * t).sin_cos();
                k.c[i] = ci;
                k.s[i] = si;
            }
        }
        let state = k.accumulate(t);
        for i in 0..k.n {
            let (c, s) = (k.c[i], k.s[i]);
            k.c[i] = c * self.step_c[i] - s * self.step_s[i];
            k.s[i] = c * self.step_s[i] + s * self.step_c[i];
        }
        self.tick += 1;
        state
    }
}

/// Plain reference: each term with its own cos and sin, for tests and benchmarks only.
pub fn evaluate_reference(components: &Components, t_s: f64) -> SeaState {
    let mut out = [Kinematic::default(); SERIES];
    for (o, series) in out.iter_mut().zip(components.series()) {
        for ((c, p), w) in series
            .amplitude
            .iter()
            .zip(&series.phase_rad)
            .zip(&components.omega_run_rad_s)
        {
            let x = w * t_s + p;
            o.position += c * x.cos();
            o.velocity -= c * w * x.sin();
            o.acceleration -= c * w * w * x.cos();
        }
    }
    let mut ship = ShipMotion::default();
    for i in 0..DOF_COUNT {
        ship.position[i] = out[1 + i].position;
        ship.velocity[i] = out[1 + i].velocity;
        ship.acceleration[i] = out[1 + i].acceleration;
    }
    SeaState {
        t_s,
        wave: out[0],
        ship,
    }
}
