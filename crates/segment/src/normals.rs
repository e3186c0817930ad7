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
pub fn organized_normals(cloud: &Cloud, mask: &[bool], params: &NormalParams) -> Normals {
    let (w, h) = (cloud.width(), cloud.height());
    let n = cloud.len();
    let mut out = Normals {
        normal: vec![[0.0; 3]; n],
        curvature: Some(vec![0.0; n]),
        valid: vec![false; n],
    };
    // Rows in parallel: every pixel's normal depends on the input only, so the result is the
    // same on any number of threads.
    let rows: Vec<Vec<(usize, Point, f32)>> = (0..h)
        .into_par_iter()
        .map(|row| {
            (0..w)
                .filter_map(|col| {
                    let i = row * w + col;
                    if !mask[i] {
                        return None;
                    }
                    pixel_normal(cloud, i, params).map(|(n, c)| (i, n, c))
                })
                .collect()
        })
        .collect();
    let curvature = out.curvature.as_mut().expect("allocated above");
    for (i, n, c) in rows.into_iter().flatten() {
        out.normal[i] = n;
        out.valid[i] = true;
        curvature[i] = c;
    }
    out
}

/// The normal (towards the sensor) and surface variation at pixel `i` of an organized cloud,
/// from the valid pixels of its window that are not across a depth jump.
pub fn pixel_normal(cloud: &Cloud, i: usize, params: &NormalParams) -> Option<(Point, f32)> {
    let (w, h) = (cloud.width() as isize, cloud.height() as isize);
    let xyz = cloud.xyz_raw();
    let valid = cloud.validity();
    if !valid[i] {
        return None;
    }
    let (row, col) = ((i as isize) / w, (i as isize) % w);
    let p = xyz[i];
    let mut m = Moments::new(p);
    let per_step = params.depth_jump * p[2].abs();
    let r = params.radius_px as isize;
    for rr in (row - r).max(0)..=(row + r).min(h - 1) {
        let steps_r = (rr - row).unsigned_abs();
        for cc in (col - r).max(0)..=(col + r).min(w - 1) {
            let j = (rr * w + cc) as usize;
            if !valid[j] {
                continue;
            }
            let steps = steps_r.max((cc - col).unsigned_abs()) as f32;
            if (xyz[j][2] - p[2]).abs() <= per_step * steps {
                m.add(xyz[j]);
            }
        }
    }
    if m.count() < params.min_points {
        return None;
    }
    let (plane, curv) = m.plane()?;
    Some((towards_sensor(plane.normal, p), curv))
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
