//! The virtual sensor of a simulation: a thread on the run's injected clock that, every
//! 1/`rate_hz`, observes the true plate (a caller's closure: the plant's true position of each
//! axis, m or rad, at the clock's current time), maps it back through the inverse of the mount
//! to the sensor's quantities, adds seeded Gaussian noise and a bias, quantises, delays it by
//! the latency, encodes it in the chosen format and writes it to a pseudo-terminal (whose slave
//! path the input opens as a serial port) or sends it over UDP (one datagram per sample).
//!
//! # Simulated time
//!
//! On a simulated clock (`ManualClock`, `--fast`) nothing sleeps on the clock: the thread polls
//! it, and observes and emits whatever has come due since its last pass. The caller keeps it in
//! lockstep with [`wait_caught_up`] after moving the clock: it wakes the sensor, waits (up to a
//! wall-time patience) until the sensor has handled the clock's time, and then until the input
//! has seen every sample the sensor emitted. [`VirtualSensor::emitted`],
//! [`VirtualSensor::emitted_through_s`] and [`SensorInput::records`] are the counts behind it.
//!
//! # Records
//!
//! Quantities no axis maps read 0 (plus noise). TSS1: sway and heave accelerations 0, status
//! `F`. PASHR: the UTC time of the observation (the run's start plus the clock's time), the
//! accuracies the noise's sigma (within 0..=9.999 deg), aiding 1 and IMU 1. WitMotion: per
//! sample an acceleration packet (1 g up, 25.00 °C), an angular-rate packet (the angles'
//! difference over the last period), then the angle packet (yaw in -180..180 deg). A value
//! the format cannot carry is clamped to its range (a real sensor saturates).

use super::config::{SensorConfig, SensorSim};
use super::input::{SensorError, SensorInput};
use super::mount::{Mount, wrap_pi};
use super::tss1::{Tss1, Tss1Status};
use super::witmotion::{self, Packet};
use crate::feed::Gaussian;
use crate::nmea::{self, SentenceBuf, UtcTime};
use format::SensorFormat;
use format::axes::PerAxis;
use std::collections::VecDeque;
use std::fmt;
use std::io::Write as _;
use std::net::{SocketAddr, UdpSocket};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Condvar, Mutex, PoisonError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};
use stepper::clock::SharedClock;

/// The true plate: each axis's position (m or rad) at the clock's current time.
pub type PlateFn = Arc<dyn Fn() -> PerAxis<f64> + Send + Sync>;

/// Longest record of one sample, bytes (PASHR's 74; WitMotion's three packets 33).
const MAX_RECORD: usize = 80;

/// How often a thread on a simulated clock looks at it unasked (wall time).
const SIM_POLL: Duration = Duration::from_millis(2);
/// Longest wall-time sleep on a real clock (so that a stop is seen quickly).
const REAL_POLL_MAX: Duration = Duration::from_millis(50);

/// The host's side of the virtual sensor's pseudo-terminal ([`VirtualSensor::on_pty`]).
pub struct PtyEndpoint {
    /// The slave side's path (e.g. `/dev/pts/7`), to open as the sensor's serial port.
    pub path: String,
    /// Held open so that the pty does not hang up while no input has it open.
    _slave: serialport::TTYPort,
}

impl fmt::Debug for PtyEndpoint {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "PtyEndpoint({})", self.path)
    }
}

/// What the virtual sensor did so far.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct VirtualSensorStats {
    /// Observations of the plate.
    pub observed: u64,
    /// Samples written or sent.
    pub emitted: u64,
    /// Samples whose write or send failed (the line full, nobody listening).
    pub failed: u64,
    /// Samples emitted that the input had not decoded when [`wait_caught_up`] ran out of
    /// patience (lost, or made bad by bytes injected into the line); later waits no longer
    /// wait for them.
    pub unseen: u64,
}

#[derive(Default)]
struct Shared {
    observed: AtomicU64,
    emitted: AtomicU64,
    failed: AtomicU64,
    unseen: AtomicU64,
    /// Clock time (ns) of the last emitted sample's emission, + 1 (0: none yet).
    emitted_through_ns: AtomicU64,
    /// Clock time (ns) through which everything due has been done, + 1 (0: not started).
    handled_ns: AtomicU64,
    /// Clock time (ns) when something is next due.
    next_due_ns: AtomicU64,
    stop: AtomicBool,
    wake: Mutex<bool>,
    bell: Condvar,
    inject: Mutex<Vec<u8>>,
}

impl Shared {
    fn nudge(&self) {
        *self.wake.lock().unwrap_or_else(PoisonError::into_inner) = true;
        self.bell.notify_all();
    }

    fn nap(&self, wall: Duration) {
        let g = self.wake.lock().unwrap_or_else(PoisonError::into_inner);
        let (mut g, _) = self
            .bell
            .wait_timeout_while(g, wall, |woken| !*woken)
            .unwrap_or_else(PoisonError::into_inner);
        *g = false;
    }
}

enum Sink {
    Pty(serialport::TTYPort),
    Udp(UdpSocket, SocketAddr),
}

impl Sink {
    fn send(&mut self, bytes: &[u8]) -> bool {
        match self {
            // No flush: a pty write is in the slave's queue at once (tcdrain would wait for a
            // reader).
            Sink::Pty(p) => p.write_all(bytes).is_ok(),
            Sink::Udp(s, to) => s.send_to(bytes, *to).is_ok(),
        }
    }
}

/// The running virtual sensor.
pub struct VirtualSensor {
    shared: Arc<Shared>,
    clock: SharedClock,
    thread: Option<JoinHandle<()>>,
}

impl fmt::Debug for VirtualSensor {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("VirtualSensor")
            .field("stats", &self.stats())
            .finish()
    }
}

/// What the thread needs.
struct Emitter {
    format: SensorFormat,
    mount: Mount,
    sim: SensorSim,
    start_unix_ns: u64,
    noise: Gaussian,
    /// The last sample's angles (deg) and its clock time (ns), for the rate packet.
    last_angles: Option<([f64; 3], u64)>,
}

impl VirtualSensor {
    /// The parameters of `config`'s virtual sensor: `[sensor.sim]`, or an ideal sensor at the
    /// configured rate and latency when the section is absent.
    pub fn sim_of(config: &SensorConfig) -> SensorSim {
        config.sim.unwrap_or(SensorSim {
            latency_ms: config.latency_ms,
            ..SensorSim::ideal(config.rate_hz)
        })
    }

    /// Creates a pty pair, writes the records of `config`'s format to its master side, and
    /// returns the slave side's path for the input to open (held open meanwhile). The clock's
    /// zero is Unix time `start_unix_ns` (PASHR's UTC time).
    pub fn on_pty(
        config: &SensorConfig,
        clock: SharedClock,
        start_unix_ns: u64,
        plate: PlateFn,
    ) -> Result<(VirtualSensor, PtyEndpoint), SensorError> {
        let out = |e: serialport::Error| SensorError::Output(e.to_string());
        let (mut master, slave) = serialport::TTYPort::pair().map_err(out)?;
        let path = serialport::SerialPort::name(&slave)
            .ok_or_else(|| SensorError::Output("the pseudo-terminal has no path".into()))?;
        // A write to a line nobody drains fails after this instead of blocking the thread.
        serialport::SerialPort::set_timeout(&mut master, Duration::from_millis(20)).map_err(out)?;
        let s = VirtualSensor::spawn(config, clock, start_unix_ns, plate, Sink::Pty(master))?;
        Ok((
            s,
            PtyEndpoint {
                path,
                _slave: slave,
            },
        ))
    }

    /// As [`VirtualSensor::on_pty`], sending each sample's record as one UDP datagram to `to`
    /// (the input's address).
    pub fn on_udp(
        config: &SensorConfig,
        clock: SharedClock,
        start_unix_ns: u64,
        plate: PlateFn,
        to: SocketAddr,
    ) -> Result<VirtualSensor, SensorError> {
        let any: SocketAddr = if to.is_ipv4() {
            ([0, 0, 0, 0], 0).into()
        } else {
            (std::net::Ipv6Addr::UNSPECIFIED, 0).into()
        };
        let s = UdpSocket::bind(any).map_err(|e| SensorError::Output(e.to_string()))?;
        VirtualSensor::spawn(config, clock, start_unix_ns, plate, Sink::Udp(s, to))
    }

    fn spawn(
        config: &SensorConfig,
        clock: SharedClock,
        start_unix_ns: u64,
        plate: PlateFn,
        sink: Sink,
    ) -> Result<VirtualSensor, SensorError> {
        let sim = VirtualSensor::sim_of(config);
        let emitter = Emitter {
            format: config.format,
            mount: config.mount,
            sim,
            start_unix_ns,
            noise: Gaussian::new(sim.seed),
            last_angles: None,
        };
        let shared = Arc::new(Shared::default());
        let (s, c) = (shared.clone(), clock.clone());
        let thread = std::thread::Builder::new()
            .name("vsensor".into())
            .spawn(move || run(emitter, &c, &plate, sink, &s))
            .map_err(SensorError::Thread)?;
        Ok(VirtualSensor {
            shared,
            clock,
            thread: Some(thread),
        })
    }

    /// Samples emitted so far.
    pub fn emitted(&self) -> u64 {
        self.shared.emitted.load(Ordering::SeqCst)
    }

    /// The clock time through which samples have been emitted, s (the last one's emission).
    pub fn emitted_through_s(&self) -> Option<f64> {
        let n = self.shared.emitted_through_ns.load(Ordering::SeqCst);
        (n > 0).then(|| (n - 1) as f64 / 1e9)
    }

    /// The counters so far.
    pub fn stats(&self) -> VirtualSensorStats {
        let g = |a: &AtomicU64| a.load(Ordering::SeqCst);
        VirtualSensorStats {
            observed: g(&self.shared.observed),
            emitted: g(&self.shared.emitted),
            failed: g(&self.shared.failed),
            unseen: g(&self.shared.unseen),
        }
    }

    /// Writes `bytes` into the stream just before the next sample's record (a fault of the
    /// line, for tests: for the line formats end them with `\r\n` to make them a line).
    pub fn inject(&self, bytes: &[u8]) {
        self.shared
            .inject
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .extend_from_slice(bytes);
    }

    /// Wakes the thread to look at the clock now (a simulated clock has moved).
    pub fn nudge(&self) {
        self.shared.nudge();
    }

    /// Whether the thread has handled everything due by the clock's time `now_ns`.
    fn handled(&self, now_ns: u64) -> bool {
        self.shared.handled_ns.load(Ordering::SeqCst) > now_ns
            || self.shared.next_due_ns.load(Ordering::SeqCst) > now_ns
                && self.shared.handled_ns.load(Ordering::SeqCst) > 0
    }

    /// Stops the thread and returns its counters.
    pub fn stop(mut self) -> VirtualSensorStats {
        self.shutdown();
        self.stats()
    }

    fn shutdown(&mut self) {
        self.shared.stop.store(true, Ordering::SeqCst);
        self.shared.nudge();
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for VirtualSensor {
    fn drop(&mut self) {
        self.shutdown();
    }
}

fn ns(d: Duration) -> u64 {
    u64::try_from(d.as_nanos()).unwrap_or(u64::MAX)
}

/// Waits, at most `patience` of wall time, until the virtual sensor has observed and emitted
/// everything due by the clock's current time and `input` has decoded every sample it emitted.
/// True when caught up. Cheap when nothing is due: a few atomic reads. False when the patience
/// ran out: the samples the input has not decoded by then are taken as lost
/// ([`VirtualSensorStats::unseen`]), so that one lost sample does not make every later call
/// wait its whole patience.
pub fn wait_caught_up(sensor: &VirtualSensor, input: &SensorInput, patience: Duration) -> bool {
    let now_ns = ns(sensor.clock.now());
    let begun = Instant::now();
    let mut spins = 0u32;
    let mut wait = |done: &dyn Fn() -> bool| {
        while !done() {
            if begun.elapsed() > patience {
                return false;
            }
            spins += 1;
            if spins < 64 {
                std::thread::yield_now();
            } else {
                std::thread::sleep(Duration::from_micros(50));
            }
        }
        true
    };
    if !sensor.handled(now_ns) {
        sensor.nudge();
        if !wait(&|| sensor.handled(now_ns)) {
            return false;
        }
    }
    let emitted = sensor.emitted();
    let unseen = &sensor.shared.unseen;
    let seen = || input.records() + unseen.load(Ordering::SeqCst) >= emitted;
    if wait(&seen) {
        return true;
    }
    unseen.fetch_max(emitted.saturating_sub(input.records()), Ordering::SeqCst);
    false
}

fn run(mut e: Emitter, clock: &SharedClock, plate: &PlateFn, mut sink: Sink, s: &Shared) {
    let period_ns = (1e9 / e.sim.rate_hz).round().max(1.0) as u64;
    let latency_ns = (e.sim.latency_ms * 1e6).round() as u64;
    // The first observation at the clock's time when the sensor starts.
    let mut next_obs = ns(clock.now());
    let mut line: VecDeque<(u64, [u8; MAX_RECORD], usize)> = VecDeque::with_capacity(64);
    while !s.stop.load(Ordering::SeqCst) {
        let now = ns(clock.now());
        if next_obs <= now {
            // The plate is read now. A pass that comes late (a simulated clock moved past one
            // or more slots at once) observes once, of now, and skips the slots it missed:
            // several samples of one instant would only repeat it.
            let p = plate();
            let mut rec = [0u8; MAX_RECORD];
            let n = e.record(&p, now, &mut rec);
            s.observed.fetch_add(1, Ordering::SeqCst);
            line.push_back((now.saturating_add(latency_ns), rec, n));
            next_obs = next_obs.saturating_add(period_ns * ((now - next_obs) / period_ns + 1));
        }
        while line.front().is_some_and(|f| f.0 <= now) {
            let Some((at, rec, n)) = line.pop_front() else {
                break;
            };
            let injected =
                std::mem::take(&mut *s.inject.lock().unwrap_or_else(PoisonError::into_inner));
            if !injected.is_empty() {
                sink.send(&injected);
            }
            if n > 0 && sink.send(&rec[..n]) {
                s.emitted_through_ns.store(at + 1, Ordering::SeqCst);
                s.emitted.fetch_add(1, Ordering::SeqCst);
            } else {
                s.failed.fetch_add(1, Ordering::SeqCst);
            }
        }
        let due = line.front().map_or(next_obs, |f| f.0.min(next_obs));
        s.next_due_ns.store(due, Ordering::SeqCst);
        s.handled_ns.store(now + 1, Ordering::SeqCst);
        if clock.is_simulated() {
            s.nap(SIM_POLL);
        } else {
            s.nap(Duration::from_nanos(due.saturating_sub(ns(clock.now()))).min(REAL_POLL_MAX));
        }
    }
}

fn quantise(v: f64, quantum: f64) -> f64 {
    if quantum > 0.0 {
        (v / quantum).round() * quantum
    } else {
        v
    }
}

impl Emitter {
    /// One sample's angles (deg) and heave (m): the plate through the inverse mount, plus noise,
    /// bias and quantum. The draws are always four per sample (roll, pitch, heading, heave), so
    /// the noise of a given seed is the same whatever the format.
    fn observe(&mut self, plate: &PerAxis<f64>) -> ([f64; 3], f64) {
        let q = self.mount.to_quantities(plate);
        let sim = self.sim;
        let angle = |v: Option<f64>, e: &mut Gaussian| {
            let deg = v.unwrap_or(0.0).to_degrees() + sim.noise_deg * e.next() + sim.bias_deg;
            quantise(deg, sim.quantum_deg)
        };
        let roll = angle(q.roll_rad, &mut self.noise);
        let pitch = angle(q.pitch_rad, &mut self.noise);
        let heading = angle(q.heading_rad, &mut self.noise);
        let mm = q.heave_m.unwrap_or(0.0) * 1e3 + sim.noise_mm * self.noise.next() + sim.bias_mm;
        ([roll, pitch, heading], quantise(mm, sim.quantum_mm) / 1e3)
    }

    /// Encodes one observation into `out`; returns its length (0: it cannot be encoded).
    fn record(&mut self, plate: &PerAxis<f64>, now_ns: u64, out: &mut [u8; MAX_RECORD]) -> usize {
        let ([roll, pitch, heading], heave_m) = self.observe(plate);
        match self.format {
            SensorFormat::Tss1 => {
                let c = |v: f64| v.clamp(-99.99, 99.99);
                let t = Tss1::from_si(
                    0.0,
                    0.0,
                    c(heave_m),
                    Tss1Status::FullyAided,
                    c(roll),
                    c(pitch),
                );
                match t {
                    Ok(t) => {
                        out[..super::tss1::RECORD_LEN].copy_from_slice(&t.encode());
                        super::tss1::RECORD_LEN
                    }
                    Err(_) => 0,
                }
            }
            SensorFormat::Pashr => self.pashr(roll, pitch, heading, heave_m, now_ns, out),
            SensorFormat::Witmotion => self.witmotion(roll, pitch, heading, now_ns, out),
        }
    }

    fn pashr(
        &self,
        roll: f64,
        pitch: f64,
        heading: f64,
        heave_m: f64,
        now_ns: u64,
        out: &mut [u8; MAX_RECORD],
    ) -> usize {
        let acc = self.sim.noise_deg.clamp(0.0, 9.999);
        let p = nmea::Pashr {
            time: UtcTime::from_unix_ns(self.start_unix_ns.saturating_add(now_ns)),
            heading_deg: heading,
            roll_deg: roll.clamp(-90.0, 90.0),
            pitch_deg: pitch.clamp(-90.0, 90.0),
            heave_m: heave_m.clamp(-99.0, 99.0),
            roll_accuracy_deg: acc,
            pitch_accuracy_deg: acc,
            heading_accuracy_deg: acc,
            aiding: nmea::aiding::GNSS,
            imu: nmea::imu::OK,
        };
        let mut buf = SentenceBuf::new();
        match p.write_to(&mut buf) {
            Ok(b) => {
                out[..b.len()].copy_from_slice(b);
                b.len()
            }
            Err(_) => 0,
        }
    }

    /// Acceleration (1 g up), angular rate (the angles' change since the last sample over the
    /// time between them) and angle packets.
    fn witmotion(
        &mut self,
        roll: f64,
        pitch: f64,
        heading: f64,
        now_ns: u64,
        out: &mut [u8; MAX_RECORD],
    ) -> usize {
        // In -180..180 (not -180..=180: +180 deg is beyond the int16's 32767).
        let yaw = (heading + 180.0).rem_euclid(360.0) - 180.0;
        let angles = [roll, pitch, yaw];
        let rate = match self.last_angles {
            Some((l, at_ns)) if now_ns > at_ns => {
                let dt_s = (now_ns - at_ns) as f64 / 1e9;
                [0, 1, 2].map(|i| wrap_pi((angles[i] - l[i]).to_radians()).to_degrees() / dt_s)
            }
            _ => [0.0; 3],
        };
        self.last_angles = Some((angles, now_ns));
        let raw = |v: [f64; 3], fs: f64, fourth: i16| {
            let r = v.map(|x| witmotion::to_raw(x, fs));
            [r[0], r[1], r[2], fourth]
        };
        let up = [0.0, 0.0, witmotion::G_MPS2];
        let packets = [
            (
                witmotion::TYPE_ACCEL,
                raw(up, witmotion::ACCEL_FULL_SCALE_MPS2, 2500),
            ),
            (
                witmotion::TYPE_RATE,
                raw(rate, witmotion::RATE_FULL_SCALE_DEG_S, 2500),
            ),
            (
                witmotion::TYPE_ANGLE,
                raw(angles, witmotion::ANGLE_FULL_SCALE_DEG, 0),
            ),
        ];
        for (k, (kind, values)) in packets.into_iter().enumerate() {
            let at = k * witmotion::PACKET_LEN;
            out[at..at + witmotion::PACKET_LEN].copy_from_slice(&Packet { kind, values }.encode());
        }
        3 * witmotion::PACKET_LEN
    }
}
