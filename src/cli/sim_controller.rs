//! `platformd sim-controller`: a virtual two-axis controller on a new pseudo-terminal.

use super::{print_stdout, stop_on_signals};
use format::axes::{AxisId, PerAxis};
use plan::input::{CommandLineError, InputError};
use std::process::ExitCode;
use std::time::Duration;
use stepper::virtual_controller::{
    LineTiming, PlantParams, VirtualStats, serve_sim_controller_with_plant,
};

/// The flags of `platformd sim-controller` (its help text is the variant's in `main.rs`).
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The two axes of the built-in platform it drives.
    #[arg(long, value_delimiter = ',', default_value = "level,lift")]
    axes: Vec<String>,
    /// Baud rate of the simulated line: every reply waits for the command's and its own
    /// bytes at 10 bits a byte (0: answer at once, as a bare pseudo-terminal does).
    #[arg(long, default_value_t = 115_200)]
    baud: u32,
    /// Time from a command's last byte to the reply's first, ms.
    #[arg(long, default_value_t = 0.0)]
    answer_ms: f64,
    /// A TOML file of `[plant.NAME]` tables (as in the platform config): the virtual plant
    /// behind the axes (backlash, compliance, dead band, pull-out; docs/sensor.md). The counter
    /// still reports the steps issued. Default: the ideal plant.
    #[arg(long, value_name = "FILE")]
    plant: Option<std::path::PathBuf>,
}

/// Runs it until SIGTERM or SIGINT; the pty's path is printed first.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let answer_latency = Duration::try_from_secs_f64(args.answer_ms / 1e3).map_err(|_| {
        CommandLineError::new(format!("--answer-ms must be >= 0 (got {})", args.answer_ms))
    })?;
    let line = (args.baud > 0).then_some(LineTiming {
        baud: args.baud,
        answer_latency,
    });
    let plant: PerAxis<PlantParams> = match &args.plant {
        Some(path) => plan::platform::plant::load_plant_file(path)?,
        None => PerAxis::default(),
    };
    let stop = stop_on_signals()?;
    let names: Vec<&str> = args.axes.iter().map(String::as_str).collect();
    let plant_of = |name: &str| {
        AxisId::from_name(name)
            .map(|id| plant[id])
            .unwrap_or_default()
    };
    let stats = serve_sim_controller_with_plant(&names, line, plant_of, &stop, |path| {
        let _ = print_stdout(&format!("{path}\n"));
    })
    .map_err(|e| InputError::file(std::path::Path::new("--axes"), e.to_string()))?;
    eprintln!("virtual controller stopped: {}", stats_text(&stats));
    Ok(ExitCode::SUCCESS)
}

/// A virtual controller's counters in plain words.
fn stats_text(s: &VirtualStats) -> String {
    format!(
        "{} commands ({} moves), {} replies, {} bad lines; injected: {} dropped, {} corrupted, {} delayed, {} ignored while stalled",
        s.commands,
        s.moves,
        s.replies,
        s.bad_lines,
        s.dropped,
        s.corrupted,
        s.delayed,
        s.ignored_while_stalled
    )
}
