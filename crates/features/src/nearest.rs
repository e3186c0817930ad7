//! Exact nearest-word search for blocks of descriptors.
//!
//! The squared distances of a block of descriptors to every word are first estimated in `f32`
//! as `‖x‖² + ‖c‖² − 2·x·c`, the dot products computed as a small matrix product (a register
//! blocked kernel, [`ROWS`] descriptors × two vectors of words at a time, on the CPU's widest
//! vector unit through `pulp`). The estimate's rounding error is bounded (below), so every word
//! that could be among the `m` nearest is known; only those few are measured exactly, as
//! `Σ (x_i − c_i)²` in `f64`, and ranked by that exact distance, ties to the lower index. The
//! result is therefore that of a brute-force search in `f64` (the reference the tests compare
//! with), at the price of the matrix product.
//!
//! The selection is cheap next to the product: while the product is written out, each vector
//! lane keeps the minimum of the words it saw (words `l, l + L, l + 2L, …` for lane `l` of `L`),
//! vertical minima that cost one instruction per vector. Those `L` minima belong to disjoint
//! sets of words, so the `m`-th smallest of them (`m ≤ L`) bounds the `m`-th smallest estimate
//! from above, and it is close to it; one vector compare per `L` words then finds the few words
//! within the rounding margin of that bound.
//!
//! Codebooks close to a low-dimensional subspace (FPFH's) skip the full product: `prune.rs`
//! bounds every distance from below by the same kernel over 8 projected dimensions
//! ([`Products`] holds either layout) and measures only the words the bound cannot exclude.
//!
//! Error bound: with unit roundoff `u = 2⁻²⁴` and `n = dim`, a dot product summed in `f32`
//! (with or without fused multiply-adds) is within `γ_n Σ|x_i c_i| ≤ γ_n ‖x‖‖c‖` of the exact
//! one, the squared norms within `γ_n ‖·‖²`, and the three final additions add at most
//! `3u(‖x‖ + ‖c‖)²`; so `|estimate − exact| ≤ γ_{n+3} (‖x‖ + ‖c‖)²`. [`Table::margin`] uses
//! twice that (`(n + 4) · 2⁻²³`), with the largest word norm for `‖c‖`.

use pulp::Simd;

use crate::prune::Pruning;

/// Descriptors per block of the kernel.
pub(crate) const ROWS: usize = 6;

/// Words padded to a multiple of this (covers two vectors of up to 32 lanes).
const WORD_PAD: usize = 64;

/// Vectors laid out for the blocked product kernel ([`Products::estimate`]): the codebook's
/// words for the full search, or their projections for the pruning bound (`prune.rs`).
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Products {
    dim: usize,
    /// Word count.
    k: usize,
    /// Padded word count.
    kp: usize,
    /// Transposed, padded words: `dim × kp`, padding words zero.
    words_t: Vec<f32>,
    /// Squared word norms, `+∞` for the padding (so padding is never near).
    norms: Vec<f32>,
    /// Largest word norm (not squared).
    max_norm: f32,
}

impl Products {
    /// Lay out `k × dim` row-major words.
    pub(crate) fn new(words: &[f32], dim: usize) -> Products {
        let k = words.len() / dim;
        let kp = k.div_ceil(WORD_PAD) * WORD_PAD;
        let mut words_t = vec![0.0; dim * kp];
        let mut norms = vec![f32::INFINITY; kp];
        let mut max_norm = 0.0f32;
        for (w, row) in words.chunks_exact(dim).enumerate() {
            for (d, &v) in row.iter().enumerate() {
                words_t[d * kp + w] = v;
            }
            norms[w] = row.iter().map(|v| v * v).sum();
            max_norm = max_norm.max(norms[w].sqrt());
        }
        Products {
            dim,
            k,
            kp,
            words_t,
            norms,
            max_norm,
        }
    }

    /// Padded word count: the row stride of [`Products::estimate`]'s output.
    pub(crate) fn padded(&self) -> usize {
        self.kp
    }

    /// How far an estimate of a squared distance from `x` (of squared norm `xn`) can be from
    /// the exact value, doubled for safety.
    #[inline(always)]
    pub(crate) fn margin(&self, xn: f32) -> f32 {
        let gamma = (self.dim as f32 + 4.0) * f32::EPSILON;
        let s = xn.sqrt() + self.max_norm;
        gamma * s * s
    }

    /// Whether no estimate for a descriptor of squared norm `xn` can overflow (every partial
    /// result of the kernel is at most `(‖x‖ + ‖c‖)²` up to rounding).
    #[inline(always)]
    pub(crate) fn fits(&self, xn: f32) -> bool {
        let s = xn.sqrt() + self.max_norm;
        (2.0 * s * s).is_finite()
    }

    /// Estimated squared distances of `ROWS` descriptors (`rows`, row-major; a shorter block
    /// is padded with zeros, in `pad`) to every word: `out` gets `ROWS × padded()` values, row `r` at
    /// `r · padded()`, padding words `+∞`; `mins` gets, for each row, the `S::F32_LANES`
    /// lane-wise minima (lane `l`: the smallest estimate of words `l, l + lanes, …`), row `r`
    /// at `r · S::F32_LANES`. Returns the squared norms of the rows.
    #[inline(always)]
    pub(crate) fn estimate<S: Simd>(
        &self,
        simd: S,
        rows: &[f32],
        pad: &mut Vec<f32>,
        out: &mut [f32],
        mins: &mut [f32],
    ) -> [f32; ROWS] {
        let dim = self.dim;
        debug_assert!(rows.len() <= ROWS * dim && rows.len().is_multiple_of(dim));
        let mut xn = [0.0f32; ROWS];
        for (n, x) in xn.iter_mut().zip(rows.chunks_exact(dim)) {
            *n = x.iter().map(|v| v * v).sum();
        }
        // The block dimension-major (`pad[d · ROWS + r]`), a short block padded with zero
        // rows: the kernel then reads one slice per dimension, without per-row bounds.
        pad.clear();
        pad.resize(ROWS * dim, 0.0);
        for (r, x) in rows.chunks_exact(dim).enumerate() {
            for (d, &v) in x.iter().enumerate() {
                pad[d * ROWS + r] = v;
            }
        }
        // The pruning bound's width as a constant: the loop over dimensions unrolls.
        if dim == crate::prune::DIMS {
            self.kernel::<S, { crate::prune::DIMS }, 2>(simd, &pad[..], &xn, out, mins);
        } else {
            self.kernel::<S, 0, 2>(simd, &pad[..], &xn, out, mins);
        }
        xn
    }

    /// The kernel of [`Products::estimate`] on a dimension-major block `xt`, for width `DIM`
    /// (`0`: the table's), `NV` vectors of words at a time (`ROWS × NV` accumulators; two
    /// are faster than one for both widths used).
    #[inline(always)]
    fn kernel<S: Simd, const DIM: usize, const NV: usize>(
        &self,
        simd: S,
        xt: &[f32],
        xn: &[f32; ROWS],
        out: &mut [f32],
        mins: &mut [f32],
    ) {
        let dim = if DIM > 0 { DIM } else { self.dim };
        let kp = self.kp;
        debug_assert!(dim == self.dim && out.len() == ROWS * kp);
        debug_assert!(mins.len() == ROWS * S::F32_LANES);
        let xt = &xt[..dim * ROWS];
        let words_t = &self.words_t[..dim * kp];
        let norms = &self.norms[..kp];
        let lanes = S::F32_LANES;
        let step = NV * lanes;
        let minus_two = simd.splat_f32s(-2.0);
        let mut lane_min = [simd.splat_f32s(f32::INFINITY); ROWS];
        let mut w0 = 0;
        while w0 < kp {
            let mut acc = [[simd.splat_f32s(0.0); NV]; ROWS];
            for (xr, wrow) in xt.chunks_exact(ROWS).zip(words_t.chunks_exact(kp)) {
                let (col, _) = S::as_simd_f32s(&wrow[w0..w0 + step]);
                for r in 0..ROWS {
                    let xb = simd.splat_f32s(xr[r]);
                    for j in 0..NV {
                        acc[r][j] = simd.mul_add_e_f32s(xb, col[j], acc[r][j]);
                    }
                }
            }
            let (cn, _) = S::as_simd_f32s(&norms[w0..w0 + step]);
            for r in 0..ROWS {
                let base = simd.splat_f32s(xn[r]);
                let (o, _) = S::as_mut_simd_f32s(&mut out[r * kp + w0..r * kp + w0 + step]);
                for j in 0..NV {
                    o[j] = simd.mul_add_e_f32s(minus_two, acc[r][j], simd.add_f32s(base, cn[j]));
                    lane_min[r] = simd.min_f32s(lane_min[r], o[j]);
                }
            }
            w0 += step;
        }
        for r in 0..ROWS {
            let (dst, _) = S::as_mut_simd_f32s(&mut mins[r * lanes..(r + 1) * lanes]);
            dst[0] = lane_min[r];
        }
    }
}

/// The codebook laid out for the search: the `f32` product layout, the pruning bound when
/// the codebook has one, and the `f64` words the exact distances and LLC use.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Table {
    dim: usize,
    /// Word count.
    k: usize,
    /// The words for the full `f32` product.
    full: Products,
    /// The projection bound that prunes words before measuring them (`None` where the
    /// codebook is not close enough to a low-dimensional subspace for it to pay).
    prune: Option<Pruning>,
    /// Squared word norms in `f64`.
    norms64: Vec<f64>,
    /// The words, row-major, and in `f64` (for the Gram products).
    words32: Vec<f32>,
    words64: Vec<f64>,
    /// Gram matrix of the words in `f64`, `k × k` (LLC builds its local covariance from it);
    /// empty above [`GRAM_MAX_K`] words, where products are computed when needed.
    gram: Vec<f64>,
}

/// Largest codebook whose Gram matrix is kept (8 MB).
const GRAM_MAX_K: usize = 1024;

impl Table {
    /// Lay out `k × dim` row-major words.
    pub(crate) fn new(words: &[f32], dim: usize) -> Table {
        Table::with_pruning(words, dim, true)
    }

    /// [`Table::new`], with the pruning bound only if `prune` (and the codebook suits it).
    pub(crate) fn with_pruning(words: &[f32], dim: usize, prune: bool) -> Table {
        let k = words.len() / dim;
        let w64: Vec<f64> = words.iter().map(|&v| v as f64).collect();
        let row = |i: usize| &w64[i * dim..(i + 1) * dim];
        let norms64: Vec<f64> = (0..k).map(|i| dot(row(i), row(i))).collect();
        let mut gram = Vec::new();
        if k <= GRAM_MAX_K {
            gram.resize(k * k, 0.0);
            for i in 0..k {
                for j in 0..=i {
                    let g = dot(row(i), row(j));
                    gram[i * k + j] = g;
                    gram[j * k + i] = g;
                }
            }
        }
        Table {
            dim,
            k,
            full: Products::new(words, dim),
            prune: if prune {
                Pruning::new(words, dim)
            } else {
                None
            },
            norms64,
            words32: words.to_vec(),
            words64: w64,
            gram,
        }
    }

    /// Word count.
    pub(crate) fn k(&self) -> usize {
        self.k
    }

    /// Descriptor width.
    pub(crate) fn dim(&self) -> usize {
        self.dim
    }

    /// The pruning bound, if the codebook has one.
    pub(crate) fn pruning(&self) -> Option<&Pruning> {
        self.prune.as_ref()
    }

    /// Word `w`.
    #[inline(always)]
    pub(crate) fn word32(&self, w: usize) -> &[f32] {
        &self.words32[w * self.dim..(w + 1) * self.dim]
    }

    /// `c_i · c_j` in `f64`.
    #[inline(always)]
    pub(crate) fn gram(&self, i: usize, j: usize) -> f64 {
        if self.gram.is_empty() {
            let row = |i: usize| &self.words64[i * self.dim..(i + 1) * self.dim];
            dot(row(i), row(j))
        } else {
            self.gram[i * self.norms64.len() + j]
        }
    }

    /// `‖c_i‖²` in `f64`.
    #[inline(always)]
    pub(crate) fn norm2(&self, i: usize) -> f64 {
        self.norms64[i]
    }

    /// Padded word count: the row stride of the estimates (the same for the full product
    /// and the pruning bound's).
    pub(crate) fn padded(&self) -> usize {
        self.full.padded()
    }

    /// [`Products::margin`] of the full product.
    #[inline(always)]
    pub(crate) fn margin(&self, xn: f32) -> f32 {
        self.full.margin(xn)
    }

    /// [`Products::estimate`] of the full product.
    #[inline(always)]
    pub(crate) fn estimate<S: Simd>(
        &self,
        simd: S,
        rows: &[f32],
        pad: &mut Vec<f32>,
        out: &mut [f32],
        mins: &mut [f32],
    ) -> [f32; ROWS] {
        self.full.estimate(simd, rows, pad, out, mins)
    }
}

#[cfg(test)]
/// Exact squared distance, in `f64` (four partial sums, so it runs in vector lanes rather than
/// as one chain of dependent additions).
#[inline(always)]
pub(crate) fn exact_d2(x: &[f32], w: &[f32]) -> f64 {
    let mut acc = [0.0f64; 4];
    let (xa, xr) = x.split_at(x.len() / 4 * 4);
    let (wa, wr) = w.split_at(xa.len());
    for (a, b) in xa.chunks_exact(4).zip(wa.chunks_exact(4)) {
        for j in 0..4 {
            let t = a[j] as f64 - b[j] as f64;
            acc[j] += t * t;
        }
    }
    let mut s = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    for (&a, &b) in xr.iter().zip(wr) {
        let t = a as f64 - b as f64;
        s += t * t;
    }
    s
}

/// The exact squared distance of `x` (widened to `f64` once per descriptor) and the `f32`
/// word `w`, widened as it is read: `Σ (x_i − w_i)²` in `f64` with four partial sums (the
/// lanes of one vector on AVX2; the same operations in the same order on every path, so the
/// same result to the last bit).
#[inline(always)]
pub(crate) fn exact_d2_simd<S: Simd>(simd: S, x: &[f64], w: &[f32]) -> f64 {
    #[cfg(target_arch = "x86_64")]
    if let Some(&v3) = (&simd as &dyn std::any::Any).downcast_ref::<pulp::x86::V3>() {
        return exact_d2_v3(v3, x, w);
    }
    let _ = simd;
    let mut acc = [0.0f64; 4];
    let (xa, xr) = x.split_at(x.len() / 4 * 4);
    let (wa, wr) = w.split_at(xa.len());
    for (a, b) in xa.chunks_exact(4).zip(wa.chunks_exact(4)) {
        for j in 0..4 {
            let t = a[j] - b[j] as f64;
            acc[j] += t * t;
        }
    }
    let mut s = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    for (&a, &b) in xr.iter().zip(wr) {
        let t = a - b as f64;
        s += t * t;
    }
    s
}

/// [`exact_d2_simd`] on AVX2.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn exact_d2_v3(simd: pulp::x86::V3, x: &[f64], w: &[f32]) -> f64 {
    let n4 = x.len() / 4 * 4;
    let (xv, _) = <pulp::x86::V3 as Simd>::as_simd_f64s(&x[..n4]);
    let mut acc = simd.splat_f64s(0.0);
    for (&a, b) in xv.iter().zip(w[..n4].chunks_exact(4)) {
        let b: [f32; 4] = b.try_into().expect("four values");
        let b = pulp::cast(simd.avx._mm256_cvtps_pd(pulp::cast(b)));
        let t = simd.sub_f64s(a, b);
        acc = simd.add_f64s(acc, simd.mul_f64s(t, t));
    }
    let l: [f64; 4] = pulp::cast(acc);
    let mut s = (l[0] + l[1]) + (l[2] + l[3]);
    for (&a, &b) in x[n4..].iter().zip(&w[n4..]) {
        let t = a - b as f64;
        s += t * t;
    }
    s
}

/// Dot product in `f64` with four partial sums.
#[inline(always)]
pub(crate) fn dot(x: &[f64], w: &[f64]) -> f64 {
    let mut acc = [0.0f64; 4];
    let (xa, xr) = x.split_at(x.len() / 4 * 4);
    let (wa, wr) = w.split_at(xa.len());
    for (a, b) in xa.chunks_exact(4).zip(wa.chunks_exact(4)) {
        for j in 0..4 {
            acc[j] += a[j] * b[j];
        }
    }
    let mut s = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    for (&a, &b) in xr.iter().zip(wr) {
        s += a * b;
    }
    s
}

/// The `m` smallest of `values`, ascending, into `best[..m]` (`inf` where fewer). Without
/// branches on the data: each value passes down the sorted list as a min/max pair, so a
/// constant `m` unrolls into a fixed network.
#[inline(always)]
pub(crate) fn smallest_m<T: Copy + PartialOrd>(
    values: impl Iterator<Item = T>,
    m: usize,
    inf: T,
    best: &mut [T; MAX_M],
) {
    best.fill(inf);
    for mut v in values {
        for b in best[..m].iter_mut() {
            let (lo, hi) = if v < *b { (v, *b) } else { (*b, v) };
            *b = lo;
            v = hi;
        }
    }
}

/// Eight values in ascending order, by a sorting network (19 compare-exchanges, no branches).
/// Written out, not looped over a table of pairs: a loop keeps the values in memory, a chain
/// of store-to-load round trips.
#[inline(always)]
fn sort8(v: &[f32]) -> [f32; 8] {
    let mut a: [f32; 8] = v[..8].try_into().expect("eight values");
    macro_rules! cx {
        ($($i:literal $j:literal),*) => {$(
            let (lo, hi) = if a[$j] < a[$i] { (a[$j], a[$i]) } else { (a[$i], a[$j]) };
            a[$i] = lo;
            a[$j] = hi;
        )*};
    }
    cx!(0 2, 1 3, 4 6, 5 7, 0 4, 1 5, 2 6, 3 7, 0 1, 2 3, 4 5, 6 7, 2 4, 3 5, 1 4, 3 6, 1 2,
        3 4, 5 6);
    a
}

/// Most nearest words [`nearest_exact`] returns.
pub(crate) const MAX_M: usize = 16;

/// An upper bound of the `m`-th smallest of the `k` estimates `est`, from their
/// `S::F32_LANES` lane-wise minima `lane_min`: the `m`-th smallest lane minimum (they are
/// minima over disjoint words); with more neighbours than lanes, the `m`-th estimate itself.
#[inline(always)]
pub(crate) fn mth_bound<S: Simd>(est: &[f32], lane_min: &[f32], k: usize, m: usize) -> f32 {
    let lanes = S::F32_LANES;
    let mut best = [f32::INFINITY; MAX_M];
    if m == 1 {
        best[0] = lane_min
            .iter()
            .fold(f32::INFINITY, |a, &b| if b < a { b } else { a });
    } else if lanes == 8 && m <= 8 {
        best[m - 1] = sort8(lane_min)[m - 1];
    } else if m <= lanes {
        smallest_m(lane_min.iter().copied(), m, f32::INFINITY, &mut best);
    } else {
        smallest_m(est[..k].iter().copied(), m, f32::INFINITY, &mut best);
    }
    best[m - 1]
}

/// Append to `cand[n..]` the words `w` with `lo < est[w] ≤ hi` (ascending `w`; `est` holds a
/// multiple of `S::F32_LANES` values) and return the new count. One compare per vector, as
/// bits (most vectors hold no word of the band), then a branch-free compaction of the vectors
/// that do. `cand` must have room for every word of the band after `n`.
#[inline(always)]
pub(crate) fn compact_band<S: Simd>(
    simd: S,
    est: &[f32],
    lo: f32,
    hi: f32,
    cand: &mut [(f32, u32)],
    mut n: usize,
) -> usize {
    // AVX2 has the lanes of a compare as bits (movemask): a bitmap of the band, then only
    // its words visited.
    #[cfg(target_arch = "x86_64")]
    if let Some(&v3) = (&simd as &dyn std::any::Any).downcast_ref::<pulp::x86::V3>() {
        return compact_band_v3(v3, est, lo, hi, cand, n);
    }
    let lanes = S::F32_LANES;
    let (lov, hiv) = (simd.splat_f32s(lo), simd.splat_f32s(hi));
    let (vecs, _) = S::as_simd_f32s(est);
    for (g, group) in vecs.chunks(64).enumerate() {
        let mut hits = 0u64;
        for (c, &v) in group.iter().enumerate() {
            let inside = simd.and_m32s(
                simd.greater_than_f32s(v, lov),
                simd.less_than_or_equal_f32s(v, hiv),
            );
            let any = simd.first_true_m32s(inside) < lanes;
            hits |= (any as u64) << c;
        }
        while hits != 0 {
            let w0 = (g * 64 + hits.trailing_zeros() as usize) * lanes;
            hits &= hits - 1;
            // Every word written, the count moved on by the test.
            for (j, &e) in est[w0..w0 + lanes].iter().enumerate() {
                cand[n] = (e, (w0 + j) as u32);
                n += (lo < e && e <= hi) as usize;
            }
        }
    }
    n
}

/// [`compact_band`] on AVX2.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn compact_band_v3(
    simd: pulp::x86::V3,
    est: &[f32],
    lo: f32,
    hi: f32,
    cand: &mut [(f32, u32)],
    mut n: usize,
) -> usize {
    let (lov, hiv) = (simd.splat_f32s(lo), simd.splat_f32s(hi));
    let (vecs, _) = <pulp::x86::V3 as Simd>::as_simd_f32s(est);
    // Eight vectors of eight words: one 64-bit word of the bitmap.
    for (g, group) in vecs.chunks(8).enumerate() {
        let mut bits = 0u64;
        if lo == f32::NEG_INFINITY {
            // A band open below: one compare per vector.
            for (c, &v) in group.iter().enumerate() {
                let inside = simd.less_than_or_equal_f32s(v, hiv);
                let b = simd.avx._mm256_movemask_ps(pulp::cast(inside)) as u32 as u64;
                bits |= b << (8 * c);
            }
        } else {
            for (c, &v) in group.iter().enumerate() {
                let inside = simd.and_m32s(
                    simd.greater_than_f32s(v, lov),
                    simd.less_than_or_equal_f32s(v, hiv),
                );
                let b = simd.avx._mm256_movemask_ps(pulp::cast(inside)) as u32 as u64;
                bits |= b << (8 * c);
            }
        }
        let w0 = g * 64;
        while bits != 0 {
            let w = w0 + bits.trailing_zeros() as usize;
            bits &= bits - 1;
            cand[n] = (est[w], w as u32);
            n += 1;
        }
    }
    n
}

/// Append the exact squared distances of the words `cand` to `out` (a plain loop: an
/// iterator chain here would be compiled out of line, without the vector unit's target
/// features).
#[inline(always)]
pub(crate) fn measure<S: Simd>(
    simd: S,
    table: &Table,
    x64: &[f64],
    cand: &[(f32, u32)],
    out: &mut Vec<(f64, usize)>,
) {
    for &(_, w) in cand {
        let w = w as usize;
        out.push((exact_d2_simd(simd, x64, table.word32(w)), w));
    }
}

/// Keep in `near` (exact distances and words, any order, each word once) only its `m`
/// smallest by distance, ties to the lower index, in no particular order.
#[inline(always)]
pub(crate) fn keep_nearest(near: &mut Vec<(f64, usize)>, m: usize) {
    if near.len() > m {
        let mut best = [f64::INFINITY; MAX_M];
        smallest_m(near.iter().map(|p| p.0), m, f64::INFINITY, &mut best);
        keep_nearest_at(near, m, best[m - 1]);
    }
}

/// [`keep_nearest`] given `u`, the `m`-th smallest distance in `near`.
#[inline(always)]
pub(crate) fn keep_nearest_at(near: &mut Vec<(f64, usize)>, m: usize, u: f64) {
    if near.len() <= m {
        return;
    }
    let (mut below, mut at) = (0, 0);
    for &(d, _) in near.iter() {
        below += (d < u) as usize;
        at += (d == u) as usize;
    }
    if below + at == m {
        // The usual case: no tie at the m-th distance; a branch-free compaction.
        let mut kept = 0;
        for i in 0..near.len() {
            near[kept] = near[i];
            kept += (near[i].0 <= u) as usize;
        }
        near.truncate(kept);
    } else {
        near.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        near.truncate(m);
    }
}

/// The `m ≤ MAX_M` nearest words to `x` by exact distance (ties to the lower index), into
/// `out` (cleared), in no particular order (LLC does not need one; with `m = 1` there is
/// none), from the full product's estimates. `x64` is `x` widened to `f64`; `est` its
/// estimated distances to every word (`padded()` values, as [`Table::estimate`] gives them)
/// and `lane_min` their `S::F32_LANES` lane-wise minima; `margin` the estimates' error bound.
/// `cand` is scratch of at least `padded()` entries.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(crate) fn nearest_exact<S: Simd>(
    simd: S,
    table: &Table,
    x64: &[f64],
    est: &[f32],
    lane_min: &[f32],
    margin: f32,
    m: usize,
    cand: &mut [(f32, u32)],
    out: &mut Vec<(f64, usize)>,
) {
    let (k, kp) = (table.k, table.padded());
    debug_assert!(cand.len() >= kp);
    out.clear();
    let m = m.min(MAX_M).min(k);
    if m == 0 {
        return;
    }
    // Every word whose exact distance can be among the m smallest has an estimate within
    // 2·margin of an upper bound of the m-th smallest estimate. An estimate can overflow only
    // if `margin` does (it bounds `(‖x‖ + ‖c‖)²`), so an infinite bound means: measure every
    // word.
    let lim = mth_bound::<S>(est, lane_min, k, m) + 2.0 * margin;
    let mut n;
    if lim.is_finite() {
        n = compact_band(simd, &est[..kp], f32::NEG_INFINITY, lim, cand, 0);
        // Among those, only the words within 2·margin of the m-th smallest candidate
        // estimate can be among the m nearest by exact distance.
        if n > m {
            let mut best = [f32::INFINITY; MAX_M];
            smallest_m(cand[..n].iter().map(|c| c.0), m, f32::INFINITY, &mut best);
            let lim = best[m - 1] + 2.0 * margin;
            let mut kept = 0;
            for i in 0..n {
                cand[kept] = cand[i];
                kept += (cand[i].0 <= lim) as usize;
            }
            n = kept;
        }
    } else {
        for (c, (w, &e)) in cand.iter_mut().zip(est[..k].iter().enumerate()) {
            *c = (e, w as u32);
        }
        n = k;
    }
    measure(simd, table, x64, &cand[..n], out);
    if out.len() > m {
        out.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        out.truncate(m);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_selections_agree_with_a_sort() {
        // Values with repeats and infinities, in many orders (a fixed LCG, no RNG needed).
        let mut state = 12345u64;
        for _ in 0..500 {
            let v: Vec<f32> = (0..8)
                .map(|_| {
                    state = state.wrapping_mul(6364136223846793005).wrapping_add(1);
                    match (state >> 33) % 11 {
                        0 => f32::INFINITY,
                        r => (r % 5) as f32 * 0.5,
                    }
                })
                .collect();
            let mut sorted = v.clone();
            sorted.sort_by(f32::total_cmp);
            assert_eq!(sort8(&v).to_vec(), sorted);
            for m in 1..=8 {
                let mut best = [0.0; MAX_M];
                smallest_m(v.iter().copied(), m, f32::INFINITY, &mut best);
                assert_eq!(best[..m], sorted[..m]);
            }
        }
    }
}
