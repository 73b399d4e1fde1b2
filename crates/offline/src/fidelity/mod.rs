//! Realised vs computed: what the motion sensor on the plate measured set against what the
//! platform was asked to do, per segment and per measured DOF (issue 23, point 3;
//! `docs/sensor.md`, "What the report's fidelity figures mean").
//!
//! **Series.** The computed motion is the target after scaling (`/platform/target`, one value
//! per tick); the command is `/platform/command`. The measured motion is `/platform/measured`'s
//! mapped DOF at its observation time (`observed_t_s`, the run's clock: s since the start of the
//! run, the time base of the ticks' log times), read onto the tick grid through a cubic
//! interpolant ([`signal::Interpolant`]); ticks outside the sensor's span, or inside a sensor
//! silence longer than [`MAX_GAP_SAMPLES`] sample spacings, are left out, and the comparison
//! runs over the longest stretch of ticks that the sensor covers.
//!
//! **Figures**, for each segment (a campaign's `/campaign/segment` spans; a profile run's `run`
//! phase) and each DOF the sensor measures:
//!
//! - *average amplitude* ([`crate::amplitude::half_heights`], the paper's definition for Figs.
//!   6-9) of the computed motion about its mean and of the measured one about its mean, and the
//!   relative error (measured - computed) / computed, the paper's "< 0.47 %". The waves are
//!   paired ([`amplitudes`]): the measured crest and trough are taken within each computed
//!   wave's window shifted by the lag, so both averages are over the same waves. The measured
//!   series first passes a zero-phase low-pass where its spectrum sinks into its noise floor
//!   ([`signal::noise_cutoff_hz`]), never below [`LOW_PASS_FACTOR`] times the computed motion's
//!   band edge (the frequency under which it holds 99.9 % of its variance): the sensor's noise
//!   would otherwise ride on every crest and trough, and the extremes of a noisy series are
//!   biased outwards (by about the noise's standard deviation for a few independent samples per
//!   crest). A fixed cutoff would not do: a backlash's flattened crest has harmonics far above
//!   the band (a cutoff at 16 band edges still rounds it by a fifth of the backlash), so only
//!   what stands under the noise is removed, and a noise-free series is not filtered at all.
//! - *lag* of measured behind computed, by cross-correlation on the tick grid
//!   ([`signal::lag_by_correlation`]: correlation coefficient over the overlap, FFT, peak refined by a parabola through
//!   three lags: resolution a small fraction of a tick, [`LAG_RESOLUTION_TICKS`] stated), searched
//!   within [`MAX_LAG_S`]; and the *RMS error after removing it*: measured read at t + lag
//!   against computed at t, each about its mean.
//! - *gain, phase and coherence* against frequency from the Welch cross-spectrum
//!   ([`signal::cross_spectrum`]: Hann, 50 % overlap, at least [`MIN_WELCH_SEGMENTS`]
//!   segments so the coherence means something).
//! - *hysteresis* of measured against command ([`hysteresis`]): the loop's width with the delay
//!   taken out.
//!
//! A series too short for a figure gives [`TooShort`] for it, never a NaN.

pub mod hysteresis;
pub mod section;
pub mod signal;

use crate::availability::SegmentSpan;
use crate::run_log::RunLog;
use format::Phase;
use format::axes::AxisId;
use hysteresis::Hysteresis;
use signal::{Interpolant, TransferPoint};

/// The lowest cutoff of the measured series' low-pass before its average amplitude, as a
/// multiple of the computed motion's band edge ([`BAND_EDGE_FRACTION`]).
pub const LOW_PASS_FACTOR: f64 = 4.0;

/// Share of the computed motion's variance under its band edge.
pub const BAND_EDGE_FRACTION: f64 = 0.999;

/// The lag search window, s (either way): longer than any plant or sensor delay the rig
/// expects, and short against a wave period, so the correlation's next peak is not taken.
pub const MAX_LAG_S: f64 = 2.0;

/// The lag's stated resolution, ticks: the parabola through three correlation lags puts the
/// peak of a band-limited motion's correlation within this (the tests hold a sine to it).
pub const LAG_RESOLUTION_TICKS: f64 = 0.05;

/// Welch segments the cross-spectrum needs at the least (with one, the coherence is 1
/// whatever the signals).
pub const MIN_WELCH_SEGMENTS: usize = 7;

/// Ticks a comparison needs at the least: [`MIN_WELCH_SEGMENTS`] overlapping segments of 16.
pub const MIN_TICKS: usize = 16 * (MIN_WELCH_SEGMENTS + 1) / 2;

/// Complete waves the average amplitude needs in both series.
pub const MIN_WAVES: usize = 2;

/// A sensor silence longer than this many median sample spacings is not bridged.
pub const MAX_GAP_SAMPLES: f64 = 5.0;

/// Why a figure could not be computed: the series is too short for it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("too short: {what} ({have}, needs at least {need})")]
pub struct TooShort {
    /// What is missing (`ticks covered by the sensor`, `complete waves`, ...).
    pub what: &'static str,
    /// How many there are.
    pub have: usize,
    /// How many it needs.
    pub need: usize,
}

/// The average amplitudes of one DOF, units of the DOF (m or rad).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Amplitudes {
    /// The computed motion's (target), about its mean.
    pub computed: f64,
    /// The measured motion's, about its mean, after the low-pass.
    pub measured: f64,
    /// Complete waves in the computed and in the measured series.
    pub waves: (usize, usize),
    /// The low-pass cutoff the measured series passed, Hz.
    pub cutoff_hz: f64,
}

impl Amplitudes {
    /// (measured - computed) / computed, %.
    pub fn error_pct(&self) -> f64 {
        100.0 * (self.measured - self.computed) / self.computed
    }
}

/// The lag and what is left after it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lag {
    /// Measured behind computed, s (negative: ahead).
    pub lag_s: f64,
    /// The correlation coefficient at the peak.
    pub correlation: f64,
    /// RMS of (measured at t + lag - its mean) - (computed at t - its mean), units of the DOF.
    pub rms_after_lag: f64,
    /// Measured mean minus computed mean, units of the DOF (a mount offset or a sensor bias).
    pub offset: f64,
}

/// Realised vs computed for one DOF of one segment.
#[derive(Debug, Clone, PartialEq)]
pub struct DofFidelity {
    /// The DOF.
    pub axis: AxisId,
    /// Ticks compared (those the sensor covers).
    pub ticks: usize,
    /// Average amplitudes.
    pub amplitudes: Result<Amplitudes, TooShort>,
    /// Lag and RMS after it.
    pub lag: Result<Lag, TooShort>,
    /// Gain, phase and coherence against frequency (empty when too short).
    pub transfer: Result<Vec<TransferPoint>, TooShort>,
    /// Hysteresis against the command.
    pub hysteresis: Result<Hysteresis, TooShort>,
}

/// One segment's comparison.
#[derive(Debug, Clone, PartialEq)]
pub struct SegmentFidelity {
    /// The segment's label and span on the log's timeline, s.
    pub span: SegmentSpan,
    /// Per measured DOF, in axis order.
    pub dofs: Vec<DofFidelity>,
}

/// The series one DOF of one segment is compared on, on the tick grid of `rate_hz`.
#[derive(Debug, Clone, Copy)]
pub struct Series<'a> {
    /// Tick times, s (run clock).
    pub t_s: &'a [f64],
    /// The computed motion (target) at each tick.
    pub computed: &'a [f64],
    /// The command at each tick.
    pub command: &'a [f64],
    /// The tick rate, Hz.
    pub rate_hz: f64,
}

fn too_short(what: &'static str, have: usize, need: usize) -> TooShort {
    TooShort { what, have, need }
}

/// The longest run of consecutive `Some`s: (start index, values).
fn longest_covered(v: &[Option<f64>]) -> (usize, Vec<f64>) {
    let (mut best, mut start) = ((0, 0), 0);
    for i in 0..=v.len() {
        if i == v.len() || v[i].is_none() {
            if i - start > best.1 - best.0 {
                best = (start, i);
            }
            start = i + 1;
        }
    }
    (
        best.0,
        v[best.0..best.1].iter().flatten().copied().collect(),
    )
}

/// Compares one DOF: `measured` the sensor's interpolant of it, `series` the ticks.
pub fn compare(axis: AxisId, series: Series<'_>, measured: &Interpolant) -> DofFidelity {
    let on_grid = measured.at_sorted(series.t_s.iter().copied());
    let (first, y) = longest_covered(&on_grid);
    let n = y.len();
    let x = &series.computed[first..first + n];
    let u = &series.command[first..first + n];
    let t = &series.t_s[first..first + n];
    let short = || too_short("ticks covered by the sensor", n, MIN_TICKS);
    if n < MIN_TICKS {
        return DofFidelity {
            axis,
            ticks: n,
            amplitudes: Err(short()),
            lag: Err(short()),
            transfer: Err(short()),
            hysteresis: Err(short()),
        };
    }
    let rate = series.rate_hz;
    let segment = welch_segment(n);
    // A still series has no lag and no spectrum (only rounding left after its mean).
    let moving = !still(x) && !still(&y);
    let still_series = || too_short("series that move (one is still)", 0, 1);
    let found_lag = moving.then(|| lag(x, &y, t, rate, measured));
    DofFidelity {
        axis,
        ticks: n,
        amplitudes: amplitudes(
            x,
            &y,
            rate,
            (0.5 / measured.median_spacing_s()).min(rate / 2.0),
            found_lag.as_ref().map_or(0.0, |l| l.lag_s),
        ),
        lag: found_lag.ok_or_else(still_series),
        transfer: if moving {
            Ok(signal::cross_spectrum(x, &y, rate, segment))
        } else {
            Err(still_series())
        },
        hysteresis: hysteresis::hysteresis(u, &y, rate)
            .ok_or_else(|| too_short("reversals of the command", 0, 1)),
    }
}

/// Whether `v` never moves (every value equal).
fn still(v: &[f64]) -> bool {
    v.windows(2).all(|w| w[0] == w[1])
}

/// The Welch segment for `n` ticks: the longest power of two that gives at least
/// [`MIN_WELCH_SEGMENTS`] half-overlapping segments (at least 16).
pub fn welch_segment(n: usize) -> usize {
    let mut l = 16usize;
    while (2 * n / (2 * l)).saturating_sub(1) >= MIN_WELCH_SEGMENTS {
        l *= 2;
    }
    l
}

/// The average amplitudes of computed `x` and measured `y` (one grid of `rate` Hz; the sensor
/// carries information up to `top_hz`, its Nyquist frequency; `y` trails `x` by `lag_s`).
///
/// The waves are paired: each wave of the computed series (between its zero up-crossings, about
/// its mean) is matched with the measured series over the same window shifted by the lag, and
/// both half crest-to-trough heights are taken there. Counting the measured series' own
/// up-crossings instead lets one small wave near zero appear in one series and not the other
/// (noise, backlash), and a single wave more or less moves a ten-minute average by a percent.
pub fn amplitudes(
    x: &[f64],
    y: &[f64],
    rate: f64,
    top_hz: f64,
    lag_s: f64,
) -> Result<Amplitudes, TooShort> {
    let about_mean = |v: &[f64]| {
        let m = signal::mean(v);
        v.iter().map(|a| a - m).collect::<Vec<f64>>()
    };
    let xc = about_mean(x);
    let min_hz = LOW_PASS_FACTOR * signal::band_edge_hz(&xc, rate, BAND_EDGE_FRACTION);
    let cutoff_hz = signal::noise_cutoff_hz(y, rate, top_hz, min_hz);
    let yc = about_mean(&signal::low_pass(&about_mean(y), rate, cutoff_hz));
    let shift = (lag_s * rate).round() as isize;
    let ups: Vec<usize> = (1..xc.len())
        .filter(|&i| xc[i - 1] < 0.0 && xc[i] >= 0.0)
        .collect();
    let half = |v: &[f64]| {
        let (lo, hi) = v
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &a| {
                (l.min(a), h.max(a))
            });
        (hi - lo) / 2.0
    };
    let (mut hx, mut hy) = (Vec::new(), Vec::new());
    for w in ups.windows(2) {
        let (a, b) = (w[0] as isize + shift, w[1] as isize + shift);
        if a < 0 || b as usize > yc.len() {
            continue;
        }
        hx.push(half(&xc[w[0]..w[1]]));
        hy.push(half(&yc[a as usize..b as usize]));
    }
    let waves = hx.len();
    if waves < MIN_WAVES {
        return Err(too_short("complete waves", waves, MIN_WAVES));
    }
    let computed = signal::mean(&hx);
    if computed <= 0.0 {
        return Err(too_short("waves of non-zero height", 0, 1));
    }
    Ok(Amplitudes {
        computed,
        measured: signal::mean(&hy),
        waves: (ups.len().saturating_sub(1), waves),
        cutoff_hz,
    })
}

/// The lag of measured `y` behind computed `x` (ticks at `t`, `rate` Hz) and the RMS error
/// after it, the measured read off its interpolant at t + lag.
fn lag(x: &[f64], y: &[f64], t: &[f64], rate: f64, measured: &Interpolant) -> Lag {
    let max_lag = (MAX_LAG_S * rate).round() as usize;
    let (lag_s, correlation) = signal::lag_by_correlation(x, y, rate, max_lag.min(x.len() / 4));
    let shifted = measured.at_sorted(t.iter().map(|t| t + lag_s));
    let pairs: Vec<(f64, f64)> = x
        .iter()
        .zip(&shifted)
        .filter_map(|(a, b)| Some((*a, (*b)?)))
        .collect();
    let (mx, my) = (signal::mean(x), signal::mean(y));
    let (pmx, pmy) = (
        pairs.iter().map(|p| p.0).sum::<f64>() / pairs.len().max(1) as f64,
        pairs.iter().map(|p| p.1).sum::<f64>() / pairs.len().max(1) as f64,
    );
    let rms_after_lag = (pairs
        .iter()
        .map(|(a, b)| ((b - pmy) - (a - pmx)).powi(2))
        .sum::<f64>()
        / pairs.len().max(1) as f64)
        .sqrt();
    Lag {
        lag_s,
        correlation,
        rms_after_lag,
        offset: my - mx,
    }
}

/// The axes any `/platform/measured` sample of `log` measures.
pub fn measured_axes(log: &RunLog) -> Vec<AxisId> {
    AxisId::ALL
        .into_iter()
        .filter(|a| log.measured.iter().any(|m| m.positions()[*a].is_some()))
        .collect()
}

/// The sensor's samples of `axis`: (observed_t_s, value) as an interpolant that bridges no
/// silence longer than [`MAX_GAP_SAMPLES`] spacings.
pub fn measured_interpolant(log: &RunLog, axis: AxisId) -> Option<Interpolant> {
    let samples: Vec<(f64, f64)> = log
        .measured
        .iter()
        .filter_map(|m| Some((m.observed_t_s, m.positions()[axis]?)))
        .collect();
    let probe = Interpolant::new(samples.clone(), f64::INFINITY)?;
    Interpolant::new(samples, MAX_GAP_SAMPLES * probe.median_spacing_s())
}

/// The segments to compare: a campaign's `/campaign/segment` spans, else the `run` phase.
pub fn segments(log: &RunLog) -> Vec<SegmentSpan> {
    if !log.segments.is_empty() {
        return crate::link_report::spans(log);
    }
    let start = log.start_ns();
    let t = |ns: u64| ns.saturating_sub(start) as f64 * 1e-9;
    let run: Vec<f64> = log
        .ticks
        .iter()
        .filter(|r| r.phase == Some(Phase::Run))
        .map(|r| t(r.log_ns))
        .collect();
    match (run.first(), run.last()) {
        (Some(&a), Some(&b)) => vec![SegmentSpan {
            label: "run phase".into(),
            start_s: a,
            end_s: b + 1e-9,
        }],
        _ => Vec::new(),
    }
}

/// Realised vs computed for every segment of `log` and every DOF its sensor measures; empty
/// when the log has no `/platform/measured` sample. Ticks are the `run` phase's that carry a
/// target and a command, inside each segment's span.
pub fn fidelity(log: &RunLog, rate_hz: f64) -> Vec<SegmentFidelity> {
    let axes = measured_axes(log);
    if axes.is_empty() {
        return Vec::new();
    }
    let interpolants: Vec<Option<Interpolant>> =
        axes.iter().map(|&a| measured_interpolant(log, a)).collect();
    let start = log.start_ns();
    segments(log)
        .into_iter()
        .map(|span| {
            let ticks: Vec<(f64, [f64; 4], [f64; 4])> = log
                .ticks
                .iter()
                .filter(|r| r.phase == Some(Phase::Run))
                .filter_map(|r| {
                    let t = r.log_ns.saturating_sub(start) as f64 * 1e-9;
                    ((span.start_s..span.end_s).contains(&t)).then_some((t, r.target?, r.command?))
                })
                .collect();
            let t_s: Vec<f64> = ticks.iter().map(|r| r.0).collect();
            let dofs = axes
                .iter()
                .zip(&interpolants)
                .map(|(&axis, interp)| {
                    let i = axis.index();
                    let computed: Vec<f64> = ticks.iter().map(|r| r.1[i]).collect();
                    let command: Vec<f64> = ticks.iter().map(|r| r.2[i]).collect();
                    let series = Series {
                        t_s: &t_s,
                        computed: &computed,
                        command: &command,
                        rate_hz,
                    };
                    match interp {
                        Some(m) => compare(axis, series, m),
                        None => no_samples(axis),
                    }
                })
                .collect();
            SegmentFidelity { span, dofs }
        })
        .collect()
}

/// A DOF with fewer than two samples.
fn no_samples(axis: AxisId) -> DofFidelity {
    let e = || too_short("sensor samples", 1, 2);
    DofFidelity {
        axis,
        ticks: 0,
        amplitudes: Err(e()),
        lag: Err(e()),
        transfer: Err(e()),
        hysteresis: Err(e()),
    }
}

#[cfg(test)]
mod tests;
