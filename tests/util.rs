//! Small harness shared by the integration tests: a temp dir per test, the `platformd` binary,
//! and a lock that serialises tests creating pseudo-terminal pairs (`TTYPort::pair()` is not
//! thread-safe).
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::sync::{Mutex, MutexGuard};

static PTY_LOCK: Mutex<()> = Mutex::new(());

/// Holds the process-wide pty lock for the life of the guard; poisoning is ignored so one failed
/// test does not fail the rest.
pub fn pty_lock() -> MutexGuard<'static, ()> {
    PTY_LOCK.lock().unwrap_or_else(|e| e.into_inner())
}

/// A fresh directory under the target dir, removed and recreated for each test name.
pub fn temp_dir(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create test temp dir");
    dir
}

/// The workspace root (where `configs/` lives).
pub fn workspace_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The `platformd` binary of this build: cargo builds it for this package's integration tests
/// and names it in `CARGO_BIN_EXE_platformd`.
pub fn platformd_bin() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_platformd"))
}

/// One message of a log: topic, log time (ns) and the JSON payload.
#[derive(Debug, Clone)]
pub struct LogMessage {
    pub topic: String,
    pub log_time_ns: u64,
    pub json: serde_json::Value,
}

/// What a log holds: messages (in file order), metadata records and attachments, and whether
/// reading stopped early at a damaged or truncated end.
#[derive(Debug, Default)]
pub struct LogContents {
    pub messages: Vec<LogMessage>,
    pub metadata: std::collections::BTreeMap<String, std::collections::BTreeMap<String, String>>,
    pub attachments: std::collections::BTreeMap<String, Vec<u8>>,
    pub truncated: bool,
    /// The limits audit of the run's commands ([`audit_contents`]), done on every read of a
    /// daemon log, so every test that looks at a log it made audits it.
    pub audit: [AxisAudit; 4],
}

impl LogContents {
    /// The messages of `topic`, in file order (topics are named only by
    /// `format::Topic`).
    pub fn topic(&self, topic: format::Topic) -> impl Iterator<Item = &LogMessage> + '_ {
        self.messages
            .iter()
            .filter(move |m| m.topic == topic.name())
    }
}

/// Reads an MCAP log; with `tolerant`, a missing end magic or a truncated last record ends the
/// read instead of failing it.
pub fn read_log(path: &Path, tolerant: bool) -> LogContents {
    let bytes = std::fs::read(path).expect("read log");
    let opts = if tolerant {
        mcap::read::Options::IgnoreEndMagic.into()
    } else {
        Default::default()
    };
    let mut out = LogContents::default();
    for m in mcap::MessageStream::new_with_options(&bytes, opts).expect("log starts as MCAP") {
        match m {
            Ok(m) => out.messages.push(LogMessage {
                topic: m.channel.topic.clone(),
                log_time_ns: m.log_time,
                json: serde_json::from_slice(&m.data).expect("message is JSON"),
            }),
            Err(e) => {
                assert!(tolerant, "log {} unreadable: {e}", path.display());
                out.truncated = true;
                break;
            }
        }
    }
    for r in mcap::read::LinearReader::new_with_options(&bytes, opts).expect("log starts as MCAP") {
        match r {
            Ok(mcap::records::Record::Metadata(m)) => {
                out.metadata.insert(m.name, m.metadata);
            }
            Ok(mcap::records::Record::Attachment { header, data, .. }) => {
                out.attachments.insert(header.name, data.into_owned());
            }
            Ok(_) => {}
            Err(_) => break,
        }
    }
    if out.messages.iter().any(|m| m.topic == "/platform/command") {
        out.audit = audit_contents(&out, &path.display().to_string());
    }
    out
}

/// Files in `dir` whose name ends with `suffix`.
pub fn files_ending(dir: &Path, suffix: &str) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|d| {
            d.filter_map(Result::ok)
                .map(|e| e.path())
                .filter(|p| p.to_string_lossy().ends_with(suffix))
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

/// The worst of one axis in a limits audit: ratios of the largest step per tick to the speed
/// limit's `D` and of the largest change of step to the acceleration limit's `A` (microsteps
/// per tick and per tick^2, `stepper::planner::TickLimits`), and where they were.
#[derive(Debug, Clone, Default)]
pub struct AxisAudit {
    pub speed_ratio: f64,
    pub accel_ratio: f64,
    pub speed_at: String,
    pub accel_at: String,
}

/// The limits audit of issue 10: in the log at `path`, every axis's commanded microsteps per
/// tick (`/platform/command`) stay within the speed limit (`|d| <= D`) and their change from
/// one tick to the next within the acceleration limit plus one microstep per tick^2 of
/// quantisation (`|d - d_prev| <= A + 1`), in every phase: move-to-start, ramps, run, park, and
/// the first tick after a gap (`/tick` `skipped_before > 0`: the controllers rested during the
/// gap, so the step counts from rest). Homing is not judged: the controller runs to its switch
/// on its own at the homing speed (`HM`, checked against the axis's limit at setup; the daemon
/// commands nothing, the record's command holds where the axis was at connect, and the motion
/// is in the feedback), and the check restarts from rest at the last homing feedback after it. Records lost from the logger's queue (a gap in `/tick` `tick` not explained by
/// skipped ticks) restart the check from the next pair. The limits come from the platform
/// config stored in the log itself. Panics (fails the test) on any violation; returns the worst
/// ratios per axis and appends them to `CARGO_TARGET_TMPDIR/limits-audit.tsv` (one line per
/// log) so a suite run can report the worst over every log.
pub fn audit_limits(path: &Path) -> [AxisAudit; 4] {
    read_log(path, true).audit
}

/// [`audit_limits`] of a log already read; `name` says which in messages.
pub fn audit_contents(log: &LogContents, name: &str) -> [AxisAudit; 4] {
    use format::axes::AxisId;
    let text = log
        .metadata
        .get(format::METADATA_PLATFORM)
        .and_then(|m| m.get(format::METADATA_TEXT_KEY))
        .cloned()
        .unwrap_or_default();
    let config = if text.is_empty() {
        daemon::config::Config::builtin()
    } else {
        daemon::config::Config::parse(Path::new("(log)"), &text).expect("the log's config")
    };
    let setup = daemon::setup::Setup::new(&config).expect("the log's setup");
    let cmds: Vec<&LogMessage> = log.topic(format::Topic::PlatformCommand).collect();
    let targets: Vec<&LogMessage> = log.topic(format::Topic::PlatformTarget).collect();
    let ticks: Vec<&LogMessage> = log.topic(format::Topic::Tick).collect();
    let fbs: Vec<&LogMessage> = log.topic(format::Topic::PlatformFeedback).collect();
    let n = cmds.len().min(targets.len()).min(ticks.len());
    let mut out: [AxisAudit; 4] = Default::default();
    for a in AxisId::ALL {
        let lim = stepper::planner::TickLimits::new(&setup.axes[a], setup.period).expect("limits");
        let audit = &mut out[a.index()];
        // (position, step); the step is unknown (None) for the first record and after lost
        // records: the move into the first record started from a position not in the log.
        let mut prev: Option<(i64, Option<i64>)> = None;
        for k in 0..n {
            let tick = ticks[k].json["tick"].as_u64().expect("tick");
            let skipped = ticks[k].json["skipped_before"].as_u64().unwrap_or(0);
            let phase = targets[k].json["phase"].as_str().unwrap_or("").to_owned();
            let pos = cmds[k].json[a.name()]["usteps"].as_i64().expect("usteps");
            let contiguous =
                k > 0 && ticks[k - 1].json["tick"].as_u64().expect("tick") + 1 + skipped == tick;
            let Some((p0, d0)) = prev.filter(|_| contiguous) else {
                prev = Some((pos, None));
                continue;
            };
            let d = pos - p0;
            let d_prev = if skipped > 0 { Some(0) } else { d0 };
            // While homing the controller moves on its own at the homing speed (checked against
            // the axis's limit at setup) and the log samples it at the exchanges' wall times,
            // which a loaded machine spreads (seen: 304 microsteps between two samples at
            // 256 a tick); and the tick homing ends on, the counter jumps to the switch. So
            // homing is not judged here; the daemon commands nothing then.
            // The command holds at rest there (where the axis was at connect), and
            // move-to-start starts at rest from the homed counter, the last homing feedback.
            if phase == "homing" {
                let fb = fbs.get(k).and_then(|m| m.json[a.name()]["usteps"].as_i64());
                prev = fb.map(|p| (p, Some(0)));
                continue;
            }
            let at = format!("{name} tick {tick} ({phase})");
            let speed = d.abs() as f64 / lim.max_usteps_per_tick as f64;
            assert!(
                d.abs() <= lim.max_usteps_per_tick,
                "{a}: {d} microsteps in one tick > {} at {at}",
                lim.max_usteps_per_tick
            );
            if speed > audit.speed_ratio {
                (audit.speed_ratio, audit.speed_at) = (speed, at.clone());
            }
            let Some(d_prev) = d_prev else {
                prev = Some((pos, Some(d)));
                continue;
            };
            let dd = (d - d_prev).abs();
            assert!(
                dd <= lim.max_usteps_per_tick2 + 1,
                "{a}: step changed by {dd} microsteps/tick^2 > {} + 1 at {at}",
                lim.max_usteps_per_tick2
            );
            let accel = dd as f64 / lim.max_usteps_per_tick2 as f64;
            if accel > audit.accel_ratio {
                (audit.accel_ratio, audit.accel_at) = (accel, at);
            }
            prev = Some((pos, Some(d)));
        }
    }
    let mut line = name.to_owned();
    for (a, r) in AxisId::ALL.iter().zip(&out) {
        line.push_str(&format!(
            "\t{a}\t{:.4}\t{:.4}\t{}\t{}",
            r.speed_ratio, r.accel_ratio, r.speed_at, r.accel_at
        ));
    }
    line.push('\n');
    use std::io::Write;
    if let Ok(mut f) = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(Path::new(env!("CARGO_TARGET_TMPDIR")).join("limits-audit.tsv"))
    {
        let _ = f.write_all(line.as_bytes());
    }
    out
}

/// [`audit_limits`] on every complete `.mcap` log in `dir` (and its `.mcap.partial` files);
/// the number of logs audited.
pub fn audit_logs_in(dir: &Path) -> usize {
    let mut logs = files_ending(dir, ".mcap");
    logs.extend(files_ending(dir, ".mcap.partial"));
    for l in &logs {
        audit_limits(l);
    }
    logs.len()
}

/// Native drivers for both controllers of `setup`, over pty pairs, against virtual controllers
/// on `clock` (no line pacing: they share the loop's simulated time), each driver timed on the
/// same clock; `tweak` adjusts each controller's config (start positions, ceilings) before it
/// starts. Returns the drivers and the controllers (kept alive by the caller).
pub fn virtual_drivers(
    setup: &daemon::setup::Setup,
    clock: &stepper::clock::ManualClock,
    mut tweak: impl FnMut(format::axes::ControllerId, &mut stepper::virtual_controller::VirtualConfig),
) -> (
    format::axes::PerController<Box<dyn stepper::driver::Driver + Send>>,
    Vec<stepper::virtual_controller::VirtualController>,
) {
    use stepper::virtual_controller::{VirtualConfig, VirtualController};
    let mut controllers = Vec::new();
    let drivers = format::axes::PerController::from_fn(|c| {
        let [a, b] = setup.axes.of(c);
        let mut cfg = VirtualConfig::for_axes(&daemon::sim::Simulation::name(c), a, b);
        cfg.clock = std::sync::Arc::new(clock.clone());
        tweak(c, &mut cfg);
        let (ctl, master) = VirtualController::on_pty_pair(cfg).expect("virtual controller");
        controllers.push(ctl);
        let driver: Box<dyn stepper::driver::Driver + Send> = Box::new(
            stepper::driver::NativeDriver::new(stepper::controller::Controller::with_clock(
                stepper::transport::SerialTransport::from_port(Box::new(master)),
                setup.links[c].link,
                std::sync::Arc::new(clock.clone()),
            )),
        );
        driver
    });
    (drivers, controllers)
}

/// A logger on simulated time for a library-level run named `name`, in a fresh temp dir (also
/// returned).
pub fn test_logger(name: &str, plan: &plan::run_plan::RunPlan) -> (daemon::log::Logger, PathBuf) {
    let info = daemon::log::RunInfo {
        profile_name: name.into(),
        profile_text: plan.profile.text.clone(),
        config_text: String::new(),
        seed: 7,
        plan_json: "{}".into(),
        start_unix_ns: 0,
        tick_hz: 50.0,
        mode: format::RunMode::SimulateFast,
    };
    let dir = temp_dir(name);
    let logger = daemon::log::Logger::start(&dir, info, 100_000, true).expect("logger");
    (logger, dir)
}

/// `platformd sim-controller ARGS` in its own process and the pty path it prints and serves;
/// killed and reaped on drop.
pub struct SimController {
    pub child: std::process::Child,
    pub path: String,
}

impl SimController {
    pub fn start(args: &[&str]) -> SimController {
        use std::io::BufRead;
        let mut child = std::process::Command::new(platformd_bin())
            .arg("sim-controller")
            .args(args)
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::null())
            .spawn()
            .expect("sim-controller starts");
        let mut line = String::new();
        std::io::BufReader::new(child.stdout.take().expect("stdout"))
            .read_line(&mut line)
            .expect("sim-controller prints its path");
        SimController {
            child,
            path: line.trim().to_owned(),
        }
    }

    /// Sends `s` to the controller's process (SIGSTOP freezes it, SIGKILL kills it).
    pub fn signal(&self, s: nix::sys::signal::Signal) {
        let pid = nix::unistd::Pid::from_raw(i32::try_from(self.child.id()).expect("pid"));
        nix::sys::signal::kill(pid, s).expect("signal");
    }
}

impl Drop for SimController {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}
