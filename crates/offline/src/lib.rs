//! Offline tools for planning a campaign and judging a run: the paper's figures, grade sweeps,
//! and reports of logged runs. Nothing here touches a serial port or runs the platform.
//!
//! # Overview
//!
//! [`figures`] reproduces the paper's figures from the model (PNG + CSV, [`plot`] draws them
//! with an embedded DejaVu font, no system font needed); [`sweep`] plans every combination of
//! wind and ship speed grades with `daemon::run_plan::RunPlan`; [`report`] reads a run's MCAP
//! log through `daemon::logformat` (the one definition of the log's topics and messages) and
//! judges it; [`amplitude`] is the one definition of the paper's "average amplitude". The
//! `platformd` binary exposes them as `platformd figures`, `sweep` and `report` with the
//! argument structs below (`docs/offline.md`).

use clap::{Args, ValueEnum};
pub use error::{OfflineError, Result};
use std::path::PathBuf;

pub mod amplitude;
pub mod availability;
pub mod error;
pub mod figures;
pub mod link_report;
pub mod plot;
pub mod report;
pub mod sweep;

/// `platformd figures --out DIR`.
#[derive(Args, Debug, Clone)]
pub struct FiguresArgs {
    /// Directory to write the PNGs, CSVs and figures.md into (created if missing).
    #[arg(long)]
    pub out: PathBuf,
    /// Wind speed of each grade in Figs. 6-9: the midpoint of the WMO Beaufort bounds (wmo) or
    /// of Table I as the paper prints it (paper).
    #[arg(long, value_enum, default_value_t = GradeTable::Wmo)]
    pub grades: GradeTable,
}

/// Which table turns a wind grade into a wind speed (each grade is its range's midpoint).
#[derive(ValueEnum, Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum GradeTable {
    /// The WMO Beaufort bounds, which fix Table I's typos (`wave::grades::WIND_GRADES`).
    #[default]
    Wmo,
    /// Table I exactly as the paper prints it ([`sweep::PAPER_TABLE_I_MPS`]).
    Paper,
}

/// `platformd sweep`.
#[derive(Args, Debug, Clone)]
pub struct SweepArgs {
    /// Base profile whose wind and ship speed are replaced by each grade.
    #[arg(long)]
    pub profile: Option<PathBuf>,
    /// Platform config (TOML, see configs/platform.toml) whose travel and limits the scale fit
    /// uses; default: the built-in paper platform.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Wind speed of each grade: midpoint of the WMO Beaufort bounds (wmo) or of Table I as
    /// the paper prints it (paper).
    #[arg(long, value_enum, default_value_t = GradeTable::Wmo)]
    pub grades: GradeTable,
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
