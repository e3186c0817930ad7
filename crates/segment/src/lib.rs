//! Table-top segmentation: find the supporting plane, keep what stands on it, split it into objects.
//!
//! Input is a [`gpsort_cloud::Cloud`]; output is a per-point labelling (table, objects, nothing)
//! plus the plane and per-object geometry. This crate knows nothing about descriptors, classes,
//! simulation or the sorting loop: it sees points, never what they mean.
//!
//! [`segment`] composes the stages with [`Params::default`]; each stage is also usable alone:
//! pass-through and voxel grid live in [`gpsort_cloud::filter`], then [`fit_plane`] (seeded
//! RANSAC with an iteration budget, optional axis constraint and least-squares refit),
//! [`Hull`] (2-D convex hull in a [`TableFrame`]), [`prism_mask`], [`euclidean_clusters`] /
//! [`organized_euclidean_clusters`], and the convexity split ([`organized_convex_segments`],
//! [`convex_segments`]) that separates stacked and touching objects, followed on organized
//! clouds by giving open containers their insides back, joining the parts of occluded objects
//! and of objects cut by a band of lost depth, and handing left-over fragments to the segment
//! next to them. [`segment_with_table`] does
//! the same with the table of a previous frame verified and refined instead of searched for
//! (streams). [`eval`] scores labels against ground truth (overlap P/R/F after Hungarian
//! matching, as on OSD, and per-object over-/under-segmentation); [`scenes`] scores a
//! directory of labelled scenes with it. Design and measurements:
//! `docs/segment.md`.

mod cluster;
mod convex;
pub mod eval;
mod fragment;
mod geom;
mod holes;
mod hull;
mod interior;
mod leftovers;
mod normals;
mod occlusion;
mod pipeline;
mod plane;
mod prism;
pub mod scenes;
mod segmentation;
mod table;

pub use cluster::{
    ClusterParams, euclidean_clusters, euclidean_clusters_with, organized_euclidean_clusters,
};
pub use convex::{ConvexParams, convex_segments, organized_convex_segments};
pub use fragment::{FRAGMENT_LENGTH, FRAGMENT_WIDTH};
pub use geom::Plane;
pub use hull::{Hull, TableFrame};
pub use normals::{NormalParams, knn_normals, organized_normals, pixel_normal};
pub use pipeline::{segment, segment_with_table};
pub use plane::{AxisConstraint, PlaneFit, RansacParams, fit_plane, refine_plane, refit_plane};
pub use prism::prism_mask;
pub use segmentation::{
    Error, LABEL_FIRST_OBJECT, LABEL_NONE, LABEL_TABLE, Method, Object, Params, Segmentation,
    Table, TableSource, Timings,
};
pub use table::{PRIOR_MAX_SHIFT, PRIOR_MAX_TURN_DEG, PRIOR_MIN_SUPPORT};
