//! `platformd synth`: a CSV time series of the wave, the ship, the terminal, the platform's
//! 4 DOF and the axis targets, one row per sample from t = 0.

use crate::run_plan::RunPlan;
use anyhow::Context;
use std::io::Write;
use wave::ShipMotion;

/// The CSV header, in column order.
pub const HEADER: &str = "t_s,wave_m,surge_m,sway_m,heave_m,roll_rad,pitch_rad,yaw_rad,\
x_l_m,y_l_m,z_l_m,y_s_m,z_s_m,theta_y_rad,theta_z_rad,level_m,lift_m,swing_rad,rotary_rad";

/// Samples synthesised per block, to bound memory on long series.
const BLOCK: usize = 1 << 20;

/// Number of rows for `duration_s` at `rate_hz`: t = 0, 1/R, ... below the duration.
pub fn sample_count(duration_s: f64, rate_hz: f64) -> usize {
    (duration_s * rate_hz - 1e-9).ceil().max(0.0) as usize
}

/// Writes the CSV to `out`. Positions come from the FFT synthesis where the grid is uniform;
/// the kinematics columns map them sample by sample (positions only, so velocities are not
/// needed).
pub fn write_csv(
    plan: &RunPlan,
    duration_s: f64,
    rate_hz: f64,
    out: &mut dyn Write,
) -> anyhow::Result<()> {
    let n = sample_count(duration_s, rate_hz);
    writeln!(out, "{HEADER}")?;
    let mut first = 0;
    while first < n {
        let len = BLOCK.min(n - first);
        let t0 = first as f64 / rate_hz;
        let s = wave::synthesize(&plan.components, t0, rate_hz, len);
        for m in 0..len {
            let mut ship = ShipMotion::default();
            for i in 0..wave::DOF_COUNT {
                ship.position[i] = s.series[1 + i][m];
            }
            let tick = plan
                .kinematics
                .tick(&ship)
                .context("kinematics failed on a synthesised sample")?;
            let t = (first + m) as f64 / rate_hz;
            write!(out, "{t}")?;
            for v in s.series.iter().map(|x| x[m]) {
                write!(out, ",{v}")?;
            }
            let (l, p, g) = (tick.terminal, tick.platform, tick.targets);
            for v in [
                l.position[0],
                l.position[1],
                l.position[2],
                p.y_s.position,
                p.z_s.position,
                p.theta_y.position,
                p.theta_z.position,
                g.level.position,
                g.lift.position,
                g.swing.position,
                g.rotary.position,
            ] {
                write!(out, ",{v}")?;
            }
            writeln!(out)?;
        }
        first += len;
    }
    out.flush()?;
    Ok(())
}
