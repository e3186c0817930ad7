//! The Gaussian-process classifier: hyper-parameters by L-BFGS on log q (with restarts and
//! warm-started Newton), the Laplace fit at the optimum, and predictions with uncertainty.
//! Two classes use the binary logistic model (the special case); more use the softmax one.

use crate::binary::{BinaryMode, find_mode_binary, gradient_binary, latent_binary, proba_binary};
use crate::error::{Result, invalid};
use crate::kernel::RbfKernel;
use crate::laplace::{
    LaplaceMode, NewtonOptions, ScaledGradient, factorize_scaled, find_mode_scaled,
    gradient_scaled, one_hot, unit_scales,
};
use crate::optimize::{LbfgsOptions, minimize_box};
use crate::predict::{ProbabilityMethod, class_probabilities, entropy, normal_draws};
use crate::predictor::{PredictPrecision, PredictiveFactors};
pub use crate::select::LooReport;
use crate::select::{Selection, loo_select};
use faer::{Mat, MatRef, Par};
use rand::{RngExt, SeedableRng};
use std::cell::RefCell;
use std::sync::{Arc, Mutex};

/// Settings of [`GpClassifier::fit`].
#[derive(Clone, Debug)]
pub struct GpOptions {
    /// One length-scale per feature (ARD) instead of one shared; without a `start`, optimised
    /// from the isotropic optimum.
    pub ard: bool,
    /// One amplitude per class (block c of the prior is α_c² exp(−½ Σ (x_k−x'_k)²/β_k²)) instead
    /// of one shared; the log-parameters are then `[log α_1 … log α_C, log β…]`, and without a
    /// `start` they are optimised from the isotropic optimum. Softmax model only (≥ 3 classes).
    pub class_amplitudes: bool,
    /// Fixed log-parameters, `[log α, log β…]` (or as `class_amplitudes` says): skip the
    /// optimisation.
    pub theta: Option<Vec<f64>>,
    /// Optimiser start (default: α = 1, β = median pairwise distance).
    pub start: Option<Vec<f64>>,
    /// Extra optimiser starts drawn at random (seeded) around the default start (for ARD,
    /// around the start of its isotropic stage).
    pub restarts: usize,
    /// Seed of every random choice (restarts, subset).
    pub seed: u64,
    /// Box on every log-parameter.
    pub bounds: (f64, f64),
    /// L-BFGS settings.
    pub lbfgs: LbfgsOptions,
    /// Newton settings of the final fit (the optimiser loosens `tol_f` to 1e-5).
    pub newton: NewtonOptions,
    /// Train on a seeded, class-stratified subset of this many points (the "subset of data"
    /// approximation for large training sets); `None` uses all points.
    pub subset: Option<usize>,
    /// Coarse-to-fine start: when there are at least 2·[`COARSE_MIN`] points and no `start`,
    /// the optimiser starts from the optimum on a seeded class-stratified quarter of the data
    /// (found the same way, recursively), which costs about 1/64 of an evaluation per
    /// evaluation and saves most of the far-from-optimum steps. The result is the optimum of
    /// the full data either way; only the path to it changes.
    pub coarse: bool,
    /// How the hyper-parameters are chosen: the evidence (default) or, from its optimum, the
    /// plug-in rule's leave-one-out log-loss ([`crate::select`]).
    pub selection: Selection,
    /// Largest number of Brent iterations of the LOO search (one Laplace fit each).
    pub loo_iterations: u64,
}

/// Smallest subset the coarse-to-fine start optimises on.
pub const COARSE_MIN: usize = 100;

impl Default for GpOptions {
    fn default() -> Self {
        Self {
            ard: false,
            class_amplitudes: false,
            theta: None,
            start: None,
            restarts: 0,
            seed: 0,
            bounds: (-10.0, 10.0),
            // log q needs no more than ~1e-8 relative accuracy for hyper-parameters (scipy's
            // L-BFGS-B default, which scikit-learn uses, stops at 2.2e-9).
            lbfgs: LbfgsOptions {
                ftol: 1e-8,
                ..LbfgsOptions::default()
            },
            newton: NewtonOptions::default(),
            subset: None,
            coarse: true,
            selection: Selection::Evidence,
            loo_iterations: 12,
        }
    }
}

/// One optimiser evaluation, reported to the observer of [`GpClassifier::fit_observed`].
#[derive(Clone, Debug)]
pub struct Evaluation {
    /// Which start (0 = the default one).
    pub start: usize,
    /// Evaluations so far in this start.
    pub evaluation: usize,
    /// log q at this evaluation (NaN when it failed).
    pub logq: f64,
    /// The log-parameters evaluated.
    pub theta: Vec<f64>,
    /// Newton steps so far, over all starts.
    pub newton_steps: usize,
}

/// What the optimiser did.
#[derive(Clone, Debug, Default)]
pub struct FitReport {
    /// log q at the returned hyper-parameters.
    pub logq: f64,
    /// Objective evaluations over all starts (each one a Newton mode search plus a gradient).
    pub evaluations: usize,
    /// Number of starts.
    pub starts: usize,
    /// Why the best start stopped.
    pub message: String,
    /// Gradient of log q at the optimum.
    pub grad: Vec<f64>,
    /// Newton steps over all evaluations (each step and each evaluation's mode costs one
    /// factorisation, (C + ⅓) n³ flops).
    pub newton_steps: usize,
    /// With [`Selection::LooPlugIn`]: the plug-in LOO log-loss at the ML-II optimum and at the
    /// chosen point, and the Laplace fits the search spent (also counted in `evaluations`).
    pub loo: Option<LooReport>,
}

/// Predictions at m test points.
#[derive(Clone, Debug)]
pub struct Prediction {
    /// Latent means (m×C; m×1 for the binary model, whose single latent is the log-odds of
    /// class 1).
    pub mean: Mat<f64>,
    /// Latent covariances (C×C, or 1×1 for the binary model), one per point.
    pub cov: Vec<Mat<f64>>,
    /// Class probabilities (m×C).
    pub proba: Mat<f64>,
    /// Predictive entropy of `proba`, in nats.
    pub entropy: Vec<f64>,
    /// Mean latent variance in the directions the likelihood can see: for the softmax model
    /// trace(PΣ*P)/(C−1) with P = I − 11ᵀ/C (adding a constant to every class changes no
    /// probability, and that direction keeps its prior variance), for the binary model Var\[f*\].
    /// Large values mean "far from the training data".
    pub latent_var: Vec<f64>,
}

/// What [`GpClassifier::predict_summary`] returns: [`Prediction`] without the covariances.
#[derive(Clone, Debug)]
pub struct Summary {
    /// Latent means (m×C; m×1 for the binary model).
    pub mean: Mat<f64>,
    /// Class probabilities (m×C).
    pub proba: Mat<f64>,
    /// Predictive entropy of `proba`, in nats.
    pub entropy: Vec<f64>,
    /// Latent contrast variance, as [`Prediction::latent_var`].
    pub latent_var: Vec<f64>,
}

enum Fitted {
    Multi {
        a: Mat<f64>,
        pred: PredictiveFactors,
    },
    Binary(BinaryMode),
}

/// Monte Carlo draws with the (draws, seed) they were generated for.
type CachedDraws = (usize, u64, Arc<Mat<f64>>);

/// A trained Laplace GP classifier.
pub struct GpClassifier {
    kernel: RbfKernel,
    /// Class scales s_c: block c of the prior is s_c·K (all 1 unless fitted with
    /// [`GpOptions::class_amplitudes`], when the kernel's own α is 1 and s_c = α_c²).
    scale: Vec<f64>,
    x: Mat<f64>,
    y: Vec<usize>,
    classes: usize,
    f_hat: Mat<f64>,
    fitted: Fitted,
    logq: f64,
    newton_steps: usize,
    prepared: crate::kernel::PreparedRows,
    /// Probability method used by [`crate::Classifier::predict_proba`].
    pub method: ProbabilityMethod,
    par: Par,
    /// The Monte Carlo draws of the last (draws, seed) asked for, so that predicting one view
    /// at a time does not regenerate them.
    draws: Mutex<Option<CachedDraws>>,
}

fn binary_targets(y: &[usize]) -> Vec<f64> {
    y.iter().map(|&l| if l == 1 { 1.0 } else { -1.0 }).collect()
}

/// Default start: α = 1 and β = median pairwise distance of (up to 200) training points.
pub fn default_theta(x: MatRef<'_, f64>, ard: bool) -> Vec<f64> {
    let n = x.nrows().min(200);
    let mut d = Vec::new();
    for i in 0..n {
        for j in 0..i {
            let s: f64 = (0..x.ncols())
                .map(|k| (x[(i, k)] - x[(j, k)]).powi(2))
                .sum();
            d.push(s.sqrt());
        }
    }
    d.sort_by(f64::total_cmp);
    let med = d
        .get(d.len() / 2)
        .copied()
        .filter(|v| *v > 0.0)
        .unwrap_or(1.0);
    let p = if ard { x.ncols() } else { 1 };
    let mut theta = vec![0.0];
    theta.extend(std::iter::repeat_n(med.ln(), p));
    theta
}

/// The optimiser's log-parameters as a kernel and class scales: `[log α, log β…]` with every
/// scale 1, or with `class_amplitudes` `[log α_1 … log α_C, log β…]` as a kernel of amplitude 1
/// and scales α_c².
pub fn split_hyper(
    theta: &[f64],
    classes: usize,
    class_amplitudes: bool,
    dim: usize,
) -> Result<(RbfKernel, Vec<f64>)> {
    if !class_amplitudes {
        let kernel = RbfKernel::from_theta(theta.to_vec(), dim)?;
        return Ok((kernel, unit_scales(classes)));
    }
    if classes < 3 {
        return Err(invalid(
            "one amplitude per class needs the softmax model (3 or more classes)",
        ));
    }
    if theta.len() <= classes {
        return Err(invalid(format!(
            "{classes} class log-amplitudes and the length-scales needed, got {} log-parameters",
            theta.len()
        )));
    }
    let mut kt = vec![0.0];
    kt.extend_from_slice(&theta[classes..]);
    let kernel = RbfKernel::from_theta(kt, dim)?;
    if theta[..classes].iter().any(|t| !t.is_finite()) {
        return Err(invalid("class log-amplitudes must be finite"));
    }
    let scale = theta[..classes].iter().map(|t| (2.0 * t).exp()).collect();
    Ok((kernel, scale))
}

/// How many leading log-parameters are amplitudes: one per class with `class_amplitudes`,
/// else one (the rest are length-scales).
pub fn amplitude_count(class_amplitudes: bool, classes: usize) -> usize {
    if class_amplitudes { classes } else { 1 }
}

/// An isotropic `[log α, log β]` laid out as `opts` asks: α copied to every class with
/// `class_amplitudes`, β to every feature with `ard`.
fn expand_hyper(iso: &[f64], classes: usize, dim: usize, opts: &GpOptions) -> Vec<f64> {
    let amplitudes = amplitude_count(opts.class_amplitudes, classes);
    let betas = if opts.ard { dim } else { 1 };
    let mut theta = vec![iso[0]; amplitudes];
    theta.extend(std::iter::repeat_n(iso[1], betas));
    theta
}

/// A seeded class-stratified subset of `m` row indices.
pub fn stratified_subset(y: &[usize], classes: usize, m: usize, seed: u64) -> Vec<usize> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut idx: Vec<usize> = (0..y.len()).collect();
    for i in (1..idx.len()).rev() {
        let j = rng.random_range(0..=i);
        idx.swap(i, j);
    }
    let n = y.len();
    let mut take = Vec::new();
    for c in 0..classes {
        let members: Vec<usize> = idx.iter().copied().filter(|&i| y[i] == c).collect();
        let quota = ((members.len() * m) as f64 / n as f64).round() as usize;
        take.extend(members.into_iter().take(quota.max(1)));
    }
    take.sort_unstable();
    take
}

impl GpClassifier {
    /// Fit to rows `x` with labels `y` in 0..classes.
    pub fn fit(
        x: MatRef<'_, f64>,
        y: &[usize],
        classes: usize,
        opts: &GpOptions,
        par: Par,
    ) -> Result<(Self, FitReport)> {
        Self::fit_observed(x, y, classes, opts, par, &mut |_| {})
    }

    /// [`GpClassifier::fit`], calling `observe` after every optimiser evaluation (for progress).
    pub fn fit_observed(
        x: MatRef<'_, f64>,
        y: &[usize],
        classes: usize,
        opts: &GpOptions,
        par: Par,
        observe: &mut dyn FnMut(&Evaluation),
    ) -> Result<(Self, FitReport)> {
        validate(x, y, classes)?;
        if let Some(m) = opts.subset.filter(|&m| m < x.nrows()) {
            let idx = stratified_subset(y, classes, m, opts.seed);
            tracing::info!(
                subset = idx.len(),
                of = x.nrows(),
                "subset-of-data approximation"
            );
            let xs = Mat::from_fn(idx.len(), x.ncols(), |i, j| x[(idx[i], j)]);
            let ys: Vec<usize> = idx.iter().map(|&i| y[i]).collect();
            let sub = GpOptions {
                subset: None,
                ..opts.clone()
            };
            return Self::fit_observed(xs.as_ref(), &ys, classes, &sub, par, observe);
        }
        let mut newton = opts.newton;
        newton.par = par;
        let (mut theta, mut report, mut warm) = match &opts.theta {
            Some(t) => (t.clone(), FitReport::default(), None),
            None => optimise(x, y, classes, opts, &newton, observe)?,
        };
        if opts.selection == Selection::LooPlugIn && opts.theta.is_none() {
            let mut count = 0;
            let newton_steps = report.newton_steps;
            let choice = loo_select(
                x,
                y,
                classes,
                opts.class_amplitudes,
                &theta,
                warm.take(),
                (opts.bounds, 0.02, opts.loo_iterations),
                &optimiser_newton(&newton),
                &mut |t, loo| {
                    count += 1;
                    observe(&Evaluation {
                        start: report.starts,
                        evaluation: count,
                        logq: f64::NAN,
                        theta: t.to_vec(),
                        newton_steps,
                    });
                    tracing::debug!(loo, "LOO evaluation");
                },
            )?;
            report.evaluations += choice.report.evaluations;
            report.loo = Some(choice.report);
            theta = choice.theta;
            warm = choice.warm;
        }
        let (kernel, scale) = split_hyper(&theta, classes, opts.class_amplitudes, x.ncols())?;
        let model = Self::fit_at(
            (kernel, scale),
            x.to_owned(),
            y.to_vec(),
            classes,
            warm,
            &newton,
        )?;
        report.logq = model.logq;
        report.newton_steps += model.newton_steps;
        Ok((model, report))
    }

    /// The Laplace fit at a given kernel (optionally warm-started from a latent mode f̂).
    pub fn at(
        kernel: RbfKernel,
        x: Mat<f64>,
        y: Vec<usize>,
        classes: usize,
        f_start: Option<&Mat<f64>>,
        newton: &NewtonOptions,
    ) -> Result<Self> {
        let warm = f_start.filter(|_| classes > 2).map(|f| {
            // a0 = y − softmax(f0) is K⁻¹ f at a mode; a good warm start for a nearby one.
            let pi = crate::laplace::softmax_rows(f.as_ref());
            &one_hot(&y, classes) - &pi
        });
        let scale = unit_scales(classes);
        Self::fit_at((kernel, scale), x, y, classes, warm, newton)
    }

    /// [`GpClassifier::at`] with class scales (block c of the prior is `scale[c]`·K) and
    /// Newton warm-started from a = K̃⁻¹f (softmax model only).
    fn fit_at(
        (kernel, scale): (RbfKernel, Vec<f64>),
        x: Mat<f64>,
        y: Vec<usize>,
        classes: usize,
        warm: Option<Mat<f64>>,
        newton: &NewtonOptions,
    ) -> Result<Self> {
        validate(x.as_ref(), &y, classes)?;
        kernel.check_dim(x.ncols())?;
        let par = newton.par;
        let k = kernel.gram(x.as_ref(), par);
        let (fitted, f_hat, logq, newton_steps) = if classes == 2 {
            if scale.iter().any(|&s| s != 1.0) {
                return Err(invalid("the binary model has one latent: no class scales"));
            }
            let m = find_mode_binary(k.as_ref(), &binary_targets(&y), newton)?;
            let f = Mat::from_fn(m.f.len(), 1, |i, _| m.f[i]);
            let (lq, it) = (m.logq, m.iterations);
            (Fitted::Binary(m), f, lq, it)
        } else {
            let mut m = find_mode_scaled(
                k.as_ref(),
                &scale,
                &y,
                classes,
                warm.as_ref().map(|a| a.as_ref()),
                newton,
            )?;
            let factors = m.factors.take().expect("factors at the mode");
            let pred =
                PredictiveFactors::new_scaled(factors, PredictPrecision::default(), scale.clone());
            (Fitted::Multi { a: m.a, pred }, m.f, m.logq, m.iterations)
        };
        let prepared = kernel.prepare(x.as_ref());
        Ok(Self {
            kernel,
            scale,
            x,
            y,
            classes,
            f_hat,
            fitted,
            logq,
            newton_steps,
            prepared,
            method: ProbabilityMethod::default(),
            par,
            draws: Mutex::new(None),
        })
    }

    /// The kernel (of amplitude 1 when fitted with one amplitude per class; see
    /// [`GpClassifier::class_scale`]).
    pub fn kernel(&self) -> &RbfKernel {
        &self.kernel
    }
    /// Class scales s_c (block c of the prior is s_c·K): all 1 for the shared kernel, α_c²
    /// with one amplitude per class.
    pub fn class_scale(&self) -> &[f64] {
        &self.scale
    }
    /// Whether the classes have their own amplitudes.
    pub fn has_class_amplitudes(&self) -> bool {
        self.scale.iter().any(|&s| s != 1.0)
    }
    /// The fitted log-parameters in the layout of [`GpOptions::theta`]: `[log α, log β…]`, or
    /// `[log α_1 … log α_C, log β…]` with class amplitudes.
    pub fn hyper(&self) -> Vec<f64> {
        if !self.has_class_amplitudes() {
            return self.kernel.theta.clone();
        }
        let base = self.kernel.theta[0];
        let mut t: Vec<f64> = self.scale.iter().map(|s| 0.5 * s.ln() + base).collect();
        t.extend_from_slice(&self.kernel.theta[1..]);
        t
    }
    /// Training rows.
    pub fn train_x(&self) -> MatRef<'_, f64> {
        self.x.as_ref()
    }
    /// Training labels.
    pub fn train_y(&self) -> &[usize] {
        &self.y
    }
    /// Number of classes.
    pub fn classes(&self) -> usize {
        self.classes
    }
    /// The latent mode f̂ (n×C, or n×1 for two classes).
    pub fn f_hat(&self) -> &Mat<f64> {
        &self.f_hat
    }
    /// Newton steps of the final Laplace fit (0 when rebuilt from a stored mode).
    pub fn newton_steps(&self) -> usize {
        self.newton_steps
    }
    /// log q at the fitted hyper-parameters.
    pub fn logq(&self) -> f64 {
        self.logq
    }

    /// Store the matrices used for prediction in `precision` (see [`PredictPrecision`]; the
    /// binary model has nothing to convert).
    pub fn with_predict_precision(mut self, precision: PredictPrecision) -> Self {
        if let Fitted::Multi { a, pred } = self.fitted {
            let pred = pred.with_precision(precision, self.par);
            self.fitted = Fitted::Multi { a, pred };
        }
        self
    }

    /// Seeded standard-normal draws for Monte Carlo, generated once per (draws, seed).
    fn cached_draws(&self, draws: usize, seed: u64) -> Arc<Mat<f64>> {
        let mut slot = self.draws.lock().unwrap_or_else(|e| e.into_inner());
        if let Some((d, s, z)) = slot.as_ref()
            && *d == draws
            && *s == seed
            && z.ncols() == self.classes
        {
            return Arc::clone(z);
        }
        let z = Arc::new(normal_draws(draws, self.classes, seed));
        *slot = Some((draws, seed, Arc::clone(&z)));
        z
    }

    fn check_features(&self, z: MatRef<'_, f64>) -> Result<()> {
        if z.ncols() != self.x.ncols() {
            return Err(invalid(format!(
                "model expects {} features, got {}",
                self.x.ncols(),
                z.ncols()
            )));
        }
        Ok(())
    }

    /// Probabilities, entropy and latent (contrast) variance at the rows of `z` — what the
    /// sorting policies use — without the full C×C covariances when `method` does not need
    /// them. With [`ProbabilityMethod::PlugIn`] a view costs O(n d) for the mean and one
    /// triangular quadratic form (n² flops) for the variance, instead of 3C n² for Σ*;
    /// the other methods fall back to [`GpClassifier::predict`]. The numbers are those of
    /// `predict` up to rounding.
    pub fn predict_summary(
        &self,
        z: MatRef<'_, f64>,
        method: ProbabilityMethod,
    ) -> Result<Summary> {
        let (Fitted::Multi { a, pred }, ProbabilityMethod::PlugIn) = (&self.fitted, method) else {
            let p = self.predict(z, method)?;
            return Ok(Summary {
                mean: p.mean,
                proba: p.proba,
                entropy: p.entropy,
                latent_var: p.latent_var,
            });
        };
        self.check_features(z)?;
        let ks = self.kernel.cross_prepared(&self.prepared, z, self.par);
        let (mean, latent_var) = pred.mean_and_contrast_variance(
            ks.as_ref(),
            self.kernel.variance(),
            a.as_ref(),
            self.par,
        );
        let c = self.classes;
        let mut proba = Mat::<f64>::zeros(z.nrows(), c);
        let mut entropies = Vec::with_capacity(z.nrows());
        for j in 0..z.nrows() {
            let mu: Vec<f64> = (0..c).map(|k| mean[(j, k)]).collect();
            let p = crate::likelihood::softmax(&mu);
            entropies.push(entropy(&p));
            for k in 0..c {
                proba[(j, k)] = p[k];
            }
        }
        Ok(Summary {
            mean,
            proba,
            entropy: entropies,
            latent_var,
        })
    }

    /// Latent moments and class probabilities at the rows of `z` by `method`. Predicting many
    /// views in one call costs one GEMM over the batch (see [`crate::predictor`]).
    pub fn predict(&self, z: MatRef<'_, f64>, method: ProbabilityMethod) -> Result<Prediction> {
        self.check_features(z)?;
        let ks = self.kernel.cross_prepared(&self.prepared, z, self.par);
        let m = z.nrows();
        let c = self.classes;
        let mut proba = Mat::<f64>::zeros(m, c);
        let (mean, cov) = match &self.fitted {
            Fitted::Binary(bm) => {
                let (mu, var) = latent_binary(ks.as_ref(), self.kernel.variance(), bm, self.par);
                let nodes = match method {
                    ProbabilityMethod::GaussHermite { nodes } => nodes,
                    _ => 64,
                };
                for j in 0..m {
                    let p1 = match method {
                        ProbabilityMethod::PlugIn => crate::likelihood::sigmoid(mu[j]),
                        _ => proba_binary(mu[j], var[j], nodes)?,
                    };
                    proba[(j, 0)] = 1.0 - p1;
                    proba[(j, 1)] = p1;
                }
                let mean = Mat::from_fn(m, 1, |j, _| mu[j]);
                let cov = var.iter().map(|&v| Mat::from_fn(1, 1, |_, _| v)).collect();
                (mean, cov)
            }
            Fitted::Multi { a, pred } => {
                let (mean, cov) =
                    pred.moments(ks.as_ref(), self.kernel.variance(), a.as_ref(), self.par);
                let draws = match method {
                    ProbabilityMethod::MonteCarlo { draws, seed } => {
                        Some(self.cached_draws(draws, seed))
                    }
                    _ => None,
                };
                for j in 0..m {
                    let mu: Vec<f64> = (0..c).map(|k| mean[(j, k)]).collect();
                    let p = class_probabilities(&mu, cov[j].as_ref(), method, draws.as_deref())?;
                    for k in 0..c {
                        proba[(j, k)] = p[k];
                    }
                }
                (mean, cov)
            }
        };
        let entropy = (0..m)
            .map(|j| entropy(&(0..c).map(|k| proba[(j, k)]).collect::<Vec<_>>()))
            .collect();
        let latent_var = cov.iter().map(contrast_variance).collect();
        Ok(Prediction {
            mean,
            cov,
            proba,
            entropy,
            latent_var,
        })
    }
}

/// trace(PΣP)/(C−1), P = I − 11ᵀ/C; Σ itself for a 1×1 covariance.
fn contrast_variance(s: &Mat<f64>) -> f64 {
    let c = s.nrows();
    if c == 1 {
        return s[(0, 0)];
    }
    let trace: f64 = (0..c).map(|k| s[(k, k)]).sum();
    let total: f64 = (0..c)
        .flat_map(|a| (0..c).map(move |b| (a, b)))
        .map(|(a, b)| s[(a, b)])
        .sum();
    (trace - total / c as f64) / (c - 1) as f64
}

fn validate(x: MatRef<'_, f64>, y: &[usize], classes: usize) -> Result<()> {
    if x.nrows() != y.len() || x.nrows() == 0 {
        return Err(invalid(format!(
            "{} rows but {} labels",
            x.nrows(),
            y.len()
        )));
    }
    if classes < 2 {
        return Err(invalid("need at least two classes"));
    }
    if let Some(&l) = y.iter().find(|&&l| l >= classes) {
        return Err(invalid(format!("label {l} out of range 0..{classes}")));
    }
    if (0..x.ncols()).any(|j| x.col(j).iter().any(|v| !v.is_finite())) {
        return Err(invalid("features must be finite"));
    }
    Ok(())
}

/// One Laplace fit of the softmax model at the log-parameters `theta` (laid out as
/// `class_amplitudes` says), warm-started from a = `warm`, and the gradient of log q there:
/// one evaluation of the optimiser or of the LOO search. The mode keeps f̂, â, π̂ and log q;
/// its factors are consumed by the gradient.
pub(crate) fn softmax_evaluation(
    x: MatRef<'_, f64>,
    y: &[usize],
    classes: usize,
    (theta, class_amplitudes): (&[f64], bool),
    warm: Option<MatRef<'_, f64>>,
    newton: &NewtonOptions,
) -> Result<(LaplaceMode, ScaledGradient)> {
    let (kernel, scale) = split_hyper(theta, classes, class_amplitudes, x.ncols())?;
    let k = kernel.gram(x, newton.par);
    let mut m = find_mode_scaled(k.as_ref(), &scale, y, classes, warm, newton)?;
    let g = gradient_scaled(x, &kernel, k.as_ref(), &scale, &mut m, newton.par)?;
    Ok((m, g))
}

/// The Newton settings of the evaluations before the final fit (looser in f: the
/// hyper-parameters need no more).
fn optimiser_newton(newton: &NewtonOptions) -> NewtonOptions {
    NewtonOptions {
        tol_f: newton.tol_f.max(1e-5),
        ..*newton
    }
}

/// −log q and its gradient at θ, warm-starting Newton from the previous evaluation.
#[allow(clippy::too_many_arguments)]
fn objective(
    x: MatRef<'_, f64>,
    y: &[usize],
    classes: usize,
    theta: &[f64],
    class_amplitudes: bool,
    warm: &RefCell<Option<Mat<f64>>>,
    newton: &NewtonOptions,
    steps: &mut usize,
) -> Result<(f64, Vec<f64>)> {
    let (lq, g) = if classes == 2 {
        let (kernel, _) = split_hyper(theta, classes, class_amplitudes, x.ncols())?;
        let k = kernel.gram(x, newton.par);
        let m = find_mode_binary(k.as_ref(), &binary_targets(y), newton)?;
        *steps += m.iterations;
        (
            m.logq,
            gradient_binary(x, &kernel, k.as_ref(), &m, newton.par),
        )
    } else {
        let start = warm.borrow();
        let (m, sg) = softmax_evaluation(
            x,
            y,
            classes,
            (theta, class_amplitudes),
            start.as_ref().map(|a| a.as_ref()),
            newton,
        )?;
        drop(start);
        *steps += m.iterations;
        let iterations = m.iterations;
        let g = if class_amplitudes {
            // The kernel's own log α is fixed at 0; each class has its own.
            let mut g = sg.class_log_amplitude;
            g.extend_from_slice(&sg.kernel[1..]);
            g
        } else {
            sg.kernel
        };
        *warm.borrow_mut() = Some(m.a);
        tracing::debug!(iterations, "Newton steps");
        (m.logq, g)
    };
    tracing::debug!(?theta, logq = lq, "objective");
    Ok((-lq, g.into_iter().map(|v| -v).collect()))
}

/// The best start so far: θ, −log q, gradient, stop message and the last â (warm start).
type BestStart = (Vec<f64>, f64, Vec<f64>, &'static str, Option<Mat<f64>>);

fn optimise(
    x: MatRef<'_, f64>,
    y: &[usize],
    classes: usize,
    opts: &GpOptions,
    newton: &NewtonOptions,
    observe: &mut dyn FnMut(&Evaluation),
) -> Result<(Vec<f64>, FitReport, Option<Mat<f64>>)> {
    let mut lbfgs = opts.lbfgs.clone();
    // ARD and class amplitudes start from the isotropic optimum (`isotropic_start`), unless
    // given a start.
    let staged = opts.start.is_none() && (opts.ard || opts.class_amplitudes);
    // The isotropic stage: its evaluations, Newton steps and last â.
    let mut before = (0, 0, None);
    let t0 = match &opts.start {
        Some(t) => {
            split_hyper(t, classes, opts.class_amplitudes, x.ncols())?;
            t.clone()
        }
        None if staged => {
            let (t, report, warm) = isotropic_start(x, y, classes, opts, newton, observe)?;
            lbfgs.first_step = lbfgs.first_step.min(0.25);
            before = (report.evaluations, report.newton_steps, warm);
            t
        }
        None if opts.coarse && x.nrows() >= 2 * COARSE_MIN => {
            let t = coarse_start(x, y, classes, opts, newton)?;
            // Close to the optimum: a unit first step would overshoot.
            lbfgs.first_step = lbfgs.first_step.min(0.25);
            t
        }
        None => default_theta(x, opts.ard),
    };
    let mut starts = vec![t0.clone()];
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(opts.seed);
    // An ARD fit spends its restarts in the isotropic stage: a random jump in hundreds of
    // length-scales lands in the poor optima that stage exists to avoid (and one with class
    // amplitudes, whose start is the isotropic optimum too).
    let restarts = if staged { 0 } else { opts.restarts };
    for _ in 0..restarts {
        starts.push(t0.iter().map(|v| v + rng.random_range(-2.0..2.0)).collect());
    }
    let p = t0.len();
    let lo = vec![opts.bounds.0; p];
    let hi = vec![opts.bounds.1; p];
    let loose = optimiser_newton(newton);
    let mut best: Option<BestStart> = None;
    let (mut evaluations, mut newton_steps, mut warm_first) = before;
    for (s, start) in starts.iter().enumerate() {
        // Only the first start begins where the isotropic stage ended.
        let warm = RefCell::new(warm_first.take());
        let mut count = 0;
        let res = minimize_box(
            |t| {
                let r = objective(
                    x,
                    y,
                    classes,
                    t,
                    opts.class_amplitudes,
                    &warm,
                    &loose,
                    &mut newton_steps,
                );
                count += 1;
                observe(&Evaluation {
                    start: s,
                    evaluation: count,
                    logq: r.as_ref().map_or(f64::NAN, |v| -v.0),
                    theta: t.to_vec(),
                    newton_steps,
                });
                r
            },
            start,
            &lo,
            &hi,
            &lbfgs,
        );
        match res {
            Ok(m) => {
                evaluations += m.evaluations;
                tracing::info!(
                    start = s,
                    logq = -m.fx,
                    evaluations = m.evaluations,
                    message = m.message,
                    "optimiser start done"
                );
                if best.as_ref().is_none_or(|b| m.fx < b.1) {
                    // The last evaluation is (almost always) the accepted minimiser; its â
                    // warm-starts the final fit (find_mode falls back to f = 0 if it is worse).
                    best = Some((m.x, m.fx, m.grad, m.message, warm.into_inner()));
                }
            }
            Err(e) => tracing::warn!(start = s, "optimiser start failed: {e}"),
        }
    }
    let (theta, fx, grad, message, warm) =
        best.ok_or_else(|| invalid("every optimiser start failed"))?;
    Ok((
        theta,
        FitReport {
            logq: -fx,
            evaluations,
            starts: starts.len(),
            message: message.to_string(),
            grad: grad.into_iter().map(|v| -v).collect(),
            newton_steps,
            loo: None,
        },
        warm,
    ))
}

/// The start of an ARD fit or one with class amplitudes: the isotropic optimum (found as an
/// isotropic fit would find it, coarse start and restarts included), its one length-scale
/// copied to every dimension and its one amplitude to every class. ARD's own
/// likelihood surface is full of poor optima where most dimensions are switched off (β at its
/// bound), and a start from the default or from a small subset falls into one (n = 1600:
/// log q = −359.7 against the isotropic −243.1); from the isotropic optimum L-BFGS can only
/// climb.
fn isotropic_start(
    x: MatRef<'_, f64>,
    y: &[usize],
    classes: usize,
    opts: &GpOptions,
    newton: &NewtonOptions,
    observe: &mut dyn FnMut(&Evaluation),
) -> Result<(Vec<f64>, FitReport, Option<Mat<f64>>)> {
    let iso = GpOptions {
        ard: false,
        class_amplitudes: false,
        ..opts.clone()
    };
    let (t, report, warm) = optimise(x, y, classes, &iso, newton, observe)?;
    tracing::info!(
        logq = report.logq,
        evaluations = report.evaluations,
        alpha = t[0].exp(),
        beta = t[1].exp(),
        "isotropic start"
    );
    Ok((expand_hyper(&t, classes, x.ncols(), opts), report, warm))
}

/// The optimum on a class-stratified quarter of the data (recursively coarse-started).
fn coarse_start(
    x: MatRef<'_, f64>,
    y: &[usize],
    classes: usize,
    opts: &GpOptions,
    newton: &NewtonOptions,
) -> Result<Vec<f64>> {
    let m = (x.nrows() / 4).max(COARSE_MIN);
    let idx = stratified_subset(y, classes, m, opts.seed ^ 0xC0A5E);
    let xs = Mat::from_fn(idx.len(), x.ncols(), |i, j| x[(idx[i], j)]);
    let ys: Vec<usize> = idx.iter().map(|&i| y[i]).collect();
    let sub = GpOptions {
        restarts: 0,
        ..opts.clone()
    };
    match optimise(xs.as_ref(), &ys, classes, &sub, newton, &mut |_| {}) {
        Ok((t, report, _)) => {
            tracing::info!(
                subset = idx.len(),
                evaluations = report.evaluations,
                logq = report.logq,
                "coarse start"
            );
            Ok(t)
        }
        Err(e) => {
            tracing::warn!("coarse start failed ({e}); using the default start");
            Ok(default_theta(x, opts.ard))
        }
    }
}

impl GpClassifier {
    /// Recompute the factors from a stored mode (used when loading a model file).
    /// `scale` are the class scales ([`GpClassifier::class_scale`]).
    pub fn from_mode(
        kernel: RbfKernel,
        scale: Vec<f64>,
        x: Mat<f64>,
        y: Vec<usize>,
        classes: usize,
        f_hat: Mat<f64>,
        par: Par,
    ) -> Result<Self> {
        validate(x.as_ref(), &y, classes)?;
        kernel.check_dim(x.ncols())?;
        crate::laplace::check_scales(&scale, classes)?;
        let newton = NewtonOptions {
            par,
            ..Default::default()
        };
        let expect = if classes == 2 { 1 } else { classes };
        if f_hat.nrows() != x.nrows() || f_hat.ncols() != expect {
            return Err(invalid("stored mode does not match the training data"));
        }
        if classes == 2 {
            // The binary fit is cheap (one factorisation per step); refit from scratch.
            return Self::fit_at((kernel, scale), x, y, classes, None, &newton);
        }
        let k = kernel.gram(x.as_ref(), par);
        let pi = crate::laplace::softmax_rows(f_hat.as_ref());
        let factors = factorize_scaled(k.as_ref(), &scale, pi.as_ref(), par)?;
        drop(k);
        let a = &one_hot(&y, classes) - &pi;
        let logq = crate::laplace::psi(f_hat.as_ref(), a.as_ref(), &y)
            - factors.sum_z
            - factors.sum_log_diag_m;
        let pred =
            PredictiveFactors::new_scaled(factors, PredictPrecision::default(), scale.clone());
        let prepared = kernel.prepare(x.as_ref());
        Ok(Self {
            kernel,
            scale,
            x,
            y,
            classes,
            f_hat,
            fitted: Fitted::Multi { a, pred },
            logq,
            newton_steps: 0,
            prepared,
            method: ProbabilityMethod::default(),
            par,
            draws: Mutex::new(None),
        })
    }
}
