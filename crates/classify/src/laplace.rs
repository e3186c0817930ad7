//! Multi-class Laplace approximation with the softmax likelihood (GPML §3.5, Algorithm 3.3,
//! and the gradient of §5.5.2), the latent vector stored as an n×C matrix (column c = class c).
//!
//! Cost model (n training points, C classes): the factors at a latent vector are C matrices
//! I + D_c^½ K D_c^½ factorised with E_c formed explicitly (n³ flops each: Cholesky n³/3,
//! triangular inverse n³/3, triangular product n³/3), then M = chol(Σ_c E_c) (n³/3):
//! F = (C + ⅓) n³. By default they are formed once, at the mode; the Newton steps before it are
//! inexact steps by conjugate gradients ([`crate::krylov`], 2 C n² per CG product). The
//! gradient costs another (2C + ⅓) n³ (see [`gradient`]). Everything else is O(C n²).
//!
//! The prior covariance K̃ of the latent matrix is block diagonal. Its blocks are `scale[c]·K`:
//! one kernel shared by all classes, optionally with one amplitude per class (GPML §3.5 allows a
//! covariance function per class; the `_scaled` functions take the scales, the plain ones use
//! 1 for every class). Scales cost nothing in the cost model: they multiply columns.

use crate::error::{ClassifyError, Result, invalid};
use crate::inference::{Draws, HyperGradient, Inference, Mode, PlugIn, Posterior};
use crate::kernel::RbfKernel;
use crate::likelihood::{log_sum_exp, softmax_into};
use crate::linalg::{
    chol_solve_in_place, cholesky_in_place, gemm, inverse_from_cholesky_owned,
    solve_lower_in_place, sum_log_diag, symmetrize_from_lower,
};
use crate::predict::{ProbabilityMethod, class_probabilities};
use crate::predictor::{Moments, PredictPrecision, PredictiveFactors};
use faer::linalg::matmul::triangular::{BlockStructure, matmul as tri_matmul};
use faer::{Accum, Mat, MatMut, MatRef, Par};

/// Convergence and safety settings of Newton's method.
#[derive(Clone, Copy, Debug)]
pub struct NewtonOptions {
    /// Largest number of Newton steps.
    pub max_iter: usize,
    /// Stop when |ΔΨ| ≤ `tol_psi`·max(1, |Ψ|) ...
    pub tol_psi: f64,
    /// ... and max |Δf| ≤ `tol_f`.
    pub tol_f: f64,
    /// Largest number of step halvings when a step lowers Ψ.
    pub max_halvings: usize,
    /// Parallelism of the dense kernels.
    pub par: Par,
    /// Reuse a factorisation for cheap chord steps while they converge (see [`find_mode`]).
    pub chord: bool,
    /// Take the steps before the mode as inexact Newton steps solved by conjugate gradients
    /// ([`crate::krylov`]), so that only the factors at the mode are formed.
    pub krylov: bool,
    /// CG forcing term: relative residual of each inexact Newton system.
    pub cg_tol: f64,
    /// Largest number of CG products per Newton step; beyond it the remaining steps are
    /// factorised (direct Newton with chord steps).
    pub cg_max_iter: usize,
    /// Use a single-precision copy of K inside CG.
    pub cg_f32: bool,
}

impl Default for NewtonOptions {
    fn default() -> Self {
        Self {
            max_iter: 100,
            tol_psi: 1e-12,
            tol_f: 1e-6,
            max_halvings: 30,
            par: Par::Seq,
            chord: true,
            krylov: true,
            cg_tol: 1e-4,
            cg_max_iter: 400,
            cg_f32: true,
        }
    }
}

/// The block quantities of Algorithm 3.3 at one latent vector.
pub struct Factors {
    /// E_c = D_c^½ (I + D_c^½ K D_c^½)⁻¹ D_c^½, one n×n matrix per class.
    pub e: Vec<Mat<f64>>,
    /// Lower Cholesky factor of Σ_c E_c.
    pub m: Mat<f64>,
    /// Σ_c Σ_i log L_c,ii.
    pub sum_z: f64,
    /// Σ_i log M_ii.
    pub sum_log_diag_m: f64,
}

/// The Laplace approximation at the mode.
pub struct LaplaceMode {
    /// Mode f̂ (n×C).
    pub f: Mat<f64>,
    /// a = K⁻¹ f̂ = y − π̂ (n×C).
    pub a: Mat<f64>,
    /// Softmax probabilities at the mode (n×C).
    pub pi: Mat<f64>,
    /// Ψ(f̂) = −½ aᵀf̂ + yᵀf̂ − Σ_i log Σ_c exp f̂_i^c.
    pub psi: f64,
    /// The exact approximate log marginal likelihood (GPML eq. 3.44).
    pub logq: f64,
    /// Newton steps before the factorisation at the mode: inexact (CG) and full (factorised)
    /// ones; chord steps, which reuse a factorisation, are not counted.
    pub iterations: usize,
    /// Factorisations ((C + ⅓) n³ flops each), the one at the mode included.
    pub factorisations: usize,
    /// Products of K with an n×C block spent in conjugate gradients (2 C n² flops each).
    pub cg_products: usize,
    /// Factors at f̂ (taken by [`gradient`], which consumes them).
    pub factors: Option<Factors>,
}

impl LaplaceMode {
    /// log q as Algorithm 3.3 line 16 prints it (without −Σ log M_ii); for comparison only.
    pub fn logq_book(&self) -> f64 {
        self.factors
            .as_ref()
            .map_or(f64::NAN, |fa| self.psi - fa.sum_z)
    }
}

/// One-hot matrix of labels.
pub fn one_hot(y: &[usize], classes: usize) -> Mat<f64> {
    Mat::from_fn(y.len(), classes, |i, c| if y[i] == c { 1.0 } else { 0.0 })
}

/// Row-wise softmax of an n×C latent matrix.
pub fn softmax_rows(f: MatRef<'_, f64>) -> Mat<f64> {
    crate::linalg::clean_simd_state();
    let (n, c) = (f.nrows(), f.ncols());
    let mut pi = Mat::<f64>::zeros(n, c);
    let mut row = vec![0.0; c];
    let mut out = vec![0.0; c];
    for i in 0..n {
        for k in 0..c {
            row[k] = f[(i, k)];
        }
        softmax_into(&row, &mut out);
        for k in 0..c {
            pi[(i, k)] = out[k];
        }
    }
    pi
}

/// Multiply column c of `m` by `scale[c]` (columns with scale 1 are left untouched).
pub fn scale_columns(mut m: MatMut<'_, f64>, scale: &[f64]) {
    for (c, &s) in scale.iter().enumerate() {
        if s != 1.0 {
            for i in 0..m.nrows() {
                m[(i, c)] *= s;
            }
        }
    }
}

/// K̃ v for an n×C block `v`: column c is `scale[c]`·K v_c.
pub fn apply_prior(k: MatRef<'_, f64>, scale: &[f64], v: MatRef<'_, f64>, par: Par) -> Mat<f64> {
    let mut out = Mat::<f64>::zeros(k.nrows(), v.ncols());
    gemm(out.as_mut(), false, k, v, 1.0, par);
    scale_columns(out.as_mut(), scale);
    out
}

/// Check that `scale` holds one positive finite scale per class.
pub fn check_scales(scale: &[f64], classes: usize) -> Result<()> {
    if scale.len() != classes || scale.iter().any(|s| !(s.is_finite() && *s > 0.0)) {
        return Err(invalid(format!(
            "need {classes} positive finite class scales, got {scale:?}"
        )));
    }
    Ok(())
}

/// Every class at scale 1: the shared kernel.
pub fn unit_scales(classes: usize) -> Vec<f64> {
    vec![1.0; classes]
}

/// Ψ(f) = −½ aᵀf + yᵀf − Σ_i log Σ_c exp f_i^c, with f = K a.
pub fn psi(f: MatRef<'_, f64>, a: MatRef<'_, f64>, y: &[usize]) -> f64 {
    crate::linalg::clean_simd_state();
    let c = f.ncols();
    let mut s = 0.0;
    let mut row = vec![0.0; c];
    for i in 0..f.nrows() {
        for k in 0..c {
            row[k] = f[(i, k)];
            s -= 0.5 * a[(i, k)] * f[(i, k)];
        }
        s += row[y[i]] - log_sum_exp(&row);
    }
    s
}

/// E_c, M and the log-determinant pieces at softmax probabilities `pi`.
///
/// The C per-class factorisations are independent; with `Par::Rayon(t)` they run t at a time
/// (each with sequential faer kernels, which is coarser-grained and so more efficient than
/// splitting every kernel), as long as the t·2n² doubles of scratch fit
/// ([`class_threads`]). The Cholesky factor of Σ_c E_c uses `par` itself.
pub fn factorize(k: MatRef<'_, f64>, pi: MatRef<'_, f64>, par: Par) -> Result<Factors> {
    factorize_scaled(k, &unit_scales(pi.ncols()), pi, par)
}

/// [`factorize`] with class blocks `scale[c]`·K.
pub fn factorize_scaled(
    k: MatRef<'_, f64>,
    scale: &[f64],
    pi: MatRef<'_, f64>,
    par: Par,
) -> Result<Factors> {
    let n = k.nrows();
    let classes = pi.ncols();
    let threads = class_threads(par, n);
    // Class-parallel: sequential kernels inside each task, for as many classes as fill every
    // thread; the remaining C mod t classes use faer's own parallelism (with C = 5 on two
    // threads: two rounds of two classes, then one class on both threads, instead of a third
    // round with one thread idle).
    let in_parallel = if threads > 1 {
        classes - classes % threads
    } else {
        0
    };
    let one_class = |c: usize| -> Result<(Mat<f64>, f64)> {
        let inner = if c < in_parallel { Par::Seq } else { par };
        let sd: Vec<f64> = (0..n).map(|i| pi[(i, c)].sqrt()).collect();
        let sc = scale[c];
        let mut b = if sc == 1.0 {
            Mat::from_fn(n, n, |i, j| sd[i] * sd[j] * k[(i, j)])
        } else {
            Mat::from_fn(n, n, |i, j| sd[i] * sd[j] * (sc * k[(i, j)]))
        };
        for i in 0..n {
            b[(i, i)] += 1.0;
        }
        cholesky_in_place(b.as_mut(), "I + D_c^1/2 K D_c^1/2", inner)?;
        let z = sum_log_diag(b.as_ref());
        let mut ec = inverse_from_cholesky_owned(b, inner);
        for j in 0..n {
            for i in 0..n {
                ec[(i, j)] *= sd[i] * sd[j];
            }
        }
        Ok((ec, z))
    };
    let mut done: Vec<Result<(Mat<f64>, f64)>> = {
        use rayon::prelude::*;
        (0..in_parallel)
            .into_par_iter()
            .with_max_len(1)
            .map(one_class)
            .collect()
    };
    done.extend((in_parallel..classes).map(one_class));
    let mut e = Vec::with_capacity(classes);
    let mut sum_z = 0.0;
    let mut g = Mat::<f64>::zeros(n, n);
    for r in done {
        let (ec, z) = r?;
        sum_z += z;
        g += &ec;
        e.push(ec);
    }
    cholesky_in_place(g.as_mut(), "sum_c E_c", par)?;
    let sum_log_diag_m = sum_log_diag(g.as_ref());
    Ok(Factors {
        e,
        m: g,
        sum_z,
        sum_log_diag_m,
    })
}

/// Largest n for which per-class work runs on several threads: each extra thread holds about
/// two more n×n buffers, and at n = 6400 the sequential peak is already ≈ 3 GiB of 4.
pub const CLASS_PARALLEL_MAX_N: usize = 4096;

/// How many classes to process at once under `par` for an n-point problem.
pub fn class_threads(par: Par, n: usize) -> usize {
    match par {
        Par::Seq => 1,
        Par::Rayon(t) if n <= CLASS_PARALLEL_MAX_N => t.get(),
        Par::Rayon(_) => 1,
    }
}

/// Newton's method for the mode of the softmax Laplace approximation (Algorithm 3.3), from
/// f = K a0 when `warm` is given and better than f = 0, else from f = 0.
///
/// A step that lowers Ψ is halved (up to `max_halvings` times). When the iteration budget runs
/// out, [`ClassifyError::NotConverged`] is returned.
///
/// With `opts.krylov` (the default) the steps are inexact Newton steps whose linear systems are
/// solved by conjugate gradients ([`crate::krylov`], O(C n²) per CG product), and the factors
/// ((C + ⅓) n³ flops) are formed only once, at the mode. If CG exhausts `cg_max_iter`
/// products the remaining steps fall back to the factorised (direct) path below.
///
/// Direct path: with `opts.chord` the factorisation is reused while it keeps working: the
/// step f ← (K⁻¹ + W₀)⁻¹ (W₀ f + y − π(f)) with the W₀ of the last factorisation has the mode
/// as its fixed point and costs O(C n²). It converges linearly; as soon as a step fails to
/// shrink by half, or needs halving, the next step refactorises (a full Newton step).
///
/// Either way the iteration stops once |ΔΨ| ≤ `tol_psi`·max(1, |Ψ|) and the last step moved f
/// by at most 10⁻³·`tol_f` (or by at most `tol_f` after an exact, freshly factorised Newton
/// step), then the factors are formed at the mode.
pub fn find_mode(
    k: MatRef<'_, f64>,
    y: &[usize],
    classes: usize,
    warm: Option<MatRef<'_, f64>>,
    opts: &NewtonOptions,
) -> Result<LaplaceMode> {
    find_mode_scaled(k, &unit_scales(classes), y, classes, warm, opts)
}

/// [`find_mode`] with class blocks `scale[c]`·K (one scale per class).
pub fn find_mode_scaled(
    k: MatRef<'_, f64>,
    scale: &[f64],
    y: &[usize],
    classes: usize,
    warm: Option<MatRef<'_, f64>>,
    opts: &NewtonOptions,
) -> Result<LaplaceMode> {
    let n = k.nrows();
    check_scales(scale, classes)?;
    if y.len() != n || k.ncols() != n {
        return Err(invalid(format!(
            "{} labels for a {}×{} kernel",
            y.len(),
            n,
            k.ncols()
        )));
    }
    if classes < 2 || y.iter().any(|&l| l >= classes) {
        return Err(invalid(format!(
            "labels must lie in 0..{classes} with at least 2 classes"
        )));
    }
    let par = opts.par;
    let ymat = one_hot(y, classes);
    let mut st = NewtonState {
        a: Mat::<f64>::zeros(n, classes),
        f: Mat::<f64>::zeros(n, classes),
        psi: 0.0,
        dpsi: f64::INFINITY,
        df: f64::INFINITY,
        steps: 0,
        cg_products: 0,
    };
    st.psi = psi(st.f.as_ref(), st.a.as_ref(), y);
    if let Some(a0) = warm {
        let f0 = apply_prior(k, scale, a0, par);
        let p0 = psi(f0.as_ref(), a0, y);
        if p0 > st.psi {
            st.a = a0.to_owned();
            st.f = f0;
            st.psi = p0;
        }
    }
    let prior = (k, scale);
    if opts.krylov && krylov_newton(prior, y, &ymat, &mut st, opts)? {
        let pi = softmax_rows(st.f.as_ref());
        let factors = factorize_scaled(k, scale, pi.as_ref(), par)?;
        return Ok(at_mode(st, &ymat, pi, factors, 1));
    }
    direct_newton(prior, y, &ymat, st, opts)
}

/// Where Newton's method is: the iterate (a, f = K a, Ψ), the last change of Ψ and largest
/// change of f, and the work done so far.
struct NewtonState {
    a: Mat<f64>,
    f: Mat<f64>,
    psi: f64,
    dpsi: f64,
    df: f64,
    steps: usize,
    cg_products: usize,
}

impl NewtonState {
    /// Converged to 10⁻³·`tol_f` in f (the criterion for linearly converging steps).
    fn converged_tightly(&self, opts: &NewtonOptions) -> bool {
        self.dpsi.abs() <= opts.tol_psi * self.psi.abs().max(1.0) && self.df <= 1e-3 * opts.tol_f
    }

    /// Accept the trial point (a_try, f_try) after halving it towards the current one while it
    /// lowers Ψ; returns the number of halvings.
    fn accept(
        &mut self,
        mut a_try: Mat<f64>,
        mut f_try: Mat<f64>,
        y: &[usize],
        opts: &NewtonOptions,
    ) -> usize {
        let cur = self.psi;
        let mut p_try = psi(f_try.as_ref(), a_try.as_ref(), y);
        let mut halvings = 0;
        while p_try < cur - 1e-14 * cur.abs().max(1.0) && halvings < opts.max_halvings {
            a_try = (&a_try + &self.a) * 0.5;
            f_try = (&f_try + &self.f) * 0.5;
            p_try = psi(f_try.as_ref(), a_try.as_ref(), y);
            halvings += 1;
        }
        let (n, classes) = (f_try.nrows(), f_try.ncols());
        self.df = (0..classes)
            .flat_map(|c| (0..n).map(move |i| (c, i)))
            .map(|(c, i)| (f_try[(i, c)] - self.f[(i, c)]).abs())
            .fold(0.0, f64::max);
        self.dpsi = p_try - cur;
        self.a = a_try;
        self.f = f_try;
        self.psi = p_try;
        halvings
    }
}

/// The Laplace approximation at the converged iterate with its factors.
fn at_mode(
    st: NewtonState,
    ymat: &Mat<f64>,
    pi: Mat<f64>,
    factors: Factors,
    factorisations: usize,
) -> LaplaceMode {
    let logq = st.psi - factors.sum_z - factors.sum_log_diag_m;
    let a_hat = ymat - &pi;
    tracing::trace!(
        steps = st.steps,
        factorisations,
        cg_products = st.cg_products,
        "Newton converged"
    );
    LaplaceMode {
        f: st.f,
        a: a_hat,
        pi,
        psi: st.psi,
        logq,
        iterations: st.steps,
        factorisations,
        cg_products: st.cg_products,
        factors: Some(factors),
    }
}

/// Inexact Newton steps by conjugate gradients until converged (`Ok(true)`) or until CG runs
/// out of products or the steps stop working (`Ok(false)`: the caller continues with
/// factorised steps from `st`).
///
/// A step that needs halving was too inexact: the forcing term is then tightened tenfold and
/// single-precision products are replaced by f64 ones. After [`KRYLOV_MAX_STEPS`] inexact
/// steps without convergence the remaining steps are factorised.
fn krylov_newton(
    (k, scale): Prior<'_>,
    y: &[usize],
    ymat: &Mat<f64>,
    st: &mut NewtonState,
    opts: &NewtonOptions,
) -> Result<bool> {
    let par = opts.par;
    let mut op = crate::krylov::KernelOperator::new(k, opts.cg_f32);
    let mut tol = opts.cg_tol;
    let first = st.steps;
    while st.steps < opts.max_iter {
        if st.steps > first && st.converged_tightly(opts) {
            return Ok(true);
        }
        if st.steps - first >= KRYLOV_MAX_STEPS {
            tracing::debug!(steps = st.steps, "inexact Newton is slow; factorising");
            return Ok(false);
        }
        let pi = softmax_rows(st.f.as_ref());
        let g = &(ymat - &pi) - &st.a;
        let kg = apply_prior(k, scale, g.as_ref(), par);
        let dir = crate::krylov::newton_direction(
            &op,
            scale,
            pi.as_ref(),
            g.as_ref(),
            kg.as_ref(),
            tol,
            opts.cg_max_iter,
            par,
        );
        st.cg_products += dir.products;
        if !dir.converged {
            tracing::debug!(
                step = st.steps,
                products = dir.products,
                "CG did not converge; factorising the remaining Newton steps"
            );
            return Ok(false);
        }
        let a_try = &st.a + &dir.da;
        let f_try = apply_prior(k, scale, a_try.as_ref(), par);
        let halvings = st.accept(a_try, f_try, y, opts);
        st.steps += 1;
        tracing::trace!(
            step = st.steps,
            products = dir.products,
            tol,
            halvings,
            df = st.df,
            dpsi = st.dpsi,
            "inexact Newton step"
        );
        if halvings > 0 && !st.converged_tightly(opts) {
            tol = (tol * 0.1).max(1e-12);
            if matches!(op, crate::krylov::KernelOperator::F32(_)) {
                op = crate::krylov::KernelOperator::new(k, false);
            }
        }
    }
    if st.converged_tightly(opts) {
        return Ok(true);
    }
    Err(ClassifyError::NotConverged {
        iterations: opts.max_iter,
        dpsi: st.dpsi,
        df: st.df,
    })
}

/// Inexact Newton steps after which [`find_mode`] gives up on CG and factorises (exact Newton
/// from a good start needs fewer than 10).
pub const KRYLOV_MAX_STEPS: usize = 40;

/// The block-diagonal prior K̃: the shared kernel matrix and the class scales.
type Prior<'a> = (MatRef<'a, f64>, &'a [f64]);

/// Factorised Newton steps of Algorithm 3.3 with chord steps (see [`find_mode`]).
fn direct_newton(
    prior: Prior<'_>,
    y: &[usize],
    ymat: &Mat<f64>,
    mut st: NewtonState,
    opts: &NewtonOptions,
) -> Result<LaplaceMode> {
    let par = opts.par;
    // The factors in use and the π they were formed at.
    let mut held: Option<(Factors, Mat<f64>)> = None;
    let mut refactor = true;
    let mut factorisations = 0usize;
    let first = st.steps;
    // Every step counts against `max_iter` here, chord steps included.
    let mut taken = st.steps;
    loop {
        let pi = softmax_rows(st.f.as_ref());
        let moved = st.steps > first;
        let newton_done =
            moved && st.dpsi.abs() <= opts.tol_psi * st.psi.abs().max(1.0) && st.df <= opts.tol_f;
        let converged = newton_done && (refactor || st.converged_tightly(opts));
        if refactor || converged {
            drop(held.take()); // free the old factors before forming new ones
            let factors = factorize_scaled(prior.0, prior.1, pi.as_ref(), par)?;
            factorisations += 1;
            if converged {
                return Ok(at_mode(st, ymat, pi, factors, factorisations));
            }
            held = Some((factors, pi.clone()));
        }
        if taken >= opts.max_iter {
            break;
        }
        taken += 1;
        let (factors, pi_w) = held.as_ref().expect("factors held");
        let chord = !refactor;
        let (a_try, f_try) = newton_target(
            prior,
            ymat,
            st.f.as_ref(),
            pi_w.as_ref(),
            pi.as_ref(),
            factors,
            par,
        );
        let df_before = st.df;
        let halvings = st.accept(a_try, f_try, y, opts);
        if halvings > 0 {
            tracing::debug!(step = st.steps, halvings, chord, "Newton step halved");
        }
        tracing::trace!(
            step = st.steps,
            chord,
            df = st.df,
            halvings,
            dpsi = st.dpsi,
            "Newton step"
        );
        // Chord steps are not counted as Newton steps (they reuse a factorisation).
        if !chord {
            st.steps += 1;
        }
        // Keep the factors only while they contract the error well.
        refactor = !opts.chord || halvings > 0 || (chord && st.df > 0.5 * df_before);
    }
    Err(ClassifyError::NotConverged {
        iterations: opts.max_iter,
        dpsi: st.dpsi,
        df: st.df,
    })
}

/// The Newton update of Algorithm 3.3 (lines 10–13): returns (a, f = K a).
/// `pi_w` is the π at which W (and the factors) were formed, `pi` the one at f (they differ
/// in a chord step).
fn newton_target(
    (k, scale): Prior<'_>,
    ymat: &Mat<f64>,
    f: MatRef<'_, f64>,
    pi_w: MatRef<'_, f64>,
    pi: MatRef<'_, f64>,
    fa: &Factors,
    par: Par,
) -> (Mat<f64>, Mat<f64>) {
    let (n, classes) = (f.nrows(), f.ncols());
    // b = W f + y − π with W = D − ΠΠᵀ at pi_w.
    let mut b = Mat::<f64>::zeros(n, classes);
    for i in 0..n {
        let pf: f64 = (0..classes).map(|c| pi_w[(i, c)] * f[(i, c)]).sum();
        for c in 0..classes {
            b[(i, c)] = pi_w[(i, c)] * (f[(i, c)] - pf) + ymat[(i, c)] - pi[(i, c)];
        }
    }
    let kb = apply_prior(k, scale, b.as_ref(), par);
    // c = E K b
    let mut cv = Mat::<f64>::zeros(n, classes);
    for c in 0..classes {
        gemm(
            cv.col_mut(c).as_mat_mut(),
            false,
            fa.e[c].as_ref(),
            kb.col(c).as_mat(),
            1.0,
            par,
        );
    }
    // a = b − c + E R M⁻ᵀ M⁻¹ Rᵀ c
    let mut r = Mat::from_fn(n, 1, |i, _| (0..classes).map(|c| cv[(i, c)]).sum::<f64>());
    chol_solve_in_place(fa.m.as_ref(), r.as_mut(), par);
    let mut a = &b - &cv;
    for c in 0..classes {
        gemm(
            a.col_mut(c).as_mat_mut(),
            true,
            fa.e[c].as_ref(),
            r.as_ref(),
            1.0,
            par,
        );
    }
    let fnew = apply_prior(k, scale, a.as_ref(), par);
    (a, fnew)
}

/// Analytic gradient of log q with respect to the kernel log-parameters, including the
/// implicit term through the mode (GPML §5.5.2). Consumes the factors (E_c is overwritten).
///
/// With Q = (K̃ + W⁻¹)⁻¹ = E − E R G⁻¹ Rᵀ E (G = Σ_c E_c = M Mᵀ) and Σ = (K̃⁻¹ + W)⁻¹:
/// explicit = ½ Σ_c a_cᵀ ∂K a_c − ½ tr(S ∂K), S = Σ_c Q_cc; implicit = rᵀ ∂K̃ a with
/// s = ∂(−½ log|B|)/∂f̂ (from the C×C diagonal blocks of Σ) and r = s − Q K̃ s.
///
/// The diagonal blocks of Σ use E_c K = I − E_c D_c⁻¹ (from E_c = (K + D_c⁻¹)⁻¹), so that
/// M⁻¹ E_c K = M⁻¹ − Y_c D_c⁻¹ with Y_c = M⁻¹ E_c needs no n³ product with K.
/// Cost: M⁻¹ (n³/3), per class Y_c (n³) and Y_cᵀ Y_c (n³): (2C + ⅓) n³.
pub fn gradient(
    x: MatRef<'_, f64>,
    kernel: &RbfKernel,
    k: MatRef<'_, f64>,
    mode: &mut LaplaceMode,
    par: Par,
) -> Result<Vec<f64>> {
    let classes = mode.a.ncols();
    Ok(gradient_scaled(x, kernel, k, &unit_scales(classes), mode, par)?.kernel)
}

/// The gradient of log q for a prior with class blocks `scale[c]`·K (see [`gradient_scaled`]).
pub struct ScaledGradient {
    /// With respect to the kernel's own log-parameters (its log α scales every block at once).
    pub kernel: Vec<f64>,
    /// With respect to log α_c, the log-amplitude of class c alone (block c = α_c² K/α²);
    /// these sum to `kernel[0]`.
    pub class_log_amplitude: Vec<f64>,
    /// The C×C posterior covariance of the latents at each training point, Σ_i\[a,b\] =
    /// Cov(f_i^a, f_i^b) under the Laplace approximation (n·C·C numbers, point-major then
    /// row-major); what [`crate::loo`] needs.
    pub posterior_blocks: Vec<f64>,
}

/// [`gradient`] with class blocks `scale[c]`·K, also with respect to each class's
/// log-amplitude.
///
/// For θ_c = log α_c, ∂K̃/∂θ_c = 2 K_c in block c only, so the explicit part is
/// a_cᵀ K_c a_c − tr(Q_cc K_c) and the implicit one 2 r_cᵀ K_c a_c. The trace needs no n³ work:
/// Q K̃ = W Σ, and with W_cb = δ_cb D_c − D_c D_b (diagonal blocks)
/// tr((WΣ)_cc) = Σ_i π_ic (Σ_i\[c,c\] − Σ_b π_ib Σ_i\[b,c\]) from the per-point C×C blocks of Σ
/// that the implicit term needs anyway.
pub fn gradient_scaled(
    x: MatRef<'_, f64>,
    kernel: &RbfKernel,
    k: MatRef<'_, f64>,
    scale: &[f64],
    mode: &mut LaplaceMode,
    par: Par,
) -> Result<ScaledGradient> {
    if scale.len() != mode.a.ncols() {
        return Err(invalid("one scale per class"));
    }
    let fa = mode
        .factors
        .take()
        .ok_or_else(|| invalid("gradient needs the factors at the mode"))?;
    let Factors { e, m, .. } = fa;
    let n = k.nrows();
    let classes = mode.a.ncols();
    let pi = &mode.pi;
    // Diagonal blocks of Σ: Σ_i[a,b] = δ_ab (K − K E_a K)_ii + (Z_a)_{:,i}·(Z_b)_{:,i},
    // Z_a = M⁻¹ E_a K. With E_a K = I − E_a D_a⁻¹: (K − K E_a K)_ii = (d_ai − E_a,ii) / d_ai².
    // Where π is tiny the identity cancels badly; those columns are computed directly.
    const TINY: f64 = 1e-10;
    let mut sig = vec![0.0; n * classes * classes];
    for (c, ec) in e.iter().enumerate() {
        for i in 0..n {
            let d = pi[(i, c)];
            if d >= TINY {
                sig[(i * classes + c) * classes + c] = (d - ec[(i, i)]) / (d * d);
            }
        }
    }
    let mut minv = Mat::<f64>::zeros(n, n);
    faer::linalg::triangular_inverse::invert_lower_triangular(minv.as_mut(), m.as_ref(), par);
    // Y_c = M⁻¹ E_c and S = Σ_c (E_c − Y_cᵀ Y_c) (lower triangle, then symmetrised).
    // With class scales, S = Σ_c scale_c (E_c − Y_cᵀ Y_c) (the blocks' ∂K̃ are scale_c ∂K).
    // With several threads the classes are split into contiguous groups, each with its own
    // partial S (one n×n buffer per extra thread).
    let threads = class_threads(par, n).min(classes);
    let inner = if threads > 1 { Par::Seq } else { par };
    let group = |mut es: Vec<(usize, Mat<f64>)>| -> (Mat<f64>, Vec<Mat<f64>>) {
        let mut s = Mat::<f64>::zeros(n, n);
        for (c, yc) in es.iter_mut() {
            let sc = scale[*c];
            if sc == 1.0 {
                s += &*yc;
            } else {
                s += &*yc * sc;
            }
            solve_lower_in_place(m.as_ref(), yc.as_mut(), inner);
            tri_matmul(
                s.as_mut(),
                BlockStructure::TriangularLower,
                Accum::Add,
                yc.transpose(),
                BlockStructure::Rectangular,
                yc.as_ref(),
                BlockStructure::Rectangular,
                -sc,
                inner,
            );
        }
        (s, es.into_iter().map(|(_, yc)| yc).collect())
    };
    let e: Vec<(usize, Mat<f64>)> = e.into_iter().enumerate().collect();
    let (mut s, y) = if threads > 1 {
        use rayon::prelude::*;
        let per = classes.div_ceil(threads);
        let mut groups: Vec<Vec<(usize, Mat<f64>)>> = Vec::new();
        let mut it = e.into_iter().peekable();
        while it.peek().is_some() {
            groups.push(it.by_ref().take(per).collect());
        }
        let parts: Vec<(Mat<f64>, Vec<Mat<f64>>)> = groups.into_par_iter().map(group).collect();
        let mut s: Option<Mat<f64>> = None;
        let mut y = Vec::with_capacity(classes);
        for (sp, ys) in parts {
            match s.as_mut() {
                Some(acc) => *acc += &sp,
                None => s = Some(sp),
            }
            y.extend(ys);
        }
        (s.expect("at least one class"), y)
    } else {
        group(e)
    };
    symmetrize_from_lower(s.as_mut());
    let mut zi = vec![0.0; n * classes];
    for i in 0..n {
        for c in 0..classes {
            let d = pi[(i, c)];
            let z = &mut zi[c * n..(c + 1) * n];
            if d >= TINY {
                let yc = y[c].col(i);
                for r in 0..n {
                    z[r] = minv[(r, i)] - yc[r] / d;
                }
            } else {
                // Z_c e_i = Y_c K_c e_i; (K_c E_c K_c)_ii = K_c,iᵀ M (Y_c K_c,i).
                let sc = scale[c];
                let mut zc = Mat::<f64>::zeros(n, 1);
                gemm(zc.as_mut(), false, y[c].as_ref(), k.subcols(i, 1), sc, par);
                let mut ekc = Mat::<f64>::zeros(n, 1);
                gemm(ekc.as_mut(), false, m.as_ref(), zc.as_ref(), 1.0, par);
                let kek: f64 = (0..n).map(|r| sc * k[(r, i)] * ekc[(r, 0)]).sum();
                sig[(i * classes + c) * classes + c] = sc * k[(i, i)] - kek;
                for r in 0..n {
                    z[r] = zc[(r, 0)];
                }
            }
        }
        for a in 0..classes {
            for b in a..classes {
                let dot: f64 = (0..n).map(|r| zi[a * n + r] * zi[b * n + r]).sum();
                sig[(i * classes + a) * classes + b] += dot;
                if b != a {
                    sig[(i * classes + b) * classes + a] += dot;
                }
            }
        }
    }
    drop(minv);
    // s_ic = −½ π_c [Σ_cc − Σ_a Σ_aa π_a − 2 (Σ π)_c + 2 πᵀΣπ]
    let mut sv = Mat::<f64>::zeros(n, classes);
    for i in 0..n {
        let blk = &sig[i * classes * classes..(i + 1) * classes * classes];
        let p: Vec<f64> = (0..classes).map(|c| pi[(i, c)]).collect();
        let t: f64 = (0..classes).map(|c| blk[c * classes + c] * p[c]).sum();
        let u: Vec<f64> = (0..classes)
            .map(|c| (0..classes).map(|b| blk[c * classes + b] * p[b]).sum())
            .collect();
        let v: f64 = (0..classes).map(|c| p[c] * u[c]).sum();
        for c in 0..classes {
            sv[(i, c)] = -0.5 * p[c] * (blk[c * classes + c] - t - 2.0 * u[c] + 2.0 * v);
        }
    }
    // tr((WΣ)_cc) = tr(Q_cc K_c), for the class amplitudes (see above).
    let trace_qk: Vec<f64> = (0..classes)
        .map(|c| {
            (0..n)
                .map(|i| {
                    let blk = &sig[i * classes * classes..(i + 1) * classes * classes];
                    let pb: f64 = (0..classes)
                        .map(|b| pi[(i, b)] * blk[b * classes + c])
                        .sum();
                    pi[(i, c)] * (blk[c * classes + c] - pb)
                })
                .sum()
        })
        .collect();
    // r = s − Q K̃ s, with E_c v = M (Y_c v).
    let ks = apply_prior(k, scale, sv.as_ref(), par);
    let apply_e = |c: usize, v: MatRef<'_, f64>| -> Mat<f64> {
        let mut t = Mat::<f64>::zeros(n, 1);
        gemm(t.as_mut(), false, y[c].as_ref(), v, 1.0, par);
        let mut out = Mat::<f64>::zeros(n, 1);
        tri_matmul(
            out.as_mut(),
            BlockStructure::Rectangular,
            Accum::Replace,
            m.as_ref(),
            BlockStructure::TriangularLower,
            t.as_ref(),
            BlockStructure::Rectangular,
            1.0,
            par,
        );
        out
    };
    let ek: Vec<Mat<f64>> = (0..classes)
        .map(|c| apply_e(c, ks.col(c).as_mat()))
        .collect();
    let mut h = Mat::from_fn(n, 1, |i, _| ek.iter().map(|v| v[(i, 0)]).sum::<f64>());
    chol_solve_in_place(m.as_ref(), h.as_mut(), par);
    let mut r = sv;
    for c in 0..classes {
        let eh = apply_e(c, h.as_ref());
        for i in 0..n {
            r[(i, c)] -= ek[c][(i, 0)] - eh[(i, 0)];
        }
    }
    drop(y);
    drop(m);
    // Class amplitudes: (a_c + 2 r_c)ᵀ K_c a_c − tr(Q_cc K_c).
    let ka = apply_prior(k, scale, mode.a.as_ref(), par);
    let class_log_amplitude = (0..classes)
        .map(|c| {
            let q: f64 = (0..n)
                .map(|i| (mode.a[(i, c)] + 2.0 * r[(i, c)]) * ka[(i, c)])
                .sum();
            q - trace_qk[c]
        })
        .collect();
    drop(ka);
    // Ω = ½ A Aᵀ − ½ S + R Aᵀ, the A on the right scaled by class (only its symmetric part
    // matters).
    let mut omega = s;
    omega *= -0.5;
    let mut half_a = mode.a.clone();
    half_a *= 0.5;
    half_a += &r;
    let mut a_scaled = mode.a.clone();
    scale_columns(a_scaled.as_mut(), scale);
    gemm(
        omega.as_mut(),
        true,
        half_a.as_ref(),
        a_scaled.transpose(),
        1.0,
        par,
    );
    Ok(ScaledGradient {
        kernel: kernel.grad_contract(x, k, omega.as_ref(), par),
        class_log_amplitude,
        posterior_blocks: sig,
    })
}

/// The softmax Laplace inference (Algorithm 3.3), warm-started from a = y − π(f) of a nearby
/// mode.
pub struct SoftmaxLaplace {
    y: Vec<usize>,
    classes: usize,
}

impl SoftmaxLaplace {
    /// For labels in 0..classes.
    pub fn new(y: &[usize], classes: usize) -> Self {
        Self {
            y: y.to_vec(),
            classes,
        }
    }
}

impl Inference for SoftmaxLaplace {
    fn latents(&self) -> usize {
        self.classes
    }

    fn find_mode(
        &self,
        k: MatRef<'_, f64>,
        scale: &[f64],
        warm: Option<MatRef<'_, f64>>,
        newton: &NewtonOptions,
    ) -> Result<Box<dyn Mode>> {
        let m = find_mode_scaled(k, scale, &self.y, self.classes, warm, newton)?;
        Ok(Box::new(m))
    }

    /// The factors at f̂ directly: one factorisation instead of Newton's several.
    fn rebuild(
        &self,
        k: MatRef<'_, f64>,
        scale: &[f64],
        f_hat: Mat<f64>,
        newton: &NewtonOptions,
    ) -> Result<Box<dyn Mode>> {
        let pi = softmax_rows(f_hat.as_ref());
        let factors = factorize_scaled(k, scale, pi.as_ref(), newton.par)?;
        let a = &one_hot(&self.y, self.classes) - &pi;
        let psi = psi(f_hat.as_ref(), a.as_ref(), &self.y);
        let logq = psi - factors.sum_z - factors.sum_log_diag_m;
        Ok(Box::new(LaplaceMode {
            f: f_hat,
            a,
            pi,
            psi,
            logq,
            iterations: 0,
            factorisations: 1,
            cg_products: 0,
            factors: Some(factors),
        }))
    }

    /// a0 = y − softmax(f0) is K⁻¹ f at a mode; a good warm start for a nearby one.
    fn warm_start(&self, f: MatRef<'_, f64>) -> Option<Mat<f64>> {
        let pi = softmax_rows(f);
        Some(&one_hot(&self.y, self.classes) - &pi)
    }
}

impl Mode for LaplaceMode {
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
        scale: &[f64],
        par: Par,
    ) -> Result<HyperGradient> {
        let g = gradient_scaled(x, kernel, k, scale, self, par)?;
        Ok(HyperGradient {
            kernel: g.kernel,
            class_log_amplitude: g.class_log_amplitude,
        })
    }

    fn into_warm(self: Box<Self>) -> Option<Mat<f64>> {
        Some(self.a)
    }

    fn into_posterior(mut self: Box<Self>, scale: &[f64]) -> (Mat<f64>, Box<dyn Posterior>) {
        let factors = self.factors.take().expect("factors at the mode");
        let pred =
            PredictiveFactors::new_scaled(factors, PredictPrecision::default(), scale.to_vec());
        let LaplaceMode { f, a, .. } = *self;
        (f, Box::new(SoftmaxPosterior { a, pred }))
    }
}

/// What softmax prediction needs (Algorithm 3.4): a = y − π̂ and the predictive factors.
pub struct SoftmaxPosterior {
    a: Mat<f64>,
    pred: PredictiveFactors,
}

impl Posterior for SoftmaxPosterior {
    fn moments(&self, ks: MatRef<'_, f64>, prior_var: f64, par: Par) -> Moments {
        self.pred.moments(ks, prior_var, self.a.as_ref(), par)
    }

    fn probabilities(
        &self,
        mean: MatRef<'_, f64>,
        cov: &[Mat<f64>],
        method: ProbabilityMethod,
        draws: Draws<'_>,
    ) -> Result<Mat<f64>> {
        let (m, c) = (mean.nrows(), mean.ncols());
        let draws = match method {
            ProbabilityMethod::MonteCarlo { draws: d, seed } => Some(draws(d, seed)),
            _ => None,
        };
        let mut proba = Mat::<f64>::zeros(m, c);
        for j in 0..m {
            let mu: Vec<f64> = (0..c).map(|k| mean[(j, k)]).collect();
            let p = class_probabilities(&mu, cov[j].as_ref(), method, draws.as_deref())?;
            for k in 0..c {
                proba[(j, k)] = p[k];
            }
        }
        Ok(proba)
    }

    /// The mean and the contrast variance straight from the factors ([`crate::predictor`]):
    /// n² flops per point for the variance instead of 3C n² for Σ*.
    fn plug_in(&self, ks: MatRef<'_, f64>, prior_var: f64, par: Par) -> PlugIn {
        let (mean, latent_var) =
            self.pred
                .mean_and_contrast_variance(ks, prior_var, self.a.as_ref(), par);
        let (m, c) = (mean.nrows(), mean.ncols());
        let mut proba = Mat::<f64>::zeros(m, c);
        for j in 0..m {
            let mu: Vec<f64> = (0..c).map(|k| mean[(j, k)]).collect();
            let p = crate::likelihood::softmax(&mu);
            for k in 0..c {
                proba[(j, k)] = p[k];
            }
        }
        (mean, proba, latent_var)
    }

    fn with_precision(
        self: Box<Self>,
        precision: PredictPrecision,
        par: Par,
    ) -> Box<dyn Posterior> {
        let SoftmaxPosterior { a, pred } = *self;
        Box::new(SoftmaxPosterior {
            a,
            pred: pred.with_precision(precision, par),
        })
    }
}
