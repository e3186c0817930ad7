//! The Gaussian-process classifier: hyper-parameters by L-BFGS on log q (with restarts and
//! warm-started Newton), the Laplace fit at the optimum, and predictions with uncertainty.
//! The Laplace inference — binary logistic for two classes (the special case), softmax for more —
//! is chosen by [`crate::inference::for_classes`]; this module only sees its interface.

use crate::error::{Result, invalid};
use crate::hyper::HyperLayout;
pub use crate::hyper::split_hyper;
use crate::inference::{Inference, Mode, Posterior, for_classes};
use crate::kernel::RbfKernel;
use crate::laplace::{NewtonOptions, unit_scales};
use crate::optimize::minimize_box;
pub use crate::options::{COARSE_MIN, DataOptions, GpOptions, ModelOptions, OptimiserOptions};
use crate::predict::{ProbabilityMethod, entropy, normal_draws};
use crate::predictor::PredictPrecision;
pub use crate::select::LooReport;
use crate::select::{Selection, loo_select};
use faer::{Mat, MatRef, Par};
use rand::{RngExt, SeedableRng};
use std::cell::RefCell;
use std::sync::{Arc, Mutex};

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
    /// What prediction needs, from the inference the classes called for.
    posterior: Box<dyn Posterior>,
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
        if let Some(m) = opts.data.subset.filter(|&m| m < x.nrows()) {
            let idx = stratified_subset(y, classes, m, opts.seed);
            tracing::info!(
                subset = idx.len(),
                of = x.nrows(),
                "subset-of-data approximation"
            );
            let xs = Mat::from_fn(idx.len(), x.ncols(), |i, j| x[(idx[i], j)]);
            let ys: Vec<usize> = idx.iter().map(|&i| y[i]).collect();
            let mut sub = opts.clone();
            sub.data.subset = None;
            return Self::fit_observed(xs.as_ref(), &ys, classes, &sub, par, observe);
        }
        let mut newton = opts.newton;
        newton.par = par;
        let (mut theta, mut report, mut warm) = match &opts.theta {
            Some(t) => (t.clone(), FitReport::default(), None),
            None => optimise(x, y, classes, opts, &newton, observe)?,
        };
        if opts.optimiser.selection == Selection::LooPlugIn && opts.theta.is_none() {
            let mut count = 0;
            let newton_steps = report.newton_steps;
            let choice = loo_select(
                x,
                y,
                classes,
                opts.model.class_amplitudes,
                &theta,
                warm.take(),
                (opts.optimiser.bounds, 0.02, opts.optimiser.loo_iterations),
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
        let (kernel, scale) = split_hyper(&theta, classes, opts.model.class_amplitudes, x.ncols())?;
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
        let warm = f_start.and_then(|f| for_classes(&y, classes).warm_start(f.as_ref()));
        let scale = unit_scales(classes);
        Self::fit_at((kernel, scale), x, y, classes, warm, newton)
    }

    /// [`GpClassifier::at`] with class scales (block c of the prior is `scale[c]`·K) and
    /// Newton warm-started from a = K̃⁻¹f (where the inference uses one).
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
        let mode = for_classes(&y, classes).find_mode(
            k.as_ref(),
            &scale,
            warm.as_ref().map(|a| a.as_ref()),
            newton,
        )?;
        drop(k);
        Ok(Self::at_mode((kernel, scale), x, y, classes, mode, par))
    }

    /// The classifier of a Laplace fit.
    fn at_mode(
        (kernel, scale): (RbfKernel, Vec<f64>),
        x: Mat<f64>,
        y: Vec<usize>,
        classes: usize,
        mode: Box<dyn Mode>,
        par: Par,
    ) -> Self {
        let (logq, newton_steps) = (mode.logq(), mode.iterations());
        let (f_hat, posterior) = mode.into_posterior(&scale);
        let prepared = kernel.prepare(x.as_ref());
        Self {
            kernel,
            scale,
            x,
            y,
            classes,
            f_hat,
            posterior,
            logq,
            newton_steps,
            prepared,
            method: ProbabilityMethod::default(),
            par,
            draws: Mutex::new(None),
        }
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
        self.hyper_layout().join(&self.kernel, &self.scale)
    }
    /// The layout of [`GpClassifier::hyper`].
    pub fn hyper_layout(&self) -> HyperLayout {
        HyperLayout::new(
            self.classes,
            self.x.ncols(),
            self.kernel.is_ard(),
            self.has_class_amplitudes(),
        )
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
        self.posterior = self.posterior.with_precision(precision, self.par);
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
        if method != ProbabilityMethod::PlugIn {
            let p = self.predict(z, method)?;
            return Ok(Summary {
                mean: p.mean,
                proba: p.proba,
                entropy: p.entropy,
                latent_var: p.latent_var,
            });
        }
        self.check_features(z)?;
        let ks = self.kernel.cross_prepared(&self.prepared, z, self.par);
        let (mean, proba, latent_var) =
            self.posterior
                .plug_in(ks.as_ref(), self.kernel.variance(), self.par);
        Ok(Summary {
            mean,
            entropy: row_entropies(&proba),
            proba,
            latent_var,
        })
    }

    /// Latent moments and class probabilities at the rows of `z` by `method`. Predicting many
    /// views in one call costs one GEMM over the batch (see [`crate::predictor`]).
    pub fn predict(&self, z: MatRef<'_, f64>, method: ProbabilityMethod) -> Result<Prediction> {
        self.check_features(z)?;
        let ks = self.kernel.cross_prepared(&self.prepared, z, self.par);
        let (mean, cov) = self
            .posterior
            .moments(ks.as_ref(), self.kernel.variance(), self.par);
        let proba = self
            .posterior
            .probabilities(mean.as_ref(), &cov, method, &|draws, seed| {
                self.cached_draws(draws, seed)
            })?;
        let entropy = row_entropies(&proba);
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

/// Predictive entropy of every row of `proba`.
fn row_entropies(proba: &Mat<f64>) -> Vec<f64> {
    (0..proba.nrows())
        .map(|j| {
            entropy(
                &(0..proba.ncols())
                    .map(|k| proba[(j, k)])
                    .collect::<Vec<_>>(),
            )
        })
        .collect()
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
    (inference, classes): (&dyn Inference, usize),
    theta: &[f64],
    class_amplitudes: bool,
    warm: &RefCell<Option<Mat<f64>>>,
    newton: &NewtonOptions,
    steps: &mut usize,
) -> Result<(f64, Vec<f64>)> {
    let layout = HyperLayout::of(theta, classes, x.ncols(), class_amplitudes)?;
    let (kernel, scale) = layout.split(theta)?;
    let k = kernel.gram(x, newton.par);
    let start = warm.borrow();
    let mut m = inference.find_mode(
        k.as_ref(),
        &scale,
        start.as_ref().map(|a| a.as_ref()),
        newton,
    )?;
    drop(start);
    let iterations = m.iterations();
    *steps += iterations;
    tracing::debug!(iterations, "Newton steps");
    let g = m.gradient(x, &kernel, k.as_ref(), &scale, newton.par)?;
    let lq = m.logq();
    *warm.borrow_mut() = m.into_warm();
    let g = layout.gradient(g.kernel, g.class_log_amplitude);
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
    let mut lbfgs = opts.optimiser.lbfgs.clone();
    let layout = HyperLayout::new(
        classes,
        x.ncols(),
        opts.model.ard,
        opts.model.class_amplitudes,
    );
    let inference = for_classes(y, classes);
    // ARD and class amplitudes start from the isotropic optimum (`isotropic_start`), unless
    // given a start.
    let staged = opts.optimiser.start.is_none() && (opts.model.ard || opts.model.class_amplitudes);
    // The isotropic stage: its evaluations, Newton steps and last â.
    let mut before = (0, 0, None);
    let t0 = match &opts.optimiser.start {
        Some(t) => {
            HyperLayout::of(t, classes, x.ncols(), opts.model.class_amplitudes)?.split(t)?;
            t.clone()
        }
        None if staged => {
            let (t, report, warm) = isotropic_start(x, y, classes, opts, newton, observe)?;
            lbfgs.first_step = lbfgs.first_step.min(0.25);
            before = (report.evaluations, report.newton_steps, warm);
            t
        }
        None if opts.data.coarse && x.nrows() >= 2 * COARSE_MIN => {
            let t = coarse_start(x, y, classes, opts, newton)?;
            // Close to the optimum: a unit first step would overshoot.
            lbfgs.first_step = lbfgs.first_step.min(0.25);
            t
        }
        None => layout.default_theta(x),
    };
    let mut starts = vec![t0.clone()];
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(opts.seed);
    // An ARD fit spends its restarts in the isotropic stage: a random jump in hundreds of
    // length-scales lands in the poor optima that stage exists to avoid (and one with class
    // amplitudes, whose start is the isotropic optimum too).
    let restarts = if staged { 0 } else { opts.optimiser.restarts };
    for _ in 0..restarts {
        starts.push(t0.iter().map(|v| v + rng.random_range(-2.0..2.0)).collect());
    }
    let p = t0.len();
    let lo = vec![opts.optimiser.bounds.0; p];
    let hi = vec![opts.optimiser.bounds.1; p];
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
                    (inference.as_ref(), classes),
                    t,
                    opts.model.class_amplitudes,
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
        model: ModelOptions::default(),
        ..opts.clone()
    };
    let (t, report, warm) = optimise(x, y, classes, &iso, newton, observe)?;
    let layout = HyperLayout::new(
        classes,
        x.ncols(),
        opts.model.ard,
        opts.model.class_amplitudes,
    );
    let (log_alpha, log_beta) = layout.isotropic().parts(&t);
    tracing::info!(
        logq = report.logq,
        evaluations = report.evaluations,
        alpha = log_alpha[0].exp(),
        beta = log_beta[0].exp(),
        "isotropic start"
    );
    Ok((layout.expand(&t), report, warm))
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
    let mut sub = opts.clone();
    sub.optimiser.restarts = 0;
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
            Ok(HyperLayout::new(
                classes,
                x.ncols(),
                opts.model.ard,
                opts.model.class_amplitudes,
            )
            .default_theta(x))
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
        let inference = for_classes(&y, classes);
        if f_hat.nrows() != x.nrows() || f_hat.ncols() != inference.latents() {
            return Err(invalid("stored mode does not match the training data"));
        }
        let k = kernel.gram(x.as_ref(), par);
        let mode = inference.rebuild(k.as_ref(), &scale, f_hat, &newton)?;
        drop((k, inference));
        Ok(Self::at_mode((kernel, scale), x, y, classes, mode, par))
    }
}
