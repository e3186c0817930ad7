//! The recognition experiment of the paper (its Figures 3–5): train on the views of known
//! instances, classify the views of instances never seen, and measure accuracy, confusion and
//! calibration for the GP and the SVM.

use gpsort_classify::metrics::{Metrics, evaluate};
use gpsort_classify::{Mat, MatRef};
use serde::Serialize;

use crate::pipeline::ViewClassifier;
use crate::training::ViewDescriptors;
use gpsort_sort::perception::BoxError;
use gpsort_sort::stats::{Interval, wilson};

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
        gpsort_sort::Belief::new(self.proba.clone(), None).best()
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

/// How one unseen instance fared: errors on unseen instances are rarely spread evenly, and an
/// instance that looks like another class caps every policy that bins it.
#[derive(Clone, Debug, Serialize)]
pub struct InstanceScore {
    /// Instance id.
    pub instance: String,
    /// Its class.
    pub truth: usize,
    /// Its views.
    pub views: usize,
    /// Views classified right.
    pub correct: usize,
    /// The class its wrong views were most often given, if any were wrong.
    pub confused_with: Option<usize>,
}

/// Accuracy per instance, worst first (ties by instance id).
pub fn per_instance(eval: &Evaluation) -> Vec<InstanceScore> {
    let mut out: Vec<(InstanceScore, Vec<usize>)> = Vec::new();
    for v in &eval.views {
        let i = match out.iter().position(|(s, _)| s.instance == v.instance) {
            Some(i) => i,
            None => {
                let c = v.proba.len();
                out.push((
                    InstanceScore {
                        instance: v.instance.clone(),
                        truth: v.truth,
                        views: 0,
                        correct: 0,
                        confused_with: None,
                    },
                    vec![0; c],
                ));
                out.len() - 1
            }
        };
        let (score, wrong) = &mut out[i];
        score.views += 1;
        let predicted = v.predicted().0;
        if predicted == v.truth {
            score.correct += 1;
        } else if let Some(w) = wrong.get_mut(predicted) {
            *w += 1;
        }
    }
    let mut scores: Vec<InstanceScore> = out
        .into_iter()
        .map(|(mut s, wrong)| {
            s.confused_with = wrong
                .iter()
                .enumerate()
                .filter(|(_, n)| **n > 0)
                .max_by(|a, b| a.1.cmp(b.1).then(b.0.cmp(&a.0)))
                .map(|(k, _)| k);
            s
        })
        .collect();
    scores.sort_by(|a, b| {
        let fa = a.correct as f64 / a.views.max(1) as f64;
        let fb = b.correct as f64 / b.views.max(1) as f64;
        fa.total_cmp(&fb).then(a.instance.cmp(&b.instance))
    });
    scores
}

#[cfg(test)]
mod tests {
    use super::*;

    fn view(instance: &str, truth: usize, p0: f64) -> ViewPrediction {
        ViewPrediction {
            instance: instance.into(),
            truth,
            proba: vec![p0, 1.0 - p0],
            latent_var: None,
        }
    }

    #[test]
    fn instances_are_scored_worst_first_with_their_confusion() {
        let eval = score(vec![
            view("a", 0, 0.9),
            view("a", 0, 0.8),
            view("b", 0, 0.2),
            view("b", 0, 0.7),
            view("c", 1, 0.6),
        ])
        .unwrap();
        let s = per_instance(&eval);
        let names: Vec<&str> = s.iter().map(|s| s.instance.as_str()).collect();
        assert_eq!(names, ["c", "b", "a"]);
        assert_eq!(
            (s[0].views, s[0].correct, s[0].confused_with),
            (1, 0, Some(0))
        );
        assert_eq!(
            (s[1].views, s[1].correct, s[1].confused_with),
            (2, 1, Some(1))
        );
        assert_eq!((s[2].views, s[2].correct, s[2].confused_with), (2, 2, None));
    }
}
