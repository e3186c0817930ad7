//! Surface normals by PCA of each point's neighbourhood, as PCL's `NormalEstimation`:
//! covariance of the neighbours (f32, shifted by a neighbourhood point for precision), the
//! eigenvector of the smallest eigenvalue by PCL's closed-form solver, flipped towards the
//! viewpoint, curvature `λ0 / (λ0 + λ1 + λ2)`.
//!
//! A point with fewer than three neighbours (itself included), or whose neighbours are all
//! equal or collinear, gets no normal: it is marked invalid in [`Normals::valid`], its normal
//! is `[0, 0, 0]` and its curvature 0. Nothing here produces NaN.

use gpsort_cloud::{Cloud, KdTree, Neighbour, Normals, Point};
use rayon::prelude::*;

use crate::eigen::{Mat3, smallest_eigen};
use crate::error::{Error, Result};
use crate::grid::Grid;

/// Which points form a neighbourhood.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Neighbourhood {
    /// Every point closer than this radius in metres (squared distance `< (f32)(r·r)`, as
    /// PCL's kd-tree radius search).
    Radius(f64),
    /// The `k` nearest points, the point itself included (as PCL's `setKSearch`).
    Knn(usize),
}

/// Parameters of [`estimate_normals`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NormalParams {
    /// The neighbourhood used for the PCA.
    pub neighbourhood: Neighbourhood,
    /// Point the normals are flipped towards; `None` uses the cloud's sensor origin (PCL's
    /// default).
    pub viewpoint: Option<Point>,
}

impl NormalParams {
    /// PCA over a radius, flipped towards the cloud's sensor origin.
    pub fn radius(radius: f64) -> Self {
        NormalParams {
            neighbourhood: Neighbourhood::Radius(radius),
            viewpoint: None,
        }
    }

    /// PCA over the `k` nearest points, flipped towards the cloud's sensor origin.
    pub fn knn(k: usize) -> Self {
        NormalParams {
            neighbourhood: Neighbourhood::Knn(k),
            viewpoint: None,
        }
    }

    pub(crate) fn check(&self) -> Result<()> {
        match self.neighbourhood {
            Neighbourhood::Radius(r) if !(r > 0.0 && r.is_finite()) => Err(Error::BadRadius(r)),
            Neighbourhood::Knn(k) if k < 3 => Err(Error::BadK(k)),
            _ => Ok(()),
        }
    }
}

/// One point's normal, if it has one: `(normal, curvature)`.
type PointNormal = Option<(Point, f32)>;

/// PCL's `computeMeanAndCovarianceMatrix` followed by `solvePlaneParameters`, for the points
/// `nb` (at least three), shifted by `k0`. Returns the unflipped normal and the curvature.
fn pca_normal(k0: &Point, nb: impl Iterator<Item = Point>) -> PointNormal {
    let mut accu = [0.0f32; 9];
    let mut count = 0usize;
    for p in nb {
        let (x, y, z) = (p[0] - k0[0], p[1] - k0[1], p[2] - k0[2]);
        accu[0] += x * x;
        accu[1] += x * y;
        accu[2] += x * z;
        accu[3] += y * y;
        accu[4] += y * z;
        accu[5] += z * z;
        accu[6] += x;
        accu[7] += y;
        accu[8] += z;
        count += 1;
    }
    if count < 3 {
        return None;
    }
    let c = count as f32;
    let a = accu.map(|v| v / c);
    let (xx, xy, xz) = (a[0] - a[6] * a[6], a[1] - a[6] * a[7], a[2] - a[6] * a[8]);
    let (yy, yz, zz) = (a[3] - a[7] * a[7], a[4] - a[7] * a[8], a[5] - a[8] * a[8]);
    let cov: Mat3 = [[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]];
    let (value, n) = smallest_eigen(&cov);
    if !n.iter().all(|v| v.is_finite()) {
        return None;
    }
    let sum = xx + yy + zz;
    let curvature = if sum != 0.0 { (value / sum).abs() } else { 0.0 };
    Some((n, curvature))
}

/// PCL's `flipNormalTowardsViewpoint` (scalar form).
pub(crate) fn flip_towards(p: &Point, n: Point, vp: &Point) -> Point {
    let v = [vp[0] - p[0], vp[1] - p[1], vp[2] - p[2]];
    if v[0] * n[0] + v[1] * n[1] + v[2] * n[2] < 0.0 {
        [-n[0], -n[1], -n[2]]
    } else {
        n
    }
}

/// Normals of every valid point of `cloud` (invalid points get invalid normals).
///
/// Neighbours are searched among the valid points only. Work is spread over the current rayon
/// thread pool.
pub fn estimate_normals(cloud: &Cloud, params: &NormalParams) -> Result<Normals> {
    params.check()?;
    let (index, points): (Vec<usize>, Vec<Point>) = cloud.valid_points().unzip();
    let vp = params.viewpoint.unwrap_or(cloud.viewpoint().origin);
    let found = normals_of_points(&points, params.neighbourhood, &vp);
    let n = cloud.len();
    let mut out = Normals {
        normal: vec![[0.0; 3]; n],
        curvature: Some(vec![0.0; n]),
        valid: vec![false; n],
    };
    let curv = out.curvature.as_mut().expect("just set");
    for (&i, f) in index.iter().zip(found) {
        if let Some((nrm, c)) = f {
            out.normal[i] = nrm;
            curv[i] = c;
            out.valid[i] = true;
        }
    }
    Ok(out)
}

/// Normals of a dense slice of finite points, flipped towards `vp`, in input order.
pub(crate) fn normals_of_points(
    points: &[Point],
    neighbourhood: Neighbourhood,
    vp: &Point,
) -> Vec<PointNormal> {
    let finish = |p: &Point, f: PointNormal| f.map(|(n, c)| (flip_towards(p, n, vp), c));
    match neighbourhood {
        Neighbourhood::Radius(r) => {
            let grid = Grid::build(points, r);
            let mut sorted: Vec<PointNormal> = vec![None; points.len()];
            sorted
                .par_iter_mut()
                .enumerate()
                .with_min_len(256)
                .for_each_init(
                    || (Vec::new(), Vec::new()),
                    |(idx, d2), (s, slot)| {
                        let q = grid.pts[s];
                        grid.search(&q, idx, d2);
                        let nb = idx.iter().map(|&j| grid.pts[j as usize]);
                        *slot = finish(&q, pca_normal(&q, nb));
                    },
                );
            let mut out = vec![None; points.len()];
            for (s, f) in sorted.into_iter().enumerate() {
                out[grid.order[s] as usize] = f;
            }
            out
        }
        Neighbourhood::Knn(k) => {
            let tree = KdTree::build(points);
            let mut out: Vec<PointNormal> = vec![None; points.len()];
            out.par_iter_mut()
                .enumerate()
                .with_min_len(256)
                .for_each_init(Vec::<Neighbour>::new, |nb, (i, slot)| {
                    let q = points[i];
                    tree.knn(&q, k, nb);
                    let it = nb.iter().map(|m| points[m.index as usize]);
                    *slot = finish(&q, pca_normal(&q, it));
                });
            out
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plane(n: usize, tilt: f32) -> Vec<Point> {
        let mut v = Vec::new();
        for i in 0..n {
            for j in 0..n {
                let (x, y) = (i as f32 * 0.002, j as f32 * 0.002);
                v.push([x, y, 1.0 + tilt * x]);
            }
        }
        v
    }

    #[test]
    fn tilted_plane_normals_face_the_viewpoint() {
        let cloud = Cloud::from_points(plane(30, 0.5));
        for params in [NormalParams::radius(0.005), NormalParams::knn(9)] {
            let n = estimate_normals(&cloud, &params).unwrap();
            let want = {
                let l = (1.0f32 + 0.25).sqrt();
                [0.5 / l, 0.0, -1.0 / l]
            };
            for (i, v) in n.normal.iter().enumerate() {
                assert!(n.valid[i]);
                let dot = v[0] * want[0] + v[1] * want[1] + v[2] * want[2];
                assert!(dot > 0.9999, "{v:?}");
            }
            let c = n.curvature.unwrap();
            assert!(c.iter().all(|&c| (0.0..1e-4).contains(&c)));
        }
    }

    #[test]
    fn too_few_neighbours_and_lines_are_invalid_not_nan() {
        let mut pts = plane(5, 0.0);
        pts.push([5.0, 5.0, 5.0]); // isolated
        pts.push([f32::NAN, 0.0, 1.0]); // invalid input point
        for k in 0..5 {
            pts.push([9.0 + k as f32 * 0.001, 9.0, 9.0]); // collinear
        }
        let cloud = Cloud::from_points(pts);
        let n = estimate_normals(&cloud, &NormalParams::radius(0.003)).unwrap();
        assert!(n.valid[..25].iter().all(|&v| v));
        assert!(!n.valid[25] && !n.valid[26]);
        assert!(n.valid[27..].iter().all(|&v| !v));
        assert!(n.normal.iter().flatten().all(|v| v.is_finite()));
        assert!(n.curvature.unwrap().iter().all(|v| v.is_finite()));
    }

    #[test]
    fn rejects_bad_parameters() {
        let cloud = Cloud::from_points(plane(3, 0.0));
        assert!(matches!(
            estimate_normals(&cloud, &NormalParams::radius(0.0)),
            Err(Error::BadRadius(_))
        ));
        assert!(matches!(
            estimate_normals(&cloud, &NormalParams::radius(f64::NAN)),
            Err(Error::BadRadius(_))
        ));
        assert!(matches!(
            estimate_normals(&cloud, &NormalParams::knn(2)),
            Err(Error::BadK(2))
        ));
        let empty = Cloud::from_points(vec![]);
        let n = estimate_normals(&empty, &NormalParams::radius(0.01)).unwrap();
        assert!(n.valid.is_empty());
    }
}
