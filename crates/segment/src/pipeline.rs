//! The composed table-top pipeline: pass-through → (voxel grid) → table plane → hull → prism →
//! clustering, with the result on the input's grid.

use std::time::Instant;

use gpsort_cloud::filter::voxel_grid;
use gpsort_cloud::{Cloud, KdTree, Point};

use crate::cluster::{euclidean_clusters_with, organized_euclidean_clusters};
use crate::convex::{convex_segments, organized_convex_segments};
use crate::geom::dot;
use crate::hull::{Hull, TableFrame};
use crate::normals::{knn_normals, organized_normals_with, pixel_normal};
use crate::prism::prism_candidates;
use crate::segmentation::{
    Error, LABEL_FIRST_OBJECT, LABEL_NONE, LABEL_TABLE, Method, Object, Params, Segmentation,
    Table, TableSource, Timings,
};
use crate::table::{connected_table, find_table, outline_pixels, verify_prior};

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
/// [`refine_plane`](crate::refine_plane)). It is accepted when the refined plane keeps at
/// least `min_table_points` inliers and at least
/// [`PRIOR_MIN_SUPPORT`](crate::PRIOR_MIN_SUPPORT) of the prior's, turns by at most
/// [`PRIOR_MAX_TURN_DEG`](crate::PRIOR_MAX_TURN_DEG), moves by at most
/// [`PRIOR_MAX_SHIFT`](crate::PRIOR_MAX_SHIFT) along its normal, and meets the axis
/// constraint if there is one; otherwise the full search runs as in [`segment`].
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
            let c = if params.merge_across_holes {
                crate::holes::merge_across_holes(cloud, c)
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
