//! Classifiers on fixed-length feature vectors: multi-class Gaussian-process classification with
//! the Laplace approximation (GPML Algorithms 3.3/3.4), the multi-class SVM baseline, calibration
//! and confusion metrics, and versioned model files.
//!
//! This crate knows nothing about point clouds, descriptors or robots: a sample is a `&[f64]`
//! and a label is a class index.
