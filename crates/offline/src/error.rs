//! The offline tools' error.

use plan::input::InputError;
use std::path::{Path, PathBuf};

/// Why an offline tool failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum OfflineError {
    /// Bad input: a profile, a flag or a log file (the binary exits with status 2).
    #[error(transparent)]
    Input(#[from] InputError),
    /// The model refused a sea state a tool needs.
    #[error("{what}: {error}")]
    Model {
        /// What was being planned.
        what: String,
        /// The model's reason.
        error: wave::ModelError,
    },
    /// A sweep row a figure needs was refused (the model's reason, as the row holds it).
    #[error("{0}")]
    Refused(String),
    /// A file or directory cannot be written.
    #[error("cannot write {}: {error}", path.display())]
    Write {
        /// The file or directory.
        path: PathBuf,
        /// Why.
        error: std::io::Error,
    },
    /// A chart cannot be drawn.
    #[error("cannot draw {}: {message}", path.display())]
    Plot {
        /// The PNG being drawn.
        path: PathBuf,
        /// What the plotting backend said.
        message: String,
    },
}

impl From<wave::ModelError> for OfflineError {
    fn from(error: wave::ModelError) -> Self {
        OfflineError::Model {
            what: "the model".into(),
            error,
        }
    }
}

impl OfflineError {
    /// A [`OfflineError::Write`] of `path`.
    pub fn write(path: &Path) -> impl FnOnce(std::io::Error) -> OfflineError + '_ {
        move |error| OfflineError::Write {
            path: path.to_owned(),
            error,
        }
    }
}

/// The offline tools' result.
pub type Result<T> = std::result::Result<T, OfflineError>;
