//! PCD, the Point Cloud Library's format: header versions 0.5–0.7 and all three DATA encodings
//! (`ascii`, `binary`, `binary_compressed` with LZF, as PCL writes them).
//!
//! Reading checks the header against itself and against the file size before allocating, so a
//! corrupt or hostile file gets an [`Error`] naming the file (and the header line) instead of a
//! panic or an out-of-memory. Writing is atomic and produces what PCL 1.13 writes.

mod body;
mod channels;
mod header;
mod lzf;

use std::path::Path;

pub use header::{Field, Header, type_letter};

use crate::Cloud;
use crate::io::{Error, atomic_write, read_file};

/// PCD `DATA` encodings.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum PcdEncoding {
    /// Text, one point per line.
    Ascii,
    /// Raw little-endian records.
    Binary,
    /// Field-major LZF-compressed records, as PCL writes them.
    BinaryCompressed,
}

impl PcdEncoding {
    /// The word after `DATA` in the header.
    pub fn keyword(self) -> &'static str {
        match self {
            PcdEncoding::Ascii => "ascii",
            PcdEncoding::Binary => "binary",
            PcdEncoding::BinaryCompressed => "binary_compressed",
        }
    }
}

/// Read a PCD file.
pub fn read(path: &Path) -> Result<Cloud, Error> {
    Ok(parse(&read_file(path)?, path)?.0)
}

/// Parse PCD bytes; `path` only names the source in errors. Returns the header too (the file's
/// own field list, version and encoding, for tools like `gpsort info`).
pub fn parse(bytes: &[u8], path: &Path) -> Result<(Cloud, Header), Error> {
    if bytes.is_empty() {
        return Err(Error::Empty {
            path: path.to_owned(),
        });
    }
    let header = header::parse(bytes, path)?;
    let table = body::decode(&header, &bytes[header.data_offset..], path)?;
    let cloud = channels::table_to_cloud(&header, &table, path);
    Ok((cloud, header))
}

/// The bytes of a PCD file holding `cloud`.
///
/// In ascii, packed colour is always written as TYPE U (PCL does the same), so a cloud with
/// [`RgbStorage::FloatRgb`](crate::RgbStorage) reads back as `U32Rgb`, every colour bit equal.
///
/// Panics if `encoding` is binary_compressed and the points take more than 4 GiB (the format's
/// size fields are 32-bit); [`write`](fn@write) returns an error instead.
pub fn to_bytes(cloud: &Cloud, encoding: PcdEncoding) -> Vec<u8> {
    let (mut fields, table) = channels::cloud_to_table(cloud);
    if encoding == PcdEncoding::Ascii {
        // As PCL does: many opaque colours are NaN as floats, so text stores packed colour as
        // the integer of its bits, and says so with TYPE U. The bits are unchanged.
        for f in fields.iter_mut().filter(|f| f.is_packed_colour_float()) {
            f.scalar = crate::ScalarType::U32;
        }
    }
    let (w, h) = (cloud.width(), cloud.height());
    let mut out = header::render(&fields, w, h, &cloud.viewpoint(), encoding).into_bytes();
    match encoding {
        PcdEncoding::Ascii => out.extend(body::render_ascii(&fields, cloud.len(), &table)),
        PcdEncoding::Binary => out.extend(body::records_from_table(&fields, cloud.len(), &table)),
        PcdEncoding::BinaryCompressed => out.extend(body::compress(&table)),
    }
    out
}

/// Write `cloud` as PCD, atomically (a temporary file in the same directory, then a rename).
pub fn write(path: &Path, cloud: &Cloud, encoding: PcdEncoding) -> Result<(), Error> {
    if encoding == PcdEncoding::BinaryCompressed {
        let size = channels::point_step(cloud) * cloud.len();
        if size > u32::MAX as usize {
            return Err(Error::Unwritable {
                path: path.to_owned(),
                message: format!("{size} bytes of points exceed binary_compressed's 4 GiB limit"),
            });
        }
    }
    atomic_write(path, &to_bytes(cloud, encoding))
}
