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
