//! Predictions of the stored models of `tests/data` are bit-identical to the ones the code made
//! before the estimator refactoring (issue #19 item 2): every GP fixture is loaded (the binary
//! model finds its mode again, the softmax one rebuilds its factors from the stored f̂) and
//! predicts at fresh points by every probability method, with the full prediction and the
//! summary; the numbers are compared as bits with `tests/data/predictions.txt`.
//!
//! That file was written by this test run against the code at commit e175878 (before the
//! inference interface) with `GPSORT_WRITE_FIXTURES=1 cargo test --release -p gpsort-classify
//! --test prediction_bits`; rerun that only when a change of the numbers is intended.

use gpsort_classify::{Mat, Model, Par, ProbabilityMethod, SavedModel};
use std::fmt::Write;
use std::path::PathBuf;

const MODELS: [&str; 12] = [
    "gp2_fixed",
    "gp2_opt",
    "gp2_ard",
    "gp3_fixed",
    "gp3_opt",
    "gp3_ard",
    "gp3_amplitudes_fixed",
    "gp3_restarts_subset",
    "gp3_coarse",
    "gp3_loo",
    "gp4_amplitudes",
    "gp4_loo_amplitudes",
];

fn bits(out: &mut String, what: &str, v: impl IntoIterator<Item = f64>) {
    let words: Vec<String> = v
        .into_iter()
        .map(|x| format!("{:016x}", x.to_bits()))
        .collect();
    writeln!(out, "  {what} {}", words.join(",")).unwrap();
}

fn entries(m: &Mat<f64>) -> Vec<f64> {
    (0..m.nrows())
        .flat_map(|i| (0..m.ncols()).map(move |j| m[(i, j)]))
        .collect()
}

#[test]
fn predictions_of_the_stored_models_are_unchanged() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data");
    let methods = [
        ProbabilityMethod::PlugIn,
        ProbabilityMethod::MeanField,
        ProbabilityMethod::GaussHermite { nodes: 12 },
        ProbabilityMethod::MonteCarlo {
            draws: 500,
            seed: 3,
        },
    ];
    let mut out = String::new();
    for name in MODELS {
        let path = dir.join(format!("{name}.model"));
        let saved = SavedModel::load(&path, Par::Seq).unwrap();
        let Model::Gp(gp) = &saved.model else {
            panic!("{name} is a GP")
        };
        let z = Mat::from_fn(5, gp.train_x().ncols(), |i, j| {
            ((i * 5 + j * 11) as f64 * 0.37).cos() * 2.0
        });
        writeln!(out, "{name} logq {:016x}", gp.logq().to_bits()).unwrap();
        bits(&mut out, "f_hat", entries(gp.f_hat()));
        for method in methods {
            writeln!(out, " {method:?}").unwrap();
            let p = gp.predict(z.as_ref(), method).unwrap();
            bits(&mut out, "mean", entries(&p.mean));
            bits(&mut out, "cov", p.cov.iter().flat_map(entries));
            bits(&mut out, "proba", entries(&p.proba));
            bits(&mut out, "entropy", p.entropy.iter().copied());
            bits(&mut out, "latent_var", p.latent_var.iter().copied());
            let s = gp.predict_summary(z.as_ref(), method).unwrap();
            bits(&mut out, "summary.mean", entries(&s.mean));
            bits(&mut out, "summary.proba", entries(&s.proba));
            bits(&mut out, "summary.entropy", s.entropy.iter().copied());
            bits(&mut out, "summary.latent_var", s.latent_var.iter().copied());
        }
    }
    let path = dir.join("predictions.txt");
    if std::env::var_os("GPSORT_WRITE_FIXTURES").is_some() {
        std::fs::write(&path, &out).unwrap();
    } else {
        let want = std::fs::read_to_string(&path).unwrap();
        for (i, (a, b)) in out.lines().zip(want.lines()).enumerate() {
            assert_eq!(a, b, "line {} of {path:?}", i + 1);
        }
        assert_eq!(out.lines().count(), want.lines().count());
    }
}
