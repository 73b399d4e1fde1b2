//! `platformd completions SHELL`: the shell completion script, generated from the parser.

use super::print_stdout;
use std::process::ExitCode;

/// The flags of `platformd completions` (its help text is the variant's in `main.rs`).
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The shell to complete for.
    #[arg(value_enum)]
    shell: clap_complete::Shell,
}

/// Runs it.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let mut script = Vec::new();
    clap_complete::generate(args.shell, &mut crate::command(), "platformd", &mut script);
    print_stdout(&String::from_utf8_lossy(&script))?;
    Ok(ExitCode::SUCCESS)
}
