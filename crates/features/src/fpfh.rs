//! Fast Point Feature Histograms (Rusu, Blodow, Beetz, ICRA 2009), by default exactly as PCL
//! 1.13's `FPFHEstimation` computes them, and much faster.
//!
//! PCL's rules ([`FpfhVariant::Pcl`]):
//! - neighbours of `p` are the points with squared distance `< r²`, `p` itself included; `k`
//!   is their number;
//! - SPFH(p): for every neighbour `q ≠ p`, the pair features of (p, q) are binned 11 ways each
//!   and every bin hit adds `100 / (k − 1)` (a pair PCL cannot compute, such as a duplicate
//!   point, still counts, in bin 5 of each feature);
//! - FPFH(p) = Σ SPFH(q) / d²(p, q) over the neighbours at non-zero distance — the point's own
//!   SPFH is not added (PCL issue #1757) — then each 11-bin block is rescaled to sum to 100.
//!
//! How it is fast: neighbours come from a grid sorted by cell (contiguous, cache-friendly
//! memory); each unordered pair's features are computed once and binned into both ends (PCL's
//! source/target swap makes the two orders give identical features); per-point bin counts
//! replace float accumulation, and the float sums PCL would have made are rebuilt exactly from
//! the counts; the weighting pass works on 36-float padded rows that vectorise. Both passes
//! run on the rayon thread pool.

use std::time::Instant;

use gpsort_cloud::{Cloud, Normals, Point};
use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::grid::Grid;
use crate::normals::{NormalParams, estimate_normals};
use crate::pair::{BINS, LANES, Lanes, bins_lanes, bins_raw, pair_features_both};

/// Values per FPFH descriptor (three blocks of 11 bins: f1 angle, f2, f3).
pub const FPFH_LEN: usize = 3 * BINS;
/// Row width of the internal SPFH table: 33 padded to a multiple of 4 for SIMD.
const ROW: usize = 36;

/// How the neighbours' SPFH are combined.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum FpfhVariant {
    /// PCL 1.13: Σ SPFH(q)/d², own SPFH not added, each block rescaled to 100.
    #[default]
    Pcl,
    /// The paper's formula: SPFH(p) + (1/k) Σ SPFH(q)/d (distance, not squared), each block then
    /// rescaled to 100 so that all variants share a scale.
    Paper,
    /// Open3D's `compute_fpfh_feature`: PCL's rescaled sum plus the point's own SPFH (each
    /// block sums to 200 where every pair was computable).
    Open3d,
}

impl std::str::FromStr for FpfhVariant {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s.to_ascii_lowercase().as_str() {
            "pcl" => Ok(FpfhVariant::Pcl),
            "paper" | "rusu" => Ok(FpfhVariant::Paper),
            "open3d" | "o3d" => Ok(FpfhVariant::Open3d),
            _ => Err(Error::UnknownVariant(s.to_string())),
        }
    }
}

impl std::fmt::Display for FpfhVariant {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            FpfhVariant::Pcl => "pcl",
            FpfhVariant::Paper => "paper",
            FpfhVariant::Open3d => "open3d",
        })
    }
}

/// Parameters of [`describe`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FpfhParams {
    /// FPFH search radius in metres (PCL's `setRadiusSearch`, a double).
    pub radius: f64,
    /// How neighbours' SPFH are combined.
    pub variant: FpfhVariant,
    /// How to estimate normals when the cloud carries none.
    pub normals: NormalParams,
}

impl FpfhParams {
    /// PCL's FPFH at `radius`, with normals (when needed) by PCA over `radius / 2.5`, the usual
    /// ratio (1 cm normals for 2.5 cm FPFH).
    pub fn new(radius: f64) -> Self {
        FpfhParams {
            radius,
            variant: FpfhVariant::Pcl,
            normals: NormalParams::radius(radius / 2.5),
        }
    }
}

/// Where the time went in one FPFH computation.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FpfhReport {
    /// Points that took part (valid point and valid normal).
    pub points: usize,
    /// Unordered pairs whose features were computed (each serves both its points).
    pub pairs: u64,
    /// Neighbour entries summed in the weighting pass.
    pub neighbours: u64,
    /// Seconds building the grid.
    pub grid_seconds: f64,
    /// Seconds of the SPFH pass (search, pair features, binning, merging counts).
    pub spfh_seconds: f64,
    /// Seconds of the weighting pass (search and the 33-bin weighted sums).
    pub fpfh_seconds: f64,
}

/// One FPFH per point of a cloud, with a validity mask.
#[derive(Clone, Debug, PartialEq)]
pub struct Descriptors {
    /// One histogram per cloud point (zeros where invalid).
    pub values: Vec<[f32; FPFH_LEN]>,
    /// False where the point is invalid, has no normal, or has no neighbour at non-zero
    /// distance (PCL writes zeros there).
    pub valid: Vec<bool>,
    /// Counts and timings of the computation.
    pub report: FpfhReport,
}

impl Descriptors {
    /// Number of entries (= cloud points).
    pub fn len(&self) -> usize {
        self.values.len()
    }

    /// True when there are no entries at all.
    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    /// Number of valid descriptors.
    pub fn valid_count(&self) -> usize {
        self.valid.iter().filter(|&&v| v).count()
    }

    /// The valid descriptors, in point order, as rows.
    pub fn valid_rows(&self) -> impl Iterator<Item = &[f32]> + '_ {
        self.values
            .iter()
            .zip(&self.valid)
            .filter(|(_, v)| **v)
            .map(|(d, _)| &d[..])
    }

    /// The valid descriptors packed into one row-major buffer (`valid_count × 33`).
    pub fn to_flat(&self) -> Vec<f32> {
        self.valid_rows().flatten().copied().collect()
    }
}

/// FPFH of every point of `cloud`: normals from the cloud when it has them, otherwise
/// estimated with `params.normals`.
pub fn describe(cloud: &Cloud, params: &FpfhParams) -> Result<Descriptors> {
    match cloud.normals() {
        Some(n) => fpfh(cloud, n, params.radius, params.variant),
        None => {
            let n = estimate_normals(cloud, &params.normals)?;
            fpfh(cloud, &n, params.radius, params.variant)
        }
    }
}

/// FPFH of every point of `cloud` given its normals. Points that are invalid or have an
/// invalid normal take no part (as in PCL after `removeNaNNormalsFromPointCloud`) and get
/// invalid descriptors.
pub fn fpfh(
    cloud: &Cloud,
    normals: &Normals,
    radius: f64,
    variant: FpfhVariant,
) -> Result<Descriptors> {
    if !(radius > 0.0 && radius.is_finite()) {
        return Err(Error::BadRadius(radius));
    }
    if normals.normal.len() != cloud.len() || normals.valid.len() != cloud.len() {
        return Err(Error::NormalsMismatch {
            normals: normals.normal.len(),
            points: cloud.len(),
        });
    }
    let mut index = Vec::new();
    let mut pts = Vec::new();
    let mut nrm = Vec::new();
    for (i, p) in cloud.valid_points() {
        let n = normals.normal[i];
        if normals.valid[i] && n.iter().all(|v| v.is_finite()) {
            index.push(i);
            pts.push(p);
            nrm.push(n);
        }
    }
    let (dense, dense_valid, report) = fpfh_points(&pts, &nrm, radius, variant);
    let mut values = vec![[0.0f32; FPFH_LEN]; cloud.len()];
    let mut valid = vec![false; cloud.len()];
    for ((&i, d), v) in index.iter().zip(dense).zip(dense_valid) {
        values[i] = d;
        valid[i] = v;
    }
    Ok(Descriptors {
        values,
        valid,
        report,
    })
}

/// Pairs whose later end is kept between the two passes, at most (4 bytes each); beyond this
/// the weighting pass searches again instead.
const KEEP_PAIRS: usize = 64 << 20;

/// A slab of sorted positions `lo..hi` handled by one job, with the range `a..b` its pairs
/// can touch.
#[derive(Clone, Copy)]
struct Slab {
    lo: usize,
    hi: usize,
    a: usize,
    b: usize,
}

fn slabs(grid: &Grid) -> Vec<Slab> {
    let n = grid.len();
    let jobs = (rayon::current_num_threads() * 4).clamp(1, n.max(1));
    let chunk = n.div_ceil(jobs).max(1);
    (0..n.div_ceil(chunk))
        .map(|c| {
            let (lo, hi) = (c * chunk, ((c + 1) * chunk).min(n));
            let (a, b) = grid.reach(lo, hi);
            Slab { lo, hi, a, b }
        })
        .collect()
}

/// What the SPFH pass of one slab produces.
struct SlabCounts {
    bins: Vec<[u32; FPFH_LEN]>,
    k: Vec<u32>,
    /// Later neighbours of each point of the slab (CSR), when kept.
    later: Option<(Vec<u32>, Vec<u32>)>,
    pairs: u64,
}

/// The SPFH pass over one slab: every unordered neighbour pair once, from its lower end, its
/// bins added to both ends. Inlined into a runtime-dispatched caller so the lane arithmetic
/// uses the widest vector unit the CPU has (same IEEE operations, same results).
#[inline(always)]
fn spfh_slab(grid: &Grid, nrm: &[Point], slab: Slab, keep_limit: usize) -> SlabCounts {
    let Slab { lo, hi, a, b } = slab;
    let mut bins = vec![[0u32; FPFH_LEN]; b - a];
    let mut k = vec![0u32; b - a];
    let (mut idx, mut d2) = (Vec::new(), Vec::new());
    let mut lanes = Lanes::default();
    let mut offsets = vec![0u32];
    let mut later: Vec<u32> = Vec::new();
    let mut keep = true;
    let mut pairs = 0u64;
    for s in lo..hi {
        let p = grid.pts[s];
        let np = nrm[s];
        grid.search_after(&p, s + 1, &mut idx, &mut d2);
        let rp = s - a;
        k[rp] += 1 + idx.len() as u32; // itself and every later neighbour
        for batch in idx.chunks(LANES) {
            for (i, &j) in batch.iter().enumerate() {
                let (q, nq) = (&grid.pts[j as usize], &nrm[j as usize]);
                for c in 0..3 {
                    lanes.q[c][i] = q[c];
                    lanes.nq[c][i] = nq[c];
                }
            }
            let (fast, exact) = bins_lanes(&p, &np, &lanes);
            for (i, &j) in batch.iter().enumerate() {
                let j = j as usize;
                let rq = j - a;
                k[rq] += 1;
                let (bp, bq) = if exact[i] {
                    let (pq, qp) = pair_features_both(&p, &np, &grid.pts[j], &nrm[j]);
                    let bp = bins_raw(pq);
                    (bp, if qp == pq { bp } else { bins_raw(qp) })
                } else {
                    let bp = [fast[0][i], fast[1][i], fast[2][i]];
                    (bp, bp)
                };
                for f in 0..3 {
                    bins[rp][f * BINS + bp[f] as usize] += 1;
                    bins[rq][f * BINS + bq[f] as usize] += 1;
                }
            }
        }
        pairs += idx.len() as u64;
        if keep {
            later.extend_from_slice(&idx);
            offsets.push(later.len() as u32);
            if later.len() > keep_limit {
                // Over this slab's share of the memory budget: search again later instead.
                keep = false;
                later = Vec::new();
            }
        }
    }
    SlabCounts {
        bins,
        k,
        later: keep.then_some((offsets, later)),
        pairs,
    }
}

/// [`spfh_slab`] as a job for `pulp`'s runtime dispatch: the whole pass is inlined into a
/// function compiled for the CPU's widest vector unit (same IEEE operations, same results).
struct SpfhJob<'a> {
    grid: &'a Grid,
    nrm: &'a [Point],
    slab: Slab,
    keep_limit: usize,
}

impl pulp::WithSimd for SpfhJob<'_> {
    type Output = SlabCounts;
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _: S) -> SlabCounts {
        spfh_slab(self.grid, self.nrm, self.slab, self.keep_limit)
    }
}

/// [`weight_slab`] as a job for `pulp`'s runtime dispatch.
struct WeightJob<'a> {
    grid: &'a Grid,
    spfh: &'a [[f32; ROW]],
    sums: &'a [[f64; 3]],
    slab: Slab,
    later: Option<&'a (Vec<u32>, Vec<u32>)>,
    variant: FpfhVariant,
}

impl pulp::WithSimd for WeightJob<'_> {
    type Output = SlabSums;
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _: S) -> SlabSums {
        weight_slab(
            self.grid,
            self.spfh,
            self.sums,
            self.slab,
            self.later,
            self.variant,
        )
    }
}

/// SPFH values from counts: PCL adds `100/(k−1)` once per hit in `f32`, so a bin hit `c`
/// times holds the `c`-th partial sum of that constant, which is what is rebuilt here.
/// Also returns each block's sum in `f64` (for the normalisation of the weighting pass).
fn spfh_values(bins: &[[u32; FPFH_LEN]], k: &[u32]) -> (Vec<[f32; ROW]>, Vec<[f64; 3]>) {
    bins.par_iter()
        .zip(k)
        .with_min_len(256)
        .map_init(Vec::new, |table: &mut Vec<f32>, (row, &k)| {
            let mut out = [0.0f32; ROW];
            let mut sums = [0.0f64; 3];
            if k < 2 {
                return (out, sums);
            }
            let incr = 100.0f32 / (k - 1) as f32;
            let max = *row.iter().max().expect("33 bins") as usize;
            table.clear();
            table.push(0.0);
            for c in 1..=max {
                let prev = table[c - 1];
                table.push(prev + incr);
            }
            for f in 0..FPFH_LEN {
                out[f] = table[row[f] as usize];
                sums[f / BINS] += out[f] as f64;
            }
            (out, sums)
        })
        .unzip()
}

/// Weighted neighbour sums of a slab's range: `acc` (36 floats), the block normalisers and
/// the number of neighbours at non-zero distance.
struct SlabSums {
    acc: Vec<[f32; ROW]>,
    total: Vec<[f64; 3]>,
    used: Vec<u32>,
}

/// The weighting pass over one slab: for each pair (p, q) at non-zero distance, SPFH(q)·w
/// goes to p and SPFH(p)·w to q (the weight is symmetric), with `w = 1/d²` (PCL, Open3D) or
/// `1/d` (the paper).
#[inline(always)]
fn weight_slab(
    grid: &Grid,
    spfh: &[[f32; ROW]],
    sums: &[[f64; 3]],
    slab: Slab,
    later: Option<&(Vec<u32>, Vec<u32>)>,
    variant: FpfhVariant,
) -> SlabSums {
    let Slab { lo, hi, a, b } = slab;
    let mut out = SlabSums {
        acc: vec![[0.0; ROW]; b - a],
        total: vec![[0.0; 3]; b - a],
        used: vec![0; b - a],
    };
    let (mut idx, mut d2) = (Vec::new(), Vec::new());
    for s in lo..hi {
        let p = grid.pts[s];
        let js: &[u32] = match later {
            Some((off, list)) => &list[off[s - lo] as usize..off[s - lo + 1] as usize],
            None => {
                grid.search_after(&p, s + 1, &mut idx, &mut d2);
                &idx
            }
        };
        let rp = s - a;
        let (sp, tp) = (spfh[s], sums[s]);
        for &j in js {
            let j = j as usize;
            let q = grid.pts[j];
            let (dx, dy, dz) = (p[0] - q[0], p[1] - q[1], p[2] - q[2]);
            let d = dx * dx + dy * dy + dz * dz;
            if d == 0.0 {
                continue; // duplicates weigh nothing (PCL: `dists[idx] == 0`)
            }
            let w = match variant {
                FpfhVariant::Paper => 1.0 / d.sqrt(),
                _ => 1.0 / d,
            };
            let rq = j - a;
            let (sq, tq) = (spfh[j], &sums[j]);
            // Whole rows by value: lets the 36-wide multiply-adds vectorise.
            let mut acc_p = out.acc[rp];
            for c in 0..ROW {
                acc_p[c] += sq[c] * w;
            }
            out.acc[rp] = acc_p;
            let mut acc_q = out.acc[rq];
            for c in 0..ROW {
                acc_q[c] += sp[c] * w;
            }
            out.acc[rq] = acc_q;
            let wd = w as f64;
            for c in 0..3 {
                out.total[rp][c] += wd * tq[c];
                out.total[rq][c] += wd * tp[c];
            }
            out.used[rp] += 1;
            out.used[rq] += 1;
        }
    }
    out
}

/// The final histogram of one point from its weighted sum.
fn finish(
    variant: FpfhVariant,
    own: &[f32; ROW],
    acc: &[f32; ROW],
    total: &[f64; 3],
    used: u32,
) -> ([f32; FPFH_LEN], bool) {
    let mut out = [0.0f32; FPFH_LEN];
    let valid = used > 0 && total.iter().all(|&t| t != 0.0);
    match variant {
        FpfhVariant::Pcl | FpfhVariant::Open3d => {
            // PCL leaves a zero sum as the factor, so an isolated point is all zeros.
            let factor = total.map(|t| if t != 0.0 { 100.0 / t } else { t });
            for f in 0..FPFH_LEN {
                out[f] = (acc[f] as f64 * factor[f / BINS]) as f32;
            }
            if variant == FpfhVariant::Open3d && used > 0 {
                for f in 0..FPFH_LEN {
                    out[f] += own[f];
                }
            }
        }
        FpfhVariant::Paper => {
            let inv_k = 1.0 / used.max(1) as f64;
            let mut v = [0.0f64; FPFH_LEN];
            let mut block = [0.0f64; 3];
            for f in 0..FPFH_LEN {
                v[f] = own[f] as f64 + acc[f] as f64 * inv_k;
                block[f / BINS] += v[f];
            }
            for f in 0..FPFH_LEN {
                let b = block[f / BINS];
                out[f] = if b != 0.0 {
                    (v[f] * 100.0 / b) as f32
                } else {
                    0.0
                };
            }
        }
    }
    (out, valid)
}

/// FPFH of dense points with normals (all finite), in input order, with validity.
pub(crate) fn fpfh_points(
    pts: &[Point],
    nrm: &[Point],
    radius: f64,
    variant: FpfhVariant,
) -> (Vec<[f32; FPFH_LEN]>, Vec<bool>, FpfhReport) {
    let t0 = Instant::now();
    let grid = Grid::build(pts, radius);
    let n = grid.len();
    let sorted_nrm: Vec<Point> = grid.order.iter().map(|&i| nrm[i as usize]).collect();
    let slabs = slabs(&grid);
    let t1 = Instant::now();

    let keep_limit = KEEP_PAIRS / slabs.len().max(1);
    let counts: Vec<SlabCounts> = slabs
        .par_iter()
        .map(|&slab| {
            pulp::Arch::new().dispatch(SpfhJob {
                grid: &grid,
                nrm: &sorted_nrm,
                slab,
                keep_limit,
            })
        })
        .collect();
    let mut bins = vec![[0u32; FPFH_LEN]; n];
    let mut k = vec![0u32; n];
    let mut pairs = 0;
    for (slab, c) in slabs.iter().zip(&counts) {
        pairs += c.pairs;
        for (t, (row, kk)) in c.bins.iter().zip(&c.k).enumerate() {
            let dst = &mut bins[slab.a + t];
            for f in 0..FPFH_LEN {
                dst[f] += row[f];
            }
            k[slab.a + t] += kk;
        }
    }
    let (spfh, sums) = spfh_values(&bins, &k);
    drop(bins);
    let t2 = Instant::now();

    let partial: Vec<SlabSums> = slabs
        .par_iter()
        .zip(&counts)
        .map(|(&slab, c)| {
            pulp::Arch::new().dispatch(WeightJob {
                grid: &grid,
                spfh: &spfh,
                sums: &sums,
                slab,
                later: c.later.as_ref(),
                variant,
            })
        })
        .collect();
    drop(counts);
    let mut acc = vec![[0.0f32; ROW]; n];
    let mut total = vec![[0.0f64; 3]; n];
    let mut used = vec![0u32; n];
    for (slab, part) in slabs.iter().zip(&partial) {
        for t in 0..part.acc.len() {
            let i = slab.a + t;
            for c in 0..ROW {
                acc[i][c] += part.acc[t][c];
            }
            for c in 0..3 {
                total[i][c] += part.total[t][c];
            }
            used[i] += part.used[t];
        }
    }
    drop(partial);
    let mut values = vec![[0.0f32; FPFH_LEN]; n];
    let mut valid = vec![false; n];
    let mut neighbours = 0u64;
    for s in 0..n {
        let i = grid.order[s] as usize;
        (values[i], valid[i]) = finish(variant, &spfh[s], &acc[s], &total[s], used[s]);
        neighbours += used[s] as u64;
    }
    let t3 = Instant::now();
    let report = FpfhReport {
        points: n,
        pairs,
        neighbours,
        grid_seconds: (t1 - t0).as_secs_f64(),
        spfh_seconds: (t2 - t1).as_secs_f64(),
        fpfh_seconds: (t3 - t2).as_secs_f64(),
    };
    tracing::debug!(?report, "fpfh");
    (values, valid, report)
}
