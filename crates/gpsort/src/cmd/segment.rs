//! `gpsort segment`: segment a table-top scene into table and objects.
//!
//! The input may also be a robot recording (ROS 2 MCAP or ROS 1 `.bag`): every selected
//! `sensor_msgs/PointCloud2` message is segmented in turn (one JSON line per message with
//! `--json`, a label cloud per message with `--out PREFIX`, one Foxglove MCAP with `--record`).

use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::bail;
use gpsort_cloud::filter::{Axis, PassThrough};
use gpsort_cloud::io::{self, PcdEncoding};
use gpsort_segment::{AxisConstraint, Method, Params, Segmentation};
use serde::Serialize;

/// How objects are split.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum MethodArg {
    /// Proximity and local convexity: splits stacked and touching objects (default).
    Convex,
    /// Euclidean clustering only (the paper's and PCL's pipeline).
    Euclidean,
}

/// Segmentation settings shared by `gpsort segment` and `gpsort eval segmentation`.
#[derive(clap::Args, Clone, Debug)]
pub struct SegmentParams {
    /// Seed of the RANSAC sampler.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// How objects are split.
    #[arg(long, value_enum, default_value_t = MethodArg::Convex)]
    pub method: MethodArg,
    /// Table inlier distance, metres.
    #[arg(long, default_value_t = 0.01)]
    pub distance: f32,
    /// RANSAC hypotheses at most.
    #[arg(long, default_value_t = 1000)]
    pub max_iterations: usize,
    /// Constrain the table normal to this axis (sensor frame), e.g. `0,-1,0` for a Kinect
    /// held level (image up is -y); rejects walls.
    #[arg(long, value_parser = parse_vec3, allow_hyphen_values = true)]
    pub axis: Option<[f32; 3]>,
    /// Largest angle between table normal and `--axis`, degrees.
    #[arg(long, default_value_t = 30.0)]
    pub max_angle: f32,
    /// Keep points with depth (z) from this many metres.
    #[arg(long, default_value_t = 0.3)]
    pub z_min: f32,
    /// Keep points with depth (z) up to this many metres.
    #[arg(long, default_value_t = 2.0)]
    pub z_max: f32,
    /// Down-sample with a voxel grid of this leaf size (metres) first.
    #[arg(long)]
    pub voxel: Option<f32>,
    /// Objects start this high above the table, metres (default: the distance threshold).
    #[arg(long)]
    pub min_height: Option<f32>,
    /// Objects end this high above the table, metres.
    #[arg(long, default_value_t = 0.5)]
    pub max_height: f32,
    /// Euclidean cluster tolerance, metres.
    #[arg(long, default_value_t = 0.02)]
    pub tolerance: f32,
    /// Smallest object, points.
    #[arg(long, default_value_t = 100)]
    pub min_size: usize,
    /// Largest object, points.
    #[arg(long, default_value_t = 300_000)]
    pub max_size: usize,
}

fn parse_vec3(s: &str) -> Result<[f32; 3], String> {
    let v: Vec<f32> = s
        .split(',')
        .map(|t| t.trim().parse::<f32>().map_err(|e| format!("`{t}`: {e}")))
        .collect::<Result<_, _>>()?;
    <[f32; 3]>::try_from(v)
        .map_err(|_| format!("expected three comma-separated numbers, got `{s}`"))
}

impl SegmentParams {
    /// The library parameters these flags describe.
    pub fn to_params(&self) -> Params {
        let mut p = match self.method {
            MethodArg::Convex => Params::default(),
            MethodArg::Euclidean => Params::euclidean_baseline(),
        };
        p.ransac.seed = self.seed;
        p.ransac.distance = self.distance;
        p.ransac.max_iterations = self.max_iterations;
        p.ransac.axis = self.axis.map(|axis| AxisConstraint {
            axis,
            max_angle_deg: self.max_angle,
        });
        p.pass_through = Some(PassThrough::new(Axis::Z, self.z_min, self.z_max));
        p.voxel = self.voxel;
        p.min_height = self.min_height.unwrap_or(self.distance);
        p.max_height = self.max_height;
        p.cluster.tolerance = self.tolerance;
        p.cluster.min_size = self.min_size;
        p.cluster.max_size = self.max_size;
        p.method = match self.method {
            MethodArg::Convex => Method::Convex,
            MethodArg::Euclidean => Method::Euclidean,
        };
        p
    }
}

/// Arguments of `gpsort segment`.
#[derive(clap::Args)]
pub struct Args {
    /// Input cloud (PCD or PLY), ideally organized as the sensor gave it, a 16-bit depth PNG
    /// (with --intrinsics), or a ROS 2 MCAP or ROS 1 .bag recording of
    /// sensor_msgs/PointCloud2 messages.
    pub input: PathBuf,
    #[command(flatten)]
    pub scene: super::input::SceneArgs,
    /// Write the labels here: a PCD with the input's width and height and fields
    /// `x y z label` (0 nothing, 1 table, 2, 3, … objects by decreasing size). For a
    /// recording this is a prefix: PREFIX.000042.pcd per message.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// For a recording: write one MCAP that Foxglove opens (input, table, objects, boxes; one
    /// frame per message).
    #[arg(long, value_name = "FILE")]
    pub record: Option<PathBuf>,
    /// Print the plane, table and objects as JSON on stdout (one line per message for a
    /// recording).
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub recording: super::recording::RecordingArgs,
    /// Segment this many times and report the median time per stage (for benchmarks).
    #[arg(long, default_value_t = 1)]
    pub repeat: usize,
    #[command(flatten)]
    pub params: SegmentParams,
}

/// JSON description of a segmentation.
#[derive(Serialize)]
struct Report<'a> {
    input: &'a Path,
    /// Index of the message, for recordings.
    #[serde(skip_serializing_if = "Option::is_none")]
    message: Option<u64>,
    /// Log time of the message, for recordings.
    #[serde(skip_serializing_if = "Option::is_none")]
    log_time_ns: Option<u64>,
    seed: u64,
    width: usize,
    height: usize,
    /// The frame of the input, in which the plane and centroids are given (`camera`,
    /// `camera-gl`, `z-up`).
    frame: &'static str,
    plane: [f32; 4],
    table_inliers: usize,
    objects: Vec<ObjectReport>,
    timings_ms: TimingsMs,
}

#[derive(Serialize)]
struct ObjectReport {
    id: u32,
    points: usize,
    centroid: [f32; 3],
    height: f32,
    extents: [f32; 3],
}

/// Stage times in milliseconds.
#[derive(Serialize)]
pub struct TimingsMs {
    filter: f64,
    plane: f64,
    prism: f64,
    normals: f64,
    cluster: f64,
    total: f64,
}

impl From<&gpsort_segment::Timings> for TimingsMs {
    fn from(t: &gpsort_segment::Timings) -> Self {
        let ms = |d: Duration| d.as_secs_f64() * 1e3;
        TimingsMs {
            filter: ms(t.filter),
            plane: ms(t.plane),
            prism: ms(t.prism),
            normals: ms(t.normals),
            cluster: ms(t.cluster),
            total: ms(t.total),
        }
    }
}

/// Run `gpsort segment`.
pub fn run(args: Args) -> anyhow::Result<()> {
    if args.repeat == 0 {
        bail!("--repeat must be at least 1");
    }
    let params = args.params.to_params();
    eprintln!("gpsort segment: seed {}", params.ransac.seed);
    if gpsort_ros::bag::is_recording(&args.input) {
        if args.scene.intrinsics.is_some() || args.scene.rgb.is_some() {
            bail!(
                "{}: --intrinsics and --rgb apply to a depth PNG, not a recording",
                args.input.display()
            );
        }
        return run_recording(&args, &params);
    }
    if args.recording.given() || args.record.is_some() {
        bail!(
            "{}: --topic, --start, --count, --messages and --record apply to recordings (ROS 2 MCAP, ROS 1 .bag); this is not one",
            args.input.display()
        );
    }
    let scene = args.scene.load(&args.input)?;
    let cloud = &scene.camera;
    let mut runs: Vec<Segmentation> = Vec::new();
    for _ in 0..args.repeat {
        let seg = gpsort_segment::segment(cloud, &params).map_err(|e| {
            anyhow::anyhow!(
                "segmenting {}: {e}{}",
                args.input.display(),
                super::input::hint(&scene, &e)
            )
        })?;
        runs.push(seg);
    }
    if args.repeat > 1 {
        runs.sort_by_key(|s| s.timings.total);
    }
    let seg = runs.swap_remove(runs.len() / 2);
    if args.repeat > 1 {
        let t = TimingsMs::from(&seg.timings);
        eprintln!(
            "median of {} runs: total {:.2} ms (filter {:.2}, plane {:.2}, prism {:.2}, normals {:.2}, cluster {:.2})",
            args.repeat, t.total, t.filter, t.plane, t.prism, t.normals, t.cluster
        );
    }
    if let Some(out) = &args.out {
        io::write_pcd(
            out,
            &gpsort_segment::scenes::label_cloud(&scene.input, &seg.labels),
            PcdEncoding::Binary,
        )?;
    }
    if args.json {
        let mut report = report(&args.input, &seg, None);
        in_input_frame(&mut report, &scene);
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else if args.out.is_none() {
        print_text(&seg);
    }
    Ok(())
}

/// Move the plane and centroids of a report on the camera frame into the input's frame (the
/// extents stay the camera frame's axis-aligned box).
fn in_input_frame(report: &mut Report, scene: &super::input::Scene) {
    report.plane = scene.to_camera.plane_before(report.plane);
    for o in &mut report.objects {
        o.centroid = scene.to_input(o.centroid);
    }
    report.frame = scene.convention.name();
}

fn report<'a>(input: &'a Path, seg: &Segmentation, message: Option<(u64, u64)>) -> Report<'a> {
    Report {
        input,
        message: message.map(|m| m.0),
        log_time_ns: message.map(|m| m.1),
        seed: seg.seed,
        width: seg.width,
        height: seg.height,
        frame: "camera",
        plane: seg.table.plane.coefficients(),
        table_inliers: seg.table.inliers,
        objects: seg
            .objects
            .iter()
            .map(|o| ObjectReport {
                id: o.label,
                points: o.indices.len(),
                centroid: o.centroid,
                height: o.height,
                extents: o.extents(),
            })
            .collect(),
        timings_ms: TimingsMs::from(&seg.timings),
    }
}

fn print_text(seg: &Segmentation) {
    let p = seg.table.plane.coefficients();
    println!(
        "table: plane {:.4} {:.4} {:.4} {:.4}, {} points; {} objects",
        p[0],
        p[1],
        p[2],
        p[3],
        seg.table.inliers,
        seg.objects.len()
    );
    for o in &seg.objects {
        let e = o.extents();
        println!(
            "  object {}: {} points, height {:.3} m, extents {:.3} x {:.3} x {:.3} m",
            o.label,
            o.indices.len(),
            o.height,
            e[0],
            e[1],
            e[2]
        );
    }
}

/// Segment every selected message of a recording.
fn run_recording(args: &Args, params: &Params) -> anyhow::Result<()> {
    if args.repeat > 1 {
        bail!("--repeat is for a single cloud, not a recording");
    }
    let path = &args.input;
    let mut recorder = args
        .record
        .as_deref()
        .map(gpsort_ros::McapRecorder::create)
        .transpose()?;
    let mut tally = super::recording::Tally::default();
    let run = super::recording::for_each_frame(
        path,
        &args.recording.selection(),
        args.json,
        |f, bar| {
            let seg = match gpsort_segment::segment(&f.cloud, params) {
                Ok(s) => s,
                Err(e) => {
                    tally.failed += 1;
                    return super::recording::report_failure(
                        args.json,
                        f.index,
                        &e.to_string(),
                        bar,
                    );
                }
            };
            tally.done += 1;
            if args.json {
                let line =
                    serde_json::to_string(&report(path, &seg, Some((f.index, f.log_time_ns))))?;
                bar.suspend(|| println!("{line}"));
            } else {
                bar.suspend(|| {
                    println!("{}: message {}", path.display(), f.index);
                    print_text(&seg);
                });
            }
            if let Some(prefix) = &args.out {
                let p = super::recording::per_message_path(prefix, f.index, ".pcd");
                io::write_pcd(
                    &p,
                    &gpsort_segment::scenes::label_cloud(&f.cloud, &seg.labels),
                    PcdEncoding::Binary,
                )?;
            }
            if let Some(rec) = recorder.as_mut() {
                let labelling = super::labelling::segments_labelling(&f.cloud, &seg);
                rec.write(&gpsort_ros::SceneFrame {
                    time_ns: f.log_time_ns,
                    frame_id: &f.header.frame_id,
                    cloud: &f.cloud,
                    labelling: &labelling,
                    step: None,
                    table_colour: gpsort_show::palette::TABLE,
                })?;
            }
            Ok(())
        },
    )?;
    tally.report("gpsort segment", "segmented", &run);
    if let Some(prefix) = &args.out {
        eprintln!("wrote {}.NNNNNN.pcd", prefix.display());
    }
    tally.close(
        "segmented",
        path,
        &run,
        recorder.zip(args.record.as_deref()),
    )
}
