//! Giving the candidate points that ended in no segment to the segment next to them.
//!
//! The convexity split leaves pieces behind: crease pixels, strips of blended normals along a
//! rim, the inside of a mug seen through its opening in a few small patches. Pieces smaller
//! than `min_fragment` that touch no segment closely enough are dropped, and in clutter they
//! add up to a few percent of every object's points (holes in the segments, lost recall).
//! Each left-over candidate pixel goes to the segment of the nearest pixel within
//! [`REACH_PX`] on the grid that is also within three times the convexity tolerance in 3-D;
//! one pass, judged on the segments as they were, so nothing grows across a gap by chaining.

use gpsort_cloud::Cloud;

use crate::convex::ConvexParams;
use crate::geom::dist2;

/// How far on the grid a left-over pixel looks for a segment, pixels.
const REACH_PX: isize = 3;

/// Absorb left-over candidates; clusters stay ordered by decreasing size.
pub(crate) fn absorb_leftovers(
    cloud: &Cloud,
    candidate: &[bool],
    mut clusters: Vec<Vec<u32>>,
    params: &ConvexParams,
) -> Vec<Vec<u32>> {
    if clusters.is_empty() {
        return clusters;
    }
    let (w, h) = (cloud.width() as isize, cloud.height() as isize);
    let xyz = cloud.xyz_raw();
    let seg_of = crate::cluster::segment_of_point(cloud.len(), &clusters);
    let r = REACH_PX;
    let mut gained: Vec<(u32, u32)> = Vec::new();
    for row in crate::cluster::masked_rows(candidate, w as usize) {
        let row = row as isize;
        for col in 0..w {
            let i = (row * w + col) as usize;
            if !candidate[i] || seg_of[i] != u32::MAX || !cloud.is_valid(i) {
                continue;
            }
            let t = 3.0 * (params.tolerance + params.tolerance_per_m2 * xyz[i][2] * xyz[i][2]);
            // Nearest on the grid (squared pixel distance), then in 3-D.
            let mut best: Option<(isize, f32, u32)> = None;
            for dr in -r..=r {
                for dc in -r..=r {
                    let (rr, cc) = (row + dr, col + dc);
                    if rr < 0 || cc < 0 || rr >= h || cc >= w {
                        continue;
                    }
                    let j = (rr * w + cc) as usize;
                    let s = seg_of[j];
                    if s == u32::MAX {
                        continue;
                    }
                    let d = dist2(xyz[i], xyz[j]);
                    let key = (dr * dr + dc * dc, d, s);
                    if d <= t * t && best.is_none_or(|b| (key.0, key.1) < (b.0, b.1)) {
                        best = Some(key);
                    }
                }
            }
            if let Some((_, _, s)) = best {
                gained.push((s, i as u32));
            }
        }
    }
    for (s, i) in gained {
        clusters[s as usize].push(i);
    }
    for c in &mut clusters {
        c.sort_unstable();
    }
    clusters.sort_by_key(|c| (std::cmp::Reverse(c.len()), c[0]));
    clusters
}
