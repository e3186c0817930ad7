//! The recognition experiment of the paper (its Figures 3–5): train on the views of known
//! instances, classify the views of instances never seen, and measure accuracy, confusion and
//! calibration for the GP and the SVM.

use gpsort_classify::metrics::{Metrics, evaluate};
use gpsort_classify::{Mat, MatRef};
use serde::Serialize;

use crate::perception::BoxError;
use crate::pipeline::ViewClassifier;
use crate::stats::{Interval, wilson};
use crate::training::ViewDescriptors;

/// One test view's prediction, for the confidence plot (the paper's Figure 5).
#[derive(Clone, Debug, Serialize)]
pub struct ViewPrediction {
    /// Instance id.
    pub instance: String,
    /// True class.
    pub truth: usize,
    /// Predicted probabilities.
    pub proba: Vec<f64>,
    /// Latent variance (GP only).
    pub latent_var: Option<f64>,
}

impl ViewPrediction {
    /// The predicted class and its probability.
    pub fn predicted(&self) -> (usize, f64) {
        crate::Belief::new(self.proba.clone(), None).best()
    }

    /// Whether the prediction is right.
    pub fn correct(&self) -> bool {
        self.predicted().0 == self.truth
    }
}

/// One classifier's results on the test views.
#[derive(Clone, Debug, Serialize)]
pub struct Evaluation {
    /// All metrics (accuracy, confusion, log-loss, Brier, ECE, reliability).
    pub metrics: Metrics,
    /// Accuracy with a Wilson 95% interval.
    pub accuracy: Interval,
    /// Per test view.
    pub views: Vec<ViewPrediction>,
}

/// Classify every row of `x` (the codes of `views`) and score against `y`.
pub fn evaluate_views(
    classifier: &impl ViewClassifier,
    x: MatRef<'_, f64>,
    y: &[usize],
    views: &[ViewDescriptors],
) -> Result<Evaluation, BoxError> {
    let codes: Vec<Vec<f32>> = (0..x.nrows())
        .map(|i| (0..x.ncols()).map(|j| x[(i, j)] as f32).collect())
        .collect();
    let slices: Vec<&[f32]> = codes.iter().map(Vec::as_slice).collect();
    let beliefs = classifier.classify_all(&slices)?;
    let preds = beliefs
        .into_iter()
        .enumerate()
        .map(|(i, b)| ViewPrediction {
            instance: views[i].instance.clone(),
            truth: y[i],
            proba: b.proba,
            latent_var: b.latent_var,
        })
        .collect();
    score(preds)
}

/// Metrics and accuracy (with a Wilson interval) of a set of predictions.
pub fn score(preds: Vec<ViewPrediction>) -> Result<Evaluation, BoxError> {
    let c = preds.first().map_or(0, |p| p.proba.len());
    let proba = Mat::<f64>::from_fn(preds.len(), c, |i, k| preds[i].proba[k]);
    let truth: Vec<usize> = preds.iter().map(|p| p.truth).collect();
    let metrics = evaluate(&truth, proba.as_ref())?;
    let right = preds.iter().filter(|p| p.correct()).count();
    Ok(Evaluation {
        metrics,
        accuracy: wilson(right, preds.len(), 0.95),
        views: preds,
    })
}
