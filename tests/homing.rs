//! Homing (issue 10.8): the real binary homes every axis whose config homes it before
//! move-to-start, over the pty loopback against the virtual controllers; a switch that never
//! trips ends in the homing timeout (exit 3, every controller e-stopped and confirmed);
//! `--no-home` skips it; a GRBL controller cannot home; and at library level a controller
//! whose counter is wrong at power-up reads right after homing.

use crate::util::{LogContents, workspace_root};
use crate::util::{audit_logs_in, files_ending, platformd_bin, pty_lock, read_log, temp_dir};
use daemon::config::Config;
use daemon::setup::Setup;
use format::Phase;
use format::axes::{AxisId, ControllerId};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::Arc;
use stepper::clock::ManualClock;

fn run(dir: &Path, config: Option<&Path>, extra: &[&str]) -> Output {
    let mut cmd = Command::new(platformd_bin());
    cmd.arg("--profile")
        .arg(workspace_root().join("configs/calm.toml"));
    if let Some(c) = config {
        cmd.arg("--config").arg(c);
    }
    cmd.args(["--simulate", "--fast", "--duration-s", "1", "--log-dir"])
        .arg(dir)
        .args(extra)
        .output()
        .expect("platformd runs")
}

fn texts(out: &Output) -> (String, String) {
    (
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn the_log(dir: &Path) -> LogContents {
    let logs = files_ending(dir, ".mcap");
    assert_eq!(logs.len(), 1, "{logs:?}");
    read_log(&logs[0], false)
}

fn events(log: &LogContents) -> Vec<String> {
    log.topic(format::Topic::Events)
        .map(|m| m.json["message"].as_str().unwrap_or("").to_owned())
        .collect()
}

fn phases(log: &LogContents) -> Vec<String> {
    log.topic(format::Topic::PlatformTarget)
        .map(|m| m.json["phase"].as_str().unwrap_or("").to_owned())
        .collect()
}

fn feedback(log: &LogContents, a: AxisId) -> Vec<i64> {
    log.topic(format::Topic::PlatformFeedback)
        .map(|m| m.json[a.name()]["usteps"].as_i64().expect("usteps"))
        .collect()
}

fn write_config(dir: &Path, text: &str) -> PathBuf {
    let p = dir.join("platform.toml");
    std::fs::write(&p, text).expect("write config");
    p
}

#[test]
fn a_run_homes_every_homed_axis_then_moves_to_start() {
    let dir = temp_dir("homing_run");
    let out = run(&dir, None, &[]);
    let (stdout, stderr) = texts(&out);
    assert!(out.status.success(), "{stdout}\n{stderr}");
    assert!(stdout.contains("parked at neutral"), "{stdout}");
    let log = the_log(&dir);
    let ev = events(&log);
    let setup = Setup::new(&Config::builtin()).expect("setup");
    for a in [AxisId::Level, AxisId::Lift, AxisId::Swing] {
        let lo = setup.axes[a].travel_min_usteps().expect("travel ends");
        let want = format!("homed {a} after");
        let e = ev.iter().find(|e| e.starts_with(&want)).unwrap_or_else(|| {
            panic!("no `{want}` event in {ev:#?}");
        });
        assert!(e.contains(&format!("({lo} microsteps)")), "{e}");
    }
    assert!(!ev.iter().any(|e| e.starts_with("homed rotary")), "{ev:#?}");
    assert!(
        ev.iter()
            .any(|e| e.starts_with("homing done in") && e.ends_with("moving to the start pose")),
        "{ev:#?}"
    );
    // The log starts with the homing phase, then move-to-start.
    let ph = phases(&log);
    let homing = ph.iter().take_while(|p| *p == "homing").count();
    assert!(homing > 10, "{homing} homing ticks");
    assert_eq!(ph[homing], "move_to_start");
    assert!(!ph[homing..].iter().any(|p| p == "homing"));
    for a in AxisId::ALL {
        let fb = feedback(&log, a);
        // Every homed axis runs down (never up) and ends on its switch at travel_min; the
        // rotary table holds.
        match setup.homing.axes[a] {
            Some(h) => {
                assert!(
                    fb[..homing].windows(2).all(|w| w[1] <= w[0]),
                    "{a} moved up"
                );
                assert_eq!(fb[homing - 1], h.home_usteps, "{a} after homing");
                assert_eq!(fb[0], setup.axes[a].neutral_usteps(), "{a} powered up");
            }
            None => assert!(fb[..=homing].iter().all(|&p| p == fb[0]), "{a} moved"),
        }
        assert_eq!(
            *fb.last().expect("feedback"),
            setup.axes[a].neutral_usteps(),
            "{a} at the end"
        );
    }
    assert_eq!(audit_logs_in(&dir), 1);
}

#[test]
fn a_switch_that_never_trips_ends_in_the_homing_timeout_with_every_axis_stopped() {
    let dir = temp_dir("homing_timeout");
    let cfg = write_config(&dir, "[homing]\ntimeout_s = 3\n");
    let out = run(&dir, Some(&cfg), &["--inject-fault", "a:dead-switch@0"]);
    let (stdout, stderr) = texts(&out);
    assert_eq!(out.status.code(), Some(3), "{stdout}\n{stderr}");
    assert!(
        stdout.contains("homing timed out after 3.00 s (homing.timeout_s = 3.0)"),
        "{stdout}"
    );
    // Controller A's axes never reach a switch; B's swing homes in 3.75 s, after the timeout.
    for a in ["level", "lift", "swing"] {
        assert!(stdout.contains(&format!("{a} not homed")), "{stdout}");
    }
    assert!(
        stdout.contains("emergency stop: A confirmed, B confirmed"),
        "{stdout}"
    );
    let log = the_log(&dir);
    let ev = events(&log);
    assert!(
        ev.last().is_some_and(|e| e.contains("homing timed out")),
        "{ev:#?}"
    );
    assert!(phases(&log).iter().all(|p| p == "homing"));
    // The level ran on past where its switch should have tripped.
    let lo = Setup::new(&Config::builtin()).expect("setup").axes[AxisId::Level]
        .travel_min_usteps()
        .expect("travel");
    let fb = feedback(&log, AxisId::Level);
    assert!(fb.windows(2).all(|w| w[1] <= w[0]));
    assert!(*fb.last().expect("fb") > lo, "3 s at 8 mm/s from 200 mm");
    audit_logs_in(&dir);
}

#[test]
fn no_home_skips_homing() {
    let dir = temp_dir("homing_skipped");
    let out = run(&dir, None, &["--no-home"]);
    let (stdout, stderr) = texts(&out);
    assert!(out.status.success(), "{stdout}\n{stderr}");
    let log = the_log(&dir);
    let ev = events(&log);
    assert!(
        ev.iter()
            .any(|e| e.starts_with("setup: homing: none (--no-home)")),
        "{ev:#?}"
    );
    assert!(!ev.iter().any(|e| e.starts_with("homed ")), "{ev:#?}");
    let ph = phases(&log);
    assert_eq!(ph[0], "move_to_start");
    assert!(!ph.iter().any(|p| p == "homing"));
    audit_logs_in(&dir);
}

#[test]
fn an_axis_configured_not_to_home_holds_while_the_others_home() {
    let dir = temp_dir("homing_partial");
    let cfg = write_config(&dir, "[axes.level]\nhome = \"none\"\n");
    let out = run(&dir, Some(&cfg), &[]);
    let (stdout, stderr) = texts(&out);
    assert!(out.status.success(), "{stdout}\n{stderr}");
    let log = the_log(&dir);
    let ev = events(&log);
    assert!(!ev.iter().any(|e| e.starts_with("homed level")), "{ev:#?}");
    assert!(ev.iter().any(|e| e.starts_with("homed lift")), "{ev:#?}");
    let homing = phases(&log).iter().take_while(|p| *p == "homing").count();
    let level = feedback(&log, AxisId::Level);
    assert!(level[..=homing].iter().all(|&p| p == level[0]));
    audit_logs_in(&dir);
}

// A GRBL board homes with its own cycle (`home = "grbl"`), never with HM: the default
// "lower-switch" on its axes is refused at setup (exit 2) naming the key and the ways out.
#[test]
fn a_grbl_controller_homed_with_hm_is_refused_at_setup() {
    let dir = temp_dir("homing_grbl");
    let cfg = write_config(
        &dir,
        "[controllers.a]\ndriver = \"grbl\"\nport = \"/dev/null-platformd-none\"\n",
    );
    let run = |extra: &[&str]| {
        Command::new(platformd_bin())
            .arg("--profile")
            .arg(workspace_root().join("configs/calm.toml"))
            .arg("--config")
            .arg(&cfg)
            .args(["--duration-s", "1", "--log-dir"])
            .arg(&dir)
            .args(extra)
            .output()
            .expect("platformd runs")
    };
    let out = run(&[]);
    let (stdout, stderr) = texts(&out);
    assert_eq!(out.status.code(), Some(2), "{stdout}\n{stderr}");
    assert!(
        stderr.contains("axes.level.home")
            && stderr.contains("GRBL board does not speak")
            && stderr.contains("axes.level.home = \"grbl\"")
            && stderr.contains("--no-home"),
        "{stderr}"
    );
    // With --no-home setup passes, and the next check is the missing port (still exit 2).
    let out = run(&["--no-home"]);
    let (_, stderr) = texts(&out);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(!stderr.contains("home"), "{stderr}");
    assert!(stderr.contains("does not exist"), "{stderr}");
    assert!(files_ending(&dir, ".mcap").is_empty());
    // GRBL's cycle on one of the board's two axes with switches, or on a native controller:
    // refused too, naming the key.
    for (text, key) in [
        (
            "[axes.level]\nhome = \"grbl\"\n[controllers.a]\ndriver = \"grbl\"\nport = \"/dev/null-platformd-none\"\n",
            "axes.lift.home",
        ),
        ("[axes.swing]\nhome = \"grbl\"\n", "axes.swing.home"),
    ] {
        let cfg = write_config(&dir, text);
        let out = Command::new(platformd_bin())
            .arg("--profile")
            .arg(workspace_root().join("configs/calm.toml"))
            .arg("--config")
            .arg(&cfg)
            .args(["--duration-s", "1", "--log-dir"])
            .arg(&dir)
            .output()
            .expect("platformd runs");
        let (stdout, stderr) = texts(&out);
        assert_eq!(out.status.code(), Some(2), "{stdout}\n{stderr}");
        assert!(stderr.contains(key), "{key}: {stderr}");
    }
    assert!(files_ending(&dir, ".mcap").is_empty());
}

// A controller powered up with its counter off from where the axis is (as after a power cycle
// that moved nothing, or an axis moved by hand): homing makes the counter true, so the park
// ends physically at neutral. Without homing the same run would park the axis where the
// counter, not the axis, reads neutral.
#[test]
fn homing_makes_a_wrong_counter_true_before_the_motion() {
    let _pty = pty_lock();
    let profile =
        plan::profile::Profile::load(&workspace_root().join("configs/calm.toml")).expect("profile");
    let mut config = Config::builtin();
    config.ramp_s = 1.0;
    let plan = plan::run_plan::RunPlan::new(profile, config.platform.clone()).expect("plan");
    let setup = Setup::new(&config).expect("setup");
    let clock = ManualClock::new();
    // Counters read 3000 microsteps above where the axes are (rotary: not homed, left true).
    let offset = [3000i64, 3000, 3000, 0];
    let (drivers, ctls) = crate::util::virtual_drivers(&setup, &clock, |c, cfg| {
        for (slot, ax) in c.axes().into_iter().enumerate() {
            cfg.axes[slot].counter_start_usteps += offset[ax.index()];
        }
    });
    let (logger, dir) = crate::util::test_logger("homing_counter", &plan);
    let mut runner = daemon::runner::Runner::connect(
        plan,
        setup.clone(),
        drivers,
        clock,
        logger.sender().clone(),
        Arc::new(daemon::options::StopFlags::default()),
        Some(1.0),
    )
    .expect("connect");
    assert_eq!(runner.phase(), Phase::Homing);
    while runner.phase() == Phase::Homing {
        assert!(runner.step().expect("homing tick"));
    }
    for c in ControllerId::ALL {
        let snap = ctls[c.index()].snapshot();
        for (slot, a) in c.axes().into_iter().enumerate() {
            let ax = snap.axes[slot];
            if a == AxisId::Rotary {
                continue;
            }
            assert_eq!(
                ax.counter_usteps, ax.physical_usteps,
                "{a} counter after homing"
            );
            assert_eq!(
                Some(ax.counter_usteps),
                setup.axes[a].travel_min_usteps(),
                "{a}"
            );
        }
    }
    let summary = runner.run();
    assert_eq!(
        summary.ending,
        daemon::outcome::Ending::Parked,
        "{}",
        summary.ending
    );
    for c in ControllerId::ALL {
        let snap = ctls[c.index()].snapshot();
        for (slot, a) in c.axes().into_iter().enumerate() {
            assert_eq!(
                snap.axes[slot].physical_usteps,
                setup.axes[a].neutral_usteps(),
                "{a} physically at neutral after the park"
            );
        }
    }
    drop(logger.finish());
    assert_eq!(audit_logs_in(&dir), 1);
}
