//! Joining the parts of an object that a nearer object cuts in two.
//!
//! A box behind a can shows as a left and a right part: geometrically two segments, one object.
//! Two segments A and B are joined when, on the image line between their pixel centroids,
//! the last pixel of A and the first pixel of B are separated only by pixels of other objects
//! (or holes) that are all nearer to the sensor than both ends — an occluder, not table — and
//! A and B reach the same height above the table (the same top, cut). Two different objects
//! of equal height behind one occluder would also be joined: that is the price of the rule.

use gpsort_cloud::Cloud;

use crate::cluster::DisjointSets;
use crate::hull::TableFrame;
use crate::segmentation::LABEL_TABLE;

/// Tops of the two parts agree within this, metres.
const SAME_TOP: f32 = 0.02;
/// The occluder is at least this much nearer than both ends, metres.
const IN_FRONT: f32 = 0.01;
/// Largest 3-D gap bridged, metres.
const MAX_GAP: f32 = 0.3;

#[derive(Clone, Copy, PartialEq, Eq)]
enum Pixel {
    Seg(u32),
    Table,
    Hole,
}

/// Join occluded parts; clusters stay ordered by decreasing size.
pub(crate) fn merge_occluded(
    cloud: &Cloud,
    clusters: Vec<Vec<u32>>,
    labels: &[u32],
    frame: &TableFrame,
) -> Vec<Vec<u32>> {
    let k = clusters.len();
    if k < 2 || !cloud.is_organized() {
        return clusters;
    }
    let (w, h) = (cloud.width(), cloud.height());
    let xyz = cloud.xyz_raw();
    let seg_of = crate::cluster::segment_of_point(cloud.len(), &clusters);
    let class = |i: usize| {
        if seg_of[i] != u32::MAX {
            Pixel::Seg(seg_of[i])
        } else if labels[i] == LABEL_TABLE {
            Pixel::Table
        } else {
            Pixel::Hole
        }
    };
    let centre: Vec<(f32, f32)> = clusters
        .iter()
        .map(|c| {
            let (mut r, mut q) = (0f64, 0f64);
            for &i in c {
                r += (i as usize / w) as f64;
                q += (i as usize % w) as f64;
            }
            let n = c.len() as f64;
            ((r / n) as f32, (q / n) as f32)
        })
        .collect();
    let top: Vec<f32> = clusters
        .iter()
        .map(|c| {
            c.iter()
                .map(|&i| frame.to_local(xyz[i as usize])[2])
                .fold(f32::NEG_INFINITY, f32::max)
        })
        .collect();
    let mut sets = DisjointSets::new(k);
    for a in 0..k {
        for b in a + 1..k {
            if (top[a] - top[b]).abs() > SAME_TOP {
                continue;
            }
            // Walk the line from A's centre to B's, one pixel at a time.
            let (r0, c0) = centre[a];
            let (r1, c1) = centre[b];
            let steps = (r1 - r0).abs().max((c1 - c0).abs()).ceil() as usize;
            if steps < 2 {
                continue;
            }
            let line: Vec<usize> = (0..=steps)
                .map(|s| {
                    let t = s as f32 / steps as f32;
                    let r = (r0 + t * (r1 - r0)).round().clamp(0.0, (h - 1) as f32) as usize;
                    let c = (c0 + t * (c1 - c0)).round().clamp(0.0, (w - 1) as f32) as usize;
                    r * w + c
                })
                .collect();
            let Some(first_b) = line.iter().position(|&i| class(i) == Pixel::Seg(b as u32)) else {
                continue;
            };
            let Some(last_a) = line[..first_b]
                .iter()
                .rposition(|&i| class(i) == Pixel::Seg(a as u32))
            else {
                continue;
            };
            let (pa, pb) = (xyz[line[last_a]], xyz[line[first_b]]);
            if crate::geom::dist2(pa, pb) > MAX_GAP * MAX_GAP {
                continue;
            }
            let nearest_end = pa[2].min(pb[2]);
            let gap = &line[last_a + 1..first_b];
            let mut occluded = false;
            let ok = gap.iter().all(|&i| match class(i) {
                Pixel::Table => false,
                Pixel::Hole => true,
                Pixel::Seg(s) => {
                    let front = xyz[i][2] < nearest_end - IN_FRONT;
                    occluded |= front;
                    front && s != a as u32 && s != b as u32
                }
            });
            if ok && occluded {
                tracing::debug!(a, b, "joining the parts of an occluded object");
                sets.union(a as u32, b as u32);
            }
        }
    }
    crate::cluster::join(clusters, &mut sets)
}
