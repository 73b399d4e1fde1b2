//! The per-tick map: ship motion Y (eq. 18's B) -> terminal motion L (eqs. 19-22) -> platform
//! 4-DOF vector S (eqs. 23-25), with exact time derivatives.

use crate::Error;
use crate::config::{KinematicsMode, Mount};
use crate::limits::Quantity;
use nalgebra::{Matrix3, Vector3};
use wave::{DOF_COUNT, Dof, Kinematic, ShipMotion};

/// Smallest |x component| of the unit beam direction for which the beam is taken to cross the
/// plane x = 0 (beam within about 89.9 deg of the link direction).
const MIN_BEAM_X: f64 = 1e-3;

/// The terminal's 6-DOF motion L (eq. 19) in the link frame (the body frame at rest turned by
/// the link bearing about z, so x points along the beam, y to its left, z up), SI units, indexed
/// by [`Dof::index`]:
///
/// - translation x_L, y_L, z_L: the terminal's displacement from its rest position r0, m;
/// - angles theta_XL, theta_YL, theta_ZL, rad. In `exact` mode these are the zyx Euler angles
///   (roll, pitch, yaw) of the terminal's attitude in the link frame, so theta_YL is the beam's
///   depression and theta_ZL its azimuth; in `paper` mode they are the ship's angles (eq. 20),
///   turned into the link frame as a vector.
///
/// Velocity and acceleration are the exact time derivatives.
pub type TerminalMotion = wave::SixDofMotion;

/// The platform's 4-DOF vector S (eq. 23) at sea scale, link frame, with exact derivatives.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PlatformMotion {
    /// y_S, m: sideways offset (link y) of the platform terminal from its rest value y0 (eq. 25).
    pub y_s: Kinematic,
    /// z_S, m: vertical offset of the platform terminal from its rest value z0 (eq. 25).
    pub z_s: Kinematic,
    /// theta_YS, rad: beam depression, right-hand about link y, positive = beam down (eq. 24).
    pub theta_y: Kinematic,
    /// theta_ZS, rad: beam azimuth, right-hand about z, positive = beam to the left of the link
    /// direction (eq. 24).
    pub theta_z: Kinematic,
}

/// Terminal and platform motion at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Pose {
    /// L (eqs. 19-22), link frame.
    pub terminal: TerminalMotion,
    /// S (eqs. 23-25), sea scale, link frame.
    pub platform: PlatformMotion,
}

/// The platform's 4-DOF vector S (eq. 23) at sea scale, link frame, positions only: the
/// `position` fields of [`PlatformMotion`], bit for bit.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PlatformPosition {
    /// y_S, m (eq. 25).
    pub y_s_m: f64,
    /// z_S, m (eq. 25).
    pub z_s_m: f64,
    /// theta_YS, rad, positive = beam down (eq. 24).
    pub theta_y_rad: f64,
    /// theta_ZS, rad, positive = beam to the left (eq. 24).
    pub theta_z_rad: f64,
}

/// Terminal and platform positions at one instant: the positions of a [`Pose`], bit for bit,
/// without the derivatives (for long series, where only positions are written).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PosePosition {
    /// x_L, y_L, z_L (m), theta_XL, theta_YL, theta_ZL (rad), as [`TerminalMotion::position`].
    pub terminal: [f64; DOF_COUNT],
    /// S (eqs. 23-25), sea scale.
    pub platform: PlatformPosition,
}

/// The per-tick map from ship motion to terminal and platform motion for one [`Mount`].
///
/// Built once (validated); [`map`](Self::map) is allocation-free, does no I/O and is `Copy`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mapper {
    mount: Mount,
    /// Rz(beta): link-frame coordinates -> body-frame coordinates.
    link_to_body: Matrix3<f64>,
    /// r0 in the link frame, m.
    r0: Vector3<f64>,
}

impl Mapper {
    /// Validates `mount` and precomputes the link-frame rest position.
    ///
    /// # Errors
    /// [`Error::NonFiniteMount`].
    pub fn new(mount: Mount) -> Result<Mapper, Error> {
        mount.validate()?;
        let link_to_body = rz(mount.link_bearing_rad);
        let r0 = link_to_body.transpose() * Vector3::new(mount.x_m, mount.y_m, mount.z_m);
        Ok(Mapper {
            mount,
            link_to_body,
            r0,
        })
    }

    /// The mount this mapper was built from.
    pub fn mount(&self) -> &Mount {
        &self.mount
    }

    /// The terminal's rest position r0 in the link frame, m: `(x0, y0, z0)` with the bearing
    /// applied. The platform's rest point is `(0, y0, z0)`.
    pub fn rest_link_m(&self) -> [f64; 3] {
        [self.r0.x, self.r0.y, self.r0.z]
    }

    /// Maps one ship-motion sample (body frame, eq. 18) to the terminal's motion L (eqs. 19-22)
    /// and the platform's S (eqs. 23-25), both in the link frame, with exact derivatives.
    ///
    /// # Errors
    /// [`Error::NonFiniteMotion`] for NaN or infinite input; in `exact` mode
    /// [`Error::BeamParallelToPlane`] if the beam turns within 0.06 deg of perpendicular to the
    /// link direction.
    pub fn map(&self, ship: &ShipMotion) -> Result<Pose, Error> {
        check_finite(ship)?;
        match self.mount.mode {
            KinematicsMode::Exact => self.map_exact(ship),
            KinematicsMode::Paper => Ok(self.map_paper(ship)),
        }
    }

    /// The positions of [`map`](Self::map) for a ship position alone (body frame, eq. 18: m and
    /// rad, indexed by [`Dof::index`]), equal to `map`'s bit for bit: the same operations in
    /// the same order, without the velocity and acceleration chains (about a quarter of the
    /// work in `exact` mode).
    ///
    /// # Errors
    /// As [`map`](Self::map): [`Error::NonFiniteMotion`] (quantity position),
    /// [`Error::BeamParallelToPlane`].
    pub fn map_position(&self, position: &[f64; DOF_COUNT]) -> Result<PosePosition, Error> {
        for dof in Dof::ALL {
            let value = position[dof.index()];
            if !value.is_finite() {
                return Err(Error::NonFiniteMotion {
                    dof,
                    quantity: Quantity::Position,
                    value,
                });
            }
        }
        let b2l = self.link_to_body.transpose();
        let p = b2l * Vector3::new(position[0], position[1], position[2]);
        match self.mount.mode {
            KinematicsMode::Exact => self.map_position_exact(p, position),
            KinematicsMode::Paper => {
                let th = b2l * Vector3::new(position[3], position[4], position[5]);
                Ok(self.map_position_paper(p, th))
            }
        }
    }

    /// `paper` mode, positions only: the position lines of [`map_paper`](Self::map_paper).
    fn map_position_paper(&self, p: Vector3<f64>, th: Vector3<f64>) -> PosePosition {
        let (x0, y0, z0) = (self.r0.x, self.r0.y, self.r0.z);
        let xl = p.x + z0 * th.y + y0 * th.z;
        let yl = p.y + z0 * th.x + x0 * th.z;
        let zl = p.z + y0 * th.x + x0 * th.y;
        let lever = x0 + xl;
        PosePosition {
            terminal: [xl, yl, zl, th.x, th.y, th.z],
            platform: PlatformPosition {
                y_s_m: yl + lever * th.z,
                z_s_m: zl + lever * th.y,
                theta_y_rad: th.y,
                theta_z_rad: th.z,
            },
        }
    }

    /// `exact` mode, positions only: the position lines of [`map_exact`](Self::map_exact).
    fn map_position_exact(
        &self,
        p: Vector3<f64>,
        position: &[f64; DOF_COUNT],
    ) -> Result<PosePosition, Error> {
        let r = rz(position[5]) * ry(position[4]) * rx(position[3]);
        let t = self.link_to_body;
        let rl = t.transpose() * r * t;
        let q = p + rl * self.r0;
        let (dx, dy, dz) = (rl[(0, 0)], rl[(1, 0)], rl[(2, 0)]);
        if dx.abs() < MIN_BEAM_X || !dx.is_finite() {
            return Err(Error::BeamParallelToPlane { beam_x: dx });
        }
        // As hypot(), atan2(), quotient() and cross() below take their positions.
        let horiz = (dx * dx + dy * dy).sqrt();
        let theta_y = (-dz).atan2(horiz);
        let theta_z = dy.atan2(dx);
        let lambda = q.x / dx;
        Ok(PosePosition {
            terminal: [
                q.x - self.r0.x,
                q.y - self.r0.y,
                q.z - self.r0.z,
                rl[(2, 1)].atan2(rl[(2, 2)]),
                theta_y,
                theta_z,
            ],
            platform: PlatformPosition {
                y_s_m: (q.y + -(lambda * dy)) - self.r0.y,
                z_s_m: (q.z + -(lambda * dz)) - self.r0.z,
                theta_y_rad: theta_y,
                theta_z_rad: theta_z,
            },
        })
    }

    /// Ship translation and rotation vector, each turned into the link frame: `[p, theta]` as
    /// (value, velocity, acceleration) triples of vectors.
    fn link_vectors(&self, ship: &ShipMotion) -> [[Vector3<f64>; 3]; 2] {
        let b2l = self.link_to_body.transpose();
        let v = |a: &[f64; DOF_COUNT], o: usize| b2l * Vector3::new(a[o], a[o + 1], a[o + 2]);
        [
            [
                v(&ship.position, 0),
                v(&ship.velocity, 0),
                v(&ship.acceleration, 0),
            ],
            [
                v(&ship.position, 3),
                v(&ship.velocity, 3),
                v(&ship.acceleration, 3),
            ],
        ]
    }

    /// `paper` mode: eqs. 20-22 (M_L) then 23-25 (M_S) as printed, on the 6-DOF vector turned
    /// into the link frame; the M_S lever arm is the terminal's x coordinate x0 + x_L.
    fn map_paper(&self, ship: &ShipMotion) -> Pose {
        let [p, th] = self.link_vectors(ship);
        let (x0, y0, z0) = (self.r0.x, self.r0.y, self.r0.z);
        let mut terminal = TerminalMotion::default();
        let mut xl = [0.0; 3];
        let mut yl = [0.0; 3];
        let mut zl = [0.0; 3];
        // M_L is constant, so each derivative order maps the same way (eqs. 21, 22).
        for k in 0..3 {
            xl[k] = p[k].x + z0 * th[k].y + y0 * th[k].z;
            yl[k] = p[k].y + z0 * th[k].x + x0 * th[k].z;
            zl[k] = p[k].z + y0 * th[k].x + x0 * th[k].y;
        }
        let kin = |a: [f64; 3]| Kinematic {
            position: a[0],
            velocity: a[1],
            acceleration: a[2],
        };
        let ang = |i: usize| kin([th[0][i], th[1][i], th[2][i]]);
        terminal.set(0, kin(xl));
        terminal.set(1, kin(yl));
        terminal.set(2, kin(zl));
        for i in 0..3 {
            terminal.set(3 + i, ang(i)); // eq. 20
        }
        let (ty, tz) = (ang(1), ang(2));
        // Eq. 25 with lever arm X = x0 + x_L(t): y_S = y_L + X theta_Z, z_S = z_L + X theta_Y,
        // differentiated by the product rule.
        let lever = kin([x0 + xl[0], xl[1], xl[2]]);
        let platform = PlatformMotion {
            y_s: add(kin(yl), product(lever, tz)),
            z_s: add(kin(zl), product(lever, ty)),
            theta_y: ty, // eq. 24
            theta_z: tz,
        };
        Pose { terminal, platform }
    }

    /// `exact` mode: rigid body, beam-line crossing with the plane x = 0 (docs/kinematics.md).
    fn map_exact(&self, ship: &ShipMotion) -> Result<Pose, Error> {
        let [p, _] = self.link_vectors(ship);
        let a = |o: usize| Kinematic {
            position: ship.position[o],
            velocity: ship.velocity[o],
            acceleration: ship.acceleration[o],
        };
        // R = Rz(yaw) Ry(pitch) Rx(roll) in the body frame, and its first two time derivatives.
        let x = rot_chain(rx, rx_d, rx_dd, a(3));
        let y = rot_chain(ry, ry_d, ry_dd, a(4));
        let z = rot_chain(rz, rz_d, rz_dd, a(5));
        let r = z[0] * y[0] * x[0];
        let r_d = z[1] * y[0] * x[0] + z[0] * y[1] * x[0] + z[0] * y[0] * x[1];
        let r_dd = z[2] * y[0] * x[0]
            + z[0] * y[2] * x[0]
            + z[0] * y[0] * x[2]
            + 2.0 * (z[1] * y[1] * x[0] + z[1] * y[0] * x[1] + z[0] * y[1] * x[1]);
        // In the link frame: R' = Rz(beta)^T R Rz(beta).
        let t = self.link_to_body;
        let tt = t.transpose();
        let rl = [tt * r * t, tt * r_d * t, tt * r_dd * t];
        // Terminal position q = p + R' r0 and beam direction d = R' e_x.
        let q: [Vector3<f64>; 3] = [
            p[0] + rl[0] * self.r0,
            p[1] + rl[1] * self.r0,
            p[2] + rl[2] * self.r0,
        ];
        let d: [Vector3<f64>; 3] = [
            rl[0].column(0).into_owned(),
            rl[1].column(0).into_owned(),
            rl[2].column(0).into_owned(),
        ];
        let comp = |v: &[Vector3<f64>; 3], i: usize| Kinematic {
            position: v[0][i],
            velocity: v[1][i],
            acceleration: v[2][i],
        };
        let m = |i: usize, j: usize| Kinematic {
            position: rl[0][(i, j)],
            velocity: rl[1][(i, j)],
            acceleration: rl[2][(i, j)],
        };

        let mut terminal = TerminalMotion::default();
        for i in 0..3 {
            let mut k = comp(&q, i);
            k.position -= self.r0[i];
            terminal.set(i, k);
        }
        let (dx, dy, dz) = (comp(&d, 0), comp(&d, 1), comp(&d, 2));
        if dx.position.abs() < MIN_BEAM_X || !dx.position.is_finite() {
            return Err(Error::BeamParallelToPlane {
                beam_x: dx.position,
            });
        }
        // Euler angles of R' (zyx): roll = atan2(R'21, R'22), pitch = atan2(-R'20, |(R'00, R'10)|),
        // yaw = atan2(R'10, R'00); pitch and yaw are the beam's depression and azimuth.
        let horiz = hypot(dx, dy);
        let theta_x = atan2(m(2, 1), m(2, 2));
        let theta_y = atan2(neg(dz), horiz);
        let theta_z = atan2(dy, dx);
        terminal.set(3, theta_x);
        terminal.set(4, theta_y);
        terminal.set(5, theta_z);

        // Crossing with x = 0: c = q - lambda d, lambda = q_x / d_x.
        let lambda = quotient(comp(&q, 0), dx);
        let cross = |qi: Kinematic, di: Kinematic, rest: f64| {
            let mut c = sub(qi, product(lambda, di));
            c.position -= rest;
            c
        };
        let platform = PlatformMotion {
            y_s: cross(comp(&q, 1), dy, self.r0.y),
            z_s: cross(comp(&q, 2), dz, self.r0.z),
            theta_y,
            theta_z,
        };
        Ok(Pose { terminal, platform })
    }
}

fn check_finite(ship: &ShipMotion) -> Result<(), Error> {
    for (quantity, values) in [
        (Quantity::Position, &ship.position),
        (Quantity::Velocity, &ship.velocity),
        (Quantity::Acceleration, &ship.acceleration),
    ] {
        for dof in Dof::ALL {
            let value = values[dof.index()];
            if !value.is_finite() {
                return Err(Error::NonFiniteMotion {
                    dof,
                    quantity,
                    value,
                });
            }
        }
    }
    Ok(())
}

// --- Second-order forward-mode derivatives of scalar signals (value, d/dt, d^2/dt^2). ---

pub(crate) fn add(a: Kinematic, b: Kinematic) -> Kinematic {
    Kinematic {
        position: a.position + b.position,
        velocity: a.velocity + b.velocity,
        acceleration: a.acceleration + b.acceleration,
    }
}

fn sub(a: Kinematic, b: Kinematic) -> Kinematic {
    add(a, neg(b))
}

fn neg(a: Kinematic) -> Kinematic {
    Kinematic {
        position: -a.position,
        velocity: -a.velocity,
        acceleration: -a.acceleration,
    }
}

/// (ab)' = a'b + ab', (ab)'' = a''b + 2a'b' + ab''.
fn product(a: Kinematic, b: Kinematic) -> Kinematic {
    Kinematic {
        position: a.position * b.position,
        velocity: a.velocity * b.position + a.position * b.velocity,
        acceleration: a.acceleration * b.position
            + 2.0 * a.velocity * b.velocity
            + a.position * b.acceleration,
    }
}

/// a/b: (a/b)' = a'/b - a b'/b^2, (a/b)'' = a''/b - 2a'b'/b^2 - a b''/b^2 + 2a b'^2/b^3.
fn quotient(a: Kinematic, b: Kinematic) -> Kinematic {
    let (bv, b2) = (b.position, b.position * b.position);
    Kinematic {
        position: a.position / bv,
        velocity: a.velocity / bv - a.position * b.velocity / b2,
        acceleration: a.acceleration / bv
            - 2.0 * a.velocity * b.velocity / b2
            - a.position * b.acceleration / b2
            + 2.0 * a.position * b.velocity * b.velocity / (b2 * bv),
    }
}

/// sqrt(a^2 + b^2) for a, b not both zero.
fn hypot(a: Kinematic, b: Kinematic) -> Kinematic {
    let u = add(product(a, a), product(b, b));
    let h = u.position.sqrt();
    Kinematic {
        position: h,
        velocity: u.velocity / (2.0 * h),
        acceleration: u.acceleration / (2.0 * h) - u.velocity * u.velocity / (4.0 * h * h * h),
    }
}

/// atan2(a, b): theta' = (b a' - a b') / n, theta'' = (b a'' - a b'') / n - 2 (b a' - a b')
/// (a a' + b b') / n^2 with n = a^2 + b^2.
fn atan2(a: Kinematic, b: Kinematic) -> Kinematic {
    let n = a.position * a.position + b.position * b.position;
    let num = b.position * a.velocity - a.position * b.velocity;
    let dn_half = a.position * a.velocity + b.position * b.velocity;
    Kinematic {
        position: a.position.atan2(b.position),
        velocity: num / n,
        acceleration: (b.position * a.acceleration - a.position * b.acceleration) / n
            - 2.0 * num * dn_half / (n * n),
    }
}

// --- Elementary rotations and their derivatives with respect to the angle. ---

/// [A(a), dA/dt, d^2A/dt^2] for an angle signal a(t): dA/dt = A'(a) a', d^2A/dt^2 =
/// A''(a) a'^2 + A'(a) a''.
fn rot_chain(
    f: fn(f64) -> Matrix3<f64>,
    f_d: fn(f64) -> Matrix3<f64>,
    f_dd: fn(f64) -> Matrix3<f64>,
    a: Kinematic,
) -> [Matrix3<f64>; 3] {
    let d = f_d(a.position);
    [
        f(a.position),
        d * a.velocity,
        f_dd(a.position) * (a.velocity * a.velocity) + d * a.acceleration,
    ]
}

fn rx(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c)
}
fn rx_d(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(0.0, 0.0, 0.0, 0.0, -s, -c, 0.0, c, -s)
}
fn rx_dd(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(0.0, 0.0, 0.0, 0.0, -c, s, 0.0, -s, -c)
}
fn ry(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)
}
fn ry_d(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(-s, 0.0, c, 0.0, 0.0, 0.0, -c, 0.0, -s)
}
fn ry_dd(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(-c, 0.0, -s, 0.0, 0.0, 0.0, s, 0.0, -c)
}
fn rz(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}
fn rz_d(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(-s, -c, 0.0, c, -s, 0.0, 0.0, 0.0, 0.0)
}
fn rz_dd(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(-c, s, 0.0, -s, -c, 0.0, 0.0, 0.0, 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    // rz(a) equals nalgebra's rotation about z (an independent construction); same for x, y.
    #[test]
    fn elementary_rotations_match_nalgebra() {
        for a in [-1.3, -0.2, 0.0, 0.4, 2.9] {
            let ex = nalgebra::Rotation3::from_axis_angle(&Vector3::x_axis(), a);
            let ey = nalgebra::Rotation3::from_axis_angle(&Vector3::y_axis(), a);
            let ez = nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), a);
            assert!((rx(a) - ex.matrix()).norm() < 1e-14);
            assert!((ry(a) - ey.matrix()).norm() < 1e-14);
            assert!((rz(a) - ez.matrix()).norm() < 1e-14);
        }
    }

    // dA/da and d^2A/da^2 agree with central differences of A.
    #[test]
    fn rotation_derivatives_match_differences() {
        let h = 1e-4;
        type F = fn(f64) -> Matrix3<f64>;
        let sets: [(F, F, F); 3] = [(rx, rx_d, rx_dd), (ry, ry_d, ry_dd), (rz, rz_d, rz_dd)];
        for (f, fd, fdd) in sets {
            for a in [-0.7, 0.1, 1.9] {
                let d1 = (f(a + h) - f(a - h)) / (2.0 * h);
                let d2 = (f(a + h) - 2.0 * f(a) + f(a - h)) / (h * h);
                assert!((d1 - fd(a)).norm() < 1e-7);
                assert!((d2 - fdd(a)).norm() < 1e-5);
            }
        }
    }
}
