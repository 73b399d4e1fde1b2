//! The virtual plant behind the virtual controller (issue 23, point 5), over the pty loopback:
//! the real `Controller` on `SerialTransport` against a `VirtualController` on a `ManualClock`,
//! each effect checked against its closed form. The counter keeps reporting the steps issued;
//! the plate (`snapshot().axes[i].plate_usteps`, `plate_now()`) is what really moved.

use std::f64::consts::{PI, TAU};
use std::sync::Arc;
use std::time::Duration;

use proptest::prelude::*;
use stepper::axis::{Axis, paper_platform};
use stepper::controller::{Controller, LinkConfig};
use stepper::planner::Planner;
use stepper::protocol::{AxisMove, AxisSlot, AxisStatus};
use stepper::transport::{SerialTransport, Transport};
use stepper::virtual_controller::{
    InMemoryController, InMemoryHandle, ManualClock, Mode, PlantParams, PullOut, VirtualAxis,
    VirtualConfig, VirtualController,
};

use crate::util::pty_lock;

const TICK: Duration = Duration::from_millis(20);

/// The paper platform's swing (slot 1) and lift (slot 2): one angular, one linear axis.
fn axes() -> [Axis; 2] {
    let p = paper_platform();
    [
        p[2].validate().expect("swing is valid"),
        p[1].validate().expect("lift is valid"),
    ]
}

fn link() -> LinkConfig {
    LinkConfig {
        reply_timeout: Duration::from_millis(100),
        retries: 2,
        fault_after: 3,
    }
}

fn config(plants: [PlantParams; 2], clock: &ManualClock) -> (VirtualConfig, [Axis; 2]) {
    let axes = axes();
    let mut c = VirtualConfig::for_axes("plant", &axes[0], &axes[1]);
    c.axes = [0, 1].map(|i| VirtualAxis::from_axis(&axes[i]).with_plant(&plants[i], &axes[i]));
    c.clock = Arc::new(clock.clone());
    (c, axes)
}

struct Rig<T: Transport> {
    ctl: Controller<T>,
    clock: ManualClock,
    axes: [Axis; 2],
}

/// A pty rig: the controller thread serves the slave side.
fn pty_rig(plants: [PlantParams; 2]) -> (Rig<SerialTransport>, VirtualController) {
    let clock = ManualClock::new();
    let (cfg, axes) = config(plants, &clock);
    let (vc, master) = {
        let _guard = pty_lock();
        VirtualController::on_pty_pair(cfg).expect("pty pair")
    };
    let ctl = Controller::new(SerialTransport::from_port(Box::new(master)), link());
    let mut r = Rig { ctl, clock, axes };
    handshake(&mut r);
    (r, vc)
}

/// An in-memory rig (the same model, no line): for the property test's many cases.
fn memory_rig(plants: [PlantParams; 2]) -> (Rig<InMemoryController>, InMemoryHandle) {
    let clock = ManualClock::new();
    let (cfg, axes) = config(plants, &clock);
    let (line, handle) = InMemoryController::new(cfg).expect("in-memory");
    let ctl = Controller::with_clock(line, link(), Arc::new(clock.clone()));
    let mut r = Rig { ctl, clock, axes };
    handshake(&mut r);
    (r, handle)
}

fn handshake<T: Transport>(r: &mut Rig<T>) {
    r.ctl.identify().expect("identify");
    for (slot, axis) in AxisSlot::BOTH.into_iter().zip(&r.axes) {
        r.ctl.configure_from(slot, axis).expect("configure");
    }
    r.ctl.enable(true).expect("enable");
}

/// Streams `ticks` ticks of `target(i, t_s)` (SI position of axis `i` at `t_s`, with its
/// velocity) through per-axis planners from neutral, calling `each` after every tick with
/// the tick's end time.
fn stream<T: Transport>(
    r: &mut Rig<T>,
    ticks: u32,
    target: impl Fn(usize, f64) -> (f64, f64),
    mut each: impl FnMut(&mut Rig<T>, f64),
) {
    let mut planners =
        [0, 1].map(|i| Planner::new(&r.axes[i], TICK, r.axes[i].neutral_usteps()).expect("plan"));
    let dt = TICK.as_secs_f64();
    for k in 0..ticks {
        let t = f64::from(k + 1) * dt;
        let mut targets = [0i64; 2];
        let mut rates = [0u32; 2];
        for (i, p) in planners.iter_mut().enumerate() {
            let (x, v) = target(i, t);
            let out = p.step(x, v);
            targets[i] = out.position_usteps;
            rates[i] = out.step_rate_usteps_per_s;
        }
        r.ctl.move_to_usteps(targets, rates).expect("move-to");
        r.clock.advance(TICK);
        each(r, t);
    }
}

fn deg(x: f64) -> f64 {
    x.to_radians()
}

// No plant table: the plate and the shaft are where the counter says, at every tick, and a plant
// whose only effect is a pull-out curve far above the planner's limits (so the plant's path runs
// but nothing is lost) counts exactly the same steps as the ideal one and its plate follows the
// step train to within the step in progress.
#[test]
fn ideal_plant_is_the_counter() {
    let far = PlantParams {
        pullout: Some(PullOut {
            speed_m_or_rad_per_s: 10.0,
            accel_m_or_rad_per_s2: 1e4,
        }),
        ..PlantParams::default()
    };
    let (mut ideal, vi) = pty_rig([PlantParams::default(); 2]);
    let (mut far_rig, vf) = pty_rig([far; 2]);
    let sine = |i: usize, t: f64| {
        let (a, w) = if i == 0 { (deg(4.0), 1.3) } else { (0.01, 0.9) };
        let n = if i == 0 { 0.0 } else { 0.0375 };
        (n + a * (w * t).sin(), a * w * (w * t).cos())
    };
    let mut counters = Vec::new();
    stream(&mut ideal, 600, sine, |r, _| {
        let fb = r.ctl.query().expect("query");
        let s = vi.snapshot();
        for (i, a) in s.axes.iter().enumerate() {
            let x = a.physical_usteps as f64;
            assert_eq!((a.shaft_usteps, a.plate_usteps, a.lost_usteps), (x, x, 0.0));
            assert_eq!(vi.plate_now()[i], x);
        }
        counters.push(fb.positions_usteps);
    });
    let mut k = 0;
    stream(&mut far_rig, 600, sine, |r, _| {
        let fb = r.ctl.query().expect("query");
        assert_eq!(fb.positions_usteps, counters[k], "tick {k}");
        k += 1;
        for a in vf.snapshot().axes {
            assert_eq!(a.lost_usteps, 0.0);
            assert!(
                (a.plate_usteps - a.physical_usteps as f64).abs() < 1.0,
                "{a:?}"
            );
        }
    });
    assert!(
        counters
            .iter()
            .any(|c| (c[0] - counters[0][0]).abs() > 1000),
        "it moved"
    );
}

// Eq. P2 on a slow sine through the real planner and line: the plate's amplitude (half its
// crest-to-trough height) is the commanded amplitude less half the backlash, A - b/2, and the
// loop of plate against shaft is b wide (on the up stroke the plate trails by b/2, on the down
// stroke it leads by b/2). 0.1 deg on swing (200 microsteps), 1 mm on lift.
#[test]
fn backlash_on_a_slow_sine() {
    let b = [deg(0.1), 0.001];
    let plants = b.map(|b| PlantParams {
        backlash_m_or_rad: b,
        ..PlantParams::default()
    });
    let (mut r, vc) = pty_rig(plants);
    let amp = [deg(5.0), 0.02];
    let w = TAU / 8.0;
    let neutral = [0.0, 0.0375];
    let (mut lo, mut hi) = ([f64::MAX; 2], [f64::MIN; 2]);
    let (mut lag_lo, mut lag_hi) = ([f64::MAX; 2], [f64::MIN; 2]);
    let (mut shaft_lo, mut shaft_hi) = ([f64::MAX; 2], [f64::MIN; 2]);
    let target = |i: usize, t: f64| {
        (
            neutral[i] + amp[i] * (w * t).sin(),
            amp[i] * w * (w * t).cos(),
        )
    };
    // 3 periods of 8 s; the first half period takes up the gap.
    stream(&mut r, 1200, target, |r, t| {
        let s = vc.snapshot();
        if t < 4.0 {
            return;
        }
        for i in 0..2 {
            let a = s.axes[i];
            let k = r.axes[i].usteps_per_unit();
            lo[i] = lo[i].min(a.plate_usteps / k);
            hi[i] = hi[i].max(a.plate_usteps / k);
            shaft_lo[i] = shaft_lo[i].min(a.shaft_usteps / k);
            shaft_hi[i] = shaft_hi[i].max(a.shaft_usteps / k);
            let lag = (a.shaft_usteps - a.plate_usteps) / k;
            lag_lo[i] = lag_lo[i].min(lag);
            lag_hi[i] = lag_hi[i].max(lag);
        }
    });
    for i in 0..2 {
        let k = r.axes[i].usteps_per_unit();
        let commanded = (shaft_hi[i] - shaft_lo[i]) / 2.0;
        let plate = (hi[i] - lo[i]) / 2.0;
        // Within a microstep of the planner's commanded amplitude (its output is whole steps).
        assert!(
            (commanded - amp[i]).abs() <= 1.0 / k,
            "axis {i}: {commanded}"
        );
        assert!(
            (plate - (commanded - b[i] / 2.0)).abs() < 1e-6 / k,
            "axis {i}: plate amplitude {plate}, commanded {commanded}, b {}",
            b[i]
        );
        let width = lag_hi[i] - lag_lo[i];
        assert!((width - b[i]).abs() < 1e-9, "axis {i}: loop width {width}");
    }
}

/// The closed-form response of `x'' + 2 zeta w x' + w^2 x = w^2 u` from rest to a ramp `u`
/// of slope `rate` that stops after `t_ramp_s` (the unit-ramp response
/// `R(t) = t - 2 zeta / w + e^(-zeta w t) (2 zeta / w cos(w_d t) + (2 zeta^2 - 1) / w_d sin(w_d t))`,
/// superposed: `x = rate (R(t) - R(t - T))`).
fn ramp_hold_response(w: f64, zeta: f64, rate: f64, t_ramp_s: f64, t: f64) -> f64 {
    let wd = w * (1.0 - zeta * zeta).sqrt();
    let ramp = |t: f64| {
        if t <= 0.0 {
            return 0.0;
        }
        t - 2.0 * zeta / w
            + (-zeta * w * t).exp()
                * (2.0 * zeta / w * (wd * t).cos()
                    + (2.0 * zeta * zeta - 1.0) / wd * (wd * t).sin())
    };
    rate * (ramp(t) - ramp(t - t_ramp_s))
}

// Eq. P3/P4 against the closed form: one move of 800 microsteps (1 mm on lift, 0.4 deg on swing)
// at 12 800 microsteps/s, the plate read with plate_now() every millisecond; its trajectory
// matches the ramp-and-hold response, its overshoot the step response's
// exp(-pi zeta / sqrt(1 - zeta^2)) (less the ramp's small rounding of it) and the time between
// its first two peaks the damped period 2 pi / w_d.
#[test]
fn compliance_matches_the_second_order_closed_form() {
    let modes = [(2.0, 0.1), (5.0, 0.05)];
    let plants = modes.map(|(f, z)| PlantParams {
        mode: Some(Mode {
            natural_hz: f,
            damping_ratio: z,
        }),
        ..PlantParams::default()
    });
    let (mut r, vc) = pty_rig(plants);
    let start = vc.snapshot().axes.map(|a| a.counter_usteps);
    let d = 800i64;
    let rate = 12_800u32;
    let moves = [0, 1].map(|i| AxisMove {
        target_usteps: i32::try_from(start[i] + d).expect("fits"),
        rate_usteps_per_s: rate,
    });
    r.ctl.move_to(moves).expect("move");
    let t_ramp = d as f64 / f64::from(rate);
    let mut samples = [Vec::new(), Vec::new()];
    for ms in 1..=3000u64 {
        r.clock.advance(Duration::from_millis(1));
        let p = vc.plate_now();
        for i in 0..2 {
            samples[i].push((ms as f64 * 1e-3, p[i] - start[i] as f64));
        }
    }
    for (i, (f, zeta)) in modes.into_iter().enumerate() {
        let w = TAU * f;
        let wd = w * (1.0 - zeta * zeta).sqrt();
        for &(t, x) in &samples[i] {
            let want = ramp_hold_response(w, zeta, f64::from(rate), t_ramp, t);
            // The step train is exact; the hold is linear over each 0.25 ms plant step.
            assert!((x - want).abs() < 0.05, "axis {i} t {t}: {x} vs {want}");
        }
        let peaks: Vec<(f64, f64)> = samples[i]
            .windows(3)
            .filter(|s| s[1].1 > s[0].1 && s[1].1 >= s[2].1 && s[1].1 > d as f64)
            .map(|s| s[1])
            .collect();
        let (t1, x1) = peaks[0];
        let (t2, _) = peaks[1];
        let period = TAU / wd;
        assert!(
            (t2 - t1 - period).abs() <= 2.5e-3,
            "axis {i}: {} vs {period}",
            t2 - t1
        );
        // The first peak against the closed form's, found on a 10 us grid (the 1 ms sampling
        // misses it by at most (w * 0.5 ms)^2 / 2 of the ringing).
        let want_peak = (0..200_000)
            .map(|n| ramp_hold_response(w, zeta, f64::from(rate), t_ramp, n as f64 * 1e-5))
            .fold(f64::MIN, f64::max);
        assert!(
            (x1 - want_peak).abs() < 0.2,
            "axis {i}: peak {x1} vs {want_peak}"
        );
        let overshoot = x1 / d as f64 - 1.0;
        let step = (-PI * zeta / (1.0 - zeta * zeta).sqrt()).exp();
        // A ramp of T scales the ringing by about |sin(w_d T / 2) / (w_d T / 2)| (light
        // damping): the step response's overshoot, rounded by the ramp.
        let rounded = step * ((wd * t_ramp / 2.0).sin() / (wd * t_ramp / 2.0)).abs();
        assert!(
            (overshoot - rounded).abs() < 0.1 * step,
            "axis {i}: overshoot {overshoot}, step {step}, with the ramp {rounded}"
        );
    }
    // The counter said it was there all along.
    let fb = r.ctl.query().expect("query");
    assert_eq!(fb.positions_usteps.map(i64::from), start.map(|s| s + d));
}

// The dead band: moves smaller than it, either way, do not move the plate; a larger one moves
// it by the move less the dead band (rigid axis: dragged at d behind the gear).
#[test]
fn deadband_holds_small_moves() {
    let d_usteps = 100.0;
    let (mut r, vc) = pty_rig([0, 1].map(|i| PlantParams {
        deadband_m_or_rad: d_usteps / axes()[i].usteps_per_unit(),
        ..PlantParams::default()
    }));
    let start = vc.snapshot().axes.map(|a| a.counter_usteps);
    let plate0 = vc.plate_now();
    for offset in [40i64, -60, 90, -95, 0, 99] {
        let moves = [0, 1].map(|i| AxisMove {
            target_usteps: i32::try_from(start[i] + offset).expect("fits"),
            rate_usteps_per_s: 4000,
        });
        r.ctl.move_to(moves).expect("move");
        r.clock.advance(Duration::from_millis(200));
        let p = vc.plate_now();
        let fb = r.ctl.query().expect("query");
        for i in 0..2 {
            let counter = i64::from(fb.positions_usteps[i]);
            assert_eq!(counter, start[i] + offset, "the counter moved");
            assert_eq!(p[i], plate0[i], "offset {offset}: the plate moved");
        }
    }
    let moves = [0, 1].map(|i| AxisMove {
        target_usteps: i32::try_from(start[i] + 500).expect("fits"),
        rate_usteps_per_s: 4000,
    });
    r.ctl.move_to(moves).expect("move");
    r.clock.advance(Duration::from_millis(500));
    let p = vc.plate_now();
    for i in 0..2 {
        assert!((p[i] - (start[i] as f64 + 400.0)).abs() < 1e-6, "{}", p[i]);
    }
}

// Eq. P1 crossed: lift's pull-out speed 8 mm/s below a sine that needs 12.6 mm/s (12 mm
// amplitude, from rest at its trough). The counter reports every step issued; the shaft falls
// behind it by the steps lost, and the plate with it: 2 A sqrt(1 - (v_po / V)^2) = 18.5 mm on
// the up stroke (signed: the down stroke's loss cancels it in position).
#[test]
fn crossing_the_pullout_curve_loses_steps() {
    let lift = PlantParams {
        pullout: Some(PullOut {
            speed_m_or_rad_per_s: 0.008,
            accel_m_or_rad_per_s2: 1.0,
        }),
        ..PlantParams::default()
    };
    let (mut r, vc) = pty_rig([PlantParams::default(), lift]);
    let mut max_lost: f64 = 0.0;
    stream(
        &mut r,
        500,
        |i, t| {
            // From rest at the trough, so the planner follows from the first tick.
            let (a, w) = (0.012, 1.05);
            let n = if i == 0 { 0.0 } else { 0.0375 };
            (n + a * (1.0 - (w * t).cos()), a * w * (w * t).sin())
        },
        |r, _| {
            let fb = r.ctl.query().expect("query");
            let a = vc.snapshot().axes[1];
            assert_eq!(i64::from(fb.positions_usteps[1]), a.counter_usteps);
            assert!((a.physical_usteps as f64 - a.lost_usteps - a.shaft_usteps).abs() < 1.0);
            assert_eq!(a.shaft_usteps, a.plate_usteps, "rigid, no backlash");
            max_lost = max_lost.max(a.lost_usteps.abs());
        },
    );
    // The bound: a half period's loss, in microsteps (800 a millimetre), less the frames at the
    // edges of the band (a tick's travel each).
    let (amp, v, v_po): (f64, f64, f64) = (12.0, 12.0 * 1.05, 8.0);
    let bound = 2.0 * amp * (1.0 - (v_po / v) * (v_po / v)).sqrt() * 800.0;
    assert!(
        max_lost > bound - 2.0 * 0.02 * v * 800.0 && max_lost < bound + 2.0 * 0.02 * v * 800.0,
        "lost {max_lost}, bound {bound}"
    );
    assert_eq!(
        vc.snapshot().axes[0].lost_usteps,
        0.0,
        "swing has no pull-out"
    );
}

// Homing with a plant: the lower switch acts on the plate, the controller backs off to where it
// releases, and the counter reads the switch there; with 1 mm of backlash on lift the shaft is
// then about b/2 above the switch position (the gap taken up upward) and the plate just off it.
#[test]
fn homing_latches_on_the_plate() {
    let lift = PlantParams {
        backlash_m_or_rad: 0.001,
        ..PlantParams::default()
    };
    let (mut r, vc) = pty_rig([PlantParams::default(), lift]);
    r.ctl.home(AxisSlot::Two, 6400).expect("home");
    for _ in 0..400 {
        r.clock.advance(Duration::from_millis(20));
        let fb = r.ctl.query().expect("query");
        if fb.status[1].has(AxisStatus::HOMED) && !fb.status[1].has(AxisStatus::HOMING) {
            break;
        }
    }
    let fb = r.ctl.query().expect("query");
    assert!(fb.status[1].has(AxisStatus::HOMED), "{:?}", fb.status[1]);
    assert!(!fb.status[1].has(AxisStatus::LIMIT_MIN), "off the switch");
    assert_eq!(fb.positions_usteps[1], 0, "the counter reads the switch");
    let a = vc.snapshot().axes[1];
    assert!(a.plate_usteps > 0.0 && a.plate_usteps < 2.0, "{a:?}");
    assert!(
        (a.shaft_usteps - a.plate_usteps - 400.0).abs() < 2.0,
        "{a:?}"
    );
    // The first move up moves the plate at once.
    r.ctl
        .move_to([
            AxisMove {
                target_usteps: 0,
                rate_usteps_per_s: 0,
            },
            AxisMove {
                target_usteps: 100,
                rate_usteps_per_s: 4000,
            },
        ])
        .expect("move up");
    r.clock.advance(Duration::from_millis(100));
    let p = vc.plate_now()[1];
    assert!((p - a.plate_usteps - 100.0).abs() < 2.0, "{p}");
}

fn sine_under(speed: f64, accel: f64) -> impl Fn(usize, f64) -> (f64, f64) {
    // Amplitude and frequency at the axis's speed and acceleration limits: a w = speed,
    // a w^2 = accel.
    move |i, t| {
        let w = accel / speed;
        let a = speed / w;
        let n = if i == 0 { 0.0 } else { 0.0375 };
        (n + a * (w * t).sin(), a * w * (w * t).cos())
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    // Eq. P1 not crossed: whatever the curve, if it lies above the planner's limits (the axis's
    // speed and acceleration limits, plus the rate quantisation of ceil(d / dt), 1 microstep/s
    // a tick) the motor never loses a step, on a sine that rides those limits.
    #[test]
    fn under_the_pullout_curve_no_step_is_lost(
        speed_margin in 1.05f64..4.0,
        accel_margin in 1.05f64..4.0,
        drive in 0.3f64..1.0,
    ) {
        let ax = axes();
        let tick = TICK.as_secs_f64();
        let plants = [0, 1].map(|i| {
            let a = &ax[i];
            let k = a.usteps_per_unit();
            let v_max = a.config().max_speed_m_or_rad_per_s;
            // The planner's rate change per tick is at most a_max dt + 2 microsteps / dt.
            let a_need = a.config().max_accel_m_or_rad_per_s2 + 2.0 / (tick * tick) / k;
            let v_po = v_max * speed_margin;
            PlantParams {
                pullout: Some(PullOut {
                    speed_m_or_rad_per_s: v_po,
                    accel_m_or_rad_per_s2: a_need * accel_margin / (1.0 - v_max / v_po),
                }),
                ..PlantParams::default()
            }
        });
        let (mut r, h) = memory_rig(plants);
        let lift = ax[1].config();
        let swing = ax[0].config();
        let sine_l = sine_under(lift.max_speed_m_or_rad_per_s * drive, lift.max_accel_m_or_rad_per_s2);
        let sine_s = sine_under(swing.max_speed_m_or_rad_per_s * drive, swing.max_accel_m_or_rad_per_s2);
        stream(&mut r, 300, |i, t| if i == 0 { sine_s(i, t) } else { sine_l(i, t) }, |_, _| {});
        for a in h.snapshot().axes {
            prop_assert_eq!(a.lost_usteps, 0.0);
        }
        // The same sine with the curve at 90 % of what it drives loses steps.
        let slow = [0, 1].map(|i| PlantParams {
            pullout: Some(PullOut {
                speed_m_or_rad_per_s: ax[i].config().max_speed_m_or_rad_per_s * drive * 0.9,
                accel_m_or_rad_per_s2: f64::INFINITY,
            }),
            ..PlantParams::default()
        });
        let (mut r, h) = memory_rig(slow);
        let mut lost = [0.0f64; 2];
        stream(&mut r, 300, |i, t| if i == 0 { sine_s(i, t) } else { sine_l(i, t) }, |_, _| {
            for (l, a) in lost.iter_mut().zip(h.snapshot().axes) {
                *l = l.max(a.lost_usteps.abs());
            }
        });
        prop_assert!(lost.iter().all(|&l| l > 0.0), "{:?}", lost);
    }
}

// `platformd sim-controller --plant FILE`: a bad key is a located error, exit 2; a good file puts
// the plant behind the served axes, seen through the protocol where it shows: lift's lower
// switch acts on the plate, which a 5 mm dead band holds 5 mm above the shaft on a downward
// move, so with the counter at travel_min the switch is not pressed (it is without the plant).
#[test]
fn sim_controller_takes_a_plant_file() {
    use crate::util::{SimController, platformd_bin, temp_dir};

    let dir = temp_dir("plant_sim_controller");
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "[plant.lift]\nnatural_hz = 900\n").expect("write");
    let out = std::process::Command::new(platformd_bin())
        .args(["sim-controller", "--axes", "swing,lift", "--plant"])
        .arg(&bad)
        .output()
        .expect("runs");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("bad.toml:2:14") && err.contains("plant.lift.natural_hz"),
        "{err}"
    );
    assert!(err.contains("<= 200 Hz"), "{err}");

    let good = dir.join("plant.toml");
    std::fs::write(&good, "[plant.lift]\ndeadband_mm = 5\n").expect("write");
    let plant = good.to_str().expect("utf-8 path");
    for with_plant in [false, true] {
        let mut args = vec!["--axes", "swing,lift", "--baud", "0"];
        if with_plant {
            args.extend(["--plant", plant]);
        }
        let fb = down_to_travel_min(&SimController::start(&args));
        assert_eq!(fb.positions_usteps[1], 0, "the counter reads travel_min");
        assert_eq!(
            fb.status[1].has(AxisStatus::LIMIT_MIN),
            !with_plant,
            "plant {with_plant}: {:?}",
            fb.status[1]
        );
    }
}

/// Drives lift from neutral down to its travel_min (0) on a sim-controller process, and the
/// feedback once it stands.
fn down_to_travel_min(sim: &crate::util::SimController) -> stepper::protocol::Feedback {
    let transport = {
        let _guard = pty_lock();
        SerialTransport::open(&sim.path, 115_200).expect("open the printed path")
    };
    let mut r = Rig {
        ctl: Controller::new(transport, link()),
        clock: ManualClock::new(),
        axes: axes(),
    };
    handshake(&mut r);
    r.ctl
        .move_to([
            AxisMove {
                target_usteps: 0,
                rate_usteps_per_s: 0,
            },
            AxisMove {
                target_usteps: 0,
                rate_usteps_per_s: 12_800,
            },
        ])
        .expect("down to the switch");
    let mut fb = r.ctl.query().expect("query");
    // Real time: 37.5 mm at 16 mm/s; polled until the axis stands (no bound asserted).
    for _ in 0..600 {
        if !fb.status[1].has(AxisStatus::MOVING) {
            break;
        }
        std::thread::sleep(Duration::from_millis(100));
        fb = r.ctl.query().expect("query");
    }
    fb
}

// `daemon::sim::Simulation::plate_pose_now`, as the virtual sensor calls it (from another
// thread, through an Arc): every axis's true plate in mm / deg at the clock's time. With 0.1 deg
// of backlash on swing, a 1 deg move up leaves the plate at 1 - 0.05 deg while the counter reads
// 1 deg; the ideal axes stay at neutral (level 200 mm, lift 37.5 mm, rotary 0 deg).
#[test]
fn simulation_reads_the_plate_pose_in_axis_units() {
    use daemon::sim::Simulation;
    use format::axes::{AxisId, ControllerId, PerAxis, PerController};
    fn send_sync<T: Send + Sync>(_: &T) {}
    let config = daemon::config::Config::builtin();
    let setup = daemon::setup::Setup::new(&config).expect("setup");
    let mut plant = PerAxis::<PlantParams>::default();
    plant[AxisId::Swing].backlash_m_or_rad = deg(0.1);
    let clock = ManualClock::new();
    let sim = {
        let _guard = pty_lock();
        Simulation::start_with_plant(
            &setup.axes,
            &plant,
            PerController([None, None]),
            Some(Arc::new(clock.clone())),
        )
        .expect("simulation")
    };
    let sim = Arc::new(sim);
    send_sync(&sim);
    assert_eq!(sim.plate_pose_now().0, [200.0, 37.5, 0.0, 0.0]);
    let transport = {
        let _guard = pty_lock();
        SerialTransport::open(&sim.paths[ControllerId::B], 115_200).expect("open")
    };
    let mut ctl = Controller::new(transport, link());
    ctl.identify().expect("identify");
    let b = [&setup.axes[AxisId::Swing], &setup.axes[AxisId::Rotary]];
    for (slot, axis) in AxisSlot::BOTH.into_iter().zip(b) {
        ctl.configure_from(slot, axis).expect("configure");
    }
    ctl.enable(true).expect("enable");
    ctl.move_to([
        AxisMove {
            target_usteps: 2000,
            rate_usteps_per_s: 4000,
        },
        AxisMove {
            target_usteps: 0,
            rate_usteps_per_s: 0,
        },
    ])
    .expect("swing up 1 deg");
    clock.advance(Duration::from_secs(1));
    let reader = Arc::clone(&sim);
    let pose = std::thread::spawn(move || reader.plate_pose_now())
        .join()
        .expect("reader");
    let fb = ctl.query().expect("query");
    assert_eq!(fb.positions_usteps[0], 2000, "the counter reads 1 deg");
    assert!((pose[AxisId::Swing] - 0.95).abs() < 1e-9, "{pose:?}");
    assert_eq!([pose[AxisId::Level], pose[AxisId::Lift]], [200.0, 37.5]);
    let si = sim.plate_pose_now_si();
    assert!(
        (si[AxisId::Swing] - deg(0.95)).abs() < 1e-12 && (si[AxisId::Lift] - 0.0375).abs() < 1e-15
    );
    drop(ctl);
    if let Ok(sim) = Arc::try_unwrap(sim) {
        sim.stop();
    }
}
