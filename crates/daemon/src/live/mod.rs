//! The live view: the run's topics over the Foxglove WebSocket protocol (`--live ADDR` or
//! `[live]` in the platform config; off by default), served by the official Foxglove SDK
//! (`foxglove` crate, `WebSocketServer`), so Foxglove (Open connection -> Foxglove WebSocket,
//! `ws://HOST:PORT`) shows the run as it happens, with `docs/foxglove-layout.json`.
//!
//! The channels are the log's: every topic of [`Topic::ALL`] from the start, and each topic
//! only some runs write (a sensor's `/platform/measured`, a terminal's link, a campaign's
//! segments, a polled controller's status) with its first message, as the log adds it; each
//! with its schema name, JSON Schema and JSON message encoding from the `format` crate, and the
//! messages are the ones the log writes ([`format::encode_tick`], the same JSON for the
//! others), stamped with the same log times.
//!
//! # Never in the tick's way
//!
//! The tick does not know the live view exists. The logger thread hands each record it receives
//! to a [`LiveTap`] ([`crate::log::LogTap`]), which passes a copy on through a bounded queue
//! ([`LIVE_QUEUE`] records) with `try_send`: when the queue is full the record is dropped and
//! counted ([`Live::dropped`], in the run's summary), never waited for. The live thread
//! (`platformd-live`) encodes only the topics some client subscribed to and gives them to the
//! SDK, whose server runs on its own tokio threads; each client has a backlog
//! ([`CLIENT_BACKLOG`] messages) from which the SDK drops the oldest when that client is slow.
//! The SDK counts none of those drops; it only logs "outbox for client ... full" (at `info`, at
//! most once per 30 s for the whole process). [`SdkBacklogReports`], a `tracing` layer, counts
//! those events, so the summary and the log can at least say that, and how often, the SDK
//! reported a client falling behind.

use crate::log::{LogTap, Tapped};
use format::scene::SceneGeometry;
use format::{EventMsg, Level, MESSAGE_ENCODING, SCHEMA_ENCODING, TickRecord, Topic};
use std::net::SocketAddr;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, TrySendError, sync_channel};
use std::thread::JoinHandle;

pub mod config;

pub use config::{DEFAULT_ADDR, DEFAULT_PORT, LiveConfig, parse_addr};

/// Records the logger thread may queue for the live thread before it drops them, records.
pub const LIVE_QUEUE: usize = 512;
/// Messages the SDK buffers per client before it drops that client's oldest.
pub const CLIENT_BACKLOG: usize = 4096;

/// Why the live view could not start (bad input: exit status 2).
#[derive(Debug, thiserror::Error)]
#[error("cannot serve the live view on {addr}: {why}")]
pub struct LiveError {
    /// The address asked for.
    pub addr: SocketAddr,
    /// What went wrong (the address is in use, not on this machine, ...).
    pub why: String,
}

/// How long the end of a run waits for the SDK's server to close its connections.
pub const SHUTDOWN_WAIT: std::time::Duration = std::time::Duration::from_secs(2);

/// How often the Foxglove SDK reported a client's backlog full, since the process started.
static SDK_BACKLOG_FULL_REPORTS: AtomicU64 = AtomicU64::new(0);

/// What the live view lost: records dropped by its own queue, and the Foxglove SDK's reports
/// of a slow client's backlog full (each report stands for at least one dropped message).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct LiveDrops {
    /// Records dropped because the live queue was full.
    pub queue_dropped: u64,
    /// "outbox for client ... full" events the SDK logged during the run (it logs at most one
    /// per 30 s and never says how many messages it dropped).
    pub sdk_backlog_full_reports: u64,
    /// The server had not closed its connections [`SHUTDOWN_WAIT`] after the stop (a client
    /// that stopped reading holds its connection): left to the process's exit.
    pub close_abandoned: bool,
}

impl LiveDrops {
    /// `N records dropped (live queue full); the SDK reported a client's backlog full M times`.
    pub fn describe(&self) -> String {
        let mut s = format!(
            "{} records dropped (live queue full); the Foxglove SDK reported a slow client's \
             backlog full {} times (at most once per 30 s, without a count)",
            self.queue_dropped, self.sdk_backlog_full_reports
        );
        if self.close_abandoned {
            s.push_str(&format!(
                "; the server had not closed its connections {} s after the stop (a client \
                 stopped reading) and was left to the exit",
                SHUTDOWN_WAIT.as_secs()
            ));
        }
        s
    }
}

/// SDK reports since `start` (a snapshot of the process-wide count).
fn sdk_reports_since(start: u64) -> u64 {
    SDK_BACKLOG_FULL_REPORTS
        .load(Ordering::Relaxed)
        .saturating_sub(start)
}

/// A `tracing` layer that counts the Foxglove SDK's "outbox for client ... full" events: the
/// only sign the SDK gives that it dropped a slow client's oldest messages. Give it with
/// [`SdkBacklogReports::filter`], so that it sees the SDK's `info` events whatever the console
/// filter is, and nothing else.
pub struct SdkBacklogReports;

impl SdkBacklogReports {
    /// The events the layer needs: the SDK's (`foxglove` targets), `info` and above.
    pub fn filter() -> tracing_subscriber::filter::Targets {
        tracing_subscriber::filter::Targets::new().with_target("foxglove", tracing::Level::INFO)
    }
}

impl<S: tracing::Subscriber> tracing_subscriber::Layer<S> for SdkBacklogReports {
    fn on_event(
        &self,
        event: &tracing::Event<'_>,
        _ctx: tracing_subscriber::layer::Context<'_, S>,
    ) {
        struct IsBacklogFull(bool);
        impl tracing::field::Visit for IsBacklogFull {
            fn record_debug(&mut self, f: &tracing::field::Field, v: &dyn std::fmt::Debug) {
                // Rare (throttled by the SDK), so formatting the message is no cost.
                if f.name() == "message" {
                    let text = format!("{v:?}");
                    self.0 = text.starts_with("outbox for client") && text.ends_with("full");
                }
            }
        }
        let mut seen = IsBacklogFull(false);
        event.record(&mut seen);
        if seen.0 {
            SDK_BACKLOG_FULL_REPORTS.fetch_add(1, Ordering::Relaxed);
        }
    }
}

/// What the logger thread hands to the live thread.
// Unboxed on purpose: the queue's slots are preallocated, a Box would allocate per record.
#[allow(clippy::large_enum_variant)]
enum Item {
    Tick(TickRecord),
    Event {
        deadline_ns: u64,
        level: Level,
        message: String,
    },
    /// A record of a topic no tick carries, encoded as the log wrote it.
    Message {
        topic: Topic,
        log_unix_ns: u64,
        json: Vec<u8>,
    },
}

/// The logger thread's side: queues a copy of each record, or drops and counts it.
pub struct LiveTap {
    tx: SyncSender<Item>,
    dropped: Arc<AtomicU64>,
    offered: u64,
    sdk_reports_at_start: u64,
}

impl LogTap for LiveTap {
    fn take(&mut self, item: Tapped<'_>) {
        let item = match item {
            Tapped::Tick(r) => Item::Tick(*r),
            Tapped::Event {
                deadline_ns,
                level,
                message,
            } => Item::Event {
                deadline_ns,
                level,
                message: message.to_owned(),
            },
            Tapped::Message {
                topic,
                log_unix_ns,
                json,
            } => Item::Message {
                topic,
                log_unix_ns,
                json: json.to_vec(),
            },
        };
        self.offered += 1;
        if let Err(TrySendError::Full(_)) = self.tx.try_send(item) {
            self.dropped.fetch_add(1, Ordering::Relaxed);
        }
    }

    fn closing_note(&self) -> Option<(Level, String)> {
        let dropped = self.dropped.load(Ordering::Relaxed);
        let sdk = sdk_reports_since(self.sdk_reports_at_start);
        let level = if dropped > 0 || sdk > 0 {
            Level::Warning
        } else {
            Level::Info
        };
        Some((
            level,
            format!(
                "live view: {dropped} of {} records dropped by its queue ({LIVE_QUEUE} records); \
                 the Foxglove SDK reported a slow client's backlog ({CLIENT_BACKLOG} messages) \
                 full {sdk} times, dropping its oldest (it reports at most once per 30 s and \
                 does not count them)",
                self.offered
            ),
        ))
    }
}

/// A running live view: the SDK's server and the live thread.
pub struct Live {
    // Held for the life of the server: the channels and the server's sink live in it.
    _ctx: Arc<foxglove::Context>,
    server: foxglove::WebSocketServerHandle,
    thread: Option<JoinHandle<()>>,
    dropped: Arc<AtomicU64>,
    sdk_reports_at_start: u64,
    addr: SocketAddr,
}

impl std::fmt::Debug for Live {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Live").field("addr", &self.addr).finish()
    }
}

impl Live {
    /// Starts the server on `addr` with one channel per topic of [`Topic::ALL`] and of
    /// `optional` (those this run will write too) and the live thread; returns it and the tap
    /// to give the logger. Log times are `start_unix_ns` plus each record's time since the
    /// start. The channels exist before a client connects: the Foxglove SDK (0.30.3) sends a
    /// later channel's advertise before it can take a subscription to it ("Unknown channel
    /// ID"). A topic not foreseen still gets its channel with its first message.
    pub fn start(
        addr: SocketAddr,
        start_unix_ns: u64,
        scene: SceneGeometry,
        optional: &[Topic],
    ) -> Result<(Live, LiveTap), LiveError> {
        let fail = |why: String| LiveError { addr, why };
        // A context of its own: nothing else in the process logs to these channels.
        let ctx = foxglove::Context::new();
        let mut channels = Channels {
            ctx: ctx.clone(),
            by_topic: vec![None; Topic::COUNT],
        };
        for &t in Topic::ALL.iter().chain(optional) {
            channels.add(t).map_err(fail)?;
        }
        let server = ctx
            .websocket_server()
            .name(format!("platformd {}", env!("CARGO_PKG_VERSION")))
            .bind(addr.ip().to_string(), addr.port())
            .message_backlog_size(CLIENT_BACKLOG)
            .start_blocking()
            .map_err(|e| fail(e.to_string()))?;
        let bound = SocketAddr::new(addr.ip(), server.port());
        let (tx, rx) = sync_channel(LIVE_QUEUE);
        let dropped = Arc::new(AtomicU64::new(0));
        let sdk_reports_at_start = SDK_BACKLOG_FULL_REPORTS.load(Ordering::Relaxed);
        let thread = std::thread::Builder::new()
            .name("platformd-live".into())
            .spawn(move || serve(rx, channels, start_unix_ns, scene))
            .map_err(|e| fail(format!("cannot start the live thread: {e}")))?;
        Ok((
            Live {
                _ctx: ctx,
                server,
                thread: Some(thread),
                dropped: dropped.clone(),
                sdk_reports_at_start,
                addr: bound,
            },
            LiveTap {
                tx,
                dropped,
                offered: 0,
                sdk_reports_at_start,
            },
        ))
    }

    /// Where it serves (the port chosen when 0 was asked for).
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// Records dropped because the live queue was full.
    pub fn dropped(&self) -> u64 {
        self.dropped.load(Ordering::Relaxed)
    }

    /// Clients connected now.
    pub fn clients(&self) -> usize {
        self.server.client_count()
    }

    /// Waits for the live thread to send what it was given (its tap must be gone: the logger
    /// finished), stops the server and returns what was dropped.
    pub fn finish(mut self) -> LiveDrops {
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
        let mut drops = LiveDrops {
            queue_dropped: self.dropped(),
            sdk_backlog_full_reports: sdk_reports_since(self.sdk_reports_at_start),
            close_abandoned: false,
        };
        // The SDK's shutdown waits for every connection's task, and the task of a client that
        // stopped reading is blocked on its full socket for ever: wait a bounded time, then
        // leave it (the process's exit closes the sockets).
        let shutdown = self.server.stop();
        let (tx, rx) = std::sync::mpsc::channel();
        let waiter = std::thread::Builder::new()
            .name("platformd-live-stop".into())
            .spawn(move || {
                shutdown.wait_blocking();
                let _ = tx.send(());
            });
        drops.close_abandoned = waiter.is_err() || rx.recv_timeout(SHUTDOWN_WAIT).is_err();
        drops
    }
}

/// The live view's channels, by [`Topic::index`].
struct Channels {
    ctx: Arc<foxglove::Context>,
    by_topic: Vec<Option<Arc<foxglove::RawChannel>>>,
}

impl Channels {
    /// Advertises `t`'s channel with the log's schema (once).
    fn add(&mut self, t: Topic) -> Result<(), String> {
        if self.by_topic[t.index()].is_some() {
            return Ok(());
        }
        let schema = foxglove::Schema::new(t.schema_name(), SCHEMA_ENCODING, t.schema_bytes());
        let ch = self
            .ctx
            .channel_builder(t.name())
            .message_encoding(MESSAGE_ENCODING)
            .schema(schema)
            .build_raw()
            .map_err(|e| e.to_string())?;
        self.by_topic[t.index()] = Some(ch);
        Ok(())
    }

    fn get(&self, t: Topic) -> Option<&Arc<foxglove::RawChannel>> {
        self.by_topic[t.index()].as_ref()
    }
}

/// The live thread: encodes each record's subscribed topics and hands them to the SDK.
fn serve(rx: Receiver<Item>, mut channels: Channels, start_unix_ns: u64, scene: SceneGeometry) {
    let mut buf = Vec::with_capacity(4096);
    while let Ok(item) = rx.recv() {
        match item {
            Item::Tick(r) => {
                let ns = start_unix_ns + r.deadline_ns;
                // A polled controller's status channel comes with its first report; a
                // channel the SDK refuses is left out, as a slow client's messages are.
                for c in format::axes::ControllerId::ALL {
                    if r.controllers[c.index()].is_some() {
                        let _ = channels.add(Topic::controller_status(c));
                    }
                }
                let channel = |t: Topic| channels.get(t);
                let _ = format::encode_tick::<serde_json::Error>(
                    &r,
                    ns,
                    &scene,
                    &mut buf,
                    |t| channel(t).is_some_and(|c| c.has_sinks()),
                    |t, data| {
                        if let Some(c) = channel(t) {
                            c.log_with_meta(data, foxglove::PartialMetadata::with_log_time(ns));
                        }
                        Ok(())
                    },
                );
            }
            Item::Event {
                deadline_ns,
                level,
                message,
            } => {
                let Some(c) = channels.get(Topic::Events).filter(|c| c.has_sinks()) else {
                    continue;
                };
                let ns = start_unix_ns + deadline_ns;
                buf.clear();
                if serde_json::to_writer(&mut buf, &EventMsg::new(ns, level, message)).is_ok() {
                    c.log_with_meta(&buf, foxglove::PartialMetadata::with_log_time(ns));
                }
            }
            Item::Message {
                topic,
                log_unix_ns,
                json,
            } => {
                if channels.add(topic).is_err() {
                    continue;
                }
                if let Some(c) = channels.get(topic).filter(|c| c.has_sinks()) {
                    c.log_with_meta(&json, foxglove::PartialMetadata::with_log_time(log_unix_ns));
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    #[test]
    fn addresses() {
        assert_eq!(
            parse_addr("9000"),
            Ok("127.0.0.1:9000".parse().expect("addr"))
        );
        assert_eq!(
            parse_addr("0.0.0.0:8765"),
            Ok("0.0.0.0:8765".parse().expect("addr"))
        );
        assert_eq!(parse_addr("[::1]:1"), Ok("[::1]:1".parse().expect("addr")));
        assert!(parse_addr("localhost").is_err());
        assert!(parse_addr("70000").is_err());
    }

    // `[live]` turns the live view on (default address), `enabled = false` off again; a bad
    // address and a bad status_interval_s are located errors naming the key.
    #[test]
    fn live_table_and_status_interval() {
        use crate::config::Config;
        let p = Path::new("p.toml");
        let c = Config::parse(p, "[live]\n").expect("valid");
        assert_eq!(c.live.addr, Some(DEFAULT_ADDR));
        assert_eq!(
            c.status_interval_s,
            crate::config::DEFAULT_STATUS_INTERVAL_S
        );
        let c = Config::parse(p, "[live]\naddress = \"9001\"\n").expect("valid");
        assert_eq!(c.live.addr, Some("127.0.0.1:9001".parse().expect("addr")));
        let c = Config::parse(p, "[live]\naddress = \"9001\"\nenabled = false\n").expect("valid");
        assert_eq!(c.live.addr, None);
        assert_eq!(Config::parse(p, "").expect("valid").live.addr, None);
        let e = Config::parse(p, "[live]\naddress = \"here\"\n")
            .expect_err("bad address")
            .to_string();
        assert!(
            e.starts_with("p.toml:2:") && e.contains("live.address"),
            "{e}"
        );
        let e = Config::parse(p, "status_interval_s = 0\n")
            .expect_err("bad interval")
            .to_string();
        assert!(
            e.contains("status_interval_s") && e.contains("allowed > 0"),
            "{e}"
        );
    }

    // The logger thread never waits for the live thread: a full queue drops and counts.
    #[test]
    fn a_full_queue_drops_and_counts() {
        let (tx, rx) = sync_channel(4);
        let dropped = Arc::new(AtomicU64::new(0));
        let mut tap = LiveTap {
            tx,
            dropped: dropped.clone(),
            offered: 0,
            sdk_reports_at_start: 0,
        };
        let r = TickRecord::default();
        for _ in 0..10 {
            tap.take(Tapped::Tick(&r));
        }
        assert_eq!(dropped.load(Ordering::Relaxed), 6);
        assert_eq!(rx.try_iter().count(), 4);
        // What the log's closing event says.
        let (level, note) = tap.closing_note().expect("a note");
        assert_eq!(level, Level::Warning);
        assert!(
            note.starts_with("live view: 6 of 10 records dropped"),
            "{note}"
        );
    }

    // The SDK's "outbox for client ... full" events are counted, other events are not; a tap
    // counts only those since its live view started.
    #[test]
    fn the_sdks_backlog_full_reports_are_counted() {
        use tracing_subscriber::prelude::*;
        let subscriber = tracing_subscriber::registry()
            .with(SdkBacklogReports.with_filter(SdkBacklogReports::filter()));
        let start = SDK_BACKLOG_FULL_REPORTS.load(Ordering::Relaxed);
        tracing::subscriber::with_default(subscriber, || {
            let client = "127.0.0.1:4242";
            tracing::info!(target: "foxglove::websocket::send_lossy", "outbox for client {client} full");
            tracing::info!(target: "foxglove::websocket::server", "client {client} connected");
            tracing::info!(target: "platformd", "outbox for client {client} full");
            tracing::debug!(target: "foxglove::websocket", "outbox for client {client} full");
            tracing::warn!(target: "foxglove::websocket", "outbox for client {client} full");
        });
        assert_eq!(sdk_reports_since(start), 2);
        let (tx, _rx) = sync_channel(1);
        let tap = LiveTap {
            tx,
            dropped: Arc::new(AtomicU64::new(0)),
            offered: 3,
            sdk_reports_at_start: start,
        };
        let (level, note) = tap.closing_note().expect("a note");
        assert_eq!(level, Level::Warning);
        assert!(
            note.contains("backlog (4096 messages) full 2 times"),
            "{note}"
        );
    }
}
