//! Camera-frame conventions and the rigid moves between them.
//!
//! gpsort's stages work in a *camera* frame: the sensor at the origin looking along +z, image
//! rows along +y (down), columns along +x — the frame of OpenCV, PCL's OpenNI grabber and
//! every depth PNG unprojected by [`crate::io::depth_png`]. Clouds come in two other forms:
//!
//! - [`Convention::CameraGl`]: a camera looking along −z with y up (OpenGL, Blender, some PCL
//!   tutorial data such as `milk_cartoon_all_small_clorox.pcd`): a half turn about x.
//! - [`Convention::ZUp`]: a robot or world frame, z up, the sensor somewhere above the table
//!   (`data/real/objects/*/icub_*`). It is seen through a virtual camera looking straight
//!   down from [`ZUP_CAMERA_HEIGHT`] above the highest point, over the points' centre.
//!
//! [`to_camera`] moves a cloud into gpsort's camera frame and returns the [`Rigid`] that
//! brings results (centroids, planes) back to the input's frame; point indices do not change,
//! so per-point labels need no move at all.

use serde::Serialize;

use crate::{Cloud, Point};

/// Height of the virtual camera of a z-up cloud above its highest valid point, metres: inside
/// the depth range segmentation keeps (0.3–2 m) for anything a table top holds.
pub const ZUP_CAMERA_HEIGHT: f32 = 1.0;

/// The frame a cloud's coordinates are in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Convention {
    /// Sensor at the origin looking along +z, y down (gpsort's own).
    Camera,
    /// Sensor at the origin looking along −z, y up (OpenGL).
    CameraGl,
    /// A robot or world frame with z up.
    ZUp,
}

impl Convention {
    /// The name used on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Convention::Camera => "camera",
            Convention::CameraGl => "camera-gl",
            Convention::ZUp => "z-up",
        }
    }
}

/// What [`detect`] concluded, and why.
#[derive(Clone, Debug, PartialEq)]
pub struct Detected {
    /// The convention, when it is safe to say.
    pub convention: Option<Convention>,
    /// Why, in words (for logs and errors).
    pub reason: String,
}

/// Half-angle of the widest field of view a depth camera is taken to have, degrees: every point
/// a camera sees lies within this cone around its optical axis (Kinect, RealSense and stereo
/// heads have 30–45°; wide ToF lenses up to 60°).
pub const MAX_HALF_FOV_DEG: f32 = 75.0;

/// Guess a cloud's convention where it is safe to: every valid point in front of a camera at
/// the origin, inside a field of view of [`MAX_HALF_FOV_DEG`] around the z axis (all z > 0:
/// [`Convention::Camera`]; all z < 0: [`Convention::CameraGl`]). Anything else — z of both
/// signs, or points far off the axis as in a robot frame whose objects lie below its origin —
/// is undecided: the caller must say.
pub fn detect(cloud: &Cloud) -> Detected {
    let (mut pos, mut neg, mut n, mut outside) = (0usize, 0usize, 0usize, 0usize);
    let cone = MAX_HALF_FOV_DEG.to_radians().tan();
    for (_, p) in cloud.valid_points() {
        n += 1;
        if p[2] > 0.0 {
            pos += 1;
        } else if p[2] < 0.0 {
            neg += 1;
        }
        if (p[0] * p[0] + p[1] * p[1]).sqrt() > cone * p[2].abs() {
            outside += 1;
        }
    }
    let (convention, reason) = if n == 0 {
        (None, "no valid points".to_string())
    } else if outside > 0 && (pos == n || neg == n) {
        (
            None,
            format!(
                "{outside} of {n} valid points lie more than {MAX_HALF_FOV_DEG}° off the z axis, outside any depth camera's view: not a camera frame (a robot or world frame? try --frame z-up)"
            ),
        )
    } else if pos == n {
        (
            Some(Convention::Camera),
            "every valid z is positive: a camera looking along +z".to_string(),
        )
    } else if neg == n {
        (
            Some(Convention::CameraGl),
            "every valid z is negative: a camera looking along -z (OpenGL)".to_string(),
        )
    } else {
        (
            None,
            format!(
                "{pos} of {n} valid points have z > 0 and {neg} z < 0: not a camera frame (a robot or world frame? try --frame z-up)"
            ),
        )
    };
    Detected { convention, reason }
}

/// A rigid motion `p ↦ R p + t`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Rigid {
    /// Rotation, row-major.
    pub rotation: [[f32; 3]; 3],
    /// Translation.
    pub translation: Point,
}

impl Rigid {
    /// The identity.
    pub const IDENTITY: Rigid = Rigid {
        rotation: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        translation: [0.0; 3],
    };

    /// A half turn about x: `(x, y, z) ↦ (x, −y, −z)` (OpenGL camera ↔ OpenCV camera; its own
    /// inverse).
    pub const HALF_TURN_X: Rigid = Rigid {
        rotation: [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]],
        translation: [0.0; 3],
    };

    /// `R p + t`.
    pub fn apply(&self, p: Point) -> Point {
        let r = &self.rotation;
        std::array::from_fn(|i| {
            r[i][0] * p[0] + r[i][1] * p[1] + r[i][2] * p[2] + self.translation[i]
        })
    }

    /// `R v` (directions, normals).
    pub fn rotate(&self, v: Point) -> Point {
        let r = &self.rotation;
        std::array::from_fn(|i| r[i][0] * v[0] + r[i][1] * v[1] + r[i][2] * v[2])
    }

    /// The inverse motion `p ↦ Rᵀ (p − t)`.
    pub fn inverse(&self) -> Rigid {
        let r = &self.rotation;
        let rt: [[f32; 3]; 3] = std::array::from_fn(|i| std::array::from_fn(|j| r[j][i]));
        let t = self.translation;
        let t_inv = std::array::from_fn(|i| -(rt[i][0] * t[0] + rt[i][1] * t[1] + rt[i][2] * t[2]));
        Rigid {
            rotation: rt,
            translation: t_inv,
        }
    }

    /// A plane `n·q + d = 0` of the frame this motion moves points into, as the plane of the
    /// frame it moves them from: `p` lies on the result exactly when `R p + t` lies on the
    /// plane, i.e. `(Rᵀ n)·p + (n·t + d) = 0`.
    pub fn plane_before(&self, plane: [f32; 4]) -> [f32; 4] {
        let [a, b, c, d] = plane;
        let n = self.inverse().rotate([a, b, c]);
        let t = self.translation;
        [n[0], n[1], n[2], d + a * t[0] + b * t[1] + c * t[2]]
    }

    /// The cloud with every valid point (and normal) moved; layout, validity and every other
    /// channel unchanged; the viewpoint origin moved too.
    pub fn apply_cloud(&self, cloud: &Cloud) -> Cloud {
        let mut out = cloud.clone();
        for (i, p) in cloud.valid_points() {
            out.set_point(i, self.apply(p));
        }
        if let Some(n) = cloud.normals() {
            let mut n = n.clone();
            for (v, &ok) in n.normal.iter_mut().zip(&n.valid) {
                if ok {
                    *v = self.rotate(*v);
                }
            }
            out.set_normals(n);
        }
        let mut vp = cloud.viewpoint();
        vp.origin = self.apply(vp.origin);
        out.set_viewpoint(vp);
        out
    }
}

/// The move of a cloud in `convention` into gpsort's camera frame (see the module
/// documentation); its inverse brings results back.
pub fn camera_from(cloud: &Cloud, convention: Convention) -> Rigid {
    match convention {
        Convention::Camera => Rigid::IDENTITY,
        Convention::CameraGl => Rigid::HALF_TURN_X,
        Convention::ZUp => {
            // A camera above the centre looking down: camera z = −world z, x = world x,
            // y = −world y (a half turn about x), then shifted so the camera sits at the origin.
            let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
            for (_, p) in cloud.valid_points() {
                for k in 0..3 {
                    lo[k] = lo[k].min(p[k]);
                    hi[k] = hi[k].max(p[k]);
                }
            }
            if !lo[0].is_finite() {
                return Rigid::HALF_TURN_X;
            }
            let eye = [
                0.5 * (lo[0] + hi[0]),
                0.5 * (lo[1] + hi[1]),
                hi[2] + ZUP_CAMERA_HEIGHT,
            ];
            let r = Rigid::HALF_TURN_X;
            let t = r.rotate(eye).map(|v| -v);
            Rigid {
                rotation: r.rotation,
                translation: t,
            }
        }
    }
}

/// The cloud in gpsort's camera frame and the move that brought it there.
pub fn to_camera(cloud: &Cloud, convention: Convention) -> (Cloud, Rigid) {
    let m = camera_from(cloud, convention);
    if m == Rigid::IDENTITY {
        return (cloud.clone(), m);
    }
    (m.apply_cloud(cloud), m)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_plane_moved_back_holds_the_points_moved_back() {
        let m = Rigid {
            rotation: [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]],
            translation: [0.5, -0.2, 1.0],
        };
        // The plane z = 0.8 of the target frame, and two points on it.
        let plane = [0.0, 0.0, 1.0, -0.8];
        let back = m.plane_before(plane);
        for q in [[0.1, 0.2, 0.8], [-0.4, 0.3, 0.8]] {
            let p = m.inverse().apply(q);
            let v = back[0] * p[0] + back[1] * p[1] + back[2] * p[2] + back[3];
            assert!(v.abs() < 1e-6, "{v}");
        }
        assert_eq!(Rigid::IDENTITY.plane_before(plane), plane);
    }

    fn close(a: Point, b: Point) -> bool {
        (0..3).all(|k| (a[k] - b[k]).abs() < 1e-5)
    }

    #[test]
    fn detection_is_by_the_sign_of_z() {
        let c = Cloud::from_points(vec![[0.0, 0.0, 1.0], [f32::NAN; 3], [0.1, 0.2, 0.5]]);
        assert_eq!(detect(&c).convention, Some(Convention::Camera));
        let gl = Cloud::from_points(vec![[0.0, 0.0, -1.0], [0.1, 0.2, -0.5]]);
        assert_eq!(detect(&gl).convention, Some(Convention::CameraGl));
        let world = Cloud::from_points(vec![[0.0, 0.0, -0.1], [0.1, 0.2, 0.05]]);
        let d = detect(&world);
        assert_eq!(d.convention, None);
        assert!(d.reason.contains("z-up"), "{}", d.reason);
        // A robot frame whose object lies below and in front of its origin: all z < 0, but
        // far off the axis.
        let robot = Cloud::from_points(vec![[-0.46, 0.02, -0.06], [-0.45, 0.0, -0.02]]);
        let d = detect(&robot);
        assert_eq!(d.convention, None);
        assert!(d.reason.contains("off the z axis"), "{}", d.reason);
    }

    #[test]
    fn moves_round_trip_and_zup_puts_the_table_in_front_of_a_camera_above() {
        // A z-up table at z = -0.1 with an object point 10 cm above it.
        let world = Cloud::from_points(vec![
            [-0.4, -0.2, -0.1],
            [-0.2, 0.2, -0.1],
            [-0.3, 0.0, 0.0],
        ]);
        let (cam, m) = to_camera(&world, Convention::ZUp);
        // The highest point is ZUP_CAMERA_HEIGHT in front of the camera, the table 10 cm further.
        assert!((cam.point(2).unwrap()[2] - ZUP_CAMERA_HEIGHT).abs() < 1e-6);
        assert!((cam.point(0).unwrap()[2] - ZUP_CAMERA_HEIGHT - 0.1).abs() < 1e-6);
        let back = m.inverse();
        for (i, p) in world.valid_points() {
            assert!(close(back.apply(cam.point(i).unwrap()), p));
        }
        // World up is the camera's -z (towards the sensor).
        assert!(close(m.rotate([0.0, 0.0, 1.0]), [0.0, 0.0, -1.0]));
        let (gl, h) = to_camera(
            &Cloud::from_points(vec![[0.1, 0.2, -1.0]]),
            Convention::CameraGl,
        );
        assert!(close(gl.point(0).unwrap(), [0.1, -0.2, 1.0]));
        assert_eq!(h.inverse(), h);
    }
}
