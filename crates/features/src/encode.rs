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

/// Indices of the `n` smallest values, smallest first (ties to the lower index).
#[inline(always)]
fn smallest(d: &[f32], n: usize, out: &mut Vec<usize>) {
    out.clear();
    for (i, &v) in d.iter().enumerate() {
        if out.len() == n && v >= d[out[n - 1]] {
            continue;
        }
        let pos = out.partition_point(|&j| d[j] <= v);
        if out.len() == n {
            out.pop();
        }
        out.insert(pos, i);
    }
}

/// Solve the symmetric positive definite `a · x = 1` (size `m ≤ 16`) by Cholesky; `None` if
/// `a` is not positive definite.
fn solve_ones(a: &mut [f64], m: usize) -> Option<Vec<f64>> {
    for j in 0..m {
        let mut s = a[j * m + j];
        for k in 0..j {
            s -= a[j * m + k] * a[j * m + k];
        }
        if s.is_nan() || s <= 0.0 {
            return None;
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
    let mut y = vec![1.0; m];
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
    Some(y)
}

/// Reusable buffers of [`llc_weights`].
#[derive(Default)]
struct LlcScratch {
    z: Vec<f64>,
    c: Vec<f64>,
}

/// LLC weights of `x` on the words `near` (sum to 1).
#[inline(always)]
fn llc_weights(
    cb: &Codebook,
    x: &[f32],
    near: &[usize],
    beta: f64,
    scratch: &mut LlcScratch,
) -> Vec<f64> {
    let m = near.len();
    let dim = cb.dim();
    // z_i = word_i - x; C = Z Zᵀ.
    let z = &mut scratch.z;
    z.clear();
    for &w in near {
        z.extend(cb.word(w).iter().zip(x).map(|(&c, &v)| c as f64 - v as f64));
    }
    let c = &mut scratch.c;
    c.clear();
    c.resize(m * m, 0.0);
    for i in 0..m {
        for j in 0..=i {
            let v: f64 = (0..dim).map(|d| z[i * dim + d] * z[j * dim + d]).sum();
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
    match solve_ones(c, m) {
        Some(w) if w.iter().all(|v| v.is_finite()) && w.iter().sum::<f64>() != 0.0 => {
            let s: f64 = w.iter().sum();
            w.into_iter().map(|v| v / s).collect()
        }
        // Cannot happen for beta > 0 (C + reg·I is positive definite); fall back to the
        // nearest word rather than produce NaN.
        _ => (0..m).map(|i| if i == 0 { 1.0 } else { 0.0 }).collect(),
    }
}

impl Encoder {
    /// Encode the descriptor rows of one view (row-major, `codebook.dim()` values each).
    pub fn encode(&self, codebook: &Codebook, rows: &[f32]) -> Result<Vec<f32>> {
        // On the widest vector unit the CPU has; the work inside is inlined into it.
        pulp::Arch::new().dispatch(EncodeJob {
            encoder: self,
            codebook,
            rows,
        })
    }

    #[inline(always)]
    fn encode_inner(&self, codebook: &Codebook, rows: &[f32]) -> Result<Vec<f32>> {
        let dim = codebook.dim();
        if !rows.len().is_multiple_of(dim) {
            return Err(Error::Dimension {
                expected: dim,
                got: rows.len() % dim,
            });
        }
        let k = codebook.k();
        let mut code = vec![0.0f64; k];
        let mut dist = vec![0.0f32; k];
        let mut near = Vec::new();
        let mut scratch = LlcScratch::default();
        for (r, x) in rows.chunks_exact(dim).enumerate() {
            if x.iter().any(|v| !v.is_finite()) {
                return Err(Error::NonFinite { row: r });
            }
            match *self {
                Encoder::HardMax | Encoder::HardSum => {
                    let (w, _) = codebook.nearest(x, &mut dist);
                    match self {
                        Encoder::HardMax => code[w] = 1.0,
                        _ => code[w] += 1.0,
                    }
                }
                Encoder::LlcMax { knn, beta } | Encoder::LlcSum { knn, beta } => {
                    if knn == 0 || knn > k.min(16) || beta.is_nan() || beta <= 0.0 {
                        return Err(Error::BadParameter {
                            name: "llc",
                            why: format!(
                                "need 1 <= knn <= min(k, 16) and beta > 0, got {knn}, {beta}"
                            ),
                        });
                    }
                    codebook.distances(x, &mut dist);
                    smallest(&dist, knn, &mut near);
                    let w = llc_weights(codebook, x, &near, beta, &mut scratch);
                    let max = matches!(self, Encoder::LlcMax { .. });
                    for (&i, &v) in near.iter().zip(&w) {
                        if max {
                            code[i] = code[i].max(v);
                        } else {
                            code[i] += v;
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
    fn with_simd<S: pulp::Simd>(self, _: S) -> Self::Output {
        self.encoder.encode_inner(self.codebook, self.rows)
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

    #[test]
    fn llc_reconstructs_points_inside_the_words_hull() {
        let cb = grid_codebook();
        // The centre of the square is the mean of the four words: weights 1/4 each.
        let x = [0.5f32, 0.5];
        let mut near = Vec::new();
        let mut d = vec![0.0; 4];
        cb.distances(&x, &mut d);
        smallest(&d, 4, &mut near);
        let w = llc_weights(&cb, &x, &near, 1e-4, &mut LlcScratch::default());
        assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        for v in &w {
            assert!((v - 0.25).abs() < 1e-3, "{w:?}");
        }
        // A point on an edge: reconstruction Σ w_i c_i = x to within the regulariser.
        let x = [0.3f32, 0.0];
        cb.distances(&x, &mut d);
        smallest(&d, 3, &mut near);
        let w = llc_weights(&cb, &x, &near, 1e-6, &mut LlcScratch::default());
        for dim in 0..2 {
            let r: f64 = near
                .iter()
                .zip(&w)
                .map(|(&i, &v)| v * cb.word(i)[dim] as f64)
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

    #[test]
    fn smallest_picks_in_order() {
        let mut out = Vec::new();
        smallest(&[5.0, 1.0, 3.0, 1.0, 0.5, 9.0], 3, &mut out);
        assert_eq!(out, vec![4, 1, 3]);
    }
}
