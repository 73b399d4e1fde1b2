//! `platformd sweep`: every combination of wind grade (Table I) and ship speed grade
//! (Table II) planned on a base profile: the wind and ship speed used, Hs, the average amplitude
//! of the wave and of each DOF, the scale factors and whether the platform can run it.
//!
//! Each combination is the base profile with `sea.wind_speed_mps` set to the grade's
//! representative speed ([`wave::grades::wind_speed_of_grade_mps`]) and the ship speed set to the
//! grade's ([`wave::grades::ship_speed_of_grade_mps`]); everything else (band, seed, responses,
//! mount, scale) is the base's. It is planned by [`RunPlan::new`], exactly as `platformd plan`
//! plans a profile file, so a refused plan is a row that says why. The average amplitudes are
//! [`model_average_amplitudes`] (see [`super::amplitude`]). Without `--profile` the base is
//! `configs/paper-example.toml`, compiled into the binary ([`base_profile`]).

use crate::amplitude::{AmplitudeEstimate, MODEL_REALISATIONS, model_average_amplitudes};
use crate::{GradeTable, SweepFormat, SweepOptions};
use plan::input::InputError;
use plan::platform::Platform;
use plan::profile::{GradedWind, Profile};
use plan::run_plan::RunPlan;
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use wave::{Dof, Spectrum};

/// Table I of the paper exactly as printed: (lower, upper) bound of grades 1-12, m/s (grade 12
/// reads "> 32.6", so its upper bound is infinite). Grades 6-8 differ from the WMO bounds
/// (design section 3).
pub const PAPER_TABLE_I_MPS: [(f64, f64); 12] = [
    (0.4, 1.5),
    (1.6, 2.3),
    (2.4, 4.4),
    (4.5, 7.9),
    (8.0, 10.7),
    (10.8, 12.8),
    (12.9, 17.1),
    (17.4, 20.7),
    (20.8, 24.4),
    (24.5, 28.4),
    (28.5, 32.6),
    (32.6, f64::INFINITY),
];

impl GradeTable {
    /// The representative wind speed of grade `g` (1 to 12), m/s: its range midpoint, and for
    /// the open-ended grade 12 the documented 35.0 m/s in either table.
    pub fn wind_speed_mps(self, g: i64) -> Result<f64, wave::ModelError> {
        let wmo = wave::grades::wind_grade(g)?;
        Ok(match self {
            GradeTable::Wmo => wmo.speed_mps,
            GradeTable::Paper => {
                let (lo, hi) = PAPER_TABLE_I_MPS[usize::from(wmo.grade) - 1];
                if hi.is_finite() {
                    (lo + hi) / 2.0
                } else {
                    wmo.speed_mps
                }
            }
        })
    }

    /// The table's name in labels: "the WMO Beaufort bounds" or "Table I as printed".
    pub fn describe(self) -> &'static str {
        match self {
            GradeTable::Wmo => "midpoints of the WMO Beaufort bounds",
            GradeTable::Paper => "midpoints of Table I as printed",
        }
    }
}

/// The built-in base profile's text: `configs/paper-example.toml` (the paper's worked example).
pub const BASE_PROFILE_TOML: &str = include_str!("../../../configs/paper-example.toml");

/// Name the built-in base profile is reported under.
pub const BASE_PROFILE_PATH: &str = "configs/paper-example.toml";

/// The built-in base profile, parsed.
pub fn base_profile() -> Result<Profile, InputError> {
    Profile::parse(Path::new(BASE_PROFILE_PATH), BASE_PROFILE_TOML)
}

/// The scale fit of one planned combination.
#[derive(Debug, Clone, PartialEq)]
pub struct FitSummary {
    /// Translation factor s (lab metres per sea metre).
    pub translation_factor: f64,
    /// Rotation factor k.
    pub rotation_factor: f64,
    /// The limit that set the translation factor (`"lift position"`), if one did.
    pub binding: Option<String>,
    /// The fit's own two-sentence account of the factors.
    pub decided_by: String,
    /// Set when the scaled motion stays below one microstep on every axis
    /// ([`RunPlan::below_resolution`]): the platform would not move.
    pub still: Option<String>,
}

/// One combination of the sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepRow {
    /// Wind grade, 1..=12.
    pub wind_grade: i64,
    /// Wind speed U used, m/s.
    pub wind_speed_mps: f64,
    /// Ship speed grade, 1..=5.
    pub speed_grade: i64,
    /// Ship speed V used, m/s.
    pub ship_speed_mps: f64,
    /// Significant wave height 4 sqrt(m0) of the full-band spectrum, m.
    pub hs_m: f64,
    /// Average amplitudes of the wave and the six DOFs (index 0 wave, 1 + DOF index), or why
    /// the model refused the sea state.
    pub amplitudes: Result<[AmplitudeEstimate; 7], String>,
    /// The scale fit, or why the plan was refused.
    pub fit: Result<FitSummary, String>,
}

impl SweepRow {
    /// True when the platform can run the combination.
    pub fn runs(&self) -> bool {
        self.fit.is_ok() && self.amplitudes.is_ok()
    }

    /// The `runs` column: `yes`, `no`, or `still` for a combination the platform accepts but
    /// whose motion stays below one microstep on every axis (it would not move).
    pub fn runs_text(&self) -> &'static str {
        match (&self.fit, self.runs()) {
            (Ok(f), true) if f.still.is_some() => "still",
            (_, true) => "yes",
            (_, false) => "no",
        }
    }

    /// The binding limit of a run, or the reason of a refusal.
    pub fn limit_text(&self) -> String {
        match (&self.fit, &self.amplitudes) {
            (Ok(f), Ok(_)) if f.still.is_some() => "below one microstep on every axis".into(),
            (Ok(f), Ok(_)) => f
                .binding
                .clone()
                .unwrap_or_else(|| "none (fits unscaled)".into()),
            (Err(e), _) | (_, Err(e)) => format!("refused: {e}"),
        }
    }
}

/// The profile of one combination: `base` with the grade's wind speed (WMO bounds) and ship
/// speed.
pub fn grade_profile(
    base: &Profile,
    wind_grade: i64,
    speed_grade: i64,
) -> Result<Profile, InputError> {
    grade_profile_in(base, GradeTable::Wmo, wind_grade, speed_grade)
}

/// [`grade_profile`] with the wind speed of `table`: [`Profile::graded`], the one definition of
/// what a grade does to a profile, with the grade's WMO wind (`sea.wind_grade`) or, for
/// [`GradeTable::Paper`], Table I's printed speed (`sea.wind_speed_mps`).
pub fn grade_profile_in(
    base: &Profile,
    table: GradeTable,
    wind_grade: i64,
    speed_grade: i64,
) -> Result<Profile, InputError> {
    if let Spectrum::Jonswap { .. } = base.model.spectrum {
        return Err(InputError::at(
            &base.path,
            &base.text,
            base.span_of("sea.hs_m"),
            Some("sea.spectrum"),
            "a sweep over wind grades needs a wind-driven spectrum (\"paper\" or \"pierson-moskowitz\"), not \"jonswap\"",
        ));
    }
    let wind = match table {
        GradeTable::Wmo => GradedWind::Grade(wind_grade),
        GradeTable::Paper => GradedWind::Speed {
            grade: wind_grade,
            speed_mps: table
                .wind_speed_mps(wind_grade)
                .map_err(|e| InputError::file(&base.path, format!("--wind-grades: {e}")))?,
        },
    };
    base.graded(wind, speed_grade)
}

/// Plans one combination on the built-in platform (never fails: a refusal is recorded in the
/// row).
pub fn sweep_row(profile: Profile, wind_grade: i64, speed_grade: i64) -> SweepRow {
    sweep_row_on(profile, &Platform::builtin(), wind_grade, speed_grade)
}

/// [`sweep_row`] with the scale fit on `platform`.
pub fn sweep_row_on(
    profile: Profile,
    platform: &Platform,
    wind_grade: i64,
    speed_grade: i64,
) -> SweepRow {
    let wind_speed_mps = profile.wind_speed_mps.unwrap_or(f64::NAN);
    let ship_speed_mps = profile.model.ship_speed_mps;
    let hs_m = 4.0 * profile.model.spectrum.m0_full().sqrt();
    let amplitudes = model_average_amplitudes(&profile.model, MODEL_REALISATIONS)
        .map_err(|e| profile.model_error(&e).message);
    let fit = RunPlan::new(profile, platform.clone())
        .map(|plan| {
            let r = plan.kinematics.report();
            FitSummary {
                translation_factor: r.translation.factor,
                rotation_factor: r.rotation.factor,
                binding: r
                    .translation
                    .binding
                    .map(|b| format!("{} {}", b.axis.name(), b.quantity.name())),
                decided_by: r.to_string(),
                still: plan.below_resolution(),
            }
        })
        .map_err(|e| e.message);
    SweepRow {
        wind_grade,
        wind_speed_mps,
        speed_grade,
        ship_speed_mps,
        hs_m,
        amplitudes,
        fit,
    }
}

/// Plans every (wind grade, speed grade) combination on `base`, in parallel over the cores
/// (std::thread::scope), rows in wind-major order, on the built-in platform with the WMO
/// grades. `progress` shows an indicatif bar on stderr.
pub fn sweep(
    base: &Profile,
    wind_grades: &[i64],
    speed_grades: &[i64],
    progress: bool,
) -> Result<Vec<SweepRow>, InputError> {
    sweep_on(
        base,
        &Platform::builtin(),
        GradeTable::Wmo,
        wind_grades,
        speed_grades,
        progress,
    )
}

/// [`sweep`] with the scale fit on `platform` and the wind speeds of `table`.
pub fn sweep_on(
    base: &Profile,
    platform: &Platform,
    table: GradeTable,
    wind_grades: &[i64],
    speed_grades: &[i64],
    progress: bool,
) -> Result<Vec<SweepRow>, InputError> {
    let mut jobs = Vec::new();
    for &w in wind_grades {
        for &s in speed_grades {
            jobs.push((w, s, grade_profile_in(base, table, w, s)?));
        }
    }
    let bar = if progress {
        indicatif::ProgressBar::new(jobs.len() as u64)
    } else {
        indicatif::ProgressBar::hidden()
    };
    let workers = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .min(jobs.len())
        .max(1);
    let next = AtomicUsize::new(0);
    let slots: Mutex<Vec<Option<SweepRow>>> = Mutex::new(vec![None; jobs.len()]);
    std::thread::scope(|scope| {
        for _ in 0..workers {
            scope.spawn(|| {
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some((w, s, p)) = jobs.get(i) else { break };
                    let row = sweep_row_on(p.clone(), platform, *w, *s);
                    slots.lock().unwrap_or_else(|e| e.into_inner())[i] = Some(row);
                    bar.inc(1);
                }
            });
        }
    });
    bar.finish_and_clear();
    Ok(slots
        .into_inner()
        .unwrap_or_else(|e| e.into_inner())
        .into_iter()
        .flatten()
        .collect())
}

/// Parses a grade list: `A-B`, `A`, or a comma list of those, each within `lo..=hi`.
pub fn parse_grades(text: &str, lo: i64, hi: i64, flag: &str) -> Result<Vec<i64>, InputError> {
    let bad = |m: String| InputError {
        file: PathBuf::from("command line"),
        line_col: None,
        key: Some(flag.into()),
        message: m,
    };
    let num = |s: &str| {
        s.trim().parse::<i64>().map_err(|_| {
            bad(format!(
                "{:?} is not a grade: give A-B, A, or a comma list, grades {lo} to {hi}",
                s.trim()
            ))
        })
    };
    let mut out = Vec::new();
    for part in text.split(',') {
        let (a, b) = match part.split_once('-') {
            Some((a, b)) => (num(a)?, num(b)?),
            None => {
                let a = num(part)?;
                (a, a)
            }
        };
        for g in [a, b] {
            if !(lo..=hi).contains(&g) {
                return Err(bad(format!(
                    "grade {g} is out of range: allowed {lo} to {hi}"
                )));
            }
        }
        if b < a {
            return Err(bad(format!(
                "range {a}-{b} is empty: give the low grade first"
            )));
        }
        out.extend(a..=b);
    }
    out.dedup();
    Ok(out)
}

/// CSV column names, units in the names (SI: m, rad, m/s).
pub fn csv_header() -> String {
    let mut cols: Vec<String> = [
        "wind_grade",
        "wind_speed_mps",
        "speed_grade",
        "ship_speed_kmh",
        "ship_speed_mps",
        "hs_m",
        "wave_avg_amp_m",
        "wave_avg_amp_se_m",
        "wave_rayleigh_amp_m",
        "wave_significant_amp_m",
    ]
    .map(String::from)
    .to_vec();
    for d in Dof::ALL {
        cols.push(format!("{}_avg_amp_{}", d.name(), d.unit()));
    }
    for c in [
        "avg_amp_max_rel_se",
        "waves_per_series",
        "translation_factor",
        "rotation_factor",
        "runs",
        "limit",
    ] {
        cols.push(c.into());
    }
    cols.join(",")
}

fn csv_quote(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_owned()
    }
}

/// Writes the rows as CSV (header [`csv_header`]); amplitudes of a refused sea are empty.
pub fn write_csv(rows: &[SweepRow], w: &mut dyn Write) -> std::io::Result<()> {
    writeln!(w, "{}", csv_header())?;
    for r in rows {
        let mut f: Vec<String> = vec![
            r.wind_grade.to_string(),
            format!("{}", r.wind_speed_mps),
            r.speed_grade.to_string(),
            format!("{}", (r.ship_speed_mps * 3.6 * 1e9).round() / 1e9),
            format!("{}", r.ship_speed_mps),
            format!("{:.6}", r.hs_m),
        ];
        match &r.amplitudes {
            Ok(a) => {
                f.push(format!("{:.6e}", a[0].mean));
                f.push(format!("{:.3e}", a[0].std_error));
                f.push(format!("{:.6e}", a[0].rayleigh()));
                f.push(format!("{:.6e}", a[0].significant()));
                for e in &a[1..] {
                    f.push(format!("{:.6e}", e.mean));
                }
                let worst = a
                    .iter()
                    .map(AmplitudeEstimate::relative_error)
                    .fold(0.0, f64::max);
                f.push(format!("{worst:.5}"));
                f.push(a[0].waves.to_string());
            }
            Err(_) => f.extend(std::iter::repeat_n(String::new(), 12)),
        }
        match &r.fit {
            Ok(s) => {
                f.push(format!("{:.6}", s.translation_factor));
                f.push(format!("{:.6}", s.rotation_factor));
            }
            Err(_) => f.extend([String::new(), String::new()]),
        }
        f.push(r.runs_text().into());
        f.push(csv_quote(&r.limit_text()));
        writeln!(w, "{}", f.join(","))?;
    }
    Ok(())
}

/// Writes the rows as a Markdown table (angles in degrees for reading).
pub fn write_md(rows: &[SweepRow], w: &mut dyn Write) -> std::io::Result<()> {
    writeln!(
        w,
        "| wind grade | U (m/s) | speed grade | V (km/h) | Hs (m) | wave avg amp (m) | Rayleigh (m) | 2 sigma (m) | surge (m) | sway (m) | heave (m) | roll (deg) | pitch (deg) | yaw (deg) | scale | runs | limit |"
    )?;
    writeln!(w, "|{}", "---|".repeat(17))?;
    for r in rows {
        write!(
            w,
            "| {} | {:.2} | {} | {:.0} | {:.3} |",
            r.wind_grade,
            r.wind_speed_mps,
            r.speed_grade,
            r.ship_speed_mps * 3.6,
            r.hs_m
        )?;
        match &r.amplitudes {
            Ok(a) => {
                write!(
                    w,
                    " {:.4} ± {:.4} | {:.4} | {:.4} |",
                    a[0].mean,
                    a[0].std_error,
                    a[0].rayleigh(),
                    a[0].significant()
                )?;
                for d in Dof::ALL {
                    let e = a[1 + d.index()].mean;
                    if d.is_angular() {
                        write!(w, " {:.4} |", e.to_degrees())?;
                    } else {
                        write!(w, " {e:.4} |")?;
                    }
                }
            }
            Err(_) => write!(w, "{}", " |".repeat(9))?,
        }
        let scale = r
            .fit
            .as_ref()
            .map(|f| format!("{:.5}", f.translation_factor))
            .unwrap_or_default();
        writeln!(
            w,
            " {scale} | {} | {} |",
            r.runs_text(),
            r.limit_text().replace('|', "/")
        )?;
    }
    Ok(())
}

/// Runs `platformd sweep`: the table on standard output.
pub fn run(args: &SweepOptions) -> crate::Result<()> {
    let base = match &args.profile {
        Some(p) => Profile::load(p)?,
        None => base_profile()?,
    };
    let wind = parse_grades(&args.wind_grades, 1, 12, "--wind-grades")?;
    let speed = parse_grades(&args.speed_grades, 1, 5, "--speed-grades")?;
    let rows = sweep_on(
        &base,
        &args.platform,
        args.grades,
        &wind,
        &speed,
        std::io::stderr().is_terminal(),
    )?;
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::new(stdout.lock());
    let stdout_error = crate::OfflineError::write(Path::new("standard output"));
    match args.format {
        SweepFormat::Csv => write_csv(&rows, &mut out),
        SweepFormat::Md => write_md(&rows, &mut out),
    }
    .and_then(|()| out.flush())
    .or_else(closed_pipe_is_done)
    .map_err(stdout_error)
}

/// A reader that closed the pipe (`platformd sweep | head`) has all it wants: not an error.
fn closed_pipe_is_done(e: std::io::Error) -> std::io::Result<()> {
    if e.kind() == std::io::ErrorKind::BrokenPipe {
        Ok(())
    } else {
        Err(e)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grade_lists() {
        assert_eq!(
            parse_grades("1-12", 1, 12, "--wind-grades").expect("ok"),
            (1..=12).collect::<Vec<_>>()
        );
        assert_eq!(
            parse_grades("2, 4-5", 1, 5, "--speed-grades").expect("ok"),
            vec![2, 4, 5]
        );
        let e = parse_grades("0-3", 1, 12, "--wind-grades").expect_err("0");
        assert!(e.to_string().contains("--wind-grades: grade 0"), "{e}");
        assert!(parse_grades("5-3", 1, 12, "--wind-grades").is_err());
        assert!(parse_grades("x", 1, 12, "--wind-grades").is_err());
    }

    #[test]
    fn base_profile_parses() {
        let p = base_profile().expect("built-in base");
        assert_eq!(p.name, "paper-example");
    }

    #[test]
    fn csv_quoting() {
        assert_eq!(csv_quote("a, b"), "\"a, b\"");
        assert_eq!(csv_quote("plain"), "plain");
        assert_eq!(csv_quote("p \"q\", r"), "\"p \"\"q\"\", r\"");
    }
}
