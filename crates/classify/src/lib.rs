//! Classifiers on fixed-length feature vectors: multi-class Gaussian-process classification with
//! the Laplace approximation (GPML Algorithms 3.3/3.4), the multi-class SVM baseline, calibration
//! and confusion metrics, and versioned model files.
//!
//! This crate knows nothing about point clouds, descriptors or robots: a sample is one row of a
//! `faer::Mat<f64>` (a fixed-length feature vector) and a label is a class index `0..C`.
//! Entry points: the estimator interface of [`model`] ([`Classifier`] to predict, [`Estimator`]
//! to fit, save and load), implemented by [`GpClassifier`], [`Svm`] and [`Model`] (either kind);
//! [`metrics::evaluate`], [`SavedModel`] (model files) and [`Dataset`] (feature CSV files).
//!
//! Inside the GP the pieces GPML keeps apart are apart: the kernel ([`kernel`]) and the layout
//! of its log-parameters ([`hyper::HyperLayout`]), the likelihoods ([`likelihood`]), the Laplace
//! inference behind one interface ([`inference`]: binary in [`binary`], softmax in [`laplace`]),
//! the optimiser ([`optimize`]) and the settings grouped by concern ([`options`]); [`gp`]
//! composes them.

pub mod binary;
pub mod dataset;
pub mod error;
pub mod gp;
pub mod hyper;
pub mod inference;
pub mod kernel;
pub mod krylov;
pub mod laplace;
pub mod likelihood;
pub mod linalg;
pub mod loo;
pub mod metrics;
pub mod model;
pub mod optimize;
pub mod options;
pub mod predict;
pub mod predictor;
pub mod select;
pub mod svm;

pub use dataset::{ClassMap, Dataset};
pub use error::{ClassifyError, Result};
pub use faer::{Mat, MatRef, Par};
pub use gp::{GpClassifier, Prediction, Summary};
pub use model::{Classifier, Estimator, FitOptions, Model, Predicted, SavedModel, Uncertainty};
pub use options::{DataOptions, GpOptions, ModelOptions, OptimiserOptions};
pub use predict::ProbabilityMethod;
pub use predictor::PredictPrecision;
pub use select::Selection;
pub use svm::{Svm, SvmOptions};
