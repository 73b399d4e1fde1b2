//! The real `platformd` binary against the real GRBL firmware (grbl-sim): connect refuses a
//! board whose `$$` does not fit and prints the fix lines, `platformd grbl-setup` writes them,
//! a real-time storm run streams to the board and parks (SIGTERM), a killed firmware and an
//! alarm end the run as controller faults (exit 3). Controller B is a native virtual controller
//! served by `platformd sim-controller` in its own process, or a second GRBL board.

use super::{
    rates_text, refusals_within_bound, sim_clock_rates, sim_exe, sim_interrupt_state, sim_lock,
    sim_schedule_text, unparsed_within_bound,
};
use crate::util::{SimController, files_ending, pty_lock, read_log, temp_dir};
use format::Topic;
use serialport::{SerialPort, TTYPort};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

fn platformd() -> Command {
    Command::new(env!("CARGO_BIN_EXE_platformd"))
}

fn storm() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/storm.toml")
}

/// A firmware on a pty's master side; the daemon opens the slave side by its path.
struct Board {
    child: Child,
    path: String,
    // Kept open: with no slave open the firmware's reads would fail.
    slave: TTYPort,
}

impl Board {
    fn start(exe: &Path, name: &str) -> Board {
        let dir = temp_dir(name);
        let _pty = pty_lock();
        let (master, slave) = TTYPort::pair().expect("pty pair");
        let mut slave = crate::close_on_exec(slave);
        let path = slave.name().expect("slave path");
        daemon_port_settings(&path, &mut slave);
        let master = owned(master);
        let out = master.try_clone().expect("clone master");
        // Ahead of the daemon and the test (nice -5, as root), as in tests/grbl.rs.
        let child = Command::new("nice")
            .args(["-n", "-5"])
            .arg(exe)
            .args(["-n", "-s", "/dev/null", "-b", "/dev/null"])
            .current_dir(&dir)
            .stdin(Stdio::from(master))
            .stdout(Stdio::from(out))
            .stderr(Stdio::null())
            .spawn()
            .expect("start grbl_sim.exe");
        Board { child, path, slave }
    }

    /// Sends GRBL's soft reset as if from the line: in motion it raises `ALARM:3`.
    fn reset_from_outside(&mut self) {
        self.slave.write_all(&[0x18]).expect("write reset");
    }
}

impl Drop for Board {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Controller B as a native virtual controller (`platformd sim-controller`, its own process),
/// ahead of the daemon and the test at nice -5 as the firmwares are: it stands in for a board,
/// which the machine's other work cannot starve (seen 2026-12-23 at a load average of 12-20
/// from other builds: "controller B: controller link fault after 10 failed calls in a row"
/// with every simulated GRBL clock at 1.00x). Without the right, it runs as it is.
fn native_b() -> SimController {
    let b = SimController::start(&["--axes", "swing,rotary"]);
    // Every thread (nice is per thread on Linux); the controller's runs once the path is out.
    let tasks = std::fs::read_dir(format!("/proc/{}/task", b.child.id()))
        .map(|d| {
            d.filter_map(|e| e.ok())
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .collect::<Vec<_>>()
        })
        .unwrap_or_default();
    for tid in tasks {
        let _ = Command::new("renice")
            .args(["-n", "-5", "-p", &tid])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .status();
    }
    b
}

/// Gives the pty the settings the daemon's open makes (serialport: `CREAD | CLOCAL`, raw, then
/// no parity, no flow control, 8 data bits, 1 stop bit, 115200 baud), before the firmware
/// starts.
///
/// grbl-sim saves its standard input's termios and restores it around every poll of the line
/// (`enable_kbhit` in its platform_LINUX.c, thousands of times a second), and termios calls on a
/// pty's master act on the slave's settings. A daemon's open that lands between a save and its
/// restore is undone, and serialport's check of what it set fails ("Settings did not apply
/// correctly", seen once in CI). With the settings already the daemon's, the restore writes
/// what the daemon set. A real board's UART has no such second writer.
fn daemon_port_settings(path: &str, slave: &mut TTYPort) {
    use nix::sys::termios::{ControlFlags, SetArg, cfmakeraw, tcgetattr, tcsetattr};
    let f = open_slave(path);
    let mut t = tcgetattr(&f).expect("tcgetattr");
    t.control_flags |= ControlFlags::CREAD | ControlFlags::CLOCAL;
    cfmakeraw(&mut t);
    tcsetattr(&f, SetArg::TCSANOW, &t).expect("tcsetattr");
    slave
        .set_parity(serialport::Parity::None)
        .and_then(|()| slave.set_flow_control(serialport::FlowControl::None))
        .and_then(|()| slave.set_data_bits(serialport::DataBits::Eight))
        .and_then(|()| slave.set_stop_bits(serialport::StopBits::One))
        .and_then(|()| slave.set_baud_rate(115_200))
        .expect("port settings");
}

/// The port's settings, to check that a daemon's open left them as [`daemon_port_settings`]
/// made them.
fn port_settings(path: &str) -> nix::sys::termios::Termios {
    nix::sys::termios::tcgetattr(open_slave(path)).expect("tcgetattr")
}

/// The pty's slave side by its path, for its termios (no lock taken, no settings changed).
fn open_slave(path: &str) -> std::fs::File {
    std::fs::OpenOptions::new()
        .read(true)
        .write(true)
        .open(path)
        .expect("open pty slave")
}

/// The pty master as an owned descriptor for the firmware's standard input and output.
#[allow(unsafe_code)]
fn owned(master: TTYPort) -> std::os::fd::OwnedFd {
    use std::os::fd::{FromRawFd, IntoRawFd};
    let fd = master.into_raw_fd();
    // SAFETY: `into_raw_fd` gave up the TTYPort's ownership of `fd`, so it is open and owned
    // by nothing else; the OwnedFd takes that ownership over.
    unsafe { std::os::fd::OwnedFd::from_raw_fd(fd) }
}

fn config(dir: &Path, a: &str, b: &str, b_grbl: bool, lag: f64) -> PathBuf {
    let b_driver = if b_grbl { "grbl" } else { "native" };
    // Controller B, when native, is a separate paced process on a 2-core machine that the
    // firmware keeps busy: tolerate a few unanswered ticks in a row.
    let text = format!(
        "[link]\nfault_after = 10\n\n[controllers.a]\ndriver = \"grbl\"\nport = \"{a}\"\n\n[controllers.a.grbl]\nmax_lag_s = {lag}\n\n\
         [controllers.b]\ndriver = \"{b_driver}\"\nport = \"{b}\"\n{}",
        if b_grbl {
            format!("\n[controllers.b.grbl]\nmax_lag_s = {lag}\n")
        } else {
            String::new()
        }
    );
    let p = dir.join("platform.toml");
    std::fs::write(&p, text).expect("write config");
    p
}

fn run(cfg: &Path, dir: &Path, duration_s: &str) -> Output {
    platformd()
        .arg("--profile")
        .arg(storm())
        .arg("--config")
        .arg(cfg)
        .args(["--no-home", "--duration-s", duration_s, "--log-dir"])
        .arg(dir)
        .output()
        .expect("platformd runs")
}

fn text(o: &Output) -> String {
    format!(
        "exit {:?}\nstdout:\n{}\nstderr:\n{}",
        o.status.code(),
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// For a run that ended with a board that stopped following (`t`: its output), each board's
/// simulated interrupt state read from the running simulator (`sim_interrupt_state`); empty
/// otherwise. Read before anything else touches the boards.
fn interrupt_states(t: &str, boards: &[(&str, &Board)]) -> String {
    if !t.contains("GRBL stopped following") {
        return String::new();
    }
    boards
        .iter()
        .map(|(c, board)| match sim_interrupt_state(board.child.id()) {
            Some(s) => format!("board {c}: {}", s.text()),
            None => format!("board {c}: interrupt state not read (no gdb?)"),
        })
        .collect::<Vec<_>>()
        .join("; ")
}

fn grbl_setup(cfg: &Path, which: &str) -> Output {
    platformd()
        .args(["grbl-setup", "--config"])
        .arg(cfg)
        .args(["--controller", which])
        .output()
        .expect("grbl-setup runs")
}

#[test]
fn daemon_refuses_an_unset_board_with_fix_lines_then_grbl_setup_and_a_run_park() {
    let Some(exe) = sim_exe("daemon_refuses_an_unset_board") else {
        return;
    };
    let _sim = sim_lock();
    let dir = temp_dir("grbl_daemon_setup");
    let board = Board::start(&exe, "grbl_daemon_setup_fw");
    let b = native_b();
    let cfg = config(&dir, &board.path, &b.path, false, 10.0);
    let settings = port_settings(&board.path);

    let o = run(&cfg, &dir, "5");
    let t = text(&o);
    assert_eq!(o.status.code(), Some(3), "{t}");
    let after_open = port_settings(&board.path);
    assert!(
        after_open == settings,
        "the daemon's open changed the port: {settings:?} -> {after_open:?}"
    );
    assert!(t.contains("$100=800") && t.contains("$110=960"), "{t}");

    let o = grbl_setup(&cfg, "a");
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    assert!(t.contains("$100=800"), "{t}");
    // A second setup finds nothing to write.
    let o = grbl_setup(&cfg, "a");
    assert!(text(&o).contains("nothing written"), "{}", text(&o));

    // One run, judged in full: its firmware's clock is measured before and after and said.
    let mut board = board;
    let before = sim_clock_rates(&mut [&mut board.slave], Duration::from_secs(3));
    let started = Instant::now();
    let o = run(&cfg, &dir, "10");
    let t = text(&o);
    let interrupts = interrupt_states(&t, &[("A", &board)]);
    let schedule = sim_schedule_text(board.child.id());
    let after = sim_clock_rates(&mut [&mut board.slave], Duration::from_secs(3));
    eprintln!(
        "storm 10 s on GRBL A + native B: {:.1} s wall, simulated clock {} before, {} after; \
         {schedule} {interrupts}\n{t}",
        started.elapsed().as_secs_f64(),
        rates_text(&before),
        rates_text(&after)
    );
    assert!(o.status.success() && t.contains("parked at neutral"), "{t}");
    let logs = files_ending(&dir, ".mcap");
    let log = read_log(logs.last().expect("a log"), false);
    let events: Vec<String> = log
        .topic(Topic::Events)
        .map(|m| m.json["message"].as_str().unwrap_or_default().to_owned())
        .collect();
    assert!(
        events.iter().any(|e| e.contains("controller A grbl")),
        "{events:?}"
    );
    // Positions within travel on the GRBL axes, and a final report at neutral.
    for m in log.topic(Topic::PlatformFeedback) {
        let level_mm = m.json["level"]["position"].as_f64().expect("level") * 1e3;
        let lift_mm = m.json["lift"]["position"].as_f64().expect("lift") * 1e3;
        assert!((0.0..=400.0).contains(&level_mm) && (0.0..=75.0).contains(&lift_mm));
    }
}

#[test]
fn daemon_on_grbl_faults_when_the_firmware_dies_or_alarms() {
    let Some(exe) = sim_exe("daemon_on_grbl_faults") else {
        return;
    };
    let _sim = sim_lock();
    for (case, kill) in [("killed", true), ("alarm", false)] {
        let dir = temp_dir(&format!("grbl_daemon_{case}"));
        let mut board = Board::start(&exe, &format!("grbl_daemon_{case}_fw"));
        let b = native_b();
        let cfg = config(&dir, &board.path, &b.path, false, 10.0);
        let o = grbl_setup(&cfg, "a");
        assert!(o.status.success(), "{}", text(&o));
        let child = platformd()
            .arg("--profile")
            .arg(storm())
            .arg("--config")
            .arg(&cfg)
            .args(["--no-home", "--duration-s", "60", "--log-dir"])
            .arg(&dir)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("platformd runs");
        std::thread::sleep(Duration::from_secs(8));
        let at = Instant::now();
        if kill {
            let _ = board.child.kill();
        } else {
            board.reset_from_outside();
        }
        let o = child.wait_with_output().expect("exits");
        let took = at.elapsed().as_secs_f64();
        let t = text(&o);
        assert_eq!(o.status.code(), Some(3), "{case}: {t}");
        // Reported, not asserted (a loaded machine stretches wall time): the stated bound is the
        // dead-line bound plus the emergency-stop window (docs/controllers.md).
        eprintln!("{case}: exit 3 after {took:.2} s (stated bound: dead_after_s + 3 s)\n{t}");
        if !kill {
            assert!(t.contains("ALARM:3") || t.contains("alarm"), "{t}");
        }
    }
}

/// Following error RMS and max of |error| per axis, and lag median and max, from one
/// controller's `/controller/X/status` messages: (axis, unit, rms, max) x 2, lag median, max.
/// Axis name, unit, RMS following error and max |error|.
type AxisFigures = (String, String, f64, f64);

fn status_figures(msgs: &[serde_json::Value]) -> ([AxisFigures; 2], f64, f64) {
    let axes = [0, 1].map(|i| {
        let e: Vec<f64> = msgs
            .iter()
            .filter_map(|m| m["axes"][i]["following_error"].as_f64())
            .collect();
        let rms = (e.iter().map(|x| x * x).sum::<f64>() / e.len().max(1) as f64).sqrt();
        let max = e.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let name = msgs.last().map_or(String::new(), |m| {
            m["axes"][i]["axis"].as_str().unwrap_or_default().to_owned()
        });
        let unit = msgs.last().map_or(String::new(), |m| {
            m["axes"][i]["unit"].as_str().unwrap_or_default().to_owned()
        });
        (name, unit, rms, max)
    });
    let mut lags: Vec<f64> = msgs.iter().filter_map(|m| m["lag_s"].as_f64()).collect();
    lags.sort_by(f64::total_cmp);
    let median = lags.get(lags.len() / 2).copied().unwrap_or(f64::NAN);
    (axes, median, lags.last().copied().unwrap_or(f64::NAN))
}

// Two GRBL boards (A: level + lift, B: swing + rotary), the storm in real time for
// PLATFORMD_GRBL_RUN_S (default 60) seconds of the `run` phase after the 10 s ramp-in, then
// SIGTERM: ramp out, park, exit 0. The log says every status report parsed, positions within
// travel, no `error:` reply, a lag estimate; the following error and lag are printed, and
// `platformd report` tabulates them. One run, judged in full; the firmwares' clocks are measured
// before and after and said.
#[test]
fn two_grbl_boards_run_the_storm_in_real_time_then_sigterm_parks() {
    let Some(exe) = sim_exe("two_grbl_boards_run_the_storm_in_real_time_then_sigterm_parks") else {
        return;
    };
    let _sim = sim_lock();
    let run_s: f64 = std::env::var("PLATFORMD_GRBL_RUN_S")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(60.0);
    // One run, judged in full. A board frozen in Jog was grbl-sim's shared status register
    // (tests/grbl-sim/README.md), fixed in the simulator the tests build; a board that stops
    // following now prints its interrupt state with the failure.
    two_board_run(&exe, run_s);
}

/// One two-board run on fresh boards, judged in full: it must park (exit 0).
fn two_board_run(exe: &Path, run_s: f64) {
    let dir = temp_dir("grbl_daemon_two");
    let mut a = Board::start(exe, "grbl_daemon_two_a_fw");
    let mut b = Board::start(exe, "grbl_daemon_two_b_fw");
    let cfg = config(&dir, &a.path, &b.path, true, 4.0);
    for which in ["a", "b"] {
        // build.sh's simulator no longer writes its line's termios (its `enable_kbhit` around
        // every poll is gone), so an open cannot race it: one try.
        let o = grbl_setup(&cfg, which);
        assert!(o.status.success(), "grbl-setup {which}: {}", text(&o));
    }
    // The daemon's connect resets both boards, which clears the `%` of the clock probe.
    let clock_before = sim_clock_rates(&mut [&mut a.slave, &mut b.slave], Duration::from_secs(3));
    eprintln!(
        "simulated clocks before the run: {}",
        rates_text(&clock_before)
    );

    use std::os::unix::net::UnixDatagram;
    let sock_path = dir.join("notify.sock");
    let sock = UnixDatagram::bind(&sock_path).expect("bind notify socket");
    sock.set_read_timeout(Some(Duration::from_millis(500)))
        .expect("timeout");
    let mut child = platformd()
        .arg("--profile")
        .arg(storm())
        .arg("--config")
        .arg(&cfg)
        // grbl-sim has no switches: the boards are not homed by this daemon.
        .arg("--no-home")
        .arg("--log-dir")
        .arg(&dir)
        .env("NOTIFY_SOCKET", &sock_path)
        // To files, not pipes: nothing reads a pipe until the run ends, and a daemon that
        // fills one (a wire trace, `RUST_LOG=grbl::wire=trace`) would block on its writes.
        .stdout(std::fs::File::create(dir.join("daemon.stdout")).expect("stdout file"))
        .stderr(std::fs::File::create(dir.join("daemon.stderr")).expect("stderr file"))
        .spawn()
        .expect("platformd runs");
    // The `run` phase starts after the ramp-in (STATUS=running: ...); SIGTERM run_s later.
    let mut running_at = None;
    let mut buf = [0u8; 512];
    let mut signalled = false;
    let wall = Instant::now();
    while child.try_wait().expect("wait").is_none() {
        if let Ok(n) = sock.recv(&mut buf)
            && String::from_utf8_lossy(&buf[..n]).contains("STATUS=running")
            && running_at.is_none()
        {
            running_at = Some(Instant::now());
        }
        if !signalled && running_at.is_some_and(|t| t.elapsed().as_secs_f64() >= run_s) {
            let pid = nix::unistd::Pid::from_raw(child.id() as i32);
            nix::sys::signal::kill(pid, nix::sys::signal::Signal::SIGTERM).expect("SIGTERM");
            signalled = true;
        }
    }
    let o = Output {
        status: child.wait().expect("exits"),
        stdout: std::fs::read(dir.join("daemon.stdout")).expect("stdout"),
        stderr: std::fs::read(dir.join("daemon.stderr")).expect("stderr"),
    };
    let t = text(&o);
    // A board that stopped following: was it the simulator's interrupt flag (read before
    // anything else touches the boards)?
    let interrupts = interrupt_states(&t, &[("A", &a), ("B", &b)]);
    let schedule = format!(
        "board A: {}; board B: {}",
        sim_schedule_text(a.child.id()),
        sim_schedule_text(b.child.id())
    );
    let clock_after = sim_clock_rates(&mut [&mut a.slave, &mut b.slave], Duration::from_secs(3));
    let rates = format!(
        "simulated clocks (A, B) {} before, {} after; {schedule}{}{interrupts}",
        rates_text(&clock_before),
        rates_text(&clock_after),
        if interrupts.is_empty() { "" } else { "; " }
    );
    eprintln!(
        "two GRBL boards: {:.1} s wall, run phase {}, SIGTERM {}; {rates}\n{t}",
        wall.elapsed().as_secs_f64(),
        if running_at.is_some() {
            "reached"
        } else {
            "not reached"
        },
        if signalled { "sent" } else { "not sent" }
    );
    let logs = files_ending(&dir, ".mcap");
    let log = read_log(logs.last().expect("a log"), false);
    let status: [Vec<serde_json::Value>; 2] =
        Topic::CONTROLLER_STATUS.map(|topic| log.topic(topic).map(|m| m.json.clone()).collect());
    for (c, msgs) in ["A", "B"].iter().zip(&status) {
        let (axes, lag_median, lag_max) = status_figures(msgs);
        eprintln!(
            "controller {c}: {} status reports logged; following error RMS {} {:.4} {}, {} {:.4} {}; max |error| {:.4}, {:.4}; lag median {lag_median:.3} s, max {lag_max:.3} s",
            msgs.len(),
            axes[0].0,
            axes[0].2,
            axes[0].1,
            axes[1].0,
            axes[1].2,
            axes[1].1,
            axes[0].3,
            axes[1].3,
        );
    }
    // `platformd report` tabulates the following error and the lag of both boards, from this
    // real run's log (a faulted one too: its reports are as real).
    let out = dir.join("report");
    let r = platformd()
        .arg("report")
        .arg(logs.last().expect("a log"))
        .arg("--out")
        .arg(&out)
        .output()
        .expect("report runs");
    assert!(r.status.success(), "{}", text(&r));
    let md = std::fs::read_to_string(out.join("report.md")).expect("report.md");
    assert!(md.contains("## Controllers: status reports"), "{md}");
    for row in [
        "| A | level | mm |",
        "| A | lift | mm |",
        "| B | swing | deg |",
        "| B | rotary | deg |",
    ] {
        assert!(md.contains(row), "{row} missing:\n{md}");
    }
    assert!(out.join("controller_a.csv").exists() && out.join("controller_b.csv").exists());
    let section: String = md
        .lines()
        .skip_while(|l| !l.starts_with("## Controllers"))
        .take_while(|l| !l.starts_with("## Timing"))
        .collect::<Vec<_>>()
        .join("\n");
    eprintln!("{section}");
    assert!(signalled && t.contains("parked at neutral"), "{rates}\n{t}");
    for (i, (c, msgs)) in ["a", "b"].iter().zip(&status).enumerate() {
        let last = msgs
            .last()
            .unwrap_or_else(|| panic!("controller {c} logged no report"));
        assert_eq!(last["driver"], "grbl");
        // Reports parsed, as the stream test judges them: a status report the simulator garbles
        // now and then (seen in CI: 1 of 1577, its clock at 0.63x) is counted, not parsed; at
        // most one in a hundred. None refused.
        let unparsed = last["reports_unparsed"].as_u64().unwrap_or(u64::MAX / 100);
        let reports = last["report"].as_u64().unwrap_or(0);
        let clock = [clock_before[i], clock_after[i]];
        unparsed_within_bound(unparsed, reports, &clock, &format!("controller {c}"));
        // error:8 answers of a dry restart (GRBL ran its queue as a cycle) are held, not
        // counted here; the log says how many there were. A jog line garbled on the way in is
        // refused (error:9, say) and counted: within a bound, and said.
        refusals_within_bound(
            last["errors"].as_u64().unwrap_or(u64::MAX / 100),
            reports,
            &format!("controller {c}"),
        );
        if last["dry_restarts"].as_u64().unwrap_or(0) > 0 {
            eprintln!("SEEN: controller {c}: dry restarts held: {last}");
        }
        // The logged reports are the parsed ones (a gap only where two arrived in one tick).
        let n = last["report"].as_u64().unwrap_or(0);
        assert!(
            msgs.len() as u64 * 100 >= n * 95,
            "controller {c}: {} logged of {n}",
            msgs.len()
        );
        assert!(
            msgs.iter().any(|m| m["lag_s"].is_number()),
            "controller {c}: no lag estimate"
        );
        assert!(
            msgs.iter()
                .any(|m| m["axes"][0]["following_error"].is_number()),
            "controller {c}: no following error"
        );
    }
    let events: Vec<String> = log
        .topic(Topic::Events)
        .map(|m| m.json["message"].as_str().unwrap_or_default().to_owned())
        .collect();
    assert!(
        events
            .iter()
            .any(|e| e.contains("controller A grbl, controller B grbl")),
        "{events:?}"
    );
    assert!(
        events.iter().any(|e| e.contains("stop requested")),
        "{events:?}"
    );
    // Positions within travel on every axis.
    for m in log.topic(Topic::PlatformFeedback) {
        let level_mm = m.json["level"]["position"].as_f64().expect("level") * 1e3;
        let lift_mm = m.json["lift"]["position"].as_f64().expect("lift") * 1e3;
        let swing_deg = m.json["swing"]["position"]
            .as_f64()
            .expect("swing")
            .to_degrees();
        assert!(
            (0.0..=400.0).contains(&level_mm) && (0.0..=75.0).contains(&lift_mm),
            "{}",
            m.json
        );
        assert!((-15.0..=15.0).contains(&swing_deg), "{}", m.json);
    }
}

// `home = "grbl"` through the daemon on the real firmware: `grbl-setup` writes $22-$27 for the
// level's and lift's homing speed (8 mm/s: $25=480), the run's setup says how they home, `$H`
// goes out in the homing phase, and grbl-sim (every switch read as pressed) fails its pull-off:
// exit 3 naming ALARM:8 by its meaning, every controller's emergency stop confirmed.
#[test]
fn daemon_homes_a_grbl_board_with_its_own_cycle_and_names_its_alarm() {
    let Some(exe) = sim_exe("daemon_homes_a_grbl_board_with_its_own_cycle") else {
        return;
    };
    let _sim = sim_lock();
    let dir = temp_dir("grbl_daemon_homing");
    let board = Board::start(&exe, "grbl_daemon_homing_fw");
    let b = native_b();
    let cfg = dir.join("platform.toml");
    std::fs::write(
        &cfg,
        format!(
            "[axes.level]\nhome = \"grbl\"\n[axes.lift]\nhome = \"grbl\"\n[axes.swing]\nhome = \"none\"\n\n\
             [controllers.a]\ndriver = \"grbl\"\nport = \"{}\"\n\n[controllers.b]\nport = \"{}\"\n",
            board.path, b.path
        ),
    )
    .expect("write config");
    let o = grbl_setup(&cfg, "a");
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    for line in ["$22=1", "$23=3", "$24=48.000", "$25=480.000"] {
        assert!(t.contains(line), "{line} not written: {t}");
    }
    let o = platformd()
        .arg("--profile")
        .arg(storm())
        .arg("--config")
        .arg(&cfg)
        .args(["--duration-s", "5", "--log-dir"])
        .arg(&dir)
        .output()
        .expect("platformd runs");
    let t = text(&o);
    eprintln!("{t}");
    assert_eq!(o.status.code(), Some(3), "{t}");
    assert!(
        t.contains("ALARM:8") && t.contains("pulling off did not release the limit switch"),
        "{t}"
    );
    assert!(t.contains("A confirmed, B confirmed"), "{t}");
    let logs = files_ending(&dir, ".mcap");
    let log = read_log(logs.last().expect("a log"), false);
    let events: Vec<String> = log
        .topic(Topic::Events)
        .map(|m| m.json["message"].as_str().unwrap_or_default().to_owned())
        .collect();
    assert!(
        events
            .iter()
            .any(|e| e.contains("level by its GRBL board's $H at 8.000 mm/s, to 1.000 mm")),
        "{events:?}"
    );
}
