//! The platform config (`--config`, documented in `configs/platform.toml`): tick rate, ramp,
//! per-axis overrides of the built-in paper platform, the two controllers' ports and baud
//! rates, link retries and logging. Lab units where a key says so (`_mm`, `_deg`); SI inside.

use plan::input::{InputError, from_toml};
use plan::platform::Platform;
use serde::Deserialize;
use std::path::{Path, PathBuf};
use std::time::Duration;
use stepper::axis::{AxisConfig, MicrostepDivision, Transmission};
use stepper::driver::DriverKind;
use stepper::grbl::GrblConfig;
use toml::Spanned;

/// Default tick rate, Hz.
pub const DEFAULT_TICK_HZ: f64 = 50.0;
/// Default ramp-in and ramp-out time, s.
pub const DEFAULT_RAMP_S: f64 = 10.0;
/// The protocol's answer allowance (docs/protocol.md, section 6).
pub const DEFAULT_ANSWER_ALLOWANCE: Duration = Duration::from_millis(2);

/// Default of `status_interval_s`: a status line this often when stderr is not a terminal, s.
pub const DEFAULT_STATUS_INTERVAL_S: f64 = 10.0;

/// Default baud rate of both controllers.
pub const DEFAULT_BAUD: u32 = 115_200;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawConfig {
    tick_hz: Option<Spanned<f64>>,
    ramp_s: Option<Spanned<f64>>,
    #[serde(default)]
    axes: RawAxes,
    #[serde(default)]
    controllers: RawControllers,
    link: Option<RawLink>,
    log: Option<RawLog>,
    realtime: Option<crate::realtime::RawRealtime>,
    // `[feed]` and `[terminal]` are validated by their own modules on the same text (they
    // re-read it with spans, so their errors are located).
    feed: Option<toml::Value>,
    terminal: Option<toml::Value>,
    homing: Option<RawHoming>,
    live: Option<crate::live::RawLive>,
    status_interval_s: Option<Spanned<f64>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawHoming {
    timeout_s: Option<Spanned<f64>>,
}

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawAxes {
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

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawControllers {
    a: Option<RawController>,
    b: Option<RawController>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawController {
    port: Option<Spanned<String>>,
    baud: Option<Spanned<i64>>,
    answer_ms: Option<Spanned<f64>>,
    driver: Option<Spanned<String>>,
    identity: Option<Spanned<String>>,
    axes: Option<std::collections::BTreeMap<Spanned<String>, Spanned<String>>>,
    grbl: Option<RawGrbl>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawGrbl {
    lead_s: Option<Spanned<f64>>,
    poll_hz: Option<Spanned<f64>>,
    max_lag_s: Option<Spanned<f64>>,
    allow_unlock: Option<bool>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawLink {
    retries: Option<Spanned<i64>>,
    fault_after: Option<Spanned<i64>>,
    pipeline: Option<bool>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawLog {
    dir: Option<String>,
    queue_ticks: Option<Spanned<i64>>,
}

/// One controller's serial port.
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerPort {
    /// Device path (`/dev/ttyUSB0`); replaced by the virtual controller's pty under `--simulate`.
    pub port: String,
    /// Baud rate.
    pub baud: u32,
    /// How long the controller may take to start its answer after a command's last byte
    /// (`docs/protocol.md` section 6 promises 2 ms); reply timeouts cover it.
    pub answer_allowance: Duration,
    /// The controller's driver: this project's protocol or GRBL 1.1.
    pub driver: DriverKind,
    /// The name a native controller must report in its `ID` (None: any).
    pub identity: Option<String>,
    /// GRBL settings (letters the axes are wired to, lead, polling, lag bound); used with
    /// `driver = "grbl"` only.
    pub grbl: GrblConfig,
}

/// The validated platform config.
#[derive(Debug, Clone, PartialEq)]
pub struct Config {
    /// Where it came from (None: built in).
    pub path: Option<PathBuf>,
    /// Its text, verbatim (logged as metadata).
    pub text: String,
    /// Tick rate, Hz.
    pub tick_hz: f64,
    /// Ramp-in and ramp-out time, s.
    pub ramp_s: f64,
    /// The four axes.
    pub platform: Platform,
    /// Controller A (level + lift) and B (swing + rotary).
    pub controllers: [ControllerPort; 2],
    /// Retransmissions of a missing or corrupt reply within a tick.
    pub retries: u32,
    /// Failed ticks in a row that make a link fault.
    pub fault_after: u32,
    /// `link.pipeline`: native controllers' answers are read at the next tick (off by default;
    /// [`stepper::driver::NativeDriver::pipelined`]).
    pub pipeline: bool,
    /// Log directory (None: `$STATE_DIRECTORY`, else `./logs`).
    pub log_dir: Option<PathBuf>,
    /// Capacity of the tick-to-logger queue, ticks.
    pub queue_ticks: usize,
    /// Real-time settings of the tick thread (`[realtime]`; all off by default).
    pub realtime: crate::realtime::RealtimeConfig,
    /// The ship-sensor feed to the terminal (`[feed]`; None: no table).
    pub feed: Option<rig::feed::FeedConfig>,
    /// The terminal's status input (`[terminal]`; None: no table).
    pub terminal: Option<rig::terminal::TerminalConfig>,
    /// Homing per axis (`[axes.NAME] home`, `home_speed_*`) and `[homing] timeout_s`.
    pub homing: crate::homing::HomingConfig,
    /// The live view (`[live]`; off by default).
    pub live: crate::live::LiveConfig,
    /// How often a status line is printed when stderr is not a terminal, s.
    pub status_interval_s: f64,
}

impl Config {
    /// The built-in config: the paper platform at 50 Hz, 10 s ramps, `/dev/ttyUSB0` and
    /// `/dev/ttyUSB1` at 115200 baud, 2 retries, a fault after 3 failed ticks in a row.
    pub fn builtin() -> Config {
        Config {
            path: None,
            text: String::new(),
            tick_hz: DEFAULT_TICK_HZ,
            ramp_s: DEFAULT_RAMP_S,
            platform: Platform::builtin(),
            controllers: [
                ControllerPort {
                    port: "/dev/ttyUSB0".into(),
                    baud: DEFAULT_BAUD,
                    answer_allowance: DEFAULT_ANSWER_ALLOWANCE,
                    driver: DriverKind::Native,
                    identity: None,
                    grbl: GrblConfig::default(),
                },
                ControllerPort {
                    port: "/dev/ttyUSB1".into(),
                    baud: DEFAULT_BAUD,
                    answer_allowance: DEFAULT_ANSWER_ALLOWANCE,
                    driver: DriverKind::Native,
                    identity: None,
                    grbl: GrblConfig::default(),
                },
            ],
            retries: 2,
            fault_after: 3,
            pipeline: false,
            log_dir: None,
            queue_ticks: 4096,
            realtime: crate::realtime::RealtimeConfig::default(),
            feed: None,
            terminal: None,
            homing: crate::homing::HomingConfig::builtin(
                Platform::builtin().axes.map(|a| a.continuous),
            ),
            live: crate::live::LiveConfig::default(),
            status_interval_s: DEFAULT_STATUS_INTERVAL_S,
        }
    }

    /// The tick period.
    pub fn period(&self) -> Duration {
        Duration::from_secs_f64(1.0 / self.tick_hz)
    }

    /// Reads and validates the config at `path`.
    pub fn load(path: &Path) -> Result<Config, InputError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| InputError::file(path, format!("cannot read the config: {e}")))?;
        Config::parse(path, &text)
    }

    /// Validates config `text` (as if read from `path`).
    pub fn parse(path: &Path, text: &str) -> Result<Config, InputError> {
        let raw: RawConfig = toml::from_str(text).map_err(|e| from_toml(path, text, &e))?;
        let err = |s: std::ops::Range<usize>, key: &str, msg: String| {
            InputError::at(path, text, Some(s), Some(key), msg)
        };
        let positive =
            |v: &Option<Spanned<f64>>, key: &str, default: f64| -> Result<f64, InputError> {
                plan::input::positive_or(v.as_ref(), default).map_err(|(s, m)| err(s, key, m))
            };
        let finite =
            |v: &Option<Spanned<f64>>, key: &str, default: f64| -> Result<f64, InputError> {
                plan::input::finite_or(v.as_ref(), default).map_err(|(s, m)| err(s, key, m))
            };
        let int_in = |v: &Option<Spanned<i64>>,
                      key: &str,
                      default: u32,
                      lo: i64,
                      hi: i64|
         -> Result<u32, InputError> {
            match v {
                None => Ok(default),
                Some(s) if (lo..=hi).contains(s.get_ref()) => Ok(*s.get_ref() as u32),
                Some(s) => Err(err(
                    s.span(),
                    key,
                    format!("{} is out of range: allowed {lo}..={hi}", s.get_ref()),
                )),
            }
        };
        let division = |v: &Option<Spanned<i64>>,
                        key: &str,
                        default: MicrostepDivision|
         -> Result<MicrostepDivision, InputError> {
            match v {
                None => Ok(default),
                Some(s) => u32::try_from(*s.get_ref())
                    .ok()
                    .and_then(|d| MicrostepDivision::new(d).ok())
                    .ok_or_else(|| {
                        err(
                            s.span(),
                            key,
                            format!(
                                "{} is not allowed: one of {}",
                                s.get_ref(),
                                MicrostepDivision::allowed_text()
                            ),
                        )
                    }),
            }
        };

        let mut c = Config::builtin();
        c.path = Some(path.to_path_buf());
        c.text = text.to_owned();
        c.tick_hz = positive(&raw.tick_hz, "tick_hz", DEFAULT_TICK_HZ)?;
        c.ramp_s = finite(&raw.ramp_s, "ramp_s", DEFAULT_RAMP_S)?;
        if c.ramp_s < 0.0 {
            let s = raw.ramp_s.as_ref().map(|s| s.span()).unwrap_or_default();
            return Err(err(
                s,
                "ramp_s",
                format!("{} is out of range: allowed >= 0", c.ramp_s),
            ));
        }
        let mut spans = Vec::new();
        let mut homing = Vec::new();
        let overrides = [
            raw.axes.level.as_ref().map(RawLinear::overrides),
            raw.axes.lift.as_ref().map(RawLinear::overrides),
            raw.axes.swing.as_ref().map(RawAngular::overrides),
            raw.axes.rotary.as_ref().map(RawAngular::overrides),
        ];
        for (i, o) in overrides.into_iter().enumerate() {
            let Some(o) = o else { continue };
            let a: &mut AxisConfig = &mut c.platform.axes[i];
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
                    positive(value, &key, lab)?
                } else {
                    finite(value, &key, lab)?
                } * k;
            }
            a.transmission = match (a.transmission, o.lead) {
                (Transmission::LeadScrew { lead_m_per_rev }, true) => Transmission::LeadScrew {
                    lead_m_per_rev: positive(
                        o.drive,
                        &key("lead_mm_per_rev".into()),
                        lead_m_per_rev / k,
                    )? * k,
                },
                (Transmission::Gear { ratio }, false) => Transmission::Gear {
                    ratio: positive(o.drive, &key("gear_ratio".into()), ratio)?,
                },
                (t, _) => t,
            };
            a.microstep_division = division(
                o.division,
                &key("microstep_division".into()),
                a.microstep_division,
            )?;
            homing.push((i, o.home, o.home_speed, key(format!("home_speed_{u}_s")), k));
            spans.push((
                i,
                name,
                [o.travel_min, o.travel_max, o.neutral].map(|v| v.as_ref().map(|s| s.span())),
            ));
        }
        // Homing, once the axes are final (a homed axis needs travel ends; its speed its limit).
        for (i, home, speed, speed_key, k) in homing {
            let a = &c.platform.axes[i];
            let h = &mut c.homing.axes[i];
            let name = &a.name;
            if let Some(m) = home {
                h.mode = match m.get_ref().as_str() {
                    "lower-switch" if !a.continuous => crate::homing::HomeMode::LowerSwitch,
                    "lower-switch" => {
                        return Err(err(
                            m.span(),
                            &format!("axes.{name}.home"),
                            "\"lower-switch\" needs a lower limit switch, and this axis is continuous (no travel ends, no switches): allowed \"none\"".into(),
                        ));
                    }
                    "none" => crate::homing::HomeMode::None,
                    other => {
                        return Err(err(
                            m.span(),
                            &format!("axes.{name}.home"),
                            format!(
                                "\"{other}\" is not a homing mode: allowed \"lower-switch\" or \"none\""
                            ),
                        ));
                    }
                };
            }
            if let Some(v) = speed {
                let max = a.max_speed_m_or_rad_per_s / k;
                let x = *v.get_ref();
                if !(x.is_finite() && x > 0.0 && x <= max) {
                    return Err(err(
                        v.span(),
                        &speed_key,
                        format!(
                            "{x} is out of range: allowed 0 < {speed_key} <= {max} (the axis's speed limit)"
                        ),
                    ));
                }
                h.speed_m_or_rad_per_s = Some(x * k);
            }
        }
        for (i, name, s) in spans {
            let a = &c.platform.axes[i];
            let [min_span, max_span, neutral_span] = s;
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
                        continue;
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
                }) => (
                    neutral_span.or(min_span).or(max_span),
                    format!("axes.{name}.neutral_{suffix}"),
                    format!(
                        "{} {unit} is outside the travel {} .. {} {unit}",
                        neutral * k,
                        min * k,
                        max * k
                    ),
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
            return Err(err(span.unwrap_or_default(), &key, msg));
        }
        for (i, (raw_c, key)) in [
            (&raw.controllers.a, "controllers.a"),
            (&raw.controllers.b, "controllers.b"),
        ]
        .into_iter()
        .enumerate()
        {
            let Some(r) = raw_c else { continue };
            if let Some(p) = &r.port {
                if p.get_ref().trim().is_empty() {
                    return Err(err(
                        p.span(),
                        &format!("{key}.port"),
                        "is empty: give a device path such as /dev/ttyUSB0".into(),
                    ));
                }
                c.controllers[i].port = p.get_ref().clone();
            }
            c.controllers[i].baud = int_in(
                &r.baud,
                &format!("{key}.baud"),
                DEFAULT_BAUD,
                300,
                4_000_000,
            )?;
            if let Some(a) = &r.answer_ms {
                let v = *a.get_ref();
                if !(v.is_finite() && (0.0..=100.0).contains(&v)) {
                    return Err(err(
                        a.span(),
                        &format!("{key}.answer_ms"),
                        format!("{v} is out of range: allowed 0 <= answer_ms <= 100"),
                    ));
                }
                c.controllers[i].answer_allowance = Duration::from_secs_f64(v / 1e3);
            }
            parse_driver(path, text, key, i, r, &mut c.controllers[i])?;
        }
        if let Some(l) = &raw.link {
            c.retries = int_in(&l.retries, "link.retries", c.retries, 0, 10)?;
            c.fault_after = int_in(&l.fault_after, "link.fault_after", c.fault_after, 1, 1000)?;
            c.pipeline = l.pipeline.unwrap_or(c.pipeline);
        }
        if let Some(l) = &raw.log {
            c.log_dir = l.dir.as_ref().map(PathBuf::from);
            c.queue_ticks = int_in(
                &l.queue_ticks,
                "log.queue_ticks",
                c.queue_ticks as u32,
                16,
                1_000_000,
            )? as usize;
        }
        c.realtime = crate::realtime::parse(raw.realtime.as_ref(), path, text)?;
        if raw.feed.is_some() {
            c.feed = rig::feed::FeedConfig::from_toml(path, text)?;
        }
        if raw.terminal.is_some() {
            c.terminal = rig::terminal::TerminalConfig::from_toml(path, text)?;
        }
        if let Some(t) = raw.homing.as_ref().and_then(|h| h.timeout_s.as_ref()) {
            let v = *t.get_ref();
            if !(v.is_finite() && (1.0..=3600.0).contains(&v)) {
                return Err(err(
                    t.span(),
                    "homing.timeout_s",
                    format!("{v} is out of range: allowed 1 <= timeout_s <= 3600"),
                ));
            }
            c.homing.timeout_s = Some(v);
        }
        c.live = crate::live::parse(raw.live.as_ref(), path, text)?;
        c.status_interval_s = positive(
            &raw.status_interval_s,
            "status_interval_s",
            DEFAULT_STATUS_INTERVAL_S,
        )?;
        Ok(c)
    }
}

/// `driver`, `axes` and `[controllers.X.grbl]` of one controller.
fn parse_driver(
    path: &Path,
    text: &str,
    key: &str,
    index: usize,
    r: &RawController,
    c: &mut ControllerPort,
) -> Result<(), InputError> {
    let err = |s: std::ops::Range<usize>, k: String, msg: String| {
        InputError::at(path, text, Some(s), Some(&k), msg)
    };
    if let Some(d) = &r.driver {
        c.driver = match d.get_ref().as_str() {
            "native" => DriverKind::Native,
            "grbl" => DriverKind::Grbl,
            other => {
                return Err(err(
                    d.span(),
                    format!("{key}.driver"),
                    format!("\"{other}\" is not a driver: allowed \"native\" or \"grbl\""),
                ));
            }
        };
    }
    if let Some(id) = &r.identity {
        let v = id.get_ref();
        let ok = !v.is_empty()
            && v.len() <= 16
            && v.bytes()
                .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'-' | b'_' | b'.'));
        if !ok {
            return Err(err(
                id.span(),
                format!("{key}.identity"),
                format!("\"{v}\" cannot be a controller name: 1-16 of A-Z a-z 0-9 - _ ."),
            ));
        }
        c.identity = Some(v.clone());
    }
    let names = format::axes::ControllerId::ALL[index].axes();
    if let Some(map) = &r.axes {
        for (axis, letter) in map {
            let Some(slot) = names.iter().position(|a| a.name() == axis.get_ref()) else {
                return Err(err(
                    axis.span(),
                    format!("{key}.axes"),
                    format!(
                        "{} is not an axis of this controller: allowed {} and {}",
                        axis.get_ref(),
                        names[0],
                        names[1]
                    ),
                ));
            };
            let l = letter.get_ref();
            let mut chars = l.chars();
            match (chars.next(), chars.next()) {
                (Some(ch @ ('X' | 'Y' | 'Z')), None) => c.grbl.axis_letters[slot] = ch,
                _ => {
                    return Err(err(
                        letter.span(),
                        format!("{key}.axes.{}", axis.get_ref()),
                        format!("\"{l}\" is not a GRBL axis: allowed \"X\", \"Y\" or \"Z\""),
                    ));
                }
            }
        }
        if c.grbl.axis_letters[0] == c.grbl.axis_letters[1]
            && let Some((_, l)) = map.iter().next()
        {
            return Err(err(
                l.span(),
                format!("{key}.axes"),
                format!(
                    "both axes are wired to GRBL {}: give each its own letter",
                    c.grbl.axis_letters[0]
                ),
            ));
        }
    }
    if let Some(g) = &r.grbl {
        let pos = |v: &Option<Spanned<f64>>, k: &str, lo: f64, hi: f64, default: f64| match v {
            None => Ok(default),
            Some(s) if s.get_ref().is_finite() && (lo..=hi).contains(s.get_ref()) => {
                Ok(*s.get_ref())
            }
            Some(s) => Err(err(
                s.span(),
                format!("{key}.grbl.{k}"),
                format!(
                    "{} is out of range: allowed {lo} <= {k} <= {hi}",
                    s.get_ref()
                ),
            )),
        };
        c.grbl.lead_s = pos(&g.lead_s, "lead_s", 0.05, 5.0, c.grbl.lead_s)?;
        c.grbl.poll_hz = pos(&g.poll_hz, "poll_hz", 1.0, 50.0, c.grbl.poll_hz)?;
        c.grbl.max_lag_s = pos(&g.max_lag_s, "max_lag_s", 0.1, 60.0, c.grbl.max_lag_s)?;
        if let Some(u) = g.allow_unlock {
            c.grbl.allow_unlock = u;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(t: &str) -> Result<Config, InputError> {
        Config::parse(Path::new("p.toml"), t)
    }

    #[test]
    fn empty_config_is_the_builtin_platform() {
        let c = parse("").expect("ok");
        assert_eq!(c.platform, Platform::builtin());
        assert_eq!(c.tick_hz, DEFAULT_TICK_HZ);
    }

    #[test]
    fn shipped_platform_toml_is_valid() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/platform.toml");
        let c = Config::load(&path).expect("configs/platform.toml loads");
        assert_eq!(c.platform.axes[0].travel_max_m_or_rad, 0.4);
    }

    #[test]
    fn overrides_reach_every_axis_in_si() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/bench-1khz.toml");
        let c = Config::load(&path).expect("bench-1khz loads");
        let [level, _, swing, rotary] = &c.platform.axes;
        assert_eq!(
            level.transmission,
            Transmission::LeadScrew {
                lead_m_per_rev: 0.001
            }
        );
        assert_eq!(swing.transmission, Transmission::Gear { ratio: 720.0 });
        assert_eq!(rotary.microstep_division.get(), 125);
        assert_eq!(c.fault_after, 100);
        assert!(c.pipeline);
        assert!(!Config::builtin().pipeline);
        let e = parse("[link]\npipeline = 1\n")
            .expect_err("not a boolean")
            .to_string();
        assert!(e.contains("pipeline") && e.contains('2'), "{e}");
        let c = parse("[axes.swing]\nmax_speed_deg_s = 4\ntravel_min_deg = -10\n[axes.lift]\nneutral_mm = 30\n").expect("ok");
        assert!((c.platform.axes[2].max_speed_m_or_rad_per_s - 4f64.to_radians()).abs() < 1e-15);
        assert!((c.platform.axes[2].travel_min_m_or_rad + 10f64.to_radians()).abs() < 1e-15);
        assert!((c.platform.axes[1].neutral_m_or_rad - 0.030).abs() < 1e-15);
    }

    #[test]
    fn bad_values_are_located() {
        let e = parse("[axes.level]\nmicrostep_division = 7\n").expect_err("bad");
        assert_eq!(e.line_col, Some((2, 22)));
        assert!(e.message.contains("5, 10, 20"), "{e}");
        let e = parse("tick_hz = -5\n").expect_err("bad");
        assert_eq!(e.key.as_deref(), Some("tick_hz"));
        let e = parse("[controllers.a]\nbaud = 12\n").expect_err("bad");
        assert!(e.message.contains("300..=4000000"), "{e}");
        assert!(parse("[axes.level]\nneutral_mm = 500\n").is_err());
    }

    // Issue 10.13: an axis error points at the key that is wrong, in the config's units (before:
    // at the axis's travel_min line, in SI; a neutral at the travel's end was blamed on the
    // profile's scale.translation by the fit).
    #[test]
    fn axis_errors_name_the_wrong_key_in_config_units() {
        let e = parse("[axes.lift]\ntravel_min_mm = 0.0\nneutral_mm = 0.0\n").expect_err("end");
        assert_eq!(e.key.as_deref(), Some("axes.lift.neutral_mm"), "{e}");
        assert_eq!(e.line_col, Some((3, 14)), "{e}");
        assert!(
            e.message
                .contains("0 mm is at the end of the travel 0 .. 75 mm"),
            "{e}"
        );
        let e = parse("[axes.level]\ntravel_max_mm = 100\nneutral_mm = 150\n").expect_err("out");
        assert_eq!(e.key.as_deref(), Some("axes.level.neutral_mm"), "{e}");
        assert!(
            e.message
                .contains("150 mm is outside the travel 0 .. 100 mm"),
            "{e}"
        );
        let e = parse("[axes.swing]\nneutral_deg = 20\n").expect_err("out");
        assert_eq!(e.key.as_deref(), Some("axes.swing.neutral_deg"), "{e}");
        assert!(e.message.contains("deg"), "{e}");
        assert!(
            parse("bogus = 1\n")
                .expect_err("unknown")
                .message
                .contains("bogus")
        );
    }

    // [feed] and [terminal] are accepted, validated by their modules, errors located.
    #[test]
    fn feed_and_terminal_tables() {
        let c = parse("").expect("ok");
        assert!(c.feed.is_none() && c.terminal.is_none());
        let c = parse(
            "tick_hz = 50\n[feed]\nudp = \"127.0.0.1:10110\"\nlatency_s = 0.05\n[terminal]\nudp = \"127.0.0.1:10111\"\nsilence_s = 0.5\n",
        )
        .expect("ok");
        let f = c.feed.expect("feed");
        assert_eq!(f.latency_s, 0.05);
        assert_eq!(c.terminal.expect("terminal").silence_s, 0.5);
        let e = parse("[feed]\nudp = \"127.0.0.1:1\"\nrate_hz = 500\n").expect_err("rate");
        assert_eq!(
            (e.key.as_deref(), e.line_col.map(|l| l.0)),
            (Some("feed.rate_hz"), Some(3))
        );
        assert!(e.message.contains("200"), "{e}");
        let e = parse("\n[terminal]\nudp = \"nowhere\"\n").expect_err("addr");
        assert_eq!(
            (e.key.as_deref(), e.line_col.map(|l| l.0)),
            (Some("terminal.udp"), Some(3))
        );
    }

    #[test]
    fn homing_keys_are_parsed_and_checked() {
        use crate::homing::HomeMode;
        let c = parse("").expect("ok");
        let modes = c.homing.axes.map(|h| h.mode);
        assert_eq!(
            modes,
            [
                HomeMode::LowerSwitch,
                HomeMode::LowerSwitch,
                HomeMode::LowerSwitch,
                HomeMode::None
            ]
        );
        assert_eq!(c.homing.timeout_s, None);
        let c = parse("[axes.lift]\nhome = \"none\"\n[axes.swing]\nhome_speed_deg_s = 2\n[homing]\ntimeout_s = 12\n")
            .expect("ok");
        assert_eq!(c.homing.axes[1].mode, HomeMode::None);
        assert!(
            (c.homing.axes[2].speed_m_or_rad_per_s.expect("speed") - 2f64.to_radians()).abs()
                < 1e-15
        );
        assert_eq!(c.homing.timeout_s, Some(12.0));
        let e = parse("[axes.rotary]\nhome = \"lower-switch\"\n").expect_err("no switch");
        assert_eq!(
            (e.key.as_deref(), e.line_col),
            (Some("axes.rotary.home"), Some((2, 8)))
        );
        assert!(e.message.contains("continuous"), "{e}");
        let e = parse("[axes.level]\nhome = \"upper\"\n").expect_err("bad mode");
        assert!(e.message.contains("\"lower-switch\" or \"none\""), "{e}");
        let e = parse("[axes.level]\nhome_speed_mm_s = 17\n").expect_err("too fast");
        assert_eq!(e.key.as_deref(), Some("axes.level.home_speed_mm_s"), "{e}");
        assert!(e.message.contains("<= 16"), "{e}");
        let e = parse("[homing]\ntimeout_s = 0.5\n").expect_err("too short");
        assert_eq!(e.key.as_deref(), Some("homing.timeout_s"), "{e}");
    }

    #[test]
    fn realtime_table_is_parsed_and_checked() {
        assert!(parse("").expect("ok").realtime.is_off());
        let c = parse("tick_hz = 100\n[realtime]\npriority = 80\nlock_memory = true\ncpu = 1\n")
            .expect("ok");
        assert_eq!(c.realtime.priority, Some(80));
        assert!(c.realtime.lock_memory);
        assert_eq!(c.realtime.cpu, Some(1));
        let e = parse("[realtime]\npriority = 120\n").expect_err("bad");
        assert_eq!(
            (e.key.as_deref(), e.line_col),
            (Some("realtime.priority"), Some((2, 12)))
        );
        let e = parse("[realtime]\nlock_memory = 1\n").expect_err("not a boolean");
        assert_eq!(e.line_col.map(|(l, _)| l), Some(2), "{e}");
        assert!(
            parse("[realtime]\nnice = 3\n")
                .expect_err("unknown")
                .message
                .contains("nice")
        );
    }
}
