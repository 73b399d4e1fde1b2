//! The `platformd` command line: exit statuses and messages for bad input. (This file also
//! makes `cargo test --workspace` build the binary that the workspace's `tests/` drive.)

use std::process::Command;

fn platformd(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_platformd"))
        .args(args)
        .current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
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
    assert_eq!(lines.next(), Some(platformd::synth_cmd::HEADER));
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), 10);
    assert!(rows[0].starts_with("0,") && rows[9].starts_with("1.8,"));
    assert!(rows.iter().all(|r| r.split(',').count() == 19));
}
