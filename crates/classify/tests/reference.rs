//! Known answers: the three problems of `data/gpc/` (copied from the independent numpy/scipy
//! implementation described in `data/gpc/README.md`), field by field.

use gpsort_classify::kernel::RbfKernel;
use gpsort_classify::laplace::{NewtonOptions, find_mode, gradient};
use gpsort_classify::likelihood::softmax;
use gpsort_classify::predict::{
    latent_moments, proba_gauss_hermite, proba_mean_field, proba_monte_carlo,
};
use gpsort_classify::{Mat, Par};
use serde_json::Value;

fn load(name: &str) -> Value {
    let path = format!("{}/../../data/gpc/{name}", env!("CARGO_MANIFEST_DIR"));
    serde_json::from_str(&std::fs::read_to_string(&path).expect(&path)).unwrap()
}

fn vec1(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

fn mat(v: &Value) -> Mat<f64> {
    let rows: Vec<Vec<f64>> = v.as_array().unwrap().iter().map(vec1).collect();
    Mat::from_fn(rows.len(), rows[0].len(), |i, j| rows[i][j])
}

fn labels(v: &Value) -> Vec<usize> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_u64().unwrap() as usize)
        .collect()
}

fn close(what: &str, got: f64, want: f64, tol: f64) {
    assert!(
        (got - want).abs() <= tol,
        "{what}: got {got:.15e}, want {want:.15e}"
    );
}

fn check_multiclass(name: &str) {
    let r = load(name);
    let x = mat(&r["X_train"]);
    let y = labels(&r["y_train"]);
    let classes = r["C"].as_u64().unwrap() as usize;
    let kern = RbfKernel::from_theta(vec1(&r["theta"]), x.ncols()).unwrap();
    let k = kern.gram(x.as_ref(), Par::Seq);
    let mut mode = find_mode(k.as_ref(), &y, classes, None, &NewtonOptions::default()).unwrap();
    let fa = mode.factors.as_ref().unwrap();
    // f_hat, a_hat, pi_hat are given class-major: [c][i].
    for (field, m) in [("f_hat", &mode.f), ("a_hat", &mode.a), ("pi_hat", &mode.pi)] {
        let want = mat(&r[field]);
        for c in 0..classes {
            for i in 0..x.nrows() {
                close(
                    &format!("{name} {field}[{c}][{i}]"),
                    m[(i, c)],
                    want[(c, i)],
                    1e-8,
                );
            }
        }
    }
    check_prediction(name, &r, &kern, &x, &mode);
    let rel = |v: f64| 1e-8 * v.abs();
    close(
        "psi",
        mode.psi,
        r["psi"].as_f64().unwrap(),
        rel(r["psi"].as_f64().unwrap()),
    );
    close(
        "sum_z",
        fa.sum_z,
        r["sum_z"].as_f64().unwrap(),
        rel(r["sum_z"].as_f64().unwrap()),
    );
    let sm = r["sum_log_diag_M"].as_f64().unwrap();
    close("sum_log_diag_M", fa.sum_log_diag_m, sm, rel(sm));
    let lq = r["logq"].as_f64().unwrap();
    close("logq", mode.logq, lq, rel(lq));
    let lb = r["logq_book"].as_f64().unwrap();
    close("logq_book", mode.logq_book(), lb, rel(lb));
    let g = gradient(x.as_ref(), &kern, k.as_ref(), &mut mode, Par::Seq).unwrap();
    let want = vec1(&r["grad_logq"]);
    let big = want.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    for (j, (a, b)) in g.iter().zip(&want).enumerate() {
        close(&format!("{name} grad[{j}]"), *a, *b, 1e-6 * big);
    }
}

#[test]
fn ds1_mode_logq_and_gradient() {
    check_multiclass("ds1.json");
}

#[test]
fn ds2_mode_logq_and_gradient() {
    check_multiclass("ds2.json");
}

fn check_prediction(
    name: &str,
    r: &Value,
    kern: &RbfKernel,
    x: &Mat<f64>,
    mode: &gpsort_classify::laplace::LaplaceMode,
) {
    let xt = mat(&r["X_test"]);
    let ks = kern.cross(x.as_ref(), xt.as_ref(), Par::Seq);
    let fa = mode.factors.as_ref().unwrap();
    let lm = latent_moments(ks.as_ref(), kern.variance(), mode.a.as_ref(), fa, Par::Seq);
    let mu = mat(&r["test_mu"]);
    let sig: Vec<Mat<f64>> = r["test_Sigma"]
        .as_array()
        .unwrap()
        .iter()
        .map(mat)
        .collect();
    let z = mat(&r["mc_Z"]);
    let gh_q = r["gh_q"].as_u64().unwrap() as usize;
    let c = mu.ncols();
    for j in 0..xt.nrows() {
        let m: Vec<f64> = (0..c).map(|k| lm.mean[(j, k)]).collect();
        for k in 0..c {
            close(&format!("{name} test_mu[{j}][{k}]"), m[k], mu[(j, k)], 1e-8);
            for l in 0..c {
                close(
                    &format!("{name} test_Sigma[{j}]"),
                    lm.cov[j][(k, l)],
                    sig[j][(k, l)],
                    1e-8,
                );
            }
        }
        let cov = lm.cov[j].as_ref();
        let probs = [
            ("proba_mc", proba_monte_carlo(&m, cov, z.as_ref()).unwrap()),
            ("proba_gh", proba_gauss_hermite(&m, cov, gh_q).unwrap()),
            ("proba_meanfield", proba_mean_field(&m, cov)),
            ("proba_plugin", softmax(&m)),
        ];
        for (field, p) in probs {
            let want = mat(&r[field]);
            for k in 0..c {
                close(
                    &format!("{name} {field}[{j}][{k}]"),
                    p[k],
                    want[(j, k)],
                    1e-8,
                );
            }
        }
    }
}

#[test]
fn bin1_binary_logistic_mode_logq_gradient_and_prediction() {
    use gpsort_classify::binary::{find_mode_binary, gradient_binary, latent_binary, proba_binary};
    let r = load("bin1.json");
    let x = mat(&r["X_train"]);
    let y = vec1(&r["y_pm"]);
    let kern = RbfKernel::from_theta(vec1(&r["theta"]), x.ncols()).unwrap();
    let k = kern.gram(x.as_ref(), Par::Seq);
    let mode = find_mode_binary(k.as_ref(), &y, &NewtonOptions::default()).unwrap();
    for (i, want) in vec1(&r["f_hat"]).iter().enumerate() {
        close(&format!("bin1 f_hat[{i}]"), mode.f[i], *want, 1e-8);
    }
    let lq = r["logq"].as_f64().unwrap();
    close("bin1 logq", mode.logq, lq, 1e-8 * lq.abs());
    let g = gradient_binary(x.as_ref(), &kern, k.as_ref(), &mode, Par::Seq);
    let want = vec1(&r["grad_logq"]);
    let big = want.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    for (j, (a, b)) in g.iter().zip(&want).enumerate() {
        close(&format!("bin1 grad[{j}]"), *a, *b, 1e-6 * big);
    }
    let xt = mat(&r["X_test"]);
    let ks = kern.cross(x.as_ref(), xt.as_ref(), Par::Seq);
    let (mean, var) = latent_binary(ks.as_ref(), kern.variance(), &mode, Par::Seq);
    let (fbar, fvar, p200) = (
        vec1(&r["test_fbar"]),
        vec1(&r["test_var"]),
        vec1(&r["proba_exact_gh200"]),
    );
    for j in 0..xt.nrows() {
        close("bin1 test_fbar", mean[j], fbar[j], 1e-8);
        close("bin1 test_var", var[j], fvar[j], 1e-8);
        close(
            "bin1 proba_exact_gh200",
            proba_binary(mean[j], var[j], 200).unwrap(),
            p200[j],
            1e-8,
        );
    }
}

fn check_optimiser(name: &str) {
    use gpsort_classify::gp::{GpClassifier, GpOptions, ModelOptions, OptimiserOptions};
    let r = load(name);
    let x = mat(&r["X_train"]);
    let y = labels(&r["y_train"]);
    let classes = r["C"].as_u64().unwrap() as usize;
    let opt = &r["opt"];
    let bounds = vec1(&opt["bounds"]);
    let opts = GpOptions {
        model: ModelOptions {
            ard: r["ard"].as_bool().unwrap(),
            ..Default::default()
        },
        optimiser: OptimiserOptions {
            start: Some(vec1(&opt["theta0"])),
            bounds: (bounds[0], bounds[1]),
            ..Default::default()
        },
        ..Default::default()
    };
    let (model, report) = GpClassifier::fit(x.as_ref(), &y, classes, &opts, Par::Seq).unwrap();
    let target = opt["logq_opt"].as_f64().unwrap();
    assert!(
        report.logq >= target - 1e-3,
        "{name}: reached {} < {target} − 1e-3 ({report:?})",
        report.logq
    );
    assert!((model.logq() - report.logq).abs() < 1e-6 * report.logq.abs());
    // A small final projected gradient: entries at a bound may push outwards.
    let th = &model.kernel().theta;
    for (j, g) in report.grad.iter().enumerate() {
        let at_bound = th[j] <= bounds[0] + 1e-9 || th[j] >= bounds[1] - 1e-9;
        assert!(
            at_bound || g.abs() < 1e-3,
            "{name}: gradient {j} = {g} at θ = {th:?}"
        );
    }
}

#[test]
fn ds1_optimiser_reaches_the_reference_optimum() {
    check_optimiser("ds1.json");
}

#[test]
fn ds2_optimiser_reaches_the_reference_optimum() {
    check_optimiser("ds2.json");
}
