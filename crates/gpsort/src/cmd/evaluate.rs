//! `gpsort evaluate`: accuracy, precision/recall, confusion matrix, log-loss, Brier score and
//! calibration of a trained model on a labelled feature CSV.

use super::predict::probabilities;
use super::train::parallelism;
use anyhow::Context;
use gpsort_classify::metrics::{Metrics, evaluate};
use gpsort_classify::{Dataset, SavedModel};
use std::path::PathBuf;

/// Arguments of `gpsort evaluate`.
#[derive(clap::Args)]
pub struct Args {
    /// Model written by `gpsort train`.
    #[arg(long)]
    pub model: PathBuf,
    /// Labelled CSV (labels must be classes the model knows).
    #[arg(long)]
    pub features: PathBuf,
    /// Print the metrics as JSON.
    #[arg(long)]
    pub json: bool,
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

/// Run `gpsort evaluate`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let mut saved = SavedModel::load(&args.model, parallelism(args.threads))?;
    let data = Dataset::read(&args.features)?;
    let y = saved.classes.indices(&data.labels, &args.features)?;
    let proba = probabilities(
        &mut saved,
        data.x.as_ref(),
        args.method.as_deref(),
        args.draws,
        args.seed,
    )
    .with_context(|| format!("predicting {}", args.features.display()))?
    .proba;
    let m = evaluate(&y, proba.as_ref())?;
    if args.json {
        let v = serde_json::json!({"classes": saved.classes.names, "metrics": m});
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        print!("{}", report(&m, &saved.classes.names));
    }
    Ok(())
}

/// The metrics as a readable table.
fn report(m: &Metrics, names: &[String]) -> String {
    let mut s = format!(
        "examples   {}\naccuracy   {:.4}\nlog-loss   {:.4}\nbrier      {:.4}\nece (15)   {:.4}\n\n",
        m.n, m.accuracy, m.log_loss, m.brier, m.ece
    );
    let w = names.iter().map(String::len).max().unwrap_or(5).max(5);
    s += &format!("{:w$}  precision  recall\n", "class");
    for (k, n) in names.iter().enumerate() {
        s += &format!("{n:w$}  {:9.4}  {:6.4}\n", m.precision[k], m.recall[k]);
    }
    s += "\nconfusion (rows = true, columns = predicted): counts | row %\n";
    for (k, n) in names.iter().enumerate() {
        let counts: Vec<String> = m.confusion[k].iter().map(|c| format!("{c:5}")).collect();
        let pct: Vec<String> = m.confusion_row_percent[k]
            .iter()
            .map(|p| format!("{p:5.1}"))
            .collect();
        s += &format!("{n:w$} {} | {}\n", counts.join(" "), pct.join(" "));
    }
    s += "\nreliability (confidence bin: count, mean confidence, accuracy)\n";
    for b in m.reliability.iter().filter(|b| b.count > 0) {
        s += &format!(
            "[{:.3}, {:.3})  {:5}  {:.3}  {:.3}\n",
            b.lo, b.hi, b.count, b.confidence, b.accuracy
        );
    }
    s
}
