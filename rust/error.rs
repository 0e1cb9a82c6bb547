//! The one error type of the core. Every fallible kernel returns it; the
//! Python binding maps `Invalid` to `ValueError`, `TooLarge` to
//! `MemoryError` and the IO kinds to `OSError` subclasses, so no kernel ever
//! needs to panic or abort on bad input.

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
    /// An output whose size overflows or cannot be allocated: reported
    /// instead of aborting the process, as a failed allocation would.
    TooLarge(String),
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
            Error::Invalid(message) | Error::TooLarge(message) => f.write_str(message),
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

/// `a * b` for a size computed from arguments, or `Error::TooLarge`.
pub fn product(a: usize, b: usize, what: &str) -> Result<usize> {
    a.checked_mul(b)
        .ok_or_else(|| Error::TooLarge(format!("{what}: {a} x {b} items overflow")))
}

/// An empty vector with room for `count` items, or `Error::TooLarge` when
/// they cannot be allocated (`Vec::with_capacity` would abort the process).
pub fn with_capacity<T>(count: usize, what: &str) -> Result<Vec<T>> {
    let mut items = Vec::new();
    items.try_reserve_exact(count).map_err(|_| {
        Error::TooLarge(format!(
            "{what}: {count} items ({} bytes) cannot be allocated",
            count.saturating_mul(std::mem::size_of::<T>())
        ))
    })?;
    Ok(items)
}

/// `count` copies of `value`, or `Error::TooLarge` (see `with_capacity`).
pub fn filled<T: Clone>(count: usize, value: T, what: &str) -> Result<Vec<T>> {
    let mut items = with_capacity(count, what)?;
    items.resize(count, value);
    Ok(items)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_past_memory_are_errors_not_aborts() {
        assert!(matches!(
            product(usize::MAX, 2, "x"),
            Err(Error::TooLarge(_))
        ));
        assert!(matches!(
            with_capacity::<[f64; 4]>(usize::MAX / 64, "x"),
            Err(Error::TooLarge(_))
        ));
        assert_eq!(filled(3, 7u8, "x").unwrap(), vec![7, 7, 7]);
    }
}
