//! The whole runner on simulated time against in-memory virtual controllers: no pseudo-terminal,
//! no thread, no sleep on the motion path, so every run here is exact and repeatable. (The pty
//! path and the real binary are tested in the top-level `tests/`.)

use super::*;
use crate::config::Config;
use crate::log::{Captured, LogSender};
use crate::outcome::ExitStatus;
use crate::sim::Simulation;
use format::axes::ControllerId;
use plan::profile::Profile;
use stepper::clock::ManualClock;
use stepper::controller::Controller;
use stepper::driver::NativeDriver;
use stepper::virtual_controller::{Fault, InMemoryController, InMemoryHandle, VirtualConfig};

type MemoryDriver = NativeDriver<InMemoryController>;

/// A run of the storm profile on the built-in platform, `duration_s` of run phase, on a manual
/// clock against in-memory controllers, with its log in memory.
struct Rig {
    runner: Runner<ManualClock, MemoryDriver>,
    controllers: PerController<InMemoryHandle>,
    log: Captured,
    flags: Arc<StopFlags>,
    clock: ManualClock,
}

fn rig(duration_s: f64) -> Rig {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let profile = Profile::load(&root.join("configs/storm.toml")).expect("storm profile");
    let config = Config::builtin();
    let setup = Setup::new(&config).expect("setup");
    let plan = RunPlan::new(profile, config.platform.clone()).expect("plan");
    let clock = ManualClock::new();
    let mut handles = Vec::new();
    let drivers = PerController::from_fn(|c| {
        let [a, b] = setup.axes.of(c);
        let mut vc = VirtualConfig::for_axes(&Simulation::name(c), a, b);
        vc.clock = Arc::new(clock.clone());
        let (line, handle) = InMemoryController::new(vc).expect("in-memory controller");
        handles.push(handle);
        NativeDriver::new(Controller::with_clock(
            line,
            setup.links[c].link,
            Arc::new(clock.clone()),
        ))
        .expecting_name(Some(Simulation::name(c)))
    });
    let [ha, hb]: [InMemoryHandle; 2] = handles.try_into().expect("two controllers");
    // Room for every message of the longest run here (a few thousand ticks).
    let (sender, log) = LogSender::capture(50_000);
    let flags = Arc::new(StopFlags::default());
    let runner = Runner::connect(
        plan,
        setup,
        drivers,
        clock.clone(),
        sender,
        flags.clone(),
        Some(duration_s),
    )
    .expect("connect");
    Rig {
        runner,
        controllers: PerController([ha, hb]),
        log,
        flags,
        clock,
    }
}

impl Rig {
    /// Steps until `phase` is reached (panics if the run ends or faults first).
    fn step_until(&mut self, phase: Phase) {
        while self.runner.phase() != phase {
            assert!(self.runner.step().expect("tick"), "ended before {phase:?}");
        }
    }
}

/// Where each axis's controller counter rests, and its status.
fn counters(controllers: &PerController<InMemoryHandle>) -> PerAxis<(i64, AxisStatus)> {
    PerAxis::from_fn(|a| {
        let s = controllers[a.controller()].snapshot().axes[a.slot().index()];
        (s.counter_usteps, s.status)
    })
}

fn neutral_usteps(a: AxisId) -> i64 {
    let config = Config::builtin();
    Setup::new(&config).expect("setup").axes[a].neutral_usteps()
}

#[test]
fn a_run_goes_through_every_phase_in_order_and_parks_exactly_at_neutral() {
    let mut rig = rig(2.0);
    let setup_period = rig.runner.setup.period;
    let summary = rig.runner.run();
    assert!(
        matches!(summary.ending, Ending::Parked),
        "{}",
        summary.ending
    );
    assert_eq!(summary.missed_ticks, 0, "simulated time misses no tick");
    assert_eq!(summary.retransmits, 0);
    let log = rig.log.drain();
    // The built-in platform homes level, lift and swing on their lower switches first.
    let order = [
        Phase::Homing,
        Phase::MoveToStart,
        Phase::RampIn,
        Phase::Run,
        Phase::RampOut,
        Phase::Park,
    ];
    let mut seen = Vec::new();
    for t in &log.ticks {
        if seen.last() != Some(&t.phase) {
            seen.push(t.phase);
        }
    }
    assert_eq!(seen, order, "phases in order, each once");
    // Ticks are one period apart on the simulated clock: tick n at n periods.
    for w in log.ticks.windows(2) {
        assert_eq!(w[1].tick, w[0].tick + 1);
        assert_eq!(
            w[1].deadline_ns - w[0].deadline_ns,
            setup_period.as_nanos() as u64
        );
    }
    // The run phase lasts the duration asked for: 2 s at 50 Hz.
    let run_ticks = log.ticks.iter().filter(|t| t.phase == Phase::Run).count();
    assert_eq!(run_ticks as f64, (2.0 / setup_period.as_secs_f64()).round());
    // Parked means at neutral, read from the controllers themselves, and disabled.
    for (a, &(counter, status)) in counters(&rig.controllers).iter() {
        assert_eq!(counter, neutral_usteps(a), "{a:?} parked at neutral");
        assert!(!status.has(AxisStatus::ENABLED), "{a:?} disabled");
    }
    assert!(log.events.iter().any(|(_, _, m)| m.contains("parked")));
}

#[test]
fn two_runs_on_simulated_time_command_the_same_microsteps() {
    let commands = |mut rig: Rig| {
        let _ = rig.runner.run();
        rig.log
            .drain()
            .ticks
            .iter()
            .map(|t| t.axes.map(|a| (a.command_usteps, a.feedback_usteps)))
            .collect::<Vec<_>>()
    };
    let first = commands(rig(1.0));
    let second = commands(rig(1.0));
    assert!(first.len() > 100);
    assert_eq!(first, second);
}

#[test]
fn a_stop_request_ramps_out_and_a_second_stops_at_once() {
    let mut rig = rig(600.0);
    rig.step_until(Phase::Run);
    for _ in 0..25 {
        assert!(rig.runner.step().expect("tick"));
    }
    rig.flags.stop_requests.store(1, Ordering::SeqCst);
    assert!(rig.runner.step().expect("tick"));
    assert_eq!(rig.runner.phase(), Phase::RampOut);
    for _ in 0..10 {
        assert!(rig.runner.step().expect("tick"));
    }
    rig.flags.stop_requests.store(2, Ordering::SeqCst);
    let at = rig.clock.now();
    let summary = rig.runner.run();
    assert!(
        matches!(summary.ending, Ending::StoppedAtOnce { .. }),
        "{}",
        summary.ending
    );
    // Stopped where they were: each controller's target is its counter (nothing queued).
    for c in ControllerId::ALL {
        for s in rig.controllers[c].snapshot().axes {
            assert_eq!(s.target_usteps, s.counter_usteps, "{c}: stopped");
        }
    }
    // At once: within a tick of simulated time.
    assert!(rig.clock.now() - at <= Duration::from_millis(40));
}

#[test]
fn a_lost_reply_costs_one_reply_timeout_and_the_run_goes_on() {
    let mut rig = rig(2.0);
    rig.step_until(Phase::Run);
    let before = rig.clock.now();
    rig.controllers[ControllerId::A].inject(Fault::DropReplies(1));
    assert!(rig.runner.step().expect("tick"));
    // The tick waited one reply timeout (a third of the period at the built-in 50 Hz) in
    // simulated time, then the retransmission was answered: no tick is missed.
    let timeout = rig.runner.setup.links[ControllerId::A].link.reply_timeout;
    let period = rig.runner.setup.period;
    assert_eq!(rig.clock.now() - before, period + timeout);
    let summary = rig.runner.run();
    assert!(
        matches!(summary.ending, Ending::Parked),
        "{}",
        summary.ending
    );
    assert_eq!(summary.retransmits, 1);
    assert_eq!(summary.missed_ticks, 0);
}

#[test]
fn a_controller_that_stops_answering_is_a_fault_and_the_other_is_emergency_stopped() {
    let mut rig = rig(600.0);
    rig.step_until(Phase::Run);
    rig.controllers[ControllerId::B].inject(Fault::Stall);
    let summary = rig.runner.run();
    let Ending::ControllerFault { fault, estop } = &summary.ending else {
        panic!("expected a controller fault, got {}", summary.ending);
    };
    assert!(fault.contains("controller B"), "{fault}");
    // Truthful: A confirmed its emergency stop, B (still silent) did not.
    assert!(
        estop.contains("A confirmed") && estop.contains("B NOT confirmed"),
        "{estop}"
    );
    for s in rig.controllers[ControllerId::A].snapshot().axes {
        assert!(
            s.status.has(AxisStatus::ESTOP),
            "A latched its emergency stop"
        );
    }
    assert_eq!(summary.ending.exit_status(), ExitStatus::ControllerFault);
}

/// Steps `rig` to the end of its park (the controllers report neutral) without stopping the
/// axes, so a fault can be injected before the park's stop and disable.
fn park_without_stopping(rig: &mut Rig) {
    while rig.runner.step().expect("tick") {}
    assert_eq!(rig.runner.phase(), Phase::Park);
}

// Issue 25, point 2: the replies to the park's decelerating stop are lost (the controller
// executes it but its answers never arrive, past the retries): the stop is not confirmed, so
// the controller is sent the emergency stop until it confirms, and the summary says both.
#[test]
fn an_unconfirmed_park_stop_falls_back_to_the_emergency_stop_until_confirmed() {
    let mut rig = rig(1.0);
    park_without_stopping(&mut rig);
    let attempts = rig.runner.setup.links[ControllerId::A].link.retries + 1;
    rig.controllers[ControllerId::A].inject(Fault::DropReplies(attempts));
    let summary = rig.runner.finish(Ok(()));
    let Ending::StopNotConfirmed { stop } = &summary.ending else {
        panic!("expected an unconfirmed stop, got {}", summary.ending);
    };
    assert!(
        stop.contains("A NOT confirmed") && stop.contains("B confirmed"),
        "{stop}"
    );
    assert!(stop.contains("emergency stop of A: confirmed"), "{stop}");
    assert!(!stop.contains("emergency stop of B"), "{stop}");
    assert_eq!(summary.ending.exit_status(), ExitStatus::ControllerFault);
    // A latched its emergency stop; B took the ordinary stop and disable.
    for s in rig.controllers[ControllerId::A].snapshot().axes {
        assert!(s.status.has(AxisStatus::ESTOP), "A e-stopped");
    }
    for s in rig.controllers[ControllerId::B].snapshot().axes {
        assert!(!s.status.has(AxisStatus::ESTOP), "B not e-stopped");
        assert!(!s.status.has(AxisStatus::ENABLED), "B disabled");
    }
    let log = rig.log.drain();
    let last = log
        .events
        .last()
        .map(|(_, _, m)| m.clone())
        .unwrap_or_default();
    assert!(last.contains("emergency stop of A: confirmed"), "{last}");
}

// The peer freezes during the park, before its stop (reads, executes and answers nothing):
// neither the stop nor the emergency stop that follows it is confirmed, and the summary says
// so instead of "parked".
#[test]
fn a_peer_frozen_during_the_park_is_emergency_stopped_and_reported_not_confirmed() {
    let mut rig = rig(1.0);
    park_without_stopping(&mut rig);
    rig.controllers[ControllerId::B].inject(Fault::Stall);
    let summary = rig.runner.finish(Ok(()));
    let Ending::StopNotConfirmed { stop } = &summary.ending else {
        panic!("expected an unconfirmed stop, got {}", summary.ending);
    };
    assert!(
        stop.contains("A confirmed") && stop.contains("B NOT confirmed"),
        "{stop}"
    );
    assert!(
        stop.contains("emergency stop of B: NOT confirmed"),
        "{stop}"
    );
    assert_eq!(summary.ending.exit_status(), ExitStatus::ControllerFault);
}

// A second stop request whose stop a controller does not confirm: the emergency stop follows.
#[test]
fn an_unconfirmed_stop_at_once_falls_back_to_the_emergency_stop() {
    let mut rig = rig(600.0);
    rig.step_until(Phase::Run);
    let attempts = rig.runner.setup.links[ControllerId::B].link.retries + 1;
    rig.controllers[ControllerId::B].inject(Fault::DropReplies(attempts));
    let summary = rig.runner.finish(Err(Abort::AtOnce));
    let Ending::StoppedAtOnce { stop } = &summary.ending else {
        panic!("expected a stop at once, got {}", summary.ending);
    };
    assert!(stop.contains("emergency stop of B: confirmed"), "{stop}");
    for s in rig.controllers[ControllerId::B].snapshot().axes {
        assert!(s.status.has(AxisStatus::ESTOP), "B e-stopped");
    }
}
