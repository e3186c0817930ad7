//! The virtual structured-light depth camera (Kinect / Xtion Pro): a pinhole ray caster over
//! parry's per-mesh BVHs, with the error sources of real sensors applied in the order the
//! hardware produces them — projector shadows, grazing-angle and specular dropouts, lateral
//! jitter, axial noise in the disparity domain, disparity quantisation, edge dropouts.
//!
//! The model and its constants are described, with measurements, in `docs/world.md`.

use std::sync::Arc;

use gpsort_cloud::{Cloud, RgbStorage, Rgba};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use rapier3d::math::{Mat3, Pose, Rotation as Quat, Vec3};
use rapier3d::parry::query::{Ray, RayCast};
use rapier3d::parry::shape::CompositeShapeRef;
use rayon::prelude::*;

use crate::model::ObjectModel;
use crate::raybins::TriBins;

/// Pinhole intrinsics. Defaults are the Kinect / Xtion Pro's.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Intrinsics {
    /// Image width, pixels.
    pub width: usize,
    /// Image height, pixels.
    pub height: usize,
    /// Focal length along x, pixels.
    pub fx: f32,
    /// Focal length along y, pixels.
    pub fy: f32,
    /// Principal point x.
    pub cx: f32,
    /// Principal point y.
    pub cy: f32,
}

impl Default for Intrinsics {
    fn default() -> Self {
        Intrinsics {
            width: 640,
            height: 480,
            fx: 570.3,
            fy: 570.3,
            cx: 319.5,
            cy: 239.5,
        }
    }
}

/// A camera: intrinsics and where it is. The camera frame is the optical one (x right, y down,
/// z forward), as in the clouds a real sensor writes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Intrinsics.
    pub intrinsics: Intrinsics,
    /// World-from-camera transform.
    pub pose: Pose,
}

impl Camera {
    /// A camera at `eye` looking at `target`, with the world's +z up in the image.
    pub fn look_at(intrinsics: Intrinsics, eye: [f32; 3], target: [f32; 3]) -> Self {
        let eye = Vec3::from_array(eye);
        let f = (Vec3::from_array(target) - eye).normalize();
        let mut r = f.cross(Vec3::Z);
        if r.length_squared() < 1e-8 {
            // Looking straight down: pick image "up" along +y.
            r = f.cross(Vec3::Y);
        }
        let r = r.normalize();
        let d = f.cross(r);
        let rot = Quat::from_mat3(&Mat3::from_cols(r, d, f));
        Camera {
            intrinsics,
            pose: Pose::from_parts(eye, rot),
        }
    }

    /// A camera at `distance` from `target`, `elevation` above the horizontal, seen from the
    /// direction `azimuth` (radians, 0 = from −y, the near side of the table).
    pub fn orbit(
        intrinsics: Intrinsics,
        target: [f32; 3],
        distance: f32,
        elevation: f32,
        azimuth: f32,
    ) -> Self {
        let dir = [
            elevation.cos() * azimuth.sin(),
            -elevation.cos() * azimuth.cos(),
            elevation.sin(),
        ];
        let eye = [
            target[0] + distance * dir[0],
            target[1] + distance * dir[1],
            target[2] + distance * dir[2],
        ];
        Camera::look_at(intrinsics, eye, target)
    }

    /// A world point in the camera frame.
    pub fn to_camera(&self, p: [f32; 3]) -> [f32; 3] {
        self.pose
            .inverse_transform_point(Vec3::from_array(p))
            .to_array()
    }
}

/// The sensor's error model. [`NoiseModel::kinect`] is the default; [`NoiseModel::exact`]
/// renders ideal depth (for tests and peer comparisons).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct NoiseModel {
    /// Axial σ = `axial[0] + axial[1]·(z − axial[2])²` metres (Nguyen, Izadi & Lovell 2012).
    pub axial: [f32; 3],
    /// Add Nguyen's incidence-angle term 0.0001/√z · θ²/(π/2 − θ)².
    pub axial_angle_term: bool,
    /// Lateral σ in pixels: each ray goes through a jittered point of its pixel.
    pub lateral_px: f32,
    /// Disparity step in pixels (1/8 for the Kinect); 0 disables quantisation.
    pub disparity_step_px: f32,
    /// Projector–camera baseline along the camera's +x, metres; 0 disables shadows.
    pub baseline_m: f32,
    /// Incidence angle (degrees) from which returns start to drop out.
    pub grazing_start_deg: f32,
    /// Incidence angle (degrees) beyond which nothing returns.
    pub grazing_max_deg: f32,
    /// Probability of losing a pixel next to a depth discontinuity.
    pub edge_dropout: f32,
    /// Depth jump (fraction of depth) counted as a discontinuity.
    pub edge_jump: f32,
    /// Half-angle (degrees) of the specular cone on shiny surfaces where returns are lost.
    pub shiny_cone_deg: f32,
    /// Probability of losing a pixel anywhere else on a shiny surface.
    pub shiny_dropout: f32,
    /// Valid depth range, metres.
    pub range: [f32; 2],
    /// Probability that a pixel beside a depth discontinuity returns a depth between the two
    /// sides ("flying pixels" of time-of-flight and of stereo matching across an edge).
    #[serde(default)]
    pub flying_pixels: f32,
    /// Probability of losing any pixel at random (stereo and ToF speckle holes, dark or
    /// low-texture patches); lost pixels come in 3 × 3 blobs.
    #[serde(default)]
    pub speckle: f32,
    /// Relative depth scale error of the unit's calibration: every depth is multiplied by
    /// `1 + scale_error`.
    #[serde(default)]
    pub scale_error: f32,
}

impl NoiseModel {
    /// A Kinect-like sensor, tuned against the real mOSD scenes (see `docs/world.md`).
    pub const fn kinect() -> Self {
        NoiseModel {
            axial: [0.0012, 0.0019, 0.4],
            axial_angle_term: true,
            lateral_px: 0.6,
            disparity_step_px: 0.125,
            baseline_m: 0.075,
            grazing_start_deg: 72.0,
            grazing_max_deg: 85.0,
            edge_dropout: 0.1,
            edge_jump: 0.03,
            shiny_cone_deg: 18.0,
            shiny_dropout: 0.04,
            range: [0.45, 4.0],
            flying_pixels: 0.0,
            speckle: 0.0,
            scale_error: 0.0,
        }
    }

    /// An active-stereo sensor (RealSense D4xx-like, or textured-light stereo as in PCL's
    /// stereo scenes): depth error growing with z² from sub-pixel matching (σ_d ≈ 0.08 px at a
    /// 5 cm baseline), coarser disparity steps, wide edge dropouts, speckle holes and some
    /// flying pixels across edges.
    pub const fn stereo() -> Self {
        NoiseModel {
            axial: [0.0015, 0.004, 0.3],
            axial_angle_term: true,
            lateral_px: 0.8,
            disparity_step_px: 0.0625,
            baseline_m: 0.05,
            grazing_start_deg: 65.0,
            grazing_max_deg: 82.0,
            edge_dropout: 0.3,
            edge_jump: 0.02,
            shiny_cone_deg: 22.0,
            shiny_dropout: 0.1,
            range: [0.3, 4.0],
            flying_pixels: 0.15,
            speckle: 0.01,
            scale_error: 0.0,
        }
    }

    /// A time-of-flight sensor (Kinect v2-like): small, nearly depth-independent noise, no
    /// projector shadow, many flying pixels at edges, some dropouts on dark and shiny parts.
    pub const fn tof() -> Self {
        NoiseModel {
            axial: [0.0015, 0.0005, 0.5],
            axial_angle_term: false,
            lateral_px: 0.4,
            disparity_step_px: 0.0,
            baseline_m: 0.0,
            grazing_start_deg: 75.0,
            grazing_max_deg: 88.0,
            edge_dropout: 0.05,
            edge_jump: 0.03,
            shiny_cone_deg: 12.0,
            shiny_dropout: 0.05,
            range: [0.4, 4.5],
            flying_pixels: 0.4,
            speckle: 0.003,
            scale_error: 0.0,
        }
    }

    /// Ideal depth: no noise, no dropouts, no shadows, no quantisation.
    pub const fn exact() -> Self {
        NoiseModel {
            axial: [0.0, 0.0, 0.0],
            axial_angle_term: false,
            lateral_px: 0.0,
            disparity_step_px: 0.0,
            baseline_m: 0.0,
            grazing_start_deg: 90.0,
            grazing_max_deg: 90.0,
            edge_dropout: 0.0,
            edge_jump: 1.0,
            shiny_cone_deg: 0.0,
            shiny_dropout: 0.0,
            range: [0.0, f32::INFINITY],
            flying_pixels: 0.0,
            speckle: 0.0,
            scale_error: 0.0,
        }
    }

    /// Axial σ at depth `z` and incidence angle `theta` (radians).
    pub fn axial_sigma(&self, z: f32, theta: f32) -> f32 {
        let [a, b, z0] = self.axial;
        let mut s = a + b * (z - z0) * (z - z0);
        if self.axial_angle_term {
            let t = theta.min(1.45);
            s += 0.0001 / z.max(1e-3).sqrt() * t * t / ((std::f32::consts::FRAC_PI_2 - t).powi(2));
        }
        s
    }
}

impl Default for NoiseModel {
    fn default() -> Self {
        NoiseModel::kinect()
    }
}

/// Something the camera can see: a model at a pose, with the label its pixels get.
#[derive(Clone, Debug)]
pub struct RenderItem {
    /// The model (geometry, BVH, surfaces).
    pub model: Arc<ObjectModel>,
    /// World-from-model.
    pub pose: Pose,
    /// Label of its pixels (mOSD convention: table 1, objects 20, 30, …).
    pub label: u32,
}

/// One rendered image.
#[derive(Clone, Debug)]
pub struct Frame {
    /// Width, pixels.
    pub width: usize,
    /// Height, pixels.
    pub height: usize,
    /// Measured depth (camera z) per pixel, NaN where the sensor returns nothing.
    pub depth: Vec<f32>,
    /// Label of what each ray hit (0 where it hit nothing), before dropouts.
    pub hit_label: Vec<u32>,
    /// Colour camera image (registered to depth).
    pub rgb: Vec<Rgba>,
}

impl Frame {
    /// The organized cloud a real sensor would write, with labels in mOSD's convention (0 for
    /// every invalid pixel, the hit label otherwise).
    pub fn to_cloud(&self, k: &Intrinsics) -> Cloud {
        let mut pts = Vec::with_capacity(self.depth.len());
        for v in 0..self.height {
            for u in 0..self.width {
                let z = self.depth[v * self.width + u];
                pts.push([
                    (u as f32 - k.cx) * z / k.fx,
                    (v as f32 - k.cy) * z / k.fy,
                    z,
                ]);
            }
        }
        let mut cloud = Cloud::organized(self.width, self.height, pts);
        let labels = (0..cloud.len())
            .map(|i| {
                if cloud.is_valid(i) {
                    self.hit_label[i]
                } else {
                    0
                }
            })
            .collect();
        cloud.set_labels(labels);
        cloud.set_rgba(self.rgb.clone(), RgbStorage::FloatRgb);
        cloud
    }
}

/// Where an item can appear in the image: per image row, the span of columns covered by its
/// silhouette (the convex hull of its projected vertices, grown by [`SPAN_MARGIN_PX`] to
/// cover lateral jitter), and the depths it spans.
#[derive(Clone, Debug)]
struct ScreenBox {
    /// Per row `[u0, u1]`; `u0 > u1` where the item is absent.
    rows: Vec<[f32; 2]>,
    /// Camera-frame depth range.
    z: [f32; 2],
}

/// Margin around silhouettes, pixels (about four σ of the default lateral jitter).
const SPAN_MARGIN_PX: f32 = 3.0;

impl ScreenBox {
    fn span(&self, v: usize) -> [f32; 2] {
        self.rows[v]
    }
}

fn screen_box(item: &RenderItem, cam: &Camera) -> ScreenBox {
    let k = &cam.intrinsics;
    let h = k.height;
    let mut pts: Vec<[f32; 2]> = Vec::with_capacity(item.model.mesh.vertices.len());
    let mut z = [f32::INFINITY, 0.0f32];
    let corners;
    // Exact boxes have 8 corners; meshes use their vertices.
    let verts: &[[f32; 3]] = match item.model.exact_box {
        Some((lo, hi)) => {
            corners = (0..8)
                .map(|c| {
                    [
                        if c & 1 == 0 { lo[0] } else { hi[0] },
                        if c & 2 == 0 { lo[1] } else { hi[1] },
                        if c & 4 == 0 { lo[2] } else { hi[2] },
                    ]
                })
                .collect::<Vec<_>>();
            &corners
        }
        None => &item.model.mesh.vertices,
    };
    let world_from_cam_inv = cam.pose.inverse() * item.pose;
    for v in verts {
        let q = world_from_cam_inv.transform_point(Vec3::from_array(*v));
        if q.z < 1e-3 {
            // Part of it is behind the camera: test it everywhere.
            return ScreenBox {
                rows: vec![[f32::NEG_INFINITY, f32::INFINITY]; h],
                z: [0.0, f32::INFINITY],
            };
        }
        pts.push([k.fx * q.x / q.z + k.cx, k.fy * q.y / q.z + k.cy]);
        z = [z[0].min(q.z), z[1].max(q.z)];
    }
    let hull = convex_hull_2d(pts);
    let mut rows = vec![[f32::INFINITY, f32::NEG_INFINITY]; h];
    let vmin = hull.iter().map(|p| p[1]).fold(f32::INFINITY, f32::min);
    let vmax = hull.iter().map(|p| p[1]).fold(f32::NEG_INFINITY, f32::max);
    let r0 = (vmin - SPAN_MARGIN_PX).floor().max(0.0) as usize;
    let r1 = ((vmax + SPAN_MARGIN_PX).ceil().max(0.0) as usize).min(h.saturating_sub(1));
    for (v, row) in rows.iter_mut().enumerate().take(r1 + 1).skip(r0) {
        // The hull's extent over the band of rows [v - m, v + m].
        let (y0, y1) = (v as f32 - SPAN_MARGIN_PX, v as f32 + SPAN_MARGIN_PX);
        let mut span = [f32::INFINITY, f32::NEG_INFINITY];
        let n = hull.len();
        for i in 0..n {
            let (a, b) = (hull[i], hull[(i + 1) % n]);
            // The part of edge a-b inside the band.
            let (lo, hi) = if a[1] <= b[1] { (a, b) } else { (b, a) };
            if hi[1] < y0 || lo[1] > y1 {
                continue;
            }
            let at = |y: f32| {
                if hi[1] - lo[1] < 1e-6 {
                    [lo[0], hi[0]]
                } else {
                    let t = ((y - lo[1]) / (hi[1] - lo[1])).clamp(0.0, 1.0);
                    let x = lo[0] + t * (hi[0] - lo[0]);
                    [x, x]
                }
            };
            for x in at(y0.max(lo[1])).into_iter().chain(at(y1.min(hi[1]))) {
                span = [span[0].min(x), span[1].max(x)];
            }
        }
        if span[0] <= span[1] {
            *row = [span[0] - SPAN_MARGIN_PX, span[1] + SPAN_MARGIN_PX];
        }
    }
    ScreenBox { rows, z }
}

/// Andrew's monotone chain; returns the hull counter-clockwise (any orientation would do).
fn convex_hull_2d(mut p: Vec<[f32; 2]>) -> Vec<[f32; 2]> {
    p.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let cross = |o: [f32; 2], a: [f32; 2], b: [f32; 2]| {
        (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    };
    let mut hull: Vec<[f32; 2]> = Vec::with_capacity(p.len() * 2);
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &[f32; 2]>> = if pass == 0 {
            Box::new(p.iter())
        } else {
            Box::new(p.iter().rev())
        };
        for &q in iter {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], q) <= 0.0
            {
                hull.pop();
            }
            hull.push(q);
        }
        hull.pop();
    }
    hull
}

/// A hit in an item's frame: time of impact, normal, triangle.
type LocalHit = (f32, Vec3, u32);

/// Slab test against an axis-aligned box; the normal is that of the entry face.
fn cast_box(lo: [f32; 3], hi: [f32; 3], o: Vec3, d: Vec3, limit: f32) -> Option<LocalHit> {
    let (o, d) = (o.to_array(), d.to_array());
    let (mut t0, mut t1, mut axis) = (f32::NEG_INFINITY, f32::INFINITY, 0);
    for k in 0..3 {
        let inv = 1.0 / d[k];
        let (a, b) = ((lo[k] - o[k]) * inv, (hi[k] - o[k]) * inv);
        let (near, far) = if a < b { (a, b) } else { (b, a) };
        if near > t0 {
            t0 = near;
            axis = k;
        }
        t1 = t1.min(far);
    }
    if !(t0 <= t1 && t0 > 0.0 && t0 < limit) {
        return None;
    }
    let mut n = [0.0; 3];
    n[axis] = -d[axis].signum();
    Some((t0, Vec3::from_array(n), 0))
}

/// How primary rays find their triangles; all give the same hits. `Fast` tests the triangles
/// binned under the ray's image point (`raybins`) for meshes wholly in front of the camera,
/// and parry's BVH with its SIMD node test otherwise; `SimdBvh` always the latter; `Scalar`
/// is parry's `cast_local_ray_and_get_normal` (scalar node tests), the reference the tests
/// compare with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Traversal {
    Fast,
    #[cfg_attr(not(test), allow(dead_code))]
    SimdBvh,
    #[cfg_attr(not(test), allow(dead_code))]
    Scalar,
}

/// Per-frame aids of [`Traversal::Fast`]: each item's triangles binned in the camera's image
/// (`None` where an item is a box or not wholly in front of the camera). Shadow rays keep
/// parry's BVH: binning in the projector's image too cost more per frame than it saved.
struct Accel {
    camera: Vec<Option<TriBins>>,
}

impl Accel {
    fn new(items: &[RenderItem], camera: &Camera) -> Accel {
        let k = camera.intrinsics;
        Accel {
            camera: items
                .par_iter()
                .map(|it| match it.model.exact_box {
                    Some(_) => None,
                    None => TriBins::build(&it.model.shape, &it.pose, &camera.pose, &k),
                })
                .collect(),
        }
    }
}

/// A ray against one item, in the item's frame. `o` is the camera origin in that frame
/// (the same for every pixel, so computed once per frame).
/// `bins`, when given, are the item's triangles binned in the camera image, and `(u, v)` the
/// ray's image point.
fn cast_item(
    it: &RenderItem,
    o: Vec3,
    dir: Vec3,
    limit: f32,
    traversal: Traversal,
    bins: Option<&TriBins>,
    (u, v): (f32, f32),
) -> Option<LocalHit> {
    if let Some(bins) = bins {
        // The ray is moved into the item's frame only if a triangle lies under (u, v).
        let ray = || Ray::new(o, it.pose.inverse_transform_vector(dir));
        return bins.cast(&it.model.shape, ray, u, v, limit);
    }
    let d = it.pose.inverse_transform_vector(dir);
    if let Some((lo, hi)) = it.model.exact_box {
        return cast_box(lo, hi, o, d, limit);
    }
    let ray = Ray::new(o, d);
    match traversal {
        Traversal::Scalar => {
            let hit = it
                .model
                .shape
                .cast_local_ray_and_get_normal(&ray, limit, true)?;
            Some((hit.time_of_impact, hit.normal, hit.subshape))
        }
        Traversal::Fast | Traversal::SimdBvh => {
            let (tri, _) = CompositeShapeRef(&*it.model.shape).cast_local_ray(&ray, limit, true)?;
            // The same triangle test the scalar traversal ends with: same time and normal.
            let hit = it
                .model
                .shape
                .triangle(tri)
                .cast_local_ray_and_get_normal(&ray, limit, true)?;
            Some((hit.time_of_impact, hit.normal, tri))
        }
    }
}

/// The nearest hit among `order` (items sorted by nearest depth; `dir` has camera-z 1, so time
/// of impact is depth and the search stops at the first item that starts beyond the best hit).
#[allow(clippy::too_many_arguments)]
fn cast(
    items: &[RenderItem],
    boxes: &[ScreenBox],
    accel: Option<&Accel>,
    local_origin: &[Vec3],
    order: &[usize],
    row: usize,
    (u, v): (f32, f32),
    dir: Vec3,
    traversal: Traversal,
) -> Option<(usize, f32, Vec3, u32)> {
    let mut best: Option<(usize, f32, Vec3, u32)> = None;
    let mut limit = f32::MAX;
    for &i in order {
        let b = &boxes[i];
        if b.z[0] > limit {
            break;
        }
        let span = b.span(row);
        if u < span[0] || u > span[1] {
            continue;
        }
        let it = &items[i];
        let bins = accel.and_then(|a| a.camera[i].as_ref());
        if let Some((t, n, tri)) =
            cast_item(it, local_origin[i], dir, limit, traversal, bins, (u, v))
        {
            limit = t;
            best = Some((i, t, it.pose.rotation * n, tri));
        }
    }
    best
}

/// Whether an item blocks the segment `origin + t·dir`, t in (0, max_toi).
fn blocks(it: &RenderItem, origin: Vec3, dir: Vec3, max_toi: f32) -> bool {
    let o = it.pose.inverse_transform_point(origin);
    let d = it.pose.inverse_transform_vector(dir);
    if let Some((lo, hi)) = it.model.exact_box {
        return cast_box(lo, hi, o, d, max_toi).is_some();
    }
    it.model
        .shape
        .intersects_local_ray(&Ray::new(o, d), max_toi)
}

/// Whether the pattern from a projector at camera-frame (`b`, 0, 0) reaches camera-frame point
/// `pc` (world `p`). The segment's image is the row through `pc`, running towards +u for
/// b > 0; an item can block it only where that part of the row overlaps its screen box at
/// the depths the item spans.
fn shadowed(
    items: &[RenderItem],
    boxes: &[ScreenBox],
    row_items: &[usize],
    row: usize,
    k: &Intrinsics,
    b: f32,
    pc: Vec3,
    p: Vec3,
    projector: Vec3,
) -> bool {
    let to_proj = projector - p;
    let len = to_proj.length();
    let start = p + to_proj * (1.5e-3 / len);
    let max_toi = 1.0 - 2e-3 / len;
    let u_at = |s: f32| k.fx * (pc.x + s * (b - pc.x)) / (pc.z * (1.0 - s)) + k.cx;
    // The segment's image starts at p's pixel and runs away from it towards the projector's
    // side (u_at is monotonic in s, increasing for b > 0): items wholly on the other side of
    // p's pixel (with a margin far above rounding) cannot overlap it.
    let u_p = u_at(0.0);
    row_items.iter().any(|&i| {
        let bx = &boxes[i];
        if bx.z[0] >= pc.z {
            return false;
        }
        let span = bx.span(row);
        if (b > 0.0 && span[1] < u_p - 1e-2) || (b < 0.0 && span[0] > u_p + 1e-2) {
            return false;
        }
        let s0 = (1.0 - bx.z[1] / pc.z).max(0.0);
        let s1 = 1.0 - bx.z[0] / pc.z;
        let (ua, ub) = if s1 >= 1.0 {
            (
                u_at(s0),
                if b > 0.0 {
                    f32::INFINITY
                } else {
                    f32::NEG_INFINITY
                },
            )
        } else {
            (u_at(s0), u_at(s1))
        };
        let (lo, hi) = if ua <= ub { (ua, ub) } else { (ub, ua) };
        if !(hi >= span[0] && lo <= span[1]) {
            return false;
        }
        blocks(&items[i], start, to_proj, max_toi)
    })
}

/// What the ray of one pixel found, before image-wide post-processing.
#[derive(Clone, Copy)]
struct Sample {
    depth: f32,
    label: u32,
    rgb: Rgba,
}

/// Render what `camera` sees of `items` with `noise`; the same `seed` gives the same frame.
pub fn render(items: &[RenderItem], camera: &Camera, noise: &NoiseModel, seed: u64) -> Frame {
    render_with(items, camera, noise, seed, Traversal::Fast)
}

fn render_with(
    items: &[RenderItem],
    camera: &Camera,
    noise: &NoiseModel,
    seed: u64,
    traversal: Traversal,
) -> Frame {
    let k = camera.intrinsics;
    let boxes: Vec<ScreenBox> = items.iter().map(|it| screen_box(it, camera)).collect();
    let origin = camera.pose.translation;
    let local_origin: Vec<Vec3> = items
        .iter()
        .map(|it| it.pose.inverse_transform_point(origin))
        .collect();
    let rot = camera.pose.rotation;
    let projector = camera
        .pose
        .transform_point(Vec3::new(noise.baseline_m, 0.0, 0.0));
    let accel = (traversal == Traversal::Fast).then(|| Accel::new(items, camera));
    let light = origin;
    let grazing_start = noise.grazing_start_deg.to_radians();
    let grazing_max = noise.grazing_max_deg.to_radians();
    let cos_shiny = noise.shiny_cone_deg.to_radians().cos();
    let bf = noise.baseline_m.abs().max(1e-3) * k.fx;

    let mut samples = vec![
        Sample {
            depth: f32::NAN,
            label: 0,
            rgb: Rgba::rgb(0, 0, 0),
        };
        k.width * k.height
    ];
    samples
        .par_chunks_mut(k.width)
        .enumerate()
        .for_each(|(row, out)| {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            rng.set_stream(row as u64);
            let mut in_row: Vec<usize> = (0..items.len())
                .filter(|&i| {
                    let s = boxes[i].span(row);
                    s[0] <= s[1]
                })
                .collect();
            in_row.sort_by(|&a, &b| boxes[a].z[0].total_cmp(&boxes[b].z[0]));
            for (col, s) in out.iter_mut().enumerate() {
                let (ju, jv) = if noise.lateral_px > 0.0 {
                    let a: f32 = rng.sample(StandardNormal);
                    let b: f32 = rng.sample(StandardNormal);
                    (a * noise.lateral_px, b * noise.lateral_px)
                } else {
                    (0.0, 0.0)
                };
                let uf = col as f32 + ju;
                let d_cam = Vec3::new((uf - k.cx) / k.fx, (row as f32 + jv - k.cy) / k.fy, 1.0);
                let dir = rot * d_cam;
                let Some((item, toi, normal, tri)) = cast(
                    items,
                    &boxes,
                    accel.as_ref(),
                    &local_origin,
                    &in_row,
                    row,
                    (uf, row as f32 + jv),
                    dir,
                    traversal,
                ) else {
                    continue;
                };
                let it = &items[item];
                let p = origin + dir * toi;
                let to_cam = (origin - p).normalize();
                let n = normal.normalize();
                let cos_i = n.dot(to_cam).abs();
                let theta = cos_i.clamp(0.0, 1.0).acos();
                let part = it.model.mesh.part.get(tri as usize).copied().unwrap_or(0) as usize;
                let surface = it.model.surfaces[part.min(it.model.surfaces.len() - 1)];
                let shade = 0.35 + 0.65 * n.dot((light - p).normalize()).abs();
                let albedo = surface.rgb.map(|c| (c as f32 * shade).min(255.0) as u8);
                s.rgb = Rgba::rgb(albedo[0], albedo[1], albedo[2]);
                s.label = it.label;
                // The ray's camera-frame depth is its time of impact (d_cam has z = 1).
                let z_true = toi;
                let mut keep = z_true >= noise.range[0] && z_true <= noise.range[1];
                // Grazing incidence: the pattern smears and returns fade out.
                if keep && theta > grazing_start {
                    let f = ((theta - grazing_start) / (grazing_max - grazing_start).max(1e-6))
                        .clamp(0.0, 1.0);
                    keep = rng.random::<f32>() >= f;
                }
                // Specular surfaces mirror the pattern away, and saturate where they mirror
                // the projector into the camera.
                if keep && surface.shiny {
                    let to_proj = (projector - p).normalize();
                    let half = (to_proj + to_cam).normalize();
                    keep =
                        n.dot(half).abs() < cos_shiny && rng.random::<f32>() >= noise.shiny_dropout;
                }
                // Projector shadow: the pattern must reach the point.
                if keep && noise.baseline_m != 0.0 {
                    let to_proj = projector - p;
                    keep = n.dot(to_proj) * n.dot(to_cam) > 0.0
                        && !shadowed(
                            items,
                            &boxes,
                            &in_row,
                            row,
                            &k,
                            noise.baseline_m,
                            d_cam * toi,
                            p,
                            projector,
                        );
                }
                if !keep {
                    continue;
                }
                // Axial noise and quantisation live in the disparity domain, as in the sensor.
                let mut disparity = bf / z_true;
                let sigma = noise.axial_sigma(z_true, theta);
                if sigma > 0.0 {
                    let g: f32 = rng.sample(StandardNormal);
                    disparity += g * sigma * disparity * disparity / bf;
                }
                if noise.disparity_step_px > 0.0 {
                    disparity =
                        (disparity / noise.disparity_step_px).round() * noise.disparity_step_px;
                }
                s.depth = if disparity > 0.0 {
                    bf / disparity
                } else {
                    f32::NAN
                };
                if sigma == 0.0 && noise.disparity_step_px == 0.0 {
                    s.depth = z_true;
                }
            }
        });
    let mut frame = Frame {
        width: k.width,
        height: k.height,
        depth: samples.iter().map(|s| s.depth).collect(),
        hit_label: samples.iter().map(|s| s.label).collect(),
        rgb: samples.iter().map(|s| s.rgb).collect(),
    };
    if noise.flying_pixels > 0.0 {
        fly_edges(&mut frame, noise, seed);
    }
    if noise.edge_dropout > 0.0 {
        drop_edges(&mut frame, noise, seed);
    }
    if noise.speckle > 0.0 {
        speckle(&mut frame, noise.speckle, seed);
    }
    if noise.scale_error != 0.0 {
        let s = 1.0 + noise.scale_error;
        frame.depth.iter_mut().for_each(|z| *z *= s);
    }
    frame
}

/// A pixel whose right or lower neighbour lies across a depth jump returns, with probability
/// `flying_pixels`, a depth drawn between the two sides (the return mixes both surfaces).
fn fly_edges(frame: &mut Frame, noise: &NoiseModel, seed: u64) {
    let (w, h) = (frame.width, frame.height);
    let d = frame.depth.clone();
    frame
        .depth
        .par_chunks_mut(w)
        .enumerate()
        .for_each(|(v, out)| {
            let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0xf1e5_0f1e);
            rng.set_stream(v as u64);
            for (u, px) in out.iter_mut().enumerate() {
                let z = d[v * w + u];
                if !z.is_finite() {
                    continue;
                }
                let across = [(1usize, 0usize), (0, 1)].iter().find_map(|&(du, dv)| {
                    let (uu, vv) = (u + du, v + dv);
                    if uu >= w || vv >= h {
                        return None;
                    }
                    let zn = d[vv * w + uu];
                    (zn.is_finite() && (zn - z).abs() > noise.edge_jump * z).then_some(zn)
                });
                if let Some(zn) = across
                    && rng.random::<f32>() < noise.flying_pixels
                {
                    let t: f32 = rng.random_range(0.1..0.9);
                    *px = z + t * (zn - z);
                }
            }
        });
}

/// Lose 3 × 3 blobs of pixels centred on a random `rate` of the pixels.
fn speckle(frame: &mut Frame, rate: f32, seed: u64) {
    let (w, h) = (frame.width, frame.height);
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5bec_71e5);
    let n = (rate * (w * h) as f32 / 9.0).round() as usize;
    for _ in 0..n {
        let (u, v) = (rng.random_range(0..w), rng.random_range(0..h));
        for vv in v.saturating_sub(1)..(v + 2).min(h) {
            for uu in u.saturating_sub(1)..(u + 2).min(w) {
                frame.depth[vv * w + uu] = f32::NAN;
            }
        }
    }
}

/// Block matching fails where a window straddles a depth jump: lose some pixels on both sides.
fn drop_edges(frame: &mut Frame, noise: &NoiseModel, seed: u64) {
    let (w, h) = (frame.width, frame.height);
    let d = frame.depth.clone();
    frame
        .depth
        .par_chunks_mut(w)
        .enumerate()
        .for_each(|(v, out)| {
            let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0xed6e_d6e0);
            rng.set_stream(v as u64);
            for (u, px) in out.iter_mut().enumerate() {
                let z = d[v * w + u];
                if !z.is_finite() {
                    continue;
                }
                let jump = [(0i64, 1i64), (1, 0), (0, -1), (-1, 0)]
                    .iter()
                    .any(|&(du, dv)| {
                        let (uu, vv) = (u as i64 + du, v as i64 + dv);
                        if uu < 0 || vv < 0 || uu >= w as i64 || vv >= h as i64 {
                            return false;
                        }
                        let zn = d[vv as usize * w + uu as usize];
                        // A neighbour lost to a shadow or a miss counts as a discontinuity too, so
                        // holes grow a ragged rim as in real images.
                        !zn.is_finite() || (zn - z).abs() > noise.edge_jump * z
                    });
                if jump && rng.random::<f32>() < noise.edge_dropout {
                    *px = f32::NAN;
                }
            }
        });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::{Arrangement, SceneSpec, Status, World};

    /// The fast traversals render exactly what the scalar reference renders: the same depth
    /// bits, labels and colours, for exact depth and for the full Kinect model (whose random
    /// draws depend on every hit's normal, so a different normal would show).
    #[test]
    fn fast_traversals_render_the_reference_image() {
        let lib: Vec<Arc<ObjectModel>> = crate::procedural::library(3, 1)
            .unwrap()
            .into_iter()
            .map(Arc::new)
            .collect();
        let spec = SceneSpec {
            objects: 14,
            arrangement: Arrangement::Cluttered,
            edge_clutter: true,
            ..SceneSpec::default()
        };
        let (world, _) = World::new(spec, &lib, 3).unwrap();
        let cam = world.default_camera();
        let items: Vec<RenderItem> = world
            .objects()
            .iter()
            .filter(|o| o.status == Status::OnTable)
            .map(|o| RenderItem {
                model: o.model.clone(),
                pose: o.pose,
                label: o.label(),
            })
            .collect();
        assert!(items.len() >= 10);
        for noise in [NoiseModel::exact(), NoiseModel::kinect()] {
            let b = render_with(&items, &cam, &noise, 11, Traversal::Scalar);
            let hits = b.hit_label.iter().filter(|&&l| l != 0).count();
            assert!(hits > 10_000, "the objects fill part of the image");
            for fast in [Traversal::Fast, Traversal::SimdBvh] {
                let a = render_with(&items, &cam, &noise, 11, fast);
                // A ray through the shared edge of two triangles of one face hits both; the
                // two intersections can round to depths one ulp apart, and which triangle a
                // traversal meets first is a tie (seen once, on a box's face, in 300 000
                // pixels). Everywhere else the bits are equal.
                let off: Vec<(f32, f32)> = a
                    .depth
                    .iter()
                    .zip(&b.depth)
                    .filter(|(x, y)| x.to_bits() != y.to_bits())
                    .map(|(x, y)| (*x, *y))
                    .collect();
                assert!(
                    off.len() <= hits / 10_000
                        && off
                            .iter()
                            .all(|(x, y)| (x - y).abs() <= 4.0 * f32::EPSILON * y.abs()),
                    "{fast:?}: depth differs at {} pixels: {:?}",
                    off.len(),
                    &off[..off.len().min(5)]
                );
                assert_eq!(a.hit_label, b.hit_label, "{fast:?}");
                // Two triangles of different surfaces (a bottle's cap and neck, say) can both hold a
                // ray's hit at the same time of impact, exactly on their shared edge; which
                // one a traversal reports first is a tie. Depths and labels above agree, so a
                // colour may differ only at such ties: a few pixels.
                let ties = a.rgb.iter().zip(&b.rgb).filter(|(x, y)| x != y).count();
                assert!(
                    ties <= hits / 10_000,
                    "{fast:?}: colour differs at {ties} pixels"
                );
            }
        }
    }
}
