//! The motion sensor end to end (issue 23): the virtual sensor observing a known sine plate and
//! writing TSS1, PASHR or WitMotion on a pseudo-terminal or over loopback UDP, and the input
//! reading it as real hardware: samples at the rate, values within the noise and quantisation
//! of the sine, on a `ManualClock` in lockstep (deterministic) and on the real clock; bad bytes
//! in the stream counted without stopping it; a silent sensor reported.

use crate::util::pty_lock;
use format::axes::{AxisId, PerAxis};
use format::{MeasuredMsg, SensorFormat};
use rig::sensor::{PlateFn, SensorConfig, SensorEvent, SensorInput, VirtualSensor, wait_caught_up};
use std::f64::consts::TAU;
use std::path::Path;
use std::sync::Arc;
use std::time::Duration;
use stepper::clock::{Clock, ManualClock, SharedClock, SystemClock};

/// The paper platform's neutral positions: level mid-travel 0.2 m, lift mid-travel 0.0375 m,
/// swing and rotary 0.
const NEUTRAL: PerAxis<f64> = PerAxis([0.2, 0.0375, 0.0, 0.0]);
/// How long a lockstep wait may take in wall time before the test calls the chain stuck (a
/// liveness bound, not a timing check).
const PATIENCE: Duration = Duration::from_secs(30);
/// Unix time of the clock's zero (any fixed instant).
const START_UNIX_NS: u64 = 1_766_000_000_000_000_000;

/// The sine plate: swing 4 deg at 0.5 Hz, lift 10 mm at 0.2 Hz about mid-travel, and the rotary
/// turning steadily at 36 deg/s (a turn in 10 s, through north), all at the clock's time.
fn sine(t_s: f64) -> PerAxis<f64> {
    PerAxis([
        0.2,
        0.0375 + 0.010 * (TAU * 0.2 * t_s).sin(),
        4f64.to_radians() * (TAU * 0.5 * t_s).sin(),
        36f64.to_radians() * t_s,
    ])
}

fn plate_on(clock: SharedClock) -> PlateFn {
    Arc::new(move || sine(clock.now().as_secs_f64()))
}

fn config(text: &str) -> SensorConfig {
    SensorConfig::from_toml(Path::new("platform.toml"), text, NEUTRAL)
        .expect("valid")
        .expect("[sensor]")
}

fn samples(events: &[SensorEvent]) -> Vec<&MeasuredMsg> {
    events
        .iter()
        .filter_map(|e| match e {
            SensorEvent::Sample(m) => Some(m),
            _ => None,
        })
        .collect()
}

/// Moves the clock in `step`s to `until_s`, keeping sensor and input in lockstep, and returns
/// every event.
fn lockstep(
    clock: &ManualClock,
    sensor: &VirtualSensor,
    input: &SensorInput,
    step: Duration,
    until_s: f64,
) -> Vec<SensorEvent> {
    let mut events = Vec::new();
    assert!(wait_caught_up(sensor, input, PATIENCE), "caught up at 0");
    while clock.now().as_secs_f64() < until_s - 1e-9 {
        clock.advance(step);
        assert!(
            wait_caught_up(sensor, input, PATIENCE),
            "caught up at {:?}",
            clock.now()
        );
        events.extend(input.drain());
    }
    events
}

/// Each sample's measured axis against the sine at its observation time: the largest error.
fn worst(samples: &[&MeasuredMsg], axis: AxisId) -> f64 {
    samples
        .iter()
        .map(|m| (m.positions()[axis].expect("measured") - sine(m.observed_t_s)[axis]).abs())
        .fold(0.0, f64::max)
}

// TSS1 on a pty, simulated time: 10 s at 20 Hz in 5 ms ticks is 201 samples (t = 0 to 10 s)
// 0.05 s apart, with 0.01 deg of noise (5 sigma = 0.05 deg) and TSS1's 0.01 deg quantum
// (half of it is the rounding) on swing; heave has no noise, so lift is within TSS1's 1 cm
// rounding (0.005 m); TSS1 has no heading, so the rotary is unmeasured.
#[test]
fn tss1_on_a_pty_in_lockstep() {
    let clock = ManualClock::new();
    let shared: SharedClock = Arc::new(clock.clone());
    let text =
        "[sensor]\nport = \"PTY\"\nformat = \"tss1\"\n[sensor.sim]\nnoise_deg = 0.01\nseed = 3\n";
    let (sensor, pty) = {
        let _lock = pty_lock();
        VirtualSensor::on_pty(
            &config(text),
            shared.clone(),
            START_UNIX_NS,
            plate_on(shared.clone()),
        )
        .expect("virtual sensor")
    };
    let cfg = config(&text.replace("PTY", &pty.path));
    let input = SensorInput::start(&cfg, shared.clone(), START_UNIX_NS).expect("input");
    let events = lockstep(&clock, &sensor, &input, Duration::from_millis(5), 10.0);
    let s = samples(&events);
    assert_eq!(s.len(), 201, "{:?}", input.stats());
    for (k, m) in s.iter().enumerate() {
        assert!(
            (m.observed_t_s - 0.05 * k as f64).abs() < 1e-9,
            "{k}: {}",
            m.observed_t_s
        );
        assert_eq!(m.format, SensorFormat::Tss1);
        assert_eq!(m.status.as_deref(), Some("F"));
        assert_eq!(
            m.arrival_unix_ns,
            START_UNIX_NS + (m.arrival_t_s * 1e9).round() as u64
        );
        assert_eq!(m.positions()[AxisId::Rotary], None);
        assert_eq!(m.positions()[AxisId::Level], None);
    }
    let swing = worst(&s, AxisId::Swing).to_degrees();
    assert!(
        swing < 0.05 + 0.005 && swing > 0.005,
        "swing within noise: {swing} deg"
    );
    let lift = worst(&s, AxisId::Lift);
    assert!(lift <= 0.005 + 1e-12, "lift within 1 cm rounding: {lift} m");
    let stats = input.stop();
    assert_eq!(
        (stats.records, stats.bad_records, stats.silences),
        (201, 0, 0)
    );
    assert_eq!(sensor.stop().emitted, 201);
}

// WitMotion over UDP, simulated time, 20 ms of latency: a sample observed at t arrives at
// t + 0.02 and the input dates it back by the configured latency, so values match the sine at
// observed_t_s; yaw carries the rotary through whole turns (unwrapped, within the angle's
// quantum of 180/32768 deg) and roll the swing; WitMotion has no heave.
#[test]
fn witmotion_over_udp_with_latency() {
    let clock = ManualClock::new();
    let shared: SharedClock = Arc::new(clock.clone());
    let text =
        "[sensor]\nudp = \"127.0.0.1:0\"\nformat = \"witmotion\"\nrate_hz = 50\nlatency_ms = 20\n";
    let cfg = config(text);
    let input = SensorInput::start(&cfg, shared.clone(), START_UNIX_NS).expect("input");
    let to = input.local_addr().expect("bound");
    let sensor = VirtualSensor::on_udp(
        &cfg,
        shared.clone(),
        START_UNIX_NS,
        plate_on(shared.clone()),
        to,
    )
    .expect("virtual sensor");
    let events = lockstep(&clock, &sensor, &input, Duration::from_millis(2), 25.0);
    let s = samples(&events);
    // Observations at 0, 0.02, ..., 24.98 s arrive by 25 s: 1250 of them.
    assert_eq!(s.len(), 1250, "{:?}", input.stats());
    assert!((s[0].arrival_t_s - 0.02).abs() < 1e-9);
    assert!(s[0].observed_t_s.abs() < 1e-9);
    let quantum_deg = 180.0 / 32768.0;
    let rotary = worst(&s, AxisId::Rotary).to_degrees();
    assert!(rotary <= quantum_deg / 2.0 + 1e-9, "rotary: {rotary} deg");
    let last = s.last().expect("samples").positions()[AxisId::Rotary].expect("rotary");
    assert!(
        last.to_degrees() > 2.4 * 360.0,
        "continuous through whole turns: {last}"
    );
    let swing = worst(&s, AxisId::Swing).to_degrees();
    assert!(swing <= quantum_deg / 2.0 + 1e-9, "swing: {swing} deg");
    assert!(s.iter().all(|m| m.positions()[AxisId::Lift].is_none()));
    let q = s[10].quantities;
    assert_eq!(q.accel_mps2[2], Some(9.8), "1 g up");
    assert!(q.rate_rad_s[2].is_some());
    drop(sensor);
}

// PASHR over UDP on the real clock for 2 s at 20 Hz: every sample emitted arrives, at most one
// per period (a late thread skips a slot rather than bunching samples), in order on the
// sensor's own UTC time stamps, and each value is the sine somewhere in the 0.2 s
// before its arrival (PASHR's 0.01 deg and 1 cm rounding aside): the thread read the plate,
// then wrote, then the input stamped it.
#[test]
fn pashr_over_udp_on_the_real_clock() {
    let clock: SharedClock = Arc::new(SystemClock::start());
    let text = "[sensor]\nudp = \"127.0.0.1:0\"\nformat = \"pashr\"\nrate_hz = 20\n";
    let cfg = config(text);
    let input = SensorInput::start(&cfg, clock.clone(), START_UNIX_NS).expect("input");
    let to = input.local_addr().expect("bound");
    let sensor = VirtualSensor::on_udp(
        &cfg,
        clock.clone(),
        START_UNIX_NS,
        plate_on(clock.clone()),
        to,
    )
    .expect("virtual sensor");
    let mut events = Vec::new();
    while clock.now() < Duration::from_secs(2) {
        std::thread::sleep(Duration::from_millis(20));
        events.extend(input.drain());
    }
    let emitted = sensor.stop().emitted;
    std::thread::sleep(Duration::from_millis(100));
    events.extend(input.drain());
    let s = samples(&events);
    assert!(
        emitted >= 20 && s.len() as u64 == emitted,
        "{} of {emitted}",
        s.len()
    );
    for w in s.windows(2) {
        let dt = w[1].sensor_time_s.expect("time") - w[0].sensor_time_s.expect("time");
        assert!(dt > 0.0, "in order: {dt}");
    }
    for m in &s {
        let deg = 0.005f64.to_radians() + 1e-12;
        for (axis, tol) in [
            (AxisId::Swing, deg),
            (AxisId::Rotary, deg),
            (AxisId::Lift, 0.005 + 1e-12),
        ] {
            let v = m.positions()[axis].expect("measured");
            // In steps of 20 us: the rotary turns 0.0007 deg in one, well inside the rounding.
            let near = (0..=10_000).any(|k| {
                let t = m.observed_t_s - k as f64 * 20e-6;
                (sine(t)[axis] - v).abs() <= tol
            });
            assert!(near, "{axis} {v} at {}", m.observed_t_s);
        }
    }
}

// Bad bytes injected into the pty stream between records, and a garbage datagram: each is a
// bad record with its bytes, the first ones are handed over as events, and the stream goes on.
#[test]
fn bad_bytes_are_counted_and_do_not_stop_the_stream() {
    let clock = ManualClock::new();
    let shared: SharedClock = Arc::new(clock.clone());
    let text = "[sensor]\nport = \"PTY\"\nformat = \"witmotion\"\n";
    let (sensor, pty) = {
        let _lock = pty_lock();
        VirtualSensor::on_pty(
            &config(text),
            shared.clone(),
            START_UNIX_NS,
            plate_on(shared.clone()),
        )
        .expect("virtual sensor")
    };
    let input = SensorInput::start(
        &config(&text.replace("PTY", &pty.path)),
        shared.clone(),
        START_UNIX_NS,
    )
    .expect("input");
    let mut events = lockstep(&clock, &sensor, &input, Duration::from_millis(10), 1.0);
    for k in 0..8u8 {
        sensor.inject(&[0xAA, k, 0x55, 0x00]);
        events.extend(lockstep(
            &clock,
            &sensor,
            &input,
            Duration::from_millis(10),
            1.0 + 0.1 * f64::from(k + 1),
        ));
    }
    events.extend(lockstep(
        &clock,
        &sensor,
        &input,
        Duration::from_millis(10),
        3.0,
    ));
    let stats = input.stop();
    assert_eq!(stats.bad_records, 8, "{stats:?}");
    assert_eq!(
        stats.records, 31,
        "10 Hz for 3 s, every sample through: {stats:?}"
    );
    let bad: Vec<String> = events
        .iter()
        .filter_map(|e| match e {
            SensorEvent::Bad { record, .. } => Some(record.hex()),
            _ => None,
        })
        .collect();
    assert_eq!(
        bad,
        [
            "AA 00 55 00",
            "AA 01 55 00",
            "AA 02 55 00",
            "AA 03 55 00",
            "AA 04 55 00"
        ]
    );

    let text = "[sensor]\nudp = \"127.0.0.1:0\"\nformat = \"tss1\"\n";
    let cfg = config(text);
    let input = SensorInput::start(&cfg, shared.clone(), START_UNIX_NS).expect("input");
    let to = input.local_addr().expect("bound");
    let sensor = VirtualSensor::on_udp(
        &cfg,
        shared.clone(),
        START_UNIX_NS,
        plate_on(shared.clone()),
        to,
    )
    .expect("virtual sensor");
    let before = lockstep(&clock, &sensor, &input, Duration::from_millis(10), 4.0);
    let tx = std::net::UdpSocket::bind("127.0.0.1:0").expect("socket");
    tx.send_to(b":00FFCA -0003X-0325  0319\r\n", to)
        .expect("send");
    let after = lockstep(&clock, &sensor, &input, Duration::from_millis(10), 5.0);
    let stats = input.stop();
    assert_eq!(stats.bad_records, 1, "{stats:?}");
    assert_eq!(
        samples(&before).len() + samples(&after).len(),
        41,
        "20 Hz from 3 s to 5 s"
    );
}

// A sensor that never speaks is reported silent once the bound has passed on the run's clock;
// one that stops is reported silent from its last record.
#[test]
fn a_silent_sensor_is_reported() {
    let clock = ManualClock::new();
    let shared: SharedClock = Arc::new(clock.clone());
    let text = "[sensor]\nudp = \"127.0.0.1:0\"\nformat = \"pashr\"\nsilent_ms = 500\nsilent_is_fault = true\n";
    let cfg = config(text);
    assert!(cfg.silent_is_fault);
    let input = SensorInput::start(&cfg, shared.clone(), START_UNIX_NS).expect("input");
    clock.advance(Duration::from_millis(400));
    std::thread::sleep(Duration::from_millis(100));
    assert_eq!(input.drain().count(), 0, "within the bound");
    clock.advance(Duration::from_millis(200));
    match input.next_timeout(PATIENCE) {
        Some(SensorEvent::Silent {
            since_unix_ns,
            at_unix_ns,
        }) => {
            assert_eq!(
                (since_unix_ns, at_unix_ns),
                (START_UNIX_NS, START_UNIX_NS + 500_000_000)
            );
        }
        other => panic!("expected a silence, got {other:?}"),
    }
    let to = input.local_addr().expect("bound");
    let sensor = VirtualSensor::on_udp(
        &cfg,
        shared.clone(),
        START_UNIX_NS,
        plate_on(shared.clone()),
        to,
    )
    .expect("virtual sensor");
    let events = lockstep(&clock, &sensor, &input, Duration::from_millis(10), 1.6);
    assert_eq!(samples(&events).len(), 21, "20 Hz from 0.6 s to 1.6 s");
    sensor.stop();
    let last = input.last_arrival_unix_ns().expect("arrived");
    assert_eq!(last, START_UNIX_NS + 1_600_000_000);
    clock.advance(Duration::from_millis(600));
    match input.next_timeout(PATIENCE) {
        Some(SensorEvent::Silent {
            since_unix_ns,
            at_unix_ns,
        }) => {
            assert_eq!((since_unix_ns, at_unix_ns), (last, last + 500_000_000));
        }
        other => panic!("expected a silence, got {other:?}"),
    }
    assert_eq!(input.stop().silences, 2);
}

// Bytes that run into a record (no line end) make it bad: the sample is lost, the lockstep
// wait gives up once after its patience and counts it unseen, and the waits after it do not
// wait for it again.
#[test]
fn a_lost_sample_costs_one_patience() {
    let clock = ManualClock::new();
    let shared: SharedClock = Arc::new(clock.clone());
    let text = "[sensor]\nport = \"PTY\"\nformat = \"tss1\"\n";
    let (sensor, pty) = {
        let _lock = pty_lock();
        VirtualSensor::on_pty(
            &config(text),
            shared.clone(),
            START_UNIX_NS,
            plate_on(shared.clone()),
        )
        .expect("virtual sensor")
    };
    let input = SensorInput::start(
        &config(&text.replace("PTY", &pty.path)),
        shared.clone(),
        START_UNIX_NS,
    )
    .expect("input");
    lockstep(&clock, &sensor, &input, Duration::from_millis(10), 0.5);
    sensor.inject(b"junk");
    clock.advance(Duration::from_millis(50));
    assert!(
        !wait_caught_up(&sensor, &input, Duration::from_millis(300)),
        "the record after the junk is bad"
    );
    lockstep(&clock, &sensor, &input, Duration::from_millis(10), 1.0);
    let stats = sensor.stop();
    assert_eq!((stats.emitted, stats.unseen), (21, 1), "{stats:?}");
    let input = input.stop();
    assert_eq!((input.records, input.bad_records), (20, 1), "{input:?}");
}

// The lockstep's cost, for docs/PERFORMANCE.md (not a check: it prints): ten minutes of sea
// time in 256 Hz ticks with a 20 Hz TSS1 sensor on a pty, against the same ticks alone.
// `cargo test --release --test tests sensor::lockstep_cost -- --ignored --nocapture`
#[test]
#[ignore]
fn lockstep_cost() {
    let clock = ManualClock::new();
    let shared: SharedClock = Arc::new(clock.clone());
    let text = "[sensor]\nport = \"PTY\"\nformat = \"tss1\"\n";
    let (sensor, pty) = {
        let _lock = pty_lock();
        VirtualSensor::on_pty(
            &config(text),
            shared.clone(),
            START_UNIX_NS,
            plate_on(shared.clone()),
        )
        .expect("virtual sensor")
    };
    let input = SensorInput::start(
        &config(&text.replace("PTY", &pty.path)),
        shared.clone(),
        START_UNIX_NS,
    )
    .expect("input");
    let ticks = 600 * 256;
    let step = Duration::from_nanos(1_000_000_000 / 256);
    let begun = std::time::Instant::now();
    let mut n = 0usize;
    for _ in 0..ticks {
        clock.advance(step);
        assert!(wait_caught_up(&sensor, &input, PATIENCE));
        n += input.drain().count();
    }
    let wall = begun.elapsed();
    println!(
        "{ticks} ticks, {n} samples: {:.2} s wall for 600 s of sea time ({:.1} us per tick, {:.0} us per sample)",
        wall.as_secs_f64(),
        wall.as_secs_f64() * 1e6 / f64::from(ticks),
        wall.as_secs_f64() * 1e6 / n as f64
    );
}

/// The swing values of a PASHR virtual sensor with 0.05 deg of noise and `seed`, over UDP in
/// lockstep for 2 s.
fn noisy_run(seed: u64) -> Vec<f64> {
    let clock = ManualClock::new();
    let shared: SharedClock = Arc::new(clock.clone());
    let cfg = config(&format!(
        "[sensor]\nudp = \"127.0.0.1:0\"\nformat = \"pashr\"\n[sensor.sim]\nnoise_deg = 0.05\nseed = {seed}\n"
    ));
    let input = SensorInput::start(&cfg, shared.clone(), START_UNIX_NS).expect("input");
    let to = input.local_addr().expect("bound");
    let sensor = VirtualSensor::on_udp(
        &cfg,
        shared.clone(),
        START_UNIX_NS,
        plate_on(shared.clone()),
        to,
    )
    .expect("virtual sensor");
    let events = lockstep(&clock, &sensor, &input, Duration::from_millis(10), 2.0);
    samples(&events)
        .iter()
        .map(|m| m.positions()[AxisId::Swing].expect("swing"))
        .collect()
}

// The noise is seeded: the same seed gives the same samples, bit for bit; another seed others.
#[test]
fn the_noise_is_deterministic() {
    let a = noisy_run(11);
    assert_eq!(a.len(), 41);
    assert_eq!(a, noisy_run(11));
    assert_ne!(a, noisy_run(12));
}
