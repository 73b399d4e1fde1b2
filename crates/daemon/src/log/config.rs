//! `[log]` of the platform config: where the logs go and how many ticks the tick-to-logger
//! queue holds. The config reads the file once and hands this section here.

use plan::input::{InputError, int_in_or};
use serde::Deserialize;
use std::path::{Path, PathBuf};
use toml::Spanned;

/// `[log]` as written in the platform config.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LogSection {
    dir: Option<String>,
    queue_ticks: Option<Spanned<i64>>,
}

impl LogSection {
    /// The log directory (None: `$STATE_DIRECTORY`, else `./logs`) and the queue's capacity,
    /// ticks (16 ..= 1,000,000; `default` when not given).
    pub fn resolve(
        &self,
        path: &Path,
        text: &str,
        default: usize,
    ) -> Result<(Option<PathBuf>, usize), InputError> {
        let queue_ticks = int_in_or(self.queue_ticks.as_ref(), default as u32, 16, 1_000_000)
            .map_err(|(s, m)| InputError::at(path, text, Some(s), Some("log.queue_ticks"), m))?;
        Ok((self.dir.as_ref().map(PathBuf::from), queue_ticks as usize))
    }
}
