//! The `platformd` daemon library: everything a run needs to turn a sea-state profile into
//! motion on the 4-axis platform and log it (the offline tools live in the `offline` crate, the
//! binary in the workspace root).
//!
//! # Overview
//!
//! [`profile::Profile`] loads and validates a profile; [`run_plan::RunPlan`] plans it once (wave
//! components from `wave`, the scale fit from `kinematics`, against the [`platform::Platform`]
//! whose axes come from `stepper`). `platformd plan` prints the plan, `platformd synth` writes
//! its time series as CSV. Errors in input files are [`input::InputError`]s, which name the file,
//! line, column and key and end the process with exit status 2.

pub mod axes;
pub mod bench_tick;
pub mod campaign;
pub mod config;
pub mod console;
pub mod feed;
pub mod grbl_setup;
pub mod homing;
pub mod input;
pub mod lifecycle;
pub mod links;
pub mod live;
pub mod log;
pub mod logformat;
pub mod motion;
pub mod nmea;
pub mod notify;
pub mod outcome;
pub mod platform;
pub mod profile;
pub mod program;
pub mod realtime;
pub mod rig;
pub mod run_plan;
pub mod runner;
pub mod scene;
pub mod setup;
pub mod sim;
pub mod stats;
pub mod synth_cmd;
pub mod telemetry;
pub mod terminal;
