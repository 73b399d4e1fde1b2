//! `platformd plan`: plan a profile and print its components, sea statistics and scale fit.

use super::{Format, platform_of, print_stdout};
use plan::profile::Profile;
use plan::run_plan::RunPlan;
use std::path::PathBuf;
use std::process::ExitCode;

/// The flags of `platformd plan` (its help text is the variant's in `main.rs`).
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Sea-state profile (TOML).
    #[arg(long)]
    profile: PathBuf,
    /// Platform config (TOML) whose travel and limits the scale fit uses; default: the
    /// built-in paper platform.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Output format: text (for a person at a terminal) or json (the whole plan, for tools).
    #[arg(long, value_enum, default_value_t = Format::Text)]
    format: Format,
}

/// Runs it.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let profile = Profile::load(&args.profile)?;
    let plan = RunPlan::new(profile, platform_of(args.config.as_deref())?)?;
    match args.format {
        Format::Json => {
            for w in plan.warnings() {
                eprintln!("warning: {w}");
            }
            print_stdout(&format!(
                "{}\n",
                serde_json::to_string_pretty(&plan.to_json())?
            ))?;
        }
        Format::Text => print_stdout(&plan.to_text())?,
    }
    Ok(ExitCode::SUCCESS)
}
