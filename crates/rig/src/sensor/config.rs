//! `[sensor]` of the platform config: where the motion sensor's records come from, their
//! format, the sensor's latency and rate, the silence bound, the mount (`[sensor.mount]`) and,
//! for a simulation, the virtual sensor (`[sensor.sim]`). The daemon's config reads the file
//! once and hands this section here with the axes' neutral positions.
//!
//! ```toml
//! [sensor]
//! port = "/dev/ttyUSB3"       # or udp = "127.0.0.1:10112" (where the daemon listens)
//! baud = 9600                 # default per format: tss1 9600, pashr 38400, witmotion 9600
//! format = "tss1"             # tss1 | pashr | witmotion
//! latency_ms = 0              # the sensor's own latency, 0 ..= 10000
//! rate_hz = 20                # expected rate, 0 < rate_hz <= 200 (witmotion default 10)
//! silent_ms = 1000            # silence bound (a warning), 0 < silent_ms <= 60000
//! silent_is_fault = false     # a silence past the bound is a fault
//!
//! [sensor.mount]              # axes not named keep their default
//! swing = { quantity = "roll", sign = 1, zero_deg = 0 }
//! rotary = { quantity = "heading", sign = -1 }
//! lift = { quantity = "heave", zero_mm = 0 }
//! level = { quantity = "none" }
//!
//! [sensor.sim]                # simulation only
//! noise_deg = 0.01            # 1 sigma, angles
//! noise_mm = 0.1              # 1 sigma, heave
//! bias_deg = 0
//! bias_mm = 0
//! quantum_deg = 0             # beyond the format's own resolution
//! quantum_mm = 0
//! rate_hz = 20                # default: [sensor] rate_hz
//! latency_ms = 0              # default: [sensor] latency_ms
//! seed = 1
//! ```
//!
//! `[sensor.divergence]` is the daemon's (its divergence monitor): [`SensorSection`] carries it
//! through, typed by the caller, and this module does not look at it.

use super::mount::{AxisMount, Mount, Quantity, default_axis, fits};
use crate::feed::{Endpoint, Locator};
use format::SensorFormat;
use format::axes::{AxisId, PerAxis};
use plan::input::{InputError, from_toml as toml_error};
use serde::Deserialize;
use std::net::SocketAddr;
use std::path::Path;
use toml::Spanned;

/// Highest rate accepted, Hz.
pub const MAX_RATE_HZ: f64 = 200.0;
/// Longest latency accepted, ms.
pub const MAX_LATENCY_MS: f64 = 10_000.0;
/// Default silence bound, ms.
pub const DEFAULT_SILENT_MS: f64 = 1000.0;
/// Longest silence bound accepted, ms.
pub const MAX_SILENT_MS: f64 = 60_000.0;
/// Seed of the virtual sensor's noise when `[sensor.sim]` gives none.
pub const DEFAULT_SIM_SEED: u64 = 1;

/// Bits on the wire per byte of a serial line (start, 8 data, stop).
const BITS_PER_BYTE: f64 = 10.0;

/// A format's defaults and wire cost.
pub fn default_baud(format: SensorFormat) -> u32 {
    match format {
        SensorFormat::Tss1 | SensorFormat::Witmotion => 9600,
        SensorFormat::Pashr => 38_400,
    }
}

/// The expected rate when `[sensor]` gives none, Hz (WitMotion's factory rate is 10 Hz).
pub fn default_rate_hz(format: SensorFormat) -> f64 {
    match format {
        SensorFormat::Witmotion => 10.0,
        SensorFormat::Tss1 | SensorFormat::Pashr => 20.0,
    }
}

/// The longest record of one sample, bytes: TSS1 27, PASHR 74, WitMotion's three packets 33.
pub fn sample_bytes(format: SensorFormat) -> usize {
    match format {
        SensorFormat::Tss1 => super::tss1::RECORD_LEN,
        SensorFormat::Pashr => 74,
        SensorFormat::Witmotion => 3 * super::witmotion::PACKET_LEN,
    }
}

/// Where the records come from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum SensorEndpoint {
    /// UDP datagrams received on this address.
    Udp(SocketAddr),
    /// A serial port.
    Serial {
        /// Device path.
        port: String,
        /// Baud rate.
        baud: u32,
    },
}

/// The virtual sensor's parameters (`[sensor.sim]`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorSim {
    /// Noise on angles, deg, 1 sigma.
    pub noise_deg: f64,
    /// Noise on heave, mm, 1 sigma.
    pub noise_mm: f64,
    /// Bias on angles, deg.
    pub bias_deg: f64,
    /// Bias on heave, mm.
    pub bias_mm: f64,
    /// Quantum of angles, deg (0: none beyond the format's).
    pub quantum_deg: f64,
    /// Quantum of heave, mm (0: none beyond the format's).
    pub quantum_mm: f64,
    /// Samples per second, Hz.
    pub rate_hz: f64,
    /// Latency from observation to the record on the wire, ms.
    pub latency_ms: f64,
    /// Seed of the noise.
    pub seed: u64,
}

impl SensorSim {
    /// An ideal sensor at `rate_hz`: no noise, bias, quantum or latency.
    pub fn ideal(rate_hz: f64) -> SensorSim {
        SensorSim {
            noise_deg: 0.0,
            noise_mm: 0.0,
            bias_deg: 0.0,
            bias_mm: 0.0,
            quantum_deg: 0.0,
            quantum_mm: 0.0,
            rate_hz,
            latency_ms: 0.0,
            seed: DEFAULT_SIM_SEED,
        }
    }
}

/// The validated `[sensor]` table.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorConfig {
    /// Where the records come from.
    pub input: SensorEndpoint,
    /// Their format.
    pub format: SensorFormat,
    /// The sensor's own latency, ms: a record describes the plate this long before it arrived.
    pub latency_ms: f64,
    /// The expected rate, Hz.
    pub rate_hz: f64,
    /// A silence longer than this is a warning (or a fault), ms.
    pub silent_ms: f64,
    /// A silence past the bound is a fault.
    pub silent_is_fault: bool,
    /// The mount.
    pub mount: Mount,
    /// The virtual sensor's parameters, if `[sensor.sim]` is given.
    pub sim: Option<SensorSim>,
}

#[derive(Debug, Deserialize)]
struct Doc {
    sensor: Option<Spanned<SensorSection>>,
}

/// `[sensor]` of the platform config as written (validated by [`SensorConfig::from_section`]).
/// `D` is the type of `[sensor.divergence]`, which belongs to the caller (the daemon's
/// divergence monitor) and is not looked at here; any table is accepted by default.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, bound(deserialize = "D: Deserialize<'de>"))]
pub struct SensorSection<D = toml::Value> {
    udp: Option<Spanned<String>>,
    port: Option<Spanned<String>>,
    baud: Option<Spanned<i64>>,
    format: Option<Spanned<String>>,
    latency_ms: Option<Spanned<f64>>,
    rate_hz: Option<Spanned<f64>>,
    silent_ms: Option<Spanned<f64>>,
    silent_is_fault: Option<bool>,
    mount: Option<RawMount>,
    sim: Option<RawSim>,
    /// `[sensor.divergence]`, for the caller to read.
    pub divergence: Option<D>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawMount {
    level: Option<Spanned<RawAxis>>,
    lift: Option<Spanned<RawAxis>>,
    swing: Option<Spanned<RawAxis>>,
    rotary: Option<Spanned<RawAxis>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawAxis {
    quantity: Option<Spanned<String>>,
    sign: Option<Spanned<i64>>,
    zero_deg: Option<Spanned<f64>>,
    zero_mm: Option<Spanned<f64>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSim {
    noise_deg: Option<Spanned<f64>>,
    noise_mm: Option<Spanned<f64>>,
    bias_deg: Option<Spanned<f64>>,
    bias_mm: Option<Spanned<f64>>,
    quantum_deg: Option<Spanned<f64>>,
    quantum_mm: Option<Spanned<f64>>,
    rate_hz: Option<Spanned<f64>>,
    latency_ms: Option<Spanned<f64>>,
    seed: Option<Spanned<i64>>,
}

impl SensorConfig {
    /// Reads the `[sensor]` table of the platform config `text` (read from `file`): `Ok(None)`
    /// when there is none. `neutral` holds the axes' neutral positions (m or rad) the mount's
    /// offsets are taken from. Keys and ranges: the module docs. Errors name the file, line,
    /// column, key and allowed values.
    pub fn from_toml(
        file: &Path,
        text: &str,
        neutral: PerAxis<f64>,
    ) -> Result<Option<SensorConfig>, InputError> {
        let doc: Doc = toml::from_str(text).map_err(|e| toml_error(file, text, &e))?;
        doc.sensor
            .map(|raw| SensorConfig::from_section(&raw, file, text, neutral))
            .transpose()
    }

    /// The `[sensor]` table as the platform config's one parse read it (`text`, from `file`),
    /// validated as [`SensorConfig::from_toml`] says.
    pub fn from_section<D>(
        raw: &Spanned<SensorSection<D>>,
        file: &Path,
        text: &str,
        neutral: PerAxis<f64>,
    ) -> Result<SensorConfig, InputError> {
        let span = raw.span();
        let raw = raw.get_ref();
        let at = Locator {
            file,
            text,
            table: "sensor",
        };
        let names = "one of \"tss1\", \"pashr\", \"witmotion\"";
        let format = match &raw.format {
            None => return Err(at.err(Some(span), "format", format!("is missing: give {names}"))),
            Some(f) => SensorFormat::from_name(f.get_ref().trim()).ok_or_else(|| {
                at.err(
                    Some(f.span()),
                    "format",
                    format!("{:?} is not a format: {names}", f.get_ref()),
                )
            })?,
        };
        let input = match at.endpoint(&raw.udp, &raw.port, &raw.baud, default_baud(format))? {
            Some(Endpoint::Udp(a)) => SensorEndpoint::Udp(a),
            Some(Endpoint::Serial { port, baud }) => SensorEndpoint::Serial { port, baud },
            None => {
                return Err(at.err(
                    Some(span),
                    "udp",
                    "give udp = \"IP:PORT\" (where to listen) or port = \"/dev/...\" with baud",
                ));
            }
        };
        let rate_hz = at.above(
            &raw.rate_hz,
            "rate_hz",
            default_rate_hz(format),
            0.0,
            MAX_RATE_HZ,
        )?;
        line_carries(&at, raw, span.clone(), &input, format, rate_hz)?;
        let latency_ms = at.number(&raw.latency_ms, "latency_ms", 0.0, 0.0, MAX_LATENCY_MS)?;
        let silent_ms = at.above(
            &raw.silent_ms,
            "silent_ms",
            DEFAULT_SILENT_MS,
            0.0,
            MAX_SILENT_MS,
        )?;
        let mount = mount(&at, raw.mount.as_ref(), format, neutral)?;
        let sim = raw
            .sim
            .as_ref()
            .map(|s| sim(&at, s, rate_hz, latency_ms))
            .transpose()?;
        Ok(SensorConfig {
            input,
            format,
            latency_ms,
            rate_hz,
            silent_ms,
            silent_is_fault: raw.silent_is_fault.unwrap_or(false),
            mount,
            sim,
        })
    }
}

/// On a serial port, whether the line carries `rate_hz` records of `format`: rate x record
/// bytes x 10 bits <= baud.
fn line_carries<D>(
    at: &Locator<'_>,
    raw: &SensorSection<D>,
    table: std::ops::Range<usize>,
    input: &SensorEndpoint,
    format: SensorFormat,
    rate_hz: f64,
) -> Result<(), InputError> {
    let SensorEndpoint::Serial { baud, .. } = input else {
        return Ok(());
    };
    let bits = sample_bytes(format) as f64 * BITS_PER_BYTE;
    let need = rate_hz * bits;
    if need <= f64::from(*baud) {
        return Ok(());
    }
    let span = raw
        .rate_hz
        .as_ref()
        .map(Spanned::span)
        .or(raw.baud.as_ref().map(Spanned::span))
        .unwrap_or(table);
    Err(at.err(
        Some(span),
        "rate_hz",
        format!(
            "{rate_hz} Hz of {format} needs {need:.0} bit/s, more than baud = {baud} carries: allowed rate_hz <= {:.1}",
            f64::from(*baud) / bits
        ),
    ))
}

fn mount(
    at: &Locator<'_>,
    raw: Option<&RawMount>,
    format: SensorFormat,
    neutral: PerAxis<f64>,
) -> Result<Mount, InputError> {
    let mut m = Mount::default_for(format, neutral);
    let Some(raw) = raw else { return Ok(m) };
    for (axis, r) in [
        (AxisId::Level, &raw.level),
        (AxisId::Lift, &raw.lift),
        (AxisId::Swing, &raw.swing),
        (AxisId::Rotary, &raw.rotary),
    ] {
        if let Some(r) = r {
            m.axes[axis] = axis_mount(at, r, axis, format)?;
        }
    }
    Ok(m)
}

fn axis_mount(
    at: &Locator<'_>,
    raw: &Spanned<RawAxis>,
    axis: AxisId,
    format: SensorFormat,
) -> Result<Option<AxisMount>, InputError> {
    let key = |k: &str| format!("mount.{axis}.{k}");
    let r = raw.get_ref();
    let default = default_axis(format, axis);
    let quantity = match &r.quantity {
        Some(q) if q.get_ref() == "none" => return Ok(None),
        Some(q) => named_quantity(at, q, axis, format)?,
        None => match default {
            Some((q, _)) => q,
            None => {
                return Err(at.err(
                    Some(raw.span()),
                    &key("quantity"),
                    format!("{axis} has no default with {format}: give quantity"),
                ));
            }
        },
    };
    let sign = match &r.sign {
        None => default.filter(|d| d.0 == quantity).map_or(1.0, |d| d.1),
        Some(s) if *s.get_ref() == 1 || *s.get_ref() == -1 => *s.get_ref() as f64,
        Some(s) => {
            return Err(at.err(
                Some(s.span()),
                &key("sign"),
                format!("{} is not allowed: 1 or -1", s.get_ref()),
            ));
        }
    };
    Ok(Some(AxisMount {
        quantity,
        sign,
        zero: zero(at, r, axis, quantity)?,
    }))
}

/// The quantity `q` names, if the format carries it and it can measure `axis`.
fn named_quantity(
    at: &Locator<'_>,
    q: &Spanned<String>,
    axis: AxisId,
    format: SensorFormat,
) -> Result<Quantity, InputError> {
    let key = format!("mount.{axis}.quantity");
    let found = Quantity::from_name(q.get_ref()).ok_or_else(|| {
        at.err(
            Some(q.span()),
            &key,
            format!(
                "{:?} is not a quantity: one of \"roll\", \"pitch\", \"heading\" (or \"yaw\"), \"heave\", \"none\"",
                q.get_ref()
            ),
        )
    })?;
    if !super::carries(format, found) {
        return Err(at.err(
            Some(q.span()),
            &key,
            format!("{format} carries no {}", found.name()),
        ));
    }
    if !fits(axis, found) {
        let want = if found.is_angle() {
            "an angular axis (swing, rotary)"
        } else {
            "a linear axis (level, lift)"
        };
        return Err(at.err(
            Some(q.span()),
            &key,
            format!("{} measures {want}, not {axis}", found.name()),
        ));
    }
    Ok(found)
}

/// The axis's zero, SI: `zero_deg` for an angle, `zero_mm` for heave (the other refused).
fn zero(
    at: &Locator<'_>,
    r: &RawAxis,
    axis: AxisId,
    quantity: Quantity,
) -> Result<f64, InputError> {
    let key = |k: &str| format!("mount.{axis}.{k}");
    let angle = quantity.is_angle();
    let (given, wrong, right, other) = if angle {
        (&r.zero_deg, &r.zero_mm, "zero_deg", "zero_mm")
    } else {
        (&r.zero_mm, &r.zero_deg, "zero_mm", "zero_deg")
    };
    if let Some(w) = wrong {
        let what = if angle { "an angle" } else { "a length" };
        return Err(at.err(
            Some(w.span()),
            &key(other),
            format!("{} is {what}: give {right}", quantity.name()),
        ));
    }
    Ok(if angle {
        at.number(given, &key(right), 0.0, -360.0, 360.0)?
            .to_radians()
    } else {
        at.number(given, &key(right), 0.0, -100_000.0, 100_000.0)? / 1000.0
    })
}

fn sim(
    at: &Locator<'_>,
    r: &RawSim,
    rate_hz: f64,
    latency_ms: f64,
) -> Result<SensorSim, InputError> {
    let seed = match &r.seed {
        None => DEFAULT_SIM_SEED,
        Some(s) => u64::try_from(*s.get_ref()).map_err(|_| {
            at.err(
                Some(s.span()),
                "sim.seed",
                format!("{} is out of range: allowed 0 to 2^63-1", s.get_ref()),
            )
        })?,
    };
    Ok(SensorSim {
        noise_deg: at.number(&r.noise_deg, "sim.noise_deg", 0.0, 0.0, 10.0)?,
        noise_mm: at.number(&r.noise_mm, "sim.noise_mm", 0.0, 0.0, 1000.0)?,
        bias_deg: at.number(&r.bias_deg, "sim.bias_deg", 0.0, -90.0, 90.0)?,
        bias_mm: at.number(&r.bias_mm, "sim.bias_mm", 0.0, -1000.0, 1000.0)?,
        quantum_deg: at.number(&r.quantum_deg, "sim.quantum_deg", 0.0, 0.0, 10.0)?,
        quantum_mm: at.number(&r.quantum_mm, "sim.quantum_mm", 0.0, 0.0, 1000.0)?,
        rate_hz: at.above(&r.rate_hz, "sim.rate_hz", rate_hz, 0.0, MAX_RATE_HZ)?,
        latency_ms: at.number(
            &r.latency_ms,
            "sim.latency_ms",
            latency_ms,
            0.0,
            MAX_LATENCY_MS,
        )?,
        seed,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn neutral() -> PerAxis<f64> {
        PerAxis([0.2, 0.0375, 0.0, 0.0])
    }

    fn cfg(text: &str) -> Result<Option<SensorConfig>, InputError> {
        SensorConfig::from_toml(Path::new("p.toml"), text, neutral())
    }

    fn err(text: &str) -> InputError {
        cfg(text).expect_err("refused")
    }

    #[test]
    fn minimal_sections_take_the_defaults() {
        assert_eq!(cfg("[feed]\n"), Ok(None));
        let c = cfg("[sensor]\nudp = \"127.0.0.1:10112\"\nformat = \"pashr\"\n")
            .expect("ok")
            .expect("table");
        assert_eq!(
            c.input,
            SensorEndpoint::Udp("127.0.0.1:10112".parse().expect("addr"))
        );
        assert_eq!(
            (c.rate_hz, c.latency_ms, c.silent_ms, c.silent_is_fault),
            (20.0, 0.0, 1000.0, false)
        );
        assert_eq!(c.mount, Mount::default_for(SensorFormat::Pashr, neutral()));
        assert_eq!(c.sim, None);
        let c = cfg("[sensor]\nport = \"/dev/ttyUSB3\"\nformat = \"witmotion\"\n")
            .expect("ok")
            .expect("table");
        assert_eq!(
            c.input,
            SensorEndpoint::Serial {
                port: "/dev/ttyUSB3".into(),
                baud: 9600
            }
        );
        assert_eq!(c.rate_hz, 10.0);
    }

    #[test]
    fn mount_and_sim() {
        let c = cfg(concat!(
            "[sensor]\nudp = \"127.0.0.1:1\"\nformat = \"pashr\"\nrate_hz = 50\nlatency_ms = 5\n",
            "[sensor.mount]\nswing = { sign = -1, zero_deg = 0.5 }\nlevel = { quantity = \"none\" }\n",
            "rotary = { quantity = \"yaw\" }\nlift = { zero_mm = 3 }\n",
            "[sensor.sim]\nnoise_deg = 0.01\nseed = 7\n",
        ))
        .expect("ok")
        .expect("table");
        let swing = c.mount.axes[AxisId::Swing].expect("swing");
        assert_eq!((swing.quantity, swing.sign), (Quantity::Roll, -1.0));
        assert!((swing.zero - 0.5f64.to_radians()).abs() < 1e-15);
        assert_eq!(c.mount.axes[AxisId::Rotary].map(|a| a.sign), Some(-1.0));
        assert!((c.mount.axes[AxisId::Lift].expect("lift").zero - 0.003).abs() < 1e-15);
        let sim = c.sim.expect("sim");
        assert_eq!(
            (sim.noise_deg, sim.rate_hz, sim.latency_ms, sim.seed),
            (0.01, 50.0, 5.0, 7)
        );
    }

    #[test]
    fn located_errors() {
        let e = err("[sensor]\nudp = \"127.0.0.1:1\"\n");
        assert_eq!(e.key.as_deref(), Some("sensor.format"));
        let e = err("[sensor]\nudp = \"127.0.0.1:1\"\nformat = \"nmea\"\n");
        assert_eq!(
            (e.line_col.map(|l| l.0), e.key.as_deref()),
            (Some(3), Some("sensor.format"))
        );
        assert!(e.message.contains("tss1"), "{e}");
        let e = err("[sensor]\nformat = \"tss1\"\n");
        assert!(e.message.contains("udp"), "{e}");
        let e = err(
            "[sensor]\nudp = \"127.0.0.1:1\"\nformat = \"tss1\"\n[sensor.mount]\nrotary = { quantity = \"heading\" }\n",
        );
        assert_eq!(
            (e.line_col.map(|l| l.0), e.key.as_deref()),
            (Some(5), Some("sensor.mount.rotary.quantity"))
        );
        assert!(e.message.contains("tss1 carries no heading"), "{e}");
        let e = err(
            "[sensor]\nudp = \"127.0.0.1:1\"\nformat = \"tss1\"\n[sensor.mount]\nlift = { quantity = \"roll\" }\n",
        );
        assert!(e.message.contains("angular axis"), "{e}");
        let e = err(
            "[sensor]\nudp = \"127.0.0.1:1\"\nformat = \"tss1\"\n[sensor.mount]\nswing = { sign = 2 }\n",
        );
        assert!(e.message.contains("1 or -1"), "{e}");
        let e = err(
            "[sensor]\nudp = \"127.0.0.1:1\"\nformat = \"tss1\"\n[sensor.mount]\nswing = { zero_mm = 2 }\n",
        );
        assert_eq!(e.key.as_deref(), Some("sensor.mount.swing.zero_mm"));
        let e = err(
            "[sensor]\nudp = \"127.0.0.1:1\"\nformat = \"tss1\"\n[sensor.mount]\nlevel = { sign = 1 }\n",
        );
        assert!(e.message.contains("no default"), "{e}");
        let e = err("[sensor]\nudp = \"127.0.0.1:1\"\nformat = \"tss1\"\nsilent_ms = 0\n");
        assert_eq!(
            (e.line_col, e.key.as_deref()),
            (Some((4, 13)), Some("sensor.silent_ms"))
        );
        let e = err("[sensor]\nport = \"/dev/x\"\nbaud = 4800\nformat = \"pashr\"\nrate_hz = 20\n");
        assert_eq!(
            (e.line_col.map(|l| l.0), e.key.as_deref()),
            (Some(5), Some("sensor.rate_hz"))
        );
        assert!(e.message.contains("rate_hz <= 6.5"), "{e}");
        let e = err(
            "[sensor]\nudp = \"127.0.0.1:1\"\nformat = \"tss1\"\n[sensor.sim]\nnoise_deg = -1\n",
        );
        assert_eq!(e.key.as_deref(), Some("sensor.sim.noise_deg"));
        assert!(cfg("[sensor]\nudp = \"127.0.0.1:1\"\nformat = \"tss1\"\n[sensor.divergence]\nhold_s = 1\n").is_ok());
        let e = err("[sensor]\nudp = \"127.0.0.1:1\"\nformat = \"tss1\"\nbogus = 1\n");
        assert_eq!(e.line_col.map(|l| l.0), Some(4));
    }
}
