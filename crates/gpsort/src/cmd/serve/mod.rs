//! `gpsort serve`: label point clouds from a ROS 1 or ROS 2 topic or a recorded bag and show the
//! result where robotics people look — ROS 1 or ROS 2 topics (RViz), the Foxglove app
//! (WebSocket), or an MCAP recording Foxglove opens.

mod report;
mod stages;

use std::ops::Range;
use std::path::PathBuf;
use std::sync::Mutex;
use std::time::Duration;

use super::ClassifierArg;
use anyhow::{Context, bail};
use gpsort_cloud::Cloud;
use gpsort_ros::ros1::{Node, NodeConfig};
use gpsort_ros::ros2::{Ros2Config, Ros2Node};
use gpsort_ros::serve::{Outputs, RecordingSource, ros1_source, ros2_source};
use gpsort_ros::staged::{Handoff, Next, StagedStats, run_staged};
use gpsort_ros::{Labelling, LiveServer, McapRecorder, Recording, Selection};
use gpsort_show::palette;
use gpsort_sort::perception::BoxError;

use super::recording::{message_range, parse_range};
use report::{print_report, run_report};
use stages::{Mid, StageTimes, Stages};

/// Who labels the clouds.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum LabellerArg {
    /// The trained model given by --model (segment, FPFH, Bag-of-Words, GP or SVM).
    Model,
    /// Ground truth from the cloud's `label` field (mOSD convention): a stand-in for testing
    /// viewers and throughput, not perception.
    Truth,
}

/// What the live node does with a segmented frame when the back stage is busy.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum WhenBehind {
    /// Wait; the mailbox drops the oldest unread messages instead.
    Wait,
    /// Replace the waiting frame with the newer one.
    DropOldest,
}

/// Reliability of the ROS 2 node's topics.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Ros2QosArg {
    /// Reliable, keep last 1.
    Reliable,
    /// Best effort, keep last 1.
    SensorData,
}

/// Arguments of `gpsort serve`.
#[derive(clap::Args, Debug)]
pub struct ServeArgs {
    /// Read clouds from this recording (ROS 2 MCAP or ROS 1 .bag) instead of a live topic.
    #[arg(long, value_name = "FILE")]
    pub bag: Option<PathBuf>,
    /// PointCloud2 topic to read (in the bag, or to subscribe to with --ros1 or --ros2).
    #[arg(long, default_value = "/camera/depth_registered/points")]
    pub topic: String,
    /// First message of the bag's topic to process (0-based).
    #[arg(
        long,
        alias = "start",
        default_value_t = 0,
        conflicts_with = "messages"
    )]
    pub first: u64,
    /// How many messages to process (default: all; live: stop after this many).
    #[arg(long, conflicts_with = "messages")]
    pub count: Option<u64>,
    /// Messages of the bag's topic to process: `A..B` (B excluded), `A..=B` or `A..`.
    #[arg(long, value_parser = parse_range)]
    pub messages: Option<Range<u64>>,
    /// Be a ROS 1 node (ROS_MASTER_URI, ROS_HOSTNAME/ROS_IP as usual): subscribe to --topic
    /// unless --bag is given, and publish the labelled cloud and markers.
    #[arg(long)]
    pub ros1: bool,
    /// Be a ROS 2 node over DDS (ROS_DOMAIN_ID, ROS_LOCALHOST_ONLY=1 or
    /// ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST as usual; no ROS install needed): subscribe to
    /// --topic unless --bag is given, and publish the labelled cloud and markers. QoS: reliable,
    /// keep last 1, volatile (docs/ros.md).
    #[arg(long, conflicts_with = "ros1")]
    pub ros2: bool,
    /// With --ros2: `reliable` (default; matches every subscriber) or `sensor-data` (best
    /// effort both ways, like ROS 2's SensorDataQoS: matches drivers publishing best effort;
    /// reliable subscribers then do not receive the outputs).
    #[arg(long, value_enum, default_value_t = Ros2QosArg::Reliable, requires = "ros2")]
    pub ros2_qos: Ros2QosArg,
    /// With --ros2: SO_RCVBUF / SO_SNDBUF asked for the DDS sockets, bytes (Linux caps it at
    /// net.core.rmem_max / wmem_max; a 640×480 cloud is 6 MB; docs/ros.md has the measurements).
    #[arg(long, value_name = "BYTES", default_value_t = 8 << 20, requires = "ros2")]
    pub ros2_socket_buffer: usize,
    /// ROS 1 or ROS 2 node name.
    #[arg(long, default_value = "/gpsort")]
    pub node_name: String,
    /// Topic of the labelled cloud (PointCloud2, rgb by class).
    #[arg(long, default_value = "/gpsort/labelled")]
    pub labelled_topic: String,
    /// Topic of the boxes and labels (visualization_msgs/MarkerArray).
    #[arg(long, default_value = "/gpsort/markers")]
    pub markers_topic: String,
    /// Serve live to the Foxglove app over its WebSocket protocol.
    #[arg(long)]
    pub foxglove: bool,
    /// Address the Foxglove server binds to (it has no authentication: keep it local unless
    /// the network is trusted).
    #[arg(long, default_value = "127.0.0.1")]
    pub foxglove_host: String,
    /// Port of the Foxglove server.
    #[arg(long, default_value_t = 8765)]
    pub foxglove_port: u16,
    /// Write a Foxglove-viewable MCAP recording of the results.
    #[arg(long, value_name = "FILE")]
    pub record: Option<PathBuf>,
    /// Who labels the clouds.
    #[arg(long, value_enum, default_value_t = LabellerArg::Model)]
    pub labeller: LabellerArg,
    /// Model bundle directory (from `gpsort train`), for --labeller model.
    #[arg(long, value_name = "DIR")]
    pub model: Option<PathBuf>,
    /// Which classifier of the bundle.
    #[arg(long, value_enum, default_value_t = ClassifierArg::Gp)]
    pub classifier: ClassifierArg,
    #[command(flatten)]
    pub unknown: crate::cmd::UnknownArg,
    /// Stop after this many seconds without a message (live mode; default: never).
    #[arg(long)]
    pub idle_timeout: Option<f64>,
    /// 2: segment frame t + 1 on one thread while frame t is described, classified and
    /// published on another. 1: each frame through every stage in turn (segmentation and FPFH
    /// still use both cores inside). With the demo's full model on 2 idle cores at 15 Hz, 2
    /// kept up (15.0 frames/s, p50 61 ms) and 1 did not (11.8, 18 of 90 dropped; docs/ros.md);
    /// measure yours with bench/ros/pipeline.sh.
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u8).range(1..=2))]
    pub threads: u8,
    /// Live, when the back stage is still busy with frame t as frame t + 1 is segmented:
    /// `wait` for it (the subscription's one-slot mailbox then drops the oldest unread
    /// messages, before any work is spent on them), or `drop-oldest` (a segmented frame waiting
    /// for the back stage is replaced by the next: fresher results, segmentation work thrown
    /// away). Recordings always wait.
    #[arg(long, value_enum, default_value_t = WhenBehind::Wait)]
    pub when_behind: WhenBehind,
    /// Search for the table plane in every frame instead of verifying and refining the
    /// previous frame's plane (a fixed camera sees the same table; the search runs anyway
    /// when the previous plane no longer fits).
    #[arg(long)]
    pub no_table_prior: bool,
    /// Write the run's statistics (frames per second, latency and stage times per frame) as
    /// JSON to this file.
    #[arg(long, value_name = "FILE")]
    pub stats_json: Option<PathBuf>,
}

/// Run `gpsort serve`.
pub fn run(args: ServeArgs) -> anyhow::Result<()> {
    if args.bag.is_none() && !args.ros1 && !args.ros2 {
        bail!("nothing to read: give --bag FILE, --ros1 or --ros2 (subscribe to --topic)");
    }
    if args.bag.is_none() && args.record.is_none() && !args.foxglove && !args.ros1 && !args.ros2 {
        bail!("nothing to show: give --ros1, --ros2, --foxglove or --record FILE");
    }
    let stages = Stages::new(&args)?;
    let node = if args.ros1 {
        let cfg = NodeConfig::from_env(&args.node_name);
        tracing::info!("ROS master {}", cfg.master_uri);
        Some(Node::start(cfg).context("starting the ROS 1 node")?)
    } else {
        None
    };
    let node2 = if args.ros2 {
        let mut cfg = Ros2Config::from_env(&args.node_name)?;
        cfg.socket_buffer = args.ros2_socket_buffer;
        cfg.qos = match args.ros2_qos {
            Ros2QosArg::Reliable => gpsort_ros::ros2::Qos::Reliable,
            Ros2QosArg::SensorData => gpsort_ros::ros2::Qos::SensorData,
        };
        tracing::info!(
            "ROS 2 domain {}{}",
            cfg.domain_id,
            if cfg.localhost_only {
                ", localhost only"
            } else {
                ""
            }
        );
        Some(Ros2Node::start(cfg).context("starting the ROS 2 node")?)
    } else {
        None
    };
    let live = if args.foxglove {
        let s = LiveServer::start(&args.foxglove_host, args.foxglove_port)
            .context("starting the Foxglove WebSocket server")?;
        eprintln!(
            "gpsort serve: Foxglove at ws://{}:{}",
            args.foxglove_host,
            s.port()
        );
        Some(s)
    } else {
        None
    };
    let mut recorder = match &args.record {
        Some(p) => Some(McapRecorder::create(p)?),
        None => None,
    };
    let mut out = Outputs {
        ros1: node
            .as_ref()
            .map(|n| (n, args.labelled_topic.as_str(), args.markers_topic.as_str())),
        ros2: node2
            .as_ref()
            .map(|n| (n, args.labelled_topic.as_str(), args.markers_topic.as_str())),
        live: live.as_ref(),
        record: recorder.as_mut(),
        table_colour: palette::TABLE,
        other_colour: palette::UNLABELLED,
    };
    let back_times = Mutex::new(Vec::new());
    let points = std::sync::atomic::AtomicUsize::new(0);
    let mut prior = None;
    let use_prior = !args.no_table_prior;
    let front = |c: &Cloud| {
        points.store(c.len(), std::sync::atomic::Ordering::Relaxed);
        stages.front(c, use_prior.then_some(&mut prior))
    };
    let back = |c: &Cloud, m: Mid| {
        let mut t = StageTimes::default();
        let r = stages.back(c, m, &mut t);
        back_times.lock().expect("lock").push(t);
        r
    };
    let mut fatal = None;
    let mut ros2_dropped = None;
    let stats = match &args.bag {
        Some(bag) => {
            if let Some((n, c, m)) = out.ros1 {
                n.advertise(c, gpsort_ros::serve::POINTCLOUD2)?;
                n.advertise(m, gpsort_ros::serve::MARKER_ARRAY)?;
            }
            if let Some((n, c, m)) = out.ros2 {
                n.advertise(c, gpsort_ros::ros2::POINTCLOUD2)?;
                n.advertise(m, gpsort_ros::ros2::MARKER_ARRAY)?;
            }
            let sel = Selection {
                topic: Some(args.topic.clone()),
                range: Some(message_range(args.first, args.count, args.messages.clone())),
            };
            let mut src = RecordingSource::new(Recording::open(bag, &sel)?);
            let bar = super::recording::progress(src.recording(), "frames");
            let source = || {
                let next = src.next_input();
                super::recording::advance(&bar, src.recording());
                next
            };
            let stats = staged(
                &args,
                source,
                front,
                back,
                &mut out,
                Handoff::Block,
                None,
                || false,
            );
            bar.finish_and_clear();
            fatal = src.into_fatal();
            stats
        }
        None => {
            let idle = args.idle_timeout.map(Duration::from_secs_f64);
            let handoff = match args.when_behind {
                WhenBehind::Wait => Handoff::Block,
                WhenBehind::DropOldest => Handoff::DropOldest,
            };
            if let Some(node) = &node2 {
                let (source, sub) = ros2_source(node, &args.topic, &out, idle)?;
                ros2_dropped = Some(sub);
                staged(
                    &args,
                    source,
                    front,
                    back,
                    &mut out,
                    handoff,
                    args.count,
                    || false,
                )
            } else {
                let node = node.as_ref().expect("--ros1 without --bag");
                let source = ros1_source(node, &args.topic, &out, idle)?;
                staged(
                    &args,
                    source,
                    front,
                    back,
                    &mut out,
                    handoff,
                    args.count,
                    || node.stopped(),
                )
            }
        }
    };
    if let Some(n) = &node2 {
        // The last results may still be in flight (6 MB, fragments being repaired).
        n.flush(Duration::from_secs(2));
    }
    let mailbox = node.as_ref().map_or(0, |n| n.stats().dropped)
        + ros2_dropped.map_or(0, |s| s.lock().expect("stats lock").dropped);
    let back_times = back_times.into_inner().expect("lock");
    let report = run_report(&args, &stats, &back_times, mailbox, points.into_inner());
    print_report(&report);
    if let Some(p) = &args.stats_json {
        super::write_json(p, &report)?;
    }
    if let (Some(r), Some(path)) = (recorder, &args.record) {
        let n = r.finish()?;
        eprintln!("gpsort serve: wrote {n} frames to {}", path.display());
    }
    if let Some(e) = fatal {
        return Err(
            anyhow::Error::new(e).context(format!("stopped after {} frames", stats.frames.len()))
        );
    }
    Ok(())
}

/// Run the stages on two threads (--threads 2), or in turn on one.
#[allow(clippy::too_many_arguments)]
fn staged<S, F, B>(
    args: &ServeArgs,
    source: S,
    front: F,
    back: B,
    out: &mut Outputs<'_>,
    handoff: Handoff,
    max_frames: Option<u64>,
    stop: impl Fn() -> bool + Sync,
) -> StagedStats
where
    S: FnMut() -> Next,
    F: FnMut(&Cloud) -> Result<Mid, BoxError>,
    B: FnMut(&Cloud, Mid) -> Result<Labelling, BoxError> + Send,
{
    let handoff = if args.threads == 1 {
        Handoff::Inline
    } else {
        handoff
    };
    run_staged(source, front, back, out, handoff, max_frames, stop)
}
