//! The `[axes]` and `[homing]` tables of the platform config: per-axis overrides of the
//! built-in paper platform in lab units (`_mm`, `_deg`), converted to SI and checked, and how
//! each axis is homed. The daemon's config reads the file once and hands these sections here;
//! `plan` owns their types and their validation, and every error is located (file, line,
//! column, key, allowed range).

use super::Platform;
use crate::input::{InputError, Located};
use serde::Deserialize;
use std::ops::Range;
use std::path::Path;
use stepper::axis::{AxisConfig, Transmission};
use toml::Spanned;

/// `[homing]` of the platform config.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HomingSection {
    timeout_s: Option<Spanned<f64>>,
}

/// `[axes]` of the platform config: per-axis overrides of the built-in platform, in lab units.
#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct AxesSection {
    level: Option<RawLinear>,
    lift: Option<RawLinear>,
    swing: Option<RawAngular>,
    rotary: Option<RawAngular>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawLinear {
    travel_min_mm: Option<Spanned<f64>>,
    travel_max_mm: Option<Spanned<f64>>,
    neutral_mm: Option<Spanned<f64>>,
    max_speed_mm_s: Option<Spanned<f64>>,
    max_accel_mm_s2: Option<Spanned<f64>>,
    lead_mm_per_rev: Option<Spanned<f64>>,
    microstep_division: Option<Spanned<i64>>,
    home: Option<Spanned<String>>,
    home_speed_mm_s: Option<Spanned<f64>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawAngular {
    travel_min_deg: Option<Spanned<f64>>,
    travel_max_deg: Option<Spanned<f64>>,
    neutral_deg: Option<Spanned<f64>>,
    max_speed_deg_s: Option<Spanned<f64>>,
    max_accel_deg_s2: Option<Spanned<f64>>,
    gear_ratio: Option<Spanned<f64>>,
    microstep_division: Option<Spanned<i64>>,
    home: Option<Spanned<String>>,
    home_speed_deg_s: Option<Spanned<f64>>,
}

/// One axis's overrides, whichever its kind: values in lab units (`unit`) and the factor to SI.
struct AxisOverrides<'a> {
    unit: &'static str,
    to_si: f64,
    travel_min: &'a Option<Spanned<f64>>,
    travel_max: &'a Option<Spanned<f64>>,
    neutral: &'a Option<Spanned<f64>>,
    max_speed: &'a Option<Spanned<f64>>,
    max_accel: &'a Option<Spanned<f64>>,
    /// true: `drive` is the lead in `unit` per rev; false: the gear ratio.
    lead: bool,
    drive: &'a Option<Spanned<f64>>,
    division: &'a Option<Spanned<i64>>,
    home: &'a Option<Spanned<String>>,
    home_speed: &'a Option<Spanned<f64>>,
}

impl RawLinear {
    fn overrides(&self) -> AxisOverrides<'_> {
        AxisOverrides {
            unit: "mm",
            to_si: 1e-3,
            travel_min: &self.travel_min_mm,
            travel_max: &self.travel_max_mm,
            neutral: &self.neutral_mm,
            max_speed: &self.max_speed_mm_s,
            max_accel: &self.max_accel_mm_s2,
            lead: true,
            drive: &self.lead_mm_per_rev,
            division: &self.microstep_division,
            home: &self.home,
            home_speed: &self.home_speed_mm_s,
        }
    }
}

impl RawAngular {
    fn overrides(&self) -> AxisOverrides<'_> {
        AxisOverrides {
            unit: "deg",
            to_si: std::f64::consts::PI / 180.0,
            travel_min: &self.travel_min_deg,
            travel_max: &self.travel_max_deg,
            neutral: &self.neutral_deg,
            max_speed: &self.max_speed_deg_s,
            max_accel: &self.max_accel_deg_s2,
            lead: false,
            drive: &self.gear_ratio,
            division: &self.microstep_division,
            home: &self.home,
            home_speed: &self.home_speed_deg_s,
        }
    }
}

/// How an axis is homed (`[axes.NAME] home`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HomeMode {
    /// `"lower-switch"`: run down to the lower limit switch (the default where one exists).
    LowerSwitch,
    /// `"none"`: the counter is trusted as it is (the default for the continuous rotary
    /// table, which has no switch).
    None,
    /// `"grbl"`: a GRBL board's own homing cycle (`$H`) to the lower switch; the axis then
    /// rests GRBL's pull-off above it (docs/controllers.md, "Homing a GRBL board").
    Grbl,
}

impl HomeMode {
    /// The config's spelling.
    pub fn name(self) -> &'static str {
        match self {
            HomeMode::LowerSwitch => "lower-switch",
            HomeMode::None => "none",
            HomeMode::Grbl => "grbl",
        }
    }
}

/// One axis's homing as configured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisHoming {
    /// How it is homed.
    pub mode: HomeMode,
    /// Homing speed, m/s or rad/s (None: the daemon's `homing::DEFAULT_HOME_SPEED_SHARE` of the speed limit).
    pub speed_m_or_rad_per_s: Option<f64>,
}

/// The homing part of the platform config.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HomingConfig {
    /// Level, lift, swing, rotary.
    pub axes: [AxisHoming; 4],
    /// `[homing] timeout_s` (None: the daemon's `homing::default_timeout`).
    pub timeout_s: Option<f64>,
}

impl HomingConfig {
    /// The built-in choice: home every axis that has a lower switch (every axis with travel
    /// ends), none on a continuous axis.
    pub fn builtin(continuous: [bool; 4]) -> HomingConfig {
        HomingConfig {
            axes: continuous.map(|c| AxisHoming {
                mode: if c {
                    HomeMode::None
                } else {
                    HomeMode::LowerSwitch
                },
                speed_m_or_rad_per_s: None,
            }),
            timeout_s: None,
        }
    }
}

/// An axis's homing keys as given: `home`, `home_speed_*`, that key's name and the factor to SI.
type HomeKeys<'a> = (
    &'a Option<Spanned<String>>,
    &'a Option<Spanned<f64>>,
    String,
    f64,
);

/// An axis's name and the spans of its travel_min, travel_max and neutral keys.
type TravelSpans = (String, [Option<Range<usize>>; 3]);

impl AxesSection {
    /// The platform and its homing: the built-in platform with these overrides (SI), each axis
    /// checked once final, and `[homing]`'s timeout. Errors point at the key that is wrong, in
    /// the config's units.
    pub fn resolve(
        &self,
        path: &Path,
        text: &str,
        homing: Option<&HomingSection>,
    ) -> Result<(Platform, HomingConfig), InputError> {
        let l = Located::new(path, text);
        let mut platform = Platform::builtin();
        let mut config = HomingConfig::builtin(platform.axes.clone().map(|a| a.continuous));
        let overrides = [
            self.level.as_ref().map(RawLinear::overrides),
            self.lift.as_ref().map(RawLinear::overrides),
            self.swing.as_ref().map(RawAngular::overrides),
            self.rotary.as_ref().map(RawAngular::overrides),
        ];
        let mut given = Vec::new();
        for (i, o) in overrides.into_iter().enumerate() {
            let Some(o) = o else { continue };
            given.push((i, apply_overrides(&l, &mut platform, i, &o)?));
        }
        // Homing, once the axes are final (a homed axis needs travel ends; its speed its limit).
        for (i, (keys, _)) in &given {
            apply_homing(&l, &platform.axes[*i], &mut config.axes[*i], keys)?;
        }
        for (i, (_, spans)) in &given {
            check_travel(&l, *i, &platform.axes[*i], spans)?;
        }
        if let Some(t) = homing.and_then(|h| h.timeout_s.as_ref()) {
            let v = *t.get_ref();
            if !(v.is_finite() && (1.0..=3600.0).contains(&v)) {
                return Err(l.err(
                    t.span(),
                    "homing.timeout_s",
                    format!("{v} is out of range: allowed 1 <= timeout_s <= 3600"),
                ));
            }
            config.timeout_s = Some(v);
        }
        Ok((platform, config))
    }
}

/// Axis `i`'s overrides, each key in the config's units converted to SI.
fn apply_overrides<'a>(
    l: &Located<'_>,
    platform: &mut Platform,
    i: usize,
    o: &AxisOverrides<'a>,
) -> Result<(HomeKeys<'a>, TravelSpans), InputError> {
    let a: &mut AxisConfig = &mut platform.axes[i];
    let name = a.name.clone();
    let (u, k) = (o.unit, o.to_si);
    let key = |f: String| format!("axes.{name}.{f}");
    // Each key in the config's units, converted to SI; the limits must be > 0.
    let fields: [(&Option<Spanned<f64>>, &mut f64, String, bool); 5] = [
        (
            o.travel_min,
            &mut a.travel_min_m_or_rad,
            format!("travel_min_{u}"),
            false,
        ),
        (
            o.travel_max,
            &mut a.travel_max_m_or_rad,
            format!("travel_max_{u}"),
            false,
        ),
        (
            o.neutral,
            &mut a.neutral_m_or_rad,
            format!("neutral_{u}"),
            false,
        ),
        (
            o.max_speed,
            &mut a.max_speed_m_or_rad_per_s,
            format!("max_speed_{u}_s"),
            true,
        ),
        (
            o.max_accel,
            &mut a.max_accel_m_or_rad_per_s2,
            format!("max_accel_{u}_s2"),
            true,
        ),
    ];
    for (value, field, name, must_be_positive) in fields {
        let (key, lab) = (key(name), *field / k);
        *field = if must_be_positive {
            l.positive(value, &key, lab)?
        } else {
            l.finite(value, &key, lab)?
        } * k;
    }
    a.transmission = match (a.transmission, o.lead) {
        (Transmission::LeadScrew { lead_m_per_rev }, true) => Transmission::LeadScrew {
            lead_m_per_rev: l.positive(
                o.drive,
                &key("lead_mm_per_rev".into()),
                lead_m_per_rev / k,
            )? * k,
        },
        (Transmission::Gear { ratio }, false) => Transmission::Gear {
            ratio: l.positive(o.drive, &key("gear_ratio".into()), ratio)?,
        },
        (t, _) => t,
    };
    a.microstep_division = l.division(
        o.division,
        &key("microstep_division".into()),
        a.microstep_division,
    )?;
    Ok((
        (o.home, o.home_speed, key(format!("home_speed_{u}_s")), k),
        (
            name,
            [o.travel_min, o.travel_max, o.neutral].map(|v| v.as_ref().map(|s| s.span())),
        ),
    ))
}

/// Axis `a`'s `home` and `home_speed_*` keys into its homing config `h`.
fn apply_homing(
    l: &Located<'_>,
    a: &AxisConfig,
    h: &mut AxisHoming,
    (home, speed, speed_key, k): &HomeKeys<'_>,
) -> Result<(), InputError> {
    let name = &a.name;
    if let Some(m) = home {
        h.mode = match m.get_ref().as_str() {
            "lower-switch" if !a.continuous => HomeMode::LowerSwitch,
            "grbl" if !a.continuous => HomeMode::Grbl,
            "lower-switch" | "grbl" => {
                return Err(l.err(
                    m.span(),
                    &format!("axes.{name}.home"),
                    format!("\"{}\" needs a lower limit switch, and this axis is continuous (no travel ends, no switches): allowed \"none\"", m.get_ref()),
                ));
            }
            "none" => HomeMode::None,
            other => {
                return Err(l.err(
                    m.span(),
                    &format!("axes.{name}.home"),
                    format!(
                        "\"{other}\" is not a homing mode: allowed \"lower-switch\", \"grbl\" or \"none\""
                    ),
                ));
            }
        };
    }
    if let Some(v) = speed {
        let max = a.max_speed_m_or_rad_per_s / k;
        let x = *v.get_ref();
        if !(x.is_finite() && x > 0.0 && x <= max) {
            return Err(l.err(
                v.span(),
                speed_key,
                format!(
                    "{x} is out of range: allowed 0 < {speed_key} <= {max} (the axis's speed limit)"
                ),
            ));
        }
        h.speed_m_or_rad_per_s = Some(x * k);
    }
    Ok(())
}

/// Axis `i`'s travel and neutral, checked once final; an error points at the key that is wrong.
fn check_travel(
    l: &Located<'_>,
    i: usize,
    a: &AxisConfig,
    (name, s): &TravelSpans,
) -> Result<(), InputError> {
    let [min_span, max_span, neutral_span] = s.clone();
    let id = format::axes::AxisId::ALL[i];
    let (unit, k) = id.kind().display();
    let suffix = if unit == "mm" { "mm" } else { "deg" };
    // Point at the key that is wrong, in the config's units.
    let (span, key, msg) = match a.validate() {
        Ok(_) => {
            let (lo, hi, n) = (
                a.travel_min_m_or_rad,
                a.travel_max_m_or_rad,
                a.neutral_m_or_rad,
            );
            if a.continuous || (n > lo && n < hi) {
                return Ok(());
            }
            (
                neutral_span.or(min_span).or(max_span),
                format!("axes.{name}.neutral_{suffix}"),
                format!(
                    "{} {unit} is at the end of the travel {} .. {} {unit}: the motion needs room on both sides of neutral",
                    n * k,
                    lo * k,
                    hi * k
                ),
            )
        }
        Err(stepper::axis::AxisError::NeutralOutsideTravel {
            neutral, min, max, ..
        }) => neutral_outside(
            name,
            (unit, k, suffix),
            (neutral, min, max),
            [min_span, max_span, neutral_span],
        ),
        Err(stepper::axis::AxisError::BadTravel { min, max, .. }) => (
            max_span.or(min_span),
            format!("axes.{name}.travel_max_{suffix}"),
            format!(
                "travel {} .. {} {unit} is empty or not finite: travel_min_{suffix} < travel_max_{suffix}",
                min * k,
                max * k
            ),
        ),
        Err(e) => (
            min_span.or(max_span).or(neutral_span),
            format!("axes.{name}"),
            e.to_string(),
        ),
    };
    Err(l.err(span.unwrap_or_default(), &key, msg))
}

/// [`check_travel`]'s message for a neutral outside the travel: it blames the key the file set
/// (a travel end when neutral is left at its default) and says when a value in mm looks like
/// metres.
fn neutral_outside(
    name: &str,
    (unit, k, suffix): (&str, f64, &str),
    (neutral, min, max): (f64, f64, f64),
    [min_span, max_span, neutral_span]: [Option<Range<usize>>; 3],
) -> (Option<Range<usize>>, String, String) {
    // The travel end that leaves neutral outside, and whether the file set it.
    let (end_span, end) = if neutral > max {
        (max_span.clone(), "max")
    } else {
        (min_span.clone(), "min")
    };
    let end_value = if neutral > max { max } else { min } * k;
    // A value in metres where mm belong (0.075 for 75 mm) is the usual slip.
    let hint = if unit == "mm" && end_span.is_some() && end_value != 0.0 && end_value.abs() < 1.0 {
        format!(
            "; {end_value} mm looks like a value in metres ({} mm?)",
            end_value * 1e3
        )
    } else {
        String::new()
    };
    let travel = format!("the travel {} .. {} {unit}", min * k, max * k);
    // Blame the key the file set: a travel end when neutral is the default.
    if end_span.is_some() && neutral_span.is_none() {
        (
            end_span,
            format!("axes.{name}.travel_{end}_{suffix}"),
            format!(
                "{end_value} {unit} leaves the neutral ({} {unit}, its default) outside {travel}{hint}",
                neutral * k
            ),
        )
    } else {
        (
            neutral_span.or(min_span).or(max_span),
            format!("axes.{name}.neutral_{suffix}"),
            format!("{} {unit} is outside {travel}{hint}", neutral * k),
        )
    }
}
