//! `platformd report`: plots and report.md of a logged run.

use super::offline_done;
use std::path::PathBuf;
use std::process::ExitCode;

/// The flags of `platformd report` (its help text is the variant's in `main.rs`).
#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// The run's MCAP log.
    log: PathBuf,
    /// Directory to write the plots and report.md into.
    #[arg(long)]
    out: PathBuf,
}

/// Runs it.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    offline_done(offline::report::run(&offline::ReportOptions {
        log: args.log,
        out: args.out,
    }))
}
