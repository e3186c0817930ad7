//! Reading and writing point-cloud files. (Being written: see issue #2. The signatures below
//! are the contract other crates code against.)

use std::path::{Path, PathBuf};

use crate::Cloud;

/// An I/O failure, always naming the file.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Not implemented yet.
    #[error("{path}: reading and writing point clouds is not built yet")]
    NotYet {
        /// The file.
        path: PathBuf,
    },
}

/// PCD `DATA` encodings.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PcdEncoding {
    /// Text, one point per line.
    Ascii,
    /// Raw little-endian records.
    Binary,
    /// Field-major LZF-compressed records, as PCL writes them.
    BinaryCompressed,
}

/// Read a cloud, choosing the format from the file's content and extension (PCD, PLY).
pub fn read(path: &Path) -> Result<Cloud, Error> {
    Err(Error::NotYet {
        path: path.to_owned(),
    })
}

/// Write a PCD file atomically (temp file, then rename).
pub fn write_pcd(path: &Path, _cloud: &Cloud, _encoding: PcdEncoding) -> Result<(), Error> {
    Err(Error::NotYet {
        path: path.to_owned(),
    })
}
