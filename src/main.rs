//! `platformd`: the ship-motion platform daemon and its offline commands. The run lives in the
//! `daemon` library, the figures, sweeps and reports in `offline`; this binary parses the
//! command line and maps errors to exit statuses in one place.

use anyhow::Context;
use clap::{Parser, Subcommand, ValueEnum};
use daemon::input::{CommandLineError, InputError};
use daemon::outcome::ExitStatus;
use daemon::run_plan::RunPlan;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

#[derive(Parser, Debug)]
#[command(
    name = "platformd",
    version,
    about = "Reproduces a ship's motion in wind and waves on a 4-axis stepper platform"
)]
#[command(args_conflicts_with_subcommands = true)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    #[command(flatten)]
    run: RunArgs,
}

/// `platformd --profile P ...`: run the platform.
#[derive(clap::Args, Debug)]
struct RunArgs {
    /// Sea-state profile (TOML) to reproduce on the platform.
    #[arg(long, conflicts_with = "campaign")]
    profile: Option<PathBuf>,
    /// Campaign (TOML, see configs/campaigns/): its segments in one run and one log, cross-faded
    /// (docs/terminal.md).
    #[arg(long)]
    campaign: Option<PathBuf>,
    /// With --campaign: start at this segment (its label, or its number from 1).
    #[arg(long, requires = "campaign")]
    resume_at: Option<String>,
    /// With --simulate: run the simulated terminal on the ship-sensor feed and log its link
    /// status (the `[feed]` and `[terminal]` addresses are replaced by loopback ports of its own).
    #[arg(long)]
    sim_terminal: bool,
    /// Platform config (TOML, see configs/platform.toml); default: the built-in paper platform.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Run against built-in virtual controllers on pseudo-terminals.
    #[arg(long)]
    simulate: bool,
    /// With --simulate: run ticks back to back on simulated time.
    #[arg(long)]
    fast: bool,
    /// Sea time after which the motion ramps out and the platform parks, s (default: until stopped).
    #[arg(long, allow_negative_numbers = true)]
    duration_s: Option<f64>,
    /// Directory for the MCAP log (default: the config's, else $STATE_DIRECTORY, else ./logs).
    #[arg(long)]
    log_dir: Option<PathBuf>,
    /// With --simulate: inject a fault into a virtual controller, as CONTROLLER:KIND@SECONDS
    /// (a or b; stall, hang-up, drop, corrupt, delay, dead-switch; run time in s). Repeatable.
    #[arg(long, value_parser = daemon::runner::Injection::parse)]
    inject_fault: Vec<daemon::runner::Injection>,
    /// Skip homing (for benches): trust the controllers' counters as they are, even where the
    /// config homes an axis (`home = "lower-switch"`).
    #[arg(long)]
    no_home: bool,
    /// Serve the run live to Foxglove over its WebSocket protocol on ADDR (IP:PORT, or a port
    /// on 127.0.0.1; 0 picks one): the log's topics and a 3D model of the platform. Default:
    /// the config's `[live]`, else off.
    #[arg(long, value_name = "ADDR", value_parser = daemon::live::parse_addr)]
    live: Option<std::net::SocketAddr>,
    /// Say less on stderr: errors only, no start block or status line.
    #[arg(short, long, action = clap::ArgAction::Count, conflicts_with = "verbose")]
    quiet: u8,
    /// Say more on stderr: informational events too (RUST_LOG, when set, filters tracing).
    #[arg(short, long, action = clap::ArgAction::Count)]
    verbose: u8,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Plan a profile and print its components, sea statistics and scale fit.
    Plan {
        /// Sea-state profile (TOML).
        #[arg(long)]
        profile: PathBuf,
        /// Platform config (TOML) whose travel and limits the scale fit uses; default: the
        /// built-in paper platform.
        #[arg(long)]
        config: Option<PathBuf>,
        /// Output format.
        #[arg(long, value_enum, default_value_t = Format::Json)]
        format: Format,
    },
    /// Write the planned motion as CSV or Parquet, one row per sample from t = 0.
    Synth {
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
        /// compressed DOUBLE column per series).
        #[arg(long, value_enum, default_value_t = daemon::synth_cmd::Format::Csv)]
        format: daemon::synth_cmd::Format,
    },
    /// Serve a virtual two-axis controller on a new pseudo-terminal until stopped.
    SimController {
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
    },
    /// Write the `$` settings a GRBL controller needs for the axes it drives (EEPROM: only
    /// here, never when a run starts).
    GrblSetup {
        /// Platform config naming the controller, its port and `driver = "grbl"`.
        #[arg(long)]
        config: PathBuf,
        /// Which controller: a or b.
        #[arg(long)]
        controller: String,
    },
    /// Simulate the terminal under test: read the ship-sensor feed (NMEA over UDP), point with
    /// a lag and a beam half-angle, and send link status lines (JSON) back (docs/terminal.md).
    SimTerminal {
        /// Where to receive the feed (the `[feed] udp` destination); `IP:0` picks a port. The
        /// bound address is printed first on standard output as `feed IP:PORT`.
        #[arg(long)]
        feed_udp: std::net::SocketAddr,
        /// Where to send the status lines (the `[terminal] udp` listen address).
        #[arg(long)]
        status_udp: std::net::SocketAddr,
        /// Lag of the pointing compensation, s.
        #[arg(long, default_value_t = 0.1)]
        lag_s: f64,
        /// Beam half-angle, microradians.
        #[arg(long, default_value_t = 200.0)]
        beam_half_angle_urad: f64,
        /// Tracking jitter, microradians per axis (1 sigma).
        #[arg(long, default_value_t = 10.0)]
        jitter_urad: f64,
        /// Seed of the jitter.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Stop after this much wall time, s (default: until SIGTERM or SIGINT).
        #[arg(long)]
        duration_s: Option<f64>,
    },
    /// Reproduce the paper's figures from the model: PNG + CSV each, and figures.md.
    Figures(offline::FiguresArgs),
    /// Sweep wind and ship speed grades: amplitudes, scale factor, and whether the platform can run it.
    Sweep(offline::SweepArgs),
    /// Report on a logged run: plots of target, command and feedback, spectra, jitter, report.md.
    Report(offline::ReportArgs),
    /// Time the tick: a bare absolute-deadline loop and the daemon's own tick (virtual
    /// controllers over pseudo-terminals, real time) back to back, twice each (ABAB): wake-up
    /// lateness p50/p99/p99.9/max, missed ticks, and daemon/bare ratios.
    BenchTick {
        /// Tick rate, Hz (overrides the config's tick_hz).
        #[arg(long)]
        hz: f64,
        /// Length of each of the four runs, s.
        #[arg(long)]
        duration_s: f64,
        /// Platform config (TOML; its `[realtime]` table applies to both loops); default: built in.
        #[arg(long)]
        config: Option<PathBuf>,
        /// Sea-state profile the daemon runs; default: the built-in calm profile.
        #[arg(long)]
        profile: Option<PathBuf>,
        /// Output format.
        #[arg(long, value_enum, default_value_t = Format::Text)]
        format: Format,
        /// A/A: a second bare loop in the daemon's place (the machine's own spread).
        #[arg(long, hide = true)]
        control: bool,
    },
    /// Rebuild a complete, indexed .mcap from the .mcap.partial log of a killed run.
    Recover {
        /// The `.mcap.partial` to recover.
        partial: PathBuf,
        /// Write here (must not exist; default: the name without `.partial`, or
        /// NAME-recovered.mcap when that is taken).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Keep the `.partial` (default: removed once the new file is written and synced).
        #[arg(long)]
        keep: bool,
    },
    /// Print the shell completion script for SHELL (bash, zsh, fish, elvish, powershell).
    Completions {
        /// The shell to complete for.
        #[arg(value_enum)]
        shell: clap_complete::Shell,
    },
    /// Print the manual page (roff, section 1): `platformd man | man -l -`.
    Man,
}

#[derive(ValueEnum, Clone, Copy, Debug)]
enum Format {
    Json,
    Text,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(code) => code,
        Err(e) => {
            if closed_pipe(&e) {
                // The reader has all it wanted (`platformd plan | head`).
                return ExitCode::SUCCESS;
            }
            if let Some(input) = e.chain().find_map(|c| c.downcast_ref::<InputError>()) {
                eprintln!("error: {input}");
                return ExitStatus::BadInput.into();
            }
            if let Some(cli) = e.downcast_ref::<CommandLineError>() {
                eprintln!("error: {cli}");
                return ExitStatus::BadInput.into();
            }
            if let Some(c) = e.downcast_ref::<daemon::outcome::ControllerFailure>() {
                eprintln!("error: {c}");
                return ExitStatus::ControllerFault.into();
            }
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

/// True when `e` comes from writing to a pipe whose reader has gone (EPIPE).
fn closed_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
    })
}

/// Writes `text` to standard output and flushes it. A reader that closed the pipe
/// (`platformd plan | head`) is not an error: the output just ends, quietly.
fn print_stdout(text: &str) -> std::io::Result<()> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        r => r,
    }
}

/// The clap command that parses the command line; the man page and the completion scripts
/// are generated from it, so they cannot drift from the parser.
fn command() -> clap::Command {
    use clap::CommandFactory;
    Cli::command()
}

/// The manual page, roff (clap_mangen): the command and its options, then each subcommand
/// with its own options, the exit statuses and the files of the package.
fn man_page() -> std::io::Result<String> {
    let cmd = command();
    let mut out = Vec::new();
    let man = clap_mangen::Man::new(cmd.clone()).section("1");
    man.render_title(&mut out)?;
    man.render_name_section(&mut out)?;
    man.render_synopsis_section(&mut out)?;
    man.render_description_section(&mut out)?;
    man.render_options_section(&mut out)?;
    let mut text = String::from(".SH COMMANDS\n");
    for sub in cmd.get_subcommands().filter(|c| !c.is_hide_set()) {
        let about = sub.get_about().map(ToString::to_string).unwrap_or_default();
        text.push_str(&format!(
            ".SS \"platformd {}\"\n{}\n",
            sub.get_name(),
            roff_escape(&about)
        ));
        for arg in sub.get_arguments().filter(|a| !a.is_hide_set()) {
            let value = arg
                .get_value_names()
                .map(|v| v.iter().map(ToString::to_string).collect::<Vec<_>>())
                .unwrap_or_else(|| vec![arg.get_id().as_str().to_uppercase()])
                .join(" ");
            let takes = arg.get_action().takes_values();
            let flag = match arg.get_long() {
                Some(l) if takes => format!("\\fB\\-\\-{}\\fR \\fI{}\\fR", roff_escape(l), value),
                Some(l) => format!("\\fB\\-\\-{}\\fR", roff_escape(l)),
                None => format!("\\fI{value}\\fR"),
            };
            let help = arg.get_help().map(ToString::to_string).unwrap_or_default();
            text.push_str(&format!(".TP\n{flag}\n{}\n", roff_escape(&help)));
        }
    }
    out.extend_from_slice(text.as_bytes());
    out.extend_from_slice(EXIT_STATUS_ROFF.as_bytes());
    man.render_version_section(&mut out)?;
    String::from_utf8(out).map_err(std::io::Error::other)
}

/// The man page's EXIT STATUS and FILES sections (docs/daemon.md has the same table).
const EXIT_STATUS_ROFF: &str = r#".SH "EXIT STATUS"
.TP
\fB0\fR
done: parked at neutral, axes stopped, log complete (or an offline command succeeded)
.TP
\fB1\fR
an unexpected error (the message says what)
.TP
\fB2\fR
bad input: profile, config or command line; nothing started, no log
.TP
\fB3\fR
controller fault: axes emergency-stopped, log complete with the fault event
.TP
\fB4\fR
log fault: the motion was ramped out and parked first
.TP
\fB5\fR
stopped at once by a second signal (not parked)
.SH FILES
.TP
\fI/etc/platformd/\fR
profiles and the platform config the systemd unit runs (storm.toml, platform.toml)
.TP
\fI/var/lib/platformd/\fR
the MCAP logs of the service (StateDirectory)
.TP
\fI/usr/share/doc/platformd/\fR
README.md, docs/ and the example configs
"#;

/// `text` with roff's special characters escaped (backslash, a leading dot or quote).
fn roff_escape(text: &str) -> String {
    let t = text.replace('\\', "\\e").replace('-', "\\-");
    match t.chars().next() {
        Some('.' | '\'') => format!("\\&{t}"),
        _ => t,
    }
}

/// A virtual controller's counters in plain words.
fn virtual_stats_text(s: &stepper::virtual_controller::VirtualStats) -> String {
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

/// An offline tool's outcome; its bad input stays an [`InputError`] (exit 2).
fn offline_done(r: offline::Result<()>) -> anyhow::Result<ExitCode> {
    match r {
        Ok(()) => Ok(ExitCode::SUCCESS),
        Err(offline::OfflineError::Input(e)) => Err(e.into()),
        Err(e) => Err(e.into()),
    }
}

/// `platformd recover`: a file that is missing, not MCAP, in use, empty or in the way is bad
/// input (exit 2); a failed write is an error (exit 1).
fn recover(
    partial: &std::path::Path,
    out: Option<PathBuf>,
    keep: bool,
) -> anyhow::Result<ExitCode> {
    use daemon::log::{RecoverError, chain};
    let options = daemon::log::RecoverOptions {
        out,
        keep_source: keep,
    };
    let bad = |file: &std::path::Path, m: String| Err(InputError::file(file, m).into());
    match daemon::log::recover_with(partial, &options) {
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

/// `platformd sim-terminal`: bad options and an address that cannot be bound are bad input
/// (exit 2).
fn sim_terminal(
    feed_udp: std::net::SocketAddr,
    status_udp: std::net::SocketAddr,
    lag_s: f64,
    beam_half_angle_urad: f64,
    jitter_urad: f64,
    seed: u64,
    duration_s: Option<f64>,
) -> anyhow::Result<ExitCode> {
    use daemon::terminal::sim;
    let bad = |m: String| Err(CommandLineError::new(m).into());
    if !(lag_s.is_finite() && (0.0..=10.0).contains(&lag_s)) {
        return bad(format!("--lag-s {lag_s} is out of range: allowed 0 ..= 10"));
    }
    if !(beam_half_angle_urad.is_finite() && beam_half_angle_urad > 0.0) {
        return bad(format!(
            "--beam-half-angle-urad {beam_half_angle_urad} is out of range: allowed > 0"
        ));
    }
    if !(jitter_urad.is_finite() && jitter_urad >= 0.0) {
        return bad(format!(
            "--jitter-urad {jitter_urad} is out of range: allowed >= 0"
        ));
    }
    let duration = match duration_s {
        None => None,
        Some(d) => match Duration::try_from_secs_f64(d) {
            Ok(d) => Some(d),
            Err(_) => return bad(format!("--duration-s {d} is out of range: allowed >= 0")),
        },
    };
    let feed = match std::net::UdpSocket::bind(feed_udp) {
        Ok(s) => s,
        Err(e) => return bad(format!("--feed-udp {feed_udp}: cannot bind: {e}")),
    };
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGTERM, signal_hook::consts::SIGINT] {
        signal_hook::flag::register(sig, stop.clone()).context("cannot install signal handlers")?;
    }
    {
        use std::io::Write;
        println!("feed {}", feed.local_addr()?);
        let _ = std::io::stdout().flush();
    }
    let config = sim::SimTerminalConfig {
        lag_s,
        beam_half_angle_rad: beam_half_angle_urad * 1e-6,
        jitter_rad: jitter_urad * 1e-6,
        seed,
        ..sim::SimTerminalConfig::default()
    };
    let stats = sim::serve(&feed, status_udp, config, &stop, duration)
        .context("the simulated terminal stopped")?;
    eprintln!("simulated terminal stopped: {stats:?}");
    Ok(ExitCode::SUCCESS)
}

fn run(cli: Cli) -> anyhow::Result<ExitCode> {
    match cli.command {
        None => {
            if cli.run.profile.is_none() && cli.run.campaign.is_none() {
                use clap::CommandFactory;
                Cli::command().print_help()?;
                eprintln!(
                    "\nerror: give --profile PROFILE or --campaign CAMPAIGN to run, or a command"
                );
                return Ok(ExitStatus::BadInput.into());
            }
            let opts = daemon::runner::RunOptions {
                profile: cli.run.profile.unwrap_or_default(),
                campaign: cli.run.campaign,
                resume_at: cli.run.resume_at,
                sim_terminal: cli.run.sim_terminal,
                config: cli.run.config,
                simulate: cli.run.simulate,
                fast: cli.run.fast,
                duration_s: cli.run.duration_s,
                log_dir: cli.run.log_dir,
                inject: cli.run.inject_fault,
                no_home: cli.run.no_home,
                live: cli.run.live,
                verbosity: daemon::console::Verbosity::from_flags(cli.run.quiet, cli.run.verbose),
            };
            daemon::console::init_tracing(opts.verbosity);
            let flags = daemon::runner::StopFlags::install()?;
            let outcome = daemon::runner::run(&opts, flags)?;
            print_stdout(&outcome.summary.to_text())?;
            Ok(outcome.exit().into())
        }
        Some(Command::SimController {
            axes,
            baud,
            answer_ms,
        }) => {
            let answer_latency = Duration::try_from_secs_f64(answer_ms / 1e3).map_err(|_| {
                CommandLineError::new(format!("--answer-ms must be >= 0 (got {answer_ms})"))
            })?;
            let line = (baud > 0).then_some(stepper::virtual_controller::LineTiming {
                baud,
                answer_latency,
            });
            let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
            for sig in [signal_hook::consts::SIGTERM, signal_hook::consts::SIGINT] {
                signal_hook::flag::register(sig, stop.clone())
                    .context("cannot install signal handlers")?;
            }
            let names: Vec<&str> = axes.iter().map(String::as_str).collect();
            let stats =
                stepper::virtual_controller::serve_sim_controller(&names, line, &stop, |path| {
                    let _ = print_stdout(&format!("{path}\n"));
                })
                .map_err(|e| InputError::file(std::path::Path::new("--axes"), e.to_string()))?;
            eprintln!("virtual controller stopped: {}", virtual_stats_text(&stats));
            Ok(ExitCode::SUCCESS)
        }
        Some(Command::SimTerminal {
            feed_udp,
            status_udp,
            lag_s,
            beam_half_angle_urad,
            jitter_urad,
            seed,
            duration_s,
        }) => sim_terminal(
            feed_udp,
            status_udp,
            lag_s,
            beam_half_angle_urad,
            jitter_urad,
            seed,
            duration_s,
        ),
        Some(Command::Plan {
            profile,
            config,
            format,
        }) => {
            let plan = RunPlan::load(&profile, config.as_deref())?;
            match format {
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
        Some(Command::Synth {
            profile,
            config,
            duration_s,
            rate_hz,
            out,
            format,
        }) => {
            daemon::synth_cmd::run(
                &profile,
                config.as_deref(),
                duration_s,
                rate_hz,
                out.as_deref(),
                format,
            )?;
            Ok(ExitCode::SUCCESS)
        }
        Some(Command::GrblSetup { config, controller }) => {
            let lines = daemon::grbl_setup::grbl_setup(&config, &controller)?;
            if lines.is_empty() {
                print_stdout(&format!(
                    "controller {controller}: GRBL settings already right, nothing written\n"
                ))?;
            }
            for l in &lines {
                print_stdout(&format!("{l}\n"))?;
            }
            Ok(ExitCode::SUCCESS)
        }
        Some(Command::Figures(args)) => offline_done(offline::figures::run(&args)),
        Some(Command::Sweep(args)) => offline_done(offline::sweep::run(&args)),
        Some(Command::Report(args)) => offline_done(offline::report::run(&args)),
        Some(Command::Recover { partial, out, keep }) => recover(&partial, out, keep),
        Some(Command::BenchTick {
            hz,
            duration_s,
            config,
            profile,
            format,
            control,
        }) => {
            let report = daemon::bench_tick::run(&daemon::bench_tick::BenchOptions {
                hz,
                duration_s,
                config,
                profile,
                control,
            })?;
            match format {
                Format::Json => println!("{}", serde_json::to_string_pretty(&report.to_json())?),
                Format::Text => print!("{}", report.to_text()),
            }
            // A daemon run that faulted is reported above; the status says so too.
            Ok(if report.daemon_parked() {
                ExitCode::SUCCESS
            } else {
                ExitStatus::ControllerFault.into()
            })
        }
        Some(Command::Completions { shell }) => {
            let mut script = Vec::new();
            clap_complete::generate(shell, &mut command(), "platformd", &mut script);
            print_stdout(&String::from_utf8_lossy(&script))?;
            Ok(ExitCode::SUCCESS)
        }
        Some(Command::Man) => {
            print_stdout(&man_page()?)?;
            Ok(ExitCode::SUCCESS)
        }
    }
}
