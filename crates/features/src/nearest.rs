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
//! Error bound: with unit roundoff `u = 2⁻²⁴` and `n = dim`, a dot product summed in `f32`
//! (with or without fused multiply-adds) is within `γ_n Σ|x_i c_i| ≤ γ_n ‖x‖‖c‖` of the exact
//! one, the squared norms within `γ_n ‖·‖²`, and the three final additions add at most
//! `3u(‖x‖ + ‖c‖)²`; so `|estimate − exact| ≤ γ_{n+3} (‖x‖ + ‖c‖)²`. [`Table::margin`] uses
//! twice that (`(n + 4) · 2⁻²³`), with the largest word norm for `‖c‖`.

use pulp::Simd;

/// Descriptors per block of the kernel.
pub(crate) const ROWS: usize = 6;

/// Words padded to a multiple of this (covers two vectors of up to 32 lanes).
const WORD_PAD: usize = 64;

/// The codebook laid out for the kernel.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Table {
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
    /// Squared word norms in `f64`.
    norms64: Vec<f64>,
    /// The words in `f64`, row-major.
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
            kp,
            words_t,
            norms,
            max_norm,
            norms64,
            words64: w64,
            gram,
        }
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

    /// Padded word count: the row stride of [`Table::estimate`]'s output.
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
        let (dim, kp) = (self.dim, self.kp);
        debug_assert!(rows.len() <= ROWS * dim && out.len() == ROWS * kp);
        debug_assert!(mins.len() == ROWS * S::F32_LANES);
        // A short last block is padded with zero rows; a full one is read in place.
        let src = if rows.len() == ROWS * dim {
            rows
        } else {
            pad.clear();
            pad.extend_from_slice(rows);
            pad.resize(ROWS * dim, 0.0);
            &pad[..]
        };
        let x: [&[f32]; ROWS] = std::array::from_fn(|r| &src[r * dim..r * dim + dim]);
        let xn: [f32; ROWS] = std::array::from_fn(|r| x[r].iter().map(|v| v * v).sum());
        let lanes = S::F32_LANES;
        let step = 2 * lanes;
        let minus_two = simd.splat_f32s(-2.0);
        let mut lane_min = [simd.splat_f32s(f32::INFINITY); ROWS];
        let mut w0 = 0;
        while w0 < kp {
            let mut acc = [[simd.splat_f32s(0.0); 2]; ROWS];
            for d in 0..dim {
                let (col, _) = S::as_simd_f32s(&self.words_t[d * kp + w0..d * kp + w0 + step]);
                let (c0, c1) = (col[0], col[1]);
                for r in 0..ROWS {
                    let xb = simd.splat_f32s(x[r][d]);
                    acc[r][0] = simd.mul_add_e_f32s(xb, c0, acc[r][0]);
                    acc[r][1] = simd.mul_add_e_f32s(xb, c1, acc[r][1]);
                }
            }
            let (cn, _) = S::as_simd_f32s(&self.norms[w0..w0 + step]);
            for r in 0..ROWS {
                let base = simd.splat_f32s(xn[r]);
                let (o, _) = S::as_mut_simd_f32s(&mut out[r * kp + w0..r * kp + w0 + step]);
                for j in 0..2 {
                    o[j] = simd.mul_add_e_f32s(minus_two, acc[r][j], simd.add_f32s(base, cn[j]));
                }
                lane_min[r] = simd.min_f32s(lane_min[r], simd.min_f32s(o[0], o[1]));
            }
            w0 += step;
        }
        for (r, lm) in lane_min.iter().enumerate() {
            let (dst, _) = S::as_mut_simd_f32s(&mut mins[r * lanes..(r + 1) * lanes]);
            dst[0] = *lm;
        }
        xn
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

/// [`exact_d2`] of the same values already widened to `f64` (the same operations in the same
/// order, so the same result to the last bit; the conversions are done once per descriptor).
#[inline(always)]
pub(crate) fn exact_d2_64(x: &[f64], w: &[f64]) -> f64 {
    let mut acc = [0.0f64; 4];
    let (xa, xr) = x.split_at(x.len() / 4 * 4);
    let (wa, wr) = w.split_at(xa.len());
    for (a, b) in xa.chunks_exact(4).zip(wa.chunks_exact(4)) {
        for j in 0..4 {
            let t = a[j] - b[j];
            acc[j] += t * t;
        }
    }
    let mut s = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    for (&a, &b) in xr.iter().zip(wr) {
        let t = a - b;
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

/// The `m` smallest of `values`, ascending, into `best[..m]` (`+∞` where fewer). Without
/// branches on the data: each value passes down the sorted list as a min/max pair, so a
/// constant `m` unrolls into a fixed network.
#[inline(always)]
fn smallest_m(values: impl Iterator<Item = f32>, m: usize, best: &mut [f32; MAX_M]) {
    best.fill(f32::INFINITY);
    for mut v in values {
        for b in best[..m].iter_mut() {
            let (lo, hi) = if v < *b { (v, *b) } else { (*b, v) };
            *b = lo;
            v = hi;
        }
    }
}

/// Eight values in ascending order, by a sorting network (19 compare-exchanges, no branches).
#[inline(always)]
fn sort8(v: &[f32]) -> [f32; 8] {
    let mut a: [f32; 8] = v[..8].try_into().expect("eight values");
    for (i, j) in [
        (0, 2),
        (1, 3),
        (4, 6),
        (5, 7),
        (0, 4),
        (1, 5),
        (2, 6),
        (3, 7),
        (0, 1),
        (2, 3),
        (4, 5),
        (6, 7),
        (2, 4),
        (3, 5),
        (1, 4),
        (3, 6),
        (1, 2),
        (3, 4),
        (5, 6),
    ] {
        let (lo, hi) = if a[j] < a[i] {
            (a[j], a[i])
        } else {
            (a[i], a[j])
        };
        a[i] = lo;
        a[j] = hi;
    }
    a
}

/// Most nearest words [`nearest_exact`] returns.
pub(crate) const MAX_M: usize = 16;

/// The `m ≤ MAX_M` nearest words to `x` by exact distance (ties to the lower index), into
/// `out` (cleared), in no particular order (LLC does not need one; with `m = 1` there is
/// none). `x64` is `x` widened to `f64`; `est` its estimated distances to every word
/// (`padded()` values, as [`Table::estimate`] gives them) and `lane_min` their
/// `S::F32_LANES` lane-wise minima; `margin` the estimates' error bound. `cand` is scratch of
/// at least `padded()` entries.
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
    let (dim, k, kp, lanes) = (table.dim, table.k, table.kp, S::F32_LANES);
    debug_assert!(cand.len() >= kp);
    out.clear();
    let m = m.min(MAX_M).min(k);
    if m == 0 {
        return;
    }
    // An upper bound of the m-th smallest estimate: the m-th smallest lane minimum (they are
    // minima over disjoint words); with more neighbours than lanes, the m-th estimate itself.
    let mut best = [f32::INFINITY; MAX_M];
    if m == 1 {
        best[0] = lane_min
            .iter()
            .fold(f32::INFINITY, |a, &b| if b < a { b } else { a });
    } else if lanes == 8 && m <= 8 {
        best[m - 1] = sort8(lane_min)[m - 1];
    } else if m <= lanes {
        smallest_m(lane_min.iter().copied(), m, &mut best);
    } else {
        smallest_m(est[..k].iter().copied(), m, &mut best);
    }
    // Every word whose exact distance can be among the m smallest has an estimate within
    // 2·margin of that bound. An estimate can overflow only if `margin` does (it bounds
    // `(‖x‖ + ‖c‖)²`), so an infinite bound means: measure every word.
    let lim = best[m - 1] + 2.0 * margin;
    let mut n = 0;
    if lim.is_finite() {
        let limv = simd.splat_f32s(lim);
        let (vecs, _) = S::as_simd_f32s(&est[..kp]);
        for (g, group) in vecs.chunks(64).enumerate() {
            // One compare per vector, as bits: most vectors hold no candidate.
            let mut hits = 0u64;
            for (c, &v) in group.iter().enumerate() {
                let any = simd.first_true_m32s(simd.less_than_or_equal_f32s(v, limv)) < lanes;
                hits |= (any as u64) << c;
            }
            while hits != 0 {
                let w0 = (g * 64 + hits.trailing_zeros() as usize) * lanes;
                hits &= hits - 1;
                // Branch-free compaction: every word written, the count moved on by the test.
                for (j, &e) in est[w0..w0 + lanes].iter().enumerate() {
                    cand[n] = (e, (w0 + j) as u32);
                    n += (e <= lim) as usize;
                }
            }
        }
        // Among those, only the words within 2·margin of the m-th smallest candidate
        // estimate can be among the m nearest by exact distance.
        if n > m {
            smallest_m(cand[..n].iter().map(|c| c.0), m, &mut best);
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
    // A plain loop: an iterator chain here would be compiled out of line, without the vector
    // unit's target features.
    for &(_, w) in &cand[..n] {
        let w = w as usize;
        out.push((exact_d2_64(x64, &table.words64[w * dim..(w + 1) * dim]), w));
    }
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
                smallest_m(v.iter().copied(), m, &mut best);
                assert_eq!(best[..m], sorted[..m]);
            }
        }
    }
}
