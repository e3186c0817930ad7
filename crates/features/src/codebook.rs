//! Visual-word codebooks: k-means (k-means++ seeding, Lloyd iterations or Sculley's mini-batch
//! updates) over descriptor rows, and a versioned file format.
//!
//! Every random choice comes from a ChaCha8 generator seeded by [`KMeansParams::seed`], and
//! the parallel parts are reductions whose result does not depend on the thread count, so
//! the same data and seed give the same codebook on any machine.

use std::path::Path;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::nearest::Table;

/// The codebook file format this build writes and reads.
pub const FORMAT_VERSION: u32 = 1;
const FORMAT_NAME: &str = "gpsort-codebook";

/// How the words are fitted.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Algorithm {
    /// Full-batch Lloyd iterations: exact, `O(n·k·dim)` per iteration.
    Lloyd,
    /// Mini-batch k-means (Sculley, WWW 2010): per-word learning rates `1/count`, for millions
    /// of descriptors.
    MiniBatch {
        /// Descriptors per update step.
        batch: usize,
    },
}

/// Parameters of [`Codebook::train`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KMeansParams {
    /// Number of words.
    pub k: usize,
    /// Seed of every random choice.
    pub seed: u64,
    /// Iteration cap (Lloyd iterations, or epochs of mini-batch steps).
    pub max_iter: usize,
    /// Convergence tolerance, relative to the data's mean per-dimension variance (as
    /// scikit-learn): stop when the words move by less than `tol · mean variance` in total
    /// squared distance.
    pub tol: f64,
    /// Lloyd or mini-batch.
    pub algorithm: Algorithm,
}

impl Default for KMeansParams {
    fn default() -> Self {
        KMeansParams {
            k: 256,
            seed: 0,
            max_iter: 100,
            tol: 1e-4,
            algorithm: Algorithm::Lloyd,
        }
    }
}

/// How training went.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainReport {
    /// Lloyd iterations or mini-batch steps run.
    pub iterations: usize,
    /// Whether the tolerance was met before the cap.
    pub converged: bool,
    /// Sum of squared distances of the training descriptors to their nearest word.
    pub inertia: f64,
    /// Descriptors trained on.
    pub samples: usize,
    /// Seed used.
    pub seed: u64,
    /// Algorithm used.
    pub algorithm: Algorithm,
}

/// `k` words of dimension `dim`, with what is needed to find nearest words fast.
#[derive(Clone, Debug, PartialEq)]
pub struct Codebook {
    dim: usize,
    k: usize,
    /// Row-major `k × dim`.
    words: Vec<f32>,
    /// Transposed `dim × k`, so distance loops run over words (vectorises).
    words_t: Vec<f32>,
    /// Squared norm of each word.
    norms: Vec<f32>,
    /// The words laid out for the encoders' blocked search.
    table: Table,
    report: Option<TrainReport>,
}

#[derive(Serialize, Deserialize)]
struct FileV1 {
    format: String,
    version: u32,
    k: usize,
    dim: usize,
    report: Option<TrainReport>,
    words: Vec<Vec<f32>>,
}

fn check_rows(data: &[f32], dim: usize) -> Result<usize> {
    if dim == 0 || !data.len().is_multiple_of(dim) {
        return Err(Error::Dimension {
            expected: dim,
            got: data.len() % dim.max(1),
        });
    }
    if let Some(pos) = data.iter().position(|v| !v.is_finite()) {
        return Err(Error::NonFinite { row: pos / dim });
    }
    Ok(data.len() / dim)
}

fn dist2(a: &[f32], b: &[f32]) -> f32 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

impl Codebook {
    /// A codebook from explicit words (row-major `k × dim`).
    pub fn from_words(words: Vec<f32>, dim: usize) -> Result<Codebook> {
        let k = check_rows(&words, dim)?;
        if k == 0 {
            return Err(Error::TooFewDescriptors { k: 1, n: 0 });
        }
        let mut words_t = vec![0.0; k * dim];
        for w in 0..k {
            for d in 0..dim {
                words_t[d * k + w] = words[w * dim + d];
            }
        }
        let norms = words
            .chunks_exact(dim)
            .map(|w| w.iter().map(|v| v * v).sum())
            .collect();
        let table = Table::new(&words, dim);
        Ok(Codebook {
            dim,
            k,
            words,
            words_t,
            norms,
            table,
            report: None,
        })
    }

    /// Number of words.
    pub fn k(&self) -> usize {
        self.k
    }

    /// Dimension of a word.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Word `i`.
    pub fn word(&self, i: usize) -> &[f32] {
        &self.words[i * self.dim..(i + 1) * self.dim]
    }

    /// All words, row-major `k × dim`.
    pub fn words(&self) -> &[f32] {
        &self.words
    }

    pub(crate) fn table(&self) -> &Table {
        &self.table
    }

    /// The same codebook searched by the full product only (to compare the two searches).
    #[cfg(test)]
    pub(crate) fn without_pruning(mut self) -> Codebook {
        self.table = Table::with_pruning(&self.words, self.dim, false);
        self
    }

    /// How the codebook was trained, if it was.
    pub fn report(&self) -> Option<&TrainReport> {
        self.report.as_ref()
    }

    /// Squared distances from `x` to every word, into `out` (length `k`). Panics if `x` is not
    /// `dim` long or `out` not `k` long (a programming error: [`Encoder`](crate::Encoder)
    /// checks its input first).
    #[inline(always)]
    pub fn distances(&self, x: &[f32], out: &mut [f32]) {
        assert_eq!(x.len(), self.dim, "descriptor width");
        assert_eq!(out.len(), self.k, "one distance per word");
        // Blocks of 32 words whose dot products stay in registers over all dimensions.
        const B: usize = 32;
        let k = self.k;
        let mut w0 = 0;
        while w0 + B <= k {
            let mut acc = [0.0f32; B];
            for (d, &xd) in x.iter().enumerate() {
                let col = &self.words_t[d * k + w0..d * k + w0 + B];
                for t in 0..B {
                    acc[t] += xd * col[t];
                }
            }
            out[w0..w0 + B].copy_from_slice(&acc);
            w0 += B;
        }
        for w in w0..k {
            out[w] = x
                .iter()
                .enumerate()
                .map(|(d, &xd)| xd * self.words_t[d * k + w])
                .sum();
        }
        let xn: f32 = x.iter().map(|v| v * v).sum();
        for (o, &cn) in out.iter_mut().zip(&self.norms) {
            *o = (xn - 2.0 * *o + cn).max(0.0);
        }
    }

    /// Nearest word to `x` and its squared distance (ties go to the lower index). Panics if
    /// `x` is not `dim` long.
    #[inline(always)]
    pub fn nearest(&self, x: &[f32], scratch: &mut Vec<f32>) -> (usize, f32) {
        scratch.resize(self.k, 0.0);
        self.distances(x, scratch);
        let mut best = (0, scratch[0]);
        for (i, &d) in scratch.iter().enumerate().skip(1) {
            if d < best.1 {
                best = (i, d);
            }
        }
        best
    }

    /// Train a codebook on `data` (row-major, `dim` values per descriptor).
    pub fn train(data: &[f32], dim: usize, params: &KMeansParams) -> Result<Codebook> {
        let n = check_rows(data, dim)?;
        if params.k == 0 || n < params.k {
            return Err(Error::TooFewDescriptors { k: params.k, n });
        }
        if params.max_iter == 0 {
            return Err(Error::BadParameter {
                name: "max_iter",
                why: "must be at least 1".into(),
            });
        }
        if !(params.tol >= 0.0 && params.tol.is_finite()) {
            return Err(Error::BadParameter {
                name: "tol",
                why: format!("must be a finite non-negative number, got {}", params.tol),
            });
        }
        let mut rng = ChaCha8Rng::seed_from_u64(params.seed);
        let tol_abs = params.tol * mean_variance(data, dim);
        let (words, iterations, converged) = match params.algorithm {
            Algorithm::Lloyd => {
                let init = kmeans_pp(data, dim, params.k, &mut rng);
                lloyd(data, dim, init, params.max_iter, tol_abs)?
            }
            Algorithm::MiniBatch { batch } => {
                if batch == 0 {
                    return Err(Error::BadParameter {
                        name: "batch",
                        why: "must be at least 1".into(),
                    });
                }
                mini_batch(data, dim, params, batch, tol_abs, &mut rng)?
            }
        };
        let mut cb = Codebook::from_words(words, dim)?;
        let inertia = cb.assign(data).1.iter().map(|&d| d as f64).sum();
        cb.report = Some(TrainReport {
            iterations,
            converged,
            inertia,
            samples: n,
            seed: params.seed,
            algorithm: params.algorithm,
        });
        tracing::info!(
            k = params.k,
            n,
            iterations,
            converged,
            inertia,
            "codebook trained"
        );
        Ok(cb)
    }

    /// Nearest word and squared distance for every row of `data` (a trailing partial row is
    /// ignored).
    pub fn assign(&self, data: &[f32]) -> (Vec<u32>, Vec<f32>) {
        // Blocks of rows, each on the widest vector unit the CPU has.
        let blocks: Vec<(Vec<u32>, Vec<f32>)> = data
            .par_chunks(self.dim * 256)
            .map(|block| pulp::Arch::new().dispatch(AssignJob { cb: self, block }))
            .collect();
        let mut labels = Vec::with_capacity(data.len() / self.dim);
        let mut dists = Vec::with_capacity(data.len() / self.dim);
        for (l, d) in blocks {
            labels.extend(l);
            dists.extend(d);
        }
        (labels, dists)
    }

    /// Write the codebook as versioned JSON, atomically (temporary file, then rename).
    pub fn save(&self, path: &Path) -> Result<()> {
        let file = FileV1 {
            format: FORMAT_NAME.into(),
            version: FORMAT_VERSION,
            k: self.k,
            dim: self.dim,
            report: self.report,
            words: self
                .words
                .chunks_exact(self.dim)
                .map(<[f32]>::to_vec)
                .collect(),
        };
        let io = |source| Error::Io {
            path: path.to_owned(),
            source,
        };
        let mut text = serde_json::to_vec(&file).map_err(|e| io(e.into()))?;
        text.push(b'\n');
        gpsort_atomic::write(path, &text).map_err(io)
    }

    /// Read a codebook written by [`Codebook::save`]; refuses other formats and versions.
    pub fn load(path: &Path) -> Result<Codebook> {
        let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
            path: path.to_owned(),
            source,
        })?;
        let bad = |why: String| Error::Format {
            path: path.to_owned(),
            why,
        };
        let value: serde_json::Value =
            serde_json::from_str(&text).map_err(|e| bad(format!("not JSON: {e}")))?;
        if value.get("format").and_then(|f| f.as_str()) != Some(FORMAT_NAME) {
            return Err(bad(format!("no \"format\": \"{FORMAT_NAME}\" field")));
        }
        let version = value
            .get("version")
            .and_then(|v| v.as_u64())
            .ok_or_else(|| bad("no version".into()))?;
        if version != FORMAT_VERSION as u64 {
            return Err(Error::UnknownVersion {
                path: path.to_owned(),
                found: version.min(u32::MAX as u64) as u32,
                supported: FORMAT_VERSION,
            });
        }
        let file: FileV1 = serde_json::from_value(value).map_err(|e| bad(e.to_string()))?;
        if file.words.len() != file.k || file.words.iter().any(|w| w.len() != file.dim) {
            return Err(bad(format!(
                "expected {} words of {} values",
                file.k, file.dim
            )));
        }
        let words: Vec<f32> = file.words.into_iter().flatten().collect();
        let mut cb = Codebook::from_words(words, file.dim).map_err(|e| bad(e.to_string()))?;
        cb.report = file.report;
        Ok(cb)
    }
}

/// Nearest words of a block of rows, for `pulp`'s runtime dispatch (inlined into a function
/// compiled for the CPU's widest vector unit).
struct AssignJob<'a> {
    cb: &'a Codebook,
    block: &'a [f32],
}

impl pulp::WithSimd for AssignJob<'_> {
    type Output = (Vec<u32>, Vec<f32>);
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _: S) -> Self::Output {
        let mut s = Vec::new();
        let n = self.block.len() / self.cb.dim;
        let (mut labels, mut dists) = (Vec::with_capacity(n), Vec::with_capacity(n));
        // A plain loop, not a closure: closures are not always inlined into the dispatched
        // function, and then run without its vector unit.
        for x in self.block.chunks_exact(self.cb.dim) {
            let (i, d) = self.cb.nearest(x, &mut s);
            labels.push(i as u32);
            dists.push(d);
        }
        (labels, dists)
    }
}

fn mean_variance(data: &[f32], dim: usize) -> f64 {
    let n = (data.len() / dim) as f64;
    let mut mean = vec![0.0f64; dim];
    for row in data.chunks_exact(dim) {
        for (m, &v) in mean.iter_mut().zip(row) {
            *m += v as f64;
        }
    }
    mean.iter_mut().for_each(|m| *m /= n);
    let mut var = 0.0;
    for row in data.chunks_exact(dim) {
        for (m, &v) in mean.iter().zip(row) {
            var += (v as f64 - m).powi(2);
        }
    }
    var / n / dim as f64
}

/// k-means++ seeding (Arthur & Vassilvitskii 2007): each next word is a descriptor drawn with
/// probability proportional to its squared distance to the nearest word so far.
fn kmeans_pp(data: &[f32], dim: usize, k: usize, rng: &mut ChaCha8Rng) -> Vec<f32> {
    let n = data.len() / dim;
    let row = |i: usize| &data[i * dim..(i + 1) * dim];
    let mut words = Vec::with_capacity(k * dim);
    let first = rng.random_range(0..n);
    words.extend_from_slice(row(first));
    let mut best: Vec<f32> = data
        .par_chunks_exact(dim)
        .map(|x| dist2(x, row(first)))
        .collect();
    for _ in 1..k {
        let total: f64 = best.iter().map(|&d| d as f64).sum();
        let pick = if total > 0.0 {
            let mut r = rng.random::<f64>() * total;
            let mut pick = n - 1;
            for (i, &d) in best.iter().enumerate() {
                r -= d as f64;
                if r < 0.0 {
                    pick = i;
                    break;
                }
            }
            pick
        } else {
            rng.random_range(0..n) // fewer distinct descriptors than words
        };
        let c = row(pick).to_vec();
        best.par_iter_mut()
            .zip(data.par_chunks_exact(dim))
            .for_each(|(b, x)| *b = b.min(dist2(x, &c)));
        words.extend_from_slice(&c);
    }
    words
}

/// Lloyd iterations from `init`. Returns the words, the iterations run and convergence.
fn lloyd(
    data: &[f32],
    dim: usize,
    mut words: Vec<f32>,
    max_iter: usize,
    tol_abs: f64,
) -> Result<(Vec<f32>, usize, bool)> {
    let k = words.len() / dim;
    let mut prev_labels: Vec<u32> = Vec::new();
    for it in 1..=max_iter {
        let cb = Codebook::from_words(words.clone(), dim)?;
        let (labels, dists) = cb.assign(data);
        let mut sum = vec![0.0f64; k * dim];
        let mut count = vec![0usize; k];
        for (x, &l) in data.chunks_exact(dim).zip(&labels) {
            let l = l as usize;
            count[l] += 1;
            for (s, &v) in sum[l * dim..(l + 1) * dim].iter_mut().zip(x) {
                *s += v as f64;
            }
        }
        let mut next = vec![0.0f32; k * dim];
        // Empty words move to the descriptors farthest from their word (as scikit-learn).
        let mut far: Vec<usize> = (0..dists.len()).collect();
        let empties = count.iter().filter(|&&c| c == 0).count();
        if empties > 0 {
            far.sort_by(|&a, &b| dists[b].total_cmp(&dists[a]).then(a.cmp(&b)));
        }
        let mut far = far.into_iter();
        for w in 0..k {
            let dst = &mut next[w * dim..(w + 1) * dim];
            if count[w] == 0 {
                let i = far.next().expect("n >= k");
                dst.copy_from_slice(&data[i * dim..(i + 1) * dim]);
            } else {
                for (d, s) in dst.iter_mut().zip(&sum[w * dim..(w + 1) * dim]) {
                    *d = (s / count[w] as f64) as f32;
                }
            }
        }
        let shift: f64 = next
            .iter()
            .zip(&words)
            .map(|(a, b)| ((a - b) as f64).powi(2))
            .sum();
        words = next;
        if labels == prev_labels || shift <= tol_abs {
            return Ok((words, it, true));
        }
        prev_labels = labels;
    }
    Ok((words, max_iter, false))
}

/// Mini-batch k-means. `max_iter` counts epochs; stops early when the smoothed batch inertia
/// has not improved for 10 steps or the words move less than the tolerance in one step.
fn mini_batch(
    data: &[f32],
    dim: usize,
    params: &KMeansParams,
    batch: usize,
    tol_abs: f64,
    rng: &mut ChaCha8Rng,
) -> Result<(Vec<f32>, usize, bool)> {
    let n = data.len() / dim;
    let k = params.k;
    // Seed on a random subset, as scikit-learn's init_size = 3 · batch.
    let init_n = n.min((3 * batch).max(3 * k));
    let mut sample: Vec<usize> = (0..n).collect();
    for i in 0..init_n {
        let j = rng.random_range(i..n);
        sample.swap(i, j);
    }
    let init: Vec<f32> = sample[..init_n]
        .iter()
        .flat_map(|&i| data[i * dim..(i + 1) * dim].iter().copied())
        .collect();
    let mut words = kmeans_pp(&init, dim, k, rng);
    let mut counts = vec![0u64; k];
    let steps = params.max_iter.saturating_mul(n.div_ceil(batch)).max(1);
    let alpha = (2.0 * batch as f64 / (n as f64 + 1.0)).min(1.0);
    let (mut ewa, mut best, mut stale) = (f64::NAN, f64::INFINITY, 0);
    let mut idx = vec![0usize; batch];
    for step in 1..=steps {
        for i in idx.iter_mut() {
            *i = rng.random_range(0..n);
        }
        let batch_data: Vec<f32> = idx
            .iter()
            .flat_map(|&i| data[i * dim..(i + 1) * dim].iter().copied())
            .collect();
        let cb = Codebook::from_words(words.clone(), dim)?;
        let (labels, dists) = cb.assign(&batch_data);
        let before = words.clone();
        for (x, &l) in batch_data.chunks_exact(dim).zip(&labels) {
            let l = l as usize;
            counts[l] += 1;
            let eta = 1.0 / counts[l] as f32;
            for (w, &v) in words[l * dim..(l + 1) * dim].iter_mut().zip(x) {
                *w += eta * (v - *w);
            }
        }
        let shift: f64 = words
            .iter()
            .zip(&before)
            .map(|(a, b)| ((a - b) as f64).powi(2))
            .sum();
        let inertia = dists.iter().map(|&d| d as f64).sum::<f64>() / batch as f64;
        ewa = if ewa.is_nan() {
            inertia
        } else {
            ewa * (1.0 - alpha) + inertia * alpha
        };
        if ewa < best {
            best = ewa;
            stale = 0;
        } else {
            stale += 1;
        }
        if (tol_abs > 0.0 && shift <= tol_abs) || stale >= 10 {
            return Ok((words, step, true));
        }
    }
    Ok((words, steps, false))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Three tight blobs in 4-D.
    fn blobs(n: usize, seed: u64) -> (Vec<f32>, Vec<[f32; 4]>) {
        let centres = vec![
            [0.0, 0.0, 0.0, 0.0],
            [10.0, 0.0, 5.0, 0.0],
            [0.0, 10.0, 0.0, 5.0],
        ];
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut data = Vec::new();
        for i in 0..n {
            let c = centres[i % 3];
            for v in c {
                data.push(v + rng.random::<f32>() - 0.5);
            }
        }
        (data, centres)
    }

    fn recovers(cb: &Codebook, centres: &[[f32; 4]]) {
        for c in centres {
            let mut s = Vec::new();
            let (_, d) = cb.nearest(c, &mut s);
            assert!(d < 0.05, "centre {c:?} is {d} from its word");
        }
    }

    #[test]
    fn lloyd_and_mini_batch_find_the_blobs_and_are_reproducible() {
        let (data, centres) = blobs(3000, 1);
        let p = KMeansParams {
            k: 3,
            seed: 42,
            ..Default::default()
        };
        let a = Codebook::train(&data, 4, &p).unwrap();
        recovers(&a, &centres);
        let r = a.report().unwrap();
        assert!(r.converged && r.iterations < 20);
        // Uniform noise of width 1 has variance 1/12 per dimension.
        let per_point = r.inertia / 3000.0;
        assert!((per_point - 4.0 / 12.0).abs() < 0.03, "{per_point}");
        assert_eq!(a, Codebook::train(&data, 4, &p).unwrap());

        let mb = KMeansParams {
            algorithm: Algorithm::MiniBatch { batch: 256 },
            ..p
        };
        let b = Codebook::train(&data, 4, &mb).unwrap();
        recovers(&b, &centres);
        assert!(b.report().unwrap().inertia < 1.05 * r.inertia);
    }

    #[test]
    fn inertia_matches_a_direct_sum_and_distances_are_exact() {
        let (data, _) = blobs(600, 3);
        let cb = Codebook::train(
            &data,
            4,
            &KMeansParams {
                k: 7,
                seed: 9,
                max_iter: 3,
                ..Default::default()
            },
        )
        .unwrap();
        let mut direct = 0.0f64;
        for x in data.chunks_exact(4) {
            let m = (0..cb.k())
                .map(|w| dist2(x, cb.word(w)))
                .fold(f32::INFINITY, f32::min);
            direct += m as f64;
        }
        let r = cb.report().unwrap();
        assert!((r.inertia - direct).abs() < 1e-3 * direct);
        assert!(r.iterations <= 3);
    }

    #[test]
    fn save_load_round_trip_and_refusals() {
        let dir = tempfile::tempdir().unwrap();
        let (data, _) = blobs(300, 5);
        let cb = Codebook::train(
            &data,
            4,
            &KMeansParams {
                k: 5,
                ..Default::default()
            },
        )
        .unwrap();
        let path = dir.path().join("cb.json");
        cb.save(&path).unwrap();
        assert_eq!(Codebook::load(&path).unwrap(), cb);
        // Only the final file is left behind.
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);

        let text = std::fs::read_to_string(&path).unwrap();
        let newer = text.replacen("\"version\":1", "\"version\":2", 1);
        std::fs::write(&path, newer).unwrap();
        assert!(matches!(
            Codebook::load(&path),
            Err(Error::UnknownVersion { found: 2, .. })
        ));
        std::fs::write(&path, "{\"format\":\"something\"}").unwrap();
        assert!(matches!(Codebook::load(&path), Err(Error::Format { .. })));
        std::fs::write(&path, "not json").unwrap();
        assert!(matches!(Codebook::load(&path), Err(Error::Format { .. })));
        assert!(matches!(
            Codebook::load(&dir.path().join("missing.json")),
            Err(Error::Io { .. })
        ));
    }

    #[test]
    fn bad_training_input_is_refused() {
        let p = KMeansParams {
            k: 4,
            ..Default::default()
        };
        assert!(matches!(
            Codebook::train(&[0.0; 12], 4, &p),
            Err(Error::TooFewDescriptors { k: 4, n: 3 })
        ));
        assert!(matches!(
            Codebook::train(&[0.0; 13], 4, &p),
            Err(Error::Dimension { .. })
        ));
        let mut d = vec![0.0; 40];
        d[21] = f32::NAN;
        assert!(matches!(
            Codebook::train(&d, 4, &p),
            Err(Error::NonFinite { row: 5 })
        ));
        // All descriptors equal: still k words, zero inertia, no panic.
        let cb = Codebook::train(&[1.0; 40], 4, &p).unwrap();
        assert_eq!(cb.k(), 4);
        assert_eq!(cb.report().unwrap().inertia, 0.0);
    }
}
