//! One file per subcommand, each owning its clap arguments and turning them into its library's
//! own options (as ripgrep's binary builds each library's builder), plus the few helpers they
//! share: standard output that a closed pipe ends quietly, the output format flag, the stop
//! flag on SIGTERM/SIGINT, and the platform of a `--config`.

pub mod bench_tick;
pub mod completions;
pub mod figures;
pub mod grbl_setup;
pub mod man;
pub mod plan;
pub mod recover;
pub mod report;
pub mod run;
pub mod sim_controller;
pub mod sim_terminal;
pub mod sweep;
pub mod synth;

use ::plan::input::InputError;
use ::plan::platform::Platform;
use anyhow::Context;
use std::path::Path;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

/// Output format of `plan` and `bench-tick`.
#[derive(clap::ValueEnum, Clone, Copy, Debug)]
pub enum Format {
    Json,
    Text,
}

/// Writes `text` to standard output and flushes it. A reader that closed the pipe
/// (`platformd plan | head`) is not an error: the output just ends, quietly.
pub fn print_stdout(text: &str) -> std::io::Result<()> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        r => r,
    }
}

/// A flag that SIGTERM or SIGINT sets (the simulators' "until stopped").
pub fn stop_on_signals() -> anyhow::Result<Arc<AtomicBool>> {
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGTERM, signal_hook::consts::SIGINT] {
        signal_hook::flag::register(sig, stop.clone()).context("cannot install signal handlers")?;
    }
    Ok(stop)
}

/// The platform of the config at `config` (the whole config is read and checked, as a run
/// would), or the built-in paper platform when `None`.
pub fn platform_of(config: Option<&Path>) -> Result<Platform, InputError> {
    match config {
        Some(c) => Ok(daemon::config::Config::load(c)?.platform),
        None => Ok(Platform::builtin()),
    }
}

/// An offline tool's outcome; its bad input stays an [`InputError`] (exit 2).
pub fn offline_done(r: offline::Result<()>) -> anyhow::Result<ExitCode> {
    match r {
        Ok(()) => Ok(ExitCode::SUCCESS),
        Err(offline::OfflineError::Input(e)) => Err(e.into()),
        Err(e) => Err(e.into()),
    }
}
