//! The log's file-level names: encodings, metadata records, attachments, the event source
//! and the coordinate frames.

/// Message encoding of every channel.
pub const MESSAGE_ENCODING: &str = "json";
/// Schema encoding of every schema.
pub const SCHEMA_ENCODING: &str = "jsonschema";
/// The `profile` of the MCAP header (none: plain JSON channels).
pub const MCAP_PROFILE: &str = "";

/// Metadata record with the run's identity ([`RunMetadata`](crate::RunMetadata)).
pub const METADATA_RUN: &str = "run";
/// Metadata record with the profile text, verbatim, under [`METADATA_TEXT_KEY`].
pub const METADATA_PROFILE: &str = "profile";
/// Metadata record with the platform config text (empty: built in), under [`METADATA_TEXT_KEY`].
pub const METADATA_PLATFORM: &str = "platform";
/// The key of the file text in [`METADATA_PROFILE`] and [`METADATA_PLATFORM`].
pub const METADATA_TEXT_KEY: &str = "text";
/// Metadata record that `platformd recover` adds ([`RecoveredMetadata`](crate::RecoveredMetadata)).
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
