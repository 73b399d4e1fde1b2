//! `[controllers]` and `[link]` of the platform config: each controller's port, baud rate,
//! answer allowance and driver, the driver's own settings carried by its variant
//! ([`DriverConfig`]), and the links' retries, fault bound and pipelining ([`LinkSettings`]).
//! The config reads the file once and hands this section here; its validation and its located
//! errors are this module's.

use plan::input::{InputError, Located, int_in_or};
use serde::Deserialize;
use std::path::Path;
use std::time::Duration;
use stepper::driver::DriverKind;
use stepper::grbl::GrblConfig;
use toml::Spanned;

/// The protocol's answer allowance (docs/protocol.md, section 6).
pub const DEFAULT_ANSWER_ALLOWANCE: Duration = Duration::from_millis(2);

/// Default baud rate of both controllers.
pub const DEFAULT_BAUD: u32 = 115_200;

/// `[controllers]` of the platform config: `a` (level + lift) and `b` (swing + rotary).
#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct ControllersSection {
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

/// `[link]` of the platform config.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinkSection {
    retries: Option<Spanned<i64>>,
    fault_after: Option<Spanned<i64>>,
    pipeline: Option<bool>,
}

/// How both links call their controllers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LinkSettings {
    /// Retransmissions of a missing or corrupt reply within a tick.
    pub retries: u32,
    /// Failed ticks in a row that make a link fault.
    pub fault_after: u32,
    /// `link.pipeline`: native controllers' answers are read at the next tick (on by default:
    /// an answer then has the whole tick to arrive, not one attempt's share of it, so a paced
    /// line at the default 115200 baud and 2 ms answer does not retransmit on a loaded machine;
    /// the feedback is one tick older; [`stepper::driver::NativeDriver::pipelined`]).
    pub pipeline: bool,
}

impl Default for LinkSettings {
    /// 2 retries, a fault after 3 failed ticks in a row, answers read at the next tick.
    fn default() -> Self {
        LinkSettings {
            retries: 2,
            fault_after: 3,
            pipeline: true,
        }
    }
}

impl LinkSection {
    /// The settings: the defaults with this section's keys.
    pub fn resolve(&self, path: &Path, text: &str) -> Result<LinkSettings, InputError> {
        let l = Located::new(path, text);
        let d = LinkSettings::default();
        let int = |v: &Option<Spanned<i64>>, key: &str, default: u32, lo: i64, hi: i64| {
            int_in_or(v.as_ref(), default, lo, hi).map_err(|(s, m)| l.err(s, key, m))
        };
        Ok(LinkSettings {
            retries: int(&self.retries, "link.retries", d.retries, 0, 10)?,
            fault_after: int(
                &self.fault_after,
                "link.fault_after",
                d.fault_after,
                1,
                1000,
            )?,
            pipeline: self.pipeline.unwrap_or(d.pipeline),
        })
    }
}

/// A controller's driver with the settings only it has.
#[derive(Debug, Clone, PartialEq)]
pub enum DriverConfig {
    /// This project's protocol (`docs/protocol.md`).
    Native {
        /// The name the controller must report in its `ID` (None: any).
        identity: Option<String>,
    },
    /// GRBL 1.1: the letters the axes are wired to, lead, polling, lag bound
    /// (`[controllers.X.grbl]`, `docs/controllers.md`).
    Grbl(GrblConfig),
}

impl DriverConfig {
    /// Which driver it is.
    pub fn kind(&self) -> DriverKind {
        match self {
            DriverConfig::Native { .. } => DriverKind::Native,
            DriverConfig::Grbl(_) => DriverKind::Grbl,
        }
    }

    /// The name a native controller must report (None: any, or not a native controller).
    pub fn identity(&self) -> Option<&str> {
        match self {
            DriverConfig::Native { identity } => identity.as_deref(),
            DriverConfig::Grbl(_) => None,
        }
    }

    /// GRBL's settings, for a GRBL controller.
    pub fn grbl(&self) -> Option<&GrblConfig> {
        match self {
            DriverConfig::Grbl(g) => Some(g),
            DriverConfig::Native { .. } => None,
        }
    }

    /// Whether its answers can be read at the next tick (`link.pipeline`): the native
    /// protocol's acks can; GRBL's driver never waits within a tick.
    pub fn can_pipeline(&self) -> bool {
        self.kind() == DriverKind::Native
    }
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
    /// The controller's driver and its settings.
    pub driver: DriverConfig,
}

impl ControllerPort {
    /// The built-in port: `path` at 115200 baud, the native driver, any identity.
    pub fn builtin(path: &str) -> ControllerPort {
        ControllerPort {
            port: path.into(),
            baud: DEFAULT_BAUD,
            answer_allowance: DEFAULT_ANSWER_ALLOWANCE,
            driver: DriverConfig::Native { identity: None },
        }
    }
}

impl ControllersSection {
    /// Both ports: the built-in ones (`/dev/ttyUSB0`, `/dev/ttyUSB1`) with this section's keys.
    pub fn resolve(&self, path: &Path, text: &str) -> Result<[ControllerPort; 2], InputError> {
        let l = Located::new(path, text);
        let mut ports = [
            ControllerPort::builtin("/dev/ttyUSB0"),
            ControllerPort::builtin("/dev/ttyUSB1"),
        ];
        for (i, (raw_c, key)) in [(&self.a, "controllers.a"), (&self.b, "controllers.b")]
            .into_iter()
            .enumerate()
        {
            let Some(r) = raw_c else { continue };
            if let Some(p) = &r.port {
                if p.get_ref().trim().is_empty() {
                    return Err(l.err(
                        p.span(),
                        &format!("{key}.port"),
                        "is empty: give a device path such as /dev/ttyUSB0".into(),
                    ));
                }
                ports[i].port = p.get_ref().clone();
            }
            ports[i].baud = int_in_or(r.baud.as_ref(), DEFAULT_BAUD, 300, 4_000_000)
                .map_err(|(s, m)| l.err(s, &format!("{key}.baud"), m))?;
            if let Some(a) = &r.answer_ms {
                let v = *a.get_ref();
                if !(v.is_finite() && (0.0..=100.0).contains(&v)) {
                    return Err(l.err(
                        a.span(),
                        &format!("{key}.answer_ms"),
                        format!("{v} is out of range: allowed 0 <= answer_ms <= 100"),
                    ));
                }
                ports[i].answer_allowance = Duration::from_secs_f64(v / 1e3);
            }
            ports[i].driver = parse_driver(&l, key, i, r)?;
        }
        self.check_distinct(&l, &ports)?;
        Ok(ports)
    }

    /// Both controllers on one port would fight over it (the second open fails on the first's
    /// exclusive lock, after a log was started): refused here, naming both keys. The same path,
    /// or two paths to the same device (a `/dev/serial/by-id` link and its `/dev/ttyUSB*`).
    fn check_distinct(
        &self,
        l: &Located<'_>,
        ports: &[ControllerPort; 2],
    ) -> Result<(), InputError> {
        let [a, b] = [&ports[0].port, &ports[1].port];
        let same_device = || match (std::fs::canonicalize(a), std::fs::canonicalize(b)) {
            (Ok(x), Ok(y)) => x == y,
            _ => false,
        };
        if a != b && !same_device() {
            return Ok(());
        }
        let span =
            |c: &Option<RawController>| c.as_ref().and_then(|r| r.port.as_ref()).map(|p| p.span());
        let (key, at, other) = match span(&self.b) {
            Some(s) => ("controllers.b.port", s, "controllers.a.port"),
            None => (
                "controllers.a.port",
                span(&self.a).unwrap_or_default(),
                "controllers.b.port",
            ),
        };
        let what = if a == b {
            "the same port"
        } else {
            "the same device"
        };
        Err(l.err(
            at,
            key,
            format!(
                "\"{}\" is {what} as {other} (\"{}\"): each controller needs its own port",
                if key.ends_with("b.port") { b } else { a },
                if key.ends_with("b.port") { a } else { b }
            ),
        ))
    }
}

/// `driver`, `axes` and `[controllers.X.grbl]` of one controller.
fn parse_driver(
    l: &Located<'_>,
    key: &str,
    index: usize,
    r: &RawController,
) -> Result<DriverConfig, InputError> {
    let err = |s: std::ops::Range<usize>, k: String, msg: String| l.err(s, &k, msg);
    let mut kind = DriverKind::Native;
    let mut identity = None;
    let mut grbl = GrblConfig::default();
    if let Some(d) = &r.driver {
        kind = match d.get_ref().as_str() {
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
        identity = Some(v.clone());
    }
    parse_axis_letters(l, key, index, r, &mut grbl)?;
    parse_grbl_table(l, key, r, &mut grbl)?;
    Ok(match kind {
        DriverKind::Native => DriverConfig::Native { identity },
        DriverKind::Grbl => DriverConfig::Grbl(grbl),
    })
}

/// `axes` of one controller: the GRBL letter each of its two axes is wired to.
fn parse_axis_letters(
    l: &Located<'_>,
    key: &str,
    index: usize,
    r: &RawController,
    grbl: &mut GrblConfig,
) -> Result<(), InputError> {
    let err = |s: std::ops::Range<usize>, k: String, msg: String| l.err(s, &k, msg);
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
                (Some(ch @ ('X' | 'Y' | 'Z')), None) => grbl.axis_letters[slot] = ch,
                _ => {
                    return Err(err(
                        letter.span(),
                        format!("{key}.axes.{}", axis.get_ref()),
                        format!("\"{l}\" is not a GRBL axis: allowed \"X\", \"Y\" or \"Z\""),
                    ));
                }
            }
        }
        if grbl.axis_letters[0] == grbl.axis_letters[1]
            && let Some((_, l)) = map.iter().next()
        {
            return Err(err(
                l.span(),
                format!("{key}.axes"),
                format!(
                    "both axes are wired to GRBL {}: give each its own letter",
                    grbl.axis_letters[0]
                ),
            ));
        }
    }
    Ok(())
}

/// `[controllers.X.grbl]`: lead, polling, lag bound and unlock.
fn parse_grbl_table(
    l: &Located<'_>,
    key: &str,
    r: &RawController,
    grbl: &mut GrblConfig,
) -> Result<(), InputError> {
    let err = |s: std::ops::Range<usize>, k: String, msg: String| l.err(s, &k, msg);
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
        grbl.lead_s = pos(&g.lead_s, "lead_s", 0.05, 5.0, grbl.lead_s)?;
        grbl.poll_hz = pos(&g.poll_hz, "poll_hz", 1.0, 50.0, grbl.poll_hz)?;
        grbl.max_lag_s = pos(&g.max_lag_s, "max_lag_s", 0.1, 60.0, grbl.max_lag_s)?;
        if let Some(u) = g.allow_unlock {
            grbl.allow_unlock = u;
        }
    }
    Ok(())
}
