//! A pinhole camera: intrinsics in pixels and a pose in the world, with the OpenCV / PCL
//! convention that the camera looks down +z with +x to the right and +y down the image, so a
//! Kinect's organized cloud (already in the sensor frame) renders with the identity pose.

use gpsort_cloud::{Point, Viewpoint};

use crate::error::{Error, Result};
use crate::image::{MAX_SIDE, Rect};

/// Focal lengths and principal point in pixels; the pixel (`u`, `v`) has its centre at integer
/// coordinates, so a point at (x, y, z) lands on pixel `(fx x / z + cx, fy y / z + cy)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Intrinsics {
    /// Horizontal focal length.
    pub fx: f32,
    /// Vertical focal length.
    pub fy: f32,
    /// Principal point, column.
    pub cx: f32,
    /// Principal point, row.
    pub cy: f32,
    /// Image width.
    pub width: u32,
    /// Image height.
    pub height: u32,
}

impl Intrinsics {
    /// The usual Kinect / Xtion VGA depth camera: 640 × 480, f = 525, centre (319.5, 239.5).
    pub fn kinect() -> Self {
        Intrinsics {
            fx: 525.0,
            fy: 525.0,
            cx: 319.5,
            cy: 239.5,
            width: 640,
            height: 480,
        }
    }

    /// The same field of view at `factor` times the resolution.
    pub fn scaled(self, factor: f32) -> Self {
        Intrinsics {
            fx: self.fx * factor,
            fy: self.fy * factor,
            cx: (self.cx + 0.5) * factor - 0.5,
            cy: (self.cy + 0.5) * factor - 0.5,
            width: ((self.width as f32 * factor).round() as u32).max(1),
            height: ((self.height as f32 * factor).round() as u32).max(1),
        }
    }

    /// An error unless the focal lengths are positive and finite and the size is drawable.
    pub fn validate(&self) -> Result<()> {
        let finite = [self.fx, self.fy, self.cx, self.cy]
            .iter()
            .all(|v| v.is_finite());
        if !finite || self.fx <= 0.0 || self.fy <= 0.0 {
            return Err(Error::Invalid(format!(
                "camera intrinsics {self:?}: focal lengths must be positive and all values finite"
            )));
        }
        if self.width == 0 || self.height == 0 || self.width > MAX_SIDE || self.height > MAX_SIDE {
            return Err(Error::Invalid(format!(
                "camera image size {}x{} must be 1..={MAX_SIDE} on each side",
                self.width, self.height
            )));
        }
        Ok(())
    }
}

/// Where the camera is: `rotation` maps camera axes to world axes (its columns are the
/// camera's x, y, z in world coordinates), `position` is the optical centre in the world.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    /// Camera-to-world rotation, row-major.
    pub rotation: [[f32; 3]; 3],
    /// Optical centre in world coordinates.
    pub position: Point,
}

fn sub(a: Point, b: Point) -> Point {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn dot(a: Point, b: Point) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross(a: Point, b: Point) -> Point {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn normalise(a: Point) -> Option<Point> {
    let n = dot(a, a).sqrt();
    (n > 1e-9 && n.is_finite()).then(|| [a[0] / n, a[1] / n, a[2] / n])
}

impl Pose {
    /// The camera at the world origin looking down +z (a sensor-frame cloud's own view).
    pub fn identity() -> Self {
        Pose {
            rotation: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            position: [0.0; 3],
        }
    }

    /// The pose a PCD file's `VIEWPOINT` records (origin and `[w, x, y, z]` quaternion).
    pub fn from_viewpoint(vp: Viewpoint) -> Self {
        let [w, x, y, z] = vp.orientation;
        let n = (w * w + x * x + y * y + z * z).sqrt();
        if !(n > 1e-9 && n.is_finite()) {
            return Pose {
                position: vp.origin,
                ..Pose::identity()
            };
        }
        let (w, x, y, z) = (w / n, x / n, y / n, z / n);
        Pose {
            rotation: [
                [
                    1.0 - 2.0 * (y * y + z * z),
                    2.0 * (x * y - w * z),
                    2.0 * (x * z + w * y),
                ],
                [
                    2.0 * (x * y + w * z),
                    1.0 - 2.0 * (x * x + z * z),
                    2.0 * (y * z - w * x),
                ],
                [
                    2.0 * (x * z - w * y),
                    2.0 * (y * z + w * x),
                    1.0 - 2.0 * (x * x + y * y),
                ],
            ],
            position: vp.origin,
        }
    }

    /// A camera at `eye` looking at `target`, with `up` (world) pointing up in the picture.
    /// If `up` is parallel to the view direction another up is chosen.
    pub fn look_at(eye: Point, target: Point, up: Point) -> Result<Self> {
        let z = normalise(sub(target, eye)).ok_or_else(|| {
            Error::Invalid(format!(
                "look_at: eye {eye:?} and target {target:?} coincide"
            ))
        })?;
        let pick_down = |up: Point| {
            let along = dot(up, z);
            normalise([
                -(up[0] - along * z[0]),
                -(up[1] - along * z[1]),
                -(up[2] - along * z[2]),
            ])
        };
        let y = pick_down(up)
            .or_else(|| pick_down([0.0, 0.0, 1.0]))
            .or_else(|| pick_down([0.0, 1.0, 0.0]))
            .ok_or_else(|| Error::Invalid(format!("look_at: bad up vector {up:?}")))?;
        let x = cross(y, z);
        Ok(Pose {
            rotation: [[x[0], y[0], z[0]], [x[1], y[1], z[1]], [x[2], y[2], z[2]]],
            position: eye,
        })
    }

    /// World point into camera coordinates: `Rᵀ (p − position)`.
    pub fn world_to_camera(&self, p: Point) -> Point {
        let d = sub(p, self.position);
        let r = &self.rotation;
        [
            r[0][0] * d[0] + r[1][0] * d[1] + r[2][0] * d[2],
            r[0][1] * d[0] + r[1][1] * d[1] + r[2][1] * d[2],
            r[0][2] * d[0] + r[1][2] * d[1] + r[2][2] * d[2],
        ]
    }
}

/// A pinhole camera in the world.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Pixels.
    pub intrinsics: Intrinsics,
    /// Placement.
    pub pose: Pose,
}

/// Points closer than this to the optical centre (along the view axis) are not drawn.
pub const NEAR: f32 = 1e-3;

impl Camera {
    /// A camera from its parts, checked.
    pub fn new(intrinsics: Intrinsics, pose: Pose) -> Result<Self> {
        intrinsics.validate()?;
        Ok(Camera { intrinsics, pose })
    }

    /// A camera that sees all of the box `bounds = (min, max)` from direction `view` (the
    /// direction the camera looks along), `up` up in the picture, with a 10% margin.
    pub fn framing(
        bounds: (Point, Point),
        view: Point,
        up: Point,
        intrinsics: Intrinsics,
    ) -> Result<Self> {
        intrinsics.validate()?;
        let (lo, hi) = bounds;
        let centre = [
            0.5 * (lo[0] + hi[0]),
            0.5 * (lo[1] + hi[1]),
            0.5 * (lo[2] + hi[2]),
        ];
        let radius = 0.5 * dot(sub(hi, lo), sub(hi, lo)).sqrt();
        if !radius.is_finite() || centre.iter().any(|v| !v.is_finite()) {
            return Err(Error::Invalid(format!(
                "framing: bounds {bounds:?} are not finite"
            )));
        }
        let dir = normalise(view)
            .ok_or_else(|| Error::Invalid(format!("framing: view direction {view:?} is zero")))?;
        let half_w = (intrinsics.width as f32 * 0.5 / intrinsics.fx).atan();
        let half_h = (intrinsics.height as f32 * 0.5 / intrinsics.fy).atan();
        let half = half_w.min(half_h);
        let distance = (radius.max(1e-3) * 1.1 / half.sin()).max(2.0 * NEAR);
        let eye = [
            centre[0] - dir[0] * distance,
            centre[1] - dir[1] * distance,
            centre[2] - dir[2] * distance,
        ];
        Camera::new(intrinsics, Pose::look_at(eye, centre, up)?)
    }

    /// Where world point `p` lands: `(u, v, depth)` with depth along the view axis, `None`
    /// when it is behind the camera (or closer than [`NEAR`]). May lie outside the image.
    pub fn project(&self, p: Point) -> Option<(f32, f32, f32)> {
        let c = self.pose.world_to_camera(p);
        if c[2].is_nan() || c[2] <= NEAR {
            return None;
        }
        let k = &self.intrinsics;
        Some((k.fx * c[0] / c[2] + k.cx, k.fy * c[1] / c[2] + k.cy, c[2]))
    }

    /// The pixel rectangle (clipped to the image) around the projections of `points`, `None`
    /// if none of them is in front of the camera and inside the picture.
    pub fn project_bounds(&self, points: impl IntoIterator<Item = Point>) -> Option<Rect> {
        let (w, h) = (self.intrinsics.width as i64, self.intrinsics.height as i64);
        let mut r: Option<Rect> = None;
        for p in points {
            let Some((u, v, _)) = self.project(p) else {
                continue;
            };
            let (x, y) = (u.round() as i64, v.round() as i64);
            if x < 0 || y < 0 || x >= w || y >= h {
                continue;
            }
            r = Some(match r {
                None => Rect::new(x, y, 1, 1),
                Some(b) => Rect {
                    x0: b.x0.min(x),
                    y0: b.y0.min(y),
                    x1: b.x1.max(x + 1),
                    y1: b.y1.max(y + 1),
                },
            });
        }
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f32, b: f32) -> bool {
        (a - b).abs() < 1e-3
    }

    #[test]
    fn kinect_projection_inverts_the_depth_image_formula() {
        let cam = Camera::new(Intrinsics::kinect(), Pose::identity()).unwrap();
        // The point a Kinect reports for pixel (100, 50) at 1.2 m.
        let z = 1.2;
        let p = [(100.0 - 319.5) * z / 525.0, (50.0 - 239.5) * z / 525.0, z];
        let (u, v, d) = cam.project(p).unwrap();
        assert!(close(u, 100.0) && close(v, 50.0) && close(d, 1.2));
        assert_eq!(cam.project([0.0, 0.0, -1.0]), None);
    }

    #[test]
    fn look_at_puts_the_target_in_the_centre_with_up_up() {
        let pose = Pose::look_at([1.0, -1.0, 1.0], [0.0, 0.0, 0.0], [0.0, 0.0, 1.0]).unwrap();
        let cam = Camera::new(Intrinsics::kinect(), pose).unwrap();
        let (u, v, _) = cam.project([0.0, 0.0, 0.0]).unwrap();
        assert!(close(u, 319.5) && close(v, 239.5));
        // A point above the target appears higher in the picture (smaller row).
        let (_, v_up, _) = cam.project([0.0, 0.0, 0.1]).unwrap();
        assert!(v_up < v);
        // Straight down, with up parallel to the view: still a valid camera.
        assert!(Pose::look_at([0.0, 0.0, 1.0], [0.0; 3], [0.0, 0.0, 1.0]).is_ok());
        assert!(Pose::look_at([0.0; 3], [0.0; 3], [0.0, 0.0, 1.0]).is_err());
    }

    #[test]
    fn viewpoint_quaternion_rotates_like_the_matrix() {
        // 90° about z: camera x axis points along world y.
        let s = std::f32::consts::FRAC_1_SQRT_2;
        let pose = Pose::from_viewpoint(Viewpoint {
            origin: [1.0, 2.0, 3.0],
            orientation: [s, 0.0, 0.0, s],
        });
        let c = pose.world_to_camera([1.0, 3.0, 3.0]);
        assert!(close(c[0], 1.0) && close(c[1], 0.0) && close(c[2], 0.0));
    }

    #[test]
    fn framing_sees_every_corner() {
        let b = ([-0.5, -0.3, 0.0], [0.5, 0.3, 0.2]);
        let cam =
            Camera::framing(b, [0.0, 1.0, -1.0], [0.0, 0.0, 1.0], Intrinsics::kinect()).unwrap();
        for i in 0..8 {
            let p = [
                if i & 1 == 0 { b.0[0] } else { b.1[0] },
                if i & 2 == 0 { b.0[1] } else { b.1[1] },
                if i & 4 == 0 { b.0[2] } else { b.1[2] },
            ];
            let (u, v, _) = cam.project(p).unwrap();
            assert!(
                (0.0..640.0).contains(&u) && (0.0..480.0).contains(&v),
                "{p:?}"
            );
        }
        let bad = Intrinsics {
            fx: -1.0,
            ..Intrinsics::kinect()
        };
        assert!(Camera::new(bad, Pose::identity()).is_err());
    }
}
