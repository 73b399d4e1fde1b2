//! Hysteresis of the measured motion against the command: the loop's width with the delay
//! taken out.
//!
//! **Model.** Measured y against command x (one grid), with s = +1 while the command last moved
//! up and -1 while it last moved down (its direction of travel since the last reversal):
//!
//! ```text
//! y - x = c + beta s + gamma x' + kappa x        (x' = dx/dt, central differences)
//! ```
//!
//! A backlash (dead band) of total width b gives y = x - b/2 on the rising branch and x + b/2
//! on the falling one, so beta = -b/2; a pure delay d gives y = x(t - d) = x - d x' + O(d^2), so
//! gamma = -d; a gain error g gives kappa = g - 1 (and a delay's second-order term, -w^2 d^2 x / 2
//! on a sine, goes there too: for a sine y = g x(t - d) is exactly g cos(wd) x - g sin(wd) x' / w,
//! so the fit holds it without a residual); c is the mean offset. The loop width is **w = -2 beta**: the vertical spread of
//! measured at equal command between the falling and the rising branch with the delay removed,
//! which is b for a backlash whatever the delay. Without the gamma term a delay alone would open
//! a loop of width 2 d |x'|, as wide as a 0.1 deg backlash for a 20 ms delay at 2.5 deg/s.
//!
//! **Dwell.** Just after a reversal a backlash holds the output still until the command has
//! taken up the gap; the model does not hold there, so the samples within 1.25 w + 2 d |x'| of
//! the reversal point (in command) are left out of the fit (the delay term: the plant's gap
//! closes when the delayed command, which trails x by about d |x'|, has moved w). w and d are
//! not known beforehand: the fit starts with no exclusion and is repeated
//! [`DWELL_ITERATIONS`] times with the last estimates.
//!
//! Linear least squares on four unknowns: one pass to form the normal equations, O(n).

/// Refits with the dwell excluded by the last estimate of the width.
pub const DWELL_ITERATIONS: usize = 4;

/// Command bins of the hysteresis plot.
pub const PLOT_BINS: usize = 40;

/// The loop of one DOF.
#[derive(Debug, Clone, PartialEq)]
pub struct Hysteresis {
    /// Loop width w = -2 beta, units of the DOF (m or rad): positive when the measured trails
    /// the command in the direction of travel (backlash), negative when it runs ahead.
    pub width: f64,
    /// The delay the fit took out, -gamma / (1 + kappa), s.
    pub delay_s: f64,
    /// Mean offset c, measured minus command.
    pub offset: f64,
    /// Gain error kappa: measured per unit of command, minus 1.
    pub gain_error: f64,
    /// RMS of the fit's residual (the noise and whatever the model leaves), units of the DOF.
    pub residual_rms: f64,
    /// Samples in the final fit (the dwell left out).
    pub fitted: usize,
    /// The plotted loop: per command bin (centre), the mean of y - x - gamma x' - kappa x - c on the
    /// rising and on the falling branch (NaN where a branch has no sample).
    pub loop_bins: Vec<(f64, f64, f64)>,
}

impl Hysteresis {
    /// Whether backlash shows: a width above twice the residual's RMS (above the noise).
    pub fn shows(&self) -> bool {
        self.width > 2.0 * self.residual_rms && self.width > 0.0
    }
}

/// The direction of travel of `x` at each sample (+1 or -1; the first move's before it moved)
/// and the command value at the last reversal before each sample.
fn directions(x: &[f64]) -> Option<(Vec<f64>, Vec<f64>)> {
    let first = x.windows(2).map(|w| w[1] - w[0]).find(|d| *d != 0.0)?;
    let mut s = first.signum();
    let mut at_reversal = x[0];
    let mut dirs = Vec::with_capacity(x.len());
    let mut revs = Vec::with_capacity(x.len());
    for i in 0..x.len() {
        if i > 0 {
            let d = x[i] - x[i - 1];
            if d != 0.0 && d.signum() != s {
                s = d.signum();
                at_reversal = x[i - 1];
            }
        }
        dirs.push(s);
        revs.push(at_reversal);
    }
    Some((dirs, revs))
}

/// Solves the 4 x 4 system `a p = b` by Gaussian elimination with partial pivoting; `None` if
/// it is singular (the command never reversed, or never moved).
fn solve4(mut a: [[f64; 4]; 4], mut b: [f64; 4]) -> Option<[f64; 4]> {
    let scale = a.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
    for c in 0..4 {
        let p = (c..4).max_by(|&i, &j| a[i][c].abs().total_cmp(&a[j][c].abs()))?;
        if a[p][c].abs() <= 1e-12 * scale {
            return None;
        }
        a.swap(c, p);
        b.swap(c, p);
        for r in c + 1..4 {
            let f = a[r][c] / a[c][c];
            for k in c..4 {
                a[r][k] -= f * a[c][k];
            }
            b[r] -= f * b[c];
        }
    }
    let mut p = [0.0; 4];
    for c in (0..4).rev() {
        let s: f64 = (c + 1..4).map(|k| a[c][k] * p[k]).sum();
        p[c] = (b[c] - s) / a[c][c];
    }
    Some(p)
}

/// The loop of measured `y` against command `x` (one grid of `rate_hz`, equal length); `None`
/// when the command never reverses (no loop to measure) or the series is shorter than three
/// samples.
pub fn hysteresis(x: &[f64], y: &[f64], rate_hz: f64) -> Option<Hysteresis> {
    let n = x.len().min(y.len());
    if n < 3 {
        return None;
    }
    let (s, rev) = directions(&x[..n])?;
    let v: Vec<f64> = (0..n)
        .map(|i| {
            let (a, b) = (i.saturating_sub(1), (i + 1).min(n - 1));
            (x[b] - x[a]) * rate_hz / (b - a) as f64
        })
        .collect();
    let (mut width, mut delay) = (0.0f64, 0.0f64);
    let mut fit = None;
    let outside_dwell = |i: usize, width: f64, delay: f64| {
        (x[i] - rev[i]).abs() >= 1.25 * width.max(0.0) + 2.0 * delay.abs() * v[i].abs()
    };
    for _ in 0..=DWELL_ITERATIONS {
        let keep = |i: usize| outside_dwell(i, width, delay);
        let mut a = [[0.0; 4]; 4];
        let mut b = [0.0; 4];
        let mut used = 0usize;
        for i in (0..n).filter(|&i| keep(i)) {
            let r = [1.0, s[i], v[i], x[i]];
            for j in 0..4 {
                for k in 0..4 {
                    a[j][k] += r[j] * r[k];
                }
                b[j] += r[j] * (y[i] - x[i]);
            }
            used += 1;
        }
        let Some(p) = solve4(a, b) else {
            break;
        };
        width = -2.0 * p[1];
        delay = -p[2] / (1.0 + p[3]);
        fit = Some((p, used));
    }
    let (p, used) = fit?;
    let resid = |i: usize| y[i] - x[i] - p[0] - p[1] * s[i] - p[2] * v[i] - p[3] * x[i];
    let kept: Vec<usize> = (0..n).filter(|&i| outside_dwell(i, width, delay)).collect();
    let residual_rms =
        (kept.iter().map(|&i| resid(i).powi(2)).sum::<f64>() / kept.len().max(1) as f64).sqrt();
    Some(Hysteresis {
        width,
        delay_s: -p[2] / (1.0 + p[3]),
        offset: p[0],
        gain_error: p[3],
        residual_rms,
        fitted: used,
        loop_bins: loop_bins(x, y, &s, &v, p),
    })
}

/// The plotted loop: y - x - gamma x' - kappa x - c, its mean per command bin and branch.
fn loop_bins(x: &[f64], y: &[f64], s: &[f64], v: &[f64], p: [f64; 4]) -> Vec<(f64, f64, f64)> {
    let (lo, hi) = x
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    let width = (hi - lo) / PLOT_BINS as f64;
    if width.is_nan() || width <= 0.0 {
        return Vec::new();
    }
    let mut sums = vec![[0.0f64; 4]; PLOT_BINS];
    for i in 0..x.len().min(y.len()) {
        let bin = (((x[i] - lo) / width) as usize).min(PLOT_BINS - 1);
        let d = y[i] - x[i] - p[2] * v[i] - p[3] * x[i] - p[0];
        let j = if s[i] > 0.0 { 0 } else { 2 };
        sums[bin][j] += d;
        sums[bin][j + 1] += 1.0;
    }
    sums.iter()
        .enumerate()
        .map(|(b, q)| {
            let avg = |s: f64, c: f64| if c > 0.0 { s / c } else { f64::NAN };
            (
                lo + (b as f64 + 0.5) * width,
                avg(q[0], q[1]),
                avg(q[2], q[3]),
            )
        })
        .collect()
}
