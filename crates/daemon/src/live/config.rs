//! `[live]` of the platform config: where to serve the live view, if at all. The config reads
//! the file once and hands this section here.

use plan::input::InputError;
use serde::Deserialize;
use std::net::{IpAddr, Ipv4Addr, SocketAddr};
use std::path::Path;
use toml::Spanned;

/// The port of a live view given no address (Foxglove's usual WebSocket port).
pub const DEFAULT_PORT: u16 = 8765;
/// The address of a live view given none: this machine only.
pub const DEFAULT_ADDR: SocketAddr = SocketAddr::new(IpAddr::V4(Ipv4Addr::LOCALHOST), DEFAULT_PORT);
/// `[live]` as written in the platform config.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LiveSection {
    enabled: Option<bool>,
    address: Option<Spanned<String>>,
}

/// The validated `[live]` table: where to serve the live view, if at all (default: off).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LiveConfig {
    /// The address to serve on (None: no live view).
    pub addr: Option<SocketAddr>,
}

/// `ADDR` of `--live ADDR` or `[live] address`: `IP:PORT`, or a bare `PORT` on 127.0.0.1
/// (port 0: any free port, printed at start).
pub fn parse_addr(s: &str) -> Result<SocketAddr, String> {
    let s = s.trim();
    if let Ok(port) = s.parse::<u16>() {
        return Ok(SocketAddr::new(IpAddr::V4(Ipv4Addr::LOCALHOST), port));
    }
    s.parse::<SocketAddr>().map_err(|_| {
        format!("\"{s}\" is not an address: give IP:PORT (127.0.0.1:8765, [::1]:8765) or a port")
    })
}

/// Validates `[live]`: the table turns the live view on (`enabled = false` turns it off again);
/// `address` defaults to [`DEFAULT_ADDR`].
pub fn parse(raw: Option<&LiveSection>, path: &Path, text: &str) -> Result<LiveConfig, InputError> {
    let Some(raw) = raw else {
        return Ok(LiveConfig::default());
    };
    let addr = match &raw.address {
        None => DEFAULT_ADDR,
        Some(a) => parse_addr(a.get_ref())
            .map_err(|m| InputError::at(path, text, Some(a.span()), Some("live.address"), m))?,
    };
    Ok(LiveConfig {
        addr: raw.enabled.unwrap_or(true).then_some(addr),
    })
}
