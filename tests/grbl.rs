//! The GRBL driver against the real GRBL 1.1h firmware (grbl-sim, built for this host by
//! `tests/grbl-sim/build.sh`: the shared peer's build plus a fix of the simulator's status
//! register), one `grbl_sim.exe` on a real pseudo-terminal per test, in its
//! own empty working directory (it keeps its settings in `EEPROM.DAT` there).
//!
//! The tests find the executable through `PLATFORMD_GRBL_SIM` (`.ci/run` builds it and sets it)
//! and say plainly that they were skipped when it is unset. The simulator needs about a quarter of
//! a core (build.sh's host glue), and the tests still hold one lock so that their firmwares and
//! daemons do not share the cores with another test's. Everything runs on the system clock: the
//! firmware runs in real time, and every run is judged in full, without retries.

use std::fs::OpenOptions;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use serialport::{SerialPort, TTYPort};
use stepper::axis::{Axis, paper_platform};
use stepper::clock::{SharedClock, SystemClock};
use stepper::driver::{Driver, DriverError, TickReply};
use stepper::grbl::{GrblConfig, GrblDriver, GrblHoming, GrblState};
use stepper::protocol::{AxisMove, AxisSlot};
use stepper::transport::SerialTransport;

mod grbl_daemon;

mod util;

use crate::util::{pty_lock, temp_dir};

static SIM_LOCK: Mutex<()> = Mutex::new(());

fn sim_lock() -> MutexGuard<'static, ()> {
    SIM_LOCK.lock().unwrap_or_else(|e| e.into_inner())
}

/// The firmware, or `None` (and a plain message) when the variable is unset.
fn sim_exe(test: &str) -> Option<PathBuf> {
    match std::env::var_os("PLATFORMD_GRBL_SIM") {
        Some(p) if !p.is_empty() => {
            let p = PathBuf::from(p);
            assert!(
                p.exists(),
                "PLATFORMD_GRBL_SIM={} does not exist",
                p.display()
            );
            // Without tests/grbl-sim's fix of its shared status register a board's stepper
            // freezes in Jog within a minute or so (tests/grbl-sim/README.md).
            let exe = std::fs::read(&p).expect("read the simulator");
            // Without its pacing, the clock runs on while the firmware's main loop waits for a
            // core, and the stepper empties its segment buffer mid-jog (the same README).
            // Without hangup.patch a simulator whose host died with the board in Hold runs on.
            for (symbol, patch) in [
                (&b"sim_sreg_for_interrupts"[..], "sreg.patch"),
                (&b"sim_pace_stalled_ns"[..], "pace.patch"),
                (&b"platform_stdin_closed"[..], "hangup.patch"),
            ] {
                assert!(
                    exe.windows(symbol.len()).any(|w| w == symbol),
                    "PLATFORMD_GRBL_SIM={} is a simulator without tests/grbl-sim/{patch}: build \
                     it with tests/grbl-sim/build.sh DEST",
                    p.display()
                );
            }
            Some(p)
        }
        _ => {
            eprintln!(
                "SKIPPED: {test}: PLATFORMD_GRBL_SIM unset (build the firmware with \
                 tests/grbl-sim/build.sh and point the variable at grbl_sim.exe)"
            );
            None
        }
    }
}

/// Status reports the simulator garbled (unparsable, or taken for garbled by the driver)
/// against those parsed: at most one in a hundred where its clock kept real time (seen: 0-3
/// of about 1600 per board), at most one in twenty where it was starved, which garbles more
/// (seen in CI: 4 of 394 at 0.73x), and then said.
pub fn unparsed_within_bound(unparsed: u64, parsed: u64, clock: &[Option<f64>], what: &str) {
    if unparsed * 100 <= parsed {
        return;
    }
    assert!(
        !all_real_time(clock) && unparsed * 20 <= parsed,
        "{what}: {unparsed} of {parsed} status reports did not parse (clock {})",
        rates_text(clock)
    );
    eprintln!(
        "SEEN: {what}: {unparsed} of {parsed} status reports garbled by a starved simulator \
         (clock {})",
        rates_text(clock)
    );
}

/// `error:N` answers the driver took for lines the simulator garbled on the way in (one refused
/// jog segment between answered ones; docs/controllers.md, "Lines garbled by the simulator":
/// seen 2026-12-15, `$J=G90 G21 X198.759 Y34.617 F146.6` answered `error:9` in the wire trace):
/// at most one per hundred status reports parsed, and said. Two in a row end the run in the
/// driver, so a driver that sends bad lines fails the test there.
pub fn refusals_within_bound(errors: u64, parsed: u64, what: &str) {
    assert!(
        errors * 100 <= parsed,
        "{what}: {errors} error: replies against {parsed} status reports"
    );
    if errors > 0 {
        eprintln!(
            "SEEN: {what}: {errors} jog segment(s) refused, each between answered ones (lines \
             the simulator garbled on the way in)"
        );
    }
}

/// `port` with close-on-exec set: serialport opens both ends of a pty pair without it, so a
/// firmware started afterwards inherited the test's end and held its own line open, and a test
/// that died never hung it up. The clone has the flag (`F_DUPFD_CLOEXEC`); the original goes.
pub fn close_on_exec(port: TTYPort) -> TTYPort {
    port.try_clone_native().expect("clone the pty end")
}

/// One running firmware; killed and reaped on drop.
struct Sim {
    child: Child,
}

impl Sim {
    /// Starts `grbl_sim.exe -n -s /dev/null -b /dev/null` in a fresh directory with a pty's
    /// slave side as its standard input and output; returns it and the master side.
    fn start(exe: &PathBuf, name: &str) -> (Sim, SerialTransport, TTYPort) {
        let dir = temp_dir(name);
        let (master, child) = {
            let _pty = pty_lock();
            let (master, slave) = TTYPort::pair().expect("pty pair");
            let master = close_on_exec(master);
            let path = slave.name().expect("slave has a name");
            // Open the slave by path (std opens it close-on-exec) and close serialport's own
            // descriptor, so that the master sees a hang-up when the firmware dies.
            let io = OpenOptions::new()
                .read(true)
                .write(true)
                .open(&path)
                .expect("open pty slave");
            drop(slave);
            let out = io.try_clone().expect("clone slave");
            // Ahead of the test's own processes (nice -5, as root; both of its threads): its
            // clock waits for its firmware's main loop when that gets no core (pace.patch), so a
            // starved board runs slow. Without the right, nice runs it as is.
            let child = Command::new("nice")
                .args(["-n", "-5"])
                .arg(exe)
                .args(["-n", "-s", "/dev/null", "-b", "/dev/null"])
                .current_dir(&dir)
                .stdin(io)
                .stdout(out)
                .stderr(Stdio::null())
                .spawn()
                .expect("start grbl_sim.exe");
            (master, child)
        };
        let spare = master.try_clone_native().expect("clone master");
        (
            Sim { child },
            SerialTransport::from_port(Box::new(master)),
            spare,
        )
    }
}

/// What grbl-sim's simulated AVR says about its interrupts, read with gdb from the running
/// simulator (`pid`): the status register's interrupt bit (`io.sreg & 0x80`), the stepper
/// timer's interrupt mask and GRBL's state. `None` without gdb or the right to attach.
///
/// The simulator runs the AVR's interrupt routines in one thread and the firmware's main loop in
/// another, sharing one plain `io.sreg` (docs/controllers.md, "The simulator's clock"): a
/// critical section of each that overlaps one of the other can restore the interrupt bit
/// cleared, after which no timer interrupt (the stepper's) runs again. This reads whether that
/// happened, so a frozen stepper is told apart from one the driver stopped. Read three times
/// 0.1 s apart: an attach stops the firmware wherever it is, possibly inside one of its own
/// short critical sections, so only three clear readings say the bit is off.
pub fn sim_interrupt_state(pid: u32) -> Option<SimInterrupts> {
    let mut sreg = [0; 3];
    let mut last = None;
    for (i, r) in sreg.iter_mut().enumerate() {
        if i > 0 {
            std::thread::sleep(Duration::from_millis(100));
        }
        let [s, timsk1, state] = sim_reading(pid)?;
        *r = s;
        last = Some((timsk1, state));
    }
    let (timsk1, state) = last?;
    Some(SimInterrupts {
        sreg,
        timsk1,
        state,
    })
}

/// One gdb attach: `[io.sreg, io.timsk[1], sys.state]`.
fn sim_reading(pid: u32) -> Option<[u32; 3]> {
    Some(gdb_read(pid, ["io.sreg", "io.timsk[1]", "sys.state"])?.map(|v| v as u32))
}

/// The values of `expressions` (integers) in the running simulator `pid`, read with one gdb
/// attach; `None` without gdb, the right to attach, or any of them.
fn gdb_read<const N: usize>(pid: u32, expressions: [&str; N]) -> Option<[u64; N]> {
    let mut gdb = Command::new("gdb");
    gdb.args(["-p", &pid.to_string(), "-batch", "-nx"]);
    for (i, e) in expressions.iter().enumerate() {
        gdb.args([
            "-ex",
            &format!("printf \"V{i}=%lu\\n\", (unsigned long)({e})"),
        ]);
    }
    let out = gdb
        .stdin(Stdio::null())
        .stderr(Stdio::null())
        .output()
        .ok()?;
    let text = String::from_utf8_lossy(&out.stdout);
    let mut values = [0; N];
    for (i, v) in values.iter_mut().enumerate() {
        let name = format!("V{i}=");
        *v = text
            .lines()
            .find_map(|l| l.strip_prefix(name.as_str()))
            .and_then(|v| v.trim().parse().ok())?;
    }
    Some(values)
}

/// How a simulator was scheduled and how long its clock waited for its firmware, in words for a
/// test's output: each thread's nice (the clock's, which runs every interrupt routine, then the
/// firmware main loop's) from `/proc`, and, read with gdb, how often and how long in all the
/// clock stopped for a main loop that did not get a core (`sim_pace_stalls`,
/// `sim_pace_stalled_ns`: tests/grbl-sim/pace.patch). A board whose clock waited ran that much
/// slower than real time; the driver sees it as lag.
pub fn sim_schedule_text(pid: u32) -> String {
    let mut tids: Vec<u32> = std::fs::read_dir(format!("/proc/{pid}/task"))
        .map(|d| {
            d.filter_map(|e| e.ok()?.file_name().to_str()?.parse().ok())
                .collect()
        })
        .unwrap_or_default();
    tids.sort();
    let nice: Vec<String> = tids
        .iter()
        .filter_map(|t| {
            let stat = std::fs::read_to_string(format!("/proc/{pid}/task/{t}/stat")).ok()?;
            Some(
                stat.rsplit_once(')')?
                    .1
                    .split_whitespace()
                    .nth(16)?
                    .to_owned(),
            )
        })
        .collect();
    let waited = gdb_read(pid, ["sim_pace_stalls", "sim_pace_stalled_ns"]);
    format!(
        "nice {} (clock, firmware); {}",
        nice.join(", "),
        match waited {
            Some([n, ns]) => format!(
                "its clock waited for the firmware {n} time{} ({:.3} s in all)",
                if n == 1 { "" } else { "s" },
                ns as f64 / 1e9
            ),
            None => "its clock's waits not read (no gdb?)".to_owned(),
        }
    )
}

/// grbl-sim's interrupt state as [`sim_interrupt_state`] read it.
#[derive(Debug, Clone, Copy)]
pub struct SimInterrupts {
    /// The simulated AVR's status register, three readings; bit 7 is the global interrupt
    /// enable.
    pub sreg: [u32; 3],
    /// Timer 1's interrupt mask at the last reading (bit 1: the stepper's compare match).
    pub timsk1: u32,
    /// GRBL's `sys.state` at the last reading (bit flags: 1 alarm, 32 jog, ...).
    pub state: u32,
}

impl SimInterrupts {
    /// The interrupt bit is clear in every reading: no timer interrupt can run again (on the
    /// AVR the main loop runs with it set, and only its own short critical sections clear it).
    pub fn interrupts_off(&self) -> bool {
        self.sreg.iter().all(|s| s & 0x80 == 0)
    }

    /// One line for a test's output.
    pub fn text(&self) -> String {
        format!(
            "SREG {:#04x} {:#04x} {:#04x} (interrupts {}), TIMSK1 {:#04x}, sys.state {}",
            self.sreg[0],
            self.sreg[1],
            self.sreg[2],
            if self.interrupts_off() { "off" } else { "on" },
            self.timsk1,
            self.state
        )
    }
}

impl Drop for Sim {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// The simulated firmware's clock keeps real time when it advances at least this many
/// simulated seconds per wall second; below, a stream falls behind its targets whatever the
/// driver does (the lag controller speeds the feeds up by at most `max_feed_correction`).
pub const REAL_TIME_RATE: f64 = 0.95;

/// How fast each simulated firmware's clock runs against the wall clock, simulated seconds per
/// wall second, over `window`. grbl-sim answers a `%` byte at once with its cycle count
/// (`masterclock sim_time`, its debug hook in simulator.c, at 16 MHz), ahead of the firmware;
/// the `%` also reaches GRBL's line buffer, which the next soft reset clears. `ports` are
/// the firmwares' lines (read and written by the test while nothing else reads them); `None`
/// for a firmware that did not answer.
pub fn sim_clock_rates<P: std::io::Read + std::io::Write>(
    ports: &mut [&mut P],
    window: Duration,
) -> Vec<Option<f64>> {
    let first: Vec<_> = ports.iter_mut().map(|p| cycle_count(&mut **p)).collect();
    std::thread::sleep(window);
    let second: Vec<_> = ports.iter_mut().map(|p| cycle_count(&mut **p)).collect();
    first
        .into_iter()
        .zip(second)
        .map(|(a, b)| {
            let ((wa, ca), (wb, cb)) = (a?, b?);
            Some((cb.saturating_sub(ca)) as f64 / 16e6 / (wb - wa).as_secs_f64())
        })
        .collect()
}

/// Sends `%` and reads grbl-sim's `masterclock sim_time` answer: (when it was sent, cycles).
fn cycle_count<P: std::io::Read + std::io::Write>(port: &mut P) -> Option<(Instant, u64)> {
    let sent = Instant::now();
    port.write_all(b"%").ok()?;
    let mut text = Vec::new();
    let mut buf = [0u8; 256];
    // The firmware reads nothing in its first simulated second: wait long enough for a
    // starved one.
    while sent.elapsed() < Duration::from_secs(6) {
        match port.read(&mut buf) {
            Ok(n) if n > 0 => text.extend_from_slice(&buf[..n]),
            _ => continue,
        }
        for line in String::from_utf8_lossy(&text).lines() {
            let mut w = line.split_whitespace();
            if let (Some(c), Some(t), None) = (w.next(), w.next(), w.next())
                && t.contains('.')
                && t.parse::<f64>().is_ok()
                && let Ok(cycles) = c.parse::<u64>()
            {
                return Some((sent, cycles));
            }
        }
    }
    None
}

/// `0.97x, 0.31x` (or `no answer`) for messages.
pub fn rates_text(rates: &[Option<f64>]) -> String {
    rates
        .iter()
        .map(|r| r.map_or("no answer".to_owned(), |r| format!("{r:.2}x")))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Whether every firmware kept real time by its clock.
pub fn all_real_time(rates: &[Option<f64>]) -> bool {
    rates.iter().all(|r| r.is_some_and(|r| r >= REAL_TIME_RATE))
}

fn paper_a() -> [Axis; 2] {
    let p = paper_platform();
    [
        p[0].validate().expect("level is valid"),
        p[1].validate().expect("lift is valid"),
    ]
}

fn driver(t: SerialTransport, config: GrblConfig) -> (GrblDriver<SerialTransport>, SharedClock) {
    let clock: SharedClock = Arc::new(SystemClock::start());
    (GrblDriver::new(t, config, clock.clone()), clock)
}

/// Level and lift sines about neutral (12 mm at 0.1 Hz, 8 mm at 0.13 Hz: 7.5 and 6.5 mm/s,
/// 4.7 and 5.3 mm/s^2 at most: half GRBL's rate, so the lag controller has room to speed up a
/// firmware whose simulated clock falls behind on a loaded machine), their amplitude ramped in
/// over 3 s from rest, in microsteps.
fn sine_usteps(axes: &[Axis; 2], t_s: f64) -> [f64; 2] {
    use std::f64::consts::PI;
    let ramp = (t_s / 3.0).clamp(0.0, 1.0);
    let ramp = ramp * ramp * (3.0 - 2.0 * ramp);
    let amp_m = [0.012, 0.008];
    let f_hz = [0.10, 0.13];
    [0, 1].map(|i| {
        let x =
            axes[i].config().neutral_m_or_rad + ramp * amp_m[i] * (2.0 * PI * f_hz[i] * t_s).sin();
        axes[i].to_usteps_f64(x)
    })
}

fn moves(target: [f64; 2]) -> [AxisMove; 2] {
    target.map(|u| AxisMove {
        target_usteps: u.round() as i32,
        rate_usteps_per_s: 0,
    })
}

/// What a stream saw.
#[derive(Debug, Default)]
struct Run {
    feedbacks: u64,
    out_of_travel: u64,
    error: Option<(f64, DriverError)>,
}

/// Streams the sine for `duration_s` at a 20 ms tick (absolute deadlines), targets planned
/// `lead_s` ahead; `on_tick(t_s)` may inject something. Stops at the first error.
fn stream(
    d: &mut GrblDriver<SerialTransport>,
    clock: &SharedClock,
    axes: &[Axis; 2],
    duration_s: f64,
    mut on_tick: impl FnMut(f64),
) -> Run {
    let tick = Duration::from_millis(20);
    let lead = d.lead_s();
    let t0 = clock.now();
    let mut next = t0;
    let mut run = Run::default();
    // PLATFORMD_GRBL_TRACE=FILE writes one line per status report, for diagnosis.
    let mut trace =
        std::env::var_os("PLATFORMD_GRBL_TRACE").and_then(|p| std::fs::File::create(p).ok());
    loop {
        let t = (clock.now() - t0).as_secs_f64();
        if t >= duration_s {
            break;
        }
        on_tick(t);
        let r = d
            .send_tick(moves(sine_usteps(axes, t + lead)))
            .and_then(|()| d.finish_tick());
        match r {
            Ok(TickReply::Feedback(fb)) => {
                run.feedbacks += 1;
                if let (Some(f), Some(st)) = (trace.as_mut(), d.last_status()) {
                    use std::io::Write;
                    let _ = writeln!(
                        f,
                        "{:.3} {} {:.0} {:.0} {:?} {:?} {:?} {:?} {:?} {:.3} {}",
                        st.t_s,
                        st.state.name(),
                        st.position_usteps[0],
                        st.position_usteps[1],
                        st.following_error_usteps,
                        st.lag_raw_s,
                        st.lag_s,
                        st.buffer,
                        st.feed_per_min,
                        d.feed_scale(),
                        st.in_flight_bytes
                    );
                }
                for (i, a) in axes.iter().enumerate() {
                    let p = i64::from(fb.positions_usteps[i]);
                    let (lo, hi) = a.nominal_range_usteps();
                    if p < lo || p > hi {
                        run.out_of_travel += 1;
                    }
                }
            }
            Ok(_) => {}
            Err(e) => {
                run.error = Some((t, e));
                break;
            }
        }
        next += tick;
        clock.sleep_until(next);
    }
    run
}

/// The defaults with a generous lag bound: on a loaded 2-core machine (CI runs the other tests
/// beside these) the simulated firmware's clock falls behind real time. The fault past the bound
/// and the stall are tested on a scripted controller (`stepper::grbl` unit tests).
fn tolerant() -> GrblConfig {
    GrblConfig {
        max_lag_s: 4.0,
        stall_s: 3.0,
        ..GrblConfig::default()
    }
}

/// What [`setup_and_connect`] gives: the firmware, the connected driver, its clock, the axes,
/// the spare end of the line, and the firmware's clock rate measured before setup.
type Connected = (
    Sim,
    GrblDriver<SerialTransport>,
    SharedClock,
    [Axis; 2],
    TTYPort,
    Vec<Option<f64>>,
);

fn setup_and_connect(exe: &PathBuf, name: &str, config: GrblConfig) -> Connected {
    let axes = paper_a();
    let (sim, t, mut spare) = Sim::start(exe, name);
    // Before the driver reads the line; the `%` left in GRBL's line buffer goes with setup's
    // soft reset.
    let clock_before = sim_clock_rates(&mut [&mut spare], Duration::from_secs(3));
    let (mut d, clock) = driver(t, config);
    let written = d
        .setup([&axes[0], &axes[1]])
        .expect("grbl-setup writes the settings");
    assert!(!written.is_empty(), "a fresh firmware has its defaults");
    let fb = d
        .connect([&axes[0], &axes[1]])
        .expect("connect after setup");
    assert_eq!(
        fb.positions_usteps.map(i64::from),
        [axes[0].neutral_usteps(), axes[1].neutral_usteps()],
        "G92 declares the position at connect neutral"
    );
    (sim, d, clock, axes, spare, clock_before)
}

#[test]
fn grbl_connect_refuses_defaults_with_fix_lines_then_setup_fixes_them() {
    let Some(exe) = sim_exe("grbl_connect_refuses_defaults_with_fix_lines_then_setup_fixes_them")
    else {
        return;
    };
    let _g = sim_lock();
    let axes = paper_a();
    let (_sim, t, _spare) = Sim::start(&exe, "grbl-connect");
    let (mut d, _clock) = driver(t, GrblConfig::default());
    let err = d
        .connect([&axes[0], &axes[1]])
        .expect_err("a fresh firmware's defaults do not fit");
    assert_eq!(d.version(), Some("1.1h"));
    let DriverError::Refused(text) = &err else {
        panic!("expected Refused, got {err:?}");
    };
    eprintln!("refused as expected:\n{text}");
    // GRBL's defaults: 250 steps/mm, 500 mm/min, 10 mm/s^2, 200 mm travel, $10=1, $1=25.
    for line in [
        "$1=255",
        "$10=3",
        "$100=800.000",
        "$101=800.000",
        "$110=960.000",
        "$111=960.000",
        "$120=50.000",
        "$121=50.000",
        "$130=400.000",
        "$131=75.000",
    ] {
        assert!(
            text.lines().any(|l| l == line),
            "fix line {line} missing from\n{text}"
        );
    }
    // grbl-setup writes exactly those lines; then connect passes and a check finds nothing.
    let written = d.setup([&axes[0], &axes[1]]).expect("setup");
    assert_eq!(written.len(), 10, "{written:?}");
    let fb = d
        .connect([&axes[0], &axes[1]])
        .expect("connect after setup");
    assert_eq!(fb.positions_usteps, [160_000, 30_000]);
    assert!(
        d.check_settings([&axes[0], &axes[1]])
            .expect("check")
            .is_empty()
    );
    let st = d.last_status().expect("a report");
    assert_eq!(st.state, GrblState::Idle);
}

#[test]
fn grbl_streams_a_two_axis_sine_in_real_time() {
    let Some(exe) = sim_exe("grbl_streams_a_two_axis_sine_in_real_time") else {
        return;
    };
    let _g = sim_lock();
    let duration_s: f64 = std::env::var("PLATFORMD_GRBL_STREAM_S")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(20.0);
    // One stream on a fresh firmware, judged in full: build.sh's simulator keeps real time on a
    // quarter of a core (shared/peers/grbl/README.md), so no fault is excused. Its clock is
    // measured before and after, and said with any fault.
    let config = tolerant();
    let (sim, mut d, clock, axes, mut spare, clock_before) =
        setup_and_connect(&exe, "grbl-stream", config.clone());
    // Answers before the stream (error:7 of a fresh EEPROM at power-up) are not the stream's.
    let errors_before = d.counters().errors;
    let run = stream(&mut d, &clock, &axes, duration_s, |_| {});
    let mut c = *d.counters();
    c.errors -= errors_before;
    let rms = c.following_rms_usteps().unwrap_or([f64::NAN; 2]);
    let res = [0, 1].map(|i| axes[i].resolution_m_or_rad() * 1e3);
    eprintln!(
        "GRBL stream {duration_s} s (last error {:?}) (lead {} s, segment {} s, poll {} Hz): {} reports parsed, \
         {} unparsed, {} segments sent, {} skipped (buffer full), {} idle, at most {} bytes in \
         flight, {} ok, {} error, {} dry restarts; following error RMS level {:.3} mm, lift {:.3} mm; lag mean \
         {:.3} s, max {:.3} s, last {:?} s; feed scale now {:.3}",
        d.last_error(),
        config.lead_s,
        config.segment_s,
        config.poll_hz,
        c.reports_parsed,
        c.reports_unparsed,
        c.segments_sent,
        c.segments_skipped,
        c.segments_idle,
        c.max_in_flight_bytes,
        c.oks,
        c.errors,
        c.dry_restarts,
        rms[0] * res[0],
        rms[1] * res[1],
        c.mean_lag_s().unwrap_or(f64::NAN),
        c.max_lag_s,
        d.stats().lag_s,
        d.feed_scale(),
    );
    let schedule = sim_schedule_text(sim.child.id());
    if let Some((t, e)) = &run.error {
        let clock_after = sim_clock_rates(&mut [&mut spare], Duration::from_secs(3));
        panic!(
            "the stream failed at t = {t:.2} s (simulated clock {} before, {} after; {schedule}): \
             {e}",
            rates_text(&clock_before),
            rates_text(&clock_after)
        );
    }
    eprintln!(
        "the stream completed; simulated clock {} before; {schedule}",
        rates_text(&clock_before)
    );
    // A status report the simulator garbles now and then is counted, not parsed.
    unparsed_within_bound(
        c.reports_unparsed,
        c.reports_parsed,
        &clock_before,
        "the stream",
    );
    refusals_within_bound(c.errors, c.reports_parsed, "the stream");
    assert_eq!(run.out_of_travel, 0, "positions within travel");
    // At 20 Hz polling, at least half the reports arrive (a loaded machine may slow the sim).
    assert!(
        c.reports_parsed as f64 >= 0.5 * config.poll_hz * duration_s,
        "{} reports in {duration_s} s",
        c.reports_parsed
    );
    assert!(d.stats().lag_s.is_some(), "the lag was measured");
    d.stop()
        .expect("decelerating stop: feed hold + jog cancel, then Idle");
    assert_eq!(d.last_status().map(|s| s.state), Some(GrblState::Idle));
    // The clock before is measured in the firmware's first seconds; after the stream it says
    // what the stream ran at.
    let clock_after = sim_clock_rates(&mut [&mut spare], Duration::from_secs(3));
    eprintln!(
        "simulated clock {} after the stream",
        rates_text(&clock_after)
    );
}

#[test]
fn grbl_killed_firmware_ends_the_stream_within_the_bound() {
    let Some(exe) = sim_exe("grbl_killed_firmware_ends_the_stream_within_the_bound") else {
        return;
    };
    let _g = sim_lock();
    let config = tolerant();
    // The bound: a hang-up is seen at once; a silent line after dead_after_s, plus a tick.
    let bound_s = config.dead_after_s + 0.1;
    let (mut sim, mut d, clock, axes, spare, _) = setup_and_connect(&exe, "grbl-kill", config);
    drop(spare); // the master's only other descriptor
    let mut killed_at = None;
    let run = stream(&mut d, &clock, &axes, 10.0, |t| {
        if t >= 3.0 && killed_at.is_none() {
            sim.child.kill().expect("SIGKILL the firmware");
            killed_at = Some(Instant::now());
        }
    });
    let killed_at = killed_at.expect("killed");
    let (_, err) = run.error.expect("the driver noticed");
    let after = killed_at.elapsed().as_secs_f64();
    eprintln!("killed firmware noticed {after:.3} s after SIGKILL: {err}");
    assert!(after <= bound_s, "{after} s > bound {bound_s} s");
    assert!(
        matches!(err, DriverError::Transport(_) | DriverError::Dead(_)),
        "{err:?}"
    );
    // The emergency stop is still tried, and fails plainly.
    assert!(d.estop().is_err());
}

/// GRBL's state as its status report names it (`<Hold:0|...>` gives `Hold`), asked with `?`
/// on `port`; None if no report comes within 2 s.
fn report_state(port: &mut TTYPort) -> Option<String> {
    use std::io::{Read, Write};
    port.write_all(b"?").ok()?;
    let until = Instant::now() + Duration::from_secs(2);
    let mut text = Vec::new();
    let mut buf = [0u8; 256];
    while Instant::now() < until {
        if let Ok(n) = port.read(&mut buf) {
            text.extend_from_slice(&buf[..n]);
        }
        let line = String::from_utf8_lossy(&text).into_owned();
        if let Some(start) = line.rfind('<')
            && line[start..].contains('>')
        {
            let report = &line[start + 1..];
            return Some(report[..report.find(['|', ':', '>'])?].to_owned());
        }
    }
    None
}

/// A host that dies with its board in Hold (a feed hold in a move: the daemon's decelerating
/// stop) closes the line; the simulator ends within a second. Upstream grbl-sim waits for a
/// state below Homing before it ends, which Hold never reaches: an orphaned simulator ran on at
/// 86 % of a core after a CI run was stopped (tests/grbl-sim/hangup.patch).
#[test]
fn grbl_sim_ends_when_its_line_closes_with_the_board_in_hold() {
    use std::io::Write;
    let Some(exe) = sim_exe("grbl_sim_ends_when_its_line_closes_with_the_board_in_hold") else {
        return;
    };
    let _g = sim_lock();
    let (mut sim, d, _clock, _axes, mut spare, _) =
        setup_and_connect(&exe, "grbl-hangup", tolerant());
    spare
        .set_timeout(Duration::from_millis(50))
        .expect("timeout");
    spare.write_all(b"G91 G1 X20 F300\n").expect("move");
    std::thread::sleep(Duration::from_millis(500));
    spare.write_all(b"!").expect("feed hold");
    std::thread::sleep(Duration::from_millis(500));
    let state = report_state(&mut spare);
    assert_eq!(state.as_deref(), Some("Hold"), "the board is held mid-move");
    // Both of the host's descriptors of the line close, as when its process is killed.
    drop(d);
    drop(spare);
    let closed = Instant::now();
    let ended = loop {
        if let Some(status) = sim.child.try_wait().expect("wait") {
            break Some(status);
        }
        if closed.elapsed() > Duration::from_secs(5) {
            break None;
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let after = closed.elapsed().as_secs_f64();
    assert!(
        ended.is_some(),
        "the simulator still runs {after:.1} s after its line closed in Hold"
    );
    eprintln!("the simulator ended {after:.3} s after its line closed: {ended:?}");
}

#[test]
fn grbl_alarm_is_a_controller_fault_and_locks_the_next_connect() {
    let Some(exe) = sim_exe("grbl_alarm_is_a_controller_fault_and_locks_the_next_connect") else {
        return;
    };
    let _g = sim_lock();
    let (_sim, mut d, clock, axes, mut spare, _) =
        setup_and_connect(&exe, "grbl-alarm", tolerant());
    // Someone presses reset on the board in mid-motion: GRBL raises ALARM:3.
    let mut injected = false;
    let run = stream(&mut d, &clock, &axes, 10.0, |t| {
        if t >= 4.0 && !injected {
            use std::io::Write;
            spare.write_all(&[0x18]).expect("inject a reset");
            injected = true;
        }
    });
    let (t, err) = run.error.expect("the alarm ends the stream");
    eprintln!("at t = {t:.2} s: {err}");
    match &err {
        DriverError::Controller(text) => assert!(text.contains("ALARM:3"), "{text}"),
        other => panic!("expected Controller, got {other:?}"),
    }
    // The emergency stop is confirmed by the banner.
    d.estop().expect("soft reset confirmed");
    // After ALARM:3 the firmware is locked: connect refuses unless unlocking is allowed.
    let err = d
        .connect([&axes[0], &axes[1]])
        .expect_err("alarm lock refuses");
    assert!(
        matches!(&err, DriverError::Refused(t) if t.contains("alarm")),
        "{err:?}"
    );
    // The same board with a driver that may clear the lock (`$X`, homing is off).
    drop(d);
    let config = GrblConfig {
        allow_unlock: true,
        ..GrblConfig::default()
    };
    let clock: SharedClock = Arc::new(SystemClock::start());
    let mut d = GrblDriver::new(SerialTransport::from_port(Box::new(spare)), config, clock);
    d.connect([&axes[0], &axes[1]])
        .expect("connect with $X allowed");
    assert_eq!(d.last_status().map(|s| s.state), Some(GrblState::Idle));
}

// GRBL's own homing cycle on the real firmware: grbl-setup writes $22-$27, connect takes the
// board as it comes out of its reset, `$H` runs, and since grbl-sim reads every switch as
// pressed (Pn:PXYZRHS) its first cycle's pull-off cannot release one: ALARM:8, named with its
// meaning, ends it as a controller fault (seen: after about 1 s, with `ok` and the banner after
// it). The emergency stop is confirmed and the next connect accepts the alarm lock, which `$H`
// clears. The successful cycle is tested on a scripted line (`stepper::grbl` unit tests).
#[test]
fn grbl_homing_on_the_firmware_names_its_alarm() {
    let Some(exe) = sim_exe("grbl_homing_on_the_firmware_names_its_alarm") else {
        return;
    };
    let _g = sim_lock();
    let axes = paper_a();
    let (_sim, t, _spare) = Sim::start(&exe, "grbl-homing");
    let config = GrblConfig {
        homing: Some(GrblHoming {
            slots: [true, true],
            seek_per_min: 480.0,
        }),
        ..GrblConfig::default()
    };
    let (mut d, clock) = driver(t, config);
    let written = d.setup([&axes[0], &axes[1]]).expect("setup");
    for line in ["$22=1", "$23=3", "$24=48.000", "$25=480.000"] {
        assert!(
            written.iter().any(|w| w == line),
            "{line} not written: {written:?}"
        );
    }
    d.connect([&axes[0], &axes[1]]).expect("connect");
    d.home(AxisSlot::One, 6400).expect("$H sent");
    d.home(AxisSlot::Two, 6400).expect("one $H homes both");
    let started = clock.now();
    let e = loop {
        match d.query() {
            Ok(fb) => assert!(fb.status[0].has(stepper::protocol::AxisStatus::HOMING)),
            Err(e) => break e,
        }
        assert!(
            (clock.now() - started).as_secs_f64() < 30.0,
            "no answer to $H"
        );
        clock.sleep_until(clock.now() + Duration::from_millis(20));
    };
    let text = e.to_string();
    eprintln!(
        "homing on grbl-sim: {:.2} s: {text}",
        (clock.now() - started).as_secs_f64()
    );
    assert!(matches!(e, DriverError::Controller(_)), "{e:?}");
    assert!(
        text.contains("ALARM:8") && text.contains("pulling off did not release the limit switch"),
        "{text}"
    );
    // After a failed cycle GRBL resets itself (`ok`, then its banner, about half a second
    // after the alarm on grbl-sim) and a reset byte that arrives meanwhile is lost with the old
    // state: the soft reset is repeated until confirmed, as the daemon's fault path does.
    stepper::driver::estop_until_confirmed(&mut d, stepper::driver::ESTOP_CONFIRM_WITHIN)
        .expect("soft reset confirmed");
    d.connect([&axes[0], &axes[1]])
        .expect("connect in the alarm lock, which $H would clear");
    assert_eq!(d.last_status().map(|s| s.state), Some(GrblState::Alarm));
}
