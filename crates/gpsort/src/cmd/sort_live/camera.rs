//! Where a live run's frames come from (`--live`: a folder, `ros1:TOPIC`, `ros2:TOPIC`), as the
//! loop's [`Camera`]; shared by `sort --live` and `teach`.

use std::path::Path;
use std::time::Duration;

use anyhow::{Context, Result};
use gpsort_cloud::Cloud;
use gpsort_ros::ros1;
use gpsort_ros::ros2::{Ros2Config, Ros2Node};
use gpsort_ros::staged::Next;
use gpsort_sort::live::Camera;
use gpsort_sort::perception::BoxError;

use super::folder::FolderCamera;
use super::robot::InputFrame;
use crate::cmd::input::{FrameArg, SceneArgs};

/// Where frames come from, as `--live` names it.
pub enum Source<'a> {
    Folder(&'a Path),
    Ros1(&'a str),
    Ros2(&'a str),
}

impl Source<'_> {
    /// The source `--live` names.
    pub fn of(arg: &str) -> Source<'_> {
        if let Some(t) = arg.strip_prefix("ros1:") {
            Source::Ros1(t)
        } else if let Some(t) = arg.strip_prefix("ros2:") {
            Source::Ros2(t)
        } else {
            Source::Folder(Path::new(arg))
        }
    }
}

/// The middleware nodes of a live run, started once and kept for its length: ROS 1 for a
/// `ros1:` source, ROS 2 for a `ros2:` source or a robot on ROS 2 (one node serves both).
pub struct Nodes {
    pub ros1: Option<ros1::Node>,
    pub ros2: Option<Ros2Node>,
}

impl Nodes {
    /// The nodes `source` (and a ROS 2 robot, if `ros2_robot`) needs, named `name`.
    pub fn start(source: &Source, ros2_robot: bool, name: &str) -> Result<Nodes> {
        let ros1 = match source {
            Source::Ros1(_) => Some(
                ros1::Node::start(ros1::NodeConfig::from_env(name))
                    .context("starting the ROS 1 node")?,
            ),
            _ => None,
        };
        let ros2 = if matches!(source, Source::Ros2(_)) || ros2_robot {
            let cfg = Ros2Config::from_env(name)?;
            Some(Ros2Node::start(cfg).context("starting the ROS 2 node")?)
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
    scene: &SceneArgs,
    input_frame: InputFrame,
) -> Result<Box<dyn Camera + 'n>> {
    let out = no_outputs();
    Ok(match source {
        Source::Folder(dir) => Box::new(FolderCamera::new(dir, scene.clone())?),
        Source::Ros1(topic) => {
            let node = nodes.ros1.as_ref().expect("started for a ros1 source");
            let next = gpsort_ros::serve::ros1_source(node, topic, &out, None)?;
            let name = format!("ROS 1 topic {topic}");
            Box::new(RosCamera::new(next, name, scene.frame, input_frame))
        }
        Source::Ros2(topic) => {
            let node = nodes.ros2.as_ref().expect("started for a ros2 source");
            let (next, _) = gpsort_ros::serve::ros2_source(node, topic, &out, None)?;
            let name = format!("ROS 2 topic {topic}");
            Box::new(RosCamera::new(next, name, scene.frame, input_frame))
        }
    })
}

/// Nothing published: a live run only reads its topic.
pub fn no_outputs() -> gpsort_ros::serve::Outputs<'static> {
    gpsort_ros::serve::Outputs {
        ros1: None,
        ros2: None,
        live: None,
        record: None,
        table_colour: gpsort_show::palette::TABLE,
        other_colour: gpsort_show::palette::UNLABELLED,
    }
}

/// A live topic as the loop's camera.
pub struct RosCamera<F> {
    next: F,
    name: String,
    frame: FrameArg,
    /// The latest frame's `frame_id` and move into gpsort's camera frame, for the robot.
    input_frame: InputFrame,
}

impl<F: FnMut() -> Next> RosCamera<F> {
    /// A camera over `next`, whose clouds are in convention `frame`.
    pub fn new(next: F, name: String, frame: FrameArg, input_frame: InputFrame) -> Self {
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
                    let scene = SceneArgs {
                        frame: self.frame,
                        ..Default::default()
                    };
                    let (convention, _) = scene
                        .convention(Path::new(&self.name), &input.cloud)
                        .map_err(|e| e.to_string())?;
                    let (cloud, to_camera) =
                        gpsort_cloud::frame::to_camera(&input.cloud, convention);
                    *self.input_frame.lock().expect("frame lock") =
                        Some((input.header.frame_id.clone(), to_camera));
                    return Ok(Some(cloud));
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
