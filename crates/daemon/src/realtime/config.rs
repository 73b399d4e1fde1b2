//! `[realtime]` of the platform config: the tick thread's scheduling, memory locking and CPU.
//! The config reads the file once and hands this section here.

use plan::input::InputError;
use serde::Deserialize;
use std::path::Path;
use toml::Spanned;

/// Highest `SCHED_FIFO` priority Linux offers (`sched_get_priority_max(SCHED_FIFO)`).
pub const MAX_PRIORITY: u8 = 99;

/// `[realtime]` as written in the platform config (validated by [`parse`]).
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RealtimeSection {
    priority: Option<Spanned<i64>>,
    lock_memory: Option<Spanned<bool>>,
    cpu: Option<Spanned<i64>>,
}

/// The validated `[realtime]` table: what [`super::apply`] asks of the tick thread. The default is
/// all off (the normal scheduler, memory not locked, any CPU).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RealtimeConfig {
    /// `SCHED_FIFO` priority of the tick thread, 1-99 (None: the normal scheduler).
    pub priority: Option<u8>,
    /// Lock all of the process's memory, current and future, with the tick thread's stack
    /// pre-faulted.
    pub lock_memory: bool,
    /// The CPU (as numbered by Linux, 0-based) the tick thread is pinned to (None: any).
    pub cpu: Option<usize>,
}

impl RealtimeConfig {
    /// True when nothing is asked for.
    pub fn is_off(&self) -> bool {
        *self == RealtimeConfig::default()
    }
}

/// Validates `[realtime]` of the config `text` read from `path`: `priority` 1-99, `lock_memory`
/// a boolean, `cpu` 0..=1023 (the kernel's CPU set size); an error names the file, line,
/// column, key and the allowed range.
pub fn parse(
    raw: Option<&RealtimeSection>,
    path: &Path,
    text: &str,
) -> Result<RealtimeConfig, InputError> {
    let Some(raw) = raw else {
        return Ok(RealtimeConfig::default());
    };
    let err = |s: &Spanned<i64>, key: &str, allowed: String| {
        InputError::at(
            path,
            text,
            Some(s.span()),
            Some(key),
            format!("{} is out of range: allowed {allowed}", s.get_ref()),
        )
    };
    let priority = match &raw.priority {
        None => None,
        Some(p) => match u8::try_from(*p.get_ref()) {
            Ok(v) if (1..=MAX_PRIORITY).contains(&v) => Some(v),
            _ => {
                return Err(err(
                    p,
                    "realtime.priority",
                    format!(
                        "1 to {MAX_PRIORITY} (SCHED_FIFO; leave the key out for the normal scheduler)"
                    ),
                ));
            }
        },
    };
    let max_cpu = nix::sched::CpuSet::count() - 1;
    let cpu = match &raw.cpu {
        None => None,
        Some(c) => match usize::try_from(*c.get_ref()) {
            Ok(v) if v <= max_cpu => Some(v),
            _ => return Err(err(c, "realtime.cpu", format!("0 to {max_cpu}"))),
        },
    };
    Ok(RealtimeConfig {
        priority,
        lock_memory: raw.lock_memory.as_ref().is_some_and(|b| *b.get_ref()),
        cpu,
    })
}
