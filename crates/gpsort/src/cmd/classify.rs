//! `gpsort classify`: segment a scene, classify every object with a trained model, and show the
//! result — on the terminal (or as JSON), as a colour-coded cloud (PCD and PLY with rgb, which
//! PCL's viewer, CloudCompare and Open3D open) and as a picture.
//!
//! The scene may be a PCD/PLY cloud or a 16-bit depth PNG with intrinsics, in any camera
//! convention (`--frame`; centroids are reported in the input's frame); with `--object` it is
//! one already segmented object (no table), whose support is `--up` or estimated. For
//! organized input `PREFIX.labels.png` holds each pixel's object id (0: no object), the ids of
//! the JSON.
//!
//! The scene may also be a robot recording (ROS 2 MCAP or ROS 1 `.bag`): then every selected
//! `sensor_msgs/PointCloud2` message is classified in turn, one JSON line per message with
//! `--json`, the coloured clouds, picture and label image per message with `--out PREFIX`, and one
//! Foxglove-viewable MCAP of the whole run with `--record`.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, anyhow, bail};
use gpsort_compose::bundle::Bundle;
use gpsort_ros::McapRecorder;
use gpsort_show::ClassPalette;
use gpsort_sort::{Summary, summaries};
use serde::Serialize;

use super::ClassifierArg;
use super::input::SceneArgs;
use super::labelling::labelling_of;
use super::recording::{RecordingArgs, Tally, for_each_frame, per_message_path, report_failure};
use gpsort_compose::study;

/// Arguments of `gpsort classify`.
#[derive(clap::Args)]
pub struct Args {
    /// The scene: PCD or PLY (organized clouds give the sensor-view picture and the label
    /// image), a 16-bit depth PNG (with --intrinsics), or a ROS 2 MCAP or ROS 1 .bag
    /// recording of sensor_msgs/PointCloud2 messages.
    scene: PathBuf,
    #[command(flatten)]
    input: SceneArgs,
    /// The input is one segmented object (no table in it), not a scene: classify it as one
    /// object standing on the plane under its lowest points.
    #[arg(long)]
    object: bool,
    /// With --object: the object's up direction in the input's frame (default: z for
    /// --frame z-up, else estimated from the object's surface normals; see docs/io.md).
    #[arg(long, value_name = "X,Y,Z", value_parser = super::input::parse_up, allow_hyphen_values = true, requires = "object")]
    up: Option<[f32; 3]>,
    /// A model directory written by `gpsort demo` (`OUT/model`).
    #[arg(long)]
    model: PathBuf,
    /// Which classifier of the model to use.
    #[arg(long, value_enum, default_value_t = ClassifierArg::Gp)]
    classifier: ClassifierArg,
    #[command(flatten)]
    unknown: super::UnknownArg,
    /// Prefix of the outputs: PREFIX.pcd, PREFIX.ply, PREFIX.png and, for organized input,
    /// PREFIX.labels.png (16-bit, each pixel's object id, 0 for none). For a recording:
    /// PREFIX.000042.pcd/.ply/.png/.labels.png per message. Without --out nothing is written (the objects
    /// are printed, or given as JSON with --json). With --object: none.
    #[arg(long)]
    out: Option<PathBuf>,
    /// For a recording: write one MCAP that Foxglove opens (input, table, objects coloured by
    /// class, boxes and labels; one frame per message).
    #[arg(long, value_name = "FILE")]
    record: Option<PathBuf>,
    /// Print JSON instead of a table (one line per message for a recording).
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    recording: RecordingArgs,
}

/// One message of a recording, as a JSON line.
#[derive(Serialize)]
struct MessageReport<'a> {
    message: u64,
    log_time_ns: u64,
    stamp_ns: u64,
    frame_id: &'a str,
    width: usize,
    height: usize,
    objects: &'a [Summary],
}

fn print_table(title: &str, objects: &[Summary]) {
    println!("{title}: {} objects", objects.len());
    for o in objects {
        let probs: Vec<String> = o
            .probabilities
            .iter()
            .map(|(n, p)| format!("{n} {p:.2}"))
            .collect();
        // A fragment's probabilities are the uniform prior: no evidence, not worth a column.
        let probs = if o.described {
            format!("   ({})", probs.join(", "))
        } else {
            String::new()
        };
        println!("  #{:<2} {:>6} pts  {}{probs}", o.id, o.points, called(o));
    }
}

/// What an object was called, in words: the class and its probability, or why it is unknown
/// (its novelty, and the class it is most like), or that it was too small to describe.
fn called(o: &Summary) -> String {
    // Near the threshold two decimals would print an unknown object's novelty as 1.00.
    let novelty = o.novelty.map_or(String::new(), |n| {
        if (n - 1.0).abs() < 0.0005 {
            format!("novelty {n:.5}")
        } else if (n - 1.0).abs() < 0.005 {
            format!("novelty {n:.3}")
        } else {
            format!("novelty {n:.2}")
        }
    });
    if !o.described {
        "fragment: too small or thin to describe".to_string()
    } else if o.class == gpsort_sort::belief::UNKNOWN {
        let most_like = o
            .probabilities
            .iter()
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .map_or(String::new(), |(n, p)| format!("most like {n} {p:.2}"));
        let why: Vec<String> = [novelty, most_like]
            .into_iter()
            .filter(|w| !w.is_empty())
            .collect();
        format!("unknown: {}", why.join(", "))
    } else {
        format!("{:<12} {:.2}  {novelty}", o.class, o.probability)
    }
}

/// Run `gpsort classify`.
pub fn run(args: Args) -> Result<()> {
    let bundle = args.unknown.apply(Bundle::load(&args.model)?)?;
    let classes = bundle.classes().to_vec();
    let describer = bundle.describer();
    let model = bundle.classifier(args.classifier.into());
    let perception = study::pipeline(&describer, model);
    let palette = ClassPalette::new(&classes);
    if gpsort_ros::bag::is_recording(&args.scene) {
        if args.object || args.input.intrinsics.is_some() || args.input.rgb.is_some() {
            bail!(
                "{}: --object, --intrinsics and --rgb do not apply to a recording",
                args.scene.display()
            );
        }
        return run_recording(&args, &perception, &classes, &palette);
    }
    if args.recording.given() || args.record.is_some() {
        bail!(
            "{}: --topic, --start, --count, --messages and --record apply to recordings (ROS 2 MCAP, ROS 1 .bag); this is not one",
            args.scene.display()
        );
    }
    if args.object {
        return run_object(&args, &perception, &classes);
    }
    let scene = args.input.load(&args.scene)?;
    let (seg, mut detections) = perception.detect(&scene.camera).map_err(|e| {
        match e.downcast_ref::<gpsort_segment::Error>() {
            Some(se) => anyhow!(
                "{}: {e}{}",
                args.scene.display(),
                super::input::hint(&scene, se)
            ),
            None => anyhow!("{}: {e}", args.scene.display()),
        }
    })?;
    let seg = seg.with_context(|| format!("{}: no valid point", args.scene.display()))?;
    for d in &mut detections {
        d.centroid = scene.to_input(d.centroid);
    }
    let objects = summaries(&detections, &classes);
    print_objects(&args, &objects)?;
    // Nothing is written beside the input unless asked: a dataset's directory may be shared,
    // versioned or read-only (outputs written there by default once ended up committed).
    let Some(prefix) = args.out.clone() else {
        if !args.json {
            eprintln!(
                "no files written: --out PREFIX writes the coloured clouds, the picture and the \
                 label image"
            );
        }
        return Ok(());
    };
    let w = gpsort_report::classified::write(
        &prefix,
        &scene.input,
        &seg.table_indices(),
        &detections,
        &classes,
        &palette,
    )?;
    match w.images {
        Some((png, labels)) => eprintln!(
            "wrote {}, {}, {}, {}",
            w.pcd.display(),
            w.ply.display(),
            png.display(),
            labels.display()
        ),
        None => eprintln!(
            "wrote {}, {} (an unorganized cloud has no sensor-view picture or label image)",
            w.pcd.display(),
            w.ply.display()
        ),
    }
    Ok(())
}

fn print_objects(args: &Args, objects: &[Summary]) -> Result<()> {
    if args.json {
        println!("{}", serde_json::to_string_pretty(objects)?);
    } else {
        print_table(&args.scene.display().to_string(), objects);
    }
    Ok(())
}

/// `--object`: one segmented object, classified as a scene with one object.
fn run_object(
    args: &Args,
    perception: &gpsort_compose::pipeline::Pipeline<&gpsort_classify::SavedModel>,
    classes: &[String],
) -> Result<()> {
    use gpsort_cloud::frame::{Convention, Rigid};
    use gpsort_compose::views::{ObjectView, Up};
    let path = &args.scene;
    let name = path.display().to_string();
    let (input, _) = args.input.read_input(path)?;
    // The up direction is in the input's frame when given (or z for a z-up frame); else the
    // object is moved into the camera frame, where the sensor is at the origin, and its up
    // estimated there.
    let z_up = Up::Given([0.0, 0.0, 1.0]);
    let (cloud, up, to_camera) = match (args.up, args.input.frame) {
        (Some(up), _) => (input, Up::Given(up), Rigid::IDENTITY),
        (None, super::input::FrameArg::ZUp) => (input, z_up, Rigid::IDENTITY),
        (None, _) => {
            let (convention, reason) = args
                .input
                .convention(path, &input)
                .map_err(|e| anyhow!("{e}; or give the object's up direction with --up x,y,z"))?;
            if convention == Convention::ZUp {
                (input, z_up, Rigid::IDENTITY)
            } else {
                tracing::info!("{name}: {} ({reason})", convention.name());
                let (cloud, m) = gpsort_cloud::frame::to_camera(&input, convention);
                (cloud, Up::InCamera, m)
            }
        }
    };
    let view = ObjectView::from_object(&cloud, up, &name)?;
    let back = to_camera.inverse();
    let up_in_input = back.rotate(view.table.normal);
    eprintln!(
        "{name}: up ({:.3}, {:.3}, {:.3}) in the input's frame ({:?})",
        up_in_input[0], up_in_input[1], up_in_input[2], view.up_source
    );
    let mut detection = perception
        .classify_view(&view)
        .map_err(|e| anyhow!("{name}: {e}"))?;
    detection.centroid = back.apply(detection.centroid);
    let detections = [detection];
    print_objects(args, &summaries(&detections, classes))
}

/// Every selected message of a recording, in turn.
fn run_recording(
    args: &Args,
    perception: &gpsort_compose::pipeline::Pipeline<&gpsort_classify::SavedModel>,
    classes: &[String],
    palette: &ClassPalette,
) -> Result<()> {
    let path: &Path = &args.scene;
    let mut recorder = args
        .record
        .as_deref()
        .map(McapRecorder::create)
        .transpose()?;
    let (mut tally, mut unorganized) = (Tally::default(), false);
    let run = for_each_frame(
        path,
        &args.recording.selection(),
        args.json,
        |frame, bar| {
            let what = format!("{}: message {}", path.display(), frame.index);
            let (seg, detections) = match perception.detect(&frame.cloud) {
                Ok((Some(seg), d)) => (seg, d),
                Ok((None, _)) => {
                    tally.failed += 1;
                    return report_failure(args.json, frame.index, "no valid point", bar);
                }
                Err(e) => {
                    tally.failed += 1;
                    return report_failure(args.json, frame.index, &e.to_string(), bar);
                }
            };
            tally.done += 1;
            let objects = summaries(&detections, classes);
            if args.json {
                let line = MessageReport {
                    message: frame.index,
                    log_time_ns: frame.log_time_ns,
                    stamp_ns: frame.header.stamp.as_nanos(),
                    frame_id: &frame.header.frame_id,
                    width: frame.cloud.width(),
                    height: frame.cloud.height(),
                    objects: &objects,
                };
                let text = serde_json::to_string(&line)?;
                bar.suspend(|| println!("{text}"));
            } else {
                bar.suspend(|| print_table(&what, &objects));
            }
            if let Some(prefix) = &args.out {
                let w = gpsort_report::classified::write(
                    &per_message_path(prefix, frame.index, ""),
                    &frame.cloud,
                    &seg.table_indices(),
                    &detections,
                    classes,
                    palette,
                )?;
                unorganized |= w.images.is_none();
            }
            if let Some(rec) = recorder.as_mut() {
                let labelling = labelling_of(&frame.cloud, Some(&seg), detections, palette);
                rec.write(&gpsort_ros::SceneFrame {
                    time_ns: frame.log_time_ns,
                    frame_id: &frame.header.frame_id,
                    cloud: &frame.cloud,
                    labelling: &labelling,
                    step: None,
                    table_colour: gpsort_show::palette::TABLE,
                })?;
            }
            Ok(())
        },
    )?;
    tally.report("gpsort classify", "classified", &run);
    if unorganized {
        eprintln!("(unorganized clouds: coloured clouds written, no sensor-view pictures)");
    }
    if let Some(prefix) = &args.out {
        eprintln!(
            "wrote {}.NNNNNN.{{pcd,ply,png,labels.png}}",
            prefix.display()
        );
    }
    tally.close(
        "classified",
        path,
        &run,
        recorder.zip(args.record.as_deref()),
    )
}
