//! The one error type of this crate: every failure says what was wrong and, for files, which file.

use std::path::PathBuf;

/// What went wrong while colouring, drawing, plotting or writing.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A per-point (or per-row) input does not have one entry per element.
    #[error("{what}: expected {expected} entries, got {got}")]
    LengthMismatch {
        /// Which input.
        what: &'static str,
        /// Entries needed.
        expected: usize,
        /// Entries given.
        got: usize,
    },
    /// An input value that cannot be drawn (a zero-sized image, a negative focal length, …).
    #[error("invalid input: {0}")]
    Invalid(String),
    /// Reading or writing a file failed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying failure.
        source: std::io::Error,
    },
    /// A PNG could not be encoded or decoded.
    #[error("PNG {context}: {message}")]
    Png {
        /// The file, or "in memory".
        context: String,
        /// What the PNG library said.
        message: String,
    },
    /// The plotting library failed while drawing a chart.
    #[error("plot {plot}: {message}")]
    Plot {
        /// Which chart.
        plot: &'static str,
        /// What plotters said.
        message: String,
    },
    /// Two report items share an id, so links and browser checks would be ambiguous.
    #[error("report: id {0:?} is used twice")]
    DuplicateId(String),
}

/// Shorthand for results of this crate.
pub type Result<T> = std::result::Result<T, Error>;

/// Check that a slice has one entry per element.
pub(crate) fn check_len(what: &'static str, expected: usize, got: usize) -> Result<()> {
    if expected == got {
        Ok(())
    } else {
        Err(Error::LengthMismatch {
            what,
            expected,
            got,
        })
    }
}
