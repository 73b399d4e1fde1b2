//! `platformd bench-tick`: the daemon's tick timing measured against a bare absolute-deadline
//! loop on the same machine, in the same invocation.
//!
//! Four runs back to back, ABAB: the **bare** loop (sleep to `start + n period` on
//! [`SystemClock`], read the clock, nothing else), then the **daemon** tick (the real
//! [`Runner`] with `--simulate` virtual controllers over pseudo-terminals, paced at their baud
//! rates, in real time, logging to a temporary directory), then both again. Each run lasts the
//! requested duration (the daemon's ramps are shortened to a quarter of it at most, and its
//! park adds a little). Both loops measure the same two things the same way: the **lateness**
//! of each wake-up (wake-up time minus the tick's absolute deadline, 1 us bins, the daemon's
//! `/tick` `wake_jitter_ns`) and the **missed ticks** (deadlines passed by a whole period before
//! the loop woke: skipped and counted, ros2_control's policy). Ratios are daemon over bare,
//! pair by pair (run 2 over run 1, run 4 over run 3); missed ticks compare as rates per
//! deadline.
//!
//! Every loop runs on a fresh thread that first applies the config's `[realtime]`
//! ([`crate::realtime::apply`]) and whose settings end with it; the daemon's thread starts its
//! virtual controllers and logger before that, as `platformd --simulate` does, so only the tick
//! thread is real-time. Both loops' clocks start at their first tick, so the daemon's
//! connection time is not counted as missed ticks (a real run counts it).
//!
//! With `control` (`--control`, hidden) a second bare loop, [`LoopKind::Control`], takes the
//! daemon's place: an A/A run whose ratios show how far two identical loops differ on this
//! machine at this moment, the noise floor against which a daemon/bare ratio is read.

use crate::config::Config;
use crate::log::Logger;
use crate::options::StopFlags;
use crate::outcome::Ending;
use crate::realtime::RealtimeReport;
use crate::runner::{Runner, open_drivers};
use crate::setup::Setup;
use crate::sim::Simulation;
use crate::stats::Histogram;
use anyhow::Context;
use plan::profile::Profile;
use plan::run_plan::RunPlan;
use std::path::{Path, PathBuf};
use std::sync::{Arc, OnceLock};
use std::time::Duration;
use stepper::clock::{Clock, SystemClock};

/// The profile the daemon runs when none is given: `configs/calm.toml`, built in.
pub const BUILTIN_PROFILE: &str = include_str!("../../../configs/calm.toml");

/// Stack of each loop's thread, bytes (the main thread's usual 8 MiB, as the daemon's tick has).
const LOOP_STACK_BYTES: usize = 8 << 20;

/// What `platformd bench-tick` was asked.
#[derive(Debug, Clone)]
pub struct BenchOptions {
    /// Tick rate, Hz (overrides the config's `tick_hz`).
    pub hz: f64,
    /// Length of each of the four runs, s.
    pub duration_s: f64,
    /// Platform config (None: built in).
    pub config: Option<PathBuf>,
    /// Sea-state profile the daemon runs (None: [`BUILTIN_PROFILE`]).
    pub profile: Option<PathBuf>,
    /// Run a second bare loop ([`LoopKind::Control`]) in the daemon's place: A/A.
    pub control: bool,
}

/// Which loop a run timed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LoopKind {
    /// Sleep to the deadline and read the clock, nothing else.
    Bare,
    /// The daemon's runner with virtual controllers.
    Daemon,
    /// The bare loop again, in the daemon's place (`control`): the machine's own spread.
    Control,
}

impl LoopKind {
    /// `bare` or `daemon`.
    pub fn name(self) -> &'static str {
        match self {
            LoopKind::Bare => "bare",
            LoopKind::Daemon => "daemon",
            LoopKind::Control => "control",
        }
    }
}

/// Wake-up lateness percentiles of one run, ns (upper edges of 1 us bins; the maximum exact).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Lateness {
    /// Median, ns.
    pub p50_ns: u64,
    /// 99th percentile, ns.
    pub p99_ns: u64,
    /// 99.9th percentile, ns.
    pub p99_9_ns: u64,
    /// Largest, ns.
    pub max_ns: u64,
}

impl Lateness {
    fn of(h: &Histogram) -> Lateness {
        Lateness {
            p50_ns: h.quantile_ns(0.5),
            p99_ns: h.quantile_ns(0.99),
            p99_9_ns: h.quantile_ns(0.999),
            max_ns: h.max_ns(),
        }
    }

    /// The four figures in the order p50, p99, p99.9, max, ns.
    pub fn figures(&self) -> [u64; 4] {
        [self.p50_ns, self.p99_ns, self.p99_9_ns, self.max_ns]
    }
}

/// One timed run.
#[derive(Debug, Clone, PartialEq)]
pub struct LoopRun {
    /// Which loop.
    pub kind: LoopKind,
    /// Ticks run (each one wake-up measured).
    pub ticks: u64,
    /// Ticks skipped because their deadline had passed by a whole period.
    pub missed_ticks: u64,
    /// Wake-up lateness.
    pub lateness: Lateness,
    /// Wall time of the loop, s.
    pub wall_s: f64,
    /// Daemon only: retransmissions on both links.
    pub retransmits: Option<u64>,
    /// Daemon only: how the run ended ([`Ending::Parked`] when all went well).
    pub ending: Option<Ending>,
    /// Daemon only: connections tried before one succeeded (1 when the first did).
    pub connect_attempts: Option<u32>,
}

impl LoopRun {
    /// Deadlines that came due: ticks run plus ticks missed.
    pub fn deadlines(&self) -> u64 {
        self.ticks + self.missed_ticks
    }

    /// Missed ticks per deadline.
    pub fn missed_rate(&self) -> f64 {
        self.missed_ticks as f64 / self.deadlines().max(1) as f64
    }
}

/// Daemon over bare for one ABAB pair.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ratio {
    /// Lateness ratios p50, p99, p99.9, max (None where the bare figure is 0).
    pub lateness: [Option<f64>; 4],
    /// Missed-tick rate ratio (None where the bare loop missed none).
    pub missed: Option<f64>,
}

/// The whole benchmark.
#[derive(Debug, Clone)]
pub struct BenchReport {
    /// Tick rate, Hz.
    pub hz: f64,
    /// Length of each run, s.
    pub duration_s: f64,
    /// The platform config's path (None: built in).
    pub config: Option<PathBuf>,
    /// The profile's name.
    pub profile: String,
    /// Start, Unix time, s.
    pub start_unix_s: u64,
    /// `/proc/loadavg`'s 1, 5 and 15 minute load averages at the start and at the end.
    pub load_average: [Option<[f64; 3]>; 2],
    /// What `[realtime]` did on the loops' threads (the first run's; they all apply the same).
    pub realtime: RealtimeReport,
    /// The four runs in order: bare, daemon, bare, daemon (control in the daemon's place with
    /// `control`).
    pub runs: Vec<LoopRun>,
}

/// What a loop's thread hands back: its run and what `[realtime]` did there.
type RunResult = anyhow::Result<(LoopRun, RealtimeReport)>;

/// The system clock, started at its first reading: a loop's tick 0 is due when the loop
/// starts.
#[derive(Debug, Default)]
struct StartsAtFirstUse(OnceLock<SystemClock>);

impl Clock for StartsAtFirstUse {
    fn now(&self) -> Duration {
        self.0.get_or_init(SystemClock::start).now()
    }
    fn sleep_until(&self, deadline: Duration) {
        self.0.get_or_init(SystemClock::start).sleep_until(deadline)
    }
}

/// Checks the options, plans once, and times the four runs. Bad input (options, config,
/// profile, a tick rate the platform cannot be planned at) is an
/// [`InputError`](plan::input::InputError) or
/// [`CommandLineError`](plan::input::CommandLineError) (exit status 2).
pub fn run(opts: &BenchOptions) -> anyhow::Result<BenchReport> {
    use plan::input::CommandLineError as E;
    if !(opts.duration_s.is_finite() && opts.duration_s > 0.0 && opts.duration_s <= 86_400.0) {
        return Err(E::new(format!(
            "--duration-s {} is out of range: allowed 0 < duration <= 86400",
            opts.duration_s
        ))
        .into());
    }
    let period =
        crate::setup::tick_period(opts.hz).map_err(|m| E::new(format!("--hz {}: {m}", opts.hz)))?;
    let mut config = match &opts.config {
        Some(p) => Config::load(p)?,
        None => Config::builtin(),
    };
    config.tick_hz = opts.hz;
    config.ramp_s = config.ramp_s.min(opts.duration_s / 4.0);
    let profile = match &opts.profile {
        Some(p) => Profile::load(p)?,
        None => Profile::parse(Path::new("(built-in calm profile)"), BUILTIN_PROFILE)?,
    };
    let mut setup = Setup::new(&config)?;
    // A bench of the tick: no homing phase (the run's `--no-home`).
    setup.homing = crate::homing::Homing::none();
    let plan = RunPlan::new(profile, config.platform.clone())?;
    let log_dir = std::env::temp_dir().join(format!("platformd-bench-tick-{}", std::process::id()));
    let start_unix_s = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let load_start = load_average();
    let mut runs = Vec::with_capacity(4);
    let mut realtime = None;
    let other = if opts.control {
        LoopKind::Control
    } else {
        LoopKind::Daemon
    };
    for kind in [LoopKind::Bare, other, LoopKind::Bare, other] {
        let duration = Duration::from_secs_f64(opts.duration_s);
        let rt = config.realtime;
        let job: Box<dyn FnOnce() -> RunResult + Send> = match kind {
            LoopKind::Bare | LoopKind::Control => Box::new(move || {
                let report = crate::realtime::apply(&rt);
                let mut run = bare_loop(period, duration);
                run.kind = kind;
                Ok((run, report))
            }),
            LoopKind::Daemon => {
                let (plan, setup, config, dir) =
                    (plan.clone(), setup.clone(), config.clone(), log_dir.clone());
                Box::new(move || daemon_loop(plan, setup, &config, &dir, duration))
            }
        };
        let (run, report) = std::thread::Builder::new()
            .name(format!("bench-{}", kind.name()))
            .stack_size(LOOP_STACK_BYTES)
            .spawn(job)
            .context("cannot start a loop thread")?
            .join()
            .map_err(|_| anyhow::anyhow!("the {} loop panicked", kind.name()))??;
        realtime.get_or_insert(report);
        runs.push(run);
    }
    let _ = std::fs::remove_dir_all(&log_dir);
    Ok(BenchReport {
        hz: opts.hz,
        duration_s: opts.duration_s,
        config: opts.config.clone(),
        profile: plan.profile.name.clone(),
        start_unix_s,
        load_average: [load_start, load_average()],
        realtime: realtime.unwrap_or_default(),
        runs,
    })
}

/// The bare loop: absolute deadlines from the first tick, skip and count as the runner does.
fn bare_loop(period: Duration, duration: Duration) -> LoopRun {
    let clock = StartsAtFirstUse::default();
    let mut lateness = Histogram::new(20_000, 1_000);
    let period_ns = period.as_nanos().max(1);
    let end = duration.as_nanos();
    let last = end / period_ns;
    let (mut n, mut ticks, mut missed) = (0u128, 0u64, 0u64);
    while n <= last {
        let mut deadline = n * period_ns;
        clock.sleep_until(from_ns(deadline));
        let mut wake = clock.now().as_nanos();
        // Deadlines past the run's end are not counted.
        let skipped = (wake.saturating_sub(deadline) / period_ns).min(last + 1 - n);
        if skipped > 0 {
            missed += skipped as u64;
            n += skipped;
            if n > last {
                break;
            }
            deadline = n * period_ns;
            wake = clock.now().as_nanos();
        }
        lateness.add(i64::try_from(wake).unwrap_or(i64::MAX) - deadline as i64);
        ticks += 1;
        n += 1;
    }
    LoopRun {
        kind: LoopKind::Bare,
        ticks,
        missed_ticks: missed,
        lateness: Lateness::of(&lateness),
        wall_s: clock.now().as_secs_f64(),
        retransmits: None,
        ending: None,
        connect_attempts: None,
    }
}

fn from_ns(ns: u128) -> Duration {
    Duration::from_nanos(u64::try_from(ns).unwrap_or(u64::MAX))
}

/// The daemon's tick: virtual controllers on ptys (paced), the logger, the real runner; this
/// thread applies `[realtime]` once they run, then runs the ticks. The run phase is what is
/// left of `duration` after the two ramps (each at most a quarter of it).
fn daemon_loop(
    plan: RunPlan,
    setup: Setup,
    config: &Config,
    log_dir: &Path,
    duration: Duration,
) -> RunResult {
    let ramps = 2.0 * setup.ramp_s;
    let run_s = (duration.as_secs_f64() - ramps).max(0.0);
    // Connecting is not what is timed: it uses the tick's reply timeouts (1 ms or less per
    // attempt at 1 kHz), which a stall of a loaded machine can exceed, so a failed connection
    // is tried again from scratch (new controllers, new log), and the report counts the tries.
    let mut attempt = 0;
    let (sim, logger, runner) = loop {
        attempt += 1;
        match connect(&plan, &setup, config, log_dir, run_s) {
            Ok(c) => break c,
            Err(e) if attempt < CONNECT_ATTEMPTS => {
                eprintln!("bench-tick: attempt {attempt} to connect failed ({e:#}); trying again");
            }
            Err(e) => return Err(e),
        }
    };
    let report = crate::realtime::apply(&config.realtime);
    // As a run does (runner::start): the simulation's own threads below the tick thread.
    let _ = crate::realtime::lower_helpers();
    let started = std::time::Instant::now();
    let summary = runner.run();
    let wall_s = started.elapsed().as_secs_f64();
    let finished = logger.finish();
    sim.stop();
    if let Ok(o) = finished {
        let _ = std::fs::remove_file(o.path);
    }
    Ok((
        LoopRun {
            kind: LoopKind::Daemon,
            ticks: summary.ticks,
            missed_ticks: summary.missed_ticks,
            lateness: Lateness::of(&summary.jitter),
            wall_s,
            retransmits: Some(summary.retransmits),
            ending: Some(summary.ending),
            connect_attempts: Some(attempt),
        },
        report,
    ))
}

/// How often [`daemon_loop`] tries to connect before it gives up.
const CONNECT_ATTEMPTS: u32 = 3;

/// A connected daemon run, as `platformd --simulate` starts one.
type Connected = (
    Simulation,
    Logger,
    Runner<StartsAtFirstUse, Box<dyn stepper::driver::Driver + Send>>,
);

/// Virtual controllers, the logger and the runner connected to them.
fn connect(
    plan: &RunPlan,
    setup: &Setup,
    config: &Config,
    log_dir: &Path,
    run_s: f64,
) -> anyhow::Result<Connected> {
    let sim = Simulation::start(&setup.axes, Simulation::paced(setup), None)?;
    let info = crate::runner::run_info(plan, config, format::RunMode::Simulate);
    let logger = Logger::start(log_dir, info, config.queue_ticks, false)?;
    // The virtual controllers speak the native protocol: no driver takes this clock.
    let driver_clock: stepper::clock::SharedClock = Arc::new(stepper::clock::SystemClock::start());
    let drivers = open_drivers(
        setup,
        &sim.paths,
        crate::runner::Peers::Virtual { fast: false },
        &driver_clock,
    )?;
    let runner = Runner::connect(
        plan.clone(),
        setup.clone(),
        drivers,
        StartsAtFirstUse::default(),
        logger.sender().clone(),
        Arc::new(StopFlags::default()),
        Some(run_s),
    )?;
    Ok((sim, logger, runner))
}

/// `/proc/loadavg`'s three load averages (None where it cannot be read).
pub fn load_average() -> Option<[f64; 3]> {
    let text = std::fs::read_to_string("/proc/loadavg").ok()?;
    let mut it = text.split_whitespace().map(|v| v.parse::<f64>().ok());
    Some([it.next()??, it.next()??, it.next()??])
}

fn ratio(daemon: f64, bare: f64) -> Option<f64> {
    (bare > 0.0).then(|| daemon / bare)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    match v.len() {
        0 => f64::NAN,
        n if n % 2 == 1 => v[n / 2],
        n => (v[n / 2 - 1] + v[n / 2]) / 2.0,
    }
}

/// Names of the four lateness figures, as the JSON spells them.
pub const FIGURES: [&str; 4] = ["p50", "p99", "p99_9", "max"];

impl BenchReport {
    /// The runs of one loop, in order.
    pub fn of(&self, kind: LoopKind) -> impl Iterator<Item = &LoopRun> {
        self.runs.iter().filter(move |r| r.kind == kind)
    }

    /// The loop in the daemon's place: [`LoopKind::Daemon`], or [`LoopKind::Control`] in an
    /// A/A run.
    pub fn other(&self) -> LoopKind {
        if self.of(LoopKind::Control).next().is_some() {
            LoopKind::Control
        } else {
            LoopKind::Daemon
        }
    }

    /// Daemon (or control) over bare for each ABAB pair (run 2 / run 1, run 4 / run 3).
    pub fn pair_ratios(&self) -> Vec<Ratio> {
        self.of(LoopKind::Bare)
            .zip(self.of(self.other()))
            .map(|(b, d)| {
                let (bf, df) = (b.lateness.figures(), d.lateness.figures());
                Ratio {
                    lateness: std::array::from_fn(|i| ratio(df[i] as f64, bf[i] as f64)),
                    missed: ratio(d.missed_rate(), b.missed_rate()),
                }
            })
            .collect()
    }

    /// Median over a loop's runs of lateness figure `i` (0 = p50 .. 3 = max), ns.
    fn median_figure(&self, kind: LoopKind, i: usize) -> f64 {
        median(
            self.of(kind)
                .map(|r| r.lateness.figures()[i] as f64)
                .collect(),
        )
    }

    /// Whether every daemon run parked (its controllers answered to the end).
    pub fn daemon_parked(&self) -> bool {
        self.of(LoopKind::Daemon)
            .all(|r| r.ending.as_ref().is_none_or(|e| *e == Ending::Parked))
    }

    /// The report as JSON: options, load averages, realtime, every run (lateness in us), the
    /// pair ratios, and per loop the min / median / max over its runs.
    pub fn to_json(&self) -> serde_json::Value {
        use serde_json::json;
        let us = |ns: u64| ns as f64 / 1e3;
        let runs: Vec<_> = self
            .runs
            .iter()
            .enumerate()
            .map(|(i, r)| {
                let f = r.lateness.figures();
                let mut v = json!({
                    "run": i + 1,
                    "loop": r.kind.name(),
                    "ticks": r.ticks,
                    "missed_ticks": r.missed_ticks,
                    "deadlines": r.deadlines(),
                    "wall_s": r.wall_s,
                    "lateness_us": {
                        "p50": us(f[0]), "p99": us(f[1]), "p99_9": us(f[2]), "max": us(f[3]),
                    },
                });
                if let Some(rt) = r.retransmits {
                    v["retransmits"] = json!(rt);
                }
                if let Some(e) = &r.ending {
                    v["ending"] = json!(e.to_string());
                }
                if let Some(a) = r.connect_attempts {
                    v["connect_attempts"] = json!(a);
                }
                v
            })
            .collect();
        let ratios: Vec<_> = self
            .pair_ratios()
            .iter()
            .map(|r| {
                json!({
                    "lateness": {
                        "p50": r.lateness[0], "p99": r.lateness[1],
                        "p99_9": r.lateness[2], "max": r.lateness[3],
                    },
                    "missed_ticks": r.missed,
                })
            })
            .collect();
        let spread = |kind: LoopKind| {
            let mut m = serde_json::Map::new();
            for (i, name) in FIGURES.iter().enumerate() {
                let v: Vec<f64> = self.of(kind).map(|r| us(r.lateness.figures()[i])).collect();
                m.insert(format!("lateness_{name}_us"), min_median_max(v));
            }
            let missed: Vec<f64> = self.of(kind).map(|r| r.missed_ticks as f64).collect();
            m.insert("missed_ticks".into(), min_median_max(missed));
            serde_json::Value::Object(m)
        };
        let mut j = json!({
            "hz": self.hz,
            "duration_s": self.duration_s,
            "config": self.config.as_ref().map(|p| p.display().to_string()),
            "profile": self.profile,
            "start_unix_s": self.start_unix_s,
            "load_average": {"start": self.load_average[0], "end": self.load_average[1]},
            "realtime": {"applied": self.realtime.applied, "warning": self.realtime.warning},
            "runs": runs,
            "ratios": ratios,
            "bare": spread(LoopKind::Bare),
            "daemon": spread(LoopKind::Daemon),
        });
        if self.other() == LoopKind::Control {
            j["control"] = spread(LoopKind::Control);
        }
        j
    }

    /// The report as a table for a person.
    pub fn to_text(&self) -> String {
        let mut s = String::new();
        self.write_header(&mut s);
        self.write_runs(&mut s);
        self.write_ratios(&mut s);
        self.write_notes(&mut s);
        s
    }

    /// The report's first lines: rate, runs, config, profile, start, load, realtime.
    fn write_header(&self, s: &mut String) {
        use std::fmt::Write;
        let load = |l: &Option<[f64; 3]>| {
            l.map_or("unknown".into(), |[a, b, c]| {
                format!("{a:.2} {b:.2} {c:.2}")
            })
        };
        let _ = writeln!(
            s,
            "bench-tick: {} Hz, {} s per run, bare loop and {} back to back (ABAB)",
            self.hz,
            self.duration_s,
            match self.other() {
                LoopKind::Control => "a second bare loop (control)",
                _ => "daemon tick",
            }
        );
        let _ = writeln!(
            s,
            "config {}, profile {}, {}",
            self.config
                .as_ref()
                .map_or("(built in)".into(), |p| p.display().to_string()),
            self.profile,
            crate::log::utc_stamp(self.start_unix_s)
        );
        let _ = writeln!(
            s,
            "load average {} at the start, {} at the end (1, 5, 15 min)",
            load(&self.load_average[0]),
            load(&self.load_average[1])
        );
        let rt = if self.realtime.applied.is_empty() {
            "off".to_owned()
        } else {
            self.realtime.applied.join(", ")
        };
        let _ = writeln!(s, "realtime: {rt}");
        if let Some(w) = &self.realtime.warning {
            let _ = writeln!(s, "warning: {w}");
        }
    }

    /// One line per run: its deadlines, misses, lateness figures and retransmits.
    fn write_runs(&self, s: &mut String) {
        use std::fmt::Write;
        let _ = writeln!(
            s,
            "\nrun  loop     deadlines  missed   p50 us   p99 us  p99.9 us    max us  retransmits"
        );
        for (i, r) in self.runs.iter().enumerate() {
            let f = r.lateness.figures().map(|ns| ns as f64 / 1e3);
            let _ = writeln!(
                s,
                "{:<4} {:<7} {:>10} {:>7} {:>8.1} {:>8.1} {:>9.1} {:>9.1}  {}",
                i + 1,
                r.kind.name(),
                r.deadlines(),
                r.missed_ticks,
                f[0],
                f[1],
                f[2],
                f[3],
                r.retransmits.map_or("-".into(), |n| n.to_string())
            );
        }
    }

    /// The other loop's lateness over the bare loop's, pair by pair and by medians.
    fn write_ratios(&self, s: &mut String) {
        use std::fmt::Write;
        let show = |r: Option<f64>| r.map_or("-".to_owned(), |v| format!("{v:.2}"));
        let _ = writeln!(
            s,
            "\n{:<13} p50     p99     p99.9   max     missed/deadline",
            format!("{}/bare", self.other().name())
        );
        for (i, r) in self.pair_ratios().iter().enumerate() {
            let _ = writeln!(
                s,
                "runs {}/{}     {:<7} {:<7} {:<7} {:<7} {}",
                2 * i + 2,
                2 * i + 1,
                show(r.lateness[0]),
                show(r.lateness[1]),
                show(r.lateness[2]),
                show(r.lateness[3]),
                show(r.missed)
            );
        }
        let medians: Vec<String> = (0..4)
            .map(|i| {
                show(ratio(
                    self.median_figure(self.other(), i),
                    self.median_figure(LoopKind::Bare, i),
                ))
            })
            .collect();
        let _ = writeln!(
            s,
            "medians       {:<7} {:<7} {:<7} {:<7}",
            medians[0], medians[1], medians[2], medians[3]
        );
    }

    /// Daemon runs that did not park, or connected only after retrying.
    fn write_notes(&self, s: &mut String) {
        use std::fmt::Write;
        for r in self.of(LoopKind::Daemon) {
            if let Some(e) = r.ending.as_ref().filter(|e| **e != Ending::Parked) {
                let _ = writeln!(s, "warning: a daemon run ended: {e}");
            }
            if let Some(a) = r.connect_attempts.filter(|&a| a > 1) {
                let _ = writeln!(s, "note: a daemon run connected at attempt {a}");
            }
        }
    }
}

fn min_median_max(v: Vec<f64>) -> serde_json::Value {
    let min = v.iter().copied().fold(f64::INFINITY, f64::min);
    let max = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    serde_json::json!({"min": min, "median": median(v), "max": max})
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(kind: LoopKind, p99_us: u64, missed: u64) -> LoopRun {
        LoopRun {
            kind,
            ticks: 1000 - missed,
            missed_ticks: missed,
            lateness: Lateness {
                p50_ns: 10_000,
                p99_ns: p99_us * 1000,
                p99_9_ns: 2 * p99_us * 1000,
                max_ns: 1_000_000,
            },
            wall_s: 1.0,
            retransmits: (kind == LoopKind::Daemon).then_some(0),
            ending: (kind == LoopKind::Daemon).then_some(Ending::Parked),
            connect_attempts: (kind == LoopKind::Daemon).then_some(1),
        }
    }

    fn report() -> BenchReport {
        BenchReport {
            hz: 1000.0,
            duration_s: 1.0,
            config: None,
            profile: "calm".into(),
            start_unix_s: 0,
            load_average: [Some([1.0, 2.0, 3.0]), None],
            realtime: RealtimeReport::default(),
            runs: vec![
                run(LoopKind::Bare, 100, 2),
                run(LoopKind::Daemon, 110, 3),
                run(LoopKind::Bare, 200, 0),
                run(LoopKind::Daemon, 100, 1),
            ],
        }
    }

    #[test]
    fn ratios_are_daemon_over_bare_pair_by_pair() {
        let r = report().pair_ratios();
        assert_eq!(r.len(), 2);
        assert!((r[0].lateness[1].expect("p99") - 1.1).abs() < 1e-12);
        assert!((r[0].missed.expect("missed") - 1.5).abs() < 1e-12);
        assert_eq!(r[1].lateness[1], Some(0.5));
        // The bare loop missed none in the second pair: no ratio.
        assert_eq!(r[1].missed, None);
    }

    #[test]
    fn json_carries_every_run_the_ratios_and_the_spread() {
        let j = report().to_json();
        assert_eq!(j["runs"].as_array().map(Vec::len), Some(4));
        assert_eq!(j["runs"][1]["loop"], "daemon");
        assert_eq!(j["runs"][0]["lateness_us"]["p99"], 100.0);
        assert_eq!(j["ratios"][1]["missed_ticks"], serde_json::Value::Null);
        assert_eq!(j["bare"]["lateness_p99_us"]["median"], 150.0);
        assert_eq!(j["daemon"]["missed_ticks"]["max"], 3.0);
        assert_eq!(j["load_average"]["end"], serde_json::Value::Null);
        let t = report().to_text();
        assert!(t.contains("runs 2/1     1.00    1.10"), "{t}");
    }

    // A/A: the second bare loop's runs take the daemon's place in the ratios, the text and
    // the JSON; a real control run of 100 ms per loop at 50 Hz gives four bare-loop runs.
    #[test]
    fn control_runs_take_the_daemons_place() {
        let mut r = report();
        for i in [1, 3] {
            r.runs[i] = LoopRun {
                kind: LoopKind::Control,
                retransmits: None,
                ending: None,
                connect_attempts: None,
                ..r.runs[i].clone()
            };
        }
        assert_eq!(r.other(), LoopKind::Control);
        assert!((r.pair_ratios()[0].lateness[1].expect("p99") - 1.1).abs() < 1e-12);
        let j = r.to_json();
        assert_eq!(j["control"]["missed_ticks"]["max"], 3.0);
        assert!(r.to_text().contains("control/bare"), "{}", r.to_text());
        assert_eq!(report().to_json().get("control"), None);

        let real = super::run(&BenchOptions {
            hz: 50.0,
            duration_s: 0.1,
            config: None,
            profile: None,
            control: true,
        })
        .expect("runs");
        let kinds: Vec<_> = real.runs.iter().map(|r| r.kind).collect();
        use LoopKind::{Bare, Control};
        assert_eq!(kinds, [Bare, Control, Bare, Control]);
        assert!(real.runs.iter().all(|r| r.deadlines() == 6));
        assert_eq!(real.pair_ratios().len(), 2);
    }

    #[test]
    fn the_bare_loop_counts_its_ticks() {
        // 20 ms at 1 kHz: deadlines 0..=20 ms, each either run or missed.
        let r = bare_loop(Duration::from_millis(1), Duration::from_millis(20));
        assert_eq!(r.deadlines(), 21);
        assert_eq!(r.kind, LoopKind::Bare);
    }
}
