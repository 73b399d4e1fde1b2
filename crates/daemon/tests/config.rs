//! The platform config's parse (daemon::config): every table's keys, ranges and located
//! errors, against the shipped configs and hand-written ones.

use daemon::config::*;
use plan::input::InputError;
use plan::platform::Platform;
use std::path::Path;
use stepper::axis::Transmission;

fn parse(t: &str) -> Result<Config, InputError> {
    Config::parse(Path::new("p.toml"), t)
}

#[test]
fn empty_config_is_the_builtin_platform() {
    let c = parse("").expect("ok");
    assert_eq!(c.platform, Platform::builtin());
    assert_eq!(c.tick_hz, DEFAULT_TICK_HZ);
}

#[test]
fn shipped_platform_toml_is_valid() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/platform.toml");
    let c = Config::load(&path).expect("configs/platform.toml loads");
    assert_eq!(c.platform.axes[0].travel_max_m_or_rad, 0.4);
}

#[test]
fn overrides_reach_every_axis_in_si() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/bench-1khz.toml");
    let c = Config::load(&path).expect("bench-1khz loads");
    let [level, _, swing, rotary] = &c.platform.axes;
    assert_eq!(
        level.transmission,
        Transmission::LeadScrew {
            lead_m_per_rev: 0.001
        }
    );
    assert_eq!(swing.transmission, Transmission::Gear { ratio: 720.0 });
    assert_eq!(rotary.microstep_division.get(), 125);
    assert_eq!(c.link.fault_after, 100);
    assert!(c.link.pipeline);
    assert!(
        Config::builtin().link.pipeline,
        "pipelined by default (issue 25)"
    );
    assert!(
        !parse("[link]\npipeline = false\n")
            .expect("ok")
            .link
            .pipeline
    );
    let e = parse("[link]\npipeline = 1\n")
        .expect_err("not a boolean")
        .to_string();
    assert!(e.contains("pipeline") && e.contains('2'), "{e}");
    let c = parse(
        "[axes.swing]\nmax_speed_deg_s = 4\ntravel_min_deg = -10\n[axes.lift]\nneutral_mm = 30\n",
    )
    .expect("ok");
    assert!((c.platform.axes[2].max_speed_m_or_rad_per_s - 4f64.to_radians()).abs() < 1e-15);
    assert!((c.platform.axes[2].travel_min_m_or_rad + 10f64.to_radians()).abs() < 1e-15);
    assert!((c.platform.axes[1].neutral_m_or_rad - 0.030).abs() < 1e-15);
}

#[test]
fn bad_values_are_located() {
    let e = parse("[axes.level]\nmicrostep_division = 7\n").expect_err("bad");
    assert_eq!(e.line_col, Some((2, 22)));
    assert!(e.message.contains("5, 10, 20"), "{e}");
    let e = parse("tick_hz = -5\n").expect_err("bad");
    assert_eq!(e.key.as_deref(), Some("tick_hz"));
    let e = parse("[controllers.a]\nbaud = 12\n").expect_err("bad");
    assert!(e.message.contains("300 to 4000000"), "{e}");
    assert!(parse("[axes.level]\nneutral_mm = 500\n").is_err());
}

// Issue 10.13: an axis error points at the key that is wrong, in the config's units (before:
// at the axis's travel_min line, in SI; a neutral at the travel's end was blamed on the
// profile's scale.translation by the fit).
#[test]
fn axis_errors_name_the_wrong_key_in_config_units() {
    let e = parse("[axes.lift]\ntravel_min_mm = 0.0\nneutral_mm = 0.0\n").expect_err("end");
    assert_eq!(e.key.as_deref(), Some("axes.lift.neutral_mm"), "{e}");
    assert_eq!(e.line_col, Some((3, 14)), "{e}");
    assert!(
        e.message
            .contains("0 mm is at the end of the travel 0 .. 75 mm"),
        "{e}"
    );
    let e = parse("[axes.level]\ntravel_max_mm = 100\nneutral_mm = 150\n").expect_err("out");
    assert_eq!(e.key.as_deref(), Some("axes.level.neutral_mm"), "{e}");
    assert!(
        e.message
            .contains("150 mm is outside the travel 0 .. 100 mm"),
        "{e}"
    );
    let e = parse("[axes.swing]\nneutral_deg = 20\n").expect_err("out");
    assert_eq!(e.key.as_deref(), Some("axes.swing.neutral_deg"), "{e}");
    assert!(e.message.contains("deg"), "{e}");
    assert!(
        parse("bogus = 1\n")
            .expect_err("unknown")
            .message
            .contains("bogus")
    );
}

// [feed] and [terminal] are accepted, validated by their modules, errors located.
#[test]
fn feed_and_terminal_tables() {
    let c = parse("").expect("ok");
    assert!(c.rig.feed.is_none() && c.rig.terminal.is_none());
    let c = parse(
        "tick_hz = 50\n[feed]\nudp = \"127.0.0.1:10110\"\nlatency_s = 0.05\n[terminal]\nudp = \"127.0.0.1:10111\"\nsilence_s = 0.5\n",
    )
    .expect("ok");
    let f = c.rig.feed.expect("feed");
    assert_eq!(f.latency_s, 0.05);
    assert_eq!(c.rig.terminal.expect("terminal").silence_s, 0.5);
    let e = parse("[feed]\nudp = \"127.0.0.1:1\"\nrate_hz = 500\n").expect_err("rate");
    assert_eq!(
        (e.key.as_deref(), e.line_col.map(|l| l.0)),
        (Some("feed.rate_hz"), Some(3))
    );
    assert!(e.message.contains("200"), "{e}");
    let e = parse("\n[terminal]\nudp = \"nowhere\"\n").expect_err("addr");
    assert_eq!(
        (e.key.as_deref(), e.line_col.map(|l| l.0)),
        (Some("terminal.udp"), Some(3))
    );
}

#[test]
fn homing_keys_are_parsed_and_checked() {
    use plan::platform::HomeMode;
    let c = parse("").expect("ok");
    let modes = c.homing.axes.map(|h| h.mode);
    assert_eq!(
        modes,
        [
            HomeMode::LowerSwitch,
            HomeMode::LowerSwitch,
            HomeMode::LowerSwitch,
            HomeMode::None
        ]
    );
    assert_eq!(c.homing.timeout_s, None);
    let c = parse("[axes.lift]\nhome = \"none\"\n[axes.swing]\nhome_speed_deg_s = 2\n[homing]\ntimeout_s = 12\n")
        .expect("ok");
    assert_eq!(c.homing.axes[1].mode, HomeMode::None);
    assert!(
        (c.homing.axes[2].speed_m_or_rad_per_s.expect("speed") - 2f64.to_radians()).abs() < 1e-15
    );
    assert_eq!(c.homing.timeout_s, Some(12.0));
    let e = parse("[axes.rotary]\nhome = \"lower-switch\"\n").expect_err("no switch");
    assert_eq!(
        (e.key.as_deref(), e.line_col),
        (Some("axes.rotary.home"), Some((2, 8)))
    );
    assert!(e.message.contains("continuous"), "{e}");
    let e = parse("[axes.level]\nhome = \"upper\"\n").expect_err("bad mode");
    assert!(e.message.contains("\"grbl\" or \"none\""), "{e}");
    let e = parse("[axes.level]\nhome_speed_mm_s = 17\n").expect_err("too fast");
    assert_eq!(e.key.as_deref(), Some("axes.level.home_speed_mm_s"), "{e}");
    assert!(e.message.contains("<= 16"), "{e}");
    let e = parse("[homing]\ntimeout_s = 0.5\n").expect_err("too short");
    assert_eq!(e.key.as_deref(), Some("homing.timeout_s"), "{e}");
}

// [plant.NAME] reaches the config in SI, ideal without it; errors are located in the
// platform config as in a --plant file (plan::platform::plant has the full range tests).
#[test]
fn plant_tables_are_parsed_and_checked() {
    use format::axes::AxisId;
    assert!(parse("").expect("ok").plant.values().all(|p| p.is_ideal()));
    let c = parse("tick_hz = 50\n[plant.swing]\nbacklash_deg = 0.1\n").expect("ok");
    let swing = c.plant[AxisId::Swing];
    assert!((swing.backlash_m_or_rad - 0.1f64.to_radians()).abs() < 1e-15);
    assert!(c.plant[AxisId::Lift].is_ideal());
    let e = parse("tick_hz = 50\n[plant.lift]\ndeadband_mm = 20\n").expect_err("too wide");
    assert_eq!(
        (e.key.as_deref(), e.line_col),
        (Some("plant.lift.deadband_mm"), Some((3, 15)))
    );
    assert!(e.message.contains("0 to 10 mm"), "{e}");
}

#[test]
fn realtime_table_is_parsed_and_checked() {
    assert!(parse("").expect("ok").realtime.is_off());
    let c = parse("tick_hz = 100\n[realtime]\npriority = 80\nlock_memory = true\ncpu = 1\n")
        .expect("ok");
    assert_eq!(c.realtime.priority, Some(80));
    assert!(c.realtime.lock_memory);
    assert_eq!(c.realtime.cpu, Some(1));
    let e = parse("[realtime]\npriority = 120\n").expect_err("bad");
    assert_eq!(
        (e.key.as_deref(), e.line_col),
        (Some("realtime.priority"), Some((2, 12)))
    );
    let e = parse("[realtime]\nlock_memory = 1\n").expect_err("not a boolean");
    assert_eq!(e.line_col.map(|(l, _)| l), Some(2), "{e}");
    assert!(
        parse("[realtime]\nnice = 3\n")
            .expect_err("unknown")
            .message
            .contains("nice")
    );
}

// The shipped sensor example loads: a PASHR sensor with its divergence bounds, and the swing's
// 0.1 deg backlash behind the virtual controller.
#[test]
fn shipped_sensor_config_is_valid() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/sensor-sim.toml");
    let c = Config::load(&path).expect("configs/sensor-sim.toml loads");
    let s = c.rig.sensor.expect("a sensor");
    assert_eq!(s.sensor.format, format::SensorFormat::Pashr);
    assert_eq!(s.divergence.hold_s, 0.5);
    // 6 x 0.01 deg noise + 0.005 deg (half PASHR's 0.01) + the 0.1 deg backlash allowance.
    let swing = s.divergence.bound[format::axes::AxisId::Swing].expect("swing watched");
    assert!(
        (swing.to_degrees() - 0.165).abs() < 1e-9,
        "{}",
        swing.to_degrees()
    );
    assert!(s.divergence.bound[format::axes::AxisId::Level].is_none());
    let b = c.plant[format::axes::AxisId::Swing].backlash_m_or_rad;
    assert!((b - 0.1f64.to_radians()).abs() < 1e-15);
}
