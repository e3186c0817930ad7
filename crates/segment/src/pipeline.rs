//! The composed table-top pipeline: pass-through → (voxel grid) → table plane → hull → prism →
//! clustering, with the result on the input's grid.

use std::time::{Duration, Instant};

use gpsort_cloud::filter::{Axis, PassThrough, voxel_grid};
use gpsort_cloud::{Cloud, KdTree, Point};
use serde::Serialize;

use crate::cluster::{ClusterParams, euclidean_clusters_with, organized_euclidean_clusters};
use crate::convex::{ConvexParams, convex_segments, organized_convex_segments};
use crate::geom::{Plane, dot};
use crate::hull::{Hull, TableFrame};
use crate::normals::{NormalParams, knn_normals, organized_normals_with, pixel_normal};
use crate::plane::{AxisConstraint, PlaneFit, RansacParams, fit_plane, refine_plane};
use crate::prism::prism_candidates;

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
            absorb_leftovers: false,
            hull_margin: 0.0,
            ..Params::default()
        }
    }

    fn check(&self) -> Result<(), Error> {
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
    /// RANSAC search ([`segment`]).
    Search,
    /// The prior plane given to [`segment_with_table`], verified and refined.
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

/// Segment a table-top scene.
pub fn segment(cloud: &Cloud, params: &Params) -> Result<Segmentation, Error> {
    segment_impl(cloud, params, None)
}

/// Segment a scene whose table is already (about) known: a stream from a fixed camera, or a
/// sorting episode that looks at the same table again and again. `prior` is typically the
/// previous frame's `Segmentation::table`.
///
/// Instead of the RANSAC search (and the search for a table under an object top), the prior
/// plane is verified and refined on this frame: its inliers, a least-squares refit (as
/// [`refine_plane`]). It is accepted when the refined plane keeps at least `min_table_points`
/// inliers and at least [`PRIOR_MIN_SUPPORT`] of the prior's, turns by at most
/// [`PRIOR_MAX_TURN_DEG`], moves by at most [`PRIOR_MAX_SHIFT`] along its normal, and meets
/// the axis constraint if there is one; otherwise the full search runs as in [`segment`].
/// (The support test matters: a plane that only cuts the table along a line keeps a strip of
/// inliers, and a least-squares fit to a strip barely turns.) `Segmentation::table_source`
/// says which happened. On an unchanged view the labels are the full search's.
pub fn segment_with_table(
    cloud: &Cloud,
    params: &Params,
    prior: &Table,
) -> Result<Segmentation, Error> {
    segment_impl(cloud, params, Some(prior))
}

/// Largest angle between a prior table plane and its refit on the new frame, degrees.
pub const PRIOR_MAX_TURN_DEG: f32 = 3.0;
/// Largest shift of a prior table plane along its normal on the new frame, metres.
pub const PRIOR_MAX_SHIFT: f32 = 0.02;
/// Least fraction of the prior table's inliers the refined plane must keep.
pub const PRIOR_MIN_SUPPORT: f64 = 0.5;

fn segment_impl(
    cloud: &Cloud,
    params: &Params,
    prior: Option<&Table>,
) -> Result<Segmentation, Error> {
    params.check()?;
    let start = Instant::now();
    let valid = cloud.valid_count();
    if valid == 0 {
        return Err(Error::NoValidPoints { total: cloud.len() });
    }
    let keep = match &params.pass_through {
        Some(f) => f.mask(cloud),
        None => cloud.validity().to_vec(),
    };
    if !keep.iter().any(|&k| k) {
        let f = params
            .pass_through
            .expect("only the filter can remove valid points");
        return Err(Error::NothingInRange {
            valid,
            axis: f.axis,
            min: f.min,
            max: f.max,
        });
    }
    let mut seg = match params.voxel {
        None => {
            let filter = start.elapsed();
            let mut s = segment_masked(cloud, &keep, params, prior)?;
            s.timings.filter = filter;
            s
        }
        Some(leaf) => segment_voxelized(cloud, &keep, leaf, params, prior, start)?,
    };
    seg.timings.total = start.elapsed();
    Ok(seg)
}

fn segment_voxelized(
    cloud: &Cloud,
    keep: &[bool],
    leaf: f32,
    params: &Params,
    prior: Option<&Table>,
    start: Instant,
) -> Result<Segmentation, Error> {
    let mut kept = cloud.clone();
    for (i, &k) in keep.iter().enumerate() {
        if !k && kept.is_valid(i) {
            kept.invalidate(i);
        }
    }
    let vox = voxel_grid(&kept, [leaf; 3], 0).map_err(|e| Error::BadParams(e.to_string()))?;
    let filter = start.elapsed();
    let all = vec![true; vox.cloud.len()];
    let inner = segment_masked(&vox.cloud, &all, params, prior)?;
    // Spread voxel labels to their points and recompute objects on the input grid.
    let mut labels: Vec<u32> = vox
        .voxel_of
        .iter()
        .map(|v| v.map_or(LABEL_NONE, |j| inner.labels[j as usize]))
        .collect();
    relabel_by_size(&mut labels);
    let t = Instant::now();
    let objects = describe_objects(cloud, &labels, &inner.table.frame);
    let mut table = inner.table;
    table.inliers = labels.iter().filter(|&&l| l == LABEL_TABLE).count();
    let mut timings = inner.timings;
    timings.filter = filter;
    timings.cluster += t.elapsed();
    Ok(Segmentation {
        width: cloud.width(),
        height: cloud.height(),
        labels,
        table,
        objects,
        seed: inner.seed,
        ransac_iterations: inner.ransac_iterations,
        table_source: inner.table_source,
        timings,
    })
}

/// The pipeline after filtering: `mask` says which points take part.
fn segment_masked(
    cloud: &Cloud,
    mask: &[bool],
    params: &Params,
    prior: Option<&Table>,
) -> Result<Segmentation, Error> {
    let mut timings = Timings::default();
    let t = Instant::now();
    let xyz = cloud.xyz_raw();
    let (index, pts): (Vec<u32>, Vec<Point>) = (0..cloud.len())
        .filter(|&i| mask[i])
        .map(|i| (i as u32, xyz[i]))
        .unzip();
    let verified = prior.and_then(|p| verify_prior(&pts, p, params));
    let table_source = match (prior, &verified) {
        (None, _) => TableSource::Search,
        (Some(_), Some(_)) => TableSource::Prior,
        (Some(_), None) => TableSource::PriorRejected,
    };
    let (mut fit, ransac_iterations) = match verified {
        Some(fit) => (fit, 0),
        None => find_table(&pts, params)?,
    };
    if cloud.is_organized() {
        fit.inliers = connected_table(cloud, &index, &fit.inliers, params);
        if fit.inliers.len() < params.min_table_points.max(3) {
            return Err(Error::NoTable {
                points: pts.len(),
                best_inliers: fit.inliers.len(),
                needed: params.min_table_points,
                constrained: params.ransac.axis.is_some(),
            });
        }
    }
    let plane = fit.plane;
    timings.plane = t.elapsed();

    let t = Instant::now();
    let mut labels = vec![LABEL_NONE; cloud.len()];
    let mut sum = [0f64; 3];
    for &j in &fit.inliers {
        labels[index[j as usize] as usize] = LABEL_TABLE;
        let p = pts[j as usize];
        for k in 0..3 {
            sum[k] += p[k] as f64;
        }
    }
    let n = fit.inliers.len() as f64;
    let frame = TableFrame::new(&plane, sum.map(|v| (v / n) as f32));
    let outline = if cloud.is_organized() {
        outline_pixels(cloud.width(), &index, &fit.inliers)
    } else {
        fit.inliers.clone()
    };
    let uv: Vec<[f32; 2]> = outline
        .iter()
        .map(|&j| {
            let l = frame.to_local(pts[j as usize]);
            [l[0], l[1]]
        })
        .collect();
    let hull = Hull::of(&uv);
    let limits = crate::prism::Limits {
        min_height: params.min_height,
        max_height: params.max_height,
        margin: params.hull_margin,
    };
    let mut candidate = prism_candidates(
        cloud,
        &frame,
        &hull,
        &limits,
        |i| mask[i] && labels[i] != LABEL_TABLE,
        params.parallel,
    );
    let candidates = candidate.iter().filter(|&&c| c).count();
    timings.prism = t.elapsed();
    tracing::debug!(
        table = fit.inliers.len(),
        hull_vertices = hull.vertices.len(),
        candidates,
        "table and prism"
    );

    let clusters = cluster(cloud, &mut candidate, &labels, &frame, params, &mut timings);
    let t = Instant::now();
    for (k, c) in clusters.iter().enumerate() {
        for &i in c {
            labels[i as usize] = LABEL_FIRST_OBJECT + k as u32;
        }
    }
    let objects = describe_objects(cloud, &labels, &frame);
    timings.cluster += t.elapsed();
    let inliers = labels.iter().filter(|&&l| l == LABEL_TABLE).count();
    Ok(Segmentation {
        width: cloud.width(),
        height: cloud.height(),
        labels,
        table: Table {
            plane,
            frame,
            hull,
            inliers,
        },
        objects,
        seed: params.ransac.seed,
        ransac_iterations,
        table_source,
        timings,
    })
}

/// The prior table plane refined on `pts`, if it still describes the table (see
/// [`segment_with_table`]).
fn verify_prior(pts: &[Point], table: &Table, params: &Params) -> Option<PlaneFit> {
    let prior = table.plane.facing([0.0; 3]);
    let fit = refine_plane(pts, &prior, params.ransac.distance)?;
    let turn = dot(fit.plane.normal, prior.normal).clamp(-1.0, 1.0).acos();
    // Both planes face the sensor: compare their offsets (distances from it).
    let shift = (fit.plane.d - prior.d).abs();
    let axis_ok = params
        .ransac
        .axis
        .is_none_or(|a| a.accepts(fit.plane.normal));
    let support = fit.inliers.len() as f64 >= PRIOR_MIN_SUPPORT * table.inliers as f64;
    let ok = fit.inliers.len() >= params.min_table_points.max(3)
        && support
        && turn.to_degrees() <= PRIOR_MAX_TURN_DEG
        && shift <= PRIOR_MAX_SHIFT
        && axis_ok;
    if !ok {
        tracing::debug!(
            inliers = fit.inliers.len(),
            turn_deg = turn.to_degrees(),
            shift,
            "prior table plane rejected; searching"
        );
    }
    ok.then_some(fit)
}

/// Split the candidates into clusters of cloud indices (by decreasing size).
fn cluster(
    cloud: &Cloud,
    candidate: &mut [bool],
    labels: &[u32],
    frame: &TableFrame,
    params: &Params,
    timings: &mut Timings,
) -> Vec<Vec<u32>> {
    let (min, max) = (params.cluster.min_size, params.cluster.max_size);
    let t = Instant::now();
    match (params.method, cloud.is_organized()) {
        (Method::Euclidean, true) => {
            let c = organized_euclidean_clusters(cloud, candidate, &params.cluster);
            timings.cluster = t.elapsed();
            c
        }
        (Method::Euclidean, false) => {
            let (idx, pts) = gather(cloud, candidate);
            let tree = KdTree::build(&pts);
            let c = euclidean_clusters_with(&pts, &tree, &params.cluster);
            timings.cluster = t.elapsed();
            remap(c, &idx)
        }
        (Method::Convex, true) => {
            let before: Vec<bool> = candidate.to_vec();
            if let Some(deg) = params.base_recovery_deg {
                recover_bases(cloud, candidate, labels, frame, params, deg);
            }
            // Recovered base pixels carry normals blended with the table's, which look like
            // a concave crease: they get none, join no one by the convexity rule and are
            // absorbed by the object they touch instead.
            let normals = organized_normals_with(cloud, &before, &params.normals, params.parallel);
            timings.normals = t.elapsed();
            let t = Instant::now();
            let c = organized_convex_segments(cloud, candidate, &normals, &params.convex, min, max);
            // Left-overs first: the pixels along a rim or a crease that no segment took are
            // what makes the pieces of one object touch for the merges below.
            let c = if params.absorb_leftovers {
                crate::leftovers::absorb_leftovers(cloud, candidate, c, &params.convex)
            } else {
                c
            };
            let c = if params.merge_interiors {
                crate::interior::merge_interiors(cloud, c, &normals, frame, &params.convex)
            } else {
                c
            };
            let c = if params.merge_occluded {
                crate::occlusion::merge_occluded(cloud, c, labels, frame)
            } else {
                c
            };
            timings.cluster = t.elapsed();
            c
        }
        (Method::Convex, false) => {
            let (idx, pts) = gather(cloud, candidate);
            let tree = KdTree::build(&pts);
            let normals = knn_normals(&pts, &tree, &params.normals);
            timings.normals = t.elapsed();
            let t = Instant::now();
            let c = convex_segments(&pts, &tree, &normals, &params.convex, min, max);
            timings.cluster = t.elapsed();
            remap(c, &idx)
        }
    }
}

fn gather(cloud: &Cloud, mask: &[bool]) -> (Vec<u32>, Vec<Point>) {
    let idx: Vec<u32> = (0..cloud.len() as u32)
        .filter(|&i| mask[i as usize] && cloud.is_valid(i as usize))
        .collect();
    let xyz = cloud.xyz_raw();
    let pts = idx.iter().map(|&i| xyz[i as usize]).collect();
    (idx, pts)
}

fn remap(clusters: Vec<Vec<u32>>, idx: &[u32]) -> Vec<Vec<u32>> {
    clusters
        .into_iter()
        .map(|c| c.into_iter().map(|j| idx[j as usize]).collect())
        .collect()
}

/// Grow the candidate set down into the table band: a table point that is a grid neighbour of
/// a candidate and whose own normal is steeper than `deg` from the table's belongs to an
/// object's side, not to the table (RANSAC's band is ±distance, so without this every object
/// loses its bottom centimetre).
fn recover_bases(
    cloud: &Cloud,
    candidate: &mut [bool],
    labels: &[u32],
    frame: &TableFrame,
    params: &Params,
    deg: f32,
) {
    let (w, h) = (cloud.width(), cloud.height());
    let cos_max = deg.to_radians().cos();
    let mut queue: Vec<usize> = (0..candidate.len()).filter(|&i| candidate[i]).collect();
    let mut tried = vec![false; candidate.len()];
    let xyz = cloud.xyz_raw();
    while let Some(i) = queue.pop() {
        let (row, col) = (i / w, i % w);
        for (dr, dc) in [(-1isize, 0isize), (1, 0), (0, -1), (0, 1)] {
            let (r, c) = (row as isize + dr, col as isize + dc);
            if r < 0 || c < 0 || r >= h as isize || c >= w as isize {
                continue;
            }
            let j = r as usize * w + c as usize;
            if tried[j] || candidate[j] || labels[j] != LABEL_TABLE {
                continue;
            }
            tried[j] = true;
            // Must be close to the candidate it grows from.
            let t = params.convex.tolerance + params.convex.tolerance_per_m2 * xyz[i][2].powi(2);
            if crate::geom::dist2(xyz[i], xyz[j]) > t * t {
                continue;
            }
            if let Some((n, _)) = pixel_normal(cloud, j, &params.normals)
                && dot(n, frame.n).abs() < cos_max
            {
                candidate[j] = true;
                queue.push(j);
            }
        }
    }
}

/// Fit the table: the best plane, then (if enabled) a parallel plane below it that surrounds
/// it, which means the best plane was an object's top.
fn find_table(pts: &[Point], params: &Params) -> Result<(PlaneFit, usize), Error> {
    let no_table = |best: usize| Error::NoTable {
        points: pts.len(),
        best_inliers: best,
        needed: params.min_table_points,
        constrained: params.ransac.axis.is_some(),
    };
    let needed = params.min_table_points.max(3);
    let mut fit = fit_plane(pts, &params.ransac).ok_or_else(|| no_table(0))?;
    let mut iterations = fit.iterations;
    if fit.inliers.len() < needed {
        return Err(no_table(fit.inliers.len()));
    }
    for step in 0..params.table_below_steps {
        let below: Vec<u32> = (0..pts.len() as u32)
            .filter(|&i| {
                let h = fit.plane.height(pts[i as usize]);
                h < -2.0 * params.ransac.distance && h >= -params.max_height
            })
            .collect();
        if below.len() < needed {
            break;
        }
        let sub: Vec<Point> = below.iter().map(|&i| pts[i as usize]).collect();
        let p = RansacParams {
            seed: params.ransac.seed.wrapping_add(1 + step as u64),
            axis: Some(AxisConstraint {
                axis: fit.plane.normal,
                max_angle_deg: 10.0,
            }),
            ..params.ransac
        };
        let Some(lower) = fit_plane(&sub, &p) else {
            break;
        };
        iterations += lower.iterations;
        if lower.inliers.len() < needed {
            break;
        }
        // The lower plane must extend around the upper one: the upper plane's centroid
        // projects inside the lower plane's hull, and the lower hull is the larger.
        let upper_hull = hull_of(pts, &fit.inliers, &fit.plane);
        let lower_pts: Vec<u32> = lower.inliers.iter().map(|&j| below[j as usize]).collect();
        let lower_hull = hull_of(pts, &lower_pts, &lower.plane);
        let centre = mean(pts, &fit.inliers);
        let l = lower_hull.1.to_local(centre);
        if !(lower_hull.0.contains([l[0], l[1]]) && lower_hull.0.area() > upper_hull.0.area()) {
            break;
        }
        tracing::debug!(step, "best plane is an object top; table is below it");
        let inliers = crate::plane::select(pts, &lower.plane, params.ransac.distance);
        fit = PlaneFit {
            plane: lower.plane,
            inliers,
            iterations: lower.iterations,
        };
    }
    Ok((fit, iterations))
}

/// The table inliers that form the table on the image grid: 8-connected pieces of at least a
/// tenth of the largest. A wall or a box side meets the table plane in a line of inliers that
/// is not connected to the table, and would otherwise stretch the hull under the wall.
///
/// Two grid neighbours are connected when closer than three times the convexity tolerance
/// (at the depth of the earlier pixel in row-major order). The components are found on runs:
/// maximal horizontal stretches of connected inliers are the nodes of a small union–find,
/// joined where a pixel connects to one of its three neighbours in the row above. The
/// components are those of the pixel graph, at a fraction of the cost of a union–find over
/// every pixel of the frame.
fn connected_table(cloud: &Cloud, index: &[u32], inliers: &[u32], params: &Params) -> Vec<u32> {
    use crate::cluster::DisjointSets;
    let w = cloud.width();
    let xyz = cloud.xyz_raw();
    let tol2 = |p: Point| {
        let t = 3.0 * (params.convex.tolerance + params.convex.tolerance_per_m2 * p[2] * p[2]);
        t * t
    };
    // Run of every inlier (inliers are in pixel order), run sizes, and run pairs to join.
    let mut run_of: Vec<u32> = Vec::with_capacity(inliers.len());
    let mut run_size: Vec<u32> = Vec::new();
    let mut joins: Vec<(u32, u32)> = Vec::new();
    let mut above = vec![u32::MAX; w];
    let mut here = vec![u32::MAX; w];
    let mut above_row = usize::MAX;
    let pix: Vec<usize> = inliers
        .iter()
        .map(|&j| index[j as usize] as usize)
        .collect();
    let mut k = 0;
    while k < pix.len() {
        let row = pix[k] / w;
        let (row_start, row_end) = (row * w, (row + 1) * w);
        let start = k;
        while k < pix.len() && pix[k] < row_end {
            k += 1;
        }
        let linked_above = row > 0 && above_row == row - 1;
        let mut prev: Option<usize> = None;
        for &i in &pix[start..k] {
            let c = i - row_start;
            let joined = prev
                .is_some_and(|p| p + 1 == i && crate::geom::dist2(xyz[p], xyz[i]) <= tol2(xyz[p]));
            let run = if joined {
                let last = run_size.len() - 1;
                run_size[last] += 1;
                last as u32
            } else {
                run_size.push(1);
                run_size.len() as u32 - 1
            };
            here[c] = run;
            run_of.push(run);
            prev = Some(i);
            if linked_above {
                for uc in c.saturating_sub(1)..=(c + 1).min(w - 1) {
                    let up = above[uc];
                    let u = i - w + uc - c;
                    if up != u32::MAX
                        && joins.last() != Some(&(up, run))
                        && crate::geom::dist2(xyz[u], xyz[i]) <= tol2(xyz[u])
                    {
                        joins.push((up, run));
                    }
                }
            }
        }
        // This row becomes the row above; clear the previous one's entries.
        std::mem::swap(&mut above, &mut here);
        here.fill(u32::MAX);
        above_row = row;
    }
    let mut sets = DisjointSets::new(run_size.len());
    for &(a, b) in &joins {
        sets.union(a, b);
    }
    let mut size = vec![0usize; run_size.len()];
    for (r, &n) in run_size.iter().enumerate() {
        size[sets.find(r as u32) as usize] += n as usize;
    }
    let largest = size.iter().copied().max().unwrap_or(0);
    let keep: Vec<u32> = inliers
        .iter()
        .zip(&run_of)
        .filter(|&(_, &r)| size[sets.find(r) as usize] * 10 >= largest)
        .map(|(&j, _)| j)
        .collect();
    if keep.len() < inliers.len() {
        tracing::debug!(
            dropped = inliers.len() - keep.len(),
            "table inliers off the table"
        );
    }
    keep
}

/// The inliers (indices into `inliers`' own index space) that are the first or last of their
/// image row or column: the vertices of the convex hull of a set of pixels are among them,
/// and the table's hull is that of its pixels mapped onto the plane (a projective map, which
/// keeps convex position), up to the depth noise along each ray. A few thousand points
/// instead of a whole table's hundred thousand.
fn outline_pixels(w: usize, index: &[u32], inliers: &[u32]) -> Vec<u32> {
    let mut col_first = vec![u32::MAX; w];
    let mut col_last = vec![u32::MAX; w];
    let mut out = Vec::new();
    let (mut row_start, mut row_end) = (0usize, 0usize);
    for (k, &j) in inliers.iter().enumerate() {
        let i = index[j as usize] as usize;
        if i >= row_end {
            if k > 0 {
                out.push(inliers[k - 1]);
            }
            out.push(j);
            row_start = i - i % w;
            row_end = row_start + w;
        }
        let col = i - row_start;
        if col_first[col] == u32::MAX {
            col_first[col] = j;
        }
        col_last[col] = j;
    }
    if let Some(&last) = inliers.last() {
        out.push(last);
    }
    out.extend(
        col_first
            .iter()
            .chain(&col_last)
            .filter(|&&j| j != u32::MAX),
    );
    out.sort_unstable();
    out.dedup();
    out
}

fn mean(pts: &[Point], idx: &[u32]) -> Point {
    let mut m = crate::geom::Moments::new(pts[idx[0] as usize]);
    for &i in idx {
        m.add(pts[i as usize]);
    }
    m.mean()
}

fn hull_of(pts: &[Point], idx: &[u32], plane: &Plane) -> (Hull, TableFrame) {
    let frame = TableFrame::new(plane, mean(pts, idx));
    let uv: Vec<[f32; 2]> = idx
        .iter()
        .map(|&i| {
            let l = frame.to_local(pts[i as usize]);
            [l[0], l[1]]
        })
        .collect();
    (Hull::of(&uv), frame)
}

/// Renumber object labels 2, 3, … by decreasing point count (ties: the older label first).
fn relabel_by_size(labels: &mut [u32]) {
    let top = labels.iter().copied().max().unwrap_or(0) as usize;
    if top < LABEL_FIRST_OBJECT as usize {
        return;
    }
    let mut count = vec![0usize; top + 1];
    for &l in labels.iter() {
        count[l as usize] += 1;
    }
    let mut order: Vec<usize> = (LABEL_FIRST_OBJECT as usize..=top)
        .filter(|&l| count[l] > 0)
        .collect();
    order.sort_by_key(|&l| (std::cmp::Reverse(count[l]), l));
    let mut map: Vec<u32> = (0..=top as u32).collect();
    for (k, &l) in order.iter().enumerate() {
        map[l] = LABEL_FIRST_OBJECT + k as u32;
    }
    for l in labels.iter_mut() {
        *l = map[*l as usize];
    }
}

/// Per-object statistics from the labels.
fn describe_objects(cloud: &Cloud, labels: &[u32], frame: &TableFrame) -> Vec<Object> {
    let count = labels.iter().copied().max().unwrap_or(0);
    if count < LABEL_FIRST_OBJECT {
        return Vec::new();
    }
    let mut objects: Vec<Object> = (LABEL_FIRST_OBJECT..=count)
        .map(|label| Object {
            label,
            indices: Vec::new(),
            centroid: [0.0; 3],
            height: 0.0,
            min: [f32::INFINITY; 3],
            max: [f32::NEG_INFINITY; 3],
            fragment: false,
        })
        .collect();
    let mut moments: Vec<Option<crate::geom::Moments>> = vec![None; objects.len()];
    for (i, &l) in labels.iter().enumerate() {
        if l < LABEL_FIRST_OBJECT {
            continue;
        }
        let Some(p) = cloud.point(i) else { continue };
        let k = (l - LABEL_FIRST_OBJECT) as usize;
        let o = &mut objects[k];
        o.indices.push(i as u32);
        let local = frame.to_local(p);
        for a in 0..3 {
            o.min[a] = o.min[a].min(local[a]);
            o.max[a] = o.max[a].max(local[a]);
        }
        moments[k]
            .get_or_insert_with(|| crate::geom::Moments::new(p))
            .add(p);
    }
    for (o, m) in objects.iter_mut().zip(&moments) {
        if let Some(m) = m {
            o.centroid = m.mean();
            o.fragment = crate::fragment::is_fragment(m);
        }
        o.height = o.max[2];
    }
    objects.retain(|o| !o.indices.is_empty());
    objects
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cluster::{DisjointSets, forward_neighbours};
    use rand::{RngExt, SeedableRng};

    /// The per-pixel union–find that `connected_table` replaces.
    fn connected_table_per_pixel(
        cloud: &Cloud,
        index: &[u32],
        inliers: &[u32],
        params: &Params,
    ) -> Vec<u32> {
        let (w, h) = (cloud.width(), cloud.height());
        let mut is_in = vec![false; cloud.len()];
        for &j in inliers {
            is_in[index[j as usize] as usize] = true;
        }
        let xyz = cloud.xyz_raw();
        let mut sets = DisjointSets::new(cloud.len());
        for row in 0..h {
            for col in 0..w {
                let i = row * w + col;
                if !is_in[i] {
                    continue;
                }
                let t = 3.0
                    * (params.convex.tolerance
                        + params.convex.tolerance_per_m2 * xyz[i][2].powi(2));
                for j in forward_neighbours(w, h, row, col) {
                    if is_in[j] && crate::geom::dist2(xyz[i], xyz[j]) <= t * t {
                        sets.union(i as u32, j as u32);
                    }
                }
            }
        }
        let largest = inliers
            .iter()
            .map(|&j| sets.set_size(index[j as usize]))
            .max()
            .unwrap_or(0);
        inliers
            .iter()
            .copied()
            .filter(|&j| sets.set_size(index[j as usize]) * 10 >= largest)
            .collect()
    }

    #[test]
    fn run_based_table_pieces_equal_the_per_pixel_union_find() {
        // Random inliers on a 60×40 grid with depth steps, so that both grid adjacency and
        // the distance bound decide; pieces of every size.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        for density in [0.3, 0.55, 0.8] {
            let (w, h) = (60, 40);
            let pts: Vec<Point> = (0..w * h)
                .map(|i| {
                    let (r, c) = ((i / w) as f32, (i % w) as f32);
                    let step = if rng.random_range(0.0..1.0) < 0.05 {
                        0.1
                    } else {
                        0.0
                    };
                    [c * 0.003, r * 0.003, 1.0 + step]
                })
                .collect();
            let cloud = Cloud::organized(w, h, pts);
            let index: Vec<u32> = (0..(w * h) as u32).collect();
            let inliers: Vec<u32> = (0..(w * h) as u32)
                .filter(|_| rng.random_range(0.0..1.0) < density)
                .collect();
            let p = Params::default();
            let fast = connected_table(&cloud, &index, &inliers, &p);
            let slow = connected_table_per_pixel(&cloud, &index, &inliers, &p);
            assert_eq!(fast, slow, "density {density}");
            assert!(fast.len() < inliers.len() || density > 0.5);
        }
    }

    #[test]
    fn outline_holds_the_first_and_last_pixel_of_each_row_and_column() {
        let w = 10;
        // A diamond of pixels.
        let pix: Vec<u32> = (0..100u32)
            .filter(|&i| {
                let (r, c) = ((i / 10) as i32, (i % 10) as i32);
                (r - 5).abs() + (c - 5).abs() <= 3
            })
            .collect();
        let index: Vec<u32> = (0..100).collect();
        let out = outline_pixels(w, &index, &pix);
        let expect: Vec<u32> = pix
            .iter()
            .copied()
            .filter(|&i| {
                let (r, c) = ((i / 10) as i32, (i % 10) as i32);
                (r - 5).abs() + (c - 5).abs() == 3
            })
            .collect();
        assert_eq!(out, expect);
    }
}
