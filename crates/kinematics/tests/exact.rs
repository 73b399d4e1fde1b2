//! `exact` mode (design section 4): rigid body, beam-line crossing with the plane x = 0.

mod common;

use common::*;
use kinematics::KinematicsMode::{Exact, Paper};
use nalgebra::{Rotation3, Vector3};
use proptest::prelude::*;
use std::f64::consts::FRAC_PI_2;

fn link(bearing: f64) -> Rotation3<f64> {
    Rotation3::from_axis_angle(&Vector3::z_axis(), bearing)
}

#[test]
fn zero_motion_gives_neutral_pose() {
    for mode in [Exact, Paper] {
        for bearing in [0.0, 0.7, -2.0] {
            let m = mapper(12.0, -3.0, 6.5, bearing, mode);
            let pose = m.map(&pose([0.0; 6])).expect("maps");
            for k in [
                pose.platform.y_s,
                pose.platform.z_s,
                pose.platform.theta_y,
                pose.platform.theta_z,
            ] {
                assert_eq!(
                    k.position.abs() + k.velocity.abs() + k.acceleration.abs(),
                    0.0
                );
            }
            for i in 0..6 {
                assert!(pose.terminal.position[i].abs() < 1e-15, "{mode:?} {i}");
            }
        }
    }
}

#[test]
fn pure_translation_passes_through() {
    let p = [1.5, -0.7, 2.25];
    for bearing in [0.0, 0.4, FRAC_PI_2, -2.5] {
        let m = mapper(10.0, 2.0, 5.0, bearing, Exact);
        let pose = m
            .map(&pose([p[0], p[1], p[2], 0.0, 0.0, 0.0]))
            .expect("maps");
        // The translation in link coordinates, computed independently.
        let pl = link(bearing).inverse() * Vector3::new(p[0], p[1], p[2]);
        for i in 0..3 {
            assert!((pose.terminal.position[i] - pl[i]).abs() < 1e-12);
        }
        // Along the beam (link x) does not reach the platform.
        assert!((pose.platform.y_s.position - pl.y).abs() < 1e-12);
        assert!((pose.platform.z_s.position - pl.z).abs() < 1e-12);
        assert_eq!(pose.platform.theta_y.position, 0.0);
        assert_eq!(pose.platform.theta_z.position, 0.0);
    }
}

// Signed first-order form in the link frame, motion of order eps (theta the rotation vector
// turned into the link frame, r0 = (x0, y0, z0) in the link frame):
//   L_xyz = p + theta x r0 + O(eps^2),
//   y_S = y_L - x0 theta_z = p_y - z0 theta_x + O(eps^2),
//   z_S = z_L + x0 theta_y = p_z + y0 theta_x + O(eps^2),
//   theta_Y = theta_y + O(eps^2), theta_Z = theta_z + O(eps^2).
proptest! {
    #[test]
    fn small_angles_agree_with_signed_first_order(
        b in prop::array::uniform6(-1.0..1.0f64),
        r0 in prop::array::uniform3(-20.0..20.0f64),
        bearing in -3.2..3.2f64,
    ) {
        let m = mapper(r0[0], r0[1], r0[2], bearing, Exact);
        let r0l = link(bearing).inverse() * Vector3::from(r0);
        let size = 1.0 + r0l.norm();
        for eps in [1e-3, 1e-4] {
            let pos = b.map(|v| v * eps);
            let out = m.map(&pose(pos)).expect("maps");
            let t = link(bearing).inverse();
            let p = t * Vector3::new(pos[0], pos[1], pos[2]);
            let th = t * Vector3::new(pos[3], pos[4], pos[5]);
            let l = p + th.cross(&r0l);
            let tol = 10.0 * size * eps * eps;
            for i in 0..3 {
                prop_assert!((out.terminal.position[i] - l[i]).abs() < tol);
            }
            let y_s = l.y - r0l.x * th.z;
            let z_s = l.z + r0l.x * th.y;
            prop_assert!((y_s - (p.y - r0l.z * th.x)).abs() < 1e-12 * size);
            prop_assert!((out.platform.y_s.position - y_s).abs() < tol);
            prop_assert!((out.platform.z_s.position - z_s).abs() < tol);
            prop_assert!((out.platform.theta_y.position - th.y).abs() < 10.0 * eps * eps);
            prop_assert!((out.platform.theta_z.position - th.z).abs() < 10.0 * eps * eps);
        }
    }
}

#[test]
fn ninety_degree_bearing_swaps_surge_and_sway() {
    let at0 = mapper(10.0, 0.0, 5.0, 0.0, Exact);
    let at90 = mapper(0.0, 10.0, 5.0, FRAC_PI_2, Exact); // same terminal, link to port
    let a = 0.8;
    // Sway moves the platform at 0 deg and not at 90 deg; surge the other way round.
    let sway = pose([0.0, a, 0.0, 0.0, 0.0, 0.0]);
    let surge = pose([a, 0.0, 0.0, 0.0, 0.0, 0.0]);
    assert!((at0.map(&sway).expect("maps").platform.y_s.position - a).abs() < 1e-12);
    assert!(at0.map(&surge).expect("maps").platform.y_s.position.abs() < 1e-12);
    assert!(at90.map(&sway).expect("maps").platform.y_s.position.abs() < 1e-12);
    // Link y at 90 deg points to the stern.
    assert!((at90.map(&surge).expect("maps").platform.y_s.position + a).abs() < 1e-12);

    // Body motion at 90 deg equals the link-frame-equivalent motion at 0 deg, exactly:
    // surge -> -sway, sway -> surge, roll -> -pitch, pitch -> roll.
    let phi = 0.2;
    let cases = [
        ([a, 0.0, 0.0, 0.0, 0.0, 0.0], [0.0, -a, 0.0, 0.0, 0.0, 0.0]),
        ([0.0, a, 0.0, 0.0, 0.0, 0.0], [a, 0.0, 0.0, 0.0, 0.0, 0.0]),
        (
            [0.0, 0.0, 0.0, phi, 0.0, 0.0],
            [0.0, 0.0, 0.0, 0.0, -phi, 0.0],
        ),
        (
            [0.0, 0.0, 0.0, 0.0, phi, 0.0],
            [0.0, 0.0, 0.0, phi, 0.0, 0.0],
        ),
    ];
    for (body90, body0) in cases {
        let x = at90.map(&pose(body90)).expect("maps");
        let y = at0.map(&pose(body0)).expect("maps");
        for i in 0..6 {
            assert!((x.terminal.position[i] - y.terminal.position[i]).abs() < 1e-12);
        }
        let diff = (x.platform.y_s.position - y.platform.y_s.position).abs()
            + (x.platform.z_s.position - y.platform.z_s.position).abs()
            + (x.platform.theta_y.position - y.platform.theta_y.position).abs()
            + (x.platform.theta_z.position - y.platform.theta_z.position).abs();
        assert!(diff < 1e-12, "{body90:?}");
    }
}

#[test]
fn pure_roll_moves_the_beam_sideways_against_the_printed_sign() {
    // Roll phi about the bow axis moves a terminal at height z0 to -z0 sin(phi) in y; the beam
    // stays parallel to x, so y_S = -z0 sin(phi), z_S = z0 (cos(phi) - 1) exactly. The printed
    // eq. 21 gives y_L = +z0 phi.
    let (z0, phi) = (5.0, 0.1);
    let exact = mapper(10.0, 0.0, z0, 0.0, Exact).map(&pose([0.0, 0.0, 0.0, phi, 0.0, 0.0]));
    let exact = exact.expect("maps").platform;
    assert!((exact.y_s.position + z0 * phi.sin()).abs() < 1e-12);
    assert!((exact.z_s.position - z0 * (phi.cos() - 1.0)).abs() < 1e-12);
    let paper = mapper(10.0, 0.0, z0, 0.0, Paper).map(&pose([0.0, 0.0, 0.0, phi, 0.0, 0.0]));
    assert!((paper.expect("maps").platform.y_s.position - z0 * phi).abs() < 1e-12);
}

#[test]
fn pure_pitch_and_yaw_give_the_beam_angles_exactly() {
    // With R = Rz(yaw) Ry(pitch), R e_x = (cos yaw cos pitch, sin yaw cos pitch, -sin pitch):
    // depression asin(-d_z) = pitch, azimuth atan2(d_y, d_x) = yaw.
    let m = mapper(10.0, 1.0, 5.0, 0.0, Exact);
    let out = m
        .map(&pose([0.0, 0.0, 0.0, 0.3, -0.2, 0.25]))
        .expect("maps");
    assert!((out.platform.theta_y.position + 0.2).abs() < 1e-14);
    assert!((out.platform.theta_z.position - 0.25).abs() < 1e-14);
    assert!((out.terminal.position[3] - 0.3).abs() < 1e-14);
}

#[test]
fn beam_parallel_to_the_platform_plane_is_an_error() {
    let m = mapper(10.0, 0.0, 5.0, 0.0, Exact);
    let err = m
        .map(&pose([0.0, 0.0, 0.0, 0.0, 0.0, FRAC_PI_2]))
        .expect_err("yaw 90 deg has no crossing");
    assert!(matches!(err, kinematics::Error::BeamParallelToPlane { .. }));
    assert!(
        err.to_string()
            .contains("never crosses the platform plane x = 0")
    );
}

// Beam-line invariant, with q = p + R r0 and d = R e_x built independently from nalgebra's
// Euler angles (R = Rz(yaw) Ry(pitch) Rx(roll)) and turned into the link frame:
//   (P - q) x d = 0 for the platform terminal P = (0, y0 + y_S, z0 + z_S),
//   Rz(theta_Z) Ry(theta_Y) e_x = d,
//   L_xyz = q - r0,  Rz(L_yaw) Ry(L_pitch) Rx(L_roll) = R (link frame).
proptest! {
    #[test]
    fn beam_line_invariant_holds(
        p in prop::array::uniform3(-5.0..5.0f64),
        ang in prop::array::uniform3(-0.6..0.6f64),
        r0 in prop::array::uniform3(-20.0..20.0f64),
        bearing in -3.2..3.2f64,
    ) {
        let m = mapper(r0[0], r0[1], r0[2], bearing, Exact);
        let out = m.map(&pose([p[0], p[1], p[2], ang[0], ang[1], ang[2]])).expect("maps");
        let t = link(bearing);
        let r = t.inverse() * Rotation3::from_euler_angles(ang[0], ang[1], ang[2]) * t;
        let r0l = t.inverse() * Vector3::from(r0);
        let q = t.inverse() * Vector3::from(p) + r * r0l;
        let d = r * Vector3::x();
        let s = out.platform;
        let pp = Vector3::new(0.0, r0l.y + s.y_s.position, r0l.z + s.z_s.position);
        let scale = 1.0 + q.norm();
        prop_assert!((pp - q).cross(&d).norm() < 1e-10 * scale);
        let dir = Rotation3::from_euler_angles(0.0, s.theta_y.position, s.theta_z.position)
            * Vector3::x();
        prop_assert!((dir - d).norm() < 1e-12);
        for i in 0..3 {
            prop_assert!((out.terminal.position[i] - (q[i] - r0l[i])).abs() < 1e-10 * scale);
        }
        let [lr, lp, ly] = [3, 4, 5].map(|i| out.terminal.position[i]);
        let back = Rotation3::from_euler_angles(lr, lp, ly);
        prop_assert!((back.matrix() - r.matrix()).norm() < 1e-12);
        prop_assert_eq!(lp, s.theta_y.position);
        prop_assert_eq!(ly, s.theta_z.position);
    }
}
