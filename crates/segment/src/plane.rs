//! Seeded RANSAC plane fitting with an optional axis constraint and a least-squares refit.
//!
//! As PCL's `SACSegmentation` with `SACMODEL_PLANE` (or `SACMODEL_PERPENDICULAR_PLANE` when an
//! axis is given) and `setOptimizeCoefficients(true)`, with two differences that matter on
//! depth images: hypotheses are scored on a seeded random sample of at most
//! [`RansacParams::score_sample`] points (a 640×480 frame does not need 300 000 distance
//! tests per hypothesis to rank them), and the result is the same for the same seed on every
//! machine and thread count.

use gpsort_cloud::Point;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::geom::{Moments, Plane, dot, normalize};

/// Constrain the plane's normal to lie within `max_angle_deg` of `axis` (either sign): PCL's
/// `PERPENDICULAR_PLANE` model, "a plane perpendicular to the axis". Use it to reject walls:
/// give the up direction in the sensor frame.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct AxisConstraint {
    /// The direction the normal should follow (need not be unit length).
    pub axis: Point,
    /// Largest allowed angle between normal and axis, in degrees.
    pub max_angle_deg: f32,
}

impl AxisConstraint {
    pub(crate) fn accepts(&self, normal: Point) -> bool {
        match normalize(self.axis) {
            Some(a) => dot(a, normal).abs() >= self.max_angle_deg.to_radians().cos(),
            None => true,
        }
    }
}

/// RANSAC settings.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct RansacParams {
    /// Inlier distance from the plane, metres (PCL's `setDistanceThreshold`).
    pub distance: f32,
    /// Hypotheses tried at most (PCL's `setMaxIterations`).
    pub max_iterations: usize,
    /// Stop early once a hypothesis this good has been found with this probability (PCL's
    /// `setProbability`; the classic `log(1 - p) / log(1 - w³)` bound).
    pub probability: f64,
    /// Seed of the sampler.
    pub seed: u64,
    /// Optional constraint on the normal.
    pub axis: Option<AxisConstraint>,
    /// Hypotheses are scored on at most this many points drawn with the seed; 0 scores on all.
    pub score_sample: usize,
    /// Refit the plane to its inliers by least squares, coarse to fine: on the inliers among
    /// the scoring sample, then on all inliers of that refit.
    pub refit: bool,
}

impl Default for RansacParams {
    fn default() -> Self {
        RansacParams {
            distance: 0.01,
            max_iterations: 1000,
            probability: 0.99,
            seed: 0,
            axis: None,
            score_sample: 20_000,
            refit: true,
        }
    }
}

/// A fitted plane with its inliers.
#[derive(Clone, Debug, PartialEq)]
pub struct PlaneFit {
    /// The plane, normal towards the origin (the sensor).
    pub plane: Plane,
    /// Indices (into the slice given to [`fit_plane`]) of the points within
    /// [`RansacParams::distance`] of the final plane, ascending.
    pub inliers: Vec<u32>,
    /// Hypotheses tried.
    pub iterations: usize,
}

/// Fit a plane to `points` by RANSAC. `None` when fewer than three points, when every sample
/// is degenerate, or when no hypothesis satisfies the axis constraint.
pub fn fit_plane(points: &[Point], params: &RansacParams) -> Option<PlaneFit> {
    if points.len() < 3 || params.max_iterations == 0 {
        return None;
    }
    let mut rng = ChaCha8Rng::seed_from_u64(params.seed);
    let sample: Vec<Point> = if params.score_sample > 0 && points.len() > params.score_sample {
        (0..params.score_sample)
            .map(|_| points[rng.random_range(0..points.len())])
            .collect()
    } else {
        points.to_vec()
    };
    let threshold = params.distance;
    let mut best: Option<(Plane, usize)> = None;
    let mut needed = params.max_iterations;
    let mut iterations = 0;
    // Degenerate or rejected samples also count against a budget, so a cloud of collinear
    // points or a wall-only scene with an axis constraint terminates.
    let mut attempts = 0;
    let max_attempts = params.max_iterations.saturating_mul(10);
    while iterations < needed && attempts < max_attempts {
        attempts += 1;
        let n = sample.len();
        let (i, j, k) = (
            rng.random_range(0..n),
            rng.random_range(0..n),
            rng.random_range(0..n),
        );
        if i == j || j == k || i == k {
            continue;
        }
        let Some(plane) = Plane::through(sample[i], sample[j], sample[k]) else {
            continue;
        };
        if let Some(axis) = &params.axis
            && !axis.accepts(plane.normal)
        {
            continue;
        }
        iterations += 1;
        let score = sample
            .iter()
            .filter(|p| plane.height(**p).abs() <= threshold)
            .count();
        if best.is_none_or(|(_, s)| score > s) {
            best = Some((plane, score));
            let w = score as f64 / n as f64;
            needed = needed.min(adaptive_iterations(w, params.probability));
        }
    }
    let (mut plane, _) = best?;
    plane = plane.facing([0.0; 3]);
    if params.refit {
        // Coarse to fine: a first least-squares refit on the sample's inliers (20 000 points
        // pin a plane down to a fraction of a millimetre), then one on all inliers of that.
        for (pts, last) in [(&sample[..], false), (points, true)] {
            let inliers = select(pts, &plane, threshold);
            let Some(refit) = refit_plane(pts, &inliers) else {
                break;
            };
            plane = refit.facing([0.0; 3]);
            if last {
                break;
            }
        }
        // A hypothesis that met the constraint only by cutting a thin slice out of a wall
        // turns into the wall when refitted: that is no plane of the kind asked for.
        if let Some(axis) = &params.axis
            && !axis.accepts(plane.normal)
        {
            return None;
        }
    }
    let inliers = select(points, &plane, threshold);
    Some(PlaneFit {
        plane,
        inliers,
        iterations,
    })
}

/// Refine a known plane (say, the table of the previous frame) on `points`: its inliers, a
/// least-squares refit and the refit's inliers — the last step of [`fit_plane`], without the
/// search. `None` when the prior has fewer than three inliers or the refit is degenerate.
pub fn refine_plane(points: &[Point], prior: &Plane, distance: f32) -> Option<PlaneFit> {
    let prior = prior.facing([0.0; 3]);
    let inliers = select(points, &prior, distance);
    if inliers.len() < 3 {
        return None;
    }
    let plane = refit_plane(points, &inliers)?.facing([0.0; 3]);
    let inliers = select(points, &plane, distance);
    Some(PlaneFit {
        plane,
        inliers,
        iterations: 0,
    })
}

/// Iterations needed to draw one all-inlier triple with probability `p` when a fraction `w` of
/// the points are inliers.
fn adaptive_iterations(w: f64, p: f64) -> usize {
    let good = w.powi(3);
    if good >= 1.0 - 1e-12 {
        return 1;
    }
    if good <= 1e-12 {
        return usize::MAX;
    }
    let k = (1.0 - p).max(1e-12).ln() / (1.0 - good).ln();
    k.ceil().max(1.0) as usize
}

/// Indices of the points within `threshold` of `plane`, ascending.
pub fn select(points: &[Point], plane: &Plane, threshold: f32) -> Vec<u32> {
    points
        .iter()
        .enumerate()
        .filter(|(_, p)| plane.height(**p).abs() <= threshold)
        .map(|(i, _)| i as u32)
        .collect()
}

/// The least-squares plane through the given points (indices into `points`).
pub fn refit_plane(points: &[Point], indices: &[u32]) -> Option<Plane> {
    let first = points[*indices.first()? as usize];
    let mut m = Moments::new(first);
    for &i in indices {
        m.add(points[i as usize]);
    }
    m.plane().map(|(p, _)| p)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand_distr::{Distribution, Normal};

    /// A noisy horizontal table (y = 0.5 below a camera at the origin looking along +z) with
    /// `outliers` uniform points above it.
    fn noisy_table(seed: u64, n: usize, outliers: usize) -> Vec<Point> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let noise = Normal::new(0.0f32, 0.002).unwrap();
        let mut pts: Vec<Point> = (0..n)
            .map(|_| {
                [
                    rng.random_range(-0.5..0.5),
                    0.5 + noise.sample(&mut rng),
                    rng.random_range(0.6..1.4),
                ]
            })
            .collect();
        pts.extend((0..outliers).map(|_| {
            [
                rng.random_range(-0.5..0.5),
                rng.random_range(0.0..0.45),
                rng.random_range(0.6..1.4),
            ]
        }));
        pts
    }

    #[test]
    fn finds_the_plane_through_outliers_and_points_its_normal_at_the_sensor() {
        let pts = noisy_table(1, 5000, 5000);
        let fit = fit_plane(&pts, &RansacParams::default()).unwrap();
        assert!(fit.plane.normal[1] < -0.999, "{:?}", fit.plane);
        assert!((fit.plane.d - 0.5).abs() < 1e-3, "{:?}", fit.plane);
        // About all table points, few outliers (those within 1 cm of the plane).
        assert!(fit.inliers.len() >= 4990 && fit.inliers.len() < 5200);
    }

    #[test]
    fn same_seed_same_answer_other_seed_same_plane() {
        let pts = noisy_table(2, 3000, 3000);
        let p = RansacParams::default();
        let a = fit_plane(&pts, &p).unwrap();
        let b = fit_plane(&pts, &p).unwrap();
        assert_eq!(a, b);
        let c = fit_plane(&pts, &RansacParams { seed: 99, ..p }).unwrap();
        assert!(dot(a.plane.normal, c.plane.normal) > 0.9999);
    }

    #[test]
    fn axis_constraint_rejects_a_larger_wall() {
        // A wall z = 1.5 with more points than the table y = 0.5.
        let mut pts = noisy_table(3, 2000, 0);
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        pts.extend((0..6000).map(|_| {
            [
                rng.random_range(-0.5..0.5),
                rng.random_range(-0.5..0.5),
                1.5,
            ]
        }));
        let free = fit_plane(&pts, &RansacParams::default()).unwrap();
        assert!(
            free.plane.normal[2].abs() > 0.99,
            "the wall wins unconstrained"
        );
        let up = AxisConstraint {
            axis: [0.0, -1.0, 0.0],
            max_angle_deg: 15.0,
        };
        let fit = fit_plane(
            &pts,
            &RansacParams {
                axis: Some(up),
                ..RansacParams::default()
            },
        )
        .unwrap();
        assert!(fit.plane.normal[1] < -0.999, "{:?}", fit.plane);
        // Only a wall: the constraint leaves nothing.
        let wall: Vec<Point> = pts[2000..].to_vec();
        let none = fit_plane(
            &wall,
            &RansacParams {
                axis: Some(up),
                ..RansacParams::default()
            },
        );
        assert!(none.is_none());
    }

    #[test]
    fn degenerate_input_terminates_without_a_plane() {
        let line: Vec<Point> = (0..100).map(|i| [i as f32, 0.0, 1.0]).collect();
        assert!(fit_plane(&line, &RansacParams::default()).is_none());
        assert!(fit_plane(&line[..2], &RansacParams::default()).is_none());
    }

    #[test]
    fn adaptive_bound_matches_the_formula() {
        // w = 0.5: log(0.01) / log(1 - 0.125) = 34.5 → 35.
        assert_eq!(adaptive_iterations(0.5, 0.99), 35);
        assert_eq!(adaptive_iterations(1.0, 0.99), 1);
    }
}
