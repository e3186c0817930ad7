//! The binary special case against scikit-learn's `GaussianProcessClassifier` with the same
//! fixed kernel (`ConstantKernel(α²) * RBF(β)`, `optimizer=None`), computed at test time.
//! Without python3 + scikit-learn the test skips, except under CI (env `CI` set) where it fails.

use gpsort_classify::binary::{find_mode_binary, gradient_binary, latent_binary, proba_binary};
use gpsort_classify::kernel::RbfKernel;
use gpsort_classify::laplace::NewtonOptions;
use gpsort_classify::{Mat, Par};
use rand::{RngExt, SeedableRng};

const SCRIPT: &str = r#"
import json, sys
import numpy as np
from sklearn.gaussian_process import GaussianProcessClassifier
from sklearn.gaussian_process.kernels import ConstantKernel, RBF
d = json.load(open(sys.argv[1]))
X, y, Xt = np.array(d["x"]), np.array(d["y"]), np.array(d["xt"])
alpha, betas = d["alpha"], d["betas"]
k = ConstantKernel(alpha**2, "fixed") * RBF(betas, "fixed")
g = GaussianProcessClassifier(kernel=k, optimizer=None).fit(X, y)
free = ConstantKernel(alpha**2) * RBF(betas)
g2 = GaussianProcessClassifier(kernel=free, optimizer=None).fit(X, y)
lml, grad = g2.base_estimator_.log_marginal_likelihood(g2.kernel_.theta, eval_gradient=True)
print(json.dumps({"logq": g.log_marginal_likelihood_value_, "lml": lml, "grad": list(grad),
                  "proba": g.predict_proba(Xt)[:, 1].tolist()}))
"#;

#[test]
fn binary_laplace_agrees_with_scikit_learn() {
    let Some(python) = gpsort_peers::python_with("sklearn, numpy") else {
        gpsort_peers::missing(
            "python3 with scikit-learn",
            "pip install scikit-learn numpy",
        );
        return;
    };
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2016);
    let (n, m, d) = (60, 15, 4);
    let lab: Vec<usize> = (0..n).map(|i| i % 2).collect();
    let x = Mat::from_fn(n, d, |i, j| {
        rng.random_range(-1.0..1.0) + if j < 2 && lab[i] == 1 { 0.8 } else { 0.0 }
    });
    let xt = Mat::from_fn(m, d, |_, _| rng.random_range(-1.5..1.5));
    let (alpha, betas) = (1.7, vec![0.9, 1.3, 0.7, 2.0]);
    let rows = |a: &Mat<f64>| -> Vec<Vec<f64>> {
        (0..a.nrows())
            .map(|i| a.row(i).iter().copied().collect())
            .collect()
    };
    let input = serde_json::json!({"x": rows(&x), "y": lab, "xt": rows(&xt), "alpha": alpha, "betas": betas});
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("in.json");
    std::fs::write(&path, input.to_string()).unwrap();
    let out = gpsort_peers::run_script(python, SCRIPT, &path);
    let sk: serde_json::Value = serde_json::from_slice(&out).unwrap();

    let kern = RbfKernel::ard(alpha, &betas);
    let k = kern.gram(x.as_ref(), Par::Seq);
    let ypm: Vec<f64> = lab
        .iter()
        .map(|&l| if l == 1 { 1.0 } else { -1.0 })
        .collect();
    let mode = find_mode_binary(k.as_ref(), &ypm, &NewtonOptions::default()).unwrap();
    let lq = sk["logq"].as_f64().unwrap();
    assert!(
        (mode.logq - lq).abs() < 1e-8 * lq.abs(),
        "log q {} vs scikit-learn {lq}",
        mode.logq
    );
    // scikit-learn differentiates with respect to log α², i.e. half our first entry.
    let g = gradient_binary(x.as_ref(), &kern, k.as_ref(), &mode, Par::Seq);
    let sg: Vec<f64> = sk["grad"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let ours: Vec<f64> = std::iter::once(0.5 * g[0])
        .chain(g[1..].iter().copied())
        .collect();
    let big = sg.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    for (a, b) in ours.iter().zip(&sg) {
        assert!(
            (a - b).abs() < 1e-6 * big,
            "gradient {ours:?} vs scikit-learn {sg:?}"
        );
    }
    // scikit-learn integrates σ against the Gaussian with a 5-term erf approximation
    // (error ~1e-5); ours is 200-node Gauss–Hermite.
    let ks = kern.cross(x.as_ref(), xt.as_ref(), Par::Seq);
    let (mu, var) = latent_binary(ks.as_ref(), kern.variance(), &mode, Par::Seq);
    for (j, p) in sk["proba"].as_array().unwrap().iter().enumerate() {
        let ours = proba_binary(mu[j], var[j], 200).unwrap();
        assert!(
            (ours - p.as_f64().unwrap()).abs() < 1e-4,
            "proba {j}: {ours} vs {p}"
        );
    }
}
