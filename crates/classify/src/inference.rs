//! The Laplace inference behind one interface (GPML ch. 3): given the prior — the kernel matrix
//! K and the class scales s_c of the blocks s_c·K — find the mode of p(f | y), the approximate
//! log marginal likelihood log q there and its gradient, and what prediction needs.
//!
//! Two implementations: [`crate::binary::BinaryLaplace`] (logistic likelihood, one latent per
//! point; what two classes use) and [`crate::laplace::SoftmaxLaplace`] (softmax likelihood, C
//! latents per point). [`for_classes`] is the one place that chooses between them; the GP
//! classifier, its optimiser and its prediction only see these traits.

use crate::binary::BinaryLaplace;
use crate::error::Result;
use crate::kernel::RbfKernel;
use crate::laplace::{NewtonOptions, SoftmaxLaplace};
use crate::predict::ProbabilityMethod;
use crate::predictor::{Moments, PredictPrecision};
use faer::{Mat, MatRef, Par};
use std::sync::Arc;

/// A Laplace inference for fixed labels.
pub trait Inference: Send + Sync {
    /// Latent functions per training point: 1 for the binary model, C for the softmax one.
    fn latents(&self) -> usize;

    /// Newton's method for the mode under the prior with blocks `scale[c]`·K, warm-started from
    /// a = K̃⁻¹f (`warm`) where the inference can use one.
    fn find_mode(
        &self,
        k: MatRef<'_, f64>,
        scale: &[f64],
        warm: Option<MatRef<'_, f64>>,
        newton: &NewtonOptions,
    ) -> Result<Box<dyn Mode>>;

    /// The approximation at a stored mode f̂ (n×[`Inference::latents`], from a model file);
    /// an inference whose Newton's method is cheap may find the mode again instead.
    fn rebuild(
        &self,
        k: MatRef<'_, f64>,
        scale: &[f64],
        f_hat: Mat<f64>,
        newton: &NewtonOptions,
    ) -> Result<Box<dyn Mode>>;

    /// A warm start a for the mode near the latent `f` (n×latents), or `None` when this
    /// inference does not use one.
    fn warm_start(&self, f: MatRef<'_, f64>) -> Option<Mat<f64>>;
}

/// The Laplace approximation at the mode.
pub trait Mode: Send {
    /// log q at the mode.
    fn logq(&self) -> f64;

    /// Newton steps it took (0 when rebuilt from a stored mode).
    fn iterations(&self) -> usize;

    /// The gradient of log q with respect to the kernel's log-parameters and to each class's
    /// log-amplitude, explicit and implicit (through the mode) terms. May consume the factors
    /// at the mode: call it once.
    fn gradient(
        &mut self,
        x: MatRef<'_, f64>,
        kernel: &RbfKernel,
        k: MatRef<'_, f64>,
        scale: &[f64],
        par: Par,
    ) -> Result<HyperGradient>;

    /// a = K̃⁻¹ f̂, the warm start of a fit at nearby hyper-parameters (`None` when the
    /// inference does not use one).
    fn into_warm(self: Box<Self>) -> Option<Mat<f64>>;

    /// The mode f̂ (n×latents) and what prediction needs.
    fn into_posterior(self: Box<Self>, scale: &[f64]) -> (Mat<f64>, Box<dyn Posterior>);
}

/// The gradient of log q from [`Mode::gradient`].
#[derive(Clone, Debug)]
pub struct HyperGradient {
    /// With respect to the kernel's own log-parameters `[log α, log β…]`.
    pub kernel: Vec<f64>,
    /// With respect to each class's log-amplitude (empty for the binary model, which has none).
    pub class_log_amplitude: Vec<f64>,
}

/// Standard-normal draws (draws×C) for a Monte Carlo (draws, seed), cached by the caller.
pub type Draws<'a> = &'a dyn Fn(usize, u64) -> Arc<Mat<f64>>;

/// What prediction at new points needs from a fit.
pub trait Posterior: Send + Sync {
    /// Latent means (m×latents) and covariances (latents×latents per point) at test points
    /// whose cross-covariances with the training points are the columns of `ks` (n×m).
    fn moments(&self, ks: MatRef<'_, f64>, prior_var: f64, par: Par) -> Moments;

    /// Class probabilities (m×C) from latent moments, by `method`.
    fn probabilities(
        &self,
        mean: MatRef<'_, f64>,
        cov: &[Mat<f64>],
        method: ProbabilityMethod,
        draws: Draws<'_>,
    ) -> Result<Mat<f64>>;

    /// The plug-in prediction without the covariances: latent means, probabilities at the mean
    /// and the latent contrast variance ([`crate::Prediction::latent_var`]) per point.
    fn plug_in(&self, ks: MatRef<'_, f64>, prior_var: f64, par: Par) -> PlugIn;

    /// The same posterior with its prediction matrices stored in `precision`.
    fn with_precision(self: Box<Self>, precision: PredictPrecision, par: Par)
    -> Box<dyn Posterior>;
}

/// [`Posterior::plug_in`]: latent means, probabilities and contrast variances.
pub type PlugIn = (Mat<f64>, Mat<f64>, Vec<f64>);

/// The inference for labels `y` in 0..classes: the binary model for two classes (the
/// special case with one latent), the softmax model for more.
pub fn for_classes(y: &[usize], classes: usize) -> Box<dyn Inference> {
    if classes == 2 {
        Box::new(BinaryLaplace::new(y))
    } else {
        Box::new(SoftmaxLaplace::new(y, classes))
    }
}
