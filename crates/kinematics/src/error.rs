//! The crate's error type: invalid parameters, unusable motion, and refused starts.

use crate::limits::{Axis, Quantity};
use wave::Dof;

/// Everything that can go wrong in this crate. Fields carry the offending values in SI units
/// (m, rad, s); `Display` reads as a sentence that names the options.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A mount coordinate (m) or the link bearing (rad) is NaN or infinite.
    #[error("mount parameter {name} is {value}, which is not a finite number; give a finite value")]
    NonFiniteMount {
        /// Field name (`"x_m"`, ..., `"link_bearing_rad"`).
        name: &'static str,
        /// The value given.
        value: f64,
    },
    /// The scale margin is outside [0, 1).
    #[error(
        "scale margin {margin} is outside [0, 1); give the fraction of each limit to keep in reserve, such as 0.1"
    )]
    MarginOutOfRange {
        /// The margin given.
        margin: f64,
    },
    /// A fixed translation factor is zero, negative or not finite.
    #[error(
        "translation factor {factor} is not a positive finite number; give a factor > 0 (lab metres per sea metre) or translation = \"auto\""
    )]
    InvalidFactor {
        /// The factor given.
        factor: f64,
    },
    /// A platform limit is unusable.
    #[error("{axis} axis limit {name} = {value} is invalid: {requirement}")]
    InvalidLimit {
        /// The axis.
        axis: Axis,
        /// Field name (`"max_speed_mps"`, ...).
        name: &'static str,
        /// The value given (m, m/s, m/s^2, rad, rad/s or rad/s^2).
        value: f64,
        /// What the value must satisfy.
        requirement: &'static str,
    },
    /// The planned run holds no samples.
    #[error("the planned run is empty; supply at least one ship-motion sample to fit the scale")]
    EmptyRun,
    /// A ship-motion sample holds NaN or an infinity.
    #[error("ship {} {quantity} is {value}, which is not a finite number", .dof.name())]
    NonFiniteMotion {
        /// The degree of freedom.
        dof: Dof,
        /// Position, velocity or acceleration.
        quantity: Quantity,
        /// The value found.
        value: f64,
    },
    /// In `exact` mode the beam runs (nearly) parallel to the plane x = 0 of the link frame, so
    /// it has no crossing point (pitch or yaw relative to the link near +/-90 deg).
    #[error(
        "the terminal's beam points {beam_x_deg:.1} deg away from the link direction (its x component is {beam_x}), so it never crosses the platform plane x = 0; such an attitude cannot be reproduced",
        beam_x_deg = .beam_x.clamp(-1.0, 1.0).acos().to_degrees()
    )]
    BeamParallelToPlane {
        /// x component (link frame) of the unit beam direction R e_x.
        beam_x: f64,
    },
    /// Under `rotation = "exact"` an angle's peak exceeds its axis limit (position measured
    /// from neutral on the side that overflows).
    #[error(
        "{axis} peak {quantity} {peak:.4} {unit} ({peak_deg:.2} deg{dunit}) exceeds its limit {limit:.4} {unit} ({limit_deg:.2} deg{dunit}) under rotation = \"exact\"; set rotation = \"scale\" to shrink both angles or \"saturate\" to clip them",
        unit = .quantity.unit(*.axis),
        peak_deg = .peak.to_degrees(),
        limit_deg = .limit.to_degrees(),
        dunit = deg_suffix(*.quantity)
    )]
    AngleOverLimit {
        /// Swing or rotary.
        axis: Axis,
        /// Which limit.
        quantity: Quantity,
        /// Peak over the run (rad, rad/s or rad/s^2; position from neutral).
        peak: f64,
        /// The limit (travel from neutral on that side, speed or acceleration).
        limit: f64,
    },
    /// A fixed translation factor makes a linear target overflow its limit over the run.
    #[error(
        "{axis} peak {quantity} {scaled_peak:.4} {unit} at translation = {factor} ({peak:.4} {unit} at sea scale) exceeds its limit {limit:.4} {unit}; set translation = \"auto\" or a factor of at most {max_factor:.6}",
        unit = .quantity.unit(*.axis),
        scaled_peak = .factor * .peak
    )]
    TranslationOverflow {
        /// Level or lift.
        axis: Axis,
        /// Which limit.
        quantity: Quantity,
        /// The fixed factor given.
        factor: f64,
        /// Peak at sea scale over the run (m, m/s or m/s^2; position from neutral).
        peak: f64,
        /// The limit (travel from neutral on that side, speed or acceleration).
        limit: f64,
        /// The largest factor this limit allows, `limit / peak`.
        max_factor: f64,
    },
}

fn deg_suffix(q: Quantity) -> &'static str {
    match q {
        Quantity::Position => "",
        Quantity::Velocity => "/s",
        Quantity::Acceleration => "/s^2",
    }
}
