//! PLY points: the `vertex` element of ascii, binary_little_endian and binary_big_endian files.
//!
//! Vertex properties map onto the cloud as PCD fields do: `x y z` (any numeric type),
//! `nx ny nz` (or `normal_x …`) and `curvature` → [`Normals`], `red green blue [alpha]` (or
//! `r g b [a]`, `diffuse_red …`) → colour, `intensity`/`scalar_intensity` → intensity, `label`
//! → labels, any other scalar property → [`ExtraField`]. Other elements (faces, edges) are
//! checked and skipped, so meshes read as their vertices.
//!
//! Hand-written rather than built on a PLY crate so that every header error names its line, every
//! count is checked against the file size before allocation, and reading needs no per-vertex map.

use std::fmt::Write as _;
use std::path::Path;

use crate::io::error::{DataProblem, Error, HeaderProblem};
use crate::io::pcd::Field;
use crate::io::text;
use crate::io::{atomic_write, read_file};
use crate::{Cloud, ExtraField, Normals, Point, RgbStorage, Rgba, ScalarType};

/// PLY encodings.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum PlyEncoding {
    /// `format ascii 1.0`.
    Ascii,
    /// `format binary_little_endian 1.0`.
    BinaryLittleEndian,
    /// `format binary_big_endian 1.0`.
    BinaryBigEndian,
}

impl PlyEncoding {
    /// The word after `format` in the header.
    pub fn keyword(self) -> &'static str {
        match self {
            PlyEncoding::Ascii => "ascii",
            PlyEncoding::BinaryLittleEndian => "binary_little_endian",
            PlyEncoding::BinaryBigEndian => "binary_big_endian",
        }
    }
}

/// One property of an element.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Property {
    /// A scalar property.
    Scalar {
        /// Property name.
        name: String,
        /// Its type.
        scalar: ScalarType,
    },
    /// A list property (e.g. a face's `vertex_indices`).
    List {
        /// Property name.
        name: String,
        /// Type of the length prefix.
        len: ScalarType,
        /// Type of each item.
        item: ScalarType,
    },
}

/// One element of the header (`vertex`, `face`, …).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Element {
    /// Element name.
    pub name: String,
    /// Number of instances.
    pub count: usize,
    /// Properties in file order.
    pub properties: Vec<Property>,
    line: usize,
}

impl Element {
    /// Bytes per instance in binary, counting each list as its empty length prefix.
    fn min_size(&self) -> usize {
        self.properties
            .iter()
            .map(|p| match p {
                Property::Scalar { scalar, .. } => scalar.size(),
                Property::List { len, .. } => len.size(),
            })
            .sum()
    }
}

/// A parsed and checked PLY header.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Header {
    /// Encoding.
    pub encoding: PlyEncoding,
    /// Elements in file order.
    pub elements: Vec<Element>,
    /// `obj_info organized W H`, written by gpsort for organized clouds.
    pub organized: Option<(usize, usize)>,
    /// Offset of the first data byte.
    pub data_offset: usize,
    /// Line number of `end_header`.
    pub data_line: usize,
}

impl Header {
    /// The vertex element's scalar properties, as PCD-style fields (for `gpsort info`).
    pub fn fields(&self) -> Vec<Field> {
        self.vertex()
            .map(|v| {
                v.properties
                    .iter()
                    .filter_map(|p| match p {
                        Property::Scalar { name, scalar } => Some(Field::new(name, *scalar)),
                        Property::List { .. } => None,
                    })
                    .collect()
            })
            .unwrap_or_default()
    }

    fn vertex(&self) -> Option<&Element> {
        self.elements.iter().find(|e| e.name == "vertex")
    }
}

fn scalar_type(name: &str) -> Option<ScalarType> {
    Some(match name {
        "char" | "int8" => ScalarType::I8,
        "uchar" | "uint8" => ScalarType::U8,
        "short" | "int16" => ScalarType::I16,
        "ushort" | "uint16" => ScalarType::U16,
        "int" | "int32" => ScalarType::I32,
        "uint" | "uint32" => ScalarType::U32,
        "float" | "float32" => ScalarType::F32,
        "double" | "float64" => ScalarType::F64,
        _ => return None,
    })
}

/// PLY's name for a scalar type; PLY has no 64-bit integers.
fn type_name(s: ScalarType) -> Option<&'static str> {
    Some(match s {
        ScalarType::I8 => "char",
        ScalarType::U8 => "uchar",
        ScalarType::I16 => "short",
        ScalarType::U16 => "ushort",
        ScalarType::I32 => "int",
        ScalarType::U32 => "uint",
        ScalarType::F32 => "float",
        ScalarType::F64 => "double",
        ScalarType::I64 | ScalarType::U64 => return None,
    })
}

/// Parse and check the header; `path` is only for errors.
pub fn parse_header(bytes: &[u8], path: &Path) -> Result<Header, Error> {
    let err = |line: usize, problem: HeaderProblem| Error::Header {
        path: path.to_owned(),
        line,
        problem,
    };
    let mut encoding = None;
    let mut elements: Vec<Element> = Vec::new();
    let mut organized = None;
    let mut pos = 0;
    let mut line = 0;
    loop {
        if pos >= bytes.len() {
            return Err(err(line.max(1), HeaderProblem::Missing("end_header")));
        }
        line += 1;
        let end = bytes[pos..]
            .iter()
            .position(|&b| b == b'\n')
            .map_or(bytes.len(), |k| pos + k);
        let text = std::str::from_utf8(&bytes[pos..end])
            .ok()
            .filter(|t| !t.chars().any(|c| c.is_control() && c != '\t' && c != '\r'))
            .ok_or_else(|| err(line, HeaderProblem::NotText))?;
        pos = (end + 1).min(bytes.len());
        let tokens: Vec<&str> = text.split_ascii_whitespace().collect();
        let bad = |keyword: &'static str, expected: &'static str| {
            err(
                line,
                HeaderProblem::BadValue {
                    keyword,
                    value: text.trim().chars().take(60).collect(),
                    expected,
                },
            )
        };
        if line == 1 {
            if tokens != ["ply"] {
                return Err(bad("ply", "the magic line `ply`"));
            }
            continue;
        }
        match tokens.first().copied() {
            None => {}
            Some("comment") => {}
            Some("obj_info") => {
                if let ["obj_info", "organized", w, h] = tokens[..] {
                    organized = w.parse().ok().zip(h.parse().ok());
                }
            }
            Some("format") => {
                if encoding.is_some() {
                    return Err(err(line, HeaderProblem::Duplicate("format")));
                }
                encoding = Some(match tokens[1..] {
                    ["ascii", "1.0"] => PlyEncoding::Ascii,
                    ["binary_little_endian", "1.0"] => PlyEncoding::BinaryLittleEndian,
                    ["binary_big_endian", "1.0"] => PlyEncoding::BinaryBigEndian,
                    _ => {
                        return Err(bad(
                            "format",
                            "ascii, binary_little_endian or binary_big_endian, version 1.0",
                        ));
                    }
                });
            }
            Some("element") => {
                let [_, name, count] = tokens[..] else {
                    return Err(bad("element", "`element NAME COUNT`"));
                };
                let count = count
                    .parse::<u64>()
                    .ok()
                    .and_then(|c| usize::try_from(c).ok())
                    .ok_or_else(|| bad("element", "a count that is a non-negative integer"))?;
                elements.push(Element {
                    name: name.to_owned(),
                    count,
                    properties: Vec::new(),
                    line,
                });
            }
            Some("property") => {
                let Some(element) = elements.last_mut() else {
                    return Err(err(
                        line,
                        HeaderProblem::Other("property before any element".into()),
                    ));
                };
                let ty = |t: &str| {
                    scalar_type(t).ok_or_else(|| {
                        err(
                            line,
                            HeaderProblem::UnknownType {
                                field: tokens.last().copied().unwrap_or("").to_owned(),
                                kind: t.chars().take(40).collect(),
                                size: 0,
                            },
                        )
                    })
                };
                let property = match tokens[1..] {
                    ["list", len, item, name] => {
                        let len = ty(len)?;
                        if matches!(len, ScalarType::F32 | ScalarType::F64) {
                            return Err(bad("property", "an integer list-length type"));
                        }
                        Property::List {
                            name: name.to_owned(),
                            len,
                            item: ty(item)?,
                        }
                    }
                    [t, name] => Property::Scalar {
                        name: name.to_owned(),
                        scalar: ty(t)?,
                    },
                    _ => {
                        return Err(bad(
                            "property",
                            "`property TYPE NAME` or `property list T T NAME`",
                        ));
                    }
                };
                element.properties.push(property);
            }
            Some("end_header") => {
                let encoding =
                    encoding.ok_or_else(|| err(line, HeaderProblem::Missing("format")))?;
                let header = Header {
                    encoding,
                    elements,
                    organized,
                    data_offset: pos,
                    data_line: line,
                };
                check_sizes(&header, (bytes.len() - pos) as u64, path)?;
                return Ok(header);
            }
            Some(other) => {
                return Err(err(
                    line,
                    HeaderProblem::UnknownKeyword(other.chars().take(40).collect()),
                ));
            }
        }
    }
}

/// Refuse element counts the rest of the file cannot hold, before anything is allocated.
fn check_sizes(header: &Header, available: u64, path: &Path) -> Result<(), Error> {
    let mut needed: u128 = 0;
    for e in &header.elements {
        // Instances of nothing take no bytes, so no file size could bound their count.
        if e.properties.is_empty() && e.count > 0 {
            return Err(Error::Header {
                path: path.to_owned(),
                line: e.line,
                problem: HeaderProblem::Zero(format!("element `{}` has no properties", e.name)),
            });
        }
        // In text every value takes at least one character and one separator.
        let per = match header.encoding {
            PlyEncoding::Ascii => 2 * e.properties.len() as u128,
            _ => e.min_size() as u128,
        };
        needed += per * e.count as u128;
        if needed > u128::from(available) + 1 {
            return Err(Error::Header {
                path: path.to_owned(),
                line: e.line,
                problem: HeaderProblem::TooLarge { needed, available },
            });
        }
    }
    Ok(())
}

/// Reads values one at a time from the data, in the file's encoding.
struct Reader<'a> {
    data: &'a [u8],
    pos: usize,
    encoding: PlyEncoding,
    line: usize,
}

impl<'a> Reader<'a> {
    fn problem(&self, message: String) -> DataProblem {
        match self.encoding {
            PlyEncoding::Ascii => DataProblem::Line {
                line: self.line,
                message,
            },
            _ => DataProblem::Truncated {
                expected: self.pos as u64 + 1,
                available: self.data.len() as u64,
            },
        }
    }

    fn token(&mut self) -> Result<&'a str, DataProblem> {
        while let Some(&b) = self.data.get(self.pos) {
            if b == b'\n' {
                self.line += 1;
            }
            if !b.is_ascii_whitespace() {
                break;
            }
            self.pos += 1;
        }
        let start = self.pos;
        while self
            .data
            .get(self.pos)
            .is_some_and(|b| !b.is_ascii_whitespace())
        {
            self.pos += 1;
        }
        if start == self.pos {
            return Err(self.problem("the data ends early".into()));
        }
        let data: &'a [u8] = self.data;
        std::str::from_utf8(&data[start..self.pos]).map_err(|_| self.problem("not text".into()))
    }

    /// One value as little-endian bytes appended to `out`.
    fn value(&mut self, scalar: ScalarType, out: &mut Vec<u8>) -> Result<(), DataProblem> {
        let size = scalar.size();
        match self.encoding {
            PlyEncoding::Ascii => {
                let t = self.token()?;
                text::parse_value(t, scalar, out).ok_or_else(|| {
                    self.problem(format!(
                        "`{}` is not a {scalar:?}",
                        t.chars().take(40).collect::<String>()
                    ))
                })
            }
            binary => {
                let bytes = self
                    .data
                    .get(self.pos..self.pos + size)
                    .ok_or_else(|| self.problem(String::new()))?;
                self.pos += size;
                let at = out.len();
                out.extend_from_slice(bytes);
                if binary == PlyEncoding::BinaryBigEndian {
                    out[at..].reverse();
                }
                Ok(())
            }
        }
    }

    /// A list length (an integer; negative lengths are refused).
    fn length(&mut self, scalar: ScalarType) -> Result<usize, DataProblem> {
        let mut b = Vec::with_capacity(8);
        self.value(scalar, &mut b)?;
        let v = text::value_f64(scalar, &b);
        if v < 0.0 {
            return Err(self.problem(format!("negative list length {v}")));
        }
        Ok(v as usize)
    }

    /// Skip a list of `n` items, checking they are there.
    fn skip(&mut self, item: ScalarType, n: usize) -> Result<(), DataProblem> {
        match self.encoding {
            PlyEncoding::Ascii => {
                let mut scratch = Vec::with_capacity(8);
                for _ in 0..n {
                    scratch.clear();
                    self.value(item, &mut scratch)?;
                }
                Ok(())
            }
            _ => {
                let bytes = n
                    .checked_mul(item.size())
                    .ok_or_else(|| self.problem(String::new()))?;
                if self.data.len() - self.pos < bytes {
                    return Err(DataProblem::Truncated {
                        expected: (self.pos + bytes) as u64,
                        available: self.data.len() as u64,
                    });
                }
                self.pos += bytes;
                Ok(())
            }
        }
    }
}

/// Read a PLY file.
pub fn read(path: &Path) -> Result<Cloud, Error> {
    Ok(parse(&read_file(path)?, path)?.0)
}

/// Parse PLY bytes into the cloud of their vertices; `path` only names the source in errors.
pub fn parse(bytes: &[u8], path: &Path) -> Result<(Cloud, Header), Error> {
    if bytes.is_empty() {
        return Err(Error::Empty {
            path: path.to_owned(),
        });
    }
    let header = parse_header(bytes, path)?;
    let data_err = |problem| Error::Data {
        path: path.to_owned(),
        problem,
    };
    let mut r = Reader {
        data: &bytes[header.data_offset..],
        pos: 0,
        encoding: header.encoding,
        line: header.data_line + 1,
    };
    let mut columns: Option<(usize, Vec<Vec<u8>>)> = None;
    for (k, e) in header.elements.iter().enumerate() {
        let is_vertex = e.name == "vertex" && columns.is_none();
        if !is_vertex && e.count > 0 {
            tracing::debug!(
                "{}: skipping {} {} elements",
                path.display(),
                e.count,
                e.name
            );
        }
        let mut cols: Vec<Vec<u8>> = vec![Vec::new(); e.properties.len()];
        for _ in 0..e.count {
            for (p, col) in e.properties.iter().zip(cols.iter_mut()) {
                match p {
                    Property::Scalar { scalar, .. } if is_vertex => r.value(*scalar, col),
                    Property::Scalar { scalar, .. } => {
                        col.clear();
                        r.value(*scalar, col)
                    }
                    Property::List { len, item, .. } => {
                        let n = r.length(*len).map_err(data_err)?;
                        r.skip(*item, n)
                    }
                }
                .map_err(data_err)?;
            }
        }
        if is_vertex {
            columns = Some((k, cols));
        }
    }
    // Nothing may follow the last element but whitespace in text.
    let rest = &r.data[r.pos..];
    let trailing = match header.encoding {
        PlyEncoding::Ascii => rest.iter().any(|b| !b.is_ascii_whitespace()),
        _ => !rest.is_empty(),
    };
    if trailing {
        return Err(data_err(DataProblem::Trailing {
            expected: r.pos as u64,
            extra: rest.len() as u64,
        }));
    }
    let cloud = match columns {
        Some((k, cols)) => vertices_to_cloud(&header, &header.elements[k], &cols, path),
        None => {
            tracing::warn!("{}: no vertex element; the cloud is empty", path.display());
            Cloud::from_points(Vec::new())
        }
    };
    Ok((cloud, header))
}

/// What a vertex property becomes in the cloud.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Role {
    Coord(usize),
    Normal(usize),
    Colour(usize),
    Curvature,
    Intensity,
    Label,
    Extra,
    Skip,
}

fn role(name: &str, scalar: ScalarType) -> Role {
    let integer_label = matches!(scalar, ScalarType::U8 | ScalarType::U16 | ScalarType::U32);
    match name {
        "x" => Role::Coord(0),
        "y" => Role::Coord(1),
        "z" => Role::Coord(2),
        "nx" | "normal_x" => Role::Normal(0),
        "ny" | "normal_y" => Role::Normal(1),
        "nz" | "normal_z" => Role::Normal(2),
        "red" | "r" | "diffuse_red" => Role::Colour(0),
        "green" | "g" | "diffuse_green" => Role::Colour(1),
        "blue" | "b" | "diffuse_blue" => Role::Colour(2),
        "alpha" | "a" | "diffuse_alpha" => Role::Colour(3),
        "curvature" if scalar == ScalarType::F32 => Role::Curvature,
        "intensity" | "scalar_intensity" if scalar == ScalarType::F32 => Role::Intensity,
        "label" if integer_label => Role::Label,
        _ => Role::Extra,
    }
}

fn find(roles: &[Role], r: Role) -> Option<usize> {
    roles.iter().position(|&x| x == r)
}

fn as_f32(col: &[u8], scalar: ScalarType) -> Vec<f32> {
    col.chunks_exact(scalar.size())
        .map(|b| text::value_f64(scalar, b) as f32)
        .collect()
}

/// A colour channel as bytes: integers as they are (clamped), floats as 0..1 scaled to 0..255.
fn as_u8(col: &[u8], scalar: ScalarType) -> Vec<u8> {
    let float = matches!(scalar, ScalarType::F32 | ScalarType::F64);
    col.chunks_exact(scalar.size())
        .map(|b| {
            let v = text::value_f64(scalar, b);
            let v = if float { v * 255.0 } else { v };
            v.round().clamp(0.0, 255.0) as u8
        })
        .collect()
}

fn vertices_to_cloud(header: &Header, e: &Element, cols: &[Vec<u8>], path: &Path) -> Cloud {
    let n = e.count;
    let mut roles: Vec<Role> = Vec::new();
    // Known roles already given out: at most one each, so the check below stays cheap.
    let mut taken: Vec<Role> = Vec::new();
    for p in &e.properties {
        let r = match p {
            Property::Scalar { name, scalar } => role(name, *scalar),
            Property::List { name, .. } => {
                tracing::warn!("{}: skipping vertex list property `{name}`", path.display());
                Role::Skip
            }
        };
        // The first property of a role wins; later ones are carried as extras.
        let known = r != Role::Extra && r != Role::Skip;
        if known && taken.contains(&r) {
            roles.push(Role::Extra);
        } else {
            if known {
                taken.push(r);
            }
            roles.push(r);
        }
    }
    let scalar_of = |i: usize| match &e.properties[i] {
        Property::Scalar { scalar, .. } => *scalar,
        Property::List { item, .. } => *item,
    };

    let coord = |k| find(&roles, Role::Coord(k)).map(|i| as_f32(&cols[i], scalar_of(i)));
    let [x, y, z] = [0, 1, 2].map(|k| coord(k).unwrap_or_else(|| vec![f32::NAN; n]));
    let xyz: Vec<Point> = (0..n).map(|i| [x[i], y[i], z[i]]).collect();
    let mut cloud = match header.organized {
        Some((w, h)) if w.checked_mul(h) == Some(n) => Cloud::organized(w, h, xyz),
        _ => Cloud::from_points(xyz),
    };

    let channel = |k| find(&roles, Role::Colour(k)).map(|i| as_u8(&cols[i], scalar_of(i)));
    if let (Some(r), Some(g), Some(b)) = (channel(0), channel(1), channel(2)) {
        let a = channel(3);
        let storage = if a.is_some() {
            RgbStorage::U32Rgba
        } else {
            RgbStorage::FloatRgb
        };
        let rgba = (0..n)
            .map(|i| Rgba {
                r: r[i],
                g: g[i],
                b: b[i],
                a: a.as_ref().map_or(255, |a| a[i]),
            })
            .collect();
        cloud.set_rgba(rgba, storage);
    } else {
        // A lone colour channel is kept as data rather than lost.
        for k in 0..4 {
            if let Some(i) = find(&roles, Role::Colour(k)) {
                roles[i] = Role::Extra;
            }
        }
    }

    let normal = |k| find(&roles, Role::Normal(k)).map(|i| as_f32(&cols[i], scalar_of(i)));
    if let (Some(nx), Some(ny), Some(nz)) = (normal(0), normal(1), normal(2)) {
        let curvature = find(&roles, Role::Curvature).map(|i| as_f32(&cols[i], ScalarType::F32));
        cloud.set_normals(Normals::from_components(&nx, &ny, &nz, curvature));
    } else {
        for r in [
            Role::Normal(0),
            Role::Normal(1),
            Role::Normal(2),
            Role::Curvature,
        ] {
            if let Some(i) = find(&roles, r) {
                roles[i] = Role::Extra;
            }
        }
    }
    if let Some(i) = find(&roles, Role::Intensity) {
        cloud.set_intensity(as_f32(&cols[i], ScalarType::F32));
    }
    if let Some(i) = find(&roles, Role::Label) {
        let s = scalar_of(i);
        cloud.set_labels(
            cols[i]
                .chunks_exact(s.size())
                .map(|b| text::value_f64(s, b) as u32)
                .collect(),
        );
    }
    for (i, p) in e.properties.iter().enumerate() {
        if let (Role::Extra, Property::Scalar { name, scalar }) = (roles[i], p) {
            cloud.push_extra_field(ExtraField {
                name: name.clone(),
                scalar: *scalar,
                count: 1,
                data: cols[i].clone(),
            });
        }
    }
    cloud
}

/// One vertex property the writer emits: name, type and its little-endian column.
struct Column {
    name: String,
    scalar: ScalarType,
    data: Vec<u8>,
}

fn columns(cloud: &Cloud, path: &Path) -> Result<Vec<Column>, Error> {
    let f32s = |name: &str, v: &mut dyn Iterator<Item = f32>| Column {
        name: name.to_owned(),
        scalar: ScalarType::F32,
        data: v.flat_map(f32::to_le_bytes).collect(),
    };
    let xyz = cloud.xyz_raw();
    let mut out: Vec<Column> = ["x", "y", "z"]
        .iter()
        .enumerate()
        .map(|(k, name)| f32s(name, &mut xyz.iter().map(|p| p[k])))
        .collect();
    if let Some(nm) = cloud.normals() {
        for (k, name) in ["nx", "ny", "nz"].iter().enumerate() {
            let mut it = nm
                .normal
                .iter()
                .zip(&nm.valid)
                .map(|(v, &ok)| if ok { v[k] } else { f32::NAN });
            out.push(f32s(name, &mut it));
        }
        if let Some(c) = &nm.curvature {
            let mut it = c
                .iter()
                .zip(&nm.valid)
                .map(|(&v, &ok)| if ok { v } else { f32::NAN });
            out.push(f32s("curvature", &mut it));
        }
    }
    if let Some(rgba) = cloud.rgba() {
        let alpha = matches!(
            cloud.rgb_storage(),
            RgbStorage::U32Rgba | RgbStorage::FloatRgba
        );
        let names = ["red", "green", "blue", "alpha"];
        for (k, name) in names.iter().enumerate().take(if alpha { 4 } else { 3 }) {
            out.push(Column {
                name: (*name).to_owned(),
                scalar: ScalarType::U8,
                data: rgba.iter().map(|c| [c.r, c.g, c.b, c.a][k]).collect(),
            });
        }
    }
    if let Some(i) = cloud.intensity() {
        out.push(f32s("intensity", &mut i.iter().copied()));
    }
    if let Some(l) = cloud.labels() {
        out.push(Column {
            name: "label".into(),
            scalar: ScalarType::U32,
            data: l.iter().flat_map(|v| v.to_le_bytes()).collect(),
        });
    }
    for e in cloud.extra_fields() {
        if type_name(e.scalar).is_none() {
            return Err(Error::Unwritable {
                path: path.to_owned(),
                message: format!("PLY has no {:?} type for field `{}`", e.scalar, e.name),
            });
        }
        let s = e.scalar.size();
        for k in 0..e.count {
            // PLY properties are scalars: a field of COUNT n becomes name_0 … name_{n-1}.
            let name = if e.count == 1 {
                e.name.clone()
            } else {
                format!("{}_{k}", e.name)
            };
            let data = e
                .data
                .chunks_exact(e.stride())
                .flat_map(|p| p[k * s..(k + 1) * s].to_vec())
                .collect();
            out.push(Column {
                name,
                scalar: e.scalar,
                data,
            });
        }
    }
    Ok(out)
}

/// The bytes of a PLY file holding `cloud`'s points (invalid ones as NaN, so the grid survives).
pub fn to_bytes(cloud: &Cloud, encoding: PlyEncoding, path: &Path) -> Result<Vec<u8>, Error> {
    let cols = columns(cloud, path)?;
    let mut h = format!(
        "ply\nformat {} 1.0\ncomment written by gpsort\n",
        encoding.keyword()
    );
    if cloud.is_organized() {
        let _ = writeln!(h, "obj_info organized {} {}", cloud.width(), cloud.height());
    }
    let _ = writeln!(h, "element vertex {}", cloud.len());
    for c in &cols {
        let _ = writeln!(
            h,
            "property {} {}",
            type_name(c.scalar).unwrap_or("double"),
            c.name
        );
    }
    h.push_str("end_header\n");
    let mut out = h.into_bytes();
    let sizes: Vec<usize> = cols.iter().map(|c| c.scalar.size()).collect();
    let mut line = String::new();
    for i in 0..cloud.len() {
        line.clear();
        for (c, &s) in cols.iter().zip(&sizes) {
            let v = &c.data[i * s..(i + 1) * s];
            match encoding {
                PlyEncoding::Ascii => {
                    if !line.is_empty() {
                        line.push(' ');
                    }
                    text::push_value(&mut line, c.scalar, v);
                }
                PlyEncoding::BinaryLittleEndian => out.extend_from_slice(v),
                PlyEncoding::BinaryBigEndian => out.extend(v.iter().rev()),
            }
        }
        if encoding == PlyEncoding::Ascii {
            line.push('\n');
            out.extend_from_slice(line.as_bytes());
        }
    }
    Ok(out)
}

/// Write `cloud` as PLY, atomically.
pub fn write(path: &Path, cloud: &Cloud, encoding: PlyEncoding) -> Result<(), Error> {
    atomic_write(path, &to_bytes(cloud, encoding, path)?)
}
