//! One error type for the library. Every variant that concerns a file names it, so the CLI can
//! print a single line that tells the user which file is wrong and what to do.

use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// An input file is missing, unreadable or malformed.
    #[error("{}: {}", one_line(&path.display().to_string()), one_line(message))]
    Input { path: PathBuf, message: String },
    /// Writing an output failed.
    #[error("{}: cannot write: {}", one_line(&path.display().to_string()), one_line(&source.to_string()))]
    Output {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// Options that cannot work together, a value out of range, or outputs that would land on
    /// an input or on each other.
    #[error("{}", one_line(.0))]
    Usage(String),
    /// A valid input whose processing would exceed a limit of pamip or of the run (cells a
    /// measurement may visit, memory budget); the message says what it would need.
    #[error("{}", one_line(.0))]
    Limit(String),
    /// An encoder or decoder (Basis Universal, `intel_tex`, zstd, the PNG encoder) failed or
    /// refused data that pamip gave it; `what` names it and the output, such as `UASTC` or
    /// `KTX2 output`.
    #[error("{}: {}", one_line(what), one_line(message))]
    Encode { what: String, message: String },
    /// A broken precondition: a bug in pamip, or in a program that calls the library with
    /// what no valid run makes (an empty mip chain for a writer, a method built without the
    /// surface measure it needs). Input, however hostile, should never lead here.
    #[error("internal error: {}", one_line(.0))]
    Internal(String),
    /// The run was cancelled through its [`crate::cancel::Cancel`] token (a binding's Ctrl-C);
    /// nothing was written.
    #[error("interrupted; no partial output was left")]
    Cancelled,
}

pub type Result<T> = std::result::Result<T, Error>;

/// `s` with control characters escaped (`\n`, `\u{1b}`, ...): an error is one line, whatever
/// file names, URIs or bytes from the input it quotes.
fn one_line(s: &str) -> std::borrow::Cow<'_, str> {
    if !s.chars().any(char::is_control) {
        return s.into();
    }
    s.chars()
        .map(|c| {
            if c.is_control() {
                c.escape_default().to_string()
            } else {
                c.to_string()
            }
        })
        .collect::<String>()
        .into()
}

/// The message of a panic's payload, on one line ("unknown cause" when it is not a string).
pub fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown cause".to_string())
        .replace('\n', " ")
}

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
    pub fn encode(what: impl Into<String>, message: impl Into<String>) -> Self {
        Error::Encode {
            what: what.into(),
            message: message.into(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn errors_are_one_line_whatever_they_quote() {
        let e = Error::input("dir/a\nb.gltf", "buffer 0 (x\ny\r\u{1b}): cannot read");
        let s = e.to_string();
        assert!(!s.chars().any(char::is_control), "{s:?}");
        assert_eq!(s, "dir/a\\nb.gltf: buffer 0 (x\\ny\\r\\u{1b}): cannot read");
        assert_eq!(Error::Usage("plain".into()).to_string(), "plain");
        assert_eq!(Error::Limit("a\tb".into()).to_string(), "a\\tb");
        let e = Error::encode("UASTC", "the encoder failed:\nbadly");
        assert_eq!(e.to_string(), "UASTC: the encoder failed:\\nbadly");
        let e = Error::Internal("empty\rchain".into());
        assert_eq!(e.to_string(), "internal error: empty\\rchain");
    }
}
