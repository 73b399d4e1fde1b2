//! `platformd recover`: rebuild a complete, indexed `.mcap` from a killed run's `.partial`.

use super::print_stdout;
use format::chain;
use format::recover::{RecoverError, RecoverOptions, recover_with};
use plan::input::InputError;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// The flags of `platformd recover` (its help text is the variant's in `main.rs`).
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The `.mcap.partial` to recover.
    partial: PathBuf,
    /// Write here (must not exist; default: the name without `.partial`, or
    /// NAME-recovered.mcap when that is taken).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Keep the `.partial` (default: removed once the new file is written and synced).
    #[arg(long)]
    keep: bool,
}

/// Runs it: a file that is missing, not MCAP, in use, empty or in the way is bad input
/// (exit 2); a failed write is an error (exit 1).
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let partial = args.partial.as_path();
    let options = RecoverOptions {
        out: args.out,
        keep_source: args.keep,
    };
    let bad = |file: &Path, m: String| Err(InputError::file(file, m).into());
    match recover_with(partial, &options) {
        Ok(r) => {
            print_stdout(&format!("{r}\n"))?;
            Ok(ExitCode::SUCCESS)
        }
        Err(RecoverError::Read { error, .. }) => {
            bad(partial, format!("cannot read: {}", chain(&error)))
        }
        Err(RecoverError::InUse { .. }) => {
            bad(partial, "is being written by a running platformd".into())
        }
        Err(RecoverError::Empty { .. }) => bad(partial, "is empty: nothing to recover".into()),
        Err(RecoverError::NotMcap { why, .. }) => {
            bad(partial, format!("is not an MCAP log: {why}"))
        }
        Err(RecoverError::Exists { path }) => bad(&path, "exists: not replaced".into()),
        Err(e) => Err(e.into()),
    }
}
