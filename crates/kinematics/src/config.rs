//! Plain configuration structs (no serde): the daemon parses the profile's `[mount]` and
//! `[scale]` tables itself and builds these.

use crate::Error;

/// How the ship's 6-DOF motion is reduced to the platform's 4 DOF (design section 4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum KinematicsMode {
    /// Rigid-body kinematics: R = Rz(yaw) Ry(pitch) Rx(roll), the platform terminal on the
    /// ship terminal's beam line where it crosses the plane x = 0 of the link frame.
    #[default]
    Exact,
    /// Eqs. 20-25 exactly as printed (M_L then M_S, signs included), with the M_S lever arm
    /// x_L taken as the terminal's x coordinate x0 + x_L.
    Paper,
}

impl KinematicsMode {
    /// Profile spelling: `"exact"` or `"paper"`.
    pub const fn name(self) -> &'static str {
        match self {
            KinematicsMode::Exact => "exact",
            KinematicsMode::Paper => "paper",
        }
    }
}

/// Where the terminal sits on the ship and where its link points (profile table `[mount]`).
///
/// Coordinates are the terminal's rest position r0 = (x0, y0, z0) relative to the ship's centre
/// of gravity in the body frame (x bow, y port, z up), m; `(x_L0, y_L0, z_L0)` of section III.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Mount {
    /// x0, towards the bow, m.
    pub x_m: f64,
    /// y0, towards port, m.
    pub y_m: f64,
    /// z0, up, m.
    pub z_m: f64,
    /// Link bearing beta, rad: the beam direction at rest relative to the bow, positive to
    /// port (a right-hand rotation about z). The profile key is `link_bearing_deg`.
    pub link_bearing_rad: f64,
    /// Reduction mode.
    pub mode: KinematicsMode,
}

impl Mount {
    /// Checks that every coordinate and the bearing are finite.
    ///
    /// # Errors
    /// [`Error::NonFiniteMount`] naming the field.
    pub fn validate(&self) -> Result<(), Error> {
        for (name, value) in [
            ("x_m", self.x_m),
            ("y_m", self.y_m),
            ("z_m", self.z_m),
            ("link_bearing_rad", self.link_bearing_rad),
        ] {
            if !value.is_finite() {
                return Err(Error::NonFiniteMount { name, value });
            }
        }
        Ok(())
    }
}

/// How the translations y_S, z_S are scaled into the level station and the lift (text after
/// eq. 25).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Translation {
    /// The largest factor s <= 1 that keeps the run's peak position, velocity and acceleration
    /// within `(1 - margin)` of both linear axes' limits.
    #[default]
    Auto,
    /// A fixed factor s > 0, lab metres per sea metre. Refused if the run overflows a limit.
    Fixed(f64),
}

/// What happens to the angles theta_Y, theta_Z (eq. 24) on the way to the swing and rotary axes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum RotationMode {
    /// Unchanged, as the paper says; a run whose angles exceed a limit is refused.
    #[default]
    Exact,
    /// One factor k <= 1 for both angles, the largest that keeps swing travel, speed and
    /// acceleration and rotary speed and acceleration (and travel, if not continuous) within
    /// `(1 - margin)` of their limits.
    Scale,
    /// Unchanged but clipped to `(1 - margin)` of the travel about neutral; while clipped the
    /// target's velocity and acceleration are 0 (the derivatives of the clipped signal).
    /// Speed and acceleration are not refused: the planner limits them.
    Saturate,
}

impl RotationMode {
    /// Profile spelling: `"exact"`, `"scale"` or `"saturate"`.
    pub const fn name(self) -> &'static str {
        match self {
            RotationMode::Exact => "exact",
            RotationMode::Scale => "scale",
            RotationMode::Saturate => "saturate",
        }
    }
}

/// Scaling configuration (profile table `[scale]`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScaleConfig {
    /// Translation factor for y_S and z_S.
    pub translation: Translation,
    /// Fraction of each limit kept in reserve by `auto` and `scale`, in [0, 1); 0.1 uses 90 %.
    pub margin: f64,
    /// Treatment of theta_Y and theta_Z.
    pub rotation: RotationMode,
}

impl Default for ScaleConfig {
    /// `translation = "auto"`, `margin = 0.1`, `rotation = "exact"`.
    fn default() -> Self {
        ScaleConfig {
            translation: Translation::Auto,
            margin: 0.1,
            rotation: RotationMode::Exact,
        }
    }
}

impl ScaleConfig {
    /// Checks the margin lies in [0, 1) and a fixed factor is finite and positive.
    ///
    /// # Errors
    /// [`Error::MarginOutOfRange`] or [`Error::InvalidFactor`].
    pub fn validate(&self) -> Result<(), Error> {
        if !(self.margin >= 0.0 && self.margin < 1.0) {
            return Err(Error::MarginOutOfRange {
                margin: self.margin,
            });
        }
        match self.translation {
            Translation::Fixed(factor) if !(factor.is_finite() && factor > 0.0) => {
                Err(Error::InvalidFactor { factor })
            }
            _ => Ok(()),
        }
    }
}
