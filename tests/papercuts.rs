//! The papercuts a new user hit in the tryout (issue 13, point 5) and the packaging commands
//! (point 4): each test drives the real `platformd` binary the way the user did.

use crate::util::{files_ending, platformd_bin, temp_dir, workspace_root};
use std::io::{BufRead, BufReader, Read};
use std::path::Path;
use std::process::{Command, Output, Stdio};

fn platformd(args: &[&str]) -> Output {
    Command::new(platformd_bin())
        .args(args)
        .current_dir(workspace_root())
        .output()
        .expect("runs")
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn s(p: &Path) -> String {
    p.display().to_string()
}

/// `plan --format json` of `args`, parsed.
fn plan_json(args: &[&str]) -> serde_json::Value {
    let mut all = vec!["plan", "--format", "json"];
    all.extend_from_slice(args);
    let out = platformd(&all);
    assert!(out.status.success(), "{}", stderr(&out));
    serde_json::from_slice(&out.stdout).expect("plan JSON")
}

/// A platform config whose lift has twice the built-in travel (150 mm, neutral 75 mm).
fn tall_lift_config(dir: &Path) -> std::path::PathBuf {
    let p = dir.join("tall-lift.toml");
    std::fs::write(
        &p,
        "[axes.lift]\ntravel_min_mm = 0.0\ntravel_max_mm = 150.0\nneutral_mm = 75.0\n",
    )
    .expect("write config");
    p
}

// The scale fit of plan, synth and sweep is the user's platform: with a lift of twice the
// travel, the lift no longer binds and the translation factor grows; synth's targets and
// sweep's factor grow with it.
#[test]
fn plan_synth_and_sweep_take_the_platform_config() {
    let dir = temp_dir("papercuts_config");
    let config = tall_lift_config(&dir);
    let builtin = plan_json(&["--profile", "configs/storm.toml"]);
    let tall = plan_json(&["--profile", "configs/storm.toml", "--config", &s(&config)]);
    let f0 = builtin["scale"]["translation"].as_f64().expect("factor");
    let f1 = tall["scale"]["translation"].as_f64().expect("factor");
    assert!(f1 > 1.05 * f0, "{f0} -> {f1}");
    assert_eq!(builtin["scale"]["binding"], "lift position");
    assert_ne!(tall["scale"]["binding"], "lift position");
    let r = f1 / f0;

    let synth = |config: Option<&Path>| {
        let mut args = vec![
            "synth".to_owned(),
            "--profile".into(),
            "configs/storm.toml".into(),
            "--duration-s".into(),
            "20".into(),
            "--rate-hz".into(),
            "2".into(),
        ];
        if let Some(c) = config {
            args.extend(["--config".into(), s(c)]);
        }
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let out = platformd(&args);
        assert!(out.status.success(), "{}", stderr(&out));
        let text = stdout(&out);
        text.lines()
            .skip(1)
            .filter_map(|r| r.split(',').nth(16)?.parse::<f64>().ok())
            .collect::<Vec<f64>>()
    };
    // The lift target about neutral scales with the factor (neutral 0.0375 -> 0.075 m).
    let peak = |v: &[f64], neutral: f64| v.iter().map(|x| (x - neutral).abs()).fold(0.0, f64::max);
    let (a, b) = (synth(None), synth(Some(&config)));
    assert_eq!(a.len(), 40);
    let ratio = peak(&b, 0.075) / peak(&a, 0.0375);
    assert!((ratio - r).abs() < 1e-6 * r, "{ratio} {r}");

    let sweep = |config: Option<&Path>| {
        let mut args = vec![
            "sweep".to_owned(),
            "--wind-grades".into(),
            "8".into(),
            "--speed-grades".into(),
            "2".into(),
        ];
        if let Some(c) = config {
            args.extend(["--config".into(), s(c)]);
        }
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let out = platformd(&args);
        assert!(out.status.success(), "{}", stderr(&out));
        let text = stdout(&out);
        let header: Vec<&str> = text.lines().next().unwrap_or_default().split(',').collect();
        let col = header
            .iter()
            .position(|c| *c == "translation_factor")
            .expect("column");
        text.lines()
            .nth(1)
            .and_then(|r| r.split(',').nth(col))
            .and_then(|v| v.parse::<f64>().ok())
            .expect("factor")
    };
    let (a, b) = (sweep(None), sweep(Some(&config)));
    assert!(b > 1.05 * a, "{a} {b}");

    // A bad config is located and exits 2.
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "[axes.lift]\ntravel_max_mm = \"tall\"\n").expect("write");
    let out = platformd(&[
        "plan",
        "--profile",
        "configs/storm.toml",
        "--config",
        &s(&bad),
    ]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(stderr(&out).contains("bad.toml:2"), "{}", stderr(&out));
}

// A typo under a header with a trailing comment names the key path without the comment.
#[test]
fn a_typo_under_a_commented_header_names_the_plain_key_path() {
    let dir = temp_dir("papercuts_key_path");
    let storm =
        std::fs::read_to_string(workspace_root().join("configs/storm.toml")).expect("storm");
    assert!(storm.contains("[ship.roll]                 # the paper's roll"));
    let typo = dir.join("typo.toml");
    std::fs::write(&typo, storm.replace("damping = 0.06", "dampng = 0.06")).expect("write");
    let out = platformd(&["plan", "--profile", &s(&typo)]);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains(": ship.roll.dampng: "), "{err}");
    assert!(!err.contains('#') && !err.contains(']'), "{err}");
}

// A negative duration is the command line's fault, said as such, for the run and for synth.
#[test]
fn a_negative_duration_is_refused_naming_the_flag() {
    for args in [
        &[
            "synth",
            "--profile",
            "configs/storm.toml",
            "--duration-s",
            "-1",
            "--rate-hz",
            "5",
        ][..],
        &[
            "synth",
            "--profile",
            "configs/storm.toml",
            "--duration-s=-1",
            "--rate-hz",
            "5",
        ],
        &[
            "--profile",
            "configs/storm.toml",
            "--simulate",
            "--fast",
            "--duration-s",
            "-1",
        ],
        &[
            "--profile",
            "configs/storm.toml",
            "--simulate",
            "--fast",
            "--duration-s=-1",
        ],
    ] {
        let out = platformd(args);
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert_eq!(
            err.trim(),
            "error: --duration-s must be >= 0 (got -1)",
            "{args:?}"
        );
    }
    let out = platformd(&[
        "synth",
        "--profile",
        "configs/storm.toml",
        "--duration-s",
        "1",
        "--rate-hz",
        "-5",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(stderr(&out).trim(), "error: --rate-hz must be > 0 (got -5)");
}

/// True when `text` holds Rust debug formatting of a struct or enum (`Name { field: ... }`) or
/// a capitalised enum variant where a plain word belongs.
fn looks_like_debug(text: &str) -> bool {
    text.contains(" { ") && text.contains(": ") && text.contains(" }")
        || text.contains("Paper")
        || text.contains("Exact")
        || text.contains("Slope")
        || text.contains("Elevation")
}

// User output says plain words and values, never Rust's debug text.
#[test]
fn user_output_has_no_debug_text() {
    let json = plan_json(&["--profile", "configs/storm.toml"]);
    assert_eq!(json["sea"]["spectrum"], "paper");
    assert_eq!(json["ship"]["encounter"], "paper");
    assert!(!looks_like_debug(&json.to_string()), "{json}");
    let out = platformd(&[
        "plan",
        "--profile",
        "configs/storm.toml",
        "--format",
        "text",
    ]);
    let text = stdout(&out);
    assert!(text.contains("encounter paper"), "{text}");
    assert!(!looks_like_debug(&text), "{text}");

    // The sim-controller's exit line.
    let mut child = Command::new(platformd_bin())
        .args(["sim-controller", "--baud", "0"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    let mut first = String::new();
    BufReader::new(child.stdout.take().expect("stdout"))
        .read_line(&mut first)
        .expect("path line");
    assert!(first.starts_with("/dev/"), "{first}");
    nix::sys::signal::kill(
        nix::unistd::Pid::from_raw(child.id() as i32),
        nix::sys::signal::Signal::SIGTERM,
    )
    .expect("signal");
    let status = child.wait().expect("exits");
    let mut err = String::new();
    child
        .stderr
        .take()
        .expect("stderr")
        .read_to_string(&mut err)
        .expect("stderr");
    assert!(status.success(), "{err}");
    assert!(
        err.contains("virtual controller stopped: 0 commands"),
        "{err}"
    );
    assert!(
        !err.contains("VirtualStats") && !looks_like_debug(&err),
        "{err}"
    );

    // The sim-terminal's exit line (it printed `SimStats { datagrams: 0, ... }`).
    let out = platformd(&[
        "sim-terminal",
        "--feed-udp",
        "127.0.0.1:0",
        "--status-udp",
        "127.0.0.1:9",
        "--duration-s",
        "0.2",
    ]);
    let err = stderr(&out);
    assert!(out.status.success(), "{err}");
    assert!(
        err.contains("simulated terminal stopped: 0 datagrams"),
        "{err}"
    );
    assert!(
        !err.contains("SimStats") && !looks_like_debug(&err),
        "{err}"
    );
}

// `--inject-fault` says its fault in the flag's words, and one the run ends before is not
// silently dropped: the summary and the log's events say it never fired.
#[test]
fn an_injection_after_the_end_is_said_and_faults_read_plainly() {
    let dir = temp_dir("papercuts_inject");
    let logs = dir.join("logs");
    let out = platformd(&[
        "--profile",
        "configs/calm.toml",
        "--simulate",
        "--fast",
        "--no-home",
        "--duration-s",
        "4",
        "--inject-fault",
        "b:delay@2",
        "--inject-fault",
        "a:stall@500",
        "--log-dir",
        &s(&logs),
    ]);
    let text = stdout(&out);
    assert!(out.status.success(), "{text}{}", stderr(&out));
    let never = text
        .lines()
        .find(|l| l.contains("never fired"))
        .unwrap_or_else(|| panic!("no word of the stall at 500 s: {text}"));
    assert!(
        never.starts_with("warning: --inject-fault stall into controller A at 500.0 s never fired")
            && never.contains("the run ended at"),
        "{never}"
    );
    let log = files_ending(&logs, ".mcap");
    let log = crate::util::read_log(log.last().expect("a log"), false);
    let events: Vec<String> = log
        .topic(format::Topic::Events)
        .map(|m| m.json["message"].as_str().unwrap_or_default().to_owned())
        .collect();
    assert!(
        events
            .iter()
            .any(|e| e == "injecting delay (the next 5 replies by 30 ms each) into controller B"),
        "{events:#?}"
    );
    let never = never.trim_start_matches("warning: ");
    assert!(events.iter().any(|e| e == never), "{events:#?}");
    assert!(!events.iter().any(|e| looks_like_debug(e)), "{events:#?}");
}

// `plan ... | head` (a reader that stops early): no panic, no backtrace, exit 0.
#[test]
fn a_closed_pipe_ends_the_output_quietly() {
    for args in [
        &["plan", "--profile", "configs/storm.toml"][..],
        &[
            "plan",
            "--profile",
            "configs/storm.toml",
            "--format",
            "text",
        ],
        &[
            "synth",
            "--profile",
            "configs/storm.toml",
            "--duration-s",
            "600",
            "--rate-hz",
            "50",
        ],
        &["completions", "bash"],
        &["man"],
    ] {
        let mut child = Command::new(platformd_bin())
            .args(args)
            .current_dir(workspace_root())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .env("RUST_BACKTRACE", "1")
            .spawn()
            .expect("spawn");
        // Read one line, then close the pipe as `head -1` does.
        let mut line = String::new();
        let mut out = BufReader::new(child.stdout.take().expect("stdout"));
        out.read_line(&mut line).expect("one line");
        drop(out);
        let status = child.wait().expect("exits");
        let mut err = String::new();
        child
            .stderr
            .take()
            .expect("stderr")
            .read_to_string(&mut err)
            .expect("stderr");
        assert!(!line.is_empty(), "{args:?}");
        assert!(status.success(), "{args:?}: {status} {err}");
        assert!(
            !err.contains("panicked") && !err.contains("Broken pipe"),
            "{args:?}: {err}"
        );
    }
}

// A log directory that is a file, or that cannot hold a file, is bad input: exit 2, a clear
// message, nothing left behind.
#[test]
fn an_unusable_log_dir_exits_2_leaving_nothing() {
    let dir = temp_dir("papercuts_log_dir");
    let file = dir.join("not-a-dir");
    std::fs::write(&file, b"x").expect("write");
    let run = |log_dir: &str| {
        platformd(&[
            "--profile",
            "configs/paper-example.toml",
            "--simulate",
            "--fast",
            "--duration-s",
            "1",
            "--log-dir",
            log_dir,
        ])
    };
    let out = run(&s(&file));
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("not-a-dir: cannot be used as the log directory: it is a file"),
        "{err}"
    );
    let out = run(&s(&file.join("sub")));
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(stderr(&out).contains("cannot be used as the log directory"));
    assert_eq!(std::fs::read(&file).ok(), Some(b"x".to_vec()));
    let left: Vec<_> = std::fs::read_dir(&dir).expect("dir").collect();
    assert_eq!(left.len(), 1, "only the file itself");

    // A directory no file can be created in (sysfs refuses even root).
    if Path::new("/sys/kernel").is_dir() {
        let out = run("/sys/kernel");
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert!(
            err.contains(
                "/sys/kernel: cannot be used as the log directory: cannot create a file in it"
            ),
            "{err}"
        );
    }
}

// Valid but odd profiles get warnings (not refusals) from plan and from RunPlan::warnings.
#[test]
fn odd_profiles_get_plausibility_warnings() {
    let dir = temp_dir("papercuts_warnings");
    let write = |name: &str, text: &str| {
        let p = dir.join(name);
        std::fs::write(&p, text).expect("write");
        p
    };
    let hurricane = write(
        "hurricane.toml",
        "[sea]\nwind_speed_mps = 40\nomega_min_rad_s = 0.05\nomega_max_rad_s = 0.9\nd_omega_rad_s = 0.005\n[ship]\nspeed_kmh = 10\n[scale]\nrotation = \"saturate\"\n",
    );
    let sliver = write(
        "sliver.toml",
        "[sea]\nwind_speed_mps = 30\nomega_min_rad_s = 0.8\nomega_max_rad_s = 1.2\n[ship]\nspeed_kmh = 10\n",
    );
    let rolling = write(
        "rolling.toml",
        "[sea]\nwind_speed_mps = 15\nomega_min_rad_s = 0.2\nomega_max_rad_s = 1.2\nd_omega_rad_s = 0.005\n[ship]\nspeed_kmh = 10\n[ship.roll]\nnatural_period_s = 8\ndamping = 0.01\ncorrection = 1.0\n[scale]\nrotation = \"saturate\"\n",
    );
    let case = |p: &Path, needle: &str| {
        let out = platformd(&["plan", "--profile", &s(p), "--format", "text"]);
        assert!(out.status.success(), "{}", stderr(&out));
        let text = stdout(&out);
        assert!(
            text.contains("warning: ") && text.contains(needle),
            "{needle}: {text}"
        );
        let out = platformd(&["plan", "--profile", &s(p), "--format", "json"]);
        assert!(stderr(&out).contains(needle), "{needle}: {}", stderr(&out));
        let json: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
        let warnings = json["warnings"].as_array().expect("warnings").clone();
        assert!(
            warnings
                .iter()
                .any(|w| w.as_str().is_some_and(|w| w.contains(needle))),
            "{warnings:?}"
        );
        let plan =
            plan::run_plan::RunPlan::load(p, plan::platform::Platform::builtin()).expect("plans");
        assert!(plan.warnings().iter().any(|w| w.contains(needle)));
    };
    case(&hurricane, "beyond grade 12");
    case(&sliver, "of the sea's energy");
    case(&rolling, "roll peaks at");
    // The shipped profiles are not odd.
    for p in ["storm", "moderate", "paper-example", "calm"] {
        let path = workspace_root().join(format!("configs/{p}.toml"));
        let plan = plan::run_plan::RunPlan::load(&path, plan::platform::Platform::builtin())
            .expect("plan");
        assert_eq!(plan.warnings(), Vec::<String>::new(), "{p}");
    }
}

// plan prints the Hs of the sea the model synthesises (the band after eq. 13) beside the
// open sea's; it is 4 sqrt(sum a_k^2 / 2) of the planned wave components.
#[test]
fn plan_prints_the_synthesised_hs() {
    let json = plan_json(&["--profile", "configs/storm.toml"]);
    let a: Vec<f64> = json["wave"]["amplitude_m"]
        .as_array()
        .expect("amplitudes")
        .iter()
        .filter_map(serde_json::Value::as_f64)
        .collect();
    let hs = 4.0 * (a.iter().map(|c| c * c / 2.0).sum::<f64>()).sqrt();
    let got = json["sea"]["hs_synth_m"].as_f64().expect("hs_synth_m");
    assert!((got - hs).abs() < 1e-9 * hs, "{got} {hs}");
    let out = platformd(&[
        "plan",
        "--profile",
        "configs/storm.toml",
        "--format",
        "text",
    ]);
    assert!(
        stdout(&out).contains(&format!(
            "synthesised sea (the band as the ship meets it): Hs {hs:.3} m"
        )),
        "{}",
        stdout(&out)
    );
    // storm.toml no longer says its angles are scaled: they fit unscaled.
    assert_eq!(json["scale"]["rotation"].as_f64(), Some(1.0));
    let storm = std::fs::read_to_string(workspace_root().join("configs/storm.toml")).expect("read");
    assert!(!storm.contains("so the angles are scaled"), "{storm}");
}

// `platformd completions SHELL` and `platformd man` print scripts and a page generated from
// the parser, and dist/ holds them as committed (the package installs those files).
#[test]
fn completions_and_man_page_come_from_the_parser() {
    let bash = platformd(&["completions", "bash"]);
    assert!(bash.status.success());
    let text = stdout(&bash);
    for needle in [
        "_platformd()",
        "complete -F _platformd",
        "--profile",
        "sweep",
        "recover",
    ] {
        assert!(text.contains(needle), "bash: {needle}");
    }
    let man = platformd(&["man"]);
    assert!(man.status.success());
    let page = stdout(&man);
    for needle in [
        ".TH platformd 1",
        ".SH NAME",
        ".SH SYNOPSIS",
        "platformd plan",
        "\\-\\-duration\\-s",
        ".SH \"EXIT STATUS\"",
    ] {
        assert!(page.contains(needle), "man: {needle}");
    }
    let out = platformd(&["completions", "tcsh"]);
    assert_eq!(out.status.code(), Some(2));

    let dist = workspace_root().join("dist");
    for (file, args) in [
        ("man/platformd.1", &["man"][..]),
        ("completions/platformd.bash", &["completions", "bash"]),
        ("completions/_platformd", &["completions", "zsh"]),
        ("completions/platformd.fish", &["completions", "fish"]),
    ] {
        let committed = std::fs::read_to_string(dist.join(file)).unwrap_or_default();
        let now = stdout(&platformd(args));
        assert!(
            committed == now,
            "dist/{file} is out of date: regenerate it with `platformd {}` > dist/{file}",
            args.join(" ")
        );
    }
}

// The package's drop-in runs the unit's own command line from the package's binary path.
#[test]
fn the_package_drop_in_runs_the_units_command() {
    let exec = |text: &str| -> Vec<String> {
        text.lines()
            .filter_map(|l| l.strip_prefix("ExecStart="))
            .filter(|v| !v.is_empty())
            .map(str::to_owned)
            .collect()
    };
    let root = workspace_root();
    let unit = std::fs::read_to_string(root.join("configs/platformd.service")).expect("unit");
    let drop_in =
        std::fs::read_to_string(root.join("dist/systemd/platformd.service.d/package.conf"))
            .expect("drop-in");
    let (u, d) = (exec(&unit), exec(&drop_in));
    assert_eq!((u.len(), d.len()), (1, 1), "{u:?} {d:?}");
    let args = |c: &str| {
        c.split_once(' ')
            .map(|x| x.1.to_owned())
            .unwrap_or_default()
    };
    assert_eq!(args(&u[0]), args(&d[0]));
    assert!(d[0].starts_with("/usr/bin/platformd "));
    assert!(
        drop_in.contains("\nExecStart=\n"),
        "the drop-in resets ExecStart first"
    );
}

/// Runs `profile` on simulated time for `duration_s` and reports it; returns report.md.
fn fast_run_report(name: &str, profile: &str, duration_s: &str) -> String {
    let dir = temp_dir(name);
    let logs = dir.join("logs");
    let out = platformd(&[
        "--profile",
        profile,
        "--simulate",
        "--fast",
        "--duration-s",
        duration_s,
        "--log-dir",
        &s(&logs),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let log = files_ending(&logs, ".mcap").pop().expect("a log");
    crate::util::audit_limits(&log);
    let report = dir.join("report");
    let out = platformd(&["report", &s(&log), "--out", &s(&report)]);
    assert!(out.status.success(), "{}", stderr(&out));
    std::fs::read_to_string(report.join("report.md")).expect("report.md")
}

// report.md of a short simulated run: the amplitude error with its spread and "too few waves
// to judge", the jitter "n/a (simulated time)", and the run summary formatted as a list.
#[test]
fn report_of_a_short_fast_run() {
    let md = fast_run_report("papercuts_report", "configs/paper-example.toml", "30");
    assert!(md.contains("too few waves to judge"), "{md}");
    assert!(!md.contains("within the paper's figure"), "{md}");
    assert!(
        md.contains("| wake-up jitter | n/a (simulated time) |"),
        "{md}"
    );
    let summary = md
        .lines()
        .position(|l| l.contains("run ended:"))
        .expect("summary event");
    let lines: Vec<&str> = md.lines().collect();
    assert!(lines[summary].starts_with("- "), "{}", lines[summary]);
    assert!(lines[summary + 1].starts_with("  - sea time "), "{md}");
    assert!(
        lines[summary + 2].starts_with("  - wake-up jitter "),
        "{md}"
    );
}

// A noisy curve (the report's target - command) stays inside its plot area: plotters' mitred
// joins of a wide path threw spikes across the panel above it.
#[test]
fn a_noisy_curve_stays_inside_its_panel() {
    use offline::plot::{Chart, Line, PALETTE, render_rgb};
    let noisy: Vec<(f64, f64)> = (0..16_000)
        .map(|i| {
            (
                i as f64 * 0.02,
                if i % 2 == 0 { 6e-4 } else { -6e-4 } * (1.0 + (i % 7) as f64 / 50.0),
            )
        })
        .collect();
    let quiet = Chart {
        title: "above".into(),
        ..Chart::default()
    };
    let below = Chart {
        title: "below".into(),
        lines: vec![Line::new("", noisy, 3)],
        ..Chart::default()
    };
    let (w, h) = (1200u32, 1000u32);
    let rgb = render_rgb(w, h, &[quiet, below]).expect("renders");
    let c = PALETTE[3];
    let red_in_top_half = (0..h / 2)
        .flat_map(|y| (0..w).map(move |x| ((y * w + x) * 3) as usize))
        .filter(|&i| rgb[i] == c.0 && rgb[i + 1] == c.1 && rgb[i + 2] == c.2)
        .count();
    assert_eq!(
        red_in_top_half, 0,
        "pixels of the lower panel's curve drawn in the upper one"
    );
}

// The axis-spectrum plot shows every decade its curves reach (the swing's falls 8.4 decades
// below its top in a storm run, where the old 8-decade floor cut it).
#[test]
fn a_log_axis_keeps_the_whole_curve() {
    use offline::plot::{Chart, Line};
    let curve: Vec<(f64, f64)> = (0..100)
        .map(|i| (i as f64 * 0.015, 10f64.powf(-2.0 - 0.09 * i as f64)))
        .collect();
    let chart = |decades| Chart {
        lines: vec![Line::new("psd", curve.clone(), 0)],
        y_log: true,
        y_log_decades: decades,
        ..Chart::default()
    };
    let lowest = -2.0 - 0.09 * 99.0;
    assert!(chart(Some(f64::INFINITY)).ranges().1.0 <= lowest);
    // By default, a curve of under 12 decades is whole too.
    let short: Vec<(f64, f64)> = curve.iter().copied().take(90).collect();
    let c = Chart {
        lines: vec![Line::new("psd", short, 0)],
        y_log: true,
        ..Chart::default()
    };
    assert!(c.ranges().1.0 <= -2.0 - 0.09 * 89.0);
}

// Figures: fig2's text states the share below 0.4 rad/s that its own data give; Figs. 6-9 say
// which grade table their wind axis uses and offer the paper's; small amplitudes are in mm.
#[test]
fn figures_say_what_their_data_show() {
    use offline::GradeTable;
    use offline::figures::{FIG2_SHARE_BELOW_RAD_S, fig2, fig6_to_9_in, share_below};
    let base = offline::sweep::base_profile().expect("base");
    let f = fig2(&base).expect("fig2");
    for (u, c) in offline::figures::FIG2_WIND_SPEEDS_MPS
        .iter()
        .zip(&f.columns)
    {
        let share = share_below(&f.x, &c.values, FIG2_SHARE_BELOW_RAD_S);
        let said = format!("{:.0} % at U = {u} m/s", 100.0 * share);
        assert!(f.shows.contains(&said), "{said} in {}", f.shows);
    }
    // The numbers: 34-35 % at 15 m/s, 66 % at 20 m/s.
    assert!(f.shows.contains("66 % at U = 20 m/s"), "{}", f.shows);
    assert!(f.shows.contains("from U = 20 m/s up"), "{}", f.shows);

    let [f6, _, _, f9] = fig6_to_9_in(&base, GradeTable::Paper).expect("figs");
    assert!(f6.x_label.contains("Table I as printed"), "{}", f6.x_label);
    // Table I as printed: grade 7 is 12.9-17.1 m/s, midpoint 15.0; grade 4 4.5-7.9, 6.2.
    assert!(
        (f6.x[6] - 15.0).abs() < 1e-12 && (f6.x[3] - 6.2).abs() < 1e-12,
        "{:?}",
        f6.x
    );
    assert!(f9.title.contains("U = 6.2 m/s"), "{}", f9.title);
    let [w6, _, _, w9] = offline::figures::fig6_to_9(&base).expect("figs");
    assert!(w6.x_label.contains("WMO Beaufort bounds"), "{}", w6.x_label);
    assert!((w6.x[6] - 15.5).abs() < 1e-12);
    assert!(
        w9.y_label.ends_with("(mm)") && w9.y_scale == 1000.0,
        "{}",
        w9.y_label
    );
    assert!(
        w6.y_label.ends_with("(m)") && w6.y_scale == 1.0,
        "{}",
        w6.y_label
    );

    // `platformd figures --grades` takes paper or wmo only.
    let out = platformd(&["figures", "--out", "/nonexistent/x", "--grades", "beaufort"]);
    assert_eq!(out.status.code(), Some(2));
}

// Inputs that deserve a word (issue 27, points 7 and 10-11): a sea too still for the platform's
// resolution is said in `plan` and `sweep`; an implausible natural period is a warning; a
// string where a number belongs, a range and a damping out of range read in plain words.
#[test]
fn still_seas_odd_periods_and_type_errors_are_said_plainly() {
    let dir = temp_dir("papercuts_still");
    let write = |name: &str, text: &str| {
        let p = dir.join(name);
        std::fs::write(&p, text).expect("write");
        p.display().to_string()
    };
    let still = write(
        "still.toml",
        "[sea]\nwind_grade = 2\n[ship]\nspeed_grade = 1\n",
    );
    let out = platformd(&["plan", "--profile", &still]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(
        stdout(&out).contains("warning: the motion is below the platform's resolution"),
        "{}",
        stdout(&out)
    );
    let out = platformd(&[
        "sweep",
        "--wind-grades",
        "2,8",
        "--speed-grades",
        "1",
        "--format",
        "csv",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let rows: Vec<String> = stdout(&out).lines().skip(1).map(str::to_owned).collect();
    assert_eq!(rows.len(), 2, "{rows:?}");
    assert!(
        rows[0].contains(",still,below one microstep"),
        "{}",
        rows[0]
    );
    assert!(rows[1].contains(",yes,"), "{}", rows[1]);

    let slow = write(
        "slow.toml",
        "[sea]\nwind_speed_mps = 15\n[ship]\nspeed_kmh = 10\n[ship.roll]\nnatural_period_s = 4000\n",
    );
    let out = platformd(&["plan", "--profile", &slow]);
    assert!(
        stdout(&out).contains("ship.roll.natural_period_s = 4000 s is no ship's"),
        "{}",
        stdout(&out)
    );

    let cases = [
        (
            "[sea]\nwind_speed_mps = \"fast\"\n[ship]\nspeed_kmh = 10\n",
            "sea.wind_speed_mps: expected a number, got the string \"fast\"",
        ),
        (
            "[sea]\nwind_grade = 13\n[ship]\nspeed_kmh = 10\n",
            "sea.wind_grade: 13 is out of range: allowed 1 to 12",
        ),
        (
            "[sea]\nwind_speed_mps = 15\n[ship]\nspeed_kmh = 10\n[ship.roll]\ndamping = -1\n",
            "ship.roll.damping: -1 is out of range: allowed 0 <= damping",
        ),
    ];
    for (i, (text, needle)) in cases.iter().enumerate() {
        let p = write(&format!("bad{i}.toml"), text);
        let out = platformd(&["plan", "--profile", &p]);
        assert_eq!(out.status.code(), Some(2));
        let err = stderr(&out);
        assert!(err.contains(needle), "{needle}: {err}");
        assert!(!err.contains("f64") && !err.contains("..="), "{err}");
    }
}

// A travel end given in metres (`travel_max_mm = 0.075`) was reported at `neutral_mm`, a key the
// file does not set: the error names the key that is set and says the value looks like metres.
#[test]
fn a_travel_in_metres_is_blamed_on_its_own_key() {
    let dir = temp_dir("papercuts_travel_m");
    let config = dir.join("platform.toml");
    std::fs::write(&config, "[axes.lift]\ntravel_max_mm = 0.075\n").expect("write");
    let out = platformd(&[
        "plan",
        "--profile",
        "configs/storm.toml",
        "--config",
        &config.display().to_string(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    let err = stderr(&out);
    assert!(
        err.contains("platform.toml:2:17: axes.lift.travel_max_mm: 0.075 mm leaves the neutral (37.5 mm, its default) outside the travel 0 .. 0.075 mm; 0.075 mm looks like a value in metres (75 mm?)"),
        "{err}"
    );
}
