//! `## Realised vs computed` in `report.md`: a table per segment and measured DOF, and its files:
//!
//! - `fidelity.csv`: the table, SI units (m, rad, s);
//! - `fidelity_{N}_{axis}.png`: gain, phase and coherence of measured against computed over
//!   frequency (the Welch cross-spectrum), and the hysteresis loop (measured minus command,
//!   delay and gain taken out, per command bin, rising and falling branch), for segment N
//!   (from 1) and each measured axis;
//! - `fidelity_{N}_{axis}.csv`: the cross-spectrum (omega, gain, phase, coherence, the computed
//!   motion's PSD); `hysteresis_{N}_{axis}.csv`: the loop's bins.
//!
//! A log without `/platform/measured` gives the section's title and "no motion sensor in this
//! run", and no file.

use super::hysteresis::Hysteresis;
use super::signal::TransferPoint;
use super::{DofFidelity, LAG_RESOLUTION_TICKS, SegmentFidelity, TooShort, fidelity};
use crate::plot::{Chart, Line, render};
use crate::run_log::RunLog;
use crate::{OfflineError, Result};
use std::f64::consts::PI;
use std::fmt::Write as _;
use std::path::Path;

/// What the section says for a run without a motion sensor.
pub const NO_SENSOR: &str = "no motion sensor in this run";

/// The paper's average wave-amplitude error bound, %.
const PAPER_PCT: f64 = 0.47;

/// Bins of the computed motion's PSD under this share of its peak are left off the plots
/// (there is no motion there to compare).
const PLOT_PSD_SHARE: f64 = 1e-3;

fn write_file(path: &Path, text: &str) -> Result<()> {
    std::fs::write(path, text).map_err(OfflineError::write(path))
}

/// A value in display units, or the reason it is missing (said in the group's first column,
/// `first`; a dash in the others).
fn cell<T>(
    r: &std::result::Result<T, TooShort>,
    first: bool,
    f: impl FnOnce(&T) -> String,
) -> String {
    match (r, first) {
        (Ok(v), _) => f(v),
        (Err(e), true) => e.to_string(),
        (Err(_), false) => "-".into(),
    }
}

/// Writes the section's files into `out` and returns its Markdown (ticks at `rate_hz`).
pub fn write(log: &RunLog, rate_hz: f64, out: &Path) -> Result<String> {
    let mut md = String::from("\n## Realised vs computed\n\n");
    if log.measured.is_empty() {
        let _ = writeln!(
            md,
            "{NO_SENSOR}: the log holds no `/platform/measured` sample."
        );
        return Ok(md);
    }
    let segments = fidelity(log, rate_hz);
    let _ = writeln!(
        md,
        "The motion sensor's measured DOFs (`/platform/measured`, at their observation times, read onto the tick grid by cubic interpolation) against the computed motion (the target after scaling) and the command, per segment, over the ticks of the `run` phase the sensor covers (`docs/sensor.md`, \"What the report's fidelity figures mean\"). Average amplitude: the paper's (mean half crest-to-trough height between zero up-crossings), each series about its own mean, the measured one low-passed where its spectrum meets its noise floor; the paper reports an error under {PAPER_PCT} %. Lag: measured behind computed by cross-correlation (peak refined by a parabola, resolution {:.1} ms); RMS after lag: measured at t + lag minus computed at t, about their means. Loop width: the spread of measured at equal command between the falling and rising branches with the delay and gain fitted out (backlash shows when it exceeds twice the fit's residual RMS).\n",
        LAG_RESOLUTION_TICKS / rate_hz * 1e3
    );
    let _ = writeln!(
        md,
        "| segment | DOF | unit | ticks | computed avg amp | measured avg amp | error | waves | lag (ms) | correlation | RMS after lag | offset | loop width | delay in loop (ms) | backlash shows |"
    );
    let _ = writeln!(md, "|{}", "---|".repeat(15));
    let mut csv = String::from(
        "segment,label,axis,ticks,computed_avg_amp,measured_avg_amp,error_pct,waves_computed,waves_paired,lag_s,correlation,rms_after_lag,offset,loop_width,loop_delay_s,loop_residual_rms,backlash_shows\n",
    );
    for (k, seg) in segments.iter().enumerate() {
        for d in &seg.dofs {
            table_row(k + 1, seg, d, &mut md);
            csv_row(k + 1, seg, d, &mut csv);
            plots(k + 1, d, rate_hz, out)?;
        }
    }
    write_file(&out.join("fidelity.csv"), &csv)?;
    let _ = writeln!(
        md,
        "\nFiles: `fidelity.csv` (this table, SI), `fidelity_N_AXIS.png` (gain, phase and coherence against frequency, and the hysteresis loop, for segment N), `fidelity_N_AXIS.csv` (the cross-spectrum), `hysteresis_N_AXIS.csv` (the loop)."
    );
    Ok(md)
}

fn table_row(k: usize, seg: &SegmentFidelity, d: &DofFidelity, md: &mut String) {
    let (unit, s) = d.axis.kind().display();
    let amp = &d.amplitudes;
    let loop_ = &d.hysteresis;
    let _ = writeln!(
        md,
        "| {k} {} | {} | {unit} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
        seg.span.label,
        d.axis.name(),
        d.ticks,
        cell(amp, true, |a| format!("{:.4}", a.computed * s)),
        cell(amp, false, |a| format!("{:.4}", a.measured * s)),
        cell(amp, false, |a| format!("{:+.3} %", a.error_pct())),
        cell(amp, false, |a| format!("{} / {}", a.waves.0, a.waves.1)),
        cell(&d.lag, true, |l| format!("{:.1}", l.lag_s * 1e3)),
        cell(&d.lag, false, |l| format!("{:.4}", l.correlation)),
        cell(&d.lag, false, |l| format!("{:.4}", l.rms_after_lag * s)),
        cell(&d.lag, false, |l| format!("{:+.4}", l.offset * s)),
        cell(loop_, true, |h| format!("{:.4}", h.width * s)),
        cell(loop_, false, |h| format!("{:.1}", h.delay_s * 1e3)),
        cell(loop_, false, |h| if h.shows() { "yes" } else { "no" }
            .to_string()),
    );
}

fn csv_row(k: usize, seg: &SegmentFidelity, d: &DofFidelity, csv: &mut String) {
    let opt = |v: Option<f64>| v.map(|x| x.to_string()).unwrap_or_default();
    let a = d.amplitudes.as_ref().ok();
    let l = d.lag.as_ref().ok();
    let h = d.hysteresis.as_ref().ok();
    let _ = writeln!(
        csv,
        "{k},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
        seg.span.label.replace(',', ";"),
        d.axis.name(),
        d.ticks,
        opt(a.map(|a| a.computed)),
        opt(a.map(|a| a.measured)),
        opt(a.map(|a| a.error_pct())),
        a.map(|a| a.waves.0.to_string()).unwrap_or_default(),
        a.map(|a| a.waves.1.to_string()).unwrap_or_default(),
        opt(l.map(|l| l.lag_s)),
        opt(l.map(|l| l.correlation)),
        opt(l.map(|l| l.rms_after_lag)),
        opt(l.map(|l| l.offset)),
        opt(h.map(|h| h.width)),
        opt(h.map(|h| h.delay_s)),
        opt(h.map(|h| h.residual_rms)),
        h.map(|h| h.shows().to_string()).unwrap_or_default(),
    );
}

/// Wraps an angle, deg, into (-180, 180].
fn wrap_deg(a: f64) -> f64 {
    let w = a.rem_euclid(360.0);
    if w > 180.0 { w - 360.0 } else { w }
}

/// The plots and CSV files of one DOF of segment `k`; nothing for a DOF too short for both.
fn plots(k: usize, d: &DofFidelity, rate_hz: f64, out: &Path) -> Result<()> {
    let name = d.axis.name();
    let mut charts = Vec::new();
    if let Ok(tr) = &d.transfer {
        let lag_s = d.lag.as_ref().map_or(0.0, |l| l.lag_s);
        let mut tcsv = String::from("omega_rad_s,gain,phase_rad,coherence,computed_psd\n");
        for p in tr {
            let _ = writeln!(
                tcsv,
                "{},{},{},{},{:e}",
                p.omega_rad_s, p.gain, p.phase_rad, p.coherence, p.sxx
            );
        }
        write_file(&out.join(format!("fidelity_{k}_{name}.csv")), &tcsv)?;
        charts.extend(transfer_charts(name, tr, lag_s, rate_hz));
    }
    if let Ok(h) = &d.hysteresis {
        let (unit, s) = d.axis.kind().display();
        let mut hcsv = String::from("command,rising_deviation,falling_deviation\n");
        for (c, r, f) in &h.loop_bins {
            let _ = writeln!(hcsv, "{c},{r},{f}");
        }
        write_file(&out.join(format!("hysteresis_{k}_{name}.csv")), &hcsv)?;
        charts.push(hysteresis_chart(name, unit, s, h));
    }
    if charts.is_empty() {
        return Ok(());
    }
    let height = 420 * charts.len() as u32;
    render(
        &out.join(format!("fidelity_{k}_{name}.png")),
        1200,
        height,
        &charts,
    )
}

/// Gain, phase and coherence over the band where the computed motion has power.
fn transfer_charts(name: &str, tr: &[TransferPoint], lag_s: f64, rate_hz: f64) -> Vec<Chart> {
    let peak = tr.iter().map(|p| p.sxx).fold(0.0, f64::max);
    let band: Vec<&TransferPoint> = tr
        .iter()
        .filter(|p| p.sxx >= PLOT_PSD_SHARE * peak)
        .collect();
    let w_hi = band
        .iter()
        .map(|p| p.omega_rad_s)
        .fold(0.0, f64::max)
        .max(2.0 * PI * rate_hz / (2.0 * tr.len().max(1) as f64));
    let x_range = Some((0.0, 1.2 * w_hi));
    let pts = |f: fn(&TransferPoint) -> f64| -> Vec<(f64, f64)> {
        band.iter().map(|p| (p.omega_rad_s, f(p))).collect()
    };
    let delay: Vec<(f64, f64)> = band
        .iter()
        .map(|p| (p.omega_rad_s, wrap_deg(-p.omega_rad_s * lag_s * 180.0 / PI)))
        .collect();
    let x_label = "frequency ω (rad/s)".to_string();
    vec![
        Chart {
            title: format!("{name}: gain |S_xy| / S_xx, measured over computed (Welch)"),
            x_label: x_label.clone(),
            y_label: "gain".into(),
            lines: vec![Line::new("gain", pts(|p| p.gain), 0).with_markers()],
            x_range,
            ..Chart::default()
        },
        Chart {
            title: format!("{name}: phase of measured against computed"),
            x_label: x_label.clone(),
            y_label: "phase (deg)".into(),
            lines: vec![
                Line::new("phase arg S_xy", pts(|p| p.phase_rad.to_degrees()), 1).with_markers(),
                Line::new(
                    format!("pure delay of the lag, {:.1} ms", lag_s * 1e3),
                    delay,
                    7,
                )
                .dashed(),
            ],
            x_range,
            y_range: Some((-180.0, 180.0)),
            ..Chart::default()
        },
        Chart {
            title: format!("{name}: coherence |S_xy|² / (S_xx S_yy)"),
            x_label,
            y_label: "coherence".into(),
            lines: vec![Line::new("coherence", pts(|p| p.coherence), 2).with_markers()],
            x_range,
            y_range: Some((0.0, 1.05)),
            ..Chart::default()
        },
    ]
}

/// The loop: deviation of measured from command per command bin, rising and falling branch,
/// with the fitted half-widths.
fn hysteresis_chart(name: &str, unit: &str, s: f64, h: &Hysteresis) -> Chart {
    let branch = |f: fn(&(f64, f64, f64)) -> f64| -> Vec<(f64, f64)> {
        h.loop_bins.iter().map(|b| (b.0 * s, f(b) * s)).collect()
    };
    let (lo, hi) = h
        .loop_bins
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), c| {
            (a.min(c.0 * s), b.max(c.0 * s))
        });
    let level = |v: f64| vec![(lo, v * s), (hi, v * s)];
    Chart {
        title: format!(
            "{name}: hysteresis, measured − command (delay {:.1} ms and gain taken out), loop width {:.4} {unit}",
            h.delay_s * 1e3,
            h.width * s
        ),
        x_label: format!("command ({unit})"),
        y_label: format!("measured − command ({unit})"),
        lines: vec![
            Line::new("rising branch", branch(|b| b.1), 0).with_markers(),
            Line::new("falling branch", branch(|b| b.2), 3).with_markers(),
            Line::new("fitted −w/2, +w/2", level(-h.width / 2.0), 7).dashed(),
            Line::new("", level(h.width / 2.0), 7).dashed(),
        ],
        ..Chart::default()
    }
}
