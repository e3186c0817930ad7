//! Time the dense kernels one Laplace fit is made of, at size n, and the libm slowdown after
//! faer's AVX-512 kernels that `linalg::clean_simd_state` removes (see `docs/classify.md`).
//!
//! usage: kernels_time [N] [THREADS]

use faer::linalg::matmul::triangular::{BlockStructure, matmul as tri};
use faer::{Accum, Mat};
use gpsort_classify::linalg::{cholesky_in_place, clean_simd_state, gemm};
use std::time::Instant;

/// Seconds per call of `f`, over `reps` calls.
fn time(reps: usize, mut f: impl FnMut()) -> f64 {
    let t = Instant::now();
    for _ in 0..reps {
        f();
    }
    t.elapsed().as_secs_f64() / reps as f64
}

/// Nanoseconds per `exp` over 2.56 million arguments in [−0.3, 0].
fn exp_ns(v: &[f64]) -> f64 {
    let t = Instant::now();
    let s: f64 = v.iter().map(|x| x.exp()).sum();
    std::hint::black_box(s);
    t.elapsed().as_secs_f64() * 1e9 / v.len() as f64
}

fn main() {
    let n: usize = std::env::args().nth(1).map_or(1600, |s| s.parse().unwrap());
    let threads: usize = std::env::args().nth(2).map_or(1, |s| s.parse().unwrap());
    let par = gpsort_classify::linalg::parallelism(threads);
    let v: Vec<f64> = (0..2_560_000).map(|i| -0.3 * i as f64 / 2.56e6).collect();
    println!("exp before any faer call: {:.1} ns", exp_ns(&v));
    // A symmetric positive-definite test matrix.
    let x = Mat::from_fn(n, 64, |i, j| ((i * 7 + j * 13) % 17) as f64 / 17.0);
    let mut a = Mat::<f64>::zeros(n, n);
    faer::linalg::matmul::matmul(
        a.as_mut(),
        Accum::Replace,
        x.as_ref(),
        x.transpose(),
        1.0,
        par,
    );
    println!("exp after a faer product: {:.1} ns", exp_ns(&v));
    clean_simd_state();
    println!("exp after clean_simd_state: {:.1} ns", exp_ns(&v));
    for i in 0..n {
        a[(i, i)] += n as f64;
    }
    let n3 = (n as f64).powi(3);
    let rate = |what: &str, s: f64, flops: f64| {
        println!(
            "{what:<28} {:8.2} ms  {:6.1} GFLOP/s",
            s * 1e3,
            flops / s / 1e9
        );
    };
    let mut l = a.clone();
    let s = time(1, || {
        l.copy_from(&a);
        cholesky_in_place(l.as_mut(), "test matrix", par).unwrap();
    });
    rate("Cholesky", s, n3 / 3.0);
    let mut li = Mat::<f64>::zeros(n, n);
    let s = time(1, || {
        faer::linalg::triangular_inverse::invert_lower_triangular(li.as_mut(), l.as_ref(), par)
    });
    rate("triangular inverse", s, n3 / 3.0);
    let mut out = Mat::<f64>::zeros(n, n);
    let s = time(1, || {
        tri(
            out.as_mut(),
            BlockStructure::TriangularLower,
            Accum::Replace,
            li.transpose(),
            BlockStructure::TriangularUpper,
            li.as_ref(),
            BlockStructure::TriangularLower,
            1.0,
            par,
        )
    });
    rate("L^-T L^-1 (lower half)", s, n3 / 3.0);
    let s = time(1, || {
        gemm(out.as_mut(), false, a.as_ref(), l.as_ref(), 1.0, par)
    });
    rate("n x n product", s, 2.0 * n3);
    let c = 5;
    let w = Mat::from_fn(n, c, |i, j| (i + j) as f64);
    let mut kw = Mat::<f64>::zeros(n, c);
    let s = time(50, || {
        gemm(kw.as_mut(), false, a.as_ref(), w.as_ref(), 1.0, par)
    });
    rate("K x (n x 5), f64 (CG)", s, 2.0 * (n * n * c) as f64);
    let a32 = Mat::from_fn(n, n, |i, j| a[(i, j)] as f32);
    let w32 = Mat::from_fn(n, c, |i, j| w[(i, j)] as f32);
    let mut kw32 = Mat::<f32>::zeros(n, c);
    let s = time(50, || {
        gpsort_classify::linalg::gemm_f32(kw32.as_mut(), a32.as_ref(), w32.as_ref(), par)
    });
    rate("K x (n x 5), f32 (CG)", s, 2.0 * (n * n * c) as f64);
}
