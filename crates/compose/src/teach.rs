//! Teaching a model a new category from a few views of one object (the paper's future work):
//! the views are described with the model's own codebook and encoder, the GP is refitted on its
//! training codes plus the new ones with its kernel hyper-parameters kept (one Laplace fit, no
//! search: seconds, not the minutes of a full training), the SVM is refitted on the same codes,
//! and the new views join the novelty model's training codes, so that the new object is no
//! longer "unknown". The policies' calibration (τ) is kept: it was chosen for the old classes.

use std::sync::Arc;

use gpsort_classify::{ClassMap, GpOptions, Mat, Model, ModelOptions, SvmOptions};

use crate::bundle::Bundle;
use crate::training;

/// Why a category could not be added.
#[derive(Debug, thiserror::Error)]
pub enum TeachError {
    /// The name is already a class.
    #[error("{0:?} is already a class of this model")]
    Exists(String),
    /// No usable view.
    #[error("no view of {0:?} could be described")]
    NoViews(String),
    /// A code of the wrong length (another codebook or encoder).
    #[error("a view's code has {got} values, the model's codes {want}")]
    CodeLength {
        /// The view's.
        got: usize,
        /// The model's.
        want: usize,
    },
    /// The model's GP is not a GP.
    #[error("the model's GP classifier is missing")]
    NoGp,
    /// Refitting failed.
    #[error("refitting the {what}: {source}")]
    Fit {
        /// Which classifier.
        what: &'static str,
        /// Why.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
}

/// `bundle` with `name` added as a new class from `codes` (one per view, described with the
/// bundle's describer).
pub fn add_category(bundle: &Bundle, name: &str, codes: &[Vec<f32>]) -> Result<Bundle, TeachError> {
    if bundle.classes().iter().any(|c| c == name) {
        return Err(TeachError::Exists(name.to_string()));
    }
    if codes.is_empty() {
        return Err(TeachError::NoViews(name.to_string()));
    }
    let Model::Gp(gp) = &bundle.gp.model else {
        return Err(TeachError::NoGp);
    };
    let (x, y) = (gp.train_x(), gp.train_y());
    let d = x.ncols();
    if let Some(c) = codes.iter().find(|c| c.len() != d) {
        return Err(TeachError::CodeLength {
            got: c.len(),
            want: d,
        });
    }
    let n = x.nrows();
    let new_class = gp.classes();
    let x2 = Mat::from_fn(n + codes.len(), d, |i, j| {
        if i < n {
            x[(i, j)]
        } else {
            f64::from(codes[i - n][j])
        }
    });
    let mut y2 = y.to_vec();
    y2.extend(std::iter::repeat_n(new_class, codes.len()));
    let mut names = bundle.classes().to_vec();
    names.push(name.to_string());
    let classes = ClassMap { names };
    let amplitudes = gp.has_class_amplitudes();
    // The new class's amplitude: the mean of the others' (in log).
    let theta = gp.hyper_layout().with_new_class(&gp.hyper());
    let gp_opts = GpOptions {
        theta: Some(theta),
        model: ModelOptions {
            class_amplitudes: amplitudes,
            ..ModelOptions::default()
        },
        seed: bundle.seed,
        ..GpOptions::default()
    };
    let fit = |what| move |source| TeachError::Fit { what, source };
    let gp = training::fit_gp(&x2, &y2, &classes, &gp_opts).map_err(fit("GP"))?;
    let svm_opts = SvmOptions {
        seed: bundle.seed,
        ..SvmOptions::default()
    };
    let svm = training::fit_svm(&x2, &y2, &classes, &svm_opts).map_err(fit("SVM"))?;
    let novelty = bundle.novelty.as_ref().map(|m| {
        let mut m = (**m).clone();
        for c in codes {
            m.codes.extend_from_slice(c);
        }
        Arc::new(m)
    });
    Ok(Bundle {
        descriptors: bundle.descriptors.clone(),
        codebook: bundle.codebook.clone(),
        encoder: bundle.encoder,
        gp,
        svm,
        seed: bundle.seed,
        calibration: bundle.calibration.clone(),
        novelty,
        // The classes are no longer the simulated study's.
        split: None,
    })
}
