//! Small harness shared by the integration tests: a temp dir per test, the `platformd` binary,
//! and a lock that serialises tests creating pseudo-terminal pairs (`TTYPort::pair()` is not
//! thread-safe).
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::sync::{Mutex, MutexGuard};

static PTY_LOCK: Mutex<()> = Mutex::new(());

/// Holds the process-wide pty lock for the life of the guard; poisoning is ignored so one failed
/// test does not fail the rest.
pub fn pty_lock() -> MutexGuard<'static, ()> {
    PTY_LOCK.lock().unwrap_or_else(|e| e.into_inner())
}

/// A fresh directory under the target dir, removed and recreated for each test name.
pub fn temp_dir(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create test temp dir");
    dir
}

/// The workspace root (where `configs/` lives).
pub fn workspace_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The `platformd` binary of this build: cargo builds it for this package's integration tests
/// and names it in `CARGO_BIN_EXE_platformd`.
pub fn platformd_bin() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_platformd"))
}

/// One message of a log: topic, log time (ns) and the JSON payload.
#[derive(Debug, Clone)]
pub struct LogMessage {
    pub topic: String,
    pub log_time_ns: u64,
    pub json: serde_json::Value,
}

/// What a log holds: messages (in file order), metadata records and attachments, and whether
/// reading stopped early at a damaged or truncated end.
#[derive(Debug, Default)]
pub struct LogContents {
    pub messages: Vec<LogMessage>,
    pub metadata: std::collections::BTreeMap<String, std::collections::BTreeMap<String, String>>,
    pub attachments: std::collections::BTreeMap<String, Vec<u8>>,
    pub truncated: bool,
}

impl LogContents {
    /// The messages of `topic`, in file order (topics are named only by
    /// `daemon::logformat::Topic`).
    pub fn topic(&self, topic: daemon::logformat::Topic) -> impl Iterator<Item = &LogMessage> + '_ {
        self.messages
            .iter()
            .filter(move |m| m.topic == topic.name())
    }
}

/// Reads an MCAP log; with `tolerant`, a missing end magic or a truncated last record ends the
/// read instead of failing it.
pub fn read_log(path: &Path, tolerant: bool) -> LogContents {
    let bytes = std::fs::read(path).expect("read log");
    let opts = if tolerant {
        mcap::read::Options::IgnoreEndMagic.into()
    } else {
        Default::default()
    };
    let mut out = LogContents::default();
    for m in mcap::MessageStream::new_with_options(&bytes, opts).expect("log starts as MCAP") {
        match m {
            Ok(m) => out.messages.push(LogMessage {
                topic: m.channel.topic.clone(),
                log_time_ns: m.log_time,
                json: serde_json::from_slice(&m.data).expect("message is JSON"),
            }),
            Err(e) => {
                assert!(tolerant, "log {} unreadable: {e}", path.display());
                out.truncated = true;
                break;
            }
        }
    }
    for r in mcap::read::LinearReader::new_with_options(&bytes, opts).expect("log starts as MCAP") {
        match r {
            Ok(mcap::records::Record::Metadata(m)) => {
                out.metadata.insert(m.name, m.metadata);
            }
            Ok(mcap::records::Record::Attachment { header, data, .. }) => {
                out.attachments.insert(header.name, data.into_owned());
            }
            Ok(_) => {}
            Err(_) => break,
        }
    }
    out
}

/// Files in `dir` whose name ends with `suffix`.
pub fn files_ending(dir: &Path, suffix: &str) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|d| {
            d.filter_map(Result::ok)
                .map(|e| e.path())
                .filter(|p| p.to_string_lossy().ends_with(suffix))
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}
