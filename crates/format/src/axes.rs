//! The axis table: the platform's four axes, their names, kinds, display units and wiring, and
//! containers indexed by them. Everything that iterates over axes or controllers goes through
//! [`AxisId`] and [`ControllerId`], never through bare indices.
//!
//! Wiring (design section 5): controller A drives level (slot 1) and lift (slot 2), controller
//! B drives swing (slot 1) and rotary (slot 2).

use std::ops::{Index, IndexMut};
use stepper::protocol::AxisSlot;

/// One of the platform's four axes, in the order of eqs. 23-25: y_S, z_S, theta_Y, theta_Z.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum AxisId {
    /// The level (mobile) station, follows y_S; linear.
    Level,
    /// The lift, follows z_S; linear.
    Lift,
    /// The swing desk, follows theta_Y; angular.
    Swing,
    /// The rotary table, follows theta_Z; angular, continuous.
    Rotary,
}

/// Linear axes move in m (shown in mm), angular ones in rad (shown in deg).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AxisKind {
    /// Metres inside, millimetres on display.
    Linear,
    /// Radians inside, degrees on display.
    Angular,
}

impl AxisKind {
    /// Display unit and the factor from SI to it.
    pub fn display(self) -> (&'static str, f64) {
        match self {
            AxisKind::Linear => ("mm", 1e3),
            AxisKind::Angular => ("deg", 180.0 / std::f64::consts::PI),
        }
    }
}

impl AxisId {
    /// All axes in table order.
    pub const ALL: [AxisId; 4] = [AxisId::Level, AxisId::Lift, AxisId::Swing, AxisId::Rotary];

    /// Position in [`AxisId::ALL`].
    pub fn index(self) -> usize {
        self as usize
    }

    /// The config and log name: `level`, `lift`, `swing`, `rotary`.
    pub fn name(self) -> &'static str {
        match self {
            AxisId::Level => "level",
            AxisId::Lift => "lift",
            AxisId::Swing => "swing",
            AxisId::Rotary => "rotary",
        }
    }

    /// The axis with that config name.
    pub fn from_name(name: &str) -> Option<AxisId> {
        AxisId::ALL.into_iter().find(|a| a.name() == name)
    }

    /// Linear or angular.
    pub fn kind(self) -> AxisKind {
        match self {
            AxisId::Level | AxisId::Lift => AxisKind::Linear,
            AxisId::Swing | AxisId::Rotary => AxisKind::Angular,
        }
    }

    /// `value_si` (m or rad) in the display unit, and the unit.
    pub fn display(self, value_si: f64) -> (f64, &'static str) {
        let (unit, k) = self.kind().display();
        (value_si * k, unit)
    }

    /// The controller that drives it.
    pub fn controller(self) -> ControllerId {
        match self {
            AxisId::Level | AxisId::Lift => ControllerId::A,
            AxisId::Swing | AxisId::Rotary => ControllerId::B,
        }
    }

    /// Its slot on that controller.
    pub fn slot(self) -> AxisSlot {
        match self {
            AxisId::Level | AxisId::Swing => AxisSlot::One,
            AxisId::Lift | AxisId::Rotary => AxisSlot::Two,
        }
    }
}

impl std::fmt::Display for AxisId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// One of the two two-axis controllers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ControllerId {
    /// Level + lift.
    A,
    /// Swing + rotary.
    B,
}

impl ControllerId {
    /// Both controllers.
    pub const ALL: [ControllerId; 2] = [ControllerId::A, ControllerId::B];

    /// Position in [`ControllerId::ALL`].
    pub fn index(self) -> usize {
        self as usize
    }

    /// `A` or `B`, as messages say it.
    pub fn name(self) -> &'static str {
        match self {
            ControllerId::A => "A",
            ControllerId::B => "B",
        }
    }

    /// `a` or `b`, as the config's `[controllers.X]` and `--inject-fault` say it.
    pub fn key(self) -> &'static str {
        match self {
            ControllerId::A => "a",
            ControllerId::B => "b",
        }
    }

    /// The controller with that key.
    pub fn from_key(key: &str) -> Option<ControllerId> {
        ControllerId::ALL.into_iter().find(|c| c.key() == key)
    }

    /// Its axes in slot order.
    pub fn axes(self) -> [AxisId; 2] {
        match self {
            ControllerId::A => [AxisId::Level, AxisId::Lift],
            ControllerId::B => [AxisId::Swing, AxisId::Rotary],
        }
    }
}

impl std::fmt::Display for ControllerId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "controller {}", self.name())
    }
}

/// One value per axis, indexed by [`AxisId`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PerAxis<T>(pub [T; 4]);

impl<T> PerAxis<T> {
    /// Builds each value from its axis.
    pub fn from_fn(mut f: impl FnMut(AxisId) -> T) -> Self {
        PerAxis(AxisId::ALL.map(&mut f))
    }

    /// `(axis, value)` pairs in table order.
    pub fn iter(&self) -> impl Iterator<Item = (AxisId, &T)> {
        AxisId::ALL.into_iter().zip(self.0.iter())
    }

    /// `(axis, value)` pairs, mutably.
    pub fn iter_mut(&mut self) -> impl Iterator<Item = (AxisId, &mut T)> {
        AxisId::ALL.into_iter().zip(self.0.iter_mut())
    }

    /// The values in table order.
    pub fn values(&self) -> impl Iterator<Item = &T> {
        self.0.iter()
    }

    /// A new table of `f(value)`.
    pub fn map<U>(&self, mut f: impl FnMut(AxisId, &T) -> U) -> PerAxis<U> {
        PerAxis::from_fn(|a| f(a, &self.0[a.index()]))
    }

    /// The two values of `controller`'s axes, in slot order.
    pub fn of(&self, controller: ControllerId) -> [&T; 2] {
        controller.axes().map(|a| &self.0[a.index()])
    }
}

impl<T> Index<AxisId> for PerAxis<T> {
    type Output = T;
    fn index(&self, a: AxisId) -> &T {
        &self.0[a.index()]
    }
}

impl<T> IndexMut<AxisId> for PerAxis<T> {
    fn index_mut(&mut self, a: AxisId) -> &mut T {
        &mut self.0[a.index()]
    }
}

/// One value per controller, indexed by [`ControllerId`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PerController<T>(pub [T; 2]);

impl<T> PerController<T> {
    /// Builds each value from its controller.
    pub fn from_fn(mut f: impl FnMut(ControllerId) -> T) -> Self {
        PerController(ControllerId::ALL.map(&mut f))
    }

    /// `(controller, value)` pairs.
    pub fn iter(&self) -> impl Iterator<Item = (ControllerId, &T)> {
        ControllerId::ALL.into_iter().zip(self.0.iter())
    }

    /// `(controller, value)` pairs, mutably.
    pub fn iter_mut(&mut self) -> impl Iterator<Item = (ControllerId, &mut T)> {
        ControllerId::ALL.into_iter().zip(self.0.iter_mut())
    }
}

impl<T> Index<ControllerId> for PerController<T> {
    type Output = T;
    fn index(&self, c: ControllerId) -> &T {
        &self.0[c.index()]
    }
}

impl<T> IndexMut<ControllerId> for PerController<T> {
    fn index_mut(&mut self, c: ControllerId) -> &mut T {
        &mut self.0[c.index()]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wiring_is_a_bijection_onto_controller_slots() {
        for c in ControllerId::ALL {
            for (slot, a) in AxisSlot::BOTH.into_iter().zip(c.axes()) {
                assert_eq!(a.controller(), c);
                assert_eq!(a.slot(), slot);
            }
        }
        for a in AxisId::ALL {
            assert_eq!(AxisId::from_name(a.name()), Some(a));
            assert_eq!(AxisId::ALL[a.index()], a);
        }
    }

    #[test]
    fn display_units() {
        assert_eq!(AxisId::Lift.display(0.0375), (37.5, "mm"));
        let (v, u) = AxisId::Swing.display(std::f64::consts::PI / 12.0);
        assert!((v - 15.0).abs() < 1e-12 && u == "deg");
    }
}
