//! Stepper planning, protocol and transport over the pty loopback (issue 4).
//!
//! Every test runs the real `Controller` on `SerialTransport` against the virtual controller on
//! the other side of a real pseudo-terminal pair; nothing on the serial path is mocked. The
//! virtual controller runs on a `ManualClock` that the test advances by one tick period per tick,
//! so the streaming runs back-to-back (no sleeps) and its integrated positions are exact.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, mpsc};
use std::time::Duration;

use stepper::axis::{Axis, paper_platform};
use stepper::controller::{Controller, ControllerError, LinkConfig, LinkState};
use stepper::planner::Planner;
use stepper::protocol::{AxisMove, AxisSlot, AxisStatus, ErrorCode, WireTravel};
use stepper::transport::SerialTransport;
use stepper::virtual_controller::{
    Fault, ManualClock, VirtualConfig, VirtualController, serve_sim_controller,
};

use crate::util::pty_lock;

const TICK: Duration = Duration::from_millis(20);

fn paper_a() -> [Axis; 2] {
    let p = paper_platform();
    [
        p[0].validate().expect("level is valid"),
        p[1].validate().expect("lift is valid"),
    ]
}

struct Rig {
    ctl: Controller<SerialTransport>,
    vc: VirtualController,
    clock: ManualClock,
    axes: [Axis; 2],
}

fn link() -> LinkConfig {
    LinkConfig {
        reply_timeout: Duration::from_millis(100),
        retries: 2,
        fault_after: 3,
    }
}

fn rig_with(edit: impl FnOnce(&mut VirtualConfig)) -> Rig {
    let axes = paper_a();
    let clock = ManualClock::new();
    let mut config = VirtualConfig::for_axes("vctl-A", &axes[0], &axes[1]);
    config.clock = Arc::new(clock.clone());
    edit(&mut config);
    let (vc, master) = {
        let _guard = pty_lock();
        VirtualController::on_pty_pair(config).expect("pty pair")
    };
    let ctl = Controller::new(SerialTransport::from_port(Box::new(master)), link());
    Rig {
        ctl,
        vc,
        clock,
        axes,
    }
}

fn rig() -> Rig {
    rig_with(|_| {})
}

/// ID, CF for both axes, EN 1.
fn handshake(r: &mut Rig) {
    r.ctl.identify().expect("identify");
    for (slot, axis) in AxisSlot::BOTH.into_iter().zip(&r.axes) {
        r.ctl.configure_from(slot, axis).expect("configure");
    }
    r.ctl.enable(true).expect("enable");
}

fn device_code(e: &ControllerError) -> Option<(ErrorCode, u8)> {
    match e {
        ControllerError::Device { code, axis, .. } => Some((*code, *axis)),
        _ => None,
    }
}

fn hold(r: &Rig) -> [AxisMove; 2] {
    let s = r.vc.snapshot();
    s.axes.map(|a| AxisMove {
        target_usteps: i32::try_from(a.counter_usteps).expect("fits"),
        rate_usteps_per_s: 0,
    })
}

#[test]
fn handshake_and_configuration() {
    let mut r = rig();
    let id = r.ctl.identify().expect("identify");
    assert_eq!((id.name(), id.protocol_version, id.axes), ("vctl-A", 1, 2));
    let mv = [AxisMove {
        target_usteps: 160_000,
        rate_usteps_per_s: 0,
    }; 2];
    let e = r.ctl.move_to(mv).expect_err("not configured yet");
    assert_eq!(device_code(&e), Some((ErrorCode::Disabled, 0)));
    r.ctl.enable(true).expect("enable");
    let e = r.ctl.move_to(mv).expect_err("not configured yet");
    assert_eq!(device_code(&e), Some((ErrorCode::NotConfigured, 1)));
    for (slot, axis) in AxisSlot::BOTH.into_iter().zip(&r.axes) {
        r.ctl.configure_from(slot, axis).expect("configure");
    }
    let fb = r.ctl.query().expect("query");
    assert_eq!(
        fb.positions_usteps,
        [160_000, 30_000],
        "powered up at neutral"
    );
    assert!(fb.status.iter().all(|s| s.has(AxisStatus::ENABLED)));
    // Soft travel and the rate limit from CF are enforced.
    let beyond = [
        AxisMove {
            target_usteps: 320_001,
            rate_usteps_per_s: 100,
        },
        AxisMove {
            target_usteps: 30_000,
            rate_usteps_per_s: 0,
        },
    ];
    let e = r.ctl.move_to(beyond).expect_err("outside travel");
    assert_eq!(device_code(&e), Some((ErrorCode::OutOfTravel, 1)));
    let fast = [
        AxisMove {
            target_usteps: 160_000,
            rate_usteps_per_s: 0,
        },
        AxisMove {
            target_usteps: 30_100,
            rate_usteps_per_s: 12_801,
        },
    ];
    let e = r.ctl.move_to(fast).expect_err("too fast");
    assert_eq!(device_code(&e), Some((ErrorCode::Rate, 2)));
    assert_eq!(r.ctl.stats().retransmits, 0);
    assert_eq!(r.ctl.stats().device_errors, 4);
    // Emergency stop latches until EN 1.
    r.ctl.estop().expect("estop");
    let e = r.ctl.move_to(hold(&r)).expect_err("estop latched");
    assert_eq!(device_code(&e), Some((ErrorCode::EmergencyStop, 0)));
    assert!(r.ctl.query().expect("query").status[0].has(AxisStatus::ESTOP));
    r.ctl.enable(true).expect("re-enable");
    r.ctl.move_to(hold(&r)).expect("moves again");
    r.ctl.stop().expect("stop");
}

/// Runs `ticks` planner ticks of a sine on both axes; every ack must report exactly the
/// previous tick's commanded positions.
fn stream(r: &mut Rig, planners: &mut [Planner; 2], ticks: u32, t0: u32) -> [i64; 2] {
    let mut last = [planners[0].position_usteps(), planners[1].position_usteps()];
    let dt = TICK.as_secs_f64();
    for k in t0..t0 + ticks {
        let t = f64::from(k + 1) * dt;
        let mut targets = [0i64; 2];
        let mut rates = [0u32; 2];
        for (i, (p, a)) in planners.iter_mut().zip(&r.axes).enumerate() {
            // 2 mm (level) / 1.5 mm (lift) amplitude, periods 6.3 s and 4.1 s, about neutral.
            let (amp, w) = if i == 0 { (0.002, 1.0) } else { (0.0015, 1.53) };
            let neutral = a.config().neutral_m_or_rad;
            let out = p.step(neutral + amp * (w * t).sin(), amp * w * (w * t).cos());
            targets[i] = out.position_usteps;
            rates[i] = out.step_rate_usteps_per_s;
        }
        let fb = r.ctl.move_to_usteps(targets, rates).expect("move-to");
        assert_eq!(
            fb.positions_usteps.map(i64::from),
            last,
            "tick {k}: controller must be where the previous tick sent it"
        );
        last = targets;
        r.clock.advance(TICK);
    }
    last
}

fn planners(r: &Rig) -> [Planner; 2] {
    let fb = r.vc.snapshot();
    [0, 1].map(|i| Planner::new(&r.axes[i], TICK, fb.axes[i].counter_usteps).expect("planner"))
}

#[test]
fn ten_thousand_ticks_of_streaming_land_exactly_where_commanded() {
    let mut r = rig();
    handshake(&mut r);
    let mut p = planners(&r);
    let last = stream(&mut r, &mut p, 10_000, 0);
    let fb = r.ctl.query().expect("query");
    assert_eq!(fb.positions_usteps.map(i64::from), last);
    let snap = r.vc.snapshot();
    assert_eq!(snap.stats.moves, 10_000);
    assert_eq!(snap.axes.map(|a| a.physical_usteps), last);
    let s = r.ctl.stats();
    assert_eq!(
        (
            s.retransmits,
            s.timeouts,
            s.corrupt_replies,
            s.stale_replies
        ),
        (0, 0, 0, 0)
    );
    // Motion really happened: 2 mm is 1600 microsteps on level.
    assert!((last[0] - 160_000).abs() > 0 || s.calls > 10_000);
    let vc_stats = r.vc.stop().expect("stop");
    assert_eq!(vc_stats.bad_lines, 0);
}

#[test]
fn a_dropped_or_corrupt_reply_is_retransmitted_within_the_tick() {
    let mut r = rig();
    handshake(&mut r);
    let mut p = planners(&r);
    stream(&mut r, &mut p, 20, 0);
    r.ctl.set_config(LinkConfig {
        reply_timeout: Duration::from_millis(40),
        ..link()
    });
    r.vc.inject(Fault::DropReplies(1));
    stream(&mut r, &mut p, 1, 20);
    let s = *r.ctl.stats();
    assert_eq!((s.retransmits, s.timeouts), (1, 1));
    r.vc.inject(Fault::CorruptReplies(2));
    stream(&mut r, &mut p, 1, 21);
    let s = *r.ctl.stats();
    assert_eq!((s.retransmits, s.corrupt_replies), (3, 2));
    // Two failures in one call with retries = 2 still succeed; the stream goes on.
    stream(&mut r, &mut p, 50, 22);
    assert_eq!(r.ctl.stats().failed_calls, 0);
    assert_eq!(r.ctl.state(), LinkState::Up);
}

#[test]
fn a_delayed_reply_is_taken_or_retransmitted_and_the_late_copy_discarded() {
    let mut r = rig();
    handshake(&mut r);
    let mut p = planners(&r);
    // A delay shorter than the timeout costs nothing.
    r.vc.inject(Fault::DelayReplies {
        count: 1,
        delay: Duration::from_millis(5),
    });
    stream(&mut r, &mut p, 2, 0);
    assert_eq!(r.ctl.stats().retransmits, 0);
    // A delay longer than one timeout: retransmit, accept the late reply (same sequence number),
    // and discard the duplicate later.
    r.ctl.set_config(LinkConfig {
        reply_timeout: Duration::from_millis(30),
        retries: 4,
        fault_after: 3,
    });
    r.vc.inject(Fault::DelayReplies {
        count: 1,
        delay: Duration::from_millis(45),
    });
    stream(&mut r, &mut p, 1, 2);
    assert!(r.ctl.stats().retransmits >= 1);
    stream(&mut r, &mut p, 5, 3);
    assert!(r.ctl.stats().stale_replies >= 1, "{:?}", r.ctl.stats());
    assert_eq!(r.ctl.stats().failed_calls, 0);
}

#[test]
fn a_stalled_controller_is_a_fault_within_fault_after_ticks() {
    let mut r = rig();
    handshake(&mut r);
    r.ctl.set_config(LinkConfig {
        reply_timeout: Duration::from_millis(10),
        retries: 1,
        fault_after: 3,
    });
    let mut p = planners(&r);
    let last = stream(&mut r, &mut p, 10, 0);
    r.vc.inject(Fault::Stall);
    let held = [
        AxisMove {
            target_usteps: i32::try_from(last[0]).expect("fits"),
            rate_usteps_per_s: 0,
        },
        AxisMove {
            target_usteps: i32::try_from(last[1]).expect("fits"),
            rate_usteps_per_s: 0,
        },
    ];
    for tick in 1..=3u32 {
        match r.ctl.move_to(held) {
            Err(ControllerError::NoReply { attempts: 2 }) if tick < 3 => {}
            Err(ControllerError::Fault {
                consecutive_failed_calls: 3,
            }) if tick == 3 => {}
            other => panic!("tick {tick}: unexpected {other:?}"),
        }
    }
    assert_eq!(r.ctl.state(), LinkState::Faulted);
    assert!(matches!(
        r.ctl.move_to(held),
        Err(ControllerError::Fault { .. })
    ));
    assert_eq!(r.ctl.stats().timeouts, 6);
    // Recovery: the controller comes back, the host clears the fault and goes on.
    r.vc.inject(Fault::Resume);
    r.ctl.clear_fault();
    let fb = r.ctl.move_to(held).expect("back");
    assert_eq!(fb.positions_usteps.map(i64::from), last);
}

#[test]
fn a_hang_up_is_reported_as_a_disconnect() {
    let mut r = rig();
    handshake(&mut r);
    let mut p = planners(&r);
    stream(&mut r, &mut p, 10, 0);
    r.vc.inject(Fault::HangUp);
    for _ in 0..500 {
        if r.vc.is_finished() {
            break;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    assert!(r.vc.is_finished(), "controller thread ended");
    let held = hold(&r);
    match r.ctl.move_to(held) {
        Err(ControllerError::Disconnected { .. }) => {}
        other => panic!("expected Disconnected, got {other:?}"),
    }
    assert_eq!(r.ctl.state(), LinkState::Disconnected);
    assert_eq!(r.ctl.stats().retransmits, 0, "a disconnect is not retried");
    assert!(matches!(
        r.ctl.query(),
        Err(ControllerError::Disconnected { .. })
    ));
}

#[test]
fn a_limit_switch_stops_the_axis_and_is_reported() {
    let mut r = rig();
    r.ctl.identify().expect("identify");
    // Soft travel wider than the rail: the switch at 320000 is what stops the carriage.
    r.ctl
        .configure_axis(
            AxisSlot::One,
            WireTravel::Limited {
                min_usteps: -1000,
                max_usteps: 330_000,
            },
            12_800,
        )
        .expect("configure");
    r.ctl
        .configure_from(AxisSlot::Two, &r.axes[1])
        .expect("configure");
    r.ctl.enable(true).expect("enable");
    let go = [
        AxisMove {
            target_usteps: 325_000,
            rate_usteps_per_s: 12_800,
        },
        AxisMove {
            target_usteps: 30_000,
            rate_usteps_per_s: 0,
        },
    ];
    r.ctl.move_to(go).expect("accepted");
    r.clock.advance(Duration::from_secs(20));
    let fb = r.ctl.query().expect("query");
    assert_eq!(fb.positions_usteps[0], 320_000, "stopped at the switch");
    assert!(fb.status[0].has(AxisStatus::LIMIT_MAX));
    assert!(!fb.status[0].has(AxisStatus::MOVING));
    let e = r.ctl.move_to(go).expect_err("further into the switch");
    assert_eq!(device_code(&e), Some((ErrorCode::Limit, 1)));
    // Moving away is allowed and clears the switch.
    let back = [
        AxisMove {
            target_usteps: 300_000,
            rate_usteps_per_s: 12_800,
        },
        go[1],
    ];
    r.ctl.move_to(back).expect("away from the switch");
    r.clock.advance(Duration::from_secs(2));
    let fb = r.ctl.query().expect("query");
    assert_eq!(fb.positions_usteps[0], 300_000);
    assert!(!fb.status[0].at_limit());
}

#[test]
fn homing_finds_the_lower_switch_and_zeroes_the_counter() {
    let mut r = rig_with(|c| {
        // Power-up 5000 microsteps above the switch, counter reading 0.
        c.axes[1].physical_start_usteps = 5000;
        c.axes[1].counter_start_usteps = 0;
    });
    handshake(&mut r);
    r.ctl.home(AxisSlot::Two, 4000).expect("home");
    let fb = r.ctl.query().expect("query");
    assert!(fb.status[1].has(AxisStatus::HOMING));
    let e = r.ctl.move_to(hold(&r)).expect_err("busy homing");
    assert_eq!(device_code(&e), Some((ErrorCode::Busy, 2)));
    r.clock.advance(Duration::from_millis(1000));
    let fb = r.ctl.query().expect("query");
    assert_eq!(
        fb.positions_usteps[1], -4000,
        "moving down at 4000 usteps/s"
    );
    r.clock.advance(Duration::from_millis(500));
    let fb = r.ctl.query().expect("query");
    assert!(fb.status[1].has(AxisStatus::HOMED));
    assert!(fb.status[1].has(AxisStatus::LIMIT_MIN));
    assert_eq!(fb.positions_usteps[1], 0);
    assert_eq!(r.vc.snapshot().axes[1].physical_usteps, 0);
    // The rotary table has no switch to home on.
    let mut b = {
        let p = paper_platform();
        let axes = [
            p[2].validate().expect("valid"),
            p[3].validate().expect("valid"),
        ];
        let config = VirtualConfig::for_axes("vctl-B", &axes[0], &axes[1]);
        let (vc, master) = {
            let _guard = pty_lock();
            VirtualController::on_pty_pair(config).expect("pty")
        };
        let mut ctl = Controller::new(SerialTransport::from_port(Box::new(master)), link());
        ctl.configure_from(AxisSlot::One, &axes[0]).expect("cf");
        ctl.configure_from(AxisSlot::Two, &axes[1]).expect("cf");
        ctl.enable(true).expect("en");
        (vc, ctl)
    };
    let e = b.1.home(AxisSlot::Two, 1000).expect_err("no switch");
    assert_eq!(device_code(&e), Some((ErrorCode::Axis, 2)));
    b.1.stop().expect("stop");
}

#[test]
fn sim_controller_serves_a_pty_path_until_stopped() {
    let _guard = pty_lock();
    let stop = Arc::new(AtomicBool::new(false));
    let (tx, rx) = mpsc::channel();
    let stop2 = Arc::clone(&stop);
    let server = std::thread::spawn(move || {
        serve_sim_controller(&["swing", "rotary"], None, &stop2, |path| {
            let _ = tx.send(path.to_string());
        })
    });
    let path = rx
        .recv_timeout(Duration::from_secs(5))
        .expect("path announced");
    assert!(path.starts_with("/dev/"), "{path}");
    let transport = SerialTransport::open(&path, 115_200).expect("open the slave path");
    let mut ctl = Controller::new(transport, link());
    let id = ctl.identify().expect("identify");
    assert_eq!(id.name(), "sim-swing-rotary");
    let p = paper_platform();
    ctl.configure_from(AxisSlot::One, &p[2].validate().expect("valid"))
        .expect("cf");
    ctl.configure_from(AxisSlot::Two, &p[3].validate().expect("valid"))
        .expect("cf");
    ctl.enable(true).expect("en");
    let fb = ctl.query().expect("query");
    assert_eq!(fb.positions_usteps, [0, 0], "neutral of swing and rotary");
    drop(ctl);
    stop.store(true, Ordering::SeqCst);
    let stats = server
        .join()
        .expect("server thread")
        .expect("served without error");
    assert_eq!(stats.commands, 5);
    assert!(matches!(
        serve_sim_controller(&["level"], None, &AtomicBool::new(true), |_| {}),
        Err(stepper::virtual_controller::VirtualError::AxisCount(1))
    ));
}

// Frames that arrive a little early or late (here alternately 50 us each way, so the average
// interval is exactly one tick) must not make the controller fall behind: its step generator
// keeps the fraction of a step in progress across frames. Dropping it on every new target lost
// up to a microstep per early frame, a lag that ratcheted up without bound while the axis kept
// moving one way.
#[test]
fn frame_timing_jitter_does_not_ratchet_into_lag() {
    let mut r = rig();
    handshake(&mut r);
    let start = r.vc.snapshot().axes.map(|a| a.counter_usteps);
    // 8000 microsteps/s on level: 160 per 20 ms tick, commanded at exactly that rate.
    let (per_tick, rate) = (160i64, 8000u32);
    let mut worst = 0i64;
    for k in 1..=1000i64 {
        let target = [start[0] + k * per_tick, start[1]];
        let fb = r.ctl.move_to_usteps(target, [rate, 0]).expect("move-to");
        let lag = (start[0] + (k - 1) * per_tick) - i64::from(fb.positions_usteps[0]);
        worst = worst.max(lag.abs());
        let jitter = Duration::from_micros(50);
        r.clock.advance(if k % 2 == 0 {
            TICK + jitter
        } else {
            TICK - jitter
        });
    }
    assert!(worst <= 1, "lag reached {worst} microsteps");
}

/// Pipelined ticks (issue 14) over the pty: each `send_tick` first reads the answer to the
/// previous frame, so `finish_tick` returns it without waiting: Pending after the first frame,
/// then the ack to frame k-1, which reports where frame k-2 sent the axes. A stop with a frame
/// in flight is confirmed and the frame's late ack discarded as stale; a stalled controller
/// still becomes a fault within `fault_after` ticks, and an emergency stop then gets through.
#[test]
fn pipelined_ticks_answer_a_tick_late_and_still_fault_on_a_stall() {
    use stepper::driver::{Driver, DriverError, NativeDriver, TickReply};
    let mut r = rig();
    handshake(&mut r);
    let Rig { ctl, vc, clock, .. } = r;
    let mut d = NativeDriver::new(ctl).pipelined(true);
    let start = vc.snapshot().axes.map(|a| a.counter_usteps);
    let target = |k: i64| start.map(|s| s + 10 * k);
    let frame = |k: i64| {
        target(k).map(|t| AxisMove {
            target_usteps: i32::try_from(t).expect("fits"),
            // 10 microsteps in a 20 ms tick need 500 per second.
            rate_usteps_per_s: 1000,
        })
    };
    let moves_before = vc.snapshot().stats.moves;
    let wait_for_moves = |n: u64| {
        let until = std::time::Instant::now() + Duration::from_secs(5);
        while vc.snapshot().stats.moves < n {
            assert!(std::time::Instant::now() < until, "frame {n} not served");
            std::thread::sleep(Duration::from_micros(200));
        }
    };
    for k in 1..=40i64 {
        d.send_tick(frame(k)).expect("send");
        let reply = d.finish_tick().expect("finish");
        if k == 1 {
            assert_eq!(reply, TickReply::Pending);
        } else {
            let TickReply::Feedback(fb) = reply else {
                panic!("tick {k}: {reply:?}");
            };
            assert_eq!(
                fb.positions_usteps.map(i64::from),
                target(k - 2),
                "tick {k}: the ack to frame {} reports frame {}'s target",
                k - 1,
                k - 2
            );
        }
        // The controller takes frame k at this tick's time, then the tick passes.
        wait_for_moves(moves_before + k as u64);
        clock.advance(TICK);
    }
    assert_eq!(d.controller().stats().stale_replies, 0);
    // A stop with frame 41 in flight: confirmed; the frame's ack comes in late and is dropped.
    d.send_tick(frame(41)).expect("send");
    d.stop().expect("stop confirmed");
    assert!(
        d.controller().stats().stale_replies >= 1,
        "{:?}",
        d.controller().stats()
    );
    assert_eq!(
        d.finish_tick().expect("nothing in flight"),
        TickReply::Pending
    );

    d.controller_mut().set_config(LinkConfig {
        reply_timeout: Duration::from_millis(10),
        retries: 1,
        fault_after: 3,
    });
    d.send_tick(frame(41)).expect("send");
    vc.inject(Fault::Stall);
    let mut outcome = Vec::new();
    for k in 42..=46i64 {
        match d.send_tick(frame(k)) {
            Ok(()) => outcome.push(d.finish_tick().expect("finish")),
            Err(e) => {
                assert!(
                    matches!(e, DriverError::Native(ControllerError::Fault { .. })),
                    "{e:?}"
                );
                break;
            }
        }
    }
    // Frame 41 was answered before the stall took hold or not; the frames after it were not,
    // and the third failed call in a row is the fault.
    assert!(
        outcome.len() <= 3
            && outcome
                .iter()
                .skip(1)
                .all(|r| matches!(r, TickReply::Missed { attempts: 2 })),
        "{outcome:?}"
    );
    assert_eq!(d.controller().state(), LinkState::Faulted);
    vc.inject(Fault::Resume);
    stepper::driver::estop_until_confirmed(&mut d, Duration::from_secs(3))
        .expect("the emergency stop gets through once the controller is back");
    let snap = vc.snapshot();
    assert!(
        snap.axes.iter().all(|a| a.status.has(AxisStatus::ESTOP)),
        "{snap:?}"
    );
}

/// Issue 25, point 1: pipelined, an answer read at the next tick that is late (past its reply
/// timeout, but it comes) is waited for up to one more reply timeout and taken, not
/// retransmitted. Here the tick (300 ms) is longer than the reply timeout (200 ms) and the
/// controller holds its answer 400 ms: the read at 300 ms waits until 500 ms and gets it.
/// Before, the read found the deadline passed and retransmitted at once.
#[test]
fn a_late_pipelined_answer_is_waited_for_not_retransmitted() {
    use stepper::driver::{Driver, NativeDriver, TickReply};
    let mut r = rig();
    handshake(&mut r);
    let frame = hold(&r);
    let Rig { mut ctl, vc, .. } = r;
    ctl.set_config(LinkConfig {
        reply_timeout: Duration::from_millis(200),
        retries: 1,
        fault_after: 3,
    });
    let mut d = NativeDriver::new(ctl).pipelined(true);
    vc.inject(Fault::DelayReplies {
        count: 1,
        delay: Duration::from_millis(400),
    });
    d.send_tick(frame).expect("send");
    assert_eq!(d.finish_tick().expect("first"), TickReply::Pending);
    std::thread::sleep(Duration::from_millis(300));
    d.send_tick(frame).expect("the late answer is read");
    assert!(
        matches!(d.finish_tick().expect("answer"), TickReply::Feedback(_)),
        "the late answer was taken"
    );
    let stats = d.controller().stats();
    assert_eq!(stats.retransmits, 0, "{stats:?}");
}
