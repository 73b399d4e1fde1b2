//! The fault table of docs/daemon.md, measured (issue 10 "done when"): each fault is made for
//! real, and the test prints what it measured: how long detection took, what state each
//! controller is left in (queried from the controller itself after the daemon has exited, where
//! the controller outlives the daemon), and the exit status. It asserts the documented exit
//! status and end state, so the table cannot drift from the code.
//!
//! `cargo test -p platformd --test tests fault_table -- --nocapture --test-threads 1`
//!
//! Real-time rows run the daemon against `platformd sim-controller` processes (their own pty,
//! the line paced at 115200 baud), freeze (SIGSTOP) or kill (SIGKILL) one mid-run, then query
//! both with the protocol's `QP`; the "not at neutral" row runs the library runner against a
//! virtual controller whose step-rate ceiling is too low to follow.

use crate::util::workspace_root;
use crate::util::{
    LogContents, SimController, files_ending, platformd_bin, pty_lock, read_log, temp_dir,
};
use format::axes::ControllerId;
use std::path::Path;
use std::process::{Child, Command, Output, Stdio};
use std::sync::Arc;
use std::time::Duration;
use stepper::controller::{Controller, LinkConfig};
use stepper::protocol::AxisStatus;
use stepper::transport::SerialTransport;

/// A `platformd sim-controller --axes A,B --baud 115200` process (`util::SimController`).
type Sim = SimController;

fn sim(axes: &str) -> Sim {
    SimController::start(&["--axes", axes, "--baud", "115200"])
}

impl SimController {
    /// What the controller reports now, as `ENABLED|ESTOP|...` per axis.
    fn state(&self) -> String {
        let t = match SerialTransport::open(&self.path, 115_200) {
            Ok(t) => t,
            Err(e) => return format!("gone ({e})"),
        };
        let link = LinkConfig {
            reply_timeout: Duration::from_millis(200),
            ..LinkConfig::default()
        };
        let mut ctl = Controller::new(t, link);
        // A controller that was frozen answers the lines sent to it meanwhile first: a reply
        // of those may carry this query's sequence number.
        let mut last = String::new();
        for _ in 0..10 {
            match ctl.query() {
                Ok(fb) => return fb.status.map(flags).join(" / "),
                Err(e) => last = e.to_string(),
            }
        }
        format!("no answer ({last})")
    }
}

fn flags(s: AxisStatus) -> String {
    let names = [
        (AxisStatus::ENABLED, "ENABLED"),
        (AxisStatus::MOVING, "MOVING"),
        (AxisStatus::HOMED, "HOMED"),
        (AxisStatus::LIMIT_MIN, "LIMIT_MIN"),
        (AxisStatus::LIMIT_MAX, "LIMIT_MAX"),
        (AxisStatus::ESTOP, "ESTOP"),
    ];
    let on: Vec<&str> = names
        .iter()
        .filter(|(m, _)| s.has(*m))
        .map(|(_, n)| *n)
        .collect();
    if on.is_empty() {
        "disabled".into()
    } else {
        on.join("|")
    }
}

fn config(dir: &Path, a: &Sim, b: &Sim, extra: &str) -> std::path::PathBuf {
    let p = dir.join("platform.toml");
    std::fs::write(
        &p,
        format!(
            "ramp_s = 1.0\n{extra}\n[controllers.a]\nport = \"{}\"\n[controllers.b]\nport = \"{}\"\n",
            a.path, b.path
        ),
    )
    .expect("config");
    p
}

fn spawn(cfg: &Path, dir: &Path, extra: &[&str]) -> Child {
    Command::new(platformd_bin())
        .arg("--profile")
        .arg(workspace_root().join("configs/storm.toml"))
        .arg("--config")
        .arg(cfg)
        .args(["--duration-s", "60", "--log-dir"])
        .arg(dir)
        .args(extra)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("platformd starts")
}

/// Waits (at most 120 s) until the daemon's stderr says it entered `phase` (the `status: PHASE`
/// line it prints at each phase change when not on a terminal), so that a fault is made in
/// motion however long planning took on a loaded machine; the rest of stderr is drained.
fn wait_for_phase(child: &mut Child, phase: &str) {
    let stderr = child.stderr.take().expect("stderr");
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        use std::io::BufRead;
        for line in std::io::BufReader::new(stderr)
            .lines()
            .map_while(Result::ok)
        {
            let _ = tx.send(line);
        }
    });
    let needle = format!("status: {phase} ");
    let deadline = std::time::Instant::now() + Duration::from_secs(120);
    let mut seen = Vec::new();
    while let Ok(line) =
        rx.recv_timeout(deadline.saturating_duration_since(std::time::Instant::now()))
    {
        if line.starts_with(&needle) {
            return;
        }
        seen.push(line);
    }
    panic!("the daemon never reached {phase}:\n{}", seen.join("\n"));
}

fn the_log(dir: &Path) -> LogContents {
    let logs = files_ending(dir, ".mcap");
    assert_eq!(logs.len(), 1, "{logs:?}");
    read_log(&logs[0], false)
}

/// Log time of the first event containing `needle`, s.
fn event_time(log: &LogContents, needle: &str) -> Option<f64> {
    log.topic(format::Topic::Events)
        .find(|m| m.json["message"].as_str().unwrap_or("").contains(needle))
        .map(|m| m.log_time_ns as f64 * 1e-9)
}

/// Log time of the summary (the last event, written when the fault is acted on), s.
fn summary_time(log: &LogContents) -> f64 {
    log.topic(format::Topic::Events)
        .last()
        .expect("events")
        .log_time_ns as f64
        * 1e-9
}

fn last_tick_time(log: &LogContents, before_s: f64) -> f64 {
    log.topic(format::Topic::Tick)
        .map(|m| m.log_time_ns as f64 * 1e-9)
        .filter(|&t| t < before_s)
        .last()
        .expect("a tick before")
}

fn row(fault: &str, detected: &str, left: &str, out: &Output) {
    println!(
        "| {fault} | {detected} | {left} | {} |",
        out.status.code().map_or("signal".into(), |c| c.to_string())
    );
}

fn stdout(out: &Output) -> String {
    String::from_utf8_lossy(&out.stdout).into_owned()
}

// Rows 1 and 2: a controller process frozen (SIGSTOP) and one killed (SIGKILL) mid-run.
#[test]
fn fault_table_frozen_and_killed_controllers() {
    let _pty = pty_lock();
    for kill in [false, true] {
        let dir = temp_dir(if kill {
            "fault_table_killed"
        } else {
            "fault_table_frozen"
        });
        let (a, b) = (sim("level,lift"), sim("swing,rotary"));
        // The frozen row measures the default fault_after (3); a disconnect is seen at once
        // whatever it is, so there a loaded machine's late replies must not fault A first.
        let cfg = config(
            &dir,
            &a,
            &b,
            if kill {
                "[link]\nfault_after = 25\n"
            } else {
                ""
            },
        );
        let mut child = spawn(&cfg, &dir, &["--no-home"]);
        // Into the motion: the run phase (after the 1 s ramp-in), then a second of it.
        wait_for_phase(&mut child, "run");
        std::thread::sleep(Duration::from_secs(1));
        a.signal(if kill {
            nix::sys::signal::Signal::SIGKILL
        } else {
            nix::sys::signal::Signal::SIGSTOP
        });
        if !kill {
            // Back within the daemon's 3 s of repeated ES (detection takes ~60 ms).
            std::thread::sleep(Duration::from_millis(1500));
            a.signal(nix::sys::signal::Signal::SIGCONT);
        }
        let out = child.wait_with_output().expect("exits");
        let text = stdout(&out);
        assert_eq!(out.status.code(), Some(3), "{text}");
        let log = the_log(&dir);
        let end = summary_time(&log);
        let (detected, left_a) = if kill {
            let last = last_tick_time(&log, end);
            (
                format!("{:.0} ms after the last tick", (end - last) * 1e3),
                "gone".to_owned(),
            )
        } else {
            // The fault is the fault_after-th (3rd) failed tick in a row; the two before it
            // are warnings. (An earlier warning may be a loaded machine's late reply.)
            let missed: Vec<f64> = log
                .topic(format::Topic::Events)
                .filter(|m| {
                    m.json["message"]
                        .as_str()
                        .unwrap_or("")
                        .contains("no valid reply")
                })
                .map(|m| m.log_time_ns as f64 * 1e-9)
                .collect();
            assert!(!missed.is_empty(), "a missed reply");
            let first = missed[missed.len().saturating_sub(2)];
            let s = a.state();
            // The summary must be true about A. Resumed inside the daemon's 3 s of repeated
            // ES (the test sends SIGCONT 1.5 s after SIGSTOP), A reads one and confirms it:
            // then it must report ESTOP with its drivers off. Should a starved machine resume
            // it only after the daemon gave up and exited, the summary must say "A NOT
            // confirmed" (the frames it never read went with the pty's hang-up), and it is said.
            if text.contains("A confirmed") {
                assert!(s.contains("ESTOP") && !s.contains("ENABLED"), "{s}\n{text}");
            } else {
                assert!(text.contains("A NOT confirmed"), "{text}");
                println!(
                    "SEEN: controller A resumed after the daemon's ES window; summary said so, \
                     A reports {s}"
                );
            }
            (
                format!(
                    "{:.0} ms from the first tick without a reply",
                    (end - first) * 1e3 + 20.0
                ),
                s,
            )
        };
        if kill {
            assert!(text.contains("A NOT confirmed"), "{text}");
        }
        let left_b = b.state();
        assert!(
            left_b.contains("ESTOP") && !left_b.contains("ENABLED"),
            "{left_b}"
        );
        let confirmed = text
            .lines()
            .find(|l| l.contains("emergency stop:"))
            .and_then(|l| l.split("emergency stop: ").nth(1))
            .unwrap_or("")
            .to_owned();
        row(
            if kill {
                "controller A killed (SIGKILL: port gone)"
            } else {
                "controller A frozen (SIGSTOP), resumed 1.5 s later"
            },
            &detected,
            &format!("A: {left_a}; B: {left_b}; summary: {confirmed}"),
            &out,
        );
    }
}

// Row 3: a limit switch. The config puts the lift's neutral at 80 mm, beyond the simulator's
// physical upper switch at 75 mm: move-to-start runs into it.
#[test]
fn fault_table_limit_switch() {
    let _pty = pty_lock();
    let dir = temp_dir("fault_table_limit");
    let (a, b) = (sim("level,lift"), sim("swing,rotary"));
    let cfg = config(
        &dir,
        &a,
        &b,
        // A loaded machine must not fault the link first.
        "[axes.lift]\ntravel_max_mm = 100.0\nneutral_mm = 80.0\n[link]\nfault_after = 25\n",
    );
    let out = spawn(&cfg, &dir, &["--no-home"])
        .wait_with_output()
        .expect("exits");
    let text = stdout(&out);
    assert_eq!(out.status.code(), Some(3), "{text}");
    // Either the ack reports the switch, or the next frame (further into it) is refused.
    let how = if text.contains("limit switch on lift") {
        "the ack reports LIMIT_MAX"
    } else {
        assert!(text.contains("Limit (ER 07) on axis 2"), "{text}");
        "the frame further into the switch is refused (ER 07)"
    };
    let log = the_log(&dir);
    let end = summary_time(&log);
    let last = last_tick_time(&log, end + 1.0);
    let (sa, sb) = (a.state(), b.state());
    assert!(sa.contains("ESTOP") && !sa.contains("ENABLED"), "{sa}");
    assert!(sb.contains("ESTOP") && !sb.contains("ENABLED"), "{sb}");
    row(
        "limit switch (lift at its upper switch)",
        &format!(
            "the tick on which {how}; acted on {:.0} ms after that tick began",
            (end - last) * 1e3
        ),
        &format!("A: {sa}; B: {sb}"),
        &out,
    );
}

// Row 4: a second stop request stops the axes where they are (ST), not e-stopped.
#[test]
fn fault_table_second_stop_request() {
    let _pty = pty_lock();
    let dir = temp_dir("fault_table_second_stop");
    let (a, b) = (sim("level,lift"), sim("swing,rotary"));
    let cfg = config(&dir, &a, &b, "[link]\nfault_after = 25\n");
    let mut child = spawn(&cfg, &dir, &["--no-home"]);
    // Into the motion: the run phase (after the 1 s ramp-in), then a second of it.
    wait_for_phase(&mut child, "run");
    std::thread::sleep(Duration::from_secs(1));
    let pid = nix::unistd::Pid::from_raw(i32::try_from(child.id()).expect("pid"));
    nix::sys::signal::kill(pid, nix::sys::signal::Signal::SIGTERM).expect("term");
    std::thread::sleep(Duration::from_millis(200));
    nix::sys::signal::kill(pid, nix::sys::signal::Signal::SIGTERM).expect("term");
    let out = child.wait_with_output().expect("exits");
    let text = stdout(&out);
    assert_eq!(out.status.code(), Some(5), "{text}");
    let log = the_log(&dir);
    assert!(event_time(&log, "stop requested").is_some());
    let end = summary_time(&log);
    let last = last_tick_time(&log, end + 1.0);
    let (sa, sb) = (a.state(), b.state());
    for s in [&sa, &sb] {
        assert!(s.contains("ENABLED") && !s.contains("ESTOP"), "{s}");
        assert!(!s.contains("MOVING"), "{s}");
    }
    row(
        "second stop request (SIGTERM twice, 200 ms apart)",
        &format!(
            "the next tick: stopped {:.0} ms after that tick began",
            (end - last) * 1e3
        ),
        &format!("A: {sa}; B: {sb}"),
        &out,
    );
}

// Row 5: homing that never ends (the lower switches of controller A dead), on simulated time.
#[test]
fn fault_table_homing_timeout() {
    let dir = temp_dir("fault_table_homing");
    let cfg = dir.join("platform.toml");
    std::fs::write(&cfg, "[homing]\ntimeout_s = 5\n").expect("config");
    let out = Command::new(platformd_bin())
        .arg("--profile")
        .arg(workspace_root().join("configs/storm.toml"))
        .arg("--config")
        .arg(&cfg)
        .args(["--simulate", "--fast", "--duration-s", "5", "--log-dir"])
        .arg(&dir)
        .args(["--inject-fault", "a:dead-switch@0"])
        .output()
        .expect("runs");
    let text = stdout(&out);
    assert_eq!(out.status.code(), Some(3), "{text}");
    let log = the_log(&dir);
    let start = event_time(&log, "homing: level").expect("homing started");
    let end = summary_time(&log);
    let confirmed = text
        .split("emergency stop: ")
        .nth(1)
        .and_then(|s| s.lines().next())
        .unwrap_or("")
        .to_owned();
    assert_eq!(confirmed, "A confirmed, B confirmed");
    row(
        "homing does not end (controller A's lower switches dead), timeout_s = 5",
        &format!("{:.2} s of homing (simulated time)", end - start),
        &format!("ES confirmed: {confirmed}"),
        &out,
    );
}

// Row 6: move-to-start (or park) does not end at neutral: a controller whose step-rate
// ceiling (100 microsteps/s) cannot follow the lift's planned move of 2 mm, on simulated time.
#[test]
fn fault_table_not_at_neutral() {
    use daemon::config::Config;
    use daemon::setup::Setup;
    use stepper::clock::ManualClock;
    let _pty = pty_lock();
    let profile =
        plan::profile::Profile::load(&workspace_root().join("configs/calm.toml")).expect("profile");
    let config = Config::builtin();
    let plan = plan::run_plan::RunPlan::new(profile, config.platform.clone()).expect("plan");
    let mut setup = Setup::new(&config).expect("setup");
    setup.homing = daemon::homing::Homing::none();
    let clock = ManualClock::new();
    let (drivers, ctls) = crate::util::virtual_drivers(&setup, &clock, |c, cfg| {
        if c == ControllerId::A {
            cfg.axes[1].physical_start_usteps += 1600;
            cfg.axes[1].counter_start_usteps += 1600;
            cfg.axes[1].step_rate_ceiling_usteps_per_s = 100;
        }
    });
    let (logger, dir) = crate::util::test_logger("fault_table_neutral", &plan);
    let runner = daemon::runner::Runner::connect(
        plan,
        setup,
        drivers,
        clock,
        logger.sender().clone(),
        Arc::new(daemon::options::StopFlags::default()),
        Some(1.0),
    )
    .expect("connect");
    let summary = runner.run();
    let text = summary.ending.to_string();
    assert_eq!(summary.ending.exit_status().code(), 3, "{text}");
    assert!(
        text.contains("move_to_start did not end at neutral"),
        "{text}"
    );
    drop(logger.finish());
    let log = the_log(&dir);
    // When the planners came to rest on neutral: the first tick whose command is neutral for
    // good (the lift's), and the fault.
    let cmds: Vec<(f64, i64)> = log
        .topic(format::Topic::PlatformCommand)
        .map(|m| {
            (
                m.log_time_ns as f64 * 1e-9,
                m.json["lift"]["usteps"].as_i64().expect("usteps"),
            )
        })
        .collect();
    let neutral = cmds.last().expect("cmds").1;
    let rest = cmds
        .iter()
        .rposition(|c| c.1 != neutral)
        .map_or(cmds[0].0, |i| cmds[i + 1].0);
    let end = summary_time(&log);
    let left: Vec<String> = ctls
        .iter()
        .map(|c| {
            let s = c.snapshot();
            format!("{} / {}", flags(s.axes[0].status), flags(s.axes[1].status))
        })
        .collect();
    for l in &left {
        assert!(l.contains("ESTOP") && !l.contains("ENABLED"), "{l}");
    }
    let out = Output {
        status: std::os::unix::process::ExitStatusExt::from_raw(3 << 8),
        stdout: Vec::new(),
        stderr: Vec::new(),
    };
    row(
        "move-to-start does not end at neutral (lift controller too slow to follow)",
        &format!(
            "{:.2} s after the planners rested on neutral (simulated time)",
            end - rest
        ),
        &format!("A: {}; B: {}", left[0], left[1]),
        &out,
    );
}
