//! Pruning words before the full product: a provable lower bound of every squared distance,
//! from the codebook's few principal directions.
//!
//! For any `p × n` matrix `P` and any vector `v`, `‖P v‖² ≤ λ_max(P Pᵀ) ‖v‖²`. With `P` the
//! codebook's top [`DIMS`] principal directions (rows, orthonormal up to rounding) and `s2` a
//! proven upper bound of `λ_max(P Pᵀ)` (Gershgorin, ≈ 1), `‖P x − P c‖² / s2` is a lower bound
//! of `‖x − c‖²` for every word `c` — close to it when the words lie near a `p`-dimensional
//! subspace, as FPFH words do (three 11-bin blocks each summing to 100, strongly correlated:
//! 8 directions hold 97.7 % of the 256-word codebook's variance). The bound costs a product
//! over `p` dimensions instead of `n` (8 against 33 for FPFH).
//!
//! The search ([`BlockSearch`]): the bound's estimates for all words (the same blocked kernel
//! as the full product, on the projected vectors); the words whose estimate is at most a
//! little above `t0`, an upper bound of the `m`-th smallest estimate (so at least `m` words),
//! are measured exactly (`f64`, as in `nearest.rs`), and the `m`-th smallest of those
//! distances, `U`, bounds the `m`-th nearest word's from above; then every other word whose
//! estimate is at most [`Pruning::threshold`]`(U)` is measured too. A word among the `m`
//! nearest has exact distance `d ≤ U`, so its estimate is at most that threshold, which adds
//! the rounding of every step (below): no such word is pruned, ties included, and the result
//! is the brute-force `f64` search's.
//!
//! Rounding, with `u = 2⁻²⁴`, `γ_n = n·u / (1 − n·u)`:
//! - the `f64` distance `d` of a word is within a relative `γ⁽⁶⁴⁾_{n+2} < 10⁻¹²` of the exact
//!   `‖x − c‖²`, so `‖P(x − c)‖² ≤ s2 · d · (1 + 10⁻¹²)`;
//! - the descriptor's projection `y = fl(P x)` (`f32` dot products of length `n`) is within
//!   `γ_n ‖P‖_F ‖x‖` of `P x`; a word's `z = fl(P c)` (in `f64`, rounded to `f32`) within
//!   `γ_n ‖P‖_F max‖c‖` of `P c`; so `‖y − z‖ ≤ ‖P(x − c)‖ + e_x + e_c` (both doubled);
//! - the kernel's `f32` estimate of `‖y − z‖²` is within its margin (`nearest.rs`,
//!   `2 γ_{p+3} (‖y‖ + max‖z‖)²`) of it;
//! - the threshold is computed in `f64` and inflated by `2⁻²⁰` before it is rounded to `f32`.

use faer::{Mat, Side};
use pulp::Simd;

use crate::nearest::{
    MAX_M, Products, ROWS, Table, compact_band, dot, exact_d2_simd, keep_nearest, keep_nearest_at,
    measure, mth_bound, smallest_m,
};

/// Principal directions the bound keeps (one `f32` vector on AVX2).
pub(crate) const DIMS: usize = 8;

/// Row stride of the transposed projection (covers one vector of up to 16 lanes).
const PROJ_PAD: usize = 16;

/// Largest share of the words' variance outside the kept directions for which the bound is
/// used; above it the bound is loose and the full product is used instead.
const RESIDUAL_MAX: f64 = 0.1;

/// The projection bound of a codebook.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Pruning {
    /// Descriptor width.
    dim: usize,
    /// `Pᵀ`: `dim × PROJ_PAD`, row `d` holding column `d` of `P`, zero padded.
    proj_t: Vec<f32>,
    /// The projected words `z = fl(P c)`, laid out for the product kernel.
    reduced: Products,
    /// Upper bound of `λ_max(P Pᵀ)`.
    s2: f64,
    /// `‖y − P x‖ ≤ ex · ‖x‖` (doubled).
    ex: f64,
    /// `‖z − P c‖ ≤ ec` for every word (doubled).
    ec: f64,
}

impl Pruning {
    /// The bound for `k × dim` row-major words, or `None` when it would not pay: no more
    /// dimensions or words than [`DIMS`], or more than [`RESIDUAL_MAX`] of the words'
    /// variance outside the top [`DIMS`] principal directions.
    pub(crate) fn new(words: &[f32], dim: usize) -> Option<Pruning> {
        let k = words.len() / dim;
        if dim <= DIMS || k <= DIMS {
            return None;
        }
        let proj = principal_directions(words, dim)?;
        Some(Pruning::from_projection(words, dim, &proj))
    }

    /// The bound for a given `DIMS × dim` projection (rows; any values: the bound holds for
    /// any matrix, it is only tight for orthonormal rows spanning the words).
    pub(crate) fn from_projection(words: &[f32], dim: usize, proj: &[f32]) -> Pruning {
        debug_assert_eq!(proj.len(), DIMS * dim);
        let p64: Vec<f64> = proj.iter().map(|&v| v as f64).collect();
        let row = |i: usize| &p64[i * dim..(i + 1) * dim];
        // λ_max(P Pᵀ) ≤ the largest absolute row sum of P Pᵀ (Gershgorin). The f64 entries
        // are within ~n·2⁻⁵³ of the exact ones; the relative 1e-9 covers that many times.
        let mut gersh = 0.0f64;
        for i in 0..DIMS {
            let s: f64 = (0..DIMS).map(|j| dot64(row(i), row(j)).abs()).sum();
            gersh = gersh.max(s);
        }
        let s2 = gersh * (1.0 + 1e-9);
        let fro = p64.iter().map(|v| v * v).sum::<f64>().sqrt() * (1.0 + 1e-9);
        let u = f32::EPSILON as f64 / 2.0;
        let nu = dim as f64 * u;
        let gamma = nu / (1.0 - nu);
        let ex = 2.0 * gamma * fro;
        let mut max_norm = 0.0f64;
        let mut z = Vec::with_capacity(words.len() / dim * DIMS);
        for c in words.chunks_exact(dim) {
            let c64: Vec<f64> = c.iter().map(|&v| v as f64).collect();
            max_norm = max_norm.max(dot64(&c64, &c64).sqrt());
            z.extend((0..DIMS).map(|i| dot64(row(i), &c64) as f32));
        }
        let ec = ex * max_norm * (1.0 + 1e-9);
        let mut proj_t = vec![0.0f32; dim * PROJ_PAD];
        for i in 0..DIMS {
            for d in 0..dim {
                proj_t[d * PROJ_PAD + i] = proj[i * dim + d];
            }
        }
        Pruning {
            dim,
            proj_t,
            reduced: Products::new(&z, DIMS),
            s2,
            ex,
            ec,
        }
    }

    /// The projected words, for [`Products::estimate`].
    pub(crate) fn reduced(&self) -> &Products {
        &self.reduced
    }

    /// `y = fl(P x)` of a block of [`ROWS`] descriptors (`rows`, row-major; a shorter block is
    /// padded with zeros, in `pad`), into `y` (row `r` at `r · DIMS`). Vectorised over the
    /// directions: one multiply-add per dimension and row.
    #[inline(always)]
    pub(crate) fn project<S: Simd>(
        &self,
        simd: S,
        rows: &[f32],
        pad: &mut Vec<f32>,
        y: &mut [f32; ROWS * DIMS],
    ) {
        let dim = self.dim;
        debug_assert!(rows.len() <= ROWS * dim && rows.len().is_multiple_of(dim));
        // The block dimension-major (`pad[d · ROWS + r]`), a short block padded with zero
        // rows: one slice per dimension, without per-row bounds.
        pad.clear();
        pad.resize(ROWS * dim, 0.0);
        for (r, x) in rows.chunks_exact(dim).enumerate() {
            for (d, &v) in x.iter().enumerate() {
                pad[d * ROWS + r] = v;
            }
        }
        let lanes = S::F32_LANES;
        debug_assert!(lanes <= PROJ_PAD);
        let mut v0 = 0;
        while v0 < DIMS {
            let mut acc = [simd.splat_f32s(0.0); ROWS];
            for (xr, prow) in pad
                .chunks_exact(ROWS)
                .zip(self.proj_t.chunks_exact(PROJ_PAD))
            {
                let (col, _) = S::as_simd_f32s(&prow[v0..v0 + lanes]);
                for (a, &x) in acc.iter_mut().zip(xr) {
                    *a = simd.mul_add_e_f32s(simd.splat_f32s(x), col[0], *a);
                }
            }
            let take = lanes.min(DIMS - v0);
            let mut tmp = [0.0f32; PROJ_PAD];
            for (r, a) in acc.iter().enumerate() {
                S::as_mut_simd_f32s(&mut tmp[..lanes]).0[0] = *a;
                y[r * DIMS + v0..r * DIMS + v0 + take].copy_from_slice(&tmp[..take]);
            }
            v0 += lanes;
        }
    }

    /// The largest estimate (from [`Products::estimate`] on the projections, with error
    /// bound `margin`) a word at exact squared distance at most `u` from `x` (of norm
    /// `xnorm`) can have: words with a larger estimate are farther than `u`. `+∞` or NaN if
    /// the arithmetic overflows.
    #[inline(always)]
    pub(crate) fn threshold(&self, u: f64, xnorm: f64, margin: f32) -> f32 {
        let r = (u * self.s2 * (1.0 + 1e-12)).sqrt() + self.ex * xnorm + self.ec;
        ((r * r + margin as f64) * (1.0 + 1.0 / (1u64 << 20) as f64)) as f32
    }
}

/// Dot product in `f64` (plain: only used to build the bound).
fn dot64(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// The top [`DIMS`] principal directions of the words (rows of a `DIMS × dim` matrix), or
/// `None` if the words vary too little outside them for the bound to pay (see
/// [`RESIDUAL_MAX`]) or the eigensolver fails.
fn principal_directions(words: &[f32], dim: usize) -> Option<Vec<f32>> {
    let k = words.len() / dim;
    let mut mean = vec![0.0f64; dim];
    for c in words.chunks_exact(dim) {
        for (m, &v) in mean.iter_mut().zip(c) {
            *m += v as f64;
        }
    }
    mean.iter_mut().for_each(|m| *m /= k as f64);
    let mut cov = Mat::<f64>::zeros(dim, dim);
    for c in words.chunks_exact(dim) {
        for i in 0..dim {
            let a = c[i] as f64 - mean[i];
            for j in 0..=i {
                cov[(i, j)] += a * (c[j] as f64 - mean[j]);
            }
        }
    }
    let eig = cov.self_adjoint_eigen(Side::Lower).ok()?;
    // Eigenvalues ascending: the last DIMS are kept.
    let vals = eig.S().column_vector();
    let total: f64 = (0..dim).map(|i| vals[i].max(0.0)).sum();
    let kept: f64 = (dim - DIMS..dim).map(|i| vals[i].max(0.0)).sum();
    // (A NaN total refuses too.)
    if total.is_nan() || total <= 0.0 || total - kept > RESIDUAL_MAX * total {
        return None;
    }
    let vecs = eig.U();
    let mut proj = Vec::with_capacity(DIMS * dim);
    for i in 0..DIMS {
        proj.extend((0..dim).map(|d| vecs[(d, dim - 1 - i)] as f32));
    }
    Some(proj)
}

/// The nearest words of each descriptor of a block, found with the bound (and its scratch:
/// nothing is allocated per block).
///
/// The work is done stage by stage over the block's rows, not row by row: each row's search
/// is one long chain (its first measured words give `U`, `U` the threshold, the threshold
/// the other candidates) whose branches depend on its end; a branch mispredicted late in one
/// row's chain would throw away the start of the next row's. Stage by stage, a stage's
/// branches depend on the previous stage only, done for every row before.
pub(crate) struct BlockSearch {
    dim: usize,
    kp: usize,
    /// The rows widened to `f64`, `ROWS × dim`.
    x64: Vec<f64>,
    xnorm: [f64; ROWS],
    /// Per row: the first scan's limit, the threshold of the estimates to measure, and the
    /// m-th smallest measured distance.
    t1: [f32; ROWS],
    thr: [f32; ROWS],
    u: [f64; ROWS],
    /// Per row: whether the staged search applies (else: [`band_search`] or every word).
    staged: [bool; ROWS],
    /// Per row, at `r · kp`: the words still to measure; their count.
    cand: Vec<(f32, u32)>,
    ncand: [usize; ROWS],
    /// Per row: the nearest words and their exact squared distances, in no order.
    near: Vec<Vec<(f64, usize)>>,
}

impl BlockSearch {
    /// Scratch for blocks searched in `table`.
    pub(crate) fn new(table: &Table) -> BlockSearch {
        let (dim, kp) = (table.dim(), table.padded());
        BlockSearch {
            dim,
            kp,
            x64: vec![0.0; ROWS * dim],
            xnorm: [0.0; ROWS],
            t1: [0.0; ROWS],
            thr: [0.0; ROWS],
            u: [0.0; ROWS],
            staged: [false; ROWS],
            cand: vec![(0.0, 0); ROWS * kp],
            ncand: [0; ROWS],
            near: (0..ROWS).map(|_| Vec::with_capacity(kp)).collect(),
        }
    }

    /// Row `r`'s `m` nearest words with their exact squared distances (ties to the lower
    /// index), in no particular order, after [`BlockSearch::run`].
    pub(crate) fn near(&self, r: usize) -> &[(f64, usize)] {
        &self.near[r]
    }

    /// Search the `m` nearest words of each row of `block` (at most [`ROWS`] descriptors,
    /// row-major), from the bound's estimates `est` (`ROWS × padded()`), their lane minima
    /// `mins` and the projections' squared norms `yn` ([`Products::estimate`] of
    /// [`Pruning::reduced`] on [`Pruning::project`]'s output).
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub(crate) fn run<S: Simd>(
        &mut self,
        simd: S,
        table: &Table,
        prune: &Pruning,
        block: &[f32],
        est: &[f32],
        mins: &[f32],
        yn: &[f32; ROWS],
        m: usize,
    ) {
        let m = m.min(MAX_M).min(table.k());
        // The usual neighbourhoods as constants: the selection networks unroll.
        match m {
            1 => self.run_m(simd, table, prune, block, est, mins, yn, 1),
            5 => self.run_m(simd, table, prune, block, est, mins, yn, 5),
            _ => self.run_m(simd, table, prune, block, est, mins, yn, m),
        }
    }

    /// Measure row `r`'s current candidates exactly (adding them to its nearest words) and
    /// return the m-th smallest distance measured so far: an upper bound of the m-th nearest.
    #[inline(always)]
    fn measure_candidates<S: Simd>(&mut self, simd: S, table: &Table, r: usize, m: usize) -> f64 {
        let (dim, kp) = (self.dim, self.kp);
        let x = &self.x64[r * dim..(r + 1) * dim];
        let cand = &self.cand[r * kp..r * kp + self.ncand[r]];
        measure(simd, table, x, cand, &mut self.near[r]);
        let mut best = [f64::INFINITY; MAX_M];
        smallest_m(
            self.near[r].iter().map(|p| p.0),
            m,
            f64::INFINITY,
            &mut best,
        );
        best[m - 1]
    }

    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn run_m<S: Simd>(
        &mut self,
        simd: S,
        table: &Table,
        prune: &Pruning,
        block: &[f32],
        est: &[f32],
        mins: &[f32],
        yn: &[f32; ROWS],
        m: usize,
    ) {
        let (dim, kp, k, lanes) = (self.dim, self.kp, table.k(), S::F32_LANES);
        let rows = block.len() / dim;
        let red = &prune.reduced;
        for r in 0..rows {
            let x = &mut self.x64[r * dim..(r + 1) * dim];
            for (a, &b) in x.iter_mut().zip(&block[r * dim..(r + 1) * dim]) {
                *a = b as f64;
            }
            self.xnorm[r] = dot(x, x).sqrt();
            self.near[r].clear();
        }
        if m == 0 {
            return;
        }
        // Stage 1: the words whose estimate is at most a little above t0, an upper bound of
        // the m-th smallest estimate (so at least m words). Measured, their m-th smallest
        // distance U bounds the m-th nearest's from above, and every word that can be as
        // near has an estimate ≤ threshold(U), usually below that "little above" (then no
        // second scan).
        for r in 0..rows {
            let (e, mn) = (
                &est[r * kp..(r + 1) * kp],
                &mins[r * lanes..(r + 1) * lanes],
            );
            // Without overflow in the kernel every estimate of a word is finite.
            self.staged[r] = m <= lanes && red.fits(yn[r]);
            if !self.staged[r] {
                continue;
            }
            let t0 = mth_bound::<S>(e, mn, k, m);
            let t1 = t0 + FIRST_SCAN_SLACK * t0.abs();
            self.t1[r] = t1;
            let cand = &mut self.cand[r * kp..(r + 1) * kp];
            self.ncand[r] = compact_band(simd, e, f32::NEG_INFINITY, t1, cand, 0);
        }
        for r in 0..rows {
            if !self.staged[r] {
                continue;
            }
            self.u[r] = self.measure_candidates(simd, table, r, m);
            self.thr[r] = prune.threshold(self.u[r], self.xnorm[r], red.margin(yn[r]));
            self.staged[r] = self.thr[r].is_finite();
        }
        // Stage 2: the words with t1 < estimate ≤ threshold, if there can be any.
        for r in 0..rows {
            self.ncand[r] = 0;
            if self.staged[r] && self.thr[r] > self.t1[r] {
                let e = &est[r * kp..(r + 1) * kp];
                let cand = &mut self.cand[r * kp..(r + 1) * kp];
                self.ncand[r] = compact_band(simd, e, self.t1[r], self.thr[r], cand, 0);
            }
        }
        for r in 0..rows {
            if self.ncand[r] > 0 {
                self.u[r] = self.measure_candidates(simd, table, r, m);
            }
        }
        // Stage 3: the rows the staged search did not apply to, then the m nearest of each.
        for r in 0..rows {
            if self.staged[r] {
                keep_nearest_at(&mut self.near[r], m, self.u[r]);
                continue;
            }
            let x = &self.x64[r * dim..(r + 1) * dim];
            let e = &est[r * kp..(r + 1) * kp];
            let near = &mut self.near[r];
            near.clear();
            let mn = &mins[r * lanes..(r + 1) * lanes];
            let cand = &mut self.cand[r * kp..(r + 1) * kp];
            if !band_search(
                simd,
                table,
                prune,
                x,
                self.xnorm[r],
                e,
                mn,
                yn[r],
                m,
                cand,
                near,
            ) {
                // The bound's arithmetic would overflow: measure every word.
                near.clear();
                for w in 0..k {
                    near.push((exact_d2_simd(simd, x, table.word32(w)), w));
                }
            }
            keep_nearest(near, m);
        }
    }
}

/// How far above `t0` (relative) the first scan takes words: measuring a few more words there
/// (7.99 instead of 6.93 per descriptor on the real FPFH views, m = 5) saves the second scan
/// for most descriptors (it runs for 21 % instead of 46 %).
const FIRST_SCAN_SLACK: f32 = 0.1;

/// The search for one row with more neighbours than lanes (`m > S::F32_LANES`): the words
/// with an estimate at most the `m`-th smallest estimate measured first, then those up to
/// the threshold of their largest distance. The candidates with their exact distances into
/// `out` (each word once, a superset of the `m` nearest); `false` if the bound's arithmetic
/// would overflow, `out` then unspecified.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn band_search<S: Simd>(
    simd: S,
    table: &Table,
    prune: &Pruning,
    x64: &[f64],
    xnorm: f64,
    est: &[f32],
    lane_min: &[f32],
    yn: f32,
    m: usize,
    cand: &mut [(f32, u32)],
    out: &mut Vec<(f64, usize)>,
) -> bool {
    let red = &prune.reduced;
    if !red.fits(yn) {
        return false;
    }
    let t0 = mth_bound::<S>(est, lane_min, table.k(), m);
    let n = compact_band(simd, est, f32::NEG_INFINITY, t0, cand, 0);
    measure(simd, table, x64, &cand[..n], out);
    // Any m measured words bound the m-th nearest distance by their largest.
    let u = out.iter().fold(0.0f64, |a, p| a.max(p.0));
    let thr = prune.threshold(u, xnorm, red.margin(yn));
    if !thr.is_finite() {
        return false;
    }
    if thr > t0 {
        let n1 = compact_band(simd, est, t0, thr, cand, n);
        measure(simd, table, x64, &cand[n..n1], out);
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Real FPFH rows: every row of the committed reference clusters (`data/features/`).
    fn real_fpfh() -> Vec<f32> {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/features");
        let mut all = Vec::new();
        for name in ["full_learn33_obj5", "full_learn24_obj4", "v5_learn0_obj2"] {
            let bytes = std::fs::read(dir.join(format!("{name}.fpfh"))).unwrap();
            all.extend(
                bytes
                    .chunks_exact(4)
                    .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])),
            );
        }
        all
    }

    /// Every `step`-th row of `all` (rows of `dim` values), at most `take` of them.
    fn every_nth(all: &[f32], dim: usize, step: usize, take: usize) -> Vec<f32> {
        all.chunks_exact(dim)
            .step_by(step)
            .take(take)
            .flatten()
            .copied()
            .collect()
    }

    /// The bound's estimates of `x` against every word, through the kernel of `simd`.
    fn estimates<S: Simd>(simd: S, prune: &Pruning, x: &[f32]) -> (Vec<f32>, f32) {
        let kp = prune.reduced.padded();
        let mut y = [0.0f32; ROWS * DIMS];
        let mut pad = Vec::new();
        prune.project(simd, x, &mut pad, &mut y);
        let mut est = vec![0.0; ROWS * kp];
        let mut mins = vec![0.0; ROWS * S::F32_LANES];
        let yn = prune
            .reduced
            .estimate(simd, &y, &mut pad, &mut est, &mut mins);
        est.truncate(kp);
        (est, yn[0])
    }

    /// For every word `c`, the threshold at `U = d(c)` (its own exact distance, the tightest
    /// `U` that must keep it) is at least its estimate: the bound never prunes a word that
    /// could be among the nearest, whatever `U` is. Returns the smallest slack seen,
    /// relative to the distance.
    fn check_never_prunes<S: Simd>(simd: S, prune: &Pruning, words: &[f32], x: &[f32]) -> f64 {
        let dim = prune.dim;
        let (est, yn) = estimates(simd, prune, x);
        let margin = prune.reduced.margin(yn);
        assert!(prune.reduced.fits(yn));
        let x64: Vec<f64> = x.iter().map(|&v| v as f64).collect();
        let xnorm = crate::nearest::dot(&x64, &x64).sqrt();
        let mut slack = f64::INFINITY;
        for (w, c) in words.chunks_exact(dim).enumerate() {
            let d = exact_d2_simd(pulp::Scalar::new(), &x64, c);
            let thr = prune.threshold(d, xnorm, margin);
            assert!(
                est[w] <= thr,
                "word {w}: estimate {} > threshold {thr} at d = {d}",
                est[w]
            );
            slack = slack.min((thr as f64 - est[w] as f64) / d.max(1e-30));
        }
        slack
    }

    /// [`check_never_prunes`] over rows, on the CPU's own vector unit; the smallest slack.
    struct OnCpu<'a> {
        prune: &'a Pruning,
        words: &'a [f32],
        rows: &'a [f32],
    }
    impl pulp::WithSimd for OnCpu<'_> {
        type Output = f64;
        #[inline(always)]
        fn with_simd<S: Simd>(self, simd: S) -> f64 {
            let dim = self.prune.dim;
            let mut slack = f64::INFINITY;
            for x in self.rows.chunks_exact(dim) {
                slack = slack.min(check_never_prunes(simd, self.prune, self.words, x));
            }
            slack
        }
    }

    /// Both kernels, the portable one (one lane) and the CPU's vector unit.
    fn check_both(prune: &Pruning, words: &[f32], rows: &[f32]) -> f64 {
        let mut slack = f64::INFINITY;
        for x in rows.chunks_exact(prune.dim) {
            slack = slack.min(check_never_prunes(pulp::Scalar::new(), prune, words, x));
        }
        let cpu = OnCpu { prune, words, rows };
        slack.min(pulp::Arch::new().dispatch(cpu))
    }

    #[test]
    fn the_bound_never_prunes_a_word_on_real_fpfh() {
        let all = real_fpfh();
        let dim = 33;
        let words = every_nth(&all, dim, 53, 256);
        let prune = Pruning::new(&words, dim).expect("FPFH words are close to 8 dimensions");
        let rows = every_nth(&all, dim, 3, usize::MAX);
        assert!(rows.len() / dim > 3000);
        check_both(&prune, &words, &rows);
    }

    /// Words and descriptors on a 3-dimensional grid far from the origin (norm ≈ 590), with
    /// offsets of 1e-4 outside it: the bound is then nearly the distance itself, and its
    /// `f32` rounding (≈ 0.01 at that norm) exceeds the true distance for some words, so a
    /// threshold without every rounding allowance would prune true neighbours.
    fn grid_case(dim: usize) -> (Vec<f32>, Vec<f32>) {
        let base: Vec<f32> = (0..dim).map(|d| 100.0 + (d % 7) as f32).collect();
        let axes = [(0usize, 1usize), (5, 6), (11, 20)];
        let point = |t: [f32; 3], wiggle: usize, size: f32| {
            let mut c = base.clone();
            for (a, &(i, j)) in axes.iter().enumerate() {
                // Each axis along a diagonal of two dimensions.
                c[i] += t[a] * 0.7;
                c[j] -= t[a] * 0.7;
            }
            c[(wiggle * 7 + 2) % dim] += size * (wiggle % 5) as f32;
            c
        };
        let mut words = Vec::new();
        let mut w = 0;
        for a in 0..6 {
            for b in 0..6 {
                for c in 0..6 {
                    words.extend(point([a as f32, b as f32, c as f32], w, 1e-4));
                    w += 1;
                }
            }
        }
        // Exact duplicates at higher indices: ties the lower index must win.
        let first: Vec<f32> = words[..3 * dim].to_vec();
        words.extend(first);
        let mut rows = Vec::new();
        for t in 0..150 {
            // Midpoints of grid cells, faces and edges: equidistant from 2, 4 or 8 words in
            // the grid's subspace, separated only by the 1e-4 offsets.
            let h = |v: usize| {
                (v % 5) as f32
                    + if (t / (v + 1)).is_multiple_of(2) {
                        0.5
                    } else {
                        0.0
                    }
            };
            rows.extend(point([h(t), h(t / 3 + 1), h(t / 7 + 2)], t, 3e-5));
        }
        (words, rows)
    }

    #[test]
    fn the_bound_never_prunes_a_word_at_near_ties_and_large_norms() {
        let dim = 33;
        let (words, rows) = grid_case(dim);
        let prune = Pruning::new(&words, dim).expect("grid words span 3 dimensions");
        let slack = check_both(&prune, &words, &rows);
        assert!(slack >= 0.0);
        // The case is sharp: the raw bound `‖y − z‖² ≤ s2 · d` without rounding allowances
        // fails for some words (the estimate exceeds the exact distance).
        let mut over = 0;
        for x in rows.chunks_exact(dim) {
            let (est, _) = estimates(pulp::Scalar::new(), &prune, x);
            let x64: Vec<f64> = x.iter().map(|&v| v as f64).collect();
            for (w, c) in words.chunks_exact(dim).enumerate() {
                let d = exact_d2_simd(pulp::Scalar::new(), &x64, c);
                over += (est[w] as f64 > prune.s2 * d) as usize;
            }
        }
        assert!(
            over > 0,
            "no estimate above its distance: the case tests nothing"
        );
    }

    #[test]
    fn codebooks_far_from_a_subspace_keep_the_full_product() {
        // 40 words spread evenly over 33 dimensions: no 8 directions hold 90 % of them.
        let dim = 33;
        let words: Vec<f32> = (0..40 * dim)
            .map(|i| ((i * 7919) % 101) as f32 / 101.0)
            .collect();
        assert!(Pruning::new(&words, dim).is_none());
        // Too few dimensions or words.
        assert!(Pruning::new(&words[..40 * 8], 8).is_none());
        assert!(Pruning::new(&words[..8 * dim], dim).is_none());
        let (words, _) = grid_case(dim);
        assert!(Pruning::new(&words, dim).is_some());
    }

    /// The `m` nearest words of every row through [`BlockSearch`] (sorted word indices and
    /// their distances), on the vector unit it is run on.
    struct Search<'a> {
        cb: &'a crate::Codebook,
        rows: &'a [f32],
        m: usize,
    }
    impl pulp::WithSimd for Search<'_> {
        type Output = Vec<Vec<(usize, f64)>>;
        #[inline(always)]
        fn with_simd<S: Simd>(self, simd: S) -> Self::Output {
            let table = self.cb.table();
            let prune = table.pruning().expect("a pruned codebook");
            let (dim, kp, lanes) = (table.dim(), table.padded(), S::F32_LANES);
            let (mut est, mut mins) = (vec![0.0; ROWS * kp], vec![0.0; ROWS * lanes]);
            let (mut pad, mut y) = (Vec::new(), [0.0; ROWS * DIMS]);
            let mut search = BlockSearch::new(table);
            let mut out = Vec::new();
            for block in self.rows.chunks(ROWS * dim) {
                prune.project(simd, block, &mut pad, &mut y);
                let yn = prune
                    .reduced()
                    .estimate(simd, &y, &mut pad, &mut est, &mut mins);
                search.run(simd, table, prune, block, &est, &mins, &yn, self.m);
                for r in 0..block.len() / dim {
                    let mut near: Vec<(usize, f64)> =
                        search.near(r).iter().map(|&(d, w)| (w, d)).collect();
                    near.sort_by_key(|p| p.0);
                    out.push(near);
                }
            }
            out
        }
    }

    /// The same by brute force: every word measured, sorted by (distance, index).
    fn brute(cb: &crate::Codebook, rows: &[f32], m: usize) -> Vec<Vec<(usize, f64)>> {
        rows.chunks_exact(cb.dim())
            .map(|x| {
                let x64: Vec<f64> = x.iter().map(|&v| v as f64).collect();
                let mut d: Vec<(f64, usize)> = (0..cb.k())
                    .map(|w| (exact_d2_simd(pulp::Scalar::new(), &x64, cb.word(w)), w))
                    .collect();
                d.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
                let mut near: Vec<(usize, f64)> = d[..m].iter().map(|&(d, w)| (w, d)).collect();
                near.sort_by_key(|p| p.0);
                near
            })
            .collect()
    }

    #[test]
    fn the_pruned_search_is_the_brute_force_search_at_near_ties() {
        let dim = 33;
        let (words, mut rows) = grid_case(dim);
        // A row the bound's f32 arithmetic cannot hold (its projection overflows): every
        // word is measured instead. Another that is a word itself, and its duplicate.
        rows.extend((0..dim).map(|d| 1e19 * (1.0 + d as f32)));
        rows.extend_from_slice(&words[..dim]);
        let cb = crate::Codebook::from_words(words, dim).unwrap();
        // 1 and 5 (the encoders' neighbourhoods, constants in the search), 3, and 16: more
        // than the lanes of AVX2, the search for more neighbours than lanes. The portable
        // kernel (one lane) takes that search for every m > 1.
        for m in [1, 3, 5, 16] {
            let want = brute(&cb, &rows, m);
            let cpu = pulp::Arch::new().dispatch(Search {
                cb: &cb,
                rows: &rows,
                m,
            });
            assert_eq!(cpu, want, "CPU, m = {m}");
            let scalar = pulp::Scalar::new().vectorize(Search {
                cb: &cb,
                rows: &rows,
                m,
            });
            assert_eq!(scalar, want, "portable, m = {m}");
        }
    }

    #[test]
    fn the_pruned_search_is_the_brute_force_search_on_real_fpfh() {
        let all = real_fpfh();
        let dim = 33;
        let words = every_nth(&all, dim, 53, 256);
        let cb = crate::Codebook::from_words(words, dim).unwrap();
        let rows = every_nth(&all, dim, 4, usize::MAX);
        for m in [1, 5] {
            let cpu = pulp::Arch::new().dispatch(Search {
                cb: &cb,
                rows: &rows,
                m,
            });
            assert_eq!(cpu, brute(&cb, &rows, m), "m = {m}");
        }
    }

    #[test]
    fn encoders_give_the_same_codes_with_and_without_the_bound() {
        let dim = 33;
        let (words, rows) = grid_case(dim);
        let pruned = crate::Codebook::from_words(words, dim).unwrap();
        assert!(pruned.table().pruning().is_some());
        let full = pruned.clone().without_pruning();
        assert!(full.table().pruning().is_none());
        for name in ["hard-max", "hard-sum", "hard-sqrt", "llc-max", "llc-sum"] {
            let enc: crate::Encoder = name.parse().unwrap();
            // Views of every length modulo the block, so short blocks are covered.
            for n in [1, 5, 6, 7, 13, 150] {
                let view = &rows[..n * dim];
                let (a, b) = (
                    enc.encode(&pruned, view).unwrap(),
                    enc.encode(&full, view).unwrap(),
                );
                for (w, (x, y)) in a.iter().zip(&b).enumerate() {
                    // The same words and distances; LLC's systems may be set up in another
                    // order of the words.
                    assert!(
                        (x - y).abs() <= 1e-6,
                        "{name}, {n} rows, word {w}: {x} vs {y}"
                    );
                    assert_eq!(*x == 0.0, *y == 0.0, "{name}: support differs at word {w}");
                }
            }
        }
    }
}
