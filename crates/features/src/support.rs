//! Where an already segmented object stands: an estimate of the support direction ("up") of a
//! view of one object with no table in it, and the support plane under its points.
//!
//! Object datasets and other pipelines hand over views of single objects without the table
//! they stood on, while the shape descriptor ([`crate::shape`]) measures heights above a
//! table. This module recovers one from the object's own points.
//!
//! The estimate ([`estimate_up`]) uses what is true of a table-top object seen by a camera
//! above the table: its visible surfaces are mostly *sides* (normals perpendicular to up:
//! cylinders, box faces) and *tops* (normals along up), and the camera is on the upper side.
//! The candidates are the three principal directions of the normals' scatter matrix
//! `Σ n nᵀ` (a cylinder's axis is its smallest, a box's three faces give all three); each is
//! scored by the fraction of normals within [`ALIGN_DEG`] of being a side or a top of it, the
//! best scoring candidate wins, and its sign is chosen so that the sensor is above it. When
//! the normals cannot be estimated, the direction towards the sensor is the fallback.
//! `docs/io.md` gives the method's measured error on real object views.

use gpsort_cloud::{Cloud, Point};

use crate::normals::{NormalParams, estimate_normals};
use crate::shape::Plane;

/// A normal within this many degrees of perpendicular to a candidate up is a side of it, one
/// within this many degrees of parallel a top.
pub const ALIGN_DEG: f32 = 20.0;
/// Neighbours of each point's normal.
const NORMAL_K: usize = 12;
/// The support plane passes through this quantile of the points' heights along up: the
/// lowest points, robust to a few stray ones below the object.
const BOTTOM_QUANTILE: f64 = 0.01;

/// How the up direction was found.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum UpSource {
    /// Given by the caller.
    Given,
    /// The principal normal direction most consistent with sides and tops.
    Normals,
    /// The direction from the object towards the sensor (too few normals).
    Sensor,
}

/// A support estimate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Support {
    /// Unit up direction.
    pub up: Point,
    /// The plane the object stands on (normal `up`, through its lowest points).
    pub plane: Plane,
    /// How `up` was found.
    pub source: UpSource,
    /// Fraction of normals that are a side or a top of `up` (0 when not from normals).
    pub consistency: f32,
}

fn dot(a: Point, b: Point) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn unit(a: Point) -> Option<Point> {
    let n = dot(a, a).sqrt();
    (n.is_finite() && n > 1e-9).then(|| a.map(|v| v / n))
}

/// Mean of the valid points.
fn centroid(cloud: &Cloud) -> Option<Point> {
    let mut s = [0.0f64; 3];
    let mut n = 0usize;
    for (_, p) in cloud.valid_points() {
        for k in 0..3 {
            s[k] += f64::from(p[k]);
        }
        n += 1;
    }
    (n > 0).then(|| s.map(|v| (v / n as f64) as f32))
}

/// The plane with upward normal `up` through the [`BOTTOM_QUANTILE`] of the valid points'
/// heights; `None` for a cloud without valid points or a zero `up`.
pub fn support_plane(cloud: &Cloud, up: Point) -> Option<Plane> {
    let up = unit(up)?;
    let mut h: Vec<f32> = cloud.valid_points().map(|(_, p)| dot(up, p)).collect();
    if h.is_empty() {
        return None;
    }
    h.sort_unstable_by(f32::total_cmp);
    let i = ((h.len() - 1) as f64 * BOTTOM_QUANTILE).round() as usize;
    Some(Plane::new(up, -h[i]))
}

/// Eigenvectors of a symmetric 3×3 matrix (columns), by faer.
fn eigenvectors(m: [[f64; 3]; 3]) -> Option<[Point; 3]> {
    let mat = faer::Mat::<f64>::from_fn(3, 3, |i, j| m[i][j]);
    let eig = mat.self_adjoint_eigen(faer::Side::Lower).ok()?;
    let u = eig.U();
    Some(std::array::from_fn(|c| {
        [u[(0, c)] as f32, u[(1, c)] as f32, u[(2, c)] as f32]
    }))
}

/// Fraction of `normals` that are a side (within [`ALIGN_DEG`] of perpendicular) or a top
/// (within [`ALIGN_DEG`] of parallel) of `up`.
fn consistency(normals: &[Point], up: Point) -> f32 {
    let (s, c) = (ALIGN_DEG.to_radians().sin(), ALIGN_DEG.to_radians().cos());
    let ok = normals
        .iter()
        .filter(|n| {
            let a = dot(**n, up).abs();
            a <= s || a >= c
        })
        .count();
    ok as f32 / normals.len().max(1) as f32
}

/// Estimate the support of one object view (see the module documentation). `sensor` is where
/// the camera was, in the cloud's frame (the cloud's viewpoint origin when `None`). `None`
/// only for a cloud without valid points.
pub fn estimate_up(cloud: &Cloud, sensor: Option<Point>) -> Option<Support> {
    let c = centroid(cloud)?;
    let sensor = sensor.unwrap_or(cloud.viewpoint().origin);
    let towards = unit([sensor[0] - c[0], sensor[1] - c[1], sensor[2] - c[2]]);
    let normals: Vec<Point> = estimate_normals(cloud, &NormalParams::knn(NORMAL_K))
        .map(|n| {
            n.normal
                .iter()
                .zip(&n.valid)
                .filter(|(_, v)| **v)
                .map(|(n, _)| *n)
                .collect()
        })
        .unwrap_or_default();
    let best = (normals.len() >= 10)
        .then(|| {
            let mut m = [[0.0f64; 3]; 3];
            for n in &normals {
                for i in 0..3 {
                    for j in 0..3 {
                        m[i][j] += f64::from(n[i]) * f64::from(n[j]);
                    }
                }
            }
            eigenvectors(m)
        })
        .flatten()
        .and_then(|axes| {
            axes.into_iter()
                .filter_map(unit)
                .map(|a| (consistency(&normals, a), a))
                .max_by(|x, y| x.0.total_cmp(&y.0))
        });
    let (up, source, score) = match (best, towards) {
        (Some((score, axis)), t) => {
            // The camera looks at the object from above: up points to its side.
            let side = t.map_or(1.0, |t| dot(axis, t));
            let up = if side < 0.0 { axis.map(|v| -v) } else { axis };
            (up, UpSource::Normals, score)
        }
        (None, Some(t)) => (t, UpSource::Sensor, 0.0),
        (None, None) => ([0.0, 0.0, 1.0], UpSource::Sensor, 0.0),
    };
    Some(Support {
        up,
        plane: support_plane(cloud, up)?,
        source,
        consistency: score,
    })
}

/// The support of a view whose up direction is known (normalised; `None` for a zero vector
/// or a cloud without valid points).
pub fn given_up(cloud: &Cloud, up: Point) -> Option<Support> {
    let up = unit(up)?;
    Some(Support {
        up,
        plane: support_plane(cloud, up)?,
        source: UpSource::Given,
        consistency: 0.0,
    })
}

/// Angle between two directions, degrees.
pub fn angle_deg(a: Point, b: Point) -> f32 {
    match (unit(a), unit(b)) {
        (Some(a), Some(b)) => dot(a, b).clamp(-1.0, 1.0).acos().to_degrees(),
        _ => f32::NAN,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The visible half of an upright cylinder (axis `up` = +y in a camera frame looking along
    /// +z with y down... here y up for simplicity) seen from a sensor above and in front.
    fn half_cylinder(tilt: f32) -> Cloud {
        let mut pts = Vec::new();
        for i in 0..60 {
            for j in 0..40 {
                let a = std::f32::consts::PI * (i as f32 / 59.0) + std::f32::consts::PI;
                let h = 0.15 * j as f32 / 39.0;
                // A cylinder of radius 4 cm standing on y = 0 at z = 1 (sides facing −z).
                pts.push([0.04 * a.cos(), h, 1.0 + 0.04 * a.sin()]);
            }
        }
        // Tilt the whole object about x.
        let (s, c) = tilt.sin_cos();
        Cloud::from_points(
            pts.into_iter()
                .map(|p| [p[0], c * p[1] - s * p[2], s * p[1] + c * p[2]])
                .collect(),
        )
    }

    #[test]
    fn a_cylinders_axis_is_up() {
        let cloud = half_cylinder(0.0);
        // Sensor at the origin, above the object's centre (y of the centroid is 0.075).
        let s = estimate_up(&cloud, Some([0.0, 0.5, 0.0])).unwrap();
        assert_eq!(s.source, UpSource::Normals);
        assert!(angle_deg(s.up, [0.0, 1.0, 0.0]) < 3.0, "{:?}", s.up);
        // The support plane passes through the lowest points.
        assert!(s.plane.d.abs() < 0.01, "{:?}", s.plane);
        // The sensor below flips the sign.
        let below = estimate_up(&cloud, Some([0.0, -0.5, 0.0])).unwrap();
        assert!(angle_deg(below.up, [0.0, -1.0, 0.0]) < 3.0);
    }

    #[test]
    fn given_up_is_normalised_and_empty_is_none() {
        let cloud = half_cylinder(0.3);
        let s = given_up(&cloud, [0.0, 2.0, 0.0]).unwrap();
        assert_eq!(s.up, [0.0, 1.0, 0.0]);
        assert!(given_up(&cloud, [0.0; 3]).is_none());
        assert!(estimate_up(&Cloud::from_points(vec![]), None).is_none());
    }
}
