//! One amplitude per class (block c of the prior is s_c·K): the gradient against central
//! differences, the mode and predictive moments against dense nC×nC algebra, the summary
//! against the full covariance, the reduction to the shared kernel when every scale is equal,
//! and the model file (format version 2 only when it is needed).

use gpsort_classify::gp::split_hyper;
use gpsort_classify::kernel::RbfKernel;
use gpsort_classify::laplace::{
    NewtonOptions, find_mode, find_mode_scaled, gradient, gradient_scaled,
};
use gpsort_classify::model::MAGIC;
use gpsort_classify::{
    ClassMap, DataOptions, GpClassifier, GpOptions, Mat, Model, ModelOptions, Par,
    ProbabilityMethod, SavedModel,
};
use rand::{RngExt, SeedableRng};

const C: usize = 4;

fn problem(seed: u64, n: usize) -> (Mat<f64>, Vec<usize>) {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let y: Vec<usize> = (0..n).map(|_| rng.random_range(0..C)).collect();
    let x = Mat::from_fn(n, 5, |i, j| {
        rng.random_range(-1.0..1.0) + if j == y[i] { 1.5 } else { 0.0 }
    });
    (x, y)
}

/// log q at `[log α_1 … log α_C, log β…]`, tightly converged.
fn logq(x: &Mat<f64>, y: &[usize], theta: &[f64]) -> f64 {
    let (kern, scale) = split_hyper(theta, C, true, x.ncols()).unwrap();
    let k = kern.gram(x.as_ref(), Par::Seq);
    let opts = NewtonOptions {
        tol_f: 1e-10,
        ..Default::default()
    };
    find_mode_scaled(k.as_ref(), &scale, y, C, None, &opts)
        .unwrap()
        .logq
}

#[test]
fn class_amplitude_gradient_matches_central_differences() {
    let (x, y) = problem(7, 40);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(8);
    // Four class log-amplitudes spread over a factor of ~3, then two ARD length-scales short
    // of the five features: use ARD over all five.
    let mut theta: Vec<f64> = (0..C).map(|c| -0.3 + 0.35 * c as f64).collect();
    theta.extend((0..5).map(|_| rng.random_range(-0.3..0.8)));
    let (kern, scale) = split_hyper(&theta, C, true, 5).unwrap();
    let k = kern.gram(x.as_ref(), Par::Seq);
    let mut mode =
        find_mode_scaled(k.as_ref(), &scale, &y, C, None, &NewtonOptions::default()).unwrap();
    let g = gradient_scaled(x.as_ref(), &kern, k.as_ref(), &scale, &mut mode, Par::Seq).unwrap();
    // The class amplitudes together scale every block: their sum is the common one.
    let total: f64 = g.class_log_amplitude.iter().sum();
    assert!(
        (total - g.kernel[0]).abs() < 1e-9 * total.abs().max(1.0),
        "Σ_c ∂/∂log α_c = {total}, ∂/∂log α = {}",
        g.kernel[0]
    );
    let mut analytic = g.class_log_amplitude.clone();
    analytic.extend_from_slice(&g.kernel[1..]);
    let big = analytic.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let h = 1e-5;
    for j in 0..theta.len() {
        let (mut up, mut dn) = (theta.clone(), theta.clone());
        up[j] += h;
        dn[j] -= h;
        let fd = (logq(&x, &y, &up) - logq(&x, &y, &dn)) / (2.0 * h);
        assert!(
            (fd - analytic[j]).abs() < 1e-6 * big,
            "θ_{j}: analytic {} vs central difference {fd}",
            analytic[j]
        );
    }
}

#[test]
fn equal_scales_are_the_shared_kernel() {
    let (x, y) = problem(3, 36);
    let kern = RbfKernel::isotropic(1.7, 0.9);
    let k = kern.gram(x.as_ref(), Par::Seq);
    let opts = NewtonOptions::default();
    let mut shared = find_mode(k.as_ref(), &y, C, None, &opts).unwrap();
    // The same prior as a unit-amplitude kernel with every class scaled by α².
    let unit = RbfKernel::isotropic(1.0, 0.9);
    let r = unit.gram(x.as_ref(), Par::Seq);
    let scale = vec![1.7f64 * 1.7; C];
    let mut scaled = find_mode_scaled(r.as_ref(), &scale, &y, C, None, &opts).unwrap();
    assert!((shared.logq - scaled.logq).abs() < 1e-9);
    for i in 0..x.nrows() {
        for c in 0..C {
            assert!((shared.f[(i, c)] - scaled.f[(i, c)]).abs() < 1e-8);
        }
    }
    let g1 = gradient(x.as_ref(), &kern, k.as_ref(), &mut shared, Par::Seq).unwrap();
    let g2 = gradient_scaled(x.as_ref(), &unit, r.as_ref(), &scale, &mut scaled, Par::Seq).unwrap();
    let sum: f64 = g2.class_log_amplitude.iter().sum();
    assert!((g1[0] - sum).abs() < 1e-7 * g1[0].abs().max(1.0));
    assert!((g1[1] - g2.kernel[1]).abs() < 1e-7 * g1[1].abs().max(1.0));
}

/// Dense LU solve of A X = B (partial pivoting), for the small reference systems below.
fn solve(a: &Mat<f64>, b: &Mat<f64>) -> Mat<f64> {
    use faer::linalg::solvers::Solve;
    a.partial_piv_lu().solve(b)
}

#[test]
fn mode_and_predictive_moments_match_dense_algebra() {
    let (x, y) = problem(11, 24);
    let n = x.nrows();
    let theta = [-0.4, 0.1, 0.5, 0.9, -0.2];
    let (kern, scale) = split_hyper(&theta, C, true, 5).unwrap();
    let opts = GpOptions {
        model: ModelOptions {
            class_amplitudes: true,
            ..ModelOptions::default()
        },
        theta: Some(theta.to_vec()),
        ..GpOptions::default()
    };
    let (gp, _) = GpClassifier::fit(x.as_ref(), &y, C, &opts, Par::Seq).unwrap();
    assert_eq!(gp.class_scale(), &scale[..]);
    assert_eq!(gp.hyper().len(), theta.len());
    for (a, b) in gp.hyper().iter().zip(&theta) {
        assert!((a - b).abs() < 1e-12);
    }
    // K̃ (nC×nC, class-major), the mode's fixed point f̂ = K̃ (y − π̂).
    let k = kern.gram(x.as_ref(), Par::Seq);
    let nc = n * C;
    let kt = Mat::from_fn(nc, nc, |p, q| {
        let (c, i, d, j) = (p / n, p % n, q / n, q % n);
        if c == d { scale[c] * k[(i, j)] } else { 0.0 }
    });
    let f = gp.f_hat();
    let pi = gpsort_classify::laplace::softmax_rows(f.as_ref());
    let resid = Mat::from_fn(nc, 1, |p, _| {
        let (c, i) = (p / n, p % n);
        (if y[i] == c { 1.0 } else { 0.0 }) - pi[(i, c)]
    });
    let kf = &kt * &resid;
    for p in 0..nc {
        assert!(
            (kf[(p, 0)] - f[(p % n, p / n)]).abs() < 1e-6,
            "f̂ = K̃(y − π̂)"
        );
    }
    // W = D − Π Πᵀ; Q = (K̃ + W⁻¹)⁻¹ = (I + W K̃)⁻¹ W (no W⁻¹ needed).
    let w = Mat::from_fn(nc, nc, |p, q| {
        let (c, i, d, j) = (p / n, p % n, q / n, q % n);
        if i != j {
            return 0.0;
        }
        (if c == d { pi[(i, c)] } else { 0.0 }) - pi[(i, c)] * pi[(i, d)]
    });
    let iwk = &Mat::<f64>::identity(nc, nc) + &(&w * &kt);
    let q = solve(&iwk, &w);
    let (xt, _) = problem(12, 5);
    let unit = RbfKernel::from_theta(kern.theta.clone(), 5).unwrap();
    let ks = unit.cross(x.as_ref(), xt.as_ref(), Par::Seq);
    let full = gp.predict(xt.as_ref(), ProbabilityMethod::PlugIn).unwrap();
    let summary = gp
        .predict_summary(xt.as_ref(), ProbabilityMethod::PlugIn)
        .unwrap();
    for t in 0..xt.nrows() {
        // K̃* (nC×C): block c of column c is s_c ks.
        let kst = Mat::from_fn(nc, C, |p, c| {
            if p / n == c {
                scale[c] * ks[(p % n, t)]
            } else {
                0.0
            }
        });
        let mean = kst.transpose() * &resid;
        let kss = Mat::from_fn(C, C, |c, d| if c == d { scale[c] } else { 0.0 });
        let cov = &kss - &(kst.transpose() * (&q * &kst));
        for c in 0..C {
            assert!((full.mean[(t, c)] - mean[(c, 0)]).abs() < 1e-6, "mean");
            assert!((summary.mean[(t, c)] - full.mean[(t, c)]).abs() < 1e-12);
            assert!((summary.proba[(t, c)] - full.proba[(t, c)]).abs() < 1e-12);
            for d in 0..C {
                assert!(
                    (full.cov[t][(c, d)] - cov[(c, d)]).abs() < 1e-8,
                    "Σ*[{c},{d}]: {} vs dense {}",
                    full.cov[t][(c, d)],
                    cov[(c, d)]
                );
            }
        }
        // The summary's contrast variance (the U matrix path) equals the full one's.
        let v = full.latent_var[t];
        assert!(
            (summary.latent_var[t] - v).abs() < 1e-10 * v.max(1.0),
            "contrast variance {} vs {v}",
            summary.latent_var[t]
        );
    }
}

#[test]
fn optimised_class_amplitudes_climb_from_the_shared_optimum_and_round_trip() {
    let (x, y) = problem(5, 60);
    let shared = GpOptions {
        data: DataOptions {
            coarse: false,
            ..DataOptions::default()
        },
        ..GpOptions::default()
    };
    let (g0, r0) = GpClassifier::fit(x.as_ref(), &y, C, &shared, Par::Seq).unwrap();
    let opts = GpOptions {
        model: ModelOptions {
            class_amplitudes: true,
            ..ModelOptions::default()
        },
        ..shared.clone()
    };
    let (g1, r1) = GpClassifier::fit(x.as_ref(), &y, C, &opts, Par::Seq).unwrap();
    assert!(g1.has_class_amplitudes() && !g0.has_class_amplitudes());
    assert!(
        r1.logq >= r0.logq - 1e-8,
        "class amplitudes lowered log q: {} < {}",
        r1.logq,
        r0.logq
    );
    assert!(
        r1.evaluations > r0.evaluations,
        "the shared stage is counted"
    );
    let dir = tempfile::tempdir().unwrap();
    let names = ClassMap {
        names: (0..C).map(|c| format!("c{c}")).collect(),
    };
    for (gp, version) in [(g0, 1u32), (g1, 2)] {
        let path = dir.path().join(format!("v{version}.model"));
        let xt = x.subrows(0, 7).to_owned();
        let before = gp.predict_summary(xt.as_ref(), gp.method).unwrap();
        SavedModel {
            classes: names.clone(),
            model: Model::Gp(Box::new(gp)),
        }
        .save(&path)
        .unwrap();
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(&bytes[..8], MAGIC);
        assert_eq!(
            u32::from_le_bytes(bytes[8..12].try_into().unwrap()),
            version
        );
        let back = SavedModel::load(&path, Par::Seq).unwrap();
        let Model::Gp(g) = back.model else {
            panic!("a GP was saved")
        };
        let after = g.predict_summary(xt.as_ref(), g.method).unwrap();
        for j in 0..7 {
            for c in 0..C {
                assert!((before.proba[(j, c)] - after.proba[(j, c)]).abs() < 1e-9);
            }
            assert!((before.latent_var[j] - after.latent_var[j]).abs() < 1e-9);
        }
    }
}

#[test]
fn class_amplitudes_are_refused_for_two_classes() {
    let (x, y) = problem(9, 30);
    let y2: Vec<usize> = y.iter().map(|&l| l % 2).collect();
    let opts = GpOptions {
        model: ModelOptions {
            class_amplitudes: true,
            ..ModelOptions::default()
        },
        theta: Some(vec![0.1, 0.2, 0.0]),
        ..GpOptions::default()
    };
    let err = GpClassifier::fit(x.as_ref(), &y2, 2, &opts, Par::Seq)
        .err()
        .expect("two classes have one latent");
    assert!(err.to_string().contains("3 or more classes"), "{err}");
}
