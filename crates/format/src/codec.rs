//! Encoding a tick's messages ([`encode_tick`], the one list of them) and decoding any
//! message back ([`Message::decode`]).

use crate::axes::ControllerId;
use crate::link::LinkStatus;
use crate::measured::MeasuredMsg;
use crate::msg::*;
use crate::record::TickRecord;
use crate::topic::Topic;
use serde::Serialize;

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
    TerminalLink(LinkStatus),
    /// `/campaign/segment`.
    CampaignSegment(CampaignSegmentMsg),
    /// `/platform/measured`.
    PlatformMeasured(Box<MeasuredMsg>),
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
            Topic::PlatformMeasured => Message::PlatformMeasured(serde_json::from_slice(data)?),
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
            Message::PlatformMeasured(_) => Topic::PlatformMeasured,
            Message::ControllerStatus(c, _) => Topic::controller_status(*c),
            Message::Scene(_) => Topic::Scene,
        }
    }
}

// ---------------------------------------------------------------------------------------------
