//! Small fixed-size geometry: vectors, planes, and the 3×3 symmetric eigenproblem behind every
//! least-squares plane and PCA normal in this crate.
//!
//! The eigen solver is written out rather than taken from a linear-algebra crate because it runs
//! once per point (normals) on 3×3 matrices, where a closed form is an order of magnitude
//! faster than a general dense solver.

use gpsort_cloud::Point;
use serde::Serialize;

pub(crate) fn sub(a: Point, b: Point) -> Point {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

pub(crate) fn dot(a: Point, b: Point) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

pub(crate) fn cross(a: Point, b: Point) -> Point {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

pub(crate) fn norm(a: Point) -> f32 {
    dot(a, a).sqrt()
}

pub(crate) fn dist2(a: Point, b: Point) -> f32 {
    let d = sub(a, b);
    dot(d, d)
}

/// `a / |a|`, or `None` for a (near) zero vector.
pub(crate) fn normalize(a: Point) -> Option<Point> {
    let n = norm(a);
    (n > 1e-12 && n.is_finite()).then(|| [a[0] / n, a[1] / n, a[2] / n])
}

/// A plane `normal · p + d = 0` with a unit normal. Gpsort keeps the normal pointing at the
/// sensor (the origin of the cloud's frame), so `d > 0` for a plane that does not pass through
/// the sensor and [`Plane::height`] is positive on the sensor's side: "above the table".
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Plane {
    /// Unit normal.
    pub normal: Point,
    /// Offset: `normal · p + d = 0` on the plane.
    pub d: f32,
}

impl Plane {
    /// The plane through three points, `None` if they are (nearly) collinear.
    pub fn through(a: Point, b: Point, c: Point) -> Option<Plane> {
        let n = normalize(cross(sub(b, a), sub(c, a)))?;
        Some(Plane {
            normal: n,
            d: -dot(n, a),
        })
    }

    /// Signed distance of `p` from the plane, positive on the side the normal points to.
    pub fn height(&self, p: Point) -> f32 {
        dot(self.normal, p) + self.d
    }

    /// The same plane with its normal pointing towards `viewpoint`.
    pub fn facing(self, viewpoint: Point) -> Plane {
        if self.height(viewpoint) < 0.0 {
            Plane {
                normal: self.normal.map(|v| -v),
                d: -self.d,
            }
        } else {
            self
        }
    }

    /// `[a, b, c, d]`, PCL's `ModelCoefficients` order.
    pub fn coefficients(&self) -> [f32; 4] {
        [self.normal[0], self.normal[1], self.normal[2], self.d]
    }
}

/// Running mean and scatter matrix of a point set, accumulated in f64 around a reference point
/// so that metre-scale coordinates do not swamp millimetre-scale spread.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Moments {
    origin: [f64; 3],
    n: f64,
    s: [f64; 3],
    ss: [f64; 6],
}

impl Moments {
    pub(crate) fn new(origin: Point) -> Self {
        Moments {
            origin: origin.map(f64::from),
            n: 0.0,
            s: [0.0; 3],
            ss: [0.0; 6],
        }
    }

    pub(crate) fn add(&mut self, p: Point) {
        let x = [
            p[0] as f64 - self.origin[0],
            p[1] as f64 - self.origin[1],
            p[2] as f64 - self.origin[2],
        ];
        self.n += 1.0;
        for k in 0..3 {
            self.s[k] += x[k];
        }
        self.ss[0] += x[0] * x[0];
        self.ss[1] += x[0] * x[1];
        self.ss[2] += x[0] * x[2];
        self.ss[3] += x[1] * x[1];
        self.ss[4] += x[1] * x[2];
        self.ss[5] += x[2] * x[2];
    }

    pub(crate) fn mean(&self) -> Point {
        let m = self.s.map(|s| s / self.n);
        [
            (m[0] + self.origin[0]) as f32,
            (m[1] + self.origin[1]) as f32,
            (m[2] + self.origin[2]) as f32,
        ]
    }

    /// Covariance (divided by n) as the upper triangle `[xx, xy, xz, yy, yz, zz]`.
    pub(crate) fn covariance(&self) -> [f64; 6] {
        let n = self.n;
        let m = self.s.map(|s| s / n);
        [
            self.ss[0] / n - m[0] * m[0],
            self.ss[1] / n - m[0] * m[1],
            self.ss[2] / n - m[0] * m[2],
            self.ss[3] / n - m[1] * m[1],
            self.ss[4] / n - m[1] * m[2],
            self.ss[5] / n - m[2] * m[2],
        ]
    }

    /// The least-squares plane (smallest principal direction), with its surface variation
    /// `λ0 / (λ0 + λ1 + λ2)`; `None` with fewer than three points or a degenerate spread.
    pub(crate) fn plane(&self) -> Option<(Plane, f32)> {
        if self.n < 3.0 {
            return None;
        }
        let (normal, curvature) = smallest_eigenvector(self.covariance())?;
        let mean = self.mean();
        Some((
            Plane {
                normal,
                d: -dot(normal, mean),
            },
            curvature,
        ))
    }
}

/// The smallest eigenvalue of a symmetric positive semi-definite 3×3 matrix of unit trace by
/// Newton's method on its characteristic polynomial from 0, `None` if it does not settle.
///
/// `f(λ) = det(A − λI) = (λ1 − λ)(λ2 − λ)(λ3 − λ)` is positive, decreasing and convex left
/// of the smallest root `λ1` (its inflection is at the mean root), so Newton's iterates from
/// 0 ≤ λ1 climb to λ1 without overshooting. A surface patch has λ1 ≪ λ2 and the start is
/// already close, and convergence is quadratic: once a step is below 1e-6 (of the trace) the
/// root is known to ~1e-12. A handful of steps replaces the `acos` and `cos` of the closed form, which
/// stays as the fallback for (near) repeated roots, where Newton slows down.
fn smallest_root_newton(a00: f64, a01: f64, a02: f64, a11: f64, a12: f64, a22: f64) -> Option<f64> {
    // f(λ) = −λ³ + c2 λ² − c1 λ + c0.
    let c2 = a00 + a11 + a22;
    let c1 = a00 * a11 + a00 * a22 + a11 * a22 - a01 * a01 - a02 * a02 - a12 * a12;
    let c0 = a00 * (a11 * a22 - a12 * a12) - a01 * (a01 * a22 - a12 * a02)
        + a02 * (a01 * a12 - a11 * a02);
    let mut x = 0.0f64;
    for _ in 0..24 {
        let f = ((-x + c2) * x - c1) * x + c0;
        let df = (-3.0 * x + 2.0 * c2) * x - c1;
        if df >= 0.0 {
            return None;
        }
        let step = f / df;
        x -= step;
        if step.abs() <= 1e-6 {
            return Some(x.max(0.0));
        }
    }
    None
}

/// The smallest eigenvalue of a symmetric 3×3 matrix (upper triangle) by the trigonometric
/// solution of its characteristic cubic.
fn smallest_root_trig(m: [f64; 6]) -> f64 {
    eigenvalues(m)[0]
}

/// The eigenvalues of a symmetric 3×3 matrix (upper triangle), ascending, by the trigonometric
/// solution of its characteristic cubic.
pub(crate) fn eigenvalues(m: [f64; 6]) -> [f64; 3] {
    let [a00, a01, a02, a11, a12, a22] = m;
    let q = (a00 + a11 + a22) / 3.0;
    let p1 = a01 * a01 + a02 * a02 + a12 * a12;
    let (b00, b11, b22) = (a00 - q, a11 - q, a22 - q);
    let p = ((b00 * b00 + b11 * b11 + b22 * b22 + 2.0 * p1) / 6.0).sqrt();
    if p < 1e-15 {
        return [q; 3];
    }
    let det = b00 * (b11 * b22 - a12 * a12) - a01 * (a01 * b22 - a12 * a02)
        + a02 * (a01 * a12 - b11 * a02);
    let r = (det / (2.0 * p * p * p)).clamp(-1.0, 1.0);
    let phi = r.acos() / 3.0;
    // The roots are q + 2p cos(phi + 2πk/3): k = 0 the largest, k = 1 the smallest.
    let largest = q + 2.0 * p * phi.cos();
    let smallest = q + 2.0 * p * (phi + 2.0 * std::f64::consts::FRAC_PI_3).cos();
    [smallest, 3.0 * q - largest - smallest, largest]
}

/// Eigenvector of the smallest eigenvalue of a symmetric 3×3 matrix given as its upper triangle
/// `[a00, a01, a02, a11, a12, a22]`, with `λmin / trace`. Closed form: the eigenvalues from
/// the trigonometric solution of the characteristic cubic, the vector as the largest cross
/// product of two rows of `A − λI`.
pub(crate) fn smallest_eigenvector(m: [f64; 6]) -> Option<(Point, f32)> {
    let [a00, a01, a02, a11, a12, a22] = m;
    let trace = a00 + a11 + a22;
    if !(trace.is_finite() && trace > 0.0) {
        return None;
    }
    // Scale to unit trace for conditioning.
    let s = 1.0 / trace;
    let (a00, a01, a02, a11, a12, a22) = (a00 * s, a01 * s, a02 * s, a11 * s, a12 * s, a22 * s);
    let q = (a00 + a11 + a22) / 3.0;
    let p1 = a01 * a01 + a02 * a02 + a12 * a12;
    let (b00, b11, b22) = (a00 - q, a11 - q, a22 - q);
    let p2 = b00 * b00 + b11 * b11 + b22 * b22 + 2.0 * p1;
    let p = (p2 / 6.0).sqrt();
    if p < 1e-15 {
        // A multiple of the identity: every direction is an eigenvector.
        return None;
    }
    let lambda = smallest_root_newton(a00, a01, a02, a11, a12, a22)
        .unwrap_or_else(|| smallest_root_trig([a00, a01, a02, a11, a12, a22]));
    let r0 = [a00 - lambda, a01, a02];
    let r1 = [a01, a11 - lambda, a12];
    let r2 = [a02, a12, a22 - lambda];
    let c = |a: [f64; 3], b: [f64; 3]| {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    };
    let candidates = [c(r0, r1), c(r0, r2), c(r1, r2)];
    let n2 = |v: &[f64; 3]| v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
    let best = candidates
        .iter()
        .max_by(|a, b| n2(a).total_cmp(&n2(b)))
        .expect("three candidates");
    let len = n2(best).sqrt();
    if len.is_nan() || len <= 1e-20 {
        return None;
    }
    let v = [
        (best[0] / len) as f32,
        (best[1] / len) as f32,
        (best[2] / len) as f32,
    ];
    Some((v, lambda.max(0.0) as f32))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eigenvalues_of_a_rotated_diagonal_matrix() {
        // diag(3, 1, 2) turned by 30° about z: eigenvalues 1, 2, 3.
        let (c, s) = (30f64.to_radians().cos(), 30f64.to_radians().sin());
        let (a, b) = (3.0, 1.0);
        let m = [
            a * c * c + b * s * s,
            (a - b) * c * s,
            0.0,
            a * s * s + b * c * c,
            0.0,
            2.0,
        ];
        let e = eigenvalues(m);
        for (got, want) in e.iter().zip([1.0, 2.0, 3.0]) {
            assert!((got - want).abs() < 1e-9, "{e:?}");
        }
    }

    #[test]
    fn least_squares_plane_recovers_a_tilted_plane() {
        // z = 0.2 x - 0.1 y + 1 sampled on a grid.
        let mut m = Moments::new([0.0, 0.0, 1.0]);
        for i in 0..20 {
            for j in 0..20 {
                let (x, y) = (i as f32 * 0.01, j as f32 * 0.01);
                m.add([x, y, 0.2 * x - 0.1 * y + 1.0]);
            }
        }
        let (plane, curvature) = m.plane().unwrap();
        let plane = plane.facing([0.0; 3]);
        let expect = normalize([0.2, -0.1, -1.0]).unwrap();
        assert!(dot(plane.normal, expect) > 0.99999, "{plane:?}");
        assert!(curvature < 1e-6);
        assert!(plane.height([0.0, 0.0, 0.0]) > 0.9);
        assert!(plane.height([0.05, 0.05, 1.005]).abs() < 1e-5);
    }

    #[test]
    fn eigenvector_of_axis_aligned_spread() {
        // Spread 4 along x, 1 along y, 0.01 along z: the normal is z.
        let (v, c) = smallest_eigenvector([4.0, 0.0, 0.0, 1.0, 0.0, 0.01]).unwrap();
        assert!(v[2].abs() > 0.9999, "{v:?}");
        assert!((c - 0.01 / 5.01).abs() < 1e-6);
        assert!(smallest_eigenvector([1.0, 0.0, 0.0, 1.0, 0.0, 1.0]).is_none());
        assert!(smallest_eigenvector([0.0; 6]).is_none());
    }

    #[test]
    fn newton_root_agrees_with_the_trigonometric_solution() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let mut checked = 0;
        for _ in 0..2000 {
            // Scatter of points spread (a, b, c) along a random frame, as a surface patch gives
            // (c ≪ a, b) and, now and then, a blob (c ≈ b).
            let g = |rng: &mut rand_chacha::ChaCha8Rng| rng.random_range(-1.0f64..1.0);
            let (mut m, spread) = (
                [0.0f64; 6],
                [1.0, rng.random_range(0.05..1.0), rng.random_range(0.0..0.3)],
            );
            for _ in 0..30 {
                let v = [
                    g(&mut rng) * spread[0],
                    g(&mut rng) * spread[1],
                    g(&mut rng) * spread[2],
                ];
                let (x, y, z) = (v[0] + 0.3 * v[2], v[1] - 0.2 * v[0], v[2] + 0.1 * v[1]);
                let e = [x * x, x * y, x * z, y * y, y * z, z * z];
                for k in 0..6 {
                    m[k] += e[k];
                }
            }
            let t = m[0] + m[3] + m[5];
            let m = m.map(|v| v / t);
            let trig = smallest_root_trig(m);
            if let Some(newton) = smallest_root_newton(m[0], m[1], m[2], m[3], m[4], m[5]) {
                assert!((newton - trig).abs() < 1e-9, "{m:?}: {newton} vs {trig}");
                checked += 1;
            }
        }
        assert!(
            checked > 1900,
            "Newton settles on almost every matrix ({checked})"
        );
    }

    #[test]
    fn plane_through_collinear_points_is_none() {
        assert!(Plane::through([0.0; 3], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]).is_none());
        let p = Plane::through([0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [0.0, 1.0, 1.0]).unwrap();
        let p = p.facing([0.0; 3]);
        assert_eq!(p.coefficients(), [0.0, 0.0, -1.0, 1.0]);
    }
}
