//! The run's start-up and wiring: the drivers on the controllers' ports, the fault injection
//! hook, the command line's checks, the program, the simulation and the terminal rig, the log's
//! identity and first events, the outputs (logger, console, live view), and [`run`], which ties
//! them to a [`Runner`].

use super::{Runner, TickHook};
use crate::config::Config;
use crate::links::LinkFault;
use crate::log::{LogSender, Logger, RunInfo};
use crate::options::{Injection, RunOptions, StopFlags};
use crate::outcome::{Ending, ExitStatus};
use crate::rig_link::Rig;
use crate::setup::Setup;
use crate::sim::Simulation;
use crate::telemetry::Summary;
use anyhow::Context;
use format::Level;
use format::axes::{AxisId, ControllerId, PerAxis, PerController};
use plan::input::InputError;
use plan::profile::Profile;
use plan::program::Program;
use plan::run_plan::RunPlan;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::Duration;
use stepper::clock::{ManualClock, SharedClock, SystemClock};
use stepper::controller::Controller;
use stepper::driver::{Driver, NativeDriver};
use stepper::grbl::GrblDriver;
use stepper::transport::SerialTransport;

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

/// Under `--fast`, something must end the run: `--duration-s`, a campaign, or a recording (a
/// replay, by `--replay` or a profile's `[source]`, ends with it). Checked once the profile is
/// read, since only its text says whether it replays; still before anything moves.
fn check_fast_end(opts: &RunOptions, plan: &RunPlan) -> Result<(), plan::input::CommandLineError> {
    if opts.fast
        && opts.duration_s.is_none()
        && opts.campaign.is_none()
        && plan.source.replay().is_none()
    {
        // Nothing would end it: no operator watches a run on simulated time, and its log grows
        // as fast as the machine can run ticks.
        return Err(plan::input::CommandLineError::new(
            "--fast needs --duration-s (or --campaign): a run on simulated time has no end of \
             its own, and its log would grow as fast as the machine runs ticks (a replay ends \
             with its recording)",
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
        let profile = match &opts.replay {
            Some(file) => Profile::for_replay(file)?,
            None => Profile::load(&opts.profile)?,
        };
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
        Some(Simulation::start_with_plant(
            &setup.axes,
            &setup.plant,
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
    (start_unix_ns, sim): (u64, Option<&Simulation>),
) -> anyhow::Result<Option<Rig>> {
    let neutral = |a: AxisId| setup.axes[a].config().neutral_m_or_rad;
    let rig_opts = crate::rig_link::RigOptions {
        feed: config.rig.feed.clone(),
        terminal: config.rig.terminal.clone(),
        sim_terminal: opts
            .sim_terminal
            .then(|| config.rig.sim_terminal.unwrap_or_default()),
        sensor: config.rig.sensor.clone(),
        plate: sim.map(Simulation::plate_fn),
        period: setup.period,
        continuous: PerAxis::from_fn(|a: AxisId| setup.axes[a].is_continuous()),
    };
    Rig::start(
        &rig_opts,
        clock,
        start_unix_ns,
        rig::feed::PlatformPose {
            level_m: neutral(AxisId::Level),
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
    check_fast_end(opts, &plan)?;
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
    let rig = start_rig(
        opts,
        &config,
        &setup,
        &clock,
        (info.start_unix_ns, sim.as_ref()),
    )?;
    let log_dir = log_dir(opts, &config);
    // Logs a killed run left behind become complete, indexed files before this run starts.
    let leftovers = format::recover::recover_leftovers(&log_dir);
    let planned = (&plan, program.as_ref());
    let outputs = start_outputs(opts, &config, &setup, planned, &log_dir, info, &flags)?;
    let sender = outputs.logger.sender().clone();
    log_start_events(&sender, &leftovers, &plan, program.as_ref(), &setup);
    if !opts.simulate {
        for w in identity_warnings(&setup) {
            sender.event(0, Level::Warning, w);
        }
    }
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
/// for: none under `--no-home`, and a homing mode refused where the controller's driver cannot
/// do it (`homing::check_drivers`).
fn load_setup(opts: &RunOptions) -> anyhow::Result<(Config, Setup)> {
    let config = match &opts.config {
        Some(p) => Config::load(p)?,
        None => Config::builtin(),
    };
    let mut setup = Setup::new(&config)?;
    if opts.no_home {
        setup.without_homing();
    } else {
        // Under --simulate the virtual controllers (native, with switches) stand in for any
        // driver, and home a GRBL board's axes with HM.
        crate::homing::check_drivers(
            &setup.homing,
            [
                setup.links[ControllerId::A].driver.kind(),
                setup.links[ControllerId::B].driver.kind(),
            ],
            &setup.axes,
            setup.config_path(),
            opts.simulate,
        )?;
        if opts.simulate {
            setup.homing = setup.homing.simulated(&setup.axes);
        }
    }
    if opts.fast {
        // Simulated time has no deadline to protect, and the virtual controllers answer on the
        // loop's clock, which a pipelined tick moves on before they answer: the ack would
        // report a later time than its frame's, and the run would not repeat bit for bit.
        for (_, l) in setup.links.iter_mut() {
            l.pipeline = false;
        }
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

/// The topics this run writes beside [`format::Topic::ALL`]: a terminal's link status, a
/// campaign's segments, a sensor's samples, a polled controller's status (the live view
/// advertises them before a client connects).
fn optional_topics(
    opts: &RunOptions,
    config: &Config,
    setup: &Setup,
    program: Option<&Program>,
) -> Vec<format::Topic> {
    use format::Topic;
    let mut topics = Vec::new();
    if config.rig.terminal.is_some() || opts.sim_terminal {
        topics.push(Topic::TerminalLink);
    }
    if program.is_some() {
        topics.push(Topic::CampaignSegment);
    }
    if config.rig.sensor.is_some() {
        topics.push(Topic::PlatformMeasured);
    }
    // Under --simulate every controller is a native virtual one.
    for c in format::axes::ControllerId::ALL {
        if !opts.simulate && setup.links[c].driver.grbl().is_some() {
            topics.push(Topic::controller_status(c));
        }
    }
    topics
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
    (plan, program): (&RunPlan, Option<&Program>),
    log_dir: &std::path::Path,
    info: RunInfo,
    flags: &Arc<StopFlags>,
) -> anyhow::Result<Outputs> {
    let scene = format::scene::SceneGeometry::from_axes(&setup.axes);
    let live = match opts.live.or(config.live.addr) {
        Some(addr) => Some(
            crate::live::Live::start(
                addr,
                info.start_unix_ns,
                scene,
                &optional_topics(opts, config, setup, program),
            )
            .map_err(|e| live_error(e, opts.live.is_some(), setup))?,
        ),
        None => None,
    };
    let (console, console_tap) = crate::console::Console::start(crate::console::ConsoleOptions {
        verbosity: opts.verbosity,
        status_interval_s: config.status_interval_s,
        // A campaign's run phase: its length less the ramp-in (`Runner::set_program`).
        timeline: crate::console::Timeline::of(
            setup,
            opts.duration_s.or_else(|| {
                let d = program.and_then(Program::duration_s)?;
                Some((d - setup.ramp_s).max(0.0))
            }),
        ),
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
        (plan, program),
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

/// One warning per native controller of `setup` without `identity` (for a real controller:
/// under `--simulate` the virtual controllers' names are checked anyway): any controller that
/// answers on its port is accepted, so swapped ports go unnoticed until a homing or travel
/// check happens to trip.
pub fn identity_warnings(setup: &Setup) -> Vec<String> {
    ControllerId::ALL
        .into_iter()
        .filter(|&c| {
            let d = &setup.links[c].driver;
            d.grbl().is_none() && d.identity().is_none()
        })
        .map(|c| {
            format!(
                "controllers.{k}: no identity: whatever controller answers on {p} is taken for \
                 controller {n} (swapped ports show only when a homing or travel check happens \
                 to trip); set controllers.{k}.identity to the name its ID reports",
                k = c.key(),
                p = setup.links[c].port,
                n = c.name()
            )
        })
        .collect()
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
    let (links, period) = (setup.links.clone(), setup.period);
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
    outputs.console.block(
        outputs.block.clone()
            + &crate::console::controllers_line(&paths, kinds)
            + &crate::console::exchange_lines(&links, period, kinds),
    );
    // [realtime] on this thread, the one that runs the ticks (daemon::realtime).
    crate::realtime::apply(realtime).log(sender);
    if !opts.fast {
        // The run's own helpers (virtual controllers, logger, live view, console) wait for the
        // tick on a busy CPU, not it for them; on simulated time there is no deadline.
        crate::realtime::lower_helpers().log(sender);
    }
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
        simulated_time: false,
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
