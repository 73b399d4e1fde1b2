//! `platformd grbl-setup`: write the `$` settings a GRBL controller needs.

use super::print_stdout;
use std::path::PathBuf;
use std::process::ExitCode;

/// The flags of `platformd grbl-setup` (its help text is the variant's in `main.rs`).
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Platform config naming the controller, its port and `driver = "grbl"`.
    #[arg(long)]
    config: PathBuf,
    /// Which controller: a or b.
    #[arg(long)]
    controller: String,
}

/// Runs it: prints each line written, or that nothing needed writing.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let lines = daemon::grbl_setup::grbl_setup(&args.config, &args.controller)?;
    if lines.is_empty() {
        print_stdout(&format!(
            "controller {}: GRBL settings already right, nothing written\n",
            args.controller
        ))?;
    }
    for l in &lines {
        print_stdout(&format!("{l}\n"))?;
    }
    Ok(ExitCode::SUCCESS)
}
