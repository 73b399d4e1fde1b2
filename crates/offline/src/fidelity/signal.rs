//! The signal tools of the realised-vs-computed comparison: the measured samples as a cubic
//! interpolant on their own times, a zero-phase FFT low-pass, the lag by cross-correlation and
//! the Welch cross-spectrum. Every one is O(n log n) (FFTs) or O(n) (one pass).

use rustfft::FftPlanner;
use rustfft::num_complex::Complex64;
use std::f64::consts::PI;

/// A series sampled at increasing, possibly uneven times (the sensor's observation times, s),
/// read anywhere inside its span by cubic Hermite interpolation. The slope at each sample is
/// that of the parabola through it and its two neighbours (one-sided at the ends), so a smooth
/// motion is interpolated with an error O(h^3) in the sample spacing h: a crest between two
/// samples is not cut off as a straight chord would (A (1 - cos(w h / 2)), 0.12 % of A at
/// w h = 0.1, more than the error the comparison is after).
#[derive(Debug, Clone)]
pub struct Interpolant {
    t_s: Vec<f64>,
    y: Vec<f64>,
    slope: Vec<f64>,
    /// Gaps longer than this between two samples are not bridged, s.
    max_gap_s: f64,
}

impl Interpolant {
    /// The interpolant of samples `(t_s, y)`, sorted by time here (duplicated times keep the
    /// first); `max_gap_s`: the longest spacing bridged (a sensor silence beyond it leaves a
    /// hole). `None` with fewer than two samples.
    pub fn new(mut samples: Vec<(f64, f64)>, max_gap_s: f64) -> Option<Interpolant> {
        samples.retain(|(t, y)| t.is_finite() && y.is_finite());
        samples.sort_by(|a, b| a.0.total_cmp(&b.0));
        samples.dedup_by(|b, a| b.0 <= a.0);
        if samples.len() < 2 {
            return None;
        }
        let (t_s, y): (Vec<f64>, Vec<f64>) = samples.into_iter().unzip();
        let n = t_s.len();
        let d = |i: usize| (y[i + 1] - y[i]) / (t_s[i + 1] - t_s[i]);
        let slope = (0..n)
            .map(|i| {
                if i == 0 {
                    d(0)
                } else if i + 1 == n {
                    d(n - 2)
                } else {
                    // Derivative at t_i of the parabola through i - 1, i, i + 1.
                    let (h0, h1) = (t_s[i] - t_s[i - 1], t_s[i + 1] - t_s[i]);
                    (d(i - 1) * h1 + d(i) * h0) / (h0 + h1)
                }
            })
            .collect();
        Some(Interpolant {
            t_s,
            y,
            slope,
            max_gap_s,
        })
    }

    /// Span of the samples, s.
    pub fn span_s(&self) -> (f64, f64) {
        (self.t_s[0], self.t_s[self.t_s.len() - 1])
    }

    /// Median spacing of the samples, s.
    pub fn median_spacing_s(&self) -> f64 {
        let mut h: Vec<f64> = self.t_s.windows(2).map(|w| w[1] - w[0]).collect();
        h.sort_by(f64::total_cmp);
        h[h.len() / 2]
    }

    /// The series at increasing times `t_s`, each `None` outside the span or inside a gap.
    /// One pass: O(samples + times).
    pub fn at_sorted(&self, t_s: impl Iterator<Item = f64>) -> Vec<Option<f64>> {
        let mut j = 0usize;
        t_s.map(|t| {
            let (lo, hi) = self.span_s();
            if !(lo..=hi).contains(&t) {
                return None;
            }
            while j + 2 < self.t_s.len() && self.t_s[j + 1] <= t {
                j += 1;
            }
            while j > 0 && self.t_s[j] > t {
                j -= 1;
            }
            let (t0, t1) = (self.t_s[j], self.t_s[j + 1]);
            let h = t1 - t0;
            if h > self.max_gap_s {
                return None;
            }
            let s = (t - t0) / h;
            let (s2, s3) = (s * s, s * s * s);
            Some(
                (2.0 * s3 - 3.0 * s2 + 1.0) * self.y[j]
                    + (s3 - 2.0 * s2 + s) * h * self.slope[j]
                    + (-2.0 * s3 + 3.0 * s2) * self.y[j + 1]
                    + (s3 - s2) * h * self.slope[j + 1],
            )
        })
        .collect()
    }
}

/// The mean of `x` (0 for an empty series).
pub fn mean(x: &[f64]) -> f64 {
    if x.is_empty() {
        0.0
    } else {
        x.iter().sum::<f64>() / x.len() as f64
    }
}

/// The FFT of the even (mirror) extension of `x` (length 2 n): periodic without a jump at the
/// ends, so a filter applied to it rings at neither end.
fn mirrored_spectrum(x: &[f64]) -> Vec<Complex64> {
    let mut buf: Vec<Complex64> = x
        .iter()
        .chain(x.iter().rev())
        .map(|&v| Complex64::new(v, 0.0))
        .collect();
    FftPlanner::<f64>::new()
        .plan_fft_forward(buf.len())
        .process(&mut buf);
    buf
}

/// The frequency (Hz) below which `x` (sampled at `rate_hz`, its mean removed) holds the share
/// `fraction` of its variance, from the periodogram of its mirror extension; 0 for a constant.
pub fn band_edge_hz(x: &[f64], rate_hz: f64, fraction: f64) -> f64 {
    let m = mean(x);
    let centred: Vec<f64> = x.iter().map(|v| v - m).collect();
    let spec = mirrored_spectrum(&centred);
    let half = spec.len() / 2;
    let power: Vec<f64> = spec[1..=half].iter().map(Complex64::norm_sqr).collect();
    let total: f64 = power.iter().sum();
    if total <= 0.0 {
        return 0.0;
    }
    let mut acc = 0.0;
    for (k, p) in power.iter().enumerate() {
        acc += p;
        if acc >= fraction * total {
            return (k + 1) as f64 * rate_hz / spec.len() as f64;
        }
    }
    rate_hz / 2.0
}

/// Bins per block when the periodogram is averaged to find where it meets its noise floor.
pub const NOISE_BLOCK_BINS: usize = 32;

/// How far above the noise floor a block's mean power must stand to count as motion.
pub const NOISE_MARGIN: f64 = 10.0;

/// Where the motion in `y` (sampled at `rate_hz`, carrying information up to `top_hz`: the
/// sensor's own Nyquist frequency) sinks into its noise, Hz. The noise floor is the median of
/// the periodogram (of the mirror extension, mean removed) over `[top_hz / 2, top_hz]`, where
/// a platform's motion has nothing left; the cutoff is the top of the highest block of
/// [`NOISE_BLOCK_BINS`] bins whose mean power stands [`NOISE_MARGIN`] times above that floor,
/// and at least `min_hz`. A series without noise (its spectrum falls to rounding) keeps all it
/// has: the cutoff is then `top_hz`, and at the tick's Nyquist frequency nothing is removed.
pub fn noise_cutoff_hz(y: &[f64], rate_hz: f64, top_hz: f64, min_hz: f64) -> f64 {
    let m = mean(y);
    let centred: Vec<f64> = y.iter().map(|v| v - m).collect();
    let spec = mirrored_spectrum(&centred);
    let l = spec.len();
    let top = ((top_hz * l as f64 / rate_hz).floor() as usize).min(l / 2);
    if top < 4 * NOISE_BLOCK_BINS {
        return top_hz.max(min_hz);
    }
    let power: Vec<f64> = spec[..=top].iter().map(Complex64::norm_sqr).collect();
    let mut upper: Vec<f64> = power[top / 2..=top].to_vec();
    upper.sort_by(f64::total_cmp);
    let floor = upper[upper.len() / 2];
    let last_above = power[1..]
        .chunks(NOISE_BLOCK_BINS)
        .enumerate()
        .filter(|(_, b)| b.iter().sum::<f64>() / b.len() as f64 > NOISE_MARGIN * floor)
        .map(|(i, _)| (i + 1) * NOISE_BLOCK_BINS)
        .next_back()
        .unwrap_or(0);
    let cutoff = if last_above + 2 * NOISE_BLOCK_BINS >= top {
        top_hz
    } else {
        last_above as f64 * rate_hz / l as f64
    };
    cutoff.max(min_hz)
}

/// `x` (sampled at `rate_hz`) through an ideal zero-phase low-pass at `cutoff_hz`: every
/// component of its mirror extension above the cutoff removed. No phase shift, no ringing at
/// the ends; a cutoff at or above Nyquist returns `x`.
pub fn low_pass(x: &[f64], rate_hz: f64, cutoff_hz: f64) -> Vec<f64> {
    let n = x.len();
    if n < 2 || cutoff_hz >= rate_hz / 2.0 {
        return x.to_vec();
    }
    let mut spec = mirrored_spectrum(x);
    let l = spec.len();
    let keep = (cutoff_hz * l as f64 / rate_hz).floor() as usize;
    for (k, c) in spec.iter_mut().enumerate() {
        if k.min(l - k) > keep {
            *c = Complex64::new(0.0, 0.0);
        }
    }
    FftPlanner::<f64>::new()
        .plan_fft_inverse(l)
        .process(&mut spec);
    spec[..n].iter().map(|c| c.re / l as f64).collect()
}

/// The lag of `y` behind `x` (both on one grid of `rate_hz`, equal length), s, by
/// cross-correlation: for every |k| <= `max_lag` the correlation coefficient over the overlap,
/// `r[k] = sum x[i] y[i + k] / sqrt(sum x[i]^2 sum y[i + k]^2)` (sums over the i where both
/// exist, the two series' means removed), the products by FFT (zero-padded, so O(n log n)) and
/// the overlap's sums of squares by prefix sums; its peak refined by the parabola through the
/// peak and its two neighbours. Normalising over the overlap keeps both the biased estimate's
/// triangular window (which pulls the peak towards zero) and the unbiased one's division by
/// n - |k| (which lets a lag whose overlap happens to hold larger motion win: a 40 s run of a
/// 10 s sea put its peak at 0.34 s for a 40 ms delay) out of the peak. Returns (lag s, the
/// coefficient at the peak sample, at most 1).
pub fn lag_by_correlation(x: &[f64], y: &[f64], rate_hz: f64, max_lag: usize) -> (f64, f64) {
    let n = x.len().min(y.len());
    let (mx, my) = (mean(&x[..n]), mean(&y[..n]));
    let l = (2 * n).next_power_of_two();
    let pad = |v: &[f64], m: f64| -> Vec<Complex64> {
        let mut b: Vec<Complex64> = v[..n].iter().map(|&a| Complex64::new(a - m, 0.0)).collect();
        b.resize(l, Complex64::new(0.0, 0.0));
        b
    };
    let (mut fx, mut fy) = (pad(x, mx), pad(y, my));
    let mut planner = FftPlanner::<f64>::new();
    let fwd = planner.plan_fft_forward(l);
    fwd.process(&mut fx);
    fwd.process(&mut fy);
    let mut r: Vec<Complex64> = fx.iter().zip(&fy).map(|(a, b)| a.conj() * b).collect();
    planner.plan_fft_inverse(l).process(&mut r);
    let max_lag = max_lag.min(n.saturating_sub(2));
    let prefix = |v: &[f64], m: f64| -> Vec<f64> {
        let mut p = Vec::with_capacity(n + 1);
        p.push(0.0);
        for a in &v[..n] {
            p.push(p[p.len() - 1] + (a - m) * (a - m));
        }
        p
    };
    let (px, py) = (prefix(x, mx), prefix(y, my));
    // The correlation coefficient over the overlap at signed lag k.
    let at = |k: i64| -> f64 {
        let a = k.unsigned_abs() as usize;
        let (idx, sxx, syy) = if k >= 0 {
            (a, px[n - a], py[n] - py[a])
        } else {
            (l - a, px[n] - px[a], py[n - a])
        };
        let norm = (sxx * syy).sqrt();
        if norm > 0.0 {
            r[idx].re / l as f64 / norm
        } else {
            0.0
        }
    };
    let m = max_lag as i64;
    let peak = (-m..=m)
        .max_by(|&a, &b| at(a).total_cmp(&at(b)))
        .unwrap_or(0);
    let mut k = peak as f64;
    if peak > -m && peak < m {
        let (r0, r1, r2) = (at(peak - 1), at(peak), at(peak + 1));
        let curvature = r0 - 2.0 * r1 + r2;
        if curvature < 0.0 {
            k += (0.5 * (r0 - r2) / curvature).clamp(-0.5, 0.5);
        }
    }
    (k / rate_hz, at(peak).min(1.0))
}

/// One frequency of the cross-spectrum of the measured `y` against the computed `x`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TransferPoint {
    /// Frequency, rad/s.
    pub omega_rad_s: f64,
    /// |S_xy| / S_xx: the measured amplitude per unit of computed.
    pub gain: f64,
    /// arg(S_xy), rad, in (-pi, pi]: negative when the measured lags (a delay d gives -w d).
    pub phase_rad: f64,
    /// Magnitude-squared coherence |S_xy|^2 / (S_xx S_yy), 0..=1.
    pub coherence: f64,
    /// The computed motion's one-sided PSD, units^2 per rad/s.
    pub sxx: f64,
}

/// Welch cross-spectrum of `y` against `x` (one grid of `rate_hz`): Hann window, segments of
/// `segment` samples, 50 % overlap, each segment's mean removed; gain, phase and coherence at
/// k = 1 .. segment / 2. Coherence needs several segments (one segment gives 1 identically):
/// callers pick `segment` so that there are at least [`super::MIN_WELCH_SEGMENTS`].
pub fn cross_spectrum(x: &[f64], y: &[f64], rate_hz: f64, segment: usize) -> Vec<TransferPoint> {
    let n = x.len().min(y.len());
    let l = segment.min(n);
    if l < 4 {
        return Vec::new();
    }
    let window: Vec<f64> = (0..l)
        .map(|i| 0.5 - 0.5 * (2.0 * PI * i as f64 / l as f64).cos())
        .collect();
    let w2: f64 = window.iter().map(|w| w * w).sum();
    let fft = FftPlanner::<f64>::new().plan_fft_forward(l);
    let (mut sxx, mut syy) = (vec![0.0; l / 2 + 1], vec![0.0; l / 2 + 1]);
    let mut sxy = vec![Complex64::new(0.0, 0.0); l / 2 + 1];
    let mut segments = 0usize;
    let (mut bx, mut by) = (vec![Complex64::default(); l], vec![Complex64::default(); l]);
    let mut start = 0usize;
    while start + l <= n {
        for (buf, v) in [
            (&mut bx, &x[start..start + l]),
            (&mut by, &y[start..start + l]),
        ] {
            let m = mean(v);
            for i in 0..l {
                buf[i] = Complex64::new((v[i] - m) * window[i], 0.0);
            }
            fft.process(buf);
        }
        for k in 0..=l / 2 {
            sxx[k] += bx[k].norm_sqr();
            syy[k] += by[k].norm_sqr();
            sxy[k] += bx[k].conj() * by[k];
        }
        segments += 1;
        start += l / 2;
    }
    // The one-sided density per rad/s, as report::welch scales it.
    let scale = 2.0 / rate_hz / (w2 * segments as f64) / (2.0 * PI);
    (1..=l / 2)
        .map(|k| {
            let (a, b, c) = (sxx[k], syy[k], sxy[k]);
            let ok = a > 0.0 && b > 0.0;
            TransferPoint {
                omega_rad_s: 2.0 * PI * k as f64 * rate_hz / l as f64,
                gain: if a > 0.0 { c.norm() / a } else { 0.0 },
                phase_rad: c.arg(),
                coherence: if ok {
                    (c.norm_sqr() / (a * b)).min(1.0)
                } else {
                    0.0
                },
                sxx: a * scale,
            }
        })
        .collect()
}
