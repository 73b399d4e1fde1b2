//! Stepper axes, microstep planner, controller wire protocol, serial transport and virtual
//! controller: the part of `platformd` that moves metal (design sections 5 and 6).
//!
//! **Depends on** none of the workspace's crates; it reaches a controller only through its
//! transport, and never touches files, signals or a log.
//!
//! # Overview
//! - [`axis`]: an [`axis::AxisConfig`] per axis (SI: m or rad, s) and the paper's platform
//!   ([`axis::paper_platform`]); [`axis::AxisConfig::validate`] gives an [`axis::Axis`] that
//!   converts between SI and integer microsteps.
//! - [`planner`]: per tick and axis, [`planner::Planner::step`] turns the kinematics' target
//!   position and velocity at the end of the tick into the next integer microstep position and
//!   step rate, within travel, speed and acceleration (after quantisation), without hunting.
//!   [`planner::PointToPoint`] makes rest-to-rest moves for start-up and parking. The module docs
//!   say what was taken from LinuxCNC `stepgen.c` / `limit3.comp` and from Ruckig.
//! - [`protocol`]: the ASCII line protocol of docs/protocol.md (sequence number, CRC-16 as in
//!   Klipper), encoded into caller buffers and decoded without allocation.
//! - [`bandwidth`]: tick rate x bytes per tick against the baud rate, with a margin.
//! - [`transport`]: the [`transport::Transport`] trait and [`transport::SerialTransport`] on
//!   `serialport`. **`stepper` reaches a controller only through its transport.**
//! - [`controller`]: [`controller::Controller`], the host-side client: one call per command,
//!   retransmission within the call, a run of failed calls is a fault, a hang-up a disconnect.
//! - [`driver`] and [`grbl`]: the controller-driver trait ([`driver::Driver`]) with the native
//!   driver, and [`grbl::GrblDriver`] for GRBL 1.1 boards (settings computed from the drive
//!   train and checked at connect, jog segments streamed with a measured and controlled lag,
//!   status reports as feedback; docs/controllers.md).
//! - [`virtual_controller`]: the protocol's reference implementation on a pseudo-terminal, with
//!   motion, limit switches, homing and fault injection, and
//!   [`virtual_controller::serve_sim_controller`] for `platformd sim-controller`.
//!
//! Data flows one way per tick: kinematics target -> [`planner::Planner::step`] (both axes of a
//! controller) -> [`controller::Controller::move_to_usteps`] -> one `MV` line -> the controller's
//! `P` reply -> [`protocol::Feedback`] (positions before the new targets, status flags).
//!
//! **The planner, the axis conversions and the codec never allocate, read a clock or sleep**:
//! time enters as the fixed tick period (planner) or through [`virtual_controller::Clock`]
//! (virtual controller); encoding writes into a caller's `[u8; MAX_LINE]`. They use only `core`
//! apart from `String` names in [`axis::AxisConfig`] and its errors, so a `no_std` + `alloc`
//! build for controller firmware is a feature flag away. The transport, the client and the
//! virtual controller use std.
//!
//! # Example
//! Plan a tick of level and lift at 50 Hz and park with a point-to-point move:
//!
//! ```
//! use std::time::Duration;
//! use stepper::axis::paper_platform;
//! use stepper::planner::{Planner, PointToPoint};
//!
//! let p = paper_platform();
//! let level = p[0].validate()?;
//! let tick = Duration::from_millis(20);
//! let mut planner = Planner::new(&level, tick, level.neutral_usteps())?;
//! // Target at the end of this tick: 0.2001 m, moving at 5 mm/s.
//! let out = planner.step(0.2001, 0.005);
//! assert!(out.usteps_this_tick.abs() <= planner.limits().max_usteps_per_tick);
//! // Park back at neutral.
//! let park = PointToPoint::new(&level, tick, out.position_usteps, level.neutral_usteps())?;
//! let last = park.last().map(|o| o.position_usteps);
//! assert_eq!(last, Some(level.neutral_usteps()));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! Talking to a controller (here the virtual one on a pseudo-terminal):
//!
//! ```no_run
//! use stepper::axis::paper_platform;
//! use stepper::controller::{Controller, LinkConfig};
//! use stepper::protocol::AxisSlot;
//! use stepper::transport::SerialTransport;
//! use stepper::virtual_controller::{VirtualConfig, VirtualController};
//!
//! let p = paper_platform();
//! let (level, lift) = (p[0].validate()?, p[1].validate()?);
//! let (_vc, master) =
//!     VirtualController::on_pty_pair(VirtualConfig::for_axes("A", &level, &lift))?;
//! let mut ctl = Controller::new(SerialTransport::from_port(Box::new(master)), LinkConfig::default());
//! ctl.identify()?;
//! ctl.configure_from(AxisSlot::One, &level)?;
//! ctl.configure_from(AxisSlot::Two, &lift)?;
//! ctl.enable(true)?;
//! let fb = ctl.move_to_usteps([160_010, 30_000], [500, 0])?;
//! println!("positions {:?}", fb.positions_usteps);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod axis;
pub mod bandwidth;
pub mod clock;
pub mod controller;
pub mod driver;
pub mod grbl;
pub mod planner;
pub mod protocol;
pub mod transport;
pub mod virtual_controller;
