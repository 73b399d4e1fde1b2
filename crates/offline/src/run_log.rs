//! A run's MCAP log read back into rows per tick, events, link records and segments
//! ([`read_log`]): what `report` and its terminal-link section judge.

use format::Phase;
use format::{
    ATTACHMENT_PLAN, ControllerStatusMsg, Level, METADATA_RECOVERED, METADATA_RUN, Message,
    RecoveredMetadata, RunMetadata, Topic,
};
use mcap::records::Record;
use serde_json::Value;
use std::collections::{BTreeMap, HashMap};

/// One tick, joined across topics by log time. SI units (m, rad, s).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TickRow {
    /// Log time, ns (Unix).
    pub log_ns: u64,
    /// Lifecycle phase; None if the target message is missing.
    pub phase: Option<Phase>,
    /// Ship position: surge, sway, heave (m), roll, pitch, yaw (rad); None if not logged.
    pub ship: Option<[f64; 6]>,
    /// Axis targets, level, lift, swing, rotary.
    pub target: Option<[f64; 4]>,
    /// Axis commands.
    pub command: Option<[f64; 4]>,
    /// Whether a planner limit shaped each axis' command.
    pub limiting: [bool; 4],
    /// Axis feedback.
    pub feedback: Option<[f64; 4]>,
    /// Wake-up jitter, ns.
    pub wake_jitter_ns: Option<i64>,
    /// Compute time, ns.
    pub compute_ns: Option<u64>,
    /// Ticks skipped so far.
    pub missed_ticks: Option<u64>,
}

/// One `/events` message.
#[derive(Debug, Clone, PartialEq)]
pub struct Event {
    /// Log time, ns (Unix).
    pub log_ns: u64,
    /// Severity.
    pub level: Level,
    /// Text.
    pub message: String,
}

/// What a log holds.
#[derive(Debug, Clone, Default)]
pub struct RunLog {
    /// Ticks in log-time order.
    pub ticks: Vec<TickRow>,
    /// Events in order.
    pub events: Vec<Event>,
    /// Metadata records by name (`run`, `profile`, `platform`, and `recovered` in a log
    /// rebuilt by `platformd recover`).
    pub metadata: BTreeMap<String, BTreeMap<String, String>>,
    /// The plan attachment (`plan.json`), if present.
    pub plan: Option<Value>,
    /// None for a complete log; otherwise why it counts as truncated.
    pub truncated: Option<String>,
    /// Messages read.
    pub messages: u64,
    /// Messages on a known topic that did not decode as its message struct.
    pub undecoded: u64,
    /// `/terminal/link` records with their log time, ns (Unix), in log order.
    pub links: Vec<(u64, format::LinkStatus)>,
    /// `/campaign/segment` messages with their log time, ns (Unix), in log order.
    pub segments: Vec<(u64, format::CampaignSegmentMsg)>,
    /// `/platform/measured` samples (the motion sensor's, with a `[sensor]`), in log order.
    pub measured: Vec<format::MeasuredMsg>,
    /// Per controller ([`ControllerId::ALL`](format::axes::ControllerId::ALL) order), its logged status reports in order (a
    /// polled controller: GRBL; empty for the native driver).
    pub controller_status: [Vec<ControllerStatusMsg>; 2],
}

impl RunLog {
    /// The `run` metadata record, if present and readable.
    pub fn run_metadata(&self) -> Option<RunMetadata> {
        RunMetadata::from_map(self.metadata.get(METADATA_RUN)?).ok()
    }

    /// The `recovered` metadata record of a log rebuilt by `platformd recover`.
    pub fn recovered(&self) -> Option<RecoveredMetadata> {
        RecoveredMetadata::from_map(self.metadata.get(METADATA_RECOVERED)?).ok()
    }

    /// Tick rate from the `run` metadata, Hz.
    pub fn tick_hz(&self) -> Option<f64> {
        self.run_metadata().map(|m| m.tick_hz)
    }

    /// Start of the run (Unix ns) from the metadata, else the first tick's log time.
    pub fn start_ns(&self) -> u64 {
        self.run_metadata()
            .map(|m| m.start_unix_ns)
            .or_else(|| self.ticks.first().map(|t| t.log_ns))
            .unwrap_or(0)
    }
}

/// Reads a log from its bytes. Never fails on a damaged tail: reading stops at the first
/// unreadable record and the log is marked truncated. Messages that do not decode as their
/// topic's struct are counted ([`RunLog::undecoded`]) and skipped.
pub fn read_log(bytes: &[u8]) -> std::result::Result<RunLog, mcap::McapError> {
    let options = mcap::read::Options::IgnoreEndMagic.into();
    let reader = mcap::read::ChunkFlattener::new_with_options(bytes, options)?;
    let mut log = RunLog::default();
    let mut topics: HashMap<u16, Topic> = HashMap::new();
    let mut rows: BTreeMap<u64, TickRow> = BTreeMap::new();
    let mut data_end = false;
    let mut footer = false;
    for record in reader {
        let record = match record {
            Ok(r) => r,
            Err(e) => {
                log.truncated = Some(format!("the file stops in the middle of a record ({e})"));
                break;
            }
        };
        match record {
            Record::Channel(c) => {
                if let Some(t) = Topic::from_name(&c.topic) {
                    topics.insert(c.id, t);
                }
            }
            Record::Metadata(m) => {
                log.metadata.insert(m.name, m.metadata);
            }
            Record::Attachment { header, data, .. } if header.name == ATTACHMENT_PLAN => {
                log.plan = serde_json::from_slice(&data).ok();
            }
            Record::DataEnd(_) => data_end = true,
            Record::Footer(_) => footer = true,
            Record::Message { header, data } => {
                log.messages += 1;
                let Some(&topic) = topics.get(&header.channel_id) else {
                    continue;
                };
                let Ok(message) = Message::decode(topic, &data) else {
                    log.undecoded += 1;
                    continue;
                };
                add_message(&mut log, &mut rows, header.log_time, message);
            }
            _ => {}
        }
    }
    if log.truncated.is_none() && !(data_end && footer) {
        log.truncated = Some(if data_end {
            "the file has no footer (summary missing)".into()
        } else {
            "the file ends before its data-end record: the run was cut short (a killed daemon leaves NAME.mcap.partial; `platformd recover` rebuilds it)".into()
        });
    }
    // A tick is complete when its target, command and feedback all arrived (a cut may leave the
    // last one partial).
    log.ticks = rows.into_values().collect();
    Ok(log)
}

/// Files one decoded message logged at `t` (log time, ns): a tick's part into its row of `rows`,
/// anything else into `log`.
fn add_message(log: &mut RunLog, rows: &mut BTreeMap<u64, TickRow>, t: u64, message: Message) {
    let row = || TickRow {
        log_ns: t,
        ..TickRow::default()
    };
    match message {
        Message::ShipMotion(m) => {
            rows.entry(t).or_insert_with(row).ship = Some(m.position());
        }
        Message::PlatformTarget(m) => {
            let r = rows.entry(t).or_insert_with(row);
            r.target = Some(m.axes.0.map(|_, a| a.position).0);
            r.phase = Some(m.phase);
        }
        Message::PlatformCommand(m) => {
            let r = rows.entry(t).or_insert_with(row);
            r.command = Some(m.axes.0.map(|_, a| a.position).0);
            r.limiting = m.axes.0.map(|_, a| a.limiting).0;
        }
        Message::PlatformFeedback(m) => {
            rows.entry(t).or_insert_with(row).feedback = Some(m.axes.0.map(|_, a| a.position).0);
        }
        Message::Tick(m) => {
            let r = rows.entry(t).or_insert_with(row);
            r.wake_jitter_ns = Some(m.wake_jitter_ns);
            r.compute_ns = Some(m.compute_ns);
            r.missed_ticks = Some(m.missed_ticks);
        }
        Message::Event(e) => log.events.push(Event {
            log_ns: t,
            level: e.level,
            message: e.message,
        }),
        Message::TerminalLink(m) => log.links.push((t, m)),
        Message::CampaignSegment(m) => log.segments.push((t, m)),
        Message::PlatformMeasured(m) => log.measured.push(*m),
        Message::ControllerStatus(c, m) => {
            log.controller_status[c.index()].push(*m);
        }
        Message::TerminalMotion(_) | Message::Tf(_) | Message::Scene(_) => {}
    }
}
