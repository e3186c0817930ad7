//! The PCD header: parsing (versions 0.5–0.7, PCL's defaults for missing lines), checking it
//! against itself and against the bytes that follow, and writing it.

use std::fmt::Write as _;
use std::path::Path;

use super::PcdEncoding;
use crate::io::error::{Error, HeaderProblem};
use crate::io::text::fmt_f32;
use crate::{ScalarType, Viewpoint};

/// One PCD field: `FIELDS` name, `TYPE`/`SIZE` as a scalar type, and `COUNT`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Field {
    /// Field name as in the file.
    pub name: String,
    /// Scalar type (TYPE and SIZE together).
    pub scalar: ScalarType,
    /// Elements per point.
    pub count: usize,
}

impl Field {
    /// A one-element field.
    pub fn new(name: &str, scalar: ScalarType) -> Self {
        Field {
            name: name.to_owned(),
            scalar,
            count: 1,
        }
    }

    /// Bytes per point.
    pub fn stride(&self) -> usize {
        self.count * self.scalar.size()
    }

    /// Packed colour in a float field (`rgb` or `rgba` of TYPE F).
    pub(crate) fn is_packed_colour_float(&self) -> bool {
        self.scalar == ScalarType::F32
            && self.count == 1
            && (self.name == "rgb" || self.name == "rgba")
    }
}

/// A parsed and checked PCD header.
#[derive(Clone, Debug, PartialEq)]
pub struct Header {
    /// The VERSION line as written (`0.7`, `.7`, ...); empty when absent.
    pub version: String,
    /// The fields in file order.
    pub fields: Vec<Field>,
    /// WIDTH (PCL's defaults applied when absent).
    pub width: usize,
    /// HEIGHT (1 when absent).
    pub height: usize,
    /// VIEWPOINT (identity when absent).
    pub viewpoint: Viewpoint,
    /// DATA encoding.
    pub encoding: PcdEncoding,
    /// Offset of the first data byte in the file.
    pub data_offset: usize,
    /// 1-based line number of the DATA line (for errors about the data).
    pub data_line: usize,
}

impl Header {
    /// Number of points, `width * height` (checked equal to POINTS).
    pub fn points(&self) -> usize {
        self.width * self.height
    }

    /// Bytes per point (the record size of binary data).
    pub fn point_step(&self) -> usize {
        self.fields.iter().map(Field::stride).sum()
    }

    /// Values per point in text data.
    pub fn values_per_point(&self) -> usize {
        self.fields.iter().map(|f| f.count).sum()
    }
}

/// PCD's TYPE letter and SIZE of a scalar type.
pub fn type_letter(s: ScalarType) -> char {
    match s {
        ScalarType::I8 | ScalarType::I16 | ScalarType::I32 | ScalarType::I64 => 'I',
        ScalarType::U8 | ScalarType::U16 | ScalarType::U32 | ScalarType::U64 => 'U',
        ScalarType::F32 | ScalarType::F64 => 'F',
    }
}

fn scalar_type(letter: &str, size: u64) -> Option<ScalarType> {
    Some(match (letter, size) {
        ("I", 1) => ScalarType::I8,
        ("I", 2) => ScalarType::I16,
        ("I", 4) => ScalarType::I32,
        ("I", 8) => ScalarType::I64,
        ("U", 1) => ScalarType::U8,
        ("U", 2) => ScalarType::U16,
        ("U", 4) => ScalarType::U32,
        ("U", 8) => ScalarType::U64,
        ("F", 4) => ScalarType::F32,
        ("F", 8) => ScalarType::F64,
        _ => return None,
    })
}

/// The most a byte of LZF can expand to: a 3-byte back reference yields up to 264 bytes.
const LZF_MAX_RATIO: u128 = 88;

/// Header lines as read, before defaults and cross-checks.
#[derive(Default)]
struct Raw {
    version: Option<String>,
    fields: Option<(usize, Vec<String>)>,
    sizes: Option<(usize, Vec<u64>)>,
    types: Option<(usize, Vec<String>)>,
    counts: Option<(usize, Vec<u64>)>,
    width: Option<(usize, u64)>,
    height: Option<(usize, u64)>,
    points: Option<(usize, u64)>,
    viewpoint: Option<Viewpoint>,
}

/// Parse and check the header at the start of `bytes`; `path` is only for errors.
///
/// Besides its own consistency, the header is checked against the number of bytes after it, so
/// that nothing sized from the header is allocated before it is known to fit in the file.
pub fn parse(bytes: &[u8], path: &Path) -> Result<Header, Error> {
    let err = |line: usize, problem: HeaderProblem| Error::Header {
        path: path.to_owned(),
        line,
        problem,
    };
    let mut raw = Raw::default();
    let mut pos = 0usize;
    let mut line_no = 0usize;
    loop {
        if pos >= bytes.len() {
            return Err(err(line_no.max(1), HeaderProblem::Missing("DATA")));
        }
        line_no += 1;
        let end = bytes[pos..]
            .iter()
            .position(|&b| b == b'\n')
            .map_or(bytes.len(), |k| pos + k);
        let next = (end + 1).min(bytes.len());
        let text = std::str::from_utf8(&bytes[pos..end])
            .ok()
            .filter(|t| !t.chars().any(|c| c.is_control() && c != '\t' && c != '\r'))
            .ok_or_else(|| err(line_no, HeaderProblem::NotText))?;
        pos = next;
        let mut tokens = text.split_ascii_whitespace();
        let Some(keyword) = tokens.next() else {
            continue;
        };
        if keyword.starts_with('#') {
            continue;
        }
        let rest: Vec<&str> = tokens.collect();
        let line = line_no;
        let dup = |set: bool, what: &'static str| {
            if set {
                Err(err(line, HeaderProblem::Duplicate(what)))
            } else {
                Ok(())
            }
        };
        match keyword {
            "VERSION" => {
                dup(raw.version.is_some(), "VERSION")?;
                let v = rest.first().copied().unwrap_or("").to_owned();
                if !matches!(v.as_str(), "0.5" | "0.6" | "0.7" | ".5" | ".6" | ".7") {
                    tracing::warn!(
                        "{}:{line}: PCD VERSION `{v}` is not 0.5-0.7; reading on",
                        path.display()
                    );
                }
                raw.version = Some(v);
            }
            "FIELDS" | "COLUMNS" => {
                dup(raw.fields.is_some(), "FIELDS")?;
                if rest.is_empty() {
                    return Err(err(
                        line,
                        HeaderProblem::Zero("FIELDS lists no fields".into()),
                    ));
                }
                raw.fields = Some((line, rest.iter().map(|s| s.to_string()).collect()));
            }
            "SIZE" => {
                dup(raw.sizes.is_some(), "SIZE")?;
                raw.sizes = Some((line, numbers(&rest, "SIZE").map_err(|p| err(line, p))?));
            }
            "TYPE" => {
                dup(raw.types.is_some(), "TYPE")?;
                raw.types = Some((line, rest.iter().map(|s| s.to_string()).collect()));
            }
            "COUNT" => {
                dup(raw.counts.is_some(), "COUNT")?;
                raw.counts = Some((line, numbers(&rest, "COUNT").map_err(|p| err(line, p))?));
            }
            "WIDTH" => {
                dup(raw.width.is_some(), "WIDTH")?;
                raw.width = Some((line, single(&rest, "WIDTH").map_err(|p| err(line, p))?));
            }
            "HEIGHT" => {
                dup(raw.height.is_some(), "HEIGHT")?;
                raw.height = Some((line, single(&rest, "HEIGHT").map_err(|p| err(line, p))?));
            }
            "POINTS" => {
                dup(raw.points.is_some(), "POINTS")?;
                raw.points = Some((line, single(&rest, "POINTS").map_err(|p| err(line, p))?));
            }
            "VIEWPOINT" => {
                dup(raw.viewpoint.is_some(), "VIEWPOINT")?;
                raw.viewpoint = Some(viewpoint(&rest).map_err(|p| err(line, p))?);
            }
            "DATA" => {
                let encoding = match rest.first().copied() {
                    Some("ascii") => PcdEncoding::Ascii,
                    Some("binary") => PcdEncoding::Binary,
                    Some("binary_compressed") => PcdEncoding::BinaryCompressed,
                    other => {
                        return Err(err(
                            line,
                            HeaderProblem::UnknownEncoding(other.unwrap_or("").to_owned()),
                        ));
                    }
                };
                let available = (bytes.len() - pos) as u64;
                return finish(raw, encoding, pos, line, available, path);
            }
            other => return Err(err(line, HeaderProblem::UnknownKeyword(truncated(other)))),
        }
    }
}

fn truncated(s: &str) -> String {
    s.chars().take(40).collect()
}

fn numbers(tokens: &[&str], keyword: &'static str) -> Result<Vec<u64>, HeaderProblem> {
    tokens
        .iter()
        .map(|t| {
            t.parse::<u64>().map_err(|_| HeaderProblem::BadValue {
                keyword,
                value: truncated(t),
                expected: "a non-negative integer",
            })
        })
        .collect()
}

fn single(tokens: &[&str], keyword: &'static str) -> Result<u64, HeaderProblem> {
    match tokens {
        [t] => Ok(numbers(&[t], keyword)?[0]),
        _ => Err(HeaderProblem::BadValue {
            keyword,
            value: truncated(&tokens.join(" ")),
            expected: "one non-negative integer",
        }),
    }
}

fn viewpoint(tokens: &[&str]) -> Result<Viewpoint, HeaderProblem> {
    let bad = || HeaderProblem::BadValue {
        keyword: "VIEWPOINT",
        value: truncated(&tokens.join(" ")),
        expected: "seven numbers (tx ty tz qw qx qy qz)",
    };
    if tokens.len() != 7 {
        return Err(bad());
    }
    let mut v = [0f32; 7];
    for (slot, t) in v.iter_mut().zip(tokens) {
        *slot = t.parse().map_err(|_| bad())?;
    }
    Ok(Viewpoint {
        origin: [v[0], v[1], v[2]],
        orientation: [v[3], v[4], v[5], v[6]],
    })
}

/// Apply PCL's defaults for missing lines and check everything against everything.
fn finish(
    raw: Raw,
    encoding: PcdEncoding,
    data_offset: usize,
    data_line: usize,
    available: u64,
    path: &Path,
) -> Result<Header, Error> {
    let err = |line: usize, problem: HeaderProblem| Error::Header {
        path: path.to_owned(),
        line,
        problem,
    };
    let (fields_line, names) = raw
        .fields
        .ok_or_else(|| err(data_line, HeaderProblem::Missing("FIELDS")))?;
    let n = names.len();
    let check_len = |line: usize, keyword: &'static str, found: usize| {
        if found == n {
            Ok(())
        } else {
            Err(err(
                line,
                HeaderProblem::Length {
                    keyword,
                    found,
                    expected: n,
                },
            ))
        }
    };
    // Old files may omit SIZE, TYPE and COUNT; PCL then reads every field as one float.
    let (size_line, sizes) = raw.sizes.unwrap_or((fields_line, vec![4; n]));
    check_len(size_line, "SIZE", sizes.len())?;
    let (type_line, types) = raw.types.unwrap_or((fields_line, vec!["F".to_owned(); n]));
    check_len(type_line, "TYPE", types.len())?;
    let (count_line, counts) = raw.counts.unwrap_or((fields_line, vec![1; n]));
    check_len(count_line, "COUNT", counts.len())?;

    let mut fields = Vec::with_capacity(n);
    let mut step: u128 = 0;
    for i in 0..n {
        let scalar = scalar_type(&types[i], sizes[i]).ok_or_else(|| {
            err(
                type_line,
                HeaderProblem::UnknownType {
                    field: truncated(&names[i]),
                    kind: truncated(&types[i]),
                    size: sizes[i],
                },
            )
        })?;
        if counts[i] == 0 {
            return Err(err(
                count_line,
                HeaderProblem::Zero(format!("field `{}` has COUNT 0", truncated(&names[i]))),
            ));
        }
        step += u128::from(counts[i]) * scalar.size() as u128;
        // No real point is gigabytes long; refusing one keeps later `usize` arithmetic safe even
        // when POINTS is 0.
        if step > u128::from(u32::MAX) {
            return Err(err(
                count_line,
                HeaderProblem::Other(format!("{step} bytes per point is not a real point size")),
            ));
        }
        fields.push(Field {
            name: names[i].clone(),
            scalar,
            count: counts[i] as usize,
        });
    }

    let (points_line, points) = raw
        .points
        .ok_or_else(|| err(data_line, HeaderProblem::Missing("POINTS")))?;
    let (width, height) = match (raw.width, raw.height) {
        (None, None) => (points, 1),
        (Some((_, w)), None) => {
            tracing::warn!(
                "{}: no HEIGHT given, reading as unorganized",
                path.display()
            );
            (w, 1)
        }
        (None, Some((line, _))) => return Err(err(line, HeaderProblem::Missing("WIDTH"))),
        (Some((_, w)), Some((_, h))) => (w, h),
    };
    if u128::from(width) * u128::from(height) != u128::from(points) {
        return Err(err(
            points_line,
            HeaderProblem::PointsMismatch {
                points,
                width,
                height,
            },
        ));
    }

    // Binary data is checked exactly against the file by the data reader, and text data
    // allocates only as it parses; compressed data could claim an expansion no LZF stream
    // can reach, so bound it here, before anything is allocated from it.
    let unpacked = u128::from(points) * step;
    if encoding == PcdEncoding::BinaryCompressed && available >= 8 {
        let needed = 8 + unpacked.div_ceil(LZF_MAX_RATIO);
        if needed > u128::from(available) {
            return Err(err(
                points_line,
                HeaderProblem::TooLarge { needed, available },
            ));
        }
    }
    if encoding == PcdEncoding::BinaryCompressed && unpacked > u128::from(u32::MAX) {
        return Err(err(
            points_line,
            HeaderProblem::Other(format!(
                "{unpacked} bytes of points exceed binary_compressed's 4 GiB limit"
            )),
        ));
    }
    // Nothing this large fits in memory; refusing it keeps `usize` arithmetic exact.
    if unpacked > isize::MAX as u128 / 2 {
        return Err(err(
            points_line,
            HeaderProblem::TooLarge {
                needed: unpacked,
                available,
            },
        ));
    }

    Ok(Header {
        version: raw.version.unwrap_or_default(),
        fields,
        width: width as usize,
        height: height as usize,
        viewpoint: raw.viewpoint.unwrap_or_default(),
        encoding,
        data_offset,
        data_line,
    })
}

/// The header PCL 1.13 writes, for these fields, layout, viewpoint and encoding.
pub fn render(
    fields: &[Field],
    width: usize,
    height: usize,
    viewpoint: &Viewpoint,
    encoding: PcdEncoding,
) -> String {
    let mut h = String::from("# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\n");
    let list = |f: &dyn Fn(&Field) -> String| fields.iter().map(f).collect::<Vec<_>>().join(" ");
    let _ = writeln!(h, "FIELDS {}", list(&|f| f.name.clone()));
    let _ = writeln!(h, "SIZE {}", list(&|f| f.scalar.size().to_string()));
    let _ = writeln!(h, "TYPE {}", list(&|f| type_letter(f.scalar).to_string()));
    let _ = writeln!(h, "COUNT {}", list(&|f| f.count.to_string()));
    let _ = writeln!(h, "WIDTH {width}\nHEIGHT {height}");
    let vp = viewpoint.origin.iter().chain(&viewpoint.orientation);
    let vp: Vec<String> = vp.map(|&v| fmt_f32(v)).collect();
    let _ = writeln!(h, "VIEWPOINT {}", vp.join(" "));
    let _ = writeln!(h, "POINTS {}", width * height);
    let _ = writeln!(h, "DATA {}", encoding.keyword());
    h
}
