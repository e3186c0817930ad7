//! The one error type of `io`: every variant names the file, header problems also the line.

use std::path::PathBuf;

/// An I/O failure, always naming the file.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The operating system refused to read or write the file.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What the OS said.
        #[source]
        source: std::io::Error,
    },
    /// The file has no bytes at all.
    #[error("{}: the file is empty", path.display())]
    Empty {
        /// The file.
        path: PathBuf,
    },
    /// Neither the content nor the extension says which format this is.
    #[error("{}: not a point-cloud format gpsort knows ({what})", path.display())]
    UnknownFormat {
        /// The file.
        path: PathBuf,
        /// What was seen instead.
        what: String,
    },
    /// The header is malformed or contradicts itself or the file size.
    #[error("{}:{line}: {problem}", path.display())]
    Header {
        /// The file.
        path: PathBuf,
        /// 1-based line number of the offending header line.
        line: usize,
        /// What is wrong.
        problem: HeaderProblem,
    },
    /// The data section does not match what the header says.
    #[error("{}: {problem}", path.display())]
    Data {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        problem: DataProblem,
    },
    /// The cloud cannot be stored in the requested format (too large, not organized, ...).
    #[error("{}: cannot write: {message}", path.display())]
    Unwritable {
        /// The file.
        path: PathBuf,
        /// Why.
        message: String,
    },
    /// Camera intrinsics that cannot be used (see [`CameraError`]).
    #[error(transparent)]
    Camera(#[from] CameraError),
    /// A PNG could not be decoded or encoded, or is not a 16-bit grey depth image.
    #[error("{}: {message}", path.display())]
    Png {
        /// The file.
        path: PathBuf,
        /// Why.
        message: String,
    },
}

/// Camera intrinsics that cannot be used: unreadable, missing a key, not positive, or not
/// matching the image they are given with.
#[derive(Debug, thiserror::Error)]
#[error("{}: {message}", path.display())]
pub struct CameraError {
    /// The file the problem is in (the intrinsics file, or the image they do not fit).
    pub path: PathBuf,
    /// What is wrong.
    pub message: String,
}

/// What is wrong with a header line (PCD or PLY).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum HeaderProblem {
    /// The header holds bytes that are not text (a binary file, or a header overwritten).
    #[error("the header is not text")]
    NotText,
    /// A keyword the format does not define.
    #[error("unknown header keyword `{0}`")]
    UnknownKeyword(String),
    /// A required entry is missing.
    #[error("the header has no {0} line")]
    Missing(&'static str),
    /// An entry that may appear once appears again.
    #[error("{0} is given twice")]
    Duplicate(&'static str),
    /// A value could not be parsed.
    #[error("{keyword}: `{value}` is not {expected}")]
    BadValue {
        /// The keyword of the line.
        keyword: &'static str,
        /// The offending token.
        value: String,
        /// What was expected.
        expected: &'static str,
    },
    /// A per-field list (SIZE, TYPE, COUNT) does not have one entry per field.
    #[error("{keyword} has {found} entries but FIELDS has {expected}")]
    Length {
        /// The keyword of the line.
        keyword: &'static str,
        /// Entries on the line.
        found: usize,
        /// Number of fields.
        expected: usize,
    },
    /// A TYPE/SIZE pair that is not a scalar type (e.g. `F 2`, `X 4`).
    #[error("field `{field}` has unknown type {kind} of size {size}")]
    UnknownType {
        /// Field name.
        field: String,
        /// The TYPE letter as written.
        kind: String,
        /// The SIZE as written.
        size: u64,
    },
    /// A field with COUNT 0, or a line that lists no fields.
    #[error("{0}")]
    Zero(String),
    /// POINTS does not equal WIDTH × HEIGHT.
    #[error("POINTS {points} is not WIDTH {width} x HEIGHT {height}")]
    PointsMismatch {
        /// POINTS.
        points: u64,
        /// WIDTH.
        width: u64,
        /// HEIGHT.
        height: u64,
    },
    /// The header asks for more data than any file of this size can hold.
    #[error("the header implies {needed} bytes of data but only {available} follow the header")]
    TooLarge {
        /// Bytes (or a lower bound of bytes) the header implies.
        needed: u128,
        /// Bytes after the header.
        available: u64,
    },
    /// `DATA` names an encoding that does not exist.
    #[error("unknown DATA encoding `{0}`")]
    UnknownEncoding(String),
    /// Anything else, said in words.
    #[error("{0}")]
    Other(String),
}

/// What is wrong with a data section.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DataProblem {
    /// Fewer bytes than the header implies.
    #[error("the data is truncated: the header implies {expected} bytes, {available} are there")]
    Truncated {
        /// Bytes the header implies.
        expected: u64,
        /// Bytes present.
        available: u64,
    },
    /// More bytes than the header implies.
    #[error("{extra} bytes follow the {expected} bytes of data the header implies")]
    Trailing {
        /// Bytes the header implies.
        expected: u64,
        /// Bytes beyond them.
        extra: u64,
    },
    /// binary_compressed: the compressed size is larger than what is left of the file.
    #[error("the compressed size is {claimed} bytes but only {available} follow")]
    CompressedTooLarge {
        /// Compressed size from the data prefix.
        claimed: u64,
        /// Bytes actually present after the prefix.
        available: u64,
    },
    /// binary_compressed: the uncompressed size is not what POINTS and FIELDS imply.
    #[error("the uncompressed size is {found} bytes but POINTS and FIELDS imply {expected}")]
    UncompressedSize {
        /// Uncompressed size from the data prefix.
        found: u64,
        /// points × point size.
        expected: u64,
    },
    /// binary_compressed: the LZF stream is corrupt.
    #[error("the LZF data is corrupt ({0})")]
    Lzf(String),
    /// A text data line is wrong.
    #[error("line {line}: {message}")]
    Line {
        /// 1-based line number in the file.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// A text data section holds a different number of points than the header says.
    #[error("the data holds {found} points, the header says {expected}")]
    PointCount {
        /// Points found.
        found: u64,
        /// Points the header says.
        expected: u64,
    },
}
