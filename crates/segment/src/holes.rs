//! Joining the parts of an object that a band of missing depth cuts in two.
//!
//! Depth sensors lose dark, shiny and steep surfaces: a black band round a white mug, a
//! glossy label, the grazing strip where a wall turns away. The lost pixels split the object
//! in the image, and the convexity split sees two segments that never touch. Two segments A
//! and B are joined when many image lines (rows and columns) cross from A to B through
//! nothing but lost pixels, and on each such line the surface plausibly continues: the 3-D gap
//! between the last pixel of A and the first of B is no longer than the missing pixels would
//! span on the two surfaces, measured by the spacing of A's and of B's own pixels along the
//! line just before and after (so the slant of the surface and the range are accounted for
//! without intrinsics).
//!
//! Two different objects meet across holes too — the shadow strip between touching objects
//! in a heap —, and there a surface rarely continues: some lines cross with a depth jump, and
//! the two segments also touch directly, where the convexity split chose to cut. So the join
//! needs many continuing lines and almost no evidence against it: at most one line in ten
//! with a jump, and at most one direct contact per ten continuing lines. And a band runs
//! across a part of one object along most of its width, where two objects side by side share
//! a shadow along a stretch of their outlines only: the continuing lines must number 0.75 ×
//! the square root of the smaller segment's pixel count. Measurements: `docs/segment.md`.

use gpsort_cloud::Cloud;

use crate::cluster::DisjointSets;
use crate::geom::dist2;

/// Longest run of lost pixels bridged on a line.
const MAX_HOLE_PX: usize = 24;
/// Pixels of a segment's own run used to measure its spacing along a line.
const SPACING_PX: usize = 4;
/// The 3-D gap may exceed what the lost pixels would span by this factor ...
const SLACK: f32 = 1.5;
/// ... plus this much (metres), for sensor noise at the two ends.
const NOISE: f32 = 0.005;
/// Fewest continuing lines for a join.
const MIN_LINES: usize = 10;
/// Lines with a depth jump, and direct contacts, may each be at most this share of the
/// continuing lines.
const MAX_AGAINST: f32 = 0.1;
/// The continuing lines must number at least this times the square root of the smaller
/// segment's pixel count (its width, were it square): a band of lost depth runs across a part
/// of an object along most of its width, where two objects side by side share a shadow along
/// a stretch of their outlines.
const MIN_ACROSS: f32 = 0.75;

/// What the lines between two segments say.
#[derive(Default, Clone, Copy)]
struct Evidence {
    /// Lines on which the surface continues across the hole.
    continuing: usize,
    /// Crossings through a hole with a depth jump.
    jumps: usize,
    /// Pixel pairs where the two touch directly (4-neighbours).
    contacts: usize,
}

impl Evidence {
    /// Whether the evidence joins two segments, the smaller of `smaller` pixels.
    fn joins(&self, smaller: usize) -> bool {
        let lines = self.continuing as f32;
        let most = MAX_AGAINST * lines;
        self.continuing >= MIN_LINES
            && lines >= MIN_ACROSS * (smaller as f32).sqrt()
            && self.jumps as f32 <= most
            && self.contacts as f32 <= most
    }
}

/// One image line of pixel indices (a row or a column).
struct Line<'a> {
    pixels: &'a [usize],
}

/// Join segments separated only by lost depth; clusters stay ordered by decreasing size.
pub(crate) fn merge_across_holes(cloud: &Cloud, clusters: Vec<Vec<u32>>) -> Vec<Vec<u32>> {
    let k = clusters.len();
    if k < 2 || !cloud.is_organized() {
        return clusters;
    }
    let (w, h) = (cloud.width(), cloud.height());
    let xyz = cloud.xyz_raw();
    let seg_of = crate::cluster::segment_of_point(cloud.len(), &clusters);
    let mut evidence: std::collections::BTreeMap<(u32, u32), Evidence> = Default::default();
    let pair = |a: u32, b: u32| (a.min(b), a.max(b));
    let rows = (0..h).map(|r| (r * w..(r + 1) * w).collect::<Vec<usize>>());
    let cols = (0..w).map(|c| (0..h).map(|r| r * w + c).collect::<Vec<usize>>());
    for pixels in rows.chain(cols) {
        let line = Line { pixels: &pixels };
        let mut seen: Vec<(u32, u32)> = Vec::new();
        for crossing in line.crossings(&seg_of, cloud) {
            let e = evidence.entry(pair(crossing.a, crossing.b)).or_default();
            match crossing.kind {
                Crossing::Touch => e.contacts += 1,
                Crossing::Hole { gap, spacing } => {
                    let (pa, pb) = (xyz[crossing.from], xyz[crossing.to]);
                    let reach = SLACK * gap as f32 * spacing + NOISE;
                    if dist2(pa, pb) <= reach * reach {
                        // A line counts once per pair, however often it crosses.
                        let key = pair(crossing.a, crossing.b);
                        if !seen.contains(&key) {
                            seen.push(key);
                            e.continuing += 1;
                        }
                    } else {
                        e.jumps += 1;
                    }
                }
            }
        }
    }
    let mut sets = DisjointSets::new(k);
    for (&(a, b), e) in &evidence {
        let smaller = clusters[a as usize].len().min(clusters[b as usize].len());
        if e.joins(smaller) {
            tracing::debug!(
                a,
                b,
                lines = e.continuing,
                "joining two parts of an object across lost depth"
            );
            sets.union(a, b);
        }
    }
    crate::cluster::join(clusters, &mut sets)
}

/// How a line passes from segment `a` to segment `b`.
struct Step {
    a: u32,
    b: u32,
    /// The last pixel of `a` and the first of `b`.
    from: usize,
    to: usize,
    kind: Crossing,
}

enum Crossing {
    /// Neighbouring pixels.
    Touch,
    /// Through `gap` pixel steps of lost depth; `spacing` is the mean distance between
    /// neighbouring pixels of the two segments along the line next to the hole, metres.
    Hole { gap: usize, spacing: f32 },
}

impl Line<'_> {
    /// Every place where the line passes from one segment to another, directly or through
    /// lost pixels only (a table or unsegmented valid pixel in between is no crossing).
    fn crossings(&self, seg_of: &[u32], cloud: &Cloud) -> Vec<Step> {
        let p = self.pixels;
        let mut out = Vec::new();
        let mut last: Option<usize> = None; // position of the last segment pixel
        for (j, &i) in p.iter().enumerate() {
            let s = seg_of[i];
            if s == u32::MAX {
                if cloud.is_valid(i) {
                    last = None; // something real lies between: no bridge across it
                }
                continue;
            }
            if let Some(l) = last {
                let a = seg_of[p[l]];
                let gap = j - l;
                if a != s && gap == 1 {
                    out.push(Step {
                        a,
                        b: s,
                        from: p[l],
                        to: i,
                        kind: Crossing::Touch,
                    });
                } else if a != s && gap <= MAX_HOLE_PX + 1 {
                    let spacing = match (
                        self.spacing(l, -1, seg_of, cloud),
                        self.spacing(j, 1, seg_of, cloud),
                    ) {
                        (Some(x), Some(y)) => Some(0.5 * (x + y)),
                        _ => None,
                    };
                    if let Some(spacing) = spacing {
                        out.push(Step {
                            a,
                            b: s,
                            from: p[l],
                            to: i,
                            kind: Crossing::Hole { gap, spacing },
                        });
                    }
                }
            }
            last = Some(j);
        }
        out
    }

    /// Mean distance between neighbouring pixels of the run of `start`'s segment that goes
    /// from `start` in direction `dir` (up to [`SPACING_PX`] steps), or `None` for a run of
    /// one pixel.
    fn spacing(&self, start: usize, dir: isize, seg_of: &[u32], cloud: &Cloud) -> Option<f32> {
        let p = self.pixels;
        let s = seg_of[p[start]];
        let mut end = start;
        for m in 1..=SPACING_PX {
            let j = start as isize + dir * m as isize;
            if j < 0 || j as usize >= p.len() || seg_of[p[j as usize]] != s {
                break;
            }
            end = j as usize;
        }
        let steps = start.abs_diff(end);
        (steps > 0).then(|| {
            let xyz = cloud.xyz_raw();
            dist2(xyz[p[start]], xyz[p[end]]).sqrt() / steps as f32
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const W: usize = 120;

    /// A 120 × 120 pinhole view (f = 525 px) of surfaces at the depths `depth(row, col)` (NaN:
    /// lost), and the clusters `seg(row, col)` says (None: in no segment).
    fn scene(
        depth: impl Fn(usize, usize) -> f32,
        seg: impl Fn(usize, usize) -> Option<usize>,
    ) -> (Cloud, Vec<Vec<u32>>) {
        let mut pts = Vec::new();
        let mut clusters: Vec<Vec<u32>> = Vec::new();
        for r in 0..W {
            for c in 0..W {
                let z = depth(r, c);
                pts.push([
                    (c as f32 - 60.0) / 525.0 * z,
                    (r as f32 - 60.0) / 525.0 * z,
                    z,
                ]);
                if z.is_finite()
                    && let Some(s) = seg(r, c)
                {
                    if clusters.len() <= s {
                        clusters.resize(s + 1, Vec::new());
                    }
                    clusters[s].push((r * W + c) as u32);
                }
            }
        }
        (Cloud::organized(W, W, pts), clusters)
    }

    /// Rows 50–55 of columns 30–89 lost; above them segment 0, below segment 1.
    fn banded(r: usize, c: usize) -> Option<usize> {
        ((30..90).contains(&c)).then_some(if r < 50 { 0 } else { 1 })
    }

    fn lost_band(r: usize, c: usize, z: f32) -> f32 {
        if (50..56).contains(&r) && (30..90).contains(&c) {
            f32::NAN
        } else {
            z
        }
    }

    #[test]
    fn a_surface_cut_by_a_band_of_lost_depth_is_one_segment() {
        let (cloud, clusters) = scene(|r, c| lost_band(r, c, 1.0), banded);
        let n = clusters.iter().map(Vec::len).sum::<usize>();
        let merged = merge_across_holes(&cloud, clusters);
        assert_eq!(merged.len(), 1);
        assert_eq!(merged[0].len(), n);
        // Slanted away from the sensor (a wall seen from above): still one.
        let slanted = |r: usize, c: usize| lost_band(r, c, 0.8 + 0.006 * r as f32);
        let (cloud, clusters) = scene(slanted, banded);
        assert_eq!(merge_across_holes(&cloud, clusters).len(), 1);
    }

    #[test]
    fn a_depth_jump_a_direct_seam_or_table_between_keep_two_segments() {
        // The lower part 10 cm further away: another object behind.
        let jump = |r: usize, c: usize| lost_band(r, c, if r < 50 { 1.0 } else { 1.1 });
        let (cloud, clusters) = scene(jump, banded);
        assert_eq!(merge_across_holes(&cloud, clusters).len(), 2);
        // The band is lost over columns 30–89 only; over columns 90–109 the two segments touch
        // directly: the convexity split cut there, so the holes do not undo it.
        let seam = |r: usize, c: usize| ((30..110).contains(&c)).then_some((r >= 53) as usize);
        let (cloud, clusters) = scene(|r, c| lost_band(r, c, 1.0), seam);
        assert_eq!(merge_across_holes(&cloud, clusters).len(), 2);
        // Valid pixels of no segment (table) between them: nothing to bridge.
        let table = |r: usize, c: usize| banded(r, c).filter(|_| !(48..58).contains(&r));
        let (cloud, clusters) = scene(|_, _| 1.0, table);
        assert_eq!(merge_across_holes(&cloud, clusters).len(), 2);
    }
}
