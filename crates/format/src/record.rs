//! A tick's fixed-size record ([`TickRecord`]) and the messages it turns into.

use crate::axes::{AxisId, ControllerId, PerAxis};
use crate::msg::*;
use crate::names::{FRAME_LAB, FRAME_PLATFORM, FRAME_SHIP, FRAME_WORLD};
use crate::phase::Phase;
use stepper::driver::ControllerReport;
use wave::{DOF_COUNT, ShipMotion};

// Records and messages.

/// One axis in one tick: target, command and feedback.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AxisRecord {
    /// Target position, m or rad.
    pub target_position: f64,
    /// Target velocity, m/s or rad/s.
    pub target_velocity: f64,
    /// Commanded absolute position, microsteps.
    pub command_usteps: i64,
    /// Commanded position, m or rad.
    pub command_position: f64,
    /// Commanded step rate, microsteps/s.
    pub step_rate_usteps_per_s: u32,
    /// A planner limit shaped the command.
    pub limiting: bool,
    /// Position the controller reported with its ack, microsteps.
    pub feedback_usteps: i64,
    /// The same, m or rad.
    pub feedback_position: f64,
    /// Status flags the controller reported.
    pub status: u8,
}

/// Everything one tick logs. Fixed size, `Copy`: handing it to the logger does not allocate.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TickRecord {
    /// Tick number since the start of the run.
    pub tick: u64,
    /// Scheduled time of the tick since the start, ns.
    pub deadline_ns: u64,
    /// Phase.
    pub phase: Phase,
    /// Sea time, s (0 when the ramp-in starts).
    pub sea_t_s: f64,
    /// Ramp factor in [0, 1].
    pub ramp: f64,
    /// Ship motion (unramped model, eq. 17).
    pub ship: ShipMotion,
    /// Terminal position and velocity (eqs. 18-22), link frame.
    pub terminal_position: [f64; DOF_COUNT],
    /// d/dt of `terminal_position`.
    pub terminal_velocity: [f64; DOF_COUNT],
    /// Per axis, in the order of [`AxisId::ALL`] (level, lift, swing, rotary).
    pub axes: [AxisRecord; 4],
    /// Wake-up time minus deadline, ns.
    pub wake_jitter_ns: i64,
    /// Time from wake-up to the end of the tick's work, ns.
    pub compute_ns: u64,
    /// Ticks skipped so far.
    pub missed_total: u64,
    /// Ticks skipped just before this one.
    pub skipped_before: u64,
    /// Per controller ([`ControllerId::ALL`] order), the status report its driver took in this
    /// tick, if any (a polled controller: GRBL).
    pub controllers: [Option<ControllerReport>; 2],
}

impl TickRecord {
    fn axis(&self, a: AxisId) -> &AxisRecord {
        &self.axes[a.index()]
    }

    /// The `/controller/X/status` message of controller `c`, if it reported in this tick.
    pub fn controller_status(&self, c: ControllerId) -> Option<ControllerStatusMsg> {
        let r = self.controllers[c.index()]?;
        let axes = c.axes();
        Some(ControllerStatusMsg {
            driver: r.driver.name().into(),
            report: r.n,
            t_s: r.t_s,
            state: r.state.into(),
            planner_blocks_free: r.planner_blocks_free,
            rx_bytes_free: r.rx_bytes_free,
            in_flight_bytes: r.in_flight_bytes,
            feed_per_min: r.feed_per_min,
            lag_s: r.lag_s,
            lag_raw_s: r.lag_raw_s,
            feed_scale: r.feed_scale,
            reports_unparsed: r.counts.reports_unparsed,
            errors: r.counts.errors,
            segments_skipped: r.counts.segments_skipped,
            dry_restarts: r.counts.dry_restarts,
            axes: [0, 1].map(|i| ControllerAxisMsg {
                axis: axes[i].name().into(),
                unit: r.units[i].into(),
                machine_position: r.machine_position[i],
                position: r.position[i],
                following_error: r.following_error.map(|f| f[i]),
            }),
        })
    }

    /// The `/ship/motion` message.
    pub fn ship_motion(&self) -> ShipMotionMsg {
        ShipMotionMsg::new(&self.ship.position, &self.ship.velocity, self.sea_t_s)
    }

    /// The `/terminal/motion` message.
    pub fn terminal_motion(&self) -> TerminalMotionMsg {
        TerminalMotionMsg {
            position: self.terminal_position,
            velocity: self.terminal_velocity,
        }
    }

    /// The `/platform/target` message.
    pub fn platform_target(&self) -> PlatformTargetMsg {
        PlatformTargetMsg {
            axes: Axes(PerAxis::from_fn(|a| AxisTargetMsg {
                position: self.axis(a).target_position,
                velocity: self.axis(a).target_velocity,
            })),
            ramp: self.ramp,
            phase: self.phase,
        }
    }

    /// The `/platform/command` message.
    pub fn platform_command(&self) -> PlatformCommandMsg {
        PlatformCommandMsg {
            axes: Axes(PerAxis::from_fn(|a| {
                let r = self.axis(a);
                AxisCommandMsg {
                    usteps: r.command_usteps,
                    position: r.command_position,
                    step_rate_usteps_per_s: r.step_rate_usteps_per_s,
                    limiting: r.limiting,
                }
            })),
        }
    }

    /// The `/platform/feedback` message.
    pub fn platform_feedback(&self) -> PlatformFeedbackMsg {
        PlatformFeedbackMsg {
            axes: Axes(PerAxis::from_fn(|a| {
                let r = self.axis(a);
                AxisFeedbackMsg {
                    usteps: r.feedback_usteps,
                    position: r.feedback_position,
                    status: r.status,
                }
            })),
        }
    }

    /// The `/tick` message.
    pub fn tick_timing(&self) -> TickMsg {
        TickMsg {
            tick: self.tick,
            deadline_ns: self.deadline_ns,
            wake_jitter_ns: self.wake_jitter_ns,
            compute_ns: self.compute_ns,
            missed_ticks: self.missed_total,
            skipped_before: self.skipped_before,
        }
    }

    /// The two `/tf` messages at log time `log_unix_ns`: `world` -> `ship` (the ship's
    /// position and R = Rz(yaw) Ry(pitch) Rx(roll)) and `lab` -> `platform` (y = level and
    /// z = lift commanded positions, m; pitch = swing and yaw = rotary, rad).
    pub fn transforms(&self, log_unix_ns: u64) -> [FrameTransformMsg; 2] {
        let p = &self.ship.position;
        let cmd = |a: AxisId| self.axis(a).command_position;
        let timestamp = Time::from_unix_ns(log_unix_ns);
        [
            FrameTransformMsg {
                timestamp,
                parent_frame_id: FRAME_WORLD.into(),
                child_frame_id: FRAME_SHIP.into(),
                translation: Vector3 {
                    x: p[0],
                    y: p[1],
                    z: p[2],
                },
                rotation: Quaternion::from_zyx(p[3], p[4], p[5]),
            },
            FrameTransformMsg {
                timestamp,
                parent_frame_id: FRAME_LAB.into(),
                child_frame_id: FRAME_PLATFORM.into(),
                translation: Vector3 {
                    x: 0.0,
                    y: cmd(AxisId::Level),
                    z: cmd(AxisId::Lift),
                },
                rotation: Quaternion::from_zyx(0.0, cmd(AxisId::Swing), cmd(AxisId::Rotary)),
            },
        ]
    }
}
