//! Which PCD field feeds which [`Cloud`] channel, in both directions.
//!
//! Reading: `x y z` → coordinates (any numeric type, converted to f32), `rgb`/`rgba` → colour
//! (float or uint32 packing, remembered in [`RgbStorage`]; `rgb` reads as opaque), `normal_x normal_y normal_z` (+
//! `curvature`) → [`Normals`] with their own mask, `label` → labels, `intensity` → intensity,
//! `_` (PCL's padding) is dropped, and every other field, or a known name with an unexpected
//! type, is carried through as an [`ExtraField`].

use std::path::Path;

use super::body::column_offsets;
use super::header::{Field, Header};
use crate::io::text::{self, arr4};
use crate::{Cloud, ExtraField, Normals, Point, RgbStorage, Rgba, ScalarType};

/// What a file field becomes in the cloud.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Role {
    Coord(usize),
    Colour(RgbStorage),
    Normal(usize),
    Curvature,
    Label,
    Intensity,
    Padding,
    Extra,
}

fn one(f: &Field, s: ScalarType) -> bool {
    f.count == 1 && f.scalar == s
}

/// Assign a role to every field; the first field of a name wins, later duplicates are extras.
fn roles(fields: &[Field]) -> Vec<Role> {
    let has_normals = ["normal_x", "normal_y", "normal_z"].iter().all(|n| {
        fields
            .iter()
            .any(|f| f.name == *n && one(f, ScalarType::F32))
    });
    let mut taken: Vec<Role> = Vec::new();
    fields
        .iter()
        .map(|f| {
            let role = match f.name.as_str() {
                "x" if f.count == 1 => Role::Coord(0),
                "y" if f.count == 1 => Role::Coord(1),
                "z" if f.count == 1 => Role::Coord(2),
                "rgb" if one(f, ScalarType::F32) => Role::Colour(RgbStorage::FloatRgb),
                "rgb" if one(f, ScalarType::U32) || one(f, ScalarType::I32) => {
                    Role::Colour(RgbStorage::U32Rgb)
                }
                "rgba" if one(f, ScalarType::F32) => Role::Colour(RgbStorage::FloatRgba),
                "rgba" if one(f, ScalarType::U32) || one(f, ScalarType::I32) => {
                    Role::Colour(RgbStorage::U32Rgba)
                }
                "normal_x" if has_normals && one(f, ScalarType::F32) => Role::Normal(0),
                "normal_y" if has_normals && one(f, ScalarType::F32) => Role::Normal(1),
                "normal_z" if has_normals && one(f, ScalarType::F32) => Role::Normal(2),
                "curvature" if has_normals && one(f, ScalarType::F32) => Role::Curvature,
                "label"
                    if f.count == 1
                        && matches!(
                            f.scalar,
                            ScalarType::U8 | ScalarType::U16 | ScalarType::U32
                        ) =>
                {
                    Role::Label
                }
                "intensity" if one(f, ScalarType::F32) => Role::Intensity,
                "_" => Role::Padding,
                _ => Role::Extra,
            };
            let clash = |r: &Role| match (r, &role) {
                (Role::Colour(_), Role::Colour(_)) => true,
                (a, b) => a == b,
            };
            if role == Role::Extra || role == Role::Padding {
                return role;
            }
            // `taken` holds at most one entry per known role, so this stays linear in the
            // number of fields however many a header lists.
            if taken.iter().any(clash) {
                return Role::Extra;
            }
            taken.push(role);
            role
        })
        .collect()
}

fn f32_column(col: &[u8], scalar: ScalarType) -> Vec<f32> {
    if scalar == ScalarType::F32 {
        col.chunks_exact(4)
            .map(|b| f32::from_le_bytes(arr4(b)))
            .collect()
    } else {
        let s = scalar.size();
        col.chunks_exact(s)
            .map(|b| text::value_f64(scalar, b) as f32)
            .collect()
    }
}

fn u32_column(col: &[u8], scalar: ScalarType) -> Vec<u32> {
    match scalar.size() {
        1 => col.iter().map(|&b| u32::from(b)).collect(),
        2 => col
            .chunks_exact(2)
            .map(|b| u32::from(u16::from_le_bytes([b[0], b[1]])))
            .collect(),
        _ => col
            .chunks_exact(4)
            .map(|b| u32::from_le_bytes(arr4(b)))
            .collect(),
    }
}

/// Build the cloud from a field-major table laid out as `header` says.
pub fn table_to_cloud(header: &Header, table: &[u8], path: &Path) -> Cloud {
    let n = header.points();
    let offsets = column_offsets(&header.fields, n);
    let column = |i: usize| &table[offsets[i]..offsets[i] + header.fields[i].stride() * n];
    let roles = roles(&header.fields);

    let mut coords: [Option<usize>; 3] = [None, None, None];
    let mut normal: [Option<Vec<f32>>; 3] = [None, None, None];
    for (i, (f, role)) in header.fields.iter().zip(&roles).enumerate() {
        match role {
            Role::Coord(k) => {
                if f.scalar != ScalarType::F32 {
                    tracing::debug!(
                        "{}: field {} is {:?}, read as f32",
                        path.display(),
                        f.name,
                        f.scalar
                    );
                }
                coords[*k] = Some(i);
            }
            Role::Normal(k) => normal[*k] = Some(f32_column(column(i), f.scalar)),
            _ => {}
        }
    }
    let xyz: Vec<Point> = match coords {
        // The common case, straight from the three columns (this loop is most of a read).
        [Some(x), Some(y), Some(z)]
            if [x, y, z]
                .iter()
                .all(|&i| header.fields[i].scalar == ScalarType::F32) =>
        {
            let f = |b: &[u8]| f32::from_le_bytes(arr4(b));
            let cols = [column(x), column(y), column(z)].map(|c| c.chunks_exact(4));
            let [cx, cy, cz] = cols;
            cx.zip(cy)
                .zip(cz)
                .map(|((x, y), z)| [f(x), f(y), f(z)])
                .collect()
        }
        _ => {
            if coords.iter().any(Option::is_none) {
                tracing::warn!(
                    "{}: no x, y and z fields; every point is invalid",
                    path.display()
                );
            }
            let [x, y, z] = coords.map(|c| match c {
                Some(i) => f32_column(column(i), header.fields[i].scalar),
                None => vec![f32::NAN; n],
            });
            x.iter()
                .zip(&y)
                .zip(&z)
                .map(|((&x, &y), &z)| [x, y, z])
                .collect()
        }
    };
    let mut cloud = Cloud::organized(header.width, header.height, xyz);
    cloud.set_viewpoint(header.viewpoint);

    for (i, (f, role)) in header.fields.iter().zip(&roles).enumerate() {
        match *role {
            Role::Colour(storage) => {
                // `rgb` has no alpha: PCL leaves its fourth byte unset (often 0), and the cloud
                // reads colour without alpha as opaque. `rgba` keeps its alpha.
                let opaque = matches!(storage, RgbStorage::FloatRgb | RgbStorage::U32Rgb);
                let alpha = if opaque { 0xff00_0000 } else { 0 };
                let rgba = column(i)
                    .chunks_exact(4)
                    .map(|b| Rgba::from_packed(u32::from_le_bytes(arr4(b)) | alpha))
                    .collect();
                cloud.set_rgba(rgba, storage);
            }
            Role::Label => cloud.set_labels(u32_column(column(i), f.scalar)),
            Role::Intensity => cloud.set_intensity(f32_column(column(i), f.scalar)),
            Role::Extra => cloud.push_extra_field(ExtraField {
                name: f.name.clone(),
                scalar: f.scalar,
                count: f.count,
                data: column(i).to_vec(),
            }),
            Role::Padding => tracing::debug!("{}: skipping padding field `_`", path.display()),
            Role::Coord(_) | Role::Normal(_) | Role::Curvature => {}
        }
    }

    if let [Some(nx), Some(ny), Some(nz)] = normal {
        let curvature_at = roles.iter().position(|r| *r == Role::Curvature);
        let curvature = curvature_at.map(|i| f32_column(column(i), ScalarType::F32));
        cloud.set_normals(Normals::from_components(&nx, &ny, &nz, curvature));
    }
    cloud
}

/// The fields gpsort writes for this cloud and their field-major table.
///
/// Order follows PCL's point types: `x y z`, colour, normals and curvature, intensity, label,
/// then carried-through fields in the order they were read.
pub fn cloud_to_table(cloud: &Cloud) -> (Vec<Field>, Vec<u8>) {
    let mut t = TableBuilder {
        fields: Vec::new(),
        table: Vec::with_capacity(cloud.len() * 16),
    };
    let xyz = cloud.xyz_raw();
    for (k, name) in ["x", "y", "z"].into_iter().enumerate() {
        t.f32s(name, xyz.iter().map(|p| p[k]));
    }
    if let Some(rgba) = cloud.rgba() {
        let (name, scalar) = match cloud.rgb_storage() {
            RgbStorage::FloatRgb => ("rgb", ScalarType::F32),
            RgbStorage::U32Rgb => ("rgb", ScalarType::U32),
            RgbStorage::U32Rgba => ("rgba", ScalarType::U32),
            RgbStorage::FloatRgba => ("rgba", ScalarType::F32),
        };
        t.words(name, scalar, rgba.iter().map(|c| c.to_packed()));
    }
    if let Some(nm) = cloud.normals() {
        for (k, name) in ["normal_x", "normal_y", "normal_z"].into_iter().enumerate() {
            let masked = nm.normal.iter().zip(&nm.valid);
            t.f32s(
                name,
                masked.map(|(v, &ok)| if ok { v[k] } else { f32::NAN }),
            );
        }
        if let Some(c) = &nm.curvature {
            let masked = c.iter().zip(&nm.valid);
            t.f32s(
                "curvature",
                masked.map(|(&v, &ok)| if ok { v } else { f32::NAN }),
            );
        }
    }
    if let Some(intensity) = cloud.intensity() {
        t.f32s("intensity", intensity.iter().copied());
    }
    if let Some(labels) = cloud.labels() {
        t.words("label", ScalarType::U32, labels.iter().copied());
    }
    for e in cloud.extra_fields() {
        t.fields.push(Field {
            name: e.name.clone(),
            scalar: e.scalar,
            count: e.count,
        });
        t.table.extend_from_slice(&e.data);
    }
    (t.fields, t.table)
}

/// Bytes per point of what [`cloud_to_table`] writes.
pub fn point_step(cloud: &Cloud) -> usize {
    let normals = cloud
        .normals()
        .map_or(0, |n| 12 + n.curvature.as_ref().map_or(0, |_| 4));
    let flag = |b: bool| if b { 4 } else { 0 };
    12 + flag(cloud.rgba().is_some())
        + normals
        + flag(cloud.intensity().is_some())
        + flag(cloud.labels().is_some())
        + cloud
            .extra_fields()
            .iter()
            .map(ExtraField::stride)
            .sum::<usize>()
}

/// Appends one column at a time to a field-major table.
struct TableBuilder {
    fields: Vec<Field>,
    table: Vec<u8>,
}

impl TableBuilder {
    fn f32s(&mut self, name: &str, values: impl Iterator<Item = f32>) {
        self.fields.push(Field::new(name, ScalarType::F32));
        for v in values {
            self.table.extend_from_slice(&v.to_le_bytes());
        }
    }

    /// A 4-byte column given as bits (packed colour is stored as-is whatever its TYPE).
    fn words(&mut self, name: &str, scalar: ScalarType, values: impl Iterator<Item = u32>) {
        self.fields.push(Field::new(name, scalar));
        for v in values {
            self.table.extend_from_slice(&v.to_le_bytes());
        }
    }
}
