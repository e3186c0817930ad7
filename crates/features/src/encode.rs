//! Bag-of-Words encoders: many local descriptors of one object view in, one L2-normalised
//! vector of codebook length out.
//!
//! - `hard-max`: each descriptor votes for its nearest word; a word's value is 1 if any
//!   descriptor chose it (the paper's "words" read literally: a presence vector);
//! - `hard-sum`: the same votes counted (the classic histogram);
//! - `hard-sqrt`: that histogram's square root (the Hellinger map: Euclidean distance between
//!   two codes is then the Hellinger distance between the histograms, which weighs a word a
//!   few stray descriptors fall on far less than presence does, and a dominant word less than
//!   the plain histogram does);
//! - `llc-max` / `llc-sum`: locality-constrained linear coding (Wang et al., CVPR 2010, their
//!   approximate solver): each descriptor is reconstructed from its `knn` nearest words by
//!   least squares with the weights summing to 1, regularised by `beta · trace`; the codes are
//!   pooled by max (as the authors' code) or by sum.
//!
//! A view with no descriptors encodes to the zero vector (the only vector that cannot be
//! normalised, and an honest "nothing seen").

use rayon::prelude::*;

use crate::codebook::Codebook;
use crate::error::{Error, Result};
use crate::llc::LlcBlock;
use crate::nearest::{MAX_M, ROWS, Table, nearest_exact};
use crate::prune::{BlockSearch, DIMS};

/// An encoder, selectable by name (`"hard-max"`, `"hard-sum"`, `"hard-sqrt"`, `"llc-max"`,
/// `"llc-sum"`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Encoder {
    /// Nearest word, max pooling (presence).
    HardMax,
    /// Nearest word, sum pooling (histogram).
    HardSum,
    /// Nearest word, sum pooling, square root (Hellinger).
    HardSqrt,
    /// LLC codes, max pooling.
    LlcMax {
        /// Nearest words per descriptor (the authors use 5).
        knn: usize,
        /// Regulariser, relative to the trace of the local covariance (the authors use 1e-4).
        beta: f64,
    },
    /// LLC codes, sum pooling.
    LlcSum {
        /// Nearest words per descriptor.
        knn: usize,
        /// Regulariser, relative to the trace of the local covariance.
        beta: f64,
    },
}

impl std::str::FromStr for Encoder {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s.to_ascii_lowercase().as_str() {
            "hard-max" => Ok(Encoder::HardMax),
            "hard-sum" => Ok(Encoder::HardSum),
            "hard-sqrt" => Ok(Encoder::HardSqrt),
            "llc-max" | "llc" => Ok(Encoder::LlcMax { knn: 5, beta: 1e-4 }),
            "llc-sum" => Ok(Encoder::LlcSum { knn: 5, beta: 1e-4 }),
            _ => Err(Error::UnknownEncoder(s.to_string())),
        }
    }
}

impl std::fmt::Display for Encoder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Encoder::HardMax => "hard-max",
            Encoder::HardSum => "hard-sum",
            Encoder::HardSqrt => "hard-sqrt",
            Encoder::LlcMax { .. } => "llc-max",
            Encoder::LlcSum { .. } => "llc-sum",
        })
    }
}

impl Encoder {
    /// What the encoder does, in words (for reports).
    pub fn words(&self) -> &'static str {
        match self {
            Encoder::HardMax => "hard assignment with max pooling (presence)",
            Encoder::HardSum => "hard assignment with sum pooling (histogram)",
            Encoder::HardSqrt => "hard assignment, the histogram's square root (Hellinger)",
            Encoder::LlcMax { .. } => "LLC codes with max pooling",
            Encoder::LlcSum { .. } => "LLC codes with sum pooling",
        }
    }
}

/// Largest LLC neighbourhood.
const MAX_KNN: usize = MAX_M;

/// Descriptors per chunk of a view (a whole number of the search's blocks). Each chunk is
/// searched and pooled on its own, on the rayon pool when a view has more than one, and the
/// chunks' pooled codes are combined in order: the code does not depend on the number of
/// threads. Small enough that the largest views (≈ 3000 descriptors) split evenly over two
/// threads, large enough that each chunk's scratch and task cost (a few µs) stay negligible.
const CHUNK: usize = 32 * ROWS;

impl Encoder {
    /// Encode the descriptor rows of one view (row-major, `codebook.dim()` values each).
    ///
    /// Each descriptor's nearest words are those of an exact brute-force search (squared
    /// distances in `f64`, ties to the lower index), found by a blocked `f32` matrix product
    /// and an exact check of the few words its rounding cannot separate (`nearest.rs`).
    ///
    /// A view of more than a few hundred descriptors is split into chunks searched on the
    /// current rayon pool; the result is the same for any number of threads.
    pub fn encode(&self, codebook: &Codebook, rows: &[f32]) -> Result<Vec<f32>> {
        let k = codebook.k();
        if rows.is_empty() {
            return Ok(vec![0.0; k]);
        }
        let m = self.check(codebook, rows)?;
        let step = CHUNK * codebook.dim();
        let mut code = if rows.len() <= step {
            self.pool(codebook, rows, m)
        } else {
            let parts: Vec<Vec<f64>> = rows
                .par_chunks(step)
                .map(|chunk| self.pool(codebook, chunk, m))
                .collect();
            let by_max = matches!(self, Encoder::HardMax | Encoder::LlcMax { .. });
            let mut parts = parts.into_iter();
            let mut code = parts.next().expect("a view of several chunks");
            for part in parts {
                for (c, p) in code.iter_mut().zip(part) {
                    *c = if by_max { c.max(p) } else { *c + p };
                }
            }
            code
        };
        if matches!(self, Encoder::HardSqrt) {
            code.iter_mut().for_each(|v| *v = v.sqrt());
        }
        let norm = code.iter().map(|v| v * v).sum::<f64>().sqrt();
        Ok(code
            .into_iter()
            .map(|v| if norm > 0.0 { (v / norm) as f32 } else { 0.0 })
            .collect())
    }

    /// The pooled, not yet normalised code of checked descriptor rows, `m` nearest words
    /// each. On the widest vector unit the CPU has; the work inside is inlined into it, one
    /// function for the hard encoders and one for LLC (each then compiled for itself).
    fn pool(&self, codebook: &Codebook, rows: &[f32], m: usize) -> Vec<f64> {
        let arch = pulp::Arch::new();
        match self {
            Encoder::HardMax | Encoder::HardSum | Encoder::HardSqrt => {
                arch.dispatch(PoolJob::<false> {
                    encoder: self,
                    codebook,
                    rows,
                    m,
                })
            }
            Encoder::LlcMax { .. } | Encoder::LlcSum { .. } => arch.dispatch(PoolJob::<true> {
                encoder: self,
                codebook,
                rows,
                m,
            }),
        }
    }

    /// Check the rows and the parameters; the number of nearest words each row needs.
    fn check(&self, codebook: &Codebook, rows: &[f32]) -> Result<usize> {
        let dim = codebook.dim();
        if !rows.len().is_multiple_of(dim) {
            return Err(Error::Dimension {
                expected: dim,
                got: rows.len() % dim,
            });
        }
        // A fold (no early exit) the compiler vectorises; the position only on failure.
        if !rows.iter().fold(true, |ok, v| ok & v.is_finite())
            && let Some(pos) = rows.iter().position(|v| !v.is_finite())
        {
            return Err(Error::NonFinite { row: pos / dim });
        }
        match *self {
            Encoder::HardMax | Encoder::HardSum | Encoder::HardSqrt => Ok(1),
            Encoder::LlcMax { knn, beta } | Encoder::LlcSum { knn, beta } => {
                if knn == 0 || knn > codebook.k().min(MAX_KNN) || beta.is_nan() || beta <= 0.0 {
                    return Err(Error::BadParameter {
                        name: "llc",
                        why: format!(
                            "need 1 <= knn <= min(k, {MAX_KNN}) and beta > 0, got {knn}, {beta}"
                        ),
                    });
                }
                Ok(knn)
            }
        }
    }

    /// [`Encoder::pool`] on `simd`; `LLC` tells the encoder's kind.
    #[inline(always)]
    fn pool_inner<S: pulp::Simd, const LLC: bool>(
        &self,
        simd: S,
        codebook: &Codebook,
        rows: &[f32],
        m: usize,
    ) -> Vec<f64> {
        let mut code = vec![0.0f64; codebook.k()];
        let dim = codebook.dim();
        let table = codebook.table();
        let kp = table.padded();
        let lanes = S::F32_LANES;
        // Scratch for the whole view: nothing is allocated per descriptor.
        let mut est = vec![0.0f32; ROWS * kp];
        let mut mins = vec![0.0f32; ROWS * lanes];
        let mut pad = Vec::new();
        let mut x64 = vec![0.0f64; dim];
        let mut cand = vec![(0.0f32, 0u32); kp];
        let mut near = Vec::with_capacity(kp);
        let mut w = [0.0f64; MAX_KNN];
        let llc = match *self {
            Encoder::LlcMax { beta, .. } | Encoder::LlcSum { beta, .. } => Some(beta),
            _ => None,
        };
        let mut block_llc = LlcBlock::new(m, llc.unwrap_or(1.0));
        let mut y = [0.0f32; ROWS * DIMS];
        // The pruned search's scratch, only for a codebook that has the bound.
        let mut pruned = table.pruning().map(|p| (p, BlockSearch::new(table)));
        for block in rows.chunks(ROWS * dim) {
            block_llc.clear();
            if let Some((p, search)) = pruned.as_mut() {
                // The pruning bound's product over the projections, then the block's search.
                p.project(simd, block, &mut pad, &mut y);
                let yn = p
                    .reduced()
                    .estimate(simd, &y, &mut pad, &mut est, &mut mins);
                search.run(simd, table, p, block, &est, &mins, &yn, m);
                for r in 0..block.len() / dim {
                    self.vote::<LLC>(&mut code, &mut block_llc, table, search.near(r));
                }
            } else {
                // The full product, then each row's search.
                let xn = table.estimate(simd, block, &mut pad, &mut est, &mut mins);
                for (r, x) in block.chunks_exact(dim).enumerate() {
                    for (a, &b) in x64.iter_mut().zip(x) {
                        *a = b as f64;
                    }
                    let (e, mn) = (
                        &est[r * kp..(r + 1) * kp],
                        &mins[r * lanes..(r + 1) * lanes],
                    );
                    let margin = table.margin(xn[r]);
                    nearest_exact(simd, table, &x64, e, mn, margin, m, &mut cand, &mut near);
                    self.vote::<LLC>(&mut code, &mut block_llc, table, &near);
                }
            }
            if LLC {
                // The block's small systems together, one per vector lane.
                block_llc.solve(simd);
                let max = matches!(self, Encoder::LlcMax { .. });
                for r in 0..block_llc.len() {
                    let words = block_llc.weights(r, &mut w);
                    for (&i, &v) in words.iter().zip(&w) {
                        if max {
                            code[i] = code[i].max(v);
                        } else {
                            code[i] += v;
                        }
                    }
                }
            }
        }
        code
    }
}

impl Encoder {
    /// Count a descriptor's nearest words (`near`, any order) into `code` (hard encoders),
    /// or queue its local system in `llc`.
    #[inline(always)]
    fn vote<const LLC: bool>(
        &self,
        code: &mut [f64],
        llc: &mut LlcBlock,
        table: &Table,
        near: &[(f64, usize)],
    ) {
        if LLC {
            llc.push(table, near);
        } else if matches!(self, Encoder::HardMax) {
            code[near[0].1] = 1.0;
        } else {
            code[near[0].1] += 1.0;
        }
    }
}

/// [`Encoder::pool`]'s work as a job for `pulp`'s runtime dispatch (`LLC`: the encoder's
/// kind).
struct PoolJob<'a, const LLC: bool> {
    encoder: &'a Encoder,
    codebook: &'a Codebook,
    rows: &'a [f32],
    m: usize,
}

impl<const LLC: bool> pulp::WithSimd for PoolJob<'_, LLC> {
    type Output = Vec<f64>;
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, simd: S) -> Self::Output {
        self.encoder
            .pool_inner::<S, LLC>(simd, self.codebook, self.rows, self.m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid_codebook() -> Codebook {
        // Four words at the corners of a unit square in 2-D.
        Codebook::from_words(vec![0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 1.0, 1.0], 2).unwrap()
    }

    #[test]
    fn hard_encoders_count_and_flag_nearest_words() {
        let cb = grid_codebook();
        let rows = [0.1, 0.1, 0.2, -0.1, 0.9, 0.1, 0.05, 0.0];
        let sum = Encoder::HardSum.encode(&cb, &rows).unwrap();
        let n = (9.0f32 + 1.0).sqrt();
        for (g, w) in sum.iter().zip([3.0 / n, 1.0 / n, 0.0, 0.0]) {
            assert!((g - w).abs() < 1e-6);
        }
        let max = Encoder::HardMax.encode(&cb, &rows).unwrap();
        let s = 2.0f32.sqrt();
        for (g, w) in max.iter().zip([1.0 / s, 1.0 / s, 0.0, 0.0]) {
            assert!((g - w).abs() < 1e-6);
        }
        assert_eq!(Encoder::HardSum.encode(&cb, &[]).unwrap(), vec![0.0; 4]);
        // Hellinger: √3 and √1 over √(3 + 1).
        let sqrt = Encoder::HardSqrt.encode(&cb, &rows).unwrap();
        for (g, w) in sqrt.iter().zip([(0.75f32).sqrt(), 0.5, 0.0, 0.0]) {
            assert!((g - w).abs() < 1e-6);
        }
    }

    /// The `m` nearest words by brute force in f64 (ties to the lower index).
    fn brute(cb: &Codebook, x: &[f32], m: usize) -> Vec<usize> {
        brute_d(cb, x, m).into_iter().map(|p| p.1).collect()
    }

    /// The same with the distances.
    fn brute_d(cb: &Codebook, x: &[f32], m: usize) -> Vec<(f64, usize)> {
        let mut d: Vec<(f64, usize)> = (0..cb.k())
            .map(|w| (crate::nearest::exact_d2(x, cb.word(w)), w))
            .collect();
        d.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        d.truncate(m);
        d
    }

    /// LLC weights of `x` on its `m` nearest words, through a block of one system on the
    /// portable (one-lane) kernel.
    fn llc_one(cb: &Codebook, x: &[f32], m: usize, beta: f64) -> (Vec<(f64, usize)>, Vec<f64>) {
        let near = brute_d(cb, x, m);
        let mut block = LlcBlock::new(m, beta);
        block.push(cb.table(), &near);
        block.solve(pulp::Scalar::new());
        let mut w = [0.0; MAX_KNN];
        let words = block.weights(0, &mut w).to_vec();
        assert_eq!(words, near.iter().map(|p| p.1).collect::<Vec<_>>());
        (near, w[..m].to_vec())
    }

    #[test]
    fn llc_reconstructs_points_inside_the_words_hull() {
        let cb = grid_codebook();
        // The centre of the square is the mean of the four words: weights 1/4 each.
        let (_, w) = llc_one(&cb, &[0.5, 0.5], 4, 1e-4);
        assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        for v in &w {
            assert!((v - 0.25).abs() < 1e-3, "{w:?}");
        }
        // A point on an edge: reconstruction Σ w_i c_i = x to within the regulariser.
        let x = [0.3f32, 0.0];
        let (near, w) = llc_one(&cb, &x, 3, 1e-6);
        for dim in 0..2 {
            let r: f64 = near
                .iter()
                .zip(&w)
                .map(|(&(_, i), &v)| v * cb.word(i)[dim] as f64)
                .sum();
            assert!((r - x[dim] as f64).abs() < 1e-3);
        }
        let enc = Encoder::LlcSum { knn: 4, beta: 1e-4 };
        let code = enc.encode(&cb, &[0.5, 0.5]).unwrap();
        for v in &code {
            assert!((v - 0.5).abs() < 1e-3);
        }
        let norm: f32 = code.iter().map(|v| v * v).sum();
        assert!((norm - 1.0).abs() < 1e-5);
    }

    /// Words closer together than f32 rounding of `‖x‖² + ‖c‖² − 2x·c` can separate (at a
    /// large norm): the blocked estimate alone would pick among them by rounding noise; the
    /// exact check must give the brute-force answer.
    #[test]
    fn near_ties_are_decided_exactly() {
        let dim = 33;
        let base: Vec<f32> = (0..dim).map(|d| 100.0 + (d % 7) as f32).collect();
        let mut words = Vec::new();
        for w in 0..40 {
            let mut c = base.clone();
            // Tiny, distinct offsets in different dimensions.
            c[w % dim] += 1e-3 * (w as f32 + 1.0);
            c[(w * 5 + 3) % dim] -= 7e-4 * (w % 3) as f32;
            words.extend(c);
        }
        let cb = Codebook::from_words(words, dim).unwrap();
        let table = cb.table();
        let kp = table.padded();
        let mut est = vec![0.0; ROWS * kp];
        let mut mins = vec![0.0; ROWS];
        let (mut pad, mut near) = (Vec::new(), Vec::new());
        let mut cand = vec![(0.0, 0u32); kp];
        let mut checked = 0;
        for t in 0..60 {
            let mut x = base.clone();
            x[t % dim] += 1e-3 * (t % 11) as f32;
            x[(t * 3) % dim] -= 5e-4 * (t % 4) as f32;
            let x64: Vec<f64> = x.iter().map(|&v| v as f64).collect();
            // The portable kernel here (one lane: m = 5 takes the path for more neighbours
            // than lanes); the encoder below runs the CPU's vector unit.
            let simd = pulp::Scalar::new();
            let xn = table.estimate(simd, &x, &mut pad, &mut est, &mut mins);
            for m in [1, 5] {
                let (e, mn, mg) = (&est[..kp], &mins[..1], table.margin(xn[0]));
                nearest_exact(simd, table, &x64, e, mn, mg, m, &mut cand, &mut near);
                near.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
                let got: Vec<usize> = near.iter().map(|p| p.1).collect();
                assert_eq!(got, brute(&cb, &x, m), "descriptor {t}, m = {m}");
            }
            checked += 1;
        }
        assert_eq!(checked, 60);
        // The same through the encoder (on the CPU's own vector unit): the hard code's word
        // and the support of the LLC code are the brute-force nearest words.
        let llc = Encoder::LlcSum { knn: 5, beta: 1e-4 };
        for t in 0..20 {
            let x: Vec<f32> = base
                .iter()
                .enumerate()
                .map(|(d, v)| v + 4e-4 + 1e-4 * ((d * 7 + t) % 5) as f32)
                .collect();
            let code = Encoder::HardSum.encode(&cb, &x).unwrap();
            assert_eq!(code[brute(&cb, &x, 1)[0]], 1.0);
            let code = llc.encode(&cb, &x).unwrap();
            let mut support: Vec<usize> = (0..cb.k()).filter(|&i| code[i] != 0.0).collect();
            let mut want = brute(&cb, &x, 5);
            support.sort();
            want.sort();
            assert_eq!(support, want, "descriptor {t}");
        }
    }

    #[test]
    fn names_round_trip_and_bad_input_is_refused() {
        for name in ["hard-max", "hard-sum", "llc-max", "llc-sum"] {
            let e: Encoder = name.parse().unwrap();
            assert_eq!(e.to_string(), name);
        }
        assert!(matches!(
            "bow".parse::<Encoder>(),
            Err(Error::UnknownEncoder(_))
        ));
        let cb = grid_codebook();
        assert!(matches!(
            Encoder::HardMax.encode(&cb, &[1.0, 2.0, 3.0]),
            Err(Error::Dimension { .. })
        ));
        assert!(matches!(
            Encoder::HardMax.encode(&cb, &[1.0, f32::NAN]),
            Err(Error::NonFinite { row: 0 })
        ));
        let too_many = Encoder::LlcMax { knn: 5, beta: 1e-4 };
        assert!(too_many.encode(&cb, &[0.0, 0.0]).is_err());
    }
}
