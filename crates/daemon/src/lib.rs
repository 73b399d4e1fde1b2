//! The run: everything `platformd --profile P` (or `--campaign C`) does between reading its
//! inputs and the end of its log, on real controllers or on virtual ones over pseudo-terminals.
//!
//! # Overview
//!
//! [`config`] reads the platform config once (each section's type and validation belong to its
//! component); [`setup`] derives what the run needs from it (axes, planners, reply timeouts);
//! [`runner`] loads the plan (`plan`), connects the controllers ([`links`], drivers from
//! `stepper`), homes ([`homing`]), and runs the tick loop: [`lifecycle`] says the phase,
//! [`motion`] turns the model into microstep moves, [`telemetry`] keeps the tick's record and the
//! summary. The [`log`] writer thread writes the MCAP log (its vocabulary is `format`'s) and
//! feeds the [`console`] and the [`live`] view; [`rig_link`] wires the terminal rig (`rig`) to
//! the tick (the motion sensor too, watched by `rig`'s divergence monitor); [`sim`] starts the virtual controllers of `--simulate`; [`realtime`] and [`notify`]
//! talk to the scheduler and systemd; [`bench_tick`] and [`grbl_setup`] are the two
//! subcommands that need a run's parts.
//!
//! **Depends on** `plan`, `format`, `rig`, `stepper`, `kinematics` and `wave`; never on
//! `offline` or a command-line parser (the binary turns its flags into [`options::RunOptions`]).
//! Only this crate touches ports, signals, the scheduler and the log files it writes.

pub mod bench_tick;
pub mod config;
pub mod console;
pub mod controllers;
pub mod grbl_setup;
pub mod homing;
pub mod lifecycle;
pub mod links;
pub mod live;
pub mod log;
pub mod motion;
pub mod notify;
pub mod options;
pub mod outcome;
pub mod realtime;
pub mod rig_link;
pub mod runner;
pub mod setup;
pub mod sim;
pub mod stats;
pub mod telemetry;
