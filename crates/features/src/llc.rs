//! Locality-constrained linear coding weights (Wang et al., CVPR 2010, their approximate
//! solver), for a block of descriptors at once.
//!
//! A descriptor `x` with nearest words `c_1 … c_m` gets the weights `w` that minimise
//! `‖x − Σ w_i c_i‖²` subject to `Σ w_i = 1`, regularised: `(C + β·tr(C)·I) w = 1`, then `w`
//! divided by its sum, with `C_ij = (c_i − x)·(c_j − x)`.
//!
//! Each small system is cheap but one long chain of dependent square roots and products, so
//! the systems of a block are solved together, one descriptor per `f64` vector lane: the same
//! operations in the same order as one system alone, so the result does not depend on the
//! lane width.

use pulp::Simd;

use crate::nearest::{MAX_M, Table};

/// Descriptors a block holds (at least [`crate::nearest::ROWS`], a multiple of every vector
/// width in `f64` lanes up to 8).
pub(crate) const BATCH: usize = 8;

const _: () = assert!(BATCH >= crate::nearest::ROWS);

/// The local systems of up to [`BATCH`] descriptors with `m` nearest words each, stored by
/// entry then descriptor (`entry · BATCH + row`), so one load gives an entry of every system.
pub(crate) struct LlcBlock {
    m: usize,
    beta: f64,
    rows: usize,
    /// `C + reg·I`, `m × m` entries of which the lower triangle is used, then its Cholesky
    /// factor.
    c: Vec<f64>,
    /// Weights, `m` entries.
    w: Vec<f64>,
    /// The words, `m` per row (row-major: `row · m + i`).
    words: Vec<usize>,
    /// Their exact squared distances, the same layout (the nearest is the code of a system
    /// that cannot be solved).
    dist: Vec<f64>,
}

impl LlcBlock {
    /// An empty block for `m ≤ MAX_M` words per descriptor and regulariser `beta > 0`.
    pub(crate) fn new(m: usize, beta: f64) -> LlcBlock {
        assert!((1..=MAX_M).contains(&m));
        LlcBlock {
            m,
            beta,
            rows: 0,
            c: vec![0.0; m * m * BATCH],
            w: vec![0.0; m * BATCH],
            words: vec![0; m * BATCH],
            dist: vec![0.0; m * BATCH],
        }
    }

    /// Empty the block.
    pub(crate) fn clear(&mut self) {
        self.rows = 0;
    }

    /// Add the system of a descriptor, given its `m` nearest words with their exact squared
    /// distances (`near`, any order). At most [`BATCH`] per block.
    #[inline(always)]
    pub(crate) fn push(&mut self, table: &Table, near: &[(f64, usize)]) {
        let (m, r) = (self.m, self.rows);
        debug_assert!(near.len() == m && r < BATCH);
        // C_ij = c_i·c_j − x·c_i − x·c_j + ‖x‖² with x·c_i = (‖x‖² + ‖c_i‖² − d_i) / 2 (d_i the
        // exact squared distance) is C_ij = c_i·c_j + h_i + h_j, h_i = (d_i − ‖c_i‖²) / 2:
        // ‖x‖² cancels, so nothing is computed over the dimensions and nothing of the size of
        // ‖x‖² is subtracted away; the diagonal is d_i itself.
        let mut h = [0.0f64; MAX_M];
        let mut trace = 0.0;
        for (i, (v, &(d2, w))) in h.iter_mut().zip(near).enumerate() {
            *v = 0.5 * (d2 - table.norm2(w));
            self.words[r * m + i] = w;
            self.dist[r * m + i] = d2;
            trace += d2;
        }
        let reg = if trace > 0.0 {
            self.beta * trace
        } else {
            self.beta.max(1e-12)
        };
        // The lower triangle only: all the solver reads.
        for i in 0..m {
            for j in 0..i {
                let v = table.gram(near[i].1, near[j].1) + h[i] + h[j];
                self.c[(i * m + j) * BATCH + r] = v;
            }
            self.c[(i * m + i) * BATCH + r] = near[i].0 + reg;
        }
        self.rows += 1;
    }

    /// Solve every system of the block.
    #[inline(always)]
    pub(crate) fn solve<S: Simd>(&mut self, simd: S) {
        let (m, lanes) = (self.m, S::F64_LANES);
        debug_assert!(BATCH.is_multiple_of(lanes));
        // Unused rows of the last vector get the identity: finite, and ignored.
        let used = self.rows.div_ceil(lanes) * lanes;
        for r in self.rows..used {
            for i in 0..m {
                for j in 0..=i {
                    self.c[(i * m + j) * BATCH + r] = if i == j { 1.0 } else { 0.0 };
                }
            }
        }
        for r0 in (0..used).step_by(lanes) {
            if m == 5 {
                // The default neighbourhood as a constant: every loop below unrolls.
                solve_ones(simd, &mut self.c, &mut self.w, 5, r0);
            } else {
                solve_ones(simd, &mut self.c, &mut self.w, m, r0);
            }
        }
    }

    /// Row `r`'s words and weights (summing to 1), after [`LlcBlock::solve`].
    #[inline(always)]
    pub(crate) fn weights(&self, r: usize, out: &mut [f64; MAX_M]) -> &[usize] {
        let m = self.m;
        let words = &self.words[r * m..(r + 1) * m];
        let mut s = 0.0;
        let mut finite = true;
        for (i, o) in out[..m].iter_mut().enumerate() {
            *o = self.w[i * BATCH + r];
            s += *o;
            finite &= o.is_finite();
        }
        if finite && s != 0.0 {
            let inv = 1.0 / s;
            out[..m].iter_mut().for_each(|v| *v *= inv);
        } else {
            // Cannot happen for beta > 0 (C + reg·I is positive definite; a pivot ≤ 0 or
            // NaN makes the weights NaN); fall back to the nearest word rather than NaN.
            let dist = &self.dist[r * m..(r + 1) * m];
            let mut best = 0;
            for i in 1..m {
                if dist[i]
                    .total_cmp(&dist[best])
                    .then(words[i].cmp(&words[best]))
                    .is_lt()
                {
                    best = i;
                }
            }
            out[..m].fill(0.0);
            out[best] = 1.0;
        }
        words
    }

    /// Number of systems in the block.
    pub(crate) fn len(&self) -> usize {
        self.rows
    }
}

/// Solve `a · w = 1` by Cholesky for the `S::F64_LANES` systems starting at row `r0` of the
/// block layout (`a`: `m × m` entries of which only the lower triangle is read, `w`: `m`),
/// that triangle overwritten by the factor.
#[inline(always)]
fn solve_ones<S: Simd>(simd: S, a: &mut [f64], w: &mut [f64], m: usize, r0: usize) {
    let lanes = S::F64_LANES;
    let at = |e: usize| e * BATCH + r0..e * BATCH + r0 + lanes;
    let get = |v: &[f64], e: usize| S::as_simd_f64s(&v[at(e)]).0[0];
    let set = |v: &mut [f64], e: usize, x: S::f64s| S::as_mut_simd_f64s(&mut v[at(e)]).0[0] = x;
    let one = simd.splat_f64s(1.0);
    // Factor: each column divides once, by its pivot, and multiplies after that.
    let mut inv = [one; MAX_M];
    for j in 0..m {
        let mut s = get(a, j * m + j);
        for k in 0..j {
            let l = get(a, j * m + k);
            s = simd.sub_f64s(s, simd.mul_f64s(l, l));
        }
        let r = simd.div_f64s(one, simd.sqrt_f64s(s));
        inv[j] = r;
        for i in j + 1..m {
            let mut t = get(a, i * m + j);
            for k in 0..j {
                t = simd.sub_f64s(t, simd.mul_f64s(get(a, i * m + k), get(a, j * m + k)));
            }
            set(a, i * m + j, simd.mul_f64s(t, r));
        }
    }
    // L y = 1, then Lᵀ w = y.
    for i in 0..m {
        let mut y = one;
        for k in 0..i {
            y = simd.sub_f64s(y, simd.mul_f64s(get(a, i * m + k), get(w, k)));
        }
        set(w, i, simd.mul_f64s(y, inv[i]));
    }
    for i in (0..m).rev() {
        let mut y = get(w, i);
        for k in i + 1..m {
            y = simd.sub_f64s(y, simd.mul_f64s(get(a, k * m + i), get(w, k)));
        }
        set(w, i, simd.mul_f64s(y, inv[i]));
    }
}
