//! Real-time settings of the tick thread: `[realtime]` in the platform config.
//!
//! Three settings, each off by default, as LinuxCNC and ros2_control deployments use them:
//!
//! - `priority = P` (1-99): the tick thread runs under `SCHED_FIFO` at priority P, so no
//!   normal (`SCHED_OTHER`) thread delays its wake-up;
//! - `lock_memory = true`: `mlockall(MCL_CURRENT | MCL_FUTURE)` keeps every page of the process
//!   resident (no page fault on the tick, now or for later mappings), and the tick thread's
//!   stack is pre-faulted ([`PREFAULT_STACK_BYTES`]) so its first deep call does not fault;
//! - `cpu = N`: the tick thread is pinned to CPU N.
//!
//! [`apply`] applies them to the **calling thread only** (the one that then runs the tick loop,
//! `Runner::run`); threads started before it (the logger, the signal thread, simulated
//! controllers) keep the normal scheduler and every CPU, threads it starts afterwards inherit
//! its priority and CPU. Memory locking is by nature process-wide. Where the process lacks the
//! right (no `CAP_SYS_NICE` and a too small `RLIMIT_RTPRIO`, no `CAP_IPC_LOCK` and a too small
//! `RLIMIT_MEMLOCK`, a CPU outside its affinity), [`apply`] returns one warning that names
//! every setting it could not apply and what grants it, and the run goes on without them
//! (`configs/platformd.service` grants them: `LimitRTPRIO`, `LimitMEMLOCK`).

use crate::log::LogSender;
use format::Level;
use nix::errno::Errno;

pub mod config;

pub use config::{MAX_PRIORITY, RealtimeConfig};

/// How much of the tick thread's stack [`apply`] touches once memory is locked, bytes: more
/// than the tick path uses, well within the 2 MiB of a spawned thread's default stack.
pub const PREFAULT_STACK_BYTES: usize = 256 * 1024;

/// What [`apply`] did.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct RealtimeReport {
    /// The settings in force, in words (`SCHED_FIFO priority 80`, `memory locked`,
    /// `pinned to CPU 1`).
    pub applied: Vec<String>,
    /// One sentence naming every setting that could not be applied, why, and what grants it;
    /// None when all were applied.
    pub warning: Option<String>,
}

impl RealtimeReport {
    /// Logs the report as `/events` at time 0 (an info event for what was applied, a warning for
    /// what was not); the console (`crate::console`) prints the warning on stderr, so an
    /// operator sees it at start (this runs on the tick thread, which prints nothing).
    pub fn log(&self, log: &LogSender) {
        if !self.applied.is_empty() {
            log.event(
                0,
                Level::Info,
                format!("realtime: {}", self.applied.join(", ")),
            );
        }
        if let Some(w) = &self.warning {
            log.event(0, Level::Warning, w.clone());
        }
    }
}

/// Applies `cfg` to the calling thread (memory locking: to the process), in the order CPU,
/// memory, priority, so that the page faults of locking happen before the thread becomes
/// real-time. Never fails: what cannot be applied is named in the report's warning.
pub fn apply(cfg: &RealtimeConfig) -> RealtimeReport {
    let mut report = RealtimeReport::default();
    let mut refused = Vec::new();
    if let Some(cpu) = cfg.cpu {
        match pin_to(cpu) {
            Ok(()) => report.applied.push(format!("pinned to CPU {cpu}")),
            Err(e) => refused.push(format!(
                "cpu = {cpu} ({e}; this process may run on CPUs {})",
                allowed_cpus()
            )),
        }
    }
    if cfg.lock_memory {
        match lock_memory() {
            Ok(()) => report.applied.push(format!(
                "memory locked (current and future), {} KiB of stack pre-faulted",
                PREFAULT_STACK_BYTES / 1024
            )),
            Err(e) => refused.push(format!(
                "lock_memory ({e}: needs CAP_IPC_LOCK or an RLIMIT_MEMLOCK above the process's size, systemd LimitMEMLOCK=infinity)"
            )),
        }
    }
    if let Some(p) = cfg.priority {
        match set_fifo(p) {
            Ok(()) => report.applied.push(format!("SCHED_FIFO priority {p}")),
            Err(e) => refused.push(format!(
                "priority = {p} ({e}: needs CAP_SYS_NICE or an RLIMIT_RTPRIO of at least {p}, systemd LimitRTPRIO={p})"
            )),
        }
    }
    if !refused.is_empty() {
        report.warning = Some(format!(
            "realtime: not applied, the run goes on without: {}",
            refused.join("; ")
        ));
    }
    report
}

/// Pins the calling thread (pid 0 means the caller's thread) to `cpu`.
fn pin_to(cpu: usize) -> Result<(), Errno> {
    let mut set = nix::sched::CpuSet::new();
    set.set(cpu)?;
    nix::sched::sched_setaffinity(nix::unistd::Pid::from_raw(0), &set)
}

/// The CPUs the calling thread may run on, as `0-1` or `0,2,3`.
fn allowed_cpus() -> String {
    let Ok(set) = nix::sched::sched_getaffinity(nix::unistd::Pid::from_raw(0)) else {
        return "(unknown)".into();
    };
    let cpus: Vec<String> = (0..nix::sched::CpuSet::count())
        .filter(|&c| set.is_set(c).unwrap_or(false))
        .map(|c| c.to_string())
        .collect();
    cpus.join(",")
}

/// `mlockall(MCL_CURRENT | MCL_FUTURE)`, then the stack pre-faulted.
fn lock_memory() -> Result<(), Errno> {
    use nix::sys::mman::{MlockAllFlags, mlockall};
    mlockall(MlockAllFlags::MCL_CURRENT | MlockAllFlags::MCL_FUTURE)?;
    prefault_stack();
    Ok(())
}

/// How much nicer than the tick thread [`lower_helpers`] makes the run's own helper threads
/// (`setpriority`'s nice, added to the tick thread's, at most 19): CFS then gives the tick thread about three times the share of
/// each of them when they compete for a CPU (weights 1024 against 335), while they still
/// outrank the builds and batch jobs that share a lab machine at nice 10 and more.
pub const HELPER_NICE: i32 = 5;

/// The thread names (as the kernel keeps them: 15 bytes) of the helper threads that
/// [`lower_helpers`] lowers: the virtual controllers (`vctl-NAME`), the logger, the live view,
/// the console, and the threads of the tokio runtime that the Foxglove SDK starts for the live
/// view's server (`tokio-rt-worker`; nothing else in a run uses tokio).
pub const HELPER_THREADS: [&str; 5] = [
    "vctl-",
    "platformd-log",
    "platformd-live",
    "platformd-cons",
    "tokio-",
];

/// What [`lower_helpers`] did: the threads lowered, and those it could not lower.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct HelperReport {
    /// `NAME (TID)` of every thread now at [`HelperReport::nice`].
    pub lowered: Vec<String>,
    /// The nice value they were given: the tick thread's plus [`HELPER_NICE`], at most 19.
    pub nice: i32,
    /// `NAME (TID): why` of every helper thread left as it was.
    pub refused: Vec<String>,
}

impl HelperReport {
    /// Logs the report at time 0: an info event for the threads lowered, a warning for the rest.
    pub fn log(&self, log: &LogSender) {
        if !self.lowered.is_empty() {
            log.event(
                0,
                Level::Info,
                format!(
                    "realtime: helper threads at nice {} ({HELPER_NICE} below the tick thread): {}",
                    self.nice,
                    self.lowered.join(", ")
                ),
            );
        }
        if !self.refused.is_empty() {
            log.event(
                0,
                Level::Warning,
                format!(
                    "realtime: helper threads left at the tick thread's priority: {}",
                    self.refused.join(", ")
                ),
            );
        }
    }
}

/// The threads of this process other than the calling one, as (TID, name), from
/// `/proc/self/task`; empty where it cannot be read.
pub fn other_threads() -> Vec<(i32, String)> {
    let me = own_tid();
    let Ok(dir) = std::fs::read_dir("/proc/self/task") else {
        return Vec::new();
    };
    let mut out: Vec<(i32, String)> = dir
        .filter_map(|e| {
            let e = e.ok()?;
            let tid = e.file_name().to_str()?.parse::<i32>().ok()?;
            let name = std::fs::read_to_string(e.path().join("comm")).ok()?;
            Some((tid, name.trim_end().to_owned()))
        })
        .filter(|(tid, _)| Some(*tid) != me)
        .collect();
    out.sort();
    out
}

/// Lowers the run's own helper threads ([`HELPER_THREADS`]: virtual controllers, logger, live
/// view and its server's runtime, console) to the calling thread's nice plus [`HELPER_NICE`], so that on a loaded CPU they wait for the tick thread
/// rather than it for them (with `[realtime] priority` the tick thread is `SCHED_FIFO` and
/// outranks them anyway). Call from the tick thread once they have started. Raising a
/// thread's nice needs no right; a refusal is reported, never fatal.
pub fn lower_helpers() -> HelperReport {
    let own = own_tid().and_then(nice_of).unwrap_or(0);
    let mut report = HelperReport {
        nice: (own + HELPER_NICE).min(19),
        ..HelperReport::default()
    };
    for (tid, name) in other_threads() {
        if !HELPER_THREADS.iter().any(|p| name.starts_with(p)) {
            continue;
        }
        match set_nice(tid, report.nice) {
            Ok(()) => report.lowered.push(format!("{name} ({tid})")),
            Err(e) => report.refused.push(format!("{name} ({tid}): {e}")),
        }
    }
    report
}

/// The calling thread's TID (`/proc/thread-self` names it).
pub fn own_tid() -> Option<i32> {
    std::fs::read_link("/proc/thread-self")
        .ok()
        .and_then(|p| p.file_name()?.to_str()?.parse::<i32>().ok())
}

/// The nice value of thread `tid` of this process (field 19 of `/proc/self/task/TID/stat`).
pub fn nice_of(tid: i32) -> Option<i32> {
    let stat = std::fs::read_to_string(format!("/proc/self/task/{tid}/stat")).ok()?;
    // The name (field 2) is in parentheses and may hold spaces: count from its end.
    let rest = &stat[stat.rfind(')')? + 1..];
    rest.split_whitespace().nth(16)?.parse().ok()
}

/// Sets the nice value of thread `tid` of this process (Linux keeps nice per thread:
/// `setpriority(PRIO_PROCESS, tid, nice)`). nix does not wrap `setpriority`, so the second
/// function of this crate allowed `unsafe`.
#[allow(unsafe_code)]
fn set_nice(tid: i32, nice: i32) -> Result<(), Errno> {
    let Ok(who) = libc::id_t::try_from(tid) else {
        return Err(Errno::EINVAL);
    };
    Errno::clear();
    // SAFETY: plain integers in, an integer out; the call reads and keeps no memory of ours.
    // A `tid` that has exited since it was listed makes it fail with ESRCH, nothing worse.
    let rc = unsafe { libc::setpriority(libc::PRIO_PROCESS, who, nice) };
    if rc == 0 { Ok(()) } else { Err(Errno::last()) }
}

/// Touches [`PREFAULT_STACK_BYTES`] of the stack below the caller, one write per page, so the
/// pages are resident (and, memory being locked, stay so) before the tick needs them.
#[inline(never)]
fn prefault_stack() {
    let mut buf = [0u8; PREFAULT_STACK_BYTES];
    for i in (0..buf.len()).step_by(4096) {
        buf[i] = 1;
    }
    // Keeps the writes: the optimiser may not drop stores to memory it cannot see through.
    std::hint::black_box(&mut buf);
}

/// Puts the calling thread under `SCHED_FIFO` at `priority`. A call that nix does not wrap
/// (`pthread_setschedparam`), so one of the two functions of this crate allowed `unsafe`.
#[allow(unsafe_code)]
fn set_fifo(priority: u8) -> Result<(), Errno> {
    let param = libc::sched_param {
        sched_priority: libc::c_int::from(priority),
    };
    // SAFETY: `pthread_self()` always returns a valid handle to the calling thread, which is
    // alive for the whole call; `param` is an initialised `sched_param` on this stack frame that
    // the call only reads and does not keep. The function returns an error number (0 = done)
    // and touches no other memory.
    let rc = unsafe { libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_FIFO, &param) };
    if rc == 0 {
        Ok(())
    } else {
        Err(Errno::from_raw(rc))
    }
}

#[cfg(test)]
mod tests {
    use super::config::{RealtimeSection, parse};
    use super::*;
    use plan::input::InputError;
    use serde::Deserialize;
    use std::path::Path;

    fn parse_text(text: &str) -> Result<RealtimeConfig, InputError> {
        #[derive(Deserialize)]
        struct Wrapper {
            realtime: Option<RealtimeSection>,
        }
        let w: Wrapper = toml::from_str(text).expect("toml");
        parse(w.realtime.as_ref(), Path::new("p.toml"), text)
    }

    #[test]
    fn off_unless_asked() {
        assert!(parse_text("").expect("ok").is_off());
        assert!(parse_text("[realtime]\n").expect("ok").is_off());
        let c = parse_text("[realtime]\npriority = 80\nlock_memory = true\ncpu = 1\n").expect("ok");
        assert_eq!(
            c,
            RealtimeConfig {
                priority: Some(80),
                lock_memory: true,
                cpu: Some(1)
            }
        );
    }

    #[test]
    fn out_of_range_values_are_located() {
        for (text, key, col) in [
            ("[realtime]\npriority = 0\n", "realtime.priority", 12),
            ("[realtime]\npriority = 100\n", "realtime.priority", 12),
            ("[realtime]\npriority = -3\n", "realtime.priority", 12),
            ("[realtime]\ncpu = -1\n", "realtime.cpu", 7),
            ("[realtime]\ncpu = 100000\n", "realtime.cpu", 7),
        ] {
            let e = parse_text(text).expect_err(text);
            assert_eq!(e.key.as_deref(), Some(key), "{text}");
            assert_eq!(e.line_col, Some((2, col)), "{text}");
            assert!(e.message.contains("allowed"), "{e}");
        }
    }

    // As root (CI) the calls may succeed, elsewhere they are refused: either way the report
    // says which, and nothing panics. Runs on its own thread, whose settings end with it.
    #[test]
    fn applying_either_applies_or_warns() {
        std::thread::spawn(|| {
            let r = apply(&RealtimeConfig {
                priority: Some(1),
                lock_memory: false,
                cpu: Some(0),
            });
            let warned = r.warning.as_deref().unwrap_or("");
            for (setting, applied) in [("priority = 1", "SCHED_FIFO"), ("cpu = 0", "CPU 0")] {
                let done = r.applied.iter().any(|a| a.contains(applied));
                assert!(done != warned.contains(setting), "{r:?}");
            }
        })
        .join()
        .expect("thread");
    }

    // A thread named as a helper is lowered to HELPER_NICE; the caller and a thread of
    // another name keep theirs. (Other tests' threads of this process are not helpers.)
    #[test]
    fn helper_threads_are_lowered_and_the_caller_is_not() {
        let tid = || own_tid().expect("own TID");
        let park = |name: &str| {
            let (tx, rx) = std::sync::mpsc::channel();
            let (done_tx, done_rx) = std::sync::mpsc::channel::<()>();
            let h = std::thread::Builder::new()
                .name(name.into())
                .spawn(move || {
                    tx.send(tid()).expect("send");
                    let _ = done_rx.recv();
                })
                .expect("spawn");
            (rx.recv().expect("tid"), done_tx, h)
        };
        let (helper, stop_helper, h1) = park("vctl-test");
        let (other, stop_other, h2) = park("not-a-helper");
        let me = tid();
        let before = nice_of(me).expect("own nice");
        let r = lower_helpers();
        assert!(
            r.lowered
                .iter()
                .any(|t| t == &format!("vctl-test ({helper})")),
            "{r:?}"
        );
        assert_eq!(r.nice, (before + HELPER_NICE).min(19));
        assert_eq!(nice_of(helper), Some(r.nice));
        assert_eq!(nice_of(other), Some(before));
        assert_eq!(nice_of(me), Some(before));
        for (tx, h) in [(stop_helper, h1), (stop_other, h2)] {
            drop(tx);
            h.join().expect("thread");
        }
    }

    #[test]
    fn a_cpu_outside_the_set_is_a_warning() {
        std::thread::spawn(|| {
            let r = apply(&RealtimeConfig {
                cpu: Some(1023),
                ..RealtimeConfig::default()
            });
            let w = r.warning.expect("no CPU 1023 here");
            assert!(
                w.contains("cpu = 1023") && w.contains("may run on CPUs"),
                "{w}"
            );
            assert!(r.applied.is_empty());
        })
        .join()
        .expect("thread");
    }
}
