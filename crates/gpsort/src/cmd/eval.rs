//! `gpsort eval`: score results against ground truth.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::bail;
use gpsort_classify::SavedModel;
use gpsort_cloud::Cloud;
use gpsort_compose::bundle::Bundle;
use gpsort_compose::labelled::OUT_OF_CLASS;
use gpsort_compose::novelty_trade::{self, NoveltyTrade, ScoredView};
use gpsort_compose::pieces::{self, ObjectCall, Pieces, Recognition, TrueCategories};
use gpsort_compose::pipeline::Pipeline;
use gpsort_compose::real::{Recognised, recognise};
use gpsort_compose::scorecard::{Scorecard, ViewOutcome};
use gpsort_report::percent;
use gpsort_segment::Segmentation;
use gpsort_segment::eval::{MeanScore, mosd_truth};
use gpsort_segment::scenes::{self, Methods};
use serde::Serialize;

use super::ClassifierArg;
use super::segment::SegmentParams;

/// Arguments of `gpsort eval`.
#[derive(clap::Args)]
pub struct Args {
    #[command(subcommand)]
    what: What,
}

#[derive(clap::Subcommand)]
enum What {
    /// Score table-top segmentation on labelled scenes (mOSD convention).
    ///
    /// Every `*.pcd` in DIR must carry per-point ground truth in its `label` field: 0 = ignore,
    /// 1–9 = table, ≥ 20 = object `label / 10` (the modified Object Segmentation Database). gpsort
    /// segments each scene (unless --no-run); each `--pred NAME=DIR2` also scores the label
    /// clouds of the same file names in DIR2 (fields `label`, 1 = table, ≥ 2 = objects), e.g.
    /// PCL's pipeline from bench/segment.
    ///
    /// Measures (Xie et al., UOIS, on OSD): predicted and true objects are matched one-to-one by
    /// the Hungarian method on the F-measure of their point sets; overlap precision P = matched
    /// intersection / all predicted object points, recall R = matched intersection / all true
    /// object points, F = 2PR/(P+R); F≥.75 = fraction of true objects whose match has F ≥ 0.75;
    /// tIoU = table intersection over union. Ignored points count nowhere. Rows: the mOSD learn
    /// subsets by scene number (boxes 0–16, stacked 17–24, occluded 25–32, cylindrical 33–44) and
    /// the mean over all scenes; each entry is the mean of the per-scene scores.
    Segmentation(SegArgs),
    /// Score recognition on labelled real views (the layout `gpsort learn` reads).
    ///
    /// DIR/<category>/<instance>/<view>: segmented object clouds (.pcd, .ply) or scenes
    /// (<view>-depth.png + <view>-intrinsics.json [+ -color.png] [+ -mask.png]). A category that
    /// is not a class of the model (`other`, or any other name) is out-of-class: its objects
    /// should be called "unknown". Each view is described and classified as `gpsort classify`
    /// does. Rates are means over instances of each instance's rate over its views (an
    /// instance counts once however many views it has), with 95% percentile intervals by
    /// cluster bootstrap over instances (seeded; the seed is printed).
    Recognition(RecArgs),
}

#[derive(clap::Args)]
struct RecArgs {
    /// Directory of labelled views.
    dir: PathBuf,
    /// A model directory (`gpsort demo` or `gpsort learn`).
    #[arg(long)]
    model: PathBuf,
    /// Which classifier of the model to use.
    #[arg(long, value_enum, default_value_t = ClassifierArg::Gp)]
    classifier: ClassifierArg,
    #[command(flatten)]
    unknown: super::UnknownArg,
    /// Print the scores, every view and the skipped files as JSON.
    #[arg(long)]
    json: bool,
    /// Seed of the bootstrap.
    #[arg(long, default_value_t = 2016)]
    seed: u64,
    /// Bootstrap resamples.
    #[arg(long, default_value_t = gpsort_sort::stats::DEFAULT_RESAMPLES)]
    resamples: usize,
    /// The up direction of the object clouds, in their own frame (0,0,1 for a z-up robot
    /// frame), where no frame.json in their directories says it; default: estimated per cloud.
    #[arg(long, value_name = "X,Y,Z", value_parser = super::input::parse_up, allow_hyphen_values = true)]
    up: Option<[f32; 3]>,
}

#[derive(clap::Args)]
struct SegArgs {
    /// Directory of labelled scenes (`*.pcd`).
    dir: PathBuf,
    /// Also score precomputed label clouds: NAME=DIR (repeatable).
    #[arg(long, value_parser = parse_named)]
    pred: Vec<(String, PathBuf)>,
    /// Do not run gpsort; score only the --pred directories.
    #[arg(long)]
    no_run: bool,
    /// Write gpsort's label clouds into this directory (same file names).
    #[arg(long)]
    save: Option<PathBuf>,
    /// Print per-scene and summary scores as JSON instead of the table.
    #[arg(long)]
    json: bool,
    /// Also classify each scene's segments with this model (`gpsort demo` or `gpsort learn`)
    /// and count, by the truth of their points, the whole objects, the pieces of objects and
    /// the background segments given a class, called unknown or left undescribed (fragments).
    #[arg(long, conflicts_with = "no_run")]
    model: Option<PathBuf>,
    /// With --model: which of its classifiers.
    #[arg(long, value_enum, default_value_t = ClassifierArg::Gp, requires = "model")]
    classifier: ClassifierArg,
    #[command(flatten)]
    unknown: super::UnknownArg,
    /// With --model: the category of each true object (TSV, header `scene object category`,
    /// e.g. data/mosd/categories.tsv): judge each object's whole detection against it — an
    /// object of a class should be called that class, any other category "unknown".
    #[arg(long, value_name = "FILE.tsv", requires = "model")]
    categories: Option<PathBuf>,
    #[command(flatten)]
    params: SegmentParams,
}

/// One scene's segments, classified and counted by kind.
#[derive(Serialize)]
struct ScenePieces {
    scene: String,
    #[serde(flatten)]
    counts: Pieces,
    /// With categories: each labelled object's call.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    objects: Vec<ObjectCall>,
}

/// What `--model` adds to `eval segmentation`.
#[derive(Serialize)]
struct Classified {
    model: PathBuf,
    classifier: String,
    /// `--unknown-above`: the factor on the model's novelty threshold.
    unknown_above: f64,
    scenes: Vec<ScenePieces>,
    total: Pieces,
    /// Pieces and background segments given a class, per scene.
    with_a_class_per_scene: f64,
    /// With categories: the labelled objects' calls, summed over the scenes.
    #[serde(skip_serializing_if = "Option::is_none")]
    recognition: Option<Recognition>,
    /// With categories and a novelty figure: how far it separates the described out-of-class
    /// objects from the in-class ones, and what moving its threshold would trade (each object
    /// of each scene one sample).
    #[serde(skip_serializing_if = "Option::is_none")]
    novelty_trade: Option<NoveltyTrade>,
}

/// Classifies each scene's segments with a model and counts its detections by kind
/// ([`gpsort_compose::pieces`]), and with categories judges its labelled objects; fed the
/// cloud and segmentation `eval segmentation` scored, so each scene is read and segmented once.
struct SceneClassifier<'a> {
    model: &'a Path,
    which: ClassifierArg,
    unknown_above: f64,
    classes: Vec<String>,
    perception: Pipeline<SavedModel>,
    /// With categories: the labelled objects' judge.
    judge: Option<Judge<'a>>,
    scenes: Vec<ScenePieces>,
    total: Pieces,
}

/// A categories file and the calls it has judged so far.
struct Judge<'a> {
    file: &'a Path,
    categories: TrueCategories,
    total: Recognition,
}

impl<'a> SceneClassifier<'a> {
    fn new(
        model: &'a Path,
        which: ClassifierArg,
        unknown: super::UnknownArg,
        params: &gpsort_segment::Params,
        categories: Option<&'a Path>,
    ) -> anyhow::Result<Self> {
        let bundle = unknown.apply(Bundle::load(model)?)?;
        let judge = categories
            .map(|file| {
                TrueCategories::read(file).map(|categories| Judge {
                    file,
                    categories,
                    total: Recognition::default(),
                })
            })
            .transpose()?;
        if let Some(Judge {
            file, categories, ..
        }) = &judge
        {
            // A misspelt class ("mugs") would silently count as an object of no class.
            let other: Vec<&str> = categories
                .categories()
                .into_iter()
                .filter(|c| *c != OUT_OF_CLASS && !bundle.classes().iter().any(|k| k == c))
                .collect();
            if !other.is_empty() {
                tracing::warn!(
                    "{}: {} not a class of the model ({}): those objects count as out-of-class",
                    file.display(),
                    other.join(", "),
                    bundle.classes().join(", ")
                );
            }
        }
        Ok(SceneClassifier {
            model,
            which,
            unknown_above: unknown.unknown_above,
            classes: bundle.classes().to_vec(),
            judge,
            perception: Pipeline::new(
                params.clone(),
                bundle.describer(),
                bundle.into_classifier(which.into()),
                gpsort_compose::study::MIN_OBJECT_POINTS,
            ),
            scenes: Vec::new(),
            total: Pieces::default(),
        })
    }

    /// Classify the segments of one scene (none if it could not be segmented) and count them.
    fn add(&mut self, path: &Path, cloud: &Cloud, seg: Option<&Segmentation>) {
        // The scene was read with its ground truth, so it has labels.
        let Some(truth) = cloud.labels() else { return };
        let dets = match seg.map(|seg| self.perception.classify_segmented(cloud, seg)) {
            Some(Ok((dets, _))) => dets,
            Some(Err(e)) => {
                tracing::warn!("{}: {e}", path.display());
                Vec::new()
            }
            None => Vec::new(),
        };
        let counts = pieces::count(truth, mosd_truth, &dets);
        self.total.merge(&counts);
        let scene = path
            .file_name()
            .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
        let mut objects = Vec::new();
        if let Some(judge) = self.judge.as_mut() {
            let labelled = scene_categories(judge.file, &judge.categories, &scene, truth);
            let (r, calls) = pieces::recognise(truth, mosd_truth, &dets, &labelled, &self.classes);
            judge.total.merge(&r);
            objects = calls;
        }
        self.scenes.push(ScenePieces {
            scene,
            counts,
            objects,
        });
    }

    /// The counts and calls so far; `seed` seeds the novelty trade's bootstrap.
    fn finish(self, seed: u64) -> Classified {
        let novelty_trade = self.judge.as_ref().and_then(|_| {
            let scored: Vec<ScoredView> = self
                .scenes
                .iter()
                .flat_map(|s| s.objects.iter().map(move |o| (s, o)))
                .filter_map(|(s, o)| {
                    Some(ScoredView {
                        instance: format!("{} object {}", s.scene, o.object),
                        in_class: self.classes.contains(&o.category),
                        novelty: o.novelty?,
                        top_right: o.most_like.as_ref() == Some(&o.category),
                    })
                })
                .collect();
            novelty_trade::trade(
                &scored,
                gpsort_sort::stats::DEFAULT_RESAMPLES,
                gpsort_compose::real::LEVEL,
                seed,
            )
        });
        Classified {
            model: self.model.to_owned(),
            classifier: self.which.to_string(),
            unknown_above: self.unknown_above,
            scenes: self.scenes,
            with_a_class_per_scene: self.total.with_a_class_per_scene(),
            total: self.total,
            recognition: self.judge.map(|j| j.total),
            novelty_trade,
        }
    }
}

/// The categories `file` gives the true objects of `scene`; warns of a scene it does not list,
/// of ids the scene has no object of (left out) and of objects it gives no category.
fn scene_categories(
    file: &Path,
    cats: &TrueCategories,
    scene: &str,
    truth: &[u32],
) -> BTreeMap<u32, String> {
    let Some(labels) = cats.labels_of(scene, truth, mosd_truth) else {
        tracing::warn!(
            "{}: no categories for {scene}; its objects are not judged",
            file.display()
        );
        return BTreeMap::new();
    };
    for g in &labels.absent {
        tracing::warn!(
            "{}: {scene} has no object {g}; its category is ignored",
            file.display()
        );
    }
    if labels.unlabelled > 0 {
        tracing::warn!(
            "{}: {} objects of {scene} have no category and are not judged",
            file.display(),
            labels.unlabelled
        );
    }
    labels.categories
}

fn print_pieces(c: &Classified) {
    let cell = |n: &pieces::Called| format!("{}/{}/{}", n.class, n.unknown, n.fragment);
    println!(
        "\nsegments classified by the {} of {} (class/unknown/fragment):",
        c.classifier,
        c.model.display()
    );
    println!(
        "{:<24} {:>5} {:>14} {:>14} {:>14}",
        "scene", "true", "whole", "pieces", "background"
    );
    for s in c
        .scenes
        .iter()
        .map(|s| (s.scene.as_str(), &s.counts))
        .chain([("all", &c.total)])
    {
        println!(
            "{:<24} {:>5} {:>14} {:>14} {:>14}",
            s.0,
            s.1.true_objects,
            cell(&s.1.whole),
            cell(&s.1.pieces),
            cell(&s.1.background)
        );
    }
    println!(
        "pieces of objects and background segments given a class: {:.2} per scene",
        c.with_a_class_per_scene
    );
    if let Some(r) = &c.recognition {
        print_recognition_in_scenes(c, r);
    }
    if let Some(t) = &c.novelty_trade {
        println!("\nthe described labelled objects, each one sample:");
        for line in novelty_trade::lines(t) {
            println!("  {line}");
        }
    }
}

/// The labelled objects' calls: the totals, then every object not called right.
fn print_recognition_in_scenes(c: &Classified, r: &Recognition) {
    let share = |n: usize, of: usize| format!("{:.1}%", 100.0 * n as f64 / of.max(1) as f64);
    let (i, o) = (&r.in_class, &r.out_of_class);
    println!(
        "\nlabelled objects, judged by their whole detection (the same object may recur in several scenes):"
    );
    println!(
        "  in-class      {:>4}: right {} ({}), unknown {} ({}), another class {}, merged, lost or a fragment {}",
        i.objects,
        i.right,
        share(i.right, i.objects),
        i.unknown,
        share(i.unknown, i.objects),
        i.wrong,
        i.missed
    );
    println!(
        "  out-of-class  {:>4}: unknown {} ({}), given a class {}, merged, lost or a fragment {}",
        o.objects,
        o.unknown,
        share(o.unknown, o.objects),
        o.wrong,
        o.missed
    );
    let wrong: Vec<String> = c
        .scenes
        .iter()
        .flat_map(|s| s.objects.iter().map(move |o| (s, o)))
        .filter(|(_, o)| !o.right)
        .map(|(s, o)| {
            let n = o
                .novelty
                .map_or(String::new(), |n| format!(", novelty {n:.2}"));
            format!(
                "  {} object {} ({}): {}{n}",
                s.scene,
                o.object,
                o.category,
                o.in_words()
            )
        })
        .collect();
    if !wrong.is_empty() {
        println!("not called right:");
        for w in wrong {
            println!("{w}");
        }
    }
}

fn parse_named(s: &str) -> Result<(String, PathBuf), String> {
    let (name, dir) = s
        .split_once('=')
        .ok_or_else(|| format!("expected NAME=DIR, got `{s}`"))?;
    Ok((name.to_string(), PathBuf::from(dir)))
}

/// Run `gpsort eval`.
pub fn run(args: Args) -> anyhow::Result<()> {
    match args.what {
        What::Segmentation(a) => segmentation(a),
        What::Recognition(a) => recognition(a),
    }
}

fn segmentation(a: SegArgs) -> anyhow::Result<()> {
    let scenes = scenes::list(&a.dir)?;
    if a.no_run && a.pred.is_empty() {
        bail!("--no-run needs at least one --pred NAME=DIR");
    }
    let params = a.params.to_params();
    let methods = Methods {
        gpsort: (!a.no_run).then_some(&params),
        save: a.save.as_deref(),
        predictions: &a.pred,
    };
    if !a.no_run {
        eprintln!(
            "gpsort eval: seed {} (segmentation{})",
            params.ransac.seed,
            if a.categories.is_some() {
                "; the novelty AUROC's bootstrap"
            } else {
                ""
            }
        );
    }
    let mut classifier = match &a.model {
        Some(m) => Some(SceneClassifier::new(
            m,
            a.classifier,
            a.unknown,
            &params,
            a.categories.as_deref(),
        )?),
        None => {
            a.unknown.unused("without --model");
            None
        }
    };
    let bar = super::progress(scenes.len() as u64, "scenes");
    let scored = scenes::score_scenes(&scenes, &methods, |path, cloud, seg| {
        if let Some(c) = classifier.as_mut() {
            c.add(path, cloud, seg);
        }
        bar.inc(1);
    })?;
    bar.finish_and_clear();
    let names = methods.names();
    let summary = scored.summary(&names);
    let classified = classifier.map(|c| c.finish(params.ransac.seed));
    if a.json {
        #[derive(Serialize)]
        struct Out<'a> {
            seed: u64,
            scenes: &'a [scenes::Row],
            summary: &'a BTreeMap<String, Vec<(String, MeanScore)>>,
            gpsort_ms_per_scene: Option<f64>,
            #[serde(skip_serializing_if = "Option::is_none")]
            classified: Option<&'a Classified>,
        }
        println!(
            "{}",
            serde_json::to_string_pretty(&Out {
                seed: params.ransac.seed,
                scenes: &scored.rows,
                summary: &summary,
                gpsort_ms_per_scene: scored.mean_ms(),
                classified: classified.as_ref(),
            })?
        );
        return Ok(());
    }
    print_table(&names, &summary);
    if let Some(ms) = scored.mean_ms() {
        println!("gpsort: {ms:.1} ms per scene (mean, including nothing but segmentation)");
    }
    if let Some(c) = &classified {
        print_pieces(c);
    }
    Ok(())
}

fn print_table(methods: &[String], summary: &BTreeMap<String, Vec<(String, MeanScore)>>) {
    let mut head = format!("{:<12} {:>6}", "subset", "scenes");
    for m in methods {
        head += &format!(" | {:^34}", m);
    }
    println!("{head}");
    let mut sub = format!("{:<12} {:>6}", "", "");
    for _ in methods {
        sub += &format!(
            " | {:>6} {:>6} {:>6} {:>6} {:>6}",
            "F", "P", "R", "F≥.75", "tIoU"
        );
    }
    println!("{sub}");
    let first = &summary[&methods[0]];
    for (k, (name, s)) in first.iter().enumerate() {
        let mut line = format!("{:<12} {:>6}", name, s.scenes);
        for m in methods {
            let (_, s) = &summary[m][k];
            line += &format!(
                " | {:>6.1} {:>6.1} {:>6.1} {:>6.1} {:>6.1}",
                100.0 * s.f_measure,
                100.0 * s.precision,
                100.0 * s.recall,
                100.0 * s.detected_075,
                100.0 * s.table_iou
            );
        }
        println!("{line}");
    }
}

fn recognition(a: RecArgs) -> anyhow::Result<()> {
    let bundle = a.unknown.apply(Bundle::load(&a.model)?)?;
    let classifier = bundle.classifier(a.classifier.into());
    eprintln!(
        "gpsort eval recognition: bootstrap seed {}, {} resamples",
        a.seed, a.resamples
    );
    let r = recognise(
        &a.dir,
        a.up,
        &bundle,
        classifier,
        a.resamples,
        a.seed,
        &crate::cmd::Bars,
    )?;
    for p in &r.problems {
        tracing::warn!("{p}");
    }
    if a.json {
        #[derive(Serialize)]
        struct Out<'a> {
            model: &'a Path,
            classifier: String,
            unknown_above: f64,
            #[serde(flatten)]
            card: &'a Scorecard,
            views: &'a [ViewOutcome],
            skipped: Vec<String>,
        }
        println!(
            "{}",
            serde_json::to_string_pretty(&Out {
                model: &a.model,
                classifier: a.classifier.to_string(),
                unknown_above: a.unknown.unknown_above,
                card: &r.card,
                views: &r.views,
                skipped: r.problems.iter().map(|p| p.to_string()).collect(),
            })?
        );
        return Ok(());
    }
    print_recognition(&r);
    Ok(())
}

fn print_recognition(r: &Recognised) {
    let c = &r.card;
    println!(
        "{:<16} {:>9} {:>6} | {:^24} | {:^24} | {:^24}",
        "class", "instances", "views", "accuracy", "top class (no novelty)", "called unknown"
    );
    for s in c.per_class.iter().chain(std::iter::once(&c.in_class)) {
        println!(
            "{:<16} {:>9} {:>6} | {:>24} | {:>24} | {:>24}",
            s.class,
            s.instances,
            s.views,
            percent(&s.accuracy),
            percent(&s.top_class_accuracy),
            percent(&s.unknown_rate)
        );
    }
    if let Some(o) = &c.out_of_class {
        println!(
            "{:<16} {:>9} {:>6} | {:>24} | {:>24} | {:>24}",
            "out-of-class",
            o.instances,
            o.views,
            "",
            "",
            percent(&o.called_unknown)
        );
    }
    println!();
    println!(
        "{:<28} {:<18} {:>5}  called",
        "instance", "category", "views"
    );
    for i in &c.instances {
        let called: Vec<String> = i.called.iter().map(|(n, k)| format!("{n} ×{k}")).collect();
        println!(
            "{:<28} {:<18} {:>5}  {}",
            i.instance,
            if i.in_class {
                i.category.clone()
            } else {
                format!("{} (out)", i.category)
            },
            i.views,
            called.join(", ")
        );
    }
    if let Some(t) = &c.novelty_trade {
        println!();
        for line in novelty_trade::lines(t) {
            println!("{line}");
        }
    }
    println!(
        "\nintervals: 95% percentile cluster bootstrap over instances, {} resamples, seed {}; {} files or views skipped",
        c.resamples,
        c.seed,
        r.problems.len()
    );
}
