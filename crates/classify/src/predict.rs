//! Prediction (GPML Algorithm 3.4): the Gaussian latent predictive mean and covariance at test
//! points, and class probabilities E\[softmax(f*)\] by Monte Carlo, Gauss–Hermite quadrature over
//! the C−1 class differences, a mean-field formula, or the plug-in softmax(μ).

use crate::error::{Result, invalid};
use crate::laplace::Factors;
use crate::likelihood::{softmax, softmax_into};
use crate::linalg::{cholesky_jittered, gemm, solve_lower_in_place};
use faer::{Mat, MatRef, Par, Side};
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

/// λ of the mean-field formula: 3/π², the probit–logistic matching constant.
pub const MEANFIELD_LAMBDA: f64 = 3.0 / (std::f64::consts::PI * std::f64::consts::PI);

/// How to turn the latent Gaussian N(μ, Σ) into class probabilities.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum ProbabilityMethod {
    /// Monte Carlo with `draws` seeded standard-normal draws (the same draws for every point).
    MonteCarlo {
        /// Number of draws.
        draws: usize,
        /// Seed of the ChaCha8 generator.
        seed: u64,
    },
    /// Tensor Gauss–Hermite quadrature with `nodes` per dimension over the C−1 differences.
    GaussHermite {
        /// Nodes per dimension.
        nodes: usize,
    },
    /// The mean-field formula (cheapest).
    MeanField,
    /// softmax(μ), ignoring the latent uncertainty (for reference).
    PlugIn,
}

/// The default is the plug-in softmax(μ*): on held-out data it has the lowest log-loss and
/// expected calibration error of the four rules (the integrated Laplace predictive is
/// under-confident with evidence-optimal hyper-parameters; measurements in `docs/classify.md`),
/// and it is the rule [`crate::GpClassifier::predict_summary`] serves in O(n d + n²) per view.
/// The latent uncertainty is still reported, as the contrast variance.
impl Default for ProbabilityMethod {
    fn default() -> Self {
        Self::PlugIn
    }
}

impl ProbabilityMethod {
    /// Parse `mc`, `gh`, `meanfield` or `plugin`; `draws`/`seed` configure `mc`, `nodes` `gh`.
    pub fn parse(name: &str, draws: usize, seed: u64, nodes: usize) -> Result<Self> {
        match name {
            "mc" | "montecarlo" => Ok(Self::MonteCarlo { draws, seed }),
            "gh" | "gauss-hermite" => Ok(Self::GaussHermite { nodes }),
            "meanfield" | "mean-field" => Ok(Self::MeanField),
            "plugin" | "plug-in" => Ok(Self::PlugIn),
            other => Err(invalid(format!(
                "unknown probability method {other:?} (mc, gh, meanfield, plugin)"
            ))),
        }
    }
}

/// Latent predictive moments at m test points.
#[derive(Clone, Debug)]
pub struct LatentMoments {
    /// Means μ* (m×C).
    pub mean: Mat<f64>,
    /// Covariances Σ* (one C×C matrix per test point).
    pub cov: Vec<Mat<f64>>,
}

/// Latent moments from the cross-covariances `ks` (n×m, training × test), the prior variance
/// k(x*,x*) and the Laplace quantities at the mode: μ* = ksᵀ(y − π̂) and
/// Σ*_cc' = δ_cc' (k** − ksᵀ E_c ks) + (M⁻¹ E_c ks)ᵀ (M⁻¹ E_c' ks).
pub fn latent_moments(
    ks: MatRef<'_, f64>,
    prior_var: f64,
    a: MatRef<'_, f64>,
    factors: &Factors,
    par: Par,
) -> LatentMoments {
    let (n, m) = (ks.nrows(), ks.ncols());
    let classes = a.ncols();
    let mut mean = Mat::<f64>::zeros(m, classes);
    gemm(mean.as_mut(), false, ks.transpose(), a, 1.0, par);
    let mut cov: Vec<Mat<f64>> = (0..m).map(|_| Mat::zeros(classes, classes)).collect();
    let mut w = Vec::with_capacity(classes);
    for c in 0..classes {
        let mut b = Mat::<f64>::zeros(n, m);
        gemm(b.as_mut(), false, factors.e[c].as_ref(), ks, 1.0, par);
        for j in 0..m {
            let q: f64 = (0..n).map(|i| ks[(i, j)] * b[(i, j)]).sum();
            cov[j][(c, c)] = prior_var - q;
        }
        solve_lower_in_place(factors.m.as_ref(), b.as_mut(), par);
        w.push(b);
    }
    for j in 0..m {
        for c in 0..classes {
            for d in c..classes {
                let dot: f64 = (0..n).map(|i| w[c][(i, j)] * w[d][(i, j)]).sum();
                cov[j][(c, d)] += dot;
                if d != c {
                    cov[j][(d, c)] += dot;
                }
            }
        }
    }
    LatentMoments { mean, cov }
}

/// E[softmax(μ + L z)] over the rows z of `draws` (S×C), L = chol(Σ).
pub fn proba_monte_carlo(
    mu: &[f64],
    cov: MatRef<'_, f64>,
    draws: MatRef<'_, f64>,
) -> Result<Vec<f64>> {
    let c = mu.len();
    if draws.ncols() != c || draws.nrows() == 0 {
        return Err(invalid(format!(
            "Monte Carlo draws must be S×{c} with S > 0"
        )));
    }
    let l = cholesky_jittered(cov, "latent predictive covariance")?;
    let mut acc = vec![0.0; c];
    let mut f = vec![0.0; c];
    let mut p = vec![0.0; c];
    for s in 0..draws.nrows() {
        for r in 0..c {
            f[r] = mu[r] + (0..=r).map(|k| l[(r, k)] * draws[(s, k)]).sum::<f64>();
        }
        softmax_into(&f, &mut p);
        for r in 0..c {
            acc[r] += p[r];
        }
    }
    let s = draws.nrows() as f64;
    Ok(acc.into_iter().map(|v| v / s).collect())
}

/// `draws`×`dim` standard-normal draws from ChaCha8 seeded with `seed`.
pub fn normal_draws(draws: usize, dim: usize, seed: u64) -> Mat<f64> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut z = Mat::<f64>::zeros(draws, dim);
    for s in 0..draws {
        for k in 0..dim {
            z[(s, k)] = StandardNormal.sample(&mut rng);
        }
    }
    z
}

/// Gauss–Hermite rule for E[g(Z)], Z ~ N(0,1): nodes √2·t_k and weights w_k/√π of the
/// physicists' rule, by the Golub–Welsch eigenvalue method.
pub fn gauss_hermite(q: usize) -> Result<(Vec<f64>, Vec<f64>)> {
    if q == 0 {
        return Err(invalid("Gauss–Hermite needs at least one node"));
    }
    let jac = Mat::from_fn(q, q, |i, j| {
        if i.abs_diff(j) == 1 {
            (i.max(j) as f64 / 2.0).sqrt()
        } else {
            0.0
        }
    });
    let eig = jac
        .self_adjoint_eigen(Side::Lower)
        .map_err(|_| invalid("Gauss–Hermite eigenproblem failed"))?;
    let nodes = (0..q)
        .map(|k| std::f64::consts::SQRT_2 * eig.S()[k])
        .collect();
    let weights = (0..q).map(|k| eig.U()[(0, k)].powi(2)).collect();
    Ok((nodes, weights))
}

/// E[softmax(f)] by tensor Gauss–Hermite over g = f^{1..C−1} − f^C ~ N(Aμ, AΣAᵀ).
pub fn proba_gauss_hermite(mu: &[f64], cov: MatRef<'_, f64>, nodes: usize) -> Result<Vec<f64>> {
    let c = mu.len();
    let dim = c - 1;
    let total = (nodes as u64)
        .checked_pow(dim as u32)
        .filter(|&t| t <= 50_000_000);
    let Some(total) = total else {
        return Err(invalid(format!(
            "{nodes}^{dim} quadrature points is too many"
        )));
    };
    let (t, w) = gauss_hermite(nodes)?;
    let last = c - 1;
    let gmu: Vec<f64> = (0..dim).map(|i| mu[i] - mu[last]).collect();
    let gcov = Mat::from_fn(dim, dim, |i, j| {
        cov[(i, j)] - cov[(i, last)] - cov[(last, j)] + cov[(last, last)]
    });
    let l = cholesky_jittered(gcov.as_ref(), "covariance of class differences")?;
    let mut acc = vec![0.0; c];
    let mut idx = vec![0usize; dim];
    let mut zz = vec![0.0; dim];
    let mut g = vec![0.0; c];
    let mut p = vec![0.0; c];
    for _ in 0..total {
        let mut weight = 1.0;
        for k in 0..dim {
            zz[k] = t[idx[k]];
            weight *= w[idx[k]];
        }
        for r in 0..dim {
            g[r] = gmu[r] + (0..=r).map(|k| l[(r, k)] * zz[k]).sum::<f64>();
        }
        g[last] = 0.0;
        softmax_into(&g, &mut p);
        for r in 0..c {
            acc[r] += weight * p[r];
        }
        for k in 0..dim {
            idx[k] += 1;
            if idx[k] < nodes {
                break;
            }
            idx[k] = 0;
        }
    }
    Ok(acc)
}

/// The mean-field formula
/// p_c ∝ 1 / (1 + Σ_{k≠c} exp(−(μ_c − μ_k) / √(1 + λ Var[f_c − f_k]))), renormalised.
pub fn proba_mean_field(mu: &[f64], cov: MatRef<'_, f64>) -> Vec<f64> {
    let c = mu.len();
    let mut p: Vec<f64> = (0..c)
        .map(|a| {
            let s: f64 = (0..c)
                .filter(|&b| b != a)
                .map(|b| {
                    let var = (cov[(a, a)] + cov[(b, b)] - 2.0 * cov[(a, b)]).max(0.0);
                    (-(mu[a] - mu[b]) / (1.0 + MEANFIELD_LAMBDA * var).sqrt()).exp()
                })
                .sum();
            1.0 / (1.0 + s)
        })
        .collect();
    let total: f64 = p.iter().sum();
    for v in &mut p {
        *v /= total;
    }
    p
}

/// Class probabilities at one test point by `method`.
pub fn class_probabilities(
    mu: &[f64],
    cov: MatRef<'_, f64>,
    method: ProbabilityMethod,
    draws: Option<&Mat<f64>>,
) -> Result<Vec<f64>> {
    match method {
        ProbabilityMethod::MonteCarlo { draws: s, seed } => match draws {
            Some(z) => proba_monte_carlo(mu, cov, z.as_ref()),
            None => proba_monte_carlo(mu, cov, normal_draws(s, mu.len(), seed).as_ref()),
        },
        ProbabilityMethod::GaussHermite { nodes } => proba_gauss_hermite(mu, cov, nodes),
        ProbabilityMethod::MeanField => Ok(proba_mean_field(mu, cov)),
        ProbabilityMethod::PlugIn => Ok(softmax(mu)),
    }
}

/// Shannon entropy −Σ p log p (nats).
pub fn entropy(p: &[f64]) -> f64 {
    -p.iter()
        .filter(|&&v| v > 0.0)
        .map(|v| v * v.ln())
        .sum::<f64>()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gauss_hermite_integrates_normal_moments() {
        let (t, w) = gauss_hermite(10).unwrap();
        let m = |k: i32| t.iter().zip(&w).map(|(x, w)| w * x.powi(k)).sum::<f64>();
        assert!((m(0) - 1.0).abs() < 1e-13);
        assert!(m(1).abs() < 1e-13);
        assert!((m(2) - 1.0).abs() < 1e-12);
        assert!((m(4) - 3.0).abs() < 1e-11);
        assert!((m(8) - 105.0).abs() < 1e-9);
    }

    #[test]
    fn zero_covariance_gives_the_plug_in_softmax() {
        let mu = [0.3, -1.0, 2.0];
        let cov = Mat::<f64>::zeros(3, 3);
        let plug = softmax(&mu);
        for p in [
            proba_mean_field(&mu, cov.as_ref()),
            proba_gauss_hermite(&mu, cov.as_ref(), 5).unwrap(),
            proba_monte_carlo(&mu, cov.as_ref(), normal_draws(10, 3, 1).as_ref()).unwrap(),
        ] {
            for (a, b) in p.iter().zip(&plug) {
                assert!((a - b).abs() < 1e-12);
            }
        }
    }
}
