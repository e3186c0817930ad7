//! `gpsort learn DIR --out MODEL [--with-sim]`: a model directory (the one `classify`, `serve`
//! and `sort` load) from the user's own labelled captures, laid out as
//! `DIR/<category>/<instance>/<view>` (see `gpsort_compose::labelled` and docs/capture.md).
//!
//! Every view is described as the demo describes its simulated views (FPFH on the demo's voxel
//! grid, the demo's encoder, the shape above the table); the codebook is learnt from these
//! views' descriptors (with `--with-sim`, also from the simulated training capture of the same
//! categories, which then trains the classifiers too); the GP and the SVM are fitted; τ and the
//! view model of the policies are calibrated by instance-grouped cross-validation, when there
//! are enough instances for it.
//!
//! A category named `other` (or named with `--out-of-class`) holds objects of none of the
//! classes: it never becomes a class, and its views are not used for training (they are what
//! `gpsort eval recognition` checks "unknown" on). Bad entries — empty categories, unreadable
//! or undescribable views — are warned about with the file and the reason, and learning goes on
//! with the rest; fewer than two usable classes is an error.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use gpsort_classify::ClassMap;
use gpsort_compose::bundle::Bundle;
use gpsort_compose::labelled::{self, OUT_OF_CLASS};
use gpsort_compose::learn;
use gpsort_compose::study::StudyConfig;
use gpsort_compose::training::ViewDescriptors;

use crate::cmd::Bars;

/// Arguments of `gpsort learn`.
#[derive(clap::Args)]
pub struct Args {
    /// Labelled views: DIR/<category>/<instance>/<view>.pcd|.ply, or <view>-depth.png +
    /// <view>-intrinsics.json [+ <view>-color.png] [+ <view>-mask.png].
    dir: PathBuf,
    /// The model directory to write.
    #[arg(long)]
    out: PathBuf,
    /// Also train on the simulated training capture of the same categories (the demo's:
    /// upright turntable, resting poses and the objects of simulated heaps).
    #[arg(long)]
    with_sim: bool,
    /// The quick demo's smaller capture with --with-sim, and 12 rather than 30 simulated
    /// distractors for calibrating "unknown".
    #[arg(long)]
    quick: bool,
    /// With --with-sim: mesh directory (default: `./data/meshes`, else the source tree's).
    #[arg(long)]
    meshes: Option<PathBuf>,
    /// More category names that hold objects of none of the classes (besides `other`).
    #[arg(long = "out-of-class", value_name = "CATEGORY")]
    out_of_class: Vec<String>,
    /// The up direction of the object clouds, in their own frame (0,0,1 for a z-up robot
    /// frame), where no frame.json in their directories says it; default: estimated per cloud.
    #[arg(long, value_name = "X,Y,Z", value_parser = crate::cmd::input::parse_up, allow_hyphen_values = true)]
    up: Option<[f32; 3]>,
    /// Seed of every random choice (codebook, classifiers, folds, simulated capture).
    #[arg(long, default_value_t = 2016)]
    seed: u64,
}

/// Run `gpsort learn`.
pub fn run(args: Args) -> Result<()> {
    let start = Instant::now();
    let cfg = StudyConfig::new(
        args.quick,
        args.seed,
        crate::cmd::data::meshes(args.meshes.as_deref()),
    );
    eprintln!("gpsort learn: seed {}", args.seed);
    let listing = labelled::list(&args.dir)?.with_default_up(args.up);
    for p in &listing.problems {
        tracing::warn!("{p}");
    }
    let (inside, outside) = learn::split_out_of_class(&listing.views, &args.out_of_class);
    if !outside.is_empty() {
        let mut cats: Vec<&str> = outside.iter().map(|v| v.category.as_str()).collect();
        cats.dedup();
        eprintln!(
            "{} views of out-of-class categories ({}) are not trained on (they test \"unknown\" \
             in `gpsort eval recognition`)",
            outside.len(),
            cats.join(", ")
        );
    }
    let spec = cfg.descriptors();
    let real = learn::describe_real(&inside, &spec, &Bars);
    for p in &real.problems {
        tracing::warn!("{p}");
    }
    // A category whose every view failed is named; the others go on.
    for c in learn::undescribed_categories(&inside, &real.described) {
        tracing::warn!(
            "{}: category {c:?} has no view that could be read and described; it is not a class",
            args.dir.join(&c).display()
        );
    }
    let classes = learn::class_order(real.described.iter().map(|d| d.category.clone()));
    if classes.names.len() < 2 {
        bail!(
            "{}: a classifier needs at least two classes with usable views; found {} ({}){}",
            args.dir.display(),
            classes.names.len(),
            if classes.names.is_empty() {
                "none".to_string()
            } else {
                classes.names.join(", ")
            },
            if outside.is_empty() {
                String::new()
            } else {
                format!("; `{OUT_OF_CLASS}` and --out-of-class categories are never classes")
            }
        );
    }
    let mut views = real.described;
    let real_count = views.len();
    if args.with_sim {
        views.extend(simulated_views(&cfg, &classes)?);
    }
    print_summary(&classes, &views, real_count);
    let bundle = learn::fit(&cfg, &classes, &views, spec, &Bars)?;
    print_novelty(&bundle);
    bundle
        .save(&args.out)
        .with_context(|| format!("saving the model to {}", args.out.display()))?;
    eprintln!(
        "wrote {} ({} classes: {}) in {:.1?}",
        args.out.display(),
        classes.names.len(),
        classes.names.join(", "),
        start.elapsed()
    );
    Ok(())
}

/// The demo's simulated training views of the categories of `classes` that the simulator
/// has, said on stderr.
fn simulated_views(cfg: &StudyConfig, classes: &ClassMap) -> Result<Vec<ViewDescriptors>> {
    let sim = learn::simulated_views(cfg, classes, &Bars)?;
    if !sim.missing.is_empty() {
        tracing::warn!(
            "--with-sim: the simulator has no objects of {}; those classes learn from the real views alone",
            sim.missing.join(", ")
        );
    }
    eprintln!(
        "--with-sim: {} simulated views of {} instances",
        sim.views.len(),
        sim.instances
    );
    Ok(sim.views)
}

fn print_summary(classes: &ClassMap, views: &[ViewDescriptors], real: usize) {
    eprintln!("training on {} views ({real} real):", views.len());
    for c in &classes.names {
        let of = |vs: &[ViewDescriptors]| -> (usize, usize) {
            let mut inst: Vec<&str> = vs
                .iter()
                .filter(|v| &v.category == c)
                .map(|v| v.instance.as_str())
                .collect();
            let n = inst.len();
            inst.sort_unstable();
            inst.dedup();
            (inst.len(), n)
        };
        let ((ri, rv), (si, sv)) = (of(&views[..real]), of(&views[real..]));
        eprintln!(
            "  {c:<14} real: {ri:>3} instances, {rv:>4} views   simulated: {si:>3} instances, {sv:>5} views"
        );
    }
}

/// What the model's "unknown" was calibrated on, said on stderr.
fn print_novelty(bundle: &Bundle) {
    let Some(model) = &bundle.novelty else { return };
    let c = &model.calibration;
    eprintln!(
        "unknown: {:?} score, threshold {:.3}; on held-out folds {}/{} simulated distractor views \
         unknown, {}/{} training views",
        model.method,
        model.threshold,
        c.distractors_unknown,
        c.distractors,
        c.in_class_unknown,
        c.in_class
    );
}
