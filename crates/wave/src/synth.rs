//! Long offline series of the wave and the six DOF positions on a regular time grid
//! t_n = t0 + n / R.
//!
//! - [`synthesize_fft`], for a uniform grid of run frequencies w_k = w_0 + k dw: the sum
//!   sum_k X_k e^{j w_k t_n} over a block of L samples is a chirp-z transform along the unit
//!   circle with W = e^{j dw / R}, computed with Bluestein's identity
//!   k m = (k^2 + m^2 - (m - k)^2) / 2 as one forward and one inverse FFT (rustfft) of a
//!   power-of-two size P >= N + L - 1 per block and series. The sample times need not fall on
//!   any FFT grid, so the result equals direct summation to rounding (tested: within 1e-9 of
//!   sigma). Block lengths are capped so that the chirp angles dw / R * L^2 / 2 stay below 1e5
//!   rad, which keeps their rounding below about 1e-11 rad.
//! - [`synthesize_direct`], any grid: per sample, one complex multiplication per bin advances
//!   e^{j w_k t_n}, re-anchored with exact sin/cos every 1024 samples.
//! - [`synthesize`] picks the FFT path when the grid is uniform.
//!
//! Both split the work over the available cores with scoped threads: the direct sum by
//! contiguous ranges of samples, the chirp-z path by transforms (one series, L samples) that
//! the threads take in turn. [`synthesize_into`] writes into caller-held vectors.

use crate::eval::SERIES;
use crate::plan::Components;
use rustfft::num_complex::Complex64;
use rustfft::{Fft, FftPlanner};
use std::sync::Arc;

/// Positions of the wave (m) and of surge, sway, heave (m), roll, pitch, yaw (rad) at
/// t_n = t0_s + n / rate_hz.
#[derive(Debug, Clone, PartialEq)]
pub struct Synthesis {
    /// Time of the first sample, s.
    pub t0_s: f64,
    /// Sample rate, Hz.
    pub rate_hz: f64,
    /// `series[0]` = wave, `series[1 + dof index]` = that DOF; each of the same length.
    pub series: [Vec<f64>; SERIES],
}

impl Synthesis {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.series[0].len()
    }

    /// True when no sample was asked for.
    pub fn is_empty(&self) -> bool {
        self.series[0].is_empty()
    }
}

/// Synthesises `samples` samples at `rate_hz` from `t0_s`, by FFT when the grid is uniform,
/// directly otherwise.
pub fn synthesize(components: &Components, t0_s: f64, rate_hz: f64, samples: usize) -> Synthesis {
    let mut series = Default::default();
    synthesize_into(components, t0_s, rate_hz, samples, &mut series);
    Synthesis {
        t0_s,
        rate_hz,
        series,
    }
}

/// [`synthesize`] into caller-held vectors: each `series[j]` is resized to `samples` and every
/// element overwritten (`series[0]` = wave, `series[1 + dof index]` = that DOF), so vectors
/// reused from block to block of a long series are neither zeroed nor faulted in again.
pub fn synthesize_into(
    components: &Components,
    t0_s: f64,
    rate_hz: f64,
    samples: usize,
    series: &mut [Vec<f64>; SERIES],
) {
    for s in series.iter_mut() {
        // Only rows beyond the vector's current length are written here (zeroed).
        s.resize(samples, 0.0);
    }
    match components.uniform_grid() {
        Some((w0, dw)) => fft_into(components, w0, dw, t0_s, rate_hz, series),
        None => direct_into(components, t0_s, rate_hz, series),
    }
}

fn workers() -> usize {
    std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .min(SERIES)
}

/// Direct summation with per-sample phasor recurrence (any grid).
pub fn synthesize_direct(
    components: &Components,
    t0_s: f64,
    rate_hz: f64,
    samples: usize,
) -> Synthesis {
    let mut series: [Vec<f64>; SERIES] = std::array::from_fn(|_| vec![0.0; samples]);
    direct_into(components, t0_s, rate_hz, &mut series);
    Synthesis {
        t0_s,
        rate_hz,
        series,
    }
}

/// Direct summation into `out`, whose vectors all have the block's length.
fn direct_into(components: &Components, t0_s: f64, rate_hz: f64, out: &mut [Vec<f64>; SERIES]) {
    const ANCHOR: usize = 1024;
    let samples = out[0].len();
    let n = components.len();
    let omega = &components.omega_run_rad_s;
    // coef[k * SERIES + j] = (c cos phi, c sin phi) of series j at bin k.
    let mut coef = vec![(0.0, 0.0); n * SERIES];
    for (j, s) in components.series().iter().enumerate() {
        for k in 0..n {
            let (sp, cp) = s.phase_rad[k].sin_cos();
            coef[k * SERIES + j] = (s.amplitude[k] * cp, s.amplitude[k] * sp);
        }
    }
    let dt = 1.0 / rate_hz;
    let step: Vec<(f64, f64)> = omega.iter().map(|w| (w * dt).sin_cos()).collect();
    let parts = workers();
    let chunk = samples.div_ceil(parts).max(1);
    // Each worker fills a contiguous range of samples of all series.
    let mut ranges: Vec<[&mut [f64]; SERIES]> = Vec::new();
    {
        let mut rest: [&mut [f64]; SERIES] = out.each_mut().map(|v| v.as_mut_slice());
        while !rest[0].is_empty() {
            let take = chunk.min(rest[0].len());
            let mut head: [&mut [f64]; SERIES] = Default::default();
            for (h, r) in head.iter_mut().zip(rest.iter_mut()) {
                let (a, b) = std::mem::take(r).split_at_mut(take);
                *h = a;
                *r = b;
            }
            ranges.push(head);
        }
    }
    std::thread::scope(|scope| {
        for (part, dst) in ranges.into_iter().enumerate() {
            let (coef, step) = (&coef, &step);
            scope.spawn(move || {
                let first = part * chunk;
                let mut z = vec![(0.0, 0.0); n];
                for m in 0..dst[0].len() {
                    if m % ANCHOR == 0 {
                        let t = t0_s + (first + m) as f64 * dt;
                        for k in 0..n {
                            let (s, c) = (omega[k] * t).sin_cos();
                            z[k] = (c, s);
                        }
                    }
                    let mut acc = [0.0f64; SERIES];
                    for k in 0..n {
                        let (zr, zi) = z[k];
                        let row = &coef[k * SERIES..(k + 1) * SERIES];
                        for j in 0..SERIES {
                            acc[j] += row[j].0 * zr - row[j].1 * zi;
                        }
                        let (si, sr) = step[k];
                        z[k] = (zr * sr - zi * si, zr * si + zi * sr);
                    }
                    for j in 0..SERIES {
                        dst[j][m] = acc[j];
                    }
                }
            });
        }
    });
}

/// Chirp-z (Bluestein) FFT synthesis; falls back to [`synthesize_direct`] when the run
/// frequencies are not uniformly spaced. That is the choice [`synthesize`] makes, so this is
/// the same function under the name of the path it takes where it can (for benches and tests
/// that compare the two paths).
pub fn synthesize_fft(
    components: &Components,
    t0_s: f64,
    rate_hz: f64,
    samples: usize,
) -> Synthesis {
    synthesize(components, t0_s, rate_hz, samples)
}

/// The parts of a chirp-z synthesis shared by every transform: the FFT size `p` and block
/// length `l` (samples), the transforms, the kernel's FFT `bhat` and the pre- and
/// post-multiplications.
struct ChirpZ {
    p: usize,
    l: usize,
    fwd: Arc<dyn Fft<f64>>,
    inv: Arc<dyn Fft<f64>>,
    bhat: Vec<Complex64>,
    pre: Vec<Complex64>,
    post: Vec<Complex64>,
}

impl ChirpZ {
    /// For `n` bins on the grid w_k = w0 + k dw (rad/s) sampled at `rate_hz`.
    fn new(n: usize, w0: f64, dw: f64, rate_hz: f64) -> Self {
        let theta = dw / rate_hz;
        let l_max = ((2.0e5 / theta).sqrt() as usize).max(n + 1);
        let mut p = 1usize << 16;
        while p > 2 * n.next_power_of_two() && p - n + 1 > l_max {
            p /= 2;
        }
        let p = p.max((2 * n).next_power_of_two());
        let l = p - n + 1;

        let chirp = |j: usize, sign: f64| {
            let jf = j as f64;
            let (s, c) = (sign * 0.5 * theta * jf * jf).sin_cos();
            Complex64::new(c, s)
        };
        let mut planner = FftPlanner::<f64>::new();
        let fwd = planner.plan_fft_forward(p);
        let inv = planner.plan_fft_inverse(p);
        let mut bhat = vec![Complex64::new(0.0, 0.0); p];
        for j in 0..l {
            bhat[j] = chirp(j, -1.0);
        }
        for j in 1..n {
            bhat[p - j] = chirp(j, -1.0);
        }
        let mut scratch = vec![
            Complex64::new(0.0, 0.0);
            fwd.get_inplace_scratch_len()
                .max(inv.get_inplace_scratch_len())
        ];
        fwd.process_with_scratch(&mut bhat, &mut scratch);
        let pre: Vec<Complex64> = (0..n).map(|k| chirp(k, 1.0)).collect();
        let post: Vec<Complex64> = (0..l)
            .map(|m| {
                let (s, c) = (w0 * m as f64 / rate_hz).sin_cos();
                Complex64::new(c, s) * chirp(m, 1.0) / p as f64
            })
            .collect();
        Self {
            p,
            l,
            fwd,
            inv,
            bhat,
            pre,
            post,
        }
    }
}

/// Chirp-z synthesis into `out`, whose vectors all have the block's length, on the uniform
/// grid w_k = w0 + k dw.
fn fft_into(
    components: &Components,
    w0: f64,
    dw: f64,
    t0_s: f64,
    rate_hz: f64,
    out: &mut [Vec<f64>; SERIES],
) {
    let n = components.len();
    let ChirpZ {
        p,
        l,
        fwd,
        inv,
        bhat,
        pre,
        post,
    } = ChirpZ::new(n, w0, dw, rate_hz);

    let series = components.series();
    let coefficients: Vec<Vec<Complex64>> = series
        .iter()
        .map(|s| {
            s.amplitude
                .iter()
                .zip(&s.phase_rad)
                .map(|(c, ph)| Complex64::from_polar(*c, *ph))
                .collect()
        })
        .collect();
    // The work is cut into transforms (a series and its L samples from n0) that the workers
    // take in turn, so that no core idles while another finishes a whole series (seven
    // series on two cores split 4 : 3) or is held up by the machine.
    let mut transforms = Vec::new();
    for (j, dst) in out.iter_mut().enumerate() {
        for (i, chunk) in dst.chunks_mut(l).enumerate() {
            transforms.push((j, i * l, chunk));
        }
    }
    let transforms = std::sync::Mutex::new(transforms.into_iter());
    std::thread::scope(|scope| {
        for _ in 0..workers() {
            let (fwd, inv, bhat, pre, post, coefficients, transforms) =
                (&fwd, &inv, &bhat, &pre, &post, &coefficients, &transforms);
            scope.spawn(move || {
                let mut buf = vec![Complex64::new(0.0, 0.0); p];
                let mut scratch = vec![
                    Complex64::new(0.0, 0.0);
                    fwd.get_inplace_scratch_len()
                        .max(inv.get_inplace_scratch_len())
                ];
                // A poisoned lock means another worker panicked: stop, the scope re-raises it.
                while let Some((j, n0, dst)) = transforms.lock().ok().and_then(|mut t| t.next()) {
                    let x = &coefficients[j];
                    let t_block = t0_s + n0 as f64 / rate_hz;
                    buf.iter_mut().for_each(|b| *b = Complex64::new(0.0, 0.0));
                    for k in 0..n {
                        let (s, c) = ((w0 + k as f64 * dw) * t_block).sin_cos();
                        buf[k] = x[k] * Complex64::new(c, s) * pre[k];
                    }
                    fwd.process_with_scratch(&mut buf, &mut scratch);
                    for (b, h) in buf.iter_mut().zip(bhat) {
                        *b *= h;
                    }
                    inv.process_with_scratch(&mut buf, &mut scratch);
                    for (d, (p, b)) in dst.iter_mut().zip(post.iter().zip(buf.iter())) {
                        *d = (p * b).re;
                    }
                }
            });
        }
    });
}
