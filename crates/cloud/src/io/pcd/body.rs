//! PCD data sections ↔ a field-major table.
//!
//! The table is what `binary_compressed` stores before LZF: for each field in header order, the
//! bytes of that field for every point, little-endian. Binary (point-major records) and ascii
//! data are converted to and from it, so one piece of code maps the table onto a [`Cloud`].
//!
//! [`Cloud`]: crate::Cloud

use std::path::Path;

use super::PcdEncoding;
use super::header::{Field, Header};
use crate::io::error::{DataProblem, Error};
use crate::io::text;

/// Byte offset of each field's column in a field-major table of `points` points.
pub fn column_offsets(fields: &[Field], points: usize) -> Vec<usize> {
    let mut at = 0;
    fields
        .iter()
        .map(|f| {
            let start = at;
            at += f.stride() * points;
            start
        })
        .collect()
}

/// Decode the data section `data` (everything after the header) into a field-major table.
pub fn decode(header: &Header, data: &[u8], path: &Path) -> Result<Vec<u8>, Error> {
    let err = |problem| Error::Data {
        path: path.to_owned(),
        problem,
    };
    let expected = header.points() * header.point_step();
    match header.encoding {
        PcdEncoding::Binary => {
            let data = strip_padding(data, expected);
            check_exact(data.len(), expected).map_err(err)?;
            Ok(transpose_records(header, data))
        }
        PcdEncoding::BinaryCompressed => decompress(data, expected).map_err(err),
        PcdEncoding::Ascii => parse_ascii(header, data).map_err(err),
    }
}

/// The most zero bytes accepted after the data: PCL used to stretch the file by one memory
/// page before mapping it (every binary_compressed scene in PCL's data repository ends with
/// 4096 − header bytes of zeros), and pages are up to 64 KiB.
const MAX_PADDING: usize = 65536;

/// `data` without PCL's zero padding after the first `expected` bytes.
fn strip_padding(data: &[u8], expected: usize) -> &[u8] {
    match data.get(expected..) {
        Some(tail)
            if !tail.is_empty() && tail.len() <= MAX_PADDING && tail.iter().all(|&b| b == 0) =>
        {
            &data[..expected]
        }
        _ => data,
    }
}

fn check_exact(found: usize, expected: usize) -> Result<(), DataProblem> {
    match found.cmp(&expected) {
        std::cmp::Ordering::Less => Err(DataProblem::Truncated {
            expected: expected as u64,
            available: found as u64,
        }),
        std::cmp::Ordering::Greater => Err(DataProblem::Trailing {
            expected: expected as u64,
            extra: (found - expected) as u64,
        }),
        std::cmp::Ordering::Equal => Ok(()),
    }
}

/// Point-major records → field-major table.
fn transpose_records(header: &Header, data: &[u8]) -> Vec<u8> {
    let n = header.points();
    let step = header.point_step();
    let mut table = vec![0u8; data.len()];
    let mut in_record = 0;
    let mut column = 0;
    for f in &header.fields {
        let s = f.stride();
        let dst = &mut table[column..column + s * n];
        match s {
            // The common 4-byte case, spelled out so the compiler can unroll it.
            4 => {
                for (d, rec) in dst.chunks_exact_mut(4).zip(data.chunks_exact(step)) {
                    d.copy_from_slice(&rec[in_record..in_record + 4]);
                }
            }
            _ => {
                for (d, rec) in dst.chunks_exact_mut(s).zip(data.chunks_exact(step)) {
                    d.copy_from_slice(&rec[in_record..in_record + s]);
                }
            }
        }
        in_record += s;
        column += s * n;
    }
    table
}

/// Field-major table → point-major records.
pub fn records_from_table(fields: &[Field], points: usize, table: &[u8]) -> Vec<u8> {
    let step: usize = fields.iter().map(Field::stride).sum();
    let mut out = vec![0u8; step * points];
    let mut in_record = 0;
    for (f, &column) in fields.iter().zip(&column_offsets(fields, points)) {
        let s = f.stride();
        let src = &table[column..column + s * points];
        for (rec, v) in out.chunks_exact_mut(step).zip(src.chunks_exact(s)) {
            rec[in_record..in_record + s].copy_from_slice(v);
        }
        in_record += s;
    }
    out
}

/// binary_compressed: `[compressed size u32][uncompressed size u32][LZF bytes]`.
fn decompress(data: &[u8], expected: usize) -> Result<Vec<u8>, DataProblem> {
    if data.len() < 8 {
        return Err(DataProblem::Truncated {
            expected: 8,
            available: data.len() as u64,
        });
    }
    let compressed = u32::from_le_bytes(text::arr4(&data[0..4])) as usize;
    let uncompressed = u32::from_le_bytes(text::arr4(&data[4..8])) as usize;
    let rest = strip_padding(&data[8..], compressed);
    if compressed > rest.len() {
        return Err(DataProblem::CompressedTooLarge {
            claimed: compressed as u64,
            available: rest.len() as u64,
        });
    }
    if compressed < rest.len() {
        return Err(DataProblem::Trailing {
            expected: 8 + compressed as u64,
            extra: (rest.len() - compressed) as u64,
        });
    }
    if uncompressed != expected {
        return Err(DataProblem::UncompressedSize {
            found: uncompressed as u64,
            expected: expected as u64,
        });
    }
    // `expected` was bounded by the header check against the file size (LZF expands at most
    // 88-fold), so this allocation is bounded by the file.
    let mut table = vec![0u8; expected];
    if expected == 0 {
        return if compressed == 0 {
            Ok(table)
        } else {
            Err(DataProblem::Lzf("data present for zero points".into()))
        };
    }
    super::lzf::decompress(rest, &mut table).map_err(|e| DataProblem::Lzf(e.into()))?;
    Ok(table)
}

/// LZF-compress a field-major table into a binary_compressed data section. Panics on tables
/// over 4 GiB (callers check).
pub fn compress(table: &[u8]) -> Vec<u8> {
    assert!(
        u32::try_from(table.len()).is_ok(),
        "binary_compressed holds at most 4 GiB"
    );
    let mut out = vec![0u8; 8 + lzf_rust::max_compressed_size(table.len())];
    let n = if table.is_empty() {
        0
    } else {
        lzf_rust::compress(table, &mut out[8..]).expect("buffer of max_compressed_size suffices")
    };
    out.truncate(8 + n);
    out[0..4].copy_from_slice(&(n as u32).to_le_bytes());
    out[4..8].copy_from_slice(&(table.len() as u32).to_le_bytes());
    out
}

/// Text data: one point per line, values separated by spaces or tabs.
fn parse_ascii(header: &Header, data: &[u8]) -> Result<Vec<u8>, DataProblem> {
    let n = header.points();
    let per_point = header.values_per_point();
    let offsets = column_offsets(&header.fields, n);
    // Columns grow as lines are parsed: nothing is sized from the header's POINTS.
    let mut columns: Vec<Vec<u8>> = vec![Vec::new(); header.fields.len()];
    let mut read = 0usize;
    for (line_no, line) in (header.data_line + 1..).zip(data.split(|&b| b == b'\n')) {
        let bad = |message: String| DataProblem::Line {
            line: line_no,
            message,
        };
        let text = std::str::from_utf8(line).map_err(|_| bad("not text".into()))?;
        if text.trim().is_empty() {
            continue;
        }
        if read == n {
            return Err(bad(format!("more points than the header's {n}")));
        }
        let mut tokens = text.split_ascii_whitespace();
        let mut seen = 0usize;
        for (f, column) in header.fields.iter().zip(columns.iter_mut()) {
            for _ in 0..f.count {
                let token = tokens
                    .next()
                    .ok_or_else(|| bad(format!("{seen} values, expected {per_point}")))?;
                seen += 1;
                text::parse_value(token, f.scalar, column).ok_or_else(|| {
                    bad(format!(
                        "`{}` is not a {:?} value for field `{}`",
                        token.chars().take(40).collect::<String>(),
                        f.scalar,
                        f.name
                    ))
                })?;
            }
        }
        if tokens.next().is_some() {
            let extra = 1 + tokens.count();
            return Err(bad(format!(
                "{} values, expected {per_point}",
                per_point + extra
            )));
        }
        read += 1;
    }
    if read != n {
        return Err(DataProblem::PointCount {
            found: read as u64,
            expected: n as u64,
        });
    }
    let mut table = vec![0u8; header.point_step() * n];
    for (column, &at) in columns.iter().zip(&offsets) {
        table[at..at + column.len()].copy_from_slice(column);
    }
    Ok(table)
}

/// Text data from a field-major table: one line per point.
pub fn render_ascii(fields: &[Field], points: usize, table: &[u8]) -> Vec<u8> {
    let offsets = column_offsets(fields, points);
    let mut line = String::new();
    let mut out = Vec::with_capacity(points * fields.len() * 8);
    for i in 0..points {
        line.clear();
        for (f, &at) in fields.iter().zip(&offsets) {
            let size = f.scalar.size();
            let base = at + i * f.stride();
            for k in 0..f.count {
                if !line.is_empty() {
                    line.push(' ');
                }
                text::push_value(
                    &mut line,
                    f.scalar,
                    &table[base + k * size..base + (k + 1) * size],
                );
            }
        }
        line.push('\n');
        out.extend_from_slice(line.as_bytes());
    }
    out
}
