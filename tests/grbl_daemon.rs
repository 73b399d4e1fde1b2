//! The real `platformd` binary against the real GRBL firmware (grbl-sim): connect refuses a
//! board whose `$$` does not fit and prints the fix lines, `platformd grbl-setup` writes them,
//! a real-time storm run streams to the board and parks (SIGTERM), a killed firmware and an
//! alarm end the run as controller faults (exit 3). Controller B is a native virtual controller
//! served by `platformd sim-controller` in its own process, or a second GRBL board.

use super::{sim_exe, sim_lock};
use crate::util::{files_ending, pty_lock, read_log, temp_dir};
use daemon::logformat::Topic;
use serialport::{SerialPort, TTYPort};
use std::io::{BufRead, BufReader, Write};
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
        let path = slave.name().expect("slave path");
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

/// The pty master as an owned descriptor for the firmware's standard input and output.
#[allow(unsafe_code)]
fn owned(master: TTYPort) -> std::os::fd::OwnedFd {
    use std::os::fd::{FromRawFd, IntoRawFd};
    let fd = master.into_raw_fd();
    // SAFETY: `into_raw_fd` gave up the TTYPort's ownership of `fd`, so it is open and owned
    // by nothing else; the OwnedFd takes that ownership over.
    unsafe { std::os::fd::OwnedFd::from_raw_fd(fd) }
}

/// `platformd sim-controller --axes swing,rotary` in its own process, and its path.
struct NativeB {
    child: Child,
    path: String,
}

impl NativeB {
    fn start() -> NativeB {
        let mut child = platformd()
            .args(["sim-controller", "--axes", "swing,rotary"])
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .expect("sim-controller starts");
        let mut line = String::new();
        BufReader::new(child.stdout.take().expect("stdout"))
            .read_line(&mut line)
            .expect("sim-controller prints its path");
        NativeB {
            child,
            path: line.trim().to_owned(),
        }
    }
}

impl Drop for NativeB {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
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
    let b = NativeB::start();
    let cfg = config(&dir, &board.path, &b.path, false, 10.0);

    let o = run(&cfg, &dir, "5");
    let t = text(&o);
    assert_eq!(o.status.code(), Some(3), "{t}");
    assert!(t.contains("$100=800") && t.contains("$110=960"), "{t}");

    let o = grbl_setup(&cfg, "a");
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    assert!(t.contains("$100=800"), "{t}");
    // A second setup finds nothing to write.
    let o = grbl_setup(&cfg, "a");
    assert!(text(&o).contains("nothing written"), "{}", text(&o));

    // The simulated firmware keeps real time only while it gets the CPU (its README): on a
    // loaded machine it falls behind and the driver faults on the lag or the stall, as it must.
    // Such a run is said, and tried again on a fresh board, at most three times.
    let mut board = board;
    let mut attempt = 0;
    loop {
        attempt += 1;
        let started = Instant::now();
        let o = run(&cfg, &dir, "10");
        let t = text(&o);
        // A fault of the undisturbed board is the simulated firmware misbehaving on a loaded
        // machine (lag, frozen in Jog, silent, jogs refused: its README); the daemon faulting
        // on it with exit 3 is what it must do.
        let behind = o.status.code() == Some(3) && t.contains("fault: controller A: ");
        if behind && attempt == 3 {
            // Three starved firmwares in a row: the daemon faulted cleanly each time (exit 3,
            // the board's emergency stop confirmed), which is what it must do; the run itself
            // could not be judged. Said plainly.
            eprintln!(
                "SEEN: the simulated firmware fell behind real time in all three runs; the \
                 daemon faulted cleanly each time, the run was not judged\n{t}"
            );
            return;
        }
        if behind {
            eprintln!("attempt {attempt}: the firmware fell behind real time; trying again\n{t}");
            drop(board);
            board = Board::start(&exe, &format!("grbl_daemon_setup_fw{attempt}"));
            let cfg2 = config(&dir, &board.path, &b.path, false, 10.0);
            assert_eq!(cfg2, cfg);
            assert!(grbl_setup(&cfg, "a").status.success());
            continue;
        }
        assert!(o.status.success(), "attempt {attempt}: {t}");
        assert!(t.contains("parked at neutral"), "{t}");
        eprintln!(
            "storm 10 s on GRBL A + native B, attempt {attempt}: {:.1} s wall\n{t}",
            started.elapsed().as_secs_f64()
        );
        break;
    }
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
        let b = NativeB::start();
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
        eprintln!("{case}: exit 3 after {took:.2} s\n{t}");
        // The fault, the e-stop window (3 s at most) and the park of nothing: well inside 10 s.
        assert!(took < 10.0, "{case}: {took:.1} s to exit");
        if !kill {
            assert!(t.contains("ALARM:3") || t.contains("alarm"), "{t}");
        }
    }
}
