//! The log's own errors: a live view that cannot start as asked (bad input, refused before a
//! run), or a log file that could not be written.

use std::fmt;

/// Why a log could not be opened or written.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum LogError {
    /// A bad live address or speed, or a port already taken: the caller's input.
    Input(String),
    /// The MCAP file could not be written (its first error).
    Write(String),
}

impl LogError {
    /// Whether the caller's input is at fault (exit 2 for the CLI, `ValueError` for Python),
    /// not the file.
    pub fn is_input(&self) -> bool {
        matches!(self, LogError::Input(_))
    }
}

impl fmt::Display for LogError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            LogError::Input(m) | LogError::Write(m) => write!(f, "{m}"),
        }
    }
}

impl std::error::Error for LogError {}
