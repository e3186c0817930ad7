//! A small table-top scene ray-cast into an organized cloud by a Kinect-like camera, with the
//! truth of which object each pixel sees: a fixture with known answers for the renderer.

use gpsort_cloud::{Cloud, Point, Viewpoint};
use gpsort_show::{Camera, Intrinsics, Pose};

/// What a ray hit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Hit {
    Nothing,
    Table,
    /// Object `k` of [`objects`].
    Object(usize),
}

#[derive(Clone, Copy, Debug)]
pub enum Shape {
    /// Axis-aligned box from z = 0: centre (x, y), half sizes, height.
    Box { c: [f32; 2], half: [f32; 2], h: f32 },
    /// Upright closed cylinder from z = 0.
    Cylinder { c: [f32; 2], r: f32, h: f32 },
    /// Upper half of a sphere centred on the table.
    Dome { c: [f32; 2], r: f32 },
}

/// The objects with their category names (as `data/` spells them).
pub fn objects() -> Vec<(&'static str, Shape)> {
    vec![
        (
            "mug",
            Shape::Cylinder {
                c: [0.12, 0.02],
                r: 0.04,
                h: 0.10,
            },
        ),
        (
            "bottle",
            Shape::Cylinder {
                c: [-0.06, 0.16],
                r: 0.035,
                h: 0.22,
            },
        ),
        (
            "juice_box",
            Shape::Box {
                c: [-0.18, -0.02],
                half: [0.03, 0.02],
                h: 0.12,
            },
        ),
        (
            "milk_carton",
            Shape::Box {
                c: [0.22, 0.17],
                half: [0.035, 0.035],
                h: 0.2,
            },
        ),
        (
            "bowl",
            Shape::Dome {
                c: [-0.02, -0.14],
                r: 0.07,
            },
        ),
    ]
}

pub const TABLE_HALF: [f32; 2] = [0.45, 0.35];

/// The sensor: Kinect intrinsics at `scale`, above and in front of the table.
pub fn sensor(scale: f32) -> Camera {
    let pose = Pose::look_at([0.0, -0.7, 0.6], [0.0, 0.02, 0.05], [0.0, 0.0, 1.0]).unwrap();
    Camera::new(Intrinsics::kinect().scaled(scale), pose).unwrap()
}

fn ray_shape(o: Point, d: Point, s: &Shape) -> Option<f32> {
    match *s {
        Shape::Box { c, half, h } => {
            let lo = [c[0] - half[0], c[1] - half[1], 0.0];
            let hi = [c[0] + half[0], c[1] + half[1], h];
            let (mut t0, mut t1) = (0.0f32, f32::INFINITY);
            for k in 0..3 {
                if d[k].abs() < 1e-12 {
                    if o[k] < lo[k] || o[k] > hi[k] {
                        return None;
                    }
                    continue;
                }
                let (a, b) = ((lo[k] - o[k]) / d[k], (hi[k] - o[k]) / d[k]);
                t0 = t0.max(a.min(b));
                t1 = t1.min(a.max(b));
            }
            (t0 <= t1 && t0 > 0.0).then_some(t0)
        }
        Shape::Cylinder { c, r, h } => {
            let (ox, oy) = (o[0] - c[0], o[1] - c[1]);
            let a = d[0] * d[0] + d[1] * d[1];
            let b = 2.0 * (ox * d[0] + oy * d[1]);
            let cc = ox * ox + oy * oy - r * r;
            let mut best: Option<f32> = None;
            let disc = b * b - 4.0 * a * cc;
            if a > 1e-12 && disc >= 0.0 {
                let t = (-b - disc.sqrt()) / (2.0 * a);
                let z = o[2] + t * d[2];
                if t > 0.0 && (0.0..=h).contains(&z) {
                    best = Some(t);
                }
            }
            if d[2] < 0.0 {
                let t = (h - o[2]) / d[2];
                let (x, y) = (ox + t * d[0], oy + t * d[1]);
                if t > 0.0 && x * x + y * y <= r * r {
                    best = Some(best.map_or(t, |b| b.min(t)));
                }
            }
            best
        }
        Shape::Dome { c, r } => {
            let oc = [o[0] - c[0], o[1] - c[1], o[2]];
            let a = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
            let b = 2.0 * (oc[0] * d[0] + oc[1] * d[1] + oc[2] * d[2]);
            let cc = oc[0] * oc[0] + oc[1] * oc[1] + oc[2] * oc[2] - r * r;
            let disc = b * b - 4.0 * a * cc;
            if disc < 0.0 {
                return None;
            }
            let t = (-b - disc.sqrt()) / (2.0 * a);
            (t > 0.0 && o[2] + t * d[2] >= 0.0).then_some(t)
        }
    }
}

/// Ray-cast the scene: an organized cloud (world coordinates) and what each pixel hit.
pub fn capture(camera: &Camera) -> (Cloud, Vec<Hit>) {
    let k = camera.intrinsics;
    let r = camera.pose.rotation;
    let o = camera.pose.position;
    let objs = objects();
    let mut pts = Vec::with_capacity((k.width * k.height) as usize);
    let mut hits = Vec::with_capacity(pts.capacity());
    for v in 0..k.height {
        for u in 0..k.width {
            let dc = [(u as f32 - k.cx) / k.fx, (v as f32 - k.cy) / k.fy, 1.0];
            let d = [
                r[0][0] * dc[0] + r[0][1] * dc[1] + r[0][2] * dc[2],
                r[1][0] * dc[0] + r[1][1] * dc[1] + r[1][2] * dc[2],
                r[2][0] * dc[0] + r[2][1] * dc[1] + r[2][2] * dc[2],
            ];
            let mut best = (f32::INFINITY, Hit::Nothing);
            if d[2] < 0.0 {
                let t = -o[2] / d[2];
                let (x, y) = (o[0] + t * d[0], o[1] + t * d[1]);
                if x.abs() <= TABLE_HALF[0] && y.abs() <= TABLE_HALF[1] {
                    best = (t, Hit::Table);
                }
            }
            for (i, (_, s)) in objs.iter().enumerate() {
                if let Some(t) = ray_shape(o, d, s)
                    && t < best.0
                {
                    best = (t, Hit::Object(i));
                }
            }
            let (t, hit) = best;
            hits.push(hit);
            pts.push(if hit == Hit::Nothing {
                [f32::NAN; 3]
            } else {
                [o[0] + t * d[0], o[1] + t * d[1], o[2] + t * d[2]]
            });
        }
    }
    let mut cloud = Cloud::organized(k.width as usize, k.height as usize, pts);
    cloud.set_viewpoint(Viewpoint {
        origin: o,
        ..Viewpoint::default()
    });
    (cloud, hits)
}
