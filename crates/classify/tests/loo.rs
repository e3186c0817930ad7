//! Leave-one-out from one Laplace fit (`loo::loo_plugin`) against refitting without each point,
//! and the LOO selection of the amplitude (`Selection::LooPlugIn`).

use gpsort_classify::kernel::RbfKernel;
use gpsort_classify::laplace::{NewtonOptions, find_mode, gradient_scaled, unit_scales};
use gpsort_classify::loo::loo_plugin;
use gpsort_classify::{
    DataOptions, GpClassifier, GpOptions, Mat, Par, ProbabilityMethod, Selection,
};
use rand::{RngExt, SeedableRng};

const C: usize = 3;

fn problem(seed: u64, n: usize) -> (Mat<f64>, Vec<usize>) {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let y: Vec<usize> = (0..n).map(|i| i % C).collect();
    let x = Mat::from_fn(n, 4, |i, j| {
        rng.random_range(-1.0..1.0) + if j == y[i] { 1.2 } else { 0.0 }
    });
    (x, y)
}

#[test]
fn cavity_means_approximate_refits_without_the_point() {
    let (x, y) = problem(21, 45);
    let n = x.nrows();
    let kern = RbfKernel::isotropic(2.0, 1.1);
    let k = kern.gram(x.as_ref(), Par::Seq);
    let tight = NewtonOptions {
        tol_f: 1e-10,
        ..NewtonOptions::default()
    };
    let mut mode = find_mode(k.as_ref(), &y, C, None, &tight).unwrap();
    let (f, pi) = (mode.f.clone(), mode.pi.clone());
    let g = gradient_scaled(
        x.as_ref(),
        &kern,
        k.as_ref(),
        &unit_scales(C),
        &mut mode,
        Par::Seq,
    )
    .unwrap();
    let loo = loo_plugin(f.as_ref(), pi.as_ref(), &y, &g.posterior_blocks).unwrap();
    // Refit without each point and predict its latent mean: the cavity means must be far
    // closer to that than the in-sample mode is (the point's own evidence removed, with the
    // right sign and size).
    let (mut err_loo, mut err_mode) = (0.0, 0.0);
    let mut loss = 0.0;
    for i in 0..n {
        let keep: Vec<usize> = (0..n).filter(|&j| j != i).collect();
        let xs = Mat::from_fn(n - 1, x.ncols(), |r, c| x[(keep[r], c)]);
        let ys: Vec<usize> = keep.iter().map(|&j| y[j]).collect();
        let gp = GpClassifier::at(kern.clone(), xs, ys, C, None, &tight).unwrap();
        let refit = gp
            .predict_summary(x.subrows(i, 1), ProbabilityMethod::PlugIn)
            .unwrap();
        // Softmax is invariant to a common shift: compare contrasts (class c minus the mean).
        let centre = |v: &dyn Fn(usize) -> f64| -> Vec<f64> {
            let m = (0..C).map(v).sum::<f64>() / C as f64;
            (0..C).map(|c| v(c) - m).collect()
        };
        let r = centre(&|c| refit.mean[(0, c)]);
        let l = centre(&|c| loo.mean[(i, c)]);
        let m = centre(&|c| f[(i, c)]);
        for c in 0..C {
            err_loo += (l[c] - r[c]).powi(2);
            err_mode += (m[c] - r[c]).powi(2);
        }
        loss -= refit.proba[(0, y[i])].ln();
    }
    let (err_loo, err_mode) = (err_loo.sqrt(), err_mode.sqrt());
    assert!(
        err_loo < 0.1 * err_mode,
        "cavity means {err_loo:.4} from the refits, in-sample mode {err_mode:.4}"
    );
    // The LOO log-loss estimates the refits' log-loss.
    let exact = loss / n as f64;
    assert!(
        (loo.log_loss - exact).abs() < 0.03 * exact,
        "LOO log-loss {} vs refits {exact}",
        loo.log_loss
    );
}

#[test]
fn loo_selection_moves_only_the_amplitude_and_never_raises_the_loo_loss() {
    let (x, y) = problem(4, 90);
    let evidence = GpOptions {
        data: DataOptions {
            coarse: false,
            ..DataOptions::default()
        },
        ..GpOptions::default()
    };
    let (g0, r0) = GpClassifier::fit(x.as_ref(), &y, C, &evidence, Par::Seq).unwrap();
    let mut opts = evidence.clone();
    opts.optimiser.selection = Selection::LooPlugIn;
    let (g1, r1) = GpClassifier::fit(x.as_ref(), &y, C, &opts, Par::Seq).unwrap();
    let loo = r1.loo.expect("a LOO report");
    assert!(loo.chosen <= loo.start, "{} > {}", loo.chosen, loo.start);
    assert!(loo.evaluations >= 2 && r1.evaluations == r0.evaluations + loo.evaluations);
    let (t0, t1) = (g0.hyper(), g1.hyper());
    assert_eq!(
        loo.evidence_theta, t0,
        "the search starts at the evidence optimum"
    );
    assert_eq!(t0[1], t1[1], "the length-scale stays the evidence one");
    assert!(
        r1.logq <= r0.logq + 1e-9,
        "log q is highest at the evidence optimum"
    );
    assert!(r0.loo.is_none());
}
