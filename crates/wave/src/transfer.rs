//! The ship's transfer function per DOF (paper eqs. 8-11).

use crate::Dof;
use crate::error::{ModelError, Param, check};
use std::f64::consts::PI;

/// Response parameters of one DOF in eq. 1: natural period T (w0 = 2 pi / T), damping
/// mu = gamma / w0, correction chi in [0, 1].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Response {
    /// Natural period T, s (> 0).
    pub natural_period_s: f64,
    /// Non-dimensional damping mu = gamma / w0 (>= 0).
    pub damping: f64,
    /// Correction factor chi, in [0, 1].
    pub correction: f64,
}

/// H(w) at one frequency: modulus and phase.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TransferValue {
    /// |H(w)|, eq. 10 (dimensionless).
    pub abs: f64,
    /// Phase of H(w), rad, in (-pi, 0]: atan2(-2 mu L, 1 - L^2) (eq. 11 with the quadrant kept).
    pub phase_rad: f64,
}

impl Response {
    /// Checks T > 0, mu >= 0, 0 <= chi <= 1 for `dof`.
    pub fn validate(&self, dof: Dof) -> Result<(), ModelError> {
        check(
            Param::NaturalPeriod(dof),
            self.natural_period_s,
            "0 < natural_period_s",
            |v| v > 0.0,
        )?;
        check(Param::Damping(dof), self.damping, "0 <= damping", |v| {
            v >= 0.0
        })?;
        check(
            Param::Correction(dof),
            self.correction,
            "0 <= correction <= 1",
            |v| (0.0..=1.0).contains(&v),
        )?;
        Ok(())
    }

    /// Natural frequency w0 = 2 pi / T, rad/s.
    pub fn omega0_rad_s(&self) -> f64 {
        2.0 * PI / self.natural_period_s
    }

    /// H(w) = 2 chi w0^2 / ((w0^2 - w^2) + 2 j gamma w) (eq. 9) at `omega_rad_s`:
    /// |H| = 2 chi / sqrt((1 - L^2)^2 + 4 mu^2 L^2), phase = atan2(-2 mu L, 1 - L^2), L = w / w0.
    /// Infinite |H| at resonance with mu = 0 (the planner refuses that case).
    pub fn at(&self, omega_rad_s: f64) -> TransferValue {
        let l = omega_rad_s / self.omega0_rad_s();
        let re = 1.0 - l * l;
        let im = -2.0 * self.damping * l;
        TransferValue {
            abs: 2.0 * self.correction / re.hypot(im),
            phase_rad: im.atan2(re),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const ROLL: Response = Response {
        natural_period_s: 4.0,
        damping: 0.06,
        correction: 0.5,
    };

    // Phase runs 0 -> -pi/2 (at resonance) -> -pi, continuously, where arctan would jump.
    #[test]
    fn phase_through_resonance() {
        let w0 = ROLL.omega0_rad_s();
        assert!(ROLL.at(1e-6 * w0).phase_rad.abs() < 1e-6);
        assert!((ROLL.at(w0).phase_rad + PI / 2.0).abs() < 1e-12);
        assert!((ROLL.at(1e3 * w0).phase_rad + PI).abs() < 1e-3);
        let mut prev = 0.0;
        for i in 1..2000 {
            let p = ROLL.at(w0 * i as f64 / 500.0).phase_rad;
            assert!(p < prev && p > -PI, "monotone in (-pi, 0)");
            prev = p;
        }
    }

    // |H| at resonance = 2 chi / (2 mu) = chi / mu; at low frequency 2 chi.
    #[test]
    fn modulus_closed_forms() {
        assert!((ROLL.at(ROLL.omega0_rad_s()).abs - 0.5 / 0.06).abs() < 1e-9);
        assert!((ROLL.at(1e-9).abs - 1.0).abs() < 1e-12);
    }

    #[test]
    fn bad_parameters_are_named() {
        let bad = Response {
            natural_period_s: 0.0,
            ..ROLL
        };
        let e = bad.validate(Dof::Roll).expect_err("T = 0");
        assert!(e.to_string().contains("roll.natural_period_s = 0"), "{e}");
        let bad = Response {
            correction: 1.5,
            ..ROLL
        };
        assert!(
            bad.validate(Dof::Pitch)
                .expect_err("chi")
                .to_string()
                .contains("pitch.correction")
        );
        let bad = Response {
            damping: -0.1,
            ..ROLL
        };
        assert!(bad.validate(Dof::Roll).is_err());
    }
}
