//! Binary Laplace GP classification with the logistic likelihood σ(y f), y ∈ {−1, +1}
//! (GPML Algorithms 3.1, 3.2 and 5.1): the two-class special case, which is what
//! scikit-learn's `GaussianProcessClassifier` solves for each class.

use crate::error::{ClassifyError, Result, invalid};
use crate::inference::{Draws, HyperGradient, Inference, Mode, PlugIn, Posterior};
use crate::kernel::RbfKernel;
use crate::laplace::NewtonOptions;
use crate::likelihood::{log_sigmoid, sigmoid};
use crate::linalg::{
    cholesky_in_place, gemm, inverse_from_cholesky, solve_lower_in_place,
    solve_lower_transpose_in_place, sum_log_diag,
};
use crate::predict::{ProbabilityMethod, gauss_hermite};
use crate::predictor::{Moments, PredictPrecision};
use faer::{Mat, MatRef, Par};

/// The binary Laplace approximation at the mode.
pub struct BinaryMode {
    /// Mode f̂.
    pub f: Vec<f64>,
    /// ∇ log p(y|f̂) = t − π̂ (t = (y+1)/2), equal to K⁻¹ f̂.
    pub grad: Vec<f64>,
    /// π̂ = σ(f̂).
    pub pi: Vec<f64>,
    /// Lower Cholesky factor of I + W^½ K W^½.
    pub l: Mat<f64>,
    /// Ψ(f̂).
    pub psi: f64,
    /// log q = Ψ(f̂) − Σ log L_ii.
    pub logq: f64,
    /// Newton steps taken.
    pub iterations: usize,
}

fn psi(f: &[f64], a: &[f64], y: &[f64]) -> f64 {
    (0..f.len())
        .map(|i| -0.5 * a[i] * f[i] + log_sigmoid(y[i] * f[i]))
        .sum()
}

fn matvec(k: MatRef<'_, f64>, v: &[f64], par: Par) -> Vec<f64> {
    let vm = Mat::from_fn(v.len(), 1, |i, _| v[i]);
    let mut out = Mat::<f64>::zeros(k.nrows(), 1);
    gemm(out.as_mut(), false, k, vm.as_ref(), 1.0, par);
    (0..k.nrows()).map(|i| out[(i, 0)]).collect()
}

/// Newton's method (Algorithm 3.1) with step halving; `y` holds ±1.
pub fn find_mode_binary(k: MatRef<'_, f64>, y: &[f64], opts: &NewtonOptions) -> Result<BinaryMode> {
    let n = k.nrows();
    if y.len() != n || y.iter().any(|&v| v != 1.0 && v != -1.0) {
        return Err(invalid("binary targets must be ±1, one per training point"));
    }
    let par = opts.par;
    let mut f = vec![0.0; n];
    let mut a = vec![0.0; n];
    let mut cur = psi(&f, &a, y);
    let (mut dpsi, mut df) = (f64::INFINITY, f64::INFINITY);
    for iter in 0..=opts.max_iter {
        let pi: Vec<f64> = f.iter().map(|&v| sigmoid(v)).collect();
        let grad: Vec<f64> = (0..n).map(|i| 0.5 * (y[i] + 1.0) - pi[i]).collect();
        let sw: Vec<f64> = pi.iter().map(|p| (p * (1.0 - p)).sqrt()).collect();
        let mut l = Mat::from_fn(n, n, |i, j| sw[i] * sw[j] * k[(i, j)] + f64::from(i == j));
        cholesky_in_place(l.as_mut(), "I + W^1/2 K W^1/2", par)?;
        if iter > 0 && dpsi.abs() <= opts.tol_psi * cur.abs().max(1.0) && df <= opts.tol_f {
            let logq = cur - sum_log_diag(l.as_ref());
            return Ok(BinaryMode {
                f,
                grad,
                pi,
                l,
                psi: cur,
                logq,
                iterations: iter,
            });
        }
        if iter == opts.max_iter {
            break;
        }
        let b: Vec<f64> = (0..n).map(|i| sw[i] * sw[i] * f[i] + grad[i]).collect();
        let kb = matvec(k, &b, par);
        let mut c = Mat::from_fn(n, 1, |i, _| sw[i] * kb[i]);
        solve_lower_in_place(l.as_ref(), c.as_mut(), par);
        solve_lower_transpose_in_place(l.as_ref(), c.as_mut(), par);
        let mut a_try: Vec<f64> = (0..n).map(|i| b[i] - sw[i] * c[(i, 0)]).collect();
        let mut f_try = matvec(k, &a_try, par);
        let mut p_try = psi(&f_try, &a_try, y);
        let mut halvings = 0;
        while p_try < cur - 1e-14 * cur.abs().max(1.0) && halvings < opts.max_halvings {
            for i in 0..n {
                a_try[i] = 0.5 * (a_try[i] + a[i]);
                f_try[i] = 0.5 * (f_try[i] + f[i]);
            }
            p_try = psi(&f_try, &a_try, y);
            halvings += 1;
        }
        df = (0..n).map(|i| (f_try[i] - f[i]).abs()).fold(0.0, f64::max);
        dpsi = p_try - cur;
        f = f_try;
        a = a_try;
        cur = p_try;
    }
    Err(ClassifyError::NotConverged {
        iterations: opts.max_iter,
        dpsi,
        df,
    })
}

/// Gradient of log q (Algorithm 5.1), explicit and implicit terms.
pub fn gradient_binary(
    x: MatRef<'_, f64>,
    kernel: &RbfKernel,
    k: MatRef<'_, f64>,
    mode: &BinaryMode,
    par: Par,
) -> Vec<f64> {
    let n = k.nrows();
    let sw: Vec<f64> = mode.pi.iter().map(|p| (p * (1.0 - p)).sqrt()).collect();
    // R = W^½ (L Lᵀ)⁻¹ W^½ = (K + W⁻¹)⁻¹.
    let binv = inverse_from_cholesky(mode.l.as_ref(), par);
    let r = Mat::from_fn(n, n, |i, j| sw[i] * sw[j] * binv[(i, j)]);
    // diag(Σ) = diag(K) − colsumsq(L⁻¹ W^½ K)
    let mut c = Mat::from_fn(n, n, |i, j| sw[i] * k[(i, j)]);
    solve_lower_in_place(mode.l.as_ref(), c.as_mut(), par);
    let s2: Vec<f64> = (0..n)
        .map(|i| {
            let var = k[(i, i)] - c.col(i).squared_norm_l2();
            let p = mode.pi[i];
            // ∂ log q/∂f̂_i = −½ Σ_ii ∂W_ii/∂f̂_i with ∂W_ii/∂f_i = π(1−π)(1−2π).
            -0.5 * var * (p * (1.0 - p) * (1.0 - 2.0 * p))
        })
        .collect();
    drop(c);
    let ks2 = matvec(k, &s2, par);
    let rks2 = matvec(r.as_ref(), &ks2, par);
    let rv: Vec<f64> = (0..n).map(|i| s2[i] - rks2[i]).collect();
    let a = &mode.grad;
    let omega = Mat::from_fn(n, n, |i, j| {
        0.5 * a[i] * a[j] - 0.5 * r[(i, j)] + rv[i] * a[j]
    });
    kernel.grad_contract(x, k, omega.as_ref(), par)
}

/// Latent mean and variance at test points (Algorithm 3.2, lines 4–6).
pub fn latent_binary(
    ks: MatRef<'_, f64>,
    prior_var: f64,
    mode: &BinaryMode,
    par: Par,
) -> (Vec<f64>, Vec<f64>) {
    let (n, m) = (ks.nrows(), ks.ncols());
    let g = Mat::from_fn(n, 1, |i, _| mode.grad[i]);
    let mut mean = Mat::<f64>::zeros(m, 1);
    gemm(mean.as_mut(), false, ks.transpose(), g.as_ref(), 1.0, par);
    let mut v = Mat::from_fn(n, m, |i, j| {
        (mode.pi[i] * (1.0 - mode.pi[i])).sqrt() * ks[(i, j)]
    });
    solve_lower_in_place(mode.l.as_ref(), v.as_mut(), par);
    let var = (0..m)
        .map(|j| prior_var - v.col(j).squared_norm_l2())
        .collect();
    ((0..m).map(|j| mean[(j, 0)]).collect(), var)
}

/// ∫ σ(z) N(z | mean, var) dz by Gauss–Hermite quadrature with `nodes` nodes.
pub fn proba_binary(mean: f64, var: f64, nodes: usize) -> Result<f64> {
    let (t, w) = gauss_hermite(nodes)?;
    let sd = var.max(0.0).sqrt();
    Ok(t.iter()
        .zip(&w)
        .map(|(z, w)| w * sigmoid(mean + sd * z))
        .sum())
}

/// The binary Laplace inference: targets ±1 (class 1 is +1), one latent per point, and no
/// warm start (Newton from f = 0 costs one factorisation per step and converges in a few).
pub struct BinaryLaplace {
    targets: Vec<f64>,
}

impl BinaryLaplace {
    /// For labels in {0, 1}.
    pub fn new(y: &[usize]) -> Self {
        Self {
            targets: y.iter().map(|&l| if l == 1 { 1.0 } else { -1.0 }).collect(),
        }
    }
}

impl Inference for BinaryLaplace {
    fn latents(&self) -> usize {
        1
    }

    fn find_mode(
        &self,
        k: MatRef<'_, f64>,
        scale: &[f64],
        _warm: Option<MatRef<'_, f64>>,
        newton: &NewtonOptions,
    ) -> Result<Box<dyn Mode>> {
        if scale.iter().any(|&s| s != 1.0) {
            return Err(invalid("the binary model has one latent: no class scales"));
        }
        Ok(Box::new(find_mode_binary(k, &self.targets, newton)?))
    }

    /// Newton's method again: as cheap as reading the factors back.
    fn rebuild(
        &self,
        k: MatRef<'_, f64>,
        scale: &[f64],
        _f_hat: Mat<f64>,
        newton: &NewtonOptions,
    ) -> Result<Box<dyn Mode>> {
        self.find_mode(k, scale, None, newton)
    }

    fn warm_start(&self, _f: MatRef<'_, f64>) -> Option<Mat<f64>> {
        None
    }
}

impl Mode for BinaryMode {
    fn logq(&self) -> f64 {
        self.logq
    }

    fn iterations(&self) -> usize {
        self.iterations
    }

    fn gradient(
        &mut self,
        x: MatRef<'_, f64>,
        kernel: &RbfKernel,
        k: MatRef<'_, f64>,
        _scale: &[f64],
        par: Par,
    ) -> Result<HyperGradient> {
        Ok(HyperGradient {
            kernel: gradient_binary(x, kernel, k, self, par),
            class_log_amplitude: Vec::new(),
        })
    }

    fn into_warm(self: Box<Self>) -> Option<Mat<f64>> {
        None
    }

    fn into_posterior(self: Box<Self>, _scale: &[f64]) -> (Mat<f64>, Box<dyn Posterior>) {
        let f = Mat::from_fn(self.f.len(), 1, |i, _| self.f[i]);
        (f, self)
    }
}

/// The mode is all prediction needs (Algorithm 3.2).
impl Posterior for BinaryMode {
    fn moments(&self, ks: MatRef<'_, f64>, prior_var: f64, par: Par) -> Moments {
        let (mu, var) = latent_binary(ks, prior_var, self, par);
        let mean = Mat::from_fn(mu.len(), 1, |j, _| mu[j]);
        let cov = var.iter().map(|&v| Mat::from_fn(1, 1, |_, _| v)).collect();
        (mean, cov)
    }

    /// Plug-in σ(μ), or σ integrated over N(μ, σ²) by Gauss–Hermite quadrature (64 nodes for
    /// the methods that have none: one dimension needs no Monte Carlo).
    fn probabilities(
        &self,
        mean: MatRef<'_, f64>,
        cov: &[Mat<f64>],
        method: ProbabilityMethod,
        _draws: Draws<'_>,
    ) -> Result<Mat<f64>> {
        let nodes = match method {
            ProbabilityMethod::GaussHermite { nodes } => nodes,
            _ => 64,
        };
        let m = mean.nrows();
        let mut proba = Mat::<f64>::zeros(m, 2);
        for j in 0..m {
            let p1 = match method {
                ProbabilityMethod::PlugIn => sigmoid(mean[(j, 0)]),
                _ => proba_binary(mean[(j, 0)], cov[j][(0, 0)], nodes)?,
            };
            proba[(j, 0)] = 1.0 - p1;
            proba[(j, 1)] = p1;
        }
        Ok(proba)
    }

    /// The variance is one number per point anyway: the moments, then σ(μ).
    fn plug_in(&self, ks: MatRef<'_, f64>, prior_var: f64, par: Par) -> PlugIn {
        let (mu, var) = latent_binary(ks, prior_var, self, par);
        let m = mu.len();
        let mut proba = Mat::<f64>::zeros(m, 2);
        for j in 0..m {
            let p1 = sigmoid(mu[j]);
            proba[(j, 0)] = 1.0 - p1;
            proba[(j, 1)] = p1;
        }
        (Mat::from_fn(m, 1, |j, _| mu[j]), proba, var)
    }

    /// Nothing to convert: the binary model keeps only n×n factors used once per batch.
    fn with_precision(
        self: Box<Self>,
        _precision: PredictPrecision,
        _par: Par,
    ) -> Box<dyn Posterior> {
        self
    }
}
