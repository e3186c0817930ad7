//! Wire encodings of `sensor_msgs/PointCloud2`: ROS 1 (packed little-endian, `Header` with
//! `seq`) and ROS 2 CDR (4-byte encapsulation header, natural alignment, either byte order,
//! no `seq`).

use crate::DecodeError;
use std::ops::Range;

use crate::pointcloud2::{Header, PointCloud2, PointField, Stamp};
use crate::wire::{Cursor, Writer};

/// ROS 1 type name.
pub const ROS1_TYPE: &str = "sensor_msgs/PointCloud2";
/// ROS 2 type name as MCAP schemas spell it.
pub const ROS2_TYPE: &str = "sensor_msgs/msg/PointCloud2";
/// MD5 of the ROS 1 definition (what publishers and subscribers must agree on).
pub const ROS1_MD5: &str = "1158d486dd51d683ce2f1be655c3c181";

/// The ROS 1 definition sent in connection headers (what `rosbag record` stores).
pub const ROS1_DEFINITION: &str = "std_msgs/Header header\nuint32 height\nuint32 width\n\
PointField[] fields\nbool is_bigendian\nuint32 point_step\nuint32 row_step\nuint8[] data\n\
bool is_dense\n\
================================================================================\n\
MSG: std_msgs/Header\nuint32 seq\ntime stamp\nstring frame_id\n\
================================================================================\n\
MSG: sensor_msgs/PointField\nuint8 INT8=1\nuint8 UINT8=2\nuint8 INT16=3\nuint8 UINT16=4\n\
uint8 INT32=5\nuint8 UINT32=6\nuint8 FLOAT32=7\nuint8 FLOAT64=8\nstring name\nuint32 offset\n\
uint8 datatype\nuint32 count\n";

/// True if a type name (ROS 1 or ROS 2 spelling) is PointCloud2.
pub fn is_pointcloud2(type_name: &str) -> bool {
    type_name == ROS1_TYPE || type_name == ROS2_TYPE
}

/// Everything but the point data, which is returned as its range in the buffer so the caller
/// can take it without a second copy.
fn body(c: &mut Cursor<'_>, header: Header) -> Result<(PointCloud2, Range<usize>), DecodeError> {
    let height = c.u32()?;
    let width = c.u32()?;
    // A PointField takes at least 4 (name length) + 4 + 1 + 4 bytes.
    let nfields = c.seq_len("number of fields", 13)?;
    let mut fields = Vec::with_capacity(nfields);
    for _ in 0..nfields {
        let name = c.string("field name")?;
        let offset = c.u32()?;
        let datatype = c.u8()?;
        let count = c.u32()?;
        fields.push(PointField {
            name,
            offset,
            datatype,
            count,
        });
    }
    let is_bigendian = c.bool()?;
    let point_step = c.u32()?;
    let row_step = c.u32()?;
    let data = c.bytes_range("data length")?;
    let is_dense = c.bool()?;
    let msg = PointCloud2 {
        header,
        height,
        width,
        fields,
        is_bigendian,
        point_step,
        row_step,
        data: Vec::new(),
        is_dense,
    };
    Ok((msg, data))
}

/// Move `buf[range]` to the front of `buf` and cut the rest: the data without a new allocation.
fn keep(mut buf: Vec<u8>, range: Range<usize>) -> Vec<u8> {
    let len = range.len();
    buf.copy_within(range, 0);
    buf.truncate(len);
    buf
}

fn write_body(w: &mut Writer, m: &PointCloud2) {
    w.u32(m.height);
    w.u32(m.width);
    w.u32(m.fields.len() as u32);
    for f in &m.fields {
        w.string(&f.name);
        w.u32(f.offset);
        w.u8(f.datatype);
        w.u32(f.count);
    }
    w.u8(m.is_bigendian as u8);
    w.u32(m.point_step);
    w.u32(m.row_step);
    w.bytes(&m.data);
    w.u8(m.is_dense as u8);
}

/// Decode a ROS 1 serialized PointCloud2.
pub fn decode_ros1(buf: &[u8]) -> Result<PointCloud2, DecodeError> {
    let mut c = Cursor::ros1(buf);
    let header = ros1_header(&mut c)?;
    let (mut m, data) = body(&mut c, header)?;
    m.data = buf[data].to_vec();
    Ok(m)
}

/// [`decode_ros1`], reusing the buffer for the point data.
pub fn decode_ros1_owned(buf: Vec<u8>) -> Result<PointCloud2, DecodeError> {
    let mut c = Cursor::ros1(&buf);
    let header = ros1_header(&mut c)?;
    let (mut m, data) = body(&mut c, header)?;
    m.data = keep(buf, data);
    Ok(m)
}

pub(crate) fn ros1_header(c: &mut Cursor<'_>) -> Result<Header, DecodeError> {
    let seq = c.u32()?;
    let sec = c.u32()?;
    let nanosec = c.u32()?;
    let frame_id = c.string("frame_id")?;
    Ok(Header {
        seq,
        stamp: Stamp { sec, nanosec },
        frame_id,
    })
}

pub(crate) fn write_ros1_header(w: &mut Writer, h: &Header) {
    w.u32(h.seq);
    w.u32(h.stamp.sec);
    w.u32(h.stamp.nanosec);
    w.string(&h.frame_id);
}

/// Encode as ROS 1.
pub fn encode_ros1(m: &PointCloud2) -> Vec<u8> {
    let mut w = Writer::ros1(m.data.len() + 256);
    write_ros1_header(&mut w, &m.header);
    write_body(&mut w, m);
    w.buf
}

/// Decode a ROS 2 CDR serialized PointCloud2 (either byte order).
pub fn decode_cdr(buf: &[u8]) -> Result<PointCloud2, DecodeError> {
    let (mut m, data) = cdr_parts(buf)?;
    m.data = buf[data].to_vec();
    Ok(m)
}

/// [`decode_cdr`], reusing the buffer for the point data.
pub fn decode_cdr_owned(buf: Vec<u8>) -> Result<PointCloud2, DecodeError> {
    let (mut m, data) = cdr_parts(&buf)?;
    m.data = keep(buf, data);
    Ok(m)
}

fn cdr_parts(buf: &[u8]) -> Result<(PointCloud2, Range<usize>), DecodeError> {
    if buf.len() < 4 {
        return Err(DecodeError::Truncated {
            offset: 0,
            needed: 4,
            available: buf.len(),
        });
    }
    let kind = u16::from_be_bytes([buf[0], buf[1]]);
    let big = match kind {
        0x0000 => true,
        0x0001 => false,
        other => return Err(DecodeError::Encapsulation(other)),
    };
    cdr_body_parts(buf, 4, big)
}

/// Decode the CDR body of a PointCloud2 that a DDS transport handed over without its
/// encapsulation header (`big`: the header said big-endian), as RTPS carries it.
pub fn decode_cdr_body(body: &[u8], big: bool) -> Result<PointCloud2, DecodeError> {
    let (mut m, data) = cdr_body_parts(body, 0, big)?;
    m.data = body[data].to_vec();
    Ok(m)
}

/// The message and where its point data is, for a CDR body starting at `origin` of `buf`.
fn cdr_body_parts(
    buf: &[u8],
    origin: usize,
    big: bool,
) -> Result<(PointCloud2, Range<usize>), DecodeError> {
    let mut c = Cursor::cdr(buf, origin, big);
    // builtin_interfaces/Time is int32 sec, uint32 nanosec.
    let sec = c.u32()?;
    let nanosec = c.u32()?;
    let frame_id = c.string("frame_id")?;
    let header = Header {
        seq: 0,
        stamp: Stamp { sec, nanosec },
        frame_id,
    };
    body(&mut c, header)
}

/// Encode as ROS 2 CDR, little-endian (what every ROS 2 middleware on x86 and ARM writes).
pub fn encode_cdr(m: &PointCloud2) -> Vec<u8> {
    encode_cdr_in(m, false)
}

fn encode_cdr_in(m: &PointCloud2, big: bool) -> Vec<u8> {
    let mut w = Writer::cdr(m.data.len() + 256, big);
    w.u32(m.header.stamp.sec);
    w.u32(m.header.stamp.nanosec);
    w.string(&m.header.frame_id);
    write_body(&mut w, m);
    w.buf
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pointcloud2::Datatype;

    fn sample() -> PointCloud2 {
        PointCloud2 {
            header: Header {
                seq: 7,
                stamp: Stamp {
                    sec: 12,
                    nanosec: 345,
                },
                frame_id: "camera_depth_optical_frame".into(),
            },
            height: 1,
            width: 2,
            fields: vec![
                PointField::new("x", 0, Datatype::Float32),
                PointField::new("y", 4, Datatype::Float32),
                PointField::new("z", 8, Datatype::Float32),
            ],
            is_bigendian: false,
            point_step: 12,
            row_step: 24,
            data: (0..24).collect(),
            is_dense: true,
        }
    }

    #[test]
    fn ros1_round_trip_and_known_layout() {
        let m = sample();
        let b = encode_ros1(&m);
        // seq, sec, nsec, then the frame id's length.
        assert_eq!(&b[0..4], &7u32.to_le_bytes());
        assert_eq!(&b[12..16], &26u32.to_le_bytes());
        assert_eq!(decode_ros1(&b).unwrap(), m);
        assert_eq!(decode_ros1_owned(b).unwrap(), m);
    }

    #[test]
    fn big_endian_cdr_decodes_to_the_same_message() {
        let m = sample();
        let be = encode_cdr_in(&m, true);
        assert_eq!(&be[0..4], &[0, 0, 0, 0]);
        assert_eq!(&be[4..8], &12u32.to_be_bytes());
        assert_ne!(be, encode_cdr(&m));
        assert_eq!(
            decode_cdr(&be).unwrap(),
            PointCloud2 {
                header: Header {
                    seq: 0,
                    ..m.header.clone()
                },
                ..m
            }
        );
    }

    #[test]
    fn cdr_round_trip_drops_seq() {
        let m = sample();
        let b = encode_cdr(&m);
        assert_eq!(&b[0..4], &[0, 1, 0, 0]);
        assert_eq!(
            decode_cdr_owned(b.clone()).unwrap(),
            decode_cdr(&b).unwrap()
        );
        let back = decode_cdr(&b).unwrap();
        assert_eq!(back.header.seq, 0);
        assert_eq!(back.data, m.data);
        assert_eq!(back.fields, m.fields);
    }

    #[test]
    fn a_body_without_its_encapsulation_header_decodes_in_either_byte_order() {
        let m = sample();
        for big in [false, true] {
            let full = encode_cdr_in(&m, big);
            assert_eq!(
                decode_cdr_body(&full[4..], big).unwrap(),
                decode_cdr(&full).unwrap()
            );
            // Alignment counts from the body's start: the wrong byte order is an error here
            // (the frame id's length read backwards claims 450 MB), not a misread.
            assert!(decode_cdr_body(&full[4..], !big).is_err());
            for cut in 0..full.len() - 4 {
                assert!(
                    decode_cdr_body(&full[4..4 + cut], big).is_err(),
                    "cut {cut}"
                );
            }
        }
    }

    #[test]
    fn every_truncation_is_an_error_never_a_panic() {
        let m = sample();
        for b in [encode_ros1(&m), encode_cdr(&m)] {
            for cut in 0..b.len() {
                let r1 = decode_ros1(&b[..cut]);
                let r2 = decode_cdr(&b[..cut]);
                assert!(r1.is_err() || r2.is_err(), "cut at {cut}");
            }
        }
        for cut in 0..encode_cdr(&m).len() {
            assert!(decode_cdr(&encode_cdr(&m)[..cut]).is_err());
        }
        // A length that claims gigabytes is refused, not allocated.
        let mut b = encode_ros1(&m);
        b[12..16].copy_from_slice(&u32::MAX.to_le_bytes());
        assert!(matches!(
            decode_ros1(&b),
            Err(DecodeError::BadLength { .. })
        ));
        assert!(matches!(
            decode_cdr(&[9, 9, 0, 0, 1]),
            Err(DecodeError::Encapsulation(0x0909))
        ));
    }
}
