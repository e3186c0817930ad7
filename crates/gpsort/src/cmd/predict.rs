//! `gpsort predict`: class probabilities (and GP uncertainty) for every row of a feature CSV.

use super::train::parallelism;
use anyhow::Context;
use gpsort_classify::predict::entropy;
use gpsort_classify::{Classifier, Dataset, ProbabilityMethod, SavedModel};
use std::fmt::Write as _;
use std::path::PathBuf;

/// Arguments of `gpsort predict`.
#[derive(clap::Args)]
pub struct Args {
    /// Model written by `gpsort train`.
    #[arg(long)]
    pub model: PathBuf,
    /// CSV with the same columns as the training file (the label column may hold anything).
    #[arg(long)]
    pub features: PathBuf,
    /// Output CSV: input label, predicted class, one probability per class, entropy, latent
    /// variance (GP only).
    #[arg(long)]
    pub out: PathBuf,
    /// GP probability method (mc, gh, meanfield, plugin); default: the one stored in the model.
    #[arg(long)]
    pub method: Option<String>,
    /// Monte Carlo draws for `--method mc`.
    #[arg(long, default_value_t = 2000)]
    pub draws: usize,
    /// Seed of the Monte Carlo draws.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Threads for the dense linear algebra.
    #[arg(long, default_value_t = 1)]
    pub threads: usize,
}

/// What a model says about a set of rows.
pub struct Probabilities {
    /// Class probabilities (m×C).
    pub proba: gpsort_classify::Mat<f64>,
    /// Mean latent variance per row (GP only).
    pub latent_var: Option<Vec<f64>>,
    /// Predicted class per row (GP: most probable; SVM: one-vs-one vote).
    pub predicted: Vec<usize>,
}

/// Probabilities (and, for the GP, latent variances) of a loaded model on `x`; `method`
/// overrides the GP's stored probability method.
pub fn probabilities(
    saved: &mut SavedModel,
    x: gpsort_classify::MatRef<'_, f64>,
    method: Option<&str>,
    draws: usize,
    seed: u64,
) -> anyhow::Result<Probabilities> {
    if let Some(name) = method {
        let m = ProbabilityMethod::parse(name, draws, seed, 10)?;
        if !saved.model.set_probability_method(m) {
            anyhow::bail!("--method {name} applies to a GP; this model is an SVM");
        }
    }
    if let Some(m) = saved.model.probability_method() {
        eprintln!("predict: GP probabilities by {m:?}");
    }
    let p = saved.model.predict(x)?;
    Ok(Probabilities {
        predicted: saved.model.decide(x, p.proba.as_ref()),
        latent_var: p.uncertainty.map(|u| u.latent_var),
        proba: p.proba,
    })
}

/// Run `gpsort predict`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let mut saved = SavedModel::load(&args.model, parallelism(args.threads))?;
    let data = Dataset::read(&args.features)?;
    let Probabilities {
        proba,
        latent_var: latent,
        predicted,
    } = probabilities(
        &mut saved,
        data.x.as_ref(),
        args.method.as_deref(),
        args.draws,
        args.seed,
    )
    .with_context(|| format!("predicting {}", args.features.display()))?;
    let names = &saved.classes.names;
    let mut out = String::from("label,predicted");
    for n in names {
        write!(out, ",p_{n}")?;
    }
    out.push_str(",entropy,latent_var\n");
    for i in 0..proba.nrows() {
        let p: Vec<f64> = (0..proba.ncols()).map(|k| proba[(i, k)]).collect();
        write!(out, "{},{}", data.labels[i], names[predicted[i]])?;
        for v in &p {
            write!(out, ",{v}")?;
        }
        let lv = latent.as_ref().map_or(String::new(), |l| l[i].to_string());
        writeln!(out, ",{},{lv}", entropy(&p))?;
    }
    super::write_file(&args.out, out.as_bytes())?;
    eprintln!("predict: {} rows -> {}", proba.nrows(), args.out.display());
    Ok(())
}
