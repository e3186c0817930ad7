//! Trained models of `gpsort-classify` as the loop's [`ViewClassifier`].

use gpsort_classify::{Mat, Model, SavedModel};

use crate::Belief;
use crate::perception::BoxError;
use crate::pipeline::ViewClassifier;

/// A saved GP or SVM classifies one view's code: the GP with its latent variance, the SVM
/// with pairwise-coupled probabilities.
impl ViewClassifier for SavedModel {
    fn classes(&self) -> &[String] {
        &self.classes.names
    }

    fn classify(&self, code: &[f32]) -> Result<Belief, BoxError> {
        let row: Vec<f64> = code.iter().map(|&v| v as f64).collect();
        match &self.model {
            Model::Gp(gp) => {
                let x = Mat::from_fn(1, row.len(), |_, j| row[j]);
                let p = gp.predict(x.as_ref(), gp.method)?;
                let proba = (0..p.proba.ncols()).map(|c| p.proba[(0, c)]).collect();
                Ok(Belief::new(proba, p.latent_var.first().copied()))
            }
            Model::Svm(svm) => Ok(Belief::new(svm.predict_proba_one(&row), None)),
        }
    }
}
