//! Quick timing of the dense kernels and of one Laplace fit (developer aid; the real bench is
//! `bench/classify/run.py`).
use gpsort_classify::kernel::RbfKernel;
use gpsort_classify::laplace::{NewtonOptions, find_mode, gradient};
use gpsort_classify::{Mat, Par};
use std::time::Instant;

fn main() {
    let n: usize = std::env::args().nth(1).map_or(1600, |s| s.parse().unwrap());
    let classes = 5;
    let d = 256;
    let x = Mat::from_fn(n, d, |i, j| (((i * 7 + j * 13) % 17) as f64 / 17.0 + (i % classes) as f64 * ((j % 5 == i % 5) as u8 as f64)).abs());
    let y: Vec<usize> = (0..n).map(|i| i % classes).collect();
    let kern = RbfKernel::isotropic(2.0, 2.0);
    let t = Instant::now();
    let k = kern.gram(x.as_ref(), Par::Seq);
    println!("gram {:.3}s", t.elapsed().as_secs_f64());
    let t = Instant::now();
    let mut mode = find_mode(k.as_ref(), &y, classes, None, &NewtonOptions::default()).unwrap();
    println!("mode {:.3}s iters {} logq {}", t.elapsed().as_secs_f64(), mode.iterations, mode.logq);
    let t = Instant::now();
    let g = gradient(x.as_ref(), &kern, k.as_ref(), &mut mode, Par::Seq).unwrap();
    println!("grad {:.3}s {:?}", t.elapsed().as_secs_f64(), g);
    let t = Instant::now();
    let mut a = k.clone();
    gpsort_classify::linalg::cholesky_in_place(a.as_mut(), "k", Par::Seq).ok();
    let tc = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let mut c = Mat::<f64>::zeros(n, n);
    gpsort_classify::linalg::gemm(c.as_mut(), false, k.as_ref(), k.as_ref(), 1.0, Par::Seq);
    let tg = t.elapsed().as_secs_f64();
    let nf = n as f64;
    println!("chol {:.3}s ({:.1} GF/s) gemm {:.3}s ({:.1} GF/s)", tc, nf.powi(3) / 3.0 / tc / 1e9, tg, 2.0 * nf.powi(3) / tg / 1e9);
}
