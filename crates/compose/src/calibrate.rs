//! What the interactive policies need to know about a classifier, learned from its training
//! views alone: held-out beliefs by instance-grouped cross-validation, and from them the
//! confidence threshold τ and the view model of the info-gain policy.
//!
//! Resubstitution (classifying the views a model was trained on) says a GP or an SVM is nearly
//! always right and sure, which is not how it behaves on an instance it has never seen. Holding
//! out whole instances, as the test does, gives beliefs with the right spread; the sorting
//! experiment's objects stay untouched.

use std::collections::BTreeMap;

use gpsort_classify::{Mat, MatRef, SavedModel};
use serde::{Deserialize, Serialize};

use crate::pipeline::ViewClassifier;
use crate::recognition::{Evaluation, ViewPrediction, evaluate_views, score};
use crate::training::ViewDescriptors;
use gpsort_sort::perception::BoxError;
use gpsort_sort::policy::{Policy, PolicyKind, ViewModel};

/// A classifier's settings for the policies, with the evidence they came from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PolicyCalibration {
    /// Bin an object when its confidence exceeds this.
    pub tau: f64,
    /// The accuracy τ was chosen to reach on held-out views above it.
    pub target: f64,
    /// How often a held-out view was classified right (all views).
    pub heldout_accuracy: f64,
    /// Held-out views, and how many of them were above τ.
    pub views: usize,
    /// Held-out views above τ.
    pub above_tau: usize,
    /// Row-normalised held-out confusion (true × predicted), for the info-gain policy.
    pub view_model: ViewModel,
    /// Which held-out views τ and the view model came from.
    #[serde(default)]
    pub source: String,
    /// Held-out accuracy on the turntable views, when τ came from elsewhere.
    #[serde(default)]
    pub turntable_accuracy: Option<f64>,
    /// τ of the isolate policy for views of an object the loop placed alone (from held-out
    /// turntable views, which are of objects alone); `None` in older bundles.
    #[serde(default)]
    pub placed_tau: Option<f64>,
    /// Threshold above which the isolate policy trusts a first look at an object standing
    /// clear where it was found; `None`: such views never reached the target.
    #[serde(default)]
    pub first_look_tau: Option<f64>,
}

impl PolicyCalibration {
    /// `kind` set up with this calibration: the info-gain policy gets the held-out view model,
    /// and a threshold policy gets τ unless `keep_tau` (the user named one).
    pub fn policy(&self, kind: PolicyKind, keep_tau: bool) -> Policy {
        let kind = match kind {
            PolicyKind::GpIpm { .. } if !keep_tau => PolicyKind::GpIpm { tau: self.tau },
            PolicyKind::Fused { .. } if !keep_tau => PolicyKind::Fused { tau: self.tau },
            PolicyKind::Isolate { tau } if !keep_tau => PolicyKind::Isolate {
                tau: self.placed_tau.unwrap_or(tau),
            },
            k => k,
        };
        Policy {
            view_model: self.view_model.clone(),
            first_look_tau: self.first_look_tau.unwrap_or(1.0),
            ..Policy::new(kind, self.view_model.p.len())
        }
    }
}

/// Instance-grouped folds: every view of an instance lands in the same fold, instances are
/// dealt to folds round-robin within each category so that each fold sees every class.
pub fn instance_folds(views: &[ViewDescriptors], folds: usize) -> Vec<usize> {
    let mut by_category: BTreeMap<&str, Vec<&str>> = BTreeMap::new();
    for v in views {
        let list = by_category.entry(&v.category).or_default();
        if !list.contains(&v.instance.as_str()) {
            list.push(&v.instance);
        }
    }
    let mut fold_of: BTreeMap<&str, usize> = BTreeMap::new();
    let mut next = 0;
    for instances in by_category.values_mut() {
        instances.sort_unstable();
        for inst in instances.iter() {
            fold_of.insert(inst, next % folds.max(1));
            next += 1;
        }
    }
    views.iter().map(|v| fold_of[v.instance.as_str()]).collect()
}

/// The result of [`cross_validate`]: held-out predictions, and the fold models to classify
/// other views of the same instances with (each by the model that never saw them).
pub struct CrossValidation {
    /// Every training view classified by the model of the folds it is not in.
    pub heldout: Evaluation,
    /// One model per fold, trained on the other folds.
    pub models: Vec<SavedModel>,
    /// Each training instance's fold.
    pub fold_of: BTreeMap<String, usize>,
}

/// A view met outside the turntable (for example an object segmented from a cluttered scene
/// built from training instances), to be classified by the fold model that never saw its
/// instance.
#[derive(Clone, Debug)]
pub struct SceneView {
    /// Its code.
    pub code: Vec<f32>,
    /// True class.
    pub truth: usize,
    /// Instance id.
    pub instance: String,
    /// Its distance to the nearest other segment, metres.
    pub clearance: f32,
}

/// Held-out predictions for every view: for each fold, `fit` trains on the other folds' rows
/// and the result classifies this fold's rows.
pub fn cross_validate(
    x: MatRef<'_, f64>,
    y: &[usize],
    views: &[ViewDescriptors],
    folds: usize,
    mut fit: impl FnMut(MatRef<'_, f64>, &[usize]) -> Result<SavedModel, BoxError>,
) -> Result<CrossValidation, BoxError> {
    let fold = instance_folds(views, folds);
    let mut order = Vec::with_capacity(views.len());
    let mut preds = Vec::with_capacity(views.len());
    let mut models = Vec::with_capacity(folds);
    for k in 0..folds {
        let train: Vec<usize> = (0..views.len()).filter(|&i| fold[i] != k).collect();
        let test: Vec<usize> = (0..views.len()).filter(|&i| fold[i] == k).collect();
        let classes_seen = {
            let mut s: Vec<usize> = train.iter().map(|&i| y[i]).collect();
            s.sort_unstable();
            s.dedup();
            s.len()
        };
        if classes_seen < 2 {
            return Err(format!("fold {k} trains on fewer than two classes").into());
        }
        let rows = |idx: &[usize]| Mat::<f64>::from_fn(idx.len(), x.ncols(), |i, j| x[(idx[i], j)]);
        let (xtr, xte) = (rows(&train), rows(&test));
        let ytr: Vec<usize> = train.iter().map(|&i| y[i]).collect();
        let yte: Vec<usize> = test.iter().map(|&i| y[i]).collect();
        let vte: Vec<ViewDescriptors> = test.iter().map(|&i| views[i].clone()).collect();
        let model = fit(xtr.as_ref(), &ytr)?;
        if !test.is_empty() {
            let e = evaluate_views(&model, xte.as_ref(), &yte, &vte)?;
            order.extend(test);
            preds.extend(e.views);
        }
        models.push(model);
    }
    // Back into the views' order, then score them together.
    let mut slots: Vec<Option<ViewPrediction>> = vec![None; views.len()];
    for (i, p) in order.into_iter().zip(preds) {
        slots[i] = Some(p);
    }
    let fold_of = views
        .iter()
        .zip(&fold)
        .map(|(v, &f)| (v.instance.clone(), f))
        .collect();
    Ok(CrossValidation {
        heldout: score(slots.into_iter().flatten().collect())?,
        models,
        fold_of,
    })
}

impl CrossValidation {
    /// The held-out predictions of the first `n` training views alone, scored together.
    pub fn heldout_first(&self, n: usize) -> Result<Evaluation, BoxError> {
        let have = self.heldout.views.len();
        let views = self.heldout.views.get(..n).ok_or_else(|| {
            format!("the first {n} held-out views asked for, {have} cross-validated")
        })?;
        score(views.to_vec())
    }

    /// Classify views of training instances met elsewhere, each by the fold model that never
    /// saw its instance (views of instances outside every fold are skipped).
    pub fn classify_heldout(&self, views: &[SceneView]) -> Result<Evaluation, BoxError> {
        let mut preds = Vec::with_capacity(views.len());
        for (k, model) in self.models.iter().enumerate() {
            let mine: Vec<&SceneView> = views
                .iter()
                .filter(|v| self.fold_of.get(&v.instance) == Some(&k))
                .collect();
            let codes: Vec<&[f32]> = mine.iter().map(|v| v.code.as_slice()).collect();
            let beliefs = model.classify_all(&codes)?;
            for (v, b) in mine.into_iter().zip(beliefs) {
                preds.push(ViewPrediction {
                    instance: v.instance.clone(),
                    truth: v.truth,
                    proba: b.proba,
                    latent_var: b.latent_var,
                });
            }
        }
        score(preds)
    }
}

/// τ and the view model from held-out predictions: τ is the lowest confidence such that the
/// held-out views more confident than it are right at least `target` of the time (the
/// paper's "confident enough to bin"); if no threshold reaches the target, the one with the
/// best accuracy among those keeping at least a tenth of the views.
pub fn calibrate(heldout: &Evaluation, classes: usize, target: f64) -> PolicyCalibration {
    let mut scored: Vec<(f64, bool)> = heldout
        .views
        .iter()
        .map(|v| (v.predicted().1, v.correct()))
        .collect();
    // Most confident first: the views above a threshold are a prefix.
    scored.sort_by(|a, b| b.0.total_cmp(&a.0));
    let n = scored.len();
    let mut right = 0usize;
    let mut best: Option<(usize, f64)> = None; // (prefix length, accuracy) reaching the target
    let mut fallback: Option<(usize, f64)> = None;
    for (i, &(conf, ok)) in scored.iter().enumerate() {
        right += usize::from(ok);
        let len = i + 1;
        // Only cut between distinct confidences, so "above τ" is exactly this prefix.
        if scored.get(len).is_some_and(|next| next.0 == conf) {
            continue;
        }
        let acc = right as f64 / len as f64;
        if acc >= target {
            best = Some((len, acc));
        }
        if len * 10 >= n && fallback.is_none_or(|(_, a)| acc > a) {
            fallback = Some((len, acc));
        }
    }
    let (len, _) = best.or(fallback).unwrap_or((0, 0.0));
    // τ sits halfway between the last view kept and the first one left out.
    let tau = match (len.checked_sub(1).map(|i| scored[i].0), scored.get(len)) {
        (Some(kept), Some(next)) => 0.5 * (kept + next.0),
        (Some(kept), None) => 0.5 * kept,
        (None, _) => scored.first().map_or(1.0, |s| s.0),
    };
    let mut counts = vec![vec![0usize; classes]; classes];
    for v in &heldout.views {
        counts[v.truth][v.predicted().0] += 1;
    }
    let right_all = heldout.views.iter().filter(|v| v.correct()).count();
    PolicyCalibration {
        tau,
        target,
        heldout_accuracy: right_all as f64 / n.max(1) as f64,
        views: n,
        above_tau: len,
        view_model: ViewModel::from_confusion(&counts),
        source: format!("{n} held-out views"),
        turntable_accuracy: None,
        placed_tau: None,
        first_look_tau: None,
    }
}

/// The threshold of [`calibrate`] only if the held-out views above it really reach `target`
/// and there are at least `min_views` of them (no fallback): `None` says views like these
/// are not to be trusted on their own.
pub fn strict_threshold(
    heldout: &Evaluation,
    classes: usize,
    target: f64,
    min_views: usize,
) -> Option<f64> {
    let tau = calibrate(heldout, classes, target).tau;
    let above: Vec<&ViewPrediction> = heldout
        .views
        .iter()
        .filter(|v| v.predicted().1 > tau)
        .collect();
    let right = above.iter().filter(|v| v.correct()).count();
    (above.len() >= min_views && right as f64 >= target * above.len() as f64).then_some(tau)
}

#[cfg(test)]
mod tests {
    use super::*;
    use gpsort_classify::metrics::evaluate;
    use gpsort_sort::stats::wilson;

    fn view(cat: &str, inst: &str) -> ViewDescriptors {
        ViewDescriptors {
            category: cat.into(),
            instance: inst.into(),
            view: 0,
            points: 0,
            rows: vec![],
            shape: [0.0; gpsort_features::shape::SHAPE_LEN],
            sensor: None,
            heap: false,
        }
    }

    fn eval_of(preds: Vec<(usize, Vec<f64>)>) -> Evaluation {
        let views: Vec<ViewPrediction> = preds
            .into_iter()
            .map(|(truth, proba)| ViewPrediction {
                instance: String::new(),
                truth,
                proba,
                latent_var: None,
            })
            .collect();
        let proba = Mat::<f64>::from_fn(views.len(), 2, |i, k| views[i].proba[k]);
        let truth: Vec<usize> = views.iter().map(|v| v.truth).collect();
        Evaluation {
            metrics: evaluate(&truth, proba.as_ref()).unwrap(),
            accuracy: wilson(0, 1, 0.95),
            views,
        }
    }

    #[test]
    fn the_first_held_out_views_are_scored_alone_and_no_more_than_there_are() {
        let cv = CrossValidation {
            heldout: eval_of(vec![
                (0, vec![0.9, 0.1]),
                (1, vec![0.2, 0.8]),
                (0, vec![0.3, 0.7]),
            ]),
            models: Vec::new(),
            fold_of: BTreeMap::new(),
        };
        let first = cv.heldout_first(2).unwrap();
        assert_eq!(first.views.len(), 2);
        assert_eq!(first.metrics.accuracy, 1.0);
        assert_eq!(cv.heldout_first(3).unwrap().views.len(), 3);
        let err = cv.heldout_first(4).unwrap_err().to_string();
        assert!(
            err.contains("first 4 held-out views asked for, 3 cross-validated"),
            "{err}"
        );
    }

    #[test]
    fn folds_keep_instances_together_and_spread_classes() {
        let views = vec![
            view("a", "a1"),
            view("a", "a1"),
            view("a", "a2"),
            view("b", "b1"),
            view("b", "b2"),
            view("b", "b2"),
        ];
        let f = instance_folds(&views, 2);
        assert_eq!(f[0], f[1]);
        assert_eq!(f[4], f[5]);
        assert_ne!(f[0], f[2]);
        assert_ne!(f[3], f[4]);
    }

    #[test]
    fn tau_is_the_lowest_cut_with_the_target_accuracy_above_it() {
        // Confidences 0.9 (right), 0.8 (right), 0.7 (wrong), 0.6 (right), 0.55 (wrong).
        let e = eval_of(vec![
            (0, vec![0.9, 0.1]),
            (1, vec![0.2, 0.8]),
            (0, vec![0.3, 0.7]),
            (0, vec![0.6, 0.4]),
            (1, vec![0.55, 0.45]),
        ]);
        let c = calibrate(&e, 2, 0.75);
        // Above 0.65: 3 right of 4 = 0.75 reaches the target; above 0.575 would be 3 of 5.
        assert_eq!(c.above_tau, 4);
        assert!((c.tau - 0.575).abs() < 1e-12, "{}", c.tau);
        let strict = calibrate(&e, 2, 1.0);
        assert_eq!(strict.above_tau, 2);
        assert!((strict.tau - 0.75).abs() < 1e-12);
        assert!((c.heldout_accuracy - 0.6).abs() < 1e-12);
        // Confusion rows: truth 0 → predicted 0 twice, 1 once (+1 smoothing each).
        assert!((c.view_model.p[0][0] - 3.0 / 5.0).abs() < 1e-12);
        // The strict threshold is the same when reached by enough views, none otherwise.
        assert_eq!(strict_threshold(&e, 2, 0.75, 4), Some(c.tau));
        assert_eq!(strict_threshold(&e, 2, 0.75, 5), None);
        let hopeless = eval_of(vec![(0, vec![0.2, 0.8]), (1, vec![0.9, 0.1])]);
        assert!(
            calibrate(&hopeless, 2, 0.95).above_tau > 0,
            "calibrate falls back"
        );
        assert_eq!(strict_threshold(&hopeless, 2, 0.95, 1), None);
    }
}
