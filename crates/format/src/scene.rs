//! The platform as a 3D model for Foxglove's 3D panel: one `foxglove.SceneUpdate`
//! ([`crate::SceneUpdateMsg`] on `/platform/scene`) per tick, posed from the
//! positions the controllers reported (feedback), in the `lab` frame (x along the beam at rest,
//! y along the level station's rail, z up; m, rad).
//!
//! The stack follows the platform (paper section 4, `docs/kinematics.md`): the level station
//! slides along y by the level axis, the vertical lift on it rises by the lift axis, the rotary
//! table on the lift turns about z by the rotary angle, the swing desk on the table tilts about
//! its y by the swing angle, and the terminal sits on the desk, its barrel along the desk's x.
//! The orientation of desk and terminal is Rz(rotary) Ry(swing), the rotation `/tf` gives
//! `platform` in `lab`. Rails span the configured travel of level and lift; the sizes of the
//! bodies are nominal (the config has no geometry), so the model shows the motion, to scale in
//! position and angle, not the hardware's shape.

use crate::axes::{AxisId, PerAxis};
use crate::msg::{
    Color, CubePrimitive, CylinderPrimitive, DurationMsg, Pose, Quaternion, SceneEntityMsg,
    SceneUpdateMsg, Time, Vector3,
};
use crate::names::FRAME_LAB;
use crate::record::TickRecord;
use stepper::axis::Axis;

/// What the model needs of the config: the travel of the two linear axes, m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SceneGeometry {
    /// Level station travel, m (min, max).
    pub level_travel_m: (f64, f64),
    /// Vertical lift travel, m (min, max).
    pub lift_travel_m: (f64, f64),
}

impl Default for SceneGeometry {
    /// The paper's platform: level 0 .. 400 mm, lift 0 .. 75 mm.
    fn default() -> Self {
        SceneGeometry {
            level_travel_m: (0.0, 0.4),
            lift_travel_m: (0.0, 0.075),
        }
    }
}

impl SceneGeometry {
    /// The travel of the configured axes (an axis without travel limits keeps the paper's).
    pub fn from_axes(axes: &PerAxis<Axis>) -> SceneGeometry {
        let d = SceneGeometry::default();
        let travel = |a: AxisId, default: (f64, f64)| {
            let axis = &axes[a];
            match (axis.travel_min_usteps(), axis.travel_max_usteps()) {
                (Some(lo), Some(hi)) => (axis.from_usteps(lo), axis.from_usteps(hi)),
                _ => default,
            }
        };
        SceneGeometry {
            level_travel_m: travel(AxisId::Level, d.level_travel_m),
            lift_travel_m: travel(AxisId::Lift, d.lift_travel_m),
        }
    }
}

/// Entity ids of the model, in stacking order.
pub const ENTITIES: [&str; 5] = [
    "level_station",
    "lift",
    "rotary_table",
    "swing_desk",
    "terminal",
];

/// Height of the lift's top above the rail at lift position 0, m (nominal).
const LIFT_BASE_M: f64 = 0.12;

fn v(x: f64, y: f64, z: f64) -> Vector3 {
    Vector3 { x, y, z }
}

fn rgba(r: f64, g: f64, b: f64, a: f64) -> Color {
    Color { r, g, b, a }
}

const IDENTITY: Quaternion = Quaternion {
    x: 0.0,
    y: 0.0,
    z: 0.0,
    w: 1.0,
};

/// Hamilton product a b (rotation b, then a).
fn mul(a: Quaternion, b: Quaternion) -> Quaternion {
    Quaternion {
        w: a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z,
        x: a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
        y: a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x,
        z: a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w,
    }
}

/// q p q* for a unit quaternion q.
fn rotate(q: Quaternion, p: Vector3) -> Vector3 {
    let r = mul(
        mul(
            q,
            Quaternion {
                x: p.x,
                y: p.y,
                z: p.z,
                w: 0.0,
            },
        ),
        Quaternion {
            x: -q.x,
            y: -q.y,
            z: -q.z,
            w: q.w,
        },
    );
    v(r.x, r.y, r.z)
}

fn add(a: Vector3, b: Vector3) -> Vector3 {
    v(a.x + b.x, a.y + b.y, a.z + b.z)
}

fn cube(position: Vector3, orientation: Quaternion, size: Vector3, color: Color) -> CubePrimitive {
    CubePrimitive {
        pose: Pose {
            position,
            orientation,
        },
        size,
        color,
    }
}

fn cylinder(
    position: Vector3,
    orientation: Quaternion,
    size: Vector3,
    color: Color,
) -> CylinderPrimitive {
    CylinderPrimitive {
        pose: Pose {
            position,
            orientation,
        },
        size,
        bottom_scale: 1.0,
        top_scale: 1.0,
        color,
    }
}

fn entity(
    timestamp: Time,
    id: &str,
    cubes: Vec<CubePrimitive>,
    cylinders: Vec<CylinderPrimitive>,
) -> SceneEntityMsg {
    SceneEntityMsg {
        timestamp,
        frame_id: FRAME_LAB.into(),
        id: id.into(),
        // Zero: shown until the next update replaces it (same id).
        lifetime: DurationMsg { sec: 0, nsec: 0 },
        frame_locked: false,
        metadata: Vec::new(),
        arrows: Vec::new(),
        cubes,
        spheres: Vec::new(),
        cylinders,
        lines: Vec::new(),
        triangles: Vec::new(),
        texts: Vec::new(),
        models: Vec::new(),
    }
}

/// The model posed from the feedback of tick record `r`, stamped `log_unix_ns` (Unix ns).
pub fn platform_scene(r: &TickRecord, g: &SceneGeometry, log_unix_ns: u64) -> SceneUpdateMsg {
    let fb = |a: AxisId| r.axes[a.index()].feedback_position;
    let t = Time::from_unix_ns(log_unix_ns);
    let (y0, y1) = g.level_travel_m;
    let (z0, _) = g.lift_travel_m;
    let y = fb(AxisId::Level);
    // The lift's top: its base height plus how far it is above the bottom of its travel.
    let top = LIFT_BASE_M + (fb(AxisId::Lift) - z0);
    let rail = cube(
        v(0.0, (y0 + y1) / 2.0, 0.01),
        IDENTITY,
        v(0.08, (y1 - y0).abs() + 0.15, 0.02),
        rgba(0.45, 0.45, 0.5, 1.0),
    );
    let carriage = cube(
        v(0.0, y, 0.04),
        IDENTITY,
        v(0.16, 0.14, 0.04),
        rgba(0.2, 0.4, 0.8, 1.0),
    );
    let column_bottom = 0.06;
    let column = cube(
        v(0.0, y, (column_bottom + top) / 2.0),
        IDENTITY,
        v(0.06, 0.06, (top - column_bottom).max(0.001)),
        rgba(0.2, 0.7, 0.3, 1.0),
    );
    let yaw = Quaternion::from_zyx(0.0, 0.0, fb(AxisId::Rotary));
    // Cylinder axes are z: the table is a disc; a cube on its rim shows its turn.
    let table_centre = v(0.0, y, top + 0.01);
    let table = cylinder(
        table_centre,
        yaw,
        v(0.18, 0.18, 0.02),
        rgba(0.85, 0.6, 0.15, 1.0),
    );
    let mark = cube(
        add(table_centre, rotate(yaw, v(0.08, 0.0, 0.0))),
        yaw,
        v(0.02, 0.02, 0.022),
        rgba(0.3, 0.2, 0.05, 1.0),
    );
    let desk_q = Quaternion::from_zyx(0.0, fb(AxisId::Swing), fb(AxisId::Rotary));
    let pivot = v(0.0, y, top + 0.05);
    let desk = cube(
        pivot,
        desk_q,
        v(0.22, 0.12, 0.012),
        rgba(0.7, 0.2, 0.2, 1.0),
    );
    let on_desk = |p: Vector3| add(pivot, rotate(desk_q, p));
    let body = cube(
        on_desk(v(0.0, 0.0, 0.04)),
        desk_q,
        v(0.08, 0.07, 0.06),
        rgba(0.15, 0.15, 0.15, 1.0),
    );
    // The barrel along the desk's x: a z-cylinder turned by +90 deg about y.
    let along_x = mul(
        desk_q,
        Quaternion::from_zyx(0.0, std::f64::consts::FRAC_PI_2, 0.0),
    );
    let barrel = cylinder(
        on_desk(v(0.08, 0.0, 0.045)),
        along_x,
        v(0.035, 0.035, 0.1),
        rgba(0.1, 0.6, 0.9, 1.0),
    );
    let [level_id, lift_id, table_id, desk_id, terminal_id] = ENTITIES;
    SceneUpdateMsg {
        deletions: Vec::new(),
        entities: vec![
            entity(t, level_id, vec![rail, carriage], Vec::new()),
            entity(t, lift_id, vec![column], Vec::new()),
            entity(t, table_id, vec![mark], vec![table]),
            entity(t, desk_id, vec![desk], Vec::new()),
            entity(t, terminal_id, vec![body], vec![barrel]),
        ],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(level: f64, lift: f64, swing: f64, rotary: f64) -> TickRecord {
        let mut r = TickRecord::default();
        for (a, p) in AxisId::ALL.into_iter().zip([level, lift, swing, rotary]) {
            r.axes[a.index()].feedback_position = p;
            r.axes[a.index()].command_position = p;
        }
        r
    }

    fn close(a: Vector3, b: Vector3) -> bool {
        (a.x - b.x).abs() < 1e-12 && (a.y - b.y).abs() < 1e-12 && (a.z - b.z).abs() < 1e-12
    }

    // Level and lift move the bodies by exactly their feedback; the rail does not move.
    #[test]
    fn linear_axes_translate_the_stack() {
        let g = SceneGeometry::default();
        let a = platform_scene(&record(0.1, 0.0, 0.0, 0.0), &g, 0);
        let b = platform_scene(&record(0.3, 0.05, 0.0, 0.0), &g, 0);
        let rail = |s: &SceneUpdateMsg| s.entities[0].cubes[0].pose.position;
        assert!(close(rail(&a), rail(&b)));
        let carriage = |s: &SceneUpdateMsg| s.entities[0].cubes[1].pose.position;
        assert!((carriage(&b).y - carriage(&a).y - 0.2).abs() < 1e-12);
        let desk = |s: &SceneUpdateMsg| s.entities[3].cubes[0].pose.position;
        let d = v(
            desk(&b).x - desk(&a).x,
            desk(&b).y - desk(&a).y,
            desk(&b).z - desk(&a).z,
        );
        assert!(close(d, v(0.0, 0.2, 0.05)), "{d:?}");
        let ids: Vec<&str> = a.entities.iter().map(|e| e.id.as_str()).collect();
        assert_eq!(ids, ENTITIES);
    }

    // The barrel points along the beam: +x at rest; a rotary turn of 90 deg points it along +y;
    // a swing (pitch) of +a tips it to -z by sin a (Ry(a) x = (cos a, 0, -sin a)).
    #[test]
    fn the_barrel_follows_rotary_and_swing() {
        let g = SceneGeometry::default();
        let axis = |s: &SceneUpdateMsg| {
            let q = s.entities[4].cylinders[0].pose.orientation;
            rotate(q, v(0.0, 0.0, 1.0))
        };
        let rest = platform_scene(&record(0.2, 0.0, 0.0, 0.0), &g, 0);
        assert!(close(axis(&rest), v(1.0, 0.0, 0.0)), "{:?}", axis(&rest));
        let turned = platform_scene(&record(0.2, 0.0, 0.0, std::f64::consts::FRAC_PI_2), &g, 0);
        assert!(
            close(axis(&turned), v(0.0, 1.0, 0.0)),
            "{:?}",
            axis(&turned)
        );
        let a = 0.2f64;
        let tipped = platform_scene(&record(0.2, 0.0, a, 0.0), &g, 0);
        assert!(
            close(axis(&tipped), v(a.cos(), 0.0, -a.sin())),
            "{:?}",
            axis(&tipped)
        );
        // The desk carries the same orientation as /tf's lab -> platform.
        let tf = tipped.entities[3].cubes[0].pose.orientation;
        let want = record(0.2, 0.0, a, 0.0).transforms(0)[1].rotation;
        assert!((tf.x - want.x).abs() + (tf.y - want.y).abs() + (tf.w - want.w).abs() < 1e-12);
    }
}
