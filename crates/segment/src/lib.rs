//! Table-top segmentation: find the supporting plane, keep what stands on it, split it into objects.
//!
//! Input is a [`gpsort_cloud::Cloud`]; output is a per-point labelling (table, objects, nothing)
//! plus the plane and per-object geometry. This crate knows nothing about descriptors, classes,
//! simulation or the sorting loop: it sees points, never what they mean.
