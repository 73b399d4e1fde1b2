//! The MCAP log's format, defined once: every topic name, message struct, JSON Schema, metadata
//! record and attachment name of a run's log. The writer ([`crate::log`]), `platformd report`
//! (the `offline` crate) and the tests all go through this module; nothing else names a topic,
//! spells a field or writes schema text.
//!
//! # Overview
//!
//! A [`Topic`] names its channel, its schema name and its JSON Schema ([`Topic::schema`]).
//! Each topic has one message struct (Serialize + Deserialize), listed in the table; a tick's
//! [`TickRecord`] turns into them with [`TickRecord::ship_motion`] and its siblings, and a
//! reader turns a message's bytes back into a [`Message`] with [`Message::decode`].
//!
//! | topic | schema | struct | content |
//! |---|---|---|---|
//! | `/ship/motion` | `platformd.ShipMotion` | [`ShipMotionMsg`] | 6-DOF ship position and velocity (eq. 17), body frame, SI |
//! | `/terminal/motion` | `platformd.TerminalMotion` | [`TerminalMotionMsg`] | 6-DOF terminal position and velocity (eqs. 18-22), link frame |
//! | `/platform/target` | `platformd.PlatformTarget` | [`PlatformTargetMsg`] | per axis target position and velocity (SI), ramp factor, phase |
//! | `/platform/command` | `platformd.PlatformCommand` | [`PlatformCommandMsg`] | per axis microsteps, position (SI), step rate, limiting flag |
//! | `/platform/feedback` | `platformd.PlatformFeedback` | [`PlatformFeedbackMsg`] | per axis reported microsteps and position (SI), status |
//! | `/tick` | `platformd.Tick` | [`TickMsg`] | deadline, wake-up jitter, compute time, missed ticks |
//! | `/events` | `foxglove.Log` | [`EventMsg`] | events and the run summary |
//! | `/tf` | `foxglove.FrameTransform` | [`FrameTransformMsg`] | `world` -> `ship` and `lab` -> `platform`, two per tick |
//! | `/platform/scene` | `foxglove.SceneUpdate` | [`SceneUpdateMsg`] | the platform as a 3D model posed from the feedback ([`crate::scene`]), one per tick |
//! | `/terminal/link` | `platformd.TerminalLink` | [`TerminalLinkMsg`] | the terminal's link status as it arrived (only with a `[terminal]`) |
//! | `/campaign/segment` | `platformd.CampaignSegment` | [`CampaignSegmentMsg`] | a campaign segment's start or end (only in a campaign) |
//! | `/controller/a/status`, `/controller/b/status` | `platformd.ControllerStatus` | [`ControllerStatusMsg`] | each status report of a polled controller (GRBL): state, buffers, positions, lag, following error in mm or deg |
//!
//! [`Topic::ALL`] are the topics every run writes; [`Topic::OPTIONAL`] the two a run writes
//! only with a terminal or a campaign (`docs/terminal.md`); [`Topic::CONTROLLER_STATUS`] the
//! two a run writes for a controller whose driver polls its status (GRBL, `docs/controllers.md`),
//! their channels added with the first report.
//!
//! Messages are JSON (`json` message encoding) described by JSON Schema draft 2020-12
//! (`jsonschema` schema encoding). Every schema lists all its fields as `required` and sets
//! `additionalProperties: false` on every object: a message holds exactly the fields its schema
//! names. The two Foxglove schemas follow the official ones (github.com/foxglove/foxglove-sdk,
//! `schemas/jsonschema/Log.json` and `FrameTransform.json`): the same titles, types, required
//! fields, `foxglove.LogLevel` as the constants 0 (unknown) to 5 (fatal), and time stamps with
//! `nsec` bounded to 0..=999 999 999. The official `Log` schema's optional `message_id` and
//! `lineage` are never written, so they are left out. The `foxglove.SceneUpdate` schema is the
//! official `schemas/jsonschema/SceneUpdate.json` as shipped in `src/schemas/` (foxglove-sdk
//! commit 9ed45b16), tightened the same way: every property required, no other allowed, its
//! `$comment` dropped ([`scene_update_schema`]).
//!
//! [`encode_tick`] is the one list of the messages a tick writes, for the log and the live view
//! alike.
//!
//! Per-axis messages are objects keyed by [`AxisId::name`] (`level`, `lift`, `swing`,
//! `rotary`); positions are m for linear axes and rad for angular ones, velocities m/s or rad/s.
//!
//! **Renamed field.** The command's step rate is `step_rate_usteps_per_s` (microsteps per
//! second), as in [`AxisRecord`]. Logs written before this module spelled it
//! `step_rate_usteps_s`; [`AxisCommandMsg`] still reads that spelling.
//!
//! Metadata records: [`METADATA_RUN`] ([`RunMetadata`]), [`METADATA_PROFILE`] and
//! [`METADATA_PLATFORM`] (the file texts under [`METADATA_TEXT_KEY`]), and
//! [`METADATA_RECOVERED`] in a log rebuilt by `platformd recover`. The attachment
//! [`ATTACHMENT_PLAN`] holds the plan as JSON.

use crate::axes::{AxisId, ControllerId, PerAxis};
use crate::lifecycle::Phase;
use crate::terminal::{LinkState, LinkStatus};
use serde::de::{self, MapAccess, Visitor};
use serde::ser::SerializeMap;
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use serde_json::{Value, json};
use std::collections::BTreeMap;
use std::fmt;
use stepper::driver::ControllerReport;
use wave::{DOF_COUNT, ShipMotion};

/// Message encoding of every channel.
pub const MESSAGE_ENCODING: &str = "json";
/// Schema encoding of every schema.
pub const SCHEMA_ENCODING: &str = "jsonschema";
/// The `profile` of the MCAP header (none: plain JSON channels).
pub const MCAP_PROFILE: &str = "";

/// Metadata record with the run's identity ([`RunMetadata`]).
pub const METADATA_RUN: &str = "run";
/// Metadata record with the profile text, verbatim, under [`METADATA_TEXT_KEY`].
pub const METADATA_PROFILE: &str = "profile";
/// Metadata record with the platform config text (empty: built in), under [`METADATA_TEXT_KEY`].
pub const METADATA_PLATFORM: &str = "platform";
/// The key of the file text in [`METADATA_PROFILE`] and [`METADATA_PLATFORM`].
pub const METADATA_TEXT_KEY: &str = "text";
/// Metadata record that `platformd recover` adds ([`RecoveredMetadata`]).
pub const METADATA_RECOVERED: &str = "recovered";
/// Attachment holding the plan (all components and scale factors) as JSON.
pub const ATTACHMENT_PLAN: &str = "plan.json";
/// Media type of [`ATTACHMENT_PLAN`].
pub const ATTACHMENT_PLAN_MEDIA_TYPE: &str = "application/json";
/// `name` of every event the daemon writes (`foxglove.Log` process name).
pub const EVENT_SOURCE: &str = "platformd";

/// Parent frame of the ship's transform (the sea at rest).
pub const FRAME_WORLD: &str = "world";
/// The ship's body frame (x bow, y port, z up).
pub const FRAME_SHIP: &str = "ship";
/// Parent frame of the platform's transform (the lab).
pub const FRAME_LAB: &str = "lab";
/// The platform's moving frame.
pub const FRAME_PLATFORM: &str = "platform";

/// A topic of the log.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Topic {
    /// `/ship/motion`: [`ShipMotionMsg`].
    ShipMotion,
    /// `/terminal/motion`: [`TerminalMotionMsg`].
    TerminalMotion,
    /// `/platform/target`: [`PlatformTargetMsg`].
    PlatformTarget,
    /// `/platform/command`: [`PlatformCommandMsg`].
    PlatformCommand,
    /// `/platform/feedback`: [`PlatformFeedbackMsg`].
    PlatformFeedback,
    /// `/tick`: [`TickMsg`].
    Tick,
    /// `/events`: [`EventMsg`] (`foxglove.Log`).
    Events,
    /// `/tf`: [`FrameTransformMsg`] (`foxglove.FrameTransform`).
    Tf,
    /// `/platform/scene`: [`SceneUpdateMsg`] (`foxglove.SceneUpdate`). (Before the optional
    /// topics: the log indexes its channels by `Topic as usize` over [`Topic::ALL`].)
    Scene,
    /// `/terminal/link`: [`TerminalLinkMsg`] (only with a `[terminal]`).
    TerminalLink,
    /// `/campaign/segment`: [`CampaignSegmentMsg`] (only in a campaign).
    CampaignSegment,
    /// `/controller/a/status`: [`ControllerStatusMsg`] (only for a polled controller).
    ControllerAStatus,
    /// `/controller/b/status`: [`ControllerStatusMsg`] (only for a polled controller).
    ControllerBStatus,
}

impl Topic {
    /// Every topic every run writes, in channel order.
    pub const ALL: [Topic; 9] = [
        Topic::ShipMotion,
        Topic::TerminalMotion,
        Topic::PlatformTarget,
        Topic::PlatformCommand,
        Topic::PlatformFeedback,
        Topic::Tick,
        Topic::Events,
        Topic::Tf,
        Topic::Scene,
    ];

    /// The topics a run writes only when it has them: the terminal's link status (a
    /// `[terminal]` in the config) and the segments of a campaign. Their channels follow
    /// [`Topic::ALL`]'s.
    pub const OPTIONAL: [Topic; 2] = [Topic::TerminalLink, Topic::CampaignSegment];

    /// The status reports of a controller whose driver polls it (GRBL), per controller; their
    /// channels are added with the first report.
    pub const CONTROLLER_STATUS: [Topic; 2] = [Topic::ControllerAStatus, Topic::ControllerBStatus];

    /// The status topic of controller `c`.
    pub fn controller_status(c: ControllerId) -> Topic {
        Topic::CONTROLLER_STATUS[c.index()]
    }

    /// The channel's topic name.
    pub fn name(self) -> &'static str {
        match self {
            Topic::ShipMotion => "/ship/motion",
            Topic::TerminalMotion => "/terminal/motion",
            Topic::PlatformTarget => "/platform/target",
            Topic::PlatformCommand => "/platform/command",
            Topic::PlatformFeedback => "/platform/feedback",
            Topic::Tick => "/tick",
            Topic::Events => "/events",
            Topic::Tf => "/tf",
            Topic::TerminalLink => "/terminal/link",
            Topic::CampaignSegment => "/campaign/segment",
            Topic::ControllerAStatus => "/controller/a/status",
            Topic::ControllerBStatus => "/controller/b/status",
            Topic::Scene => "/platform/scene",
        }
    }

    /// The topic with that name.
    pub fn from_name(name: &str) -> Option<Topic> {
        Topic::ALL
            .into_iter()
            .chain(Topic::OPTIONAL)
            .chain(Topic::CONTROLLER_STATUS)
            .find(|t| t.name() == name)
    }

    /// The name of its schema record.
    pub fn schema_name(self) -> &'static str {
        match self {
            Topic::ShipMotion => "platformd.ShipMotion",
            Topic::TerminalMotion => "platformd.TerminalMotion",
            Topic::PlatformTarget => "platformd.PlatformTarget",
            Topic::PlatformCommand => "platformd.PlatformCommand",
            Topic::PlatformFeedback => "platformd.PlatformFeedback",
            Topic::Tick => "platformd.Tick",
            Topic::Events => "foxglove.Log",
            Topic::Tf => "foxglove.FrameTransform",
            Topic::TerminalLink => "platformd.TerminalLink",
            Topic::CampaignSegment => "platformd.CampaignSegment",
            Topic::ControllerAStatus | Topic::ControllerBStatus => "platformd.ControllerStatus",
            Topic::Scene => "foxglove.SceneUpdate",
        }
    }

    /// Its JSON Schema (draft 2020-12): every field required, no other field allowed.
    pub fn schema(self) -> Value {
        match self {
            Topic::ShipMotion => ship_motion_schema(),
            Topic::TerminalMotion => terminal_motion_schema(),
            Topic::PlatformTarget => platform_schema(
                self,
                "Axis targets after the ramp (SI), the ramp factor and the lifecycle phase",
                "target",
                &[
                    (
                        "position",
                        num("target position, m (level, lift) or rad (swing, rotary)"),
                    ),
                    ("velocity", num("target velocity, m/s or rad/s")),
                ],
                vec![
                    ("ramp", bounded_num("ramp factor", 0.0, 1.0)),
                    (
                        "phase",
                        json!({"type": "string", "enum": PHASES.map(phase_name), "description": "lifecycle phase"}),
                    ),
                ],
            ),
            Topic::PlatformCommand => platform_schema(
                self,
                "Axis commands the planner sent",
                "command",
                &[
                    ("usteps", int("commanded absolute position, microsteps")),
                    ("position", num("commanded position, m or rad")),
                    (
                        "step_rate_usteps_per_s",
                        uint(
                            "commanded step rate, microsteps/s",
                            Some(u64::from(u32::MAX)),
                        ),
                    ),
                    (
                        "limiting",
                        json!({"type": "integer", "enum": [0, 1], "description": "1: a planner limit (travel, speed or acceleration) shaped the command"}),
                    ),
                ],
                Vec::new(),
            ),
            Topic::PlatformFeedback => platform_schema(
                self,
                "Positions the controllers reported with their acks",
                "feedback",
                &[
                    ("usteps", int("reported position, microsteps")),
                    ("position", num("reported position, m or rad")),
                    (
                        "status",
                        uint("status flags (docs/protocol.md)", Some(u64::from(u8::MAX))),
                    ),
                ],
                Vec::new(),
            ),
            Topic::Tick => schema_root(
                self.schema_name(),
                "Tick timing",
                vec![
                    ("tick", uint("tick number since the start of the run", None)),
                    (
                        "deadline_ns",
                        uint("scheduled time of the tick since the start, ns", None),
                    ),
                    ("wake_jitter_ns", int("wake-up time minus deadline, ns")),
                    (
                        "compute_ns",
                        uint("time from wake-up to the end of the tick's work, ns", None),
                    ),
                    ("missed_ticks", uint("ticks skipped so far", None)),
                    (
                        "skipped_before",
                        uint("ticks skipped just before this one", None),
                    ),
                ],
            ),
            Topic::Events => foxglove_log_schema(),
            Topic::Tf => foxglove_frame_transform_schema(),
            Topic::Scene => scene_update_schema(),
            Topic::TerminalLink => schema_root(
                self.schema_name(),
                "The terminal's link status, one record per status line as it arrived, or unknown at the start and after a silence past the bound",
                vec![
                    (
                        "state",
                        json!({"type": "string", "enum": LinkState::ALL.map(LinkState::name), "description": "up or down as the terminal said; unknown: no word from it"}),
                    ),
                    (
                        "arrival_unix_ns",
                        uint(
                            "when the line arrived (unknown: when the silence passed the bound), Unix time, ns",
                            None,
                        ),
                    ),
                    (
                        "terminal_t_s",
                        nullable_num("the terminal's own time stamp, s (null: not given)"),
                    ),
                    (
                        "rssi_dbm",
                        nullable_num("received power, dBm (null: not given)"),
                    ),
                    (
                        "ber",
                        json!({"type": ["number", "null"], "minimum": 0, "maximum": 1, "description": "bit error ratio (null: not given)"}),
                    ),
                    (
                        "pointing_error_urad",
                        json!({"type": ["number", "null"], "minimum": 0, "description": "pointing error, microradians (null: not given)"}),
                    ),
                ],
            ),
            Topic::CampaignSegment => schema_root(
                self.schema_name(),
                "A campaign segment starts or ends",
                vec![
                    ("campaign", string("the campaign's name")),
                    (
                        "number",
                        json!({"type": "integer", "minimum": 1, "description": "the segment's number in the campaign, from 1"}),
                    ),
                    ("label", string("the segment's label")),
                    (
                        "event",
                        json!({"type": "string", "enum": SEGMENT_EVENTS, "description": "start or end"}),
                    ),
                    (
                        "sea_t_s",
                        num("campaign time of the event, s (sea time, 0 when the ramp-in starts)"),
                    ),
                    ("duration_s", num("the segment's length, s")),
                    ("profile", string("the segment's profile name")),
                ],
            ),
            Topic::ControllerAStatus | Topic::ControllerBStatus => controller_status_schema(),
        }
    }

    /// [`Topic::schema`] as the bytes of its schema record.
    pub fn schema_bytes(self) -> Vec<u8> {
        self.schema().to_string().into_bytes()
    }
}

impl fmt::Display for Topic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

// ---------------------------------------------------------------------------------------------
// Schema text.

const DRAFT: &str = "https://json-schema.org/draft/2020-12/schema";

fn num(description: &str) -> Value {
    json!({"type": "number", "description": description})
}

fn bounded_num(description: &str, min: f64, max: f64) -> Value {
    json!({"type": "number", "minimum": min, "maximum": max, "description": description})
}

fn int(description: &str) -> Value {
    json!({"type": "integer", "description": description})
}

fn uint(description: &str, max: Option<u64>) -> Value {
    let mut v = json!({"type": "integer", "minimum": 0, "description": description});
    if let (Some(max), Value::Object(m)) = (max, &mut v) {
        m.insert("maximum".into(), max.into());
    }
    v
}

fn nullable_num(description: &str) -> Value {
    json!({"type": ["number", "null"], "description": description})
}

fn string(description: &str) -> Value {
    json!({"type": "string", "description": description})
}

/// An object whose every property is required and which allows no other.
fn object(properties: Vec<(&str, Value)>) -> serde_json::Map<String, Value> {
    let required: Vec<Value> = properties.iter().map(|(k, _)| (*k).into()).collect();
    let props: serde_json::Map<String, Value> = properties
        .into_iter()
        .map(|(k, v)| (k.to_owned(), v))
        .collect();
    let mut m = serde_json::Map::new();
    m.insert("type".into(), "object".into());
    m.insert("properties".into(), Value::Object(props));
    m.insert("required".into(), Value::Array(required));
    m.insert("additionalProperties".into(), false.into());
    m
}

fn with(mut m: serde_json::Map<String, Value>, extra: &[(&str, &str)]) -> Value {
    for (k, v) in extra {
        m.insert((*k).to_owned(), (*v).into());
    }
    Value::Object(m)
}

fn schema_root(title: &str, description: &str, properties: Vec<(&str, Value)>) -> Value {
    with(
        object(properties),
        &[
            ("$schema", DRAFT),
            ("title", title),
            ("description", description),
        ],
    )
}

fn ship_motion_schema() -> Value {
    schema_root(
        Topic::ShipMotion.schema_name(),
        "Ship 6-DOF motion (unramped model, eq. 17), body frame (x bow, y port, z up), SI",
        vec![
            ("surge_m", num("surge displacement, m")),
            ("sway_m", num("sway displacement, m")),
            ("heave_m", num("heave displacement, m")),
            ("roll_rad", num("roll angle, rad")),
            ("pitch_rad", num("pitch angle, rad")),
            ("yaw_rad", num("yaw angle, rad")),
            ("surge_m_s", num("surge velocity, m/s")),
            ("sway_m_s", num("sway velocity, m/s")),
            ("heave_m_s", num("heave velocity, m/s")),
            ("roll_rad_s", num("roll rate, rad/s")),
            ("pitch_rad_s", num("pitch rate, rad/s")),
            ("yaw_rad_s", num("yaw rate, rad/s")),
            ("sea_t_s", num("sea time, s (0 when the ramp-in starts)")),
        ],
    )
}

fn nullable_uint(description: &str) -> Value {
    json!({"type": ["integer", "null"], "minimum": 0, "description": description})
}

fn controller_status_schema() -> Value {
    let axis = with(
        object(vec![
            (
                "axis",
                json!({"type": "string", "enum": AxisId::ALL.map(AxisId::name), "description": "the platform axis in this slot"}),
            ),
            (
                "unit",
                json!({"type": "string", "enum": ["mm", "deg"], "description": "unit of the positions: mm (linear axis) or deg (angular axis, GRBL's \"mm\")"}),
            ),
            (
                "machine_position",
                num("GRBL machine position (MPos), mm or deg"),
            ),
            (
                "position",
                num("platform position: machine position minus the work offset (G92), mm or deg"),
            ),
            (
                "following_error",
                nullable_num(
                    "target at the report's time minus position, mm or deg (null: not streaming)",
                ),
            ),
        ]),
        &[("description", "one axis of the controller, in slot order")],
    );
    schema_root(
        "platformd.ControllerStatus",
        "One status report of a polled controller (GRBL `?`) with the lag and following error the driver derived from it",
        vec![
            ("driver", string("the controller's driver (grbl)")),
            (
                "report",
                json!({"type": "integer", "minimum": 1, "description": "reports parsed on this link so far, this one included (a gap: a report superseded within one tick)"}),
            ),
            (
                "t_s",
                num(
                    "clock time the report describes (when its poll was sent), s, on the time base of /tick's deadline_ns",
                ),
            ),
            (
                "state",
                string("the controller's state as it names it (Idle, Run, Jog, Hold, Alarm, ...)"),
            ),
            (
                "planner_blocks_free",
                nullable_uint("free planner blocks (GRBL Bf, of 15; null: not reported)"),
            ),
            (
                "rx_bytes_free",
                nullable_uint(
                    "free bytes of the receive buffer (GRBL Bf, of 128; null: not reported)",
                ),
            ),
            (
                "in_flight_bytes",
                uint("bytes sent and not yet answered (character counting)", None),
            ),
            (
                "feed_per_min",
                nullable_num("the controller's feed, mm/min or deg/min (null: not reported)"),
            ),
            (
                "lag_s",
                nullable_num("smoothed lag estimate after this report, s (null: not yet measured)"),
            ),
            (
                "lag_raw_s",
                nullable_num(
                    "this report's own lag, s (null: the stream moved too little to tell)",
                ),
            ),
            (
                "feed_scale",
                num("feed scale of the lag controller after this report (1: as planned)"),
            ),
            (
                "reports_unparsed",
                uint(
                    "status reports on this link that did not parse, so far",
                    None,
                ),
            ),
            (
                "errors",
                uint(
                    "error:N answers on this link so far, but for the error:8 of dry restarts",
                    None,
                ),
            ),
            (
                "segments_skipped",
                uint(
                    "segments left out so far because the receive buffer was full",
                    None,
                ),
            ),
            (
                "dry_restarts",
                uint(
                    "times so far GRBL ran its queued jog as a cycle after its planner ran dry \
                     (error:8 to the next segment) and the stream was held until it was idle",
                    None,
                ),
            ),
            (
                "axes",
                json!({"type": "array", "items": axis, "minItems": 2, "maxItems": 2, "description": "the controller's two axes in slot order"}),
            ),
        ],
    )
}

fn six(description: &str) -> Value {
    json!({"type": "array", "items": {"type": "number"}, "minItems": DOF_COUNT, "maxItems": DOF_COUNT, "description": description})
}

fn terminal_motion_schema() -> Value {
    schema_root(
        Topic::TerminalMotion.schema_name(),
        "Terminal 6-DOF motion L (eqs. 18-22), link frame",
        vec![
            (
                "position",
                six("x_l_m, y_l_m, z_l_m, theta_x_rad, theta_y_rad, theta_z_rad (link frame)"),
            ),
            ("velocity", six("d/dt of position (m/s, rad/s)")),
        ],
    )
}

/// A per-axis message: one object per [`AxisId`] with `fields`, then `extra` top-level fields.
fn platform_schema(
    topic: Topic,
    description: &str,
    what: &str,
    fields: &[(&str, Value)],
    extra: Vec<(&str, Value)>,
) -> Value {
    let mut props: Vec<(&str, Value)> = AxisId::ALL
        .iter()
        .map(|a| {
            let axis = with(
                object(fields.to_vec()),
                &[("description", &format!("{} axis {what}", a.name()) as &str)],
            );
            (a.name(), axis)
        })
        .collect();
    props.extend(extra);
    schema_root(topic.schema_name(), description, props)
}

/// `time` of the Foxglove schemas: seconds and nanoseconds since the Unix epoch.
fn foxglove_time(description: &str) -> Value {
    with(
        object(vec![
            ("sec", json!({"type": "integer", "minimum": 0})),
            (
                "nsec",
                json!({"type": "integer", "minimum": 0, "maximum": 999_999_999}),
            ),
        ]),
        &[("title", "time"), ("description", description)],
    )
}

fn foxglove_log_schema() -> Value {
    let levels: Vec<Value> = Level::ALL
        .iter()
        .map(|l| json!({"title": l.foxglove_name(), "const": *l as u8, "description": l.description()}))
        .collect();
    with(
        object(vec![
            ("timestamp", foxglove_time("Timestamp of log message")),
            (
                "level",
                json!({"title": "foxglove.LogLevel", "description": "Log level", "oneOf": levels}),
            ),
            ("message", string("Log message")),
            ("name", string("Process or node name")),
            ("file", string("Filename")),
            (
                "line",
                json!({"type": "integer", "minimum": 0, "description": "Line number in the file"}),
            ),
        ]),
        &[
            ("title", Topic::Events.schema_name()),
            ("description", "A log message"),
        ],
    )
}

fn foxglove_frame_transform_schema() -> Value {
    fn coord(axis: &'static str, what: &str) -> (&'static str, Value) {
        (axis, json!({"type": "number", "description": what}))
    }
    let vector3 = with(
        object(vec![
            coord("x", "x coordinate length"),
            coord("y", "y coordinate length"),
            coord("z", "z coordinate length"),
        ]),
        &[
            ("title", "foxglove.Vector3"),
            (
                "description",
                "Translation component of the transform, representing the position of the child frame's origin in the parent frame.",
            ),
        ],
    );
    let quaternion = with(
        object(vec![
            coord("x", "x value"),
            coord("y", "y value"),
            coord("z", "z value"),
            coord("w", "w value"),
        ]),
        &[
            ("title", "foxglove.Quaternion"),
            (
                "description",
                "Rotation component of the transform, representing the orientation of the child frame in the parent frame",
            ),
        ],
    );
    with(
        object(vec![
            ("timestamp", foxglove_time("Timestamp of transform")),
            ("parent_frame_id", string("Name of the parent frame")),
            ("child_frame_id", string("Name of the child frame")),
            ("translation", vector3),
            ("rotation", quaternion),
        ]),
        &[
            ("title", Topic::Tf.schema_name()),
            (
                "description",
                "A transform between two reference frames in 3D space",
            ),
        ],
    )
}

/// The official `foxglove.SceneUpdate` JSON Schema (foxglove-sdk, schemas/jsonschema).
const SCENE_UPDATE_OFFICIAL: &str = include_str!("schemas/foxglove.SceneUpdate.json");

/// `foxglove.SceneUpdate`: the official schema with every object's properties required and no
/// others allowed (as this log's other schemas), and without its `$comment`.
pub fn scene_update_schema() -> Value {
    fn tighten(v: &mut Value) {
        match v {
            Value::Object(m) => {
                m.remove("$comment");
                if m.get("type") == Some(&Value::from("object")) {
                    let names: Vec<Value> = m
                        .get("properties")
                        .and_then(Value::as_object)
                        .map(|p| p.keys().cloned().map(Value::from).collect())
                        .unwrap_or_default();
                    m.insert("required".into(), Value::Array(names));
                    m.insert("additionalProperties".into(), false.into());
                }
                for (k, c) in m.iter_mut() {
                    if k != "required" {
                        tighten(c);
                    }
                }
            }
            Value::Array(a) => a.iter_mut().for_each(tighten),
            _ => {}
        }
    }
    // The text is compiled in and checked by this module's tests: it always parses.
    let mut v: Value = serde_json::from_str(SCENE_UPDATE_OFFICIAL).unwrap_or_default();
    tighten(&mut v);
    v
}

// ---------------------------------------------------------------------------------------------
// Phases.

/// Every lifecycle phase, in lifecycle order; the log's `phase` is one of their names.
pub const PHASES: [Phase; 6] = [
    Phase::Homing,
    Phase::MoveToStart,
    Phase::RampIn,
    Phase::Run,
    Phase::RampOut,
    Phase::Park,
];

/// The log's name of a phase (`homing`, `move_to_start`, `ramp_in`, `run`, `ramp_out`, `park`).
pub fn phase_name(phase: Phase) -> &'static str {
    // Exhaustive on purpose: a new phase does not compile until it has a name here (and a place
    // in PHASES).
    match phase {
        Phase::Homing => "homing",
        Phase::MoveToStart => "move_to_start",
        Phase::RampIn => "ramp_in",
        Phase::Run => "run",
        Phase::RampOut => "ramp_out",
        Phase::Park => "park",
    }
}

/// The phase with that log name.
pub fn phase_from_name(name: &str) -> Option<Phase> {
    PHASES.into_iter().find(|p| phase_name(*p) == name)
}

mod phase_serde {
    use super::{Phase, phase_from_name, phase_name};
    use serde::{Deserialize, Deserializer, Serializer, de};

    pub fn serialize<S: Serializer>(p: &Phase, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(phase_name(*p))
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Phase, D::Error> {
        let name = std::borrow::Cow::<'de, str>::deserialize(d)?;
        phase_from_name(&name).ok_or_else(|| de::Error::custom(format!("unknown phase `{name}`")))
    }
}

/// A bool written as the integer 0 or 1 (as logs always did); reads 0/1 or true/false.
mod flag01 {
    use serde::{Deserializer, Serializer, de};

    pub fn serialize<S: Serializer>(b: &bool, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_u8(u8::from(*b))
    }

    struct V;
    impl de::Visitor<'_> for V {
        type Value = bool;
        fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            f.write_str("0, 1, true or false")
        }
        fn visit_bool<E: de::Error>(self, v: bool) -> Result<bool, E> {
            Ok(v)
        }
        fn visit_u64<E: de::Error>(self, v: u64) -> Result<bool, E> {
            match v {
                0 => Ok(false),
                1 => Ok(true),
                _ => Err(E::custom(format!("limiting flag {v}: expected 0 or 1"))),
            }
        }
        fn visit_i64<E: de::Error>(self, v: i64) -> Result<bool, E> {
            self.visit_u64(u64::try_from(v).map_err(|_| E::custom("negative limiting flag"))?)
        }
        fn visit_f64<E: de::Error>(self, v: f64) -> Result<bool, E> {
            Ok(v != 0.0)
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<bool, D::Error> {
        d.deserialize_any(V)
    }
}

// ---------------------------------------------------------------------------------------------
// Records and messages.

/// One axis in one tick: target, command and feedback.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AxisRecord {
    /// Target position, m or rad.
    pub target_position: f64,
    /// Target velocity, m/s or rad/s.
    pub target_velocity: f64,
    /// Commanded absolute position, microsteps.
    pub command_usteps: i64,
    /// Commanded position, m or rad.
    pub command_position: f64,
    /// Commanded step rate, microsteps/s.
    pub step_rate_usteps_per_s: u32,
    /// A planner limit shaped the command.
    pub limiting: bool,
    /// Position the controller reported with its ack, microsteps.
    pub feedback_usteps: i64,
    /// The same, m or rad.
    pub feedback_position: f64,
    /// Status flags the controller reported.
    pub status: u8,
}

/// Everything one tick logs. Fixed size, `Copy`: handing it to the logger does not allocate.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TickRecord {
    /// Tick number since the start of the run.
    pub tick: u64,
    /// Scheduled time of the tick since the start, ns.
    pub deadline_ns: u64,
    /// Phase.
    pub phase: Phase,
    /// Sea time, s (0 when the ramp-in starts).
    pub sea_t_s: f64,
    /// Ramp factor in [0, 1].
    pub ramp: f64,
    /// Ship motion (unramped model, eq. 17).
    pub ship: ShipMotion,
    /// Terminal position and velocity (eqs. 18-22), link frame.
    pub terminal_position: [f64; DOF_COUNT],
    /// d/dt of `terminal_position`.
    pub terminal_velocity: [f64; DOF_COUNT],
    /// Per axis, in the order of [`AxisId::ALL`] (level, lift, swing, rotary).
    pub axes: [AxisRecord; 4],
    /// Wake-up time minus deadline, ns.
    pub wake_jitter_ns: i64,
    /// Time from wake-up to the end of the tick's work, ns.
    pub compute_ns: u64,
    /// Ticks skipped so far.
    pub missed_total: u64,
    /// Ticks skipped just before this one.
    pub skipped_before: u64,
    /// Per controller ([`ControllerId::ALL`] order), the status report its driver took in this
    /// tick, if any (a polled controller: GRBL).
    pub controllers: [Option<ControllerReport>; 2],
}

impl TickRecord {
    fn axis(&self, a: AxisId) -> &AxisRecord {
        &self.axes[a.index()]
    }

    /// The `/controller/X/status` message of controller `c`, if it reported in this tick.
    pub fn controller_status(&self, c: ControllerId) -> Option<ControllerStatusMsg> {
        let r = self.controllers[c.index()]?;
        let axes = c.axes();
        Some(ControllerStatusMsg {
            driver: r.driver.name().into(),
            report: r.n,
            t_s: r.t_s,
            state: r.state.into(),
            planner_blocks_free: r.planner_blocks_free,
            rx_bytes_free: r.rx_bytes_free,
            in_flight_bytes: r.in_flight_bytes,
            feed_per_min: r.feed_per_min,
            lag_s: r.lag_s,
            lag_raw_s: r.lag_raw_s,
            feed_scale: r.feed_scale,
            reports_unparsed: r.reports_unparsed,
            errors: r.errors,
            segments_skipped: r.segments_skipped,
            dry_restarts: r.dry_restarts,
            axes: [0, 1].map(|i| ControllerAxisMsg {
                axis: axes[i].name().into(),
                unit: r.units[i].into(),
                machine_position: r.machine_position[i],
                position: r.position[i],
                following_error: r.following_error.map(|f| f[i]),
            }),
        })
    }

    /// The `/ship/motion` message.
    pub fn ship_motion(&self) -> ShipMotionMsg {
        ShipMotionMsg::new(&self.ship.position, &self.ship.velocity, self.sea_t_s)
    }

    /// The `/terminal/motion` message.
    pub fn terminal_motion(&self) -> TerminalMotionMsg {
        TerminalMotionMsg {
            position: self.terminal_position,
            velocity: self.terminal_velocity,
        }
    }

    /// The `/platform/target` message.
    pub fn platform_target(&self) -> PlatformTargetMsg {
        PlatformTargetMsg {
            axes: Axes(PerAxis::from_fn(|a| AxisTargetMsg {
                position: self.axis(a).target_position,
                velocity: self.axis(a).target_velocity,
            })),
            ramp: self.ramp,
            phase: self.phase,
        }
    }

    /// The `/platform/command` message.
    pub fn platform_command(&self) -> PlatformCommandMsg {
        PlatformCommandMsg {
            axes: Axes(PerAxis::from_fn(|a| {
                let r = self.axis(a);
                AxisCommandMsg {
                    usteps: r.command_usteps,
                    position: r.command_position,
                    step_rate_usteps_per_s: r.step_rate_usteps_per_s,
                    limiting: r.limiting,
                }
            })),
        }
    }

    /// The `/platform/feedback` message.
    pub fn platform_feedback(&self) -> PlatformFeedbackMsg {
        PlatformFeedbackMsg {
            axes: Axes(PerAxis::from_fn(|a| {
                let r = self.axis(a);
                AxisFeedbackMsg {
                    usteps: r.feedback_usteps,
                    position: r.feedback_position,
                    status: r.status,
                }
            })),
        }
    }

    /// The `/tick` message.
    pub fn tick_timing(&self) -> TickMsg {
        TickMsg {
            tick: self.tick,
            deadline_ns: self.deadline_ns,
            wake_jitter_ns: self.wake_jitter_ns,
            compute_ns: self.compute_ns,
            missed_ticks: self.missed_total,
            skipped_before: self.skipped_before,
        }
    }

    /// The two `/tf` messages at log time `log_unix_ns`: `world` -> `ship` (the ship's
    /// position and R = Rz(yaw) Ry(pitch) Rx(roll)) and `lab` -> `platform` (y = level and
    /// z = lift commanded positions, m; pitch = swing and yaw = rotary, rad).
    pub fn transforms(&self, log_unix_ns: u64) -> [FrameTransformMsg; 2] {
        let p = &self.ship.position;
        let cmd = |a: AxisId| self.axis(a).command_position;
        let timestamp = Time::from_unix_ns(log_unix_ns);
        [
            FrameTransformMsg {
                timestamp,
                parent_frame_id: FRAME_WORLD.into(),
                child_frame_id: FRAME_SHIP.into(),
                translation: Vector3 {
                    x: p[0],
                    y: p[1],
                    z: p[2],
                },
                rotation: Quaternion::from_zyx(p[3], p[4], p[5]),
            },
            FrameTransformMsg {
                timestamp,
                parent_frame_id: FRAME_LAB.into(),
                child_frame_id: FRAME_PLATFORM.into(),
                translation: Vector3 {
                    x: 0.0,
                    y: cmd(AxisId::Level),
                    z: cmd(AxisId::Lift),
                },
                rotation: Quaternion::from_zyx(0.0, cmd(AxisId::Swing), cmd(AxisId::Rotary)),
            },
        ]
    }
}

/// `/ship/motion`: the ship's 6-DOF motion (unramped model, eq. 17), body frame, SI.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ShipMotionMsg {
    /// Surge displacement, m.
    pub surge_m: f64,
    /// Sway displacement, m.
    pub sway_m: f64,
    /// Heave displacement, m.
    pub heave_m: f64,
    /// Roll angle, rad.
    pub roll_rad: f64,
    /// Pitch angle, rad.
    pub pitch_rad: f64,
    /// Yaw angle, rad.
    pub yaw_rad: f64,
    /// Surge velocity, m/s.
    pub surge_m_s: f64,
    /// Sway velocity, m/s.
    pub sway_m_s: f64,
    /// Heave velocity, m/s.
    pub heave_m_s: f64,
    /// Roll rate, rad/s.
    pub roll_rad_s: f64,
    /// Pitch rate, rad/s.
    pub pitch_rad_s: f64,
    /// Yaw rate, rad/s.
    pub yaw_rad_s: f64,
    /// Sea time, s (0 when the ramp-in starts).
    pub sea_t_s: f64,
}

impl ShipMotionMsg {
    /// From positions and velocities in `wave::Dof` order (surge, sway, heave: m, m/s; roll,
    /// pitch, yaw: rad, rad/s) at sea time `sea_t_s`.
    pub fn new(
        position: &[f64; DOF_COUNT],
        velocity: &[f64; DOF_COUNT],
        sea_t_s: f64,
    ) -> ShipMotionMsg {
        let [surge_m, sway_m, heave_m, roll_rad, pitch_rad, yaw_rad] = *position;
        let [
            surge_m_s,
            sway_m_s,
            heave_m_s,
            roll_rad_s,
            pitch_rad_s,
            yaw_rad_s,
        ] = *velocity;
        ShipMotionMsg {
            surge_m,
            sway_m,
            heave_m,
            roll_rad,
            pitch_rad,
            yaw_rad,
            surge_m_s,
            sway_m_s,
            heave_m_s,
            roll_rad_s,
            pitch_rad_s,
            yaw_rad_s,
            sea_t_s,
        }
    }

    /// Positions in `wave::Dof` order: surge, sway, heave (m), roll, pitch, yaw (rad).
    pub fn position(&self) -> [f64; DOF_COUNT] {
        [
            self.surge_m,
            self.sway_m,
            self.heave_m,
            self.roll_rad,
            self.pitch_rad,
            self.yaw_rad,
        ]
    }

    /// Velocities in `wave::Dof` order (m/s, rad/s).
    pub fn velocity(&self) -> [f64; DOF_COUNT] {
        [
            self.surge_m_s,
            self.sway_m_s,
            self.heave_m_s,
            self.roll_rad_s,
            self.pitch_rad_s,
            self.yaw_rad_s,
        ]
    }
}

/// `/terminal/motion`: the terminal's 6-DOF motion L (eqs. 18-22), link frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TerminalMotionMsg {
    /// x_L, y_L, z_L (m), theta_X, theta_Y, theta_Z (rad).
    pub position: [f64; DOF_COUNT],
    /// d/dt of `position` (m/s, rad/s).
    pub velocity: [f64; DOF_COUNT],
}

/// One value per axis, written as an object keyed by [`AxisId::name`]; reading needs all four
/// and ignores other keys.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Axes<T>(pub PerAxis<T>);

impl<T: Serialize> Serialize for Axes<T> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(Some(AxisId::ALL.len()))?;
        for (a, v) in self.0.iter() {
            m.serialize_entry(a.name(), v)?;
        }
        m.end()
    }
}

impl<'de, T: Deserialize<'de>> Deserialize<'de> for Axes<T> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V<T>(std::marker::PhantomData<T>);
        impl<'de, T: Deserialize<'de>> Visitor<'de> for V<T> {
            type Value = Axes<T>;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("an object with one entry per axis")
            }
            fn visit_map<M: MapAccess<'de>>(self, mut map: M) -> Result<Axes<T>, M::Error> {
                let mut values: [Option<T>; 4] = [None, None, None, None];
                while let Some(key) = map.next_key::<std::borrow::Cow<'de, str>>()? {
                    match AxisId::from_name(&key) {
                        Some(a) => values[a.index()] = Some(map.next_value()?),
                        None => {
                            map.next_value::<de::IgnoredAny>()?;
                        }
                    }
                }
                let mut out = Vec::with_capacity(4);
                for (a, v) in AxisId::ALL.into_iter().zip(values) {
                    out.push(v.ok_or_else(|| de::Error::missing_field(a.name()))?);
                }
                let arr: [T; 4] = out.try_into().map_err(|_| de::Error::custom("four axes"))?;
                Ok(Axes(PerAxis(arr)))
            }
        }
        d.deserialize_map(V(std::marker::PhantomData))
    }
}

/// One axis of `/platform/target`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct AxisTargetMsg {
    /// Target position after the ramp, m or rad.
    pub position: f64,
    /// Target velocity, m/s or rad/s.
    pub velocity: f64,
}

/// `/platform/target`: the axis targets, ramp factor and phase.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PlatformTargetMsg {
    /// Per axis.
    #[serde(flatten)]
    pub axes: Axes<AxisTargetMsg>,
    /// Ramp factor in [0, 1].
    pub ramp: f64,
    /// Lifecycle phase ([`phase_name`]).
    #[serde(with = "phase_serde")]
    pub phase: Phase,
}

/// One axis of `/platform/command`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct AxisCommandMsg {
    /// Commanded absolute position, microsteps.
    pub usteps: i64,
    /// Commanded position, m or rad.
    pub position: f64,
    /// Commanded step rate, microsteps/s (`step_rate_usteps_s` in logs before this name).
    #[serde(alias = "step_rate_usteps_s")]
    pub step_rate_usteps_per_s: u32,
    /// A planner limit shaped the command (written 0 or 1).
    #[serde(with = "flag01")]
    pub limiting: bool,
}

/// `/platform/command`: what the planners sent.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PlatformCommandMsg {
    /// Per axis.
    #[serde(flatten)]
    pub axes: Axes<AxisCommandMsg>,
}

/// One axis of `/platform/feedback`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct AxisFeedbackMsg {
    /// Reported position, microsteps.
    pub usteps: i64,
    /// Reported position, m or rad.
    pub position: f64,
    /// Status flags (docs/protocol.md).
    pub status: u8,
}

/// `/platform/feedback`: the positions the controllers reported with their acks.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PlatformFeedbackMsg {
    /// Per axis.
    #[serde(flatten)]
    pub axes: Axes<AxisFeedbackMsg>,
}

/// `/tick`: the tick's timing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct TickMsg {
    /// Tick number since the start of the run.
    pub tick: u64,
    /// Scheduled time of the tick since the start, ns.
    pub deadline_ns: u64,
    /// Wake-up time minus deadline, ns.
    pub wake_jitter_ns: i64,
    /// Time from wake-up to the end of the tick's work, ns.
    pub compute_ns: u64,
    /// Ticks skipped so far.
    pub missed_ticks: u64,
    /// Ticks skipped just before this one.
    pub skipped_before: u64,
}

/// Severity of an event: `foxglove.LogLevel`, written as its integer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Level {
    /// 0: not written by platformd; read from other writers.
    Unknown = 0,
    /// 1: detail for a developer.
    Debug = 1,
    /// 2: informational.
    Info = 2,
    /// 3: something a person should look at.
    Warning = 3,
    /// 4: a fault.
    Error = 4,
    /// 5: the process cannot go on.
    Fatal = 5,
}

impl Level {
    /// Every level, by value.
    pub const ALL: [Level; 6] = [
        Level::Unknown,
        Level::Debug,
        Level::Info,
        Level::Warning,
        Level::Error,
        Level::Fatal,
    ];

    /// The level with that `foxglove.LogLevel` value.
    pub fn from_u8(v: u8) -> Option<Level> {
        Level::ALL.into_iter().find(|l| *l as u8 == v)
    }

    /// The constant's title in `foxglove.LogLevel` (`INFO`, ...).
    pub fn foxglove_name(self) -> &'static str {
        match self {
            Level::Unknown => "UNKNOWN",
            Level::Debug => "DEBUG",
            Level::Info => "INFO",
            Level::Warning => "WARNING",
            Level::Error => "ERROR",
            Level::Fatal => "FATAL",
        }
    }

    /// Lower-case name for reports (`info`, `warning`, ...).
    pub fn name(self) -> &'static str {
        match self {
            Level::Unknown => "unknown",
            Level::Debug => "debug",
            Level::Info => "info",
            Level::Warning => "warning",
            Level::Error => "error",
            Level::Fatal => "fatal",
        }
    }

    fn description(self) -> String {
        let n = self.name();
        let mut c = n.chars();
        let first = c.next().map(|f| f.to_ascii_uppercase()).unwrap_or(' ');
        format!("{first}{} log level", c.as_str())
    }
}

impl Serialize for Level {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_u8(*self as u8)
    }
}

impl<'de> Deserialize<'de> for Level {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let v = u8::deserialize(d)?;
        Level::from_u8(v).ok_or_else(|| de::Error::custom(format!("log level {v}: expected 0-5")))
    }
}

/// A Foxglove time stamp: Unix time as seconds and nanoseconds (0..=999 999 999).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Default, Serialize, Deserialize)]
pub struct Time {
    /// Whole seconds since the Unix epoch.
    pub sec: u64,
    /// Nanoseconds within the second, 0..=999 999 999.
    pub nsec: u32,
}

impl Time {
    /// From Unix time in ns.
    pub fn from_unix_ns(ns: u64) -> Time {
        Time {
            sec: ns / 1_000_000_000,
            nsec: (ns % 1_000_000_000) as u32,
        }
    }

    /// Unix time in ns (saturating).
    pub fn unix_ns(self) -> u64 {
        self.sec
            .saturating_mul(1_000_000_000)
            .saturating_add(u64::from(self.nsec))
    }
}

/// `/events` (`foxglove.Log`): an event or the run summary.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EventMsg {
    /// When, Unix time.
    pub timestamp: Time,
    /// Severity.
    pub level: Level,
    /// The text.
    pub message: String,
    /// Process name ([`EVENT_SOURCE`]).
    pub name: String,
    /// Source file (empty).
    pub file: String,
    /// Line in `file` (0).
    pub line: u32,
}

impl EventMsg {
    /// A daemon event at Unix time `unix_ns`.
    pub fn new(unix_ns: u64, level: Level, message: impl Into<String>) -> EventMsg {
        EventMsg {
            timestamp: Time::from_unix_ns(unix_ns),
            level,
            message: message.into(),
            name: EVENT_SOURCE.into(),
            file: String::new(),
            line: 0,
        }
    }
}

/// `foxglove.Vector3`, m.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Vector3 {
    /// x, m.
    pub x: f64,
    /// y, m.
    pub y: f64,
    /// z, m.
    pub z: f64,
}

/// `foxglove.Quaternion` (unit, Hamilton convention, `w` the scalar part).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
    /// w (scalar part).
    pub w: f64,
}

impl Quaternion {
    /// The rotation R = Rz(yaw) Ry(pitch) Rx(roll), angles in rad (design section 4's zyx).
    pub fn from_zyx(roll: f64, pitch: f64, yaw: f64) -> Quaternion {
        let (sr, cr) = (roll / 2.0).sin_cos();
        let (sp, cp) = (pitch / 2.0).sin_cos();
        let (sy, cy) = (yaw / 2.0).sin_cos();
        Quaternion {
            w: cr * cp * cy + sr * sp * sy,
            x: sr * cp * cy - cr * sp * sy,
            y: cr * sp * cy + sr * cp * sy,
            z: cr * cp * sy - sr * sp * cy,
        }
    }
}

/// `/tf` (`foxglove.FrameTransform`): one frame's pose in its parent.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrameTransformMsg {
    /// When, Unix time.
    pub timestamp: Time,
    /// Parent frame ([`FRAME_WORLD`] or [`FRAME_LAB`]).
    pub parent_frame_id: String,
    /// Child frame ([`FRAME_SHIP`] or [`FRAME_PLATFORM`]).
    pub child_frame_id: String,
    /// Position of the child's origin in the parent, m.
    pub translation: Vector3,
    /// Orientation of the child in the parent.
    pub rotation: Quaternion,
}

mod link_state_serde {
    use super::LinkState;
    use serde::{Deserialize, Deserializer, Serializer, de};

    pub fn serialize<S: Serializer>(s: &LinkState, ser: S) -> Result<S::Ok, S::Error> {
        ser.serialize_str(s.name())
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<LinkState, D::Error> {
        let name = std::borrow::Cow::<'de, str>::deserialize(d)?;
        LinkState::from_name(&name)
            .ok_or_else(|| de::Error::custom(format!("unknown link state `{name}`")))
    }
}

/// One axis of a [`ControllerStatusMsg`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ControllerAxisMsg {
    /// The platform axis (`level`, `lift`, `swing`, `rotary`).
    pub axis: String,
    /// `mm` or `deg`.
    pub unit: String,
    /// GRBL machine position (MPos), mm or deg.
    pub machine_position: f64,
    /// Platform position (machine position minus the G92 work offset), mm or deg.
    pub position: f64,
    /// Target at the report's time minus `position`, mm or deg; None when not streaming.
    pub following_error: Option<f64>,
}

/// `/controller/a/status`, `/controller/b/status`: one status report of a polled controller
/// ([`ControllerReport`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ControllerStatusMsg {
    /// The driver (`grbl`).
    pub driver: String,
    /// Reports parsed on this link so far, this one included.
    pub report: u64,
    /// Clock time the report describes, s (the time base of [`TickMsg::deadline_ns`]).
    pub t_s: f64,
    /// The controller's state (`Idle`, `Jog`, ...).
    pub state: String,
    /// Free planner blocks.
    pub planner_blocks_free: Option<u16>,
    /// Free receive-buffer bytes.
    pub rx_bytes_free: Option<u16>,
    /// Bytes awaiting an answer.
    pub in_flight_bytes: u32,
    /// Feed, units/min.
    pub feed_per_min: Option<f64>,
    /// Smoothed lag, s.
    pub lag_s: Option<f64>,
    /// This report's own lag, s.
    pub lag_raw_s: Option<f64>,
    /// Feed scale of the lag controller.
    pub feed_scale: f64,
    /// Unparsed reports so far.
    pub reports_unparsed: u64,
    /// `error:N` answers so far.
    pub errors: u64,
    /// Segments left out so far.
    pub segments_skipped: u64,
    /// Dry restarts so far (`error:8` answers held, not faulted); absent in logs written
    /// before the field existed.
    #[serde(default)]
    pub dry_restarts: u64,
    /// The two axes in slot order.
    pub axes: [ControllerAxisMsg; 2],
}

/// `/terminal/link`: one link status record ([`LinkStatus`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TerminalLinkMsg {
    /// `up`, `down` or `unknown`.
    #[serde(with = "link_state_serde")]
    pub state: LinkState,
    /// When the line arrived (unknown: when the silence passed the bound), Unix ns.
    pub arrival_unix_ns: u64,
    /// The terminal's own time stamp, s.
    pub terminal_t_s: Option<f64>,
    /// Received power, dBm.
    pub rssi_dbm: Option<f64>,
    /// Bit error ratio.
    pub ber: Option<f64>,
    /// Pointing error, µrad.
    pub pointing_error_urad: Option<f64>,
}

impl TerminalLinkMsg {
    /// The message of a record.
    pub fn new(s: &LinkStatus) -> TerminalLinkMsg {
        TerminalLinkMsg {
            state: s.state,
            arrival_unix_ns: s.arrival_unix_ns,
            terminal_t_s: s.terminal_t_s,
            rssi_dbm: s.rssi_dbm,
            ber: s.ber,
            pointing_error_urad: s.pointing_error_urad,
        }
    }

    /// The record it holds.
    pub fn status(&self) -> LinkStatus {
        LinkStatus {
            state: self.state,
            arrival_unix_ns: self.arrival_unix_ns,
            terminal_t_s: self.terminal_t_s,
            rssi_dbm: self.rssi_dbm,
            ber: self.ber,
            pointing_error_urad: self.pointing_error_urad,
        }
    }
}

/// The `event` values of `/campaign/segment`.
pub const SEGMENT_EVENTS: [&str; 2] = [SEGMENT_START, SEGMENT_END];
/// `event` of a segment's start.
pub const SEGMENT_START: &str = "start";
/// `event` of a segment's end.
pub const SEGMENT_END: &str = "end";

/// `/campaign/segment`: a segment starts or ends.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CampaignSegmentMsg {
    /// The campaign's name.
    pub campaign: String,
    /// The segment's number, from 1.
    pub number: u32,
    /// Its label.
    pub label: String,
    /// [`SEGMENT_START`] or [`SEGMENT_END`].
    pub event: String,
    /// Campaign time of the event, s (sea time).
    pub sea_t_s: f64,
    /// The segment's length, s.
    pub duration_s: f64,
    /// Its profile's name.
    pub profile: String,
}

/// `foxglove.Color`: RGBA, each 0..=1.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Color {
    /// Red, 0..=1.
    pub r: f64,
    /// Green, 0..=1.
    pub g: f64,
    /// Blue, 0..=1.
    pub b: f64,
    /// Alpha, 0..=1.
    pub a: f64,
}

/// `foxglove.Pose`: position (m) and orientation in the entity's frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// Position, m.
    pub position: Vector3,
    /// Orientation.
    pub orientation: Quaternion,
}

/// `foxglove.CubePrimitive`: a box centred on `pose`, `size` m along its axes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CubePrimitive {
    /// Centre and orientation.
    pub pose: Pose,
    /// Edge lengths along x, y, z, m.
    pub size: Vector3,
    /// Colour.
    pub color: Color,
}

/// `foxglove.CylinderPrimitive`: a cylinder along the pose's z, in a `size` m bounding box.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CylinderPrimitive {
    /// Centre and orientation.
    pub pose: Pose,
    /// Bounding box, m.
    pub size: Vector3,
    /// Bottom face diameter over the box's, 0..=1.
    pub bottom_scale: f64,
    /// Top face diameter over the box's, 0..=1.
    pub top_scale: f64,
    /// Colour.
    pub color: Color,
}

/// `foxglove.KeyValuePair`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct KeyValuePair {
    /// Key.
    pub key: String,
    /// Value.
    pub value: String,
}

/// `duration` of the Foxglove schemas: seconds and nanoseconds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct DurationMsg {
    /// Whole seconds.
    pub sec: i64,
    /// Nanoseconds, 0..=999 999 999.
    pub nsec: u32,
}

/// `foxglove.SceneEntityDeletion`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SceneEntityDeletionMsg {
    /// Entities earlier than this are deleted.
    pub timestamp: Time,
    /// 0: the entity `id`; 1: all.
    #[serde(rename = "type")]
    pub kind: u8,
    /// The entity's id.
    pub id: String,
}

/// `foxglove.SceneEntity`: one body of the model. The daemon writes cubes and cylinders only;
/// the other primitive lists are always empty (read as raw JSON).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SceneEntityMsg {
    /// When, Unix time.
    pub timestamp: Time,
    /// Frame of the poses ([`FRAME_LAB`]).
    pub frame_id: String,
    /// Id: an update with the same id replaces the entity.
    pub id: String,
    /// Shown for this long (zero: until replaced).
    pub lifetime: DurationMsg,
    /// Whether the entity moves with its frame after it was published.
    pub frame_locked: bool,
    /// Key/value metadata.
    pub metadata: Vec<KeyValuePair>,
    /// `foxglove.ArrowPrimitive`s (none written).
    pub arrows: Vec<Value>,
    /// Boxes.
    pub cubes: Vec<CubePrimitive>,
    /// `foxglove.SpherePrimitive`s (none written).
    pub spheres: Vec<Value>,
    /// Cylinders.
    pub cylinders: Vec<CylinderPrimitive>,
    /// `foxglove.LinePrimitive`s (none written).
    pub lines: Vec<Value>,
    /// `foxglove.TriangleListPrimitive`s (none written).
    pub triangles: Vec<Value>,
    /// `foxglove.TextPrimitive`s (none written).
    pub texts: Vec<Value>,
    /// `foxglove.ModelPrimitive`s (none written).
    pub models: Vec<Value>,
}

/// `/platform/scene` (`foxglove.SceneUpdate`): the platform's bodies ([`crate::scene`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SceneUpdateMsg {
    /// Entities to delete first (none written).
    pub deletions: Vec<SceneEntityDeletionMsg>,
    /// Entities to add or replace.
    pub entities: Vec<SceneEntityMsg>,
}

/// Every message tick record `r` writes, in channel order, at log time `log_unix_ns`: each
/// topic `want` accepts is encoded as JSON into `buf` and handed to `emit`; the others are not
/// encoded at all. The log writes them all; the live view only those a client subscribed to.
pub fn encode_tick<E: From<serde_json::Error>>(
    r: &TickRecord,
    log_unix_ns: u64,
    scene: &crate::scene::SceneGeometry,
    buf: &mut Vec<u8>,
    want: impl Fn(Topic) -> bool,
    mut emit: impl FnMut(Topic, &[u8]) -> Result<(), E>,
) -> Result<(), E> {
    fn one<T: Serialize, E: From<serde_json::Error>>(
        topic: Topic,
        value: &T,
        buf: &mut Vec<u8>,
        emit: &mut impl FnMut(Topic, &[u8]) -> Result<(), E>,
    ) -> Result<(), E> {
        buf.clear();
        serde_json::to_writer(&mut *buf, value)?;
        emit(topic, buf)
    }
    let ns = log_unix_ns;
    if want(Topic::ShipMotion) {
        one(Topic::ShipMotion, &r.ship_motion(), buf, &mut emit)?;
    }
    if want(Topic::TerminalMotion) {
        one(Topic::TerminalMotion, &r.terminal_motion(), buf, &mut emit)?;
    }
    if want(Topic::PlatformTarget) {
        one(Topic::PlatformTarget, &r.platform_target(), buf, &mut emit)?;
    }
    if want(Topic::PlatformCommand) {
        one(
            Topic::PlatformCommand,
            &r.platform_command(),
            buf,
            &mut emit,
        )?;
    }
    if want(Topic::PlatformFeedback) {
        one(
            Topic::PlatformFeedback,
            &r.platform_feedback(),
            buf,
            &mut emit,
        )?;
    }
    if want(Topic::Tick) {
        one(Topic::Tick, &r.tick_timing(), buf, &mut emit)?;
    }
    if want(Topic::Tf) {
        for tf in r.transforms(ns) {
            one(Topic::Tf, &tf, buf, &mut emit)?;
        }
    }
    if want(Topic::Scene) {
        let s = crate::scene::platform_scene(r, scene, ns);
        one(Topic::Scene, &s, buf, &mut emit)?;
    }
    // A polled controller's status report, on the ticks that carry one.
    for c in ControllerId::ALL {
        let t = Topic::controller_status(c);
        if want(t)
            && let Some(m) = r.controller_status(c)
        {
            one(t, &m, buf, &mut emit)?;
        }
    }
    Ok(())
}

/// A decoded message of any topic.
#[derive(Debug, Clone, PartialEq)]
pub enum Message {
    /// `/ship/motion`.
    ShipMotion(ShipMotionMsg),
    /// `/terminal/motion`.
    TerminalMotion(TerminalMotionMsg),
    /// `/platform/target`.
    PlatformTarget(PlatformTargetMsg),
    /// `/platform/command`.
    PlatformCommand(PlatformCommandMsg),
    /// `/platform/feedback`.
    PlatformFeedback(PlatformFeedbackMsg),
    /// `/tick`.
    Tick(TickMsg),
    /// `/events`.
    Event(EventMsg),
    /// `/tf`.
    Tf(FrameTransformMsg),
    /// `/terminal/link`.
    TerminalLink(TerminalLinkMsg),
    /// `/campaign/segment`.
    CampaignSegment(CampaignSegmentMsg),
    /// `/controller/a/status` or `/controller/b/status`, with its controller (boxed: the
    /// largest message by far, and the rarest).
    ControllerStatus(ControllerId, Box<ControllerStatusMsg>),
    /// `/platform/scene`.
    Scene(SceneUpdateMsg),
}

impl Message {
    /// Decodes the JSON bytes of a message on `topic`. Fields a newer writer added are ignored;
    /// the old spelling `step_rate_usteps_s` is read.
    pub fn decode(topic: Topic, data: &[u8]) -> Result<Message, serde_json::Error> {
        Ok(match topic {
            Topic::ShipMotion => Message::ShipMotion(serde_json::from_slice(data)?),
            Topic::TerminalMotion => Message::TerminalMotion(serde_json::from_slice(data)?),
            Topic::PlatformTarget => Message::PlatformTarget(serde_json::from_slice(data)?),
            Topic::PlatformCommand => Message::PlatformCommand(serde_json::from_slice(data)?),
            Topic::PlatformFeedback => Message::PlatformFeedback(serde_json::from_slice(data)?),
            Topic::Tick => Message::Tick(serde_json::from_slice(data)?),
            Topic::Events => Message::Event(serde_json::from_slice(data)?),
            Topic::Tf => Message::Tf(serde_json::from_slice(data)?),
            Topic::TerminalLink => Message::TerminalLink(serde_json::from_slice(data)?),
            Topic::CampaignSegment => Message::CampaignSegment(serde_json::from_slice(data)?),
            Topic::ControllerAStatus => {
                Message::ControllerStatus(ControllerId::A, Box::new(serde_json::from_slice(data)?))
            }
            Topic::ControllerBStatus => {
                Message::ControllerStatus(ControllerId::B, Box::new(serde_json::from_slice(data)?))
            }
            Topic::Scene => Message::Scene(serde_json::from_slice(data)?),
        })
    }

    /// Its topic.
    pub fn topic(&self) -> Topic {
        match self {
            Message::ShipMotion(_) => Topic::ShipMotion,
            Message::TerminalMotion(_) => Topic::TerminalMotion,
            Message::PlatformTarget(_) => Topic::PlatformTarget,
            Message::PlatformCommand(_) => Topic::PlatformCommand,
            Message::PlatformFeedback(_) => Topic::PlatformFeedback,
            Message::Tick(_) => Topic::Tick,
            Message::Event(_) => Topic::Events,
            Message::Tf(_) => Topic::Tf,
            Message::TerminalLink(_) => Topic::TerminalLink,
            Message::CampaignSegment(_) => Topic::CampaignSegment,
            Message::ControllerStatus(c, _) => Topic::controller_status(*c),
            Message::Scene(_) => Topic::Scene,
        }
    }
}

// ---------------------------------------------------------------------------------------------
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

#[cfg(test)]
mod tests {
    use super::*;

    fn record() -> TickRecord {
        let mut r = TickRecord {
            tick: 7,
            deadline_ns: 140_000_000,
            phase: Phase::Run,
            sea_t_s: 3.5,
            ramp: 1.0,
            wake_jitter_ns: -12,
            compute_ns: 3000,
            missed_total: 2,
            skipped_before: 1,
            ..TickRecord::default()
        };
        r.ship.position = [0.1, 0.2, 0.3, 0.01, 0.02, 0.03];
        r.ship.velocity = [1.0, 2.0, 3.0, 0.1, 0.2, 0.3];
        for (i, a) in r.axes.iter_mut().enumerate() {
            a.target_position = i as f64;
            a.command_usteps = 100 * i as i64 - 150;
            a.command_position = 0.5 * i as f64;
            a.step_rate_usteps_per_s = 40 * i as u32;
            a.limiting = i % 2 == 1;
            a.feedback_usteps = -(i as i64);
            a.status = i as u8;
        }
        r.controllers[1] = Some(ControllerReport {
            driver: stepper::driver::DriverKind::Grbl,
            n: 12,
            t_s: 3.25,
            state: "Jog",
            planner_blocks_free: Some(9),
            rx_bytes_free: None,
            in_flight_bytes: 72,
            feed_per_min: Some(640.0),
            units: ["mm", "deg"],
            machine_position: [10.5, -3.25],
            position: [-4.5, 356.75],
            following_error: Some([0.012, -0.5]),
            lag_raw_s: None,
            lag_s: Some(0.52),
            feed_scale: 0.97,
            reports_unparsed: 1,
            errors: 0,
            segments_skipped: 3,
            dry_restarts: 0,
        });
        r
    }

    fn keys(v: &Value) -> Vec<String> {
        let mut k: Vec<String> = v
            .as_object()
            .map(|m| m.keys().cloned().collect())
            .unwrap_or_default();
        k.sort();
        k
    }

    fn schema_keys(topic: Topic) -> Vec<String> {
        keys(&topic.schema()["properties"])
    }

    fn messages(r: &TickRecord) -> Vec<(Topic, Value)> {
        let v = |x: &dyn erased::Ser| x.value();
        let tf = r.transforms(1_000_000_000 + r.deadline_ns);
        vec![
            (Topic::ShipMotion, v(&r.ship_motion())),
            (Topic::TerminalMotion, v(&r.terminal_motion())),
            (Topic::PlatformTarget, v(&r.platform_target())),
            (Topic::PlatformCommand, v(&r.platform_command())),
            (Topic::PlatformFeedback, v(&r.platform_feedback())),
            (Topic::Tick, v(&r.tick_timing())),
            (Topic::Events, v(&EventMsg::new(5, Level::Warning, "w"))),
            (Topic::Tf, v(&tf[0])),
            (Topic::Tf, v(&tf[1])),
            (
                Topic::ControllerBStatus,
                v(&r.controller_status(ControllerId::B).expect("B reported")),
            ),
            (
                Topic::Scene,
                v(&crate::scene::platform_scene(
                    r,
                    &crate::scene::SceneGeometry::default(),
                    1_000_000_000,
                )),
            ),
            (
                Topic::TerminalLink,
                v(&TerminalLinkMsg::new(&LinkStatus {
                    state: LinkState::Up,
                    arrival_unix_ns: 1_700_000_000_000_000_001,
                    terminal_t_s: Some(12.5),
                    rssi_dbm: Some(-31.0),
                    ber: Some(1e-9),
                    pointing_error_urad: Some(20.0),
                })),
            ),
            (
                Topic::TerminalLink,
                v(&TerminalLinkMsg::new(&LinkStatus::unknown(5))),
            ),
            (
                Topic::CampaignSegment,
                v(&CampaignSegmentMsg {
                    campaign: "paper-section-v".into(),
                    number: 2,
                    label: "w7".into(),
                    event: SEGMENT_START.into(),
                    sea_t_s: 130.0,
                    duration_s: 120.0,
                    profile: "paper-example-wind7-speed2".into(),
                }),
            ),
        ]
    }

    mod erased {
        pub trait Ser {
            fn value(&self) -> serde_json::Value;
        }
        impl<T: serde::Serialize> Ser for T {
            fn value(&self) -> serde_json::Value {
                serde_json::to_value(self).unwrap_or_default()
            }
        }
    }

    // Each message holds exactly the properties its schema lists (the full check against the
    // schema, recursively, runs over real logs in tests/log_files.rs).
    #[test]
    fn messages_have_their_schemas_keys() {
        for (topic, v) in messages(&record()) {
            assert_eq!(keys(&v), schema_keys(topic), "{topic}");
            let s = topic.schema();
            assert_eq!(s["additionalProperties"], false, "{topic}");
            assert_eq!(
                keys(&s["properties"]).len(),
                s["required"].as_array().map_or(0, Vec::len)
            );
        }
    }

    #[test]
    fn messages_round_trip() {
        for (topic, v) in messages(&record()) {
            let bytes = serde_json::to_vec(&v).unwrap_or_default();
            let m = Message::decode(topic, &bytes).expect("decodes");
            assert_eq!(m.topic(), topic);
            let back = match &m {
                Message::ShipMotion(x) => serde_json::to_value(x),
                Message::TerminalMotion(x) => serde_json::to_value(x),
                Message::PlatformTarget(x) => serde_json::to_value(x),
                Message::PlatformCommand(x) => serde_json::to_value(x),
                Message::PlatformFeedback(x) => serde_json::to_value(x),
                Message::Tick(x) => serde_json::to_value(x),
                Message::Event(x) => serde_json::to_value(x),
                Message::Tf(x) => serde_json::to_value(x),
                Message::TerminalLink(x) => serde_json::to_value(x),
                Message::CampaignSegment(x) => serde_json::to_value(x),
                Message::ControllerStatus(_, x) => serde_json::to_value(x),
                Message::Scene(x) => serde_json::to_value(x),
            }
            .unwrap_or_default();
            assert_eq!(back, v, "{topic}");
        }
        let r = record();
        assert_eq!(r.controller_status(ControllerId::A), None);
        let b = r.controller_status(ControllerId::B).expect("B reported");
        assert_eq!(
            (b.axes[0].axis.as_str(), b.axes[1].axis.as_str()),
            ("swing", "rotary")
        );
        assert_eq!(b.axes[1].following_error, Some(-0.5));
        assert_eq!(r.ship_motion().position(), r.ship.position);
        assert_eq!(r.ship_motion().velocity(), r.ship.velocity);
    }

    // Logs written before the rename said `step_rate_usteps_s`; they still read.
    #[test]
    fn old_step_rate_name_reads() {
        let axis = r#"{"usteps": 5, "position": 0.001, "step_rate_usteps_s": 250, "limiting": 1}"#;
        let old =
            format!(r#"{{"level": {axis}, "lift": {axis}, "swing": {axis}, "rotary": {axis}}}"#);
        let Ok(Message::PlatformCommand(m)) =
            Message::decode(Topic::PlatformCommand, old.as_bytes())
        else {
            panic!("old command message does not decode");
        };
        assert_eq!(m.axes.0[AxisId::Rotary].step_rate_usteps_per_s, 250);
        assert!(m.axes.0[AxisId::Level].limiting);
        let written = serde_json::to_string(&m).unwrap_or_default();
        assert!(written.contains("step_rate_usteps_per_s") && !written.contains("usteps_s\""));
    }

    // The log's phase names are the lifecycle's own serde names.
    #[test]
    fn phase_names_match_the_lifecycle() {
        for p in PHASES {
            assert_eq!(
                serde_json::to_value(p).unwrap_or_default(),
                Value::from(phase_name(p))
            );
            assert_eq!(phase_from_name(phase_name(p)), Some(p));
        }
        assert_eq!(phase_from_name("sailing"), None);
    }

    #[test]
    fn topics_and_levels() {
        for t in Topic::ALL
            .into_iter()
            .chain(Topic::OPTIONAL)
            .chain(Topic::CONTROLLER_STATUS)
        {
            assert_eq!(Topic::from_name(t.name()), Some(t));
            assert_eq!(t.schema()["title"], t.schema_name());
        }
        for l in Level::ALL {
            assert_eq!(Level::from_u8(l as u8), Some(l));
        }
        assert_eq!(Level::from_u8(6), None);
        let t = Time::from_unix_ns(1_700_000_000_999_999_999);
        assert_eq!((t.sec, t.nsec), (1_700_000_000, 999_999_999));
        assert_eq!(t.unix_ns(), 1_700_000_000_999_999_999);
    }

    // A link record survives its message, and what the terminal did not say is null.
    #[test]
    fn terminal_link_messages() {
        let s = LinkStatus {
            state: LinkState::Down,
            arrival_unix_ns: 42,
            terminal_t_s: None,
            rssi_dbm: Some(-40.0),
            ber: None,
            pointing_error_urad: Some(250.0),
        };
        let m = TerminalLinkMsg::new(&s);
        assert_eq!(m.status(), s);
        let v = serde_json::to_value(m).unwrap_or_default();
        assert_eq!(v["state"], "down");
        assert!(v["terminal_t_s"].is_null() && v["ber"].is_null());
        let back: TerminalLinkMsg = serde_json::from_value(v).expect("reads");
        assert_eq!(back, m);
        assert!(
            Message::decode(Topic::TerminalLink, br#"{"state":"maybe","arrival_unix_ns":1,"terminal_t_s":null,"rssi_dbm":null,"ber":null,"pointing_error_urad":null}"#)
                .is_err()
        );
    }

    // A pure yaw of a is the quaternion (0, 0, sin(a/2), cos(a/2)).
    #[test]
    fn quaternion_of_pure_yaw() {
        let q = Quaternion::from_zyx(0.0, 0.0, 1.0);
        assert!((q.z - 0.5f64.sin()).abs() < 1e-15 && (q.w - 0.5f64.cos()).abs() < 1e-15);
        assert!(q.x.abs() < 1e-15 && q.y.abs() < 1e-15);
    }

    #[test]
    fn metadata_round_trips() {
        let m = RunMetadata {
            version: "0.1.0".into(),
            profile_name: "storm".into(),
            seed: 42,
            start_unix_ns: 1_700_000_000_000_000_000,
            tick_hz: 50.0,
            mode: "simulate-fast".into(),
        };
        assert_eq!(RunMetadata::from_map(&m.to_map()), Ok(m.clone()));
        let mut bad = m.to_map();
        bad.insert("seed".into(), "x".into());
        let e = RunMetadata::from_map(&bad).expect_err("bad seed");
        assert_eq!(e.key, "seed");
        let r = RecoveredMetadata {
            source: "a.mcap.partial".into(),
            dropped_bytes: 3,
            stopped: String::new(),
        };
        assert_eq!(RecoveredMetadata::from_map(&r.to_map()), Ok(r));
    }
}
