//! Model files: round trip of both kinds, and refusal of foreign, truncated, corrupt and newer
//! files with a message that names the file and the problem.

use gpsort_classify::model::{FORMAT_VERSION, MAGIC};
use gpsort_classify::{
    ClassMap, Classifier, GpClassifier, GpOptions, Mat, Model, Par, SavedModel, Svm, SvmOptions,
};

fn blobs(n: usize, classes: usize) -> (Mat<f64>, Vec<usize>) {
    let y: Vec<usize> = (0..n).map(|i| i % classes).collect();
    let x = Mat::from_fn(n, 3, |i, j| {
        let c = y[i] as f64;
        (if j == y[i] % 3 { 2.0 * c } else { 0.0 }) + ((i * 7 + j * 3) as f64 * 0.61).sin() * 0.6
    });
    (x, y)
}

fn names(c: usize) -> ClassMap {
    ClassMap {
        names: (0..c).map(|k| format!("class{k}")).collect(),
    }
}

#[test]
fn gp_and_svm_models_round_trip_and_predict_the_same() {
    let dir = tempfile::tempdir().unwrap();
    let (x, y) = blobs(45, 3);
    let opts = GpOptions {
        theta: Some(vec![0.5, 0.3]),
        ..Default::default()
    };
    let (gp, _) = GpClassifier::fit(x.as_ref(), &y, 3, &opts, Par::Seq).unwrap();
    let before = Classifier::predict_proba(&gp, x.as_ref()).unwrap();
    let logq = gp.logq();
    let saved = SavedModel {
        classes: names(3),
        model: Model::Gp(Box::new(gp)),
    };
    let path = dir.path().join("gp.model");
    saved.save(&path).unwrap();
    let back = SavedModel::load(&path, Par::Seq).unwrap();
    assert_eq!(back.classes, names(3));
    let Model::Gp(g2) = &back.model else {
        panic!("kind changed")
    };
    assert!(
        (g2.logq() - logq).abs() < 1e-9 * logq.abs(),
        "log q is rebuilt from the stored mode"
    );
    let after = back.model.predict_proba(x.as_ref()).unwrap();
    for i in 0..x.nrows() {
        for k in 0..3 {
            assert!((before[(i, k)] - after[(i, k)]).abs() < 1e-12);
        }
    }
    let svm = Svm::fit(
        x.as_ref(),
        &y,
        3,
        &SvmOptions {
            hyper: Some((1.0, 0.5)),
            ..Default::default()
        },
    )
    .unwrap();
    let before = Classifier::predict_proba(&svm, x.as_ref()).unwrap();
    let path = dir.path().join("svm.model");
    SavedModel {
        classes: names(3),
        model: Model::Svm(svm),
    }
    .save(&path)
    .unwrap();
    let after = SavedModel::load(&path, Par::Seq)
        .unwrap()
        .model
        .predict_proba(x.as_ref())
        .unwrap();
    assert_eq!(before, after);
}

#[test]
fn bad_files_are_refused_with_a_reason() {
    let dir = tempfile::tempdir().unwrap();
    let (x, y) = blobs(20, 2);
    let svm = Svm::fit(
        x.as_ref(),
        &y,
        2,
        &SvmOptions {
            hyper: Some((1.0, 0.5)),
            ..Default::default()
        },
    )
    .unwrap();
    let good = SavedModel {
        classes: names(2),
        model: Model::Svm(svm),
    }
    .to_bytes()
    .unwrap();
    let path = dir.path().join("m.model");
    let refuse = |bytes: &[u8]| -> String {
        std::fs::write(&path, bytes).unwrap();
        match SavedModel::load(&path, Par::Seq) {
            Ok(_) => panic!("accepted a bad file"),
            Err(e) => e.to_string(),
        }
    };
    let e = refuse(b"label,f1\n0,1\n");
    assert!(
        e.contains("not a gpsort model") && e.contains("m.model"),
        "{e}"
    );
    let e = refuse(&good[..good.len() - 10]);
    assert!(e.contains("truncated"), "{e}");
    let e = refuse(&good[..12]);
    assert!(e.contains("truncated"), "{e}");
    let mut bad = good.clone();
    let last = bad.len() - 1;
    bad[last] ^= 0x55;
    assert!(refuse(&bad).contains("checksum"));
    let mut newer = good.clone();
    newer[8..12].copy_from_slice(&(FORMAT_VERSION + 1).to_le_bytes());
    assert!(refuse(&newer).contains("newer gpsort"));
    assert_eq!(&good[..8], MAGIC);
    std::fs::write(&path, &good).unwrap();
    assert!(SavedModel::load(&path, Par::Seq).is_ok());
}
