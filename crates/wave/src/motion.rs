//! Degrees of freedom and motion states: the values the model hands to the kinematics.

/// One of the ship's six degrees of freedom, in the body frame of design section 4:
/// origin at the centre of gravity, x to the bow, y to port, z up; roll, pitch and yaw are
/// right-hand rotations about x, y and z. The discriminant is the index into a 6-DOF array.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Dof {
    /// Translation along x (to the bow), m.
    Surge = 0,
    /// Translation along y (to port), m.
    Sway = 1,
    /// Translation along z (up), m.
    Heave = 2,
    /// Rotation about x, rad.
    Roll = 3,
    /// Rotation about y, rad.
    Pitch = 4,
    /// Rotation about z, rad.
    Yaw = 5,
}

/// Number of degrees of freedom of a rigid ship.
pub const DOF_COUNT: usize = 6;

impl Dof {
    /// All six, in array order (surge, sway, heave, roll, pitch, yaw).
    pub const ALL: [Dof; DOF_COUNT] = [
        Dof::Surge,
        Dof::Sway,
        Dof::Heave,
        Dof::Roll,
        Dof::Pitch,
        Dof::Yaw,
    ];

    /// Index into a 6-DOF array.
    pub const fn index(self) -> usize {
        self as usize
    }

    /// Lower-case name as used in profile keys and logs (`"roll"`).
    pub const fn name(self) -> &'static str {
        match self {
            Dof::Surge => "surge",
            Dof::Sway => "sway",
            Dof::Heave => "heave",
            Dof::Roll => "roll",
            Dof::Pitch => "pitch",
            Dof::Yaw => "yaw",
        }
    }

    /// Looks a DOF up by its [`name`](Self::name).
    pub fn from_name(name: &str) -> Option<Dof> {
        Dof::ALL.into_iter().find(|d| d.name() == name)
    }

    /// True for roll, pitch and yaw (values in rad), false for the translations (m).
    pub const fn is_angular(self) -> bool {
        matches!(self, Dof::Roll | Dof::Pitch | Dof::Yaw)
    }

    /// SI unit of the DOF's position: `"m"` or `"rad"`.
    pub const fn unit(self) -> &'static str {
        if self.is_angular() { "rad" } else { "m" }
    }
}

/// Position, velocity and acceleration of one scalar signal at one instant (SI units of the
/// signal: m, m/s, m/s^2 or rad, rad/s, rad/s^2).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Kinematic {
    /// Value.
    pub position: f64,
    /// First time derivative.
    pub velocity: f64,
    /// Second time derivative.
    pub acceleration: f64,
}

/// A 6-DOF motion at one instant: three translations (m, m/s, m/s^2) and three rotations
/// (rad, rad/s, rad/s^2), indexed by [`Dof::index`], with velocity and acceleration the exact
/// time derivatives of the position. The frame is the user's: the ship's body frame for
/// [`ShipMotion`], the link frame for the terminal's motion (`kinematics::TerminalMotion`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SixDofMotion {
    /// Translations (m), then rotations (rad).
    pub position: [f64; DOF_COUNT],
    /// d/dt of `position`.
    pub velocity: [f64; DOF_COUNT],
    /// d^2/dt^2 of `position`.
    pub acceleration: [f64; DOF_COUNT],
}

impl SixDofMotion {
    /// The motion of one DOF as a [`Kinematic`].
    pub fn dof(&self, dof: Dof) -> Kinematic {
        let i = dof.index();
        Kinematic {
            position: self.position[i],
            velocity: self.velocity[i],
            acceleration: self.acceleration[i],
        }
    }

    /// Sets component `i` (0-5, [`Dof::index`]) from a [`Kinematic`].
    pub fn set(&mut self, i: usize, k: Kinematic) {
        self.position[i] = k.position;
        self.velocity[i] = k.velocity;
        self.acceleration[i] = k.acceleration;
    }
}

/// The ship's 6-DOF motion Y(t) at one instant (paper eq. 17), body frame: surge, sway, heave
/// (m), roll, pitch, yaw (rad) displacements from rest, with exact derivatives.
pub type ShipMotion = SixDofMotion;

/// Everything the model says about one instant: the wave elevation at the centre of gravity
/// (paper eq. 15, m) and the ship's motion (eq. 17).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SeaState {
    /// Time since the start of the run, s.
    pub t_s: f64,
    /// Wave elevation X(t), m, with its derivatives.
    pub wave: Kinematic,
    /// Ship motion Y(t).
    pub ship: ShipMotion,
}
