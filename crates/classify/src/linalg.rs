//! Thin wrappers over faer's dense kernels with the parallelism passed explicitly.
//!
//! Every routine takes a [`Par`]; callers default to `Par::Seq` because on a busy two-core
//! machine a second thread usually costs more than it brings.

use crate::error::{ClassifyError, Result};
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::matmul::triangular::BlockStructure;
use faer::linalg::{cholesky::llt, matmul, triangular_inverse, triangular_solve};
use faer::reborrow::ReborrowMut;
use faer::{Accum, Mat, MatMut, MatRef, Par};

/// Overwrite the lower triangle of `a` with its Cholesky factor L (A = L Lᵀ); the strict upper
/// triangle is zeroed so the result can be used as a plain matrix.
pub fn cholesky_in_place(mut a: MatMut<'_, f64>, what: &'static str, par: Par) -> Result<()> {
    let n = a.nrows();
    let mut buf = MemBuffer::new(llt::factor::cholesky_in_place_scratch::<f64>(
        n,
        par,
        Default::default(),
    ));
    llt::factor::cholesky_in_place(
        a.rb_mut(),
        Default::default(),
        par,
        MemStack::new(&mut buf),
        Default::default(),
    )
    .map_err(|e| match e {
        llt::factor::LltError::NonPositivePivot { index } => {
            ClassifyError::NotPositiveDefinite { what, index }
        }
    })?;
    for j in 1..n {
        for i in 0..j {
            a[(i, j)] = 0.0;
        }
    }
    clean_simd_state();
    Ok(())
}

/// Σ log L_ii of a Cholesky factor: half the log-determinant of L Lᵀ.
pub fn sum_log_diag(l: MatRef<'_, f64>) -> f64 {
    clean_simd_state();
    (0..l.nrows()).map(|i| l[(i, i)].ln()).sum()
}

/// (L Lᵀ)⁻¹ from the Cholesky factor L, as a full symmetric matrix (about n³ flops:
/// one triangular inversion and one triangular product).
pub fn inverse_from_cholesky(l: MatRef<'_, f64>, par: Par) -> Mat<f64> {
    let n = l.nrows();
    let mut linv = Mat::<f64>::zeros(n, n);
    triangular_inverse::invert_lower_triangular(linv.as_mut(), l, par);
    let mut out = Mat::<f64>::zeros(n, n);
    matmul::triangular::matmul(
        out.as_mut(),
        BlockStructure::TriangularLower,
        Accum::Replace,
        linv.transpose(),
        BlockStructure::TriangularUpper,
        linv.as_ref(),
        BlockStructure::TriangularLower,
        1.0,
        par,
    );
    symmetrize_from_lower(out.as_mut());
    out
}

/// (L Lᵀ)⁻¹ from the Cholesky factor L (upper triangle zero), reusing L's storage for the
/// result so that only one extra n×n buffer is live (this bounds the memory at large n).
pub fn inverse_from_cholesky_owned(l: Mat<f64>, par: Par) -> Mat<f64> {
    let n = l.nrows();
    let mut linv = Mat::<f64>::zeros(n, n);
    triangular_inverse::invert_lower_triangular(linv.as_mut(), l.as_ref(), par);
    let mut out = l;
    matmul::triangular::matmul(
        out.as_mut(),
        BlockStructure::TriangularLower,
        Accum::Replace,
        linv.transpose(),
        BlockStructure::TriangularUpper,
        linv.as_ref(),
        BlockStructure::TriangularLower,
        1.0,
        par,
    );
    drop(linv);
    clean_simd_state();
    symmetrize_from_lower(out.as_mut());
    out
}

/// Copy the lower triangle onto the upper one.
pub fn symmetrize_from_lower(mut a: MatMut<'_, f64>) {
    let n = a.nrows();
    for j in 0..n {
        for i in 0..j {
            a[(i, j)] = a[(j, i)];
        }
    }
}

/// Leave the vector registers in the clean state that SSE code (glibc's `exp`, `log`) expects.
///
/// faer's hand-written AVX-512 matrix kernels return with the upper halves of the vector
/// registers dirty (no `vzeroupper`). Every later libm call then pays an SSE/AVX transition:
/// measured on this machine (KVM, Sapphire Rapids) at 220 ns instead of 8 ns per `exp`, which
/// made the n² exponentials of the Gram matrix cost more than a Cholesky factorisation. Any
/// pulp-vectorised faer routine ends with `vzeroupper` (LLVM inserts it), so a norm of a short
/// vector resets the state, without unsafe code, for about 50 ns.
pub fn clean_simd_state() {
    let v = std::hint::black_box(faer::Col::<f64>::from_fn(64, |i| i as f64));
    std::hint::black_box(v.norm_l2());
}

/// The faer parallelism for a thread count: sequential for 0 or 1, else a rayon pool.
pub fn parallelism(threads: usize) -> Par {
    if threads > 1 {
        Par::rayon(threads)
    } else {
        Par::Seq
    }
}

/// dst = alpha · lhs · rhs (+ dst when `accumulate`).
pub fn gemm(
    dst: MatMut<'_, f64>,
    accumulate: bool,
    lhs: MatRef<'_, f64>,
    rhs: MatRef<'_, f64>,
    alpha: f64,
    par: Par,
) {
    let beta = if accumulate {
        Accum::Add
    } else {
        Accum::Replace
    };
    matmul::matmul(dst, beta, lhs, rhs, alpha, par);
    clean_simd_state();
}

/// dst = lhs · rhs in single precision (used for the memory-bound prediction products).
pub fn gemm_f32(dst: MatMut<'_, f32>, lhs: MatRef<'_, f32>, rhs: MatRef<'_, f32>, par: Par) {
    matmul::matmul(dst, Accum::Replace, lhs, rhs, 1.0f32, par);
    clean_simd_state();
}

/// Solve L X = B in place for lower-triangular L.
pub fn solve_lower_in_place(l: MatRef<'_, f64>, b: MatMut<'_, f64>, par: Par) {
    triangular_solve::solve_lower_triangular_in_place(l, b, par);
    clean_simd_state();
}

/// Solve Lᵀ X = B in place for lower-triangular L.
pub fn solve_lower_transpose_in_place(l: MatRef<'_, f64>, b: MatMut<'_, f64>, par: Par) {
    triangular_solve::solve_upper_triangular_in_place(l.transpose(), b, par);
    clean_simd_state();
}

/// Solve (L Lᵀ) X = B in place.
pub fn chol_solve_in_place(l: MatRef<'_, f64>, mut b: MatMut<'_, f64>, par: Par) {
    solve_lower_in_place(l, b.rb_mut(), par);
    solve_lower_transpose_in_place(l, b, par);
}

/// Lower Cholesky factor of a small symmetric matrix, adding the smallest diagonal jitter
/// (relative, up to 1e-6 of the mean diagonal) that makes it succeed.
pub fn cholesky_jittered(a: MatRef<'_, f64>, what: &'static str) -> Result<Mat<f64>> {
    let n = a.nrows();
    let scale = (0..n).map(|i| a[(i, i)].abs()).sum::<f64>() / n.max(1) as f64;
    if scale == 0.0 {
        return Ok(Mat::zeros(n, n));
    }
    let mut jitter = 0.0;
    loop {
        let mut l = a.to_owned();
        for i in 0..n {
            l[(i, i)] += jitter;
        }
        match cholesky_in_place(l.as_mut(), what, Par::Seq) {
            Ok(()) => return Ok(l),
            Err(e) => {
                jitter = if jitter == 0.0 {
                    1e-12 * scale
                } else {
                    jitter * 10.0
                };
                if jitter > 1e-6 * scale {
                    return Err(e);
                }
            }
        }
    }
}
