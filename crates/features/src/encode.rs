//! Bag-of-Words encoders: many local descriptors of one object view in, one L2-normalised
//! vector of codebook length out.
//!
//! - `hard-max`: each descriptor votes for its nearest word; a word's value is 1 if any
//!   descriptor chose it (the paper's "words" read literally: a presence vector);
//! - `hard-sum`: the same votes counted (the classic histogram);
//! - `llc-max` / `llc-sum`: locality-constrained linear coding (Wang et al., CVPR 2010, their
//!   approximate solver): each descriptor is reconstructed from its `knn` nearest words by
//!   least squares with the weights summing to 1, regularised by `beta · trace`; the codes are
//!   pooled by max (as the authors' code) or by sum.
//!
//! A view with no descriptors encodes to the zero vector (the only vector that cannot be
//! normalised, and an honest "nothing seen").

use crate::codebook::Codebook;
use crate::error::{Error, Result};
use crate::nearest::{MAX_M, ROWS, nearest_exact};

/// An encoder, selectable by name (`"hard-max"`, `"hard-sum"`, `"llc-max"`, `"llc-sum"`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Encoder {
    /// Nearest word, max pooling (presence).
    HardMax,
    /// Nearest word, sum pooling (histogram).
    HardSum,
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
            Encoder::LlcMax { .. } => "llc-max",
            Encoder::LlcSum { .. } => "llc-sum",
        })
    }
}

/// Largest LLC neighbourhood.
const MAX_KNN: usize = MAX_M;

/// Solve the symmetric positive definite `a · x = 1` (size `m ≤ MAX_KNN`, row-major in the
/// first `m·m` entries) by Cholesky, into `x`; `false` if `a` is not positive definite.
fn solve_ones(a: &mut [f64], m: usize, x: &mut [f64]) -> bool {
    for j in 0..m {
        let mut s = a[j * m + j];
        for k in 0..j {
            s -= a[j * m + k] * a[j * m + k];
        }
        if s.is_nan() || s <= 0.0 {
            return false;
        }
        let l = s.sqrt();
        a[j * m + j] = l;
        for i in j + 1..m {
            let mut t = a[i * m + j];
            for k in 0..j {
                t -= a[i * m + k] * a[j * m + k];
            }
            a[i * m + j] = t / l;
        }
    }
    let y = &mut x[..m];
    y.fill(1.0);
    for i in 0..m {
        for k in 0..i {
            y[i] -= a[i * m + k] * y[k];
        }
        y[i] /= a[i * m + i];
    }
    for i in (0..m).rev() {
        for k in i + 1..m {
            y[i] -= a[k * m + i] * y[k];
        }
        y[i] /= a[i * m + i];
    }
    true
}

/// LLC weights of `x` on the words `near` (sum to 1), into `w[..near.len()]`. `near` holds
/// each word's exact squared distance to `x`, `xn` is `‖x‖²` in `f64`.
#[inline(always)]
fn llc_weights(cb: &Codebook, xn: f64, near: &[(f64, usize)], beta: f64, w: &mut [f64; MAX_KNN]) {
    let m = near.len();
    let t = cb.table();
    // C_ij = (c_i − x)·(c_j − x) = c_i·c_j − x·c_i − x·c_j + ‖x‖², with
    // x·c_i = (‖x‖² + ‖c_i‖² − ‖x − c_i‖²) / 2 from the exact distance: no pass over the
    // dimensions. (Rounding: a few ulps of ‖c‖², far below the regulariser.)
    let mut xc = [0.0f64; MAX_KNN];
    for (v, &(d2, i)) in xc.iter_mut().zip(near) {
        *v = 0.5 * (xn + t.norm2(i) - d2);
    }
    let mut c = [0.0f64; MAX_KNN * MAX_KNN];
    for i in 0..m {
        for j in 0..=i {
            let v = t.gram(near[i].1, near[j].1) - xc[i] - xc[j] + xn;
            c[i * m + j] = v;
            c[j * m + i] = v;
        }
    }
    let trace: f64 = (0..m).map(|i| c[i * m + i]).sum();
    let reg = if trace > 0.0 {
        beta * trace
    } else {
        beta.max(1e-12)
    };
    for i in 0..m {
        c[i * m + i] += reg;
    }
    let solved = solve_ones(&mut c, m, w);
    let s: f64 = w[..m].iter().sum();
    if solved && w[..m].iter().all(|v| v.is_finite()) && s != 0.0 {
        w[..m].iter_mut().for_each(|v| *v /= s);
    } else {
        // Cannot happen for beta > 0 (C + reg·I is positive definite); fall back to the
        // nearest word rather than produce NaN.
        w[..m].fill(0.0);
        w[0] = 1.0;
    }
}

impl Encoder {
    /// Encode the descriptor rows of one view (row-major, `codebook.dim()` values each).
    ///
    /// Each descriptor's nearest words are those of an exact brute-force search (squared
    /// distances in `f64`, ties to the lower index), found by a blocked `f32` matrix product
    /// and an exact check of the few words its rounding cannot separate (`nearest.rs`).
    pub fn encode(&self, codebook: &Codebook, rows: &[f32]) -> Result<Vec<f32>> {
        // On the widest vector unit the CPU has; the work inside is inlined into it.
        pulp::Arch::new().dispatch(EncodeJob {
            encoder: self,
            codebook,
            rows,
        })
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
        if let Some(pos) = rows.iter().position(|v| !v.is_finite()) {
            return Err(Error::NonFinite { row: pos / dim });
        }
        match *self {
            Encoder::HardMax | Encoder::HardSum => Ok(1),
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

    #[inline(always)]
    fn encode_inner<S: pulp::Simd>(
        &self,
        simd: S,
        codebook: &Codebook,
        rows: &[f32],
    ) -> Result<Vec<f32>> {
        let k = codebook.k();
        let mut code = vec![0.0f64; k];
        if rows.is_empty() {
            return Ok(vec![0.0; k]);
        }
        let m = self.check(codebook, rows)?;
        let dim = codebook.dim();
        let table = codebook.table();
        let kp = table.padded();
        let lanes = S::F32_LANES;
        let nc = kp / lanes;
        let mut est = vec![0.0f32; ROWS * kp];
        let mut mins = vec![0.0f32; ROWS * nc];
        let mut xt = Vec::new();
        let mut cand = Vec::with_capacity(4 * m + 16);
        let mut near = Vec::with_capacity(2 * m + 8);
        let mut idx = [0usize; MAX_KNN];
        let mut w = [0.0f64; MAX_KNN];
        for block in rows.chunks(ROWS * dim) {
            let xn = table.estimate(simd, block, &mut xt, &mut est, &mut mins);
            for (r, x) in block.chunks_exact(dim).enumerate() {
                let e = &est[r * kp..r * kp + k];
                let mn = &mins[r * nc..(r + 1) * nc];
                let margin = table.margin(xn[r]);
                nearest_exact(
                    x,
                    codebook.words(),
                    e,
                    mn,
                    lanes,
                    margin,
                    m,
                    &mut cand,
                    &mut near,
                );
                match *self {
                    Encoder::HardMax => code[near[0].1] = 1.0,
                    Encoder::HardSum => code[near[0].1] += 1.0,
                    Encoder::LlcMax { beta, .. } | Encoder::LlcSum { beta, .. } => {
                        for (i, &(_, n)) in idx.iter_mut().zip(&near) {
                            *i = n;
                        }
                        let xn64 = x.iter().map(|&v| v as f64 * v as f64).sum();
                        llc_weights(codebook, xn64, &near, beta, &mut w);
                        let max = matches!(self, Encoder::LlcMax { .. });
                        for (&i, &v) in idx[..m].iter().zip(&w[..m]) {
                            if max {
                                code[i] = code[i].max(v);
                            } else {
                                code[i] += v;
                            }
                        }
                    }
                }
            }
        }
        let norm = code.iter().map(|v| v * v).sum::<f64>().sqrt();
        Ok(code
            .into_iter()
            .map(|v| if norm > 0.0 { (v / norm) as f32 } else { 0.0 })
            .collect())
    }
}

/// [`Encoder::encode`]'s work as a job for `pulp`'s runtime dispatch.
struct EncodeJob<'a> {
    encoder: &'a Encoder,
    codebook: &'a Codebook,
    rows: &'a [f32],
}

impl pulp::WithSimd for EncodeJob<'_> {
    type Output = Result<Vec<f32>>;
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, simd: S) -> Self::Output {
        self.encoder.encode_inner(simd, self.codebook, self.rows)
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

    fn norm2(x: &[f32]) -> f64 {
        x.iter().map(|&v| v as f64 * v as f64).sum()
    }

    #[test]
    fn llc_reconstructs_points_inside_the_words_hull() {
        let cb = grid_codebook();
        // The centre of the square is the mean of the four words: weights 1/4 each.
        let x = [0.5f32, 0.5];
        let near = brute_d(&cb, &x, 4);
        let mut w = [0.0; MAX_KNN];
        llc_weights(&cb, norm2(&x), &near, 1e-4, &mut w);
        assert!((w[..4].iter().sum::<f64>() - 1.0).abs() < 1e-12);
        for v in &w[..4] {
            assert!((v - 0.25).abs() < 1e-3, "{w:?}");
        }
        // A point on an edge: reconstruction Σ w_i c_i = x to within the regulariser.
        let x = [0.3f32, 0.0];
        let near = brute_d(&cb, &x, 3);
        llc_weights(&cb, norm2(&x), &near, 1e-6, &mut w);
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
        let mut mins = vec![0.0; ROWS * kp];
        let (mut xt, mut cand, mut near) = (Vec::new(), Vec::new(), Vec::new());
        let mut checked = 0;
        for t in 0..60 {
            let mut x = base.clone();
            x[t % dim] += 1e-3 * (t % 11) as f32;
            x[(t * 3) % dim] -= 5e-4 * (t % 4) as f32;
            // The portable kernel here; the encoder below runs the CPU's vector unit.
            let xn = table.estimate(pulp::Scalar::new(), &x, &mut xt, &mut est, &mut mins);
            for m in [1, 5] {
                let (e, mn, mg) = (&est[..cb.k()], &mins[..kp], table.margin(xn[0]));
                nearest_exact(&x, cb.words(), e, mn, 1, mg, m, &mut cand, &mut near);
                let got: Vec<usize> = near.iter().map(|p| p.1).collect();
                assert_eq!(got, brute(&cb, &x, m), "descriptor {t}, m = {m}");
            }
            checked += 1;
        }
        assert_eq!(checked, 60);
        // The same through the encoder (on the CPU's own vector unit).
        let x: Vec<f32> = base.iter().map(|v| v + 4e-4).collect();
        let code = Encoder::HardSum.encode(&cb, &x).unwrap();
        let w = brute(&cb, &x, 1)[0];
        assert_eq!(code[w], 1.0);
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
