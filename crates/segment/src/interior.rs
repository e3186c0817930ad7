//! Giving the inside of open containers back to them.
//!
//! The convexity test cuts a bowl or a mug at its rim: the outer wall is convex, the inner
//! wall concave, so they come out as two segments, where the object is one. A segment is
//! joined to a bigger neighbour when (1) it touches the neighbour in the image, (2) it does
//! not rise above the neighbour's top (a box stacked on another does), and (3) one of the two
//! is concave as a whole: its normals point towards its own centroid on average (flat faces
//! give about 0, the faces of a box seen from outside a negative value). The concave one is
//! the inside and the other the outer wall; which is bigger depends on the view — from above,
//! a bowl's inside out-sizes its outer wall. When the bigger one is the concave one, the
//! smaller must also stand within its footprint on the table (a bottle lying against a bowl
//! does not). In simulated clutter this halves the bowls left in two pieces (see
//! `docs/segment.md`).
//! A segment much smaller than a neighbour it touches and not above it (a handle, a rim piece)
//! is given to that neighbour too.

use gpsort_cloud::{Cloud, Normals};

use crate::cluster::DisjointSets;
use crate::convex::ConvexParams;
use crate::geom::{dist2, dot, normalize, sub};
use crate::hull::TableFrame;

/// Least mean `n · (centroid − p) / |centroid − p|` of an inside.
const CONCAVITY: f32 = 0.15;
/// Grid contacts needed between an inside and its container.
const CONTACTS: usize = 10;
/// How far an inside may rise above its container's top, metres.
const ABOVE_TOP: f32 = 0.03;
/// Contact window half-width, pixels.
const CONTACT_PX: isize = 3;
/// A segment this much smaller than a neighbour it touches, and not above its top, is an
/// appendage of it (a handle, a rim, a lid) whatever its shape.
const APPENDAGE: f32 = 0.15;
/// A convex part joins a bigger concave segment (its inside) only if its centre is within
/// this fraction of the inside's footprint radius from the inside's centre.
const FOOTPRINT: f32 = 1.0;

/// Where a segment stands on the table: the centroid of its points in the table frame's
/// `(u, v)` and their largest distance from it.
struct Footprint {
    centre: [f32; 2],
    radius: f32,
}

impl Footprint {
    fn of(local: impl Iterator<Item = [f32; 3]> + Clone) -> Footprint {
        let (mut su, mut sv, mut n) = (0f64, 0f64, 0usize);
        for l in local.clone() {
            su += l[0] as f64;
            sv += l[1] as f64;
            n += 1;
        }
        let n = n.max(1) as f64;
        let centre = [(su / n) as f32, (sv / n) as f32];
        let radius = local
            .map(|l| ((l[0] - centre[0]).powi(2) + (l[1] - centre[1]).powi(2)).sqrt())
            .fold(0.0, f32::max);
        Footprint { centre, radius }
    }
}

/// The vertical axis a round surface (a cylinder's or a bowl's wall, inside or out) turns
/// about: the point of the table plane nearest, in least squares, to the lines through each
/// point along its normal projected onto the plane, and the mean distance of the points from
/// it. `None` when the projected normals do not span the plane well (a flat face, a strip).
#[derive(Clone, Copy, Debug)]
struct RoundAxis {
    centre: [f32; 2],
    radius: f32,
}

/// Least smallest eigenvalue of the mean `I − n nᵀ` of the projected normals for an axis: a
/// half cylinder gives 0.5, a quarter 0.18, one flat face 0.
const AXIS_SPREAD: f64 = 0.05;
/// The axes of two walls of one container lie within this fraction of the smaller radius.
const AXIS_MATCH: f32 = 0.35;

impl RoundAxis {
    fn of(
        c: &[u32],
        xyz: &[gpsort_cloud::Point],
        normals: &Normals,
        frame: &TableFrame,
    ) -> Option<RoundAxis> {
        // Σ (I − m mᵀ) and Σ (I − m mᵀ) p over points with a non-vertical normal m in (u, v).
        let (mut a, mut b, mut n) = ([0f64; 3], [0f64; 2], 0usize);
        let mut uv: Vec<[f32; 2]> = Vec::with_capacity(c.len());
        for &i in c {
            let i = i as usize;
            if !normals.valid[i] {
                continue;
            }
            let nn = normals.normal[i];
            let (mu, mv) = (dot(nn, frame.u) as f64, dot(nn, frame.v) as f64);
            let len = (mu * mu + mv * mv).sqrt();
            if len < 0.5 {
                continue;
            }
            let (mu, mv) = (mu / len, mv / len);
            let l = frame.to_local(xyz[i]);
            let (pu, pv) = (l[0] as f64, l[1] as f64);
            let (axx, axy, ayy) = (1.0 - mu * mu, -mu * mv, 1.0 - mv * mv);
            a[0] += axx;
            a[1] += axy;
            a[2] += ayy;
            b[0] += axx * pu + axy * pv;
            b[1] += axy * pu + ayy * pv;
            n += 1;
            uv.push([l[0], l[1]]);
        }
        if n < CONTACTS {
            return None;
        }
        let [axx, axy, ayy] = a.map(|v| v / n as f64);
        let det = axx * ayy - axy * axy;
        let smallest = 0.5 * (axx + ayy) - (0.25 * (axx - ayy).powi(2) + axy * axy).sqrt();
        if smallest < AXIS_SPREAD || det <= 0.0 {
            return None;
        }
        let (bu, bv) = (b[0] / n as f64, b[1] / n as f64);
        let centre = [
            ((ayy * bu - axy * bv) / det) as f32,
            ((axx * bv - axy * bu) / det) as f32,
        ];
        let radius = uv
            .iter()
            .map(|p| ((p[0] - centre[0]).powi(2) + (p[1] - centre[1]).powi(2)).sqrt())
            .sum::<f32>()
            / uv.len() as f32;
        Some(RoundAxis { centre, radius })
    }
}

/// Whether two round walls turn about one axis (the inside and the outside of a container).
fn same_axis(a: Option<RoundAxis>, b: Option<RoundAxis>) -> bool {
    let (Some(a), Some(b)) = (a, b) else {
        return false;
    };
    let d = ((a.centre[0] - b.centre[0]).powi(2) + (a.centre[1] - b.centre[1]).powi(2)).sqrt();
    let (small, big) = (a.radius.min(b.radius), a.radius.max(b.radius));
    d <= AXIS_MATCH * small && big - small <= AXIS_MATCH * big
}

/// Whether `part` stands within `container`'s footprint: the outer wall of a bowl does (its
/// centre lies inside the rim), a bottle lying against the bowl does not.
fn within_footprint(container: &Footprint, part: &Footprint) -> bool {
    let d = ((part.centre[0] - container.centre[0]).powi(2)
        + (part.centre[1] - container.centre[1]).powi(2))
    .sqrt();
    d <= FOOTPRINT * container.radius
}

/// Most passes of [`merge_pass`]: each pass judges the segments as the previous one left them,
/// so a handle cut into pieces joins its mug piece by piece.
const PASSES: usize = 4;

/// Merge inside segments and appendages into their containers, pass after pass until nothing
/// changes; clusters stay ordered by decreasing size.
pub(crate) fn merge_interiors(
    cloud: &Cloud,
    mut clusters: Vec<Vec<u32>>,
    normals: &Normals,
    frame: &TableFrame,
    params: &ConvexParams,
) -> Vec<Vec<u32>> {
    for pass in 0..PASSES {
        let before = clusters.len();
        let rule = if pass == 0 {
            Rule::Containers
        } else {
            Rule::Fragments
        };
        clusters = merge_pass(cloud, clusters, normals, frame, params, rule);
        if clusters.len() == before {
            break;
        }
    }
    clusters
}

/// What a pass of [`merge_pass`] joins.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Rule {
    /// Insides, walls seen through the opening, appendages (the first pass).
    Containers,
    /// Only fragments (see `fragment.rs`) into a segment they touch: after the first pass
    /// has built the containers, the pieces of a handle or rim left over join them.
    Fragments,
}

/// One pass: each segment joins at most one bigger segment, judged on the segments as given.
fn merge_pass(
    cloud: &Cloud,
    clusters: Vec<Vec<u32>>,
    normals: &Normals,
    frame: &TableFrame,
    params: &ConvexParams,
    rule: Rule,
) -> Vec<Vec<u32>> {
    let k = clusters.len();
    if k < 2 {
        return clusters;
    }
    let xyz = cloud.xyz_raw();
    let fragment: Vec<bool> = clusters
        .iter()
        .map(|c| {
            let mut m = crate::geom::Moments::new(xyz[c[0] as usize]);
            for &i in c {
                m.add(xyz[i as usize]);
            }
            crate::fragment::is_fragment(&m)
        })
        .collect();
    // Only fragments can join in a fragment pass: without any, nothing changes.
    if rule == Rule::Fragments && !fragment.iter().any(|&f| f) {
        return clusters;
    }
    let seg_of = crate::cluster::segment_of_point(cloud.len(), &clusters);
    // Top height and concavity of each segment.
    let top: Vec<f32> = clusters
        .iter()
        .map(|c| {
            c.iter()
                .map(|&i| frame.to_local(xyz[i as usize])[2])
                .fold(f32::NEG_INFINITY, f32::max)
        })
        .collect();
    let concavity: Vec<f32> = clusters
        .iter()
        .map(|c| {
            let mut m = crate::geom::Moments::new(xyz[c[0] as usize]);
            for &i in c {
                m.add(xyz[i as usize]);
            }
            let centre = m.mean();
            let (mut sum, mut n) = (0.0f32, 0usize);
            for &i in c {
                let i = i as usize;
                if !normals.valid[i] {
                    continue;
                }
                if let Some(d) = normalize(sub(centre, xyz[i])) {
                    sum += dot(normals.normal[i], d);
                    n += 1;
                }
            }
            if n == 0 { 0.0 } else { sum / n as f32 }
        })
        .collect();
    let footprint: Vec<Footprint> = clusters
        .iter()
        .map(|c| Footprint::of(c.iter().map(|&i| frame.to_local(xyz[i as usize]))))
        .collect();
    let axis: Vec<Option<RoundAxis>> = clusters
        .iter()
        .map(|c| RoundAxis::of(c, xyz, normals, frame))
        .collect();
    // Contacts between segments on the grid: pairs of pixels at most CONTACT_PX apart (a rim
    // or a crease between two segments is a few pixels wide, absorbed by neither).
    let (w, h) = (cloud.width() as isize, cloud.height() as isize);
    let mut contacts = vec![0usize; k * k];
    let r = CONTACT_PX;
    for row in 0..h {
        for col in 0..w {
            let i = (row * w + col) as usize;
            let a = seg_of[i];
            if a == u32::MAX {
                continue;
            }
            let t = 3.0 * (params.tolerance + params.tolerance_per_m2 * xyz[i][2] * xyz[i][2]);
            // Forward half of the window, so that each pair of pixels is seen once.
            for dr in 0..=r {
                for dc in -r..=r {
                    if dr == 0 && dc <= 0 {
                        continue;
                    }
                    let (rr, cc) = (row + dr, col + dc);
                    if rr >= h || cc < 0 || cc >= w {
                        continue;
                    }
                    let j = (rr * w + cc) as usize;
                    let b = seg_of[j];
                    if b != u32::MAX && b != a && dist2(xyz[i], xyz[j]) <= t * t {
                        let (lo, hi) = (a.min(b) as usize, a.max(b) as usize);
                        contacts[lo * k + hi] += 1;
                    }
                }
            }
        }
    }
    if tracing::enabled!(tracing::Level::TRACE) {
        for s in 0..k {
            let best: Vec<(usize, usize)> = (0..k)
                .filter(|&a| a != s)
                .map(|a| (a, contacts[a.min(s) * k + a.max(s)]))
                .filter(|x| x.1 > 0)
                .collect();
            tracing::trace!(
                "segment {s}: {} points, axis {:.3?}, footprint {:.3?} r {:.3}, top {:.3}, concavity {:.3}, contacts {:?}",
                clusters[s].len(),
                axis[s],
                footprint[s].centre,
                footprint[s].radius,
                top[s],
                concavity[s],
                best
            );
        }
    }
    let mut sets = DisjointSets::new(k);
    for b in 1..k {
        let size = clusters[b].len() as f32;
        let best = (0..b)
            .filter(|&a| {
                if rule == Rule::Fragments {
                    return fragment[b]
                        && contacts[a * k + b] >= CONTACTS
                        && top[b] <= top[a] + ABOVE_TOP;
                }
                let part = concavity[b] >= CONCAVITY
                    || (concavity[a] >= CONCAVITY
                        && within_footprint(&footprint[a], &footprint[b]))
                    || size < APPENDAGE * clusters[a].len() as f32;
                let touching =
                    part && contacts[a * k + b] >= CONTACTS && top[b] <= top[a] + ABOVE_TOP;
                touching
                    || ((concavity[a] >= CONCAVITY || concavity[b] >= CONCAVITY)
                        && same_axis(axis[a], axis[b])
                        && (top[b] - top[a]).abs() <= ABOVE_TOP)
            })
            .max_by_key(|&a| (contacts[a * k + b], std::cmp::Reverse(a)));
        if let Some(a) = best {
            tracing::debug!(
                inside = b,
                container = a,
                "merging the inside of a container"
            );
            sets.union(a as u32, b as u32);
        }
    }
    crate::cluster::join(clusters, &mut sets)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::Plane;

    /// Points of a vertical cylinder wall about `(cu, cv)` in a table frame on z = 0 seen from
    /// above, over the azimuths `from..to` (radians), with normals pointing out (`sign` 1) or
    /// in (−1).
    fn wall(c: [f32; 2], r: f32, from: f32, to: f32, sign: f32) -> (Vec<[f32; 3]>, Normals) {
        let mut pts = Vec::new();
        let mut nrm = Vec::new();
        for k in 0..200 {
            let a = from + (to - from) * k as f32 / 199.0;
            for h in 0..5 {
                pts.push([c[0] + r * a.cos(), c[1] + r * a.sin(), 0.01 * h as f32]);
                nrm.push([sign * a.cos(), sign * a.sin(), 0.0]);
            }
        }
        let n = pts.len();
        (
            pts,
            Normals {
                normal: nrm,
                curvature: None,
                valid: vec![true; n],
            },
        )
    }

    fn axis_of(pts: &[[f32; 3]], normals: &Normals) -> Option<RoundAxis> {
        let plane = Plane {
            normal: [0.0, 0.0, 1.0],
            d: 0.0,
        };
        let frame = TableFrame::new(&plane, [0.0; 3]);
        let idx: Vec<u32> = (0..pts.len() as u32).collect();
        RoundAxis::of(&idx, pts, normals, &frame)
    }

    #[test]
    fn the_inside_and_the_outside_of_a_cup_turn_about_one_axis() {
        use std::f32::consts::PI;
        // The near half of the outside, the far half of the inside (wall 4 mm thick).
        let (out_p, out_n) = wall([0.1, 0.2], 0.04, PI, 2.0 * PI, 1.0);
        let (in_p, in_n) = wall([0.1, 0.2], 0.036, 0.2, PI - 0.2, -1.0);
        let (a, b) = (axis_of(&out_p, &out_n), axis_of(&in_p, &in_n));
        let a = a.expect("a half cylinder has an axis");
        assert!((a.centre[0] - 0.1).abs() < 1e-3 && (a.centre[1] - 0.2).abs() < 1e-3);
        assert!((a.radius - 0.04).abs() < 1e-3);
        assert!(same_axis(Some(a), b));
        // A cup standing 5 cm away does not share it, nor does one of half the radius.
        let (other_p, other_n) = wall([0.15, 0.2], 0.04, 0.0, PI, -1.0);
        assert!(!same_axis(Some(a), axis_of(&other_p, &other_n)));
        let (small_p, small_n) = wall([0.1, 0.2], 0.02, 0.0, PI, -1.0);
        assert!(!same_axis(Some(a), axis_of(&small_p, &small_n)));
        // A flat face has no axis.
        let (flat_p, mut flat_n) = wall([0.1, 0.2], 0.04, 0.0, 0.3, 1.0);
        flat_n.normal.iter_mut().for_each(|n| *n = [1.0, 0.0, 0.0]);
        assert!(axis_of(&flat_p, &flat_n).is_none());
    }
}
