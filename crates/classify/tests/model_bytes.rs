//! Model files are byte-identical to the ones the code wrote before the estimator refactoring
//! (issue #19 item 2): every fitting path (fixed θ, optimised binary and softmax, ARD, class
//! amplitudes, restarts, subset, coarse start, LOO selection) and the SVM, saved and compared
//! with `tests/data/*.model`. The optimiser's report is compared too (`tests/data/reports.txt`),
//! so that the path to the optimum, not only the optimum, is unchanged.
//!
//! The files were written by this test at commit 7809f47 (before any change to the GP) with `GPSORT_WRITE_FIXTURES=1 cargo test --release -p gpsort-classify --test
//! model_bytes`; rerun that only when a change of the numbers is intended.

use gpsort_classify::gp::FitReport;
use gpsort_classify::{
    ClassMap, DataOptions, GpClassifier, GpOptions, Mat, Model, ModelOptions, OptimiserOptions,
    Par, SavedModel, Selection, Svm, SvmOptions,
};
use std::path::PathBuf;

fn blobs(n: usize, classes: usize, d: usize) -> (Mat<f64>, Vec<usize>) {
    let y: Vec<usize> = (0..n).map(|i| i % classes).collect();
    let x = Mat::from_fn(n, d, |i, j| {
        let c = y[i] as f64;
        (if j == y[i] % d { 1.5 * c } else { 0.0 }) + ((i * 7 + j * 3) as f64 * 0.61).sin() * 0.9
    });
    (x, y)
}

fn names(c: usize) -> ClassMap {
    ClassMap {
        names: (0..c).map(|k| format!("class{k}")).collect(),
    }
}

fn gp(n: usize, classes: usize, d: usize, opts: &GpOptions) -> (SavedModel, FitReport) {
    let (x, y) = blobs(n, classes, d);
    let (g, report) = GpClassifier::fit(x.as_ref(), &y, classes, opts, Par::Seq).unwrap();
    let saved = SavedModel {
        classes: names(classes),
        model: Model::Gp(Box::new(g)),
    };
    (saved, report)
}

/// Every fitting path, by name.
fn models() -> Vec<(&'static str, SavedModel, Option<FitReport>)> {
    let mut out = Vec::new();
    let fixed = GpOptions {
        theta: Some(vec![0.5, 0.3]),
        ..Default::default()
    };
    let (m, _) = gp(45, 3, 3, &fixed);
    out.push(("gp3_fixed", m, None));
    let (m, _) = gp(40, 2, 3, &fixed);
    out.push(("gp2_fixed", m, None));
    let (m, r) = gp(40, 2, 3, &GpOptions::default());
    out.push(("gp2_opt", m, Some(r)));
    let ard = GpOptions {
        model: ModelOptions {
            ard: true,
            ..Default::default()
        },
        ..Default::default()
    };
    let (m, r) = gp(40, 2, 3, &ard);
    out.push(("gp2_ard", m, Some(r)));
    let (m, r) = gp(45, 3, 3, &GpOptions::default());
    out.push(("gp3_opt", m, Some(r)));
    let (m, r) = gp(45, 3, 3, &ard);
    out.push(("gp3_ard", m, Some(r)));
    let amplitudes = GpOptions {
        model: ModelOptions {
            class_amplitudes: true,
            ..Default::default()
        },
        ..Default::default()
    };
    let (m, r) = gp(48, 4, 3, &amplitudes);
    out.push(("gp4_amplitudes", m, Some(r)));
    let fixed_amplitudes = GpOptions {
        model: ModelOptions {
            class_amplitudes: true,
            ..Default::default()
        },
        theta: Some(vec![0.2, -0.1, 0.4, 0.3]),
        ..Default::default()
    };
    let (m, _) = gp(45, 3, 3, &fixed_amplitudes);
    out.push(("gp3_amplitudes_fixed", m, None));
    let restarts = GpOptions {
        optimiser: OptimiserOptions {
            restarts: 2,
            ..Default::default()
        },
        seed: 7,
        data: DataOptions {
            subset: Some(40),
            ..Default::default()
        },
        ..Default::default()
    };
    let (m, r) = gp(60, 3, 3, &restarts);
    out.push(("gp3_restarts_subset", m, Some(r)));
    let (m, r) = gp(210, 3, 3, &GpOptions::default());
    out.push(("gp3_coarse", m, Some(r)));
    let loo = GpOptions {
        optimiser: OptimiserOptions {
            selection: Selection::LooPlugIn,
            ..Default::default()
        },
        ..Default::default()
    };
    let (m, r) = gp(45, 3, 3, &loo);
    out.push(("gp3_loo", m, Some(r)));
    let loo_amplitudes = GpOptions {
        optimiser: loo.optimiser.clone(),
        model: amplitudes.model,
        ..Default::default()
    };
    let (m, r) = gp(48, 4, 3, &loo_amplitudes);
    out.push(("gp4_loo_amplitudes", m, Some(r)));
    let (x, y) = blobs(45, 3, 3);
    let svm = Svm::fit(x.as_ref(), &y, 3, &SvmOptions::default()).unwrap();
    out.push((
        "svm3",
        SavedModel {
            classes: names(3),
            model: Model::Svm(svm),
        },
        None,
    ));
    out
}

/// The report's numbers that depend on the optimiser's path, exactly (f64 as bits).
fn report_line(name: &str, r: &FitReport) -> String {
    let bits = |v: &[f64]| {
        v.iter()
            .map(|g| format!("{:016x}", g.to_bits()))
            .collect::<Vec<_>>()
            .join(",")
    };
    format!(
        "{name} logq={:016x} evaluations={} starts={} newton_steps={} message={:?} grad={} loo={:?}\n",
        r.logq.to_bits(),
        r.evaluations,
        r.starts,
        r.newton_steps,
        r.message,
        bits(&r.grad),
        r.loo.as_ref().map(|l| (
            l.start.to_bits(),
            l.chosen.to_bits(),
            l.evaluations,
            bits(&l.evidence_theta)
        )),
    )
}

#[test]
fn model_files_and_optimiser_paths_are_unchanged() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data");
    let write = std::env::var_os("GPSORT_WRITE_FIXTURES").is_some();
    let mut reports = String::new();
    for (name, model, report) in models() {
        let bytes = model.to_bytes().unwrap();
        let path = dir.join(format!("{name}.model"));
        if write {
            std::fs::write(&path, &bytes).unwrap();
        } else {
            let want = std::fs::read(&path).unwrap();
            assert!(bytes == want, "{name}: model file differs from {path:?}");
            // And the old file still loads to the same bytes.
            let back = SavedModel::from_bytes(&want, &path, Par::Seq).unwrap();
            assert!(back.to_bytes().unwrap() == want, "{name}: reload differs");
        }
        if let Some(r) = report {
            reports.push_str(&report_line(name, &r));
        }
    }
    let path = dir.join("reports.txt");
    if write {
        std::fs::write(&path, &reports).unwrap();
    } else {
        assert_eq!(reports, std::fs::read_to_string(&path).unwrap());
    }
}
