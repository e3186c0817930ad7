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
//!
//! Round objects (bottles with shoulders, bowls, cans) are surfaces of revolution, and their
//! sloped walls pull the scatter matrix's directions off the axis. Every normal line of a
//! surface of revolution meets its axis, so the axis is also found as the line that the normal
//! lines meet best ([`revolution_axis`], a linear least-squares problem in the line's Plücker
//! coordinates). It replaces the winning candidate when more normals are consistent with a
//! surface of revolution about it (within [`ALIGN_DEG`] of the plane through the axis and the
//! point) than are sides or tops of the candidate: a box's faces are not (its side normals
//! turn up to 45° away from such planes towards the edges), a bowl's sloped walls are neither
//! sides nor tops.
//!
//! A box is the one shape the scores cannot decide: each of its three face directions makes
//! the other faces sides and tops, so all three candidates score alike and the winner is any
//! face. What decides it is where the camera's image points: a camera on a robot's head or a
//! tripod is mounted upright, so the table's up points to the top of its image, while a side
//! face the camera sees points towards the camera and down the image. When the caller knows
//! the image's up direction ([`estimate_up_in_camera`], for a cloud in an upright camera's
//! frame), candidates scoring within [`TIE`] of the best are decided by it.
//! `docs/io.md` gives the method's measured error on real object views.

use gpsort_cloud::{Cloud, Point};

use faer::linalg::solvers::Solve;

use crate::normals::{NormalParams, estimate_normals};
use crate::shape::Plane;

/// A normal within this many degrees of perpendicular to a candidate up is a side of it, one
/// within this many degrees of parallel a top.
pub const ALIGN_DEG: f32 = 20.0;
/// Candidates whose side-and-top scores are this close to the best are a tie (a box's faces),
/// decided by the image's up direction when it is known; chosen on simulated views
/// (`cargo run --release -p gpsort-compose --example support_sim`).
pub const TIE: f32 = 0.5;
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
    /// Fraction of normals consistent with `up`: sides or tops of it, or, when `up` is a round
    /// object's axis, normals of a surface of revolution about it (0 when not from normals).
    pub consistency: f32,
}

fn dot(a: Point, b: Point) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn unit(a: Point) -> Option<Point> {
    let n = dot(a, a).sqrt();
    (n.is_finite() && n > 1e-9).then(|| a.map(|v| v / n))
}

/// Mean of `points`, in f64; `None` for none.
fn mean(points: impl Iterator<Item = Point>) -> Option<[f64; 3]> {
    let mut s = [0.0f64; 3];
    let mut n = 0usize;
    for p in points {
        for k in 0..3 {
            s[k] += f64::from(p[k]);
        }
        n += 1;
    }
    (n > 0).then(|| s.map(|v| v / n as f64))
}

/// The plane with upward normal `up` through the `BOTTOM_QUANTILE` of the valid points'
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

/// An axis of revolution, in the frame of the points it was fitted to.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Revolution {
    /// Unit direction (its sign is arbitrary).
    pub axis: Point,
    /// The point of the axis nearest the points' centroid.
    pub point: Point,
    /// How well the axis is determined: the least-squares cost of the best axis over that of
    /// the best axis perpendicular to it (0: only this axis fits; near 1: others fit as well,
    /// as any axis through a sphere's centre does for a spherical bowl).
    pub ambiguity: f64,
}

/// The axis of the surface of revolution whose normal lines `points` + t·`normals` meet best:
/// the unit `a` (with moment `m`) minimising Σ ((pᵢ × nᵢ)·a + nᵢ·m)², points taken about their
/// centroid. For each `a` the best `m` is linear in it, which leaves the smallest eigenvector
/// of a 3×3 Schur complement. `None` for fewer than 10 normals or a degenerate system.
pub fn revolution_axis(points: &[Point], normals: &[Point]) -> Option<Revolution> {
    if points.len() < 10 || points.len() != normals.len() {
        return None;
    }
    let n = points.len() as f64;
    let c = mean(points.iter().copied())?;
    // v = [p × n, n]: the residual of point i is v · [a, m].
    let mut m = [[0.0f64; 6]; 6];
    for (p, nn) in points.iter().zip(normals) {
        let q = [0, 1, 2].map(|k| f64::from(p[k]) - c[k]);
        let nv = nn.map(f64::from);
        let v = [
            q[1] * nv[2] - q[2] * nv[1],
            q[2] * nv[0] - q[0] * nv[2],
            q[0] * nv[1] - q[1] * nv[0],
            nv[0],
            nv[1],
            nv[2],
        ];
        for i in 0..6 {
            for j in 0..6 {
                m[i][j] += v[i] * v[j];
            }
        }
    }
    // m = −M_bb⁻¹ M_ba a; M_bb (the normals' scatter) is singular for a pure cylinder (no
    // normal along the axis): a small ridge keeps the moment finite there.
    let ridge = 1e-9 * n;
    let bb = faer::Mat::<f64>::from_fn(3, 3, |i, j| {
        m[3 + i][3 + j] + if i == j { ridge } else { 0.0 }
    });
    let ba = faer::Mat::<f64>::from_fn(3, 3, |i, j| m[3 + i][j]);
    let aa = faer::Mat::<f64>::from_fn(3, 3, |i, j| m[i][j]);
    let moment_of = bb.as_ref().full_piv_lu().solve(ba.as_ref());
    let schur = &aa - ba.transpose() * &moment_of;
    let sym = faer::Mat::<f64>::from_fn(3, 3, |i, j| 0.5 * (schur[(i, j)] + schur[(j, i)]));
    let eig = sym.self_adjoint_eigen(faer::Side::Lower).ok()?;
    // Eigenvalues come in ascending order: the first column is the best axis.
    let u = eig.U();
    let a = [u[(0, 0)], u[(1, 0)], u[(2, 0)]];
    let mo: [f64; 3] =
        std::array::from_fn(|i| -(0..3).map(|j| moment_of[(i, j)] * a[j]).sum::<f64>());
    // The axis point nearest the centroid: a × m for a unit a.
    let p0 = [
        a[1] * mo[2] - a[2] * mo[1],
        a[2] * mo[0] - a[0] * mo[2],
        a[0] * mo[1] - a[1] * mo[0],
    ];
    let axis = unit(a.map(|v| v as f32))?;
    let point = [0, 1, 2].map(|k| (c[k] + p0[k]) as f32);
    let (best, next) = (eig.S()[0].max(0.0), eig.S()[1]);
    let ambiguity = if next > 0.0 { best / next } else { 1.0 };
    point.iter().all(|v| v.is_finite()).then_some(Revolution {
        axis,
        point,
        ambiguity,
    })
}

/// Fraction of `normals` (at `points`) within [`ALIGN_DEG`] of the plane through the axis and
/// their point — what a surface of revolution about `rev` has everywhere. A normal along the
/// axis (a top) is such a normal too.
fn revolution_consistency(points: &[Point], normals: &[Point], rev: &Revolution) -> f32 {
    let s = ALIGN_DEG.to_radians().sin();
    let a = rev.axis;
    let ok = points
        .iter()
        .zip(normals)
        .filter(|(p, n)| {
            let q = [0, 1, 2].map(|k| p[k] - rev.point[k]);
            let along = dot(q, a);
            let radial = [0, 1, 2].map(|k| q[k] - along * a[k]);
            // The normal of the plane through the axis and the point: the azimuthal direction.
            let azimuth = [
                a[1] * radial[2] - a[2] * radial[1],
                a[2] * radial[0] - a[0] * radial[2],
                a[0] * radial[1] - a[1] * radial[0],
            ];
            match unit(azimuth) {
                Some(t) => dot(**n, t).abs() <= s,
                // A point on the axis: any normal fits.
                None => true,
            }
        })
        .count();
    ok as f32 / normals.len().max(1) as f32
}

/// A round object's axis is used only when it is this well determined
/// ([`Revolution::ambiguity`] at most this), chosen on simulated views
/// (`cargo run --release -p gpsort-compose --example support_sim`).
pub const MAX_AMBIGUITY: f64 = 0.5;

/// Estimate the support of one object view (see the module documentation). `sensor` is where
/// the camera was, in the cloud's frame (the cloud's viewpoint origin when `None`). `None`
/// only for a cloud without valid points.
pub fn estimate_up(cloud: &Cloud, sensor: Option<Point>) -> Option<Support> {
    estimate_up_with(cloud, sensor, None, MAX_AMBIGUITY, TIE)
}

/// [`estimate_up`] for a cloud in the frame of an upright camera (gpsort's camera frame: the
/// sensor at the origin looking along +z, image rows along +y, so the image's up is −y): ties
/// between candidates (a box's faces) go to the one pointing most to the top of the image.
pub fn estimate_up_in_camera(cloud: &Cloud) -> Option<Support> {
    estimate_up_with(
        cloud,
        Some([0.0; 3]),
        Some([0.0, -1.0, 0.0]),
        MAX_AMBIGUITY,
        TIE,
    )
}

/// [`estimate_up`] with every choice given: `image_up`, the direction of the top of the
/// camera's image in the cloud's frame, decides between candidates scoring within `tie` of the
/// best (`None`: the best score wins alone); a round object's axis is used only when its
/// ambiguity is at most `max_ambiguity` (0: never; 1: whenever it fits more normals).
pub fn estimate_up_with(
    cloud: &Cloud,
    sensor: Option<Point>,
    image_up: Option<Point>,
    max_ambiguity: f64,
    tie: f32,
) -> Option<Support> {
    let c = mean(cloud.valid_points().map(|(_, p)| p))?.map(|v| v as f32);
    let sensor = sensor.unwrap_or(cloud.viewpoint().origin);
    let towards = unit([sensor[0] - c[0], sensor[1] - c[1], sensor[2] - c[2]]);
    // Each point with a normal, and the normal.
    let (points, normals): (Vec<Point>, Vec<Point>) =
        estimate_normals(cloud, &NormalParams::knn(NORMAL_K))
            .map(|n| {
                (0..cloud.len())
                    .filter(|&i| n.valid[i])
                    .filter_map(|i| Some((cloud.point(i)?, n.normal[i])))
                    .unzip()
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
            let scored: Vec<(f32, Point)> = axes
                .into_iter()
                .filter_map(unit)
                .map(|a| (consistency(&normals, a), a))
                .collect();
            let best = scored.iter().map(|c| c.0).fold(f32::NEG_INFINITY, f32::max);
            match image_up {
                // Among the tied, the one whose sensor side points most up the image.
                Some(iu) => scored
                    .into_iter()
                    .filter(|c| c.0 >= best - tie)
                    .max_by(|x, y| {
                        let lift = |a: Point| {
                            let side = towards.map_or(1.0, |t| dot(a, t).signum());
                            side * dot(a, iu)
                        };
                        lift(x.1).total_cmp(&lift(y.1))
                    }),
                None => scored.into_iter().max_by(|x, y| x.0.total_cmp(&y.0)),
            }
        })
        .map(|(score, axis)| {
            // A round object's own axis, if more of its normals fit a surface of revolution
            // about it than fit sides and tops of the candidate.
            let round = revolution_axis(&points, &normals)
                .filter(|r| r.ambiguity <= max_ambiguity && max_ambiguity > 0.0)
                .map(|r| (revolution_consistency(&points, &normals, &r), r.axis));
            match round {
                Some((fit, a)) if fit > score => (fit, a),
                _ => (score, axis),
            }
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

    /// The front half of a bowl-like frustum (radius 3 cm at the bottom, 8 cm at the rim,
    /// 6 cm high: walls sloped 40°) and its inside, standing on y = 0 at z = 1, tilted about x by
    /// `tilt`: points and their exact normals. Its axis is the tilted +y.
    fn bowl(tilt: f32) -> (Vec<Point>, Vec<Point>) {
        let (s, c) = tilt.sin_cos();
        let turn = |p: Point| [p[0], c * p[1] - s * p[2], s * p[1] + c * p[2]];
        let (mut pts, mut nrm) = (Vec::new(), Vec::new());
        let slope = (0.08 - 0.03) / 0.06;
        for i in 0..80 {
            let a = std::f32::consts::PI * (1.0 + i as f32 / 79.0);
            for j in 0..30 {
                let h = 0.06 * j as f32 / 29.0;
                let r = 0.03 + slope * h;
                // Outside wall facing the camera, and the far inside wall seen over the rim.
                for (side, a) in [(1.0f32, a), (-1.0, a + std::f32::consts::PI)] {
                    let p = [r * a.cos(), h, 1.0 + r * a.sin()];
                    let n = unit([side * a.cos(), -side * slope, side * a.sin()]).unwrap();
                    pts.push(turn(p));
                    nrm.push(turn(n));
                }
            }
        }
        (pts, nrm)
    }

    #[test]
    fn the_axis_of_a_surface_of_revolution_is_where_its_normal_lines_meet() {
        for tilt in [0.0f32, 0.4, -0.9] {
            let (p, n) = bowl(tilt);
            let axis = revolution_axis(&p, &n).unwrap().axis;
            let truth = [0.0, tilt.cos(), tilt.sin()];
            let err = angle_deg(axis, truth).min(angle_deg(axis.map(|v| -v), truth));
            assert!(err < 0.5, "tilt {tilt}: axis {axis:?}, {err}° off");
        }
        // Too few normals, or mismatched lists: no answer.
        let (p, n) = bowl(0.0);
        assert!(revolution_axis(&p[..5], &n[..5]).is_none());
        assert!(revolution_axis(&p, &n[1..]).is_none());
    }

    #[test]
    fn a_bowl_s_up_is_its_axis_and_a_box_keeps_its_faces() {
        let (p, _) = bowl(0.0);
        let s = estimate_up(&Cloud::from_points(p), Some([0.0, 0.6, 0.0])).unwrap();
        assert!(angle_deg(s.up, [0.0, 1.0, 0.0]) < 5.0, "{:?}", s.up);
        // A juice box 10 × 4 × 12 cm standing on y = 0, its front, right side and top in view
        // (points every 2.5 mm): up is +y.
        let mut b = Vec::new();
        let steps =
            |len: f32| (0..=(len / 0.0025).round() as usize).map(move |i| i as f32 * 0.0025);
        for u in steps(0.10) {
            for v in steps(0.12) {
                b.push([-0.05 + u, v, 0.95]);
            }
            for w in steps(0.04) {
                b.push([-0.05 + u, 0.12, 0.95 + w]);
            }
        }
        for w in steps(0.04) {
            for v in steps(0.12) {
                b.push([0.05, v, 0.95 + w]);
            }
        }
        // (The best fitting axis of revolution of these faces is nearly the optical axis; the
        // faces' own directions win, a few degrees off from normals blurred at the edges.)
        let s = estimate_up(&Cloud::from_points(b), Some([0.2, 0.6, 0.0])).unwrap();
        assert!(angle_deg(s.up, [0.0, 1.0, 0.0]) < 8.0, "{:?}", s.up);
        assert!(s.consistency > 0.9, "{s:?}");
    }

    /// The faces a camera sees of a box `dims` (x, y, z extents, m) standing on the table z = 0
    /// of a z-up world at the origin, points every 2.5 mm, in the frame of an upright camera
    /// `distance` away at `elevation` above the table and `azimuth` round it, looking at the
    /// box's centre; and the table's up in that frame.
    fn box_in_camera(dims: Point, distance: f32, elevation: f32, azimuth: f32) -> (Cloud, Point) {
        let centre = [0.0, 0.0, dims[2] / 2.0];
        let (se, ce) = elevation.sin_cos();
        let (sa, ca) = azimuth.sin_cos();
        let cam = [
            distance * ce * ca,
            distance * ce * sa,
            centre[2] + distance * se,
        ];
        let forward = unit([centre[0] - cam[0], centre[1] - cam[1], centre[2] - cam[2]]).unwrap();
        let cross = |a: Point, b: Point| {
            [
                a[1] * b[2] - a[2] * b[1],
                a[2] * b[0] - a[0] * b[2],
                a[0] * b[1] - a[1] * b[0],
            ]
        };
        let right = unit(cross(forward, [0.0, 0.0, 1.0])).unwrap();
        let down = cross(forward, right);
        let to_camera = |p: Point| {
            let d = [p[0] - cam[0], p[1] - cam[1], p[2] - cam[2]];
            [dot(right, d), dot(down, d), dot(forward, d)]
        };
        let h = dims.map(|v| v / 2.0);
        let mut pts = Vec::new();
        // Five faces (the bottom stands on the table): axis k at side ±1.
        for (k, side) in [(0, 1.0f32), (0, -1.0), (1, 1.0), (1, -1.0), (2, 1.0)] {
            let mut n = [0.0; 3];
            n[k] = side;
            let (u, v) = ((k + 1) % 3, (k + 2) % 3);
            let steps =
                |len: f32| (0..=(len / 0.0025).round() as usize).map(move |i| i as f32 * 0.0025);
            for a in steps(dims[u]) {
                for b in steps(dims[v]) {
                    let mut p = [0.0; 3];
                    p[k] = side * h[k];
                    p[u] = -h[u] + a;
                    p[v] = -h[v] + b;
                    p[2] += h[2];
                    let seen = [cam[0] - p[0], cam[1] - p[1], cam[2] - p[2]];
                    if dot(n, seen) > 0.0 {
                        pts.push(to_camera(p));
                    }
                }
            }
        }
        let up = [right[2], down[2], forward[2]];
        (Cloud::from_points(pts), up)
    }

    #[test]
    fn an_upright_camera_decides_which_face_of_a_box_is_up() {
        // A juice box standing, lying on its side and lying flat, seen from 30-60 degrees above
        // and from several sides: the faces tie, the image's up decides.
        let (mut worst, mut faces_tied) = (0.0f32, 0);
        for dims in [[0.06, 0.04, 0.12], [0.12, 0.06, 0.04], [0.04, 0.12, 0.06]] {
            for elevation in [30.0f32, 45.0, 60.0] {
                for azimuth in [10.0f32, 55.0, 130.0, 200.0, 290.0] {
                    let (cloud, truth) =
                        box_in_camera(dims, 0.8, elevation.to_radians(), azimuth.to_radians());
                    let s = estimate_up_in_camera(&cloud).unwrap();
                    worst = worst.max(angle_deg(s.up, truth));
                    let plain = estimate_up(&cloud, Some([0.0; 3])).unwrap();
                    faces_tied += (angle_deg(plain.up, truth) > 45.0) as usize;
                }
            }
        }
        // (The faces' normals blur at the edges: a few degrees off, as in the test above.)
        assert!(worst < 10.0, "worst error {worst} degrees");
        // Without the image's up the scores alone pick a side face for some of these views.
        assert!(faces_tied > 0);
    }
}
