//! Metrics for any probabilistic classifier: accuracy, per-class precision and recall, the
//! confusion matrix in counts and percentages (rows = true class, columns = predicted),
//! log-loss, Brier score, expected calibration error and reliability-diagram data.

use crate::error::{Result, invalid};
use faer::MatRef;
use serde::{Deserialize, Serialize};

/// Number of equal-width confidence bins of the ECE and the reliability diagram.
pub const ECE_BINS: usize = 15;

/// One bin of the reliability diagram (confidence = largest class probability).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ReliabilityBin {
    /// Lower edge of the bin.
    pub lo: f64,
    /// Upper edge.
    pub hi: f64,
    /// Examples whose confidence falls in [lo, hi) ([lo, 1] for the last bin).
    pub count: usize,
    /// Mean confidence of those examples (0 when empty).
    pub confidence: f64,
    /// Fraction of them predicted correctly (0 when empty).
    pub accuracy: f64,
}

/// All metrics of one evaluation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    /// Number of examples.
    pub n: usize,
    /// Fraction predicted correctly (prediction = most probable class, lowest index on ties).
    pub accuracy: f64,
    /// Precision per class (0 when the class is never predicted).
    pub precision: Vec<f64>,
    /// Recall per class (0 when the class never occurs).
    pub recall: Vec<f64>,
    /// Confusion counts, `confusion[true][predicted]`.
    pub confusion: Vec<Vec<usize>>,
    /// Confusion counts as percentages of each row (true class), as in the paper's figures.
    pub confusion_row_percent: Vec<Vec<f64>>,
    /// Confusion counts as percentages of each column (predicted class).
    pub confusion_col_percent: Vec<Vec<f64>>,
    /// Mean −log p(true class), probabilities clipped at 1e-15.
    pub log_loss: f64,
    /// Mean Σ_c (p_c − [y = c])² (multi-class Brier score, in [0, 2]).
    pub brier: f64,
    /// Expected calibration error with [`ECE_BINS`] equal-width bins.
    pub ece: f64,
    /// Reliability-diagram data.
    pub reliability: Vec<ReliabilityBin>,
}

/// Index of the largest entry (first on ties).
pub fn argmax(p: &[f64]) -> usize {
    let mut best = 0;
    for (i, v) in p.iter().enumerate() {
        if *v > p[best] {
            best = i;
        }
    }
    best
}

fn percent(num: usize, den: usize) -> f64 {
    if den == 0 {
        0.0
    } else {
        100.0 * num as f64 / den as f64
    }
}

/// Compute every metric from true labels and predicted probabilities (n×C).
pub fn evaluate(y: &[usize], proba: MatRef<'_, f64>) -> Result<Metrics> {
    let (n, c) = (proba.nrows(), proba.ncols());
    if n != y.len() || n == 0 {
        return Err(invalid(format!(
            "{} labels for {} probability rows",
            y.len(),
            n
        )));
    }
    if let Some(&l) = y.iter().find(|&&l| l >= c) {
        return Err(invalid(format!("label {l} but only {c} classes")));
    }
    let mut confusion = vec![vec![0usize; c]; c];
    let (mut log_loss, mut brier) = (0.0, 0.0);
    let mut bins = vec![(0usize, 0.0f64, 0usize); ECE_BINS];
    for i in 0..n {
        let p: Vec<f64> = (0..c).map(|k| proba[(i, k)]).collect();
        if p.iter().any(|v| !v.is_finite() || *v < 0.0) {
            return Err(invalid(format!(
                "row {i}: probabilities must be finite and non-negative"
            )));
        }
        let pred = argmax(&p);
        confusion[y[i]][pred] += 1;
        log_loss -= p[y[i]].clamp(1e-15, 1.0).ln();
        brier += (0..c)
            .map(|k| (p[k] - f64::from(k == y[i])).powi(2))
            .sum::<f64>();
        let conf = p[pred];
        let b = ((conf * ECE_BINS as f64) as usize).min(ECE_BINS - 1);
        bins[b].0 += 1;
        bins[b].1 += conf;
        bins[b].2 += usize::from(pred == y[i]);
    }
    let correct: usize = (0..c).map(|k| confusion[k][k]).sum();
    let row_tot: Vec<usize> = confusion.iter().map(|r| r.iter().sum()).collect();
    let col_tot: Vec<usize> = (0..c)
        .map(|k| confusion.iter().map(|r| r[k]).sum())
        .collect();
    let precision = (0..c)
        .map(|k| percent(confusion[k][k], col_tot[k]) / 100.0)
        .collect();
    let recall = (0..c)
        .map(|k| percent(confusion[k][k], row_tot[k]) / 100.0)
        .collect();
    let confusion_row_percent = (0..c)
        .map(|t| {
            (0..c)
                .map(|p| percent(confusion[t][p], row_tot[t]))
                .collect()
        })
        .collect();
    let confusion_col_percent = (0..c)
        .map(|t| {
            (0..c)
                .map(|p| percent(confusion[t][p], col_tot[p]))
                .collect()
        })
        .collect();
    let mut ece = 0.0;
    let reliability = bins
        .iter()
        .enumerate()
        .map(|(b, &(count, sum_conf, hits))| {
            let (confidence, accuracy) = if count == 0 {
                (0.0, 0.0)
            } else {
                (sum_conf / count as f64, hits as f64 / count as f64)
            };
            ece += count as f64 / n as f64 * (accuracy - confidence).abs();
            ReliabilityBin {
                lo: b as f64 / ECE_BINS as f64,
                hi: (b + 1) as f64 / ECE_BINS as f64,
                count,
                confidence,
                accuracy,
            }
        })
        .collect();
    Ok(Metrics {
        n,
        accuracy: correct as f64 / n as f64,
        precision,
        recall,
        confusion,
        confusion_row_percent,
        confusion_col_percent,
        log_loss: log_loss / n as f64,
        brier: brier / n as f64,
        ece,
        reliability,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::Mat;

    #[test]
    fn hand_computed_example() {
        // Three classes, four examples; predictions 0, 1, 1, 2 for truths 0, 1, 2, 2.
        let p = [
            [0.7, 0.2, 0.1],
            [0.1, 0.8, 0.1],
            [0.2, 0.5, 0.3],
            [0.0, 0.1, 0.9],
        ];
        let proba = Mat::from_fn(4, 3, |i, j| p[i][j]);
        let m = evaluate(&[0, 1, 2, 2], proba.as_ref()).unwrap();
        assert_eq!(
            m.confusion,
            vec![vec![1, 0, 0], vec![0, 1, 0], vec![0, 1, 1]]
        );
        assert!((m.accuracy - 0.75).abs() < 1e-15);
        assert!((m.precision[1] - 0.5).abs() < 1e-15 && (m.recall[2] - 0.5).abs() < 1e-15);
        assert!((m.confusion_row_percent[2][1] - 50.0).abs() < 1e-12);
        assert!((m.confusion_col_percent[1][1] - 50.0).abs() < 1e-12);
        let ll = -(0.7f64.ln() + 0.8f64.ln() + 0.3f64.ln() + 0.9f64.ln()) / 4.0;
        assert!((m.log_loss - ll).abs() < 1e-14);
        let brier =
            (0.09 + 0.04 + 0.01 + 0.01 + 0.04 + 0.01 + 0.04 + 0.25 + 0.49 + 0.0 + 0.01 + 0.01)
                / 4.0;
        assert!((m.brier - brier).abs() < 1e-14);
        // Confidences 0.7 (bin 10), 0.8 (bin 12), 0.5 (bin 7), 0.9 (bin 13); one wrong at 0.5.
        let ece = (0.3 + 0.2 + 0.5 + 0.1) / 4.0;
        assert!((m.ece - ece).abs() < 1e-14, "{}", m.ece);
        assert_eq!(m.reliability.iter().map(|b| b.count).sum::<usize>(), 4);
        assert_eq!(m.reliability[7].count, 1);
        assert_eq!(m.reliability[7].accuracy, 0.0);
    }
}
