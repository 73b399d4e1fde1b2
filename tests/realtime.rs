//! `[realtime]` in the platform config (issue 14): bad values exit 2 with a located error; a
//! process without the rights warns once at start and runs on; with the rights (root in CI)
//! every setting is either applied or warned about, never silently dropped.

use crate::util::{files_ending, platformd_bin, read_log, temp_dir, workspace_root};
use format::Topic;
use std::path::Path;
use std::process::{Command, Output};

const RT_CONFIG: &str = "ramp_s = 0.5\n[realtime]\npriority = 10\nlock_memory = true\ncpu = 0\n";

fn write_config(dir: &Path, text: &str) -> String {
    let p = dir.join("platform.toml");
    std::fs::write(&p, text).expect("write config");
    p.display().to_string()
}

/// A short fast simulated run with `config`, through `wrapper` (a command and its arguments
/// that exec platformd), logging into `dir`.
fn run_with(wrapper: &[&str], config: &str, dir: &Path) -> Output {
    let bin = platformd_bin();
    let log_dir = dir.display().to_string();
    let args = [
        "--profile",
        "configs/calm.toml",
        "--config",
        config,
        "--simulate",
        "--fast",
        "--duration-s",
        "1",
        "--log-dir",
        &log_dir,
    ];
    let mut cmd = match wrapper.split_first() {
        Some((first, rest)) => {
            let mut c = Command::new(first);
            c.args(rest).arg(&bin);
            c
        }
        None => Command::new(&bin),
    };
    cmd.args(args)
        .current_dir(workspace_root())
        .output()
        .expect("runs")
}

fn events(dir: &Path) -> Vec<(u64, String)> {
    let logs = files_ending(dir, ".mcap");
    assert_eq!(logs.len(), 1, "{logs:?}");
    read_log(&logs[0], false)
        .topic(Topic::Events)
        .map(|m| {
            (
                m.json["level"].as_u64().unwrap_or(0),
                m.json["message"].as_str().unwrap_or_default().to_owned(),
            )
        })
        .collect()
}

fn available(tool: &str) -> bool {
    Command::new(tool)
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success())
}

#[test]
fn bad_realtime_values_exit_2_naming_file_line_and_key() {
    let dir = temp_dir("realtime_bad");
    for (text, key, at) in [
        ("[realtime]\npriority = 0\n", "realtime.priority", ":2:12"),
        ("[realtime]\npriority = 100\n", "realtime.priority", ":2:12"),
        ("[realtime]\ncpu = -2\n", "realtime.cpu", ":2:7"),
        (
            "[realtime]\nlock_memory = \"yes\"\n",
            "realtime.lock_memory",
            ":2:15",
        ),
        ("[realtime]\nnice = -5\n", "nice", ":2:1"),
    ] {
        let config = write_config(&dir, text);
        let out = run_with(&[], &config, &dir);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{text}: {stderr}");
        assert!(
            stderr.contains(&format!("{config}{at}")) && stderr.contains(key),
            "{text}: {stderr}"
        );
        assert!(files_ending(&dir, ".mcap").is_empty(), "nothing written");
    }
}

// The rights are taken away for certain: the capabilities that override the limits are
// dropped from the bounding set (so the exec'd daemon cannot have them, even as root) and both
// limits are set to 0. The run must warn once, naming both settings, and end parked.
#[test]
fn without_the_rights_one_warning_and_the_run_goes_on() {
    if !(available("setpriv") && available("prlimit")) {
        eprintln!("skipped: setpriv and prlimit (util-linux) are needed to drop the rights");
        return;
    }
    let dir = temp_dir("realtime_no_rights");
    let config = write_config(&dir, RT_CONFIG);
    let wrapper = [
        "prlimit",
        "--rtprio=0:0",
        "--memlock=0:0",
        "setpriv",
        "--bounding-set",
        "-sys_nice,-ipc_lock",
    ];
    let out = run_with(&wrapper, &config, &dir);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    let warnings: Vec<&str> = stderr
        .lines()
        .filter(|l| l.starts_with("warning: realtime"))
        .collect();
    assert_eq!(warnings.len(), 1, "{stderr}");
    let w = warnings[0];
    assert!(
        w.contains("priority = 10") && w.contains("LimitRTPRIO"),
        "{w}"
    );
    assert!(
        w.contains("lock_memory") && w.contains("LimitMEMLOCK"),
        "{w}"
    );
    assert!(w.contains("the run goes on"), "{w}");
    let ev = events(&dir);
    let logged: Vec<_> = ev
        .iter()
        .filter(|(_, m)| m.starts_with("realtime: not applied"))
        .collect();
    assert_eq!(logged.len(), 1, "{ev:?}");
    assert_eq!(logged[0].0, 3, "a warning");
    assert!(
        String::from_utf8_lossy(&out.stdout).contains("parked at neutral"),
        "{stderr}"
    );
}

// With whatever rights this process has (root in CI: probably all of them), each setting is
// either applied (an info event names it) or named in the one warning.
#[test]
fn with_the_rights_each_setting_is_applied_or_warned() {
    let dir = temp_dir("realtime_rights");
    let config = write_config(&dir, RT_CONFIG);
    let out = run_with(&[], &config, &dir);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    let ev = events(&dir);
    let applied = ev
        .iter()
        .find(|(l, m)| *l == 2 && m.starts_with("realtime: "))
        .map_or("", |(_, m)| m.as_str());
    let warned = ev
        .iter()
        .find(|(l, m)| *l == 3 && m.starts_with("realtime: not applied"))
        .map_or("", |(_, m)| m.as_str());
    for (setting, done) in [
        ("priority = 10", "SCHED_FIFO priority 10"),
        ("lock_memory", "memory locked"),
        ("cpu = 0", "pinned to CPU 0"),
    ] {
        assert!(
            applied.contains(done) != warned.contains(setting),
            "{setting}: applied {applied:?}, warned {warned:?}"
        );
    }
}
