//! What segmentation takes and gives: its parameters and errors, the label convention of its
//! per-point output, the table and the objects found, and the stage times.

use std::time::Duration;

use gpsort_cloud::Point;
use gpsort_cloud::filter::{Axis, PassThrough};
use serde::Serialize;

use crate::cluster::ClusterParams;
use crate::convex::ConvexParams;
use crate::geom::Plane;
use crate::hull::{Hull, TableFrame};
use crate::normals::NormalParams;
use crate::plane::RansacParams;

/// Label of points that are invalid, filtered out, or belong to nothing.
pub const LABEL_NONE: u32 = 0;
/// Label of table points.
pub const LABEL_TABLE: u32 = 1;
/// Label of the largest object; the next ones count up by size.
pub const LABEL_FIRST_OBJECT: u32 = 2;

/// How the points above the table are split into objects.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum Method {
    /// Euclidean clustering only, as the paper (and PCL's tutorial pipeline) does: touching
    /// objects merge.
    Euclidean,
    /// Local convexity on top of proximity: splits stacked and touching objects (default).
    Convex,
}

/// Every setting of the pipeline. `Params::default()` works on Kinect table-top scenes taken
/// from 0.5–1.5 m.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Params {
    /// Keep only points inside these limits first (default: depth 0.3–2.0 m).
    pub pass_through: Option<PassThrough>,
    /// Down-sample to one centroid per voxel of this size before anything else (default
    /// none); labels are spread back to every input point of a voxel.
    pub voxel: Option<f32>,
    /// Plane fitting.
    pub ransac: RansacParams,
    /// A table needs at least this many inliers.
    pub min_table_points: usize,
    /// Prism: points between these heights above the plane (metres, towards the sensor) whose
    /// projection falls inside the table's hull are object candidates.
    pub min_height: f32,
    /// Upper end of the prism.
    pub max_height: f32,
    /// Candidates must project at least this far inside the hull, metres: a wall or a box
    /// side rising from the table's edge shares a line of points with the table plane, which
    /// puts the hull's edge right under it (0 is PCL's behaviour).
    pub hull_margin: f32,
    /// When the best plane has a parallel plane with enough support below it (within
    /// `max_height`) that extends around it, the best plane is an object's top and the lower
    /// one is the table: look for it (at most this many steps down; 0 disables).
    pub table_below_steps: usize,
    /// How candidates are split.
    pub method: Method,
    /// Euclidean clustering, and the size limits for both methods.
    pub cluster: ClusterParams,
    /// Convexity splitting.
    pub convex: ConvexParams,
    /// Normals for the convexity test.
    pub normals: NormalParams,
    /// Grow objects down into the table band through points whose normal is more than this
    /// many degrees from the table's (object sides meeting the table); `None` disables.
    pub base_recovery_deg: Option<f32>,
    /// Convex method on organized clouds: give the inside of an open container (a bowl's or a
    /// mug's inner wall, cut from the outside at the rim by the convexity test) back to the
    /// container. See `interior.rs`.
    pub merge_interiors: bool,
    /// Convex method on organized clouds: join the two parts of an object cut by a nearer
    /// one (see `occlusion.rs`).
    pub merge_occluded: bool,
    /// Convex method on organized clouds: join the two parts of an object cut by a band of
    /// lost depth (see `holes.rs`).
    pub merge_across_holes: bool,
    /// Convex method on organized clouds: give candidate points left out of every segment
    /// (fragments too small to stand alone) to a segment within a few pixels and 1–2 cm
    /// (see `leftovers.rs`).
    pub absorb_leftovers: bool,
    /// Run the per-pixel stages (normals, prism, inlier selection) on the current rayon
    /// pool, in blocks of image rows. The labels do not depend on it or on the pool's size;
    /// turn it off when the caller already keeps every core busy (one frame per thread).
    pub parallel: bool,
}

impl Default for Params {
    fn default() -> Self {
        let ransac = RansacParams::default();
        Params {
            pass_through: Some(PassThrough::new(Axis::Z, 0.3, 2.0)),
            voxel: None,
            ransac,
            min_table_points: 1000,
            min_height: ransac.distance,
            max_height: 0.5,
            hull_margin: 0.01,
            table_below_steps: 2,
            method: Method::Convex,
            cluster: ClusterParams::default(),
            convex: ConvexParams::default(),
            normals: NormalParams::default(),
            base_recovery_deg: Some(45.0),
            merge_interiors: true,
            merge_occluded: true,
            merge_across_holes: true,
            absorb_leftovers: true,
            parallel: true,
        }
    }
}

impl Params {
    /// The paper's pipeline: the same stages and thresholds, Euclidean clustering only.
    pub fn euclidean_baseline() -> Self {
        Params {
            method: Method::Euclidean,
            base_recovery_deg: None,
            table_below_steps: 0,
            merge_interiors: false,
            merge_occluded: false,
            merge_across_holes: false,
            absorb_leftovers: false,
            hull_margin: 0.0,
            ..Params::default()
        }
    }

    pub(crate) fn check(&self) -> Result<(), Error> {
        let bad = |what: &str| Err(Error::BadParams(what.to_string()));
        let pos = |v: f32| v.is_finite() && v > 0.0;
        if !pos(self.ransac.distance) {
            return bad("plane distance threshold must be positive");
        }
        if !(self.min_height.is_finite() && self.max_height.is_finite())
            || self.max_height <= self.min_height
        {
            return bad("prism heights must be finite with max > min");
        }
        if !pos(self.cluster.tolerance) || !pos(self.convex.tolerance) {
            return bad("cluster tolerances must be positive");
        }
        if self.cluster.min_size > self.cluster.max_size {
            return bad("cluster min size exceeds max size");
        }
        if let Some(v) = self.voxel
            && !pos(v)
        {
            return bad("voxel leaf must be positive");
        }
        if let Some(f) = &self.pass_through
            && (f.min.is_nan() || f.max.is_nan() || f.min > f.max)
        {
            return bad("pass-through limits must satisfy min <= max");
        }
        Ok(())
    }
}

/// Why a cloud could not be segmented.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    /// Nothing to work on.
    #[error("the cloud has no valid points ({total} points, all invalid)")]
    NoValidPoints {
        /// Points in the cloud.
        total: usize,
    },
    /// Every valid point was outside the pass-through limits.
    #[error(
        "none of the {valid} valid points is inside the pass-through limits {min}..{max} on {axis:?}"
    )]
    NothingInRange {
        /// Valid points.
        valid: usize,
        /// Axis filtered.
        axis: Axis,
        /// Lower limit.
        min: f32,
        /// Upper limit.
        max: f32,
    },
    /// No plane with enough support (and the right orientation, if constrained).
    #[error(
        "no table found: best plane has {best_inliers} inliers among {points} points, a table needs {needed}{}",
        if *constrained { " (with the axis constraint)" } else { "" }
    )]
    NoTable {
        /// Points searched.
        points: usize,
        /// Inliers of the best plane found (0 if none).
        best_inliers: usize,
        /// `min_table_points`.
        needed: usize,
        /// Whether an axis constraint was in force.
        constrained: bool,
    },
    /// A parameter is out of range.
    #[error("invalid segmentation parameter: {0}")]
    BadParams(String),
}

/// The supporting plane.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Table {
    /// The plane, normal towards the sensor.
    pub plane: Plane,
    /// A frame on it: origin at the centroid of the table points, `u` along the sensor's x.
    pub frame: TableFrame,
    /// Convex hull of the table points in the frame's `(u, v)`.
    pub hull: Hull,
    /// Table points on the input grid (label 1).
    pub inliers: usize,
}

/// One object standing on the table.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Object {
    /// Its label in [`Segmentation::labels`] (2, 3, … by decreasing size).
    pub label: u32,
    /// Input-grid indices of its points, ascending.
    pub indices: Vec<u32>,
    /// Centroid in the sensor frame.
    pub centroid: Point,
    /// Highest point above the table, metres.
    pub height: f32,
    /// Lower corner of its box in table coordinates `[u, v, height]`.
    pub min: [f32; 3],
    /// Upper corner of its box in table coordinates.
    pub max: [f32; 3],
    /// Too small or too thin to describe (a piece of an object that could not be joined to
    /// it, debris): its points are no evidence of what it is. See
    /// [`FRAGMENT_WIDTH`](crate::FRAGMENT_WIDTH).
    pub fragment: bool,
}

impl Object {
    /// Extents along the table frame's `u`, `v` and normal.
    pub fn extents(&self) -> [f32; 3] {
        [0, 1, 2].map(|k| self.max[k] - self.min[k])
    }
}

/// Time spent in each stage.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Timings {
    /// Pass-through and voxel grid.
    pub filter: Duration,
    /// RANSAC, refit and the search for a table under an object top.
    pub plane: Duration,
    /// Table labels, hull and prism.
    pub prism: Duration,
    /// Normals (convex method).
    pub normals: Duration,
    /// Clustering / convexity segmentation and object statistics.
    pub cluster: Duration,
    /// All of it.
    pub total: Duration,
}

/// How the table plane of a [`Segmentation`] was found.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum TableSource {
    /// RANSAC search ([`segment`](crate::segment)).
    Search,
    /// The prior plane given to [`segment_with_table`](crate::segment_with_table), verified
    /// and refined.
    Prior,
    /// The prior did not fit this frame (the view or the table changed): searched instead.
    PriorRejected,
}

/// The answer: a label per input point, the table, the objects.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Segmentation {
    /// Grid width of the input.
    pub width: usize,
    /// Grid height of the input.
    pub height: usize,
    /// One label per input point: [`LABEL_NONE`], [`LABEL_TABLE`], or an object's label.
    pub labels: Vec<u32>,
    /// The table.
    pub table: Table,
    /// Objects by decreasing size; `objects[k].label == k + 2`.
    pub objects: Vec<Object>,
    /// Seed used by RANSAC.
    pub seed: u64,
    /// RANSAC hypotheses tried (all plane searches; 0 when a prior plane was accepted).
    pub ransac_iterations: usize,
    /// Where the table plane came from.
    pub table_source: TableSource,
    /// Stage times.
    pub timings: Timings,
}

impl Segmentation {
    /// Indices of the input points labelled as table, in order.
    pub fn table_indices(&self) -> Vec<u32> {
        self.labels
            .iter()
            .enumerate()
            .filter(|(_, l)| **l == LABEL_TABLE)
            .map(|(i, _)| i as u32)
            .collect()
    }
}
