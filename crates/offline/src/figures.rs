//! `platformd figures`: the paper's figures 2 and 4-9 reproduced from the model, each as a PNG
//! and a CSV of the data behind it with the same stem, and `figures.md` with the parameters and
//! one line on what each shows.
//!
//! Every figure starts from the built-in base profile ([`super::sweep::base_profile`], the
//! paper's worked example: band 0.05-0.40 rad/s in bins of 0.01, head seas, `paper` encounter,
//! the default DOF responses). The spectra (Figs. 2, 4) are the model's own values: a plan of
//! the same model on a fine grid of [`SPECTRUM_BINS`] bins over [`SPECTRUM_RANGE_RAD_S`]
//! (`Components::s_encounter` for S_B, `DofComponents::s_c` for the sway response). The time
//! series (Fig. 5) are the planned components of the grade's profile synthesised by
//! `wave::synthesize`. The amplitude curves (Figs. 6-9) are rows of the sweep
//! ([`super::sweep::sweep`]): average amplitude as defined in [`super::amplitude`], with the
//! Rayleigh value and the significant amplitude beside it.

use crate::FiguresOptions;
use crate::GradeTable;
use crate::amplitude::MODEL_REALISATIONS;
use crate::plot::{Chart, LegendAt, Line, render};
use crate::sweep::{SweepRow, base_profile, grade_profile, sweep_on};
use crate::{OfflineError, Result};
use plan::profile::Profile;
use std::fmt::Write as _;
use std::path::Path;
use wave::{Band, Components, Dof, ModelConfig, Spectrum};

/// Frequency range of the spectrum figures, rad/s.
pub const SPECTRUM_RANGE_RAD_S: (f64, f64) = (0.02, 1.2);

/// Bins of the spectrum figures' grid (midpoints, width (hi - lo) / bins).
pub const SPECTRUM_BINS: usize = 590;

/// Ship speed of Fig. 2, m/s (as the paper prints it).
pub const FIG2_SHIP_SPEED_MPS: f64 = 30.0;

/// Wind speeds of Fig. 2, m/s.
pub const FIG2_WIND_SPEEDS_MPS: [f64; 4] = [15.0, 20.0, 25.0, 30.0];

/// Wind speeds of Fig. 4 as the paper prints them, m/s (grades 7-10).
pub const FIG4_WIND_SPEEDS_MPS: [f64; 4] = [15.5, 19.0, 22.5, 26.5];

/// Ship speed grade of Fig. 4 (10 km/h).
pub const FIG4_SPEED_GRADE: i64 = 2;

/// Wind and ship speed grades of Fig. 5.
pub const FIG5_GRADES: (i64, i64) = (5, 4);

/// Length and sample rate of the Fig. 5 series, s and Hz.
pub const FIG5_DURATION_S: f64 = 600.0;

/// Sample rate of the Fig. 5 series, Hz.
pub const FIG5_RATE_HZ: f64 = 4.0;

/// Ship speed grade of Figs. 6-7 (30 km/h) and wind grade of Figs. 8-9 (5.5-7.9 m/s).
pub const FIG67_SPEED_GRADE: i64 = 4;

/// Wind grade of Figs. 8-9.
pub const FIG89_WIND_GRADE: i64 = 4;

/// One column of a figure's data.
#[derive(Debug, Clone)]
pub struct Column {
    /// CSV column name, with its unit.
    pub name: String,
    /// Legend text (empty: in the CSV only, not drawn).
    pub label: String,
    /// Values, one per x.
    pub values: Vec<f64>,
    /// Drawn dashed (a reference curve).
    pub dashed: bool,
}

/// One figure: its data, how to draw it, and what it shows.
#[derive(Debug, Clone)]
pub struct Figure {
    /// File stem (`fig2`).
    pub stem: &'static str,
    /// Caption on the PNG.
    pub title: String,
    /// x-axis description with unit.
    pub x_label: String,
    /// CSV name of the x column, with its unit.
    pub x_name: String,
    /// y-axis description with unit.
    pub y_label: String,
    /// The x values.
    pub x: Vec<f64>,
    /// The y columns.
    pub columns: Vec<Column>,
    /// Mark each point (few points, such as grades).
    pub markers: bool,
    /// Factor from the columns' unit to the drawn y axis' (1000 draws metres in mm); the CSV
    /// keeps the columns' unit.
    pub y_scale: f64,
    /// Parameters, for figures.md.
    pub params: String,
    /// One line on what it shows, for figures.md.
    pub shows: String,
}

impl Figure {
    /// The figure's data as CSV: the x column, then each y column.
    pub fn csv(&self) -> String {
        let mut s = self.x_name.clone();
        for c in &self.columns {
            s.push(',');
            s.push_str(&c.name);
        }
        s.push('\n');
        for (i, x) in self.x.iter().enumerate() {
            let _ = write!(s, "{x}");
            for c in &self.columns {
                let _ = write!(s, ",{:e}", c.values[i]);
            }
            s.push('\n');
        }
        s
    }

    fn chart(&self) -> Chart {
        let mut lines = Vec::new();
        for (i, c) in self
            .columns
            .iter()
            .filter(|c| !c.label.is_empty())
            .enumerate()
        {
            let pts = self
                .x
                .iter()
                .copied()
                .zip(c.values.iter().map(|v| v * self.y_scale))
                .collect();
            let mut l = Line::new(c.label.clone(), pts, i);
            if c.dashed {
                l = l.dashed();
            }
            if self.markers && !c.dashed {
                l = l.with_markers();
            }
            lines.push(l);
        }
        Chart {
            title: self.title.clone(),
            x_label: self.x_label.clone(),
            y_label: self.y_label.clone(),
            lines,
            legend: LegendAt::Auto,
            ..Chart::default()
        }
    }

    /// Writes `DIR/stem.png` and `DIR/stem.csv`.
    pub fn write(&self, dir: &Path) -> Result<()> {
        let csv = dir.join(format!("{}.csv", self.stem));
        std::fs::write(&csv, self.csv()).map_err(OfflineError::write(&csv))?;
        render(
            &dir.join(format!("{}.png", self.stem)),
            1200,
            720,
            &[self.chart()],
        )
    }
}

/// The model on the fine spectrum grid: `base` with wind speed `u` and ship speed `v`.
fn spectrum_plan(base: &ModelConfig, u: f64, v: f64) -> Result<Components> {
    let (lo, hi) = SPECTRUM_RANGE_RAD_S;
    let config = ModelConfig {
        spectrum: Spectrum::Paper { wind_speed_mps: u },
        band: Band {
            omega_min_rad_s: lo,
            omega_max_rad_s: hi,
            d_omega_rad_s: (hi - lo) / SPECTRUM_BINS as f64,
            jitter: false,
        },
        ship_speed_mps: v,
        ..*base
    };
    Components::plan(&config).map_err(|error| OfflineError::Model {
        what: "planning the spectrum grid".into(),
        error,
    })
}

fn band_text(p: &Profile) -> String {
    let b = p.model.band;
    format!(
        "band {:.2}-{:.2} rad/s in bins of {} rad/s, heading {} deg, encounter {}",
        b.omega_min_rad_s,
        b.omega_max_rad_s,
        b.d_omega_rad_s,
        p.model.heading_rad.to_degrees(),
        plan::run_plan::encounter_name(p.model.encounter)
    )
}

fn response_text(p: &Profile, dof: Dof) -> String {
    let m = p.model.dofs[dof.index()];
    format!(
        "{}: T = {} s, mu = {}, chi = {}, excitation {}",
        dof.name(),
        m.response.natural_period_s,
        m.response.damping,
        m.response.correction,
        plan::run_plan::excitation_name(m.excitation)
    )
}

/// Numbers as a plain list: `15, 20, 25, 30`.
fn list(v: &[f64]) -> String {
    v.iter().map(f64::to_string).collect::<Vec<_>>().join(", ")
}

/// Frequency below which Fig. 2's text states the share of the energy, rad/s (the top of the
/// paper's band).
pub const FIG2_SHARE_BELOW_RAD_S: f64 = 0.4;

/// The share of `values` (a density on the uniform grid `x`) that lies below `w`: the grid's
/// bin width cancels.
pub fn share_below(x: &[f64], values: &[f64], w: f64) -> f64 {
    let total: f64 = values.iter().sum();
    let below: f64 = x
        .iter()
        .zip(values)
        .filter(|(xi, _)| **xi < w)
        .map(|(_, v)| v)
        .sum();
    if total > 0.0 { below / total } else { f64::NAN }
}

/// Fig. 2: S_B(w) at V = 30 m/s, beta = 0, for [`FIG2_WIND_SPEEDS_MPS`].
pub fn fig2(base: &Profile) -> Result<Figure> {
    let mut x: Vec<f64> = Vec::new();
    let mut columns: Vec<Column> = Vec::new();
    for u in FIG2_WIND_SPEEDS_MPS {
        let c = spectrum_plan(&base.model, u, FIG2_SHIP_SPEED_MPS)?;
        x = c.omega_rad_s.clone();
        columns.push(Column {
            name: format!("s_b_encounter_u{u}_m2s"),
            label: format!("U = {u} m/s"),
            values: c.s_encounter,
            dashed: false,
        });
    }
    let shares: Vec<(f64, f64)> = FIG2_WIND_SPEEDS_MPS
        .iter()
        .zip(&columns)
        .map(|(u, c)| (*u, share_below(&x, &c.values, FIG2_SHARE_BELOW_RAD_S)))
        .collect();
    let share_text = shares
        .iter()
        .map(|(u, f)| format!("{:.0} % at U = {u} m/s", 100.0 * f))
        .collect::<Vec<_>>()
        .join(", ");
    let most = shares
        .iter()
        .find(|(_, f)| *f > 0.5)
        .map_or("at none of these winds".to_owned(), |(u, _)| {
            format!("from U = {u} m/s up")
        });
    let (lo, hi) = SPECTRUM_RANGE_RAD_S;
    Ok(Figure {
        stem: "fig2",
        title: format!(
            "Fig. 2  Wave spectrum met by a ship at V = {FIG2_SHIP_SPEED_MPS} m/s, head seas (eqs. 12-13)"
        ),
        x_label: "wave frequency ω (rad/s)".into(),
        x_name: "omega_rad_s".into(),
        y_label: "spectral density S_B(ω) (m²·s)".into(),
        x,
        columns,
        markers: false,
        params: format!(
            "S_B = S_b / (1 + 2 w V cos(beta) / g), eq. 12 spectrum, V = {FIG2_SHIP_SPEED_MPS} m/s, beta = 0, U = {} m/s, {SPECTRUM_BINS} points over {lo}-{hi} rad/s",
            list(&FIG2_WIND_SPEEDS_MPS)
        ),
        shows: format!(
            "how the wave energy met by a fast ship grows and moves to lower frequency as the wind rises. Of the energy on this grid ({lo}-{hi} rad/s), the share below {FIG2_SHARE_BELOW_RAD_S} rad/s is {share_text}: most of it lies below {FIG2_SHARE_BELOW_RAD_S} rad/s {most}."
        ),
        y_scale: 1.0,
    })
}

/// Figs. 4a and 4b: wave spectrum S_B and sway response spectrum S_C = |H|^2 S_B at ship
/// speed grade 2 for [`FIG4_WIND_SPEEDS_MPS`].
pub fn fig4(base: &Profile) -> Result<(Figure, Figure)> {
    let v = wave::grades::ship_speed_of_grade_mps(FIG4_SPEED_GRADE)?;
    let mut x = Vec::new();
    let (mut wave_cols, mut sway_cols) = (Vec::new(), Vec::new());
    for u in FIG4_WIND_SPEEDS_MPS {
        let c = spectrum_plan(&base.model, u, v)?;
        x = c.omega_rad_s.clone();
        wave_cols.push(Column {
            name: format!("s_b_encounter_u{u}_m2s"),
            label: format!("U = {u} m/s"),
            values: c.s_encounter.clone(),
            dashed: false,
        });
        sway_cols.push(Column {
            name: format!("s_c_sway_u{u}_m2s"),
            label: format!("U = {u} m/s"),
            values: c.dofs[Dof::Sway.index()].s_c.clone(),
            dashed: false,
        });
    }
    let kmh = v * 3.6;
    let (lo, hi) = SPECTRUM_RANGE_RAD_S;
    let a = Figure {
        stem: "fig4a",
        title: format!("Fig. 4a  Wave spectrum at ship speed {kmh:.0} km/h (grade {FIG4_SPEED_GRADE}), head seas"),
        x_label: "wave frequency ω (rad/s)".into(),
        x_name: "omega_rad_s".into(),
        y_label: "spectral density S_B(ω) (m²·s)".into(),
        x: x.clone(),
        columns: wave_cols,
        markers: false,
        y_scale: 1.0,
        params: format!(
            "eqs. 12-13, V = {kmh:.0} km/h ({v:.4} m/s), beta = 0, U = {} m/s (wind grades 7-10), {SPECTRUM_BINS} points over {lo}-{hi} rad/s",
            list(&FIG4_WIND_SPEEDS_MPS)
        ),
        shows: "the wave spectrum for four strong winds: its peak 2.77 / U rad/s moves down and its area (U^4) grows with the wind.".into(),
    };
    let b = Figure {
        stem: "fig4b",
        title: format!("Fig. 4b  Ship sway (y) response spectrum at {kmh:.0} km/h, head seas (eq. 16)"),
        x_label: "wave frequency ω (rad/s)".into(),
        x_name: "omega_rad_s".into(),
        y_label: "sway spectral density S_C(ω) (m²·s)".into(),
        x,
        columns: sway_cols,
        markers: false,
        y_scale: 1.0,
        params: format!(
            "S_C = |H(w)|^2 S_X (eqs. 10, 16) with {}; V = {kmh:.0} km/h, U = {} m/s",
            response_text(base, Dof::Sway),
            list(&FIG4_WIND_SPEEDS_MPS)
        ),
        shows: "the sway spectrum: the wave spectrum shaped by the sway transfer function (gain 2 chi at low frequency, resonance near 2 pi / T).".into(),
    };
    Ok((a, b))
}

/// Figs. 5a and 5b: the wave X(t) and the sway Y(t) at wind grade 5, ship speed grade 4.
pub fn fig5(base: &Profile) -> Result<(Figure, Figure)> {
    let (wg, sg) = FIG5_GRADES;
    let p = grade_profile(base, wg, sg)?;
    let c = Components::plan(&p.model).map_err(|error| OfflineError::Model {
        what: "planning Fig. 5".into(),
        error,
    })?;
    let samples = (FIG5_DURATION_S * FIG5_RATE_HZ).round() as usize + 1;
    let s = wave::synthesize(&c, 0.0, FIG5_RATE_HZ, samples);
    let t: Vec<f64> = (0..samples).map(|n| n as f64 / FIG5_RATE_HZ).collect();
    let u = p.wind_speed_mps.unwrap_or(f64::NAN);
    let kmh = p.model.ship_speed_mps * 3.6;
    let params = format!(
        "wind grade {wg} (U = {u} m/s), ship speed grade {sg} ({kmh:.0} km/h), seed {}, {}, {} bins; {samples} samples at {FIG5_RATE_HZ} Hz",
        p.model.seed,
        band_text(&p),
        c.len()
    );
    let a = Figure {
        stem: "fig5a",
        title: format!(
            "Fig. 5a  Wave elevation X(t), wind grade {wg} (U = {u} m/s), ship {kmh:.0} km/h"
        ),
        x_label: "time t (s)".into(),
        x_name: "t_s".into(),
        y_label: "wave elevation X (m)".into(),
        x: t.clone(),
        columns: vec![Column {
            name: "wave_m".into(),
            label: "X(t), eq. 15".into(),
            values: s.series[0].clone(),
            dashed: false,
        }],
        markers: false,
        y_scale: 1.0,
        params: params.clone(),
        shows: "one realisation of the sampled wave (eq. 15) as the ship meets it.".into(),
    };
    let b = Figure {
        stem: "fig5b",
        title: format!("Fig. 5b  Ship sway Y(t), wind grade {wg}, ship {kmh:.0} km/h"),
        x_label: "time t (s)".into(),
        x_name: "t_s".into(),
        y_label: "sway displacement y (m)".into(),
        x: t,
        columns: vec![Column {
            name: "sway_m".into(),
            label: "Y(t), eq. 17".into(),
            values: s.series[1 + Dof::Sway.index()].clone(),
            dashed: false,
        }],
        markers: false,
        y_scale: 1.0,
        params: format!("{params}; {}", response_text(&p, Dof::Sway)),
        shows: "the ship's sway driven by the same wave train (eq. 17), smaller and phase-shifted by the transfer function.".into(),
    };
    Ok((a, b))
}

/// The amplitude columns of one series index (0 wave, 1 + DOF) over sweep rows: the average
/// amplitude, its standard error (CSV only), the Rayleigh value and 2 sigma.
fn amplitude_columns(rows: &[SweepRow], i: usize, what: &str) -> Result<Vec<Column>> {
    let mut mean = Vec::new();
    let mut se = Vec::new();
    let mut ray = Vec::new();
    let mut sig = Vec::new();
    for r in rows {
        let a = r
            .amplitudes
            .as_ref()
            .map_err(|e| OfflineError::Refused(format!("wind grade {}: {e}", r.wind_grade)))?;
        mean.push(a[i].mean);
        se.push(a[i].std_error);
        ray.push(a[i].rayleigh());
        sig.push(a[i].significant());
    }
    Ok(vec![
        Column {
            name: format!("{what}_avg_amp_m"),
            label: "average amplitude (zero up-crossing)".into(),
            values: mean,
            dashed: false,
        },
        Column {
            name: format!("{what}_avg_amp_se_m"),
            label: String::new(),
            values: se,
            dashed: false,
        },
        Column {
            name: format!("{what}_rayleigh_amp_m"),
            label: "Rayleigh value √(π/2)·σ".into(),
            values: ray,
            dashed: true,
        },
        Column {
            name: format!("{what}_significant_amp_m"),
            label: "significant amplitude 2σ".into(),
            values: sig,
            dashed: true,
        },
    ])
}

/// Amplitudes whose largest value is below this are drawn in mm (Figs. 6-9), m.
pub const MM_BELOW_M: f64 = 0.1;

/// Figs. 6-9 from the sweep rows: wave and sway average amplitude against wind speed (grades
/// 1-12, ship speed grade 4) and against ship speed (grades 1-5, wind grade 4), with the WMO
/// grades.
pub fn fig6_to_9(base: &Profile) -> Result<[Figure; 4]> {
    fig6_to_9_in(base, GradeTable::Wmo)
}

/// [`fig6_to_9`] with each grade's wind speed from `table`.
pub fn fig6_to_9_in(base: &Profile, table: GradeTable) -> Result<[Figure; 4]> {
    let (by_wind, by_speed) = fig6_to_9_sweeps(base, table)?;
    let kmh67 = wave::grades::ship_speed_of_grade_mps(FIG67_SPEED_GRADE)? * 3.6;
    let u89 = table.wind_speed_mps(FIG89_WIND_GRADE)?;
    let wind_label = format!(
        "wind speed U (m/s): grades 1-12 at the {} (grade 12: 35 m/s)",
        table.describe()
    );
    let wind_x: Vec<f64> = by_wind.iter().map(|r| r.wind_speed_mps).collect();
    let speed_x: Vec<f64> = by_speed
        .iter()
        .map(|r| (r.ship_speed_mps * 3.6 * 1e9).round() / 1e9)
        .collect();
    let common = format!(
        "{}; {MODEL_REALISATIONS} realisations (seeds {}..{}) of one repeat period each",
        band_text(base),
        base.model.seed,
        base.model.seed + MODEL_REALISATIONS as u64 - 1
    );
    let sway = Dof::Sway.index() + 1;
    Ok([
        amplitude_figure(
            "fig6",
            format!("Fig. 6  Average wave amplitude against wind speed, ship {kmh67:.0} km/h"),
            &wind_label,
            "wind_speed_mps",
            "average wave amplitude",
            &wind_x,
            amplitude_columns(&by_wind, 0, "wave")?,
            format!(
                "wind grades 1-12 ({}), ship speed grade {FIG67_SPEED_GRADE} ({kmh67:.0} km/h); {common}",
                table.describe()
            ),
            "how the wave the ship meets grows with the wind: steeply, because the band 0.05-0.40 rad/s holds little of the sea's energy until the spectral peak 2.77 / U rad/s comes near it (grade 7 and up); below grade 5 the band-limited sea is almost still. The average amplitude sits on the Rayleigh value; a little above it at low wind, where a few bins at the band's top carry the energy, a little below it in a gale, where the broader band has riding waves.",
        ),
        amplitude_figure(
            "fig7",
            format!("Fig. 7  Average sway amplitude against wind speed, ship {kmh67:.0} km/h"),
            &wind_label,
            "wind_speed_mps",
            "average sway amplitude",
            &wind_x,
            amplitude_columns(&by_wind, sway, "sway")?,
            format!("as Fig. 6; {}", response_text(base, Dof::Sway)),
            "the sway the wave drives, following the wave amplitude through the sway transfer function.",
        ),
        amplitude_figure(
            "fig8",
            format!(
                "Fig. 8  Average wave amplitude against ship speed, wind grade {FIG89_WIND_GRADE} (U = {u89} m/s)"
            ),
            "ship speed V (km/h), grades 1-5 (Table II)",
            "ship_speed_kmh",
            "average wave amplitude",
            &speed_x,
            amplitude_columns(&by_speed, 0, "wave")?,
            format!(
                "wind grade {FIG89_WIND_GRADE} (U = {u89} m/s), ship speed grades 1-5; {common}"
            ),
            "a faster ship meets a wave of smaller amplitude in the paper's encounter model (eq. 13 divides S_b by 1 + 2 w V / g).",
        ),
        amplitude_figure(
            "fig9",
            format!(
                "Fig. 9  Average sway amplitude against ship speed, wind grade {FIG89_WIND_GRADE} (U = {u89} m/s)"
            ),
            "ship speed V (km/h), grades 1-5 (Table II)",
            "ship_speed_kmh",
            "average sway amplitude",
            &speed_x,
            amplitude_columns(&by_speed, sway, "sway")?,
            format!("as Fig. 8; {}", response_text(base, Dof::Sway)),
            "the sway falls with ship speed as the wave it meets does.",
        ),
    ])
}

/// The sweep rows of Figs. 6-9 on the built-in platform: by wind grade (1-12, ship speed grade
/// [`FIG67_SPEED_GRADE`]), then by ship speed grade (1-5, wind grade [`FIG89_WIND_GRADE`]).
fn fig6_to_9_sweeps(base: &Profile, table: GradeTable) -> Result<(Vec<SweepRow>, Vec<SweepRow>)> {
    let platform = plan::platform::Platform::builtin();
    let by_wind = sweep_on(
        base,
        &platform,
        table,
        &(1..=12).collect::<Vec<_>>(),
        &[FIG67_SPEED_GRADE],
        false,
    )?;
    let by_speed = sweep_on(
        base,
        &platform,
        table,
        &[FIG89_WIND_GRADE],
        &(1..=5).collect::<Vec<_>>(),
        false,
    )?;
    Ok((by_wind, by_speed))
}

/// One of Figs. 6-9: amplitude columns against `x`, drawn in mm when they are small.
fn amplitude_figure(
    stem: &'static str,
    title: String,
    x_label: &str,
    x_name: &str,
    y_label: &str,
    x: &[f64],
    cols: Vec<Column>,
    params: String,
    shows: &str,
) -> Figure {
    // Small amplitudes read better in mm than in metres with many decimals.
    let top = cols
        .iter()
        .filter(|c| !c.label.is_empty())
        .flat_map(|c| c.values.iter().copied())
        .fold(0.0, f64::max);
    let (y_scale, unit) = if top < MM_BELOW_M {
        (1000.0, "mm")
    } else {
        (1.0, "m")
    };
    Figure {
        stem,
        title,
        x_label: x_label.into(),
        x_name: x_name.into(),
        y_label: format!("{y_label} ({unit})"),
        x: x.to_vec(),
        columns: cols,
        markers: true,
        y_scale,
        params,
        shows: shows.into(),
    }
}

/// All figures, in order: fig2, fig4a, fig4b, fig5a, fig5b, fig6, fig7, fig8, fig9, with the
/// WMO grades.
pub fn all_figures(base: &Profile) -> Result<Vec<Figure>> {
    all_figures_with(base, GradeTable::Wmo)
}

/// [`all_figures`] with each wind grade's speed in Figs. 6-9 from `table`.
pub fn all_figures_with(base: &Profile, table: GradeTable) -> Result<Vec<Figure>> {
    let mut v = vec![fig2(base)?];
    let (a, b) = fig4(base)?;
    v.extend([a, b]);
    let (a, b) = fig5(base)?;
    v.extend([a, b]);
    v.extend(fig6_to_9_in(base, table)?);
    Ok(v)
}

/// The text of figures.md for `figures` drawn from `base`.
pub fn figures_md(base: &Profile, figures: &[Figure]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# The paper's figures, from the model\n");
    let _ = writeln!(
        s,
        "Made by `platformd figures` ({} {}) from the base profile `{}` ({}). Each figure is a PNG and a CSV of the data behind it with the same stem. Units: m, rad/s, m²·s, s; wind in m/s, ship speed in km/h where a column says so.\n",
        env!("CARGO_PKG_NAME"),
        env!("CARGO_PKG_VERSION"),
        crate::sweep::BASE_PROFILE_PATH,
        band_text(base)
    );
    let _ = writeln!(
        s,
        "**Average amplitude** (Figs. 6-9): the mean of the half crest-to-trough heights between successive zero up-crossings of a long series, made of {MODEL_REALISATIONS} independent realisations of the sea state (seeds seed..seed+{}), each one repeat period of the motion long. Beside it: the Rayleigh value sqrt(pi/2) sigma and the significant amplitude 2 sigma, sigma = sqrt(sum c_k^2 / 2). The `*_avg_amp_se_m` column is the estimate's standard error, from the scatter between realisations.\n",
        MODEL_REALISATIONS - 1
    );
    for f in figures {
        let _ = writeln!(s, "## {}: {}\n", f.stem, f.title);
        let _ = writeln!(s, "- files: `{0}.png`, `{0}.csv`", f.stem);
        let _ = writeln!(s, "- parameters: {}", f.params);
        if let Some(c) = f.columns.iter().find(|c| c.name.ends_with("_avg_amp_se_m")) {
            let mean = &f.columns[0].values;
            let worst = c
                .values
                .iter()
                .zip(mean)
                .filter(|(_, m)| **m > 0.0)
                .map(|(e, m)| e / m)
                .fold(0.0, f64::max);
            let _ = writeln!(
                s,
                "- spread: standard error at most {:.2} % of the average amplitude",
                100.0 * worst
            );
        }
        let _ = writeln!(s, "- shows: {}\n", f.shows);
    }
    s
}

/// Runs `platformd figures --out DIR`.
pub fn run(args: &FiguresOptions) -> Result<()> {
    std::fs::create_dir_all(&args.out).map_err(OfflineError::write(&args.out))?;
    let base = base_profile()?;
    let figures = all_figures_with(&base, args.grades)?;
    for f in &figures {
        f.write(&args.out)?;
    }
    let md = args.out.join("figures.md");
    std::fs::write(&md, figures_md(&base, &figures)).map_err(OfflineError::write(&md))?;
    eprintln!(
        "wrote {} figures (PNG + CSV) and figures.md to {}",
        figures.len(),
        args.out.display()
    );
    Ok(())
}
