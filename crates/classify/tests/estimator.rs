//! The estimator interface: every kind fits, predicts, saves and loads through the same traits,
//! writes the same bytes as `SavedModel`, and refuses a model file of another kind.

use gpsort_classify::{
    ClassMap, Classifier, Estimator, FitOptions, GpClassifier, GpOptions, Mat, Model, Par,
    SavedModel, Svm, SvmOptions,
};

fn blobs(n: usize, classes: usize) -> (Mat<f64>, Vec<usize>) {
    let y: Vec<usize> = (0..n).map(|i| i % classes).collect();
    let x = Mat::from_fn(n, 3, |i, j| {
        (if j == y[i] % 3 {
            2.0 * y[i] as f64
        } else {
            0.0
        }) + ((i * 7 + j * 3) as f64).sin()
    });
    (x, y)
}

fn names(c: usize) -> ClassMap {
    ClassMap {
        names: (0..c).map(|k| format!("class{k}")).collect(),
    }
}

/// Fit, predict, save and load one kind through the traits only.
fn round_trip<E: Estimator>(opts: &E::Options, classes: usize, uncertain: bool) -> E {
    let (x, y) = blobs(36, classes);
    let model = E::fit(x.as_ref(), &y, classes, opts).unwrap();
    assert_eq!(model.n_classes(), classes);
    let p = model.predict(x.as_ref()).unwrap();
    assert_eq!(p.proba, model.predict_proba(x.as_ref()).unwrap());
    assert_eq!(p.uncertainty.is_some(), uncertain);
    if let Some(u) = &p.uncertainty {
        assert_eq!(u.latent_var.len(), x.nrows());
        assert_eq!(u.entropy.len(), x.nrows());
    }
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("m.model");
    model.save(&names(classes), &path).unwrap();
    let (back, got) = E::load(&path, Par::Seq).unwrap();
    assert_eq!(got, names(classes));
    assert_eq!(back.predict_proba(x.as_ref()).unwrap(), p.proba);
    assert_eq!(back.to_bytes(&got).unwrap(), std::fs::read(&path).unwrap());
    model
}

#[test]
fn every_kind_fits_predicts_saves_and_loads_through_the_traits() {
    let gp_opts = GpOptions {
        theta: Some(vec![0.5, 0.3]),
        ..Default::default()
    };
    let svm_opts = SvmOptions {
        hyper: Some((1.0, 0.5)),
        ..Default::default()
    };
    for classes in [2, 3] {
        let gp: GpClassifier = round_trip(&gp_opts, classes, true);
        let svm: Svm = round_trip(&svm_opts, classes, false);
        round_trip::<Model>(&FitOptions::Gp(gp_opts.clone()), classes, true);
        round_trip::<Model>(&FitOptions::Svm(svm_opts.clone()), classes, false);
        // The same bytes as the file of a SavedModel.
        let gp_bytes = gp.to_bytes(&names(classes)).unwrap();
        let saved = SavedModel {
            classes: names(classes),
            model: Model::Gp(Box::new(gp)),
        };
        assert_eq!(saved.to_bytes().unwrap(), gp_bytes);
        // A file of the other kind is refused.
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("gp.model");
        saved.save(&path).unwrap();
        let Err(err) = Svm::load(&path, Par::Seq) else {
            panic!("a GP is not an SVM")
        };
        assert!(err.to_string().contains("not an SVM"), "{err}");
        svm.save(&names(classes), &path).unwrap();
        assert!(GpClassifier::load(&path, Par::Seq).is_err());
    }
}

/// `decide` is the most probable class for the GP and the one-vs-one vote for the SVM (what
/// scikit-learn's `predict` returns), through `Model` as through the kinds themselves; only a
/// GP takes a probability method.
#[test]
fn decisions_follow_each_kind_and_only_a_gp_takes_a_probability_method() {
    let (x, y) = blobs(36, 3);
    let gp_opts = FitOptions::Gp(GpOptions {
        theta: Some(vec![0.5, 0.3]),
        ..Default::default()
    });
    let svm_opts = FitOptions::Svm(SvmOptions {
        hyper: Some((1.0, 0.5)),
        ..Default::default()
    });
    let mut gp = Model::fit(x.as_ref(), &y, 3, &gp_opts).unwrap();
    let mut svm = Model::fit(x.as_ref(), &y, 3, &svm_opts).unwrap();
    let p = gp.predict_proba(x.as_ref()).unwrap();
    let argmax: Vec<usize> = (0..p.nrows())
        .map(|i| {
            let row: Vec<f64> = (0..3).map(|k| p[(i, k)]).collect();
            gpsort_classify::metrics::argmax(&row)
        })
        .collect();
    assert_eq!(gp.decide(x.as_ref(), p.as_ref()), argmax);
    let ps = svm.predict_proba(x.as_ref()).unwrap();
    let Model::Svm(inner) = &svm else {
        unreachable!()
    };
    let votes: Vec<usize> = (0..x.nrows())
        .map(|i| inner.predict_vote(&x.row(i).iter().copied().collect::<Vec<_>>()))
        .collect();
    assert_eq!(svm.decide(x.as_ref(), ps.as_ref()), votes);
    // The vote does not read the probabilities it is given; the GP's decision follows them.
    let reversed = Mat::from_fn(p.nrows(), 3, |i, k| p[(i, 2 - k)]);
    assert_eq!(svm.decide(x.as_ref(), reversed.as_ref()), votes);
    let flipped: Vec<usize> = argmax.iter().map(|&c| 2 - c).collect();
    assert_eq!(gp.decide(x.as_ref(), reversed.as_ref()), flipped);
    assert!(votes.iter().zip(&y).filter(|(a, b)| a == b).count() >= 30);
    let gh = gpsort_classify::ProbabilityMethod::parse("gh", 0, 0, 10).unwrap();
    assert!(gp.set_probability_method(gh));
    assert_eq!(gp.probability_method(), Some(gh));
    assert!(!svm.set_probability_method(gh));
    assert_eq!(svm.probability_method(), None);
}
