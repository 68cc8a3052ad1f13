//! The one error type of the kernels. The Python layer maps each variant to the
//! matching Python exception (`TypeError`, `ValueError`, `MemoryError`, `OSError`).

use std::fmt;

/// An error raised by a kernel on bad input or a failed file operation.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum CoreError {
    /// A value is outside its domain or an array has the wrong shape.
    Value(String),
    /// An argument has the wrong type.
    Type(String),
    /// An allocation within the limits of [`crate::limits`] failed (the system is out of
    /// memory).
    Memory(String),
    /// A file could not be read or written; `not_found` marks a missing file.
    Io { message: String, not_found: bool },
}

/// Result alias used by every kernel.
pub type CoreResult<T> = Result<T, CoreError>;

impl CoreError {
    /// Shorthand for [`CoreError::Value`].
    pub fn value(msg: impl Into<String>) -> Self {
        CoreError::Value(msg.into())
    }

    /// Wraps an I/O error, naming the file it concerns.
    pub fn io(path: &str, err: &std::io::Error) -> Self {
        CoreError::Io {
            message: format!("{path}: {err}"),
            not_found: err.kind() == std::io::ErrorKind::NotFound,
        }
    }
}

impl fmt::Display for CoreError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CoreError::Value(m) | CoreError::Type(m) | CoreError::Memory(m) => f.write_str(m),
            CoreError::Io { message, .. } => f.write_str(message),
        }
    }
}

impl std::error::Error for CoreError {}

/// Checks that `data` holds exactly `rows * cols` values, naming the argument otherwise.
pub fn check_len(name: &str, data_len: usize, rows: usize, cols: usize) -> CoreResult<()> {
    let want = (rows as u128) * (cols as u128);
    if data_len as u128 != want {
        return Err(CoreError::value(format!(
            "{name} must have shape ({rows}, {cols}) ({want} values), got {data_len} values"
        )));
    }
    Ok(())
}
