//! The demo: the paper reproduced from one call, as a report people can read.
//!
//! Builds the training set from procedural objects and the given meshes (20° views), trains
//! the codebook, the GP and the SVM, evaluates them on unseen instances, runs the sorting
//! experiment, and writes `DIR/report.html`, `DIR/report.md` and the model `DIR/model`.

use std::path::PathBuf;
use std::time::Instant;

use gpsort_compose::progress::Progress;
use gpsort_compose::recognition::{Evaluation, InstanceScore, per_instance};
use gpsort_show::plots::{
    BarSeries, CellShading, ConfusionMatrix, GroupedBars, LinePlot, LinePoint, LineSeries,
    ReliabilitySeries, StripPoint, XScale, confidence_strip, confusion_matrix, grouped_bars,
    line_plot, reliability_bins, reliability_diagram,
};
use gpsort_show::report::{Comparison, Report, Table};
use gpsort_show::{ClassPalette, OrganizedStyle, View, semantic_picture};
use gpsort_sort::experiment::{PolicyRuns, Summary, compare, summarise};
use gpsort_world::Hand;

use gpsort_compose::study::{self, CONDITIONS, StudyConfig};

use crate::pictures::object_views;
use crate::{ReportError, Result, ablation, pct, points, real};

/// What a demo run does and where its output goes.
#[derive(Clone, Debug)]
pub struct DemoConfig {
    /// Where the report and the model go.
    pub out: PathBuf,
    /// A first look: fewer objects, one camera elevation, few scenes.
    pub quick: bool,
    /// Seed of every random choice (printed and written in the report).
    pub seed: u64,
    /// Object meshes laid out as `<category>/<file>`; `None` builds procedural objects only.
    pub meshes: Option<PathBuf>,
    /// Real captures of the "Real data" section, laid out as the repository's `data/real`;
    /// `None` leaves the section saying there were none.
    pub real: Option<PathBuf>,
    /// Real table tops with per-point object labels and a `categories.tsv`, laid out as the
    /// repository's `data/mosd`; `None` leaves them out of the "Real data" section.
    pub clutter: Option<PathBuf>,
    /// Scenes per condition in the sorting experiment (default 2 when quick, 12 otherwise).
    pub scenes: Option<usize>,
    /// Stop after training and saving the model (no experiments, no report).
    pub model_only: bool,
    /// The command that started the run, recorded in the report.
    pub command_line: String,
}

/// What a demo run wrote.
#[derive(Clone, Debug)]
pub struct Outcome {
    /// The model directory.
    pub model: PathBuf,
    /// The report, as HTML and as Markdown (`None` with [`DemoConfig::model_only`]).
    pub report: Option<(PathBuf, PathBuf)>,
}

/// A line for the user, through `progress`.
macro_rules! say {
    ($progress:expr, $($fmt:tt)*) => {
        $progress.say(&format!($($fmt)*))
    };
}

/// Training views the ablation variants may use before they are thinned (see
/// [`gpsort_compose::ablation::training_subset`]).
const ABLATION_VIEWS: usize = 700;

/// Thresholds of the τ sweep.
const TAU_SWEEP: [f64; 5] = [0.4, 0.55, 0.7, 0.85, 0.95];

/// Conditions the demo also sorts with the realistic hand.
const REALISTIC_CONDITIONS: [&str; 1] = ["cluttered"];
/// Policies the demo runs with the realistic hand: the paper's two and the best.
const REALISTIC_POLICIES: [&str; 3] = ["random", "gp-ipm", "isolate"];

const PAPER_SVM: f64 = 0.75;
const PAPER_GP: f64 = 0.79;

/// Run the demo as `config` says, reporting to `progress`.
pub fn run(config: &DemoConfig, progress: &dyn Progress) -> Result<Outcome> {
    let start = Instant::now();
    let args = config;
    let (meshes, real) = (&config.meshes, &config.real);
    let cfg = StudyConfig::new(args.quick, args.seed, meshes.clone());
    say!(
        progress,
        "gpsort demo: seed {}, {} mode, meshes {}, real data {}",
        cfg.seed,
        if args.quick { "quick" } else { "full" },
        meshes
            .as_deref()
            .map_or("none (procedural only)".into(), |p| p.display().to_string()),
        real.as_deref()
            .map_or("none".into(), |p| p.display().to_string())
    );
    std::fs::create_dir_all(&args.out)
        .map_err(|e| ReportError::step(format!("creating {}", args.out.display()), e))?;

    let set = study::object_set(&cfg)?;
    say!(
        progress,
        "objects: {} known and {} unseen instances ({} mesh files skipped)",
        set.known.len(),
        set.unknown.len(),
        set.skipped.len()
    );
    let views = study::describe(&cfg, &set, progress)?;
    say!(
        progress,
        "views: {} training, {} test ({} too thin to describe), described in {:.1?}",
        training_views(&views, cfg.heap_scenes),
        views.test.len(),
        views.skipped,
        views.took
    );
    let trained = study::train(&cfg, &set, &views, cfg.encoder, cfg.codebook_k, progress)?;
    say!(
        progress,
        "recognition on unseen instances: GP {}, SVM {}",
        trained.gp.accuracy,
        trained.svm.accuracy
    );
    if let Some(n) = &trained.bundle.novelty {
        let c = &n.calibration;
        say!(
            progress,
            "novelty (simulated, held-out folds): threshold {:.3}; {}/{} distractor views and {}/{} in-class views unknown; \
             AUROC kNN distance {:.3}, kNN distance ratio {:.3}, GP variance {:.3}, GP 1 − max p {:.3}; using {:?} over {} neighbours{}",
            n.threshold,
            c.distractors_unknown,
            c.distractors,
            c.in_class_unknown,
            c.in_class,
            trained.novelty_methods.distance,
            trained.novelty_methods.ratio,
            trained.novelty_methods.gp_variance,
            trained.novelty_methods.gp_confidence,
            trained.novelty_methods.chosen,
            n.k,
            shape_weight_words(n.shape)
        );
    }
    if let Some(sc) = &trained.novelty_methods.scenes {
        say!(
            progress,
            "novelty among other objects (simulated, cluttered scenes, held out): {}",
            sc.summary()
        );
    }
    let model_dir = study::save_bundle(&trained.bundle, &args.out)?;
    if args.model_only {
        say!(
            progress,
            "wrote the model to {} in {:.1?}",
            model_dir.display(),
            start.elapsed()
        );
        return Ok(Outcome {
            model: model_dir,
            report: None,
        });
    }

    let scenes = args.scenes.unwrap_or(if args.quick { 2 } else { 12 });
    let seeds = study::scene_seeds(cfg.seed, scenes);
    let describer = trained.bundle.describer();
    let (gp, svm) = (&trained.bundle.gp, &trained.bundle.svm);
    let classes = study::classes().names;
    // τ and the view model on each classifier's own confidence scale, from held-out training
    // views (study::calibrate_policies).
    let cal = trained.bundle.calibration.as_ref().ok_or_else(|| {
        ReportError::step(
            "the sorting experiments",
            "the trained model is not calibrated",
        )
    })?;
    say!(
        progress,
        "policy calibration from held-out training views: GP τ = {:.3}, SVM τ = {:.3} \
         (views above τ right ≥ {:.0}% of the time)",
        cal.gp.tau,
        cal.svm.tau,
        100.0 * study::TAU_TARGET
    );
    let gp_policies = study::policies(&[], Some(&cal.gp), classes.len())?;
    let svm_policies = study::policies(
        &[
            "random".to_string(),
            "gp-ipm".to_string(),
            "isolate".to_string(),
        ],
        Some(&cal.svm),
        classes.len(),
    )?;
    let mut sorting = Vec::new();
    for cond in &CONDITIONS {
        let gp_runs = study::sorting(
            cond,
            &set.unknown,
            &describer,
            gp,
            &gp_policies,
            &seeds,
            &Hand::Oracle,
            &format!("{} GP", cond.name),
            progress,
        )?;
        let svm_runs = study::sorting(
            cond,
            &set.unknown,
            &describer,
            svm,
            &svm_policies,
            &seeds,
            &Hand::Oracle,
            &format!("{} SVM", cond.name),
            progress,
        )?;
        sorting.push((cond.name, gp_runs, svm_runs));
    }
    // The realistic hand on the cluttered tables only, with the GP and the paper's two
    // policies and the best: where failures matter (buried objects, neighbours to disturb) and
    // what the target is stated on. All six GP policies there took 7 CPU-minutes on the 12
    // scenes (3.5 min of the demo's wall time on 2 cores); these three take about half.
    let hand = Hand::realistic();
    let realistic_policies: Vec<gpsort_sort::Policy> = gp_policies
        .iter()
        .filter(|p| {
            let name = p.kind.to_string();
            REALISTIC_POLICIES
                .iter()
                .any(|r| name.split(':').next() == Some(*r))
        })
        .cloned()
        .collect();
    let realistic: Vec<(&str, Vec<PolicyRuns>)> = CONDITIONS
        .iter()
        .filter(|c| REALISTIC_CONDITIONS.contains(&c.name))
        .map(|cond| {
            let runs = study::sorting(
                cond,
                &set.unknown,
                &describer,
                gp,
                &realistic_policies,
                &seeds,
                &hand,
                &format!("{} GP, realistic hand", cond.name),
                progress,
            )?;
            Ok((cond.name, runs))
        })
        .collect::<Result<_>>()?;

    let (subset, subset_what) =
        gpsort_compose::ablation::training_subset(&views.train, ABLATION_VIEWS);
    say!(progress, "ablations on {subset_what}");
    let outcomes =
        gpsort_compose::ablation::run(&cfg, &views, &subset, &trained.bundle.codebook, progress)?;
    // τ swept on a third of the cluttered scenes (at least one), GP-IPM only.
    let sweep_seeds = &seeds[..(seeds.len() / 3).max(1).min(seeds.len())];
    let sweep_policies: Vec<gpsort_sort::Policy> = TAU_SWEEP
        .iter()
        .map(|&tau| cal.gp.policy(gpsort_sort::PolicyKind::GpIpm { tau }, true))
        .collect();
    let sweep = study::sorting(
        &CONDITIONS[1],
        &set.unknown,
        &describer,
        gp,
        &sweep_policies,
        sweep_seeds,
        &Hand::Oracle,
        "τ sweep",
        progress,
    )?;

    let mut report = Report::new("gpsort: GP-IPM reproduced and extended");
    report
        .seed(cfg.seed)
        .command_line(&config.command_line)
        .meta("gpsort version", env!("CARGO_PKG_VERSION"))
        .meta(
            "objects",
            &format!(
                "{} known, {} unseen instances of {} classes",
                set.known.len(),
                set.unknown.len(),
                classes.len()
            ),
        )
        .meta(
            "views",
            &format!(
                "{} training, {} test (20° turntable steps at elevations {:?}°; {})",
                training_views(&views, cfg.heap_scenes),
                views.test.len(),
                cfg.elevations,
                resting_summary(cfg.resting.as_ref())
            ),
        )
        .meta("scenes per condition", &scenes.to_string());
    headline(&mut report, &trained.gp, &trained.svm, &sorting, &realistic)?;
    recognition_section(
        &mut report,
        &classes,
        &trained.gp,
        &trained.svm,
        (trained.gp_tau, trained.svm_tau),
    )?;
    novelty_section(&mut report, &trained)?;
    sorting_section(&mut report, &classes, &sorting, &realistic)?;
    ablation::section(
        &mut report,
        &outcomes,
        &subset_what,
        &sweep,
        cal.gp.tau,
        sweep_seeds.len(),
    )?;
    picture_section(&mut report, &classes, &set, &describer, gp, cfg.seed)?;
    real::section(
        &mut report,
        real.as_deref(),
        config.clutter.as_deref(),
        &trained.bundle,
        (&trained.gp, &trained.svm),
        cfg.seed,
        progress,
    )?;
    setup_section(&mut report, &cfg, &views, &trained, start)?;
    let written = report.write(&args.out)?;
    if let Some(line) = gpsort_world::events::take().summary() {
        progress.say(&line);
    }
    say!(
        progress,
        "wrote {} and {} (model in {}) in {:.1?}",
        written.html.display(),
        written.markdown.display(),
        model_dir.display(),
        start.elapsed()
    );
    Ok(Outcome {
        model: model_dir,
        report: Some((written.html, written.markdown)),
    })
}

fn find<'a>(runs: &'a [PolicyRuns], name: &str) -> Option<&'a PolicyRuns> {
    runs.iter().find(|r| r.policy.starts_with(name))
}

type Sorting<'a> = [(&'a str, Vec<PolicyRuns>, Vec<PolicyRuns>)];
/// GP runs under the realistic hand, per condition.
type Realistic<'a> = [(&'a str, Vec<PolicyRuns>)];

fn headline(
    report: &mut Report,
    gp: &Evaluation,
    svm: &Evaluation,
    sorting: &Sorting,
    realistic: &Realistic,
) -> Result<()> {
    report.section("Headline numbers");
    report.paragraph(
        "Each gpsort number is on objects the classifiers never saw, with a 95% interval \
         (Wilson for recognition rates; for sorting, a cluster bootstrap over instances, \
         the objects of one instance counted as one sample; for the difference between two \
         policies on the same scenes, a pigeonhole bootstrap resampling scenes and instances).",
    );
    let mut rows = vec![
        Comparison::new(
            "SVM recognition rate",
            Some("75%"),
            &pct(&svm.accuracy),
            &format!(
                "{:+.1} points vs paper",
                100.0 * (svm.accuracy.mean - PAPER_SVM)
            ),
        ),
        Comparison::new(
            "GP recognition rate",
            Some("79%"),
            &pct(&gp.accuracy),
            &format!(
                "{:+.1} points vs paper",
                100.0 * (gp.accuracy.mean - PAPER_GP)
            ),
        ),
    ];
    if let Some((_, gp_runs, _)) = sorting.iter().find(|s| s.0 == "cluttered") {
        for (name, paper, what) in [
            ("gp-ipm", "12/14 (85.7%)", "GP-IPM, cluttered table"),
            ("random", "8/14 (57.1%)", "random sorting, cluttered table"),
        ] {
            if let Some(r) = find(gp_runs, name) {
                let s = summarise(r);
                rows.push(Comparison::new(
                    what,
                    Some(paper),
                    &pct(&s.correct),
                    "objects correctly binned, all scenes pooled",
                ));
            }
        }
        // The best policy by accuracy, found once: its own row and its paired row.
        let best = gp_runs
            .iter()
            .map(|r| (r, summarise(r)))
            .max_by(|a, b| a.1.correct.mean.total_cmp(&b.1.correct.mean));
        if let Some((_, b)) = &best {
            rows.push(Comparison::new(
                &format!("best policy ({}), cluttered table", b.policy),
                None,
                &pct(&b.correct),
                &format!("{:.2} actions per object", b.actions_per_object.mean),
            ));
        }
        if let (Some(a), Some(b)) = (find(gp_runs, "gp-ipm"), find(gp_runs, "random")) {
            let d = compare(a, b);
            rows.push(Comparison::new(
                "GP-IPM − random, cluttered (same scenes)",
                Some("+28.6 points (2 scenes)"),
                &points(&d),
                if d.lo > 0.0 {
                    "interval excludes zero"
                } else {
                    "interval includes zero"
                },
            ));
        }
        if let (Some((a, sa)), Some(b)) = (&best, find(gp_runs, "gp-ipm"))
            && !a.policy.starts_with("gp-ipm")
        {
            rows.push(Comparison::new(
                &format!("{} − GP-IPM, cluttered (same scenes)", a.policy),
                None,
                &points(&compare(a, b)),
                &format!(
                    "{:.2} vs {:.2} actions per object",
                    sa.actions_per_object.mean,
                    summarise(b).actions_per_object.mean
                ),
            ));
        }
    }
    if let Some((_, runs)) = realistic.iter().find(|s| s.0 == "cluttered") {
        rows.extend(realistic_headline(runs));
    }
    report.comparison("headline", "The paper's numbers beside gpsort's", &rows)?;
    Ok(())
}

/// The best policy under the realistic hand against GP-IPM under it, on cluttered tables.
fn realistic_headline(runs: &[PolicyRuns]) -> Vec<Comparison> {
    let sums: Vec<(&PolicyRuns, Summary)> = runs.iter().map(|r| (r, summarise(r))).collect();
    let best = sums
        .iter()
        .max_by(|a, b| a.1.correct.mean.total_cmp(&b.1.correct.mean));
    let gp_ipm = sums.iter().find(|(r, _)| r.policy.starts_with("gp-ipm"));
    let mut rows = Vec::new();
    if let Some((_, b)) = best {
        let versus = gp_ipm.map_or(String::new(), |(_, g)| {
            format!(
                " (GP-IPM: {} correct, {:.2} actions per object)",
                pct(&g.correct),
                g.actions_per_object.mean
            )
        });
        rows.push(Comparison::new(
            &format!("best policy ({}), cluttered, realistic hand", b.policy),
            None,
            &pct(&b.correct),
            &format!(
                "{:.2} actions per object, {:.2} failed{versus}",
                b.actions_per_object.mean, b.failed_per_object
            ),
        ));
    }
    rows
}

fn recognition_section(
    report: &mut Report,
    classes: &[String],
    gp: &Evaluation,
    svm: &Evaluation,
    (gp_tau, svm_tau): (f64, f64),
) -> Result<()> {
    report.section("Recognition of unseen instances (Figures 3–5)");
    for (fig, name, e, paper) in [(3, "SVM", svm, "75%"), (4, "GP", gp, "79%")] {
        report.subsection(&format!("Figure {fig}: {name} confusion matrix"));
        let counts: Vec<Vec<u64>> = e
            .metrics
            .confusion
            .iter()
            .map(|r| r.iter().map(|&c| c as u64).collect())
            .collect();
        let heat = confusion_matrix(
            &ConfusionMatrix {
                title: format!(
                    "{name}: {:.1}% on unseen instances (paper {paper})",
                    100.0 * e.accuracy.mean
                ),
                classes: classes.to_vec(),
                counts,
                shading: CellShading::RowFraction,
            },
            (640, 560),
        )?;
        let id = format!("fig{fig}-{}", name.to_lowercase());
        report.figure(
            &id,
            &heat.image,
            &format!("{name} confusion matrix"),
            &format!(
                "Rows: true class; columns: predicted. Overall {}.",
                pct(&e.accuracy)
            ),
        )?;
        let mut headers: Vec<String> = vec!["true \\ predicted".into()];
        headers.extend(classes.iter().cloned());
        headers.push("recall".into());
        let h: Vec<&str> = headers.iter().map(String::as_str).collect();
        let mut t = Table::new(
            &format!("{id}-table"),
            &format!("{name} confusion: counts (row %)"),
            &h,
        );
        for (i, row) in e.metrics.confusion.iter().enumerate() {
            let mut cells = vec![classes[i].clone()];
            for (j, c) in row.iter().enumerate() {
                cells.push(format!(
                    "{c} ({:.0}%)",
                    e.metrics.confusion_row_percent[i][j]
                ));
            }
            cells.push(format!("{:.1}%", 100.0 * e.metrics.recall[i]));
            t.row(&cells);
        }
        let mut cells = vec!["precision".to_string()];
        cells.extend(
            e.metrics
                .precision
                .iter()
                .map(|p| format!("{:.1}%", 100.0 * p)),
        );
        cells.push(format!("overall {:.1}%", 100.0 * e.metrics.accuracy));
        t.row(&cells);
        report.table(t)?;
    }
    instance_table(report, classes, gp, svm)?;
    report.subsection("Figure 5: prediction confidence per category");
    for (name, e, tau) in [("GP", gp, gp_tau), ("SVM", svm, svm_tau)] {
        let points: Vec<StripPoint> = e
            .views
            .iter()
            .map(|v| StripPoint {
                category: v.truth,
                confidence: v.predicted().1,
                correct: v.correct(),
            })
            .collect();
        let img = confidence_strip(
            &format!("{name}: confidence of the predicted class, unseen views"),
            classes,
            &points,
            Some(tau),
            (760, 420),
        )?;
        report.figure(
            &format!("fig5-{}", name.to_lowercase()),
            &img,
            &format!("{name} confidence per category"),
            &format!(
                "Green dots: correct predictions; red crosses: wrong. Line: τ = {tau:.2}, the \
                 policies' threshold: held-out objects of cluttered scenes of training instances (each \
                 classified by a cross-validation model that never saw it) more confident than τ \
                 were right at least 95% of the time."
            ),
        )?;
    }
    report.subsection("Calibration");
    let series: Vec<ReliabilitySeries> = [("GP", gp), ("SVM", svm)]
        .iter()
        .map(|(name, e)| -> Result<ReliabilitySeries> {
            let conf: Vec<f64> = e.views.iter().map(|v| v.predicted().1).collect();
            let ok: Vec<bool> = e.views.iter().map(|v| v.correct()).collect();
            Ok(ReliabilitySeries {
                name: name.to_string(),
                bins: reliability_bins(&conf, &ok, 10)?,
                ece: Some(e.metrics.ece),
            })
        })
        .collect::<Result<_>>()?;
    let img = reliability_diagram("Reliability on unseen views", &series, (640, 620))?;
    report.figure(
        "reliability",
        &img,
        "reliability diagram for GP and SVM",
        "Accuracy against confidence (10 bins); the diagonal is perfect calibration.",
    )?;
    let mut t = Table::new(
        "calibration-table",
        "Calibration and proper scores on unseen views (lower is better except accuracy)",
        &[
            "classifier",
            "accuracy",
            "log-loss",
            "Brier",
            "ECE (15 bins)",
            "paper accuracy",
        ],
    );
    for (name, e, paper) in [("GP", gp, "79%"), ("SVM", svm, "75%")] {
        t.row(&[
            name.to_string(),
            pct(&e.accuracy),
            format!("{:.3}", e.metrics.log_loss),
            format!("{:.3}", e.metrics.brier),
            format!("{:.3}", e.metrics.ece),
            paper.to_string(),
        ]);
    }
    report.table(t)?;
    Ok(())
}

/// "1960 (1624 turntable, 336 from 48 heaps)": the training views by where they came from.
fn training_views(views: &study::Views, heaps: usize) -> String {
    let all = views.train.len();
    match study::turntable_len(&views.train) {
        Ok(n) if n < all => format!("{all} ({n} turntable, {} from {heaps} heaps)", all - n),
        _ => all.to_string(),
    }
}

/// What the training capture adds to the upright turntable, in words.
fn resting_summary(resting: Option<&gpsort_world::capture::RestingViews>) -> String {
    match resting {
        Some(r) if r.drops > 0 => format!(
            "training instances also dropped {} times{} and turned in {}° steps where they came to rest; the test views upright, as the paper's",
            r.drops,
            if r.upside_down {
                ", every other drop upside down,"
            } else {
                " onto their side"
            },
            r.yaw_step_deg
        ),
        _ => "upright only, as the paper's".to_string(),
    }
}

/// How "unknown" was calibrated, and how the candidate novelty scores compared, on simulated
/// held-out views only.
fn novelty_section(report: &mut Report, trained: &study::Trained) -> Result<()> {
    let Some(n) = &trained.bundle.novelty else {
        return Ok(());
    };
    let c = &n.calibration;
    report.section("Unknown objects (simulated)");
    let how = match n.method {
        gpsort_compose::novelty::Method::Distance => "the mean distance of its code to the {k} nearest training codes",
        gpsort_compose::novelty::Method::Ratio => {
            "the mean distance of its code to the {k} nearest training codes, divided by that to the {k} nearest simulated distractor codes,"
        }
    }
    .replace("{k}", &n.k.to_string());
    report.paragraph(&format!(
        "An object is reported as unknown when {how} exceeds a threshold. The threshold ({:.3}) was chosen on instance-grouped \
         folds of the simulated turntable training views (objects alone) and on simulated \
         distractor objects (cans, tubes, fruit, bananas, tools, toys, balls), each scored with the distractors of its own kind held out \
         — an object a user calls unknown is of no simulated kind —, never on real frames: at \
         most {:.0}% of held-out in-class views may be called unknown. Every number in this \
         section is simulated.",
        n.threshold,
        100.0 * gpsort_compose::novelty::MAX_FALSE_UNKNOWN
    ));
    let mut t = Table::new(
        "novelty-table",
        "Held-out simulated views called unknown at the calibrated threshold",
        &["views", "called unknown", "of"],
    );
    let share = |a: usize, b: usize| format!("{:.1}%", 100.0 * a as f64 / b.max(1) as f64);
    t.row(&[
        "in-class (training instances, held out by fold)".to_string(),
        share(c.in_class_unknown, c.in_class),
        c.in_class.to_string(),
    ]);
    t.row(&[
        "distractors (no class; their kind held out)".to_string(),
        share(c.distractors_unknown, c.distractors),
        c.distractors.to_string(),
    ]);
    let scenes = trained.novelty_methods.scenes.as_ref();
    if let Some(sc) = scenes {
        for (counts, where_) in [
            (&sc.clear, "standing clear of the others"),
            (&sc.touching, "touching another"),
        ] {
            t.row(&[
                format!("in-class objects of cluttered scenes, {where_}"),
                share(counts.in_class_unknown, counts.in_class),
                counts.in_class.to_string(),
            ]);
            t.row(&[
                format!("distractors in cluttered scenes, {where_}"),
                share(counts.distractors_unknown, counts.distractors),
                counts.distractors.to_string(),
            ]);
        }
    }
    report.table(t)?;
    if let Some(sc) = scenes {
        report.paragraph(&format!(
            "Among other objects the same score has AUROC {:.3} over the scenes' objects (turntable \
             views: {:.3}). An object is \"standing clear\" {:.1} cm or more from every other \
             segment; a segment pressed against another is often part of its object, or two \
             objects. The scenes' in-class objects are of training instances, each scored \
             without the training codes of its instance's fold; the distractors lie among \
             training instances in scenes of their own, each scored without those of its kind's \
             fold. The live sorting loop judges an object by its views taken standing clear when it \
             has any.",
            sc.auroc,
            c.auroc,
            100.0 * gpsort_sort::policy::CLEAR_GAP
        ));
    }
    let mut t = Table::new(
        "novelty-methods",
        "Candidate novelty scores: area under the ROC curve, distractors against in-class views (simulated, held out)",
        &["score", "AUROC"],
    );
    let m = &trained.novelty_methods;
    let distance = format!("mean distance to the {} nearest training codes", n.k);
    let ratio = format!(
        "that distance over the distance to the {} nearest distractor codes",
        n.k
    );
    for (name, v) in [
        (distance.as_str(), m.distance),
        (ratio.as_str(), m.ratio),
        ("GP latent predictive variance", m.gp_variance),
        ("GP: 1 − largest class probability", m.gp_confidence),
    ] {
        t.row(&[name.to_string(), format!("{v:.3}")]);
    }
    for &(l, auroc, _) in m.with_confidence.iter().filter(|(l, _, _)| *l > 0.0) {
        t.row(&[
            format!("the distance + {l} × (1 − largest GP class probability)"),
            format!("{auroc:.3}"),
        ]);
    }
    report.table(t)?;
    if !c.auroc_by_k.is_empty() {
        let mut t = Table::new(
            "novelty-neighbours",
            "The kept score with each number of neighbours averaged: AUROC (simulated, held out)",
            &["neighbours", "AUROC"],
        );
        for (k, a) in &c.auroc_by_k {
            t.row(&[k.to_string(), format!("{a:.3}")]);
        }
        report.table(t)?;
    }
    if !c.auroc_by_shape_weight.is_empty() {
        let mut t = Table::new(
            "novelty-shape-weight",
            "The weight of the code's shape part (height, footprint) against its Bag-of-Words in \
             the distance: best AUROC over scores and neighbours (simulated, held out)",
            &["shape weight", "AUROC"],
        );
        for (w, a) in &c.auroc_by_shape_weight {
            t.row(&[format!("{w}"), format!("{a:.3}")]);
        }
        report.table(t)?;
    }
    report.paragraph(&format!(
        "The model uses the {:?} score over {} neighbours{} (the largest AUROC).",
        m.chosen,
        n.k,
        shape_weight_words(n.shape)
    ));
    Ok(())
}

/// ", the shape part weighted ×w" for a weighted novelty model, else nothing.
fn shape_weight_words(w: Option<gpsort_compose::novelty::ShapeWeight>) -> String {
    w.map_or(String::new(), |w| {
        format!(", the shape part weighted ×{}", w.weight)
    })
}

fn summary_row(cond: &str, hand: &str, classifier: &str, s: &Summary, paper: &str) -> Vec<String> {
    vec![
        cond.to_string(),
        hand.to_string(),
        s.policy.clone(),
        classifier.to_string(),
        pct(&s.correct),
        format!("{}/{}", s.correct_objects, s.objects),
        format!(
            "{:.2} [{:.2}, {:.2}]",
            s.actions_per_object.mean, s.actions_per_object.lo, s.actions_per_object.hi
        ),
        format!("{:.2}", s.failed_per_object),
        format!("{:.2}", s.observations_per_object.mean),
        paper.to_string(),
    ]
}

fn sorting_section(
    report: &mut Report,
    classes: &[String],
    sorting: &Sorting,
    realistic: &Realistic,
) -> Result<()> {
    report.section("Sorting the table (Table I)");
    report.paragraph(&format!(
        "Every policy runs on the same seeded scenes of unseen instances; scenes are built \
         and settled by physics, observed by the simulated Kinect, and perceived end to end \
         (segmentation → FPFH → Bag-of-Words → classifier). The oracle hand does exactly what \
         it is told (the paper's study); the realistic hand misses grasps (more often for \
         small, flat and buried objects), loses objects, drags or topples neighbours, and sets \
         moved objects down off target, tilted or lying, with the probabilities documented in \
         docs/world.md (run on the {} tables with the GP and the policies {}; \
         `gpsort experiment sorting` runs every policy under both hands). Rates pool all objects; intervals \
         are a cluster bootstrap over instances ({} resamples, seed {}), the objects of one \
         instance one sample.",
        REALISTIC_CONDITIONS.join(" and "),
        REALISTIC_POLICIES.join(", "),
        gpsort_sort::stats::DEFAULT_RESAMPLES,
        gpsort_sort::experiment::BOOTSTRAP_SEED
    ));
    let mut t = Table::new(
        "table1",
        "Objects correctly binned (all objects pooled, 95% interval by instance), actions, failed actions and observations per object",
        &[
            "condition",
            "hand",
            "policy",
            "classifier",
            "correct",
            "pooled",
            "actions/object",
            "failed/object",
            "observations/object",
            "paper",
        ],
    );
    for (cond, gp_runs, svm_runs) in sorting {
        for (cls, runs) in [("GP", gp_runs), ("SVM", svm_runs)] {
            for r in runs {
                let s = summarise(r);
                let paper = match (*cond, cls, s.policy.split(':').next().unwrap_or("")) {
                    ("cluttered", "GP", "gp-ipm") => "12/14",
                    ("cluttered", "GP", "random") => "8/14",
                    _ => "—",
                };
                t.row(&summary_row(cond, "oracle", cls, &s, paper));
            }
        }
    }
    for (cond, runs) in realistic {
        for r in runs {
            t.row(&summary_row(cond, "realistic", "GP", &summarise(r), "—"));
        }
    }
    report.table(t)?;
    let mut per_class = Table::new(
        "table1-classes",
        "Per category (GP policies): pooled fraction correctly binned",
        &[
            &["condition", "policy"][..],
            &classes.iter().map(String::as_str).collect::<Vec<_>>(),
        ]
        .concat(),
    );
    for (cond, gp_runs, _) in sorting {
        for r in gp_runs {
            let s = summarise(r);
            let mut cells = vec![cond.to_string(), s.policy.clone()];
            // With no scenes there are no per-class counts: a dash per class.
            cells.extend((0..classes.len()).map(|c| match s.per_class.get(c) {
                Some(i) if i.n > 0 => format!("{:.0}% (n={})", 100.0 * i.mean, i.n),
                _ => "—".into(),
            }));
            per_class.row(&cells);
        }
    }
    report.table(per_class)?;
    let policies: Vec<String> = sorting[0].1.iter().map(|r| r.policy.clone()).collect();
    let series: Vec<BarSeries> = policies
        .iter()
        .enumerate()
        .map(|(p, name)| {
            let sums: Vec<Summary> = sorting.iter().map(|(_, g, _)| summarise(&g[p])).collect();
            let paper = match name.split(':').next() {
                Some("gp-ipm") => Some(vec![None, Some(12.0 / 14.0)]),
                Some("random") => Some(vec![None, Some(8.0 / 14.0)]),
                _ => None,
            };
            BarSeries {
                name: name.clone(),
                values: sums.iter().map(|s| s.correct.mean).collect(),
                ci: Some(sums.iter().map(|s| (s.correct.lo, s.correct.hi)).collect()),
                paper,
            }
        })
        .collect();
    let img = grouped_bars(
        &GroupedBars {
            title: "Objects correctly binned (GP), 95% intervals; ◆ = paper".into(),
            groups: sorting.iter().map(|s| s.0.to_string()).collect(),
            series,
            y_label: "fraction correctly binned".into(),
            y_range: Some((0.0, 1.05)),
        },
        (820, 460),
    )?;
    report.figure(
        "table1-bars",
        &img,
        "sorting results per policy",
        "Bars: all objects pooled; whiskers: 95% interval by instance; diamonds: the paper's Table I (oracle hand).",
    )?;
    // Accuracy against effort: the trade-off each policy makes.
    let series: Vec<LineSeries> = sorting
        .iter()
        .map(|(cond, g, _)| {
            let mut pts: Vec<LinePoint> = g
                .iter()
                .map(summarise)
                .map(|s| LinePoint {
                    x: s.actions_per_object.mean,
                    y: s.correct.mean,
                    band: Some((s.correct.lo, s.correct.hi)),
                })
                .collect();
            pts.sort_by(|a, b| a.x.total_cmp(&b.x));
            LineSeries {
                name: cond.to_string(),
                points: pts,
            }
        })
        .collect();
    let img = line_plot(
        &LinePlot {
            title: "Accuracy against actions per object (GP policies)".into(),
            x_label: "actions per object".into(),
            y_label: "fraction correctly binned".into(),
            series,
            x_scale: XScale::Linear,
            y_range: Some((0.0, 1.05)),
            marker: None,
        },
        (760, 440),
    )?;
    report.figure(
        "effort",
        &img,
        "accuracy against effort",
        "Each point is one policy; more actions should buy more accuracy.",
    )?;
    Ok(())
}

fn picture_section(
    report: &mut Report,
    classes: &[String],
    set: &study::ObjectSet,
    describer: &gpsort_compose::pipeline::Describer,
    gp: &gpsort_classify::SavedModel,
    seed: u64,
) -> Result<()> {
    report.section("Figure 2: a cluttered table, coloured by class");
    let world = study::scene(&CONDITIONS[1], &set.unknown, seed)?;
    let camera = world.default_camera();
    let mut world = world;
    let obs = world.observe(&camera);
    let mut cloud = obs.cloud.clone();
    cloud.clear_labels();
    let perception = study::pipeline(describer, gp);
    let (seg, dets) = perception
        .detect(&cloud)
        .map_err(|e| ReportError::step("perceiving the picture's scene", e))?;
    let seg = seg.ok_or_else(|| {
        ReportError::step("perceiving the picture's scene", "it has no valid point")
    })?;
    let palette = ClassPalette::new(classes);
    let table_idx = seg.table_indices();
    let views = object_views(&dets, classes);
    let img = semantic_picture(
        &cloud,
        &table_idx,
        &views,
        &palette,
        View::Sensor(OrganizedStyle::default()),
        13.0,
    )?;
    report.figure(
        "fig2-scene",
        &img,
        "cluttered scene coloured by predicted class",
        "The simulated Kinect's view of a 14-object cluttered table; each segment is coloured \
         by the GP's most probable class (lighter = less sure): bottles red, milk cartons \
         green, bowls blue, mugs yellow, juice boxes magenta.",
    )?;
    Ok(())
}

fn setup_section(
    report: &mut Report,
    cfg: &StudyConfig,
    views: &study::Views,
    trained: &study::Trained,
    start: Instant,
) -> Result<()> {
    report.section("Set-up and timings");
    let mut t = Table::new(
        "setup",
        "What ran, and how long it took",
        &["step", "setting", "time"],
    );
    t.row(&[
        "capture + FPFH".to_string(),
        format!(
            "{} views; {}",
            views.train.len() + views.test.len(),
            views.descriptors.summary()
        ),
        format!("{:.1?}", views.took),
    ]);
    t.row(&[
        "codebook".to_string(),
        format!(
            "k = {}, {} descriptors per view",
            cfg.codebook_k, cfg.sample_per_view
        ),
        format!("{:.1?}", trained.codebook_took),
    ]);
    t.row(&[
        "GP".to_string(),
        format!(
            "isotropic RBF, L-BFGS on log q, {} restarts",
            cfg.gp_restarts
        ),
        format!("{:.1?}", trained.gp_took),
    ]);
    t.row(&[
        "SVM".to_string(),
        "RBF, one-vs-one, C and γ by 5-fold CV".to_string(),
        format!("{:.1?}", trained.svm_took),
    ]);
    t.row(&[
        "policy calibration".to_string(),
        format!(
            "{}-fold cross-validation by instance on the training views, at each model's \
             hyper-parameters",
            study::CALIBRATION_FOLDS
        ),
        format!("{:.1?}", trained.calibration_took),
    ]);
    t.row(&[
        "codes".to_string(),
        format!(
            "Bag-of-Words ({}){}",
            cfg.encoder,
            if views.descriptors.shape {
                " + the view's shape above the table (height, footprint; gpsort_features::shape)"
            } else {
                " alone (the paper's)"
            }
        ),
        String::new(),
    ]);
    t.row(&[
        "everything".to_string(),
        format!("encoder {}", cfg.encoder),
        format!("{:.1?}", start.elapsed()),
    ]);
    report.table(t)?;
    if let Some(cal) = &trained.bundle.calibration {
        let mut t = Table::new(
            "policy-calibration",
            "Policy settings from held-out training views (never the test objects)",
            &[
                "classifier",
                "held-out accuracy in clutter",
                "held-out accuracy, turntable views",
                "τ",
                "views above τ",
                "their accuracy target",
                "isolate: τ after a placement",
                "isolate: τ on a clear first look",
                "from",
            ],
        );
        for (name, c) in [("GP", &cal.gp), ("SVM", &cal.svm)] {
            t.row(&[
                name.to_string(),
                format!("{:.1}%", 100.0 * c.heldout_accuracy),
                c.turntable_accuracy
                    .map_or("—".into(), |a| format!("{:.1}%", 100.0 * a)),
                format!("{:.3}", c.tau),
                format!("{} of {}", c.above_tau, c.views),
                format!("≥ {:.0}%", 100.0 * c.target),
                c.placed_tau.map_or("—".into(), |t| format!("{t:.3}")),
                c.first_look_tau
                    .map_or("never (below target)".into(), |t| format!("{t:.3}")),
                c.source.clone(),
            ]);
        }
        report.table(t)?;
    }
    Ok(())
}

/// Accuracy per unseen instance: errors on unseen instances concentrate on the few that look
/// like another class, and such an instance caps every sorting policy.
fn instance_table(
    report: &mut Report,
    classes: &[String],
    gp: &Evaluation,
    svm: &Evaluation,
) -> Result<()> {
    let (g, s) = (per_instance(gp), per_instance(svm));
    let mut t = Table::new(
        "instances",
        "Recognition per unseen instance (worst first by GP)",
        &[
            "instance",
            "class",
            "views",
            "GP",
            "SVM",
            "GP's most frequent mistake",
        ],
    );
    for a in &g {
        let b = s.iter().find(|b| b.instance == a.instance);
        let frac =
            |x: &InstanceScore| format!("{:.0}%", 100.0 * x.correct as f64 / x.views.max(1) as f64);
        t.row(&[
            a.instance.clone(),
            classes[a.truth].clone(),
            a.views.to_string(),
            frac(a),
            b.map_or("—".into(), frac),
            a.confused_with
                .map_or(String::new(), |k| classes[k].clone()),
        ]);
    }
    report.table(t)?;
    Ok(())
}
