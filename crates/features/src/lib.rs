//! Object descriptors: surface normals, FPFH (matching PCL), k-means codebooks and Bag-of-Words
//! encoders that turn one object view into one fixed-length vector.
//!
//! Input is a [`gpsort_cloud::Cloud`] of one object; output is plain `f32` vectors. This crate
//! knows nothing about how objects were segmented, about classifiers or about the world.
