//! The point-cloud type: xyz with an explicit validity mask, optional per-point channels, and
//! the grid layout of the sensor image it came from.

use serde::{Deserialize, Serialize};

/// A 3-D point or direction, in metres for points.
pub type Point = [f32; 3];

/// Where the sensor was when the cloud was taken (PCD's `VIEWPOINT`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Viewpoint {
    /// Sensor origin.
    pub origin: Point,
    /// Sensor orientation as a unit quaternion `[w, x, y, z]`.
    pub orientation: [f32; 4],
}

impl Default for Viewpoint {
    fn default() -> Self {
        Viewpoint {
            origin: [0.0; 3],
            orientation: [1.0, 0.0, 0.0, 0.0],
        }
    }
}

/// A colour with alpha; files without alpha read as `a = 255`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Rgba {
    /// Red.
    pub r: u8,
    /// Green.
    pub g: u8,
    /// Blue.
    pub b: u8,
    /// Alpha.
    pub a: u8,
}

impl Rgba {
    /// An opaque colour.
    pub const fn rgb(r: u8, g: u8, b: u8) -> Self {
        Rgba { r, g, b, a: 255 }
    }

    /// PCL's packing: `a << 24 | r << 16 | g << 8 | b`.
    pub const fn to_packed(self) -> u32 {
        (self.a as u32) << 24 | (self.r as u32) << 16 | (self.g as u32) << 8 | self.b as u32
    }

    /// Inverse of [`Rgba::to_packed`].
    pub const fn from_packed(v: u32) -> Self {
        Rgba {
            a: (v >> 24) as u8,
            r: (v >> 16) as u8,
            g: (v >> 8) as u8,
            b: v as u8,
        }
    }
}

/// Surface normals and curvature, with their own validity: a point can be valid while its
/// normal is not (too few neighbours), and that is said by the mask, never by a NaN.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Normals {
    /// Unit normals; entries whose `valid` is false are `[0, 0, 0]`.
    pub normal: Vec<Point>,
    /// Surface variation λ0 / (λ0 + λ1 + λ2), when known; 0 where the normal is invalid.
    pub curvature: Option<Vec<f32>>,
    /// Whether each normal was computed.
    pub valid: Vec<bool>,
}

impl Normals {
    /// Normals from per-point components as files store them (NaN where there is none): a
    /// normal with any non-finite component is invalid, stored as zero, its curvature zero.
    pub fn from_components(
        nx: &[f32],
        ny: &[f32],
        nz: &[f32],
        mut curvature: Option<Vec<f32>>,
    ) -> Self {
        let n = nx.len();
        let mut normal = Vec::with_capacity(n);
        let mut valid = Vec::with_capacity(n);
        for i in 0..n {
            let v = [nx[i], ny[i], nz[i]];
            let ok = v.iter().all(|c| c.is_finite());
            normal.push(if ok { v } else { [0.0; 3] });
            valid.push(ok);
            if let (false, Some(c)) = (ok, curvature.as_mut()) {
                c[i] = 0.0;
            }
        }
        Normals {
            normal,
            curvature,
            valid,
        }
    }
}

/// The scalar type of a carried-through field (PCD's TYPE and SIZE).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum ScalarType {
    /// Signed integer of 1, 2, 4 or 8 bytes.
    I8,
    /// 2-byte signed integer.
    I16,
    /// 4-byte signed integer.
    I32,
    /// 8-byte signed integer.
    I64,
    /// 1-byte unsigned integer.
    U8,
    /// 2-byte unsigned integer.
    U16,
    /// 4-byte unsigned integer.
    U32,
    /// 8-byte unsigned integer.
    U64,
    /// 4-byte float.
    F32,
    /// 8-byte float.
    F64,
}

impl ScalarType {
    /// Size in bytes.
    pub const fn size(self) -> usize {
        match self {
            ScalarType::I8 | ScalarType::U8 => 1,
            ScalarType::I16 | ScalarType::U16 => 2,
            ScalarType::I32 | ScalarType::U32 | ScalarType::F32 => 4,
            ScalarType::I64 | ScalarType::U64 | ScalarType::F64 => 8,
        }
    }
}

/// A per-point field gpsort does not interpret, kept so that it survives a read/write round trip.
#[derive(Clone, Debug, PartialEq)]
pub struct ExtraField {
    /// Field name as in the file.
    pub name: String,
    /// Scalar type of each element.
    pub scalar: ScalarType,
    /// Elements per point (PCD's COUNT).
    pub count: usize,
    /// Raw little-endian bytes, point-major: `count * scalar.size()` bytes per point.
    pub data: Vec<u8>,
}

impl ExtraField {
    /// Bytes per point.
    pub fn stride(&self) -> usize {
        self.count * self.scalar.size()
    }
}

/// How colour was stored in the source file, so a writer can store it the same way.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum RgbStorage {
    /// PCL's `rgb` field: packed bytes reinterpreted as a float (TYPE F).
    #[default]
    FloatRgb,
    /// `rgb` as a uint32 (TYPE U).
    U32Rgb,
    /// `rgba` as a uint32, alpha meaningful.
    U32Rgba,
    /// `rgba` reinterpreted as a float.
    FloatRgba,
}

/// A point cloud, organized (a `width × height` grid, row-major, like a depth image) or
/// unorganized (`height == 1`, PCL's convention).
///
/// Validity is explicit: `is_valid(i)` says whether point `i` has a measurement. The stored
/// coordinates of an invalid point are NaN (so writers reproduce the sensor's files), but no
/// accessor hands them out as a point: use [`Cloud::point`], [`Cloud::valid_points`] or
/// [`Cloud::valid_subset`], which see only valid points.
#[derive(Clone, Debug, PartialEq)]
pub struct Cloud {
    width: usize,
    height: usize,
    xyz: Vec<Point>,
    valid: Vec<bool>,
    rgba: Option<Vec<Rgba>>,
    rgb_storage: RgbStorage,
    normals: Option<Normals>,
    label: Option<Vec<u32>>,
    intensity: Option<Vec<f32>>,
    extra: Vec<ExtraField>,
    viewpoint: Viewpoint,
}

const INVALID: Point = [f32::NAN; 3];

fn is_finite(p: &Point) -> bool {
    p[0].is_finite() && p[1].is_finite() && p[2].is_finite()
}

impl Cloud {
    /// An unorganized cloud; a point with any non-finite coordinate is invalid.
    pub fn from_points(points: Vec<Point>) -> Self {
        let n = points.len();
        Self::with_layout(n, 1, points)
    }

    /// An organized `width × height` cloud, row-major; a point with any non-finite coordinate is
    /// invalid. Panics if `points.len() != width * height` (a programming error, not bad input:
    /// readers check sizes and return errors before calling this).
    pub fn organized(width: usize, height: usize, points: Vec<Point>) -> Self {
        Self::with_layout(width, height, points)
    }

    fn with_layout(width: usize, height: usize, mut xyz: Vec<Point>) -> Self {
        assert_eq!(
            xyz.len(),
            width * height,
            "cloud layout {width}x{height} does not match {} points",
            xyz.len()
        );
        let valid: Vec<bool> = xyz.iter().map(is_finite).collect();
        for (p, &v) in xyz.iter_mut().zip(&valid) {
            if !v {
                *p = INVALID;
            }
        }
        Cloud {
            width,
            height,
            xyz,
            valid,
            rgba: None,
            rgb_storage: RgbStorage::default(),
            normals: None,
            label: None,
            intensity: None,
            extra: Vec::new(),
            viewpoint: Viewpoint::default(),
        }
    }

    /// Number of points, valid or not.
    pub fn len(&self) -> usize {
        self.xyz.len()
    }

    /// True if the cloud has no points at all.
    pub fn is_empty(&self) -> bool {
        self.xyz.is_empty()
    }

    /// Grid width (the point count for an unorganized cloud).
    pub fn width(&self) -> usize {
        self.width
    }

    /// Grid height (1 for an unorganized cloud).
    pub fn height(&self) -> usize {
        self.height
    }

    /// PCL's definition: organized when `height > 1`.
    pub fn is_organized(&self) -> bool {
        self.height > 1
    }

    /// Whether point `i` has a measurement.
    pub fn is_valid(&self, i: usize) -> bool {
        self.valid[i]
    }

    /// The validity mask, one entry per point.
    pub fn validity(&self) -> &[bool] {
        &self.valid
    }

    /// Number of valid points.
    pub fn valid_count(&self) -> usize {
        self.valid.iter().filter(|&&v| v).count()
    }

    /// Point `i` if it is valid.
    pub fn point(&self, i: usize) -> Option<Point> {
        self.valid[i].then(|| self.xyz[i])
    }

    /// Point at grid position (`col`, `row`) if it is inside the grid and valid.
    pub fn at(&self, col: usize, row: usize) -> Option<Point> {
        (col < self.width && row < self.height)
            .then(|| self.point(row * self.width + col))
            .flatten()
    }

    /// `(index, point)` for every valid point, in index order.
    pub fn valid_points(&self) -> impl Iterator<Item = (usize, Point)> + '_ {
        self.xyz
            .iter()
            .zip(&self.valid)
            .enumerate()
            .filter(|(_, (_, v))| **v)
            .map(|(i, (p, _))| (i, *p))
    }

    /// All stored coordinates, NaN where invalid. For writers and for code that checks
    /// [`Cloud::validity`] itself; everything else should use [`Cloud::valid_points`].
    pub fn xyz_raw(&self) -> &[Point] {
        &self.xyz
    }

    /// Mark point `i` invalid (its coordinates become NaN in storage).
    pub fn invalidate(&mut self, i: usize) {
        self.valid[i] = false;
        self.xyz[i] = INVALID;
    }

    /// Replace the coordinate of point `i`; a non-finite point makes it invalid.
    pub fn set_point(&mut self, i: usize, p: Point) {
        if is_finite(&p) {
            self.xyz[i] = p;
            self.valid[i] = true;
        } else {
            self.invalidate(i);
        }
    }

    /// Multiply every coordinate and the sensor origin by `s` (a change of unit: 0.001 reads
    /// millimetres as metres). Invalid points stay invalid; normals, being directions, stay.
    pub fn scale_coordinates(&mut self, s: f32) {
        for i in 0..self.xyz.len() {
            if self.valid[i] {
                // set_point: a coordinate that overflows makes the point invalid.
                self.set_point(i, self.xyz[i].map(|c| c * s));
            }
        }
        self.viewpoint.origin = self.viewpoint.origin.map(|c| c * s);
    }

    /// Colours, if the cloud has them.
    pub fn rgba(&self) -> Option<&[Rgba]> {
        self.rgba.as_deref()
    }

    /// How colour was (or will be) stored in a file.
    pub fn rgb_storage(&self) -> RgbStorage {
        self.rgb_storage
    }

    /// Set colours (one per point) and how a writer should store them.
    pub fn set_rgba(&mut self, rgba: Vec<Rgba>, storage: RgbStorage) {
        assert_eq!(rgba.len(), self.len(), "one colour per point");
        self.rgba = Some(rgba);
        self.rgb_storage = storage;
    }

    /// Drop the colour channel.
    pub fn clear_rgba(&mut self) {
        self.rgba = None;
    }

    /// Normals, if computed or read.
    pub fn normals(&self) -> Option<&Normals> {
        self.normals.as_ref()
    }

    /// Attach normals (one per point).
    pub fn set_normals(&mut self, normals: Normals) {
        assert_eq!(normals.normal.len(), self.len(), "one normal per point");
        assert_eq!(normals.valid.len(), self.len(), "one normal flag per point");
        if let Some(c) = &normals.curvature {
            assert_eq!(c.len(), self.len(), "one curvature per point");
        }
        self.normals = Some(normals);
    }

    /// Drop the normals.
    pub fn clear_normals(&mut self) {
        self.normals = None;
    }

    /// Labels, if present.
    pub fn labels(&self) -> Option<&[u32]> {
        self.label.as_deref()
    }

    /// Set labels (one per point).
    pub fn set_labels(&mut self, labels: Vec<u32>) {
        assert_eq!(labels.len(), self.len(), "one label per point");
        self.label = Some(labels);
    }

    /// Drop the labels.
    pub fn clear_labels(&mut self) {
        self.label = None;
    }

    /// Intensities, if present.
    pub fn intensity(&self) -> Option<&[f32]> {
        self.intensity.as_deref()
    }

    /// Set intensities (one per point).
    pub fn set_intensity(&mut self, intensity: Vec<f32>) {
        assert_eq!(intensity.len(), self.len(), "one intensity per point");
        self.intensity = Some(intensity);
    }

    /// Fields carried through from a file without interpretation.
    pub fn extra_fields(&self) -> &[ExtraField] {
        &self.extra
    }

    /// Add a carried-through field.
    pub fn push_extra_field(&mut self, field: ExtraField) {
        assert_eq!(
            field.data.len(),
            field.stride() * self.len(),
            "extra field {} has the wrong size",
            field.name
        );
        self.extra.push(field);
    }

    /// Drop every carried-through field.
    pub fn clear_extra_fields(&mut self) {
        self.extra.clear();
    }

    /// The sensor viewpoint.
    pub fn viewpoint(&self) -> Viewpoint {
        self.viewpoint
    }

    /// Set the sensor viewpoint.
    pub fn set_viewpoint(&mut self, viewpoint: Viewpoint) {
        self.viewpoint = viewpoint;
    }

    /// Axis-aligned bounds `(min, max)` of the valid points, `None` if there are none.
    pub fn bounds(&self) -> Option<(Point, Point)> {
        let mut it = self.valid_points();
        let (_, first) = it.next()?;
        Some(it.fold((first, first), |(mut lo, mut hi), (_, p)| {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
            (lo, hi)
        }))
    }

    /// The valid points as a dense unorganized cloud, every channel carried along, with the map
    /// back to this cloud's indices.
    pub fn valid_subset(&self) -> Subset {
        let index: Vec<u32> = self.valid_points().map(|(i, _)| i as u32).collect();
        self.select(index)
    }

    /// The given points (in the given order) as an unorganized cloud, every channel carried
    /// along, with the map back. Invalid indices stay invalid. Panics on an index out of range.
    pub fn select(&self, index: Vec<u32>) -> Subset {
        let pick = |i: &u32| *i as usize;
        let xyz: Vec<Point> = index.iter().map(|i| self.xyz[pick(i)]).collect();
        let mut cloud = Cloud::from_points(xyz);
        cloud.viewpoint = self.viewpoint;
        cloud.rgb_storage = self.rgb_storage;
        cloud.rgba = self
            .rgba
            .as_ref()
            .map(|c| index.iter().map(|i| c[pick(i)]).collect());
        cloud.label = self
            .label
            .as_ref()
            .map(|c| index.iter().map(|i| c[pick(i)]).collect());
        cloud.intensity = self
            .intensity
            .as_ref()
            .map(|c| index.iter().map(|i| c[pick(i)]).collect());
        cloud.normals = self.normals.as_ref().map(|n| Normals {
            normal: index.iter().map(|i| n.normal[pick(i)]).collect(),
            curvature: n
                .curvature
                .as_ref()
                .map(|c| index.iter().map(|i| c[pick(i)]).collect()),
            valid: index.iter().map(|i| n.valid[pick(i)]).collect(),
        });
        cloud.extra = self
            .extra
            .iter()
            .map(|f| {
                let s = f.stride();
                let mut data = Vec::with_capacity(s * index.len());
                for i in &index {
                    data.extend_from_slice(&f.data[pick(i) * s..(pick(i) + 1) * s]);
                }
                ExtraField { data, ..f.clone() }
            })
            .collect();
        Subset {
            cloud,
            index,
            source_width: self.width,
            source_height: self.height,
        }
    }
}

/// Some points of a cloud taken out as their own unorganized cloud, with the map back to where
/// each came from, so results computed on the subset can be written back onto the source grid.
#[derive(Clone, Debug, PartialEq)]
pub struct Subset {
    /// The selected points.
    pub cloud: Cloud,
    /// `index[j]` is the source index of `cloud`'s point `j`.
    pub index: Vec<u32>,
    /// Width of the source cloud.
    pub source_width: usize,
    /// Height of the source cloud.
    pub source_height: usize,
}

impl Subset {
    /// Number of points in the source cloud.
    pub fn source_len(&self) -> usize {
        self.source_width * self.source_height
    }

    /// Spread one value per subset point back onto the source layout, `fill` elsewhere.
    pub fn scatter<T: Clone>(&self, values: &[T], fill: T) -> Vec<T> {
        assert_eq!(values.len(), self.index.len(), "one value per subset point");
        let mut out = vec![fill; self.source_len()];
        for (v, &i) in values.iter().zip(&self.index) {
            out[i as usize] = v.clone();
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nan_points_are_invalid_and_never_handed_out() {
        let c = Cloud::organized(
            2,
            2,
            vec![
                [0.0, 0.0, 1.0],
                [f32::NAN, 0.0, 1.0],
                [1.0, f32::INFINITY, 1.0],
                [1.0, 1.0, 1.0],
            ],
        );
        assert!(c.is_organized());
        assert_eq!(c.valid_count(), 2);
        assert_eq!(c.point(1), None);
        assert_eq!(c.at(1, 1), Some([1.0, 1.0, 1.0]));
        assert_eq!(c.at(2, 0), None);
        assert!(
            c.valid_points()
                .all(|(_, p)| p.iter().all(|v| v.is_finite()))
        );
        assert_eq!(c.bounds(), Some(([0.0, 0.0, 1.0], [1.0, 1.0, 1.0])));
    }

    #[test]
    fn valid_subset_scatters_back_onto_the_grid() {
        let mut c = Cloud::organized(3, 1, vec![[1.0; 3], [f32::NAN; 3], [2.0; 3]]);
        c.set_labels(vec![7, 8, 9]);
        let s = c.valid_subset();
        assert_eq!(s.index, vec![0, 2]);
        assert_eq!(s.cloud.labels(), Some(&[7, 9][..]));
        assert_eq!(s.scatter(&[10u32, 20], 0), vec![10, 0, 20]);
    }

    #[test]
    fn packed_colour_round_trips() {
        let c = Rgba {
            r: 1,
            g: 2,
            b: 3,
            a: 4,
        };
        assert_eq!(c.to_packed(), 0x0401_0203);
        assert_eq!(Rgba::from_packed(c.to_packed()), c);
    }
}
