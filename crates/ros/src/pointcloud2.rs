//! `sensor_msgs/PointCloud2`: the message, its conversion to and from [`Cloud`].
//!
//! The message is a byte blob described by a list of fields (name, offset, datatype, count)
//! plus `point_step` (bytes per point) and `row_step` (bytes per row), so a reader must honour
//! any field order, any padding between fields, points and rows, and either byte order. The
//! same struct serves ROS 1 and ROS 2; only the wire encoding of the envelope differs
//! (see [`crate::ros1`] and [`crate::codec`]).

use gpsort_cloud::{Cloud, ExtraField, Point, RgbStorage, Rgba, ScalarType};

use crate::DecodeError;

/// A time stamp (ROS 1 `time`, ROS 2 `builtin_interfaces/Time`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord)]
pub struct Stamp {
    /// Whole seconds.
    pub sec: u32,
    /// Nanoseconds within the second.
    pub nanosec: u32,
}

impl Stamp {
    /// From nanoseconds since the epoch.
    pub fn from_nanos(ns: u64) -> Self {
        Stamp {
            sec: (ns / 1_000_000_000) as u32,
            nanosec: (ns % 1_000_000_000) as u32,
        }
    }

    /// Nanoseconds since the epoch.
    pub fn as_nanos(self) -> u64 {
        self.sec as u64 * 1_000_000_000 + self.nanosec as u64
    }
}

/// `std_msgs/Header` (ROS 2 drops `seq`; it is 0 there).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Header {
    /// ROS 1 sequence number.
    pub seq: u32,
    /// Acquisition time.
    pub stamp: Stamp,
    /// Coordinate frame of the points.
    pub frame_id: String,
}

/// The scalar types of `sensor_msgs/PointField`, with their wire codes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum Datatype {
    /// INT8 = 1.
    Int8 = 1,
    /// UINT8 = 2.
    Uint8 = 2,
    /// INT16 = 3.
    Int16 = 3,
    /// UINT16 = 4.
    Uint16 = 4,
    /// INT32 = 5.
    Int32 = 5,
    /// UINT32 = 6.
    Uint32 = 6,
    /// FLOAT32 = 7.
    Float32 = 7,
    /// FLOAT64 = 8.
    Float64 = 8,
}

impl Datatype {
    /// From the wire code.
    pub fn from_code(code: u8) -> Option<Self> {
        Some(match code {
            1 => Datatype::Int8,
            2 => Datatype::Uint8,
            3 => Datatype::Int16,
            4 => Datatype::Uint16,
            5 => Datatype::Int32,
            6 => Datatype::Uint32,
            7 => Datatype::Float32,
            8 => Datatype::Float64,
            _ => return None,
        })
    }

    /// Bytes per element.
    pub fn size(self) -> usize {
        self.scalar().size()
    }

    /// The matching cloud scalar type.
    pub fn scalar(self) -> ScalarType {
        match self {
            Datatype::Int8 => ScalarType::I8,
            Datatype::Uint8 => ScalarType::U8,
            Datatype::Int16 => ScalarType::I16,
            Datatype::Uint16 => ScalarType::U16,
            Datatype::Int32 => ScalarType::I32,
            Datatype::Uint32 => ScalarType::U32,
            Datatype::Float32 => ScalarType::F32,
            Datatype::Float64 => ScalarType::F64,
        }
    }
}

/// `sensor_msgs/PointField`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PointField {
    /// Field name (`x`, `rgb`, `intensity`, …).
    pub name: String,
    /// Byte offset within a point.
    pub offset: u32,
    /// Wire code of the scalar type (see [`Datatype`]); kept raw so bad codes can be reported.
    pub datatype: u8,
    /// Elements per point.
    pub count: u32,
}

impl PointField {
    /// A field of one element.
    pub fn new(name: &str, offset: u32, datatype: Datatype) -> Self {
        PointField {
            name: name.to_owned(),
            offset,
            datatype: datatype as u8,
            count: 1,
        }
    }
}

/// `sensor_msgs/PointCloud2`.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct PointCloud2 {
    /// Stamp and frame.
    pub header: Header,
    /// Rows (1 for an unorganized cloud).
    pub height: u32,
    /// Points per row.
    pub width: u32,
    /// What each point holds, where.
    pub fields: Vec<PointField>,
    /// Byte order of `data`.
    pub is_bigendian: bool,
    /// Bytes per point.
    pub point_step: u32,
    /// Bytes per row.
    pub row_step: u32,
    /// The points.
    pub data: Vec<u8>,
    /// True if no point is invalid (a promise the sender makes; gpsort checks anyway).
    pub is_dense: bool,
}

/// The most points gpsort accepts in one message (a 4K depth image is 8.3 M); beyond that a
/// length field is more likely garbage than a sensor.
pub const MAX_POINTS: u64 = 1 << 25;

/// Reads one scalar at a byte position in either byte order, as f64 (exact for every type but
/// 64-bit integers beyond 2^53, which no coordinate is).
#[derive(Clone, Copy)]
struct Reader {
    offset: usize,
    datatype: Datatype,
    big: bool,
}

impl Reader {
    fn bytes<const N: usize>(&self, point: &[u8]) -> [u8; N] {
        let mut b = [0u8; N];
        b.copy_from_slice(&point[self.offset..self.offset + N]);
        if self.big {
            b.reverse();
        }
        b
    }

    /// The little-endian bytes of the element, for carrying a field through unchanged.
    fn le_bytes(&self, point: &[u8], out: &mut Vec<u8>) {
        let n = self.datatype.size();
        let s = &point[self.offset..self.offset + n];
        if self.big {
            out.extend(s.iter().rev());
        } else {
            out.extend_from_slice(s);
        }
    }

    fn f32(&self, point: &[u8]) -> f32 {
        match self.datatype {
            Datatype::Float32 => f32::from_le_bytes(self.bytes(point)),
            _ => self.f64(point) as f32,
        }
    }

    fn f64(&self, point: &[u8]) -> f64 {
        match self.datatype {
            Datatype::Int8 => self.bytes::<1>(point)[0] as i8 as f64,
            Datatype::Uint8 => self.bytes::<1>(point)[0] as f64,
            Datatype::Int16 => i16::from_le_bytes(self.bytes(point)) as f64,
            Datatype::Uint16 => u16::from_le_bytes(self.bytes(point)) as f64,
            Datatype::Int32 => i32::from_le_bytes(self.bytes(point)) as f64,
            Datatype::Uint32 => u32::from_le_bytes(self.bytes(point)) as f64,
            Datatype::Float32 => f32::from_le_bytes(self.bytes(point)) as f64,
            Datatype::Float64 => f64::from_le_bytes(self.bytes(point)),
        }
    }

    /// The element's raw 32 bits (for packed colour), whatever its declared type.
    fn bits32(&self, point: &[u8]) -> Option<u32> {
        (self.datatype.size() == 4).then(|| u32::from_le_bytes(self.bytes(point)))
    }
}

impl PointCloud2 {
    /// Number of points the layout claims.
    pub fn len(&self) -> u64 {
        self.width as u64 * self.height as u64
    }

    /// True if the layout claims no points.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Check the layout and make a reader for every field, failing on anything inconsistent.
    fn readers(&self) -> Result<Vec<(&PointField, Reader)>, DecodeError> {
        let mut out = Vec::with_capacity(self.fields.len());
        for f in &self.fields {
            let datatype =
                Datatype::from_code(f.datatype).ok_or_else(|| DecodeError::BadDatatype {
                    field: f.name.clone(),
                    datatype: f.datatype,
                })?;
            if f.count == 0 {
                continue;
            }
            let end = f.offset as u64 + datatype.size() as u64 * f.count as u64;
            if end > self.point_step as u64 {
                return Err(DecodeError::FieldOutsidePoint {
                    field: f.name.clone(),
                    end,
                    point_step: self.point_step,
                });
            }
            // Keep the first of duplicated names, as PCL does.
            if out
                .iter()
                .any(|(g, _): &(&PointField, Reader)| g.name == f.name)
            {
                continue;
            }
            let reader = Reader {
                offset: f.offset as usize,
                datatype,
                big: self.is_bigendian,
            };
            out.push((f, reader));
        }
        Ok(out)
    }

    fn check_layout(&self) -> Result<(), DecodeError> {
        let n = self.len();
        if n > MAX_POINTS {
            return Err(DecodeError::TooLarge {
                points: n,
                limit: MAX_POINTS,
            });
        }
        if n == 0 {
            return Ok(());
        }
        if self.point_step == 0 {
            return Err(DecodeError::Layout("point_step is 0".into()));
        }
        let row_bytes = self.width as u64 * self.point_step as u64;
        if (self.row_step as u64) < row_bytes {
            return Err(DecodeError::Layout(format!(
                "row_step {} is less than width {} × point_step {}",
                self.row_step, self.width, self.point_step
            )));
        }
        // The last row needs only its points, not its padding.
        let need = (self.height as u64 - 1) * self.row_step as u64 + row_bytes;
        if (self.data.len() as u64) < need {
            return Err(DecodeError::Layout(format!(
                "data has {} bytes; {}×{} points with point_step {} and row_step {} need {need}",
                self.data.len(),
                self.width,
                self.height,
                self.point_step,
                self.row_step
            )));
        }
        Ok(())
    }

    /// Call `f` with each point's bytes, row by row (the layout must have been checked).
    fn each_point(&self, mut f: impl FnMut(&[u8])) {
        let (w, ps, rs) = (
            self.width as usize,
            self.point_step as usize,
            self.row_step as usize,
        );
        for r in 0..self.height as usize {
            let row = &self.data[r * rs..r * rs + w * ps];
            row.chunks_exact(ps).for_each(&mut f);
        }
    }

    /// Decode into a [`Cloud`]: organized when `height > 1`. Points with a non-finite
    /// coordinate are invalid (whatever `is_dense` says). `rgb`/`rgba` (float-packed or 32-bit
    /// integer) become colours, `label` labels, `intensity` intensities; every other field is
    /// carried through as an [`ExtraField`] in little-endian order.
    pub fn to_cloud(&self) -> Result<Cloud, DecodeError> {
        let readers = self.readers()?;
        let find = |name: &str| {
            readers
                .iter()
                .find(|(f, _)| f.name == name)
                .map(|(_, r)| *r)
        };
        let (x, y, z) = match (find("x"), find("y"), find("z")) {
            (Some(x), Some(y), Some(z)) => (x, y, z),
            (x, y, z) => {
                let missing: Vec<&str> = [("x", x), ("y", y), ("z", z)]
                    .iter()
                    .filter(|(_, r)| r.is_none())
                    .map(|(n, _)| *n)
                    .collect();
                let fields: Vec<&str> = self.fields.iter().map(|f| f.name.as_str()).collect();
                return Err(DecodeError::MissingXyz {
                    fields: fields.join(", "),
                    missing: missing.join(", "),
                });
            }
        };
        self.check_layout()?;

        let (w, h) = (self.width as usize, self.height as usize);
        let n = w * h;

        let mut xyz: Vec<Point> = Vec::with_capacity(n);
        if [x, y, z]
            .iter()
            .all(|r| r.datatype == Datatype::Float32 && !r.big)
        {
            // The common case (every depth camera driver): three little-endian floats.
            let f = |p: &[u8], o: usize| f32::from_le_bytes([p[o], p[o + 1], p[o + 2], p[o + 3]]);
            self.each_point(|p| xyz.push([f(p, x.offset), f(p, y.offset), f(p, z.offset)]));
        } else {
            self.each_point(|p| xyz.push([x.f32(p), y.f32(p), z.f32(p)]));
        }
        let mut cloud = if h > 1 {
            Cloud::organized(w, h, xyz)
        } else {
            Cloud::from_points(xyz)
        };

        let colour = [("rgba", find("rgba")), ("rgb", find("rgb"))]
            .into_iter()
            .find_map(|(name, r)| r.map(|r| (name, r)));
        let mut used = vec!["x", "y", "z"];
        if let Some((name, r)) = colour
            && r.datatype.size() == 4
        {
            let alpha = name == "rgba";
            let float = r.datatype == Datatype::Float32;
            let mut rgba: Vec<Rgba> = Vec::with_capacity(n);
            self.each_point(|p| {
                let c = Rgba::from_packed(r.bits32(p).unwrap_or(0));
                rgba.push(if alpha { c } else { Rgba { a: 255, ..c } });
            });
            let storage = match (alpha, float) {
                (false, true) => RgbStorage::FloatRgb,
                (false, false) => RgbStorage::U32Rgb,
                (true, false) => RgbStorage::U32Rgba,
                (true, true) => RgbStorage::FloatRgba,
            };
            cloud.set_rgba(rgba, storage);
            used.push(name);
        }
        if let Some(r) = find("label")
            && matches!(
                r.datatype,
                Datatype::Uint32 | Datatype::Int32 | Datatype::Uint16 | Datatype::Uint8
            )
        {
            let mut labels = Vec::with_capacity(n);
            self.each_point(|p| labels.push(r.f64(p) as u32));
            cloud.set_labels(labels);
            used.push("label");
        }
        if let Some(r) = find("intensity") {
            let mut v = Vec::with_capacity(n);
            self.each_point(|p| v.push(r.f32(p)));
            cloud.set_intensity(v);
            used.push("intensity");
        }
        for (f, r) in &readers {
            if used.contains(&f.name.as_str()) {
                continue;
            }
            let size = r.datatype.size();
            let mut data = Vec::with_capacity(n * size * f.count as usize);
            self.each_point(|p| {
                for k in 0..f.count as usize {
                    let rk = Reader {
                        offset: r.offset + k * size,
                        ..*r
                    };
                    rk.le_bytes(p, &mut data);
                }
            });
            cloud.push_extra_field(ExtraField {
                name: f.name.clone(),
                scalar: r.datatype.scalar(),
                count: f.count as usize,
                data,
            });
        }
        Ok(cloud)
    }

    /// Encode a cloud the way PCL's `toROSMsg` does for `PointXYZRGB` (little-endian `x y z`
    /// float32, then `rgb` float-packed when the cloud has colour, then `label` uint32 when it
    /// has labels), 4-byte aligned. Invalid points are written as NaN; `is_dense` says whether
    /// there are any.
    pub fn from_cloud(cloud: &Cloud, header: Header) -> Self {
        let mut fields = vec![
            PointField::new("x", 0, Datatype::Float32),
            PointField::new("y", 4, Datatype::Float32),
            PointField::new("z", 8, Datatype::Float32),
        ];
        let mut step = 12u32;
        let rgba = cloud.rgba();
        if rgba.is_some() {
            fields.push(PointField::new("rgb", step, Datatype::Float32));
            step += 4;
        }
        let labels = cloud.labels();
        if labels.is_some() {
            fields.push(PointField::new("label", step, Datatype::Uint32));
            step += 4;
        }
        let n = cloud.len();
        let mut data = Vec::with_capacity(n * step as usize);
        for (i, p) in cloud.xyz_raw().iter().enumerate() {
            for v in p {
                data.extend_from_slice(&v.to_le_bytes());
            }
            if let Some(c) = rgba {
                // PCL's float-packed `rgb` carries the alpha byte too (255 for PointXYZRGB);
                // writing the colour's own alpha keeps round trips exact.
                data.extend_from_slice(&c[i].to_packed().to_le_bytes());
            }
            if let Some(l) = labels {
                data.extend_from_slice(&l[i].to_le_bytes());
            }
        }
        PointCloud2 {
            header,
            height: cloud.height() as u32,
            width: cloud.width() as u32,
            fields,
            is_bigendian: false,
            point_step: step,
            row_step: step * cloud.width() as u32,
            data,
            is_dense: cloud.valid_count() == n,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A hand-laid message: `rgb` first, padding, then z, x, y; big- or little-endian.
    fn shuffled(big: bool) -> PointCloud2 {
        let pts: [([f32; 3], u32); 4] = [
            ([1.0, 2.0, 3.0], 0x00ff_0000),
            ([f32::NAN, 0.0, 0.0], 0x0000_ff00),
            ([-1.5, 0.25, 8.0], 0x0000_00ff),
            ([4.0, 5.0, 6.0], 0x0012_3456),
        ];
        let point_step = 24u32;
        let row_step = 2 * point_step + 8; // 8 bytes of row padding
        let mut data = vec![0xAAu8; (row_step * 2) as usize];
        let put = |data: &mut [u8], at: usize, b: [u8; 4]| data[at..at + 4].copy_from_slice(&b);
        for (i, (p, c)) in pts.iter().enumerate() {
            let base = (i / 2) * row_step as usize + (i % 2) * point_step as usize;
            let enc_f = |v: f32| {
                if big {
                    v.to_be_bytes()
                } else {
                    v.to_le_bytes()
                }
            };
            let enc_u = |v: u32| {
                if big {
                    v.to_be_bytes()
                } else {
                    v.to_le_bytes()
                }
            };
            put(&mut data, base, enc_u(*c));
            put(&mut data, base + 8, enc_f(p[2]));
            put(&mut data, base + 12, enc_f(p[0]));
            put(&mut data, base + 16, enc_f(p[1]));
        }
        PointCloud2 {
            header: Header::default(),
            height: 2,
            width: 2,
            fields: vec![
                PointField::new("rgb", 0, Datatype::Float32),
                PointField::new("z", 8, Datatype::Float32),
                PointField::new("x", 12, Datatype::Float32),
                PointField::new("y", 16, Datatype::Float32),
            ],
            is_bigendian: big,
            point_step,
            row_step,
            data,
            is_dense: false,
        }
    }

    #[test]
    fn any_field_order_padding_and_byte_order_decode_the_same() {
        for big in [false, true] {
            let c = shuffled(big).to_cloud().unwrap();
            assert!(c.is_organized());
            assert_eq!((c.width(), c.height()), (2, 2));
            assert_eq!(c.point(0), Some([1.0, 2.0, 3.0]));
            assert_eq!(c.point(1), None, "NaN x makes the point invalid");
            assert_eq!(c.point(2), Some([-1.5, 0.25, 8.0]));
            assert_eq!(c.point(3), Some([4.0, 5.0, 6.0]));
            let rgba = c.rgba().unwrap();
            assert_eq!(rgba[0], Rgba::rgb(255, 0, 0));
            assert_eq!(rgba[2], Rgba::rgb(0, 0, 255));
            assert_eq!(rgba[3], Rgba::rgb(0x12, 0x34, 0x56));
            assert_eq!(c.rgb_storage(), RgbStorage::FloatRgb);
        }
    }

    #[test]
    fn missing_xyz_is_a_typed_error_naming_the_fields() {
        let mut m = shuffled(false);
        m.fields.retain(|f| f.name != "y");
        match m.to_cloud() {
            Err(DecodeError::MissingXyz { fields, missing }) => {
                assert_eq!(missing, "y");
                assert_eq!(fields, "rgb, z, x");
            }
            other => panic!("expected MissingXyz, got {other:?}"),
        }
    }

    #[test]
    fn inconsistent_layouts_are_rejected_not_read_out_of_bounds() {
        let mut m = shuffled(false);
        m.data.truncate(m.data.len() - 20);
        assert!(matches!(m.to_cloud(), Err(DecodeError::Layout(_))));
        let mut m = shuffled(false);
        m.fields[3].offset = 22;
        assert!(matches!(
            m.to_cloud(),
            Err(DecodeError::FieldOutsidePoint { .. })
        ));
        let mut m = shuffled(false);
        m.fields[0].datatype = 9;
        assert!(matches!(m.to_cloud(), Err(DecodeError::BadDatatype { .. })));
        let mut m = shuffled(false);
        m.row_step = 10;
        assert!(matches!(m.to_cloud(), Err(DecodeError::Layout(_))));
        let mut m = shuffled(false);
        m.width = u32::MAX;
        m.height = u32::MAX;
        assert!(matches!(m.to_cloud(), Err(DecodeError::TooLarge { .. })));
    }

    #[test]
    fn uint32_rgba_float64_xyz_and_extra_fields() {
        // Unorganized, x y z as float64, rgba uint32 with alpha, and an int16 "ring" field.
        let mut data = Vec::new();
        for i in 0..3u32 {
            for v in [i as f64, 2.0 * i as f64, 0.5] {
                data.extend_from_slice(&v.to_le_bytes());
            }
            data.extend_from_slice(&(0x8010_2030u32 + i).to_le_bytes());
            data.extend_from_slice(&(-(i as i16)).to_le_bytes());
            data.extend_from_slice(&[0, 0]);
        }
        let m = PointCloud2 {
            height: 1,
            width: 3,
            fields: vec![
                PointField::new("x", 0, Datatype::Float64),
                PointField::new("y", 8, Datatype::Float64),
                PointField::new("z", 16, Datatype::Float64),
                PointField::new("rgba", 24, Datatype::Uint32),
                PointField::new("ring", 28, Datatype::Int16),
            ],
            point_step: 32,
            row_step: 96,
            data,
            is_dense: true,
            ..Default::default()
        };
        let c = m.to_cloud().unwrap();
        assert!(!c.is_organized());
        assert_eq!(c.point(2), Some([2.0, 4.0, 0.5]));
        assert_eq!(c.rgba().unwrap()[1], Rgba::from_packed(0x8010_2031));
        assert_eq!(c.rgb_storage(), RgbStorage::U32Rgba);
        let ring = &c.extra_fields()[0];
        assert_eq!(ring.name, "ring");
        assert_eq!(ring.data, [0, 0, 0xff, 0xff, 0xfe, 0xff]);
    }

    #[test]
    fn from_cloud_round_trips() {
        let mut c = Cloud::organized(
            2,
            2,
            vec![[1.0, 2.0, 3.0], [f32::NAN; 3], [0.0; 3], [9.0; 3]],
        );
        c.set_rgba(
            (0..4).map(|i| Rgba::rgb(i, 2 * i, 3 * i)).collect(),
            RgbStorage::FloatRgb,
        );
        c.set_labels(vec![1, 2, 3, 4]);
        let m = PointCloud2::from_cloud(&c, Header::default());
        assert!(!m.is_dense);
        let back = m.to_cloud().unwrap();
        assert_eq!(back.validity(), c.validity());
        assert_eq!(back.rgba(), c.rgba());
        assert_eq!(back.labels(), c.labels());
        assert_eq!(back.point(3), Some([9.0; 3]));
    }
}
