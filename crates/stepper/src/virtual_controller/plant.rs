//! The virtual plant behind a virtual controller's axis (simulation only): what the motor, the
//! drive train and the terminal plate really do with the steps the controller counts.
//!
//! An open-loop controller counts the steps it issues; the plate need not follow them. The chain,
//! all in physical microsteps (the counter's coordinates, f64):
//!
//! 1. **Step train** `q(t)`: the counter's position including the step in progress (exact
//!    integer arithmetic of the controller, see the crate's virtual controller).
//! 2. **Motor shaft** `s = q - lost`. The motor follows its step train while the demand lies
//!    under its **pull-out curve**; torque falls linearly with step rate, so the acceleration it
//!    can give the load is (eq. P1)
//!
//!    `a_max(v) = a_po * (1 - |v| / v_po)` for `|v| < v_po`, none above,
//!
//!    with `v_po` the pull-out rate (no torque left) and `a_po` the acceleration at standstill.
//!    The demand of a move-to frame is its signed step rate `v_k` and the rate change from the
//!    previous frame over the frame's own duration `T_k = |n_k - c| / |v_k|` (its distance from
//!    the counter `c` over its rate: one tick for a streamed frame, `r_k = ceil(|d_k| / dt)`),
//!    `a_k = |v_k - v_{k-1}| / T_k` (the frames' rates are what the step generator was told; a
//!    move from rest is a change from 0; a frame that stops the axis takes the time since the
//!    previous frame; a homing run is checked against the rate only). A frame with `|v_k| >= v_po` or `a_k > a_max(v_k)` makes the
//!    rotor slip: every step issued until the next frame (or a halt) is lost, the counter
//!    advances and the shaft stands. A frame under the curve is followed exactly.
//! 3. **Backlash** `b`: the gear (nut, worm wheel) output `g` is dragged by the shaft through a
//!    dead zone of width `b` that flips with the direction (eq. P2):
//!    `g <- clamp(g, s - b/2, s + b/2)`. On a slow sine of amplitude `A > b/2` the output's
//!    amplitude is `A - b/2` and the loop of output against shaft is `b` wide.
//! 4. **Compliance** (optional): the plate `x` is a second-order mode driven by `g` (eq. P3),
//!    `x'' + 2 zeta w x' + w^2 x = w^2 (g - d sgn(x'))`, `w = 2 pi f_n`,
//!    integrated exactly for an input linear over each internal step ([`PLANT_STEP_NS`],
//!    first-order hold: the homogeneous part by the closed-form matrix exponential, eq. P4), so it
//!    is stable for any `f_n` and `zeta`.
//! 5. **Friction dead band** `d`: Coulomb friction expressed as the spring deflection that breaks
//!    it free. The plate sticks while `|g - x| <= d` and slides against a constant friction
//!    `w^2 d` otherwise (`d sgn(x')` in eq. P3). A rigid axis (no mode) holds the plate while
//!    `|g - x| <= d` and drags it at `g -/+ d` beyond: moves smaller than `d` from rest do not move
//!    the plate, and quasi-statically a reversal loses `2 d`.
//!
//! The plant advances on a fixed grid of [`PLANT_STEP_NS`] in absolute time, so how often the
//! controller polls does not change the result; reading the plate between grid points evaluates
//! the same step to that instant without committing it. No allocation anywhere.

use crate::axis::Axis;

/// The plant's internal step, ns (0.25 ms: 20 steps per period of the fastest allowed mode,
/// [`MAX_NATURAL_HZ`]).
pub const PLANT_STEP_NS: u64 = 250_000;

/// The highest natural frequency a compliance mode may have, Hz.
pub const MAX_NATURAL_HZ: f64 = 200.0;

/// The damping ratio a mode gets when only its natural frequency is given.
pub const DEFAULT_DAMPING_RATIO: f64 = 0.1;

/// A second-order compliance mode (eq. P3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mode {
    /// Natural frequency `f_n`, Hz (0 < f_n <= [`MAX_NATURAL_HZ`]).
    pub natural_hz: f64,
    /// Damping ratio `zeta` (> 0).
    pub damping_ratio: f64,
}

/// The motor's pull-out curve (eq. P1), in the axis's SI units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PullOut {
    /// `v_po`, the step rate at which no torque is left, m/s or rad/s (infinite: none).
    pub speed_m_or_rad_per_s: f64,
    /// `a_po`, the acceleration the motor gives the load at standstill, m/s^2 or rad/s^2
    /// (infinite: only the rate limits).
    pub accel_m_or_rad_per_s2: f64,
}

/// What one axis's drive train does, in the axis's SI units (m or rad). The default is the
/// ideal plant: the plate is where the counter says.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PlantParams {
    /// Backlash `b` (eq. P2), m or rad (>= 0).
    pub backlash_m_or_rad: f64,
    /// Friction dead band `d`, m or rad (>= 0).
    pub deadband_m_or_rad: f64,
    /// The compliance mode (None: rigid).
    pub mode: Option<Mode>,
    /// The pull-out curve (None: the motor never slips).
    pub pullout: Option<PullOut>,
}

impl PlantParams {
    /// True for the ideal plant (no effect at all).
    pub fn is_ideal(&self) -> bool {
        self.backlash_m_or_rad == 0.0
            && self.deadband_m_or_rad == 0.0
            && self.mode.is_none()
            && self.pullout.is_none()
    }
}

/// The closed-form transition of the mode over one interval (eq. P4): with
/// `A = [[0, 1], [-w^2, -2 zeta w]]`, `sigma = -zeta w` and `(A - sigma I)^2 = (zeta^2 - 1) w^2 I`,
/// `exp(A t) = e^(sigma t) (c(t) I + g(t) (A - sigma I))` with `c = cos(r t)`, `g = sin(r t) / r`
/// (underdamped, `r = w sqrt(1 - zeta^2)`), `cosh`/`sinh` (overdamped) or `1`, `t` (critical).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Transition {
    m: [[f64; 2]; 2],
}

impl Transition {
    fn new(w: f64, zeta: f64, t_s: f64) -> Self {
        let sigma = -zeta * w;
        let s = (zeta * zeta - 1.0) * w * w;
        let (c, g) = if s < 0.0 {
            let r = (-s).sqrt();
            ((r * t_s).cos(), (r * t_s).sin() / r)
        } else if s > 0.0 {
            let r = s.sqrt();
            ((r * t_s).cosh(), (r * t_s).sinh() / r)
        } else {
            (1.0, t_s)
        };
        let e = (sigma * t_s).exp();
        // A - sigma I = [[zeta w, 1], [-w^2, -zeta w]].
        Self {
            m: [
                [e * (c + g * zeta * w), e * g],
                [-e * g * w * w, e * (c - g * zeta * w)],
            ],
        }
    }

    fn apply(&self, z: [f64; 2]) -> [f64; 2] {
        [
            self.m[0][0] * z[0] + self.m[0][1] * z[1],
            self.m[1][0] * z[0] + self.m[1][1] * z[1],
        ]
    }
}

/// A mode in microsteps with its grid transition.
#[derive(Debug, Clone, Copy, PartialEq)]
struct ModeStep {
    w: f64,
    zeta: f64,
    grid: Transition,
}

/// One axis's plant in microsteps (built from [`PlantParams`] and the axis's scale).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantAxis {
    backlash_usteps: f64,
    deadband_usteps: f64,
    mode: Option<ModeStep>,
    /// `v_po`, microsteps/s.
    pullout_rate_usteps_per_s: f64,
    /// `a_po`, microsteps/s^2.
    pullout_accel_usteps_per_s2: f64,
}

impl PlantAxis {
    /// `params` on `axis` (its microsteps per unit), None for the ideal plant.
    pub fn new(params: &PlantParams, axis: &Axis) -> Option<Self> {
        Self::with_scale(params, axis.usteps_per_unit())
    }

    /// `params` at `usteps_per_unit` microsteps per m or rad, None for the ideal plant.
    pub fn with_scale(params: &PlantParams, usteps_per_unit: f64) -> Option<Self> {
        if params.is_ideal() {
            return None;
        }
        let k = usteps_per_unit;
        let mode = params.mode.map(|m| {
            let w = 2.0 * std::f64::consts::PI * m.natural_hz;
            ModeStep {
                w,
                zeta: m.damping_ratio,
                grid: Transition::new(w, m.damping_ratio, PLANT_STEP_NS as f64 * 1e-9),
            }
        });
        let (rate, accel) = params.pullout.map_or((f64::INFINITY, f64::INFINITY), |p| {
            (p.speed_m_or_rad_per_s * k, p.accel_m_or_rad_per_s2 * k)
        });
        Some(Self {
            backlash_usteps: params.backlash_m_or_rad * k,
            deadband_usteps: params.deadband_m_or_rad * k,
            mode,
            pullout_rate_usteps_per_s: rate,
            pullout_accel_usteps_per_s2: accel,
        })
    }

    /// Whether a frame commanding `rate` (microsteps/s, signed) after `previous` (the last
    /// frame's) `dt_s` ago lies outside the pull-out curve (eq. P1): the motor slips.
    pub fn slips(&self, rate: f64, previous: f64, dt_s: f64) -> bool {
        let v = rate.abs();
        let v_po = self.pullout_rate_usteps_per_s;
        if v >= v_po {
            return true;
        }
        let change = (rate - previous).abs();
        if change == 0.0 {
            return false;
        }
        let a_max = self.pullout_accel_usteps_per_s2 * (1.0 - v / v_po);
        // A change in no time needs an infinite acceleration (dt 0 gives +inf).
        change / dt_s.max(0.0) > a_max
    }
}

/// The plant's state at a grid point, microsteps (physical coordinates).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantState {
    /// Gear output after the backlash (eq. P2).
    pub gear: f64,
    /// Plate position.
    pub plate: f64,
    /// Plate velocity, microsteps/s (0 on a rigid axis).
    pub velocity: f64,
    /// Held by friction.
    pub stuck: bool,
}

impl PlantState {
    /// At rest at `position`, centred in the backlash.
    pub fn at_rest(position: f64) -> Self {
        Self {
            gear: position,
            plate: position,
            velocity: 0.0,
            stuck: true,
        }
    }
}

impl PlantAxis {
    /// The gear output (eq. P2) when the shaft is at `shaft`, starting from `gear`.
    fn gear(&self, gear: f64, shaft: f64) -> f64 {
        let h = 0.5 * self.backlash_usteps;
        gear.clamp(shaft - h, shaft + h)
    }

    /// The state `dt_s` after `state`, with the shaft moving linearly to `shaft_end` (the
    /// gear's input; first-order hold), the mode's transition computed for `dt_s`.
    pub fn step(&self, state: &PlantState, shaft_end: f64, dt_s: f64) -> PlantState {
        self.step_with(state, shaft_end, dt_s, None)
    }

    /// One grid step ([`PLANT_STEP_NS`]).
    pub fn grid_step(&self, state: &PlantState, shaft_end: f64) -> PlantState {
        let t = self.mode.map(|m| m.grid);
        self.step_with(state, shaft_end, PLANT_STEP_NS as f64 * 1e-9, t)
    }

    fn step_with(
        &self,
        state: &PlantState,
        shaft_end: f64,
        dt_s: f64,
        transition: Option<Transition>,
    ) -> PlantState {
        let u0 = state.gear;
        let u1 = self.gear(state.gear, shaft_end);
        let d = self.deadband_usteps;
        let Some(mode) = self.mode else {
            // Rigid: the plate is held within the dead band, dragged beyond it.
            let plate = state.plate.clamp(u1 - d, u1 + d);
            return PlantState {
                gear: u1,
                plate,
                velocity: 0.0,
                stuck: plate == state.plate,
            };
        };
        if state.stuck && (u1 - state.plate).abs() <= d {
            return PlantState {
                gear: u1,
                stuck: true,
                velocity: 0.0,
                ..*state
            };
        }
        // Sliding: friction is a constant shift of the input against the motion.
        let dir = if state.stuck || state.velocity == 0.0 {
            (u1 - state.plate).signum()
        } else {
            state.velocity.signum()
        };
        let shift = d * dir;
        let tr = transition.unwrap_or_else(|| Transition::new(mode.w, mode.zeta, dt_s));
        let (x1, v1) = forced(
            &tr,
            mode,
            state.plate,
            state.velocity,
            u0 - shift,
            u1 - shift,
            dt_s,
        );
        if d > 0.0 && v1 * dir <= 0.0 && (u1 - x1).abs() <= d {
            // The plate stopped within the step and friction holds it.
            return PlantState {
                gear: u1,
                plate: x1,
                velocity: 0.0,
                stuck: true,
            };
        }
        PlantState {
            gear: u1,
            plate: x1,
            velocity: v1,
            stuck: false,
        }
    }
}

/// Exact solution of `x'' + 2 zeta w x' + w^2 x = w^2 u(t)` over `dt_s` for `u` linear from
/// `u0` to `u1`: with `y = x - u`, `y'' + 2 zeta w y' + w^2 y = -2 zeta w u'`, whose particular
/// solution is the constant `-2 zeta u' / w`; the rest is homogeneous (eq. P4).
fn forced(
    tr: &Transition,
    mode: ModeStep,
    x0: f64,
    v0: f64,
    u0: f64,
    u1: f64,
    dt_s: f64,
) -> (f64, f64) {
    let slope = if dt_s > 0.0 { (u1 - u0) / dt_s } else { 0.0 };
    let yp = -2.0 * mode.zeta * slope / mode.w;
    let z = tr.apply([x0 - u0 - yp, v0 - slope]);
    (z[0] + yp + u1, z[1] + slope)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn axis(p: PlantParams) -> PlantAxis {
        PlantAxis::with_scale(&p, 1.0).expect("not ideal")
    }

    fn mode(f: f64, zeta: f64) -> PlantParams {
        PlantParams {
            mode: Some(Mode {
                natural_hz: f,
                damping_ratio: zeta,
            }),
            ..PlantParams::default()
        }
    }

    /// The step response of a mode from rest: 100 microsteps at t = 0, on the grid.
    fn step_response(f: f64, zeta: f64, steps: usize) -> Vec<f64> {
        let p = axis(mode(f, zeta));
        let mut s = PlantState::at_rest(0.0);
        s.stuck = false;
        // The shaft jumps to 100 at once: the gear's input is 100 from the first step on, so
        // the step's hold is a ramp over the first grid step; start the mode from gear = 100.
        s.gear = 100.0;
        (0..steps)
            .map(|_| {
                s = p.grid_step(&s, 100.0);
                s.plate
            })
            .collect()
    }

    // Eq. P4 against the textbook step response of an underdamped mode: overshoot
    // exp(-pi zeta / sqrt(1 - zeta^2)) at the first peak, at t = pi / w_d.
    #[test]
    fn step_response_matches_the_closed_form() {
        for (f, zeta) in [(5.0, 0.05), (20.0, 0.2), (2.0, 0.5), (100.0, 0.1)] {
            let x = step_response(f, zeta, 40_000);
            let w = 2.0 * std::f64::consts::PI * f;
            let wd = w * (1.0 - zeta * zeta).sqrt();
            for (i, xi) in x.iter().enumerate().step_by(97) {
                let t = (i + 1) as f64 * PLANT_STEP_NS as f64 * 1e-9;
                let want = 100.0
                    * (1.0
                        - (-zeta * w * t).exp()
                            * ((wd * t).cos() + zeta * w / wd * (wd * t).sin()));
                assert!(
                    (xi - want).abs() < 1e-9,
                    "f {f} zeta {zeta} t {t}: {xi} vs {want}"
                );
            }
            let (peak_i, peak) = x
                .iter()
                .enumerate()
                .fold((0, f64::MIN), |a, (i, &v)| if v > a.1 { (i, v) } else { a });
            let overshoot = peak / 100.0 - 1.0;
            let want = (-std::f64::consts::PI * zeta / (1.0 - zeta * zeta).sqrt()).exp();
            // The peak is sampled on the grid, within half a step of the true one.
            assert!(
                (overshoot - want).abs() < 1e-2 * want,
                "{overshoot} vs {want}"
            );
            let t_peak = (peak_i + 1) as f64 * PLANT_STEP_NS as f64 * 1e-9;
            let period_half = std::f64::consts::PI / wd;
            assert!(
                (t_peak - period_half).abs() <= PLANT_STEP_NS as f64 * 1e-9,
                "{t_peak}"
            );
        }
    }

    // Critically and over-damped modes: no overshoot, and the closed form
    // 1 - (1 + w t) e^(-w t) at zeta = 1.
    #[test]
    fn critical_and_overdamped_modes_do_not_overshoot() {
        let x = step_response(10.0, 1.0, 4000);
        let w = 2.0 * std::f64::consts::PI * 10.0;
        for (i, xi) in x.iter().enumerate() {
            let t = (i + 1) as f64 * PLANT_STEP_NS as f64 * 1e-9;
            let want = 100.0 * (1.0 - (1.0 + w * t) * (-w * t).exp());
            assert!((xi - want).abs() < 1e-9, "{xi} vs {want}");
        }
        assert!(step_response(10.0, 3.0, 8000).iter().all(|&v| v <= 100.0));
    }

    // The grid transition and an interval split in two give the same state (the matrix
    // exponential's semigroup property), so reading the plate between grid points is
    // consistent with the grid.
    #[test]
    fn split_steps_agree_with_one_step() {
        let p = axis(mode(30.0, 0.07));
        let mut s = PlantState::at_rest(0.0);
        s.stuck = false;
        s.velocity = 500.0;
        let whole = p.grid_step(&s, 40.0);
        let dt = PLANT_STEP_NS as f64 * 1e-9;
        let half = p.step(&s, 12.0, 0.3 * dt);
        let rest = p.step(&half, 40.0, 0.7 * dt);
        assert!(
            (whole.plate - rest.plate).abs() < 1e-9,
            "{whole:?} {rest:?}"
        );
        assert!((whole.velocity - rest.velocity).abs() < 1e-6);
    }

    // Eq. P2 on a slow sine: amplitude A - b/2, loop width b.
    #[test]
    fn backlash_on_a_sine() {
        let b = 40.0;
        let p = axis(PlantParams {
            backlash_m_or_rad: b,
            ..PlantParams::default()
        });
        let a = 1000.0;
        let mut s = PlantState::at_rest(0.0);
        let (mut lo, mut hi) = (f64::MAX, f64::MIN);
        let (mut up, mut down) = (None, None);
        for i in 0..40_000 {
            let phase = i as f64 / 10_000.0 * std::f64::consts::TAU;
            let shaft = a * phase.sin();
            s = p.grid_step(&s, shaft);
            if i > 10_000 {
                lo = lo.min(s.plate);
                hi = hi.max(s.plate);
                // Crossing shaft = 0 upward and downward: the plate lags by b/2 each way.
                if (i % 10_000) == 0 {
                    up = Some(shaft - s.plate);
                }
                if (i % 10_000) == 5_000 {
                    down = Some(shaft - s.plate);
                }
            }
        }
        assert!(((hi - lo) / 2.0 - (a - b / 2.0)).abs() < 1e-6, "{lo} {hi}");
        let width = up.expect("up") - down.expect("down");
        assert!((width - b).abs() < 1e-6, "{width}");
    }

    // The dead band holds the plate against moves smaller than it, rigid or compliant.
    #[test]
    fn deadband_holds_small_moves() {
        for m in [None, Some((20.0, 0.3))] {
            let mut params = PlantParams {
                deadband_m_or_rad: 10.0,
                ..PlantParams::default()
            };
            params.mode = m.map(|(f, z)| Mode {
                natural_hz: f,
                damping_ratio: z,
            });
            let p = axis(params);
            let mut s = PlantState::at_rest(0.0);
            for i in 0..4000 {
                let shaft = 9.5 * (i as f64 / 400.0).sin();
                s = p.grid_step(&s, shaft);
                assert_eq!(s.plate, 0.0, "{m:?} at {i}");
            }
            for _ in 0..8000 {
                s = p.grid_step(&s, 50.0);
            }
            // Dragged to within the dead band of the input, and held there: a rigid axis at
            // 50 - d, a compliant one where its overshoot stopped.
            assert!(
                (s.plate - 50.0).abs() <= 10.0 + 1e-9 && s.plate >= 40.0 - 1e-9,
                "{s:?}"
            );
            assert!(s.stuck, "{s:?}");
        }
    }

    #[test]
    fn pullout_curve() {
        let p = axis(PlantParams {
            pullout: Some(PullOut {
                speed_m_or_rad_per_s: 1000.0,
                accel_m_or_rad_per_s2: 10_000.0,
            }),
            ..PlantParams::default()
        });
        assert!(p.slips(1000.0, 1000.0, 0.02));
        assert!(!p.slips(999.0, 999.0, 0.02));
        // At 500 microsteps/s the curve allows 5000 microsteps/s^2: 100/s in 20 ms.
        assert!(!p.slips(500.0, 400.0, 0.02));
        assert!(p.slips(500.0, 399.0, 0.02));
        assert!(p.slips(-10.0, 0.0, 0.0));
        assert!(!p.slips(0.0, 0.0, 0.0));
    }
}
