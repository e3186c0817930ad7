//! Triangles of a mesh binned by where they appear in an image, for rays that all leave one
//! point (the camera's centre, or the projector's).
//!
//! A ray from the eye through image point `(u, v)` can only hit a triangle whose projection
//! contains `(u, v)`. So, per frame, each triangle's projected bounding box (grown by
//! [`BBOX_MARGIN_PX`], far above the rounding of the projection) is entered in every
//! [`TILE_PX`]-pixel tile it overlaps, each tile's list sorted by the triangle's nearest
//! depth. A ray then tests only the triangles of its tile whose box and (grown) projection
//! hold its image point, nearest first, and stops at the first one that starts behind the best hit — with parry's
//! own triangle test, so a hit has the time of impact and normal parry's BVH traversal gives.

use rapier3d::math::{Pose, Vec3};
use rapier3d::parry::query::{Ray, RayCast};
use rapier3d::parry::shape::TriMesh;

use crate::sensor::Intrinsics;

/// Tile size, pixels.
const TILE_PX: f32 = 8.0;
/// Growth of projected boxes, pixels.
const BBOX_MARGIN_PX: f32 = 0.5;
/// Rays beyond the image by up to this many pixels (lateral jitter) still find their tiles.
const IMAGE_MARGIN_PX: f32 = 8.0;
/// Nearest depth a binned mesh may have, metres; a mesh closer to (or behind) the eye is not
/// binned and goes through the BVH.
const MIN_DEPTH_M: f32 = 1e-3;

/// One triangle in one tile.
#[derive(Clone, Copy, Debug)]
struct Entry {
    /// Nearest vertex depth in the eye frame.
    zmin: f32,
    /// Projected box: u range, v range.
    u: [f32; 2],
    v: [f32; 2],
    /// Triangle index in the mesh.
    tri: u32,
}

/// A projected triangle as three edge lines `a·u + b·v + c` (unit normals, pointing inwards):
/// a point is within `BBOX_MARGIN_PX` of the triangle when all three are ≥ −margin. A
/// triangle seen edge-on keeps zero lines (every point passes; its box still filters).
type Edges = [[f32; 3]; 3];

fn edges(p: [[f32; 3]; 3]) -> Edges {
    let area =
        (p[1][0] - p[0][0]) * (p[2][1] - p[0][1]) - (p[2][0] - p[0][0]) * (p[1][1] - p[0][1]);
    let sign = if area >= 0.0 { 1.0 } else { -1.0 };
    let mut out = [[0.0; 3]; 3];
    for i in 0..3 {
        let (a, b) = (p[i], p[(i + 1) % 3]);
        // Inward normal of edge a→b for a counter-clockwise (area > 0) triangle.
        let (nx, ny) = (-(b[1] - a[1]) * sign, (b[0] - a[0]) * sign);
        let len = (nx * nx + ny * ny).sqrt();
        if len.is_nan() || len <= 1e-6 {
            return [[0.0; 3]; 3];
        }
        let (nx, ny) = (nx / len, ny / len);
        out[i] = [nx, ny, -(nx * a[0] + ny * a[1])];
    }
    out
}

#[inline(always)]
fn inside(e: &Edges, u: f32, v: f32) -> bool {
    e.iter()
        .all(|l| l[0] * u + l[1] * v + l[2] >= -BBOX_MARGIN_PX)
}

/// A mesh's triangles binned in the image of one eye.
#[derive(Clone, Debug)]
pub(crate) struct TriBins {
    /// Edge lines of every triangle, by triangle index.
    edges: Vec<Edges>,
    /// Pixel position of tile (0, 0)'s corner.
    origin: [f32; 2],
    /// Tiles across and down.
    nu: usize,
    nv: usize,
    /// `start[t]..start[t + 1]` are tile `t`'s entries (row-major tiles).
    start: Vec<u32>,
    entries: Vec<Entry>,
}

/// A depth bound with slack for the difference between eye-frame and item-frame arithmetic.
#[inline(always)]
fn slack(z: f32) -> f32 {
    z + z * 1e-4 + 1e-4
}

impl TriBins {
    /// Bin `mesh`, posed at `pose` in the world, for an eye at `eye` (world-from-eye; the eye
    /// frame is the optical one, +z forward) with intrinsics `k`. `None` when part of the mesh
    /// is not in front of the eye.
    pub(crate) fn build(mesh: &TriMesh, pose: &Pose, eye: &Pose, k: &Intrinsics) -> Option<Self> {
        let eye_from_item = eye.inverse() * *pose;
        let mut uvz = Vec::with_capacity(mesh.vertices().len());
        for v in mesh.vertices() {
            let q = eye_from_item.transform_point(*v);
            if q.z.is_nan() || q.z < MIN_DEPTH_M {
                return None;
            }
            uvz.push([k.fx * q.x / q.z + k.cx, k.fy * q.y / q.z + k.cy, q.z]);
        }
        let (lo_u, lo_v) = (-IMAGE_MARGIN_PX, -IMAGE_MARGIN_PX);
        let (hi_u, hi_v) = (
            k.width as f32 + IMAGE_MARGIN_PX,
            k.height as f32 + IMAGE_MARGIN_PX,
        );
        // Projected boxes, clipped to the image (plus margin); off-image triangles dropped.
        let mut tris: Vec<Entry> = Vec::with_capacity(mesh.indices().len());
        let mut all_edges = Vec::with_capacity(mesh.indices().len());
        let (mut u0, mut v0, mut u1, mut v1) = (f32::MAX, f32::MAX, f32::MIN, f32::MIN);
        for (t, idx) in mesh.indices().iter().enumerate() {
            let p = idx.map(|i| uvz[i as usize]);
            all_edges.push(edges(p));
            let e = Entry {
                zmin: p[0][2].min(p[1][2]).min(p[2][2]),
                u: [
                    p[0][0].min(p[1][0]).min(p[2][0]) - BBOX_MARGIN_PX,
                    p[0][0].max(p[1][0]).max(p[2][0]) + BBOX_MARGIN_PX,
                ],
                v: [
                    p[0][1].min(p[1][1]).min(p[2][1]) - BBOX_MARGIN_PX,
                    p[0][1].max(p[1][1]).max(p[2][1]) + BBOX_MARGIN_PX,
                ],
                tri: t as u32,
            };
            if !(e.u[1] >= lo_u && e.u[0] <= hi_u && e.v[1] >= lo_v && e.v[0] <= hi_v) {
                continue;
            }
            u0 = u0.min(e.u[0].max(lo_u));
            v0 = v0.min(e.v[0].max(lo_v));
            u1 = u1.max(e.u[1].min(hi_u));
            v1 = v1.max(e.v[1].min(hi_v));
            tris.push(e);
        }
        if tris.is_empty() {
            return Some(TriBins {
                edges: all_edges,
                origin: [0.0, 0.0],
                nu: 0,
                nv: 0,
                start: vec![0],
                entries: Vec::new(),
            });
        }
        // Nearest first: the counting sort below keeps this order within every tile.
        tris.sort_unstable_by(|a, b| a.zmin.total_cmp(&b.zmin).then(a.tri.cmp(&b.tri)));
        let origin = [u0.floor(), v0.floor()];
        let nu = (((u1 - origin[0]) / TILE_PX).floor() as usize) + 1;
        let nv = (((v1 - origin[1]) / TILE_PX).floor() as usize) + 1;
        let tile =
            |x: f32, o: f32, n: usize| (((x - o) / TILE_PX).floor().max(0.0) as usize).min(n - 1);
        let range = |e: &Entry| {
            (
                tile(e.u[0], origin[0], nu)..=tile(e.u[1], origin[0], nu),
                tile(e.v[0], origin[1], nv)..=tile(e.v[1], origin[1], nv),
            )
        };
        // Counting sort into tiles.
        let mut count = vec![0u32; nu * nv + 1];
        for e in &tris {
            let (ru, rv) = range(e);
            for tv in rv {
                for tu in ru.clone() {
                    count[tv * nu + tu + 1] += 1;
                }
            }
        }
        for t in 1..count.len() {
            count[t] += count[t - 1];
        }
        let start = count.clone();
        let mut fill = count;
        let mut entries = vec![tris[0]; start[nu * nv] as usize];
        for e in &tris {
            let (ru, rv) = range(e);
            for tv in rv {
                for tu in ru.clone() {
                    let t = tv * nu + tu;
                    entries[fill[t] as usize] = *e;
                    fill[t] += 1;
                }
            }
        }
        Some(TriBins {
            edges: all_edges,
            origin,
            nu,
            nv,
            start,
            entries,
        })
    }

    /// The entries of the tile holding image point `(u, v)` (empty outside the grid).
    #[inline(always)]
    fn tile(&self, u: f32, v: f32) -> &[Entry] {
        let tu = ((u - self.origin[0]) / TILE_PX).floor();
        let tv = ((v - self.origin[1]) / TILE_PX).floor();
        if !(tu >= 0.0 && tv >= 0.0 && (tu as usize) < self.nu && (tv as usize) < self.nv) {
            return &[];
        }
        let t = tv as usize * self.nu + tu as usize;
        &self.entries[self.start[t] as usize..self.start[t + 1] as usize]
    }

    /// The nearest hit before `limit` of the ray `ray()` (in the mesh's frame) through image
    /// point `(u, v)` of the eye, whose time of impact is its eye-frame depth: time, normal
    /// and triangle, as parry's `cast_local_ray_and_get_normal` on the whole mesh gives them.
    /// The ray is made only if some triangle's projection holds `(u, v)`.
    #[inline(always)]
    pub(crate) fn cast(
        &self,
        mesh: &TriMesh,
        ray: impl FnOnce() -> Ray,
        u: f32,
        v: f32,
        limit: f32,
    ) -> Option<(f32, Vec3, u32)> {
        let mut best = None;
        let mut lim = limit;
        let mut ray = Some(ray);
        let mut made: Option<Ray> = None;
        for e in self.tile(u, v) {
            if e.zmin > slack(lim) {
                break;
            }
            if u < e.u[0]
                || u > e.u[1]
                || v < e.v[0]
                || v > e.v[1]
                || !inside(&self.edges[e.tri as usize], u, v)
            {
                continue;
            }
            let r = match made {
                Some(ref r) => r,
                None => made.insert(ray.take().expect("made once")()),
            };
            if let Some(hit) = mesh
                .triangle(e.tri)
                .cast_local_ray_and_get_normal(r, lim, true)
                && hit.time_of_impact < lim
            {
                lim = hit.time_of_impact;
                best = Some((hit.time_of_impact, hit.normal, e.tri));
            }
        }
        best
    }
}
