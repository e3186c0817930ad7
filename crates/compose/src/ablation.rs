//! The ablations that decide the design: which encoder, how many codebook words, an isotropic
//! or an ARD kernel. Each variant learns its own codebook (when its size differs), encodes,
//! trains the GP (hyper-parameters by evidence, as the main model) and the SVM (C and γ by
//! cross-validation), and is scored on every unseen test view, exactly as the main models are.
//!
//! To keep `gpsort demo` within its time budget the variants train on a fixed, named subset
//! of the training views (every other view of each instance in the full study); the subset and the
//! test views are the same for every variant, so the comparison is like for like.

use std::time::{Duration, Instant};

use gpsort_classify::hyper::HyperLayout;
use gpsort_classify::{GpOptions, Mat, Model, ModelOptions, OptimiserOptions, SvmOptions};
use gpsort_features::{Codebook, Encoder};
use gpsort_sort::stats::Interval;

use crate::progress::Progress;
use crate::recognition::{Evaluation, evaluate_views};
use crate::study::{self, Result, StudyConfig, Views, at};
use crate::training::{self, ViewDescriptors};

/// Which design choice a variant changes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Group {
    /// The Bag-of-Words encoder.
    Encoder,
    /// The number of codebook words.
    CodebookSize,
    /// One length-scale, or one per feature.
    Kernel,
    /// Bag-of-Words alone, or with the view's global shape.
    Descriptor,
}

impl Group {
    /// Name in tables.
    pub fn name(self) -> &'static str {
        match self {
            Group::Encoder => "encoder",
            Group::CodebookSize => "codebook size",
            Group::Kernel => "kernel",
            Group::Descriptor => "descriptor",
        }
    }
}

/// One variant of the main design.
#[derive(Clone, Debug)]
pub struct Variant {
    /// What it changes.
    pub group: Group,
    /// Codebook words.
    pub k: usize,
    /// Encoder.
    pub encoder: Encoder,
    /// ARD kernel for the GP.
    pub ard: bool,
    /// Codes end with the view's shape.
    pub shape: bool,
}

impl Variant {
    /// Short description, e.g. "llc-max, k = 256, isotropic" or "hard-max + shape, …".
    pub fn label(&self) -> String {
        format!(
            "{}{}, k = {}, {}",
            self.encoder,
            if self.shape { " + shape" } else { "" },
            self.k,
            if self.ard { "ARD" } else { "isotropic" }
        )
    }
}

/// Scores of one classifier on the unseen test views.
#[derive(Clone, Debug)]
pub struct Scores {
    /// Accuracy with a Wilson interval.
    pub accuracy: Interval,
    /// Log-loss.
    pub log_loss: f64,
    /// Expected calibration error (15 bins).
    pub ece: f64,
}

impl Scores {
    fn of(e: &Evaluation) -> Self {
        Scores {
            accuracy: e.accuracy,
            log_loss: e.metrics.log_loss,
            ece: e.metrics.ece,
        }
    }
}

/// How one variant did.
#[derive(Clone, Debug)]
pub struct Outcome {
    /// The variant.
    pub variant: Variant,
    /// The GP's scores.
    pub gp: Scores,
    /// The SVM's scores (`None` for kernel variants, which only concern the GP).
    pub svm: Option<Scores>,
    /// Time to train the GP, hyper-parameters included.
    pub gp_took: Duration,
}

/// The variants: the main models' design (first) and one change at a time.
pub fn variants(cfg: &StudyConfig) -> Vec<Variant> {
    let base = Variant {
        group: Group::Encoder,
        k: cfg.codebook_k,
        encoder: cfg.encoder,
        ard: false,
        shape: cfg.shape,
    };
    let mut out = Vec::new();
    let others = ["hard-max", "hard-sum", "hard-sqrt", "llc-max", "llc-sum"]
        .map(|name| name.parse::<Encoder>().expect("the encoders' own names"))
        .into_iter()
        .filter(|e| e.to_string() != base.encoder.to_string());
    for encoder in std::iter::once(base.encoder).chain(others) {
        out.push(Variant {
            encoder,
            ..base.clone()
        });
    }
    for k in [64, 128, 512] {
        out.push(Variant {
            group: Group::CodebookSize,
            k,
            ..base.clone()
        });
    }
    out.push(Variant {
        group: Group::Kernel,
        ard: true,
        ..base.clone()
    });
    out.push(Variant {
        group: Group::Descriptor,
        shape: !base.shape,
        ..base
    });
    out
}

/// The training views the ablations use: every other view of each instance (every other
/// turntable step, every other view around a resting pose, every other heap view) when there are more than
/// `max_views` views, all of them otherwise. Returns the subset and its description.
pub fn training_subset(
    train: &[ViewDescriptors],
    max_views: usize,
) -> (Vec<ViewDescriptors>, String) {
    if train.len() <= max_views {
        return (
            train.to_vec(),
            format!("all {} training views", train.len()),
        );
    }
    let subset: Vec<ViewDescriptors> = train.iter().filter(|v| v.view % 2 == 0).cloned().collect();
    let what = format!(
        "{} of the {} training views (every other view of each instance)",
        subset.len(),
        train.len()
    );
    (subset, what)
}

/// Train and score every variant. `main_codebook` is reused by the variants of its size.
pub fn run(
    cfg: &StudyConfig,
    views: &Views,
    train: &[ViewDescriptors],
    main_codebook: &Codebook,
    progress: &dyn Progress,
) -> Result<Vec<Outcome>> {
    let names = study::classes();
    let ytr = training::labels(train, &names).map_err(at("labels"))?;
    let yte = training::labels(&views.test, &names).map_err(at("labels"))?;
    let all = variants(cfg);
    let bar = progress.stage(all.len() as u64, "ablations");
    let mut codebooks: Vec<Codebook> = vec![main_codebook.clone()];
    let mut iso_theta: Option<Vec<f64>> = None;
    let mut out = Vec::with_capacity(all.len());
    for v in all {
        let codebook = match codebooks.iter().find(|c| c.k() == v.k) {
            Some(c) => c.clone(),
            None => {
                let c = cfg.learn_codebook(train, v.k).map_err(at("codebook"))?;
                codebooks.push(c.clone());
                c
            }
        };
        let xtr = training::codes(train, &codebook, v.encoder, v.shape).map_err(at("encoding"))?;
        let xte =
            training::codes(&views.test, &codebook, v.encoder, v.shape).map_err(at("encoding"))?;
        let t = Instant::now();
        let gp_opts = GpOptions {
            model: ModelOptions {
                ard: v.ard,
                ..ModelOptions::default()
            },
            optimiser: OptimiserOptions {
                // ARD starts from the isotropic optimum of the same codes: one β per feature.
                start: if v.ard {
                    iso_theta.as_ref().map(|th| {
                        HyperLayout::new(names.names.len(), xtr.ncols(), true, false).expand(th)
                    })
                } else {
                    None
                },
                ..OptimiserOptions::default()
            },
            seed: cfg.seed,
            ..GpOptions::default()
        };
        let gp = training::fit_gp(&xtr, &ytr, &names, &gp_opts).map_err(at("GP"))?;
        let gp_took = t.elapsed();
        if !v.ard
            && v.k == cfg.codebook_k
            && v.encoder == cfg.encoder
            && v.shape == cfg.shape
            && let Model::Gp(g) = &gp.model
        {
            iso_theta = Some(g.hyper());
        }
        let gp_eval = score(&gp, &xte, &yte, &views.test)?;
        let svm = if v.group == Group::Kernel {
            None
        } else {
            let opts = SvmOptions {
                seed: cfg.seed,
                ..SvmOptions::default()
            };
            let m = training::fit_svm(&xtr, &ytr, &names, &opts).map_err(at("SVM"))?;
            Some(score(&m, &xte, &yte, &views.test)?)
        };
        out.push(Outcome {
            variant: v,
            gp: gp_eval,
            svm,
            gp_took,
        });
        bar.step();
    }
    drop(bar);
    Ok(out)
}

fn score(
    model: &gpsort_classify::SavedModel,
    x: &Mat<f64>,
    y: &[usize],
    views: &[ViewDescriptors],
) -> Result<Scores> {
    let e = evaluate_views(model, x.as_ref(), y, views).map_err(at("scoring"))?;
    Ok(Scores::of(&e))
}
