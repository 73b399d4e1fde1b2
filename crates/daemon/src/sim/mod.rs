//! `--simulate`: virtual controllers (the protocol's reference implementation) serving
//! pseudo-terminal pairs; the daemon opens their paths like real serial ports. Behind each
//! axis a virtual plant (`[plant.NAME]`, `plan::platform::plant`; ideal without one) whose true plate
//! [`Simulation::plate_pose_now`] reads.

use anyhow::Context;
use format::axes::{AxisId, ControllerId, PerAxis, PerController};
use std::sync::Arc;
use stepper::axis::Axis;
use stepper::clock::SharedClock;
use stepper::virtual_controller::{
    LineTiming, PlantParams, VirtualAxis, VirtualConfig, VirtualController,
};

/// Virtual controllers serving pty pairs.
#[derive(Debug)]
pub struct Simulation {
    /// The two controllers (A: level + lift, B: swing + rotary).
    pub controllers: PerController<Arc<VirtualController>>,
    /// Paths a host opens.
    pub paths: PerController<String>,
    /// Each axis's display units per microstep (mm or deg per microstep).
    units_per_ustep: PerAxis<f64>,
    /// The ptys' slave sides, held open while the simulation runs.
    _ptys: Vec<stepper::virtual_controller::PtyEndpoint>,
}

impl Simulation {
    /// Starts virtual controllers for `axes` (validated), on `clock` (None: the real clock),
    /// keeping each line's timing at `lines` (None: answer at once); ideal plants.
    pub fn start(
        axes: &PerAxis<Axis>,
        lines: PerController<Option<LineTiming>>,
        clock: Option<SharedClock>,
    ) -> anyhow::Result<Simulation> {
        Simulation::start_with_plant(axes, &PerAxis::default(), lines, clock)
    }

    /// As [`Simulation::start`], with the virtual plant `plant` behind each axis (SI units,
    /// `[plant.NAME]`; the default is the ideal plant, exactly as [`Simulation::start`]).
    pub fn start_with_plant(
        axes: &PerAxis<Axis>,
        plant: &PerAxis<PlantParams>,
        lines: PerController<Option<LineTiming>>,
        clock: Option<SharedClock>,
    ) -> anyhow::Result<Simulation> {
        let mut controllers = Vec::new();
        let mut paths = Vec::new();
        let mut ptys = Vec::new();
        for c in ControllerId::ALL {
            let [a, b] = axes.of(c);
            let mut cfg = VirtualConfig::for_axes(&Simulation::name(c), a, b);
            let [pa, pb] = plant.of(c);
            cfg.axes = [
                VirtualAxis::from_axis(a).with_plant(pa, a),
                VirtualAxis::from_axis(b).with_plant(pb, b),
            ];
            if let Some(clock) = &clock {
                cfg.clock = clock.clone();
            }
            cfg.line = lines[c];
            let (controller, pty) = VirtualController::on_pty_path(cfg)
                .context("cannot start a virtual controller on a pseudo-terminal")?;
            controllers.push(Arc::new(controller));
            paths.push(pty.path.clone());
            ptys.push(pty);
        }
        let [a, b]: [Arc<VirtualController>; 2] = match controllers.try_into() {
            Ok(x) => x,
            Err(_) => unreachable!("two controllers"),
        };
        let [pa, pb]: [String; 2] = match paths.try_into() {
            Ok(x) => x,
            Err(_) => unreachable!("two paths"),
        };
        Ok(Simulation {
            controllers: PerController([a, b]),
            paths: PerController([pa, pb]),
            units_per_ustep: axes.map(|id, a| id.kind().display().1 / a.usteps_per_unit()),
            _ptys: ptys,
        })
    }

    /// The true plate pose of every axis at the clock's time now, in the axes' display units
    /// (mm on level and lift, deg on swing and rotary), in the axes' own coordinates (the
    /// travel's, as the counter reads them once homed): each controller's model is advanced to
    /// `clock.now()` under its lock and its plant read
    /// ([`stepper::virtual_controller::VirtualController::plate_now`]). Callable from any
    /// thread through an `Arc<Simulation>`; no allocation.
    pub fn plate_pose_now(&self) -> PerAxis<f64> {
        plate_of(&self.controllers, &self.units_per_ustep)
    }

    /// The true plate in SI (m or rad) as a function another thread calls (the virtual
    /// sensor's): it holds the controllers, not the simulation.
    pub fn plate_fn(&self) -> rig::sensor::PlateFn {
        let controllers = self.controllers.clone();
        let si_per_ustep =
            PerAxis::from_fn(|id: AxisId| self.units_per_ustep[id] / id.kind().display().1);
        std::sync::Arc::new(move || plate_of(&controllers, &si_per_ustep))
    }

    /// As [`Simulation::plate_pose_now`], in SI (m or rad).
    pub fn plate_pose_now_si(&self) -> PerAxis<f64> {
        let mm_or_deg = self.plate_pose_now();
        PerAxis::from_fn(|id: AxisId| mm_or_deg[id] / id.kind().display().1)
    }

    /// The name controller `c`'s virtual controller reports (`sim-a`, `sim-b`).
    pub fn name(c: ControllerId) -> String {
        format!("sim-{}", c.key())
    }

    /// Stops the controllers' threads.
    pub fn stop(self) {
        for c in self.controllers.0 {
            if let Ok(c) = Arc::try_unwrap(c) {
                let _ = c.stop();
            }
        }
    }

    /// Line timing at each controller's configured baud rate, answering at once.
    pub fn paced(setup: &crate::setup::Setup) -> PerController<Option<LineTiming>> {
        PerController::from_fn(|c| {
            Some(LineTiming {
                baud: setup.links[c].baud,
                answer_latency: std::time::Duration::ZERO,
            })
        })
    }
}

/// Every axis's true plate at the clock's time now (each controller's
/// [`VirtualController::plate_now`]), in microsteps times `per_ustep` (the unit wanted).
fn plate_of(
    controllers: &PerController<Arc<VirtualController>>,
    per_ustep: &PerAxis<f64>,
) -> PerAxis<f64> {
    let mut out = PerAxis([0.0; 4]);
    for c in ControllerId::ALL {
        let plate = controllers[c].plate_now();
        for (slot, id) in c.axes().into_iter().enumerate() {
            out.0[id.index()] = plate[slot] * per_ustep[id];
        }
    }
    out
}
