//! `gpsort teach NAME --live SOURCE --model MODEL --out NEW`: teach a model a new category by
//! showing it one object. The operator page asks for the object alone on the table, then to
//! turn it step by step; each settled frame's object is described with the model's own
//! codebook; the category is added (`gpsort_compose::teach`) and the new model written. The views
//! are kept as object clouds in `NEW/captures/NAME/taught/` — the layout `gpsort learn` reads —
//! so that a full training can use them later.

use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use anyhow::{Context, Result, anyhow, bail};
use gpsort_classify::Mat;
use gpsort_cloud::Cloud;
use gpsort_compose::bundle::Bundle;
use gpsort_compose::pipeline::describe_scene;
use gpsort_show::ClassPalette;
use gpsort_sort::goal::Goal;
use gpsort_sort::live::{Action, Answer, Camera, Instruction, LiveConfig, LiveTable, Operator};
use gpsort_sort::{Belief, Detection, Table};
use serde::Serialize;

use super::input::SceneArgs;
use gpsort_compose::study;
use gpsort_live::camera::{self, Nodes, Source};
use gpsort_live::page::{ObjectRow, Page};
use gpsort_report::pictures::instruction_picture as picture;

/// Arguments of `gpsort teach`.
#[derive(clap::Args)]
pub struct Args {
    /// The new category's name (a class the model does not have).
    name: String,
    /// Where frames come from, as for `sort --live`: a folder, `ros1:TOPIC`, `ros2:TOPIC` or a
    /// recording.
    #[arg(long, value_name = "SOURCE")]
    live: String,
    /// The model directory to teach (it is not changed).
    #[arg(long)]
    model: PathBuf,
    /// The model directory to write: the model with the new category.
    #[arg(long)]
    out: PathBuf,
    /// Views to take (the object turned between them).
    #[arg(long, default_value_t = 8)]
    views: usize,
    /// Degrees to turn the object between views (default: a full turn over the views).
    #[arg(long)]
    turn: Option<f64>,
    /// Where the operator page listens (port 0: any free port).
    #[arg(long, default_value = "127.0.0.1:8088")]
    page: String,
    /// Give up when the camera sends no usable frame for this long.
    #[arg(long, value_name = "SECONDS", default_value_t = 120.0)]
    camera_timeout: f64,
    /// At the end, keep the page up until its summary has been shown, at most this long.
    #[arg(long, value_name = "SECONDS", default_value_t = 10.0)]
    linger: f64,
    #[command(flatten)]
    scene: SceneArgs,
}

/// What `teach` reports.
#[derive(Serialize)]
struct Summary {
    text: String,
    category: String,
    views: usize,
    classes: Vec<String>,
    /// How many taught views the new model calls the new category: a check of the fit on
    /// the very views it was taught with, not a recognition figure.
    taught_views_called_it: usize,
    captures: PathBuf,
}

/// Run `gpsort teach`.
pub fn run(args: Args) -> Result<()> {
    let bundle = Bundle::load(&args.model)?;
    if bundle.classes().contains(&args.name) {
        bail!(
            "{:?} is already a class of {} (classes: {})",
            args.name,
            args.model.display(),
            bundle.classes().join(", ")
        );
    }
    if args.views == 0 {
        bail!("--views must be at least 1");
    }
    let page = Arc::new(Page::start(
        &args.page,
        format!("teach the model a new category: {}", args.name),
    )?);
    eprintln!("gpsort teach: operator page at http://{}/", page.addr());
    let source = Source::of(&args.live);
    let nodes = Nodes::start(&source, false, "gpsort_teach")?;
    let camera = camera::open(
        &source,
        &nodes,
        &args.scene.options(),
        Arc::new(Mutex::new(None)),
    )?;
    let result = teach(&args, &bundle, &page, camera);
    page.linger(Duration::from_secs_f64(args.linger));
    result
}

/// The object the operator shows: the largest segment with a code.
/// An object shown: its points in the frame, their centroid, its code.
type Shown = (Vec<u32>, gpsort_cloud::Point, Vec<f32>);

fn shown_object(
    frame: &Cloud,
    describer: &gpsort_compose::pipeline::Describer,
) -> Result<Option<Shown>> {
    let params = gpsort_segment::Params::default();
    let (_, objects) = describe_scene(frame, &params, describer, study::MIN_OBJECT_POINTS)
        .map_err(|e| anyhow!("{e}"))?;
    Ok(objects
        .into_iter()
        .filter_map(|o| Some((o.pixels, o.centroid, o.code?)))
        .max_by_key(|(p, ..)| p.len()))
}

fn teach(args: &Args, bundle: &Bundle, page: &Arc<Page>, camera: impl Camera) -> Result<()> {
    let name = &args.name;
    let describer = bundle.describer();
    let turn = args.turn.unwrap_or(360.0 / args.views as f64);
    let config = LiveConfig {
        camera_give_up: Duration::from_secs_f64(args.camera_timeout),
        stop: Some(super::ctrl_c()),
        ..LiveConfig::default()
    };
    let stop = config.stop;
    let segment = gpsort_segment::Params::default();
    let screen = Box::new(move |c: &Cloud| {
        gpsort_segment::segment(c, &segment)
            .map(|_| ())
            .map_err(|e| e.to_string())
    });
    let classes = bundle.classes().to_vec();
    let mut table = LiveTable::new(
        camera,
        page.operator(stop),
        Goal::one_bin_per_class(&classes),
        config,
        screen,
    );
    let mut operator = page.operator(stop);
    let captures = args.out.join("captures").join(name).join("taught");
    std::fs::create_dir_all(&captures)
        .with_context(|| format!("creating {}", captures.display()))?;
    let mut named: Vec<String> = classes.clone();
    named.push(name.clone());
    let palette = ClassPalette::new(&named);
    let mut codes: Vec<Vec<f32>> = Vec::new();
    let mut id = 0u64;
    let mut last: Option<(gpsort_cloud::Point, usize)> = None;
    let mut misses = 0;
    while codes.len() < args.views {
        id += 1;
        let (action, text) = if codes.is_empty() {
            (
                Action::Place,
                format!("put the {name} alone on the table, then press Done"),
            )
        } else {
            (
                Action::Turn { degrees: turn },
                format!(
                    "turn the {name} on the spot by about {turn:.0}° (view {} of {}), then press Done",
                    codes.len() + 1,
                    args.views
                ),
            )
        };
        let (centroid, points) = last.unwrap_or(([0.0; 3], 0));
        let instruction = Instruction {
            id,
            step: codes.len(),
            action,
            text: text.clone(),
            track: 0,
            label: Some(name.clone()),
            best: (name.clone(), 1.0),
            novelty: None,
            centroid,
            bbox: None,
            points,
            pixels: Vec::new(),
            reason: format!("teaching {name}: {} of {} views", codes.len(), args.views),
        };
        match operator
            .instruct(&instruction, None)
            .map_err(|e| anyhow!("{e}"))?
        {
            // A view of it lying is still a view of it.
            Some(Answer::Done | Answer::DoneFallen(_)) => {}
            Some(Answer::CouldNot(why)) => {
                eprintln!(
                    "gpsort teach: the operator stopped ({why}); teaching with {} views",
                    codes.len()
                );
                break;
            }
            Some(Answer::NotWhatISee(_)) => continue,
            None if stop.is_some_and(|f| f.load(std::sync::atomic::Ordering::Relaxed)) => {
                bail!(
                    "stopped (Ctrl-C) after {} views: the model is unchanged",
                    codes.len()
                )
            }
            None => continue,
        }
        let frame = table.observe().map_err(|e| anyhow!("{e}"))?;
        let Some((pixels, centroid, code)) = shown_object(&frame, &describer)? else {
            misses += 1;
            tracing::warn!("no object to describe in this frame");
            if misses >= 3 {
                bail!(
                    "no object to describe in {misses} frames in a row: is the {name} on the table, in view?"
                );
            }
            continue;
        };
        misses = 0;
        let view = frame.select(pixels.clone()).cloud;
        let path = captures.join(format!("view{:02}.pcd", codes.len()));
        gpsort_cloud::io::write(&path, &view)?;
        let detection = Detection {
            pixels,
            centroid,
            belief: one_hot(named.len(), named.len() - 1),
            clearance: 0.0,
        };
        if let Some(png) = picture(
            &frame,
            &[],
            std::slice::from_ref(&detection),
            None,
            &palette,
            &named,
        ) {
            page.show_view(
                png,
                vec![ObjectRow {
                    number: 1,
                    label: name.clone(),
                    confidence: 1.0,
                    novelty: None,
                    points: detection.pixels.len(),
                }],
            );
        }
        last = Some((centroid, detection.pixels.len()));
        codes.push(code);
    }
    if codes.is_empty() {
        bail!("no view of the {name} was taken: the model is unchanged");
    }
    let taught = gpsort_compose::teach::add_category(bundle, name, &codes)?;
    taught
        .save(&args.out)
        .with_context(|| format!("saving the model to {}", args.out.display()))?;
    let rows = Mat::from_fn(codes.len(), codes[0].len(), |i, j| f64::from(codes[i][j]));
    let proba = gpsort_classify::Classifier::predict_proba(&taught.gp.model, rows.as_ref())
        .map_err(|e| anyhow!("checking the new model: {e}"))?;
    let new_class = taught.classes().len() - 1;
    let called = (0..proba.nrows())
        .filter(|&i| {
            (0..proba.ncols()).max_by(|&a, &b| proba[(i, a)].total_cmp(&proba[(i, b)]))
                == Some(new_class)
        })
        .count();
    let summary = Summary {
        text: format!(
            "taught {name} from {} views; {} now has {} classes ({}); {called} of the {} taught views are called {name} by the new GP (the fit on its own views, not a recognition figure)",
            codes.len(),
            args.out.display(),
            taught.classes().len(),
            taught.classes().join(", "),
            codes.len()
        ),
        category: name.clone(),
        views: codes.len(),
        classes: taught.classes().to_vec(),
        taught_views_called_it: called,
        captures: captures.clone(),
    };
    super::write_json(&args.out.join("taught.json"), &summary)?;
    page.finish(serde_json::to_value(&summary)?);
    println!("{}", summary.text);
    Ok(())
}

fn one_hot(n: usize, k: usize) -> Belief {
    let mut p = vec![0.0; n];
    p[k] = 1.0;
    Belief::new(p, None)
}
