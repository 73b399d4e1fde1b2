//! The daemon run: it ties the pure pieces together on a fixed-rate tick.
//!
//! # States
//!
//! `load` (profile, config) -> `setup` (validated once: axes, planners, bandwidth, reply
//! timeouts) -> `plan` (components, scale, limit checks) -> `connect` (open ports, identify,
//! configure, enable; positions must lie within travel) -> `homing` (axes with
//! `home = "lower-switch"`, [`crate::homing`]) -> `move-to-start` -> `ramp-in` -> `run`
//! -> `ramp-out` -> `park` -> `stop`. The transitions are [`crate::lifecycle::Lifecycle`]'s; the
//! motion is [`crate::motion`]'s; the controllers are reached through [`crate::links::Links`]. A
//! first stop request (SIGTERM, SIGINT, `--duration-s` reached, a log fault) ramps out and
//! parks; a second stops the axes at once. A controller fault or a limit switch sends an
//! emergency stop to every controller, repeated until confirmed or
//! [`ESTOP_CONFIRM_WITHIN`] has passed, and the summary says which confirmed.
//!
//! # Exit statuses
//!
//! [`crate::outcome::ExitStatus`]: 0 parked, 1 unexpected error, 2 bad input, 3 controller
//! fault, 4 log fault, 5 stopped at once.
//!
//! # Tick
//!
//! Each tick has an absolute deadline (start + n period, never `sleep(period)`). After waking,
//! the loop measures the wake-up jitter; if one or more whole periods have passed, those ticks
//! are skipped (ros2_control's policy), counted and logged, the model jumps to the current tick,
//! and the planners restart at rest where the controllers were last sent (they stopped at
//! their last target during the gap). Then: model -> kinematics -> ramp -> planners -> one frame
//! per controller, both sent before either reply is read. The tick does not allocate in steady
//! state and never touches the disk: its record goes to the logger's bounded queue.

use crate::config::Config;
use crate::lifecycle::{Change, Lifecycle, Phase};
use crate::links::{LinkFault, Links};
use crate::log::{LogSender, Logger, RunInfo};
use crate::motion::AxisPlanners;
use crate::notify::Notifier;
use crate::options::{Injection, RunOptions, StopFlags};
use crate::outcome::{Ending, ExitStatus};
use crate::rig_link::Rig;
use crate::setup::Setup;
use crate::sim::Simulation;
use crate::telemetry::{Summary, Telemetry};
use anyhow::Context;
use format::Level;
use format::axes::{AxisId, ControllerId, PerAxis, PerController};
use plan::input::InputError;
use plan::profile::Profile;
use plan::program::{Program, ProgramChange};
use plan::run_plan::RunPlan;
use std::path::PathBuf;
use std::sync::atomic::Ordering;
use std::sync::{Arc, Mutex};
use std::time::Duration;
use stepper::clock::{Clock, ManualClock, SharedClock, SystemClock};
use stepper::controller::Controller;
use stepper::driver::{Driver, ESTOP_CONFIRM_WITHIN, NativeDriver, TickReply};
use stepper::grbl::GrblDriver;
use stepper::protocol::AxisStatus;
use stepper::transport::SerialTransport;

/// How long park waits for the controllers to report neutral once the planners rest there,
/// beyond the execution lag a streaming driver measures.
pub const PARK_CONFIRM_WITHIN: Duration = Duration::from_secs(3);

/// Why [`Runner::connect`] could not start a run (exit status 3).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ConnectError {
    /// A controller could not be opened, identified, configured or enabled.
    #[error("cannot connect to {0}")]
    Controller(#[from] LinkFault),
    /// A controller reports an axis outside its travel: the planner would believe a position
    /// the axis is not at.
    #[error(
        "{axis} reports {position:.4} {unit} ({usteps} microsteps), outside its travel {min:.4} .. {max:.4} {unit}: move it into travel (or home it) before starting"
    )]
    OutsideTravel {
        /// The axis.
        axis: AxisId,
        /// Reported position, microsteps.
        usteps: i64,
        /// The same in the display unit.
        position: f64,
        /// Travel, display unit.
        min: f64,
        /// Travel, display unit.
        max: f64,
        /// The display unit.
        unit: &'static str,
    },
}

/// The result of a run.
#[derive(Debug)]
pub struct Outcome {
    /// What happened; `summary.ending` decides the exit status.
    pub summary: Summary,
}

impl Outcome {
    /// The process exit status.
    pub fn exit(&self) -> ExitStatus {
        self.summary.ending.exit_status()
    }
}

/// Called at the start of every tick with its deadline (simulated fault injection).
pub type TickHook = Box<dyn FnMut(Duration) + Send>;

/// A fault that ends a run with every controller emergency-stopped (exit status 3).
#[derive(Debug, thiserror::Error)]
pub enum RunFault {
    /// A controller's link failed.
    #[error("{0}")]
    Link(#[from] LinkFault),
    /// A homed axis read what homing cannot accept.
    #[error("homing: {0}")]
    Homing(#[from] crate::homing::HomingError),
    /// Homing took longer than its timeout.
    #[error("homing timed out after {elapsed_s:.2} s (homing.timeout_s = {timeout_s:.1}): {late}")]
    HomingTimeout {
        /// How long homing ran, s.
        elapsed_s: f64,
        /// The timeout, s.
        timeout_s: f64,
        /// The axes not homed, with what they reported.
        late: String,
    },
    /// The model or the kinematics could not give a tick's targets.
    #[error("kinematics: {0}")]
    Kinematics(#[from] kinematics::Error),
    /// A point-to-point move did not end at neutral within its allowance.
    #[error("{phase} did not end at neutral: {off}")]
    NotAtNeutral {
        /// The phase whose move it was (move-to-start or park).
        phase: Phase,
        /// Where the axes ended.
        off: String,
    },
}

/// Why a SIGHUP's re-read of the profile gave no plan (the run goes on unchanged).
#[derive(Debug, thiserror::Error)]
pub enum ReloadError {
    /// The file does not load or plan (located).
    #[error("{0}")]
    Input(InputError),
    /// The re-read's thread ended without an answer.
    #[error("the re-read stopped without an answer")]
    Stopped,
}

/// Why the loop stopped before parking.
#[derive(Debug)]
pub enum Abort {
    /// A controller, homing or kinematics fault.
    Fault(RunFault),
    /// A limit switch tripped on an axis.
    LimitSwitch(AxisId, u8),
    /// A second stop request.
    AtOnce,
}

impl<E: Into<RunFault>> From<E> for Abort {
    fn from(f: E) -> Self {
        Abort::Fault(f.into())
    }
}

/// The run's contact with the outside besides the controllers: log, systemd, signals, hooks.
struct RunIo {
    log: LogSender,
    notifier: Notifier,
    flags: Arc<StopFlags>,
    stop_seen: u32,
    hup_seen: u32,
    next_watchdog: Duration,
    last_dropped_reported: u64,
    log_fault: Option<String>,
    /// A log fault while homing: stop the axes at the next tick.
    stop_now: bool,
    hook: Option<TickHook>,
    /// A SIGHUP's re-read and re-plan, running off the tick.
    reload: Option<std::sync::mpsc::Receiver<Result<RunPlan, ReloadError>>>,
}

impl RunIo {
    fn event(&self, deadline: Duration, level: Level, message: String) {
        self.log.event(deadline.as_nanos() as u64, level, message);
    }
}

/// Park's wait for the controllers to report neutral: ticks waited so far.
#[derive(Debug, Clone, Copy, Default)]
struct GoalWait {
    ticks: u64,
}

/// A run in progress, generic over its clock and its controller drivers.
pub struct Runner<C: Clock, D: Driver> {
    setup: Setup,
    clock: C,
    life: Lifecycle,
    program: Program,
    /// The terminal under test: feed, status receiver, simulated terminal.
    rig: Option<Rig>,
    planners: AxisPlanners,
    links: Links<D>,
    tel: Telemetry,
    io: RunIo,
    ticks: TickTimeline,
    goal_wait: GoalWait,
    homing: crate::homing::HomingRun,
}

/// The tick timeline: tick n is due at `origin` + n periods.
#[derive(Debug, Clone, Copy)]
struct TickTimeline {
    /// Clock time of tick 0: when the controllers were connected (connecting takes its time).
    origin: Duration,
    /// The tick to run next.
    next: u64,
}

impl<C: Clock, D: Driver> Runner<C, D> {
    /// Connects both controllers through `drivers`, checks that every axis reports a position
    /// within its travel (a homed axis after homing), and prepares the homing phase (when
    /// `setup.homing` homes an axis) or the move to the start pose.
    pub fn connect(
        plan: RunPlan,
        setup: Setup,
        drivers: PerController<D>,
        clock: C,
        log: LogSender,
        flags: Arc<StopFlags>,
        duration_s: Option<f64>,
    ) -> Result<Runner<C, D>, ConnectError> {
        let mut links = Links::new(drivers);
        let positions = links.connect(&setup.axes)?;
        for (a, &p) in positions.iter() {
            let axis = &setup.axes[a];
            // Before homing the counter means nothing; homing checks where it ends.
            if setup.homing.axes[a].is_some() {
                continue;
            }
            if let (Some(lo), Some(hi)) = (axis.travel_min_usteps(), axis.travel_max_usteps())
                && !(lo..=hi).contains(&p)
            {
                let (unit, k) = a.kind().display();
                return Err(ConnectError::OutsideTravel {
                    axis: a,
                    usteps: p,
                    position: axis.from_usteps(p) * k,
                    min: axis.from_usteps(lo) * k,
                    max: axis.from_usteps(hi) * k,
                    unit,
                });
            }
        }
        let planners = AxisPlanners::new(&setup, &positions);
        let mut tel = Telemetry::default();
        for (a, &p) in positions.iter() {
            let rec = &mut tel.record.axes[a.index()];
            rec.feedback_usteps = p;
            rec.feedback_position = setup.axes[a].from_usteps(p);
            rec.command_usteps = p;
            rec.command_position = rec.feedback_position;
        }
        let origin = clock.now();
        let mut life = Lifecycle::new(setup.ramp_s, duration_s);
        if setup.homing.any() {
            life = life.homing_first(setup.homing.timeout.as_secs_f64());
        }
        let path = plan.profile.path.clone();
        Ok(Runner {
            program: Program::single(plan, path, setup.period, setup.ramp_s),
            rig: None,
            life,
            homing: crate::homing::HomingRun::default(),
            clock,
            planners,
            links,
            tel,
            io: RunIo {
                log,
                notifier: Notifier::from_env(),
                flags,
                stop_seen: 0,
                hup_seen: 0,
                next_watchdog: Duration::ZERO,
                last_dropped_reported: 0,
                log_fault: None,
                stop_now: false,
                hook: None,
                reload: None,
            },
            ticks: TickTimeline { origin, next: 0 },
            setup,
            goal_wait: GoalWait::default(),
        })
    }

    /// Plays `program` (a campaign) instead of the profile given to [`Runner::connect`]: the
    /// run's duration becomes the campaign's, its last segment ramping out over `ramp_s` after
    /// its end. Call before the first step.
    pub fn set_program(&mut self, program: Program) {
        if let Some(d) = program.duration_s() {
            self.life = Lifecycle::new(self.setup.ramp_s, Some((d - self.setup.ramp_s).max(0.0)));
        }
        self.program = program;
    }

    /// Feeds and listens to the terminal under test ([`crate::rig_link`]) from every tick.
    pub fn set_rig(&mut self, rig: Rig) {
        self.rig = Some(rig);
    }

    /// Sets a function called at the start of every tick with its deadline.
    pub fn set_hook(&mut self, hook: TickHook) {
        self.io.hook = Some(hook);
    }

    /// The phase the run is in.
    pub fn phase(&self) -> Phase {
        self.life.phase()
    }

    /// The record of the last tick.
    pub fn record(&self) -> &format::TickRecord {
        &self.tel.record
    }

    /// The links, for tests.
    pub fn links(&self) -> &Links<D> {
        &self.links
    }

    /// Runs the loop to its end (parked, stopped at once, or faulted) and stops the axes.
    pub fn run(mut self) -> Summary {
        let start_status = format!("moving to the start pose, profile {}", self.program.name());
        self.io.notifier.status(&start_status);
        let result = loop {
            match self.step() {
                Ok(true) => {}
                Ok(false) => break Ok(()),
                Err(a) => break Err(a),
            }
        };
        self.finish(result)
    }

    /// One iteration of the loop: wait for the next deadline (skipping and counting ticks whose
    /// deadline has passed), run the tick, hand its record to the logger, ping the watchdog.
    /// Ok(false) once parked. Does not allocate in steady state.
    pub fn step(&mut self) -> Result<bool, Abort> {
        let n = self.ticks.next;
        let mut deadline = self.deadline_of(n);
        self.clock.sleep_until(deadline);
        let mut wake = self.clock.now();
        let skipped =
            (wake.saturating_sub(deadline).as_nanos() / self.setup.period.as_nanos()) as u64;
        let n = n + skipped;
        if skipped > 0 {
            self.tel.missed += skipped;
            deadline = self.deadline_of(n);
            self.io.event(
                deadline,
                Level::Warning,
                format!(
                    "tick overrun: {skipped} tick(s) skipped before tick {n} ({} skipped so far); planners restart at rest",
                    self.tel.missed
                ),
            );
            wake = self.clock.now();
        }
        let work = std::time::Instant::now();
        let jitter_ns = wake.as_nanos() as i64 - deadline.as_nanos() as i64;
        if let Some(hook) = self.io.hook.as_mut() {
            hook(deadline);
        }
        let more = self.tick(n, deadline, skipped)?;
        self.tel
            .end_tick(jitter_ns, work.elapsed().as_nanos() as u64);
        self.hand_to_logger(deadline);
        if let Some(p) = self.io.notifier.watchdog_period()
            && wake >= self.io.next_watchdog
        {
            self.io.notifier.watchdog();
            self.io.next_watchdog = wake + p;
        }
        self.tel.ticks += 1;
        self.ticks.next = n + 1;
        Ok(more)
    }

    /// Absolute deadline of tick `n`: the origin plus n periods (integer nanoseconds: no drift).
    fn deadline_of(&self, n: u64) -> Duration {
        self.ticks.origin
            + Duration::from_nanos((self.setup.period.as_nanos() as u64).saturating_mul(n))
    }

    /// Queues the tick's record; reports losses; a failed logger starts the ramp-out (the motion
    /// is safe, only the record is at risk).
    fn hand_to_logger(&mut self, deadline: Duration) {
        let log = &self.io.log;
        if !log.tick(&self.tel.record) || log.dropped() != self.io.last_dropped_reported {
            let d = log.dropped();
            if log.event(
                deadline.as_nanos() as u64,
                Level::Warning,
                format!("logger queue full: {d} record(s) lost so far"),
            ) {
                self.io.last_dropped_reported = d;
            }
        }
        if log.failed() && self.io.log_fault.is_none() {
            let error = log
                .failure()
                .unwrap_or_else(|| "the logger could not write".to_owned());
            // The log may be the thing that fails: say it where an operator sees it.
            eprintln!("platformd: log fault: {error}; ramping out and parking");
            self.io
                .notifier
                .stopping("log fault: ramping out and parking");
            self.io.log_fault = Some(error);
            if let Change::End(_) = self.life.on_soft_stop(self.tel.sea_t_s) {
                // While homing there is no trusted position to park to: stop at once.
                self.io.stop_now = true;
            }
        }
    }

    /// Stop requests and hang-ups since the last tick.
    fn poll_signals(&mut self, deadline: Duration) -> Result<(), Abort> {
        if self.io.stop_now {
            return Err(Abort::AtOnce);
        }
        let stops = self.io.flags.stop_requests.load(Ordering::SeqCst);
        while self.io.stop_seen < stops {
            self.io.stop_seen += 1;
            match self.life.on_stop_request(self.tel.sea_t_s) {
                Change::End(_) => return Err(Abort::AtOnce),
                Change::Entered(p) => {
                    let m = format!("stop requested: {}", stop_text(p));
                    self.io.notifier.stopping(&m);
                    self.io.event(deadline, Level::Info, m);
                }
                Change::None => {}
            }
        }
        let hups = self.io.flags.hangups.load(Ordering::SeqCst);
        if hups != self.io.hup_seen {
            self.io.hup_seen = hups;
            self.start_reload(deadline);
        }
        self.take_reload(deadline);
        Ok(())
    }

    /// SIGHUP: re-reads and re-plans the current segment's profile on a thread of its own
    /// (planning takes longer than a tick). One at a time: a SIGHUP during a re-read is taken
    /// by it.
    fn start_reload(&mut self, deadline: Duration) {
        if self.io.reload.is_some() {
            self.io.event(
                deadline,
                Level::Info,
                "SIGHUP received: a re-read is already under way".into(),
            );
            return;
        }
        let source = self.program.segments()[self.program.index()].source.clone();
        let platform = self.program.plan().platform.clone();
        let (tx, rx) = std::sync::mpsc::sync_channel(1);
        let spawned = std::thread::Builder::new()
            .name("platformd-reload".into())
            .spawn(move || {
                let plan = source
                    .load()
                    .and_then(|p| RunPlan::new(p, platform))
                    .map_err(ReloadError::Input);
                let _ = tx.send(plan);
            });
        match spawned {
            Ok(_) => {
                self.io.reload = Some(rx);
                self.io.event(
                    deadline,
                    Level::Info,
                    format!(
                        "SIGHUP received: re-reading {}",
                        self.program.segments()[self.program.index()]
                            .source
                            .path()
                            .display()
                    ),
                );
            }
            Err(e) => self.io.event(
                deadline,
                Level::Warning,
                format!("SIGHUP received: cannot start the re-read: {e}"),
            ),
        }
    }

    /// A finished re-read: a valid plan cross-fades in; a bad file is reported and ignored.
    fn take_reload(&mut self, deadline: Duration) {
        let Some(rx) = &self.io.reload else { return };
        let result = match rx.try_recv() {
            Ok(r) => r,
            Err(std::sync::mpsc::TryRecvError::Empty) => return,
            Err(std::sync::mpsc::TryRecvError::Disconnected) => Err(ReloadError::Stopped),
        };
        self.io.reload = None;
        match result {
            Ok(plan) => {
                let name = plan.profile.name.clone();
                self.program.replace_current(plan);
                self.io.event(
                    deadline,
                    Level::Info,
                    format!("reload: profile {name} planned; cross-fading to it"),
                );
            }
            Err(e) => self.io.event(
                deadline,
                Level::Warning,
                format!("reload refused, the run goes on unchanged: {e}"),
            ),
        }
    }

    /// One tick; Ok(false) when the run has ended (parked).
    fn tick(&mut self, n: u64, deadline: Duration, skipped: u64) -> Result<bool, Abort> {
        self.poll_signals(deadline)?;
        let in_motion = self.life.in_motion();
        self.tel
            .begin_tick(n, deadline.as_nanos() as u64, self.life.phase(), skipped);
        if skipped > 0 {
            // The controllers completed their last frames during the gap and rest there: restart
            // from rest at those positions, or the first frame would ask for any acceleration.
            // (Not from a query: on a loaded machine the extra exchange makes the next tick late
            // too, and the skips cascade; this tick's ack reports where they rest.)
            let positions = self.planners.last().map(|_, o| o.position_usteps);
            self.planners.restart_at_rest(&positions);
        }
        if self.life.phase() == Phase::Homing {
            self.home_tick(deadline)?;
            return Ok(true);
        }
        let targets = if self.life.in_motion() {
            self.plan_motion(n, deadline, skipped > 0)?
        } else {
            match self.plan_point_to_point(n, deadline)? {
                Some(t) => t,
                None => return Ok(false),
            }
        };
        let feedback = PerAxis::from_fn(|a| self.tel.record.axes[a.index()].feedback_usteps);
        let replies = self
            .links
            .exchange(&self.planners.moves(&feedback, self.setup.period))?;
        // A polled controller's status report (GRBL) goes into the log with this tick.
        self.tel.record.controllers = self.links.take_reports();
        self.take_replies(&replies, deadline)?;
        if let Some(rig) = &mut self.rig {
            let bearing = self.program.plan().profile.mount.link_bearing_rad;
            rig.tick(deadline, &self.tel.record, bearing, &self.io.log);
        }
        let axes = &self.setup.axes;
        if let Some(ep) = self.tel.axes(
            &targets,
            self.planners.last(),
            |a, u| axes[a].from_usteps(u),
            in_motion,
        ) {
            // Rare (episode starts only), so the allocation is not steady state.
            self.io.event(deadline, Level::Warning, ep.message());
        }
        Ok(true)
    }

    /// The homing phase's tick: `HM` to every homed axis on the first, then the positions of
    /// both controllers (no move is commanded: the controllers run to their switches). Target
    /// and command in the record are the reported positions. Ends in move-to-start once every
    /// homed axis reports `HOMED` with its counter at `travel_min`; a timeout, a wrong home
    /// position or a switch on the way is a fault.
    fn home_tick(&mut self, deadline: Duration) -> Result<(), Abort> {
        let started = match self.homing.started_at {
            Some(t) => t,
            None => self.start_homing(deadline)?,
        };
        self.tel.no_motion();
        let elapsed_s = deadline.saturating_sub(started).as_secs_f64();
        let replies = self.links.poll()?;
        self.take_homing_replies(&replies, deadline, elapsed_s)?;
        // The daemon commands nothing while the controllers home: the planners rest where the
        // axes are, so move-to-start starts from the homed positions at rest.
        let positions = PerAxis::from_fn(|a| self.tel.record.axes[a.index()].feedback_usteps);
        self.planners.restart_at_rest(&positions);
        let axes = &self.setup.axes;
        let targets = PerAxis::from_fn(|a| plan::sample::Target {
            position: axes[a].from_usteps(positions[a]),
            velocity: 0.0,
        });
        self.tel.axes(
            &targets,
            self.planners.last(),
            |a, u| axes[a].from_usteps(u),
            false,
        );
        self.homing_transition(deadline, elapsed_s)
    }

    /// Sends `HM` for every homed axis; returns the time homing started.
    fn start_homing(&mut self, deadline: Duration) -> Result<Duration, Abort> {
        let homing = self.setup.homing;
        for (a, h) in homing.axes.iter() {
            if let Some(h) = h {
                self.links.home(a, h.rate_usteps_per_s)?;
            }
        }
        self.io.event(
            deadline,
            Level::Info,
            format!("{}: started", homing.describe(&self.setup.axes)),
        );
        self.io.notifier.status("homing");
        self.homing.started_at = Some(deadline);
        Ok(deadline)
    }

    /// The controllers' answers while homing: feedback, each axis's homing state (a wrong one is
    /// a fault), an event when an axis is homed, missed replies.
    fn take_homing_replies(
        &mut self,
        replies: &PerController<TickReply>,
        deadline: Duration,
        elapsed_s: f64,
    ) -> Result<(), Abort> {
        use crate::homing::{AxisHomingState, axis_state};
        let homing = self.setup.homing;
        for (c, reply) in replies.iter() {
            match *reply {
                TickReply::Feedback(fb) => {
                    for (slot, a) in c.axes().into_iter().enumerate() {
                        let status = fb.status[slot].0;
                        let usteps = i64::from(fb.positions_usteps[slot]);
                        let axis = &self.setup.axes[a];
                        let rec = &mut self.tel.record.axes[a.index()];
                        rec.feedback_usteps = usteps;
                        rec.feedback_position = axis.from_usteps(usteps);
                        rec.status = status;
                        let state = axis_state(a, homing.axes[a], usteps, status)
                            .map_err(RunFault::from)?;
                        if state == AxisHomingState::Homed && !self.homing.done[a] {
                            self.homing.done[a] = true;
                            let (unit, k) = a.kind().display();
                            self.io.event(
                                deadline,
                                Level::Info,
                                format!(
                                    "homed {a} after {elapsed_s:.2} s: at its lower switch, the counter reads travel_min = {:.4} {unit} ({usteps} microsteps)",
                                    axis.from_usteps(usteps) * k
                                ),
                            );
                        }
                    }
                }
                TickReply::Missed { attempts } => self.io.event(
                    deadline,
                    Level::Warning,
                    format!("{c}: no valid reply after {attempts} attempts while homing"),
                ),
                TickReply::Pending => {}
            }
        }
        Ok(())
    }

    /// Homing done (on to move-to-start), timed out (a fault naming each axis not homed), or
    /// still going.
    fn homing_transition(&mut self, deadline: Duration, elapsed_s: f64) -> Result<(), Abort> {
        let homing = self.setup.homing;
        let all_homed = homing
            .axes
            .iter()
            .all(|(a, h)| h.is_none() || self.homing.done[a]);
        match self.life.on_homing(elapsed_s, all_homed) {
            Change::Entered(_) => self.io.event(
                deadline,
                Level::Info,
                format!("homing done in {elapsed_s:.2} s: moving to the start pose"),
            ),
            Change::End(_) => {
                let late: Vec<String> = homing
                    .axes
                    .iter()
                    .filter(|(a, h)| h.is_some() && !self.homing.done[*a])
                    .map(|(a, _)| {
                        let r = &self.tel.record.axes[a.index()];
                        format!(
                            "{a} not homed (reports {} microsteps, status 0x{:02x})",
                            r.feedback_usteps, r.status
                        )
                    })
                    .collect();
                return Err(RunFault::HomingTimeout {
                    elapsed_s,
                    timeout_s: homing.timeout.as_secs_f64(),
                    late: late.join(", "),
                }
                .into());
            }
            Change::None => {}
        }
        Ok(())
    }

    /// Motion phases: model, ramp, planners. Returns the ramped targets.
    fn plan_motion(
        &mut self,
        n: u64,
        deadline: Duration,
        jumped: bool,
    ) -> Result<PerAxis<plan::sample::Target>, Abort> {
        // The evaluators re-anchor by themselves after a jump.
        let _ = jumped;
        let (sample, step) = self.program.sample(n).map_err(RunFault::from)?;
        let (ramp, change) = self.life.on_sea_time(sample.t_s);
        let targets = self.planners.follow(&sample.targets, ramp);
        self.tel.motion(&sample, ramp.r);
        self.program_changed(step, deadline, sample.t_s);
        match change {
            Change::Entered(Phase::Run) => self
                .io
                .notifier
                .status(&format!("running: profile {}", self.program.name())),
            Change::Entered(Phase::RampOut) if self.program.is_campaign() => self.io.event(
                deadline,
                Level::Info,
                format!("campaign time {:.3} s: ramping out", sample.t_s),
            ),
            Change::Entered(Phase::RampOut) => self.io.event(
                deadline,
                Level::Info,
                format!("duration {:.3} s reached: ramping out", sample.t_s),
            ),
            Change::Entered(Phase::Park) => {
                self.segment_event(self.program.index(), false, deadline, sample.t_s)
            }
            _ => {}
        }
        Ok(targets)
    }

    /// Segment boundaries and reloads as events and `/campaign/segment` messages (rare: these
    /// allocate).
    fn program_changed(&mut self, change: ProgramChange, deadline: Duration, t_s: f64) {
        match change {
            ProgramChange::None => {}
            ProgramChange::Next { ended, started } => {
                self.segment_event(ended, false, deadline, t_s);
                self.segment_event(started, true, deadline, t_s);
            }
            ProgramChange::Finished(i) => self.segment_event(i, false, deadline, t_s),
            ProgramChange::Reloaded => self.io.event(
                deadline,
                Level::Info,
                format!(
                    "reload: cross-fading into profile {} at sea time {t_s:.3} s",
                    self.program.plan().profile.name
                ),
            ),
        }
    }

    /// A segment's start or end (once each): an event and, in a campaign, a message.
    fn segment_event(&mut self, index: usize, start: bool, deadline: Duration, t_s: f64) {
        if !self.program.is_campaign() {
            return;
        }
        if !self.program.mark(index, start) {
            return;
        }
        let seg = &self.program.segments()[index];
        let profile = seg.profile.clone();
        let what = if start { "starts" } else { "ends" };
        self.io.event(
            deadline,
            Level::Info,
            format!(
                "campaign {}: segment {} {:?} {what} at sea time {t_s:.3} s ({} s, profile {profile})",
                self.program.name(),
                seg.number,
                seg.label,
                seg.duration_s
            ),
        );
        self.io.log.segment(
            deadline.as_nanos() as u64,
            format::CampaignSegmentMsg {
                campaign: self.program.name().to_owned(),
                number: seg.number,
                label: seg.label.clone(),
                event: if start {
                    format::SEGMENT_START
                } else {
                    format::SEGMENT_END
                }
                .to_owned(),
                sea_t_s: t_s,
                duration_s: seg.duration_s,
                profile,
            },
        );
    }

    /// Move-to-start and park: every axis toward neutral from its current state; the goal is
    /// reached once the planners rest there and the controllers report it. None when parked.
    fn plan_point_to_point(
        &mut self,
        n: u64,
        deadline: Duration,
    ) -> Result<Option<PerAxis<plan::sample::Target>>, Abort> {
        let planned = self.planners.toward_neutral();
        self.tel.no_motion();
        let reported = AxisId::ALL.into_iter().all(|a| {
            self.tel.record.axes[a.index()].feedback_usteps
                == self.planners.axis(a).neutral_usteps()
        });
        if planned && !reported {
            self.goal_wait.ticks += 1;
            // A streaming controller trails its targets by its lag: wait that long too.
            if self.goal_wait.ticks as f64 * self.setup.period.as_secs_f64()
                > PARK_CONFIRM_WITHIN.as_secs_f64() + self.links.max_lag_s()
            {
                return Err(RunFault::NotAtNeutral {
                    phase: self.life.phase(),
                    off: self.off_neutral(),
                }
                .into());
            }
        }
        if planned && reported {
            self.goal_wait = GoalWait::default();
            match self.life.on_goal_reached() {
                Change::End(_) => return Ok(None),
                Change::Entered(Phase::RampIn) => {
                    self.program.start_at(n + 1);
                    self.io
                        .notifier
                        .ready(&format!("in motion: profile {}", self.program.name()));
                    self.segment_event(0, true, deadline, 0.0);
                    self.io.event(
                        deadline,
                        Level::Info,
                        "at the start pose: ramping in".into(),
                    );
                }
                _ => {}
            }
        }
        Ok(Some(self.planners.neutral_targets()))
    }

    fn off_neutral(&self) -> String {
        let mut parts = Vec::new();
        for a in AxisId::ALL {
            let fb = self.tel.record.axes[a.index()].feedback_usteps;
            let neutral = self.planners.axis(a).neutral_usteps();
            if fb != neutral {
                parts.push(format!("{a} reports {fb} microsteps, neutral is {neutral}"));
            }
        }
        parts.join("; ")
    }

    /// The controllers' answers: limit switches, feedback, missed replies.
    fn take_replies(
        &mut self,
        replies: &PerController<TickReply>,
        deadline: Duration,
    ) -> Result<(), Abort> {
        for (c, reply) in replies.iter() {
            match *reply {
                TickReply::Feedback(fb) => {
                    for (slot, a) in c.axes().into_iter().enumerate() {
                        let status = fb.status[slot].0;
                        let usteps = i64::from(fb.positions_usteps[slot]);
                        // A homed axis starts move-to-start on the switch it homed on.
                        let on_home_switch = self.life.phase() == Phase::MoveToStart
                            && self.homing.done[a]
                            && status & AxisStatus::LIMIT_MAX == 0
                            && self.setup.homing.axes[a].is_some_and(|h| h.home_usteps == usteps);
                        if status & (AxisStatus::LIMIT_MIN | AxisStatus::LIMIT_MAX) != 0
                            && !on_home_switch
                        {
                            return Err(Abort::LimitSwitch(a, status));
                        }
                        let axis = &self.setup.axes[a];
                        let pipelined = self.setup.links[c].pipeline;
                        self.tel.feedback(a, axis.from_usteps(usteps), pipelined);
                        let rec = &mut self.tel.record.axes[a.index()];
                        rec.feedback_usteps = usteps;
                        rec.feedback_position = axis.from_usteps(usteps);
                        rec.status = status;
                    }
                }
                // One call without a valid reply after its retries: the next frame carries
                // absolute targets, so the run goes on; the driver turns a run of these into
                // a fault.
                TickReply::Missed { attempts } => self.io.event(
                    deadline,
                    Level::Warning,
                    format!(
                        "{c}: no valid reply after {attempts} attempts; going on with the last feedback"
                    ),
                ),
                TickReply::Pending => {}
            }
        }
        Ok(())
    }

    /// Stops the axes as the result says, logs the ending and the summary.
    fn finish(mut self, result: Result<(), Abort>) -> Summary {
        let deadline = self.clock.now();
        // A run stopped before its campaign's end still ends its segment.
        self.segment_event(self.program.index(), false, deadline, self.tel.sea_t_s);
        let mut rig = self.rig.take().map(Rig::stop).unwrap_or_default();
        if self.program.is_campaign() {
            rig.insert(
                0,
                format!(
                    "campaign {}: segment {} of {} reached ({:?})",
                    self.program.name(),
                    self.program.segments()[self.program.index()].number,
                    self.program.segments().last().map_or(0, |s| s.number),
                    self.program.segments()[self.program.index()].label
                ),
            );
        }
        let ending = self.stop_for(result);
        let level = if ending == Ending::Parked {
            Level::Info
        } else {
            Level::Error
        };
        let summary = Summary {
            sea_time_s: self.tel.sea_t_s,
            ticks: self.tel.ticks,
            missed_ticks: self.tel.missed,
            jitter: self.tel.jitter.clone(),
            compute: self.tel.compute.clone(),
            axes: self.tel.axes,
            log_dropped: self.io.log.dropped(),
            live_dropped: None,
            retransmits: self.links.retransmits(),
            log_path: None,
            rig,
            ending,
        };
        // The summary's first line says how the run ended; a fault makes it an error event.
        self.io.event(deadline, level, summary.to_text());
        summary
    }

    /// Stops the axes as the way the loop ended asks (park done: stop and disable; a second
    /// request: stop where they are; a fault: emergency stop) and says how the run ended.
    fn stop_for(&mut self, result: Result<(), Abort>) -> Ending {
        match result {
            Ok(()) => {
                self.io.notifier.stopping("parked at neutral, stopping");
                let report = self.links.stop_and_disable();
                match self.io.log_fault.take() {
                    Some(error) => Ending::LogFault {
                        error,
                        stop: report.describe(),
                    },
                    None if report.all_confirmed() => Ending::Parked,
                    None => Ending::StopNotConfirmed {
                        stop: report.describe(),
                    },
                }
            }
            Err(Abort::AtOnce) if self.life.phase() == Phase::Homing => {
                self.io
                    .notifier
                    .stopping("stopped while homing: axes stopped at once");
                let stop = self.links.stop_and_disable().describe();
                match self.io.log_fault.take() {
                    Some(error) => Ending::LogFault {
                        error,
                        stop: format!(
                            "while homing: stopped where they are, not parked, and disabled: {stop}"
                        ),
                    },
                    None => Ending::StoppedWhileHoming { stop },
                }
            }
            Err(Abort::AtOnce) => {
                self.io
                    .notifier
                    .stopping("second stop request: axes stopped at once");
                Ending::StoppedAtOnce {
                    stop: self.links.stop().describe(),
                }
            }
            Err(Abort::Fault(fault)) => {
                self.io
                    .notifier
                    .stopping("controller fault: emergency stop");
                Ending::ControllerFault {
                    fault: fault.to_string(),
                    estop: self.links.estop(ESTOP_CONFIRM_WITHIN).describe(),
                }
            }
            Err(Abort::LimitSwitch(axis, status)) => {
                self.io.notifier.stopping("limit switch: emergency stop");
                Ending::LimitSwitch {
                    axis,
                    status,
                    estop: self.links.estop(ESTOP_CONFIRM_WITHIN).describe(),
                }
            }
        }
    }
}

fn stop_text(p: Phase) -> &'static str {
    match p {
        Phase::Park => "parking",
        _ => "ramping out and parking",
    }
}

/// Who answers on the controllers' ports.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Peers {
    /// The controllers the platform config names, with their configured drivers.
    Configured,
    /// The virtual controllers of `--simulate` (native protocol), on simulated time if `fast`.
    Virtual {
        /// Simulated time (`--fast`).
        fast: bool,
    },
}

/// The drivers of both controllers on `paths`: each controller's configured driver, or under
/// `--simulate` the native one (the virtual controllers speak this project's protocol). Every
/// driver is timed on the run's `clock` (on simulated time a silent controller costs its reply
/// timeout in simulated time; see `stepper::clock::Clock::peer_wait`).
pub fn open_drivers(
    setup: &Setup,
    paths: &PerController<String>,
    peers: Peers,
    clock: &SharedClock,
) -> Result<PerController<Box<dyn Driver + Send>>, ConnectError> {
    let mut drivers: Vec<Box<dyn Driver + Send>> = Vec::with_capacity(2);
    for c in ControllerId::ALL {
        let l = &setup.links[c];
        let t = SerialTransport::open(&paths[c], l.baud).map_err(|e| LinkFault {
            controller: c,
            error: e.into(),
        })?;
        if let (Some(grbl), Peers::Configured) = (l.driver.grbl(), peers) {
            drivers.push(Box::new(
                GrblDriver::new(t, grbl.clone(), clock.clone()).with_wire_name(format!(
                    "{} {}",
                    c.name(),
                    paths[c]
                )),
            ));
            continue;
        }
        // The virtual controllers are named after their controller (`sim-a`, `sim-b`).
        let name = match peers {
            Peers::Configured => l.driver.identity().map(str::to_owned),
            Peers::Virtual { .. } => Some(crate::sim::Simulation::name(c)),
        };
        drivers.push(Box::new(
            NativeDriver::new(Controller::with_clock(t, l.link, clock.clone()))
                .expecting_name(name)
                .pipelined(l.pipeline),
        ));
    }
    let [a, b]: [Box<dyn Driver + Send>; 2] = match drivers.try_into() {
        Ok(x) => x,
        Err(_) => unreachable!("two drivers"),
    };
    Ok(PerController([a, b]))
}

/// The injections that have not fired yet, and the last run time the hook saw.
type PendingInjections = Arc<Mutex<(Vec<Injection>, Duration)>>;

/// A tick hook that injects each fault of `inject` into its virtual controller once the run
/// time reaches it, logging an event; and what is still pending, for the end of the run.
fn injection_hook(
    sim: &Simulation,
    inject: &[Injection],
    log: &LogSender,
) -> Option<(TickHook, PendingInjections)> {
    if inject.is_empty() {
        return None;
    }
    let controllers = sim.controllers.clone();
    let pending: PendingInjections = Arc::new(Mutex::new((inject.to_vec(), Duration::ZERO)));
    let shared = pending.clone();
    let log = log.clone();
    let hook: TickHook = Box::new(move |deadline: Duration| {
        let mut guard = shared
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        let (left, last) = &mut *guard;
        *last = deadline;
        left.retain(|i| {
            if deadline < i.at {
                return true;
            }
            log.event(
                deadline.as_nanos() as u64,
                Level::Warning,
                format!("injecting {} into {}", i.describe_fault(), i.controller),
            );
            controllers[i.controller].inject(i.fault);
            false
        });
    });
    Some((hook, pending))
}

/// One warning line per injection that never fired (the run ended first), logged as events.
fn unfired_injections(pending: &PendingInjections, log: &LogSender) -> Vec<String> {
    let guard = pending
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    let (left, last) = &*guard;
    left.iter()
        .map(|i| {
            let text = format!(
                "--inject-fault {} into {} at {:.1} s never fired: the run ended at {:.1} s of \
                 run time",
                i.describe_fault(),
                i.controller,
                i.at.as_secs_f64(),
                last.as_secs_f64()
            );
            let line = format!("warning: {text}");
            log.event(last.as_nanos() as u64, Level::Warning, text);
            line
        })
        .collect()
}

/// Checks the command line's own values (exit 2, no file named).
pub fn check_options(opts: &RunOptions) -> Result<(), plan::input::CommandLineError> {
    use plan::input::CommandLineError as E;
    if !opts.inject.is_empty() && !opts.simulate {
        return Err(E::new(
            "--inject-fault needs --simulate: faults are injected into the virtual controllers",
        ));
    }
    if opts.fast && !opts.simulate {
        return Err(E::new(
            "--fast needs --simulate: only virtual controllers run on simulated time",
        ));
    }
    if let Some(d) = opts.duration_s
        && !(d.is_finite() && d >= 0.0)
    {
        return Err(E::new(format!("--duration-s must be >= 0 (got {d})")));
    }
    if opts.fast && opts.duration_s.is_none() && opts.campaign.is_none() {
        // Nothing would end it: no operator watches a run on simulated time, and its log grows
        // as fast as the machine can run ticks.
        return Err(E::new(
            "--fast needs --duration-s (or --campaign): a run on simulated time has no end of \
             its own, and its log would grow as fast as the machine runs ticks",
        ));
    }
    if opts.sim_terminal && !opts.simulate {
        return Err(E::new(
            "--sim-terminal needs --simulate: the simulated terminal tests a simulated run",
        ));
    }
    if opts.resume_at.is_some() && opts.campaign.is_none() {
        return Err(E::new("--resume-at needs --campaign"));
    }
    if opts.campaign.is_some() && opts.duration_s.is_some() {
        return Err(E::new(
            "--duration-s and --campaign exclude each other: a campaign's segments give its length",
        ));
    }
    Ok(())
}

/// What a run plays, loaded and planned before anything moves: the first plan and, for a
/// campaign, the whole program (every segment planned and checked; exit 2 naming the segment
/// that does not fit).
fn load_program(
    opts: &RunOptions,
    config: &Config,
    setup: &Setup,
) -> anyhow::Result<(RunPlan, Option<Program>)> {
    let Some(path) = &opts.campaign else {
        let profile = Profile::load(&opts.profile)?;
        return Ok((RunPlan::new(profile, config.platform.clone())?, None));
    };
    let campaign = plan::campaign::Campaign::load(path)?;
    let plans = campaign.plan(&config.platform)?;
    let from = match &opts.resume_at {
        None => 0,
        Some(key) => campaign.segment_index(key).ok_or_else(|| {
            let labels: Vec<&str> = campaign.segments.iter().map(|s| s.label.as_str()).collect();
            plan::input::CommandLineError::new(format!(
                "--resume-at {key}: no such segment in {}: give a label ({}) or a number 1..={}",
                path.display(),
                labels.join(", "),
                labels.len()
            ))
        })?,
    };
    let first = plans[from].clone();
    Ok((
        first,
        Some(Program::campaign(&campaign, plans, from, setup.period)),
    ))
}

/// The virtual controllers of `--simulate` (None: the configured ones), and the ports to open.
fn start_simulation(
    opts: &RunOptions,
    setup: &Setup,
    clock: &SharedClock,
) -> anyhow::Result<(Option<Simulation>, PerController<String>)> {
    let sim = if opts.simulate {
        // Real time: the lines keep their baud rate's timing. Simulated time: no pacing (the
        // controllers share the loop's clock, and one line's wait would move the other's time);
        // setup's check that every exchange fits its share of the tick stands for it.
        let lines = if opts.fast {
            PerController([None, None])
        } else {
            Simulation::paced(setup)
        };
        Some(Simulation::start(
            &setup.axes,
            lines,
            opts.fast.then(|| clock.clone()),
        )?)
    } else {
        None
    };
    let paths = match &sim {
        Some(s) => s.paths.clone(),
        None => PerController::from_fn(|c| setup.links[c].port.clone()),
    };
    if sim.is_none() {
        for (c, p) in paths.iter() {
            if !std::path::Path::new(p).exists() {
                return Err(InputError::file(setup.config_path(), format!("controllers.{}.port: {p} does not exist (is the controller plugged in? or run with --simulate)", c.key())).into());
            }
        }
    }
    Ok((sim, paths))
}

/// The feed, receiver and simulated terminal the config and `--sim-terminal` ask for. A port
/// or address that cannot be opened is the config's fault (exit 2).
fn start_rig(
    opts: &RunOptions,
    config: &Config,
    setup: &Setup,
    clock: &SharedClock,
    start_unix_ns: u64,
) -> anyhow::Result<Option<Rig>> {
    let neutral = |a: AxisId| setup.axes[a].config().neutral_m_or_rad;
    let rig_opts = crate::rig_link::RigOptions {
        feed: config.feed.clone(),
        terminal: config.terminal.clone(),
        sim_terminal: opts
            .sim_terminal
            .then(rig::terminal::sim::SimTerminalConfig::default),
    };
    Rig::start(
        &rig_opts,
        clock,
        start_unix_ns,
        rig::feed::PlatformPose {
            lift_m: neutral(AxisId::Lift),
            swing_rad: neutral(AxisId::Swing),
            rotary_rad: neutral(AxisId::Rotary),
        },
    )
    .map_err(|e| InputError::file(setup.config_path(), e.to_string()).into())
}

/// The plan's and setup's notes as the log's first events.
fn log_plan_events(sender: &LogSender, plan: &RunPlan, program: Option<&Program>, setup: &Setup) {
    match program {
        Some(p) => {
            let first = p.segments().first().map_or(1, |s| s.number);
            sender.event(
                0,
                Level::Info,
                format!(
                    "campaign {}: {} segment(s) from segment {first}, {:.1} s, every one planned and checked",
                    p.name(),
                    p.segments().len(),
                    p.duration_s().unwrap_or(0.0)
                ),
            );
        }
        None => {
            sender.event(
                0,
                Level::Info,
                format!("plan: {}", plan.kinematics.report()),
            );
        }
    }
    for note in &setup.notes {
        sender.event(0, Level::Info, format!("setup: {note}"));
    }
    for w in plan.warnings() {
        sender.event(0, Level::Warning, format!("plan: {w}"));
    }
}

/// The log's identity records of a run of `plan` on `config` started now, in `mode`
/// (`simulate-fast`, `simulate` or `hardware`).
pub(crate) fn run_info(plan: &RunPlan, config: &Config, mode: format::RunMode) -> RunInfo {
    RunInfo {
        profile_name: plan.profile.name.clone(),
        profile_text: plan.profile.text.clone(),
        config_text: config.text.clone(),
        seed: plan.profile.model.seed,
        plan_json: plan.to_json().to_string(),
        start_unix_ns: std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos() as u64),
        tick_hz: config.tick_hz,
        mode,
    }
}

/// A live view that cannot start is bad input (exit status 2): `--live`'s when given there,
/// else the platform config's `[live]`.
fn live_error(e: crate::live::LiveError, from_command_line: bool, setup: &Setup) -> anyhow::Error {
    if from_command_line {
        plan::input::CommandLineError::new(format!("--live {}: {e}", e.addr)).into()
    } else {
        plan::input::InputError::file(setup.config_path(), format!("live.address: {e}")).into()
    }
}

/// Loads, sets up, plans, connects and runs; the whole of `platformd --profile P` (or
/// `--campaign C`).
pub fn run(opts: &RunOptions, flags: Arc<StopFlags>) -> anyhow::Result<Outcome> {
    check_options(opts)?;
    let (config, setup) = load_setup(opts)?;
    let (plan, program) = load_program(opts, &config, &setup)?;
    let clock: SharedClock = if opts.fast {
        Arc::new(ManualClock::new())
    } else {
        Arc::new(SystemClock::start())
    };
    let (sim, paths) = start_simulation(opts, &setup, &clock)?;
    let mut info = run_info(
        &plan,
        &config,
        format::RunMode::of(opts.simulate, opts.fast),
    );
    if let Some(p) = &program {
        // A campaign's log is named after the campaign; its profile records are the first
        // segment's.
        info.profile_name = p.name().to_owned();
    }
    let rig = start_rig(opts, &config, &setup, &clock, info.start_unix_ns)?;
    let log_dir = log_dir(opts, &config);
    // Logs a killed run left behind become complete, indexed files before this run starts.
    let leftovers = format::recover::recover_leftovers(&log_dir);
    let outputs = start_outputs(opts, &config, &setup, &plan, &log_dir, info, &flags)?;
    let sender = outputs.logger.sender().clone();
    log_start_events(&sender, &leftovers, &plan, program.as_ref(), &setup);
    let (hook, pending_injections) = sim
        .as_ref()
        .and_then(|s| injection_hook(s, &opts.inject, &sender))
        .unzip();
    let start = Start {
        setup,
        plan,
        program,
        rig,
        hook,
        paths,
        clock,
    };
    let mut summary = connect_and_run(opts, start, &sender, flags, &outputs, &config.realtime);
    if let Some(p) = &pending_injections {
        summary.rig.extend(unfired_injections(p, &sender));
    }
    drop(sender);
    Ok(Outcome {
        summary: close(summary, outputs, sim),
    })
}

/// The platform config validated into the run's setup, with the homing the command line asks
/// for: none under `--no-home`, and a GRBL controller refused where an axis would home.
fn load_setup(opts: &RunOptions) -> anyhow::Result<(Config, Setup)> {
    let config = match &opts.config {
        Some(p) => Config::load(p)?,
        None => Config::builtin(),
    };
    let mut setup = Setup::new(&config)?;
    if opts.no_home {
        setup.homing = crate::homing::Homing::none();
    } else if !opts.simulate {
        // Under --simulate the virtual controllers (native, with switches) stand in for any
        // driver; a real GRBL board cannot home through this daemon.
        crate::homing::check_drivers(
            &setup.homing,
            [
                setup.links[ControllerId::A].driver.kind(),
                setup.links[ControllerId::B].driver.kind(),
            ],
            setup.config_path(),
        )?;
    }
    setup.notes.push(if opts.no_home {
        "homing: none (--no-home): the counters are trusted as the controllers report them".into()
    } else {
        setup.homing.describe(&setup.axes)
    });
    Ok((config, setup))
}

/// Where the log goes: `--log-dir`, else the config's `[log] dir`, else systemd's
/// `STATE_DIRECTORY`, else `logs`.
fn log_dir(opts: &RunOptions, config: &Config) -> PathBuf {
    opts.log_dir
        .clone()
        .or_else(|| config.log_dir.clone())
        .or_else(|| std::env::var_os("STATE_DIRECTORY").map(PathBuf::from))
        .unwrap_or_else(|| PathBuf::from("logs"))
}

/// What records and shows the run: the logger, and the console and live view it feeds (their
/// taps see the records on the logger thread, never the tick's), with the console's start block.
struct Outputs {
    logger: Logger,
    console: crate::console::Console,
    live: Option<crate::live::Live>,
    block: String,
}

/// Starts the live view (when asked for), the console and the logger that feeds them.
fn start_outputs(
    opts: &RunOptions,
    config: &Config,
    setup: &Setup,
    plan: &RunPlan,
    log_dir: &std::path::Path,
    info: RunInfo,
    flags: &Arc<StopFlags>,
) -> anyhow::Result<Outputs> {
    let scene = format::scene::SceneGeometry::from_axes(&setup.axes);
    let live = match opts.live.or(config.live.addr) {
        Some(addr) => Some(
            crate::live::Live::start(addr, info.start_unix_ns, scene)
                .map_err(|e| live_error(e, opts.live.is_some(), setup))?,
        ),
        None => None,
    };
    let (console, console_tap) = crate::console::Console::start(crate::console::ConsoleOptions {
        verbosity: opts.verbosity,
        status_interval_s: config.status_interval_s,
        duration_s: opts.duration_s,
        flags: flags.clone(),
        terminal: None,
    })
    .context("cannot start the console thread")?;
    let mut taps: Vec<Box<dyn crate::log::LogTap>> = vec![Box::new(console_tap)];
    let live = live.map(|(live, tap)| {
        taps.push(Box::new(tap));
        live
    });
    // Under --fast there is no deadline to protect: the tick waits for the logger, so the log
    // is complete however slow the disk.
    let logger = Logger::start_with(
        log_dir,
        info,
        config.queue_ticks,
        opts.fast,
        crate::log::LogExtras { scene, taps },
    )?;
    let block = crate::console::start_block(
        opts,
        config,
        plan,
        logger.partial_path(),
        live.as_ref().map(crate::live::Live::addr),
    );
    Ok(Outputs {
        logger,
        console,
        live,
        block,
    })
}

/// The first events of the log: leftover logs recovered, the plan, the setup's notes.
fn log_start_events(
    sender: &LogSender,
    leftovers: &[(
        PathBuf,
        Result<format::recover::Recovered, format::recover::RecoverError>,
    )],
    plan: &RunPlan,
    program: Option<&Program>,
    setup: &Setup,
) {
    for (path, r) in leftovers {
        match r {
            Ok(rec) => sender.event(0, Level::Info, format!("leftover log recovered: {rec}")),
            Err(e) => sender.event(
                0,
                Level::Warning,
                format!("leftover log {} not recovered: {e}", path.display()),
            ),
        };
    }
    log_plan_events(sender, plan, program, setup);
}

/// What a run starts from, once loaded and planned.
struct Start {
    setup: Setup,
    plan: RunPlan,
    program: Option<Program>,
    rig: Option<Rig>,
    hook: Option<TickHook>,
    paths: PerController<String>,
    clock: SharedClock,
}

/// Connects both controllers and runs to the end, or the summary of a run that never
/// connected.
fn connect_and_run(
    opts: &RunOptions,
    start: Start,
    sender: &LogSender,
    flags: Arc<StopFlags>,
    outputs: &Outputs,
    realtime: &crate::realtime::RealtimeConfig,
) -> Summary {
    let Start {
        setup,
        plan,
        program,
        rig,
        hook,
        paths,
        clock,
    } = start;
    let peers = if opts.simulate {
        Peers::Virtual { fast: opts.fast }
    } else {
        Peers::Configured
    };
    let connected = open_drivers(&setup, &paths, peers, &clock).and_then(|drivers| {
        Runner::connect(
            plan,
            setup,
            drivers,
            clock,
            sender.clone(),
            flags,
            opts.duration_s,
        )
    });
    let mut runner = match connected {
        Ok(r) => r,
        Err(e) => {
            sender.event(0, Level::Error, e.to_string());
            let mut s = not_started(e);
            s.rig = rig.map(Rig::stop).unwrap_or_default();
            return s;
        }
    };
    let kinds = runner.links().kinds();
    sender.event(
        0,
        Level::Info,
        format!(
            "drivers: controller A {}, controller B {}",
            kinds[ControllerId::A].name(),
            kinds[ControllerId::B].name()
        ),
    );
    if let Some(h) = hook {
        runner.set_hook(h);
    }
    if let Some(p) = program {
        runner.set_program(p);
    }
    if let Some(r) = rig {
        runner.set_rig(r);
    }
    outputs
        .console
        .block(outputs.block.clone() + &crate::console::controllers_line(&paths, kinds));
    // [realtime] on this thread, the one that runs the ticks (daemon::realtime).
    crate::realtime::apply(realtime).log(sender);
    runner.run()
}

/// Closes the log (then its taps: the live view and the console have all there is) and the
/// simulation; a log that cannot be completed makes the run a log fault.
fn close(mut summary: Summary, outputs: Outputs, sim: Option<Simulation>) -> Summary {
    let finished = outputs.logger.finish();
    summary.live_dropped = outputs.live.map(crate::live::Live::finish);
    outputs.console.finish();
    if let Some(s) = sim {
        s.stop();
    }
    match finished {
        Ok(o) => summary.log_path = Some(o.path),
        // The run already ended on this log fault (and says how the axes were left).
        Err(_) if matches!(summary.ending, Ending::LogFault { .. }) => {}
        Err(e) => {
            summary.ending = Ending::LogFault {
                error: format!("{e:#}"),
                stop: summary.ending.to_string(),
            };
        }
    }
    summary
}

/// The summary of a run that never connected.
fn not_started(e: ConnectError) -> Summary {
    Summary {
        sea_time_s: 0.0,
        ticks: 0,
        missed_ticks: 0,
        jitter: crate::stats::Histogram::new(1, 1),
        compute: crate::stats::Histogram::new(1, 1),
        axes: PerAxis::default(),
        log_dropped: 0,
        live_dropped: None,
        retransmits: 0,
        log_path: None,
        rig: Vec::new(),
        ending: Ending::ControllerFault {
            fault: e.to_string(),
            estop: "not needed: nothing moved".into(),
        },
    }
}

#[cfg(test)]
mod tests;
