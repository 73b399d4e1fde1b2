//! Velocities and accelerations are the exact chain rule; checked here against central finite
//! differences of the positions (an independent check only).

mod common;

use common::*;
use kinematics::{KinematicsMode, Pose};
use proptest::prelude::*;
use wave::Kinematic;

fn components(p: &Pose) -> Vec<Kinematic> {
    let mut v: Vec<Kinematic> = wave::Dof::ALL.iter().map(|&d| p.terminal.dof(d)).collect();
    v.extend([
        p.platform.y_s,
        p.platform.z_s,
        p.platform.theta_y,
        p.platform.theta_z,
    ]);
    v
}

// For every output f of the map along a smooth ship trajectory:
//   f'(t)  = (f(t+h) - f(t-h)) / (2h)          + O(h^2),
//   f''(t) = (f(t+h) - 2 f(t) + f(t-h)) / h^2  + O(h^2).
proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]
    #[test]
    fn derivatives_match_central_differences(
        motion in sines(4.0, 0.4),
        r0 in prop::array::uniform3(-20.0..20.0f64),
        bearing in -3.2..3.2f64,
        paper in any::<bool>(),
        t in 0.0..100.0f64,
    ) {
        let mode = if paper { KinematicsMode::Paper } else { KinematicsMode::Exact };
        let m = mapper(r0[0], r0[1], r0[2], bearing, mode);
        let h = 1e-3;
        let f = |t: f64| components(&m.map(&motion.at(t)).expect("maps"));
        let (lo, mid, hi) = (f(t - h), f(t), f(t + h));
        for i in 0..mid.len() {
            let v = (hi[i].position - lo[i].position) / (2.0 * h);
            let a = (hi[i].position - 2.0 * mid[i].position + lo[i].position) / (h * h);
            let scale = 1.0 + mid[i].position.abs() + mid[i].velocity.abs()
                + mid[i].acceleration.abs();
            prop_assert!((v - mid[i].velocity).abs() < 1e-5 * scale,
                "velocity {i}: {v} vs {}", mid[i].velocity);
            prop_assert!((a - mid[i].acceleration).abs() < 1e-4 * scale,
                "acceleration {i}: {a} vs {}", mid[i].acceleration);
        }
    }
}
