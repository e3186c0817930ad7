//! Settings of [`crate::GpClassifier::fit`].

use crate::laplace::NewtonOptions;
use crate::optimize::LbfgsOptions;
use crate::select::Selection;

/// Settings of [`crate::GpClassifier::fit`], by concern: the model (what the prior is), the
/// hyper-parameters (fixed, or chosen by the optimiser), the inference (Newton's method) and
/// the data it trains on. `Default` is the setting every caller starts from.
#[derive(Clone, Debug, Default)]
pub struct GpOptions {
    /// The prior's form: ARD, class amplitudes.
    pub model: ModelOptions,
    /// Fixed log-parameters in the layout `model` gives ([`crate::hyper::HyperLayout`]):
    /// skip the optimisation (and the LOO selection).
    pub theta: Option<Vec<f64>>,
    /// How the hyper-parameters are chosen when not fixed.
    pub optimiser: OptimiserOptions,
    /// Newton settings of the final fit (the optimiser loosens `tol_f` to 1e-5).
    pub newton: NewtonOptions,
    /// Which points the fit and the optimiser's start train on.
    pub data: DataOptions,
    /// Seed of every random choice (restarts, subset, coarse subsets).
    pub seed: u64,
}

/// The form of the prior.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ModelOptions {
    /// One length-scale per feature (ARD) instead of one shared; without a `start`, optimised
    /// from the isotropic optimum.
    pub ard: bool,
    /// One amplitude per class (block c of the prior is α_c² exp(−½ Σ (x_k−x'_k)²/β_k²)) instead
    /// of one shared; the log-parameters are then `[log α_1 … log α_C, log β…]`, and without a
    /// `start` they are optimised from the isotropic optimum. Softmax model only (≥ 3 classes).
    pub class_amplitudes: bool,
}

/// How the hyper-parameters are chosen: L-BFGS on log q from one or more starts, then
/// optionally the LOO search.
#[derive(Clone, Debug)]
pub struct OptimiserOptions {
    /// Optimiser start (default: α = 1, β = median pairwise distance).
    pub start: Option<Vec<f64>>,
    /// Extra optimiser starts drawn at random (seeded) around the default start (for ARD,
    /// around the start of its isotropic stage).
    pub restarts: usize,
    /// Box on every log-parameter.
    pub bounds: (f64, f64),
    /// L-BFGS settings.
    pub lbfgs: LbfgsOptions,
    /// How the hyper-parameters are chosen: the evidence (default) or, from its optimum, the
    /// plug-in rule's leave-one-out log-loss ([`crate::select`]).
    pub selection: Selection,
    /// Largest number of Brent iterations of the LOO search (one Laplace fit each).
    pub loo_iterations: u64,
}

impl Default for OptimiserOptions {
    fn default() -> Self {
        Self {
            start: None,
            restarts: 0,
            bounds: (-10.0, 10.0),
            // log q needs no more than ~1e-8 relative accuracy for hyper-parameters (scipy's
            // L-BFGS-B default, which scikit-learn uses, stops at 2.2e-9).
            lbfgs: LbfgsOptions {
                ftol: 1e-8,
                ..LbfgsOptions::default()
            },
            selection: Selection::Evidence,
            loo_iterations: 12,
        }
    }
}

/// Which points are trained on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct DataOptions {
    /// Train on a seeded, class-stratified subset of this many points (the "subset of data"
    /// approximation for large training sets); `None` uses all points.
    pub subset: Option<usize>,
    /// Coarse-to-fine start: when there are at least 2·[`COARSE_MIN`] points and no `start`,
    /// the optimiser starts from the optimum on a seeded class-stratified quarter of the data
    /// (found the same way, recursively), which costs about 1/64 of an evaluation per
    /// evaluation and saves most of the far-from-optimum steps. The result is the optimum of
    /// the full data either way; only the path to it changes.
    pub coarse: bool,
}

impl Default for DataOptions {
    fn default() -> Self {
        Self {
            subset: None,
            coarse: true,
        }
    }
}

/// Smallest subset the coarse-to-fine start optimises on.
pub const COARSE_MIN: usize = 100;
