//! `platformd sim-terminal`: the simulated terminal under test on the feed and status ports.

use super::stop_on_signals;
use anyhow::Context;
use plan::input::CommandLineError;
use rig::terminal::sim;
use std::net::{SocketAddr, UdpSocket};
use std::process::ExitCode;
use std::time::Duration;

/// The flags of `platformd sim-terminal` (its help text is the variant's in `main.rs`).
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Where to receive the feed (the `[feed] udp` destination); `IP:0` picks a port. The
    /// bound address is printed first on standard output as `feed IP:PORT`.
    #[arg(long)]
    feed_udp: SocketAddr,
    /// Where to send the status lines (the `[terminal] udp` listen address).
    #[arg(long)]
    status_udp: SocketAddr,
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
}

/// Runs it: bad options and an address that cannot be bound are bad input (exit 2).
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let bad = |m: String| Err(CommandLineError::new(m).into());
    let Args {
        feed_udp,
        status_udp,
        lag_s,
        beam_half_angle_urad,
        jitter_urad,
        seed,
        duration_s,
    } = args;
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
    let feed = match UdpSocket::bind(feed_udp) {
        Ok(s) => s,
        Err(e) => return bad(format!("--feed-udp {feed_udp}: cannot bind: {e}")),
    };
    let stop = stop_on_signals()?;
    super::print_stdout(&format!("feed {}\n", feed.local_addr()?))?;
    let config = sim::SimTerminalConfig {
        lag_s,
        beam_half_angle_rad: beam_half_angle_urad * 1e-6,
        jitter_rad: jitter_urad * 1e-6,
        seed,
        ..sim::SimTerminalConfig::default()
    };
    let stats = sim::serve(&feed, status_udp, config, &stop, duration)
        .context("the simulated terminal stopped")?;
    eprintln!(
        "simulated terminal stopped: {} datagrams ({} PASHR, {} HEHDT, {} not valid sentences), {} status lines sent ({} up)",
        stats.datagrams, stats.pashr, stats.hdt, stats.bad, stats.statuses, stats.up
    );
    Ok(ExitCode::SUCCESS)
}
