//! Bad input never panics (issue 10.9): any value of any key of the platform config and of a
//! profile, extreme floats included, is either accepted or refused with an error; setup and
//! planning of whatever is accepted do not panic either.

use daemon::config::Config;
use daemon::setup::Setup;
use plan::profile::Profile;
use plan::run_plan::RunPlan;
use proptest::prelude::*;
use std::path::Path;

/// Values that break naive code: zero, signs, subnormals, the ends of f64, non-finite, huge
/// integers, and ordinary ones.
fn extreme() -> impl Strategy<Value = String> {
    prop_oneof![
        Just("0".to_owned()),
        Just("-0.0".to_owned()),
        Just("1e-20".to_owned()),
        Just("5e-324".to_owned()),
        Just("1e300".to_owned()),
        Just("-1e300".to_owned()),
        Just("1.7976931348623157e308".to_owned()),
        Just("inf".to_owned()),
        Just("-inf".to_owned()),
        Just("nan".to_owned()),
        Just("9223372036854775807".to_owned()),
        Just("-9223372036854775808".to_owned()),
        Just("4294967296".to_owned()),
        (-1e6f64..1e6).prop_map(|v| format!("{v:e}")),
        (-1000i64..1000).prop_map(|v| v.to_string()),
    ]
}

const CONFIG_KEYS: &[(&str, &str)] = &[
    ("", "tick_hz"),
    ("", "ramp_s"),
    ("axes.level", "travel_min_mm"),
    ("axes.level", "travel_max_mm"),
    ("axes.level", "neutral_mm"),
    ("axes.level", "max_speed_mm_s"),
    ("axes.level", "max_accel_mm_s2"),
    ("axes.level", "lead_mm_per_rev"),
    ("axes.level", "microstep_division"),
    ("axes.lift", "neutral_mm"),
    ("axes.lift", "max_speed_mm_s"),
    ("axes.swing", "travel_min_deg"),
    ("axes.swing", "travel_max_deg"),
    ("axes.swing", "max_speed_deg_s"),
    ("axes.swing", "max_accel_deg_s2"),
    ("axes.swing", "gear_ratio"),
    ("axes.rotary", "gear_ratio"),
    ("axes.rotary", "microstep_division"),
    ("controllers.a", "baud"),
    ("controllers.a", "answer_ms"),
    ("controllers.b", "baud"),
    ("link", "retries"),
    ("link", "fault_after"),
    ("log", "queue_ticks"),
];

fn config_text(values: &[(usize, String)]) -> String {
    let mut tables: std::collections::BTreeMap<&str, Vec<String>> = Default::default();
    for (k, v) in values {
        let (table, key) = CONFIG_KEYS[*k % CONFIG_KEYS.len()];
        tables
            .entry(table)
            .or_default()
            .push(format!("{key} = {v}"));
    }
    let mut text = String::new();
    for (table, lines) in tables {
        if !table.is_empty() {
            text.push_str(&format!("[{table}]\n"));
        }
        // A key given twice is a TOML error, also fine: keep the first.
        let mut seen = std::collections::BTreeSet::new();
        for l in lines {
            if seen.insert(l.split(" = ").next().unwrap_or_default().to_owned()) {
                text.push_str(&l);
                text.push('\n');
            }
        }
    }
    text
}

/// The calm profile with some of its numbers replaced.
fn profile_text(values: &[(usize, String)]) -> String {
    let base = include_str!("../configs/calm.toml");
    let mut lines: Vec<String> = base.lines().map(str::to_owned).collect();
    let numeric: Vec<usize> = lines
        .iter()
        .enumerate()
        .filter(|(_, l)| {
            let v = l
                .split('=')
                .nth(1)
                .map(|v| v.split('#').next().unwrap_or("").trim());
            !l.trim_start().starts_with('#')
                && !l.contains("seed")
                && v.is_some_and(|v| v.parse::<f64>().is_ok())
        })
        .map(|(i, _)| i)
        .collect();
    for (k, v) in values {
        let i = numeric[*k % numeric.len()];
        let key = lines[i]
            .split('=')
            .next()
            .unwrap_or_default()
            .trim()
            .to_owned();
        lines[i] = format!("{key} = {v}");
    }
    lines.join("\n")
}

proptest! {
    // A fixed seed: CI sees the same 300 cases every run (a new seed found the two overflows
    // fixed with this test; change it to explore further).
    #![proptest_config(ProptestConfig {
        cases: 300,
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x5eed_2026_1214),
        ..ProptestConfig::default()
    })]

    #[test]
    fn any_config_value_is_accepted_or_refused(values in prop::collection::vec((0usize..64, extreme()), 1..6)) {
        let text = config_text(&values);
        if let Ok(config) = Config::parse(Path::new("fuzz.toml"), &text) {
            let _ = Setup::new(&config);
        }
    }

    #[test]
    fn any_profile_value_is_accepted_or_refused(values in prop::collection::vec((0usize..64, extreme()), 1..4)) {
        let text = profile_text(&values);
        if let Ok(profile) = Profile::parse(Path::new("fuzz.toml"), &text) {
            let _ = RunPlan::new(profile, Config::builtin().platform);
        }
    }
}
