//! A simulated table top: object meshes (loaded and procedural), physically settled scenes, a
//! virtual structured-light depth camera with realistic noise, exact ground truth, and the two
//! actions of Algorithm 1 (pick into a bin, move to a clear spot).
//!
//! Output is a [`gpsort_cloud::Cloud`] like a real sensor's plus labels. This crate knows nothing
//! about segmentation, descriptors, classifiers or policies: it is the world, not the robot.
