//! The one error type of this crate.

use std::path::PathBuf;

/// Everything that can go wrong while reading data, fitting, predicting or loading a model.
#[derive(Debug, thiserror::Error)]
pub enum ClassifyError {
    /// The inputs do not fit together (sizes, labels, parameter counts).
    #[error("invalid input: {0}")]
    Invalid(String),
    /// A matrix that must be positive definite was not (after any jitter we allow).
    #[error("{what} is not positive definite (pivot {index})")]
    NotPositiveDefinite {
        /// Which matrix failed.
        what: &'static str,
        /// The failing pivot.
        index: usize,
    },
    /// Newton's method did not reach the mode within the iteration budget.
    #[error(
        "Laplace mode finding did not converge in {iterations} iterations (|dPsi| = {dpsi:.3e}, max|df| = {df:.3e})"
    )]
    NotConverged {
        /// Iterations used.
        iterations: usize,
        /// Last change of the objective.
        dpsi: f64,
        /// Last largest change of the latent values.
        df: f64,
    },
    /// A feature CSV file is malformed.
    #[error("{path}: line {line}: {msg}")]
    Csv {
        /// The file.
        path: PathBuf,
        /// 1-based line number (0 when unknown).
        line: u64,
        /// What is wrong.
        msg: String,
    },
    /// A model file is refused (foreign, corrupt, truncated or from a newer gpsort).
    #[error("{path}: {msg}")]
    Model {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        msg: String,
    },
    /// An operating-system error on a named file.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
}

/// Result with [`ClassifyError`].
pub type Result<T> = std::result::Result<T, ClassifyError>;

/// Shorthand for an [`ClassifyError::Invalid`] error.
pub(crate) fn invalid(msg: impl Into<String>) -> ClassifyError {
    ClassifyError::Invalid(msg.into())
}
