//! `gpsort learn DIR --out MODEL [--with-sim]`: a model directory (the one `classify`, `serve`
//! and `sort` load) from the user's own labelled captures, laid out as
//! `DIR/<category>/<instance>/<view>` (see `gpsort_sort::labelled` and docs/capture.md).
//!
//! Every view is described as the demo describes its simulated views (FPFH on the demo's voxel
//! grid, the demo's encoder, the shape above the table); the codebook is learnt from these
//! views' descriptors (with `--with-sim`, also from the simulated turntable capture of the same
//! categories, which then trains the classifiers too); the GP and the SVM are fitted; τ and the
//! view model of the policies are calibrated by instance-grouped cross-validation, when there
//! are enough instances for it.
//!
//! A category named `other` (or named with `--out-of-class`) holds objects of none of the
//! classes: it never becomes a class, and its views are not used for training (they are what
//! `gpsort eval recognition` checks "unknown" on). Bad entries — empty categories, unreadable
//! or undescribable views — are warned about with the file and the reason, and learning goes on
//! with the rest; fewer than two usable classes is an error.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result, anyhow, bail};
use gpsort_classify::{ClassMap, GpOptions, Mat, SavedModel, SvmOptions};
use gpsort_features::KMeansParams;
use gpsort_sort::bundle::{Bundle, Calibrations};
use gpsort_sort::calibrate::{self, PolicyCalibration};
use gpsort_sort::labelled::{self, LabelledView, OUT_OF_CLASS};
use gpsort_sort::training::{self, DescriptorSpec, ViewDescriptors};

use crate::study::{self, StudyConfig};

/// Arguments of `gpsort learn`.
#[derive(clap::Args)]
pub struct Args {
    /// Labelled views: DIR/<category>/<instance>/<view>.pcd|.ply, or <view>-depth.png +
    /// <view>-intrinsics.json [+ <view>-color.png] [+ <view>-mask.png].
    dir: PathBuf,
    /// The model directory to write.
    #[arg(long)]
    out: PathBuf,
    /// Also train on the simulated turntable capture of the same categories (the demo's).
    #[arg(long)]
    with_sim: bool,
    /// The quick demo's smaller capture with --with-sim, and 12 rather than 30 simulated
    /// distractors for calibrating "unknown".
    #[arg(long)]
    quick: bool,
    /// With --with-sim: mesh directory (default `data/meshes` when present).
    #[arg(long)]
    meshes: Option<PathBuf>,
    /// More category names that hold objects of none of the classes (besides `other`).
    #[arg(long = "out-of-class", value_name = "CATEGORY")]
    out_of_class: Vec<String>,
    /// Seed of every random choice (codebook, classifiers, folds, simulated capture).
    #[arg(long, default_value_t = 2016)]
    seed: u64,
}

/// The real views that could be described, and what happened to the others.
pub(crate) struct RealViews {
    /// Described views, in listing order.
    pub described: Vec<ViewDescriptors>,
    /// Views (and other entries) that could not be used, with why.
    pub problems: Vec<labelled::Problem>,
}

/// Read and describe every view of `views` (a progress bar; failures become problems).
pub(crate) fn describe_real(views: &[&LabelledView], spec: &DescriptorSpec) -> RealViews {
    let bar = super::progress(views.len() as u64, "real views");
    let mut out = RealViews {
        described: Vec::new(),
        problems: Vec::new(),
    };
    for (i, v) in views.iter().enumerate() {
        let described = labelled::load(v).map_err(|e| e.to_string()).and_then(|o| {
            labelled::describe(v, i, &o.cloud, &o.table, spec).map_err(|e| e.to_string())
        });
        match described {
            Ok(d) => out.described.push(d),
            Err(e) => out.problems.push(labelled::Problem {
                path: v.source.path().to_owned(),
                why: format!("{e}; view skipped"),
            }),
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    out
}

/// The classes learnt from `categories` (in-class ones with a described view): the paper's
/// classes first in the paper's order, then the others by name.
fn class_order(categories: impl IntoIterator<Item = String>) -> ClassMap {
    let paper = study::classes().names;
    let mut names: Vec<String> = categories.into_iter().collect();
    names.sort_by_key(|n| {
        (
            paper.iter().position(|p| p == n).unwrap_or(usize::MAX),
            n.clone(),
        )
    });
    names.dedup();
    ClassMap { names }
}

/// Run `gpsort learn`.
pub fn run(args: Args) -> Result<()> {
    let start = Instant::now();
    let cfg = StudyConfig::new(
        args.quick,
        args.seed,
        args.meshes
            .clone()
            .or_else(|| Some(PathBuf::from("data/meshes")).filter(|d| d.is_dir())),
    );
    eprintln!("gpsort learn: seed {}", args.seed);
    let listing = labelled::list(&args.dir)?;
    for p in &listing.problems {
        tracing::warn!("{p}");
    }
    let out_of_class = |c: &str| c == OUT_OF_CLASS || args.out_of_class.iter().any(|o| o == c);
    let (inside, outside): (Vec<&LabelledView>, Vec<&LabelledView>) = listing
        .views
        .iter()
        .partition(|v| !out_of_class(&v.category));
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
    let spec = DescriptorSpec {
        shape: cfg.shape,
        ..DescriptorSpec::default()
    };
    let real = describe_real(&inside, &spec);
    for p in &real.problems {
        tracing::warn!("{p}");
    }
    // A category whose every view failed is named; the others go on.
    let mut seen: BTreeMap<&str, usize> = BTreeMap::new();
    for v in &inside {
        seen.entry(&v.category).or_default();
    }
    for d in &real.described {
        *seen.get_mut(d.category.as_str()).expect("listed") += 1;
    }
    for (c, n) in &seen {
        if *n == 0 {
            tracing::warn!(
                "{}: category {c:?} has no view that could be read and described; it is not a class",
                args.dir.join(c).display()
            );
        }
    }
    let classes = class_order(real.described.iter().map(|d| d.category.clone()));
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
    let bundle = fit(&cfg, &classes, &views, spec)?;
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

/// The demo's simulated turntable views of the categories of `classes` that the simulator
/// has (seen and unseen instances alike: all of them train here).
fn simulated_views(cfg: &StudyConfig, classes: &ClassMap) -> Result<Vec<ViewDescriptors>> {
    let sim_classes = study::classes();
    let missing: Vec<&str> = classes
        .names
        .iter()
        .filter(|c| sim_classes.index(c).is_none())
        .map(String::as_str)
        .collect();
    if !missing.is_empty() {
        tracing::warn!(
            "--with-sim: the simulator has no objects of {}; those classes learn from the real views alone",
            missing.join(", ")
        );
    }
    let mut set = study::object_set(cfg)?;
    let keep = |m: &std::sync::Arc<gpsort_world::ObjectModel>| classes.index(&m.category).is_some();
    set.known.retain(keep);
    set.unknown.retain(keep);
    let sim = study::describe(cfg, &set)?;
    eprintln!(
        "--with-sim: {} simulated views of {} instances",
        sim.train.len() + sim.test.len(),
        set.known.len() + set.unknown.len()
    );
    let mut out = sim.train;
    out.extend(sim.test);
    Ok(out)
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

/// Codebook, GP, SVM and (when the instances allow it) the policy calibration.
fn fit(
    cfg: &StudyConfig,
    classes: &ClassMap,
    views: &[ViewDescriptors],
    spec: DescriptorSpec,
) -> Result<Bundle> {
    let err =
        |what: &'static str| move |e: gpsort_sort::perception::BoxError| anyhow!("{what}: {e}");
    let rows = views
        .iter()
        .map(|v| v.rows.len() / gpsort_features::FPFH_LEN)
        .map(|n| n.min(cfg.sample_per_view))
        .sum::<usize>();
    // A handful of views can hold fewer sampled descriptors than the demo's codebook has words.
    let k = cfg.codebook_k.min(rows);
    if k < cfg.codebook_k {
        tracing::warn!(
            "only {rows} descriptors to learn the codebook from: {k} words instead of {}",
            cfg.codebook_k
        );
    }
    let kmeans = KMeansParams {
        k,
        seed: cfg.seed,
        ..KMeansParams::default()
    };
    let codebook =
        training::learn_codebook(views, cfg.sample_per_view, &kmeans).map_err(err("codebook"))?;
    let x = training::codes(views, &codebook, cfg.encoder, spec.shape).map_err(err("encoding"))?;
    let y = training::labels(views, classes).map_err(err("labels"))?;
    let gp_opts = GpOptions {
        restarts: cfg.gp_restarts,
        seed: cfg.seed,
        ..GpOptions::default()
    };
    let gp = training::fit_gp(&x, &y, classes, &gp_opts).map_err(err("GP"))?;
    let svm_opts = SvmOptions {
        seed: cfg.seed,
        ..SvmOptions::default()
    };
    let svm = training::fit_svm(&x, &y, classes, &svm_opts).map_err(err("SVM"))?;
    let calibration = match calibrate_by_instance(&x, &y, views, classes, &gp, &svm, cfg.seed) {
        Ok(c) => Some(c),
        Err(e) => {
            tracing::warn!(
                "the policies are not calibrated (they will use their default τ): {e:#}"
            );
            None
        }
    };
    let novelty = match novelty(cfg, views, &x, &codebook, &spec) {
        Ok(n) => Some(std::sync::Arc::new(n)),
        Err(e) => {
            tracing::warn!("the model cannot call objects unknown: {e:#}");
            None
        }
    };
    Ok(Bundle {
        descriptors: spec,
        codebook,
        encoder: cfg.encoder,
        gp,
        svm,
        seed: cfg.seed,
        calibration,
        novelty,
        // Not a split of the simulated study: `experiment` and `sort` check nothing.
        split: None,
    })
}

/// "Unknown" for the learnt classes: the novelty threshold from instance-grouped folds of the
/// training views against simulated distractors (never against the user's out-of-class views,
/// which are what `eval recognition` reports on).
fn novelty(
    cfg: &StudyConfig,
    views: &[ViewDescriptors],
    x: &Mat<f64>,
    codebook: &gpsort_features::Codebook,
    spec: &DescriptorSpec,
) -> Result<gpsort_sort::novelty::NoveltyModel> {
    let distractors = study::describe_distractors(cfg, spec)?;
    let xd = training::codes(&distractors, codebook, cfg.encoder, spec.shape)
        .map_err(|e| anyhow!("encoding the distractor views: {e}"))?;
    let model = study::novelty_model(x, views, &xd, &distractors)?;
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
    Ok(model)
}

/// τ and the view model of both classifiers from instance-grouped cross-validation at the
/// final models' hyper-parameters (one fit per fold), as the demo calibrates on turntable
/// views: every held-out view is classified by a model that never saw its instance.
fn calibrate_by_instance(
    x: &Mat<f64>,
    y: &[usize],
    views: &[ViewDescriptors],
    classes: &ClassMap,
    gp: &SavedModel,
    svm: &SavedModel,
    seed: u64,
) -> Result<Calibrations> {
    let mut instances: Vec<&str> = views.iter().map(|v| v.instance.as_str()).collect();
    instances.sort_unstable();
    instances.dedup();
    let folds = study::CALIBRATION_FOLDS.min(instances.len());
    if folds < 2 {
        bail!("cross-validation by instance needs at least two instances");
    }
    let theta = match &gp.model {
        gpsort_classify::Model::Gp(g) => g.kernel().theta.clone(),
        _ => bail!("the GP slot holds another model"),
    };
    let hyper = match &svm.model {
        gpsort_classify::Model::Svm(m) => (m.c, m.gamma),
        _ => bail!("the SVM slot holds another model"),
    };
    let c = classes.names.len();
    let err =
        |what: &'static str| move |e: gpsort_sort::perception::BoxError| anyhow!("{what}: {e}");
    let gp_cv = calibrate::cross_validate(x.as_ref(), y, views, folds, |x, y| {
        let opts = GpOptions {
            theta: Some(theta.clone()),
            seed,
            ..GpOptions::default()
        };
        training::fit_gp(&x.to_owned(), y, classes, &opts)
    })
    .map_err(err("GP cross-validation"))?;
    let svm_cv = calibrate::cross_validate(x.as_ref(), y, views, folds, |x, y| {
        let opts = SvmOptions {
            hyper: Some(hyper),
            seed,
            ..SvmOptions::default()
        };
        training::fit_svm(&x.to_owned(), y, classes, &opts)
    })
    .map_err(err("SVM cross-validation"))?;
    let settle = |cv: &calibrate::CrossValidation| -> PolicyCalibration {
        let mut cal = calibrate::calibrate(&cv.heldout, c, study::TAU_TARGET);
        cal.placed_tau = Some(cal.tau);
        cal.source = format!(
            "{} held-out views of {} instances ({folds}-fold cross-validation by instance)",
            cv.heldout.views.len(),
            instances.len()
        );
        cal
    };
    Ok(Calibrations {
        gp: settle(&gp_cv),
        svm: settle(&svm_cv),
    })
}
