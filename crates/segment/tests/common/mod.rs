//! A tiny ray caster for table-top test scenes: a pinhole camera (Kinect intrinsics) looking
//! down at a rectangular table with boxes, cylinders and optionally a wall, Kinect-like depth
//! noise and dropout, and per-pixel ground truth in the mOSD convention (1 table, 10·(k+2) for
//! object k, 0 nothing).

#![allow(dead_code)]

use gpsort_cloud::{Cloud, Point};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// An object on the table (world frame: table top is z = 0, z up).
#[derive(Clone, Copy, Debug)]
pub enum Shape {
    /// A box with its bottom centre at (x, y, z0), sizes (sx, sy, sz), turned by yaw radians.
    Box {
        centre: [f32; 3],
        size: [f32; 3],
        yaw: f32,
    },
    /// An upright cylinder with its bottom centre at (x, y, z0).
    Cylinder {
        centre: [f32; 3],
        radius: f32,
        height: f32,
    },
}

/// A scene and how it is seen.
#[derive(Clone, Debug)]
pub struct Scene {
    pub width: usize,
    pub height: usize,
    /// Camera height above the table and horizontal distance back from the table centre.
    pub eye_height: f32,
    pub eye_back: f32,
    /// Table half sizes along x and y.
    pub table_half: [f32; 2],
    pub shapes: Vec<Shape>,
    /// A wall (plane y = this) behind the table, facing the camera.
    pub wall_y: Option<f32>,
    /// Depth noise on/off and dropout fraction.
    pub noise: bool,
    pub dropout: f32,
    pub seed: u64,
}

impl Default for Scene {
    fn default() -> Self {
        Scene {
            width: 640,
            height: 480,
            eye_height: 0.7,
            eye_back: 0.7,
            table_half: [0.6, 0.5],
            shapes: Vec::new(),
            wall_y: None,
            noise: true,
            dropout: 0.02,
            seed: 7,
        }
    }
}

fn sub(a: Point, b: Point) -> Point {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn cross(a: Point, b: Point) -> Point {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
fn unit(a: Point) -> Point {
    let n = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    [a[0] / n, a[1] / n, a[2] / n]
}

/// Ray (origin o, direction d) against a shape: nearest positive t.
fn hit(shape: &Shape, o: Point, d: Point) -> Option<f32> {
    match *shape {
        Shape::Box { centre, size, yaw } => {
            // Into the box frame: translate, rotate by -yaw.
            let (c, s) = (yaw.cos(), yaw.sin());
            let q = sub(o, centre);
            let lo = [c * q[0] + s * q[1], -s * q[0] + c * q[1], q[2]];
            let ld = [c * d[0] + s * d[1], -s * d[0] + c * d[1], d[2]];
            let min = [-size[0] / 2.0, -size[1] / 2.0, 0.0];
            let max = [size[0] / 2.0, size[1] / 2.0, size[2]];
            let (mut t0, mut t1) = (0.0f32, f32::INFINITY);
            for k in 0..3 {
                if ld[k].abs() < 1e-12 {
                    if lo[k] < min[k] || lo[k] > max[k] {
                        return None;
                    }
                    continue;
                }
                let (a, b) = ((min[k] - lo[k]) / ld[k], (max[k] - lo[k]) / ld[k]);
                t0 = t0.max(a.min(b));
                t1 = t1.min(a.max(b));
            }
            (t0 <= t1 && t0 > 0.0).then_some(t0)
        }
        Shape::Cylinder {
            centre,
            radius,
            height,
        } => {
            let q = sub(o, centre);
            let mut best: Option<f32> = None;
            // Side.
            let a = d[0] * d[0] + d[1] * d[1];
            let b = 2.0 * (q[0] * d[0] + q[1] * d[1]);
            let c = q[0] * q[0] + q[1] * q[1] - radius * radius;
            let disc = b * b - 4.0 * a * c;
            if a > 1e-12 && disc >= 0.0 {
                let t = (-b - disc.sqrt()) / (2.0 * a);
                let z = q[2] + t * d[2];
                if t > 0.0 && (0.0..=height).contains(&z) {
                    best = Some(t);
                }
            }
            // Top cap.
            if d[2].abs() > 1e-12 {
                let t = (height - q[2]) / d[2];
                let (x, y) = (q[0] + t * d[0], q[1] + t * d[1]);
                if t > 0.0 && x * x + y * y <= radius * radius && best.is_none_or(|b| t < b) {
                    best = Some(t);
                }
            }
            best
        }
    }
}

impl Scene {
    /// Render: the cloud (camera optical frame) and mOSD-style ground truth per pixel.
    pub fn render(&self) -> (Cloud, Vec<u32>) {
        let (w, h) = (self.width, self.height);
        let f = 525.0 * w as f32 / 640.0;
        let (cx, cy) = (w as f32 / 2.0 - 0.5, h as f32 / 2.0 - 0.5);
        let eye = [0.0, -self.eye_back, self.eye_height];
        let fwd = unit(sub([0.0, 0.0, 0.0], eye));
        let right = unit(cross(fwd, [0.0, 0.0, 1.0]));
        let down = cross(fwd, right);
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        let gauss = Normal::new(0.0f32, 1.0).unwrap();
        let mut pts = vec![[f32::NAN; 3]; w * h];
        let mut truth = vec![0u32; w * h];
        for r in 0..h {
            for c in 0..w {
                let dc = [(c as f32 - cx) / f, (r as f32 - cy) / f, 1.0];
                let d = [
                    right[0] * dc[0] + down[0] * dc[1] + fwd[0],
                    right[1] * dc[0] + down[1] * dc[1] + fwd[1],
                    right[2] * dc[0] + down[2] * dc[1] + fwd[2],
                ];
                let mut best: Option<(f32, u32)> = None;
                let mut take = |t: f32, label: u32| {
                    if best.is_none_or(|(b, _)| t < b) {
                        best = Some((t, label));
                    }
                };
                if d[2] < 0.0 {
                    let t = -eye[2] / d[2];
                    let (x, y) = (eye[0] + t * d[0], eye[1] + t * d[1]);
                    if x.abs() <= self.table_half[0] && y.abs() <= self.table_half[1] {
                        take(t, 1);
                    }
                }
                if let Some(wy) = self.wall_y
                    && d[1] > 0.0
                {
                    take((wy - eye[1]) / d[1], 0);
                }
                for (k, s) in self.shapes.iter().enumerate() {
                    if let Some(t) = hit(s, eye, d) {
                        take(t, 10 * (k as u32 + 2));
                    }
                }
                let Some((t, label)) = best else { continue };
                if self.dropout > 0.0 && rng.random_range(0.0..1.0) < self.dropout {
                    continue;
                }
                // t is the optical depth (dc has z = 1).
                let mut z = t;
                if self.noise {
                    let sigma = 0.0012 + 0.0019 * (z - 0.4).powi(2);
                    z += sigma * gauss.sample(&mut rng);
                }
                let i = r * w + c;
                pts[i] = [dc[0] * z, dc[1] * z, z];
                truth[i] = label;
            }
        }
        (Cloud::organized(w, h, pts), truth)
    }

    /// The table plane in the camera frame as `(normal towards the camera, d)`.
    pub fn table_plane(&self) -> (Point, f32) {
        let eye = [0.0, -self.eye_back, self.eye_height];
        let fwd = unit(sub([0.0, 0.0, 0.0], eye));
        let right = unit(cross(fwd, [0.0, 0.0, 1.0]));
        let down = cross(fwd, right);
        // World up in camera coordinates.
        let up = [0.0, 0.0, 1.0];
        let n = [
            right[0] * up[0] + right[1] * up[1] + right[2] * up[2],
            down[0] * up[0] + down[1] * up[1] + down[2] * up[2],
            fwd[0] * up[0] + fwd[1] * up[1] + fwd[2] * up[2],
        ];
        (n, self.eye_height)
    }
}

/// A box standing on the table.
pub fn cuboid(x: f32, y: f32, size: [f32; 3]) -> Shape {
    Shape::Box {
        centre: [x, y, 0.0],
        size,
        yaw: 0.0,
    }
}
