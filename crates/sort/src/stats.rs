//! Summaries with uncertainty: means with Student-t confidence intervals, paired differences,
//! Wilson intervals for proportions, and the percentile cluster bootstrap (of a mean over
//! clusters, or of a pooled ratio) for samples that come in clusters, such as the views or the
//! objects of one instance.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use statrs::distribution::{ContinuousCDF, Normal, StudentsT};

/// A mean with its two-sided confidence interval.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Interval {
    /// Point estimate.
    pub mean: f64,
    /// Lower bound.
    pub lo: f64,
    /// Upper bound.
    pub hi: f64,
    /// Number of samples behind it.
    pub n: usize,
}

impl Interval {
    /// Whether the interval excludes `value`.
    pub fn excludes(&self, value: f64) -> bool {
        value < self.lo || value > self.hi
    }
}

impl std::fmt::Display for Interval {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{:.3} [{:.3}, {:.3}]", self.mean, self.lo, self.hi)
    }
}

/// Mean of `xs` with a Student-t interval at `level` (e.g. 0.95). One sample gives a
/// zero-width interval; none gives NaN.
pub fn mean_ci(xs: &[f64], level: f64) -> Interval {
    let n = xs.len();
    if n == 0 {
        return Interval {
            mean: f64::NAN,
            lo: f64::NAN,
            hi: f64::NAN,
            n,
        };
    }
    let mean = xs.iter().sum::<f64>() / n as f64;
    if n == 1 {
        return Interval {
            mean,
            lo: mean,
            hi: mean,
            n,
        };
    }
    let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
    let t = StudentsT::new(0.0, 1.0, (n - 1) as f64)
        .expect("n > 1 gives a valid t distribution")
        .inverse_cdf(0.5 + level / 2.0);
    let half = t * (var / n as f64).sqrt();
    Interval {
        mean,
        lo: mean - half,
        hi: mean + half,
        n,
    }
}

/// Mean of the paired differences `a[i] − b[i]` with its interval: the right comparison of two
/// policies run on the same scenes.
pub fn paired_diff_ci(a: &[f64], b: &[f64], level: f64) -> Interval {
    assert_eq!(a.len(), b.len(), "paired samples");
    let d: Vec<f64> = a.iter().zip(b).map(|(x, y)| x - y).collect();
    mean_ci(&d, level)
}

/// Wilson score interval for `successes` out of `n`.
pub fn wilson(successes: usize, n: usize, level: f64) -> Interval {
    if n == 0 {
        return Interval {
            mean: f64::NAN,
            lo: f64::NAN,
            hi: f64::NAN,
            n,
        };
    }
    let z = Normal::new(0.0, 1.0)
        .expect("standard normal")
        .inverse_cdf(0.5 + level / 2.0);
    let (nf, p) = (n as f64, successes as f64 / n as f64);
    let denom = 1.0 + z * z / nf;
    let centre = (p + z * z / (2.0 * nf)) / denom;
    let half = z * (p * (1.0 - p) / nf + z * z / (4.0 * nf * nf)).sqrt() / denom;
    Interval {
        mean: p,
        lo: (centre - half).max(0.0),
        hi: (centre + half).min(1.0),
        n,
    }
}

/// Resamples of the cluster bootstrap unless told otherwise.
pub const DEFAULT_RESAMPLES: usize = 2000;

/// The percentile cluster bootstrap of a mean: `rates` holds one value per cluster (instance);
/// the interval is that of the mean over clusters at `level`, from `resamples` resamples of
/// the clusters drawn with `seed`. No cluster gives NaN; one gives a zero-width interval.
pub fn cluster_bootstrap(rates: &[f64], resamples: usize, level: f64, seed: u64) -> Interval {
    // A mean over clusters is the ratio with one unit of weight per cluster (the same draws
    // and the same sums, so the same interval).
    cluster_bootstrap_ratio(rates, &vec![1.0; rates.len()], resamples, level, seed)
}

/// The percentile cluster bootstrap of a pooled ratio `Σ num / Σ den`: cluster `i` (an
/// instance) contributes `num[i]` (e.g. its objects correctly binned) and `den[i]` (its
/// objects); resampling draws whole clusters with replacement, so the objects of one instance
/// are one sample, not independent draws. No cluster (or no weight) gives NaN; one cluster
/// gives a zero-width interval.
pub fn cluster_bootstrap_ratio(
    num: &[f64],
    den: &[f64],
    resamples: usize,
    level: f64,
    seed: u64,
) -> Interval {
    assert_eq!(
        num.len(),
        den.len(),
        "one numerator and denominator per cluster"
    );
    let n = num.len();
    let nan = Interval {
        mean: f64::NAN,
        lo: f64::NAN,
        hi: f64::NAN,
        n,
    };
    let total: f64 = den.iter().sum();
    if n == 0 || total <= 0.0 {
        return nan;
    }
    let mean = num.iter().sum::<f64>() / total;
    if n == 1 || resamples == 0 {
        return Interval {
            mean,
            lo: mean,
            hi: mean,
            n,
        };
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let means: Vec<f64> = (0..resamples)
        .map(|_| {
            let (a, b) = (0..n).fold((0.0, 0.0), |(a, b), _| {
                let i = rng.random_range(0..n);
                (a + num[i], b + den[i])
            });
            // A resample of clusters without weight has no ratio: count it as the estimate.
            if b > 0.0 { a / b } else { mean }
        })
        .collect();
    percentile_interval(means, mean, level, n)
}

/// The percentile interval at `level` of bootstrap `draws` around the estimate `mean` (from
/// `n` samples): the order statistics bracketing the α and 1 − α quantiles (nearest rank),
/// widened to hold the estimate. No draw gives the zero-width interval at the estimate.
pub fn percentile_interval(mut draws: Vec<f64>, mean: f64, level: f64, n: usize) -> Interval {
    let resamples = draws.len();
    if resamples == 0 {
        return Interval {
            mean,
            lo: mean,
            hi: mean,
            n,
        };
    }
    draws.sort_by(f64::total_cmp);
    let alpha = (1.0 - level) / 2.0;
    let at = |q: f64| draws[((q * resamples as f64).ceil() as usize).clamp(1, resamples) - 1];
    Interval {
        mean,
        lo: at(alpha).min(mean),
        hi: at(1.0 - alpha).max(mean),
        n,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn t_interval_matches_the_textbook() {
        // n = 5, mean 3, sd = sqrt(2.5); t(0.975, 4) = 2.776445.
        let ci = mean_ci(&[1.0, 2.0, 3.0, 4.0, 5.0], 0.95);
        assert!((ci.mean - 3.0).abs() < 1e-12);
        let half = 2.776_445 * (2.5f64 / 5.0).sqrt();
        assert!((ci.hi - 3.0 - half).abs() < 1e-5);
        assert!(ci.excludes(0.5) && !ci.excludes(3.5));
        assert_eq!(mean_ci(&[2.0], 0.95).lo, 2.0);
        assert!(mean_ci(&[], 0.95).mean.is_nan());
    }

    #[test]
    fn wilson_matches_a_known_value() {
        // 12 of 14 (the paper's GP-IPM result): Wilson 95% = [0.601, 0.960].
        let ci = wilson(12, 14, 0.95);
        assert!((ci.lo - 0.6006).abs() < 1e-3, "{ci}");
        assert!((ci.hi - 0.9599).abs() < 1e-3, "{ci}");
        assert!(wilson(0, 10, 0.95).lo.abs() < 1e-12);
    }

    #[test]
    fn paired_differences_cancel_the_shared_scene_effect() {
        let a = [0.9, 0.5, 0.7, 0.95, 0.6];
        let b: Vec<f64> = a.iter().map(|x| x - 0.1).collect();
        let d = paired_diff_ci(&a, &b, 0.95);
        assert!((d.mean - 0.1).abs() < 1e-12 && (d.hi - d.lo) < 1e-9);
        assert!(mean_ci(&b, 0.95).hi - mean_ci(&b, 0.95).lo > 0.2);
    }
}
