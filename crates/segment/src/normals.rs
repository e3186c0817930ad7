//! Simple PCA surface normals for segmentation: on the image grid for organized clouds (a
//! square window around each pixel, neighbours across a depth jump left out), or from the k
//! nearest neighbours on a kd-tree otherwise.
//!
//! These are the normals the convexity test needs, nothing more; descriptor-grade normals
//! belong to the features crate.

use gpsort_cloud::{Cloud, KdTree, Neighbour, Normals, Point};
use rayon::prelude::*;
use serde::Serialize;

use crate::geom::{Moments, dot};

/// Normal estimation settings.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct NormalParams {
    /// Half-width of the square pixel window on organized clouds (3 → 7×7).
    pub radius_px: usize,
    /// A neighbour `k` pixels away joins the window only if its depth differs by at most
    /// `depth_jump · z · k` (z in metres): a relative, per-pixel bound that keeps the
    /// background out of a foreground window.
    pub depth_jump: f32,
    /// Fewest points a window (or neighbourhood) needs for a normal.
    pub min_points: usize,
    /// Neighbours used on unorganized clouds.
    pub knn: usize,
}

impl Default for NormalParams {
    fn default() -> Self {
        NormalParams {
            radius_px: 3,
            depth_jump: 0.01,
            min_points: 6,
            knn: 16,
        }
    }
}

/// Orient `n` towards the sensor at the origin.
fn towards_sensor(n: Point, p: Point) -> Point {
    if dot(n, p) > 0.0 { n.map(|v| -v) } else { n }
}

/// Normals of the points of an organized `cloud` where `mask` is set (other entries invalid).
/// Bands of rows run in parallel on the current rayon pool.
pub fn organized_normals(cloud: &Cloud, mask: &[bool], params: &NormalParams) -> Normals {
    organized_normals_with(cloud, mask, params, true)
}

/// As [`organized_normals`]; `parallel = false` keeps all work on the calling thread (for
/// callers that parallelise across frames). The image is cut into fixed bands of rows, so the
/// result is the same either way and on any number of threads.
///
/// Most windows hold no depth jump: every valid pixel of the window is within `depth_jump ·
/// z` of the centre, so none is left out and the window's moments are plain box sums. Those
/// come from running sums — per column over the window's rows, slid down the band, then
/// across the row — for about 40 additions a pixel instead of 49 × 9 multiply-adds; only
/// windows that straddle a depth jump (silhouettes, a few percent of the pixels) are summed
/// pixel by pixel as in [`pixel_normal`].
pub(crate) fn organized_normals_with(
    cloud: &Cloud,
    mask: &[bool],
    params: &NormalParams,
    parallel: bool,
) -> Normals {
    let (w, h, n) = (cloud.width(), cloud.height(), cloud.len());
    let mut normal = vec![[0.0f32; 3]; n];
    let mut curvature = vec![0.0f32; n];
    let mut valid = vec![false; n];
    if let Some(area) = MaskedArea::of(cloud, mask) {
        let run =
            |b: usize, (normal, curvature, valid): (&mut [Point], &mut [f32], &mut [bool])| {
                let rows =
                    (b * BAND).max(area.rows.0)..((b + 1) * BAND).min(h).min(area.rows.1 + 1);
                if !rows.is_empty() {
                    let out = Out {
                        offset: b * BAND * w,
                        normal,
                        curvature,
                        valid,
                    };
                    band_normals(cloud, mask, params, &area, rows, out);
                }
            };
        let chunk = BAND * w;
        if parallel {
            normal
                .par_chunks_mut(chunk)
                .zip(curvature.par_chunks_mut(chunk))
                .zip(valid.par_chunks_mut(chunk))
                .enumerate()
                .for_each(|(b, ((x, y), z))| run(b, (x, y, z)));
        } else {
            for (b, ((x, y), z)) in normal
                .chunks_mut(chunk)
                .zip(curvature.chunks_mut(chunk))
                .zip(valid.chunks_mut(chunk))
                .enumerate()
            {
                run(b, (x, y, z));
            }
        }
    }
    Normals {
        normal,
        curvature: Some(curvature),
        valid,
    }
}

/// Rows per band of [`organized_normals_with`]: a band's running sums start from scratch.
const BAND: usize = 48;

/// The bounding box of the masked pixels and a point to sum moments around.
struct MaskedArea {
    rows: (usize, usize),
    cols: (usize, usize),
    origin: [f64; 3],
}

impl MaskedArea {
    fn of(cloud: &Cloud, mask: &[bool]) -> Option<MaskedArea> {
        let w = cloud.width();
        let (mut rows, mut cols) = ((usize::MAX, 0), (usize::MAX, 0));
        let mut origin = None;
        for (r, m) in mask.chunks(w).enumerate() {
            let Some(a) = m.iter().position(|&x| x) else {
                continue;
            };
            let b = m.iter().rposition(|&x| x).unwrap_or(a);
            rows = (rows.0.min(r), r);
            cols = (cols.0.min(a), cols.1.max(b));
            if origin.is_none() {
                origin = cloud.point(r * w + a);
            }
        }
        let origin = origin.or_else(|| cloud.valid_points().next().map(|(_, p)| p))?;
        Some(MaskedArea {
            rows,
            cols,
            origin: origin.map(f64::from),
        })
    }
}

/// A band's share of the output arrays; `offset` is the cloud index of its first entry.
struct Out<'a> {
    offset: usize,
    normal: &'a mut [Point],
    curvature: &'a mut [f32],
    valid: &'a mut [bool],
}

/// Count, first and second moments of one pixel around `origin` (zero for an invalid one).
fn moments_of(p: Point, ok: bool, origin: &[f64; 3]) -> [f64; 10] {
    if !ok {
        return [0.0; 10];
    }
    let (x, y, z) = (
        p[0] as f64 - origin[0],
        p[1] as f64 - origin[1],
        p[2] as f64 - origin[2],
    );
    [1.0, x, y, z, x * x, x * y, x * z, y * y, y * z, z * z]
}

fn add_to(acc: &mut [f64; 10], m: &[f64; 10], sign: f64) {
    for k in 0..10 {
        acc[k] += sign * m[k];
    }
}

fn band_normals(
    cloud: &Cloud,
    mask: &[bool],
    params: &NormalParams,
    area: &MaskedArea,
    rows: std::ops::Range<usize>,
    out: Out<'_>,
) {
    let (w, h) = (cloud.width(), cloud.height());
    let (xyz, ok) = (cloud.xyz_raw(), cloud.validity());
    let r = params.radius_px;
    let (x0, x1) = (area.cols.0.saturating_sub(r), (area.cols.1 + r).min(w - 1));
    let width = x1 - x0 + 1;
    let origin = &area.origin;
    // Column sums over the window rows of the current row.
    let mut col = vec![[0.0f64; 10]; width];
    let add_row = |col: &mut [[f64; 10]], rr: usize, sign: f64| {
        for c in x0..=x1 {
            let j = rr * w + c;
            if ok[j] {
                add_to(&mut col[c - x0], &moments_of(xyz[j], true, origin), sign);
            }
        }
    };
    for rr in rows.start.saturating_sub(r)..=(rows.start + r).min(h - 1) {
        add_row(&mut col, rr, 1.0);
    }
    let mut zmin = vec![f32::INFINITY; width];
    let mut zmax = vec![f32::NEG_INFINITY; width];
    for row in rows.clone() {
        if row > rows.start {
            if row + r < h {
                add_row(&mut col, row + r, 1.0);
            }
            if row > r {
                add_row(&mut col, row - r - 1, -1.0);
            }
        }
        let line = &mask[row * w..(row + 1) * w];
        let Some(first) = line.iter().position(|&m| m) else {
            continue;
        };
        let last = line.iter().rposition(|&m| m).unwrap_or(first);
        let (r0, r1) = (row.saturating_sub(r), (row + r).min(h - 1));
        // Depth range of the valid pixels of each window column.
        for c in x0..=x1 {
            let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
            for rr in r0..=r1 {
                let j = rr * w + c;
                if ok[j] {
                    lo = lo.min(xyz[j][2]);
                    hi = hi.max(xyz[j][2]);
                }
            }
            zmin[c - x0] = lo;
            zmax[c - x0] = hi;
        }
        // Box sums slid across the row.
        let window = |c: usize| (c.saturating_sub(r), (c + r).min(w - 1));
        let mut sum = [0.0f64; 10];
        let (a, b) = window(first);
        for c in a..=b {
            add_to(&mut sum, &col[c - x0], 1.0);
        }
        for c in first..=last {
            if c > first {
                if c + r < w {
                    add_to(&mut sum, &col[c + r - x0], 1.0);
                }
                if c > r {
                    add_to(&mut sum, &col[c - r - 1 - x0], -1.0);
                }
            }
            let i = row * w + c;
            if !(line[c] && ok[i]) {
                continue;
            }
            let z = xyz[i][2];
            let jump = params.depth_jump * z.abs();
            let (a, b) = window(c);
            let (lo, hi) = (a..=b).fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), k| {
                (lo.min(zmin[k - x0]), hi.max(zmax[k - x0]))
            });
            let result = if z - lo <= jump && hi - z <= jump {
                box_normal(&sum, xyz[i], params)
            } else {
                pixel_normal(cloud, i, params)
            };
            if let Some((nv, cv)) = result {
                let k = i - out.offset;
                out.normal[k] = nv;
                out.curvature[k] = cv;
                out.valid[k] = true;
            }
        }
    }
}

/// The normal from a window's box sums (moments around the band's origin).
fn box_normal(sum: &[f64; 10], p: Point, params: &NormalParams) -> Option<(Point, f32)> {
    let n = sum[0];
    if n.round() < params.min_points.max(3) as f64 {
        return None;
    }
    let m = [sum[1] / n, sum[2] / n, sum[3] / n];
    let cov = [
        sum[4] / n - m[0] * m[0],
        sum[5] / n - m[0] * m[1],
        sum[6] / n - m[0] * m[2],
        sum[7] / n - m[1] * m[1],
        sum[8] / n - m[1] * m[2],
        sum[9] / n - m[2] * m[2],
    ];
    let (normal, curv) = crate::geom::smallest_eigenvector(cov)?;
    Some((towards_sensor(normal, p), curv))
}

/// The normal (towards the sensor) and surface variation at pixel `i` of an organized cloud,
/// from the valid pixels of its window that are not across a depth jump.
///
/// The window's moments are summed in `f32` around the centre point (offsets of a few
/// centimetres, where `f32` keeps ~1e-9 m² of the 1e-5 m² spread) and only the 3×3
/// eigenproblem runs in `f64`: this loop runs 49 times for each of ~40 000 pixels a frame.
pub fn pixel_normal(cloud: &Cloud, i: usize, params: &NormalParams) -> Option<(Point, f32)> {
    let (w, h) = (cloud.width(), cloud.height());
    let xyz = cloud.xyz_raw();
    let valid = cloud.validity();
    if !valid[i] {
        return None;
    }
    let (row, col) = (i / w, i % w);
    let p = xyz[i];
    let per_step = params.depth_jump * p[2].abs();
    let r = params.radius_px;
    let (c0, c1) = (col.saturating_sub(r), (col + r).min(w - 1));
    let mut s = [0.0f32; 9];
    let mut count = 0u32;
    for rr in row.saturating_sub(r)..=(row + r).min(h - 1) {
        let steps_r = rr.abs_diff(row);
        let base = rr * w;
        let pts = &xyz[base + c0..=base + c1];
        let ok = &valid[base + c0..=base + c1];
        for (k, (q, &v)) in pts.iter().zip(ok).enumerate() {
            let steps = steps_r.max((c0 + k).abs_diff(col)) as f32;
            let dz = q[2] - p[2];
            if !(v && dz.abs() <= per_step * steps) {
                continue;
            }
            let (dx, dy) = (q[0] - p[0], q[1] - p[1]);
            count += 1;
            s[0] += dx;
            s[1] += dy;
            s[2] += dz;
            s[3] += dx * dx;
            s[4] += dx * dy;
            s[5] += dx * dz;
            s[6] += dy * dy;
            s[7] += dy * dz;
            s[8] += dz * dz;
        }
    }
    if (count as usize) < params.min_points.max(3) {
        return None;
    }
    let n = count as f64;
    let m = [s[0] as f64 / n, s[1] as f64 / n, s[2] as f64 / n];
    let cov = [
        s[3] as f64 / n - m[0] * m[0],
        s[4] as f64 / n - m[0] * m[1],
        s[5] as f64 / n - m[0] * m[2],
        s[6] as f64 / n - m[1] * m[1],
        s[7] as f64 / n - m[1] * m[2],
        s[8] as f64 / n - m[2] * m[2],
    ];
    let (normal, curv) = crate::geom::smallest_eigenvector(cov)?;
    Some((towards_sensor(normal, p), curv))
}

/// Normals of `points` from their `params.knn` nearest neighbours in `tree` (built on
/// `points`).
pub fn knn_normals(points: &[Point], tree: &KdTree, params: &NormalParams) -> Normals {
    let n = points.len();
    let mut out = Normals {
        normal: vec![[0.0; 3]; n],
        curvature: Some(vec![0.0; n]),
        valid: vec![false; n],
    };
    let mut nb: Vec<Neighbour> = Vec::new();
    for (i, &p) in points.iter().enumerate() {
        tree.knn(&p, params.knn, &mut nb);
        if nb.len() < params.min_points {
            continue;
        }
        let mut m = Moments::new(p);
        for q in &nb {
            m.add(points[q.index as usize]);
        }
        if let Some((plane, curv)) = m.plane() {
            out.normal[i] = towards_sensor(plane.normal, p);
            out.valid[i] = true;
            if let Some(c) = out.curvature.as_mut() {
                c[i] = curv;
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 40×30 organized view of the plane z = 1 + 0.5 x with a box-like step at the right.
    fn tilted_grid() -> Cloud {
        let (w, h) = (40, 30);
        let mut pts = Vec::new();
        for r in 0..h {
            for c in 0..w {
                let x = (c as f32 - 20.0) * 0.002;
                let y = (r as f32 - 15.0) * 0.002;
                let z = if c < 30 { 1.0 + 0.5 * x } else { 0.8 };
                pts.push([x, y, z]);
            }
        }
        pts[5 * w + 5] = [f32::NAN; 3];
        Cloud::organized(w, h, pts)
    }

    #[test]
    fn grid_normals_follow_the_surface_and_skip_depth_jumps() {
        let c = tilted_grid();
        let mask = vec![true; c.len()];
        let n = organized_normals(&c, &mask, &NormalParams::default());
        let expect = crate::geom::normalize([0.5, 0.0, -1.0]).unwrap();
        // Next to the jump (column 29) the window must not mix in the step at z = 0.8.
        for &(r, col) in &[(15usize, 10usize), (15, 29), (6, 6)] {
            let i = r * 40 + col;
            assert!(n.valid[i]);
            assert!(dot(n.normal[i], expect) > 0.9999, "{:?}", n.normal[i]);
        }
        let i = 15 * 40 + 35;
        assert!(n.normal[i][2] < -0.9999, "flat step faces the sensor");
        assert!(!n.valid[5 * 40 + 5], "invalid points have no normal");
    }

    #[test]
    fn knn_normals_agree_with_grid_normals_on_a_plane() {
        let c = tilted_grid();
        let s = c.valid_subset();
        let pts: Vec<Point> = s.cloud.valid_points().map(|(_, p)| p).collect();
        let tree = KdTree::build(&pts);
        let n = knn_normals(&pts, &tree, &NormalParams::default());
        let expect = crate::geom::normalize([0.5, 0.0, -1.0]).unwrap();
        let j = s.index.iter().position(|&i| i == 15 * 40 + 10).unwrap();
        assert!(dot(n.normal[j], expect) > 0.9999);
    }
}
