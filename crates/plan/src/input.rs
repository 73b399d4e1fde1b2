//! Errors in the user's input files: every one names the file, line, column and key, and maps
//! to exit status 2.

use std::fmt;
use std::ops::Range;
use std::path::{Path, PathBuf};
use stepper::axis::MicrostepDivision;
use toml::Spanned;

/// A bad command-line value (exit status 2); it names the option, not a file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct CommandLineError(String);

impl CommandLineError {
    /// An error saying `message`.
    pub fn new(message: impl Into<String>) -> Self {
        CommandLineError(message.into())
    }
}

/// A problem in an input file, located.
#[derive(Debug, Clone, PartialEq)]
pub struct InputError {
    /// The file.
    pub file: PathBuf,
    /// 1-based line and column of the offending value, when the file has one.
    pub line_col: Option<(usize, usize)>,
    /// Dotted key path (`ship.roll.damping`), when the problem is about one key.
    pub key: Option<String>,
    /// What is wrong and what is allowed.
    pub message: String,
}

impl InputError {
    /// An error at byte span `span` of `text`.
    pub fn at(
        file: &Path,
        text: &str,
        span: Option<Range<usize>>,
        key: Option<&str>,
        message: impl Into<String>,
    ) -> Self {
        InputError {
            file: file.to_path_buf(),
            line_col: span.map(|s| line_col(text, s.start)),
            key: key.map(str::to_owned),
            message: message.into(),
        }
    }

    /// An error about a file as a whole (it cannot be read).
    pub fn file(file: &Path, message: impl Into<String>) -> Self {
        InputError {
            file: file.to_path_buf(),
            line_col: None,
            key: None,
            message: message.into(),
        }
    }
}

impl fmt::Display for InputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        if let Some((l, c)) = self.line_col {
            write!(f, ":{l}:{c}")?;
        }
        f.write_str(": ")?;
        if let Some(k) = &self.key {
            write!(f, "{k}: ")?;
        }
        f.write_str(&self.message)
    }
}

impl std::error::Error for InputError {}

/// 1-based line and column (in characters) of byte offset `at` in `text`.
pub fn line_col(text: &str, at: usize) -> (usize, usize) {
    let at = at.min(text.len());
    let before = &text[..text.floor_char_boundary(at)];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}

/// Turns a TOML parse or type error into an [`InputError`], keeping toml's own message (which
/// names the expected values) and naming the key found at the error's position.
pub fn from_toml(file: &Path, text: &str, e: &toml::de::Error) -> InputError {
    let key = e.span().and_then(|s| key_at(text, s.start));
    InputError::at(
        file,
        text,
        e.span(),
        key.as_deref(),
        plain_type_words(e.message().trim()),
    )
}

/// serde's type words in a user's words: `invalid type: string "fast", expected f64` becomes
/// `expected a number, got the string "fast"` (a lab engineer writing TOML has no reason to
/// know what an `f64` is).
pub fn plain_type_words(message: &str) -> String {
    const TYPES: [(&str, &str); 12] = [
        ("f64", "a number"),
        ("f32", "a number"),
        ("i64", "a whole number"),
        ("i32", "a whole number"),
        ("u64", "a whole number >= 0"),
        ("u32", "a whole number >= 0"),
        ("u16", "a whole number >= 0"),
        ("u8", "a whole number >= 0"),
        ("usize", "a whole number >= 0"),
        ("a boolean", "true or false"),
        ("a string", "a quoted string"),
        ("a sequence", "an array [..]"),
    ];
    let mut out = message.to_owned();
    if let Some(rest) = message.strip_prefix("invalid type: ")
        && let Some((got, expected)) = rest.split_once(", expected ")
    {
        let expected = TYPES
            .iter()
            .find(|(t, _)| *t == expected)
            .map_or(expected, |(_, w)| w);
        let got = match got.split_once(' ') {
            Some((kind, value)) => format!("the {kind} {value}"),
            None => format!(
                "{} {got}",
                if got.starts_with(['a', 'e', 'i', 'o', 'u']) {
                    "an"
                } else {
                    "a"
                }
            ),
        };
        out = format!("expected {expected}, got {got}");
    }
    out
}

/// The table a `[table]` header line names (`[ship.roll]   # comment` gives `ship.roll`): the
/// text between the bracket and the first `]`, trimmed; None for any other line (an array of
/// tables `[[...]]` included).
fn table_header(line: &str) -> Option<String> {
    let t = line.trim_start();
    if t.starts_with("[[") {
        return None;
    }
    let inner = t.strip_prefix('[')?;
    let end = inner.find(']')?;
    Some(inner[..end].trim().to_owned())
}

/// The dotted key whose line holds byte offset `at`: the last `[table]` header above it plus the
/// bare key before `=` on that line (good for the plain layout profiles use; a comment after a
/// header or a key is not part of it).
pub fn key_at(text: &str, at: usize) -> Option<String> {
    let at = text.floor_char_boundary(at.min(text.len()));
    let line_start = text[..at].rfind('\n').map_or(0, |i| i + 1);
    let line_end = text[at..].find('\n').map_or(text.len(), |i| at + i);
    let line = &text[line_start..line_end];
    let table = text[..line_start].lines().rev().find_map(table_header);
    let t = line.trim();
    let bare = if t.starts_with('[') {
        None
    } else {
        t.split(['=', '#'])
            .next()
            .map(str::trim)
            .filter(|k| !k.is_empty())
    };
    let table = if t.starts_with('[') {
        table_header(line).or(table)
    } else {
        table
    };
    match (table, bare) {
        (Some(t), Some(k)) => Some(format!("{t}.{k}")),
        (None, Some(k)) => Some(k.to_owned()),
        (Some(t), None) => Some(t),
        (None, None) => None,
    }
}

/// A number a file may give: its value (or `default` when the key is absent) if it is finite,
/// else where it is and why it is refused. Profile and config both check numbers with it.
pub fn finite_or(
    v: Option<&toml::Spanned<f64>>,
    default: f64,
) -> Result<f64, (Range<usize>, String)> {
    match v {
        None => Ok(default),
        Some(s) if s.get_ref().is_finite() => Ok(*s.get_ref()),
        Some(s) => Err((s.span(), format!("{} is not a finite number", s.get_ref()))),
    }
}

/// As [`finite_or`], for a number that must also be > 0.
pub fn positive_or(
    v: Option<&toml::Spanned<f64>>,
    default: f64,
) -> Result<f64, (Range<usize>, String)> {
    match v {
        Some(s) if !(s.get_ref().is_finite() && *s.get_ref() > 0.0) => Err((
            s.span(),
            format!("{} is out of range: allowed > 0", s.get_ref()),
        )),
        _ => finite_or(v, default),
    }
}

/// An optional integer key within `lo ..= hi`, or `default` when absent; the error is the
/// value's span and the message (`allowed lo..=hi`), for the caller to locate.
pub fn int_in_or(
    v: Option<&toml::Spanned<i64>>,
    default: u32,
    lo: i64,
    hi: i64,
) -> Result<u32, (Range<usize>, String)> {
    match v {
        None => Ok(default),
        Some(s) if (lo..=hi).contains(s.get_ref()) => Ok(*s.get_ref() as u32),
        Some(s) => Err((
            s.span(),
            format!("{} is out of range: allowed {lo} to {hi}", s.get_ref()),
        )),
    }
}

/// Where a section came from, for located errors and the range checks every key shares.
pub struct Located<'a> {
    path: &'a Path,
    text: &'a str,
}

impl<'a> Located<'a> {
    /// Errors in `text`, read from `path`.
    pub fn new(path: &'a Path, text: &'a str) -> Located<'a> {
        Located { path, text }
    }

    /// The error at span `s` of key `key` (dotted, from the file's root).
    pub fn err(&self, s: Range<usize>, key: &str, msg: String) -> InputError {
        InputError::at(self.path, self.text, Some(s), Some(key), msg)
    }

    /// An optional number > 0, or `default` when absent ([`positive_or`]).
    pub fn positive(
        &self,
        v: &Option<Spanned<f64>>,
        key: &str,
        default: f64,
    ) -> Result<f64, InputError> {
        positive_or(v.as_ref(), default).map_err(|(s, m)| self.err(s, key, m))
    }

    /// An optional finite number, or `default` when absent ([`finite_or`]).
    pub fn finite(
        &self,
        v: &Option<Spanned<f64>>,
        key: &str,
        default: f64,
    ) -> Result<f64, InputError> {
        finite_or(v.as_ref(), default).map_err(|(s, m)| self.err(s, key, m))
    }

    /// An optional microstep division, one of the drivers' ([`MicrostepDivision`]).
    pub fn division(
        &self,
        v: &Option<Spanned<i64>>,
        key: &str,
        default: MicrostepDivision,
    ) -> Result<MicrostepDivision, InputError> {
        match v {
            None => Ok(default),
            Some(s) => u32::try_from(*s.get_ref())
                .ok()
                .and_then(|d| MicrostepDivision::new(d).ok())
                .ok_or_else(|| {
                    self.err(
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
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn key_at_leaves_comments_out() {
        let text = "[ship.roll]   # the paper's roll: T = 4 s\ndampng = 0.06 # typo\n";
        let at = text.find("dampng").unwrap_or_default();
        assert_eq!(key_at(text, at).as_deref(), Some("ship.roll.dampng"));
        assert_eq!(key_at(text, 1).as_deref(), Some("ship.roll"));
        assert_eq!(table_header("[[x]]"), None);
        assert_eq!(table_header("  [ sea ] # c"), Some("sea".into()));
    }
}
