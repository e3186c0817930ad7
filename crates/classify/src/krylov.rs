//! Inexact Newton steps for the softmax Laplace mode, solved matrix-free by conjugate gradients.
//!
//! A full Newton step of Algorithm 3.3 factorises C matrices and forms every E_c and
//! M = chol(Σ_c E_c): (C + ⅓) n³ flops. Only the factors *at the mode* are needed (log q, the
//! gradient and prediction use them), so the steps before it only need the Newton direction
//! Δf = (K̃⁻¹ + W)⁻¹ g, g = ∇Ψ = y − π − a. With W = R Rᵀ, R = D^½ (I − s sᵀ) per training
//! point (s = √π; R Rᵀ = D − π πᵀ), Woodbury gives
//!
//! Δa = g − R u,  (I + Rᵀ K̃ R) u = Rᵀ K̃ g,  Δf = K̃ Δa,
//!
//! a symmetric positive-definite system of size Cn with eigenvalues ≥ 1 whose matrix is applied
//! with one n×n×C product with K (2Cn² flops) and O(C n) more. The RBF Gram matrix has a
//! quickly decaying spectrum, so conjugate gradients needs few products (≈ 10–20 per Newton step
//! on the 256-D bench data at n = 1600). The step is an *inexact* Newton step: the CG residual is
//! reduced by `cg_tol` relative to the right-hand side (a forcing term), Ψ and g are always
//! evaluated exactly (f = K a in f64), so the iteration converges to the same mode as exact
//! Newton, only linearly at rate ≈ `cg_tol` near it instead of quadratically.
//!
//! The products inside CG may use a single-precision copy of K (`cg_f32`): CG only needs an
//! approximate direction, and the outer iteration corrects it.

use crate::linalg::gemm;
use faer::{Accum, Mat, MatMut, MatRef, Par};

/// The kernel matrix as CG applies it: in f64, or as an f32 copy (half the memory traffic).
pub enum KernelOperator<'a> {
    /// The f64 Gram matrix itself.
    F64(MatRef<'a, f64>),
    /// A single-precision copy.
    F32(Mat<f32>),
}

impl<'a> KernelOperator<'a> {
    /// The operator for `k`, copied to f32 when `single` is set.
    pub fn new(k: MatRef<'a, f64>, single: bool) -> Self {
        if single {
            Self::F32(Mat::from_fn(k.nrows(), k.ncols(), |i, j| k[(i, j)] as f32))
        } else {
            Self::F64(k)
        }
    }

    /// out = K v.
    fn apply(&self, v: MatRef<'_, f64>, out: MatMut<'_, f64>, par: Par) {
        match self {
            Self::F64(k) => gemm(out, false, *k, v, 1.0, par),
            Self::F32(k) => {
                let v32 = Mat::from_fn(v.nrows(), v.ncols(), |i, j| v[(i, j)] as f32);
                let mut o32 = Mat::<f32>::zeros(v.nrows(), v.ncols());
                faer::linalg::matmul::matmul(
                    o32.as_mut(),
                    Accum::Replace,
                    k.as_ref(),
                    v32.as_ref(),
                    1.0f32,
                    par,
                );
                let mut out = out;
                for j in 0..v.ncols() {
                    for i in 0..v.nrows() {
                        out[(i, j)] = f64::from(o32[(i, j)]);
                    }
                }
            }
        }
    }
}

/// R v = D^½ (I − s sᵀ) v row by row (one training point = one row, classes across).
fn apply_r(s: MatRef<'_, f64>, v: MatRef<'_, f64>) -> Mat<f64> {
    let (n, c) = (v.nrows(), v.ncols());
    let sv: Vec<f64> = (0..n)
        .map(|i| (0..c).map(|k| s[(i, k)] * v[(i, k)]).sum())
        .collect();
    Mat::from_fn(n, c, |i, k| s[(i, k)] * (v[(i, k)] - s[(i, k)] * sv[i]))
}

/// Rᵀ v = (I − s sᵀ) D^½ v row by row.
fn apply_rt(s: MatRef<'_, f64>, v: MatRef<'_, f64>) -> Mat<f64> {
    let (n, c) = (v.nrows(), v.ncols());
    let ssv: Vec<f64> = (0..n)
        .map(|i| (0..c).map(|k| s[(i, k)] * s[(i, k)] * v[(i, k)]).sum())
        .collect();
    Mat::from_fn(n, c, |i, k| s[(i, k)] * v[(i, k)] - s[(i, k)] * ssv[i])
}

fn dot(a: MatRef<'_, f64>, b: MatRef<'_, f64>) -> f64 {
    let mut s = 0.0;
    for j in 0..a.ncols() {
        for i in 0..a.nrows() {
            s += a[(i, j)] * b[(i, j)];
        }
    }
    s
}

/// y += alpha x.
fn axpy(y: &mut Mat<f64>, alpha: f64, x: &Mat<f64>) {
    for j in 0..y.ncols() {
        for i in 0..y.nrows() {
            y[(i, j)] += alpha * x[(i, j)];
        }
    }
}

/// An inexact Newton direction.
pub struct Direction {
    /// Δa (the step in a = K⁻¹f); Δf = K Δa.
    pub da: Mat<f64>,
    /// Products with K spent in CG.
    pub products: usize,
    /// Whether CG reached the requested residual within its budget.
    pub converged: bool,
}

/// The inexact Newton direction at softmax probabilities `pi` for the gradient `g` = y − π − a:
/// CG on (I + Rᵀ K̃ R) u = Rᵀ K̃ g until ‖residual‖ ≤ `tol`·‖Rᵀ K̃ g‖ or `max_iter` products.
/// K̃'s class blocks are `scale[c]`·K; `kg` is K̃ g (computed by the caller in f64).
#[allow(clippy::too_many_arguments)]
pub fn newton_direction(
    op: &KernelOperator<'_>,
    scale: &[f64],
    pi: MatRef<'_, f64>,
    g: MatRef<'_, f64>,
    kg: MatRef<'_, f64>,
    tol: f64,
    max_iter: usize,
    par: Par,
) -> Direction {
    let (n, c) = (g.nrows(), g.ncols());
    let s = Mat::from_fn(n, c, |i, k| pi[(i, k)].max(0.0).sqrt());
    let b = apply_rt(s.as_ref(), kg);
    let bnorm = dot(b.as_ref(), b.as_ref()).sqrt();
    let mut u = Mat::<f64>::zeros(n, c);
    let mut r = b;
    let mut p = r.clone();
    let mut rr = dot(r.as_ref(), r.as_ref());
    let mut kp = Mat::<f64>::zeros(n, c);
    let mut products = 0;
    let mut converged = bnorm == 0.0;
    while !converged && products < max_iter {
        // A p = p + Rᵀ K R p
        let rp = apply_r(s.as_ref(), p.as_ref());
        op.apply(rp.as_ref(), kp.as_mut(), par);
        crate::laplace::scale_columns(kp.as_mut(), scale);
        products += 1;
        let mut ap = apply_rt(s.as_ref(), kp.as_ref());
        ap += &p;
        let pap = dot(p.as_ref(), ap.as_ref());
        if pap <= 0.0 || !pap.is_finite() {
            // Loss of positive curvature can only come from rounding at convergence.
            break;
        }
        let alpha = rr / pap;
        axpy(&mut u, alpha, &p);
        axpy(&mut r, -alpha, &ap);
        let rr_new = dot(r.as_ref(), r.as_ref());
        converged = rr_new.sqrt() <= tol * bnorm;
        let beta = rr_new / rr;
        rr = rr_new;
        p *= beta;
        p += &r;
    }
    let ru = apply_r(s.as_ref(), u.as_ref());
    Direction {
        da: &g.to_owned() - &ru,
        products,
        converged,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The CG direction solves the Newton system (K̃⁻¹ + W) Δf = g, checked densely, for the
    /// shared kernel and for unequal class scales.
    #[test]
    fn direction_solves_the_newton_system() {
        let (n, c) = (12, 3);
        let k = Mat::from_fn(n, n, |i, j| {
            let d = i as f64 - j as f64;
            4.0 * (-0.02 * d * d).exp() + if i == j { 1e-3 } else { 0.0 }
        });
        let f = Mat::from_fn(n, c, |i, k| ((i * 3 + k * 5) % 7) as f64 / 3.0 - 1.0);
        let pi = crate::laplace::softmax_rows(f.as_ref());
        let g = Mat::from_fn(n, c, |i, k| ((i + 2 * k) % 5) as f64 / 5.0 - 0.4);
        for scale in [[1.0, 1.0, 1.0], [1.0, 2.5, 0.4]] {
            let kg = crate::laplace::apply_prior(k.as_ref(), &scale, g.as_ref(), Par::Seq);
            let op = KernelOperator::new(k.as_ref(), false);
            let dir = newton_direction(
                &op,
                &scale,
                pi.as_ref(),
                g.as_ref(),
                kg.as_ref(),
                1e-13,
                200,
                Par::Seq,
            );
            assert!(dir.converged);
            // Δf = K̃ Δa must satisfy K̃⁻¹ Δf + W Δf = Δa + W K̃ Δa = g.
            let df = crate::laplace::apply_prior(k.as_ref(), &scale, dir.da.as_ref(), Par::Seq);
            for i in 0..n {
                let pf: f64 = (0..c).map(|q| pi[(i, q)] * df[(i, q)]).sum();
                for q in 0..c {
                    let w_df = pi[(i, q)] * (df[(i, q)] - pf);
                    let lhs = dir.da[(i, q)] + w_df;
                    assert!((lhs - g[(i, q)]).abs() < 1e-10, "{lhs} vs {}", g[(i, q)]);
                }
            }
        }
    }
}
