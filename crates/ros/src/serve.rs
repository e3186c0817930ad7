//! One frame through a labeller to every output (ROS 1 or ROS 2 topics, a Foxglove viewer, an
//! MCAP recording), and the sources of frames from a live ROS 1 or ROS 2 subscription.
//!
//! Bad input never stops the loop: a message that does not decode, or a labeller that fails on
//! a frame, is counted, logged and skipped.

use std::time::{Duration, Instant};

use gpsort_cloud::{Cloud, Rgba};

use crate::codec;
use crate::foxglove_out::{LiveServer, McapRecorder, SceneFrame};
use crate::label::{Labeller, Labelling, labelled_pointcloud2};
use crate::markers;
use crate::pointcloud2::Header;
use crate::ros1::{MsgType, Node, NodeError};
use crate::ros2::{self, Ros2Error, Ros2Node};
use crate::{DecodeError, WriteError};

/// The PointCloud2 type for ROS 1 connection headers.
pub const POINTCLOUD2: MsgType = MsgType {
    name: codec::ROS1_TYPE,
    md5: codec::ROS1_MD5,
    definition: codec::ROS1_DEFINITION,
};

/// The MarkerArray type for ROS 1 connection headers.
pub const MARKER_ARRAY: MsgType = MsgType {
    name: markers::TYPE,
    md5: markers::MD5,
    definition: markers::DEFINITION,
};

/// Why one frame failed.
#[derive(Debug, thiserror::Error)]
pub enum FrameError {
    /// The message is not a usable PointCloud2.
    #[error("bad PointCloud2: {0}")]
    Decode(#[from] DecodeError),
    /// The labeller failed.
    #[error("labeller: {0}")]
    Label(String),
    /// An output could not be written.
    #[error(transparent)]
    Write(#[from] WriteError),
}

/// Where labelled frames go. Any may be absent.
pub struct Outputs<'a> {
    /// Publish on ROS 1: `(node, labelled cloud topic, marker topic)`.
    pub ros1: Option<(&'a Node, &'a str, &'a str)>,
    /// Publish on ROS 2: `(node, labelled cloud topic, marker topic)`.
    pub ros2: Option<(&'a Ros2Node, &'a str, &'a str)>,
    /// A Foxglove viewer.
    pub live: Option<&'a LiveServer>,
    /// An MCAP recording.
    pub record: Option<&'a mut McapRecorder>,
    /// Colour of table points.
    pub table_colour: Rgba,
    /// Colour of points that are neither table nor object and have no colour.
    pub other_colour: Rgba,
}

impl Outputs<'static> {
    /// Nothing published: a source that is only read (the live loop's camera).
    pub fn none() -> Self {
        Outputs {
            ros1: None,
            ros2: None,
            live: None,
            record: None,
            table_colour: gpsort_show::palette::TABLE,
            other_colour: gpsort_show::palette::UNLABELLED,
        }
    }
}

/// Time spent on one frame, by stage.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FrameTiming {
    /// Labelling.
    pub label: Duration,
    /// Encoding and sending or writing.
    pub output: Duration,
    /// Objects found.
    pub objects: usize,
}

/// Label one cloud and send the result everywhere.
pub fn handle_frame<L: Labeller>(
    cloud: &Cloud,
    header: &Header,
    time_ns: u64,
    step: Option<u32>,
    labeller: &mut L,
    out: &mut Outputs<'_>,
) -> Result<(FrameTiming, Labelling), FrameError> {
    let t0 = Instant::now();
    let labelling = labeller
        .label(cloud)
        .map_err(|e| FrameError::Label(e.to_string()))?;
    let t1 = Instant::now();
    publish(cloud, header, time_ns, step, &labelling, out)?;
    let timing = FrameTiming {
        label: t1 - t0,
        output: t1.elapsed(),
        objects: labelling.objects.len(),
    };
    Ok((timing, labelling))
}

/// Send one labelled frame to every output.
pub fn publish(
    cloud: &Cloud,
    header: &Header,
    time_ns: u64,
    step: Option<u32>,
    labelling: &Labelling,
    out: &mut Outputs<'_>,
) -> Result<(), FrameError> {
    crate::foxglove_out::check_indices(cloud, labelling)?;
    if let Some((node, cloud_topic, marker_topic)) = out.ros1 {
        let msg = labelled_pointcloud2(
            cloud,
            labelling,
            out.table_colour,
            out.other_colour,
            header.clone(),
        );
        node.publish(cloud_topic, &codec::encode_ros1(&msg));
        let m = markers::markers(labelling, &header.frame_id);
        node.publish(marker_topic, &markers::encode_ros1(&m, header));
    }
    if let Some((node, cloud_topic, marker_topic)) = out.ros2 {
        let msg = labelled_pointcloud2(
            cloud,
            labelling,
            out.table_colour,
            out.other_colour,
            header.clone(),
        );
        node.publish(cloud_topic, codec::encode_cdr(&msg));
        let m = markers::markers(labelling, &header.frame_id);
        node.publish(marker_topic, markers::encode_cdr(&m, header));
    }
    let frame = SceneFrame {
        time_ns,
        frame_id: &header.frame_id,
        cloud,
        labelling,
        step,
        table_colour: out.table_colour,
    };
    if let Some(live) = out.live {
        live.send(&frame)?;
    }
    if let Some(rec) = out.record.as_deref_mut() {
        rec.write(&frame)?;
    }
    Ok(())
}

/// Subscribe to `input` on `node` (advertising the outputs' ROS 1 topics first) and return a
/// source of decoded frames for [`crate::staged::run_staged`]: messages that do not decode are
/// skips, and it ends when the node stops or `idle` passes without a message.
pub fn ros1_source<'n>(
    node: &'n Node,
    input: &str,
    outputs: &Outputs<'_>,
    idle: Option<Duration>,
) -> Result<impl FnMut() -> crate::staged::Next + 'n, NodeError> {
    use crate::staged::{Input, Next};
    if let Some((n, cloud_topic, marker_topic)) = outputs.ros1 {
        n.advertise(cloud_topic, POINTCLOUD2)?;
        n.advertise(marker_topic, MARKER_ARRAY)?;
    }
    node.subscribe(input, POINTCLOUD2)?;
    let mut last = Instant::now();
    let mut index = 0u64;
    Ok(move || {
        if node.stopped() {
            return Next::End;
        }
        let Some(bytes) = node.next_message(Duration::from_millis(200)) else {
            if idle.is_some_and(|d| last.elapsed() > d) {
                return Next::End;
            }
            return Next::Idle;
        };
        let started = Instant::now();
        last = started;
        index += 1;
        match codec::decode_ros1_owned(bytes).and_then(|m| Ok((m.to_cloud()?, m.header))) {
            Ok((cloud, header)) => Next::Frame(Input {
                index: index - 1,
                time_ns: header.stamp.as_nanos(),
                cloud,
                header,
                step: None,
                started,
            }),
            Err(e) => Next::Skip(format!("message {}: bad PointCloud2: {e}", index - 1)),
        }
    })
}

/// Subscribe to `input` on `node` (advertising the outputs' ROS 2 topics first) and return a
/// source of decoded frames for [`crate::staged::run_staged`] and the subscription's counters:
/// samples that do not decode are skips, and it ends when `idle` passes without a sample.
pub fn ros2_source<'n>(
    node: &'n Ros2Node,
    input: &str,
    outputs: &Outputs<'_>,
    idle: Option<Duration>,
) -> Result<
    (
        impl FnMut() -> crate::staged::Next + 'n,
        std::sync::Arc<std::sync::Mutex<ros2::SubscriptionStats>>,
    ),
    Ros2Error,
> {
    use crate::staged::{Input, Next};
    if let Some((n, cloud_topic, marker_topic)) = outputs.ros2 {
        n.advertise(cloud_topic, ros2::POINTCLOUD2)?;
        n.advertise(marker_topic, ros2::MARKER_ARRAY)?;
    }
    let mut sub = node.subscribe_pointcloud2(input)?;
    let stats = std::sync::Arc::new(std::sync::Mutex::new(sub.stats()));
    let shared = stats.clone();
    let mut last = Instant::now();
    let mut index = 0u64;
    let source = move || {
        let next = sub.next(Duration::from_millis(200));
        *shared.lock().expect("stats lock") = sub.stats();
        let Some((sample, started)) = next else {
            if idle.is_some_and(|d| last.elapsed() > d) {
                return Next::End;
            }
            return Next::Idle;
        };
        last = started;
        index += 1;
        match sample.and_then(|m| Ok((m.to_cloud()?, m.header))) {
            Ok((cloud, header)) => {
                // From the sample's stamp to its taking here: the transport's share of the
                // end-to-end latency when the publisher stamps at publication (bench/ros/ros2.sh
                // reads it from the debug log).
                let now_ns = std::time::SystemTime::now()
                    .duration_since(std::time::UNIX_EPOCH)
                    .map_or(0, |d| d.as_nanos());
                let age_ms = (now_ns as f64 - header.stamp.as_nanos() as f64) / 1e6;
                tracing::debug!(
                    "ROS 2 sample {}: taken {age_ms:.1} ms after its stamp",
                    index - 1
                );
                Next::Frame(Input {
                    index: index - 1,
                    time_ns: header.stamp.as_nanos(),
                    cloud,
                    header,
                    step: None,
                    started,
                })
            }
            Err(e) => Next::Skip(format!("message {}: bad PointCloud2: {e}", index - 1)),
        }
    };
    Ok((source, stats))
}

/// A recording's frames as the staged pipeline's source: each decoded frame an
/// [`Input`](crate::staged::Input) (its message index as the step), a message that does not
/// decode skipped with why, the end of the file or damage to it the end (the damage kept for
/// [`RecordingSource::into_fatal`]).
pub struct RecordingSource {
    rec: crate::Recording,
    fatal: Option<crate::BagError>,
}

impl RecordingSource {
    /// Read `rec`.
    pub fn new(rec: crate::Recording) -> Self {
        RecordingSource { rec, fatal: None }
    }

    /// The recording, for its size and how far it has been read.
    pub fn recording(&self) -> &crate::Recording {
        &self.rec
    }

    /// The next frame, skip or end.
    pub fn next_input(&mut self) -> crate::staged::Next {
        use crate::staged::{Input, Next};
        let started = Instant::now();
        match self.rec.next() {
            None => Next::End,
            Some(Ok(f)) => Next::Frame(Input {
                index: f.index,
                cloud: f.cloud,
                header: f.header,
                time_ns: f.log_time_ns,
                step: u32::try_from(f.index).ok(),
                started,
            }),
            Some(Err(e @ crate::BagError::Message { .. })) => Next::Skip(e.to_string()),
            Some(Err(e)) => {
                self.fatal = Some(e);
                Next::End
            }
        }
    }

    /// The damage that ended the reading early, if any.
    pub fn into_fatal(self) -> Option<crate::BagError> {
        self.fatal
    }
}

/// What a live run did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RunStats {
    /// Frames labelled and sent.
    pub frames: u64,
    /// Frames that failed (bad message, labeller error), skipped.
    pub failed: u64,
}

/// Subscribe to `input` on `node` and handle every message until `max_frames` frames were
/// handled, the node is stopped, or `idle` passes with no message. Failures are logged via
/// `on_error` and skipped.
pub fn run_ros1<L: Labeller>(
    node: &Node,
    input: &str,
    labeller: &mut L,
    out: &mut Outputs<'_>,
    max_frames: Option<u64>,
    idle: Option<Duration>,
    mut on_frame: impl FnMut(&Result<FrameTiming, FrameError>),
) -> Result<RunStats, NodeError> {
    if let Some((n, cloud_topic, marker_topic)) = out.ros1 {
        n.advertise(cloud_topic, POINTCLOUD2)?;
        n.advertise(marker_topic, MARKER_ARRAY)?;
    }
    node.subscribe(input, POINTCLOUD2)?;
    let mut stats = RunStats::default();
    let mut last = Instant::now();
    while !node.stopped() && max_frames.is_none_or(|m| stats.frames < m) {
        let Some(bytes) = node.next_message(Duration::from_millis(200)) else {
            if idle.is_some_and(|d| last.elapsed() > d) {
                break;
            }
            continue;
        };
        last = Instant::now();
        let result = codec::decode_ros1_owned(bytes)
            .and_then(|m| Ok((m.to_cloud()?, m.header)))
            .map_err(FrameError::from)
            .and_then(|(cloud, header)| {
                let t = header.stamp.as_nanos();
                handle_frame(&cloud, &header, t, None, labeller, out).map(|(t, _)| t)
            });
        match &result {
            Ok(_) => stats.frames += 1,
            Err(e) => {
                stats.failed += 1;
                tracing::warn!("frame skipped: {e}");
            }
        }
        on_frame(&result);
    }
    Ok(stats)
}
