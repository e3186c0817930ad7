//! Classifiers on fixed-length feature vectors: multi-class Gaussian-process classification with
//! the Laplace approximation (GPML Algorithms 3.3/3.4), the multi-class SVM baseline, calibration
//! and confusion metrics, and versioned model files.
//!
//! This crate knows nothing about point clouds, descriptors or robots: a sample is one row of a
//! `faer::Mat<f64>` (a fixed-length feature vector) and a label is a class index `0..C`.
//! Entry points: [`GpClassifier`], [`Svm`], the [`Classifier`] trait, [`metrics::evaluate`],
//! [`SavedModel`] (model files) and [`Dataset`] (feature CSV files).

pub mod binary;
pub mod dataset;
pub mod error;
pub mod gp;
pub mod kernel;
pub mod krylov;
pub mod laplace;
pub mod likelihood;
pub mod linalg;
pub mod loo;
pub mod metrics;
pub mod model;
pub mod optimize;
pub mod predict;
pub mod predictor;
pub mod select;
pub mod svm;

pub use dataset::{ClassMap, Dataset};
pub use error::{ClassifyError, Result};
pub use faer::{Mat, MatRef, Par};
pub use gp::{GpClassifier, GpOptions, Prediction, Summary};
pub use model::{Classifier, Model, SavedModel};
pub use predict::ProbabilityMethod;
pub use predictor::PredictPrecision;
pub use select::Selection;
pub use svm::{Svm, SvmOptions};
