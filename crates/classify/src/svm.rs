//! The SVM baseline: multi-class RBF SVM, one-vs-one, each pair solved by SMO as libsvm does it
//! (WSS3 working-set selection of Fan, Chen & Lin 2005, no shrinking), probabilities from
//! Platt sigmoids fitted on 5-fold decision values (Lin, Lin & Weng 2007) coupled pairwise
//! (Wu, Lin & Weng 2004, method 2) as `libsvm -b 1` and scikit-learn's
//! `SVC(probability=True)` do; C and γ by seeded cross-validation.
//!
//! Kernel matrices come from one matrix product per problem (squared distances as libsvm's
//! `‖a‖² + ‖b‖² − 2 a·b`), each pair's distances are made once and shared by its probability
//! folds and, in the hyper-parameter search, by every (C, γ) of a fold; batch prediction takes
//! each machine's kernel against all rows as a product too.

use crate::error::{Result, invalid};
use faer::{Mat, MatRef};
use rand::{RngExt, SeedableRng};
use serde::{Deserialize, Serialize};

const TAU: f64 = 1e-12;

/// `exp(−γ ‖a − b‖²)`.
fn rbf(a: &[f64], b: &[f64], gamma: f64) -> f64 {
    let s: f64 = a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum();
    (-gamma * s).exp()
}

/// Squared distances between the rows of `x` (row-major, `n × n`, exactly symmetric with a
/// zero diagonal), computed as libsvm does for its RBF kernel, `‖a‖² + ‖b‖² − 2 a·b`: the
/// dot products as one matrix product rather than a loop over the pairs (≈ 20× faster at
/// n = 640, d = 256).
fn sq_dists(x: &[Vec<f64>]) -> Vec<f64> {
    let n = x.len();
    let mut d2 = sq_dists_cross(x, x);
    // The product's rounding may differ between (i, j) and (j, i): the lower triangle wins.
    for i in 0..n {
        d2[i * n + i] = 0.0;
        for j in 0..i {
            d2[j * n + i] = d2[i * n + j];
        }
    }
    d2
}

/// Squared distances from every row of `a` to every row of `b` (row-major, `a.len() ×
/// b.len()`), as in [`sq_dists`], clamped at zero.
fn sq_dists_cross(a: &[Vec<f64>], b: &[Vec<f64>]) -> Vec<f64> {
    let d = a.first().or(b.first()).map_or(0, Vec::len);
    let (ma, mb) = (
        Mat::<f64>::from_fn(a.len(), d, |i, j| a[i][j]),
        Mat::<f64>::from_fn(b.len(), d, |i, j| b[i][j]),
    );
    let mut g = Mat::<f64>::zeros(a.len(), b.len());
    // (Through the wrapper that leaves the vector registers clean: the `exp` of the kernel
    // would otherwise pay an SSE/AVX transition each, `linalg::clean_simd_state`.)
    crate::linalg::gemm(
        g.as_mut(),
        false,
        ma.as_ref(),
        mb.transpose(),
        1.0,
        faer::Par::Seq,
    );
    let sq = |v: &[f64]| v.iter().map(|t| t * t).sum::<f64>();
    let nb: Vec<f64> = b.iter().map(|v| sq(v)).collect();
    let mut d2 = Vec::with_capacity(a.len() * b.len());
    for (i, ai) in a.iter().enumerate() {
        let na = sq(ai);
        d2.extend((0..b.len()).map(|j| (na + nb[j] - 2.0 * g[(i, j)]).max(0.0)));
    }
    d2
}

/// The RBF kernel `exp(−γ d²)` of squared distances.
fn exp_kernel(d2: &[f64], gamma: f64) -> Vec<f64> {
    d2.iter().map(|&d| (-gamma * d).exp()).collect()
}

/// The rows and columns `idx` of the row-major `n × n` matrix `k`.
fn submatrix(k: &[f64], n: usize, idx: &[usize]) -> Vec<f64> {
    let mut out = Vec::with_capacity(idx.len() * idx.len());
    for &i in idx {
        let row = &k[i * n..(i + 1) * n];
        out.extend(idx.iter().map(|&j| row[j]));
    }
    out
}

/// One-vs-one voting: `decision(p)` is machine `p`'s decision value (pairs (0,1), (0,2), …;
/// positive for the first class). Ties go to the lower class.
fn vote(classes: usize, mut decision: impl FnMut(usize) -> f64) -> usize {
    let mut votes = vec![0usize; classes];
    for (p, (a, b)) in class_pairs(classes).enumerate() {
        if decision(p) > 0.0 {
            votes[a] += 1
        } else {
            votes[b] += 1
        }
    }
    crate::metrics::argmax(&votes.iter().map(|&v| v as f64).collect::<Vec<_>>())
}

fn rows(x: MatRef<'_, f64>) -> Vec<Vec<f64>> {
    (0..x.nrows())
        .map(|i| x.row(i).iter().copied().collect())
        .collect()
}

/// One binary machine: decision f(x) = Σ coef_i K(sv_i, x) − rho.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct BinarySvm {
    /// Support vectors.
    pub sv: Vec<Vec<f64>>,
    /// α_i y_i of each support vector.
    pub coef: Vec<f64>,
    /// Offset ρ.
    pub rho: f64,
    /// Platt sigmoid P(+1|f) = 1 / (1 + exp(A f + B)).
    pub platt: (f64, f64),
}

impl BinarySvm {
    /// Decision value at `x`.
    pub fn decision(&self, x: &[f64], gamma: f64) -> f64 {
        self.decision_from_kernel(self.sv.iter().map(|s| rbf(s, x, gamma)))
    }

    /// Σ coef_i k_i − ρ for the kernel values k_i between the support vectors and a point.
    fn decision_from_kernel(&self, kernel: impl Iterator<Item = f64>) -> f64 {
        kernel.zip(&self.coef).map(|(k, c)| c * k).sum::<f64>() - self.rho
    }
}

/// SMO on the C-SVC dual: min ½ αᵀQα − eᵀα, 0 ≤ α ≤ C, yᵀα = 0, Q_ij = y_i y_j K_ij.
/// Returns (α, ρ). `k` is the full kernel matrix (row-major n×n).
pub fn smo(k: &[f64], y: &[f64], c: f64, eps: f64) -> (Vec<f64>, f64) {
    let n = y.len();
    let q = |i: usize, j: usize| y[i] * y[j] * k[i * n + j];
    let mut alpha = vec![0.0; n];
    let mut g = vec![-1.0; n];
    let upper = |a: f64| a >= c;
    let lower = |a: f64| a <= 0.0;
    let max_iter = (100 * n).max(10_000_000);
    for _ in 0..max_iter {
        // WSS3: i maximises −y_t G_t over I_up; j minimises the second-order gain over I_low.
        let mut gmax = f64::NEG_INFINITY;
        let mut gi = usize::MAX;
        for t in 0..n {
            if y[t] > 0.0 {
                if !upper(alpha[t]) && -g[t] >= gmax {
                    gmax = -g[t];
                    gi = t;
                }
            } else if !lower(alpha[t]) && g[t] >= gmax {
                gmax = g[t];
                gi = t;
            }
        }
        let mut gmax2 = f64::NEG_INFINITY;
        let mut gj = usize::MAX;
        let mut obj_min = f64::INFINITY;
        for t in 0..n {
            if gi == usize::MAX {
                break;
            }
            let (grad_diff, qc) = if y[t] > 0.0 {
                if lower(alpha[t]) {
                    continue;
                }
                gmax2 = gmax2.max(g[t]);
                (
                    gmax + g[t],
                    k[gi * n + gi] + k[t * n + t] - 2.0 * y[gi] * q(gi, t),
                )
            } else {
                if upper(alpha[t]) {
                    continue;
                }
                gmax2 = gmax2.max(-g[t]);
                (
                    gmax - g[t],
                    k[gi * n + gi] + k[t * n + t] + 2.0 * y[gi] * q(gi, t),
                )
            };
            if grad_diff > 0.0 {
                let obj = -grad_diff * grad_diff / if qc > 0.0 { qc } else { TAU };
                if obj <= obj_min {
                    gj = t;
                    obj_min = obj;
                }
            }
        }
        if gi == usize::MAX || gj == usize::MAX || gmax + gmax2 < eps {
            break;
        }
        let (i, j) = (gi, gj);
        let (old_i, old_j) = (alpha[i], alpha[j]);
        let qij = q(i, j);
        if y[i] != y[j] {
            let qc = (k[i * n + i] + k[j * n + j] + 2.0 * qij).max(TAU);
            let delta = (-g[i] - g[j]) / qc;
            let diff = alpha[i] - alpha[j];
            alpha[i] += delta;
            alpha[j] += delta;
            if diff > 0.0 {
                if alpha[j] < 0.0 {
                    alpha[j] = 0.0;
                    alpha[i] = diff;
                }
            } else if alpha[i] < 0.0 {
                alpha[i] = 0.0;
                alpha[j] = -diff;
            }
            if diff > 0.0 {
                if alpha[i] > c {
                    alpha[i] = c;
                    alpha[j] = c - diff;
                }
            } else if alpha[j] > c {
                alpha[j] = c;
                alpha[i] = c + diff;
            }
        } else {
            let qc = (k[i * n + i] + k[j * n + j] - 2.0 * qij).max(TAU);
            let delta = (g[i] - g[j]) / qc;
            let sum = alpha[i] + alpha[j];
            alpha[i] -= delta;
            alpha[j] += delta;
            if sum > c {
                if alpha[i] > c {
                    alpha[i] = c;
                    alpha[j] = sum - c;
                }
            } else if alpha[j] < 0.0 {
                alpha[j] = 0.0;
                alpha[i] = sum;
            }
            if sum > c {
                if alpha[j] > c {
                    alpha[j] = c;
                    alpha[i] = sum - c;
                }
            } else if alpha[i] < 0.0 {
                alpha[i] = 0.0;
                alpha[j] = sum;
            }
        }
        let (di, dj) = (alpha[i] - old_i, alpha[j] - old_j);
        for t in 0..n {
            g[t] += q(i, t) * di + q(j, t) * dj;
        }
    }
    // ρ: mean of y G over free vectors, else the middle of the feasible interval.
    let (mut ub, mut lb, mut sum, mut free) = (f64::INFINITY, f64::NEG_INFINITY, 0.0, 0usize);
    for t in 0..n {
        let yg = y[t] * g[t];
        if upper(alpha[t]) {
            if y[t] < 0.0 {
                ub = ub.min(yg)
            } else {
                lb = lb.max(yg)
            }
        } else if lower(alpha[t]) {
            if y[t] > 0.0 {
                ub = ub.min(yg)
            } else {
                lb = lb.max(yg)
            }
        } else {
            free += 1;
            sum += yg;
        }
    }
    let rho = if free > 0 {
        sum / free as f64
    } else {
        0.5 * (ub + lb)
    };
    (alpha, rho)
}

/// One one-vs-one problem: the rows of classes `a` (+1) and `b` (−1), and their squared
/// distances ([`sq_dists`]), from which the kernel matrix of any γ is made.
struct PairProblem {
    a: usize,
    b: usize,
    x: Vec<Vec<f64>>,
    y: Vec<f64>,
    d2: Vec<f64>,
}

/// The one-vs-one pairs of `classes` classes, in the machines' order (0,1), (0,2), …
fn class_pairs(classes: usize) -> impl Iterator<Item = (usize, usize)> {
    (0..classes).flat_map(move |a| (a + 1..classes).map(move |b| (a, b)))
}

/// The problem of classes `a` against `b` among rows `x` with labels `y`. Made one pair at a
/// time (its distance matrix is the memory of training: 52 MB for a pair of 2,560 rows).
fn pair_problem(x: &[Vec<f64>], y: &[usize], a: usize, b: usize) -> PairProblem {
    let idx: Vec<usize> = (0..y.len()).filter(|&i| y[i] == a || y[i] == b).collect();
    let xs: Vec<Vec<f64>> = idx.iter().map(|&i| x[i].clone()).collect();
    let ys = idx
        .iter()
        .map(|&i| if y[i] == a { 1.0 } else { -1.0 })
        .collect();
    let d2 = sq_dists(&xs);
    PairProblem {
        a,
        b,
        x: xs,
        y: ys,
        d2,
    }
}

/// The decision value `Σ α_s y_s K(s, ·) − ρ` of an SMO solution (`alpha`, `rho`) for
/// labels `y`, the kernel values at the point given by `kernel(s)`; only support vectors
/// (α_s > 0) are summed, in index order, as [`BinarySvm::decision`] does.
fn dual_decision(alpha: &[f64], y: &[f64], rho: f64, kernel: impl Fn(usize) -> f64) -> f64 {
    (0..alpha.len())
        .filter(|&s| alpha[s] > 0.0)
        .map(|s| alpha[s] * y[s] * kernel(s))
        .sum::<f64>()
        - rho
}

/// The machine of rows `x` with labels `y` (±1) and their kernel matrix `k`.
fn train_binary(x: &[Vec<f64>], y: &[f64], k: &[f64], c: f64) -> BinarySvm {
    let n = x.len();
    let (alpha, rho) = smo(k, y, c, 1e-3);
    let (mut sv, mut coef) = (Vec::new(), Vec::new());
    for i in 0..n {
        if alpha[i] > 0.0 {
            sv.push(x[i].clone());
            coef.push(alpha[i] * y[i]);
        }
    }
    BinarySvm {
        sv,
        coef,
        rho,
        platt: (0.0, 0.0),
    }
}

/// Platt's sigmoid fitted by the Newton method of Lin, Lin & Weng (2007), as in libsvm.
pub fn sigmoid_train(dec: &[f64], positive: &[bool]) -> (f64, f64) {
    let prior1 = positive.iter().filter(|&&p| p).count() as f64;
    let prior0 = dec.len() as f64 - prior1;
    let (hi, lo) = ((prior1 + 1.0) / (prior1 + 2.0), 1.0 / (prior0 + 2.0));
    let t: Vec<f64> = positive.iter().map(|&p| if p { hi } else { lo }).collect();
    let fval_at = |a: f64, b: f64| -> f64 {
        dec.iter()
            .zip(&t)
            .map(|(d, ti)| {
                let f = d * a + b;
                if f >= 0.0 {
                    ti * f + (-f).exp().ln_1p()
                } else {
                    (ti - 1.0) * f + f.exp().ln_1p()
                }
            })
            .sum()
    };
    let (mut a, mut b) = (0.0, ((prior0 + 1.0) / (prior1 + 1.0)).ln());
    let mut fval = fval_at(a, b);
    for _ in 0..100 {
        let (mut h11, mut h22, mut h21, mut g1, mut g2) = (1e-12, 1e-12, 0.0, 0.0, 0.0);
        for (d, ti) in dec.iter().zip(&t) {
            let f = d * a + b;
            let (p, q) = if f >= 0.0 {
                let e = (-f).exp();
                (e / (1.0 + e), 1.0 / (1.0 + e))
            } else {
                let e = f.exp();
                (1.0 / (1.0 + e), e / (1.0 + e))
            };
            let d2 = p * q;
            h11 += d * d * d2;
            h22 += d2;
            h21 += d * d2;
            let d1 = ti - p;
            g1 += d * d1;
            g2 += d1;
        }
        if g1.abs() < 1e-5 && g2.abs() < 1e-5 {
            break;
        }
        let det = h11 * h22 - h21 * h21;
        let da = -(h22 * g1 - h21 * g2) / det;
        let db = -(-h21 * g1 + h11 * g2) / det;
        let gd = g1 * da + g2 * db;
        let mut step = 1.0;
        while step >= 1e-10 {
            let (na, nb) = (a + step * da, b + step * db);
            let nf = fval_at(na, nb);
            if nf < fval + 1e-4 * step * gd {
                a = na;
                b = nb;
                fval = nf;
                break;
            }
            step /= 2.0;
        }
        if step < 1e-10 {
            break;
        }
    }
    (a, b)
}

/// Pairwise coupling, method 2 of Wu, Lin & Weng (2004): `r[i][j]` ≈ P(i | i or j).
pub fn couple(r: &[Vec<f64>]) -> Vec<f64> {
    let k = r.len();
    if k == 2 {
        return vec![r[0][1], r[1][0]];
    }
    let mut q = vec![vec![0.0; k]; k];
    for t in 0..k {
        for j in 0..k {
            if j != t {
                q[t][t] += r[j][t] * r[j][t];
                q[t][j] = -r[j][t] * r[t][j];
            }
        }
    }
    let mut p = vec![1.0 / k as f64; k];
    let mut qp = vec![0.0; k];
    let eps = 0.005 / k as f64;
    for _ in 0..k.max(100) {
        let mut pqp = 0.0;
        for t in 0..k {
            qp[t] = (0..k).map(|j| q[t][j] * p[j]).sum();
            pqp += p[t] * qp[t];
        }
        if (0..k).map(|t| (qp[t] - pqp).abs()).fold(0.0, f64::max) < eps {
            break;
        }
        for t in 0..k {
            let diff = (-qp[t] + pqp) / q[t][t];
            p[t] += diff;
            pqp = (pqp + diff * (diff * q[t][t] + 2.0 * qp[t])) / ((1.0 + diff) * (1.0 + diff));
            for j in 0..k {
                qp[j] = (qp[j] + diff * q[t][j]) / (1.0 + diff);
                p[j] /= 1.0 + diff;
            }
        }
    }
    p
}

/// A trained one-vs-one RBF SVM.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Svm {
    /// Number of classes.
    pub classes: usize,
    /// Box constraint C.
    pub c: f64,
    /// RBF width γ of exp(−γ‖x − x'‖²).
    pub gamma: f64,
    /// Feature dimension.
    pub dim: usize,
    /// Machines for pairs (i, j), i < j, in order (0,1), (0,2), … ; class i is the +1 side.
    pub machines: Vec<BinarySvm>,
}

/// Settings of [`Svm::fit`].
#[derive(Clone, Debug)]
pub struct SvmOptions {
    /// Fixed (C, γ); `None` chooses them by cross-validation over a grid.
    pub hyper: Option<(f64, f64)>,
    /// Seed of the fold assignment (probability folds and hyper-parameter CV).
    pub seed: u64,
    /// Folds of the hyper-parameter search.
    pub folds: usize,
}

impl Default for SvmOptions {
    fn default() -> Self {
        Self {
            hyper: None,
            seed: 0,
            folds: 5,
        }
    }
}

/// scikit-learn's `gamma='scale'`: 1 / (d · Var\[X\]).
pub fn gamma_scale(x: MatRef<'_, f64>) -> f64 {
    let n = (x.nrows() * x.ncols()) as f64;
    let mean: f64 = (0..x.ncols()).map(|j| x.col(j).sum()).sum::<f64>() / n;
    let var: f64 = (0..x.ncols())
        .map(|j| x.col(j).iter().map(|v| (v - mean).powi(2)).sum::<f64>())
        .sum::<f64>()
        / n;
    if var > 0.0 {
        1.0 / (x.ncols() as f64 * var)
    } else {
        1.0
    }
}

fn fold_of(n: usize, folds: usize, seed: u64) -> Vec<usize> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut perm: Vec<usize> = (0..n).collect();
    for i in (1..n).rev() {
        let j = rng.random_range(0..=i);
        perm.swap(i, j);
    }
    let mut f = vec![0; n];
    for (pos, &i) in perm.iter().enumerate() {
        f[i] = pos % folds;
    }
    f
}

impl Svm {
    /// Train on rows `x` with labels in 0..classes.
    pub fn fit(x: MatRef<'_, f64>, y: &[usize], classes: usize, opts: &SvmOptions) -> Result<Self> {
        if x.nrows() != y.len() || classes < 2 || y.iter().any(|&l| l >= classes) {
            return Err(invalid("SVM needs one label in 0..classes (≥ 2) per row"));
        }
        let (c, gamma) = match opts.hyper {
            Some(h) => h,
            None => Self::select(x, y, classes, opts)?,
        };
        if !(c > 0.0 && gamma > 0.0) {
            return Err(invalid("SVM C and gamma must be positive"));
        }
        let xr = rows(x);
        Ok(Self::train(&xr, y, classes, c, gamma, opts.seed, true))
    }

    fn train(
        x: &[Vec<f64>],
        y: &[usize],
        classes: usize,
        c: f64,
        gamma: f64,
        seed: u64,
        probability: bool,
    ) -> Self {
        let machines = class_pairs(classes)
            .map(|(a, b)| {
                let p = pair_problem(x, y, a, b);
                let k = exp_kernel(&p.d2, gamma);
                let mut m = train_binary(&p.x, &p.y, &k, c);
                if probability {
                    m.platt = platt_by_cv(&k, &p.y, c, seed ^ ((p.a * classes + p.b) as u64));
                }
                m
            })
            .collect();
        Self {
            classes,
            c,
            gamma,
            dim: x.first().map_or(0, Vec::len),
            machines,
        }
    }

    /// Grid search over C ∈ {0.1, 1, 10, 100} × γ ∈ γ_scale·{¼, 1, 4} by k-fold accuracy.
    fn select(
        x: MatRef<'_, f64>,
        y: &[usize],
        classes: usize,
        opts: &SvmOptions,
    ) -> Result<(f64, f64)> {
        let g0 = gamma_scale(x);
        let xr = rows(x);
        let folds = fold_of(y.len(), opts.folds.max(2), opts.seed);
        const CS: [f64; 4] = [0.1, 1.0, 10.0, 100.0];
        const GAMMAS: [f64; 3] = [0.25, 1.0, 4.0];
        // Held-out hits per (C, γ), summed over the folds.
        let mut hits = [[0usize; GAMMAS.len()]; CS.len()];
        for f in 0..opts.folds.max(2) {
            let tr: Vec<usize> = (0..y.len()).filter(|&i| folds[i] != f).collect();
            let te: Vec<usize> = (0..y.len()).filter(|&i| folds[i] == f).collect();
            let xt: Vec<Vec<f64>> = tr.iter().map(|&i| xr[i].clone()).collect();
            let yt: Vec<usize> = tr.iter().map(|&i| y[i]).collect();
            let xte: Vec<Vec<f64>> = te.iter().map(|&i| xr[i].clone()).collect();
            // Decision values of every held-out row by every machine at every (C, γ), at
            // ((c · |γ| + γ) · |te| + row) · pairs + machine. Each pair's distances are made
            // once per fold (within the pair, and from the held-out rows to it), its kernels
            // once per γ, shared by every C.
            let (ng, nt) = (GAMMAS.len(), te.len());
            let npairs = classes * (classes - 1) / 2;
            let mut dec = vec![0.0; CS.len() * ng * nt * npairs];
            for (p, (a, b)) in class_pairs(classes).enumerate() {
                let pair = pair_problem(&xt, &yt, a, b);
                let cross = sq_dists_cross(&xte, &pair.x);
                let n = pair.y.len();
                for (gi, &gm) in GAMMAS.iter().enumerate() {
                    let gamma = g0 * gm;
                    let (k, kx) = (exp_kernel(&pair.d2, gamma), exp_kernel(&cross, gamma));
                    for ci in 0..CS.len() {
                        let (alpha, rho) = smo(&k, &pair.y, CS[ci], 1e-3);
                        for t in 0..nt {
                            let row = &kx[t * n..(t + 1) * n];
                            dec[((ci * ng + gi) * nt + t) * npairs + p] =
                                dual_decision(&alpha, &pair.y, rho, |s| row[s]);
                        }
                    }
                }
            }
            for (ci, h) in hits.iter_mut().enumerate() {
                for (gi, h) in h.iter_mut().enumerate() {
                    let at = |t: usize, p: usize| dec[((ci * ng + gi) * nt + t) * npairs + p];
                    *h += te
                        .iter()
                        .enumerate()
                        .filter(|&(t, &i)| vote(classes, |p| at(t, p)) == y[i])
                        .count();
                }
            }
        }
        // The first best in the order C, then γ.
        let mut best = (f64::NEG_INFINITY, 1.0, g0);
        for (ci, &c) in CS.iter().enumerate() {
            for (gi, &gm) in GAMMAS.iter().enumerate() {
                let gamma = g0 * gm;
                let acc = hits[ci][gi] as f64 / y.len() as f64;
                tracing::debug!(c, gamma, acc, "SVM cross-validation");
                if acc > best.0 {
                    best = (acc, c, gamma);
                }
            }
        }
        tracing::info!(
            c = best.1,
            gamma = best.2,
            cv_accuracy = best.0,
            "SVM hyper-parameters"
        );
        Ok((best.1, best.2))
    }

    /// Class by one-vs-one voting on the decision values (what `SVC.predict` returns).
    pub fn predict_vote(&self, x: &[f64]) -> usize {
        vote(self.classes, |p| self.machines[p].decision(x, self.gamma))
    }

    /// Coupled class probabilities at `x` (what `SVC.predict_proba` returns).
    pub fn predict_proba_one(&self, x: &[f64]) -> Vec<f64> {
        self.coupled(|p| self.machines[p].decision(x, self.gamma))
    }

    /// Coupled class probabilities from each machine's decision value `decision(p)`.
    fn coupled(&self, decision: impl Fn(usize) -> f64) -> Vec<f64> {
        let k = self.classes;
        let mut r = vec![vec![0.0; k]; k];
        for (p, (a, b)) in class_pairs(k).enumerate() {
            let m = &self.machines[p];
            let f = decision(p) * m.platt.0 + m.platt.1;
            let pr = if f >= 0.0 {
                (-f).exp() / (1.0 + (-f).exp())
            } else {
                1.0 / (1.0 + f.exp())
            };
            let pr = pr.clamp(1e-7, 1.0 - 1e-7);
            r[a][b] = pr;
            r[b][a] = 1.0 - pr;
        }
        couple(&r)
    }

    /// Probabilities at every row of `z` (m×C).
    pub fn predict_proba(&self, z: MatRef<'_, f64>) -> Result<Mat<f64>> {
        if z.ncols() != self.dim {
            return Err(invalid(format!(
                "model expects {} features, got {}",
                self.dim,
                z.ncols()
            )));
        }
        // Each machine's decision values for the whole batch through its kernel against the
        // rows (a matrix product), not a loop over support vectors per row.
        let zr = rows(z);
        let dec: Vec<Vec<f64>> = self
            .machines
            .iter()
            .map(|m| {
                let k = exp_kernel(&sq_dists_cross(&zr, &m.sv), self.gamma);
                (0..zr.len())
                    .map(|i| {
                        let row = &k[i * m.sv.len()..(i + 1) * m.sv.len()];
                        m.decision_from_kernel(row.iter().copied())
                    })
                    .collect()
            })
            .collect();
        let mut out = Mat::<f64>::zeros(z.nrows(), self.classes);
        for i in 0..zr.len() {
            for (k, v) in self.coupled(|p| dec[p][i]).into_iter().enumerate() {
                out[(i, k)] = v;
            }
        }
        Ok(out)
    }
}

/// Decision values of 5-fold cross-validation, then [`sigmoid_train`] (libsvm's
/// `svm_binary_svc_probability`); `k` is the kernel matrix of all `y.len()` rows, which
/// every fold's machine and decision values are taken from.
fn platt_by_cv(k: &[f64], y: &[f64], c: f64, seed: u64) -> (f64, f64) {
    let n = y.len();
    let folds = fold_of(n, 5, seed);
    let mut dec = vec![0.0; n];
    for f in 0..5 {
        let tr: Vec<usize> = (0..n).filter(|&i| folds[i] != f).collect();
        let te: Vec<usize> = (0..n).filter(|&i| folds[i] == f).collect();
        let yt: Vec<f64> = tr.iter().map(|&i| y[i]).collect();
        let pos = yt.iter().filter(|&&v| v > 0.0).count();
        if pos == 0 || pos == yt.len() {
            // One class only in the training folds: libsvm sets the decision to ±1.
            let v = if pos > 0 { 1.0 } else { -1.0 };
            te.iter().for_each(|&i| dec[i] = v);
            continue;
        }
        let (alpha, rho) = smo(&submatrix(k, n, &tr), &yt, c, 1e-3);
        for &i in &te {
            let row = &k[i * n..(i + 1) * n];
            dec[i] = dual_decision(&alpha, &yt, rho, |j| row[tr[j]]);
        }
    }
    let positive: Vec<bool> = y.iter().map(|&v| v > 0.0).collect();
    sigmoid_train(&dec, &positive)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn smo_solves_a_separable_problem_with_a_margin() {
        // Two clusters; the dual must satisfy yᵀα = 0 and every point must be on its side.
        let x: Vec<Vec<f64>> = (0..20)
            .map(|i| vec![(i % 10) as f64 * 0.1, if i < 10 { 0.0 } else { 2.0 }])
            .collect();
        let y: Vec<f64> = (0..20).map(|i| if i < 10 { 1.0 } else { -1.0 }).collect();
        let m = train_binary(&x, &y, &exp_kernel(&sq_dists(&x), 0.5), 10.0);
        for (xi, yi) in x.iter().zip(&y) {
            assert!(m.decision(xi, 0.5) * yi > 0.0);
        }
        let balance: f64 = m.coef.iter().sum();
        assert!(balance.abs() < 1e-9, "yᵀα = {balance}");
    }

    #[test]
    fn kernels_by_matrix_product_equal_the_definition() {
        // Rows of different norms, two of them equal (a zero distance off the diagonal).
        let mut x: Vec<Vec<f64>> = (0..9)
            .map(|i| {
                (0..7)
                    .map(|d| ((i * 7 + d * 3) % 11) as f64 * 0.3 - 1.0)
                    .collect()
            })
            .collect();
        x.push(x[0].clone());
        let n = x.len();
        let k = exp_kernel(&sq_dists(&x), 0.7);
        for i in 0..n {
            assert_eq!(k[i * n + i], 1.0);
            for j in 0..n {
                assert_eq!(k[i * n + j], k[j * n + i]);
                assert!((k[i * n + j] - rbf(&x[i], &x[j], 0.7)).abs() < 1e-12);
            }
        }
        assert_eq!(k[9], 1.0, "rows 0 and 9 are equal");
        let (a, b) = (&x[..4], &x[4..]);
        let kx = exp_kernel(&sq_dists_cross(a, b), 0.7);
        for (i, ai) in a.iter().enumerate() {
            for (j, bj) in b.iter().enumerate() {
                assert!((kx[i * b.len() + j] - rbf(ai, bj, 0.7)).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn batch_probabilities_equal_one_row_at_a_time() {
        // Three classes in the plane, overlapping: every machine has support vectors.
        let x = Mat::<f64>::from_fn(60, 2, |i, d| {
            let c = (i % 3) as f64;
            let t = i as f64 * 0.37;
            if d == 0 {
                c + t.sin()
            } else {
                c * 0.5 + t.cos()
            }
        });
        let y: Vec<usize> = (0..60).map(|i| i % 3).collect();
        let opts = SvmOptions {
            hyper: Some((1.0, 0.5)),
            ..SvmOptions::default()
        };
        let svm = Svm::fit(x.as_ref(), &y, 3, &opts).unwrap();
        let batch = svm.predict_proba(x.as_ref()).unwrap();
        for (i, row) in rows(x.as_ref()).iter().enumerate() {
            let one = svm.predict_proba_one(row);
            for (c, p) in one.iter().enumerate() {
                assert!((batch[(i, c)] - p).abs() < 1e-12, "row {i}, class {c}");
            }
        }
        assert!(svm.predict_proba(Mat::<f64>::zeros(2, 3).as_ref()).is_err());
    }

    #[test]
    fn coupling_recovers_consistent_pairwise_probabilities() {
        let p = [0.5, 0.3, 0.2];
        let r: Vec<Vec<f64>> = (0..3)
            .map(|i| (0..3).map(|j| p[i] / (p[i] + p[j])).collect())
            .collect();
        let q = couple(&r);
        for k in 0..3 {
            assert!((q[k] - p[k]).abs() < 1e-3, "{q:?}");
        }
    }
}
