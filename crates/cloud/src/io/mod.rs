//! Reading and writing point-cloud files: PCD (every encoding PCL writes), PLY points (text and
//! binary of both byte orders) and 16-bit depth PNG with pinhole intrinsics.
//!
//! [`read`] picks the format from the file's first bytes (then its extension) and [`write`](fn@write) from
//! the extension. Every failure is an [`Error`] that names the file; headers are checked against
//! the file size before anything is allocated from them; writes are atomic (a temporary file in
//! the same directory, then a rename), so a crash never leaves half a file under the real name.

pub mod depth_png;
mod error;
pub mod pcd;
pub mod ply;
pub mod rgbd;
pub mod scene;
mod text;

use std::fmt;
use std::path::Path;

pub use error::{CameraError, DataProblem, Error, HeaderProblem};
pub use pcd::{Field, PcdEncoding};
pub use ply::PlyEncoding;
pub use text::{fmt_f32, fmt_f64};

use crate::Cloud;

/// A point-cloud file format, as found in a file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Format {
    /// PCD with its VERSION line (empty if absent) and DATA encoding.
    Pcd {
        /// VERSION as written.
        version: String,
        /// DATA encoding.
        encoding: PcdEncoding,
    },
    /// PLY with its encoding.
    Ply {
        /// `format` line of the header.
        encoding: PlyEncoding,
    },
}

impl fmt::Display for Format {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Format::Pcd { version, encoding } if version.is_empty() => {
                write!(f, "PCD {}", encoding.keyword())
            }
            Format::Pcd { version, encoding } => write!(f, "PCD v{version} {}", encoding.keyword()),
            Format::Ply { encoding } => write!(f, "PLY {}", encoding.keyword()),
        }
    }
}

/// What a file says about itself besides its points.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FileInfo {
    /// Format and encoding.
    pub format: Format,
    /// Per-point fields in file order (PLY properties of the vertex element, in PCD terms).
    pub fields: Vec<Field>,
}

/// Read a cloud, choosing the format from the file's content, then its extension (PCD, PLY).
pub fn read(path: &Path) -> Result<Cloud, Error> {
    Ok(read_with_info(path)?.0)
}

/// [`read`], also returning the file's format and field list.
pub fn read_with_info(path: &Path) -> Result<(Cloud, FileInfo), Error> {
    parse_with_info(&read_file(path)?, path)
}

/// [`read_with_info`] on bytes already in memory; `path` only names the source in errors and
/// gives the extension for files whose content does not say what they are.
pub fn parse_with_info(bytes: &[u8], path: &Path) -> Result<(Cloud, FileInfo), Error> {
    if bytes.is_empty() {
        return Err(Error::Empty {
            path: path.to_owned(),
        });
    }
    let ext = extension(path);
    if bytes.starts_with(b"ply\n") || bytes.starts_with(b"ply\r\n") || ext == "ply" {
        let (cloud, header) = ply::parse(bytes, path)?;
        let fields = header.fields();
        let format = Format::Ply {
            encoding: header.encoding,
        };
        return Ok((cloud, FileInfo { format, fields }));
    }
    if bytes.starts_with(b"\x89PNG\r\n\x1a\n") {
        return Err(Error::UnknownFormat {
            path: path.to_owned(),
            what: "a PNG image; read depth images with io::depth_png and the camera intrinsics"
                .into(),
        });
    }
    if ext == "pcd" || looks_like_pcd(bytes) {
        let (cloud, header) = pcd::parse(bytes, path)?;
        let format = Format::Pcd {
            version: header.version,
            encoding: header.encoding,
        };
        return Ok((
            cloud,
            FileInfo {
                format,
                fields: header.fields,
            },
        ));
    }
    Err(Error::UnknownFormat {
        path: path.to_owned(),
        what: "neither a PCD nor a PLY header".into(),
    })
}

fn extension(path: &Path) -> String {
    path.extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .unwrap_or_default()
}

fn looks_like_pcd(bytes: &[u8]) -> bool {
    let head = &bytes[..bytes.len().min(64)];
    [&b"#"[..], b"VERSION", b"FIELDS", b"COLUMNS"]
        .iter()
        .any(|k| head.starts_with(k))
}

/// Write a cloud in the format its extension names: `.pcd` as binary_compressed (what the real
/// scenes use), `.ply` as binary little-endian.
pub fn write(path: &Path, cloud: &Cloud) -> Result<(), Error> {
    match extension(path).as_str() {
        "pcd" => write_pcd(path, cloud, PcdEncoding::BinaryCompressed),
        "ply" => ply::write(path, cloud, PlyEncoding::BinaryLittleEndian),
        other => Err(Error::Unwritable {
            path: path.to_owned(),
            message: format!("unknown extension `{other}` (use .pcd or .ply)"),
        }),
    }
}

/// Write a PCD file atomically (temp file, then rename).
pub fn write_pcd(path: &Path, cloud: &Cloud, encoding: PcdEncoding) -> Result<(), Error> {
    pcd::write(path, cloud, encoding)
}

/// The whole file, with the path in the error.
pub(crate) fn read_file(path: &Path) -> Result<Vec<u8>, Error> {
    std::fs::read(path).map_err(|source| Error::Io {
        path: path.to_owned(),
        source,
    })
}

/// Write `bytes` to `path` atomically ([`gpsort_atomic::write`]).
pub(crate) fn atomic_write(path: &Path, bytes: &[u8]) -> Result<(), Error> {
    gpsort_atomic::write(path, bytes).map_err(|source| Error::Io {
        path: path.to_owned(),
        source,
    })
}
