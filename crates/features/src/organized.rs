//! Fast normals for organized clouds: the cross product of the horizontal and vertical
//! central differences on the sensor grid, a few pixels apart, with no neighbour search.
//!
//! This trades accuracy for speed (one cross product per pixel instead of a PCA over a
//! radius). Differences reaching across a depth jump are refused, and a point with no usable
//! difference in either direction has no normal. The measured difference from the PCA normals
//! is in `docs/features.md`.

use gpsort_cloud::{Cloud, Normals, Point};
use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::normals::flip_towards;

/// Parameters of [`organized_normals`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OrganizedParams {
    /// Pixel distance of the differences (larger is smoother).
    pub step: usize,
    /// A neighbour whose depth differs from the point's by more than this fraction of the
    /// point's depth is across an edge and not used.
    pub max_depth_change: f32,
    /// Point the normals are flipped towards; `None` uses the cloud's sensor origin.
    pub viewpoint: Option<Point>,
}

impl Default for OrganizedParams {
    fn default() -> Self {
        OrganizedParams {
            step: 3,
            max_depth_change: 0.02,
            viewpoint: None,
        }
    }
}

/// Normals of an organized cloud from its grid neighbours. Errors if the cloud is not
/// organized or `step` is 0.
pub fn organized_normals(cloud: &Cloud, params: &OrganizedParams) -> Result<Normals> {
    if !cloud.is_organized() {
        return Err(Error::BadParameter {
            name: "cloud",
            why: "organized normals need an organized (height > 1) cloud".into(),
        });
    }
    if params.step == 0 {
        return Err(Error::BadParameter {
            name: "step",
            why: "must be at least 1".into(),
        });
    }
    let (w, h, s) = (cloud.width(), cloud.height(), params.step);
    let vp = params.viewpoint.unwrap_or(cloud.viewpoint().origin);
    let usable = |p: &Point, c: usize, r: usize| -> Option<Point> {
        let q = cloud.at(c, r)?;
        ((q[2] - p[2]).abs() <= params.max_depth_change * p[2].abs()).then_some(q)
    };
    // Difference along one axis: central if both sides are usable, one-sided otherwise.
    let diff = |p: &Point, a: Option<Point>, b: Option<Point>| -> Option<Point> {
        let (hi, lo) = match (a, b) {
            (Some(a), Some(b)) => (a, b),
            (Some(a), None) => (a, *p),
            (None, Some(b)) => (*p, b),
            (None, None) => return None,
        };
        Some([hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]])
    };
    let normal: Vec<Option<Point>> = (0..w * h)
        .into_par_iter()
        .with_min_len(1024)
        .map(|i| {
            let (c, r) = (i % w, i / w);
            let p = cloud.point(i)?;
            let right = (c + s < w).then(|| usable(&p, c + s, r)).flatten();
            let left = (c >= s).then(|| usable(&p, c - s, r)).flatten();
            let down = (r + s < h).then(|| usable(&p, c, r + s)).flatten();
            let up = (r >= s).then(|| usable(&p, c, r - s)).flatten();
            let dx = diff(&p, right, left)?;
            let dy = diff(&p, down, up)?;
            let n = [
                dx[1] * dy[2] - dx[2] * dy[1],
                dx[2] * dy[0] - dx[0] * dy[2],
                dx[0] * dy[1] - dx[1] * dy[0],
            ];
            let l = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            (l > 0.0 && l.is_finite()).then(|| flip_towards(&p, n.map(|v| v / l), &vp))
        })
        .collect();
    Ok(Normals {
        valid: normal.iter().map(Option::is_some).collect(),
        normal: normal.into_iter().map(|n| n.unwrap_or([0.0; 3])).collect(),
        curvature: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slanted_grid_gives_the_plane_normal_and_refuses_edges() {
        let (w, h) = (20, 15);
        let mut pts = Vec::new();
        for r in 0..h {
            for c in 0..w {
                let (x, y) = (c as f32 * 0.003 - 0.03, r as f32 * 0.003 - 0.02);
                // A plane z = 1 + 0.3 x, and a far background on the right.
                let z = if c < 15 { 1.0 + 0.3 * x } else { 2.0 };
                pts.push([x, y, z]);
            }
        }
        pts[0] = [f32::NAN; 3];
        let cloud = Cloud::organized(w, h, pts);
        let n = organized_normals(&cloud, &OrganizedParams::default()).unwrap();
        let l = (1.0f32 + 0.09).sqrt();
        let want = [0.3 / l, 0.0, -1.0 / l];
        assert!(!n.valid[0]);
        for r in 0..h {
            for c in 1..13 {
                let v = n.normal[r * w + c];
                let d = v[0] * want[0] + v[1] * want[1] + v[2] * want[2];
                assert!(d > 0.9999, "({c},{r}) {v:?}");
            }
        }
        assert!(
            organized_normals(&Cloud::from_points(vec![[0.0; 3]]), &Default::default()).is_err()
        );
    }
}
