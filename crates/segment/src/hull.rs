//! The table frame (two axes in the plane and its normal) and the 2-D convex hull of the table
//! points in it, as PCL's `ProjectInliers` + `ConvexHull` (dimension 2).

use gpsort_cloud::Point;
use serde::Serialize;

use crate::geom::{Plane, cross, dot, normalize, sub};

/// An orthonormal frame on a plane: `u`, `v` span it, `n` is the plane's normal (towards the
/// sensor), `origin` lies on it. `u` is the sensor's x axis projected onto the plane, so
/// "left to right in the image" stays left to right in table coordinates.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct TableFrame {
    /// A point on the plane.
    pub origin: Point,
    /// First in-plane axis.
    pub u: Point,
    /// Second in-plane axis, `n × u`.
    pub v: Point,
    /// The plane normal.
    pub n: Point,
}

impl TableFrame {
    /// A frame on `plane` with its origin at the projection of `near`.
    pub fn new(plane: &Plane, near: Point) -> Self {
        let n = plane.normal;
        let x = [1.0, 0.0, 0.0];
        // Project the sensor's x axis, or y if x is (nearly) the normal.
        let u = normalize(sub(x, n.map(|c| c * dot(x, n))))
            .or_else(|| {
                let y = [0.0, 1.0, 0.0];
                normalize(sub(y, n.map(|c| c * dot(y, n))))
            })
            .expect("a unit normal is not parallel to both x and y");
        let v = cross(n, u);
        let h = plane.height(near);
        let origin = sub(near, n.map(|c| c * h));
        TableFrame { origin, u, v, n }
    }

    /// Coordinates `[u, v, height]` of `p`.
    pub fn to_local(&self, p: Point) -> [f32; 3] {
        let q = sub(p, self.origin);
        [dot(q, self.u), dot(q, self.v), dot(q, self.n)]
    }

    /// The 3-D point with local coordinates `[u, v, h]`.
    pub fn to_world(&self, l: [f32; 3]) -> Point {
        let mut p = self.origin;
        for k in 0..3 {
            p[k] += l[0] * self.u[k] + l[1] * self.v[k] + l[2] * self.n[k];
        }
        p
    }
}

/// A convex polygon in the plane's `(u, v)` coordinates, counter-clockwise, no repeated
/// vertex and no collinear runs.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Hull {
    /// Vertices, counter-clockwise.
    pub vertices: Vec<[f32; 2]>,
}

fn turn(o: [f32; 2], a: [f32; 2], b: [f32; 2]) -> f64 {
    let (ax, ay) = (a[0] as f64 - o[0] as f64, a[1] as f64 - o[1] as f64);
    let (bx, by) = (b[0] as f64 - o[0] as f64, b[1] as f64 - o[1] as f64);
    ax * by - ay * bx
}

impl Hull {
    /// The convex hull of `points` (Andrew's monotone chain). Points strictly inside the
    /// octagon of the eight extreme points are dropped first (Akl–Toussaint): on a table of
    /// 150 000 points that leaves a few hundred to sort.
    pub fn of(points: &[[f32; 2]]) -> Hull {
        monotone_chain(akl_toussaint(points))
    }

    /// Whether `p` lies inside or on the polygon. A hull of fewer than three vertices
    /// contains nothing.
    pub fn contains(&self, p: [f32; 2]) -> bool {
        let v = &self.vertices;
        if v.len() < 3 {
            return false;
        }
        // Counter-clockwise: inside means left of (or on) every edge.
        (0..v.len()).all(|i| turn(v[i], v[(i + 1) % v.len()], p) >= 0.0)
    }

    /// Whether `p` lies inside the polygon at least `margin` from every edge (a negative
    /// margin grows the polygon).
    pub fn contains_inset(&self, p: [f32; 2], margin: f32) -> bool {
        self.inset(margin).contains(p)
    }

    /// The test of [`Hull::contains_inset`] with the edges prepared once, for many points.
    pub(crate) fn inset(&self, margin: f32) -> InsetTest {
        let v = &self.vertices;
        let edges = if v.len() < 3 {
            Vec::new()
        } else {
            (0..v.len())
                .map(|i| {
                    let (a, b) = (v[i], v[(i + 1) % v.len()]);
                    let (ex, ey) = (b[0] as f64 - a[0] as f64, b[1] as f64 - a[1] as f64);
                    let len = ex.hypot(ey);
                    [a[0] as f64, a[1] as f64, ex, ey, margin as f64 * len]
                })
                .collect()
        };
        InsetTest { edges }
    }

    /// Enclosed area (shoelace formula).
    pub fn area(&self) -> f64 {
        let v = &self.vertices;
        if v.len() < 3 {
            return 0.0;
        }
        let mut a = 0.0;
        for i in 0..v.len() {
            let (p, q) = (v[i], v[(i + 1) % v.len()]);
            a += p[0] as f64 * q[1] as f64 - q[0] as f64 * p[1] as f64;
        }
        a / 2.0
    }
}

/// A prepared [`Hull::contains_inset`]: per edge its start, direction and the margin times
/// its length, so a point costs one cross product per edge (the same arithmetic as
/// [`turn`], hence the same answers).
pub(crate) struct InsetTest {
    edges: Vec<[f64; 5]>,
}

impl InsetTest {
    pub(crate) fn contains(&self, p: [f32; 2]) -> bool {
        !self.edges.is_empty()
            && self.edges.iter().all(|&[ax, ay, ex, ey, m]| {
                let (bx, by) = (p[0] as f64 - ax, p[1] as f64 - ay);
                ex * by - ey * bx >= m
            })
    }
}

/// Drop the points strictly inside the convex octagon spanned by the extremes of x, y, x+y and
/// x−y: they cannot be hull vertices.
fn akl_toussaint(points: &[[f32; 2]]) -> Vec<[f32; 2]> {
    if points.len() < 16 {
        return points.to_vec();
    }
    let keys: [fn([f32; 2]) -> f32; 4] = [|p| p[0], |p| p[1], |p| p[0] + p[1], |p| p[0] - p[1]];
    let mut lo = [points[0]; 4];
    let mut hi = [points[0]; 4];
    for &p in points {
        for k in 0..4 {
            if keys[k](p) < keys[k](lo[k]) {
                lo[k] = p;
            }
            if keys[k](p) > keys[k](hi[k]) {
                hi[k] = p;
            }
        }
    }
    let poly = monotone_chain(lo.iter().chain(&hi).copied().collect());
    if poly.vertices.len() < 3 {
        return points.to_vec();
    }
    let v = &poly.vertices;
    points
        .iter()
        .copied()
        .filter(|&p| !(0..v.len()).all(|i| turn(v[i], v[(i + 1) % v.len()], p) > 0.0))
        .collect()
}

/// Andrew's monotone chain: the hull of `pts`, counter-clockwise, collinear points dropped.
fn monotone_chain(mut pts: Vec<[f32; 2]>) -> Hull {
    pts.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    pts.dedup();
    if pts.len() < 3 {
        return Hull { vertices: pts };
    }
    let half = |iter: &mut dyn Iterator<Item = [f32; 2]>| {
        let mut chain: Vec<[f32; 2]> = Vec::new();
        for p in iter {
            while chain.len() >= 2 && turn(chain[chain.len() - 2], chain[chain.len() - 1], p) <= 0.0
            {
                chain.pop();
            }
            chain.push(p);
        }
        chain.pop();
        chain
    };
    let mut vertices = half(&mut pts.iter().copied());
    vertices.extend(half(&mut pts.iter().rev().copied()));
    Hull { vertices }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    #[test]
    fn hull_of_a_square_with_interior_points() {
        let mut pts = vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.5, 0.0]];
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        pts.extend((0..1000).map(|_| [rng.random_range(0.0..1.0), rng.random_range(0.0..1.0)]));
        let h = Hull::of(&pts);
        assert_eq!(h.vertices.len(), 4, "{:?}", h.vertices);
        assert!((h.area() - 1.0).abs() < 1e-9);
        assert!(h.contains([0.5, 0.5]));
        assert!(h.contains([1.0, 0.5]), "boundary counts as inside");
        assert!(!h.contains([1.01, 0.5]));
        assert!(h.contains_inset([0.5, 0.5], 0.4));
        assert!(!h.contains_inset([0.95, 0.5], 0.1));
        assert!(h.contains_inset([1.05, 0.5], -0.1));
    }

    #[test]
    fn hull_agrees_with_brute_force_on_random_points() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(6);
        let pts: Vec<[f32; 2]> = (0..5000)
            .map(|_| {
                // A disc: many hull vertices.
                let (r, t) = (
                    rng.random_range(0.0f32..1.0).sqrt(),
                    rng.random_range(0.0..std::f32::consts::TAU),
                );
                [r * t.cos(), r * t.sin()]
            })
            .collect();
        let h = Hull::of(&pts);
        // Every input point is inside; every vertex is an input point with all others on
        // its left side (a brute-force hull-edge test).
        assert!(pts.iter().all(|&p| h.contains(p)));
        let v = &h.vertices;
        for i in 0..v.len() {
            let (a, b) = (v[i], v[(i + 1) % v.len()]);
            assert!(pts.iter().all(|&p| turn(a, b, p) >= 0.0));
        }
        assert!(h.area() > 3.0 && h.area() < std::f64::consts::PI);
    }

    #[test]
    fn degenerate_hulls_contain_nothing() {
        let h = Hull::of(&[[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]]);
        assert!(h.vertices.len() < 3);
        assert!(!h.contains([1.0, 1.0]));
        assert_eq!(h.area(), 0.0);
    }

    #[test]
    fn frame_round_trips() {
        let plane = Plane {
            normal: normalize([0.0, -0.8, -0.6]).unwrap(),
            d: 0.6,
        };
        let f = TableFrame::new(&plane, [0.1, 0.2, 1.0]);
        assert!(plane.height(f.origin).abs() < 1e-6);
        let p = [0.3, -0.1, 0.9];
        let l = f.to_local(p);
        assert!((l[2] - plane.height(p)).abs() < 1e-5);
        let q = f.to_world(l);
        assert!((0..3).all(|k| (p[k] - q[k]).abs() < 1e-5));
        assert!(f.u[0] > 0.99);
    }
}
