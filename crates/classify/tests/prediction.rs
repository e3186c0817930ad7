//! The batched prediction path (`GpClassifier::predict`, `predict_summary`) against the known
//! answers of `data/gpc/` and against itself: one call with all views equals one call per view,
//! the summary's contrast variance equals the one from the full covariance, and the optional
//! `f32` stack stays close to `f64`.

use gpsort_classify::kernel::RbfKernel;
use gpsort_classify::laplace::NewtonOptions;
use gpsort_classify::{GpClassifier, Mat, PredictPrecision, ProbabilityMethod};
use serde_json::Value;

fn load(name: &str) -> Value {
    let path = format!("{}/../../data/gpc/{name}", env!("CARGO_MANIFEST_DIR"));
    serde_json::from_str(&std::fs::read_to_string(&path).expect(&path)).unwrap()
}

fn mat(v: &Value) -> Mat<f64> {
    let rows: Vec<Vec<f64>> = v
        .as_array()
        .unwrap()
        .iter()
        .map(|r| {
            r.as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect()
        })
        .collect();
    Mat::from_fn(rows.len(), rows[0].len(), |i, j| rows[i][j])
}

fn model(r: &Value) -> GpClassifier {
    let x = mat(&r["X_train"]);
    let y: Vec<usize> = r["y_train"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap() as usize)
        .collect();
    let classes = r["C"].as_u64().unwrap() as usize;
    let theta: Vec<f64> = r["theta"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let kern = RbfKernel::from_theta(theta, x.ncols()).unwrap();
    GpClassifier::at(kern, x, y, classes, None, &NewtonOptions::default()).unwrap()
}

fn contrast(s: &Mat<f64>) -> f64 {
    let c = s.nrows();
    let trace: f64 = (0..c).map(|k| s[(k, k)]).sum();
    let total: f64 = (0..c).flat_map(|a| (0..c).map(move |b| s[(a, b)])).sum();
    (trace - total / c as f64) / (c - 1) as f64
}

fn check(name: &str) {
    let r = load(name);
    let gp = model(&r);
    let xt = mat(&r["X_test"]);
    let (mu, c) = (mat(&r["test_mu"]), gp.classes());
    let sig: Vec<Mat<f64>> = r["test_Sigma"]
        .as_array()
        .unwrap()
        .iter()
        .map(mat)
        .collect();
    let gh = ProbabilityMethod::GaussHermite {
        nodes: r["gh_q"].as_u64().unwrap() as usize,
    };
    let want_gh = mat(&r["proba_gh"]);
    let batch = gp.predict(xt.as_ref(), gh).unwrap();
    let summary = gp
        .predict_summary(xt.as_ref(), ProbabilityMethod::PlugIn)
        .unwrap();
    let want_plugin = mat(&r["proba_plugin"]);
    for j in 0..xt.nrows() {
        let one = gp.predict(xt.subrows(j, 1), gh).unwrap();
        for k in 0..c {
            assert!(
                (batch.mean[(j, k)] - mu[(j, k)]).abs() < 1e-8,
                "{name} mean"
            );
            assert!(
                (batch.proba[(j, k)] - want_gh[(j, k)]).abs() < 1e-8,
                "{name} gh"
            );
            assert!((summary.proba[(j, k)] - want_plugin[(j, k)]).abs() < 1e-8);
            // One view alone and in the batch: the same arithmetic up to summation order.
            assert!((one.proba[(0, k)] - batch.proba[(j, k)]).abs() < 1e-12);
            for l in 0..c {
                assert!(
                    (batch.cov[j][(k, l)] - sig[j][(k, l)]).abs() < 1e-8,
                    "{name} Sigma[{j}]"
                );
                assert!((one.cov[0][(k, l)] - batch.cov[j][(k, l)]).abs() < 1e-10);
            }
        }
        let v = contrast(&sig[j]);
        assert!(
            (batch.latent_var[j] - v).abs() < 1e-8 * v.max(1.0),
            "{name} var"
        );
        assert!(
            (summary.latent_var[j] - v).abs() < 1e-8 * v.max(1.0),
            "{name} summary var {} vs {v}",
            summary.latent_var[j]
        );
        let h: f64 = -(0..c)
            .map(|k| summary.proba[(j, k)] * summary.proba[(j, k)].ln())
            .sum::<f64>();
        assert!((summary.entropy[j] - h).abs() < 1e-12);
    }
    // A method that needs Σ* makes predict_summary fall back to the full computation.
    let mf = gp
        .predict_summary(xt.as_ref(), ProbabilityMethod::MeanField)
        .unwrap();
    let want_mf = mat(&r["proba_meanfield"]);
    for j in 0..xt.nrows() {
        for k in 0..c {
            assert!((mf.proba[(j, k)] - want_mf[(j, k)]).abs() < 1e-8);
        }
    }
    // The f32 stack: Σ* within single-precision rounding of the f64 path, S (formed from the
    // f64 matrices before the conversion) unchanged.
    let gp32 = gp.with_predict_precision(PredictPrecision::F32);
    let p32 = gp32.predict(xt.as_ref(), gh).unwrap();
    let s32 = gp32
        .predict_summary(xt.as_ref(), ProbabilityMethod::PlugIn)
        .unwrap();
    for j in 0..xt.nrows() {
        let scale = (0..c).map(|k| sig[j][(k, k)]).fold(0.0, f64::max);
        for k in 0..c {
            for l in 0..c {
                assert!((p32.cov[j][(k, l)] - sig[j][(k, l)]).abs() < 1e-4 * scale);
            }
        }
        assert_eq!(s32.latent_var[j], summary.latent_var[j]);
    }
}

#[test]
fn ds1_batched_and_summary_predictions_match_the_reference() {
    check("ds1.json");
}

#[test]
fn ds2_batched_and_summary_predictions_match_the_reference() {
    check("ds2.json");
}
