//! Where a live run's frames come from — a folder, `ros1:TOPIC`, `ros2:TOPIC`, or a recording
//! `FILE.mcap|FILE.bag[:TOPIC]` — as the loop's [`Camera`]; `gpsort sort --live` and `gpsort
//! teach` name the source the same way.

use std::path::Path;
use std::time::Duration;

use gpsort_cloud::Cloud;
use gpsort_cloud::frame::Convention;
use gpsort_cloud::io::scene::SceneOptions;
use gpsort_ros::ros1;
use gpsort_ros::ros2::{Ros2Config, Ros2Node};
use gpsort_ros::staged::Next;
use gpsort_sort::live::Camera;
use gpsort_sort::perception::BoxError;

use crate::Error;
use crate::folder::FolderCamera;
use crate::robot::InputFrame;

/// Where frames come from, as `--live` names it.
pub enum Source<'a> {
    /// A folder frames arrive in.
    Folder(&'a Path),
    /// A ROS 1 PointCloud2 topic.
    Ros1(&'a str),
    /// A ROS 2 PointCloud2 topic.
    Ros2(&'a str),
    /// A ROS 1 bag or ROS 2 MCAP file, and the PointCloud2 topic (`None`: its only one).
    Recording(&'a Path, Option<&'a str>),
}

impl Source<'_> {
    /// The source `--live` names: `ros1:TOPIC`, `ros2:TOPIC`, a recording file (optionally
    /// `FILE:/TOPIC`), else a folder.
    pub fn of(arg: &str) -> Source<'_> {
        if let Some(t) = arg.strip_prefix("ros1:") {
            return Source::Ros1(t);
        }
        if let Some(t) = arg.strip_prefix("ros2:") {
            return Source::Ros2(t);
        }
        if let Some((file, _)) = arg.rsplit_once(":/")
            && Path::new(file).is_file()
        {
            // The topic keeps its leading '/'.
            return Source::Recording(Path::new(file), Some(&arg[file.len() + 1..]));
        }
        let path = Path::new(arg);
        if path.is_file() {
            return Source::Recording(path, None);
        }
        Source::Folder(path)
    }
}

/// The middleware nodes of a live run, started once and kept for its length: ROS 1 for a
/// `ros1:` source, ROS 2 for a `ros2:` source or a robot on ROS 2 (one node serves both).
pub struct Nodes {
    /// The ROS 1 node, for a `ros1:` source.
    pub ros1: Option<ros1::Node>,
    /// The ROS 2 node, for a `ros2:` source or a robot on ROS 2.
    pub ros2: Option<Ros2Node>,
}

impl Nodes {
    /// The nodes `source` (and a ROS 2 robot, if `ros2_robot`) needs, named `name`.
    pub fn start(source: &Source, ros2_robot: bool, name: &str) -> Result<Nodes, Error> {
        let failed = |what: &str, e: &dyn std::fmt::Display| Error::Source(format!("{what}: {e}"));
        let ros1 = match source {
            Source::Ros1(_) => Some(
                ros1::Node::start(ros1::NodeConfig::from_env(name))
                    .map_err(|e| failed("starting the ROS 1 node", &e))?,
            ),
            _ => None,
        };
        let ros2 = if matches!(source, Source::Ros2(_)) || ros2_robot {
            let cfg = Ros2Config::from_env(name).map_err(|e| failed("the ROS 2 settings", &e))?;
            Some(Ros2Node::start(cfg).map_err(|e| failed("starting the ROS 2 node", &e))?)
        } else {
            None
        };
        Ok(Nodes { ros1, ros2 })
    }
}

/// The camera of `source` over `nodes` (started for it). `scene` says how to read a folder's
/// frames and which convention a topic's clouds are in; each topic frame's `frame_id` and its
/// move into gpsort's camera frame go into `input_frame`, for the robot's answers.
pub fn open<'n>(
    source: &Source,
    nodes: &'n Nodes,
    scene: &SceneOptions,
    input_frame: InputFrame,
) -> Result<Box<dyn Camera + 'n>, Error> {
    let out = gpsort_ros::serve::Outputs::none();
    let subscribing = |topic: &str, e: &dyn std::fmt::Display| {
        Error::Source(format!("subscribing to {topic}: {e}"))
    };
    Ok(match source {
        Source::Folder(dir) => Box::new(FolderCamera::new(dir, scene.clone())?),
        Source::Ros1(topic) => {
            let node = nodes.ros1.as_ref().expect("started for a ros1 source");
            let next = gpsort_ros::serve::ros1_source(node, topic, &out, None)
                .map_err(|e| subscribing(topic, &e))?;
            let name = format!("ROS 1 topic {topic}");
            Box::new(RosCamera::new(next, name, scene.frame, input_frame))
        }
        Source::Ros2(topic) => {
            let node = nodes.ros2.as_ref().expect("started for a ros2 source");
            let (next, _) = gpsort_ros::serve::ros2_source(node, topic, &out, None)
                .map_err(|e| subscribing(topic, &e))?;
            let name = format!("ROS 2 topic {topic}");
            Box::new(RosCamera::new(next, name, scene.frame, input_frame))
        }
        Source::Recording(path, topic) => Box::new(RecordingCamera::open(
            path,
            *topic,
            scene.frame,
            input_frame,
        )?),
    })
}

/// A recording (ROS 1 bag or ROS 2 MCAP) as the loop's camera: its PointCloud2 messages in
/// order, each handed on when the loop asks for a frame — not at the recorded rate, so a
/// replay does not depend on how fast the operator answers. A recorded state is taken as
/// settled when two consecutive messages agree (a camera records many of each), or when it
/// is the last. After the last message the camera is quiet once (the last state settles),
/// then says the recording ended: the loop stops there with its summary.
pub struct RecordingCamera {
    recording: gpsort_ros::Recording,
    name: String,
    frame: Option<Convention>,
    input_frame: InputFrame,
    /// Frames handed on.
    frames: u64,
    /// The recording has no more messages; the quiet after its last has been given.
    ended: bool,
}

impl RecordingCamera {
    /// Open `path`, reading `topic` (`None`: the recording's only PointCloud2 topic), whose
    /// clouds are in convention `frame` (`None`: detected per frame).
    pub fn open(
        path: &Path,
        topic: Option<&str>,
        frame: Option<Convention>,
        input_frame: InputFrame,
    ) -> Result<RecordingCamera, Error> {
        let selection = gpsort_ros::Selection {
            topic: topic.map(str::to_string),
            range: None,
        };
        let recording = gpsort_ros::Recording::open(path, &selection)
            .map_err(|e| Error::Source(format!("opening the recording {}: {e}", path.display())))?;
        let name = format!("recording {} ({})", path.display(), recording.topic());
        Ok(RecordingCamera {
            recording,
            name,
            frame,
            input_frame,
            frames: 0,
            ended: false,
        })
    }
}

impl Camera for RecordingCamera {
    fn next_frame(&mut self, _wait: Duration) -> Result<Option<Cloud>, BoxError> {
        if self.ended {
            return Err(format!("{} ended after {} frames", self.name, self.frames).into());
        }
        loop {
            match self.recording.next() {
                Some(Ok(frame)) => {
                    let cloud = in_camera_frame(
                        &self.name,
                        self.frame,
                        &frame.cloud,
                        &frame.header.frame_id,
                        &self.input_frame,
                    )?;
                    self.frames += 1;
                    return Ok(Some(cloud));
                }
                Some(Err(gpsort_ros::BagError::Message { index, source, .. })) => {
                    tracing::warn!("{}: message {index} skipped: {source}", self.name);
                }
                Some(Err(e)) => return Err(Box::new(e)),
                None => {
                    self.ended = true;
                    return Ok(None);
                }
            }
        }
    }

    fn name(&self) -> String {
        self.name.clone()
    }
}

/// A message's `cloud` in gpsort's camera frame: its convention `frame` (`None`: detected),
/// and its `frame_id` with the move into the camera frame kept in `input_frame` for the robot.
/// `source` names the camera in errors.
fn in_camera_frame(
    source: &str,
    frame: Option<Convention>,
    cloud: &Cloud,
    frame_id: &str,
    input_frame: &InputFrame,
) -> Result<Cloud, BoxError> {
    let scene = SceneOptions {
        frame,
        ..SceneOptions::default()
    };
    let (convention, _) = scene
        .convention(Path::new(source), cloud)
        .map_err(|e| e.to_string())?;
    let (cloud, to_camera) = gpsort_cloud::frame::to_camera(cloud, convention);
    *input_frame.lock().expect("frame lock") = Some((frame_id.to_string(), to_camera));
    Ok(cloud)
}

/// A live topic as the loop's camera.
pub struct RosCamera<F> {
    next: F,
    name: String,
    frame: Option<Convention>,
    /// The latest frame's `frame_id` and move into gpsort's camera frame, for the robot.
    input_frame: InputFrame,
}

impl<F: FnMut() -> Next> RosCamera<F> {
    /// A camera over `next`, whose clouds are in convention `frame` (`None`: detected per
    /// frame).
    pub fn new(next: F, name: String, frame: Option<Convention>, input_frame: InputFrame) -> Self {
        RosCamera {
            next,
            name,
            frame,
            input_frame,
        }
    }
}

impl<F: FnMut() -> Next> Camera for RosCamera<F> {
    fn next_frame(&mut self, wait: Duration) -> Result<Option<Cloud>, BoxError> {
        let until = std::time::Instant::now() + wait;
        loop {
            match (self.next)() {
                Next::Frame(input) => {
                    return in_camera_frame(
                        &self.name,
                        self.frame,
                        &input.cloud,
                        &input.header.frame_id,
                        &self.input_frame,
                    )
                    .map(Some);
                }
                Next::Skip(why) => tracing::warn!("{}: skipping a message: {why}", self.name),
                Next::End => return Err(format!("{} ended", self.name).into()),
                Next::Idle => {}
            }
            if std::time::Instant::now() >= until {
                return Ok(None);
            }
        }
    }

    fn name(&self) -> String {
        self.name.clone()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_source_is_named_as_live_names_it() {
        assert!(matches!(
            Source::of("ros1:/camera/points"),
            Source::Ros1("/camera/points")
        ));
        assert!(matches!(
            Source::of("ros2:/points"),
            Source::Ros2("/points")
        ));
        let dir = tempfile::tempdir().unwrap();
        let bag = dir.path().join("table.mcap");
        std::fs::write(&bag, b"not yet a recording").unwrap();
        let arg = bag.display().to_string();
        assert!(matches!(Source::of(&arg), Source::Recording(p, None) if p == bag));
        // FILE:/TOPIC: the topic keeps its slash.
        let with_topic = format!("{arg}:/camera/depth/points");
        assert!(matches!(
            Source::of(&with_topic),
            Source::Recording(p, Some("/camera/depth/points")) if p == bag
        ));
        // Anything else is a folder (whether it exists is the folder camera's to say).
        let folder = dir.path().display().to_string();
        assert!(matches!(Source::of(&folder), Source::Folder(_)));
        assert!(matches!(Source::of("frames/"), Source::Folder(_)));
    }
}
