//! Trained models of `gpsort-classify` as the loop's [`ViewClassifier`].

use gpsort_classify::{Mat, Model, SavedModel};

use crate::Belief;
use crate::perception::BoxError;
use crate::pipeline::ViewClassifier;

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
        match &self.model {
            Model::Gp(gp) => {
                let p = gp.predict_summary(x.as_ref(), gp.method)?;
                Ok((0..codes.len())
                    .map(|i| {
                        let proba = (0..p.proba.ncols()).map(|c| p.proba[(i, c)]).collect();
                        Belief::new(proba, p.latent_var.get(i).copied())
                    })
                    .collect())
            }
            Model::Svm(svm) => {
                let p = svm.predict_proba(x.as_ref())?;
                Ok((0..codes.len())
                    .map(|i| Belief::new((0..p.ncols()).map(|c| p[(i, c)]).collect(), None))
                    .collect())
            }
        }
    }
}
