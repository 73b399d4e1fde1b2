//! `platformd figures`: the paper's figures from the model.

use super::offline_done;
use std::path::PathBuf;
use std::process::ExitCode;

/// The flags of `platformd figures` (its help text is the variant's in `main.rs`).
#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// Directory to write the PNGs, CSVs and figures.md into (created if missing).
    #[arg(long)]
    out: PathBuf,
    /// Wind speed of each grade in Figs. 6-9: the midpoint of the WMO Beaufort bounds (wmo) or
    /// of Table I as the paper prints it (paper).
    #[arg(long, value_enum, default_value_t = GradeTable::Wmo)]
    grades: GradeTable,
}

/// Which table turns a wind grade into a wind speed (`offline::GradeTable`).
#[derive(clap::ValueEnum, Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum GradeTable {
    /// The WMO Beaufort bounds, which fix Table I's typos.
    #[default]
    Wmo,
    /// Table I exactly as the paper prints it.
    Paper,
}

impl From<GradeTable> for offline::GradeTable {
    fn from(g: GradeTable) -> Self {
        match g {
            GradeTable::Wmo => offline::GradeTable::Wmo,
            GradeTable::Paper => offline::GradeTable::Paper,
        }
    }
}

/// Runs it.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    offline_done(offline::figures::run(&offline::FiguresOptions {
        out: args.out,
        grades: args.grades.into(),
    }))
}
