//! The log's metadata records: the run's ([`RunMetadata`]) and a recovered log's.

use crate::names::{METADATA_RECOVERED, METADATA_RUN};
use std::collections::BTreeMap;

// Metadata.

/// The [`METADATA_RUN`] record: who wrote the log and how the run was set up.
#[derive(Debug, Clone, PartialEq)]
pub struct RunMetadata {
    /// platformd version.
    pub version: String,
    /// Profile name.
    pub profile_name: String,
    /// The model's seed.
    pub seed: u64,
    /// Start of the run, Unix time, ns (every log time is this plus the tick's time).
    pub start_unix_ns: u64,
    /// Tick rate, Hz.
    pub tick_hz: f64,
    /// `hardware`, `simulate` or `simulate-fast`.
    pub mode: String,
}

/// A metadata record that does not read as its struct.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("metadata `{record}`: key `{key}` {problem}")]
pub struct MetadataError {
    /// The record's name.
    pub record: &'static str,
    /// The key.
    pub key: &'static str,
    /// What is wrong (missing, or the value that does not parse).
    pub problem: String,
}

fn get<'a>(
    map: &'a BTreeMap<String, String>,
    record: &'static str,
    key: &'static str,
) -> Result<&'a str, MetadataError> {
    map.get(key).map(String::as_str).ok_or(MetadataError {
        record,
        key,
        problem: "is missing".into(),
    })
}

fn parse<T: std::str::FromStr>(
    map: &BTreeMap<String, String>,
    record: &'static str,
    key: &'static str,
) -> Result<T, MetadataError> {
    let v = get(map, record, key)?;
    v.parse().map_err(|_| MetadataError {
        record,
        key,
        problem: format!("`{v}` does not parse"),
    })
}

impl RunMetadata {
    /// The record's key/value pairs.
    pub fn to_map(&self) -> BTreeMap<String, String> {
        [
            ("version", self.version.clone()),
            ("profile_name", self.profile_name.clone()),
            ("seed", self.seed.to_string()),
            ("start_unix_ns", self.start_unix_ns.to_string()),
            ("tick_hz", self.tick_hz.to_string()),
            ("mode", self.mode.clone()),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_owned(), v))
        .collect()
    }

    /// Reads the record's key/value pairs.
    pub fn from_map(map: &BTreeMap<String, String>) -> Result<RunMetadata, MetadataError> {
        let r = METADATA_RUN;
        Ok(RunMetadata {
            version: get(map, r, "version")?.to_owned(),
            profile_name: get(map, r, "profile_name")?.to_owned(),
            seed: parse(map, r, "seed")?,
            start_unix_ns: parse(map, r, "start_unix_ns")?,
            tick_hz: parse(map, r, "tick_hz")?,
            mode: get(map, r, "mode")?.to_owned(),
        })
    }
}

/// The [`METADATA_RECOVERED`] record `platformd recover` adds to the log it rebuilds.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RecoveredMetadata {
    /// The `.partial` file it was rebuilt from (its file name).
    pub source: String,
    /// Bytes of the source after its last complete record, dropped.
    pub dropped_bytes: u64,
    /// Why reading stopped before the end of the source, if it did.
    pub stopped: String,
}

impl RecoveredMetadata {
    /// The record's key/value pairs.
    pub fn to_map(&self) -> BTreeMap<String, String> {
        [
            ("source", self.source.clone()),
            ("dropped_bytes", self.dropped_bytes.to_string()),
            ("stopped", self.stopped.clone()),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_owned(), v))
        .collect()
    }

    /// Reads the record's key/value pairs.
    pub fn from_map(map: &BTreeMap<String, String>) -> Result<RecoveredMetadata, MetadataError> {
        let r = METADATA_RECOVERED;
        Ok(RecoveredMetadata {
            source: get(map, r, "source")?.to_owned(),
            dropped_bytes: parse(map, r, "dropped_bytes")?,
            stopped: get(map, r, "stopped")?.to_owned(),
        })
    }
}

/// How a run met its controllers and its clock: the `run` metadata's `mode`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RunMode {
    /// Virtual controllers on simulated time (`--simulate --fast`).
    SimulateFast,
    /// Virtual controllers in real time (`--simulate`).
    Simulate,
    /// The configured controllers, in real time.
    Hardware,
}

impl RunMode {
    /// Its name in the log (`simulate-fast`, `simulate`, `hardware`).
    pub fn name(self) -> &'static str {
        match self {
            RunMode::SimulateFast => "simulate-fast",
            RunMode::Simulate => "simulate",
            RunMode::Hardware => "hardware",
        }
    }

    /// The mode of a run with or without virtual controllers (`simulate`) and simulated time
    /// (`fast`, which needs `simulate`).
    pub fn of(simulate: bool, fast: bool) -> RunMode {
        match (simulate, fast) {
            (true, true) => RunMode::SimulateFast,
            (true, false) => RunMode::Simulate,
            _ => RunMode::Hardware,
        }
    }
}
