//! The motion sensor in a real run of the binary (issue 23): `--simulate --fast` with a
//! `[sensor]` starts the virtual sensor on the virtual plant's true plate; the daemon reads it
//! through the input real hardware takes, logs every sample on `/platform/measured`, and a
//! plate that parts from the counters (lost steps on a lift whose motor pulls out) is a fault:
//! exit 3, every controller emergency-stopped.

use crate::util::{files_ending, platformd_bin, read_log, temp_dir, workspace_root};
use std::path::Path;
use std::process::{Command, Output};

fn run(config: &Path, duration_s: &str, logs: &Path) -> Output {
    Command::new(platformd_bin())
        .args([
            "--profile",
            "configs/storm.toml",
            "--config",
            &config.display().to_string(),
            "--simulate",
            "--fast",
            "--duration-s",
            duration_s,
            "--log-dir",
            &logs.display().to_string(),
        ])
        .current_dir(workspace_root())
        .output()
        .expect("runs")
}

const SENSOR: &str = "[sensor]\nudp = \"127.0.0.1:0\"\nformat = \"pashr\"\nrate_hz = 25\n\n\
                      [sensor.sim]\nnoise_deg = 0.01\n";

// An ideal plant and a 0.01 deg sensor: every sample is logged, the plate follows the computed
// motion, and the report's measure of it (offline::fidelity over the log) reads the swing's and
// the rotary's average amplitude within 0.25 % of the computed one over one minute (six or seven
// waves: the 0.01 deg noise and PASHR's 0.01 deg resolution on the rotary's 1.5 deg amplitude
// leave about 0.1 %; docs/sensor.md has the ten-minute figure, under 0.1 %).
#[test]
fn an_ideal_plant_is_measured_as_computed() {
    let dir = temp_dir("sensor_run_ideal");
    let config = dir.join("platform.toml");
    std::fs::write(&config, SENSOR).expect("write");
    let logs = dir.join("logs");
    let out = run(&config, "60", &logs);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("motion sensor: "), "{stdout}");
    let log_path = files_ending(&logs, ".mcap").pop().expect("a log");
    let contents = read_log(&log_path, false);
    let measured: Vec<_> = contents.topic(format::Topic::PlatformMeasured).collect();
    // 25 Hz over homing, move to start, 80 s of sea time and the park.
    assert!(measured.len() > 25 * 80, "{} samples", measured.len());
    let first: format::MeasuredMsg =
        serde_json::from_value(measured[0].json.clone()).expect("a MeasuredMsg");
    assert_eq!(first.format, format::SensorFormat::Pashr);
    assert!(first.axes.0[format::axes::AxisId::Level].is_none());
    assert!(first.axes.0[format::axes::AxisId::Swing].is_some());

    let log =
        offline::run_log::read_log(&std::fs::read(&log_path).expect("read")).expect("log reads");
    let segments = offline::fidelity::fidelity(&log, 50.0);
    assert_eq!(segments.len(), 1);
    for d in &segments[0].dofs {
        let a = d.amplitudes.as_ref().expect("amplitudes");
        if matches!(
            d.axis,
            format::axes::AxisId::Swing | format::axes::AxisId::Rotary
        ) {
            assert!(
                a.error_pct().abs() < 0.25,
                "{}: {} % ({} vs {})",
                d.axis.name(),
                a.error_pct(),
                a.measured,
                a.computed
            );
        }
    }
}

// A lift whose motor pulls out at 10 mm/s (the planner asks for up to 16 mm/s): the steps lost
// part the plate from the counter, and the divergence fault fires within 1 s of the first frame
// past the pull-out speed, naming both values; every controller is emergency-stopped and
// confirmed, exit 3.
#[test]
fn lost_steps_on_the_lift_are_a_divergence_fault() {
    let dir = temp_dir("sensor_run_steploss");
    let config = dir.join("platform.toml");
    std::fs::write(
        &config,
        format!("{SENSOR}\n[plant.lift]\npullout_speed_mm_s = 10\n"),
    )
    .expect("write");
    let logs = dir.join("logs");
    let out = run(&config, "120", &logs);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(3), "{stdout}");
    assert!(
        stdout.contains("fault: motion sensor: lift measured")
            && stdout.contains("lost steps or a jam; emergency stop: A confirmed, B confirmed"),
        "{stdout}"
    );
    let log_path = files_ending(&logs, ".mcap").pop().expect("a log");
    let contents = read_log(&log_path, false);
    // The lift's microsteps per mm: 200 steps x 20 per 5 mm.
    let pullout_usteps_per_s = 10.0 * 200.0 * 20.0 / 5.0;
    let first_past = contents
        .topic(format::Topic::PlatformCommand)
        .find(|m| {
            m.json["lift"]["step_rate_usteps_per_s"]
                .as_f64()
                .is_some_and(|r| r >= pullout_usteps_per_s)
        })
        .map(|m| m.log_time_ns)
        .expect("a frame past the pull-out speed");
    let fault_at = contents
        .topic(format::Topic::Events)
        .find(|m| {
            m.json["message"]
                .as_str()
                .is_some_and(|t| t.contains("lost steps or a jam"))
        })
        .map(|m| m.log_time_ns)
        .expect("the fault's event");
    let after_s = (fault_at as f64 - first_past as f64) / 1e9;
    assert!((0.0..1.0).contains(&after_s), "fault {after_s} s after");
}

// `[sensor.divergence]` is checked like every table: an unknown key or a value out of range
// exits 2 naming the file, line and key; nothing is logged.
#[test]
fn a_bad_divergence_key_is_refused_located() {
    let dir = temp_dir("sensor_run_bad");
    let logs = dir.join("logs");
    for (text, needle) in [
        (
            format!("{SENSOR}[sensor.divergence]\nhold_s = -1\n"),
            "platform.toml:9:10: sensor.divergence.hold_s: -1 is out of range",
        ),
        (
            format!("{SENSOR}[sensor.divergence]\nbound = 1\n"),
            "unknown field `bound`",
        ),
    ] {
        let config = dir.join("platform.toml");
        std::fs::write(&config, text).expect("write");
        let out = run(&config, "5", &logs);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{stderr}");
        assert!(stderr.contains(needle), "{needle}: {stderr}");
        assert!(files_ending(&logs, ".mcap").is_empty());
    }
}
