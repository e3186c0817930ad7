//! `gpsort serve`: label point clouds from a ROS 1 topic or a recorded bag and show the result
//! where robotics people look — ROS 1 topics (RViz), the Foxglove app (WebSocket), or an MCAP
//! recording Foxglove opens.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use gpsort_cloud::Cloud;
use gpsort_ros::ros1::{Node, NodeConfig};
use gpsort_ros::serve::{FrameTiming, Outputs, handle_frame, run_ros1};
use gpsort_ros::{LabelledObject, Labelling, LiveServer, McapRecorder, Recording, Selection};
use gpsort_show::ClassPalette;
use gpsort_show::palette;
use gpsort_sort::Perception;
use gpsort_sort::perception::BoxError;

/// Who labels the clouds.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum LabellerArg {
    /// The trained model given by --model (segment, FPFH, Bag-of-Words, GP or SVM).
    Model,
    /// Ground truth from the cloud's `label` field (mOSD convention): a stand-in for testing
    /// viewers and throughput, not perception.
    Truth,
}

/// Which of the bundle's classifiers to use.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum ClassifierArg {
    /// Gaussian-process classifier (the paper's).
    Gp,
    /// The SVM baseline.
    Svm,
}

/// Arguments of `gpsort serve`.
#[derive(clap::Args, Debug)]
pub struct ServeArgs {
    /// Read clouds from this recording (ROS 2 MCAP or ROS 1 .bag) instead of a live topic.
    #[arg(long, value_name = "FILE")]
    pub bag: Option<PathBuf>,
    /// PointCloud2 topic to read (in the bag, or to subscribe to with --ros1).
    #[arg(long, default_value = "/camera/depth_registered/points")]
    pub topic: String,
    /// First message of the bag's topic to process (0-based).
    #[arg(long, default_value_t = 0)]
    pub first: u64,
    /// How many messages to process (default: all).
    #[arg(long)]
    pub count: Option<u64>,
    /// Be a ROS 1 node (ROS_MASTER_URI, ROS_HOSTNAME/ROS_IP as usual): subscribe to --topic
    /// unless --bag is given, and publish the labelled cloud and markers.
    #[arg(long)]
    pub ros1: bool,
    /// ROS 1 node name.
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
    /// Stop after this many seconds without a message (live mode; default: never).
    #[arg(long)]
    pub idle_timeout: Option<f64>,
}

/// Turn any [`Perception`] into a labeller: detections become objects with their best class,
/// its probability and the class colour. Perception does not report the table, so the table
/// is empty here.
pub fn perception_labeller<P: Perception>(
    mut perception: P,
) -> impl FnMut(&Cloud) -> Result<Labelling, BoxError> {
    let palette = ClassPalette::new(perception.classes());
    move |cloud: &Cloud| {
        let detections = perception.perceive(cloud)?;
        let objects = detections
            .into_iter()
            .map(|d| {
                let (class, p) = d.belief.best();
                let colour = palette::shade(palette.colour(class), p as f32);
                LabelledObject::new(cloud, d.pixels, palette.name(class), p, colour)
            })
            .collect();
        Ok(Labelling {
            table: Vec::new(),
            objects,
        })
    }
}

fn truth_labeller() -> impl FnMut(&Cloud) -> Result<Labelling, BoxError> {
    |cloud: &Cloud| Ok(gpsort_ros::truth_labelling(cloud))
}

type DynLabeller = Box<dyn FnMut(&Cloud) -> Result<Labelling, BoxError>>;

fn labeller(args: &ServeArgs) -> anyhow::Result<DynLabeller> {
    Ok(match args.labeller {
        LabellerArg::Truth => Box::new(truth_labeller()),
        LabellerArg::Model => {
            let Some(dir) = &args.model else {
                bail!(
                    "--labeller model needs --model DIR (a bundle from `gpsort train`), or use --labeller truth"
                );
            };
            let bundle = gpsort_sort::bundle::Bundle::load(dir)
                .with_context(|| format!("loading the model bundle {}", dir.display()))?;
            let describer = bundle.describer();
            let classifier = match args.classifier {
                ClassifierArg::Gp => bundle.gp,
                ClassifierArg::Svm => bundle.svm,
            };
            let pipeline = gpsort_sort::pipeline::Pipeline {
                segment: gpsort_segment::Params::default(),
                describer,
                classifier,
                min_points: 50,
            };
            Box::new(perception_labeller(pipeline))
        }
    })
}

fn report(n: u64, started: Instant, label: Duration, failed: u64) {
    let secs = started.elapsed().as_secs_f64();
    eprintln!(
        "gpsort serve: {n} frames in {secs:.2} s ({:.1} frames/s), labelling {:.1} ms/frame, {failed} skipped",
        n as f64 / secs.max(1e-9),
        1e3 * label.as_secs_f64() / n.max(1) as f64,
    );
}

/// Run `gpsort serve`.
pub fn run(args: ServeArgs) -> anyhow::Result<()> {
    if args.bag.is_none() && !args.ros1 {
        bail!("nothing to read: give --bag FILE or --ros1 (subscribe to --topic)");
    }
    if args.bag.is_none() && args.record.is_none() && !args.foxglove && !args.ros1 {
        bail!("nothing to show: give --ros1, --foxglove or --record FILE");
    }
    let mut labeller = labeller(&args)?;
    let node = if args.ros1 {
        let cfg = NodeConfig::from_env(&args.node_name);
        tracing::info!("ROS master {}", cfg.master_uri);
        Some(Node::start(cfg).context("starting the ROS 1 node")?)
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
        live: live.as_ref(),
        record: recorder.as_mut(),
        table_colour: palette::TABLE,
        other_colour: palette::UNLABELLED,
    };
    let started = Instant::now();
    let mut label_time = Duration::ZERO;
    let (frames, failed) = match &args.bag {
        Some(bag) => {
            if let Some((n, c, m)) = out.ros1 {
                n.advertise(c, gpsort_ros::serve::POINTCLOUD2)?;
                n.advertise(m, gpsort_ros::serve::MARKER_ARRAY)?;
            }
            let sel = Selection {
                topic: Some(args.topic.clone()),
                range: Some(
                    args.first
                        ..args
                            .count
                            .map_or(u64::MAX, |c| args.first.saturating_add(c)),
                ),
            };
            let rec = Recording::open(bag, &sel)?;
            let bar = match rec.expected_frames() {
                Some(n) => super::progress(n, "frames"),
                None => super::progress(rec.bytes_read().1, "bytes"),
            };
            let by_bytes = rec.expected_frames().is_none();
            let (mut n, mut failed) = (0u64, 0u64);
            let mut rec = rec;
            while let Some(item) = rec.next() {
                let frame = match item {
                    Ok(f) => f,
                    Err(e @ gpsort_ros::BagError::Message { .. }) => {
                        failed += 1;
                        bar.suspend(|| tracing::warn!("{e}"));
                        continue;
                    }
                    Err(e) => {
                        bar.finish_and_clear();
                        return Err(e.into());
                    }
                };
                let step = u32::try_from(n).ok();
                match handle_frame(
                    &frame.cloud,
                    &frame.header,
                    frame.log_time_ns,
                    step,
                    &mut labeller,
                    &mut out,
                ) {
                    Ok((FrameTiming { label, .. }, _)) => {
                        n += 1;
                        label_time += label;
                    }
                    Err(e) => {
                        failed += 1;
                        bar.suspend(|| tracing::warn!("frame {}: {e}", frame.index));
                    }
                }
                if by_bytes {
                    bar.set_position(rec.bytes_read().0);
                } else {
                    bar.inc(1);
                }
            }
            bar.finish_and_clear();
            (n, failed)
        }
        None => {
            let node = node.as_ref().expect("--ros1 without --bag");
            let idle = args.idle_timeout.map(Duration::from_secs_f64);
            let stats = run_ros1(
                node,
                &args.topic,
                &mut labeller,
                &mut out,
                args.count,
                idle,
                |r| {
                    if let Ok(t) = r {
                        label_time += t.label;
                    }
                },
            )?;
            (stats.frames, stats.failed)
        }
    };
    report(frames, started, label_time, failed);
    if let (Some(r), Some(path)) = (recorder, &args.record) {
        let n = r.finish()?;
        eprintln!("gpsort serve: wrote {n} frames to {}", path.display());
    }
    Ok(())
}
