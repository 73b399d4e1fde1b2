//! `[terminal]` of the platform config: where the terminal's status lines come from and the
//! silence bound. The daemon's config reads the file once and hands this section here.

use crate::feed::{Endpoint, Locator};
use plan::input::{InputError, from_toml as toml_error};
use serde::Deserialize;
use std::net::SocketAddr;
use std::path::Path;
use toml::Spanned;

/// Default silence bound, s.
pub const DEFAULT_SILENCE_S: f64 = 1.0;
/// Longest silence bound accepted, s.
pub const MAX_SILENCE_S: f64 = 60.0;
/// Default baud rate of a serial status line.
pub const DEFAULT_TERMINAL_BAUD: u32 = 115_200;
/// Where the status lines come from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum TerminalInput {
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

/// The validated `[terminal]` table.
#[derive(Debug, Clone, PartialEq)]
pub struct TerminalConfig {
    /// Where the status lines come from.
    pub input: TerminalInput,
    /// A silence longer than this is [`format::LinkState::Unknown`], s.
    pub silence_s: f64,
}

#[derive(Debug, Deserialize)]
struct Doc {
    terminal: Option<Spanned<TerminalSection>>,
}

/// `[terminal]` of the platform config as written (validated by [`TerminalConfig::from_section`]).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TerminalSection {
    udp: Option<Spanned<String>>,
    port: Option<Spanned<String>>,
    baud: Option<Spanned<i64>>,
    silence_s: Option<Spanned<f64>>,
}

impl TerminalConfig {
    /// Reads the `[terminal]` table of the platform config `text` (read from `file`): `Ok(None)`
    /// when there is none. Keys: `udp = "IP:PORT"` (listen) or `port` with `baud` (default
    /// 115200), exactly one; `silence_s` (default 1, 0 < silence_s <= 60). Errors name the
    /// file, line, column, key and allowed values.
    pub fn from_toml(file: &Path, text: &str) -> Result<Option<TerminalConfig>, InputError> {
        let doc: Doc = toml::from_str(text).map_err(|e| toml_error(file, text, &e))?;
        doc.terminal
            .map(|raw| TerminalConfig::from_section(&raw, file, text))
            .transpose()
    }

    /// The `[terminal]` table as the platform config's one parse read it (`text`, from `file`),
    /// validated as [`TerminalConfig::from_toml`] says.
    pub fn from_section(
        raw: &Spanned<TerminalSection>,
        file: &Path,
        text: &str,
    ) -> Result<TerminalConfig, InputError> {
        let span = raw.span();
        let raw = raw.get_ref();
        let at = Locator {
            file,
            text,
            table: "terminal",
        };
        let input = match at.endpoint(&raw.udp, &raw.port, &raw.baud, DEFAULT_TERMINAL_BAUD)? {
            Some(Endpoint::Udp(a)) => TerminalInput::Udp(a),
            Some(Endpoint::Serial { port, baud }) => TerminalInput::Serial { port, baud },
            None => {
                return Err(at.err(
                    Some(span),
                    "udp",
                    "give udp = \"IP:PORT\" (where to listen) or port = \"/dev/...\" with baud",
                ));
            }
        };
        let silence_s = at.above(
            &raw.silence_s,
            "silence_s",
            DEFAULT_SILENCE_S,
            0.0,
            MAX_SILENCE_S,
        )?;
        Ok(TerminalConfig { input, silence_s })
    }
}
