//! `visualization_msgs/MarkerArray` for RViz: per object a translucent box in its class colour
//! and a text label with class and probability (the paper's Figure 2), preceded by a
//! DELETEALL so the previous frame's markers vanish.

use gpsort_cloud::Point;

use crate::codec::write_ros1_header as write_header;
use crate::label::Labelling;
use crate::pointcloud2::Header;
use crate::wire::Writer;

/// ROS 1 type name.
pub const TYPE: &str = "visualization_msgs/MarkerArray";
/// MD5 of the ROS 1 definition (as `rosmsg md5` prints it).
pub const MD5: &str = "d155b9ce5188fbaf89745847fd5882d7";

/// Marker type CUBE.
pub const CUBE: i32 = 1;
/// Marker type TEXT_VIEW_FACING.
pub const TEXT_VIEW_FACING: i32 = 9;
/// Action ADD.
pub const ADD: i32 = 0;
/// Action DELETEALL.
pub const DELETEALL: i32 = 3;

/// One marker, with only what gpsort draws.
#[derive(Clone, Debug, PartialEq)]
pub struct Marker {
    /// Namespace (`boxes` or `labels`).
    pub ns: String,
    /// Id within the namespace.
    pub id: i32,
    /// CUBE, TEXT_VIEW_FACING, …
    pub kind: i32,
    /// ADD or DELETEALL.
    pub action: i32,
    /// Position (orientation is the identity).
    pub position: [f64; 3],
    /// Box size; for text, `scale[2]` is the letter height.
    pub scale: [f64; 3],
    /// RGBA in 0..=1.
    pub colour: [f32; 4],
    /// Text for TEXT_VIEW_FACING.
    pub text: String,
}

/// Which way is up in a frame: optical frames (z forward, y down) have up = -y; REP 103 body
/// frames have up = +z.
pub fn up_axis(frame_id: &str) -> Point {
    if frame_id.contains("optical") {
        [0.0, -1.0, 0.0]
    } else {
        [0.0, 0.0, 1.0]
    }
}

/// The markers for one labelling.
pub fn markers(labelling: &Labelling, frame_id: &str) -> Vec<Marker> {
    let up = up_axis(frame_id);
    let mut out = vec![Marker {
        ns: String::new(),
        id: 0,
        kind: CUBE,
        action: DELETEALL,
        position: [0.0; 3],
        scale: [1.0; 3],
        colour: [0.0; 4],
        text: String::new(),
    }];
    for (k, o) in labelling.objects.iter().enumerate() {
        let c = o.colour;
        let rgb = [c.r as f32 / 255.0, c.g as f32 / 255.0, c.b as f32 / 255.0];
        let centre = o.bbox.centre();
        let size = o.bbox.size();
        out.push(Marker {
            ns: "boxes".into(),
            id: k as i32,
            kind: CUBE,
            action: ADD,
            position: centre.map(f64::from),
            // A flat object still gets a visible box.
            scale: size.map(|s| (s as f64).max(0.005)),
            colour: [rgb[0], rgb[1], rgb[2], 0.35],
            text: String::new(),
        });
        // Half the box's extent along "up", plus a margin, puts the label above the box.
        let half_up: f32 = (0..3).map(|i| 0.5 * size[i] * up[i].abs()).sum();
        let lift = half_up + 0.04;
        out.push(Marker {
            ns: "labels".into(),
            id: k as i32,
            kind: TEXT_VIEW_FACING,
            action: ADD,
            position: std::array::from_fn(|i| (centre[i] + lift * up[i]) as f64),
            scale: [0.0, 0.0, 0.04],
            colour: [rgb[0], rgb[1], rgb[2], 1.0],
            text: o.caption(),
        });
    }
    out
}

/// The fields ROS 1 and ROS 2 markers share, from `ns` to `color`: namespace, id, type,
/// action, pose (position, identity orientation), scale and colour.
fn write_shape(w: &mut Writer, m: &Marker) {
    w.string(&m.ns);
    w.i32(m.id);
    w.i32(m.kind);
    w.i32(m.action);
    for v in m.position {
        w.f64(v);
    }
    for v in [0.0, 0.0, 0.0, 1.0] {
        w.f64(v);
    }
    for v in m.scale {
        w.f64(v);
    }
    for v in m.colour {
        w.f32(v);
    }
}

/// Serialize a MarkerArray (ROS 1).
pub fn encode_ros1(markers: &[Marker], header: &Header) -> Vec<u8> {
    let mut w = Writer::ros1(256 * markers.len() + 16);
    w.u32(markers.len() as u32);
    for m in markers {
        write_header(&mut w, header);
        write_shape(&mut w, m);
        w.i32(0); // lifetime: forever (until the next DELETEALL)
        w.i32(0);
        w.u8(0); // frame_locked
        w.u32(0); // points
        w.u32(0); // colors
        w.string(&m.text);
        w.string(""); // mesh_resource
        w.u8(0); // mesh_use_embedded_materials
    }
    w.buf
}

/// The ROS 2 type (`visualization_msgs/msg/MarkerArray`) as DDS names it.
pub const ROS2_DDS_TYPE: &str = "visualization_msgs::msg::dds_::MarkerArray_";

/// Serialize a MarkerArray as ROS 2 CDR (little-endian, encapsulation header included), in the
/// layout of ROS 2 Humble and later: after `frame_locked`, `points`, `colors`,
/// `texture_resource`, `texture` (a `sensor_msgs/CompressedImage`), `uv_coordinates`, `text`,
/// `mesh_resource`, `mesh_file` (`visualization_msgs/MeshFile`) and
/// `mesh_use_embedded_materials`; all but `text` empty.
pub fn encode_cdr(markers: &[Marker], header: &Header) -> Vec<u8> {
    let mut w = Writer::cdr(320 * markers.len() + 16, false);
    w.u32(markers.len() as u32);
    for m in markers {
        // std_msgs/Header: builtin_interfaces/Time (int32 sec, uint32 nanosec), frame_id.
        w.u32(header.stamp.sec);
        w.u32(header.stamp.nanosec);
        w.string(&header.frame_id);
        write_shape(&mut w, m);
        w.i32(0); // lifetime (builtin_interfaces/Duration): forever, until the next DELETEALL
        w.u32(0);
        w.u8(0); // frame_locked
        w.u32(0); // points
        w.u32(0); // colors
        w.string(""); // texture_resource
        w.u32(0); // texture.header.stamp
        w.u32(0);
        w.string(""); // texture.header.frame_id
        w.string(""); // texture.format
        w.u32(0); // texture.data
        w.u32(0); // uv_coordinates
        w.string(&m.text);
        w.string(""); // mesh_resource
        w.string(""); // mesh_file.filename
        w.u32(0); // mesh_file.data
        w.u8(0); // mesh_use_embedded_materials
    }
    w.buf
}

/// The ROS 1 message definition sent in the connection header (what `rosbag record` stores).
pub const DEFINITION: &str = "Marker[] markers\n\
================================================================================\n\
MSG: visualization_msgs/Marker\n\
Header header\nstring ns\nint32 id\nint32 type\nint32 action\ngeometry_msgs/Pose pose\n\
geometry_msgs/Vector3 scale\nstd_msgs/ColorRGBA color\nduration lifetime\nbool frame_locked\n\
geometry_msgs/Point[] points\nstd_msgs/ColorRGBA[] colors\nstring text\nstring mesh_resource\n\
bool mesh_use_embedded_materials\n\
================================================================================\n\
MSG: std_msgs/Header\nuint32 seq\ntime stamp\nstring frame_id\n\
================================================================================\n\
MSG: geometry_msgs/Pose\nPoint position\nQuaternion orientation\n\
================================================================================\n\
MSG: geometry_msgs/Point\nfloat64 x\nfloat64 y\nfloat64 z\n\
================================================================================\n\
MSG: geometry_msgs/Quaternion\nfloat64 x\nfloat64 y\nfloat64 z\nfloat64 w\n\
================================================================================\n\
MSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z\n\
================================================================================\n\
MSG: std_msgs/ColorRGBA\nfloat32 r\nfloat32 g\nfloat32 b\nfloat32 a\n";

#[cfg(test)]
mod tests {
    use super::*;
    use crate::label::LabelledObject;
    use gpsort_cloud::{Cloud, Rgba};

    #[test]
    fn one_box_and_one_label_per_object_after_a_deleteall() {
        let c = Cloud::from_points(vec![[0.0, 0.0, 1.0], [0.1, 0.2, 1.3]]);
        let l = Labelling {
            table: vec![],
            objects: vec![LabelledObject::new(
                &c,
                vec![0, 1],
                "bowl",
                0.9,
                Rgba::rgb(0, 0, 255),
            )],
        };
        let m = markers(&l, "camera_rgb_optical_frame");
        assert_eq!(m.len(), 3);
        assert_eq!(m[0].action, DELETEALL);
        assert_eq!(m[1].kind, CUBE);
        assert!((m[1].position[2] - 1.15).abs() < 1e-6);
        assert!((m[1].scale[1] - 0.2).abs() < 1e-6);
        assert_eq!(m[2].text, "bowl 0.90");
        // Optical frame: the label sits above the box, i.e. at smaller y.
        assert!(m[2].position[1] < 0.0);
        let bytes = encode_ros1(&m, &Header::default());
        // 3 markers; each has header(12 + frame) + fixed fields.
        assert_eq!(&bytes[..4], &3u32.to_le_bytes());
    }
}
