//! The message structs of the log's topics (Serialize + Deserialize), one per topic, and the
//! Foxglove types they are built from.

use crate::axes::{AxisId, PerAxis};
use crate::names::EVENT_SOURCE;
use crate::phase::Phase;
use serde::de::{self, MapAccess, Visitor};
use serde::ser::SerializeMap;
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use serde_json::Value;
use std::fmt;
use wave::DOF_COUNT;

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
    /// Lifecycle phase ([`Phase::name`]).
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

    pub(crate) fn description(self) -> String {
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
    /// Parent frame ([`FRAME_WORLD`](crate::FRAME_WORLD) or [`FRAME_LAB`](crate::FRAME_LAB)).
    pub parent_frame_id: String,
    /// Child frame ([`FRAME_SHIP`](crate::FRAME_SHIP) or [`FRAME_PLATFORM`](crate::FRAME_PLATFORM)).
    pub child_frame_id: String,
    /// Position of the child's origin in the parent, m.
    pub translation: Vector3,
    /// Orientation of the child in the parent.
    pub rotation: Quaternion,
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
/// ([`ControllerReport`](stepper::driver::ControllerReport)).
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
    /// Frame of the poses ([`FRAME_LAB`](crate::FRAME_LAB)).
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
