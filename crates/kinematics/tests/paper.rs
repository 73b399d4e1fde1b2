//! `paper` mode: eqs. 20-25 exactly as printed.

mod common;

use common::*;
use kinematics::KinematicsMode::Paper;
use nalgebra::{SMatrix, SVector, Vector3};
use proptest::prelude::*;
use wave::ShipMotion;

/// M_L of eq. 22, as printed.
fn m_l(x0: f64, y0: f64, z0: f64) -> SMatrix<f64, 6, 6> {
    #[rustfmt::skip]
    let m = SMatrix::<f64, 6, 6>::from_row_slice(&[
        1.0, 0.0, 0.0, 0.0, z0,  y0,
        0.0, 1.0, 0.0, z0,  0.0, x0,
        0.0, 0.0, 1.0, y0,  x0,  0.0,
        0.0, 0.0, 0.0, 1.0, 0.0, 0.0,
        0.0, 0.0, 0.0, 0.0, 1.0, 0.0,
        0.0, 0.0, 0.0, 0.0, 0.0, 1.0,
    ]);
    m
}

/// M_S of eq. 25, as printed, with lever arm `x_l` (the terminal's x coordinate x0 + x_L).
fn m_s(x_l: f64) -> SMatrix<f64, 4, 6> {
    #[rustfmt::skip]
    let m = SMatrix::<f64, 4, 6>::from_row_slice(&[
        0.0, 1.0, 0.0, 0.0, 0.0, x_l,
        0.0, 0.0, 1.0, 0.0, x_l, 0.0,
        0.0, 0.0, 0.0, 0.0, 1.0, 0.0,
        0.0, 0.0, 0.0, 0.0, 0.0, 1.0,
    ]);
    m
}

/// The 6-DOF vector of `ship` with translation and rotation vector turned into the link frame.
fn b_link(ship: &[f64; 6], bearing: f64) -> SVector<f64, 6> {
    let t = nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), -bearing);
    let p = t * Vector3::new(ship[0], ship[1], ship[2]);
    let th = t * Vector3::new(ship[3], ship[4], ship[5]);
    SVector::<f64, 6>::from_column_slice(&[p.x, p.y, p.z, th.x, th.y, th.z])
}

// L = M_L B (eq. 22) and S = M_S(x0 + x_L) L (eq. 23), with B, r0 in the link frame
// (the body frame itself at bearing 0); M_L is constant, so L' = M_L B', L'' = M_L B''.
proptest! {
    #[test]
    fn paper_mode_equals_the_printed_matrices(
        pos in prop::array::uniform6(-2.0..2.0f64),
        vel in prop::array::uniform6(-1.0..1.0f64),
        acc in prop::array::uniform6(-1.0..1.0f64),
        r0 in prop::array::uniform3(-20.0..20.0f64),
        bearing in prop_oneof![Just(0.0), -3.2..3.2f64],
    ) {
        let m = mapper(r0[0], r0[1], r0[2], bearing, Paper);
        let out = m.map(&ShipMotion { position: pos, velocity: vel, acceleration: acc })
            .expect("maps");
        let r0l = nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), -bearing)
            * Vector3::from(r0);
        let ml = m_l(r0l.x, r0l.y, r0l.z);
        let l = ml * b_link(&pos, bearing);
        let ld = ml * b_link(&vel, bearing);
        let ldd = ml * b_link(&acc, bearing);
        for i in 0..6 {
            prop_assert!((out.terminal.position[i] - l[i]).abs() < 1e-12);
            prop_assert!((out.terminal.velocity[i] - ld[i]).abs() < 1e-12);
            prop_assert!((out.terminal.acceleration[i] - ldd[i]).abs() < 1e-12);
        }
        let s = m_s(r0l.x + l[0]) * l;
        prop_assert!((out.platform.y_s.position - s[0]).abs() < 1e-10);
        prop_assert!((out.platform.z_s.position - s[1]).abs() < 1e-10);
        prop_assert_eq!(out.platform.theta_y.position, s[2]);
        prop_assert_eq!(out.platform.theta_z.position, s[3]);
    }
}

#[test]
fn printed_signs_differ_from_the_rigid_body() {
    // Pure pitch theta with the terminal at (x0, 0, 0): eq. 21 gives z_L = +x0 theta, and eq. 25
    // adds the lever arm again: z_S = 2 x0 theta. A bow-down pitch (theta > 0)
    // really lowers a terminal ahead of the centre of gravity (z_L = -x0 theta), and the beam
    // line through it still crosses x = 0 at the rest height (z_S = 0 to first order).
    let (x0, th) = (10.0, 1e-3);
    let paper = mapper(x0, 0.0, 0.0, 0.0, Paper)
        .map(&pose([0.0, 0.0, 0.0, 0.0, th, 0.0]))
        .expect("maps");
    assert!((paper.terminal.position[2] - x0 * th).abs() < 1e-15);
    assert_eq!(paper.terminal.position[0], 0.0); // x_L = z0 theta_Y + y0 theta_Z = 0
    assert!((paper.platform.z_s.position - 2.0 * x0 * th).abs() < 1e-15);
    let exact = mapper(x0, 0.0, 0.0, 0.0, kinematics::KinematicsMode::Exact)
        .map(&pose([0.0, 0.0, 0.0, 0.0, th, 0.0]))
        .expect("maps");
    assert!((exact.terminal.position[2] + x0 * th.sin()).abs() < 1e-15);
    assert!(exact.platform.z_s.position.abs() < 1e-12);
}
