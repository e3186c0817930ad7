//! The analytic gradient of log q (explicit and implicit terms) against central finite
//! differences on a random multi-class ARD problem, and the Newton safeguards.

use gpsort_classify::kernel::RbfKernel;
use gpsort_classify::laplace::{NewtonOptions, find_mode, gradient};
use gpsort_classify::{ClassifyError, Mat, Par};
use rand::{RngExt, SeedableRng};

fn problem(seed: u64) -> (Mat<f64>, Vec<usize>) {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let n = 40;
    let y: Vec<usize> = (0..n).map(|_| rng.random_range(0..4)).collect();
    let x = Mat::from_fn(n, 5, |i, j| {
        rng.random_range(-1.0..1.0) + if j == y[i] { 1.5 } else { 0.0 }
    });
    (x, y)
}

fn logq(x: &Mat<f64>, y: &[usize], theta: &[f64]) -> f64 {
    let kern = RbfKernel::from_theta(theta.to_vec(), x.ncols()).unwrap();
    let k = kern.gram(x.as_ref(), Par::Seq);
    let opts = NewtonOptions {
        tol_f: 1e-10,
        ..Default::default()
    };
    find_mode(k.as_ref(), y, 4, None, &opts).unwrap().logq
}

#[test]
fn gradient_matches_central_differences_on_a_random_ard_problem() {
    let (x, y) = problem(7);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(8);
    let theta: Vec<f64> = (0..6).map(|_| rng.random_range(-0.5..1.0)).collect();
    let kern = RbfKernel::from_theta(theta.clone(), 5).unwrap();
    let k = kern.gram(x.as_ref(), Par::Seq);
    let mut mode = find_mode(k.as_ref(), &y, 4, None, &NewtonOptions::default()).unwrap();
    let g = gradient(x.as_ref(), &kern, k.as_ref(), &mut mode, Par::Seq).unwrap();
    let h = 1e-5;
    let big = g.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    for j in 0..theta.len() {
        let (mut up, mut dn) = (theta.clone(), theta.clone());
        up[j] += h;
        dn[j] -= h;
        let fd = (logq(&x, &y, &up) - logq(&x, &y, &dn)) / (2.0 * h);
        assert!(
            (fd - g[j]).abs() < 1e-6 * big,
            "θ_{j}: analytic {} vs central difference {fd}",
            g[j]
        );
    }
}

#[test]
fn warm_start_reaches_the_same_mode_and_budget_exhaustion_is_reported() {
    let (x, y) = problem(3);
    let kern = RbfKernel::isotropic(2.0, 0.8);
    let k = kern.gram(x.as_ref(), Par::Seq);
    let cold = find_mode(k.as_ref(), &y, 4, None, &NewtonOptions::default()).unwrap();
    let warm = find_mode(
        k.as_ref(),
        &y,
        4,
        Some(cold.a.as_ref()),
        &NewtonOptions::default(),
    )
    .unwrap();
    assert!(warm.iterations < cold.iterations);
    assert!((warm.logq - cold.logq).abs() < 1e-9 * cold.logq.abs());
    let tight = NewtonOptions {
        max_iter: 1,
        ..Default::default()
    };
    match find_mode(k.as_ref(), &y, 4, None, &tight) {
        Err(ClassifyError::NotConverged { iterations: 1, .. }) => {}
        other => panic!(
            "expected NotConverged, got {:?}",
            other.map(|m| m.iterations)
        ),
    }
}
