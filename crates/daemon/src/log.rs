//! The MCAP log: one file per run, written by its own thread behind a bounded queue so the tick
//! never blocks on disk.
//!
//! The tick hands a fixed-size [`TickRecord`] (no heap) to [`LogSender::tick`]; when the queue
//! is full the record is dropped and counted, and the run reports the loss as an event and in its
//! summary. The logger thread writes each record as the messages the `format` crate defines
//! (topics, message structs and JSON Schemas live there, nowhere else).
//!
//! Timestamps are one monotonic timeline: the run's start (Unix time) plus each tick's
//! scheduled time since the start (simulated tick times under `--fast`). The profile text, the
//! platform config, the version and the seed are metadata records; the plan (all components and
//! scale factors, `RunPlan::to_json`) is the attachment `plan.json`.
//!
//! # Files
//!
//! - **Names never collide.** A log is `DIR/YYYYmmddTHHMMSSZ-PROFILE.mcap`; when that name (or
//!   its `.partial`) is taken, `-2`, `-3`, ... is appended. The `.partial` is created with an
//!   exclusive open (`create_new`), so two runs can never write one file, and the finished log
//!   gets its name by a hard link that fails rather than replace a file: nothing is overwritten.
//! - **Whole chunks.** Chunks are built in memory and written to the file in one write when they
//!   close, at least once a second of wall time (and of log time), so the `.partial` of a killed
//!   daemon always ends on a record boundary, holds every chunk written, and loses at most the
//!   last second. If a write fails (disk full), the file is cut back to its last complete
//!   record.
//! - **A file without `.partial` is complete**: it is renamed only after the summary and footer
//!   are written and the file is synced.
//! - **Killed runs are recovered.** [`recover`](format::recover) (`platformd recover FILE.partial`) rebuilds a
//!   complete, indexed `.mcap` from the complete chunks of a `.partial`; [`format::recover::recover_leftovers`]
//!   does it for every `.partial` in a log directory that no running logger holds (a running
//!   logger keeps an exclusive advisory lock on its `.partial`).
//! - **Others may watch.** [`LogTap`]s given to [`Logger::start_with`] (the live view, the
//!   console) see every record on the logger thread, before it is written; a tap must not
//!   block (it hands the record on through a bounded queue of its own, or drops and counts).
//! - **Faults are visible.** When the logger thread cannot write, [`LogSender::failure`] holds
//!   the error text (and [`LogSender::failed`] turns true) for the run to print.

use format::{
    ATTACHMENT_PLAN, ATTACHMENT_PLAN_MEDIA_TYPE, EventMsg, MCAP_PROFILE, MESSAGE_ENCODING,
    METADATA_PLATFORM, METADATA_PROFILE, METADATA_RUN, METADATA_TEXT_KEY, RunMetadata,
    SCHEMA_ENCODING, Topic,
};
use mcap::records::MessageHeader;
use plan::input::InputError;
use serde::Serialize;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::{self, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, sync_channel};
use std::sync::{Arc, OnceLock};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use format::{Level, TickRecord, chain};

pub mod config;
mod name;
use name::{LogName, publish, safe_name};
pub use name::{MAX_NAME_PART, utc_stamp};

/// Wall time after which an open chunk is closed and written.
const CHUNK_WALL_INTERVAL: Duration = Duration::from_millis(500);
/// Log time after which an open chunk is closed and written, ns.
const CHUNK_LOG_INTERVAL_NS: u64 = 1_000_000_000;

/// Why the log could not be started, written or finished.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LogError {
    /// The log directory does not exist and cannot be created.
    #[error("cannot create the log directory {}: {}", dir.display(), chain(error))]
    CreateDir {
        /// The directory.
        dir: PathBuf,
        /// Why.
        error: io::Error,
    },
    /// The log directory cannot be used as given (it is a file, cannot be created, or no file
    /// can be created in it): bad input, exit status 2.
    #[error("{0}")]
    Directory(#[source] InputError),
    /// The log file cannot be created.
    #[error("cannot create the log {}: {}", path.display(), chain(error))]
    Create {
        /// The file.
        path: PathBuf,
        /// Why.
        error: io::Error,
    },
    /// Every candidate name is taken.
    #[error("no free log name for {} (tried {tried} names)", stem.display())]
    NoFreeName {
        /// Directory and stem.
        stem: PathBuf,
        /// Names tried.
        tried: u32,
    },
    /// Writing the MCAP records failed (disk full, I/O error).
    #[error("cannot write the log {}: {}", path.display(), chain(error))]
    Write {
        /// The file.
        path: PathBuf,
        /// Why.
        error: mcap::McapError,
    },
    /// Syncing, linking or renaming the finished file failed.
    #[error("cannot {what} the log {}: {}", path.display(), chain(error))]
    Finish {
        /// What was being done (`sync`, `name`).
        what: &'static str,
        /// The file.
        path: PathBuf,
        /// Why.
        error: io::Error,
    },
    /// A message does not encode as JSON.
    #[error("cannot encode a log message: {0}")]
    Encode(#[from] serde_json::Error),
    /// The logger thread could not be started.
    #[error("cannot start the logger thread: {0}")]
    Thread(io::Error),
    /// The logger thread panicked.
    #[error("the logger thread panicked")]
    Panicked,
}

// Tick records are not boxed on purpose: the queue's slots are preallocated, so sending one
// does not allocate; a Box would, on every tick.
#[allow(clippy::large_enum_variant)]
enum Queued {
    Tick(TickRecord),
    Event {
        deadline_ns: u64,
        level: Level,
        message: String,
    },
    /// A `/terminal/link` record; its log time is its arrival (on the log's timeline).
    Link(format::LinkStatus),
    /// A `/campaign/segment` message at `deadline_ns`.
    Segment {
        deadline_ns: u64,
        msg: Box<format::CampaignSegmentMsg>,
    },
    /// A `/platform/measured` sample, logged at its arrival.
    Measured(Box<format::MeasuredMsg>),
}

impl std::fmt::Debug for Queued {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Queued")
    }
}

/// A record as a [`LogTap`] sees it.
#[derive(Debug, Clone, Copy)]
pub enum Tapped<'a> {
    /// A tick's record.
    Tick(&'a TickRecord),
    /// An event at `deadline_ns` since the start.
    Event {
        /// Time since the start of the run, ns.
        deadline_ns: u64,
        /// Severity.
        level: Level,
        /// The text.
        message: &'a str,
    },
    /// A record of a topic no tick carries (`/terminal/link`, `/campaign/segment`,
    /// `/platform/measured`), as the log writes it: its JSON bytes at `log_unix_ns`.
    Message {
        /// Its topic.
        topic: Topic,
        /// Its log time, ns since the Unix epoch.
        log_unix_ns: u64,
        /// The message's JSON, as written to the log.
        json: &'a [u8],
    },
}

/// Something that sees every record the logger writes, on the logger thread, just before it is
/// written (the live view, the console). It must not block.
pub trait LogTap: Send {
    /// One record.
    fn take(&mut self, item: Tapped<'_>);

    /// What the tap has to say once it has seen every record (the live view: what it
    /// dropped), logged as the log's last event; None says nothing.
    fn closing_note(&self) -> Option<(Level, String)> {
        None
    }
}

/// What a log carries besides the run's identity: the 3D model's geometry and the taps.
#[derive(Default)]
pub struct LogExtras {
    /// Geometry of `/platform/scene`.
    pub scene: format::scene::SceneGeometry,
    /// Watchers of every record.
    pub taps: Vec<Box<dyn LogTap>>,
}

impl std::fmt::Debug for LogExtras {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LogExtras")
            .field("scene", &self.scene)
            .field("taps", &self.taps.len())
            .finish()
    }
}

/// Identity of the run, written as metadata.
#[derive(Debug, Clone)]
pub struct RunInfo {
    /// Profile name.
    pub profile_name: String,
    /// Profile text, verbatim.
    pub profile_text: String,
    /// Platform config text, verbatim (empty: built in).
    pub config_text: String,
    /// Seed.
    pub seed: u64,
    /// The plan, as JSON text.
    pub plan_json: String,
    /// Start of the run, Unix time, ns.
    pub start_unix_ns: u64,
    /// Tick rate, Hz.
    pub tick_hz: f64,
    /// Whether the run is simulated, and fast.
    pub mode: format::RunMode,
}

/// The tick side of the logger: non-blocking, allocation-free for tick records.
#[derive(Debug, Clone)]
pub struct LogSender {
    tx: SyncSender<Queued>,
    /// Wait for room instead of dropping (simulated time has no deadline to protect).
    blocking: bool,
    dropped: Arc<AtomicU64>,
    failure: Arc<OnceLock<String>>,
}

impl LogSender {
    /// Queues a tick record; false (and counted) if the queue is full (with `blocking`: waits).
    pub fn tick(&self, record: &TickRecord) -> bool {
        self.queue(Queued::Tick(*record))
    }

    /// Queues an event at `deadline_ns` since the start; false (and counted) if the queue is
    /// full (with `blocking`: waits).
    pub fn event(&self, deadline_ns: u64, level: Level, message: impl Into<String>) -> bool {
        self.queue(Queued::Event {
            deadline_ns,
            level,
            message: message.into(),
        })
    }

    /// Queues a `/terminal/link` record (no allocation); false (and counted) if the queue is
    /// full (with `blocking`: waits). Its `arrival_unix_ns` is its log time.
    pub fn link(&self, msg: format::LinkStatus) -> bool {
        self.queue(Queued::Link(msg))
    }

    /// Queues a `/platform/measured` sample, logged at its arrival (the sensor's rate: tens of
    /// a second; the box and the status text allocate).
    pub fn measured(&self, msg: format::MeasuredMsg) -> bool {
        self.queue(Queued::Measured(Box::new(msg)))
    }

    /// Queues a `/campaign/segment` message at `deadline_ns` since the start (rare: allocates).
    pub fn segment(&self, deadline_ns: u64, msg: format::CampaignSegmentMsg) -> bool {
        self.queue(Queued::Segment {
            deadline_ns,
            msg: Box::new(msg),
        })
    }

    /// The one send: waits for room with `blocking`, else drops a record the full queue has
    /// no room for; a drop (or a stopped logger) is counted and answers false.
    fn queue(&self, q: Queued) -> bool {
        let sent = if self.blocking {
            self.tx.send(q).is_ok()
        } else {
            self.tx.try_send(q).is_ok()
        };
        if !sent {
            self.dropped.fetch_add(1, Ordering::Relaxed);
        }
        sent
    }

    /// Records dropped because the queue was full (or the logger had stopped).
    pub fn dropped(&self) -> u64 {
        self.dropped.load(Ordering::Relaxed)
    }

    /// True once the logger thread has failed to write.
    pub fn failed(&self) -> bool {
        self.failure.get().is_some()
    }

    /// Why the logger thread stopped writing (the error text, e.g. "cannot write the log
    /// ...: No space left on device"), once it has. The run prints it on stderr.
    pub fn failure(&self) -> Option<String> {
        self.failure.get().cloned()
    }
}

/// What a [`LogSender::capture`] sender received: the daemon's unit tests read a run's record
/// from memory instead of an MCAP file.
#[cfg(test)]
pub(crate) struct Captured {
    rx: Receiver<Queued>,
    /// Tick records received so far, in order.
    pub ticks: Vec<TickRecord>,
    /// Events received so far, in order: deadline (ns), level, text.
    pub events: Vec<(u64, Level, String)>,
}

#[cfg(test)]
impl LogSender {
    /// A sender whose messages stay in memory (`capacity` messages without draining; a full
    /// queue drops and counts, as a real-time run's does).
    pub(crate) fn capture(capacity: usize) -> (LogSender, Captured) {
        let (tx, rx) = sync_channel(capacity);
        let sender = LogSender {
            tx,
            blocking: false,
            dropped: Arc::default(),
            failure: Arc::default(),
        };
        let captured = Captured {
            rx,
            ticks: Vec::new(),
            events: Vec::new(),
        };
        (sender, captured)
    }
}

#[cfg(test)]
impl Captured {
    /// Moves everything queued so far into `ticks` and `events`.
    pub(crate) fn drain(&mut self) -> &mut Self {
        while let Ok(q) = self.rx.try_recv() {
            match q {
                Queued::Tick(t) => self.ticks.push(t),
                Queued::Event {
                    deadline_ns,
                    level,
                    message,
                } => self.events.push((deadline_ns, level, message)),
                // The runner's unit tests run no terminal and no campaign.
                Queued::Link(_) | Queued::Segment { .. } | Queued::Measured(_) => {}
            }
        }
        self
    }
}

/// A running logger: its sender and its thread.
#[derive(Debug)]
pub struct Logger {
    sender: LogSender,
    thread: JoinHandle<Result<(u64, File), LogError>>,
    partial: PathBuf,
    name: LogName,
}

/// What a finished log holds.
#[derive(Debug, Clone)]
pub struct LogOutcome {
    /// The complete file.
    pub path: PathBuf,
    /// Messages written.
    pub messages: u64,
}

/// An I/O error kind that says the log directory cannot be used as given (bad input, not a
/// failing disk).
fn unusable(kind: io::ErrorKind) -> bool {
    matches!(
        kind,
        io::ErrorKind::PermissionDenied
            | io::ErrorKind::ReadOnlyFilesystem
            | io::ErrorKind::NotADirectory
            | io::ErrorKind::NotFound
            | io::ErrorKind::AlreadyExists
    )
}

/// [`LogError::Directory`] for `dir`: `why` it cannot hold logs, and where it comes from.
fn unusable_dir(dir: &Path, why: &str) -> LogError {
    LogError::Directory(InputError::file(
        dir,
        format!(
            "cannot be used as the log directory: {why} (give a writable directory with --log-dir, or log_dir in the platform config)"
        ),
    ))
}

/// Makes sure `dir` is a directory the log can be created in: a path that is a file, or a
/// directory that cannot be created, is a [`LogError::Directory`] (exit status 2), and nothing
/// is left behind.
fn check_dir(dir: &Path) -> Result<(), LogError> {
    match std::fs::metadata(dir) {
        Ok(m) if m.is_dir() => return Ok(()),
        Ok(_) => return Err(unusable_dir(dir, "it is a file, not a directory")),
        Err(_) => {}
    }
    std::fs::create_dir_all(dir).map_err(|error| {
        if unusable(error.kind()) {
            unusable_dir(dir, &format!("it cannot be created: {error}"))
        } else {
            LogError::CreateDir {
                dir: dir.to_owned(),
                error,
            }
        }
    })
}

impl Logger {
    /// Creates `DIR/STAMP-PROFILE.mcap.partial` (or the first free `STAMP-PROFILE-N`), writes
    /// the header, schemas, channels, metadata and the plan attachment, and starts the logger
    /// thread. With `blocking` (simulated time) a full queue makes the sender wait instead of
    /// dropping the record.
    pub fn start(
        dir: &Path,
        info: RunInfo,
        queue_ticks: usize,
        blocking: bool,
    ) -> Result<Logger, LogError> {
        Logger::start_on(dir, info, queue_ticks, blocking, None, LogExtras::default())
    }

    /// [`Logger::start`] with the scene geometry and taps of `extras`.
    pub fn start_with(
        dir: &Path,
        info: RunInfo,
        queue_ticks: usize,
        blocking: bool,
        extras: LogExtras,
    ) -> Result<Logger, LogError> {
        Logger::start_on(dir, info, queue_ticks, blocking, None, extras)
    }

    /// [`Logger::start`] on a disk that is full at `capacity` bytes of this file.
    fn start_on(
        dir: &Path,
        info: RunInfo,
        queue_ticks: usize,
        blocking: bool,
        capacity: Option<u64>,
        extras: LogExtras,
    ) -> Result<Logger, LogError> {
        check_dir(dir)?;
        let name = LogName {
            dir: dir.to_owned(),
            stem: format!(
                "{}-{}",
                utc_stamp(info.start_unix_ns / 1_000_000_000),
                safe_name(&info.profile_name)
            ),
        };
        let (file, partial) = name.create().map_err(|e| match e {
            LogError::Create { error, .. } if unusable(error.kind()) => {
                unusable_dir(dir, &format!("cannot create a file in it: {error}"))
            }
            e => e,
        })?;
        let mut out = ChunkFile::new(file);
        out.capacity = capacity;
        let started =
            Writer::new(out, &info, &partial, extras).and_then(|mut w| w.header(&info).map(|()| w));
        let w = match started {
            Ok(w) => w,
            Err(e) => {
                let _ = std::fs::remove_file(&partial);
                return Err(e);
            }
        };
        let (tx, rx) = sync_channel(queue_ticks);
        let failure = Arc::new(OnceLock::new());
        let sender = LogSender {
            tx,
            blocking,
            dropped: Arc::new(AtomicU64::new(0)),
            failure: failure.clone(),
        };
        let thread = std::thread::Builder::new()
            .name("platformd-log".into())
            .spawn(move || {
                let r = w.run(rx);
                if let Err(e) = &r {
                    let _ = failure.set(e.to_string());
                }
                r
            })
            .map_err(LogError::Thread)?;
        Ok(Logger {
            sender,
            thread,
            partial,
            name,
        })
    }

    /// The tick side.
    pub fn sender(&self) -> &LogSender {
        &self.sender
    }

    /// Where the log is being written (`.partial` until [`finish`](Self::finish)).
    pub fn partial_path(&self) -> &Path {
        &self.partial
    }

    /// Drains the queue, finishes the MCAP file (summary and footer), syncs it and gives it its
    /// final name (never replacing a file).
    pub fn finish(self) -> Result<LogOutcome, LogError> {
        let Logger {
            sender,
            thread,
            partial,
            name,
        } = self;
        drop(sender);
        let (messages, file) = thread.join().map_err(|_| LogError::Panicked)??;
        let path = publish(&partial, &name)?;
        drop(file);
        if let Some(dir) = path.parent()
            && let Ok(d) = File::open(dir)
        {
            let _ = d.sync_all();
        }
        Ok(LogOutcome { path, messages })
    }
}

/// The file behind the MCAP writer: bytes collect in memory and reach the file in one write
/// when the writer flushes, which it does only right after closing a chunk, so the file always
/// ends on a record boundary. Seeks stay within what is not yet written.
struct ChunkFile {
    file: File,
    /// Bytes in the file.
    committed: u64,
    pending: Vec<u8>,
    /// Position in the stream (file + pending).
    pos: u64,
    /// Size at which the file is full (tests: a full disk without filling one), bytes.
    capacity: Option<u64>,
}

impl ChunkFile {
    fn new(file: File) -> ChunkFile {
        ChunkFile {
            file,
            committed: 0,
            pending: Vec::with_capacity(1 << 16),
            pos: 0,
            capacity: None,
        }
    }

    fn end(&self) -> u64 {
        self.committed + self.pending.len() as u64
    }

    /// Writes the pending bytes in one go; on failure cuts the file back to what it held, so it
    /// still ends on a record boundary.
    fn commit(&mut self) -> io::Result<()> {
        if self.pending.is_empty() {
            return Ok(());
        }
        let written = match self.capacity {
            Some(cap) if self.end() > cap => {
                // Fill the disk, as a real write would, then fail.
                let room = usize::try_from(cap.saturating_sub(self.committed)).unwrap_or(0);
                self.file
                    .write_all(&self.pending[..room])
                    .and(Err(io::ErrorKind::StorageFull.into()))
            }
            _ => self.file.write_all(&self.pending),
        };
        if let Err(e) = written {
            let _ = self.file.set_len(self.committed);
            let _ = self.file.seek(SeekFrom::Start(self.committed));
            return Err(e);
        }
        self.committed += self.pending.len() as u64;
        self.pending.clear();
        Ok(())
    }
}

impl Write for ChunkFile {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        let at = usize::try_from(self.pos - self.committed).map_err(io::Error::other)?;
        let overlap = buf.len().min(self.pending.len() - at);
        self.pending[at..at + overlap].copy_from_slice(&buf[..overlap]);
        self.pending.extend_from_slice(&buf[overlap..]);
        self.pos += buf.len() as u64;
        Ok(buf.len())
    }

    fn flush(&mut self) -> io::Result<()> {
        self.commit()
    }
}

impl Seek for ChunkFile {
    fn seek(&mut self, to: SeekFrom) -> io::Result<u64> {
        let target = match to {
            SeekFrom::Start(p) => Some(p),
            SeekFrom::End(d) => self.end().checked_add_signed(d),
            SeekFrom::Current(d) => self.pos.checked_add_signed(d),
        };
        match target {
            Some(p) if p >= self.committed && p <= self.end() => {
                self.pos = p;
                Ok(p)
            }
            _ => Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                "seek outside the unwritten chunk",
            )),
        }
    }
}

struct Writer {
    mcap: mcap::Writer<ChunkFile>,
    path: PathBuf,
    /// Channel id per topic ([`Topic::index`]): every run's topics ([`Topic::ALL`]) from the
    /// start, any other once first written.
    channels: [Option<u16>; Topic::COUNT],
    start_unix_ns: u64,
    seq: u32,
    messages: u64,
    buf: Vec<u8>,
    last_flush_wall: Instant,
    last_flush_log_ns: u64,
    extras: LogExtras,
}

impl Writer {
    fn new(
        out: ChunkFile,
        info: &RunInfo,
        path: &Path,
        extras: LogExtras,
    ) -> Result<Writer, LogError> {
        let err = |error| LogError::Write {
            path: path.to_owned(),
            error,
        };
        // Chunks are built in memory (no seeking back into the file) and written whole.
        let mut mcap = mcap::WriteOptions::new()
            .profile(MCAP_PROFILE)
            .library(format!("platformd {}", env!("CARGO_PKG_VERSION")))
            .compression(Some(mcap::Compression::Zstd))
            // On this thread: zstd's own workers ran unnamed at the tick's nice and held its
            // wake-up back by a chunk's 3 ms (docs/PERFORMANCE.md).
            .compression_threads(0)
            .disable_seeking(true)
            .create(out)
            .map_err(err)?;
        let none = BTreeMap::new();
        let mut channels = [None; Topic::COUNT];
        for t in Topic::ALL {
            let schema = mcap
                .add_schema(t.schema_name(), SCHEMA_ENCODING, &t.schema_bytes())
                .map_err(err)?;
            channels[t.index()] = Some(
                mcap.add_channel(schema, t.name(), MESSAGE_ENCODING, &none)
                    .map_err(err)?,
            );
        }
        Ok(Writer {
            mcap,
            path: path.to_owned(),
            channels,
            start_unix_ns: info.start_unix_ns,
            seq: 0,
            messages: 0,
            buf: Vec::with_capacity(4096),
            last_flush_wall: Instant::now(),
            last_flush_log_ns: 0,
            extras,
        })
    }

    fn err(&self, error: mcap::McapError) -> LogError {
        LogError::Write {
            path: self.path.clone(),
            error,
        }
    }

    fn header(&mut self, info: &RunInfo) -> Result<(), LogError> {
        let run = RunMetadata {
            version: env!("CARGO_PKG_VERSION").to_owned(),
            profile_name: info.profile_name.clone(),
            seed: info.seed,
            start_unix_ns: info.start_unix_ns,
            tick_hz: info.tick_hz,
            mode: info.mode.name().to_owned(),
        };
        let text = |t: &str| BTreeMap::from([(METADATA_TEXT_KEY.to_owned(), t.to_owned())]);
        let records = [
            (METADATA_RUN, run.to_map()),
            (METADATA_PROFILE, text(&info.profile_text)),
            (METADATA_PLATFORM, text(&info.config_text)),
        ];
        for (name, metadata) in records {
            self.mcap
                .write_metadata(&mcap::records::Metadata {
                    name: name.to_owned(),
                    metadata,
                })
                .map_err(|e| self.err(e))?;
        }
        self.mcap
            .attach(&mcap::Attachment {
                log_time: info.start_unix_ns,
                create_time: info.start_unix_ns,
                name: ATTACHMENT_PLAN.into(),
                media_type: ATTACHMENT_PLAN_MEDIA_TYPE.into(),
                data: std::borrow::Cow::Borrowed(info.plan_json.as_bytes()),
            })
            .map_err(|e| self.err(e))?;
        self.mcap.flush().map_err(|e| self.err(e))?;
        Ok(())
    }

    /// The channel of `topic`, adding its schema and channel on first use (a topic not every
    /// run writes).
    fn channel(&mut self, topic: Topic) -> Result<u16, LogError> {
        if let Some(c) = self.channels[topic.index()] {
            return Ok(c);
        }
        let schema = self
            .mcap
            .add_schema(topic.schema_name(), SCHEMA_ENCODING, &topic.schema_bytes())
            .map_err(|e| self.err(e))?;
        let c = self
            .mcap
            .add_channel(schema, topic.name(), MESSAGE_ENCODING, &BTreeMap::new())
            .map_err(|e| self.err(e))?;
        self.channels[topic.index()] = Some(c);
        Ok(c)
    }

    fn put(&mut self, topic: Topic, log_ns: u64, value: &impl Serialize) -> Result<(), LogError> {
        let mut buf = std::mem::take(&mut self.buf);
        buf.clear();
        let r = serde_json::to_writer(&mut buf, value)
            .map_err(LogError::Encode)
            .and_then(|()| self.put_bytes(topic, log_ns, &buf));
        self.buf = buf;
        r
    }

    /// [`Self::put`], and every tap sees the bytes written ([`Tapped::Message`]).
    fn put_tapped(
        &mut self,
        topic: Topic,
        log_ns: u64,
        value: &impl Serialize,
    ) -> Result<(), LogError> {
        let mut buf = std::mem::take(&mut self.buf);
        buf.clear();
        let r = serde_json::to_writer(&mut buf, value)
            .map_err(LogError::Encode)
            .and_then(|()| {
                for tap in &mut self.extras.taps {
                    tap.take(Tapped::Message {
                        topic,
                        log_unix_ns: log_ns,
                        json: &buf,
                    });
                }
                self.put_bytes(topic, log_ns, &buf)
            });
        self.buf = buf;
        r
    }

    fn put_bytes(&mut self, topic: Topic, log_ns: u64, data: &[u8]) -> Result<(), LogError> {
        let channel_id = self.channel(topic)?;
        self.seq = self.seq.wrapping_add(1);
        let header = MessageHeader {
            channel_id,
            sequence: self.seq,
            log_time: log_ns,
            publish_time: log_ns,
        };
        self.mcap
            .write_to_known_channel(&header, data)
            .map_err(|e| self.err(e))?;
        self.messages += 1;
        Ok(())
    }

    /// Writes until every sender is gone; returns the messages written and the file, still
    /// locked, so nothing can take it for a leftover before it has its final name.
    fn run(mut self, rx: Receiver<Queued>) -> Result<(u64, File), LogError> {
        let mut last_deadline_ns = 0;
        while let Ok(msg) = rx.recv() {
            self.show_taps(&msg);
            let deadline_ns = self.write_queued(msg)?;
            last_deadline_ns = last_deadline_ns.max(deadline_ns);
            if self.last_flush_wall.elapsed() >= CHUNK_WALL_INTERVAL
                || deadline_ns.saturating_sub(self.last_flush_log_ns) >= CHUNK_LOG_INTERVAL_NS
            {
                self.mcap.flush().map_err(|e| self.err(e))?;
                self.last_flush_wall = Instant::now();
                self.last_flush_log_ns = deadline_ns;
            }
        }
        self.close(last_deadline_ns)
    }

    /// Hands `msg` to every tap.
    fn show_taps(&mut self, msg: &Queued) {
        for tap in &mut self.extras.taps {
            // The ticks and the events here; the other records once encoded (`put_tapped`).
            tap.take(match msg {
                Queued::Tick(r) => Tapped::Tick(r),
                Queued::Event {
                    deadline_ns,
                    level,
                    message,
                } => Tapped::Event {
                    deadline_ns: *deadline_ns,
                    level: *level,
                    message,
                },
                Queued::Link(_) | Queued::Segment { .. } | Queued::Measured(_) => continue,
            });
        }
    }

    /// Writes `msg`; its deadline, ns since the run's start.
    fn write_queued(&mut self, msg: Queued) -> Result<u64, LogError> {
        let deadline_ns = match msg {
            Queued::Tick(r) => {
                self.write_tick(&r)?;
                r.deadline_ns
            }
            Queued::Event {
                deadline_ns,
                level,
                message,
            } => {
                let ns = self.start_unix_ns + deadline_ns;
                self.put(Topic::Events, ns, &EventMsg::new(ns, level, message))?;
                deadline_ns
            }
            Queued::Link(msg) => {
                self.put_tapped(Topic::TerminalLink, msg.arrival_unix_ns, &msg)?;
                msg.arrival_unix_ns.saturating_sub(self.start_unix_ns)
            }
            Queued::Measured(msg) => {
                self.put_tapped(Topic::PlatformMeasured, msg.arrival_unix_ns, &*msg)?;
                msg.arrival_unix_ns.saturating_sub(self.start_unix_ns)
            }
            Queued::Segment { deadline_ns, msg } => {
                self.put_tapped(
                    Topic::CampaignSegment,
                    self.start_unix_ns + deadline_ns,
                    &*msg,
                )?;
                deadline_ns
            }
        };
        Ok(deadline_ns)
    }

    /// Closes the log once every sender is gone: the taps' closing notes, the summary and
    /// footer, then the file committed and synced; the messages written and the file.
    fn close(mut self, last_deadline_ns: u64) -> Result<(u64, File), LogError> {
        // Every sender is gone, so the taps have seen all there is: their notes (the live
        // view's drops, which the run's summary event, written before, cannot know) close the log.
        let notes: Vec<(Level, String)> = self
            .extras
            .taps
            .iter()
            .filter_map(|t| t.closing_note())
            .collect();
        for (level, message) in notes {
            let ns = self.start_unix_ns + last_deadline_ns;
            self.put(Topic::Events, ns, &EventMsg::new(ns, level, &message))?;
        }
        self.mcap.finish().map_err(|e| self.err(e))?;
        let Writer {
            mcap,
            path,
            messages,
            ..
        } = self;
        let mut out = mcap.into_inner();
        if let Err(e) = out.commit() {
            return Err(LogError::Write {
                path,
                error: e.into(),
            });
        }
        out.file.sync_all().map_err(|error| LogError::Finish {
            what: "sync",
            path,
            error,
        })?;
        Ok((messages, out.file))
    }

    fn write_tick(&mut self, r: &TickRecord) -> Result<(), LogError> {
        let ns = self.start_unix_ns + r.deadline_ns;
        let mut buf = std::mem::take(&mut self.buf);
        let scene = self.extras.scene;
        let written = format::encode_tick(
            r,
            ns,
            &scene,
            &mut buf,
            |_| true,
            |topic, data| self.put_bytes(topic, ns, data),
        );
        self.buf = buf;
        written
    }
}

#[cfg(test)]
mod recover_tests;

#[cfg(test)]
mod tests {
    use super::*;

    pub(super) fn info(name: &str) -> RunInfo {
        RunInfo {
            profile_name: name.into(),
            profile_text: String::new(),
            config_text: String::new(),
            seed: 1,
            plan_json: "{}".into(),
            start_unix_ns: 0,
            tick_hz: 50.0,
            mode: format::RunMode::Simulate,
        }
    }

    pub(super) fn temp_dir(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("platformd-log-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        dir
    }

    // In real time a full queue drops records and counts every one: 1000 records sent without
    // pause into 16 slots cannot all fit, and sent + dropped = 1000.
    #[test]
    fn a_full_queue_is_counted_not_silent() {
        let dir = temp_dir("full-queue");
        let logger = Logger::start(&dir, info("full"), 16, false).expect("logger");
        let tx = logger.sender().clone();
        let sent = (0..1000u64)
            .filter(|&i| {
                tx.tick(&TickRecord {
                    tick: i,
                    deadline_ns: i * 20_000_000,
                    ..TickRecord::default()
                })
            })
            .count() as u64;
        assert!(
            tx.dropped() > 0,
            "16 slots cannot take 1000 records at once"
        );
        assert_eq!(sent + tx.dropped(), 1000);
        assert!(!tx.failed() && tx.failure().is_none());
        drop(tx);
        let out = logger.finish().expect("finish");
        assert!(out.path.exists() && out.messages == sent * 9);
        let _ = std::fs::remove_dir_all(&dir);
    }

    // Runs started in the same second get distinct names, and finishing never replaces a file.
    #[test]
    fn names_never_collide() {
        let dir = temp_dir("names");
        let a = Logger::start(&dir, info("same"), 4, true).expect("a");
        let b = Logger::start(&dir, info("same"), 4, true).expect("b");
        assert_ne!(a.partial_path(), b.partial_path());
        let pa = a.finish().expect("a finishes").path;
        let c = Logger::start(&dir, info("same"), 4, true).expect("c");
        let pb = b.finish().expect("b finishes").path;
        let pc = c.finish().expect("c finishes").path;
        let mut names: Vec<_> = [&pa, &pb, &pc]
            .iter()
            .map(|p| p.file_name().map(|n| n.to_string_lossy().into_owned()))
            .collect();
        names.sort();
        names.dedup();
        assert_eq!(names.len(), 3, "{pa:?} {pb:?} {pc:?}");
        assert_eq!(
            pa.file_name().and_then(|n| n.to_str()),
            Some("19700101T000000Z-same.mcap")
        );
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn long_or_odd_profile_names_make_short_safe_file_names() {
        assert_eq!(safe_name("storm / 9 bft"), "storm___9_bft");
        assert_eq!(safe_name(&"x".repeat(300)).len(), MAX_NAME_PART);
        assert_eq!(safe_name(&"é".repeat(300)).len(), MAX_NAME_PART);
    }

    // The file behind the writer holds only committed bytes, seeks back within the pending
    // ones, and refuses to seek into what is already written.
    #[test]
    fn chunk_file_writes_whole_commits() {
        let dir = temp_dir("chunk-file");
        std::fs::create_dir_all(&dir).expect("dir");
        let path = dir.join("f");
        let mut f = ChunkFile::new(File::create(&path).expect("create"));
        f.write_all(b"hello world").expect("write");
        assert_eq!(std::fs::metadata(&path).map(|m| m.len()).ok(), Some(0));
        f.seek(SeekFrom::Start(6)).expect("seek back");
        f.write_all(b"WORLD!").expect("overwrite and extend");
        assert_eq!(f.stream_position().ok(), Some(12));
        f.flush().expect("commit");
        assert_eq!(std::fs::read(&path).ok(), Some(b"hello WORLD!".to_vec()));
        assert!(f.seek(SeekFrom::Start(3)).is_err());
        f.write_all(b"+").expect("append");
        f.flush().expect("commit");
        assert_eq!(std::fs::read(&path).ok(), Some(b"hello WORLD!+".to_vec()));
        let _ = std::fs::remove_dir_all(&dir);
    }

    // A full disk stops the logger: the error text is there for the run to print, the sender
    // says it failed, finishing reports it, and the file still ends on a record boundary.
    #[test]
    fn a_full_disk_is_reported_and_leaves_whole_records() {
        let dir = temp_dir("full-disk");
        let logger = Logger::start_on(
            &dir,
            info("full"),
            64,
            true,
            Some(20_000),
            LogExtras::default(),
        )
        .expect("logger");
        let tx = logger.sender().clone();
        let partial = logger.partial_path().to_owned();
        for i in 0..5000u64 {
            tx.tick(&TickRecord {
                tick: i,
                deadline_ns: i * 20_000_000,
                ..TickRecord::default()
            });
            if tx.failed() {
                break;
            }
        }
        let deadline = Instant::now() + Duration::from_secs(10);
        while !tx.failed() && Instant::now() < deadline {
            std::thread::sleep(Duration::from_millis(10));
        }
        let text = tx.failure().expect("the failure is recorded");
        assert!(
            text.contains("cannot write the log") && text.contains(&*partial.to_string_lossy()),
            "{text}"
        );
        assert!(
            text.to_lowercase().contains("storage") || text.contains("space"),
            "{text}"
        );
        // Later records cannot be queued; they count as lost.
        assert!(!tx.tick(&TickRecord::default()) && tx.dropped() > 0);
        drop(tx);
        let e = logger.finish().expect_err("finish reports the fault");
        assert!(matches!(e, LogError::Write { .. }), "{e}");
        let bytes = std::fs::read(&partial).expect("partial stays");
        assert!(bytes.len() <= 20_000);
        let records = mcap::read::LinearReader::new_with_options(
            &bytes,
            mcap::read::Options::IgnoreEndMagic.into(),
        )
        .expect("starts as MCAP");
        let n = records
            .map(|r| r.expect("every record whole"))
            .filter(|r| matches!(r, mcap::records::Record::Chunk { .. }))
            .count();
        assert!(n >= 1, "chunks before the disk filled");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn utc_stamps() {
        assert_eq!(utc_stamp(0), "19700101T000000Z");
        assert_eq!(utc_stamp(951_782_400), "20000229T000000Z");
        assert_eq!(utc_stamp(1_797_206_400 + 3661), "20261214T010101Z");
    }
}
