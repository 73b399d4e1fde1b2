//! `platformd report RUN.mcap --out DIR`: judges a run from its log alone (the MCAP file written
//! by `daemon::log`, read through `daemon::logformat`, which defines every topic and message).
//!
//! Reads every record linearly ([`mcap::read::ChunkFlattener`] with the end magic not required),
//! so a log cut short by a killed daemon (a `.mcap.partial`, or a copy cut anywhere) gives a
//! report of the ticks it holds and says it is truncated; a log rebuilt by `platformd recover`
//! is complete and the report says it was recovered. Logs written before the step-rate field
//! was renamed read too. Ticks are joined across topics by log time. Writes into DIR:
//!
//! - `axis_{level,lift,swing,rotary}.png/.csv`: target, command and feedback against time, and
//!   their differences (target - command, command - feedback);
//! - `spectrum_axes.png/.csv`: Welch estimate of the realised (feedback) motion of each axis
//!   over that of the computed target, during the `run` phase;
//! - `spectrum_ship.png/.csv`: Welch estimate of the logged ship motion over the model's
//!   response spectrum S_C from the plan attachment;
//! - `jitter.png/.csv`: histogram of the tick's wake-up jitter;
//! - `controller_{a,b}.csv` (only for a controller whose driver polls its status, GRBL): every
//!   logged status report (`/controller/X/status`): state, lag, following error per axis;
//! - `report.md`: the summary table (average amplitude of the computed and realised motion per
//!   axis and their error, RMS tracking errors, limiting), for a polled controller its following
//!   error per axis (RMS, p99, max of |error|, mm or deg) and lag (median, max), timing, events,
//!   and whether the log is complete.
//!
//! Average amplitudes are those of [`super::amplitude`], on each axis position minus the mean
//! of its target over the `run` phase; their spread comes from contiguous stretches of the run.

use crate::ReportOptions;
use crate::amplitude::AmplitudeEstimate;
use crate::plot::{Bars, Chart, Line, render};
use crate::{OfflineError, Result};
use format::Phase;
use format::axes::{AxisId, AxisKind, ControllerId};
use format::{ControllerStatusMsg, Level, RunMetadata};
use rustfft::FftPlanner;
use rustfft::num_complex::Complex64;
use serde_json::Value;
use std::f64::consts::PI;
use std::fmt::Write as _;
use std::path::Path;
use wave::Dof;

pub use crate::run_log::{Event, RunLog, TickRow, read_log};

/// Stretches of the run phase that the average amplitude's spread is taken over.
pub const AMPLITUDE_GROUPS: usize = 8;

/// Complete waves the `run` phase needs before its average-amplitude error is set against the
/// paper's 0.47 % (five per stretch); with fewer the report says "too few waves to judge".
pub const MIN_WAVES_TO_JUDGE: usize = 5 * AMPLITUDE_GROUPS;

/// The paper's average wave-amplitude error bound, %.
pub const PAPER_AMPLITUDE_ERROR_PCT: f64 = 0.47;

/// Welch estimate of the one-sided power spectral density of `x` sampled at `rate_hz`, per
/// rad/s (so sum S dw = variance): Hann window, segments of `segment` samples (a power of two
/// is fastest), 50 % overlap, each segment's mean removed. Returns (w_k rad/s, S_k) for
/// k = 1 .. segment / 2.
pub fn welch(x: &[f64], rate_hz: f64, segment: usize) -> Vec<(f64, f64)> {
    let l = segment.min(x.len());
    if l < 4 {
        return Vec::new();
    }
    let window: Vec<f64> = (0..l)
        .map(|n| 0.5 - 0.5 * (2.0 * PI * n as f64 / l as f64).cos())
        .collect();
    let w2: f64 = window.iter().map(|w| w * w).sum();
    let fft = FftPlanner::<f64>::new().plan_fft_forward(l);
    let mut acc = vec![0.0; l / 2 + 1];
    let mut segments = 0usize;
    let mut start = 0usize;
    let mut buf = vec![Complex64::new(0.0, 0.0); l];
    while start + l <= x.len() {
        let seg = &x[start..start + l];
        let mean = seg.iter().sum::<f64>() / l as f64;
        for n in 0..l {
            buf[n] = Complex64::new((seg[n] - mean) * window[n], 0.0);
        }
        fft.process(&mut buf);
        for (k, a) in acc.iter_mut().enumerate() {
            *a += buf[k].norm_sqr();
        }
        segments += 1;
        start += l / 2;
    }
    let dt = 1.0 / rate_hz;
    // Two-sided density per Hz: |X|^2 dt / sum w^2; one-sided doubles it; per rad/s divides by
    // 2 pi.
    let scale = 2.0 * dt / (w2 * segments as f64) / (2.0 * PI);
    (1..=l / 2)
        .map(|k| {
            let s = acc[k] * scale * if k == l / 2 { 0.5 } else { 1.0 };
            (2.0 * PI * k as f64 * rate_hz / l as f64, s)
        })
        .collect()
}

/// Frequency resolution the Welch segment aims at, rad/s: the model's bin width in the paper's
/// band (0.01 rad/s), so the estimate resolves the spectrum it is compared with.
pub const WELCH_RESOLUTION_RAD_S: f64 = 0.01;

/// The Welch segment for `n` samples at `rate_hz`: the shortest power of two whose resolution
/// 2 pi rate / L is at most [`WELCH_RESOLUTION_RAD_S`] (more segments average more), or, for a
/// run too short for that, the longest power of two that fits (at least 16 samples).
pub fn welch_segment(n: usize, rate_hz: f64) -> usize {
    let mut l = 16usize;
    while l * 2 <= n && 2.0 * PI * rate_hz / l as f64 > WELCH_RESOLUTION_RAD_S {
        l *= 2;
    }
    l
}

fn rms(v: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut s, mut n, mut peak) = (0.0, 0usize, 0.0f64);
    for x in v {
        s += x * x;
        n += 1;
        peak = peak.max(x.abs());
    }
    if n == 0 {
        (f64::NAN, f64::NAN)
    } else {
        ((s / n as f64).sqrt(), peak)
    }
}

/// Per-axis result of a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisResult {
    /// Average amplitude of the computed target over the run phase (m or rad).
    pub computed: AmplitudeEstimate,
    /// Average amplitude of the realised (feedback) motion over the run phase.
    pub realised: AmplitudeEstimate,
    /// RMS and peak of target - command over all ticks.
    pub target_minus_command: (f64, f64),
    /// RMS and peak of command - feedback.
    pub command_minus_feedback: (f64, f64),
    /// RMS and peak of target - feedback.
    pub target_minus_feedback: (f64, f64),
    /// Ticks whose command a planner limit shaped.
    pub limiting_ticks: usize,
    /// Runs of consecutive limiting ticks.
    pub limiting_events: usize,
    /// Standard error of [`amplitude_error_pct`](Self::amplitude_error_pct), percentage points:
    /// the scatter of the error over contiguous stretches of the run (NaN with fewer than two
    /// stretches that hold a wave).
    pub amplitude_error_se_pct: f64,
}

impl AxisResult {
    /// (realised - computed) / computed average amplitude, %; NaN for a still axis.
    pub fn amplitude_error_pct(&self) -> f64 {
        if self.computed.mean == 0.0 {
            f64::NAN
        } else {
            100.0 * (self.realised.mean - self.computed.mean) / self.computed.mean
        }
    }
}

/// One tick's target and command with the feedback that realised them.
type Aligned<'a> = (&'a TickRow, [f64; 4], [f64; 4], [f64; 4]);

/// Each tick's target and command paired with the feedback logged at the next tick: the ack of
/// tick n + 1's frame reports where tick n's command put the axis (`runner.rs`). The last tick,
/// and any tick missing one of the three, is left out.
pub fn aligned(log: &RunLog) -> Vec<Aligned<'_>> {
    log.ticks
        .windows(2)
        .filter_map(|w| Some((&w[0], w[0].target?, w[0].command?, w[1].feedback?)))
        .collect()
}

/// The average-amplitude error (realised - computed) / computed, %, of each of `groups`
/// contiguous stretches of equal length; stretches without a complete wave in both are left
/// out. Plain crests on both (the feedback is quantised).
pub fn stretch_errors_pct(target: &[f64], feedback: &[f64], groups: usize) -> Vec<f64> {
    let n = target.len().min(feedback.len());
    let per = n.div_ceil(groups.max(1)).max(1);
    (0..n)
        .step_by(per)
        .filter_map(|a| {
            let b = (a + per).min(n);
            let t = AmplitudeEstimate::from_series_plain(&target[a..b], 1);
            let f = AmplitudeEstimate::from_series_plain(&feedback[a..b], 1);
            (t.waves > 0 && f.waves > 0 && t.mean != 0.0)
                .then(|| 100.0 * (f.mean - t.mean) / t.mean)
        })
        .collect()
}

/// Standard error of the mean of `v` (NaN for fewer than two values).
fn std_error(v: &[f64]) -> f64 {
    if v.len() < 2 {
        return f64::NAN;
    }
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0) / n).sqrt()
}

/// The per-axis results of `log`.
pub fn axis_results(log: &RunLog) -> [AxisResult; 4] {
    // Tracking is judged in the motion phases, as the run's summary does: while homing the
    // controllers move on their own, and move-to-start and park aim at neutral from wherever
    // the axes are (after homing, from the lower switch), so target minus feedback there is
    // the distance still to go, not an error.
    let full: Vec<_> = aligned(log)
        .into_iter()
        .filter(|r| {
            matches!(
                r.0.phase,
                Some(Phase::RampIn | Phase::Run | Phase::RampOut) | None
            )
        })
        .collect();
    std::array::from_fn(|i| {
        let run: Vec<_> = full
            .iter()
            .filter(|r| r.0.phase == Some(Phase::Run))
            .collect();
        let reference = if run.is_empty() {
            0.0
        } else {
            run.iter().map(|r| r.1[i]).sum::<f64>() / run.len() as f64
        };
        let target: Vec<f64> = run.iter().map(|r| r.1[i] - reference).collect();
        let feedback: Vec<f64> = run.iter().map(|r| r.3[i] - reference).collect();
        let mut events = 0;
        let mut prev = false;
        let mut ticks = 0;
        for t in &log.ticks {
            let l = t.limiting[i];
            ticks += usize::from(l);
            events += usize::from(l && !prev);
            prev = l;
        }
        // Plain crests and troughs on both series: the feedback moves in whole microsteps, and a
        // parabola through a flat-topped crest overshoots it (a bias of a few hundredths of a
        // percent); on the target too, so both carry the same sampling.
        AxisResult {
            computed: AmplitudeEstimate::from_series_plain(&target, AMPLITUDE_GROUPS),
            realised: AmplitudeEstimate::from_series_plain(&feedback, AMPLITUDE_GROUPS),
            amplitude_error_se_pct: std_error(&stretch_errors_pct(
                &target,
                &feedback,
                AMPLITUDE_GROUPS,
            )),
            target_minus_command: rms(full.iter().map(|r| r.1[i] - r.2[i])),
            command_minus_feedback: rms(full.iter().map(|r| r.2[i] - r.3[i])),
            target_minus_feedback: rms(full.iter().map(|r| r.1[i] - r.3[i])),
            limiting_ticks: ticks,
            limiting_events: events,
        }
    })
}

/// Following error of one axis of a polled controller over its status reports, in the
/// controller's unit (mm or deg): statistics of |target at the report's time - position|.
#[derive(Debug, Clone, PartialEq)]
pub struct FollowingStats {
    /// The platform axis.
    pub axis: String,
    /// `mm` or `deg`.
    pub unit: String,
    /// Reports that carry a following error (streaming).
    pub n: usize,
    /// RMS.
    pub rms: f64,
    /// 99th percentile of |error|.
    pub p99: f64,
    /// Largest |error|.
    pub max: f64,
}

/// What a polled controller's status reports say over a run.
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerResult {
    /// Which controller.
    pub controller: ControllerId,
    /// Its driver (`grbl`).
    pub driver: String,
    /// Status reports in the log.
    pub logged: usize,
    /// Reports the driver parsed up to its last logged one (the sequence number).
    pub parsed: u64,
    /// Reports that did not parse, `error:N` answers and segments left out, up to the last
    /// logged report.
    pub unparsed: u64,
    /// `error:N` answers.
    pub errors: u64,
    /// Segments left out (receive buffer full).
    pub segments_skipped: u64,
    /// Dry restarts (GRBL ran its queued jog as a cycle; `error:8` answers held).
    pub dry_restarts: u64,
    /// Reports with a lag estimate.
    pub lag_n: usize,
    /// Median of the smoothed lag estimate, s.
    pub lag_median_s: f64,
    /// Largest smoothed lag estimate, s.
    pub lag_max_s: f64,
    /// Per axis, slot order.
    pub axes: [FollowingStats; 2],
}

/// The following error and lag of controller `c` from its status reports; None if it logged
/// none (a native controller).
pub fn controller_result(
    c: ControllerId,
    reports: &[ControllerStatusMsg],
) -> Option<ControllerResult> {
    let last = reports.last()?;
    let mut lags: Vec<f64> = reports.iter().filter_map(|r| r.lag_s).collect();
    lags.sort_by(f64::total_cmp);
    let axes = [0, 1].map(|i| {
        let mut e: Vec<f64> = reports
            .iter()
            .filter_map(|r| r.axes[i].following_error)
            .map(f64::abs)
            .collect();
        e.sort_by(f64::total_cmp);
        let (rms, max) = rms(e.iter().copied());
        FollowingStats {
            axis: last.axes[i].axis.clone(),
            unit: last.axes[i].unit.clone(),
            n: e.len(),
            rms,
            p99: quantile(&e, 0.99),
            max,
        }
    });
    Some(ControllerResult {
        controller: c,
        driver: last.driver.clone(),
        logged: reports.len(),
        parsed: last.report,
        unparsed: last.reports_unparsed,
        errors: last.errors,
        segments_skipped: last.segments_skipped,
        dry_restarts: last.dry_restarts,
        lag_n: lags.len(),
        lag_median_s: quantile(&lags, 0.5),
        lag_max_s: lags.last().copied().unwrap_or(f64::NAN),
        axes,
    })
}

/// The SI unit of an axis' position: m (linear) or rad (angular).
fn si_unit(a: AxisId) -> &'static str {
    match a.kind() {
        AxisKind::Linear => "m",
        AxisKind::Angular => "rad",
    }
}

/// The `run` metadata's mode of a `--fast` run (ticks on simulated time).
pub const SIMULATED_TIME_MODE: &str = "simulate-fast";

/// What the report says for the wake-up jitter of a run on simulated time.
pub const JITTER_NOT_APPLICABLE: &str = "n/a (simulated time)";

fn fmt_pct(x: f64) -> String {
    if x.is_finite() {
        format!("{x:+.3} %")
    } else {
        "n/a".into()
    }
}

fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let i = ((q * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len()) - 1;
    sorted[i]
}

fn write_file(path: &Path, text: &str) -> Result<()> {
    std::fs::write(path, text).map_err(OfflineError::write(path))
}

/// One event as a Markdown list item: `- T s LEVEL: first line`, and each further line of a
/// multi-line message (the run summary) as a nested item, so the text keeps its lines.
pub fn event_item(t_s: f64, e: &Event) -> String {
    let mut lines = e
        .message
        .lines()
        .map(str::trim_end)
        .filter(|l| !l.is_empty());
    let mut s = format!(
        "- {t_s:.3} s {}: {}\n",
        e.level.name(),
        lines.next().unwrap_or_default()
    );
    for l in lines {
        let _ = writeln!(s, "  - {}", l.trim_start());
    }
    s
}

/// The sentence that sets the largest average-amplitude error (%, its standard error and the
/// waves behind it) against the paper's figure.
fn verdict(worst: Option<(f64, f64, usize)>) -> String {
    let Some((e, se, waves)) = worst else {
        return "no complete wave in the `run` phase, so no average amplitude (run longer)".into();
    };
    let spread = if se.is_finite() {
        format!("± {se:.3} %")
    } else {
        "± n/a".into()
    };
    let head = format!(
        "largest average-amplitude error {e:.3} % {spread} over the moving axes, from {waves} waves"
    );
    if waves < MIN_WAVES_TO_JUDGE || !se.is_finite() {
        return format!(
            "{head}: too few waves to judge (the comparison needs at least {MIN_WAVES_TO_JUDGE}; an hour gives some 240)"
        );
    }
    let bound = PAPER_AMPLITUDE_ERROR_PCT;
    let judged = if e + 2.0 * se < bound {
        "within the paper's figure"
    } else if e - 2.0 * se > bound {
        "above the paper's figure"
    } else {
        "not distinguishable from the paper's figure at this spread (run longer)"
    };
    format!("{head} ({judged}, at two standard errors)")
}

/// Writes the report of `log` (read from `source`) into `out`; returns report.md's text.
pub fn write_report(log: &RunLog, source: &Path, out: &Path) -> Result<String> {
    std::fs::create_dir_all(out).map_err(OfflineError::write(out))?;
    let start = log.start_ns();
    let t_of = |t: &TickRow| (t.log_ns.saturating_sub(start)) as f64 * 1e-9;
    let rate = log.tick_hz().unwrap_or_else(|| {
        let n = log.ticks.len();
        if n > 1 {
            (n - 1) as f64 / (t_of(&log.ticks[n - 1]) - t_of(&log.ticks[0])).max(1e-9)
        } else {
            1.0
        }
    });
    let full = aligned(log);
    let results = axis_results(log);
    // Under --fast the ticks run back to back on simulated time: no deadline, no wake-up.
    let simulated_time = log
        .run_metadata()
        .is_some_and(|m| m.mode == SIMULATED_TIME_MODE);

    // Per-axis time series.
    for axis in AxisId::ALL {
        let (i, name) = (axis.index(), axis.name());
        let (unit, k) = axis.kind().display();
        let si = si_unit(axis);
        let mut csv = format!(
            "t_s,phase,target_{si},command_{si},feedback_{si},target_minus_command_{si},command_minus_feedback_{si}\n"
        );
        let mut series: [Vec<(f64, f64)>; 5] = Default::default();
        for (t, a, b, c) in &full {
            let ts = t_of(t);
            let _ = writeln!(
                csv,
                "{ts},{},{},{},{},{:e},{:e}",
                t.phase.map(Phase::name).unwrap_or_default(),
                a[i],
                b[i],
                c[i],
                a[i] - b[i],
                b[i] - c[i]
            );
            series[0].push((ts, a[i] * k));
            series[1].push((ts, b[i] * k));
            series[2].push((ts, c[i] * k));
            series[3].push((ts, (a[i] - b[i]) * k));
            series[4].push((ts, (b[i] - c[i]) * k));
        }
        write_file(&out.join(format!("axis_{name}.csv")), &csv)?;
        let [s0, s1, s2, s3, s4] = series;
        let top = Chart {
            title: format!("{name} axis: target, command and feedback"),
            x_label: "time since start (s)".into(),
            y_label: format!("{name} position ({unit})"),
            lines: vec![
                Line::new("target (model)", s0, 0),
                Line::new("command (planner)", s1, 1).dashed(),
                Line::new("feedback (reported at the next tick)", s2, 2),
            ],
            ..Chart::default()
        };
        let bottom = Chart {
            title: format!("{name} axis: tracking differences"),
            x_label: "time since start (s)".into(),
            y_label: format!("difference ({unit})"),
            lines: vec![
                Line::new("target − command", s3, 3),
                Line::new("command − feedback", s4, 4),
            ],
            ..Chart::default()
        };
        render(
            &out.join(format!("axis_{name}.png")),
            1200,
            1000,
            &[top, bottom],
        )?;
    }

    // Axis spectra: realised over computed, run phase.
    let run: Vec<_> = full
        .iter()
        .filter(|r| r.0.phase == Some(Phase::Run))
        .collect();
    let segment = welch_segment(run.len(), rate);
    let mut spectra_csv = String::from("axis,omega_rad_s,target_psd,feedback_psd\n");
    let mut charts = Vec::new();
    for axis in AxisId::ALL {
        let (i, name) = (axis.index(), axis.name());
        let target: Vec<f64> = run.iter().map(|r| r.1[i]).collect();
        let feedback: Vec<f64> = run.iter().map(|r| r.3[i]).collect();
        let st = welch(&target, rate, segment);
        let sf = welch(&feedback, rate, segment);
        for (a, b) in st.iter().zip(&sf) {
            let _ = writeln!(spectra_csv, "{name},{},{:e},{:e}", a.0, a.1, b.1);
        }
        let si = format!("{}²·s", si_unit(axis));
        charts.push(Chart {
            title: format!(
                "{name}: spectrum of the realised motion over the computed target (Welch)"
            ),
            x_label: "frequency ω (rad/s)".into(),
            y_label: format!("PSD ({si})"),
            lines: vec![
                Line::new("computed target", st, 0),
                Line::new("realised (feedback)", sf, 3).dashed(),
            ],
            y_log: true,
            // Every decade the curves reach: the target's spectrum falls steeply past the band.
            y_log_decades: Some(f64::INFINITY),
            x_range: Some((0.0, 1.5)),
            ..Chart::default()
        });
    }
    write_file(&out.join("spectrum_axes.csv"), &spectra_csv)?;
    render(&out.join("spectrum_axes.png"), 1200, 1800, &charts)?;

    // Ship spectra: logged over the model's S_C (plan attachment).
    let ship: Vec<[f64; 6]> = log
        .ticks
        .iter()
        .filter(|t| t.phase == Some(Phase::Run))
        .filter_map(|t| t.ship)
        .collect();
    let seg_ship = welch_segment(ship.len(), rate);
    let mut ship_csv = String::from("dof,source,omega_rad_s,psd\n");
    let mut charts = Vec::new();
    for d in Dof::ALL {
        let x: Vec<f64> = ship.iter().map(|p| p[d.index()]).collect();
        let est = welch(&x, rate, seg_ship);
        for (w, s) in &est {
            let _ = writeln!(ship_csv, "{},welch,{w},{s:e}", d.name());
        }
        let model: Vec<(f64, f64)> = log
            .plan
            .as_ref()
            .and_then(|p| p.get("dof")?.get(d.name()))
            .map(|v| {
                let num = |k: &str| -> Vec<f64> {
                    v.get(k)
                        .and_then(Value::as_array)
                        .map(|a| a.iter().filter_map(Value::as_f64).collect())
                        .unwrap_or_default()
                };
                num("omega_rad_s").into_iter().zip(num("s_c")).collect()
            })
            .unwrap_or_default();
        for (w, s) in &model {
            let _ = writeln!(ship_csv, "{},model,{w},{s:e}", d.name());
        }
        let unit = if d.is_angular() { "rad²·s" } else { "m²·s" };
        charts.push(Chart {
            title: format!(
                "ship {}: logged motion (Welch) over the model's S_C",
                d.name()
            ),
            x_label: "frequency ω (rad/s)".into(),
            y_label: format!("PSD ({unit})"),
            lines: vec![
                Line::new("model S_C (plan)", model, 0).with_markers(),
                Line::new("logged (Welch)", est, 3),
            ],
            y_log: true,
            x_range: Some((0.0, 1.0)),
            ..Chart::default()
        });
    }
    write_file(&out.join("spectrum_ship.csv"), &ship_csv)?;
    render(&out.join("spectrum_ship.png"), 1200, 2400, &charts)?;

    // Jitter histogram, us.
    let mut jitter: Vec<f64> = log
        .ticks
        .iter()
        .filter_map(|t| t.wake_jitter_ns)
        .map(|ns| ns as f64 * 1e-3)
        .collect();
    jitter.sort_by(f64::total_cmp);
    let mut compute: Vec<f64> = log
        .ticks
        .iter()
        .filter_map(|t| t.compute_ns)
        .map(|ns| ns as f64 * 1e-3)
        .collect();
    compute.sort_by(f64::total_cmp);
    let (lo, hi) = match (jitter.first(), jitter.last()) {
        (Some(&a), Some(&b)) if b > a => (a, b),
        (Some(&a), _) => (a - 1.0, a + 1.0),
        _ => (0.0, 1.0),
    };
    let bins = 60usize;
    let width = (hi - lo) / bins as f64;
    let edges: Vec<f64> = (0..=bins).map(|i| lo + i as f64 * width).collect();
    let mut counts = vec![0.0; bins];
    for &j in &jitter {
        let b = (((j - lo) / width) as usize).min(bins - 1);
        counts[b] += 1.0;
    }
    let mut jcsv = String::from("bin_lo_us,bin_hi_us,ticks\n");
    for b in 0..bins {
        let _ = writeln!(jcsv, "{},{},{}", edges[b], edges[b + 1], counts[b]);
    }
    let jitter_chart = if simulated_time {
        jcsv = format!("# wake-up jitter {JITTER_NOT_APPLICABLE}\nbin_lo_us,bin_hi_us,ticks\n");
        Chart {
            title: format!(
                "Tick wake-up jitter: {JITTER_NOT_APPLICABLE}, the ticks ran back to back"
            ),
            x_label: "wake-up time minus deadline (µs)".into(),
            y_label: "ticks".into(),
            ..Chart::default()
        }
    } else {
        Chart {
            title: format!("Tick wake-up jitter ({} ticks)", jitter.len()),
            x_label: "wake-up time minus deadline (µs)".into(),
            y_label: "ticks".into(),
            bars: Some(Bars {
                label: "ticks per bin".into(),
                edges,
                counts,
            }),
            ..Chart::default()
        }
    };
    write_file(&out.join("jitter.csv"), &jcsv)?;
    render(&out.join("jitter.png"), 1200, 720, &[jitter_chart])?;

    // report.md
    let mut md = String::new();
    let _ = writeln!(md, "# Run report\n");
    let run_meta = log.run_metadata();
    let meta = |f: fn(&RunMetadata) -> String| run_meta.as_ref().map_or_else(|| "?".into(), f);
    let _ = writeln!(md, "- log: `{}`", source.display());
    match (&log.truncated, log.recovered()) {
        (None, None) => {
            let _ = writeln!(md, "- log complete: yes");
        }
        (None, Some(r)) => {
            let _ = writeln!(
                md,
                "- log **recovered** by `platformd recover` from `{}`, the log of a run that was cut short ({} bytes after its last complete record dropped{}): complete from the start to the last chunk written.",
                r.source,
                r.dropped_bytes,
                if r.stopped.is_empty() {
                    String::new()
                } else {
                    format!("; {}", r.stopped)
                }
            );
        }
        (Some(why), _) => {
            let _ = writeln!(
                md,
                "- **log TRUNCATED**: {why}. This report covers the {} ticks it holds.",
                log.ticks.len()
            );
        }
    }
    let _ = writeln!(
        md,
        "- profile `{}`, seed {}, mode {}, tick rate {} Hz, platformd {}",
        meta(|m| m.profile_name.clone()),
        meta(|m| m.seed.to_string()),
        meta(|m| m.mode.clone()),
        meta(|m| m.tick_hz.to_string()),
        meta(|m| m.version.clone())
    );
    let dur = log.ticks.last().map(t_of).unwrap_or(0.0);
    let _ = writeln!(
        md,
        "- {} ticks over {dur:.2} s ({} in the `run` phase, {} with target, command and the next tick's feedback), {} messages",
        log.ticks.len(),
        run.len(),
        full.len(),
        log.messages
    );
    if let Some(m) = log.ticks.iter().rev().find_map(|t| t.missed_ticks) {
        let _ = writeln!(md, "- missed ticks: {m}");
    }
    let _ = writeln!(md, "\n## Summary per axis\n");
    let _ = writeln!(
        md,
        "Average amplitude: mean half crest-to-trough height between zero up-crossings (docs/offline.md), over the `run` phase, of each position minus the mean of its target; ± is its standard error from {AMPLITUDE_GROUPS} stretches. Error = (realised - computed) / computed. The feedback logged with a tick is where the previous tick's command put the axis (the ack reports the position on arrival), so each tick's target and command are compared with the next tick's feedback.\n"
    );
    let _ = writeln!(
        md,
        "| axis | unit | computed avg amp | realised avg amp | avg amp error | waves | RMS target−command | RMS command−feedback | RMS target−feedback | peak target−feedback | limiting ticks | limiting events |"
    );
    let _ = writeln!(md, "|{}", "---|".repeat(12));
    // The axis with the largest error: its error, spread and wave count decide the verdict.
    let mut worst: Option<(f64, f64, usize)> = None;
    for axis in AxisId::ALL {
        let name = axis.name();
        let r = &results[axis.index()];
        let (unit, k) = axis.kind().display();
        let e = r.amplitude_error_pct();
        let se = r.amplitude_error_se_pct;
        if e.is_finite() && worst.is_none_or(|w| e.abs() > w.0) {
            worst = Some((e.abs(), se, r.computed.waves.min(r.realised.waves)));
        }
        let pm = |a: &AmplitudeEstimate| {
            if a.std_error.is_finite() {
                format!("{:.4} ± {:.4}", a.mean * k, a.std_error * k)
            } else {
                format!("{:.4}", a.mean * k)
            }
        };
        let _ = writeln!(
            md,
            "| {name} | {unit} | {} | {} | {} | {} | {:.5} | {:.5} | {:.5} | {:.5} | {} | {} |",
            pm(&r.computed),
            pm(&r.realised),
            if se.is_finite() {
                format!("{} ± {se:.3} %", fmt_pct(e))
            } else {
                format!("{} ± n/a", fmt_pct(e))
            },
            r.computed.waves,
            r.target_minus_command.0 * k,
            r.command_minus_feedback.0 * k,
            r.target_minus_feedback.0 * k,
            r.target_minus_feedback.1 * k,
            r.limiting_ticks,
            r.limiting_events
        );
    }
    let _ = writeln!(
        md,
        "\nThe paper reports an average error of the wave amplitude under {PAPER_AMPLITUDE_ERROR_PCT} %. This run: {}.",
        verdict(worst)
    );
    let controllers: Vec<ControllerResult> = ControllerId::ALL
        .into_iter()
        .filter_map(|c| controller_result(c, &log.controller_status[c.index()]))
        .collect();
    if !controllers.is_empty() {
        let _ = writeln!(md, "\n## Controllers: status reports\n");
        let _ = writeln!(
            md,
            "Polled controllers (GRBL) report their position when asked (`?`); the driver logs each report (`/controller/X/status`). Following error: the target for the report's time minus the reported position, in the controller's unit. Lag: the driver's smoothed estimate of how long after handing a target over the controller reaches it.\n"
        );
        let _ = writeln!(
            md,
            "| controller | driver | reports logged | reports parsed | unparsed | error: replies | dry restarts | segments skipped | lag median (s) | lag max (s) |\n|---|---|---|---|---|---|---|---|---|---|"
        );
        for r in &controllers {
            let _ = writeln!(
                md,
                "| {} | {} | {} | {} | {} | {} | {} | {} | {:.3} | {:.3} |",
                r.controller.name(),
                r.driver,
                r.logged,
                r.parsed,
                r.unparsed,
                r.errors,
                r.dry_restarts,
                r.segments_skipped,
                r.lag_median_s,
                r.lag_max_s
            );
        }
        let _ = writeln!(
            md,
            "\n| controller | axis | unit | reports with an error | RMS following error | p99 \\|error\\| | max \\|error\\| |\n|---|---|---|---|---|---|---|"
        );
        for r in &controllers {
            for a in &r.axes {
                let _ = writeln!(
                    md,
                    "| {} | {} | {} | {} | {:.4} | {:.4} | {:.4} |",
                    r.controller.name(),
                    a.axis,
                    a.unit,
                    a.n,
                    a.rms,
                    a.p99,
                    a.max
                );
            }
        }
        for c in ControllerId::ALL {
            let reports = &log.controller_status[c.index()];
            if reports.is_empty() {
                continue;
            }
            let mut csv = format!(
                "t_s,report,state,planner_blocks_free,in_flight_bytes,lag_s,lag_raw_s,feed_scale,{0}_position,{0}_following_error,{1}_position,{1}_following_error\n",
                reports[0].axes[0].axis, reports[0].axes[1].axis
            );
            let opt = |v: Option<f64>| v.map(|x| x.to_string()).unwrap_or_default();
            for r in reports {
                let _ = writeln!(
                    csv,
                    "{},{},{},{},{},{},{},{},{},{},{},{}",
                    r.t_s,
                    r.report,
                    r.state,
                    r.planner_blocks_free
                        .map(|b| b.to_string())
                        .unwrap_or_default(),
                    r.in_flight_bytes,
                    opt(r.lag_s),
                    opt(r.lag_raw_s),
                    r.feed_scale,
                    r.axes[0].position,
                    opt(r.axes[0].following_error),
                    r.axes[1].position,
                    opt(r.axes[1].following_error)
                );
            }
            write_file(&out.join(format!("controller_{}.csv", c.key())), &csv)?;
        }
    }
    let _ = writeln!(md, "\n## Timing\n");
    let jitter_row = if simulated_time {
        format!(
            "| wake-up jitter | {JITTER_NOT_APPLICABLE} | {JITTER_NOT_APPLICABLE} | {JITTER_NOT_APPLICABLE} |"
        )
    } else {
        format!(
            "| wake-up jitter | {:.1} | {:.1} | {:.1} |",
            quantile(&jitter, 0.5),
            quantile(&jitter, 0.99),
            jitter.last().copied().unwrap_or(f64::NAN)
        )
    };
    let _ = writeln!(
        md,
        "| quantity | p50 (µs) | p99 (µs) | max (µs) |\n|---|---|---|---|\n{jitter_row}\n| compute | {:.1} | {:.1} | {:.1} |",
        quantile(&compute, 0.5),
        quantile(&compute, 0.99),
        compute.last().copied().unwrap_or(f64::NAN)
    );
    let _ = writeln!(md, "\n## Events\n");
    let count = |l: Level| log.events.iter().filter(|e| e.level == l).count();
    let _ = writeln!(
        md,
        "{} events: {} info, {} warnings, {} errors.\n",
        log.events.len(),
        log.events.iter().filter(|e| e.level <= Level::Info).count(),
        count(Level::Warning),
        log.events
            .iter()
            .filter(|e| e.level >= Level::Error)
            .count()
    );
    for e in log.events.iter().take(40) {
        let t = e.log_ns.saturating_sub(start) as f64 * 1e-9;
        md.push_str(&event_item(t, e));
    }
    if log.events.len() > 40 {
        let _ = writeln!(md, "- ... {} more", log.events.len() - 40);
    }
    if let Some(section) = crate::link_report::write(log, out)? {
        md.push_str(&section);
    }
    let _ = writeln!(md, "\n## Files\n");
    for (f, what) in [
        (
            "axis_{level,lift,swing,rotary}.png/.csv",
            "target, command, feedback and differences against time",
        ),
        (
            "spectrum_axes.png/.csv",
            "Welch PSD of realised over computed axis motion, run phase",
        ),
        (
            "spectrum_ship.png/.csv",
            "Welch PSD of the logged ship motion over the model's S_C",
        ),
        ("jitter.png/.csv", "wake-up jitter histogram"),
        (
            "controller_{a,b}.csv",
            "each status report of a polled (GRBL) controller, where there are any",
        ),
    ] {
        let _ = writeln!(md, "- `{f}`: {what}");
    }
    let _ = writeln!(
        md,
        "\nWelch: Hann window, 50 % overlap, segments of {segment} ticks ({:.1} s, resolution {:.3} rad/s).",
        segment as f64 / rate,
        2.0 * PI * rate / segment as f64
    );
    write_file(&out.join("report.md"), &md)?;
    Ok(md)
}

/// Runs `platformd report RUN.mcap --out DIR`.
pub fn run(args: &ReportOptions) -> Result<()> {
    let bytes = std::fs::read(&args.log).map_err(|e| {
        plan::input::InputError::file(&args.log, format!("cannot read the log: {e}"))
    })?;
    let log = read_log(&bytes)
        .map_err(|e| plan::input::InputError::file(&args.log, format!("not an MCAP log: {e}")))?;
    if log.ticks.is_empty() {
        return Err(plan::input::InputError::file(
            &args.log,
            "the log holds no tick: nothing to report",
        )
        .into());
    }
    write_report(&log, &args.log, &args.out)?;
    eprintln!(
        "wrote report{} to {}",
        if log.truncated.is_some() {
            " (log truncated)"
        } else {
            ""
        },
        args.out.display()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    // Parseval for a sinusoid: the Welch density integrates to A^2 / 2, and peaks at its
    // frequency.
    #[test]
    fn welch_of_a_sinusoid() {
        let (a, w, rate) = (0.3, 2.0, 50.0);
        let x: Vec<f64> = (0..20_000)
            .map(|n| a * (w * n as f64 / rate).sin())
            .collect();
        let s = welch(&x, rate, 2048);
        let dw = s[1].0 - s[0].0;
        let var: f64 = s.iter().map(|p| p.1 * dw).sum();
        assert!((var - a * a / 2.0).abs() < 0.01 * a * a / 2.0, "{var}");
        let peak = s
            .iter()
            .copied()
            .fold((0.0, 0.0), |m, p| if p.1 > m.1 { p } else { m });
        assert!((peak.0 - w).abs() <= dw, "{peak:?}");
    }

    #[test]
    fn segment_choice() {
        // Short runs: the longest power of two that fits.
        assert_eq!(welch_segment(100, 50.0), 64);
        assert_eq!(welch_segment(2500, 50.0), 2048);
        // An hour at 50 Hz: 2 pi 50 / L <= 0.01 needs L >= 31416, so 32768 (about 10 segments).
        assert_eq!(welch_segment(180_000, 50.0), 32_768);
    }

    fn status(report: u64, fe: Option<[f64; 2]>, lag_s: Option<f64>) -> ControllerStatusMsg {
        let axis = |name: &str, unit: &str, e: Option<f64>| format::ControllerAxisMsg {
            axis: name.into(),
            unit: unit.into(),
            machine_position: 0.0,
            position: 0.0,
            following_error: e,
        };
        ControllerStatusMsg {
            driver: "grbl".into(),
            report,
            t_s: report as f64 * 0.05,
            state: "Jog".into(),
            planner_blocks_free: Some(10),
            rx_bytes_free: Some(90),
            in_flight_bytes: 40,
            feed_per_min: Some(300.0),
            lag_s,
            lag_raw_s: lag_s,
            feed_scale: 1.0,
            reports_unparsed: 0,
            errors: 0,
            segments_skipped: report / 2,
            dry_restarts: 0,
            axes: [
                axis("swing", "deg", fe.map(|f| f[0])),
                axis("rotary", "deg", fe.map(|f| f[1])),
            ],
        }
    }

    // Following-error and lag statistics over the reports that carry them, by hand.
    #[test]
    fn controller_statistics() {
        assert_eq!(controller_result(ControllerId::B, &[]), None);
        let reports = [
            status(1, Some([0.1, 2.0]), None),
            status(2, Some([-0.2, 0.0]), Some(0.5)),
            status(4, Some([0.3, -1.0]), Some(0.7)),
            status(5, None, Some(0.6)),
        ];
        let r = controller_result(ControllerId::B, &reports).expect("reports");
        assert_eq!((r.logged, r.parsed, r.segments_skipped), (4, 5, 2));
        assert_eq!(r.lag_n, 3);
        assert!((r.lag_median_s - 0.6).abs() < 1e-12 && (r.lag_max_s - 0.7).abs() < 1e-12);
        let swing = &r.axes[0];
        assert_eq!(
            (swing.axis.as_str(), swing.unit.as_str(), swing.n),
            ("swing", "deg", 3)
        );
        assert!(
            (swing.rms - (0.14f64 / 3.0).sqrt()).abs() < 1e-12,
            "{swing:?}"
        );
        assert!((swing.p99 - 0.3).abs() < 1e-12 && (swing.max - 0.3).abs() < 1e-12);
        assert!((r.axes[1].rms - (5.0f64 / 3.0).sqrt()).abs() < 1e-12);
        assert!((r.axes[1].max - 2.0).abs() < 1e-12);
    }

    #[test]
    fn garbage_is_not_a_log() {
        // Not an MCAP file: nothing is read and the log says why it stops.
        let l = read_log(b"not an mcap file at all").expect("read");
        assert!(l.ticks.is_empty() && l.messages == 0);
        assert!(
            l.truncated
                .is_some_and(|w| w.contains("middle of a record"))
        );
    }
}
