//! Issue 25's safety holes, driven through the real binary: campaigns home as profile runs do
//! (point 7); homing's motion is feedback, not command, the summary shows once per stream, a
//! real controller without `identity` is warned about (point 6); the start block states each
//! exchange's wire time, deadline and margin, pipelined by default (point 1); the run's helper
//! threads run below the tick thread (point 4, the deterministic half). The unconfirmed stops
//! of point 2 are tested on the library runner (`crates/daemon/src/runner/tests.rs`).

use crate::util::{LogContents, SimController, files_ending, platformd_bin, pty_lock};
use crate::util::{read_log, temp_dir, workspace_root};
use daemon::config::Config;
use daemon::setup::Setup;
use format::Topic;
use format::axes::AxisId;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::Duration;

fn platformd(args: &[&str]) -> Output {
    Command::new(platformd_bin())
        .args(args)
        .current_dir(workspace_root())
        .output()
        .expect("platformd runs")
}

fn text(out: &Output) -> String {
    format!(
        "status {:?}\nstdout:\n{}\nstderr:\n{}",
        out.status.code(),
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

fn only_log(dir: &Path) -> LogContents {
    let logs = files_ending(dir, ".mcap");
    assert_eq!(logs.len(), 1, "one log: {logs:?}");
    read_log(&logs[0], false)
}

fn events(log: &LogContents) -> Vec<String> {
    log.topic(Topic::Events)
        .map(|m| m.json["message"].as_str().unwrap_or_default().to_owned())
        .collect()
}

fn phases(log: &LogContents) -> Vec<String> {
    log.topic(Topic::PlatformTarget)
        .map(|m| m.json["phase"].as_str().unwrap_or_default().to_owned())
        .collect()
}

fn usteps(log: &LogContents, topic: Topic, a: AxisId) -> Vec<i64> {
    log.topic(topic)
        .map(|m| m.json[a.name()]["usteps"].as_i64().expect("usteps"))
        .collect()
}

/// The homing a run of the built-in platform must show in its log: the started event, one
/// `homed` event per homed axis (level, lift, swing; not the rotary table), `homing done`, and
/// the phases homing then move-to-start. Returns the number of homing ticks.
fn assert_homed_first(log: &LogContents, what: &str) -> usize {
    let ev = events(log);
    assert!(
        ev.iter()
            .any(|e| e.starts_with("homing: ") && e.ends_with(": started")),
        "{what}: no homing started event in {ev:#?}"
    );
    for a in ["level", "lift", "swing"] {
        assert!(
            ev.iter()
                .any(|e| e.starts_with(&format!("homed {a} after"))),
            "{what}: {a} not homed in {ev:#?}"
        );
    }
    assert!(!ev.iter().any(|e| e.starts_with("homed rotary")), "{what}");
    assert!(
        ev.iter().any(|e| e.starts_with("homing done in")),
        "{what}: {ev:#?}"
    );
    let ph = phases(log);
    let homing = ph.iter().take_while(|p| *p == "homing").count();
    assert!(
        homing > 10,
        "{what}: {homing} homing ticks, phases start {:?}",
        &ph[..3]
    );
    assert_eq!(ph[homing], "move_to_start", "{what}");
    homing
}

/// A two-segment campaign over the paper's example, 3 s each.
fn short_campaign(dir: &Path) -> PathBuf {
    let p = dir.join("two.toml");
    std::fs::write(
        &p,
        format!(
            "name = \"two\"\ntransition_s = 1\nbase_profile = \"{}\"\n\n[[segment]]\nlabel = \"w3\"\nduration_s = 3\nwind_grade = 3\nspeed_grade = 2\n\n[[segment]]\nlabel = \"w5\"\nduration_s = 3\nwind_grade = 5\nspeed_grade = 2\n",
            workspace_root().join("configs/paper-example.toml").display()
        ),
    )
    .expect("write campaign");
    p
}

// Point 7: a campaign homes first, from its first segment and with --resume-at, as a profile
// run does (before, it went straight to move-to-start: no homing events, counters unchecked).
// Point 6: while homing, /platform/command holds where the axes were at connect (the daemon
// commands nothing) and the homing motion is in /platform/feedback.
#[test]
fn campaign_runs_home_first_and_homing_is_logged_as_feedback() {
    let dir = temp_dir("holes_campaign");
    let from_start = dir.join("from-start");
    let out = platformd(&[
        "--campaign",
        short_campaign(&dir).to_str().unwrap_or_default(),
        "--simulate",
        "--fast",
        "--log-dir",
        from_start.to_str().unwrap_or_default(),
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out));
    let log = only_log(&from_start);
    let homing = assert_homed_first(&log, "campaign from its start");
    let setup = Setup::new(&Config::builtin()).expect("setup");
    for a in [AxisId::Level, AxisId::Lift, AxisId::Swing] {
        let cmd = usteps(&log, Topic::PlatformCommand, a);
        let fb = usteps(&log, Topic::PlatformFeedback, a);
        // The virtual controllers power up at neutral, where the command stays while homing.
        let neutral = setup.axes[a].neutral_usteps();
        assert!(
            cmd[..homing].iter().all(|&c| c == neutral),
            "{a}: the command moved while homing: {:?}",
            &cmd[..homing]
        );
        let home = setup.homing.axes[a].expect("homed axis").home_usteps;
        assert_eq!(fb[homing - 1], home, "{a}: the feedback carries the homing");
        assert!(
            fb[..homing].iter().any(|&p| p != neutral && p != home),
            "{a}"
        );
        // Move-to-start commands from the homed counter on.
        assert!((cmd[homing] - home).abs() < (neutral - home).abs(), "{a}");
    }
    let resumed = dir.join("resumed");
    let out = platformd(&[
        "--campaign",
        "configs/campaigns/paper-section-v.toml",
        "--resume-at",
        "fig4-w10-s2",
        "--simulate",
        "--fast",
        "--log-dir",
        resumed.to_str().unwrap_or_default(),
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out));
    assert_homed_first(
        &only_log(&resumed),
        "paper-section-v --resume-at fig4-w10-s2",
    );
}

/// `platformd` with stdout and stderr both on one new pseudo-terminal, as in a shell; what the
/// terminal showed and the exit status.
fn on_one_terminal(args: &[&str]) -> (String, Option<i32>) {
    let _pty = pty_lock();
    let (mut master, slave) = serialport::TTYPort::pair().expect("pty pair");
    let slave_path = serialport::SerialPort::name(&slave).expect("slave name");
    let open = || {
        std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .open(&slave_path)
            .expect("open slave")
    };
    let mut child = Command::new(platformd_bin())
        .args(args)
        .current_dir(workspace_root())
        .stdin(Stdio::null())
        .stdout(Stdio::from(open()))
        .stderr(Stdio::from(open()))
        .spawn()
        .expect("starts");
    drop(slave);
    serialport::SerialPort::set_timeout(&mut master, Duration::from_millis(200)).expect("timeout");
    let mut screen = String::new();
    let mut buf = [0u8; 4096];
    // Read until the child has exited and the terminal is drained (no time limit: the child
    // ends by itself).
    loop {
        match master.read(&mut buf) {
            Ok(0) => {}
            Ok(n) => {
                screen.push_str(&String::from_utf8_lossy(&buf[..n]));
                continue;
            }
            Err(e) if e.kind() == std::io::ErrorKind::TimedOut => {}
            Err(_) => break,
        }
        if let Some(status) = child.try_wait().expect("wait") {
            // One more read for what is still buffered.
            while let Ok(n) = master.read(&mut buf) {
                if n == 0 {
                    break;
                }
                screen.push_str(&String::from_utf8_lossy(&buf[..n]));
            }
            return (screen, status.code());
        }
    }
    (screen, child.wait().expect("ends").code())
}

// Point 6: a failed run's summary is printed once on a terminal (it was twice: the console's
// error line on stderr and the summary on stdout, the same screen), and once on each stream
// where they differ (a pipe each).
#[test]
fn a_failed_run_prints_its_summary_once_per_stream() {
    let dir = temp_dir("holes_summary");
    let logs = dir.join("logs");
    let args = [
        "--profile",
        "configs/calm.toml",
        "--simulate",
        "--fast",
        "--no-home",
        "--duration-s",
        "5",
        "--inject-fault",
        "a:hang-up@1",
        "--log-dir",
        logs.to_str().unwrap_or_default(),
    ];
    let (screen, status) = on_one_terminal(&args);
    assert_eq!(status, Some(3), "{screen}");
    assert_eq!(screen.matches("run ended: fault").count(), 1, "{screen}");
    let out = platformd(&args);
    assert_eq!(out.status.code(), Some(3), "{}", text(&out));
    let (stdout, stderr) = (
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr),
    );
    assert_eq!(
        stdout.matches("run ended: fault").count(),
        1,
        "{}",
        text(&out)
    );
    assert_eq!(
        stderr.matches("run ended: fault").count(),
        1,
        "{}",
        text(&out)
    );
}

// Point 6: a real controller without `identity` is accepted, but not silently: one warning per
// such controller at start (stderr and the log); with identities, or under --simulate (the
// virtual controllers' names are checked), none.
#[test]
fn a_real_controller_without_identity_is_warned_about() {
    let dir = temp_dir("holes_identity");
    let ll = SimController::start(&["--axes", "level,lift"]);
    let sr = SimController::start(&["--axes", "swing,rotary"]);
    let run = |name: &str, identities: bool| {
        let ids = |id: &str| {
            if identities {
                format!("identity = \"{id}\"\n")
            } else {
                String::new()
            }
        };
        let cfg = dir.join(format!("{name}.toml"));
        std::fs::write(
            &cfg,
            format!(
                "ramp_s = 0.3\n[link]\nfault_after = 25\n[controllers.a]\nport = \"{}\"\n{}[controllers.b]\nport = \"{}\"\n{}",
                ll.path,
                ids("sim-level-lift"),
                sr.path,
                ids("sim-swing-rotary")
            ),
        )
        .expect("config");
        let logs = dir.join(name);
        let out = platformd(&[
            "--profile",
            "configs/calm.toml",
            "--config",
            cfg.to_str().unwrap_or_default(),
            "--no-home",
            "--duration-s",
            "0.3",
            "--log-dir",
            logs.to_str().unwrap_or_default(),
        ]);
        // The warning comes before the connection (a loaded machine may fail that, in real
        // time against separate processes): how the run ended is not this test's subject.
        assert!(
            matches!(out.status.code(), Some(0 | 3)),
            "{name}: {}",
            text(&out)
        );
        let warned: Vec<String> = events(&only_log(&logs))
            .into_iter()
            .filter(|e| e.contains(": no identity:"))
            .collect();
        (String::from_utf8_lossy(&out.stderr).into_owned(), warned)
    };
    let (stderr, warned) = run("without", false);
    for key in ["a", "b"] {
        let want = format!("warning: controllers.{key}: no identity: ");
        assert!(stderr.contains(&want), "{want} in {stderr}");
        assert!(
            warned
                .iter()
                .any(|e| e.starts_with(&format!("controllers.{key}:"))),
            "{warned:?}"
        );
    }
    assert!(stderr.contains("set controllers.a.identity"), "{stderr}");
    let (stderr, warned) = run("with", true);
    assert!(
        warned.is_empty() && !stderr.contains("no identity"),
        "{stderr}"
    );
    let logs = dir.join("simulated");
    let out = platformd(&[
        "--profile",
        "configs/calm.toml",
        "--simulate",
        "--fast",
        "--no-home",
        "--duration-s",
        "0.2",
        "--log-dir",
        logs.to_str().unwrap_or_default(),
    ]);
    assert!(out.status.success(), "{}", text(&out));
    assert!(!String::from_utf8_lossy(&out.stderr).contains("no identity"));
}

// Point 1: the shipped default is the pipelined exchange, and the start block says for each
// controller its wire time, how long its answer has and the margin that leaves. At 115200 baud
// (10 bits a byte) a tick's worst-case exchange is 67 bytes for controller A (MV 37 + P 30) and
// 79 for B (43 + 36: any i32 for the rotary table), docs/protocol.md section 7: 5.82 and
// 6.86 ms; with the 2 ms answer allowance A needs 7.82 ms. Pipelined, its answer has the 20 ms
// tick and then the 10 ms reply timeout the next tick waits for a late one: a 22.18 ms margin
// (unpipelined it had one attempt's 10 ms: 2.18 ms).
#[test]
fn the_start_block_states_each_exchange_its_deadline_and_margin() {
    use stepper::driver::DriverKind;
    let native = format::axes::PerController([DriverKind::Native; 2]);
    let lines = |config: &Config| {
        let setup = Setup::new(config).expect("setup");
        daemon::console::exchange_lines(&setup.links, setup.period, native)
    };
    let wire_ms = |bytes: f64| bytes * 10.0 / 115_200.0 * 1e3;
    let default = lines(&Config::builtin());
    for (key, bytes) in [("a", 67.0), ("b", 79.0)] {
        let want = format!(
            "  exchange {key}   {:.2} ms wire at 115200 baud + 2.00 ms answer; pipelined: read at the next tick, a late one waited for, within 30.00 ms (margin {:.2} ms), then 1 retransmission of 10.00 ms\n",
            wire_ms(bytes),
            30.0 - wire_ms(bytes) - 2.0
        );
        assert!(default.contains(&want), "{want}\nin\n{default}");
    }
    let plain = Config::parse(Path::new("p.toml"), "[link]\npipeline = false\n").expect("config");
    let plain = lines(&plain);
    let want = format!(
        "  exchange a   {:.2} ms wire at 115200 baud + 2.00 ms answer; read in its own tick, within 10.00 ms (margin {:.2} ms)",
        wire_ms(67.0),
        10.0 - wire_ms(67.0) - 2.0
    );
    assert!(plain.contains(&want), "{want}\nin\n{plain}");
    // The binary's start block carries these lines (real time: under --fast the answers are
    // read in their own tick). A loaded machine may fail the connection, after which no
    // start block is printed: then only the library's lines above are checked.
    let dir = temp_dir("holes_exchange");
    let cfg = dir.join("platform.toml");
    std::fs::write(&cfg, "ramp_s = 0.2\n").expect("config");
    let out = platformd(&[
        "--profile",
        "configs/calm.toml",
        "--config",
        cfg.to_str().unwrap_or_default(),
        "--simulate",
        "--no-home",
        "--duration-s",
        "0",
        "--log-dir",
        dir.join("logs").to_str().unwrap_or_default(),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    if out.status.success() {
        assert!(
            stderr.contains(default.lines().next().unwrap_or("?")),
            "{}",
            text(&out)
        );
    } else {
        eprintln!("the run did not connect (a loaded machine): {}", text(&out));
    }
}

/// (name, nice) of each thread of process `pid`, from `/proc/PID/task/*/stat`.
fn thread_nices(pid: u32) -> Vec<(String, i32)> {
    let Ok(dir) = std::fs::read_dir(format!("/proc/{pid}/task")) else {
        return Vec::new();
    };
    dir.filter_map(|e| {
        let stat = std::fs::read_to_string(e.ok()?.path().join("stat")).ok()?;
        let name = stat[stat.find('(')? + 1..stat.rfind(')')?].to_owned();
        let nice = stat[stat.rfind(')')? + 1..]
            .split_whitespace()
            .nth(16)?
            .parse()
            .ok()?;
        Some((name, nice))
    })
    .collect()
}

// Point 4 (the deterministic half): in a real-time simulated run the virtual controllers'
// threads and the logger run HELPER_NICE below the tick thread (the main thread), which keeps
// its own nice, and no other thread but the signal thread is beside it; the log says which
// threads were lowered.
#[test]
fn the_simulations_threads_run_below_the_tick_thread() {
    let dir = temp_dir("holes_helpers");
    let logs = dir.join("logs");
    // Tolerant links: a loaded machine must not fault this run, whose subject is its threads.
    let cfg = dir.join("platform.toml");
    std::fs::write(&cfg, "[link]\nfault_after = 25\n").expect("config");
    // With the live view, whose server runs on the Foxglove SDK's own tokio runtime.
    let mut child = Command::new(platformd_bin())
        .args(["--profile", "configs/calm.toml", "--simulate", "--no-home"])
        .args(["--live", "0", "--duration-s", "3", "--config"])
        .arg(&cfg)
        .arg("--log-dir")
        .arg(&logs)
        .current_dir(workspace_root())
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("starts");
    let pid = child.id();
    let mut seen = None;
    // Watch until the helpers are lowered or the run ends (no time limit: it ends by itself).
    while child.try_wait().expect("wait").is_none() {
        let threads = thread_nices(pid);
        let main = threads.iter().find(|(n, _)| n == "platformd").map(|t| t.1);
        let vctl: Vec<i32> = threads
            .iter()
            .filter(|(n, _)| n.starts_with("vctl-"))
            .map(|t| t.1)
            .collect();
        let log = threads
            .iter()
            .find(|(n, _)| n == "platformd-log")
            .map(|t| t.1);
        if let (Some(main), Some(log)) = (main, log)
            && vctl.len() == 2
            && vctl.iter().all(|&n| n > main)
            && log > main
        {
            seen = Some((main, vctl, log, threads));
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    // How the run ended is not this test's subject (on a loaded machine a stop may go
    // unconfirmed and be e-stopped instead); that it ran with its helpers lowered is.
    let out = child.wait_with_output().expect("ends");
    let (main, vctl, log, threads) = seen.unwrap_or_else(|| {
        panic!(
            "the helper threads were never below the tick thread: {}",
            text(&out)
        )
    });
    let want = (main + daemon::realtime::HELPER_NICE).min(19);
    assert!(
        vctl.iter().all(|&n| n == want) && log == want,
        "{main} {vctl:?} {log}"
    );
    // Every other thread is a helper, lowered, or the signal thread (which only waits for
    // signals): a thread started unnamed takes the process's name and the tick thread's nice,
    // which is how the log's zstd workers (the mcap crate starts one per CPU by default) went
    // unlowered and held the tick's wake-up back by 2-3 ms (docs/PERFORMANCE.md).
    let ticks = threads.iter().filter(|(n, _)| n == "platformd").count();
    let beside: Vec<_> = threads
        .iter()
        .filter(|(n, nice)| {
            let helper = daemon::realtime::HELPER_THREADS
                .iter()
                .any(|h| n.starts_with(h));
            n != "platformd" && n != "platformd-signa" && !(helper && *nice == want)
        })
        .collect();
    assert!(
        ticks == 1 && beside.is_empty(),
        "threads beside the tick thread that are not lowered helpers: {beside:?} of {threads:?}"
    );
    assert!(
        threads.iter().any(|(n, _)| n.starts_with("tokio-")),
        "the live view's runtime: {threads:?}"
    );
    let ev = events(&only_log(&logs));
    assert!(
        ev.iter().any(
            |e| e.starts_with(&format!("realtime: helper threads at nice {want}"))
                && e.contains("vctl-sim-a")
                && e.contains("platformd-log")
        ),
        "{ev:#?}"
    );
}
