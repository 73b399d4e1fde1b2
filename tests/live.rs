//! The live view (`--live`): a real WebSocket client (tungstenite) speaks the Foxglove protocol
//! (`foxglove.sdk.v1`, what the official SDK's server negotiates) to the real binary running on
//! the virtual controllers in real time: it reads the advertised channels, subscribes to several,
//! decodes their binary message frames with the log's own decoder, and stops the run.

use crate::util::{files_ending, platformd_bin, pty_lock, read_log, temp_dir, workspace_root};
use format::{Message, Topic};
use serde_json::Value;
use std::collections::BTreeMap;
use std::io::{BufRead, BufReader};
use std::net::TcpStream;
use std::process::{Child, Command, Stdio};
use std::sync::mpsc::{Receiver, channel};
use std::time::{Duration, Instant};
use tungstenite::client::IntoClientRequest;
use tungstenite::{Message as Ws, WebSocket};

/// A real-time run with short ramps; its stderr lines arrive on the receiver.
fn spawn_run(dir: &std::path::Path, extra: &[&str]) -> (Child, Receiver<String>) {
    spawn_run_with(dir, "", extra)
}

/// [`spawn_run`] with `more` appended to its platform config.
fn spawn_run_with(dir: &std::path::Path, more: &str, extra: &[&str]) -> (Child, Receiver<String>) {
    let cfg = dir.join("platform.toml");
    // Tolerant links: a loaded machine must not turn a slow pty round trip into a fault.
    std::fs::write(
        &cfg,
        format!("ramp_s = 1.0\n[link]\nfault_after = 25\n{more}"),
    )
    .expect("config");
    let mut child = Command::new(platformd_bin())
        .args([
            "--profile",
            &workspace_root()
                .join("configs/storm.toml")
                .display()
                .to_string(),
            "--config",
            &cfg.display().to_string(),
            "--simulate",
            "--no-home",
            "--log-dir",
            &dir.join("logs").display().to_string(),
        ])
        .args(extra)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("starts");
    let err = child.stderr.take().expect("stderr");
    let (tx, rx) = channel();
    std::thread::spawn(move || {
        for line in BufReader::new(err).lines().map_while(Result::ok) {
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    (child, rx)
}

/// The `ws://` address the start block names.
fn live_url(lines: &Receiver<String>, seen: &mut Vec<String>) -> String {
    try_live_url(lines, seen)
        .unwrap_or_else(|| panic!("no live view address in the start block: {seen:#?}"))
}

/// The `ws://` address the start block names; None when the run ended first (an error).
fn try_live_url(lines: &Receiver<String>, seen: &mut Vec<String>) -> Option<String> {
    let deadline = Instant::now() + Duration::from_secs(60);
    while Instant::now() < deadline {
        let l = match lines.recv_timeout(Duration::from_secs(1)) {
            Ok(l) => l,
            Err(std::sync::mpsc::RecvTimeoutError::Timeout) => continue,
            Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => return None,
        };
        seen.push(l.clone());
        if l.starts_with("error:") {
            return None;
        }
        if let Some(rest) = l.trim().strip_prefix("live view") {
            return rest.split_whitespace().next().map(str::to_owned);
        }
    }
    None
}

/// The Foxglove `subscribe` message for (subscription id, channel id) pairs.
fn subscribe(pairs: impl IntoIterator<Item = (u64, u64)>) -> Ws {
    let subs: Vec<Value> = pairs
        .into_iter()
        .map(|(id, channel)| serde_json::json!({"id": id, "channelId": channel}))
        .collect();
    Ws::Text(
        serde_json::json!({"op": "subscribe", "subscriptions": subs})
            .to_string()
            .into(),
    )
}

/// The last event of the newest log in `logs` (where a log tap's closing note goes).
fn last_event(logs: &std::path::Path) -> String {
    let logs = files_ending(logs, ".mcap");
    let log = read_log(logs.last().expect("a log"), false);
    log.topic(Topic::Events)
        .last()
        .map(|m| m.json["message"].as_str().unwrap_or_default().to_owned())
        .expect("events")
}

fn connect(url: &str) -> WebSocket<TcpStream> {
    let mut req = url.into_client_request().expect("request");
    req.headers_mut().insert(
        "Sec-WebSocket-Protocol",
        "foxglove.sdk.v1".parse().expect("header"),
    );
    let addr = url.trim_start_matches("ws://");
    let stream = TcpStream::connect(addr).expect("tcp connect");
    stream
        .set_read_timeout(Some(Duration::from_secs(5)))
        .expect("timeout");
    let (ws, resp) = tungstenite::client(req, stream).expect("websocket handshake");
    assert_eq!(
        resp.headers()
            .get("Sec-WebSocket-Protocol")
            .and_then(|v| v.to_str().ok()),
        Some("foxglove.sdk.v1")
    );
    ws
}

/// The next frame, or None when the read timed out; any other error fails the test.
fn next_frame(ws: &mut WebSocket<TcpStream>) -> Option<Ws> {
    match ws.read() {
        Ok(m) => Some(m),
        Err(tungstenite::Error::Io(e))
            if matches!(
                e.kind(),
                std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
            ) =>
        {
            None
        }
        Err(e) => panic!("websocket: {e}"),
    }
}

#[test]
fn a_foxglove_client_subscribes_and_decodes_live_messages() {
    let _pty = pty_lock();
    let dir = temp_dir("live_client");
    let (child, lines) = spawn_run(&dir, &["--live", "0"]);
    let mut seen = Vec::new();
    let url = live_url(&lines, &mut seen);
    assert!(url.starts_with("ws://127.0.0.1:"), "{url}");
    let mut ws = connect(&url);

    // serverInfo, then the advertisements of every topic of the log with the log's schemas.
    let mut channels: BTreeMap<String, (u64, Value)> = BTreeMap::new();
    let mut texts = Vec::new();
    let deadline = Instant::now() + Duration::from_secs(30);
    while channels.len() < Topic::ALL.len() && Instant::now() < deadline {
        let t = match ws.read() {
            Ok(Ws::Text(t)) => t,
            Ok(other) => {
                texts.push(format!("{other:?}"));
                continue;
            }
            Err(e) => {
                texts.push(format!("error {e}"));
                continue;
            }
        };
        texts.push(t.as_str().chars().take(300).collect());
        let v: Value = serde_json::from_str(&t).expect("JSON");
        if v["op"] == "advertise" {
            for c in v["channels"].as_array().expect("channels") {
                channels.insert(
                    c["topic"].as_str().expect("topic").to_owned(),
                    (c["id"].as_u64().expect("id"), c.clone()),
                );
            }
        }
    }
    for t in Topic::ALL {
        let (_, c) = channels
            .get(t.name())
            .unwrap_or_else(|| panic!("{t} not advertised: {channels:?} {texts:#?}"));
        assert_eq!(c["encoding"], "json", "{t}");
        assert_eq!(c["schemaName"], t.schema_name(), "{t}");
        assert_eq!(c["schemaEncoding"], "jsonschema", "{t}");
        let schema: Value =
            serde_json::from_str(c["schema"].as_str().expect("schema")).expect("schema JSON");
        assert_eq!(schema, t.schema(), "{t}: the log's schema");
    }

    // Subscribe to four channels, subscription ids 1..=4.
    let wanted = [
        Topic::PlatformFeedback,
        Topic::Tick,
        Topic::Scene,
        Topic::Events,
    ];
    ws.send(subscribe(
        (1..).zip(wanted.iter().map(|t| channels[t.name()].0)),
    ))
    .expect("subscribe");

    let mut got: BTreeMap<Topic, Vec<(u64, Message)>> = BTreeMap::new();
    let mut stopped = false;
    let deadline = Instant::now() + Duration::from_secs(90);
    while Instant::now() < deadline {
        let ticks_enough = [Topic::PlatformFeedback, Topic::Tick, Topic::Scene]
            .iter()
            .all(|t| got.get(t).is_some_and(|v| v.len() >= 20));
        if ticks_enough && !stopped {
            // A stop request: its event ("stop requested ...") reaches the client.
            nix::sys::signal::kill(
                nix::unistd::Pid::from_raw(child.id() as i32),
                nix::sys::signal::Signal::SIGINT,
            )
            .expect("SIGINT");
            stopped = true;
        }
        let stop_seen = got.get(&Topic::Events).is_some_and(|v| {
            v.iter().any(
                |(_, m)| matches!(m, Message::Event(e) if e.message.contains("stop requested")),
            )
        });
        if stopped && stop_seen {
            break;
        }
        if let Some(Ws::Binary(b)) = next_frame(&mut ws) {
            assert_eq!(b[0], 1, "opcode MessageData");
            let sub = u32::from_le_bytes(b[1..5].try_into().expect("4 bytes")) as usize;
            let log_time = u64::from_le_bytes(b[5..13].try_into().expect("8 bytes"));
            let topic = wanted[sub - 1];
            let m = Message::decode(topic, &b[13..]).expect("decodes as the log's message");
            got.entry(topic).or_default().push((log_time, m));
        }
    }
    for t in wanted {
        assert!(
            got.contains_key(&t),
            "{t}: nothing received; {:?}",
            got.keys()
        );
    }
    // Tick numbers rise, log times with them.
    let ticks: Vec<(u64, u64)> = got[&Topic::Tick]
        .iter()
        .filter_map(|(ns, m)| match m {
            Message::Tick(t) => Some((*ns, t.tick)),
            _ => None,
        })
        .collect();
    assert!(
        ticks.windows(2).all(|w| w[1].0 > w[0].0 && w[1].1 > w[0].1),
        "{ticks:?}"
    );
    // Each scene is the five bodies of the platform.
    for (_, m) in &got[&Topic::Scene] {
        let Message::Scene(s) = m else {
            panic!("not a scene")
        };
        let ids: Vec<&str> = s.entities.iter().map(|e| e.id.as_str()).collect();
        assert_eq!(ids, format::scene::ENTITIES);
    }
    let events: Vec<String> = got[&Topic::Events]
        .iter()
        .filter_map(|(_, m)| match m {
            Message::Event(e) => Some(e.message.clone()),
            _ => None,
        })
        .collect();
    assert!(
        events.iter().any(|e| e.contains("stop requested")),
        "{events:?}"
    );
    drop(ws);
    let out = child.wait_with_output().expect("ends");
    assert_eq!(out.status.code(), Some(0), "parks after one SIGINT");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("live view: ") && stdout.contains("records dropped"),
        "{stdout}"
    );
    // The log's last event says the same, counted once the live view had every record.
    let last = last_event(&dir.join("logs"));
    assert!(
        last.starts_with("live view: ") && last.contains(" records dropped by its queue"),
        "{last}"
    );
    let in_log: u64 = last["live view: ".len()..]
        .split(' ')
        .next()
        .and_then(|n| n.parse().ok())
        .expect("a count");
    assert!(
        stdout.contains(&format!("live view: {in_log} records dropped")),
        "log says {last}; summary says {stdout}"
    );
}

// A run with a motion sensor (the virtual one, on UDP) shows `/platform/measured` live: the
// channel is advertised with the run's first channels, before any sample, with the log's
// schema, and its messages decode as the log's; the same samples are in the log.
#[test]
fn the_live_view_shows_the_measured_motion_of_a_sensor() {
    let _pty = pty_lock();
    let dir = temp_dir("live_measured");
    let sensor = "[sensor]\nudp = \"127.0.0.1:0\"\nformat = \"pashr\"\nrate_hz = 25\n";
    let (child, lines) = spawn_run_with(&dir, sensor, &["--live", "0"]);
    let mut seen = Vec::new();
    let url = live_url(&lines, &mut seen);
    let mut ws = connect(&url);
    let topic = Topic::PlatformMeasured;
    let mut channel = None;
    let mut got: Vec<(u64, Message)> = Vec::new();
    let mut advertisements = 0;
    let deadline = Instant::now() + Duration::from_secs(60);
    while got.len() < 20 && Instant::now() < deadline {
        match next_frame(&mut ws) {
            Some(Ws::Text(t)) => {
                let v: Value = serde_json::from_str(&t).expect("JSON");
                // The Foxglove SDK (0.30.3, `advertise_channels` in websocket/connected_client.rs)
                // sends a channel added while a client is connected to it before it adds the
                // channel to that client's map, so a subscription sent at once can be refused
                // as an unknown channel: the live view advertises the run's channels before
                // a client connects, so this must not happen.
                assert!(
                    !(v["op"] == "status"
                        && v["message"]
                            .as_str()
                            .is_some_and(|m| m.contains("Unknown channel ID"))),
                    "the subscription was refused: {t}"
                );
                if v["op"] != "advertise" {
                    continue;
                }
                advertisements += 1;
                for c in v["channels"].as_array().expect("channels") {
                    if c["topic"] == topic.name() {
                        assert_eq!(
                            advertisements, 1,
                            "{topic} advertised after the first channels"
                        );
                        assert_eq!(c["schemaName"], topic.schema_name());
                        let schema: Value =
                            serde_json::from_str(c["schema"].as_str().expect("schema"))
                                .expect("schema JSON");
                        assert_eq!(schema, topic.schema(), "the log's schema");
                        let id = c["id"].as_u64().expect("id");
                        ws.send(subscribe([(1, id)])).expect("subscribe");
                        channel = Some(id);
                    }
                }
            }
            Some(Ws::Binary(b)) => {
                assert_eq!(b[0], 1, "opcode MessageData");
                let log_time = u64::from_le_bytes(b[5..13].try_into().expect("8 bytes"));
                let m = Message::decode(topic, &b[13..]).expect("decodes as the log's message");
                got.push((log_time, m));
            }
            _ => {}
        }
    }
    nix::sys::signal::kill(
        nix::unistd::Pid::from_raw(child.id() as i32),
        nix::sys::signal::Signal::SIGINT,
    )
    .expect("SIGINT");
    drop(ws);
    let out = child.wait_with_output().expect("ends");
    assert!(channel.is_some(), "{topic} never advertised: {seen:#?}");
    assert!(got.len() >= 20, "{} samples received", got.len());
    assert_eq!(out.status.code(), Some(0), "parks after one SIGINT");
    // Every sample the client got is one the log holds, at the same log time.
    let logs = files_ending(&dir.join("logs"), ".mcap");
    let log = read_log(logs.last().expect("a log"), false);
    let logged: BTreeMap<u64, Message> = log
        .topic(topic)
        .map(|m| {
            let bytes = serde_json::to_vec(&m.json).expect("json");
            (
                m.log_time_ns,
                Message::decode(topic, &bytes).expect("decodes"),
            )
        })
        .collect();
    for (ns, live) in &got {
        assert!(matches!(live, Message::PlatformMeasured(_)), "{live:?}");
        let in_log = logged
            .get(ns)
            .unwrap_or_else(|| panic!("no logged sample at {ns}"));
        assert_eq!(live, in_log, "the live sample is the logged one");
    }
}

// A live address already in use is bad input: exit 2, said plainly, nothing run.
#[test]
fn a_live_address_in_use_is_refused() {
    let _pty = pty_lock();
    let dir = temp_dir("live_in_use");
    let held = std::net::TcpListener::bind("127.0.0.1:0").expect("bind");
    let port = held.local_addr().expect("addr").port();
    let (child, lines) = spawn_run(&dir, &["--live", &port.to_string(), "--duration-s", "1"]);
    let out = child.wait_with_output().expect("ends");
    let err: Vec<String> = lines.iter().collect();
    assert_eq!(out.status.code(), Some(2), "{err:?}");
    let text = err.join("\n");
    assert!(
        text.contains(&format!("--live 127.0.0.1:{port}"))
            && text.contains("cannot serve the live view"),
        "{text}"
    );
    assert!(
        !dir.join("logs").exists()
            || crate::util::files_ending(&dir.join("logs"), ".mcap").is_empty()
    );
}

/// One real-time run of `duration_s` sea seconds; with `client`, a Foxglove client subscribed
/// to every advertised channel reads all the while. Returns (wake-up jitter p50, p99, max in
/// us, missed ticks, messages the client received).
fn jitter_run(dir: &std::path::Path, duration_s: f64, client: bool) -> (f64, f64, f64, u64, u64) {
    let d = duration_s.to_string();
    // A loaded machine sometimes fails the connection itself (one attempt per call, as
    // bench-tick knows): start again, up to three times.
    let mut attempt = 0;
    let (child, url) = loop {
        attempt += 1;
        let (mut child, lines) = spawn_run(dir, &["--live", "0", "--duration-s", &d]);
        let mut seen = Vec::new();
        match try_live_url(&lines, &mut seen) {
            Some(url) => break (child, url),
            None if attempt < 3 => {
                let _ = child.kill();
                let _ = child.wait();
                eprintln!("run did not start, again: {seen:?}");
            }
            None => panic!("no run started in 3 attempts: {seen:#?}"),
        }
    };
    let reader = client.then(|| {
        std::thread::spawn(move || {
            let mut ws = connect(&url);
            let mut received = 0u64;
            let mut subscribed = std::collections::BTreeSet::new();
            loop {
                match ws.read() {
                    Ok(Ws::Text(t)) => {
                        let v: Value = serde_json::from_str(&t).unwrap_or_default();
                        if v["op"] != "advertise" {
                            continue;
                        }
                        let new: Vec<u64> = v["channels"]
                            .as_array()
                            .into_iter()
                            .flatten()
                            .filter_map(|c| c["id"].as_u64())
                            .filter(|id| subscribed.insert(*id))
                            .collect();
                        let _ = ws.send(subscribe(new.into_iter().map(|id| (id, id))));
                    }
                    Ok(Ws::Binary(_)) => received += 1,
                    Ok(_) => {}
                    Err(tungstenite::Error::Io(e))
                        if matches!(
                            e.kind(),
                            std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                        ) => {}
                    Err(_) => return received,
                }
            }
        })
    });
    let out = child.wait_with_output().expect("ends");
    let received = reader.map_or(0, |r| r.join().unwrap_or(0));
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert_eq!(out.status.code(), Some(0), "{stdout}");
    let num = |after: &str| -> f64 {
        let i = stdout
            .find(after)
            .unwrap_or_else(|| panic!("{after}: {stdout}"))
            + after.len();
        stdout[i..]
            .split_whitespace()
            .next()
            .and_then(|w| w.trim_end_matches(',').parse().ok())
            .unwrap_or(f64::NAN)
    };
    (
        num("wake-up jitter p50 "),
        num("µs, p99 "),
        num("µs, max "),
        num("ticks, ") as u64,
        received,
    )
}

// The measurement behind docs/PERFORMANCE.md's "Live view" section (not a check: it asserts no
// timing). ABABAB: without a client, then with one subscribed to every topic.
#[test]
#[ignore = "a measurement: cargo test -p platformd --test tests live_jitter -- --ignored --nocapture"]
fn live_jitter_with_and_without_a_client() {
    let _pty = pty_lock();
    let dir = temp_dir("live_jitter");
    let duration_s: f64 = std::env::var("LIVE_JITTER_DURATION_S")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(20.0);
    println!("run client p50_us p99_us max_us missed messages_received");
    for i in 0..6 {
        let client = i % 2 == 1;
        let (p50, p99, max, missed, got) = jitter_run(&dir, duration_s, client);
        println!(
            "{} {} {p50:.1} {p99:.1} {max:.1} {missed} {got}",
            i + 1,
            if client { "yes" } else { "no" }
        );
    }
}

// docs/foxglove-layout.json: its plots read fields the log's messages have (target, command
// and feedback of every axis), its 3D panel shows /platform/scene, its log panel /events.
#[test]
fn the_foxglove_layout_names_real_topics_and_fields() {
    let text = std::fs::read_to_string(workspace_root().join("docs/foxglove-layout.json"))
        .expect("layout");
    let layout: Value = serde_json::from_str(&text).expect("layout is JSON");
    let panels = layout["configById"].as_object().expect("configById");
    // A message of each per-tick topic, from the log format itself.
    let record = format::TickRecord::default();
    let sample: BTreeMap<&str, Value> = [
        (
            "/platform/target",
            serde_json::to_value(record.platform_target()),
        ),
        (
            "/platform/command",
            serde_json::to_value(record.platform_command()),
        ),
        (
            "/platform/feedback",
            serde_json::to_value(record.platform_feedback()),
        ),
    ]
    .into_iter()
    .map(|(t, v)| (t, v.expect("json")))
    .collect();
    let mut plotted = std::collections::BTreeSet::new();
    for (id, cfg) in panels {
        if !id.starts_with("Plot!") {
            continue;
        }
        for p in cfg["paths"].as_array().expect("paths") {
            let path = p["value"].as_str().expect("path");
            let (topic, field) = path.split_once('.').expect("topic.field");
            if topic == Topic::PlatformMeasured.name() {
                // Only with a sensor: the field is checked in the topic's schema instead (a
                // number, or null for an axis the sensor does not measure).
                let mut s = Topic::PlatformMeasured.schema();
                for part in field.split('.') {
                    s = s["properties"][part].clone();
                }
                assert!(
                    s["type"]
                        .as_array()
                        .is_some_and(|t| t.contains(&"number".into())),
                    "{path} is a number in {topic}'s schema: {s}"
                );
                plotted.insert(path.to_owned());
                continue;
            }
            let mut v = &sample[topic];
            for part in field.split('.') {
                v = &v[part];
            }
            assert!(v.is_number(), "{path} is a number in {topic}'s message");
            plotted.insert(path.to_owned());
        }
    }
    for a in format::axes::AxisId::ALL {
        for t in ["target", "command", "feedback"] {
            let p = format!("/platform/{t}.{}.position", a.name());
            assert!(plotted.contains(&p), "{p} is plotted");
        }
        let p = format!("/platform/measured.axes.{}", a.name());
        assert!(plotted.contains(&p), "{p} is plotted");
    }
    assert_eq!(
        panels["3D!platform"]["topics"]["/platform/scene"]["visible"],
        true
    );
    assert_eq!(
        panels["RosOut!events"]["topicToRender"],
        Topic::Events.name()
    );
    assert_eq!(Topic::Scene.name(), "/platform/scene");
    // Every panel the layout places has its config, and every config is placed.
    let placed: Vec<&str> = text
        .split('"')
        .filter(|s| s.contains('!') && panels.contains_key(*s))
        .collect();
    assert!(
        placed.len() >= 2 * panels.len(),
        "each id in configById and layout"
    );
}

// The unit's systemd-analyze score, where systemd's tools are installed: at most 1.2 for the
// shipped unit and with the network drop-in (live view, feed), which opens only what it says.
#[test]
fn the_unit_scores_at_most_1_2() {
    let root = workspace_root();
    let score = |unit: &std::path::Path| -> Option<f64> {
        let out = Command::new("systemd-analyze")
            .args(["security", "--offline=true", "--no-pager"])
            .arg(unit)
            .output()
            .ok()?;
        let text = String::from_utf8_lossy(&out.stdout).into_owned()
            + &String::from_utf8_lossy(&out.stderr);
        let line = text
            .lines()
            .find(|l| l.contains("Overall exposure level"))?;
        line.split(':')
            .nth(1)?
            .split_whitespace()
            .next()?
            .parse()
            .ok()
    };
    let Some(base) = score(&root.join("configs/platformd.service")) else {
        eprintln!("systemd-analyze is not installed: skipped");
        return;
    };
    assert!(base <= 1.2, "exposure {base}");
    let dir = temp_dir("unit_score");
    let drop_in = dir.join("platformd.service.d");
    std::fs::create_dir_all(&drop_in).expect("dir");
    std::fs::copy(
        root.join("configs/platformd.service"),
        dir.join("platformd.service"),
    )
    .expect("unit");
    std::fs::copy(
        root.join("dist/systemd/network.conf"),
        drop_in.join("network.conf"),
    )
    .expect("drop-in");
    let with_network = score(&dir.join("platformd.service")).expect("scored");
    assert!(
        with_network > base && with_network <= 1.2,
        "{base} -> {with_network}"
    );
    let text = std::fs::read_to_string(root.join("dist/systemd/network.conf")).expect("drop-in");
    assert!(
        text.contains("IPAddressDeny=any")
            && text.contains("RestrictAddressFamilies=AF_UNIX AF_INET AF_INET6")
    );
}

// A client that subscribes to every topic and then stops reading: once the sockets' buffers
// are full the SDK's backlog for it overflows and drops its oldest messages. The SDK counts
// none of that; the summary and the log's closing note say how often it reported it.
#[test]
fn a_client_that_stops_reading_is_reported() {
    let _pty = pty_lock();
    let dir = temp_dir("live_stalled_client");
    let (child, lines) = spawn_run(&dir, &["--live", "0", "--fast", "--duration-s", "900"]);
    let mut seen = Vec::new();
    let url = live_url(&lines, &mut seen);
    let mut ws = connect(&url);
    let mut ids = Vec::new();
    let deadline = Instant::now() + Duration::from_secs(30);
    while ids.len() < Topic::ALL.len() && Instant::now() < deadline {
        let Ok(Ws::Text(t)) = ws.read() else { continue };
        let v: Value = serde_json::from_str(&t).expect("JSON");
        if v["op"] == "advertise" {
            for c in v["channels"].as_array().expect("channels") {
                ids.push(c["id"].as_u64().expect("id"));
            }
        }
    }
    assert_eq!(ids.len(), Topic::ALL.len(), "every topic advertised");
    ws.send(subscribe((1..).zip(ids.iter().copied())))
        .expect("subscribe");
    // From here on the client reads nothing until the run has ended, which it must (the SDK's
    // shutdown alone would wait for this client for ever).
    let pid = nix::unistd::Pid::from_raw(child.id() as i32);
    let (tx, rx) = channel();
    std::thread::spawn(move || {
        let _ = tx.send(child.wait_with_output());
    });
    let Ok(out) = rx.recv_timeout(Duration::from_secs(600)) else {
        let _ = nix::sys::signal::kill(pid, nix::sys::signal::Signal::SIGKILL);
        panic!("the run did not exit with a client that stopped reading: {seen:#?}");
    };
    let out = out.expect("run ends");
    drop(ws);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}\n{seen:#?}");
    let reports = |text: &str| -> Option<u64> {
        let (_, rest) = text.split_once("backlog")?;
        let (_, rest) = rest.split_once("full ")?;
        rest.split_whitespace().next()?.parse().ok()
    };
    let line = stdout
        .lines()
        .find(|l| l.starts_with("live view: "))
        .unwrap_or_else(|| panic!("no live view line in the summary: {stdout}"));
    let in_summary = reports(line).unwrap_or_else(|| panic!("no count: {line}"));
    assert!(in_summary >= 1, "{line}");
    let last = last_event(&dir.join("logs"));
    assert!(last.starts_with("live view: "), "{last}");
    // The summary is made after the log's last event; the live thread may still have been
    // handing the SDK messages in between.
    let in_log = reports(&last).unwrap_or_else(|| panic!("no count: {last}"));
    assert!(in_log >= 1 && in_log <= in_summary, "{last} / {line}");
    eprintln!("summary: {line}\nlog: {last}");
}
