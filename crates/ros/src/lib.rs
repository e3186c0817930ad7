//! Meeting robots where they are: reading robot recordings (ROS 2 bags in MCAP, ROS 1 `.bag`
//! files) of `sensor_msgs/PointCloud2` into [`gpsort_cloud::Cloud`], writing MCAP recordings of
//! results that Foxglove opens, and the live nodes — a ROS 1 node and a ROS 2 node over DDS
//! (each subscribing to a point-cloud topic, publishing the labelled cloud and a
//! `visualization_msgs/MarkerArray`) and a Foxglove WebSocket server.
//!
//! It must not know how objects are segmented or classified: it receives results as plain data
//! ([`Labelling`]: per object the point indices, class name, probability, a box and a colour)
//! from any [`Labeller`] (or two stages of one, run on one or two threads by
//! [`staged::run_staged`]), which the binary backs with the perception pipeline and tests with a
//! stand-in.

pub mod bag;
pub mod codec;
mod error;
pub mod foxglove_out;
pub mod label;
pub mod markers;
pub mod pointcloud2;
pub mod ros1;
pub mod ros2;
pub mod serve;
pub mod staged;
mod wire;

pub use bag::{Format, Frame, Recording, Selection, TopicInfo};
pub use error::{BagError, DecodeError, WriteError};
pub use foxglove_out::{LiveServer, McapRecorder, SceneFrame};
pub use label::{Aabb, LabelledObject, Labeller, Labelling, labelled_cloud, truth_labelling};
pub use pointcloud2::{Datatype, Header, PointCloud2, PointField, Stamp};
