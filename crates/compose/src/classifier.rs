//! Trained models of `gpsort-classify` as the loop's [`ViewClassifier`].

use gpsort_classify::{Classifier, Mat, SavedModel};

use crate::pipeline::ViewClassifier;
use gpsort_sort::Belief;
use gpsort_sort::perception::BoxError;

/// A saved GP or SVM classifies views' codes: the GP with its latent variance, the SVM with
/// pairwise-coupled probabilities.
impl ViewClassifier for SavedModel {
    fn classes(&self) -> &[String] {
        &self.classes.names
    }

    fn classify(&self, code: &[f32]) -> Result<Belief, BoxError> {
        let mut b = self.classify_all(&[code])?;
        Ok(b.pop().expect("one belief per code"))
    }

    fn classify_all(&self, codes: &[&[f32]]) -> Result<Vec<Belief>, BoxError> {
        let Some(d) = codes.first().map(|c| c.len()) else {
            return Ok(Vec::new());
        };
        if codes.iter().any(|c| c.len() != d) {
            return Err("codes of different lengths in one batch".into());
        }
        // One call for the whole batch: the GP's cost is a GEMM over the views, and each SVM
        // machine's kernel against them is one too.
        let x = Mat::from_fn(codes.len(), d, |i, j| codes[i][j] as f64);
        let p = self.model.predict(x.as_ref())?;
        let latent_var = p.uncertainty.map(|u| u.latent_var);
        Ok((0..codes.len())
            .map(|i| {
                let proba = (0..p.proba.ncols()).map(|c| p.proba[(i, c)]).collect();
                Belief::new(proba, latent_var.as_ref().and_then(|v| v.get(i).copied()))
            })
            .collect())
    }
}
