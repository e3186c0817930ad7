//! `gpsort train`: train a GP or SVM classifier on a feature CSV and save the model.

use anyhow::{Context, bail};
use gpsort_classify::hyper::HyperLayout;
use gpsort_classify::{
    ClassMap, DataOptions, Dataset, GpClassifier, GpOptions, Model, ModelOptions, OptimiserOptions,
    ProbabilityMethod, SavedModel, Selection, Svm, SvmOptions,
};
use std::path::PathBuf;
use std::time::Instant;

/// Which classifier to train.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum Kind {
    /// Multi-class Laplace Gaussian-process classifier.
    Gp,
    /// One-vs-one RBF SVM with coupled Platt probabilities.
    Svm,
}

/// How the GP's hyper-parameters are chosen.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum Select {
    /// Maximise the approximate marginal likelihood (ML-II).
    Evidence,
    /// ML-II, then minimise the plug-in rule's leave-one-out log-loss from there.
    Loo,
}

/// Arguments of `gpsort train`.
#[derive(clap::Args)]
pub struct Args {
    /// Training CSV: header, then `label,f1,…,fd` per example.
    #[arg(long)]
    pub features: PathBuf,
    /// Classifier.
    #[arg(long, value_enum, default_value = "gp")]
    pub classifier: Kind,
    /// Where to write the model.
    #[arg(long)]
    pub out: PathBuf,
    /// Fixed hyper-parameters, skipping optimisation: GP `alpha,beta` (or `alpha,beta1,…,betad`
    /// with --ard; `alpha1,…,alphaC,beta…` with --class-amplitudes); SVM `C,gamma`.
    #[arg(long, value_delimiter = ',')]
    pub hyper: Option<Vec<f64>>,
    /// GP: one length-scale per feature (ARD).
    #[arg(long)]
    pub ard: bool,
    /// GP: one amplitude per class (3 or more classes), optimised from the shared optimum.
    #[arg(long)]
    pub class_amplitudes: bool,
    /// GP: how the hyper-parameters are chosen.
    #[arg(long, value_enum, default_value = "evidence")]
    pub select: Select,
    /// GP: extra random optimiser starts.
    #[arg(long, default_value_t = 0)]
    pub restarts: usize,
    /// Seed of every random choice (restarts, subset, folds, Monte Carlo draws).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// GP: train on a class-stratified random subset of this many points (subset-of-data
    /// approximation, for very large training sets).
    #[arg(long)]
    pub subset: Option<usize>,
    /// GP: default probability method stored in the model (mc, gh, meanfield, plugin).
    #[arg(long, default_value = "plugin")]
    pub method: String,
    /// GP: Monte Carlo draws for `--method mc`.
    #[arg(long, default_value_t = 2000)]
    pub draws: usize,
    /// Threads for the dense linear algebra (1 = sequential).
    #[arg(long, default_value_t = 1)]
    pub threads: usize,
}

/// The faer parallelism for `--threads`.
pub use gpsort_classify::linalg::parallelism;

/// Read a CSV and map its labels to classes, checking there are at least two.
fn load(path: &std::path::Path) -> anyhow::Result<(Dataset, ClassMap, Vec<usize>)> {
    let data = Dataset::read(path)?;
    let classes = ClassMap::from_labels(&data.labels);
    if classes.names.len() < 2 {
        bail!(
            "{}: need at least two classes, found {:?}",
            path.display(),
            classes.names
        );
    }
    let y = classes.indices(&data.labels, path)?;
    Ok((data, classes, y))
}

/// Comma-separated exponentials of log-parameters.
fn exp_list(t: &[f64]) -> String {
    t.iter()
        .map(|v| format!("{:.6}", v.exp()))
        .collect::<Vec<_>>()
        .join(",")
}

/// Run `gpsort train`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let (data, classes, y) = load(&args.features)?;
    let c = classes.names.len();
    let (n, d) = (data.x.nrows(), data.x.ncols());
    eprintln!(
        "train: {n} examples, {d} features, {c} classes {:?}, seed {}",
        classes.names, args.seed
    );
    let par = parallelism(args.threads);
    let t0 = Instant::now();
    let model = match args.classifier {
        Kind::Gp => {
            let theta = match &args.hyper {
                None => None,
                Some(h) => Some(
                    HyperLayout::new(c, d, args.ard, args.class_amplitudes)
                        .from_given(h)
                        .context("--hyper")?,
                ),
            };
            let opts = GpOptions {
                model: ModelOptions {
                    ard: args.ard,
                    class_amplitudes: args.class_amplitudes,
                },
                optimiser: OptimiserOptions {
                    selection: match args.select {
                        Select::Evidence => Selection::Evidence,
                        Select::Loo => Selection::LooPlugIn,
                    },
                    restarts: args.restarts,
                    ..Default::default()
                },
                theta,
                seed: args.seed,
                data: DataOptions {
                    subset: args.subset,
                    ..Default::default()
                },
                ..Default::default()
            };
            let starts = 1 + args.restarts;
            let max_iter = opts.optimiser.lbfgs.max_iter;
            let bar = super::progress((starts * max_iter) as u64, "optimising");
            if opts.theta.is_some() {
                bar.set_length(0);
            }
            let (mut gp, report) =
                GpClassifier::fit_observed(data.x.as_ref(), &y, c, &opts, par, &mut |e| {
                    bar.set_position((e.start * max_iter + e.evaluation) as u64);
                    bar.set_message(format!("log q {:.3}", e.logq));
                })
                .with_context(|| format!("training a GP on {}", args.features.display()))?;
            bar.finish_and_clear();
            gp.method = ProbabilityMethod::parse(&args.method, args.draws, args.seed, 10)?;
            let th = gp.hyper();
            let (amplitudes, length_scales) = gp.hyper_layout().parts(&th);
            eprintln!(
                "train: GP log q = {:.6}, final fit {} Newton steps, alpha = {}, beta = {}, {} evaluations over {} start(s){}",
                gp.logq(),
                gp.newton_steps(),
                exp_list(amplitudes),
                exp_list(length_scales),
                report.evaluations,
                report.starts.max(1),
                if report.message.is_empty() {
                    String::new()
                } else {
                    format!(" ({})", report.message)
                }
            );
            if let Some(loo) = &report.loo {
                eprintln!(
                    "train: LOO plug-in log-loss {:.5} at the evidence optimum ({}), {:.5} chosen; {} Laplace fits",
                    loo.start,
                    exp_list(&loo.evidence_theta),
                    loo.chosen,
                    loo.evaluations
                );
            }
            Model::Gp(Box::new(gp))
        }
        Kind::Svm => {
            let hyper = match &args.hyper {
                None => None,
                Some(h) if h.len() == 2 && h[0] > 0.0 && h[1] > 0.0 => Some((h[0], h[1])),
                Some(h) => bail!("--hyper for the SVM is `C,gamma` (both positive), got {h:?}"),
            };
            let svm = Svm::fit(
                data.x.as_ref(),
                &y,
                c,
                &SvmOptions {
                    hyper,
                    seed: args.seed,
                    folds: 5,
                },
            )
            .with_context(|| format!("training an SVM on {}", args.features.display()))?;
            eprintln!("train: SVM C = {}, gamma = {}", svm.c, svm.gamma);
            Model::Svm(svm)
        }
    };
    eprintln!("train: {:.3} s", t0.elapsed().as_secs_f64());
    SavedModel { classes, model }.save(&args.out)?;
    eprintln!("train: wrote {}", args.out.display());
    Ok(())
}
