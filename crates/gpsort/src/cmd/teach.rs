//! `gpsort teach NAME --live SOURCE --model MODEL --out NEW`: teach a model a new category by
//! showing it one object. The operator page asks for the object alone on the table, then to
//! turn it step by step; each settled frame's object is described with the model's own
//! codebook; the category is added (`gpsort_compose::teach`) and the new model written. The views
//! are kept as object clouds in `NEW/captures/NAME/taught/` — the layout `gpsort learn` reads —
//! so that a full training can use them later.

use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use anyhow::{Context, Result, bail};
use gpsort_cloud::Cloud;
use gpsort_compose::bundle::Bundle;
use gpsort_compose::teach::{Showing, show};
use gpsort_show::ClassPalette;
use gpsort_sort::goal::Goal;
use gpsort_sort::live::{Camera, LiveConfig, LiveTable};
use gpsort_sort::{Belief, Detection, Table};
use serde::Serialize;

use super::input::SceneArgs;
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
    let showing = Showing {
        name: name.clone(),
        views: args.views,
        turn_deg: turn,
    };
    let mut taken = 0usize;
    let shown = show(
        &showing,
        &describer,
        &mut operator,
        || table.observe(),
        stop,
        |frame, view| {
            // Every view is kept as an object cloud, so that a full training can use it later.
            let path = captures.join(format!("view{taken:02}.pcd"));
            gpsort_cloud::io::write(&path, &frame.select(view.pixels.clone()).cloud)?;
            taken += 1;
            let detection = Detection {
                pixels: view.pixels.clone(),
                centroid: view.centroid,
                belief: one_hot(named.len(), named.len() - 1),
                clearance: 0.0,
            };
            let shown = std::slice::from_ref(&detection);
            if let Some(png) = picture(frame, &[], shown, None, &palette, &named) {
                page.show_view(png, ObjectRow::all(shown, &named));
            }
            Ok(())
        },
    )?;
    if let Some(why) = &shown.stopped {
        eprintln!(
            "gpsort teach: the operator stopped ({why}); teaching with {} views",
            shown.codes.len()
        );
    }
    let codes = shown.codes;
    if codes.is_empty() {
        bail!("no view of the {name} was taken: the model is unchanged");
    }
    let taught = gpsort_compose::teach::add_category(bundle, name, &codes)?;
    taught
        .save(&args.out)
        .with_context(|| format!("saving the model to {}", args.out.display()))?;
    let called = gpsort_compose::teach::called_last_class(&taught, &codes)?;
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
