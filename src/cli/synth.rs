//! `platformd synth`: write the planned motion as CSV or Parquet.

use super::platform_of;
use plan::profile::Profile;
use plan::run_plan::RunPlan;
use std::path::PathBuf;
use std::process::ExitCode;

/// The flags of `platformd synth` (its help text is the variant's in `main.rs`).
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Sea-state profile (TOML).
    #[arg(long)]
    profile: PathBuf,
    /// Platform config (TOML) whose travel and limits scale the axis targets; default: the
    /// built-in paper platform.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Length of the series, s (>= 0).
    #[arg(long, allow_negative_numbers = true)]
    duration_s: f64,
    /// Sample rate, Hz (> 0).
    #[arg(long, allow_negative_numbers = true)]
    rate_hz: f64,
    /// Output file (default: standard output).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Output format: csv (text, shortest round-trip decimals) or parquet (one typed,
    /// compressed DOUBLE column per series). Default: from the --out file's extension
    /// (.parquet is Parquet, anything else CSV); one that contradicts the extension is refused.
    #[arg(long, value_enum)]
    format: Option<SynthFormat>,
}

/// Output format of `platformd synth` (`offline::synth::Format`).
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
enum SynthFormat {
    /// Comma-separated text with a header row naming the series; shortest round-trip decimals.
    Csv,
    /// Apache Parquet: one required DOUBLE column per series, named as in the CSV header.
    Parquet,
}

/// Runs it: the arguments are checked first, then the profile, then the config, and nothing is
/// created when any is bad.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    offline::synth::check_arguments(args.duration_s, args.rate_hz)?;
    let asked = args.format.map(|f| match f {
        SynthFormat::Csv => offline::synth::Format::Csv,
        SynthFormat::Parquet => offline::synth::Format::Parquet,
    });
    let format = offline::synth::Format::choose(asked, args.out.as_deref())?;
    let profile = Profile::load(&args.profile)?;
    let plan = RunPlan::new(profile, platform_of(args.config.as_deref())?)?;
    offline::synth::run(
        &plan,
        args.duration_s,
        args.rate_hz,
        args.out.as_deref(),
        format,
    )?;
    Ok(ExitCode::SUCCESS)
}
