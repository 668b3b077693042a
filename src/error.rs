//! One error type for the library. Every variant that concerns a file names it, so the CLI can
//! print a single line that tells the user which file is wrong and what to do.

use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// An input file is missing, unreadable or malformed.
    #[error("{}: {message}", path.display())]
    Input { path: PathBuf, message: String },
    /// Writing an output failed.
    #[error("{}: cannot write: {source}", path.display())]
    Output {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// Options that cannot work together, or a value out of range.
    #[error("{0}")]
    Usage(String),
    /// A valid input whose processing would exceed a limit of pamip or of the run (cells a
    /// measurement may visit, memory budget); the message says what it would need.
    #[error("{0}")]
    Limit(String),
}

pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    pub fn input(path: impl AsRef<Path>, message: impl Into<String>) -> Self {
        Error::Input {
            path: path.as_ref().to_path_buf(),
            message: message.into(),
        }
    }
    pub fn output(path: impl AsRef<Path>, source: std::io::Error) -> Self {
        Error::Output {
            path: path.as_ref().to_path_buf(),
            source,
        }
    }
}
