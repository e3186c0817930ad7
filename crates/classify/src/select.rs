//! Hyper-parameters by leave-one-out log-loss instead of the marginal likelihood.
//!
//! The evidence optimum (ML-II) is the default. It is not the optimum of the plug-in rule's
//! held-out log-loss: at n = 6400 on the bench data softmax(μ*) at the ML-II kernel is
//! over-confident (10,000 fresh views: log-loss 0.1058 at α = 8.46, 0.1033 at α = 6.0, same β;
//! docs/classify.md, session 6). [`Selection::LooPlugIn`] keeps the ML-II length-scales and
//! chooses the amplitude — the parameter that sets how confident the latent mean is — by
//! minimising the LOO log-loss of the plug-in rule ([`crate::loo`]) with Brent's method
//! (argmin) over a shift of log α (of every class's log α_c with class amplitudes) in
//! [−1.2, +0.6] around the ML-II value. The ML-II point itself is evaluated first and kept if
//! nothing beats it. One dimension because a search over the length-scales too followed a long
//! valley of the noisy LOO surface far from the evidence optimum (n = 400: β 1.66 → 0.79, with
//! a worse held-out log-loss) and needed twice the fits. Each evaluation is one warm-started
//! Laplace fit plus the posterior blocks, about one ML-II evaluation.

use crate::error::{ClassifyError, Result, invalid};
use crate::hyper::HyperLayout;
use crate::laplace::{
    LaplaceMode, NewtonOptions, ScaledGradient, find_mode_scaled, gradient_scaled,
};
use crate::loo::loo_plugin;
use argmin::core::{CostFunction, Executor, State};
use argmin::solver::brent::BrentOpt;
use faer::{Mat, MatRef};
use std::cell::RefCell;

/// How the hyper-parameters are chosen.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Selection {
    /// Maximise the approximate log marginal likelihood log q (ML-II).
    #[default]
    Evidence,
    /// ML-II, then minimise the plug-in rule's leave-one-out log-loss from there.
    LooPlugIn,
}

/// The bracket of the log-amplitude shift searched.
pub const LOO_SHIFT: (f64, f64) = (-1.2, 0.6);

/// What the LOO search of [`Selection::LooPlugIn`] did (`FitReport::loo`).
#[derive(Clone, Debug)]
pub struct LooReport {
    /// LOO log-loss at the ML-II optimum.
    pub start: f64,
    /// LOO log-loss at the chosen hyper-parameters.
    pub chosen: f64,
    /// Laplace fits of the search.
    pub evaluations: usize,
    /// The ML-II optimum it started from.
    pub evidence_theta: Vec<f64>,
}

/// What the LOO search found.
pub struct LooChoice {
    /// The chosen log-parameters.
    pub theta: Vec<f64>,
    /// a = K̃⁻¹ f̂ at the chosen point (warm start of the final fit).
    pub warm: Option<Mat<f64>>,
    /// The search's summary.
    pub report: LooReport,
}

/// One LOO evaluation: θ, its LOO log-loss (∞ if the fit failed) and â.
type Seen = (Vec<f64>, f64, Option<Mat<f64>>);

/// Called after every LOO evaluation with θ and its LOO log-loss (progress).
type Observer<'a> = &'a mut dyn FnMut(&[f64], f64);

/// The LOO objective of a log-amplitude shift: one Laplace fit per call, warm-started from the
/// previous one.
struct LooCost<'a> {
    /// The ML-II log-parameters and their layout.
    theta0: Vec<f64>,
    layout: HyperLayout,
    x: MatRef<'a, f64>,
    y: &'a [usize],
    classes: usize,
    bounds: (f64, f64),
    newton: NewtonOptions,
    warm: RefCell<Option<Mat<f64>>>,
    seen: RefCell<Vec<Seen>>,
    observe: RefCell<Observer<'a>>,
}

impl LooCost<'_> {
    /// θ with every amplitude entry shifted by `shift`.
    fn shifted(&self, shift: f64) -> Vec<f64> {
        self.layout.shift_amplitudes(&self.theta0, shift)
    }

    fn loo(&self, theta: &[f64]) -> Result<(f64, Mat<f64>)> {
        let start = self.warm.borrow();
        let (m, g) = softmax_evaluation(
            self.x,
            self.y,
            self.classes,
            (theta, self.layout),
            start.as_ref().map(|a| a.as_ref()),
            &self.newton,
        )?;
        drop(start);
        let loo = loo_plugin(m.f.as_ref(), m.pi.as_ref(), self.y, &g.posterior_blocks)?;
        Ok((loo.log_loss, m.a))
    }
}

impl CostFunction for LooCost<'_> {
    type Param = f64;
    type Output = f64;

    fn cost(&self, shift: &f64) -> std::result::Result<f64, argmin::core::Error> {
        let theta = &self.shifted(*shift);
        let inside = theta
            .iter()
            .all(|t| (self.bounds.0..=self.bounds.1).contains(t));
        let (value, a) = if inside {
            match self.loo(theta) {
                Ok((v, a)) => (v, Some(a)),
                Err(e) => {
                    tracing::warn!(?theta, "LOO evaluation failed: {e}");
                    (f64::INFINITY, None)
                }
            }
        } else {
            (f64::INFINITY, None)
        };
        if let Some(a) = &a {
            *self.warm.borrow_mut() = Some(a.clone());
        }
        tracing::debug!(?theta, loo = value, "LOO objective");
        (self.observe.borrow_mut())(theta, value);
        self.seen.borrow_mut().push((theta.clone(), value, a));
        // A failed or out-of-bounds point is simply the worst.
        Ok(if value.is_finite() { value } else { f64::MAX })
    }
}

/// Minimise the plug-in LOO log-loss over a shift of the log-amplitudes of `theta0` (the
/// ML-II optimum), with at most `iterations` Brent iterations to an accuracy of `tol` in the
/// shift.
#[allow(clippy::too_many_arguments)]
pub fn loo_select(
    x: MatRef<'_, f64>,
    y: &[usize],
    classes: usize,
    class_amplitudes: bool,
    theta0: &[f64],
    warm: Option<Mat<f64>>,
    (bounds, tol, iterations): ((f64, f64), f64, u64),
    newton: &NewtonOptions,
    observe: &mut dyn FnMut(&[f64], f64),
) -> Result<LooChoice> {
    if classes < 3 {
        return Err(invalid(
            "LOO selection is implemented for the softmax model (3+ classes)",
        ));
    }
    let cost = LooCost {
        theta0: theta0.to_vec(),
        layout: HyperLayout::of(theta0, classes, x.ncols(), class_amplitudes)?,
        x,
        y,
        classes,
        bounds,
        newton: *newton,
        warm: RefCell::new(warm),
        seen: RefCell::new(Vec::new()),
        observe: RefCell::new(observe),
    };
    // The evidence optimum first: the search can only improve on it.
    cost.cost(&0.0)
        .map_err(|e| invalid(format!("LOO at the evidence optimum: {e}")))?;
    let solver = BrentOpt::new(LOO_SHIFT.0, LOO_SHIFT.1).set_tolerance(1e-3, tol);
    let mut res = Executor::new(cost, solver)
        .configure(|s| s.max_iters(iterations))
        .run()
        .map_err(|e| invalid(format!("LOO search failed: {e}")))?;
    let iterations = res.state().get_iter();
    let reason = res.state().get_termination_status().to_string();
    let cost = res
        .problem
        .take_problem()
        .ok_or_else(|| invalid("the LOO search lost its objective"))?;
    let seen = cost.seen.into_inner();
    let start = seen.first().map_or(f64::INFINITY, |s| s.1);
    let evaluations = seen.len();
    let best = seen
        .into_iter()
        .filter(|s| s.1.is_finite())
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .ok_or_else(|| ClassifyError::Invalid("every LOO evaluation failed".into()))?;
    tracing::info!(
        start,
        chosen = best.1,
        evaluations,
        iterations,
        reason,
        "hyper-parameters by LOO log-loss"
    );
    Ok(LooChoice {
        theta: best.0,
        warm: best.2,
        report: LooReport {
            start,
            chosen: best.1,
            evaluations,
            evidence_theta: theta0.to_vec(),
        },
    })
}

/// One Laplace fit of the softmax model at the log-parameters `theta` (laid out as `layout`
/// says), warm-started from a = `warm`, and the gradient of log q there:
/// one evaluation of the LOO search. The mode keeps f̂, â, π̂ and log q;
/// its factors are consumed by the gradient.
fn softmax_evaluation(
    x: MatRef<'_, f64>,
    y: &[usize],
    classes: usize,
    (theta, layout): (&[f64], HyperLayout),
    warm: Option<MatRef<'_, f64>>,
    newton: &NewtonOptions,
) -> Result<(LaplaceMode, ScaledGradient)> {
    let (kernel, scale) = layout.split(theta)?;
    let k = kernel.gram(x, newton.par);
    let mut m = find_mode_scaled(k.as_ref(), &scale, y, classes, warm, newton)?;
    let g = gradient_scaled(x, &kernel, k.as_ref(), &scale, &mut m, newton.par)?;
    Ok((m, g))
}
