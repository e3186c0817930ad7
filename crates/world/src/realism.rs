//! Realism measures of a labelled organized cloud (mOSD's label convention), computed the same
//! way on real and simulated scenes so they can be compared side by side: table-plane residual
//! versus depth, invalid pixels on the table and at object edges, and point density on objects
//! at equal distance.

use gpsort_cloud::mosd::{MosdLabel, decode};
use gpsort_cloud::{Cloud, KdTree, Neighbour};

/// Depth bins for the per-depth measures, metres: `[lo, hi)`.
pub const DEPTH_BINS: [(f32, f32); 6] = [
    (0.5, 0.7),
    (0.7, 0.9),
    (0.9, 1.1),
    (1.1, 1.3),
    (1.3, 1.5),
    (1.5, 2.0),
];

/// Pixels within this many pixels of an object (and not on it) count as its edge band.
pub const EDGE_BAND_PX: usize = 3;
/// Radius of the density neighbourhood, metres.
pub const DENSITY_RADIUS: f32 = 0.01;

/// A per-depth statistic.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct DepthBin {
    /// Bin start, metres.
    pub lo: f32,
    /// Bin end, metres.
    pub hi: f32,
    /// Samples in the bin.
    pub n: usize,
    /// The statistic (NaN with no samples).
    pub value: f64,
}

/// The realism measures of one cloud.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Realism {
    /// RMS distance (m) of table points to the table's least-squares plane, per depth bin.
    pub table_residual: Vec<DepthBin>,
    /// Fraction of invalid pixels inside the table's image region, away from objects.
    pub table_invalid: f64,
    /// Fraction of invalid pixels in the band of [`EDGE_BAND_PX`] pixels around objects.
    pub edge_invalid: f64,
    /// Mean number of same-object neighbours within [`DENSITY_RADIUS`] of an object point,
    /// per depth bin.
    pub object_density: Vec<DepthBin>,
}

fn is_table(l: u32) -> bool {
    decode(l) == MosdLabel::Table
}

fn is_object(l: u32) -> bool {
    matches!(decode(l), MosdLabel::Object(_))
}

/// Measure a labelled organized cloud. Returns `None` if it is not organized, has no labels,
/// or has fewer than three table points.
pub fn measure(cloud: &Cloud) -> Option<Realism> {
    let labels = cloud.labels()?;
    if !cloud.is_organized() {
        return None;
    }
    let (w, h) = (cloud.width(), cloud.height());
    let table: Vec<[f32; 3]> = cloud
        .valid_points()
        .filter(|(i, _)| is_table(labels[*i]))
        .map(|(_, p)| p)
        .collect();
    if table.len() < 3 {
        return None;
    }
    let (n, d) = fit_plane(&table);
    let mut sums = vec![(0usize, 0f64); DEPTH_BINS.len()];
    for p in &table {
        if let Some(b) = bin_of(p[2]) {
            let r = (n[0] * p[0] as f64 + n[1] * p[1] as f64 + n[2] * p[2] as f64 + d).powi(2);
            sums[b].0 += 1;
            sums[b].1 += r;
        }
    }
    let table_residual = bins(&sums, |n, s| (s / n as f64).sqrt());

    // Object mask, dilated for the edge band; table region from per-row spans of table pixels.
    let object: Vec<bool> = (0..w * h)
        .map(|i| cloud.is_valid(i) && is_object(labels[i]))
        .collect();
    let near = dilate(&object, w, h, EDGE_BAND_PX);
    let far_from_objects = dilate(&object, w, h, 2 * EDGE_BAND_PX + 2);
    let (mut t_all, mut t_bad, mut e_all, mut e_bad) = (0usize, 0usize, 0usize, 0usize);
    for v in 0..h {
        let row = v * w..(v + 1) * w;
        let span: Vec<usize> = row
            .clone()
            .filter(|&i| cloud.is_valid(i) && is_table(labels[i]))
            .collect();
        let (Some(&a), Some(&b)) = (span.first(), span.last()) else {
            continue;
        };
        for i in a..=b {
            let invalid = !cloud.is_valid(i);
            if !far_from_objects[i] {
                t_all += 1;
                t_bad += usize::from(invalid);
            }
        }
        // The edge band is measured wherever the table surrounds the objects.
        for i in a..=b {
            if near[i] && !object[i] {
                e_all += 1;
                e_bad += usize::from(!cloud.is_valid(i));
            }
        }
    }

    // Density on objects: neighbours of the same label within the radius.
    let obj: Vec<(usize, [f32; 3])> = cloud
        .valid_points()
        .filter(|(i, _)| is_object(labels[*i]))
        .collect();
    let mut dens = vec![(0usize, 0f64); DEPTH_BINS.len()];
    if !obj.is_empty() {
        let pts: Vec<[f32; 3]> = obj.iter().map(|(_, p)| *p).collect();
        let tree = KdTree::build(&pts);
        let mut out: Vec<Neighbour> = Vec::new();
        for (i, p) in &obj {
            let Some(b) = bin_of(p[2]) else { continue };
            tree.radius_unsorted(p, DENSITY_RADIUS, &mut out);
            let same = out
                .iter()
                .filter(|nb| decode(labels[obj[nb.index as usize].0]) == decode(labels[*i]))
                .count();
            dens[b].0 += 1;
            dens[b].1 += same as f64;
        }
    }
    Some(Realism {
        table_residual,
        table_invalid: t_bad as f64 / t_all.max(1) as f64,
        edge_invalid: e_bad as f64 / e_all.max(1) as f64,
        object_density: bins(&dens, |n, s| s / n as f64),
    })
}

fn bin_of(z: f32) -> Option<usize> {
    DEPTH_BINS.iter().position(|(lo, hi)| z >= *lo && z < *hi)
}

fn bins(sums: &[(usize, f64)], f: impl Fn(usize, f64) -> f64) -> Vec<DepthBin> {
    DEPTH_BINS
        .iter()
        .zip(sums)
        .map(|(&(lo, hi), &(n, s))| DepthBin {
            lo,
            hi,
            n,
            value: if n == 0 { f64::NAN } else { f(n, s) },
        })
        .collect()
}

/// Least-squares plane through points: unit normal `n` and offset `d` with `n·p + d = 0`.
pub fn fit_plane(points: &[[f32; 3]]) -> ([f64; 3], f64) {
    let n = points.len() as f64;
    let mut c = [0f64; 3];
    for p in points {
        for k in 0..3 {
            c[k] += p[k] as f64 / n;
        }
    }
    let mut m = [[0f64; 3]; 3];
    for p in points {
        let q = [p[0] as f64 - c[0], p[1] as f64 - c[1], p[2] as f64 - c[2]];
        for a in 0..3 {
            for b in 0..3 {
                m[a][b] += q[a] * q[b];
            }
        }
    }
    let normal = smallest_eigenvector(m);
    let d = -(normal[0] * c[0] + normal[1] * c[1] + normal[2] * c[2]);
    (normal, d)
}

/// Eigenvector of the smallest eigenvalue of a symmetric 3×3 matrix (Jacobi rotations).
fn smallest_eigenvector(mut a: [[f64; 3]; 3]) -> [f64; 3] {
    let mut v = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    for _ in 0..50 {
        let (mut p, mut q, mut big) = (0, 1, 0.0);
        for i in 0..3 {
            for j in i + 1..3 {
                if a[i][j].abs() > big {
                    (p, q, big) = (i, j, a[i][j].abs());
                }
            }
        }
        if big < 1e-18 {
            break;
        }
        let theta = 0.5 * (2.0 * a[p][q]).atan2(a[q][q] - a[p][p]);
        let (s, c) = theta.sin_cos();
        for k in 0..3 {
            let (akp, akq) = (a[k][p], a[k][q]);
            a[k][p] = c * akp - s * akq;
            a[k][q] = s * akp + c * akq;
        }
        for k in 0..3 {
            let (apk, aqk) = (a[p][k], a[q][k]);
            a[p][k] = c * apk - s * aqk;
            a[q][k] = s * apk + c * aqk;
        }
        for k in 0..3 {
            let (vkp, vkq) = (v[k][p], v[k][q]);
            v[k][p] = c * vkp - s * vkq;
            v[k][q] = s * vkp + c * vkq;
        }
    }
    let i = (0..3)
        .min_by(|&x, &y| a[x][x].total_cmp(&a[y][y]))
        .unwrap_or(0);
    [v[0][i], v[1][i], v[2][i]]
}

/// Square dilation of a mask by `r` pixels (separable max filter).
fn dilate(mask: &[bool], w: usize, h: usize, r: usize) -> Vec<bool> {
    let mut tmp = vec![false; w * h];
    for v in 0..h {
        let row = &mask[v * w..(v + 1) * w];
        let mut last: Option<usize> = None;
        // Distance to the nearest set pixel along the row, both directions.
        let mut left = vec![usize::MAX; w];
        for u in 0..w {
            if row[u] {
                last = Some(u);
            }
            if let Some(l) = last {
                left[u] = u - l;
            }
        }
        last = None;
        for u in (0..w).rev() {
            if row[u] {
                last = Some(u);
            }
            let d = last.map_or(usize::MAX, |l| l - u).min(left[u]);
            tmp[v * w + u] = d <= r;
        }
    }
    let mut out = vec![false; w * h];
    for u in 0..w {
        let mut last: Option<usize> = None;
        let mut up = vec![usize::MAX; h];
        for v in 0..h {
            if tmp[v * w + u] {
                last = Some(v);
            }
            if let Some(l) = last {
                up[v] = v - l;
            }
        }
        last = None;
        for v in (0..h).rev() {
            if tmp[v * w + u] {
                last = Some(v);
            }
            let d = last.map_or(usize::MAX, |l| l - v).min(up[v]);
            out[v * w + u] = d <= r;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plane_fit_recovers_a_tilted_plane() {
        let n = [0.0f64, 0.6, 0.8];
        let pts: Vec<[f32; 3]> = (0..100)
            .map(|k| {
                let (x, y) = ((k % 10) as f64 * 0.1, (k / 10) as f64 * 0.1);
                // 0.6 y + 0.8 z = 0.5
                [x as f32, y as f32, ((0.5 - 0.6 * y) / 0.8) as f32]
            })
            .collect();
        let (m, d) = fit_plane(&pts);
        let dot = m[0] * n[0] + m[1] * n[1] + m[2] * n[2];
        assert!(dot.abs() > 1.0 - 1e-6, "{m:?}");
        assert!((d.abs() - 0.5).abs() < 1e-5);
    }

    #[test]
    fn dilation_matches_a_brute_force_square() {
        let (w, h) = (9, 7);
        let mut m = vec![false; w * h];
        m[3 * w + 4] = true;
        m[w + 1] = true;
        let d = dilate(&m, w, h, 1);
        for v in 0..h {
            for u in 0..w {
                let want = (0..h).any(|vv| {
                    (0..w).any(|uu| m[vv * w + uu] && uu.abs_diff(u) <= 1 && vv.abs_diff(v) <= 1)
                });
                assert_eq!(d[v * w + u], want, "({u}, {v})");
            }
        }
    }
}
