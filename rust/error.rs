//! The one error type of the core. Every fallible kernel returns it; the
//! Python binding maps `Invalid` to `ValueError` and the IO kinds to `OSError`
//! subclasses, so no kernel ever needs to panic on bad input.

use std::fmt;

#[derive(Debug)]
pub enum Error {
    /// Input that violates a documented precondition (shape, range, finiteness).
    Invalid(String),
    /// A file that exists but cannot be parsed; `line` is 1-based, 0 when the
    /// problem is not tied to one line (for example a truncated binary body).
    Parse {
        path: String,
        line: usize,
        message: String,
    },
    /// The file does not exist.
    NotFound(String),
    /// Any other operating-system failure while reading or writing.
    Io {
        path: String,
        source: std::io::Error,
    },
}

pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    pub fn invalid(message: impl Into<String>) -> Self {
        Error::Invalid(message.into())
    }

    pub fn io(path: &str, source: std::io::Error) -> Self {
        if source.kind() == std::io::ErrorKind::NotFound {
            Error::NotFound(path.to_string())
        } else {
            Error::Io {
                path: path.to_string(),
                source,
            }
        }
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::Invalid(message) => f.write_str(message),
            Error::Parse {
                path,
                line,
                message,
            } if *line > 0 => write!(f, "{path}:{line}: {message}"),
            Error::Parse { path, message, .. } => write!(f, "{path}: {message}"),
            Error::NotFound(path) => write!(f, "no such file: {path}"),
            Error::Io { path, source } => write!(f, "{path}: {source}"),
        }
    }
}

impl std::error::Error for Error {}
