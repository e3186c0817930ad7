//! Finding the table: the best plane (and, when that is an object's top, the table around it),
//! a previous frame's table verified and refined instead of searched for, the table's connected
//! extent on the sensor grid, and its hull.

use gpsort_cloud::{Cloud, Point};

use crate::geom::{Plane, dot};
use crate::hull::{Hull, TableFrame};
use crate::plane::{AxisConstraint, PlaneFit, RansacParams, fit_plane, refine_plane};
use crate::segmentation::{Error, Params, Table};

/// Largest angle between a prior table plane and its refit on the new frame, degrees.
pub const PRIOR_MAX_TURN_DEG: f32 = 3.0;
/// Largest shift of a prior table plane along its normal on the new frame, metres.
pub const PRIOR_MAX_SHIFT: f32 = 0.02;
/// Least fraction of the prior table's inliers the refined plane must keep.
pub const PRIOR_MIN_SUPPORT: f64 = 0.5;

/// The prior table plane refined on `pts`, if it still describes the table (see
/// [`segment_with_table`]).
pub(crate) fn verify_prior(pts: &[Point], table: &Table, params: &Params) -> Option<PlaneFit> {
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

/// Fit the table: the best plane, then (if enabled) a parallel plane below it that surrounds
/// it, which means the best plane was an object's top.
pub(crate) fn find_table(pts: &[Point], params: &Params) -> Result<(PlaneFit, usize), Error> {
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
pub(crate) fn connected_table(
    cloud: &Cloud,
    index: &[u32],
    inliers: &[u32],
    params: &Params,
) -> Vec<u32> {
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
pub(crate) fn outline_pixels(w: usize, index: &[u32], inliers: &[u32]) -> Vec<u32> {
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

pub(crate) fn mean(pts: &[Point], idx: &[u32]) -> Point {
    let mut m = crate::geom::Moments::new(pts[idx[0] as usize]);
    for &i in idx {
        m.add(pts[i as usize]);
    }
    m.mean()
}

pub(crate) fn hull_of(pts: &[Point], idx: &[u32], plane: &Plane) -> (Hull, TableFrame) {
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
