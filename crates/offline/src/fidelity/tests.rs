//! The realised-vs-computed figures against closed forms: a delayed, scaled sine; a sine
//! through a backlash; a broadband motion with white noise; series too short.

use super::*;
use std::f64::consts::PI;

const RATE: f64 = 50.0;

/// A tick grid of `n` ticks at [`RATE`].
fn grid(n: usize) -> Vec<f64> {
    (0..n).map(|i| i as f64 / RATE).collect()
}

/// Samples of `f` at a sensor's rate `hz`, starting `phase_s` after 0, over `t_end` s.
fn sensor(f: impl Fn(f64) -> f64, hz: f64, phase_s: f64, t_end: f64) -> Interpolant {
    let n = ((t_end - phase_s) * hz) as usize + 2;
    let s: Vec<(f64, f64)> = (0..n)
        .map(|i| phase_s + i as f64 / hz)
        .map(|t| (t, f(t)))
        .collect();
    Interpolant::new(s, 1.0).expect("samples")
}

/// Deterministic standard normal deviates (xorshift64* and Box-Muller).
struct Normal(u64);

impl Normal {
    fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        ((self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    fn next(&mut self) -> f64 {
        let (u, v) = (self.uniform(), self.uniform());
        (-2.0 * u.ln()).sqrt() * (2.0 * PI * v).cos()
    }
}

fn series<'a>(t: &'a [f64], x: &'a [f64], u: &'a [f64]) -> Series<'a> {
    Series {
        t_s: t,
        computed: x,
        command: u,
        rate_hz: RATE,
    }
}

/// The transfer point nearest `w`.
fn at_omega(tr: &[TransferPoint], w: f64) -> TransferPoint {
    *tr.iter()
        .min_by(|a, b| {
            (a.omega_rad_s - w)
                .abs()
                .total_cmp(&(b.omega_rad_s - w).abs())
        })
        .expect("points")
}

// Measured = g A sin(w (t - d)) against computed A sin(w t), the sensor at 20 Hz off the tick
// grid: amplitude error = g - 1, lag = d within the stated resolution, RMS after the lag = the
// scale's residual |g - 1| A / sqrt 2, gain g and phase -w d at the sine's frequency, coherence 1.
#[test]
fn delayed_scaled_sine() {
    let (a, w, g, d) = (0.1, 0.7, 0.98, 0.137);
    let t = grid(30_000);
    let x: Vec<f64> = t.iter().map(|t| a * (w * t).sin()).collect();
    let m = sensor(|t| g * a * (w * (t - d)).sin(), 20.0, 0.013, 600.0);
    let f = compare(AxisId::Swing, series(&t, &x, &x), &m);
    let amp = f.amplitudes.expect("amplitudes");
    assert!(
        (amp.error_pct() - 100.0 * (g - 1.0)).abs() < 0.01,
        "{amp:?}"
    );
    let lag = f.lag.expect("lag");
    assert!(
        (lag.lag_s - d).abs() < LAG_RESOLUTION_TICKS / RATE,
        "{lag:?}"
    );
    let rms_expected = (1.0 - g) * a / 2f64.sqrt();
    assert!(
        (lag.rms_after_lag - rms_expected).abs() < 0.02 * rms_expected,
        "{lag:?} vs {rms_expected}"
    );
    let p = at_omega(&f.transfer.expect("transfer"), w);
    assert!((p.gain - g).abs() < 0.01 * g, "{p:?}");
    let phase = -w * d;
    assert!((p.phase_rad - phase).abs() < 0.01, "{p:?} vs {phase}");
    assert!(p.coherence > 0.999, "{p:?}");
    // No backlash: the loop is closed to within the interpolation's error.
    let h = f.hysteresis.expect("hysteresis");
    assert!(!h.shows() && h.width.abs() < 1e-3 * a, "{h:?}");
}

/// A backlash (dead band) of total width `b`: the output moves only when the input pushes it
/// from one side of the gap, y in [x - b/2, x + b/2].
fn backlash(x: &[f64], b: f64) -> Vec<f64> {
    let mut y = x[0] - b / 2.0;
    x.iter()
        .map(|&v| {
            y = y.clamp(v - b / 2.0, v + b / 2.0);
            y
        })
        .collect()
}

// A sine of amplitude A through a backlash b: crests at A - b/2, troughs at -(A - b/2), so the
// measured average amplitude is A - b/2 (error -b / 2A); the loop's width is b, with or without
// a delay before the backlash.
#[test]
fn sine_through_a_backlash() {
    let (a, w, b) = (10f64.to_radians(), 0.6, 0.1f64.to_radians());
    let t = grid(36_000);
    let x: Vec<f64> = t.iter().map(|t| a * (w * t).sin()).collect();
    for delay_ticks in [0usize, 3] {
        let delayed: Vec<f64> = (0..x.len())
            .map(|i| x[i.saturating_sub(delay_ticks)])
            .collect();
        let y = backlash(&delayed, b);
        let m = Interpolant::new(t.iter().copied().zip(y).collect(), 1.0).expect("samples");
        let f = compare(AxisId::Swing, series(&t, &x, &x), &m);
        let amp = f.amplitudes.expect("amplitudes");
        assert!(
            (amp.measured - (a - b / 2.0)).abs() < 0.01 * b,
            "delay {delay_ticks}: {amp:?} vs {}",
            a - b / 2.0
        );
        let expected_pct = -100.0 * b / (2.0 * a);
        assert!((amp.error_pct() - expected_pct).abs() < 0.01, "{amp:?}");
        let h = f.hysteresis.expect("hysteresis");
        assert!(h.shows(), "{h:?}");
        assert!((h.width - b).abs() < 0.01 * b, "delay {delay_ticks}: {h:?}");
        let d = delay_ticks as f64 / RATE;
        assert!((h.delay_s - d).abs() < 0.1 / RATE, "{h:?}");
        // The plotted loop: the rising branch sits b/2 below the falling one mid-travel.
        let mid = h.loop_bins[hysteresis::PLOT_BINS / 2];
        assert!((mid.2 - mid.1 - b).abs() < 0.05 * b, "{mid:?}");
    }
}

/// A broadband motion: `k` equal sines of random phase over [w0, w1] rad/s; each of amplitude
/// `c`, so its one-sided PSD is c^2 / 2 per bin width (w1 - w0) / k.
fn broadband(t: &[f64], c: f64, w0: f64, w1: f64, k: usize, rng: &mut Normal) -> Vec<f64> {
    let comps: Vec<(f64, f64)> = (0..k)
        .map(|j| {
            let w = w0 + (j as f64 + 0.5) * (w1 - w0) / k as f64;
            (w, 2.0 * PI * rng.uniform())
        })
        .collect();
    t.iter()
        .map(|t| comps.iter().map(|(w, p)| c * (w * t + p).sin()).sum())
        .collect()
}

// White noise of variance s^2 added to a broadband motion at the tick rate: coherence
// Sxx / (Sxx + Snn) in the band, with Snn = s^2 / (pi rate) per rad/s one-sided; the average
// amplitude of a sine under noise of 1 % of its amplitude is unbiased within 0.02 %.
#[test]
fn noise_lowers_coherence_not_amplitude() {
    let mut rng = Normal(0x9E37_79B9_7F4A_7C15);
    let t = grid(60_000);
    let (c, w0, w1, k) = (0.01, 0.4, 1.2, 400);
    let x = broadband(&t, c, w0, w1, k, &mut rng);
    let sxx = c * c / 2.0 / ((w1 - w0) / k as f64);
    // Noise with Snn = Sxx: coherence 1/2 in the band.
    let s = (sxx * PI * RATE).sqrt();
    let y: Vec<f64> = x.iter().map(|v| v + s * rng.next()).collect();
    let m = Interpolant::new(t.iter().copied().zip(y).collect(), 1.0).expect("samples");
    let f = compare(AxisId::Rotary, series(&t, &x, &x), &m);
    let tr = f.transfer.expect("transfer");
    let band: Vec<&TransferPoint> = tr
        .iter()
        .filter(|p| p.omega_rad_s > w0 + 0.1 && p.omega_rad_s < w1 - 0.1)
        .collect();
    let mean_coh = band.iter().map(|p| p.coherence).sum::<f64>() / band.len() as f64;
    // The estimator's bias, about (1 - coherence)^2 / K for K segments, puts it a little above.
    assert!((mean_coh - 0.5).abs() < 0.08, "{mean_coh}");
    let mean_gain = band.iter().map(|p| p.gain).sum::<f64>() / band.len() as f64;
    assert!((mean_gain - 1.0).abs() < 0.1, "{mean_gain}");

    let (a, w) = (5f64.to_radians(), 0.8);
    let x: Vec<f64> = t.iter().map(|t| a * (w * t).sin()).collect();
    let y: Vec<f64> = x.iter().map(|v| v + 0.01 * a * rng.next()).collect();
    let m = Interpolant::new(t.iter().copied().zip(y).collect(), 1.0).expect("samples");
    let amp = compare(AxisId::Rotary, series(&t, &x, &x), &m)
        .amplitudes
        .expect("amplitudes");
    assert!(amp.error_pct().abs() < 0.02, "{amp:?}");
}

// Empty, single-sample and short series: a "too short" for each figure, no NaN, no panic.
#[test]
fn short_series_are_too_short() {
    assert!(Interpolant::new(Vec::new(), 1.0).is_none());
    assert!(Interpolant::new(vec![(0.0, 1.0)], 1.0).is_none());
    let m = Interpolant::new(vec![(0.0, 0.0), (10.0, 1.0)], 100.0).expect("two samples");
    for n in [0usize, 1, 10, MIN_TICKS - 1] {
        let t = grid(n);
        let x: Vec<f64> = t.iter().map(|t| t.sin()).collect();
        let f = compare(AxisId::Lift, series(&t, &x, &x), &m);
        assert_eq!(f.ticks, n);
        let e = f.amplitudes.expect_err("too short");
        assert!(e.to_string().starts_with("too short"), "{e}");
        assert!(f.lag.is_err() && f.transfer.is_err() && f.hysteresis.is_err());
    }
    // Long enough for the spectra but with under two waves: the amplitude says so.
    let t = grid(200);
    let x: Vec<f64> = t.iter().map(|t| (0.5 * t).sin()).collect();
    let m = Interpolant::new(t.iter().copied().zip(x.clone()).collect(), 1.0).expect("samples");
    let f = compare(AxisId::Lift, series(&t, &x, &x), &m);
    let e = f.amplitudes.expect_err("no complete wave");
    assert_eq!(e.what, "complete waves");
    assert!(
        f.lag
            .is_ok_and(|l| l.lag_s.is_finite() && l.rms_after_lag.is_finite())
    );
    // A still command has no loop.
    let still = vec![0.0; 200];
    let f = compare(AxisId::Lift, series(&t, &x, &still), &m);
    assert!(f.hysteresis.is_err());
    // A still measured DOF has no lag (not the edge of the search window) and no spectrum.
    let m = Interpolant::new(t.iter().map(|t| (*t, 0.3)).collect(), 1.0).expect("samples");
    let f = compare(AxisId::Lift, series(&t, &x, &x), &m);
    assert!(
        f.lag.is_err() && f.amplitudes.is_err() && f.transfer.is_err(),
        "{f:?}"
    );
}

// A sensor silence longer than the bridged gap leaves the longest covered stretch.
#[test]
fn a_sensor_gap_is_not_bridged() {
    let t = grid(3000);
    let x: Vec<f64> = t.iter().map(|t| (2.0 * t).sin()).collect();
    let samples: Vec<(f64, f64)> = t
        .iter()
        .zip(&x)
        .filter(|(t, _)| !(20.0..30.0).contains(*t))
        .map(|(t, v)| (*t, *v))
        .collect();
    let m = Interpolant::new(samples, 5.0 / RATE).expect("samples");
    let f = compare(AxisId::Lift, series(&t, &x, &x), &m);
    assert_eq!(f.ticks, 1500);
}

#[test]
fn welch_segments_are_enough_for_coherence() {
    assert_eq!(welch_segment(MIN_TICKS), 16);
    for n in [MIN_TICKS, 1000, 30_000, 180_000] {
        let l = welch_segment(n);
        assert!(2 * n / l > MIN_WELCH_SEGMENTS, "{n}: {l}");
    }
}

// A short run of a broadband sea (40 s of waves about 10 s long) delayed by two ticks: the
// correlation over each lag's overlap puts the peak at the delay, where dividing by n - |k|
// let a longer lag win.
#[test]
fn lag_of_a_short_broadband_run() {
    let mut rng = Normal(7);
    let t = grid(2000);
    let x = broadband(&t, 0.01, 0.4, 0.9, 30, &mut rng);
    let y: Vec<f64> = (0..x.len()).map(|i| x[i.saturating_sub(2)]).collect();
    let (lag_s, r) = signal::lag_by_correlation(&x, &y, RATE, 100);
    assert!(
        (lag_s - 2.0 / RATE).abs() < LAG_RESOLUTION_TICKS / RATE,
        "{lag_s}"
    );
    assert!(r <= 1.0 && r > 0.99, "{r}");
}

// The acceptance case off line: a broadband swing (average amplitude some 2.3 deg,
// waves of 5-16 s) seen by a 25 Hz sensor with 0.01 deg of white noise. Without backlash the
// amplitude error is under 0.05 % (unfiltered, the noise on the crests reads +0.44 %). With a
// 0.1 deg backlash the loop's width is b, and the error is the analytic -b / (2 A) (-2.16 %)
// within 15 %: the noise-floor low-pass (2.3 Hz here) rounds the backlash's corners, and riding
// waves shorter than the gap lose less than b/2 (noise-free and unfiltered it reads -2.13 %).
#[test]
fn broadband_swing_with_noise_and_backlash() {
    let mut rng = Normal(23);
    let t = grid(30_000);
    let x = broadband(&t, 0.35f64.to_radians(), 0.4, 1.2, 60, &mut rng);
    let noise = 0.01f64.to_radians();
    for b in [0.0, 0.1f64.to_radians()] {
        let y = backlash(&x, b);
        // The sensor samples every second tick (25 Hz), with noise.
        let samples: Vec<(f64, f64)> = t
            .iter()
            .zip(&y)
            .step_by(2)
            .map(|(t, v)| (*t, v + noise * rng.next()))
            .collect();
        let m = Interpolant::new(samples, 1.0).expect("samples");
        let f = compare(AxisId::Swing, series(&t, &x, &x), &m);
        let amp = f.amplitudes.expect("amplitudes");
        let e = amp.error_pct();
        let h = f.hysteresis.expect("loop");
        if b == 0.0 {
            assert!(e.abs() < 0.05, "{amp:?}");
            assert!(!h.shows(), "{h:?}");
        } else {
            let expected = -100.0 * b / (2.0 * amp.computed);
            assert!(
                (e - expected).abs() < 0.15 * expected.abs(),
                "{e} vs {expected}"
            );
            assert!(h.shows() && (h.width - b).abs() < 0.02 * b, "{h:?}");
        }
    }
}

// A campaign's two segments, read from a log: each is compared on its own ticks (the first's
// measured motion scaled by 0.99, the second's by 1.02), the unmeasured axes are left out, and
// a log without a sensor sample gives nothing.
#[test]
fn campaign_segments_from_a_log() {
    use crate::run_log::{RunLog, TickRow};
    use format::{CampaignSegmentMsg, SEGMENT_END, SEGMENT_START};
    let t0_ns = 1_000_000_000u64;
    let n = 20_000usize;
    let swing = |t: f64| 0.1 * (0.8 * t).sin();
    let mut log = RunLog {
        ticks: (0..n)
            .map(|i| {
                let t = i as f64 / RATE;
                TickRow {
                    log_ns: t0_ns + (i as u64) * 20_000_000,
                    phase: Some(Phase::Run),
                    target: Some([0.0, 0.0, swing(t), 0.0]),
                    command: Some([0.0, 0.0, swing(t), 0.0]),
                    ..TickRow::default()
                }
            })
            .collect(),
        ..RunLog::default()
    };
    assert!(fidelity(&log, RATE).is_empty());
    let seg = |label: &str, event: &str, t_s: f64| {
        let m = CampaignSegmentMsg {
            campaign: "c".into(),
            number: 1,
            label: label.into(),
            event: event.into(),
            sea_t_s: t_s,
            duration_s: 200.0,
            profile: "p".into(),
        };
        (t0_ns + (t_s * 1e9) as u64, m)
    };
    log.segments = vec![
        seg("calm", SEGMENT_START, 0.0),
        seg("calm", SEGMENT_END, 200.0),
        seg("storm", SEGMENT_START, 200.0),
        seg("storm", SEGMENT_END, 400.0),
    ];
    log.measured = (0..n)
        .map(|i| {
            let t = i as f64 / RATE;
            let g = if t < 200.0 { 0.99 } else { 1.02 };
            format::MeasuredMsg {
                arrival_unix_ns: t0_ns + (i as u64) * 20_000_000,
                arrival_t_s: t,
                observed_t_s: t,
                sensor_time_s: None,
                format: format::SensorFormat::Tss1,
                status: None,
                quantities: format::SensorQuantities::default(),
                axes: format::Axes(format::axes::PerAxis([
                    None,
                    None,
                    Some(g * swing(t)),
                    None,
                ])),
            }
        })
        .collect();
    let f = fidelity(&log, RATE);
    assert_eq!(f.len(), 2);
    for (s, (label, g)) in f.iter().zip([("calm", 0.99), ("storm", 1.02)]) {
        assert_eq!(s.span.label, label);
        assert_eq!(s.dofs.len(), 1);
        assert_eq!(s.dofs[0].axis, AxisId::Swing);
        let e = s.dofs[0]
            .amplitudes
            .as_ref()
            .expect("amplitudes")
            .error_pct();
        assert!((e - 100.0 * (g - 1.0)).abs() < 0.01, "{label}: {e}");
    }
}
