//! Splitting touching and stacked objects by local convexity, in the spirit of LCCP (Stein et
//! al., "Object Partitioning using Local Convexity", CVPR 2014), at the level of neighbouring
//! points rather than supervoxels.
//!
//! Two neighbouring points `p`, `q` with normals `n_p`, `n_q` (towards the sensor) join when
//! they are close (a depth-dependent distance, since Kinect samples get sparser with range)
//! and the surface between them is flat (normals within `flat_angle_deg`) or convex:
//! `(n_p − n_q) · (p − q) > 0`. Household objects are (mostly) convex, so their faces meet at
//! convex edges, while the seam where a box stands on another, or leans against it, is
//! concave: the test cuts there, where Euclidean clustering sees one blob. A single noisy
//! pair cannot split an object — its faces stay joined through the many other pairs — so a cut
//! happens only along a whole concave seam. Pieces smaller than `min_fragment` points (edges,
//! points without a normal) are then absorbed by the neighbouring segment they touch most.

use gpsort_cloud::{Cloud, KdTree, Neighbour, Normals, Point};
use serde::Serialize;

use crate::cluster::{DisjointSets, collect_clusters, forward_neighbours, masked_rows};
use crate::geom::{dist2, dot, norm, sub};

/// Convexity segmentation settings.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ConvexParams {
    /// Neighbour distance bound at the sensor, metres: `tolerance + tolerance_per_m2 · z²`.
    pub tolerance: f32,
    /// Growth of the distance bound with squared range (Kinect's depth noise and spacing).
    pub tolerance_per_m2: f32,
    /// Neighbours whose normals differ by less than this join whatever the convexity.
    pub flat_angle_deg: f32,
    /// Segments smaller than this are absorbed by the neighbour they touch most.
    pub min_fragment: usize,
    /// Organized clouds: a pixel lies on a concave crease when the normals `crease_offset_px`
    /// pixels to either side of it (along a row, a column or a diagonal) differ by more than
    /// this and meet concavely. Crease pixels join nothing; they are absorbed afterwards.
    /// Comparing normals a window apart sees the crease sharply, where neighbouring normals
    /// (whose windows overlap) change by a few degrees a pixel.
    pub crease_angle_deg: f32,
    /// Half the baseline of the crease test, pixels.
    pub crease_offset_px: usize,
    /// Range, metres, beyond which `flat_angle_deg` and `crease_angle_deg` grow in proportion
    /// to the depth. A normal from a fixed pixel window spans a patch ∝ z while a depth
    /// camera's noise grows ∝ z², so its angular noise grows ∝ z: with fixed angles, objects at
    /// 1.5 m (PCL's milk scene: the casters of a chair behind the table, 300–500 points each)
    /// fell apart into two pieces along noise "creases" that do not exist nearer.
    pub angle_range_m: f32,
}

impl Default for ConvexParams {
    fn default() -> Self {
        ConvexParams {
            tolerance: 0.004,
            tolerance_per_m2: 0.006,
            flat_angle_deg: 10.0,
            min_fragment: 150,
            crease_angle_deg: 25.0,
            crease_offset_px: 3,
            angle_range_m: 1.0,
        }
    }
}

impl ConvexParams {
    fn tolerance_at(&self, p: Point) -> f32 {
        self.tolerance + self.tolerance_per_m2 * p[2] * p[2]
    }
}

/// The cosine of an angle threshold at a range (see [`ConvexParams::angle_range_m`]): that of
/// `deg` up to `range`, then that of `deg · z / range` (below 89°), tabulated every centimetre
/// (0.1° at most between steps) because the joining test asks for it once per neighbour pair.
struct AngleAt {
    near: f32,
    range: f32,
    far: Vec<f32>,
}

/// Step of the table, metres.
const ANGLE_STEP_M: f32 = 0.01;
/// The table reaches this range; beyond it the last entry holds.
const ANGLE_TABLE_TO_M: f32 = 6.0;

impl AngleAt {
    fn new(deg: f32, range: f32) -> Self {
        let at = |z: f32| (deg * z / range).min(89.0).to_radians().cos();
        let far = if range > 0.0 && range < ANGLE_TABLE_TO_M {
            let n = ((ANGLE_TABLE_TO_M - range) / ANGLE_STEP_M).ceil() as usize + 1;
            (0..n)
                .map(|i| at(range + i as f32 * ANGLE_STEP_M))
                .collect()
        } else {
            Vec::new()
        };
        AngleAt {
            near: deg.to_radians().cos(),
            range,
            far,
        }
    }

    fn cos(&self, z: f32) -> f32 {
        if z <= self.range || self.far.is_empty() {
            return self.near;
        }
        let i = ((z - self.range) / ANGLE_STEP_M).round() as usize;
        self.far[i.min(self.far.len() - 1)]
    }
}

/// The joining rule between two close neighbours. `None` when either has no normal.
fn convex_or_flat(p: Point, q: Point, np: Point, nq: Point, cos_flat: f32) -> bool {
    if dot(np, nq) >= cos_flat {
        return true;
    }
    let d = sub(p, q);
    let len = norm(d);
    if len <= 0.0 {
        return true;
    }
    dot(sub(np, nq), d) > 0.0
}

/// Edges between neighbours that passed the distance bound: joined (convex or flat) or not.
struct Graph {
    sets: DisjointSets,
    /// Close pairs that did not join, kept to absorb small fragments.
    loose: Vec<(u32, u32)>,
    /// Neighbours a little beyond the distance bound: a fragment that touches nothing else
    /// (a strip of mixed pixels along a silhouette) goes to the segment it is nearly touching.
    far: Vec<(u32, u32)>,
}

impl Graph {
    fn new(n: usize) -> Self {
        Graph {
            sets: DisjointSets::new(n),
            loose: Vec::new(),
            far: Vec::new(),
        }
    }

    fn consider(&mut self, i: usize, j: usize, joins: bool) {
        if joins {
            self.sets.union(i as u32, j as u32);
        } else {
            self.loose.push((i as u32, j as u32));
        }
    }

    /// Absorb every segment smaller than `min_fragment` into the neighbouring segment it has
    /// most loose pairs with (ties to the larger, then the lower root), then those still small
    /// through the far pairs; drop what is still smaller than `min_fragment`, then collect.
    fn finish(
        mut self,
        member: impl Fn(usize) -> bool,
        n: usize,
        min_fragment: usize,
        min: usize,
        max: usize,
    ) -> Vec<Vec<u32>> {
        let loose = std::mem::take(&mut self.loose);
        self.absorb(&loose, min_fragment);
        let far = std::mem::take(&mut self.far);
        self.absorb(&far, min_fragment);
        collect_clusters(&mut self.sets, member, n, min.max(min_fragment), max)
    }

    fn absorb(&mut self, pairs: &[(u32, u32)], min_fragment: usize) {
        // Links from each small segment to its neighbours, counted on the current roots.
        let mut links: Vec<(u32, u32)> = Vec::new();
        for &(a, b) in pairs {
            let (ra, rb) = (self.sets.find(a), self.sets.find(b));
            if ra == rb {
                continue;
            }
            if self.sets.set_size(ra) < min_fragment {
                links.push((ra, rb));
            }
            if self.sets.set_size(rb) < min_fragment {
                links.push((rb, ra));
            }
        }
        links.sort_unstable();
        let sizes: Vec<usize> = links.iter().map(|&(_, b)| self.sets.set_size(b)).collect();
        // For each small root, the neighbour with most links.
        let mut choice: Vec<(u32, u32)> = Vec::new();
        let mut k = 0;
        while k < links.len() {
            let small = links[k].0;
            let mut best: Option<(usize, usize, u32)> = None; // (count, size, root)
            while k < links.len() && links[k].0 == small {
                let other = links[k].1;
                let mut count = 0;
                let size = sizes[k];
                while k < links.len() && links[k] == (small, other) {
                    count += 1;
                    k += 1;
                }
                let better = match best {
                    None => true,
                    Some((c, s, r)) => {
                        (count, size) > (c, s) || ((count, size) == (c, s) && other < r)
                    }
                };
                if better {
                    best = Some((count, size, other));
                }
            }
            if let Some((_, _, other)) = best {
                choice.push((small, other));
            }
        }
        for (small, other) in choice {
            self.sets.union(small, other);
        }
    }
}

/// Segment the points of an organized `cloud` where `mask` is set, with `normals` on the same
/// grid. Returns clusters of cloud indices by decreasing size, within `[min, max]` points.
pub fn organized_convex_segments(
    cloud: &Cloud,
    mask: &[bool],
    normals: &Normals,
    params: &ConvexParams,
    min: usize,
    max: usize,
) -> Vec<Vec<u32>> {
    let (w, h) = (cloud.width(), cloud.height());
    let xyz = cloud.xyz_raw();
    let on = |i: usize| mask[i] && cloud.is_valid(i);
    let flat = AngleAt::new(params.flat_angle_deg, params.angle_range_m);
    let crease = concave_creases(cloud, mask, normals, params);
    let mut graph = Graph::new(cloud.len());
    for row in masked_rows(mask, w) {
        for col in 0..w {
            let i = row * w + col;
            if !on(i) {
                continue;
            }
            let t = params.tolerance_at(xyz[i]);
            for j in forward_neighbours(w, h, row, col) {
                if !on(j) {
                    continue;
                }
                let d2 = dist2(xyz[i], xyz[j]);
                if d2 > t * t {
                    if d2 <= 9.0 * t * t {
                        graph.far.push((i as u32, j as u32));
                    }
                    continue;
                }
                let joins = normals.valid[i]
                    && normals.valid[j]
                    && !crease[i]
                    && !crease[j]
                    && convex_or_flat(
                        xyz[i],
                        xyz[j],
                        normals.normal[i],
                        normals.normal[j],
                        flat.cos(xyz[i][2].max(xyz[j][2])),
                    );
                graph.consider(i, j, joins);
            }
        }
    }
    graph.finish(on, cloud.len(), params.min_fragment, min, max)
}

/// Pixels on concave creases (see [`ConvexParams::crease_angle_deg`]).
fn concave_creases(
    cloud: &Cloud,
    mask: &[bool],
    normals: &Normals,
    params: &ConvexParams,
) -> Vec<bool> {
    let (w, h) = (cloud.width() as isize, cloud.height() as isize);
    let xyz = cloud.xyz_raw();
    let k = params.crease_offset_px as isize;
    let crease_at = AngleAt::new(params.crease_angle_deg, params.angle_range_m);
    let mut crease = vec![false; cloud.len()];
    if k == 0 {
        return crease;
    }
    let ok = |r: isize, c: isize| -> Option<usize> {
        (r >= 0 && c >= 0 && r < h && c < w)
            .then(|| (r * w + c) as usize)
            .filter(|&j| mask[j] && normals.valid[j])
    };
    for r in masked_rows(mask, w as usize) {
        let r = r as isize;
        for c in 0..w {
            let i = (r * w + c) as usize;
            if !mask[i] || !normals.valid[i] {
                continue;
            }
            let tol = 2.0 * k as f32 * params.tolerance_at(xyz[i]);
            let cos_crease = crease_at.cos(xyz[i][2]);
            for (dr, dc) in [(0isize, 1isize), (1, 0), (1, 1), (1, -1)] {
                let (Some(a), Some(b)) = (ok(r - dr * k, c - dc * k), ok(r + dr * k, c + dc * k))
                else {
                    continue;
                };
                let (na, nb) = (normals.normal[a], normals.normal[b]);
                if dot(na, nb) >= cos_crease || dist2(xyz[a], xyz[b]) > tol * tol {
                    continue;
                }
                if dot(sub(na, nb), sub(xyz[a], xyz[b])) < 0.0 {
                    crease[i] = true;
                    break;
                }
            }
        }
    }
    crease
}

/// As [`organized_convex_segments`] for an unorganized point set: neighbours are the points
/// within the distance bound on a kd-tree built on `points`; indices are into `points`.
pub fn convex_segments(
    points: &[Point],
    tree: &KdTree,
    normals: &Normals,
    params: &ConvexParams,
    min: usize,
    max: usize,
) -> Vec<Vec<u32>> {
    let flat = AngleAt::new(params.flat_angle_deg, params.angle_range_m);
    let mut graph = Graph::new(points.len());
    let mut nb: Vec<Neighbour> = Vec::new();
    for (i, &p) in points.iter().enumerate() {
        tree.radius(&p, params.tolerance_at(p), &mut nb);
        for q in &nb {
            let j = q.index as usize;
            if j <= i {
                continue;
            }
            let joins = normals.valid[i]
                && normals.valid[j]
                && convex_or_flat(
                    p,
                    points[j],
                    normals.normal[i],
                    normals.normal[j],
                    flat.cos(p[2].max(points[j][2])),
                );
            graph.consider(i, j, joins);
        }
    }
    graph.finish(|_| true, points.len(), params.min_fragment, min, max)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn angle_thresholds_grow_with_range_beyond_the_reference() {
        let a = AngleAt::new(10.0, 1.0);
        let close = |x: f32, y: f32| (x - y).abs() < 1e-6;
        for z in [0.3, 0.8, 1.0] {
            assert!(close(a.cos(z), 10f32.to_radians().cos()), "z {z}");
        }
        assert!(close(a.cos(1.5), 15f32.to_radians().cos()));
        assert!(close(a.cos(2.0), 20f32.to_radians().cos()));
        // Beyond the table: the last entry; never past 89°.
        assert!(close(a.cos(50.0), 60f32.to_radians().cos()));
        let wide = AngleAt::new(40.0, 1.0);
        assert!(close(wide.cos(3.0), 89f32.to_radians().cos()));
        // A range of 0 switches the growth off.
        assert!(close(
            AngleAt::new(10.0, 0.0).cos(3.0),
            10f32.to_radians().cos()
        ));
    }

    #[test]
    fn convexity_rule_on_a_sphere_and_in_a_bowl() {
        // Outside of a unit sphere (convex): normals are the positions.
        let (p, q) = ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0]);
        assert!(convex_or_flat(p, q, p, q, 0.99));
        // Inside of it (concave): normals point inwards.
        assert!(!convex_or_flat(p, q, p.map(|v| -v), q.map(|v| -v), 0.99));
        // Nearly parallel normals join either way.
        let n = [0.0, 0.0, -1.0];
        let m = crate::geom::normalize([0.05, 0.0, -1.0]).unwrap();
        assert!(convex_or_flat(p, q, n, m, 10f32.to_radians().cos()));
    }
}
