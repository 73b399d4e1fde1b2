//! The `platformd` command line: exit statuses and messages for bad input.

use crate::util::{platformd_bin, temp_dir, workspace_root};
use std::process::Command;

fn platformd(args: &[&str]) -> std::process::Output {
    Command::new(platformd_bin())
        .args(args)
        .current_dir(workspace_root())
        .output()
        .expect("runs")
}

#[test]
fn no_arguments_is_a_usage_error() {
    let out = platformd(&[]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--profile"));
}

#[test]
fn missing_profile_file_exits_2_naming_it() {
    let out = platformd(&["plan", "--profile", "configs/no-such.toml"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("configs/no-such.toml"));
}

// `--fast` with nothing to end it (no --duration-s, no campaign) would run and log for ever:
// refused, exit 2, nothing written.
#[test]
fn fast_without_a_duration_is_refused() {
    let dir = temp_dir("cli_fast_forever");
    let logs = dir.join("logs");
    let out = platformd(&[
        "--profile",
        "configs/storm.toml",
        "--simulate",
        "--fast",
        "--log-dir",
        logs.to_str().unwrap_or_default(),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("--fast needs --duration-s (or --campaign)"),
        "{stderr}"
    );
    assert!(!logs.exists(), "nothing written");
}

#[test]
fn fast_without_simulate_is_refused() {
    let out = platformd(&["--profile", "configs/storm.toml", "--fast"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--fast needs --simulate"));
}

#[test]
fn plan_text_names_the_binding_limit() {
    let out = platformd(&[
        "plan",
        "--profile",
        "configs/paper-example.toml",
        "--format",
        "text",
    ]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("35 bins") && text.contains("is set by the lift position"),
        "{text}"
    );
}

#[test]
fn synth_writes_the_documented_header_and_rows() {
    let out = platformd(&[
        "synth",
        "--profile",
        "configs/paper-example.toml",
        "--duration-s",
        "2",
        "--rate-hz",
        "5",
    ]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some(offline::synth::HEADER));
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), 10);
    assert!(rows[0].starts_with("0,") && rows[9].starts_with("1.8,"));
    assert!(rows.iter().all(|r| r.split(',').count() == 19));
}

#[test]
fn a_run_that_cannot_fit_is_refused_with_exit_2_and_no_log() {
    let dir = temp_dir("cli_refusal");
    let calm = std::fs::read_to_string(workspace_root().join("configs/calm.toml")).expect("calm");
    let profile = dir.join("calm-exact.toml");
    std::fs::write(
        &profile,
        calm.replace("rotation = \"scale\"", "rotation = \"exact\""),
    )
    .expect("write");
    let logs = dir.join("logs");
    let out = platformd(&[
        "--profile",
        profile.to_str().unwrap_or_default(),
        "--simulate",
        "--fast",
        "--duration-s",
        "10",
        "--log-dir",
        logs.to_str().unwrap_or_default(),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    // Names the axis, the peak, the limit and the options.
    for needle in [
        "scale.rotation",
        "swing peak velocity",
        "exceeds its limit",
        "8.00 deg/s",
        "\"scale\"",
        "\"saturate\"",
    ] {
        assert!(stderr.contains(needle), "'{needle}' in {stderr}");
    }
    assert!(!logs.exists(), "nothing started, no log");
}

// `platformd recover` on a file that is missing, not MCAP or empty, or with an `--out` that
// exists, is bad input: exit 2, the file named, nothing written or removed.
#[test]
fn recover_refuses_bad_input_with_exit_2() {
    let dir = temp_dir("cli_recover");
    let junk = dir.join("junk.mcap.partial");
    std::fs::write(&junk, b"not an mcap file").expect("write");
    let empty = dir.join("empty.mcap.partial");
    std::fs::write(&empty, b"").expect("write");
    let taken = dir.join("taken.mcap");
    std::fs::write(&taken, b"x").expect("write");
    let missing = dir.join("missing.mcap.partial");
    let s = |p: &std::path::Path| p.display().to_string();
    for (args, needle) in [
        (vec!["recover".to_owned(), s(&missing)], "cannot read"),
        (vec!["recover".to_owned(), s(&junk)], "is not an MCAP log"),
        (vec!["recover".to_owned(), s(&empty)], "is empty"),
        (
            vec!["recover".to_owned(), s(&junk), "--out".into(), s(&taken)],
            "exists: not replaced",
        ),
    ] {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let out = platformd(&args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(needle), "{args:?}: {stderr}");
    }
    assert!(junk.exists() && empty.exists());
    assert_eq!(std::fs::read(&taken).ok(), Some(b"x".to_vec()));
    let mut left: Vec<_> = std::fs::read_dir(&dir)
        .expect("dir")
        .filter_map(Result::ok)
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    left.sort();
    assert_eq!(
        left,
        ["empty.mcap.partial", "junk.mcap.partial", "taken.mcap"]
    );
}

// Both controllers on one port (issue 25, point 8): refused at the config, exit 2, naming both
// keys, and no log written; before, the run got as far as opening the second port ("Unable to
// acquire exclusive lock", exit 3) and left a log `report` refuses. Also the same device under
// two names (a symlink, as /dev/serial/by-id gives), and the built-in b port taken by a.
#[test]
fn two_controllers_on_one_port_are_refused_naming_both_keys() {
    let dir = temp_dir("cli_one_port");
    let device = dir.join("ttyUSB0");
    std::fs::write(&device, "").expect("device stand-in");
    let link = dir.join("by-id-link");
    std::os::unix::fs::symlink(&device, &link).expect("symlink");
    let (d, l) = (device.display(), link.display());
    for (name, text, says) in [
        (
            "same",
            format!("[controllers.a]\nport = \"{d}\"\n[controllers.b]\nport = \"{d}\"\n"),
            "the same port as controllers.a.port",
        ),
        (
            "linked",
            format!("[controllers.a]\nport = \"{d}\"\n[controllers.b]\nport = \"{l}\"\n"),
            "the same device as controllers.a.port",
        ),
        (
            "builtin-b",
            "[controllers.a]\nport = \"/dev/ttyUSB1\"\n".to_owned(),
            "the same port as controllers.b.port",
        ),
    ] {
        let config = dir.join(format!("{name}.toml"));
        std::fs::write(&config, text).expect("config");
        let logs = dir.join(format!("logs-{name}"));
        let out = platformd(&[
            "--profile",
            "configs/storm.toml",
            "--config",
            config.to_str().unwrap_or_default(),
            "--log-dir",
            logs.to_str().unwrap_or_default(),
            "--duration-s",
            "1",
        ]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{name}: {stderr}");
        assert!(stderr.contains(says), "{name}: {stderr}");
        assert!(
            stderr.contains("controllers.a.port") && stderr.contains("controllers.b.port"),
            "{name}: {stderr}"
        );
        assert!(!logs.exists(), "{name}: a log directory was made");
    }
}

// `plan` at a terminal is read by a person: text by default (it printed 6,579 lines of JSON),
// JSON when asked for (issue 27).
#[test]
fn plan_prints_text_by_default_and_json_when_asked() {
    let out = platformd(&["plan", "--profile", "configs/paper-example.toml"]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("is set by the lift position"), "{text}");
    assert!(serde_json::from_slice::<serde_json::Value>(&out.stdout).is_err());
    let out = platformd(&[
        "plan",
        "--profile",
        "configs/paper-example.toml",
        "--format",
        "json",
    ]);
    assert!(out.status.success());
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert!(json["sea"].is_object(), "{json}");
}
