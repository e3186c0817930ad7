//! The squared-exponential (RBF) kernel shared by all classes,
//! `k(x,x') = α² exp(−½ Σ_k (x_k − x'_k)² / β_k²)`, isotropic (one β) or ARD (one β per
//! dimension), parameterised by `θ = [log α, log β_1 … log β_p]`.

use crate::error::{Result, invalid};
use crate::linalg::gemm;
use faer::{Mat, MatRef, Par};
use serde::{Deserialize, Serialize};

/// An RBF kernel with its log-parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RbfKernel {
    /// `[log α, log β_1 … log β_p]`, p = 1 (isotropic) or d (ARD).
    pub theta: Vec<f64>,
}

impl RbfKernel {
    /// Isotropic kernel with amplitude α and length-scale β.
    pub fn isotropic(alpha: f64, beta: f64) -> Self {
        Self {
            theta: vec![alpha.ln(), beta.ln()],
        }
    }

    /// ARD kernel with amplitude α and one length-scale per dimension.
    pub fn ard(alpha: f64, betas: &[f64]) -> Self {
        let mut theta = vec![alpha.ln()];
        theta.extend(betas.iter().map(|b| b.ln()));
        Self { theta }
    }

    /// Kernel from log-parameters; `dim` is the feature dimension, used to check the count.
    pub fn from_theta(theta: Vec<f64>, dim: usize) -> Result<Self> {
        if theta.len() != 2 && theta.len() != dim + 1 {
            return Err(invalid(format!(
                "kernel needs 2 (isotropic) or {} (ARD) log-parameters, got {}",
                dim + 1,
                theta.len()
            )));
        }
        if theta.iter().any(|t| !t.is_finite()) {
            return Err(invalid("kernel log-parameters must be finite"));
        }
        Ok(Self { theta })
    }

    /// Kernel from its log-amplitude and log-length-scales (one, or `dim`).
    pub fn from_parts(log_amplitude: f64, log_length_scales: &[f64], dim: usize) -> Result<Self> {
        let mut theta = vec![log_amplitude];
        theta.extend_from_slice(log_length_scales);
        Self::from_theta(theta, dim)
    }

    /// log α.
    pub fn log_amplitude(&self) -> f64 {
        self.theta[0]
    }

    /// log β_1 … log β_p.
    pub fn log_length_scales(&self) -> &[f64] {
        &self.theta[1..]
    }

    /// Whether there is one length-scale per dimension.
    pub fn is_ard(&self) -> bool {
        self.theta.len() > 2
    }

    /// The prior variance α² = k(x, x).
    pub fn variance(&self) -> f64 {
        (2.0 * self.theta[0]).exp()
    }

    /// Length-scale of dimension `k`.
    pub fn beta(&self, k: usize) -> f64 {
        if self.is_ard() {
            self.theta[1 + k].exp()
        } else {
            self.theta[1].exp()
        }
    }

    /// Check that the kernel fits data of dimension `dim`.
    pub fn check_dim(&self, dim: usize) -> Result<()> {
        if self.is_ard() && self.theta.len() != dim + 1 {
            return Err(invalid(format!(
                "ARD kernel has {} length-scales but the data have {dim} features",
                self.theta.len() - 1
            )));
        }
        Ok(())
    }

    /// `(x − shift) / β` column-wise: distances are translation invariant, and centring on the
    /// training mean keeps the ‖a‖² + ‖b‖² − 2a·b expansion free of cancellation.
    fn scaled(&self, x: MatRef<'_, f64>, shift: &[f64]) -> Mat<f64> {
        Mat::from_fn(x.nrows(), x.ncols(), |i, k| {
            (x[(i, k)] - shift[k]) / self.beta(k)
        })
    }

    /// The kernel matrix k(a_i, b_j) with both sets shifted by `shift`.
    fn matrix(&self, a: MatRef<'_, f64>, b: MatRef<'_, f64>, shift: &[f64], par: Par) -> Mat<f64> {
        let sa = self.scaled(a, shift);
        let sb = self.scaled(b, shift);
        let na: Vec<f64> = (0..sa.nrows())
            .map(|i| sa.row(i).squared_norm_l2())
            .collect();
        let nb: Vec<f64> = (0..sb.nrows())
            .map(|i| sb.row(i).squared_norm_l2())
            .collect();
        let mut k = Mat::<f64>::zeros(sa.nrows(), sb.nrows());
        gemm(k.as_mut(), false, sa.as_ref(), sb.transpose(), -2.0, par);
        let var = self.variance();
        for j in 0..k.ncols() {
            for i in 0..k.nrows() {
                let d2 = (k[(i, j)] + na[i] + nb[j]).max(0.0);
                k[(i, j)] = var * (-0.5 * d2).exp();
            }
        }
        k
    }

    /// The n×n Gram matrix of the rows of `x` (exact α² on the diagonal, no jitter).
    pub fn gram(&self, x: MatRef<'_, f64>, par: Par) -> Mat<f64> {
        let mut k = self.matrix(x, x, &column_means(x), par);
        let var = self.variance();
        for i in 0..k.nrows() {
            k[(i, i)] = var;
        }
        // Symmetric by construction up to rounding; make it exactly so for Cholesky.
        for j in 0..k.ncols() {
            for i in 0..j {
                let v = 0.5 * (k[(i, j)] + k[(j, i)]);
                k[(i, j)] = v;
                k[(j, i)] = v;
            }
        }
        k
    }

    /// The n×m cross-covariance k(x_i, z_j) between training rows `x` and test rows `z`.
    pub fn cross(&self, x: MatRef<'_, f64>, z: MatRef<'_, f64>, par: Par) -> Mat<f64> {
        self.matrix(x, z, &column_means(x), par)
    }

    /// Scaled, centred training rows and their squared norms, so that prediction does not
    /// redo them for every query.
    pub fn prepare(&self, x: MatRef<'_, f64>) -> PreparedRows {
        let shift = column_means(x);
        let scaled = self.scaled(x, &shift);
        let norms = (0..scaled.nrows())
            .map(|i| scaled.row(i).squared_norm_l2())
            .collect();
        PreparedRows {
            shift,
            scaled,
            norms,
        }
    }

    /// [`RbfKernel::cross`] from prepared training rows.
    pub fn cross_prepared(&self, prep: &PreparedRows, z: MatRef<'_, f64>, par: Par) -> Mat<f64> {
        let sb = self.scaled(z, &prep.shift);
        let nb: Vec<f64> = (0..sb.nrows())
            .map(|i| sb.row(i).squared_norm_l2())
            .collect();
        let mut k = Mat::<f64>::zeros(prep.scaled.nrows(), sb.nrows());
        gemm(
            k.as_mut(),
            false,
            prep.scaled.as_ref(),
            sb.transpose(),
            -2.0,
            par,
        );
        let var = self.variance();
        for j in 0..k.ncols() {
            for i in 0..k.nrows() {
                let d2 = (k[(i, j)] + prep.norms[i] + nb[j]).max(0.0);
                k[(i, j)] = var * (-0.5 * d2).exp();
            }
        }
        k
    }

    /// Σ_ik Ω_ik ∂K_ik/∂θ_j for every log-parameter j, given the Gram matrix `k` of `x`.
    ///
    /// With P = Ω∘K and centred x: ∂/∂log α gives 2 Σ P; ∂/∂log β_j gives
    /// (2/β_j²) [Σ_i x_ij² (P 1)_i − x_jᵀ P x_j] (P symmetric). Cost 2n²d flops.
    pub fn grad_contract(
        &self,
        x: MatRef<'_, f64>,
        k: MatRef<'_, f64>,
        omega: MatRef<'_, f64>,
        par: Par,
    ) -> Vec<f64> {
        let n = x.nrows();
        let d = x.ncols();
        let mean = column_means(x);
        let xc = Mat::from_fn(n, d, |i, j| x[(i, j)] - mean[j]);
        let p = Mat::from_fn(n, n, |i, j| {
            0.5 * (omega[(i, j)] + omega[(j, i)]) * k[(i, j)]
        });
        let rows: Vec<f64> = (0..n).map(|i| p.row(i).sum()).collect();
        let mut px = Mat::<f64>::zeros(n, d);
        gemm(px.as_mut(), false, p.as_ref(), xc.as_ref(), 1.0, par);
        let mut per_dim = vec![0.0; d];
        for j in 0..d {
            let mut q = 0.0;
            let mut t = 0.0;
            for i in 0..n {
                let v = xc[(i, j)];
                q += v * v * rows[i];
                t += v * px[(i, j)];
            }
            per_dim[j] = 2.0 * (q - t) / (self.beta(j) * self.beta(j));
        }
        let mut g = vec![2.0 * rows.iter().sum::<f64>()];
        if self.is_ard() {
            g.extend(per_dim);
        } else {
            g.push(per_dim.iter().sum());
        }
        g
    }
}

/// Training rows prepared by [`RbfKernel::prepare`].
#[derive(Clone, Debug)]
pub struct PreparedRows {
    shift: Vec<f64>,
    scaled: Mat<f64>,
    norms: Vec<f64>,
}

/// Mean of every column.
pub fn column_means(x: MatRef<'_, f64>) -> Vec<f64> {
    let n = x.nrows().max(1) as f64;
    (0..x.ncols()).map(|j| x.col(j).sum() / n).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn direct(kern: &RbfKernel, a: &[f64], b: &[f64]) -> f64 {
        let s: f64 = (0..a.len())
            .map(|k| ((a[k] - b[k]) / kern.beta(k)).powi(2))
            .sum();
        kern.variance() * (-0.5 * s).exp()
    }

    #[test]
    fn gram_matches_the_formula_and_gradient_matches_finite_differences() {
        let x = Mat::from_fn(7, 3, |i, j| ((i * 3 + j) as f64 * 0.37).sin() * 2.0 + 5.0);
        let kern = RbfKernel::ard(1.3, &[0.7, 1.1, 2.0]);
        let k = kern.gram(x.as_ref(), Par::Seq);
        for i in 0..7 {
            for j in 0..7 {
                let xi: Vec<f64> = x.row(i).iter().copied().collect();
                let xj: Vec<f64> = x.row(j).iter().copied().collect();
                assert!((k[(i, j)] - direct(&kern, &xi, &xj)).abs() < 1e-13);
            }
        }
        let omega = Mat::from_fn(7, 7, |i, j| ((i + 2 * j) as f64).cos());
        let g = kern.grad_contract(x.as_ref(), k.as_ref(), omega.as_ref(), Par::Seq);
        let h = 1e-6;
        for p in 0..kern.theta.len() {
            let mut up = kern.clone();
            up.theta[p] += h;
            let mut dn = kern.clone();
            dn.theta[p] -= h;
            let (ku, kd) = (up.gram(x.as_ref(), Par::Seq), dn.gram(x.as_ref(), Par::Seq));
            let mut fd = 0.0;
            for i in 0..7 {
                for j in 0..7 {
                    fd += omega[(i, j)] * (ku[(i, j)] - kd[(i, j)]) / (2.0 * h);
                }
            }
            assert!(
                (fd - g[p]).abs() < 1e-6 * (1.0 + fd.abs()),
                "param {p}: {fd} vs {}",
                g[p]
            );
        }
    }
}
