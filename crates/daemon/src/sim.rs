//! `--simulate`: virtual controllers (the protocol's reference implementation) serving
//! pseudo-terminal pairs; the daemon opens their paths like real serial ports.

use anyhow::Context;
use format::axes::{ControllerId, PerAxis, PerController};
use std::sync::Arc;
use stepper::axis::Axis;
use stepper::clock::SharedClock;
use stepper::virtual_controller::{LineTiming, VirtualConfig, VirtualController};

/// Virtual controllers serving pty pairs.
#[derive(Debug)]
pub struct Simulation {
    /// The two controllers (A: level + lift, B: swing + rotary).
    pub controllers: PerController<Arc<VirtualController>>,
    /// Paths a host opens.
    pub paths: PerController<String>,
    /// The ptys' slave sides, held open while the simulation runs.
    _ptys: Vec<stepper::virtual_controller::PtyEndpoint>,
}

impl Simulation {
    /// Starts virtual controllers for `axes` (validated), on `clock` (None: the real clock),
    /// keeping each line's timing at `lines` (None: answer at once).
    pub fn start(
        axes: &PerAxis<Axis>,
        lines: PerController<Option<LineTiming>>,
        clock: Option<SharedClock>,
    ) -> anyhow::Result<Simulation> {
        let mut controllers = Vec::new();
        let mut paths = Vec::new();
        let mut ptys = Vec::new();
        for c in ControllerId::ALL {
            let [a, b] = axes.of(c);
            let mut cfg = VirtualConfig::for_axes(&Simulation::name(c), a, b);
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
            _ptys: ptys,
        })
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
