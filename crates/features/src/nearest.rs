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
    /// is padded with zeros) to every word: `out` gets `ROWS × padded()` values, row `r` at
    /// `r · padded()`, padding words `+∞`; `mins` the smallest of every `S::F32_LANES`
    /// consecutive values (`ROWS × padded() / S::F32_LANES`). Returns the squared norms of the
    /// rows.
    #[inline(always)]
    pub(crate) fn estimate<S: Simd>(
        &self,
        simd: S,
        rows: &[f32],
        xt: &mut Vec<f32>,
        out: &mut [f32],
        mins: &mut [f32],
    ) -> [f32; ROWS] {
        let (dim, kp) = (self.dim, self.kp);
        let nc = kp / S::F32_LANES;
        debug_assert!(rows.len() <= ROWS * dim && out.len() == ROWS * kp);
        debug_assert!(mins.len() == ROWS * nc);
        // Rows transposed (dim × ROWS) so one load gives the block's value of a dimension.
        xt.clear();
        xt.resize(dim * ROWS, 0.0);
        let mut xn = [0.0f32; ROWS];
        for (r, x) in rows.chunks_exact(dim).enumerate() {
            for (d, &v) in x.iter().enumerate() {
                xt[d * ROWS + r] = v;
            }
            xn[r] = x.iter().map(|v| v * v).sum();
        }
        let lanes = S::F32_LANES;
        let step = 2 * lanes;
        let minus_two = simd.splat_f32s(-2.0);
        let mut w0 = 0;
        while w0 < kp {
            let mut acc = [[simd.splat_f32s(0.0); 2]; ROWS];
            for d in 0..dim {
                let (col, _) = S::as_simd_f32s(&self.words_t[d * kp + w0..d * kp + w0 + step]);
                let (c0, c1) = (col[0], col[1]);
                let xd = &xt[d * ROWS..d * ROWS + ROWS];
                for r in 0..ROWS {
                    let xb = simd.splat_f32s(xd[r]);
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
                    mins[r * nc + w0 / lanes + j] = simd.reduce_min_f32s(o[j]);
                }
            }
            w0 += step;
        }
        xn
    }
}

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

/// The `m` smallest of `values`, ascending, into `best[..m]` (`+∞` where fewer).
#[inline(always)]
fn smallest_m(values: impl Iterator<Item = f32>, m: usize, best: &mut [f32; MAX_M]) {
    best.fill(f32::INFINITY);
    for v in values {
        if v < best[m - 1] {
            let mut i = m - 1;
            while i > 0 && best[i - 1] > v {
                best[i] = best[i - 1];
                i -= 1;
            }
            best[i] = v;
        }
    }
}

/// Most nearest words [`nearest_exact`] returns.
pub(crate) const MAX_M: usize = 16;

/// The `m ≤ MAX_M` nearest words to `x` by exact distance (ties to the lower index), nearest
/// first, into `out` (cleared), given the estimates `est` of its distances (`k` values; the
/// padded tail is ignored), their minima per chunk of `chunk` words (`mins`, as
/// [`Table::estimate`] gives them) and the margin of the estimates. `words` is the row-major
/// codebook; `cand` is scratch.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(crate) fn nearest_exact(
    x: &[f32],
    words: &[f32],
    est: &[f32],
    mins: &[f32],
    chunk: usize,
    margin: f32,
    m: usize,
    cand: &mut Vec<(f32, usize)>,
    out: &mut Vec<(f64, usize)>,
) {
    let dim = x.len();
    let k = est.len();
    out.clear();
    cand.clear();
    let m = m.min(MAX_M).min(k);
    if m == 0 {
        return;
    }
    // The m-th smallest chunk minimum bounds the m-th smallest estimate from above (those
    // minima are m different words), so every word whose estimate is within 2·margin of the
    // m-th smallest lies in a chunk whose minimum is at most that bound + 2·margin.
    let mut best = [f32::INFINITY; MAX_M];
    smallest_m(mins.iter().copied(), m, &mut best);
    let lim = best[m - 1] + 2.0 * margin;
    // Overflowing estimates (descriptors near f32::MAX) bound nothing: measure every word.
    let all = !lim.is_finite();
    for (c, &cm) in mins.iter().enumerate() {
        if all || cm <= lim {
            let (w0, w1) = (c * chunk, ((c + 1) * chunk).min(k));
            for (w, &v) in est.iter().enumerate().take(w1).skip(w0) {
                if all || v <= lim {
                    cand.push((v, w));
                }
            }
        }
    }
    // Among those, every word that can be among the m nearest by exact distance: the m-th
    // exact distance is at most the m-th smallest estimate + margin, and such a word's
    // estimate is within margin of its exact distance.
    smallest_m(cand.iter().map(|c| c.0), m, &mut best);
    let lim = best[m - 1] + 2.0 * margin;
    for &(v, w) in cand.iter() {
        if all || !lim.is_finite() || v <= lim {
            out.push((exact_d2(x, &words[w * dim..(w + 1) * dim]), w));
        }
    }
    if out.len() > 1 {
        out.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    }
    out.truncate(m);
}
