//! The daemon run: lifecycle and the fixed-rate tick loop.
//!
//! # States
//!
//! `load` (profile, config) -> `plan` (components, scale, limit and bandwidth checks) ->
//! `connect` (open ports, identify, configure, enable) -> `move-to-start` (point-to-point to
//! neutral) -> `ramp-in` -> `run` -> `ramp-out` -> `park` (point-to-point to neutral) -> `stop`
//! (stop the axes, close the log). A stop request (SIGTERM, SIGINT, `--duration-s` reached) in
//! any motion state leads to ramp-out and park; a second request stops the axes at once. A fault
//! in any state stops all axes at once (emergency stop) and closes the log with the fault event.
//!
//! # Exit statuses
//!
//! | status | meaning |
//! |---|---|
//! | 0 | done: parked at neutral, axes stopped, log complete |
//! | 1 | an unexpected error (the message says what) |
//! | 2 | bad input: profile, config or command line (nothing started, no log) |
//! | 3 | controller fault: link, device error, limit switch or disconnect (axes stopped, log complete) |
//! | 4 | log fault: the log could not be written (axes parked or stopped) |
//! | 5 | stopped at once by a second signal (axes stopped where they were, log complete) |
//!
//! # Tick
//!
//! Each tick has an absolute deadline (start + n period, never `sleep(period)`). After waking,
//! the loop measures the wake-up jitter; if one or more whole periods have passed, those ticks
//! are skipped (ros2_control's policy), counted and logged, and the model jumps to the current
//! tick. Then: model (wave) -> kinematics -> ramp -> planner per axis -> one move-to frame per
//! controller, whose ack carries the feedback positions. The tick does not allocate in steady
//! state and never touches the disk: its record goes to the logger's bounded queue.

use crate::clock::{Clock, RealClock, SimClock};
use crate::config::Config;
use crate::input::InputError;
use crate::log::{Level, LogSender, Logger, Phase, RunInfo, TickRecord};
use crate::notify::Notifier;
use crate::profile::Profile;
use crate::run_plan::RunPlan;
use crate::stats::{ErrorStats, Histogram};
use anyhow::Context;
use std::f64::consts::PI;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::Duration;
use stepper::axis::Axis;
use stepper::controller::{Controller, ControllerError, LinkConfig};
use stepper::planner::{Planner, PlannerOutput, PointToPoint};
use stepper::protocol::{AxisMove, AxisSlot, AxisStatus};
use stepper::transport::SerialTransport;
use stepper::virtual_controller::{ManualClock, VirtualConfig, VirtualController};
use wave::TickEvaluator;

/// Exit status: done.
pub const EXIT_DONE: u8 = 0;
/// Exit status: a controller fault stopped the run.
pub const EXIT_CONTROLLER_FAULT: u8 = 3;
/// Exit status: the log could not be written.
pub const EXIT_LOG_FAULT: u8 = 4;
/// Exit status: a second stop request stopped the axes at once.
pub const EXIT_STOPPED_AT_ONCE: u8 = 5;

/// Why [`Runner::connect`] could not start a run.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ConnectError {
    /// A controller could not be opened, identified, configured or enabled.
    #[error("cannot connect to {which}: {error}")]
    Controller {
        /// `controller A` or `controller B`.
        which: &'static str,
        /// What went wrong.
        error: ControllerError,
    },
    /// The platform config describes axes that cannot be planned at its tick.
    #[error("the platform config cannot be driven: {0}")]
    Config(String),
}

/// Reply timeout on simulated time (`--fast`), where only a lost reply should time out.
pub const SIMULATED_REPLY_TIMEOUT: Duration = Duration::from_millis(500);

/// What `platformd --profile P ...` was asked to do.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Sea-state profile.
    pub profile: PathBuf,
    /// Platform config (None: built in).
    pub config: Option<PathBuf>,
    /// Run against built-in virtual controllers on pseudo-terminals.
    pub simulate: bool,
    /// Ticks back to back on simulated time (with `simulate` only).
    pub fast: bool,
    /// Sea time after which the motion ramps out, s (None: until stopped).
    pub duration_s: Option<f64>,
    /// Log directory (overrides the config).
    pub log_dir: Option<PathBuf>,
    /// Faults to inject into the virtual controllers (with `simulate` only).
    pub inject: Vec<Injection>,
}

/// A fault injected into a virtual controller at a given run time (`--inject-fault`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Injection {
    /// Run time (since the start, simulated under `--fast`) at which it is injected.
    pub at: Duration,
    /// 0 = controller A, 1 = controller B.
    pub controller: usize,
    /// The fault.
    pub fault: stepper::virtual_controller::Fault,
}

impl Injection {
    /// Parses `CONTROLLER:KIND@SECONDS`: controller `a` or `b`; kind `stall`, `hang-up`,
    /// `drop` (the next 5 replies), `corrupt` (the next 5 replies) or `delay` (the next 5
    /// replies by a tick and a half, as a fraction of a 50 Hz tick: 30 ms).
    pub fn parse(s: &str) -> Result<Injection, String> {
        use stepper::virtual_controller::Fault;
        let bad = || {
            format!(
                "--inject-fault {s}: expected CONTROLLER:KIND@SECONDS with CONTROLLER a or b, KIND stall, hang-up, drop, corrupt or delay"
            )
        };
        let (who, rest) = s.split_once(':').ok_or_else(bad)?;
        let (kind, at) = rest.split_once('@').ok_or_else(bad)?;
        let controller = match who {
            "a" => 0,
            "b" => 1,
            _ => return Err(bad()),
        };
        let fault = match kind {
            "stall" => Fault::Stall,
            "hang-up" => Fault::HangUp,
            "drop" => Fault::DropReplies(5),
            "corrupt" => Fault::CorruptReplies(5),
            "delay" => Fault::DelayReplies {
                count: 5,
                delay: Duration::from_millis(30),
            },
            _ => return Err(bad()),
        };
        let secs: f64 = at.parse().map_err(|_| bad())?;
        if !(secs.is_finite() && secs >= 0.0) {
            return Err(bad());
        }
        Ok(Injection {
            at: Duration::from_secs_f64(secs),
            controller,
            fault,
        })
    }
}

/// Stop requests and hang-ups, counted by the signal thread (or a test).
#[derive(Debug, Default)]
pub struct StopFlags {
    /// SIGTERM and SIGINT received.
    pub stop_requests: AtomicU32,
    /// SIGHUP received.
    pub hangups: AtomicU32,
}

impl StopFlags {
    /// Installs a thread that counts SIGTERM, SIGINT and SIGHUP into a new set of flags.
    pub fn install() -> anyhow::Result<Arc<StopFlags>> {
        use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
        let flags = Arc::new(StopFlags::default());
        let mut signals = signal_hook::iterator::Signals::new([SIGTERM, SIGINT, SIGHUP])
            .context("cannot install signal handlers")?;
        let f = flags.clone();
        std::thread::Builder::new()
            .name("platformd-signals".into())
            .spawn(move || {
                for s in signals.forever() {
                    if s == SIGHUP {
                        f.hangups.fetch_add(1, Ordering::SeqCst);
                    } else {
                        f.stop_requests.fetch_add(1, Ordering::SeqCst);
                    }
                }
            })?;
        Ok(flags)
    }
}

/// Per-axis summary of a run.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct AxisSummary {
    /// Target minus command, m or rad.
    pub target_minus_command: ErrorStats,
    /// Previous tick's command minus the feedback with this tick's ack, m or rad.
    pub command_minus_feedback: ErrorStats,
    /// Ticks on which a planner limit shaped the command.
    pub limiting_ticks: u64,
    /// Separate runs of limiting ticks.
    pub limiting_events: u64,
}

/// The run's summary (printed and logged at the end).
#[derive(Debug, Clone)]
pub struct Summary {
    /// Sea time reached, s.
    pub sea_time_s: f64,
    /// Ticks executed.
    pub ticks: u64,
    /// Ticks skipped because their deadline had passed.
    pub missed_ticks: u64,
    /// Wake-up jitter histogram.
    pub jitter: Histogram,
    /// Compute time histogram.
    pub compute: Histogram,
    /// Level, lift, swing, rotary.
    pub axes: [AxisSummary; 4],
    /// Log records lost to a full queue.
    pub log_dropped: u64,
    /// Retransmissions on the two links.
    pub retransmits: u64,
    /// The log file.
    pub log_path: Option<PathBuf>,
    /// How the run ended.
    pub ending: String,
}

impl Summary {
    /// The summary as text, one item a line.
    pub fn to_text(&self) -> String {
        use std::fmt::Write;
        let us = |ns: u64| ns as f64 / 1000.0;
        let mut s = String::new();
        let _ = writeln!(s, "run ended: {}", self.ending);
        let _ = writeln!(
            s,
            "sea time {:.2} s, {} ticks, {} missed, {} log records lost, {} retransmits",
            self.sea_time_s, self.ticks, self.missed_ticks, self.log_dropped, self.retransmits
        );
        let _ = writeln!(
            s,
            "wake-up jitter p50 {:.1} us, p99 {:.1} us, max {:.1} us; compute p50 {:.1} us, p99 {:.1} us, max {:.1} us",
            us(self.jitter.quantile_ns(0.5)),
            us(self.jitter.quantile_ns(0.99)),
            us(self.jitter.max_ns()),
            us(self.compute.quantile_ns(0.5)),
            us(self.compute.quantile_ns(0.99)),
            us(self.compute.max_ns())
        );
        for (name, a) in crate::log::AXIS_NAMES.iter().zip(&self.axes) {
            let (k, u) = if *name == "level" || *name == "lift" {
                (1e3, "mm")
            } else {
                (180.0 / PI, "deg")
            };
            let _ = writeln!(
                s,
                "{name:<6} target-command rms {:.4} {u} peak {:.4} {u}; command-feedback rms {:.4} {u} peak {:.4} {u}; limiting {} ticks in {} events",
                a.target_minus_command.rms() * k,
                a.target_minus_command.peak() * k,
                a.command_minus_feedback.rms() * k,
                a.command_minus_feedback.peak() * k,
                a.limiting_ticks,
                a.limiting_events
            );
        }
        if let Some(p) = &self.log_path {
            let _ = writeln!(s, "log {}", p.display());
        }
        s
    }
}

/// The result of a run.
#[derive(Debug)]
pub struct Outcome {
    /// Exit status (see the module docs).
    pub exit: u8,
    /// What happened.
    pub summary: Summary,
}

/// A clock for `--fast`: simulated time for the loop, and the virtual controllers' clock moved
/// along with it so they integrate motion on the same timeline.
#[derive(Debug, Clone, Default)]
pub struct FastClock {
    sim: SimClock,
    controllers: ManualClock,
}

impl FastClock {
    /// The clock the virtual controllers should be given.
    pub fn controller_clock(&self) -> ManualClock {
        self.controllers.clone()
    }
}

impl Clock for FastClock {
    fn now(&self) -> Duration {
        self.sim.now()
    }

    fn is_simulated(&self) -> bool {
        true
    }

    fn sleep_until(&mut self, deadline: Duration) {
        let before = self.sim.now();
        self.sim.sleep_until(deadline);
        self.controllers.advance(self.sim.now() - before);
    }
}

/// Virtual controllers serving pty pairs for `--simulate`; the daemon opens their paths.
#[derive(Debug)]
pub struct Simulation {
    /// The two controllers (A: level + lift, B: swing + rotary).
    pub controllers: Vec<Arc<VirtualController>>,
    /// Paths a host opens.
    pub paths: [String; 2],
    // The slave ends stay open so the ptys do not hang up between opens.
    _slaves: Vec<serialport::TTYPort>,
}

impl Simulation {
    /// Starts virtual controllers for `axes` (validated) on `clock`.
    pub fn start(axes: &[Axis; 4], clock: Option<ManualClock>) -> anyhow::Result<Simulation> {
        let mut controllers = Vec::new();
        let mut paths = Vec::new();
        let mut slaves = Vec::new();
        for (name, (a, b)) in [
            ("sim-a", (&axes[0], &axes[1])),
            ("sim-b", (&axes[2], &axes[3])),
        ] {
            let mut cfg = VirtualConfig::for_axes(name, a, b);
            if let Some(c) = &clock {
                cfg.clock = Arc::new(c.clone());
            }
            let (master, slave) =
                serialport::TTYPort::pair().context("cannot create a pseudo-terminal pair")?;
            let path =
                serialport::SerialPort::name(&slave).context("the pseudo-terminal has no path")?;
            controllers.push(Arc::new(
                VirtualController::spawn(master, cfg)
                    .context("cannot start a virtual controller")?,
            ));
            paths.push(path);
            slaves.push(slave);
        }
        let paths = [paths[0].clone(), paths[1].clone()];
        Ok(Simulation {
            controllers,
            paths,
            _slaves: slaves,
        })
    }
}

/// Motion envelope r(u) = (1 - cos(pi u)) / 2 on u in [0, 1], with dr/du.
fn envelope(u: f64) -> (f64, f64) {
    let u = u.clamp(0.0, 1.0);
    (0.5 * (1.0 - (PI * u).cos()), 0.5 * PI * (PI * u).sin())
}

struct AxisState {
    axis: Axis,
    planner: Planner,
    p2p: Option<PointToPoint>,
    last: PlannerOutput,
    feedback_usteps: i64,
    status: u8,
    summary: AxisSummary,
    limiting: bool,
}

/// One link to a controller and the axes it drives.
type Link = Controller<SerialTransport>;

/// A run in progress, generic over its clock.
pub struct Runner<C: Clock> {
    plan: RunPlan,
    clock: C,
    period: Duration,
    ramp_s: f64,
    duration_s: Option<f64>,
    eval: TickEvaluator,
    axes: [AxisState; 4],
    links: [Link; 2],
    log: LogSender,
    notifier: Notifier,
    flags: Arc<StopFlags>,
    phase: Phase,
    /// Tick at which sea time 0 (ramp-in) began.
    motion_start_tick: u64,
    /// Ramp-out: (sea time it began, envelope parameter u then).
    ramp_out: Option<(f64, f64)>,
    u: f64,
    stop_seen: u32,
    hup_seen: u32,
    last_dropped_reported: u64,
    next_watchdog: Duration,
    jitter: Histogram,
    compute: Histogram,
    ticks: u64,
    missed: u64,
    sea_t_s: f64,
    record: TickRecord,
    next_tick: u64,
    hook: Option<TickHook>,
}

/// Called at the start of every tick with its deadline (simulated fault injection).
pub type TickHook = Box<dyn FnMut(Duration) + Send>;

/// Why the loop stopped early.
#[derive(Debug)]
pub enum Abort {
    /// A controller or kinematics fault, described.
    Fault(String),
    /// The logger failed.
    LogFault,
    /// A second stop request.
    AtOnce,
}

fn axis_move(out: &PlannerOutput) -> AxisMove {
    AxisMove {
        target_usteps: out
            .position_usteps
            .clamp(i64::from(i32::MIN), i64::from(i32::MAX)) as i32,
        rate_usteps_per_s: out.step_rate_usteps_per_s,
    }
}

impl<C: Clock> Runner<C> {
    /// Connects to both controllers at `paths`, identifies and configures them, and prepares
    /// the move to the start pose. Errors are controller faults.
    pub fn connect(
        plan: RunPlan,
        config: &Config,
        paths: [&str; 2],
        clock: C,
        log: LogSender,
        flags: Arc<StopFlags>,
        duration_s: Option<f64>,
    ) -> Result<Runner<C>, ConnectError> {
        let period = config.period();
        let mut link_cfg = LinkConfig::for_tick(period, config.retries, config.fault_after);
        if clock.is_simulated() {
            // Simulated time: a reply that is slow in wall time (a loaded machine) is not late.
            link_cfg.reply_timeout = SIMULATED_REPLY_TIMEOUT;
        }
        let axes = config
            .platform
            .axes
            .iter()
            .map(|a| {
                a.validate()
                    .map_err(|e| ConnectError::Config(format!("axes.{}: {e}", a.name)))
            })
            .collect::<Result<Vec<Axis>, _>>()?;
        let mut planners = Vec::new();
        for a in &axes {
            let p = Planner::new(a, period, a.neutral_usteps())
                .map_err(|e| ConnectError::Config(format!("axis {}: {e}", a.name())))?;
            planners.push(p);
        }
        let mut links = Vec::new();
        let mut positions = [0i64; 4];
        for (i, name) in ["controller A", "controller B"].into_iter().enumerate() {
            let t = SerialTransport::open(paths[i], config.controllers[i].baud).map_err(|e| {
                ConnectError::Controller {
                    which: name,
                    error: ControllerError::Transport(e),
                }
            })?;
            let mut c = Controller::new(t, link_cfg);
            c.identify()
                .map_err(|error| ConnectError::Controller { which: name, error })?;
            for slot in AxisSlot::BOTH {
                c.configure_from(slot, &axes[2 * i + slot.index()])
                    .map_err(|error| ConnectError::Controller { which: name, error })?;
            }
            c.enable(true)
                .map_err(|error| ConnectError::Controller { which: name, error })?;
            let fb = c
                .query()
                .map_err(|error| ConnectError::Controller { which: name, error })?;
            positions[2 * i] = i64::from(fb.positions_usteps[0]);
            positions[2 * i + 1] = i64::from(fb.positions_usteps[1]);
            links.push(c);
        }
        let mk = |i: usize| -> AxisState {
            let axis = axes[i].clone();
            let start = positions[i];
            // Same axis and tick as checked above; only the start differs.
            let mut planner = planners[i].clone();
            planner.reset(start);
            let p2p = PointToPoint::new(&axis, period, start, axis.neutral_usteps()).ok();
            AxisState {
                last: PlannerOutput {
                    position_usteps: start,
                    usteps_this_tick: 0,
                    step_rate_usteps_per_s: 0,
                    on_target: true,
                    limits: Default::default(),
                },
                axis,
                planner,
                p2p,
                feedback_usteps: start,
                status: 0,
                summary: AxisSummary::default(),
                limiting: false,
            }
        };
        let axes_state = [mk(0), mk(1), mk(2), mk(3)];
        let [a, b]: [Link; 2] = links.try_into().unwrap_or_else(|_| unreachable!());
        let eval = TickEvaluator::new(
            &plan.components,
            0.0,
            period.as_secs_f64(),
            wave::eval::DEFAULT_REANCHOR_TICKS,
        );
        Ok(Runner {
            plan,
            clock,
            period,
            ramp_s: config.ramp_s,
            duration_s,
            eval,
            axes: axes_state,
            links: [a, b],
            log,
            notifier: Notifier::from_env(),
            flags,
            phase: Phase::MoveToStart,
            motion_start_tick: 0,
            ramp_out: None,
            u: 0.0,
            stop_seen: 0,
            hup_seen: 0,
            last_dropped_reported: 0,
            next_watchdog: Duration::ZERO,
            jitter: Histogram::new(20_000, 1_000),
            compute: Histogram::new(20_000, 1_000),
            ticks: 0,
            missed: 0,
            sea_t_s: 0.0,
            record: TickRecord::default(),
            next_tick: 0,
            hook: None,
        })
    }

    /// Sets a function called at the start of every tick with its deadline.
    pub fn set_hook(&mut self, hook: TickHook) {
        self.hook = Some(hook);
    }

    fn event(&self, deadline: Duration, level: Level, message: String) {
        self.log.event(deadline.as_nanos() as u64, level, message);
    }

    /// Runs the loop to its end (parked, stopped at once, or faulted) and stops the axes.
    pub fn run(mut self) -> (u8, Summary) {
        let start_status = format!(
            "moving to the start pose, profile {}",
            self.plan.profile.name
        );
        self.notifier.status(&start_status);
        let result = loop {
            match self.step() {
                Ok(true) => {}
                Ok(false) => break Ok(()),
                Err(a) => break Err(a),
            }
        };
        self.finish(result)
    }

    /// One iteration of the loop: wait for the next deadline (skipping and counting ticks
    /// whose deadline has passed), run the tick, hand its record to the logger, ping the
    /// watchdog. Ok(false) once parked. Does not allocate in steady state.
    pub fn step(&mut self) -> Result<bool, Abort> {
        let n = self.next_tick;
        let mut deadline = self.deadline_of(n);
        self.clock.sleep_until(deadline);
        let mut wake = self.clock.now();
        let late = wake.saturating_sub(deadline);
        let skipped = (late.as_nanos() / self.period.as_nanos()) as u64;
        let n = n + skipped;
        if skipped > 0 {
            self.missed += skipped;
            deadline = self.deadline_of(n);
            self.event(
                deadline,
                Level::Warning,
                format!(
                    "tick overrun: {skipped} tick(s) skipped before tick {n} ({} skipped so far)",
                    self.missed
                ),
            );
            wake = self.clock.now();
        }
        let work = std::time::Instant::now();
        let jitter_ns = wake.as_nanos() as i64 - deadline.as_nanos() as i64;
        if let Some(hook) = self.hook.as_mut() {
            hook(deadline);
        }
        let more = self.tick(n, deadline, skipped)?;
        let compute_ns = work.elapsed().as_nanos() as u64;
        self.jitter.add(jitter_ns);
        self.compute.add(compute_ns as i64);
        self.record.wake_jitter_ns = jitter_ns;
        self.record.compute_ns = compute_ns;
        if !self.log.tick(&self.record) || self.log.dropped() != self.last_dropped_reported {
            let d = self.log.dropped();
            if self.log.event(
                deadline.as_nanos() as u64,
                Level::Warning,
                format!("logger queue full: {d} record(s) lost so far"),
            ) {
                self.last_dropped_reported = d;
            }
        }
        if self.log.failed() {
            return Err(Abort::LogFault);
        }
        if let Some(p) = self.notifier.watchdog_period()
            && wake >= self.next_watchdog
        {
            self.notifier.watchdog();
            self.next_watchdog = wake + p;
        }
        self.ticks += 1;
        self.next_tick = n + 1;
        Ok(more)
    }

    /// The phase the run is in.
    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// Absolute deadline of tick `n` since the start (integer nanoseconds: no drift).
    fn deadline_of(&self, n: u64) -> Duration {
        Duration::from_nanos((self.period.as_nanos() as u64).saturating_mul(n))
    }

    /// Stops the axes as the result says, logs the ending and the summary.
    fn finish(mut self, result: Result<(), Abort>) -> (u8, Summary) {
        let deadline = self.clock.now();
        let (exit, ending) = match result {
            Ok(()) => {
                self.notifier.stopping("parked at neutral, stopping");
                let r = self
                    .links
                    .iter_mut()
                    .try_for_each(|l| l.stop().and_then(|()| l.enable(false)));
                match r {
                    Ok(()) => (EXIT_DONE, "parked at neutral, axes stopped".to_owned()),
                    Err(e) => (
                        EXIT_CONTROLLER_FAULT,
                        format!("controller fault while stopping: {e}"),
                    ),
                }
            }
            Err(Abort::AtOnce) => {
                self.notifier
                    .stopping("second stop request: axes stopped at once");
                for l in &mut self.links {
                    let _ = l.stop();
                }
                (
                    EXIT_STOPPED_AT_ONCE,
                    "second stop request: axes stopped at once, not parked".to_owned(),
                )
            }
            Err(Abort::Fault(msg)) => {
                self.notifier.stopping("controller fault: emergency stop");
                for l in &mut self.links {
                    let _ = l.estop();
                }
                (
                    EXIT_CONTROLLER_FAULT,
                    format!("fault: {msg}; emergency stop sent to both controllers"),
                )
            }
            Err(Abort::LogFault) => {
                for l in &mut self.links {
                    let _ = l.stop();
                }
                (
                    EXIT_LOG_FAULT,
                    "log fault: the logger could not write; axes stopped".to_owned(),
                )
            }
        };
        let level = if exit == EXIT_DONE {
            Level::Info
        } else {
            Level::Error
        };
        let summary = Summary {
            sea_time_s: self.sea_t_s,
            ticks: self.ticks,
            missed_ticks: self.missed,
            jitter: self.jitter.clone(),
            compute: self.compute.clone(),
            axes: self.axes.each_ref().map(|a| a.summary),
            log_dropped: self.log.dropped(),
            retransmits: self.links.iter().map(|l| l.stats().retransmits).sum(),
            log_path: None,
            ending,
        };
        // The summary's first line says how the run ended; a fault makes it an error event.
        self.event(deadline, level, summary.to_text());
        (exit, summary)
    }

    /// Ramp factor and its time derivative at sea time `t` (s).
    fn ramp(&mut self, t: f64) -> (f64, f64) {
        if self.ramp_s <= 0.0 {
            return (if self.ramp_out.is_some() { 0.0 } else { 1.0 }, 0.0);
        }
        let (u, du_dt) = match self.ramp_out {
            None => (
                (t / self.ramp_s).min(1.0),
                if t < self.ramp_s {
                    1.0 / self.ramp_s
                } else {
                    0.0
                },
            ),
            Some((t0, u0)) => {
                let u = u0 - (t - t0) / self.ramp_s;
                (u.max(0.0), if u > 0.0 { -1.0 / self.ramp_s } else { 0.0 })
            }
        };
        self.u = u;
        let (r, dr_du) = envelope(u);
        (r, dr_du * du_dt)
    }

    /// One tick; Ok(false) when the run has ended (parked).
    fn tick(&mut self, n: u64, deadline: Duration, skipped: u64) -> Result<bool, Abort> {
        // Stop requests: the first ramps out (or parks), the second stops at once.
        let stops = self.flags.stop_requests.load(Ordering::SeqCst);
        if stops != self.stop_seen {
            if stops >= 2 {
                return Err(Abort::AtOnce);
            }
            self.stop_seen = stops;
            self.event(
                deadline,
                Level::Info,
                "stop requested: ramping out and parking".into(),
            );
            self.notifier
                .stopping("stop requested: ramping out and parking");
            self.begin_stop();
        }
        let hups = self.flags.hangups.load(Ordering::SeqCst);
        if hups != self.hup_seen {
            self.hup_seen = hups;
            self.event(
                deadline,
                Level::Info,
                "SIGHUP received and ignored: profile reload is not supported".into(),
            );
        }

        self.record = TickRecord {
            tick: n,
            deadline_ns: deadline.as_nanos() as u64,
            phase: self.phase,
            missed_total: self.missed,
            skipped_before: skipped,
            ..self.record
        };
        match self.phase {
            Phase::MoveToStart | Phase::Park => {
                let mut done = true;
                for a in &mut self.axes {
                    let out = match a.p2p.as_mut().and_then(|p| p.next_tick()) {
                        Some(o) => {
                            done = false;
                            o
                        }
                        None => PlannerOutput {
                            usteps_this_tick: 0,
                            step_rate_usteps_per_s: 0,
                            on_target: true,
                            ..a.last
                        },
                    };
                    a.last = out;
                }
                if done {
                    if self.phase == Phase::Park {
                        return Ok(false);
                    }
                    for a in &mut self.axes {
                        a.planner.reset(a.last.position_usteps);
                    }
                    self.phase = if self.stop_seen > 0 {
                        Phase::Park
                    } else {
                        Phase::RampIn
                    };
                    if self.phase == Phase::Park {
                        self.begin_park();
                    } else {
                        self.motion_start_tick = n;
                        self.eval.seek(0);
                        self.notifier
                            .ready(&format!("in motion: profile {}", self.plan.profile.name));
                        self.event(
                            deadline,
                            Level::Info,
                            "at the start pose: ramping in".into(),
                        );
                    }
                }
                self.fill_static_targets();
            }
            Phase::RampIn | Phase::Run | Phase::RampOut => {
                let k = n - self.motion_start_tick;
                if skipped > 0 {
                    self.eval.seek(k);
                }
                let state = self.eval.step();
                let t = state.t_s;
                self.sea_t_s = t;
                if self.phase == Phase::Run
                    && let Some(d) = self.duration_s
                    && t >= d
                {
                    self.event(
                        deadline,
                        Level::Info,
                        format!("duration {d} s reached: ramping out"),
                    );
                    self.begin_stop();
                }
                let (r, dr) = self.ramp(t);
                if self.phase == Phase::RampIn && self.u >= 1.0 {
                    self.phase = Phase::Run;
                    self.notifier
                        .status(&format!("running: profile {}", self.plan.profile.name));
                }
                let tick = self
                    .plan
                    .kinematics
                    .tick(&state.ship)
                    .map_err(|e| Abort::Fault(format!("kinematics: {e}")))?;
                let targets = [
                    tick.targets.level,
                    tick.targets.lift,
                    tick.targets.swing,
                    tick.targets.rotary,
                ];
                // The ramp scales the deviation from neutral: x = n + r (x0 - n), v = r v0 + r' (x0 - n).
                for ((a, rec), tg) in self.axes.iter_mut().zip(&mut self.record.axes).zip(targets) {
                    let neutral = a.axis.config().neutral_m_or_rad;
                    let dev = tg.position - neutral;
                    rec.target_position = neutral + r * dev;
                    rec.target_velocity = r * tg.velocity + dr * dev;
                    a.last = a.planner.step(rec.target_position, rec.target_velocity);
                }
                self.record.sea_t_s = t;
                self.record.ramp = r;
                self.record.ship = state.ship;
                self.record.terminal_position = tick.terminal.position;
                self.record.terminal_velocity = tick.terminal.velocity;
                if self.phase == Phase::RampOut && self.u <= 0.0 {
                    self.phase = Phase::Park;
                    self.begin_park();
                }
            }
        }

        // Write: one frame per controller, both axes; the ack carries the feedback. Both
        // frames go on their wires before either reply is read: the links are independent, so
        // the tick costs the slower exchange, not the sum of both.
        let mut pending = [None; 2];
        for (i, (link, slot)) in self.links.iter_mut().zip(&mut pending).enumerate() {
            let (a, b) = (&self.axes[2 * i], &self.axes[2 * i + 1]);
            let sent = link.send_move([axis_move(&a.last), axis_move(&b.last)]);
            *slot =
                Some(sent.map_err(|e| Abort::Fault(format!("controller {}: {e}", ["A", "B"][i])))?);
        }
        for (i, (link, sent)) in self.links.iter_mut().zip(&pending).enumerate() {
            let Some(sent) = sent else { continue };
            let fb = match link.finish_move(sent) {
                Ok(fb) => fb,
                // One call without a valid reply after its retries: the next frame carries
                // absolute targets, so the run goes on; the link counts failed calls in a row
                // and turns `fault_after` of them into `Fault`, which stops the run.
                Err(ControllerError::NoReply { attempts }) => {
                    let m = format!(
                        "controller {}: no valid reply after {attempts} attempts; going on with the last feedback",
                        ["A", "B"][i]
                    );
                    self.log
                        .event(deadline.as_nanos() as u64, Level::Warning, m);
                    continue;
                }
                Err(e) => return Err(Abort::Fault(format!("controller {}: {e}", ["A", "B"][i]))),
            };
            for s in AxisSlot::BOTH {
                let st = fb.status[s.index()].0;
                if st & (AxisStatus::LIMIT_MIN | AxisStatus::LIMIT_MAX) != 0 {
                    let name = self.axes[2 * i + s.index()].axis.name();
                    return Err(Abort::Fault(format!(
                        "limit switch on {name} (status 0x{st:02x})"
                    )));
                }
            }
            for s in AxisSlot::BOTH {
                let ax = &mut self.axes[2 * i + s.index()];
                let fb_usteps = i64::from(fb.positions_usteps[s.index()]);
                // The ack reports where the axis is now: where the previous command sent it.
                let prev_command = self.record.axes[2 * i + s.index()].command_usteps;
                if self.ticks > 0 {
                    ax.summary
                        .command_minus_feedback
                        .add(ax.axis.from_usteps(prev_command) - ax.axis.from_usteps(fb_usteps));
                }
                ax.feedback_usteps = fb_usteps;
                ax.status = fb.status[s.index()].0;
            }
        }
        for (i, (rec, a)) in self
            .record
            .axes
            .iter_mut()
            .zip(self.axes.iter_mut())
            .enumerate()
        {
            rec.command_usteps = a.last.position_usteps;
            rec.command_position = a.axis.from_usteps(a.last.position_usteps);
            rec.step_rate_usteps_per_s = a.last.step_rate_usteps_per_s;
            let limiting = a.last.limits.any();
            rec.limiting = limiting;
            rec.feedback_usteps = a.feedback_usteps;
            rec.feedback_position = a.axis.from_usteps(a.feedback_usteps);
            rec.status = a.status;
            if matches!(self.phase, Phase::RampIn | Phase::Run | Phase::RampOut) {
                a.summary
                    .target_minus_command
                    .add(rec.target_position - rec.command_position);
                if limiting {
                    a.summary.limiting_ticks += 1;
                }
                if limiting && !a.limiting {
                    a.summary.limiting_events += 1;
                    let l = a.last.limits;
                    let what = if l.speed {
                        "speed"
                    } else if l.accel {
                        "acceleration"
                    } else {
                        "travel"
                    };
                    // Rare (episode starts only), so the allocation is not steady state.
                    self.log.event(
                        deadline.as_nanos() as u64,
                        Level::Warning,
                        format!(
                            "{} limited by its {what} (target {:.6}, command {:.6})",
                            crate::log::AXIS_NAMES[i],
                            rec.target_position,
                            rec.command_position
                        ),
                    );
                }
                a.limiting = limiting;
            }
        }
        Ok(true)
    }

    fn begin_stop(&mut self) {
        match self.phase {
            Phase::RampIn | Phase::Run => {
                self.ramp_out = Some((self.sea_t_s, self.u));
                self.phase = Phase::RampOut;
            }
            Phase::MoveToStart => {
                self.phase = Phase::Park;
                self.begin_park();
            }
            Phase::RampOut | Phase::Park => {}
        }
    }

    fn begin_park(&mut self) {
        for a in &mut self.axes {
            a.p2p = PointToPoint::new(
                &a.axis,
                self.period,
                a.last.position_usteps,
                a.axis.neutral_usteps(),
            )
            .ok();
        }
    }

    fn fill_static_targets(&mut self) {
        for (rec, a) in self.record.axes.iter_mut().zip(&self.axes) {
            let goal = a
                .p2p
                .as_ref()
                .map_or(a.last.position_usteps, |p| p.goal_usteps());
            rec.target_position = a.axis.from_usteps(goal);
            rec.target_velocity = 0.0;
        }
        self.record.ramp = 0.0;
        self.record.ship = wave::ShipMotion::default();
        self.record.terminal_position = [0.0; 6];
        self.record.terminal_velocity = [0.0; 6];
    }
}

/// Connects, then runs the loop to its end.
fn connect_and_run<C: Clock>(
    plan: RunPlan,
    config: &Config,
    paths: [&str; 2],
    clock: C,
    log: &LogSender,
    flags: Arc<StopFlags>,
    duration_s: Option<f64>,
    hook: Option<TickHook>,
) -> Result<(u8, Summary), ConnectError> {
    let mut runner = Runner::connect(plan, config, paths, clock, log.clone(), flags, duration_s)?;
    if let Some(h) = hook {
        runner.set_hook(h);
    }
    Ok(runner.run())
}

/// A tick hook that injects each fault of `inject` into its virtual controller once the run
/// time reaches it, logging an event.
fn injection_hook(
    sim: Option<&Simulation>,
    inject: &[Injection],
    log: &LogSender,
) -> Option<TickHook> {
    let controllers = sim?.controllers.clone();
    let mut pending = inject.to_vec();
    let log = log.clone();
    if pending.is_empty() {
        return None;
    }
    Some(Box::new(move |deadline: Duration| {
        pending.retain(|i| {
            if deadline < i.at {
                return true;
            }
            log.event(
                deadline.as_nanos() as u64,
                Level::Warning,
                format!(
                    "injecting {:?} into controller {}",
                    i.fault,
                    ["A", "B"][i.controller]
                ),
            );
            controllers[i.controller].inject(i.fault);
            false
        });
    }))
}

/// Loads, plans, checks, connects and runs; the whole of `platformd --profile P`.
pub fn run(opts: &RunOptions, flags: Arc<StopFlags>) -> anyhow::Result<Outcome> {
    if !opts.inject.is_empty() && !opts.simulate {
        return Err(InputError::file(
            &opts.profile,
            "--inject-fault needs --simulate: faults are injected into the virtual controllers",
        )
        .into());
    }
    if opts.fast && !opts.simulate {
        return Err(InputError::file(
            &opts.profile,
            "--fast needs --simulate: only virtual controllers run on simulated time",
        )
        .into());
    }
    if let Some(d) = opts.duration_s
        && !(d.is_finite() && d >= 0.0)
    {
        return Err(InputError::file(
            &opts.profile,
            format!("--duration-s {d} is out of range: allowed 0 <= duration"),
        )
        .into());
    }
    let profile = Profile::load(&opts.profile)?;
    let config = match &opts.config {
        Some(p) => Config::load(p)?,
        None => Config::builtin(),
    };
    let config_path = opts
        .config
        .clone()
        .unwrap_or_else(|| PathBuf::from("(built-in platform config)"));
    let plan = RunPlan::new(profile, config.platform.clone())?;
    let period = config.period();
    let mut axes = Vec::new();
    for (i, a) in config.platform.axes.iter().enumerate() {
        let axis = a
            .validate()
            .map_err(|e| InputError::file(&config_path, format!("axes.{}: {e}", a.name)))?;
        Planner::new(&axis, period, axis.neutral_usteps()).map_err(|e| {
            InputError::file(
                &config_path,
                format!(
                    "tick_hz = {}: axis {} cannot be planned at this tick: {e}",
                    config.tick_hz, config.platform.axes[i].name
                ),
            )
        })?;
        axes.push(axis);
    }
    let axes: [Axis; 4] = axes.try_into().unwrap_or_else(|_| unreachable!());
    for (i, key) in ["controllers.a", "controllers.b"].into_iter().enumerate() {
        let bytes = stepper::bandwidth::tick_bytes_for([&axes[2 * i], &axes[2 * i + 1]]);
        stepper::bandwidth::check_bandwidth(
            config.controllers[i].baud,
            config.tick_hz,
            bytes,
            stepper::bandwidth::DEFAULT_MARGIN,
        )
        .map_err(|e| InputError::file(&config_path, format!("{key}.baud / tick_hz: {e}")))?;
    }

    let fast_clock = FastClock::default();
    let sim = if opts.simulate {
        Some(Simulation::start(
            &axes,
            opts.fast.then(|| fast_clock.controller_clock()),
        )?)
    } else {
        None
    };
    let paths: [String; 2] = match &sim {
        Some(s) => s.paths.clone(),
        None => [
            config.controllers[0].port.clone(),
            config.controllers[1].port.clone(),
        ],
    };
    if sim.is_none() {
        for (i, p) in paths.iter().enumerate() {
            if !std::path::Path::new(p).exists() {
                return Err(InputError::file(&config_path, format!("controllers.{}.port: {p} does not exist (is the controller plugged in? or run with --simulate)", ["a", "b"][i])).into());
            }
        }
    }

    let log_dir = opts
        .log_dir
        .clone()
        .or_else(|| config.log_dir.clone())
        .or_else(|| std::env::var_os("STATE_DIRECTORY").map(PathBuf::from))
        .unwrap_or_else(|| PathBuf::from("logs"));
    let start_unix_ns = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64);
    let info = RunInfo {
        profile_name: plan.profile.name.clone(),
        profile_text: plan.profile.text.clone(),
        config_text: config.text.clone(),
        seed: plan.profile.model.seed,
        plan_json: plan.to_json().to_string(),
        start_unix_ns,
        tick_hz: config.tick_hz,
        mode: match (opts.simulate, opts.fast) {
            (true, true) => "simulate-fast",
            (true, false) => "simulate",
            _ => "hardware",
        },
    };
    // Under --fast there is no deadline to protect: the tick waits for the logger, so the log
    // is complete however slow the disk.
    let logger = Logger::start(&log_dir, info, config.queue_ticks, opts.fast)?;
    let sender = logger.sender().clone();
    sender.event(
        0,
        Level::Info,
        format!("plan: {}", plan.kinematics.report()),
    );
    let path_refs = [paths[0].as_str(), paths[1].as_str()];
    let hook = injection_hook(sim.as_ref(), &opts.inject, &sender);
    let result = if opts.fast {
        connect_and_run(
            plan,
            &config,
            path_refs,
            fast_clock,
            &sender,
            flags,
            opts.duration_s,
            hook,
        )
    } else {
        connect_and_run(
            plan,
            &config,
            path_refs,
            RealClock::start(),
            &sender,
            flags,
            opts.duration_s,
            hook,
        )
    };
    let (exit, mut summary) = match result {
        Ok(x) => x,
        Err(e) => {
            sender.event(0, Level::Error, e.to_string());
            let s = Summary {
                sea_time_s: 0.0,
                ticks: 0,
                missed_ticks: 0,
                jitter: Histogram::new(1, 1),
                compute: Histogram::new(1, 1),
                axes: Default::default(),
                log_dropped: 0,
                retransmits: 0,
                log_path: None,
                ending: format!("fault: {e}"),
            };
            (EXIT_CONTROLLER_FAULT, s)
        }
    };
    drop(sender);
    let outcome = logger.finish();
    if let Some(s) = sim {
        for c in s.controllers {
            if let Ok(c) = Arc::try_unwrap(c) {
                let _ = c.stop();
            }
        }
    }
    match outcome {
        Ok(o) => summary.log_path = Some(o.path),
        Err(e) => {
            summary.ending = format!("{}; log fault: {e:#}", summary.ending);
            return Ok(Outcome {
                exit: EXIT_LOG_FAULT,
                summary,
            });
        }
    }
    Ok(Outcome { exit, summary })
}
