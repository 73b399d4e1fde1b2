//! `platformd sweep`: every combination of wind and ship speed grades, planned.

use super::figures::GradeTable;
use super::{offline_done, platform_of};
use std::path::PathBuf;
use std::process::ExitCode;

/// The flags of `platformd sweep` (its help text is the variant's in `main.rs`).
#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// Base profile whose wind and ship speed are replaced by each grade.
    #[arg(long)]
    profile: Option<PathBuf>,
    /// Platform config (TOML, see configs/platform.toml) whose travel and limits the scale fit
    /// uses; default: the built-in paper platform.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Wind speed of each grade: midpoint of the WMO Beaufort bounds (wmo) or of Table I as
    /// the paper prints it (paper).
    #[arg(long, value_enum, default_value_t = GradeTable::Wmo)]
    grades: GradeTable,
    /// Wind grades, as `A-B` or a comma list.
    #[arg(long, default_value = "1-12")]
    wind_grades: String,
    /// Ship speed grades, as `A-B` or a comma list.
    #[arg(long, default_value = "1-5")]
    speed_grades: String,
    /// Output format.
    #[arg(long, value_enum, default_value_t = SweepFormat::Csv)]
    format: SweepFormat,
}

/// Output format of `platformd sweep` (`offline::SweepFormat`).
#[derive(clap::ValueEnum, Debug, Clone, Copy, PartialEq, Eq)]
enum SweepFormat {
    /// Comma-separated values, SI units, one row per combination.
    Csv,
    /// A Markdown table (angles in degrees).
    Md,
}

/// Runs it.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let platform = platform_of(args.config.as_deref())?;
    offline_done(offline::sweep::run(&offline::SweepOptions {
        profile: args.profile,
        platform,
        grades: args.grades.into(),
        wind_grades: args.wind_grades,
        speed_grades: args.speed_grades,
        format: match args.format {
            SweepFormat::Csv => offline::SweepFormat::Csv,
            SweepFormat::Md => offline::SweepFormat::Md,
        },
    }))
}
