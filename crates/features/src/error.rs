//! The one error type of this crate: bad parameters, unusable input and codebook files.

use std::path::PathBuf;

/// Everything that can go wrong when describing or encoding objects.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A search radius that is zero, negative or not finite.
    #[error("search radius must be positive and finite, got {0}")]
    BadRadius(f64),
    /// A neighbour count that cannot define a plane.
    #[error("k nearest neighbours must be at least 3 for normals, got {0}")]
    BadK(usize),
    /// A parameter outside its domain (named, with the reason).
    #[error("invalid parameter {name}: {why}")]
    BadParameter {
        /// The parameter.
        name: &'static str,
        /// What is wrong with it.
        why: String,
    },
    /// Too few usable (finite) points for a shape descriptor.
    #[error("shape descriptor needs at least {need} finite points, got {got}")]
    TooFewPoints {
        /// Points needed.
        need: usize,
        /// Finite points given.
        got: usize,
    },
    /// A table plane that is not a finite plane (zero or non-finite normal, non-finite offset).
    #[error(
        "table plane must have a finite non-zero normal and a finite offset, got n = {normal:?}, d = {d}"
    )]
    BadPlane {
        /// The normal given.
        normal: [f32; 3],
        /// The offset given.
        d: f32,
    },
    /// The normals attached to a cloud do not match it.
    #[error("normals have {normals} entries but the cloud has {points} points")]
    NormalsMismatch {
        /// Number of normals.
        normals: usize,
        /// Number of points.
        points: usize,
    },
    /// Descriptor data whose length is not a multiple of the dimension, or of the wrong width.
    #[error("descriptor width mismatch: expected {expected} values per row, got {got}")]
    Dimension {
        /// Expected width.
        expected: usize,
        /// Width found.
        got: usize,
    },
    /// Too few descriptors to train a codebook of the requested size.
    #[error("cannot train {k} words from {n} descriptors")]
    TooFewDescriptors {
        /// Requested number of words.
        k: usize,
        /// Descriptors available.
        n: usize,
    },
    /// A descriptor with a NaN or infinite value was given to the codebook.
    #[error("descriptor {row} has a non-finite value")]
    NonFinite {
        /// Row of the offending descriptor.
        row: usize,
    },
    /// Reading or writing a file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A line of a descriptor CSV that is not one.
    #[error("{path}:{line}: {why}")]
    Csv {
        /// The file.
        path: PathBuf,
        /// Its line, from 1.
        line: usize,
        /// What is wrong.
        why: String,
    },
    /// A codebook file that is not one, or is damaged.
    #[error("{path}: not a gpsort codebook: {why}")]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        why: String,
    },
    /// A codebook written by a format version this build does not know.
    #[error(
        "{path}: codebook format version {found} is not supported (this build reads {supported})"
    )]
    UnknownVersion {
        /// The file.
        path: PathBuf,
        /// Version in the file.
        found: u32,
        /// Version this build reads.
        supported: u32,
    },
    /// An encoder name that is not one of the known ones.
    #[error(
        "unknown encoder {0:?}; expected one of hard-max, hard-sum, hard-sqrt, llc-max, llc-sum"
    )]
    UnknownEncoder(String),
    /// An FPFH variant name that is not one of the known ones.
    #[error("unknown FPFH variant {0:?}; expected one of pcl, paper, open3d")]
    UnknownVariant(String),
}

/// Shorthand for this crate's results.
pub type Result<T> = std::result::Result<T, Error>;
