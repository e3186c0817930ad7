//! `gpsort experiment sorting`: every policy on M seeded scenes per condition, with the GP's
//! and the SVM's probabilities — the paper's Table I on hundreds of scenes, with intervals.

use std::path::PathBuf;

use anyhow::{Context, Result};
use gpsort_compose::bundle::{Bundle, Which};
use gpsort_compose::recognition::{evaluate_views, per_instance};
use gpsort_compose::training;
use gpsort_sort::experiment::{PolicyRuns, comparisons, episodes_csv, summarise_with};
use gpsort_sort::stats::DEFAULT_RESAMPLES;
use gpsort_world::Hand;

use crate::cmd::identity::DemoIdentity;
use gpsort_compose::study::{self, CONDITIONS};

/// Arguments of `gpsort experiment`.
#[derive(clap::Args)]
pub struct Args {
    #[command(subcommand)]
    what: What,
}

#[derive(clap::Subcommand)]
enum What {
    /// The sorting experiment (Table I).
    Sorting(SortingArgs),
    /// The recognition experiment (Figures 3–4) of a saved model, per class and per unseen
    /// instance: the demo's turntable views of the instances it held out, described again.
    Recognition(RecognitionArgs),
}

/// Arguments of `gpsort experiment recognition`.
#[derive(clap::Args)]
struct RecognitionArgs {
    /// A model directory written by `gpsort demo` (`OUT/model`).
    #[arg(long)]
    model: PathBuf,
    #[command(flatten)]
    demo: DemoIdentity,
    /// Where the JSON goes.
    #[arg(long, default_value = "out/recognition")]
    out: PathBuf,
}

/// Arguments of `gpsort experiment sorting`.
#[derive(clap::Args)]
struct SortingArgs {
    /// A model directory written by `gpsort demo` (`OUT/model`).
    #[arg(long)]
    model: PathBuf,
    /// Scenes per condition.
    #[arg(long, default_value_t = 200)]
    scenes: usize,
    /// Policies, comma-separated (default: all five).
    #[arg(long, value_delimiter = ',')]
    policies: Vec<String>,
    /// Conditions, comma-separated: uncluttered, cluttered.
    #[arg(long, value_delimiter = ',', default_values_t = ["uncluttered".to_string(), "cluttered".to_string()])]
    conditions: Vec<String>,
    /// Also run every policy with the SVM's probabilities.
    #[arg(long)]
    svm: bool,
    /// Hands, comma-separated: oracle (does exactly what it is told, the paper's study),
    /// realistic (misses, drops and disturbs with the documented probabilities of
    /// gpsort_world::HandModel; docs/world.md).
    #[arg(long, value_delimiter = ',', default_values_t = ["oracle".to_string(), "realistic".to_string()])]
    hands: Vec<String>,
    /// Seed of the cluster bootstrap of the intervals.
    #[arg(long, default_value_t = gpsort_sort::experiment::BOOTSTRAP_SEED)]
    bootstrap_seed: u64,
    #[command(flatten)]
    demo: DemoIdentity,
    /// Where the CSV and JSON go.
    #[arg(long, default_value = "out/sorting")]
    out: PathBuf,
}

/// Run `gpsort experiment`.
pub fn run(args: Args) -> Result<()> {
    match args.what {
        What::Sorting(a) => sorting(a),
        What::Recognition(a) => recognition(a),
    }
}

fn sorting(args: SortingArgs) -> Result<()> {
    let bundle = Bundle::load(&args.model)?;
    let classes = bundle.classes().to_vec();
    if bundle.calibration.is_none() {
        tracing::warn!(
            "{}: the model has no policy calibration (written by an older gpsort); \
             thresholds default to τ = 0.7",
            args.model.display()
        );
    }
    let hands: Vec<Hand> = args
        .hands
        .iter()
        .map(|h| h.parse::<Hand>())
        .collect::<Result<_, _>>()?;
    anyhow::ensure!(
        args.scenes <= study::MAX_SORTING_SCENES,
        "--scenes {}: at most {} (the scene seeds after them build the model's training heaps)",
        args.scenes,
        study::MAX_SORTING_SCENES
    );
    let (cfg, set) = args.demo.study_of(&bundle, &args.model)?;
    let seeds = study::scene_seeds(cfg.seed, args.scenes);
    eprintln!(
        "gpsort experiment sorting: {} scenes per condition from seed {} ({}..={}), {} unseen objects",
        args.scenes,
        cfg.seed,
        seeds.first().copied().unwrap_or(0),
        seeds.last().copied().unwrap_or(0),
        set.unknown.len()
    );
    eprintln!(
        "hands: {} (each episode's hand draws from its scene seed); intervals: cluster bootstrap \
         over instances, {} resamples, seed {}",
        args.hands.join(", "),
        DEFAULT_RESAMPLES,
        args.bootstrap_seed
    );
    let summarise = |r: &PolicyRuns| summarise_with(r, args.bootstrap_seed, DEFAULT_RESAMPLES);
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let describer = bundle.describer();
    let mut classifiers = vec![(
        "GP",
        &bundle.gp,
        study::policies(
            &args.policies,
            bundle.policy_calibration(Which::Gp),
            classes.len(),
        )?,
    )];
    if args.svm {
        classifiers.push((
            "SVM",
            &bundle.svm,
            study::policies(
                &args.policies,
                bundle.policy_calibration(Which::Svm),
                classes.len(),
            )?,
        ));
    }
    for (name, _, ps) in &classifiers {
        let names: Vec<String> = ps.iter().map(|p| p.kind.to_string()).collect();
        eprintln!("{name} policies: {}", names.join(", "));
    }
    let mut all: Vec<(String, &str, &str, Vec<PolicyRuns>)> = Vec::new();
    for name in &args.conditions {
        let cond = CONDITIONS
            .iter()
            .find(|c| c.name == name)
            .with_context(|| format!("unknown condition {name:?}: uncluttered or cluttered"))?;
        for hand in &hands {
            for (cname, model, policies) in &classifiers {
                let runs = study::sorting(
                    cond,
                    &set.unknown,
                    &describer,
                    model,
                    policies,
                    &seeds,
                    hand,
                    &format!("{} {} {cname}", cond.name, hand.name()),
                    &crate::cmd::Bars,
                )?;
                all.push((cond.name.to_string(), hand.name(), cname, runs));
            }
        }
    }
    println!(
        "{:<12} {:<9} {:<4} {:<16} {:>24} {:>10} {:>24} {:>9} {:>9}",
        "condition",
        "hand",
        "clf",
        "policy",
        "correct (95% CI)",
        "pooled",
        "act/obj (95% CI)",
        "obs/obj",
        "fail/obj"
    );
    for (cond, hand, cname, runs) in &all {
        for r in runs {
            let s = summarise(r);
            println!(
                "{:<12} {:<9} {:<4} {:<16} {:>24} {:>10} {:>24} {:>9.2} {:>9.2}",
                cond,
                hand,
                cname,
                s.policy,
                s.correct.to_string(),
                format!("{}/{}", s.correct_objects, s.objects),
                s.actions_per_object.to_string(),
                s.observations_per_object.mean,
                s.failed_per_object
            );
        }
        for (a, b, d) in comparisons(runs) {
            println!(
                "{cond} {hand} {cname}: {a} − {b} (same scenes; scenes and instances resampled) = {d}"
            );
        }
    }
    let csv = episodes_csv(
        all.iter()
            .flat_map(|(c, h, n, runs)| runs.iter().map(move |r| (c.as_str(), *h, *n, r))),
    );
    let csv_path = args.out.join("episodes.csv");
    crate::cmd::write_file(&csv_path, csv.as_bytes())?;
    let summaries: Vec<_> = all
        .iter()
        .flat_map(|(c, h, n, runs)| runs.iter().map(move |r| (c, h, n, summarise(r))))
        .collect();
    let json_path = args.out.join("summary.json");
    crate::cmd::write_json(&json_path, &summaries)?;
    if let Some(line) = gpsort_world::events::take().summary() {
        eprintln!("{line}");
    }
    eprintln!("wrote {} and {}", csv_path.display(), json_path.display());
    Ok(())
}

fn recognition(args: RecognitionArgs) -> Result<()> {
    let bundle = Bundle::load(&args.model)?;
    let (cfg, set) = args.demo.study_of(&bundle, &args.model)?;
    eprintln!(
        "gpsort experiment recognition: {} unseen instances of the demo with seed {}",
        set.unknown.len(),
        cfg.seed
    );
    let test =
        study::describe_test_views(&cfg, &set.unknown, &bundle.descriptors, &crate::cmd::Bars)?;
    let x = training::codes(
        &test,
        &bundle.codebook,
        bundle.encoder,
        bundle.descriptors.shape,
    )
    .map_err(|e| anyhow::anyhow!("encoding: {e}"))?;
    let y =
        training::labels(&test, &study::classes()).map_err(|e| anyhow::anyhow!("labels: {e}"))?;
    let names = study::classes().names;
    let mut report = Vec::new();
    for (clf, model) in [("GP", &bundle.gp), ("SVM", &bundle.svm)] {
        let eval = evaluate_views(model, x.as_ref(), &y, &test)
            .map_err(|e| anyhow::anyhow!("{clf}: {e}"))?;
        println!(
            "{clf}: {} of {} unseen views right, {}",
            eval.views.iter().filter(|v| v.correct()).count(),
            eval.views.len(),
            eval.accuracy
        );
        println!(
            "  {:<28} {:<12} {:>6} {:>9}  most often taken for",
            "instance", "class", "views", "correct"
        );
        let instances = per_instance(&eval);
        for s in &instances {
            println!(
                "  {:<28} {:<12} {:>6} {:>8.1}%  {}",
                s.instance,
                names[s.truth],
                s.views,
                100.0 * s.correct as f64 / s.views.max(1) as f64,
                s.confused_with.map_or("", |k| names[k].as_str())
            );
        }
        report.push(serde_json::json!({
            "classifier": clf,
            "accuracy": eval.accuracy,
            "metrics": eval.metrics,
            "instances": instances,
        }));
    }
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let path = args.out.join("recognition.json");
    crate::cmd::write_json(&path, &report)?;
    eprintln!("wrote {}", path.display());
    Ok(())
}
