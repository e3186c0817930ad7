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
use crate::normals::{NormalParams, knn_normals, organized_normals, pixel_normal};
use crate::plane::{AxisConstraint, PlaneFit, RansacParams, fit_plane};
use crate::prism::prism_mask;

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
    /// RANSAC hypotheses tried (all plane searches).
    pub ransac_iterations: usize,
    /// Stage times.
    pub timings: Timings,
}

/// Segment a table-top scene.
pub fn segment(cloud: &Cloud, params: &Params) -> Result<Segmentation, Error> {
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
            let mut s = segment_masked(cloud, &keep, params)?;
            s.timings.filter = filter;
            s
        }
        Some(leaf) => segment_voxelized(cloud, &keep, leaf, params, start)?,
    };
    seg.timings.total = start.elapsed();
    Ok(seg)
}

fn segment_voxelized(
    cloud: &Cloud,
    keep: &[bool],
    leaf: f32,
    params: &Params,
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
    let inner = segment_masked(&vox.cloud, &all, params)?;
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
        timings,
    })
}

/// The pipeline after filtering: `mask` says which points take part.
fn segment_masked(cloud: &Cloud, mask: &[bool], params: &Params) -> Result<Segmentation, Error> {
    let mut timings = Timings::default();
    let t = Instant::now();
    let index: Vec<u32> = (0..cloud.len() as u32)
        .filter(|&i| mask[i as usize])
        .collect();
    let xyz = cloud.xyz_raw();
    let pts: Vec<Point> = index.iter().map(|&i| xyz[i as usize]).collect();
    let (mut fit, ransac_iterations) = find_table(&pts, params)?;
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
    let mut centroid = crate::geom::Moments::new(pts[fit.inliers[0] as usize]);
    for &j in &fit.inliers {
        labels[index[j as usize] as usize] = LABEL_TABLE;
        centroid.add(pts[j as usize]);
    }
    let frame = TableFrame::new(&plane, centroid.mean());
    let uv: Vec<[f32; 2]> = fit
        .inliers
        .iter()
        .map(|&j| {
            let l = frame.to_local(pts[j as usize]);
            [l[0], l[1]]
        })
        .collect();
    let hull = Hull::of(&uv);
    let mut candidate = prism_mask(
        cloud,
        &frame,
        &hull,
        params.min_height,
        params.max_height,
        params.hull_margin,
    );
    for (i, c) in candidate.iter_mut().enumerate() {
        *c = *c && mask[i] && labels[i] != LABEL_TABLE;
    }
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
        timings,
    })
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
            let mut normals = organized_normals(cloud, candidate, &params.normals);
            // Recovered base pixels carry normals blended with the table's, which look like
            // a concave crease: they join no one by the convexity rule and are absorbed by the
            // object they touch instead.
            for (i, &was) in before.iter().enumerate() {
                if candidate[i] && !was {
                    normals.valid[i] = false;
                }
            }
            timings.normals = t.elapsed();
            let t = Instant::now();
            let c = organized_convex_segments(cloud, candidate, &normals, &params.convex, min, max);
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
fn connected_table(cloud: &Cloud, index: &[u32], inliers: &[u32], params: &Params) -> Vec<u32> {
    use crate::cluster::{DisjointSets, forward_neighbours};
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
                * (params.convex.tolerance + params.convex.tolerance_per_m2 * xyz[i][2].powi(2));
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
    let keep: Vec<u32> = inliers
        .iter()
        .copied()
        .filter(|&j| sets.set_size(index[j as usize]) * 10 >= largest)
        .collect();
    if keep.len() < inliers.len() {
        tracing::debug!(
            dropped = inliers.len() - keep.len(),
            "table inliers off the table"
        );
    }
    keep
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
        })
        .collect();
    let mut sums = vec![[0f64; 3]; objects.len()];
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
            sums[k][a] += p[a] as f64;
        }
    }
    for (o, s) in objects.iter_mut().zip(&sums) {
        let n = o.indices.len().max(1) as f64;
        o.centroid = s.map(|v| (v / n) as f32);
        o.height = o.max[2];
    }
    objects.retain(|o| !o.indices.is_empty());
    objects
}
