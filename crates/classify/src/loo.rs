//! Leave-one-out predictions of a softmax Laplace fit from the fit itself (no refitting).
//!
//! Removing training point i from the Laplace approximation removes its Gaussian site: the
//! likelihood of y_i expanded at the mode, with precision W_i = diag(π̂_i) − π̂_i π̂_iᵀ and
//! linear term g_i = y_i − π̂_i. Subtracting the site from the posterior marginal
//! N(f̂_i, Σ_i) (natural parameters) leaves the cavity, whose mean is
//!
//! μ₋ᵢ = f̂_i − Σ_i (I − W_i Σ_i)⁻¹ g_i,
//!
//! the latent mean at x_i of the approximation fitted without (x_i, y_i), to the extent that
//! the other sites would not move (for GP regression the formula is exact: it is the
//! classical y_i − [K⁻¹y]_i / [K⁻¹]_ii). The plug-in LOO probabilities softmax(μ₋ᵢ) are what
//! the default prediction rule would have said about each training view had it not been
//! trained on it, so their log-loss estimates the held-out log-loss of the plug-in rule
//! (Sundararajan & Keerthi 2001 and GPML §5.4.2 use LOO the same way for model selection).
//! Cost: O(n C³), given the blocks Σ_i that the gradient of log q forms anyway.

use crate::error::{Result, invalid};
use crate::likelihood::softmax;
use faer::linalg::solvers::Solve;
use faer::{Mat, MatRef};

/// Leave-one-out latent means and the plug-in rule's log-loss on them.
#[derive(Clone, Debug)]
pub struct LooPlugIn {
    /// Cavity means μ₋ᵢ (n×C).
    pub mean: Mat<f64>,
    /// Mean of −log softmax(μ₋ᵢ)\[y_i\] (nats per training view).
    pub log_loss: f64,
    /// Fraction of training views whose LOO plug-in prediction is wrong.
    pub error_rate: f64,
}

/// LOO plug-in predictions from the mode `f` (n×C), its softmax `pi`, the labels and the
/// posterior blocks (`ScaledGradient::posterior_blocks`: n·C·C numbers).
pub fn loo_plugin(
    f: MatRef<'_, f64>,
    pi: MatRef<'_, f64>,
    y: &[usize],
    blocks: &[f64],
) -> Result<LooPlugIn> {
    let (n, c) = (f.nrows(), f.ncols());
    if pi.nrows() != n || pi.ncols() != c || y.len() != n || blocks.len() != n * c * c {
        return Err(invalid(
            "LOO needs n×C mode and probabilities, n labels, n C×C blocks",
        ));
    }
    let mut mean = Mat::<f64>::zeros(n, c);
    let (mut loss, mut wrong) = (0.0, 0usize);
    for i in 0..n {
        let sig = MatRef::from_row_major_slice(&blocks[i * c * c..(i + 1) * c * c], c, c);
        let p: Vec<f64> = (0..c).map(|k| pi[(i, k)]).collect();
        // I − W_i Σ_i with W_i = diag(p) − p pᵀ: row a is p_a (Σ_a· − pᵀΣ).
        let ps: Vec<f64> = (0..c)
            .map(|b| (0..c).map(|a| p[a] * sig[(a, b)]).sum())
            .collect();
        let m = Mat::from_fn(c, c, |a, b| {
            let w_sig = p[a] * (sig[(a, b)] - ps[b]);
            if a == b { 1.0 - w_sig } else { -w_sig }
        });
        let g = Mat::from_fn(c, 1, |a, _| (if y[i] == a { 1.0 } else { 0.0 }) - p[a]);
        let v = m.partial_piv_lu().solve(&g);
        let shift = sig * &v;
        let mu: Vec<f64> = (0..c).map(|a| f[(i, a)] - shift[(a, 0)]).collect();
        if mu.iter().any(|v| !v.is_finite()) {
            return Err(invalid(format!(
                "LOO mean of training point {i} is not finite"
            )));
        }
        let q = softmax(&mu);
        loss -= q[y[i]].max(f64::MIN_POSITIVE).ln();
        if crate::metrics::argmax(&q) != y[i] {
            wrong += 1;
        }
        for a in 0..c {
            mean[(i, a)] = mu[a];
        }
    }
    Ok(LooPlugIn {
        mean,
        log_loss: loss / n as f64,
        error_rate: wrong as f64 / n as f64,
    })
}
