//! Safety on a real platform (issue 10): every fault stops every axis, resumption after a gap
//! and park stay within the limits and end where they should, bad values end with exit 2.
//! Library-level tests drive the real runner and the real serial path over pty pairs against
//! virtual controllers on a manual clock; binary-level tests run `platformd --simulate`.

use crate::util::{
    SimController, files_ending, platformd_bin, pty_lock, read_log, temp_dir, workspace_root,
};
use daemon::config::Config;
use daemon::log::Logger;
use daemon::options::StopFlags;
use daemon::outcome::Ending;
use daemon::runner::{ConnectError, Peers, Runner, open_drivers};
use daemon::setup::Setup;
use daemon::sim::Simulation;
use format::Phase;
use format::Topic;
use format::axes::{AxisId, ControllerId, PerController};
use std::path::Path;
use std::process::Command;
use std::sync::Arc;
use std::time::Duration;
use stepper::clock::ManualClock;
use stepper::planner::TickLimits;
use stepper::protocol::AxisStatus;
use stepper::virtual_controller::Fault;

fn plan_and_setup() -> (plan::run_plan::RunPlan, Setup, Config) {
    let profile = plan::profile::Profile::load(&workspace_root().join("configs/storm.toml"))
        .expect("profile");
    let config = Config::builtin();
    let plan = plan::run_plan::RunPlan::new(profile, config.platform.clone()).expect("plan");
    (plan, Setup::new(&config).expect("setup"), config)
}

fn logger(name: &str, plan: &plan::run_plan::RunPlan) -> Logger {
    crate::util::test_logger(name, plan).0
}

/// The real runner on a manual clock against virtual controllers over ptys (no line pacing:
/// they share the loop's simulated time), with its simulation, logger and clock.
fn run_on_manual_clock(
    name: &str,
    plan: plan::run_plan::RunPlan,
    setup: Setup,
) -> (
    Runner<ManualClock, Box<dyn stepper::driver::Driver + Send>>,
    Simulation,
    Logger,
    ManualClock,
) {
    let clock = ManualClock::new();
    let sim = Simulation::start(
        &setup.axes,
        PerController([None, None]),
        Some(Arc::new(clock.clone())),
    )
    .expect("sim");
    let drivers = open_drivers(
        &setup,
        &sim.paths,
        Peers::Virtual { fast: true },
        &(Arc::new(clock.clone()) as stepper::clock::SharedClock),
    )
    .expect("drivers");
    let log = logger(name, &plan);
    let runner = Runner::connect(
        plan,
        setup,
        drivers,
        clock.clone(),
        log.sender().clone(),
        Arc::new(StopFlags::default()),
        None,
    )
    .expect("connect");
    (runner, sim, log, clock)
}

// Issue 10.1: a controller that stops answering gets emergency stops until it confirms; when
// it comes back it is e-stopped (drivers off), not running its queued moves, and the summary
// says truthfully who confirmed. Before: no ES reached the faulted controller, which came back
// enabled, while the summary claimed both.
#[test]
fn a_frozen_controller_that_comes_back_is_emergency_stopped() {
    let _pty = pty_lock();
    let (plan, setup, _) = plan_and_setup();
    let (mut runner, sim, log, _) = run_on_manual_clock("safety_freeze", plan, setup);
    while runner.phase() != Phase::Run {
        assert!(runner.step().expect("tick"));
    }
    let a = sim.controllers[ControllerId::A].clone();
    assert!(a.snapshot().axes[0].status.0 & AxisStatus::ENABLED != 0);
    a.inject(Fault::Stall);
    // Comes back 4.5 s later (wall time): after the link fault (3 failed calls of 2 x 500 ms),
    // within the 3 s the daemon keeps sending ES.
    let resumer = {
        let a = a.clone();
        std::thread::spawn(move || {
            std::thread::sleep(Duration::from_millis(4500));
            a.inject(Fault::Resume);
        })
    };
    let summary = runner.run();
    resumer.join().expect("resumer");
    let text = summary.ending.to_string();
    assert!(
        matches!(summary.ending, Ending::ControllerFault { .. }),
        "{text}"
    );
    assert!(text.contains("A confirmed, B confirmed"), "{text}");
    for (slot, ax) in a.snapshot().axes.iter().enumerate() {
        assert_eq!(
            ax.status.0 & AxisStatus::ENABLED,
            0,
            "controller A axis {slot} still enabled after the fault"
        );
    }
    drop(log.finish());
    sim.stop();
}

// Issue 10.3: after the daemon was frozen (2 s gap), the planners restart at rest from the
// reported positions, so the first frame after the gap asks for at most one tick's worth of
// acceleration. Before: they resumed at their old velocity (up to 8x the limit).
#[test]
fn resuming_after_a_gap_starts_from_rest_within_the_acceleration_limit() {
    let _pty = pty_lock();
    let (plan, setup, _) = plan_and_setup();
    let limits =
        AxisId::ALL.map(|a| TickLimits::new(&setup.axes[a], setup.period).expect("limits"));
    let (mut runner, sim, log, clock) = run_on_manual_clock("safety_gap", plan, setup);
    while runner.phase() != Phase::Run {
        assert!(runner.step().expect("tick"));
    }
    // Well into the motion, so every axis moves.
    for _ in 0..700 {
        runner.step().expect("tick");
    }
    let mut moving = 0;
    for gap in 0..5 {
        let before = *runner.record();
        clock.advance(Duration::from_millis(2000 + 130 * gap));
        runner.step().expect("tick after the gap");
        let r = *runner.record();
        assert!(r.skipped_before >= 99, "{}", r.skipped_before);
        for a in AxisId::ALL {
            let ax = r.axes[a.index()];
            // The controller rested at the last command before the gap (with the pipelined
            // exchange this tick's feedback is the ack of that frame, sent while it moved).
            let d = ax.command_usteps - before.axes[a.index()].command_usteps;
            let lim = limits[a.index()].max_usteps_per_tick2;
            assert!(
                d.abs() <= lim,
                "{a}: first step after the gap {d} microsteps from rest, limit {lim}"
            );
            moving += usize::from(d != 0);
        }
        for _ in 0..50 {
            runner.step().expect("tick");
        }
    }
    assert!(moving > 0, "the axes never moved after a gap");
    drop(runner);
    drop(log.finish());
    sim.stop();
}

// Issue 10.5: a controller reporting a position outside travel is refused, naming the axis,
// its position and its travel. Before: move-to-start skipped itself and the planner clamped.
#[test]
fn a_start_outside_travel_is_refused() {
    let _pty = pty_lock();
    let (_, mut setup, _) = plan_and_setup();
    // Trusted counters (--no-home): a homed axis's counter is made true by homing instead
    // (tests/homing.rs), so only an axis that is not homed is refused here.
    setup.homing = daemon::homing::Homing::none();
    let clock = ManualClock::new();
    let (drivers, _controllers) = crate::util::virtual_drivers(&setup, &clock, |c, cfg| {
        if c == ControllerId::A {
            // The lift sits 10 mm above its travel (800 microsteps per mm).
            cfg.axes[1].counter_start_usteps = 85 * 800;
            cfg.axes[1].physical_start_usteps = 85 * 800;
        }
    });
    let (plan, _, _) = plan_and_setup();
    let log = logger("safety_travel", &plan);
    let r = Runner::connect(
        plan,
        setup,
        drivers,
        clock,
        log.sender().clone(),
        Arc::new(StopFlags::default()),
        None,
    );
    match r {
        Err(e @ ConnectError::OutsideTravel { .. }) => {
            let m = e.to_string();
            assert!(
                m.contains("lift reports 85.0000 mm") && m.contains("0.0000 .. 75.0000 mm"),
                "{m}"
            );
        }
        Err(e) => panic!("wrong refusal: {e}"),
        Ok(_) => panic!("a start outside travel was accepted"),
    }
    drop(log.finish());
}

fn write_config(dir: &Path, text: &str) -> std::path::PathBuf {
    let p = dir.join("platform.toml");
    std::fs::write(&p, text).expect("write config");
    p
}

// Issue 10.4: with a short ramp the park starts from the current velocity and, in real time,
// ends with every controller reporting exactly neutral; no command in any phase exceeds the
// speed or acceleration limit. Before: park started from rest while the axes moved (1.5x the
// acceleration limit) and ended 1-12 microsteps short.
#[test]
fn park_after_a_short_ramp_ends_exactly_at_neutral_within_the_limits() {
    let dir = temp_dir("safety_park");
    // The virtual lines are paced in real time; on a shared 2-core machine a controller thread
    // is sometimes late three ticks in a row: tolerate that here, this test is about the park.
    let cfg = write_config(&dir, "ramp_s = 0.3\n[link]\nfault_after = 10\n");
    let out = Command::new(platformd_bin())
        .args(["--profile"])
        .arg(workspace_root().join("configs/storm.toml"))
        .arg("--config")
        .arg(&cfg)
        // Real time: no homing phase (25 s at half speed), this test is about the park.
        .args(["--simulate", "--no-home", "--duration-s", "2", "--log-dir"])
        .arg(&dir)
        .output()
        .expect("platformd runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("parked at neutral"), "{stdout}");
    let logs = files_ending(&dir, ".mcap");
    let log = read_log(&logs[0], false);
    let setup = Setup::new(&Config::load(&cfg).expect("config")).expect("setup");
    let cmds: Vec<_> = log.topic(Topic::PlatformCommand).collect();
    let fbs: Vec<_> = log.topic(Topic::PlatformFeedback).collect();
    // After skipped ticks the controllers had come to rest: the next step counts from rest.
    let resumed: Vec<bool> = log
        .topic(Topic::Tick)
        .map(|m| m.json["skipped_before"].as_u64().unwrap_or(0) > 0)
        .collect();
    assert_eq!(resumed.len(), cmds.len());
    for a in AxisId::ALL {
        let lim = TickLimits::new(&setup.axes[a], setup.period).expect("limits");
        let n: Vec<i64> = cmds
            .iter()
            .map(|m| m.json[a.name()]["usteps"].as_i64().expect("usteps"))
            .collect();
        let mut prev_d = 0;
        for k in 1..n.len() {
            let d = n[k] - n[k - 1];
            if resumed[k] {
                // The controller rested at its last command during the gap.
                prev_d = 0;
            }
            assert!(
                d.abs() <= lim.max_usteps_per_tick,
                "{a} speed at tick {k}: {d}"
            );
            assert!(
                (d - prev_d).abs() <= lim.max_usteps_per_tick2,
                "{a} acceleration at tick {k}: {} > {}",
                d - prev_d,
                lim.max_usteps_per_tick2
            );
            prev_d = d;
        }
        let last = fbs.last().expect("feedback").json[a.name()]["usteps"]
            .as_i64()
            .expect("usteps");
        assert_eq!(
            last,
            setup.axes[a].neutral_usteps(),
            "{a} reported at the end"
        );
    }
}

// Issue 10.10: ramp_s = 0 ends (before: it never left the ramp-in and ran forever).
#[test]
fn a_zero_ramp_run_ends() {
    let dir = temp_dir("safety_zero_ramp");
    let cfg = write_config(&dir, "ramp_s = 0.0\n");
    let out = Command::new(platformd_bin())
        .args(["--profile"])
        .arg(workspace_root().join("configs/calm.toml"))
        .arg("--config")
        .arg(&cfg)
        .args(["--simulate", "--fast", "--duration-s", "2", "--log-dir"])
        .arg(&dir)
        .output()
        .expect("platformd runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}");
    // The run phase lasts the duration; sea time ends there (plus the tick it ended on).
    let sea: f64 = stdout
        .split("sea time ")
        .nth(1)
        .and_then(|s| s.split(' ').next())
        .and_then(|s| s.parse().ok())
        .expect("sea time in the summary");
    assert!((2.0..2.1).contains(&sea), "{stdout}");
    assert_eq!(crate::util::audit_logs_in(&dir), 1);
}

// Issue 10.9: a tick rate without a period is bad input (exit 2), not a panic (exit 101).
#[test]
fn tick_rates_without_a_period_exit_2() {
    let dir = temp_dir("safety_tick_hz");
    for hz in ["1e-20", "1e300"] {
        let cfg = write_config(&dir, &format!("tick_hz = {hz}\n"));
        let out = Command::new(platformd_bin())
            .args(["--profile"])
            .arg(workspace_root().join("configs/calm.toml"))
            .arg("--config")
            .arg(&cfg)
            .args(["--simulate", "--fast", "--duration-s", "1", "--log-dir"])
            .arg(&dir)
            .output()
            .expect("platformd runs");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "tick_hz = {hz}: {stderr}");
        assert!(stderr.contains("tick_hz"), "{stderr}");
    }
    assert!(files_ending(&dir, ".mcap").is_empty());
}

// Issue 10.7: with the two controllers' ports swapped, the identity check refuses the run
// naming what the controller reports (exit 3) before anything moves; wired right, it runs.
// Before: the identity was discarded and the run died on an out-of-travel error.
#[test]
fn swapped_controllers_are_refused_by_their_identity() {
    let dir = temp_dir("safety_identity");
    let ll = SimController::start(&["--axes", "level,lift"]);
    let sr = SimController::start(&["--axes", "swing,rotary"]);
    let cfg = |a: &str, b: &str| {
        write_config(
            &dir,
            &format!(
                "ramp_s = 0.3\n[link]\nfault_after = 10\n[controllers.a]\nport = \"{a}\"\nidentity = \"sim-level-lift\"\n\
                 [controllers.b]\nport = \"{b}\"\nidentity = \"sim-swing-rotary\"\n"
            ),
        )
    };
    let run = |cfg: &Path| {
        Command::new(platformd_bin())
            .args(["--profile"])
            .arg(workspace_root().join("configs/calm.toml"))
            .arg("--config")
            .arg(cfg)
            // Real time against separate processes: this test is about identity, not homing.
            .args(["--no-home", "--duration-s", "0.5", "--log-dir"])
            .arg(&dir)
            .output()
            .expect("platformd runs")
    };
    let o = run(&cfg(&sr.path, &ll.path));
    let out = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(3), "{out}");
    assert!(
        out.contains("controller A: identifies as sim-swing-rotary")
            && out.contains("check the wiring"),
        "{out}"
    );
    let o = run(&cfg(&ll.path, &sr.path));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{out}");
    assert!(out.contains("parked at neutral"), "{out}");
    assert!(crate::util::audit_logs_in(&dir) >= 1);
}
