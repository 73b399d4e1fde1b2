//! Offline tools for planning a campaign and judging a run: the paper's figures, grade sweeps,
//! and reports of logged runs.

use clap::{Args, ValueEnum};
use std::path::PathBuf;

pub mod amplitude;
pub mod figures;
pub mod plot;
pub mod report;
pub mod sweep;

/// `platformd figures --out DIR`.
#[derive(Args, Debug, Clone)]
pub struct FiguresArgs {
    /// Directory to write the PNGs, CSVs and figures.md into (created if missing).
    #[arg(long)]
    pub out: PathBuf,
}

/// `platformd sweep`.
#[derive(Args, Debug, Clone)]
pub struct SweepArgs {
    /// Base profile whose wind and ship speed are replaced by each grade.
    #[arg(long)]
    pub profile: Option<PathBuf>,
    /// Wind grades, as `A-B` or a comma list.
    #[arg(long, default_value = "1-12")]
    pub wind_grades: String,
    /// Ship speed grades, as `A-B` or a comma list.
    #[arg(long, default_value = "1-5")]
    pub speed_grades: String,
    /// Output format.
    #[arg(long, value_enum, default_value_t = SweepFormat::Csv)]
    pub format: SweepFormat,
}

/// Output format of `platformd sweep`.
#[derive(ValueEnum, Debug, Clone, Copy, PartialEq, Eq)]
pub enum SweepFormat {
    /// Comma-separated values, SI units, one row per combination.
    Csv,
    /// A Markdown table (angles in degrees).
    Md,
}

/// `platformd report RUN.mcap --out DIR`.
#[derive(Args, Debug, Clone)]
pub struct ReportArgs {
    /// The run's MCAP log.
    pub log: PathBuf,
    /// Directory to write the plots and report.md into.
    #[arg(long)]
    pub out: PathBuf,
}
