//! The virtual controller: the protocol's reference implementation, serving a serial port (the
//! slave side of `TTYPort::pair()`, or any path) in its own thread.
//!
//! It models two axes: each moves toward its target at the commanded rate, clamped to its own
//! step-rate ceiling ([`crate::protocol::AxisStatus::RATE_CLAMPED`]), and integrates whole
//! microsteps exactly (integer nanosecond arithmetic, so a rate of `ceil(d / dt)` covers `d`
//! microsteps in `dt`). Limit switches sit at the physical travel ends; an axis that reaches one
//! stops there, the status shows it, and a move further into it is refused with `ER 07`. Time
//! comes from a [`Clock`]: [`SystemClock`] for real use, [`ManualClock`] for tests that step it.
//! Faults are injected on request through [`VirtualController::inject`].
//!
//! At power-up the counter equals [`VirtualAxis::counter_start_usteps`] wherever the axis
//! physically is ([`VirtualAxis::physical_start_usteps`]); homing (`HM`) drives to the lower
//! switch and makes the counter read the switch position, so counter and physical position agree.
//!
//! Behind an axis's counter there may be a virtual plant ([`plant`], [`VirtualAxis::plant`]):
//! lost steps, backlash, compliance and friction between the steps counted and the plate. The
//! controller keeps reporting its counter, as a real open-loop one does; the true shaft and plate
//! are in the [`Snapshot`] and in [`VirtualController::plate_now`]. The limit switches then act
//! on the plate. Without a plant (the default) the plate is where the counter says, as before.

use std::io;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::Duration;

use crate::axis::{Axis, AxisConfig, AxisError, paper_platform};
use crate::protocol::{
    Assembled, AxisMove, AxisSlot, AxisStatus, Command, ErrorCode, Feedback, Identity,
    LineAssembler, MAX_LINE, PROTOCOL_VERSION, Reply, WireTravel, decode_command, encode_reply,
    peek_seq,
};

mod axis_model;
mod in_memory;
pub mod plant;

pub use crate::clock::{Clock, ManualClock, SystemClock};
use axis_model::{AxisModel, PlantRun};
pub use in_memory::{InMemoryController, InMemoryHandle};
pub use plant::{Mode, PlantAxis, PlantParams, PullOut};

/// The physical model of one axis of the virtual controller, microsteps.
#[derive(Debug, Clone, PartialEq)]
pub struct VirtualAxis {
    /// Name (for logs).
    pub name: String,
    /// Lower limit switch position (physical), `None`: no switch.
    pub switch_min_usteps: Option<i64>,
    /// Upper limit switch position (physical), `None`: no switch.
    pub switch_max_usteps: Option<i64>,
    /// The controller's own step-rate ceiling, microsteps/s.
    pub step_rate_ceiling_usteps_per_s: u32,
    /// Physical position at power-up.
    pub physical_start_usteps: i64,
    /// Counter value at power-up.
    pub counter_start_usteps: i64,
    /// The virtual plant behind the counter ([`plant`]; None: ideal, the plate is where the
    /// counter says, as it always was).
    pub plant: Option<PlantAxis>,
}

impl VirtualAxis {
    /// The model of `axis`: switches at its travel ends (none if continuous), a ceiling of twice
    /// its speed limit, powered up at neutral with the counter reading neutral.
    pub fn from_axis(axis: &Axis) -> Self {
        let neutral = axis.neutral_usteps();
        Self {
            name: axis.name().to_string(),
            switch_min_usteps: axis.travel_min_usteps(),
            switch_max_usteps: axis.travel_max_usteps(),
            step_rate_ceiling_usteps_per_s: axis.max_rate_usteps_per_s().saturating_mul(2),
            physical_start_usteps: neutral,
            counter_start_usteps: neutral,
            plant: None,
        }
    }

    /// The same with the plant `params` (in `axis`'s SI units) behind it; the ideal plant
    /// leaves it as it is.
    pub fn with_plant(mut self, params: &PlantParams, axis: &Axis) -> Self {
        self.plant = PlantAxis::new(params, axis);
        self
    }
}

/// Configuration of a virtual controller.
#[derive(Clone)]
pub struct VirtualConfig {
    /// Name reported by `ID` (1-16 of `[A-Za-z0-9._-]`).
    pub name: String,
    /// The two axes.
    pub axes: [VirtualAxis; 2],
    /// Time source.
    pub clock: Arc<dyn Clock>,
    /// How long one read of the port waits before the model is advanced anyway.
    pub poll_interval: Duration,
    /// The line's timing, kept as a real RS232 line would (None: answer at once, as a bare
    /// pseudo-terminal does).
    pub line: Option<LineTiming>,
}

/// The timing of a serial line and of the controller's answer: a reply is complete only once
/// the command's bytes, the answer latency and the reply's bytes have taken their time on the
/// line, 10 bits a byte at `baud`. On a simulated clock the wait moves the clock on, so a fast
/// run keeps the line's timing in simulated time.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LineTiming {
    /// Baud rate.
    pub baud: u32,
    /// Time from a command's last byte to the reply's first byte.
    pub answer_latency: Duration,
}

impl std::fmt::Debug for VirtualConfig {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("VirtualConfig")
            .field("name", &self.name)
            .field("axes", &self.axes)
            .finish()
    }
}

impl VirtualConfig {
    /// A controller for two axes on the real clock.
    pub fn for_axes(name: &str, a: &Axis, b: &Axis) -> Self {
        Self {
            name: name.to_string(),
            axes: [VirtualAxis::from_axis(a), VirtualAxis::from_axis(b)],
            clock: Arc::new(SystemClock::default()),
            poll_interval: Duration::from_millis(2),
            line: None,
        }
    }
}

/// A fault to inject.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fault {
    /// Do not send the next `n` replies (the commands are still executed).
    DropReplies(u32),
    /// Flip one bit in one byte of each of the next `n` replies.
    CorruptReplies(u32),
    /// Hold each of the next `count` replies for `delay` before sending it.
    DelayReplies {
        /// How many replies.
        count: u32,
        /// How long each.
        delay: Duration,
    },
    /// Read but neither execute nor answer anything until [`Fault::Resume`].
    Stall,
    /// End a stall.
    Resume,
    /// Close the port and end the thread.
    HangUp,
    /// The lower limit switches stop working (a broken wire): they never trip, so homing runs
    /// on past them until the host gives up (and a move below travel is no longer caught).
    DeadSwitches,
}

#[derive(Debug, Default)]
struct FaultState {
    drop: u32,
    corrupt: u32,
    delay: u32,
    delay_by: Duration,
    stalled: bool,
    hang_up: bool,
    dead_switches: bool,
}

/// Counters of a virtual controller.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct VirtualStats {
    /// Lines executed.
    pub commands: u64,
    /// Move-to frames accepted.
    pub moves: u64,
    /// Lines rejected (CRC, framing, syntax).
    pub bad_lines: u64,
    /// Replies sent.
    pub replies: u64,
    /// Replies dropped by injection.
    pub dropped: u64,
    /// Replies corrupted by injection.
    pub corrupted: u64,
    /// Replies delayed by injection.
    pub delayed: u64,
    /// Lines ignored during a stall.
    pub ignored_while_stalled: u64,
}

/// The state of one axis as last published by the controller thread.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct AxisSnapshot {
    /// Physical position of the step train (where the counter says the axis is, in physical
    /// coordinates), microsteps.
    pub physical_usteps: i64,
    /// The motor shaft's true position, microsteps (physical; with the step in progress):
    /// the step train less the steps lost ([`plant`]). `physical_usteps` on an ideal plant.
    pub shaft_usteps: f64,
    /// The plate's true position, microsteps (physical), at the plant's last internal step
    /// ([`plant::PLANT_STEP_NS`]; [`VirtualController::plate_now`] reads it at the clock's
    /// time). `physical_usteps` on an ideal plant.
    pub plate_usteps: f64,
    /// Steps the motor lost (issued while it slipped), signed, microsteps: counter minus
    /// shaft. The losses of opposite strokes cancel in position.
    pub lost_usteps: f64,
    /// Counter (what `P` reports), microsteps.
    pub counter_usteps: i64,
    /// Target (counter coordinates), microsteps.
    pub target_usteps: i64,
    /// Status flags.
    pub status: AxisStatus,
}

/// What the controller thread last published.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Snapshot {
    /// Both axes.
    pub axes: [AxisSnapshot; 2],
    /// Counters.
    pub stats: VirtualStats,
}

/// Errors of the virtual controller.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum VirtualError {
    /// The name is not a valid `ID` name.
    #[error("controller name `{0}` must be 1-16 of [A-Za-z0-9._-]")]
    BadName(String),
    /// Creating or configuring the pseudo-terminal failed.
    #[error("pseudo-terminal: {0}")]
    Pty(#[source] serialport::Error),
    /// The thread could not be started.
    #[error("cannot start the controller thread: {0}")]
    Spawn(#[source] io::Error),
    /// The thread panicked.
    #[error("the virtual controller thread panicked")]
    Panicked,
    /// An I/O error ended the thread.
    #[error("virtual controller I/O: {0}")]
    Io(#[source] io::Error),
    /// `sim-controller --axes` named an unknown axis.
    #[error("unknown axis `{0}`; known: level, lift, swing, rotary")]
    UnknownAxis(String),
    /// `sim-controller --axes` did not name exactly two axes.
    #[error("a controller has exactly two axes, got {0}")]
    AxisCount(usize),
    /// A built-in axis failed validation (a bug).
    #[error(transparent)]
    Axis(#[from] AxisError),
}

struct Shared {
    /// The model: the serving thread (or the in-memory host) and [`VirtualController::plate_now`]
    /// take turns; nobody holds it while a reply waits for its line time.
    model: Mutex<Model>,
    faults: Mutex<FaultState>,
    snapshot: Mutex<Snapshot>,
    stop: AtomicBool,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

/// A running virtual controller.
pub struct VirtualController {
    shared: Arc<Shared>,
    thread: Option<JoinHandle<Result<VirtualStats, VirtualError>>>,
}

impl std::fmt::Debug for VirtualController {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("VirtualController").finish_non_exhaustive()
    }
}

impl VirtualController {
    /// Serves `port` with `config` in a new thread.
    pub fn spawn<P>(port: P, config: VirtualConfig) -> Result<Self, VirtualError>
    where
        P: serialport::SerialPort + 'static,
    {
        let id = Identity::new(PROTOCOL_VERSION, 2, &config.name)
            .ok_or_else(|| VirtualError::BadName(config.name.clone()))?;
        let model = Model::new(&config, id);
        let shared = Arc::new(Shared {
            snapshot: Mutex::new(model.snapshot()),
            model: Mutex::new(model),
            faults: Mutex::new(FaultState::default()),
            stop: AtomicBool::new(false),
        });
        let thread_shared = Arc::clone(&shared);
        let thread = std::thread::Builder::new()
            .name(format!("vctl-{}", config.name))
            .spawn(move || serve(port, config, &thread_shared))
            .map_err(VirtualError::Spawn)?;
        Ok(Self {
            shared,
            thread: Some(thread),
        })
    }

    /// Creates a pty pair, serves its slave side, and returns the master side for the host.
    pub fn on_pty_pair(config: VirtualConfig) -> Result<(Self, serialport::TTYPort), VirtualError> {
        let (master, slave) = serialport::TTYPort::pair().map_err(VirtualError::Pty)?;
        Ok((Self::spawn(slave, config)?, master))
    }

    /// Creates a pty pair, serves its master side, and returns the slave side's path for a
    /// host to open by name (as it opens a real serial port), with the slave held open.
    pub fn on_pty_path(config: VirtualConfig) -> Result<(Self, PtyEndpoint), VirtualError> {
        let (master, slave) = serialport::TTYPort::pair().map_err(VirtualError::Pty)?;
        let path = serialport::SerialPort::name(&slave).ok_or_else(|| {
            VirtualError::Pty(serialport::Error::new(
                serialport::ErrorKind::NoDevice,
                "the pseudo-terminal has no path",
            ))
        })?;
        Ok((
            Self::spawn(master, config)?,
            PtyEndpoint {
                path,
                _slave: slave,
            },
        ))
    }

    /// Injects a fault.
    pub fn inject(&self, fault: Fault) {
        let mut f = lock(&self.shared.faults);
        match fault {
            Fault::DropReplies(n) => f.drop += n,
            Fault::CorruptReplies(n) => f.corrupt += n,
            Fault::DelayReplies { count, delay } => {
                f.delay += count;
                f.delay_by = delay;
            }
            Fault::Stall => f.stalled = true,
            Fault::Resume => f.stalled = false,
            Fault::HangUp => f.hang_up = true,
            Fault::DeadSwitches => f.dead_switches = true,
        }
    }

    /// The state after the last line the thread handled.
    pub fn snapshot(&self) -> Snapshot {
        *lock(&self.shared.snapshot)
    }

    /// The true plate position of both axes at the clock's time now, microsteps (physical
    /// coordinates, slot order): the model is advanced to `clock.now()` under its lock (as a
    /// poll would, so the counter's integration is unchanged) and the plant read there. Safe
    /// from any thread, e.g. a virtual sensor's.
    pub fn plate_now(&self) -> [f64; 2] {
        lock(&self.shared.model).plate_now()
    }

    /// Whether the thread has ended (hang-up, peer gone, or error).
    pub fn is_finished(&self) -> bool {
        self.thread.as_ref().is_none_or(|t| t.is_finished())
    }

    /// Stops the thread and returns its counters.
    pub fn stop(mut self) -> Result<VirtualStats, VirtualError> {
        self.shared.stop.store(true, Ordering::SeqCst);
        match self.thread.take() {
            Some(t) => t.join().map_err(|_| VirtualError::Panicked)?,
            None => Ok(self.snapshot().stats),
        }
    }
}

impl Drop for VirtualController {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// The host's side of a virtual controller's pseudo-terminal ([`VirtualController::on_pty_path`]).
#[derive(Debug)]
pub struct PtyEndpoint {
    /// The slave side's path (e.g. `/dev/pts/7`), to open as a serial port.
    pub path: String,
    /// Held open so that the pty does not hang up while no host has it open, and hosts can come
    /// and go.
    _slave: serialport::TTYPort,
}

struct Model {
    id: Identity,
    clock: Arc<dyn Clock>,
    axes: [AxisModel; 2],
    enabled: bool,
    estop: bool,
    last: Duration,
    stats: VirtualStats,
}

fn err(code: ErrorCode, axis: u8) -> Reply {
    Reply::Error { code, axis }
}

impl Model {
    fn new(config: &VirtualConfig, id: Identity) -> Self {
        let last = config.clock.now();
        let t_ns = u64::try_from(last.as_nanos()).unwrap_or(u64::MAX);
        let axes = config.axes.clone().map(|phys| AxisModel {
            plant: (phys.plant).map(|p| PlantRun::new(p, phys.physical_start_usteps as f64, t_ns)),
            physical: phys.physical_start_usteps,
            origin: phys.physical_start_usteps - phys.counter_start_usteps,
            target: phys.counter_start_usteps,
            phys,
            configured: None,
            rate: 0,
            rate_clamped: false,
            accum: 0,
            homing: None,
            homed: false,
            dead_min: false,
        });
        Self {
            id,
            clock: Arc::clone(&config.clock),
            axes,
            enabled: false,
            estop: false,
            last,
            stats: VirtualStats::default(),
        }
    }

    fn update(&mut self, now: Duration) {
        let ns = |d: Duration| u64::try_from(d.as_nanos()).unwrap_or(u64::MAX);
        let (t0, t1) = (ns(self.last), ns(now.max(self.last)));
        self.last = now.max(self.last);
        let running = self.enabled && !self.estop;
        for a in &mut self.axes {
            a.advance(t0, t1, running);
        }
    }

    /// [`VirtualController::plate_now`]: advanced to the clock's time, then read.
    fn plate_now(&mut self) -> [f64; 2] {
        self.update(self.clock.now());
        [self.axes[0].plate_now(), self.axes[1].plate_now()]
    }

    fn feedback(&self) -> Feedback {
        let pos = |a: &AxisModel| {
            let c = a.counter();
            i32::try_from(c).unwrap_or(if c < 0 { i32::MIN } else { i32::MAX })
        };
        Feedback {
            positions_usteps: [pos(&self.axes[0]), pos(&self.axes[1])],
            status: [
                self.axes[0].status(self.enabled, self.estop),
                self.axes[1].status(self.enabled, self.estop),
            ],
        }
    }

    fn snapshot(&self) -> Snapshot {
        let ax = |a: &AxisModel| {
            let (shaft, plate, lost) = a.true_state();
            AxisSnapshot {
                physical_usteps: a.physical,
                shaft_usteps: shaft,
                plate_usteps: plate,
                lost_usteps: lost,
                counter_usteps: a.counter(),
                target_usteps: a.target,
                status: a.status(self.enabled, self.estop),
            }
        };
        Snapshot {
            axes: [ax(&self.axes[0]), ax(&self.axes[1])],
            stats: self.stats,
        }
    }

    fn ready(&self) -> Option<Reply> {
        if self.estop {
            Some(err(ErrorCode::EmergencyStop, 0))
        } else if !self.enabled {
            Some(err(ErrorCode::Disabled, 0))
        } else {
            None
        }
    }

    fn execute(&mut self, cmd: Command) -> Reply {
        self.stats.commands += 1;
        match cmd {
            Command::Identify => Reply::Identity(self.id),
            Command::ConfigureAxis {
                axis,
                travel,
                max_rate_usteps_per_s,
            } => {
                let a = &mut self.axes[axis.index()];
                a.configured = Some((travel, max_rate_usteps_per_s));
                a.halt();
                Reply::Ok
            }
            Command::MoveTo(moves) => self.move_to(moves),
            Command::Query => Reply::Position(self.feedback()),
            Command::Stop => {
                for a in &mut self.axes {
                    a.halt();
                }
                Reply::Ok
            }
            Command::EmergencyStop => {
                self.estop = true;
                self.enabled = false;
                for a in &mut self.axes {
                    a.halt();
                }
                Reply::Ok
            }
            Command::Enable(on) => {
                if on {
                    self.estop = false;
                }
                self.enabled = on;
                for a in &mut self.axes {
                    a.halt();
                }
                Reply::Ok
            }
            Command::Home {
                axis,
                rate_usteps_per_s,
            } => self.home(axis, rate_usteps_per_s),
        }
    }

    /// `MV`: every axis checked before either moves.
    fn move_to(&mut self, moves: [AxisMove; 2]) -> Reply {
        let fb = self.feedback();
        if let Some(e) = self.ready() {
            return e;
        }
        for (i, (a, m)) in self.axes.iter().zip(moves).enumerate() {
            let n = i as u8 + 1;
            let Some((travel, max_rate)) = a.configured else {
                return err(ErrorCode::NotConfigured, n);
            };
            if a.homing.is_some() {
                return err(ErrorCode::Busy, n);
            }
            let t = i64::from(m.target_usteps);
            let outside = match travel {
                WireTravel::Limited {
                    min_usteps,
                    max_usteps,
                } => t < i64::from(min_usteps) || t > i64::from(max_usteps),
                WireTravel::Continuous => false,
            };
            if outside {
                return err(ErrorCode::OutOfTravel, n);
            }
            if m.rate_usteps_per_s > max_rate {
                return err(ErrorCode::Rate, n);
            }
            if (a.at_max() && t > a.counter()) || (a.at_min() && t < a.counter()) {
                return err(ErrorCode::Limit, n);
            }
        }
        for (a, m) in self.axes.iter_mut().zip(moves) {
            let ceiling = a.phys.step_rate_ceiling_usteps_per_s;
            let t = i64::from(m.target_usteps);
            // A step generator keeps its phase across frames: the fraction of a step
            // in progress carries over unless the direction reverses. Dropping it on
            // every new target loses up to a microstep whenever a frame arrives a
            // little early, and that loss ratchets into a growing lag.
            let old_dir = (a.target - a.counter()).signum();
            let new_dir = (t - a.counter()).signum();
            if old_dir != new_dir {
                a.accum = 0;
            }
            a.target = t;
            a.rate = m.rate_usteps_per_s.min(ceiling);
            a.rate_clamped = m.rate_usteps_per_s > ceiling;
            a.frame(new_dir as f64 * f64::from(a.rate), false);
        }
        self.stats.moves += 1;
        Reply::Position(fb)
    }

    /// `HM`: drive `axis` toward its lower switch at `rate_usteps_per_s`.
    fn home(&mut self, axis: AxisSlot, rate_usteps_per_s: u32) -> Reply {
        if let Some(e) = self.ready() {
            return e;
        }
        let n = axis.number();
        let a = &mut self.axes[axis.index()];
        let Some((_, max_rate)) = a.configured else {
            return err(ErrorCode::NotConfigured, n);
        };
        if a.phys.switch_min_usteps.is_none() {
            return err(ErrorCode::Axis, n);
        }
        if rate_usteps_per_s == 0 || rate_usteps_per_s > max_rate {
            return err(ErrorCode::Rate, n);
        }
        a.accum = 0;
        let rate = rate_usteps_per_s.min(a.phys.step_rate_ceiling_usteps_per_s);
        a.homing = Some(rate);
        a.frame(-f64::from(rate), true);
        Reply::Ok
    }
}

fn serve<P: serialport::SerialPort>(
    mut port: P,
    config: VirtualConfig,
    shared: &Shared,
) -> Result<VirtualStats, VirtualError> {
    port.set_timeout(config.poll_interval)
        .map_err(|e| VirtualError::Io(e.into()))?;
    let mut asm = LineAssembler::new();
    let mut buf = [0u8; 256];
    let mut out = [0u8; MAX_LINE];
    // When the current line's first byte arrived, and its bytes so far (line timing).
    let mut line_start: Option<Duration> = None;
    let mut line_bytes = 0usize;
    loop {
        if shared.stop.load(Ordering::SeqCst) || lock(&shared.faults).hang_up {
            break;
        }
        let n = match port.read(&mut buf) {
            Ok(0) => break,
            Ok(n) => n,
            Err(e)
                if matches!(
                    e.kind(),
                    io::ErrorKind::TimedOut
                        | io::ErrorKind::WouldBlock
                        | io::ErrorKind::Interrupted
                ) =>
            {
                let mut model = lock(&shared.model);
                model.update(config.clock.now());
                *lock(&shared.snapshot) = model.snapshot();
                continue;
            }
            // The host side closed (hang-up / EIO): nothing more to serve.
            Err(_) => break,
        };
        let read_at = config.clock.now();
        for &b in &buf[..n] {
            line_start.get_or_insert(read_at);
            line_bytes += 1;
            let reply = match asm.push(b) {
                Assembled::Pending => continue,
                Assembled::Dropped(_) => {
                    // Garbage between lines: counted, not answered (there is no line to answer).
                    lock(&shared.model).stats.bad_lines += 1;
                    (line_start, line_bytes) = (None, 0);
                    continue;
                }
                Assembled::Line(line) => match answer_line(line, &config, shared) {
                    Some(reply) => reply,
                    None => {
                        (line_start, line_bytes) = (None, 0);
                        continue;
                    }
                },
            };
            publish(shared);
            let Ok(len) = encode_reply(reply.0, &reply.1, &mut out) else {
                continue;
            };
            let started = line_start.take().unwrap_or(read_at);
            let command_bytes = std::mem::take(&mut line_bytes);
            if !send_reply(
                &mut port,
                &config,
                shared,
                &mut out[..len],
                started,
                command_bytes,
            ) {
                return Ok(lock(&shared.model).stats);
            }
        }
    }
    publish(shared);
    Ok(lock(&shared.model).stats)
}

/// Publishes the model's snapshot.
fn publish(shared: &Shared) {
    let model = lock(&shared.model);
    *lock(&shared.snapshot) = model.snapshot();
}

/// One complete line from the host, executed: its sequence number and reply, or None when the
/// controller is stalled ([`Fault::Stall`]: the line is ignored).
fn answer_line(
    line: &[u8],
    config: &VirtualConfig,
    shared: &Shared,
) -> Option<(Option<u8>, Reply)> {
    let mut model = lock(&shared.model);
    if lock(&shared.faults).stalled {
        model.stats.ignored_while_stalled += 1;
        return None;
    }
    if lock(&shared.faults).dead_switches {
        for a in &mut model.axes {
            a.dead_min = true;
        }
    }
    Some(match decode_command(line) {
        Ok((seq, cmd)) => {
            model.update(config.clock.now());
            (Some(seq), model.execute(cmd))
        }
        Err(e) => {
            model.stats.bad_lines += 1;
            (peek_seq(line), err(e.wire_code(), 0))
        }
    })
}

/// Sends the encoded reply `out` to the command line that started at `started` and had
/// `command_bytes` bytes: paced by the line timing, with the injected faults applied. False
/// when the host is gone (the write failed).
fn send_reply<P: serialport::SerialPort>(
    port: &mut P,
    config: &VirtualConfig,
    shared: &Shared,
    out: &mut [u8],
    started: Duration,
    command_bytes: usize,
) -> bool {
    if let Some(t) = config.line {
        let due = started
            + crate::bandwidth::wire_time(t.baud, command_bytes)
            + t.answer_latency
            + crate::bandwidth::wire_time(t.baud, out.len());
        config.clock.sleep_until(due);
    }
    let (drop, corrupt, delay) = {
        let mut f = lock(&shared.faults);
        let take = |n: &mut u32| {
            let t = *n > 0;
            if t {
                *n -= 1;
            }
            t
        };
        (
            take(&mut f.drop),
            take(&mut f.corrupt),
            take(&mut f.delay).then_some(f.delay_by),
        )
    };
    if drop {
        lock(&shared.model).stats.dropped += 1;
        return true;
    }
    if corrupt {
        // A printable byte with bit 0 flipped stays printable and never becomes a line
        // end or a start byte, so the line arrives whole and fails its CRC.
        out[out.len() / 2] ^= 0x01;
        lock(&shared.model).stats.corrupted += 1;
    }
    if let Some(d) = delay {
        lock(&shared.model).stats.delayed += 1;
        std::thread::sleep(d);
    }
    if port.write_all(out).is_err() {
        publish(shared);
        return false;
    }
    lock(&shared.model).stats.replies += 1;
    publish(shared);
    true
}

/// The library side of `platformd sim-controller [--axes level,lift]`: builds a virtual
/// controller for the two named axes of [`paper_platform`] (default `level,lift` when `axes` is
/// empty), creates a pseudo-terminal pair, calls `ready` with the path a host should open (the
/// slave side, e.g. `/dev/pts/7`), and serves on the real clock until `stop` is set. The
/// simulated axes power up at neutral with the counter reading neutral, so a host can stream at
/// once (after `CF` and `EN 1`). Returns the controller's counters.
pub fn serve_sim_controller(
    axes: &[&str],
    line: Option<LineTiming>,
    stop: &AtomicBool,
    ready: impl FnOnce(&str),
) -> Result<VirtualStats, VirtualError> {
    serve_sim_controller_with_plant(axes, line, |_| PlantParams::default(), stop, ready)
}

/// As [`serve_sim_controller`], with the virtual plant `plant(name)` (SI units of the named
/// axis) behind each of the two axes (`sim-controller --plant FILE`).
pub fn serve_sim_controller_with_plant(
    axes: &[&str],
    line: Option<LineTiming>,
    plant: impl Fn(&str) -> PlantParams,
    stop: &AtomicBool,
    ready: impl FnOnce(&str),
) -> Result<VirtualStats, VirtualError> {
    let names: Vec<&str> = if axes.is_empty() {
        vec!["level", "lift"]
    } else {
        axes.to_vec()
    };
    if names.len() != 2 {
        return Err(VirtualError::AxisCount(names.len()));
    }
    let platform = paper_platform();
    let find = |n: &str| -> Result<&AxisConfig, VirtualError> {
        platform
            .iter()
            .find(|a| a.name == n)
            .ok_or_else(|| VirtualError::UnknownAxis(n.to_string()))
    };
    let a = find(names[0])?.validate()?;
    let b = find(names[1])?.validate()?;
    let mut config = VirtualConfig::for_axes(&format!("sim-{}-{}", names[0], names[1]), &a, &b);
    config.axes = [
        VirtualAxis::from_axis(&a).with_plant(&plant(names[0]), &a),
        VirtualAxis::from_axis(&b).with_plant(&plant(names[1]), &b),
    ];
    config.line = line;
    let (ctl, pty) = VirtualController::on_pty_path(config)?;
    ready(&pty.path);
    while !stop.load(Ordering::SeqCst) && !ctl.is_finished() {
        std::thread::sleep(Duration::from_millis(20));
    }
    let stats = ctl.stop();
    drop(pty);
    stats
}
