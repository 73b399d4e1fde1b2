//! `platformd bench-tick`: the bare absolute-deadline loop against the daemon's own tick.

use super::{Format, print_stdout};
use daemon::bench_tick::BenchOptions;
use daemon::outcome::ExitStatus;
use std::path::PathBuf;
use std::process::ExitCode;

/// The flags of `platformd bench-tick` (its help text is the variant's in `main.rs`).
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Tick rate, Hz (overrides the config's tick_hz).
    #[arg(long)]
    hz: f64,
    /// Length of each of the four runs, s.
    #[arg(long)]
    duration_s: f64,
    /// Platform config (TOML; its `[realtime]` table applies to both loops); default: built in.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Sea-state profile the daemon runs; default: the built-in calm profile.
    #[arg(long)]
    profile: Option<PathBuf>,
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Text)]
    format: Format,
    /// A/A: a second bare loop in the daemon's place (the machine's own spread).
    #[arg(long, hide = true)]
    control: bool,
}

/// Runs it; a daemon run that faulted is reported, and the exit status says so too.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let report = daemon::bench_tick::run(&BenchOptions {
        hz: args.hz,
        duration_s: args.duration_s,
        config: args.config,
        profile: args.profile,
        control: args.control,
    })?;
    match args.format {
        Format::Json => print_stdout(&format!(
            "{}\n",
            serde_json::to_string_pretty(&report.to_json())?
        ))?,
        Format::Text => print_stdout(&report.to_text())?,
    }
    Ok(if report.daemon_parked() {
        ExitCode::SUCCESS
    } else {
        ExitStatus::ControllerFault.into()
    })
}
