//! The Laplace quantities prediction needs, laid out so that predicting m views costs one GEMM
//! over the batch rather than per-view, per-class matrix–vector products.
//!
//! Σ*_cc' = δ_cc' (k** − ksᵀ E_c ks) + (M⁻¹ E_c ks)ᵀ (M⁻¹ E_c' ks) (Algorithm 3.4). The C
//! matrices E_c are stacked into one (C·n)×n matrix, so that V = [E_1; …; E_C] Ks is a single
//! product whose n×(C·m) reinterpretation (column j·C + c holds E_c ks_j) is solved against M
//! in one triangular solve. A view therefore reads every E_c and M exactly once; a batch of m
//! views reads them once in total. The prediction is memory-bound for small m, so the stacked
//! matrix can be kept in `f32` (half the bytes); M stays `f64` because the solve amplifies
//! rounding by M's condition number.
//!
//! The sorting policies need only the probabilities and the contrast variance
//! trace(PΣ*P)/(C−1) (P = I − 11ᵀ/C). Because Σ_c' P_cc' = Σ_c E_c − (Σ_c Y_c)ᵀ(Σ_c Y_c) = 0
//! for Y_c = M⁻¹E_c (Σ_c Y_c = M⁻¹ G = Mᵀ), the constant direction keeps its prior variance and
//! trace(PΣ*P) = (C−1) k** − ksᵀ S ks with S = Σ_c (E_c − Y_cᵀ Y_c), the sum of the diagonal
//! blocks of (K̃ + W⁻¹)⁻¹. With S precomputed (2C n³ flops, once) the contrast variance of a
//! view is one triangular quadratic form: n² flops reading n²/2 numbers, instead of 3C n².
//!
//! With one amplitude per class (block c of K̃ is s_c K, so ks becomes s_c ks in class c) the
//! constant direction no longer decouples; then trace(PΣ*P) = (1 − 1/C) Σ_c s_c k** − ksᵀ U ks
//! with U = Σ_c s_c² (E_c − Y_cᵀY_c) − (Σ_c s_c² E_c − ZᵀZ)/C, Z = Σ_c s_c Y_c, which is S
//! again when every s_c = 1 (Z = Mᵀ). Forming U costs C n³ more.

use crate::laplace::Factors;
use crate::linalg::{gemm, solve_lower_in_place};
use faer::linalg::matmul::triangular::{BlockStructure, matmul as tri_matmul};
use faer::{Accum, Mat, MatMut, MatRef, Par};
use serde::{Deserialize, Serialize};
use std::sync::OnceLock;

/// Storage precision of the stacked E matrix used for prediction (training is always `f64`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum PredictPrecision {
    /// Double precision: bit-for-bit the reference arithmetic up to summation order.
    #[default]
    F64,
    /// Single-precision copy of E (half the memory traffic); M and all sums stay `f64`.
    F32,
}

enum Stacked {
    F64(Vec<f64>),
    F32(Vec<f32>),
}

/// Precomputed predictive factors of a softmax Laplace fit.
pub struct PredictiveFactors {
    n: usize,
    classes: usize,
    /// [E_1; …; E_C], (C·n)×n, column-major.
    e: Stacked,
    /// Lower Cholesky factor of Σ_c E_c.
    m: Mat<f64>,
    /// S = Σ_c (E_c − Y_cᵀY_c) (lower triangle valid), computed on first use; U of the module
    /// notes with class scales.
    s: OnceLock<Mat<f64>>,
    /// Class scales s_c (block c of the prior is s_c K); all 1 for the shared kernel.
    scale: Vec<f64>,
}

/// Latent mean (m×C) and one C×C covariance per test point.
pub type Moments = (Mat<f64>, Vec<Mat<f64>>);

impl PredictiveFactors {
    /// Take the factors at the mode (E_c are moved into the stack one at a time, so at most one
    /// extra n×n buffer is live).
    pub fn new(factors: Factors, precision: PredictPrecision) -> Self {
        let classes = factors.e.len();
        Self::new_scaled(factors, precision, vec![1.0; classes])
    }

    /// [`PredictiveFactors::new`] for a prior whose class blocks are `scale[c]`·K.
    pub fn new_scaled(factors: Factors, precision: PredictPrecision, scale: Vec<f64>) -> Self {
        let Factors { e, m, .. } = factors;
        let classes = e.len();
        assert_eq!(scale.len(), classes, "one scale per class");
        let n = m.nrows();
        // With f32 storage S must come from the f64 E_c, so it is formed now.
        let s = OnceLock::new();
        if precision == PredictPrecision::F32 {
            let _ = s.set(contrast_matrix(
                n,
                &m,
                e.iter().map(|ec| ec.as_ref()),
                &scale,
                Par::Seq,
            ));
        }
        let rows = classes * n;
        let copy = |dst: &mut dyn FnMut(usize, &[f64]), e: Vec<Mat<f64>>| {
            for (c, ec) in e.into_iter().enumerate() {
                for j in 0..n {
                    let col = ec.col(j).try_as_col_major().expect("owned column");
                    dst(j * rows + c * n, col.as_slice());
                }
            }
        };
        let stacked = match precision {
            PredictPrecision::F64 => {
                let mut buf = vec![0.0f64; rows * n];
                copy(
                    &mut |at, col| buf[at..at + col.len()].copy_from_slice(col),
                    e,
                );
                Stacked::F64(buf)
            }
            PredictPrecision::F32 => {
                let mut buf = vec![0.0f32; rows * n];
                copy(
                    &mut |at, col| {
                        for (d, s) in buf[at..at + col.len()].iter_mut().zip(col) {
                            *d = *s as f32;
                        }
                    },
                    e,
                );
                Stacked::F32(buf)
            }
        };
        Self {
            n,
            classes,
            e: stacked,
            m,
            s,
            scale,
        }
    }

    /// S = Σ_c (E_c − Y_cᵀY_c) (lower triangle), formed on the first call.
    fn s(&self, par: Par) -> &Mat<f64> {
        self.s.get_or_init(|| {
            let Stacked::F64(e) = &self.e else {
                unreachable!("f32 storage forms S eagerly")
            };
            let rows = self.classes * self.n;
            let stack = MatRef::from_column_major_slice(e, rows, self.n);
            let blocks = (0..self.classes).map(|c| stack.subrows(c * self.n, self.n));
            contrast_matrix(self.n, &self.m, blocks, &self.scale, par)
        })
    }

    /// Latent means μ*_c = s_c ksᵀ a_c (m×C) at the test points whose cross-covariances are
    /// the columns of `ks`.
    fn latent_mean(&self, ks: MatRef<'_, f64>, a: MatRef<'_, f64>, par: Par) -> Mat<f64> {
        assert_eq!(
            ks.nrows(),
            self.n,
            "cross-covariance rows must match the training set"
        );
        let mut mean = Mat::<f64>::zeros(ks.ncols(), self.classes);
        gemm(mean.as_mut(), false, ks.transpose(), a, 1.0, par);
        crate::laplace::scale_columns(mean.as_mut(), &self.scale);
        mean
    }

    /// Latent means (m×C) and contrast variances trace(PΣ*P)/(C−1) at the test points whose
    /// cross-covariances are the columns of `ks`, without forming Σ* (see the module notes).
    pub fn mean_and_contrast_variance(
        &self,
        ks: MatRef<'_, f64>,
        prior_var: f64,
        a: MatRef<'_, f64>,
        par: Par,
    ) -> (Mat<f64>, Vec<f64>) {
        let (n, c) = (self.n, self.classes);
        let m = ks.ncols();
        let mean = self.latent_mean(ks, a, par);
        let s = self.s(par);
        // ksᵀ S ks = 2 ksᵀ (strict lower of S) ks + Σ_i S_ii ks_i²: reads only the lower half.
        let mut u = Mat::<f64>::zeros(n, m);
        tri_matmul(
            u.as_mut(),
            BlockStructure::Rectangular,
            Accum::Replace,
            s.as_ref(),
            BlockStructure::StrictTriangularLower,
            ks,
            BlockStructure::Rectangular,
            1.0,
            par,
        );
        crate::linalg::clean_simd_state();
        // (1 − 1/C) Σ_c s_c k** / (C − 1) = k** · mean scale.
        let prior = prior_var * (self.scale.iter().sum::<f64>() / c as f64);
        let var = (0..m)
            .map(|j| {
                let q: f64 = (0..n)
                    .map(|i| ks[(i, j)] * (2.0 * u[(i, j)] + s[(i, i)] * ks[(i, j)]))
                    .sum();
                (prior - q / (c - 1) as f64).max(0.0)
            })
            .collect();
        (mean, var)
    }

    /// The same factors with the stack stored in `precision` (S is formed first when going to
    /// `f32`, from the `f64` matrices). Going from `f32` back to `f64` keeps the `f32` values.
    pub fn with_precision(self, precision: PredictPrecision, par: Par) -> Self {
        if self.precision() == precision {
            return self;
        }
        self.s(par);
        let e = match self.e {
            Stacked::F64(v) => Stacked::F32(v.into_iter().map(|x| x as f32).collect()),
            Stacked::F32(v) => Stacked::F64(v.into_iter().map(f64::from).collect()),
        };
        Self { e, ..self }
    }

    /// Storage precision of the stacked E.
    pub fn precision(&self) -> PredictPrecision {
        match self.e {
            Stacked::F64(_) => PredictPrecision::F64,
            Stacked::F32(_) => PredictPrecision::F32,
        }
    }

    /// Bytes held (E stack and M).
    pub fn bytes(&self) -> usize {
        let e = match &self.e {
            Stacked::F64(v) => v.len() * 8,
            Stacked::F32(v) => v.len() * 4,
        };
        e + self.n * self.n * 8
    }

    /// Latent moments at the test points whose cross-covariances are the columns of `ks`
    /// (n×m): μ* = ksᵀ a, Σ* as in the module documentation.
    pub fn moments(
        &self,
        ks: MatRef<'_, f64>,
        prior_var: f64,
        a: MatRef<'_, f64>,
        par: Par,
    ) -> Moments {
        let (n, c) = (self.n, self.classes);
        let m = ks.ncols();
        let mean = self.latent_mean(ks, a, par);
        // V = E_stack · Ks, (C·n)×m, contiguous.
        let mut v = vec![0.0f64; c * n * m];
        match &self.e {
            Stacked::F64(e) => {
                let e = MatRef::from_column_major_slice(e, c * n, n);
                let dst = MatMut::from_column_major_slice_mut(&mut v, c * n, m);
                gemm(dst, false, e, ks, 1.0, par);
            }
            Stacked::F32(e) => {
                let e = MatRef::from_column_major_slice(e, c * n, n);
                let ks32 = Mat::<f32>::from_fn(n, m, |i, j| ks[(i, j)] as f32);
                let mut v32 = Mat::<f32>::zeros(c * n, m);
                crate::linalg::gemm_f32(v32.as_mut(), e, ks32.as_ref(), par);
                for j in 0..m {
                    for r in 0..c * n {
                        v[j * c * n + r] = v32[(r, j)] as f64;
                    }
                }
            }
        }
        // V_c = E_c (s_c ks): the class block of the cross-covariance.
        for j in 0..m {
            for (k, &sk) in self.scale.iter().enumerate() {
                if sk != 1.0 {
                    for x in &mut v[(j * c + k) * n..(j * c + k + 1) * n] {
                        *x *= sk;
                    }
                }
            }
        }
        let mut cov: Vec<Mat<f64>> = Vec::with_capacity(m);
        for j in 0..m {
            let ksj: Vec<f64> = ks.col(j).iter().copied().collect();
            let mut s = Mat::<f64>::zeros(c, c);
            for k in 0..c {
                let vk = &v[(j * c + k) * n..(j * c + k + 1) * n];
                let sk = self.scale[k];
                s[(k, k)] = if sk == 1.0 {
                    prior_var - dot(&ksj, vk)
                } else {
                    sk * prior_var - sk * dot(&ksj, vk)
                };
            }
            cov.push(s);
        }
        // W = M⁻¹ V with V viewed as n×(C·m): one solve for every class and view.
        solve_lower_in_place(
            self.m.as_ref(),
            MatMut::from_column_major_slice_mut(&mut v, n, c * m),
            par,
        );
        for (j, s) in cov.iter_mut().enumerate() {
            let w = |k: usize| &v[(j * c + k) * n..(j * c + k + 1) * n];
            for k in 0..c {
                for l in k..c {
                    let dot = dot(w(k), w(l));
                    s[(k, l)] += dot;
                    if l != k {
                        s[(l, k)] += dot;
                    }
                }
            }
        }
        (mean, cov)
    }
}

/// Σ a_i b_i with four independent accumulators (lets the compiler vectorise the loop).
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut acc = [0.0f64; 4];
    let (ca, ra) = a.as_chunks::<4>();
    let (cb, rb) = b.as_chunks::<4>();
    for (x, y) in ca.iter().zip(cb) {
        for k in 0..4 {
            acc[k] += x[k] * y[k];
        }
    }
    let tail: f64 = ra.iter().zip(rb).map(|(x, y)| x * y).sum();
    acc.iter().sum::<f64>() + tail
}

/// S = Σ_c (E_c − Y_cᵀY_c), Y_c = M⁻¹E_c; lower triangle only. 2C n³ flops, one n×n temporary.
/// With unequal class scales, U of the module notes (one more n×n buffer, C n³ more flops);
/// with equal ones s²·S.
fn contrast_matrix<'a>(
    n: usize,
    m: &Mat<f64>,
    blocks: impl Iterator<Item = MatRef<'a, f64>>,
    scale: &[f64],
    par: Par,
) -> Mat<f64> {
    let common = scale[0];
    let equal = scale.iter().all(|&s| s == common);
    let inv_c = 1.0 / scale.len() as f64;
    let mut u = Mat::<f64>::zeros(n, n);
    let mut y = Mat::<f64>::zeros(n, n);
    // Z = Σ_c s_c Y_c, needed only when the scales differ (otherwise Z = s Mᵀ).
    let mut z = (!equal).then(|| Mat::<f64>::zeros(n, n));
    for (ec, &sc) in blocks.zip(scale) {
        // Equal scales: S itself (scaled by s² at the end); else U's weights.
        let (weight, minus) = if equal {
            (1.0, -1.0)
        } else {
            (sc * sc * (1.0 - inv_c), -sc * sc)
        };
        y.copy_from(ec);
        if weight == 1.0 {
            u += ec;
        } else {
            u += ec * weight;
        }
        solve_lower_in_place(m.as_ref(), y.as_mut(), par);
        tri_matmul(
            u.as_mut(),
            BlockStructure::TriangularLower,
            Accum::Add,
            y.transpose(),
            BlockStructure::Rectangular,
            y.as_ref(),
            BlockStructure::Rectangular,
            minus,
            par,
        );
        if let Some(z) = z.as_mut() {
            *z += &y * sc;
        }
    }
    drop(y);
    match z {
        Some(z) => tri_matmul(
            u.as_mut(),
            BlockStructure::TriangularLower,
            Accum::Add,
            z.transpose(),
            BlockStructure::Rectangular,
            z.as_ref(),
            BlockStructure::Rectangular,
            inv_c,
            par,
        ),
        None if common != 1.0 => u *= common * common,
        None => {}
    }
    u
}
