//! "Like none of the trained classes": how far a view's code lies from the training views'
//! codes, and the threshold above which the object is called unknown.
//!
//! The score of a code (Bag-of-Words plus scaled shape, the classifier's own input, the shape
//! part weighted by [`NoveltyModel::shape`]) is its mean Euclidean distance to its
//! [`NoveltyModel::k`] nearest training codes, or that distance over the one to the nearest
//! simulated distractor codes ([`Method::Ratio`], a nearest-neighbour "other" class);
//! calibration keeps the shape weight (among [`SHAPE_WEIGHT_CANDIDATES`]), the method and the
//! number of neighbours (among [`NEIGHBOUR_CANDIDATES`]) that separate held-out distractors
//! best. It does not depend on the classifier, so the GP and the SVM share it. Why this and
//! not the GP's predictive variance is measured in `docs/classify.md`.
//!
//! The threshold comes from training data only ([`calibrate`]): instance-grouped folds score
//! each held-out in-class view against the other folds' codes, and simulated distractor
//! objects (no class) against the codes of the folds their kind is not dealt to (the caller
//! deals the folds: `study` deals distractors by kind, so that a held-out can is never scored
//! with other cans at hand, as a real object of no simulated kind never is); the
//! threshold is the one that best separates the two (largest detection minus false-unknown
//! rate) among those calling at most [`MAX_FALSE_UNKNOWN`] of the in-class views unknown.
//!
//! Codes are compared by brute force: with 250–300 dimensions a k-d tree visits nearly every
//! leaf anyway, and one query against ~1500 training codes is ≈ 0.4 M multiply-adds.

use std::borrow::Cow;

use serde::{Deserialize, Serialize};

/// The numbers of neighbours whose distances may be averaged; calibration keeps the one whose
/// held-out scores separate best (one neighbour alone is noisy: a single odd training view
/// would make everything near it familiar; many blur a class into its neighbours).
pub const NEIGHBOUR_CANDIDATES: &[usize] = &[1, 3, 5, 10, 20, 40, 80];

/// Largest share of held-out in-class views the calibrated threshold may call unknown.
pub const MAX_FALSE_UNKNOWN: f64 = 0.05;

/// The weights the shape part of a code may get against its Bag-of-Words in the distance
/// (1: the classifier's own scaling). A code of an object lying on its side is near codes of
/// other classes in its surface words but not in its size, so how much size counts is chosen
/// on held-out scores like the number of neighbours (`docs/classify.md`, "Resting poses").
pub const SHAPE_WEIGHT_CANDIDATES: &[f32] = &[1.0, 0.75, 1.25, 1.5, 2.0];

/// Where a code's shape part starts, and its weight in the distance.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ShapeWeight {
    /// Index of the first shape value (the Bag-of-Words' length).
    pub from: usize,
    /// Factor on every shape value.
    pub weight: f32,
}

impl ShapeWeight {
    /// `code` with its shape part weighted.
    fn apply(&self, code: &[f32]) -> Vec<f32> {
        code.iter()
            .enumerate()
            .map(|(i, &v)| if i >= self.from { v * self.weight } else { v })
            .collect()
    }
}

/// `code` as a model with shape weight `w` compares it: weighted, or as it is.
fn weighted<'a>(w: &Option<ShapeWeight>, code: &'a [f32]) -> Cow<'a, [f32]> {
    match w {
        Some(w) => Cow::Owned(w.apply(code)),
        None => Cow::Borrowed(code),
    }
}

/// What [`calibrate`] searches over.
#[derive(Clone, Copy, Debug)]
pub struct Search<'a> {
    /// Numbers of neighbours.
    pub ks: &'a [usize],
    /// Where the codes' shape part starts (`None`: codes without one) and the weights to try
    /// for it.
    pub shape: Option<(usize, &'a [f32])>,
    /// Largest share of held-out in-class views the threshold may call unknown.
    pub max_false_unknown: f64,
    /// Which training codes are held out as in-class views when the threshold and its
    /// search are chosen (`None`: every one); the others are neighbours only.
    pub queries: Option<&'a [bool]>,
}

impl Search<'_> {
    /// The study's search: [`NEIGHBOUR_CANDIDATES`], [`SHAPE_WEIGHT_CANDIDATES`] when the
    /// codes end in a shape part starting at `shape_from`, and [`MAX_FALSE_UNKNOWN`].
    pub fn study(shape_from: Option<usize>) -> Search<'static> {
        Search {
            ks: NEIGHBOUR_CANDIDATES,
            shape: shape_from.map(|f| (f, SHAPE_WEIGHT_CANDIDATES)),
            max_false_unknown: MAX_FALSE_UNKNOWN,
            queries: None,
        }
    }
}

/// How a code's neighbours make its score.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// The mean distance to the nearest training codes.
    #[default]
    Distance,
    /// That distance divided by the mean distance to the nearest distractor codes: a
    /// nearest-neighbour "other" class. A real sensor moves every code away from the
    /// simulated ones; the ratio cancels what moves both distances alike.
    Ratio,
}

/// The training codes and the calibrated threshold.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NoveltyModel {
    /// How the score is made.
    #[serde(default)]
    pub method: Method,
    /// Code length.
    pub dim: usize,
    /// The weight of the codes' shape part (`None`: as the classifier scales it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shape: Option<ShapeWeight>,
    /// Training codes, row-major, `dim` values each, shape part weighted.
    pub codes: Vec<f32>,
    /// Distractor codes, row-major, shape part weighted ([`Method::Ratio`] only).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub other: Vec<f32>,
    /// Neighbours averaged.
    pub k: usize,
    /// Scores above this are unknown.
    pub threshold: f64,
    /// What the threshold did on the held-out folds it was chosen on.
    pub calibration: NoveltyCalibration,
}

/// The held-out evidence for a threshold.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct NoveltyCalibration {
    /// Held-out in-class views scored.
    pub in_class: usize,
    /// Of them, called unknown at the threshold.
    pub in_class_unknown: usize,
    /// Held-out distractor views scored.
    pub distractors: usize,
    /// Of them, called unknown.
    pub distractors_unknown: usize,
    /// Area under the ROC curve of the score, distractors against in-class views.
    pub auroc: f64,
    /// The same for each method tried, in [`Method`] order (distance, ratio), at the kept
    /// number of neighbours.
    #[serde(default)]
    pub auroc_by_method: Vec<(Method, f64)>,
    /// The kept method's AUROC for each number of neighbours tried.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub auroc_by_k: Vec<(usize, f64)>,
    /// The best AUROC (over methods and neighbours) for each shape weight tried.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub auroc_by_shape_weight: Vec<(f32, f64)>,
    /// Where the threshold was moved to since, on a user's own labelled views (`gpsort
    /// tune-unknown`); the figures above are those of the calibration before it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tuned: Option<Tuning>,
}

/// A threshold moved on a user's own labelled in-class views (`gpsort tune-unknown`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Tuning {
    /// The labelled directory, as given.
    pub dir: String,
    /// The factor the calibrated threshold has been multiplied by (over every tuning since
    /// the calibration; the last one's directory and budget are the ones recorded).
    pub factor: f64,
    /// The largest share of in-class views (mean over instances) left unknown that was asked.
    pub max_unknown: f64,
    /// In-class instances and views it was tuned on.
    pub instances: usize,
    /// Views.
    pub views: usize,
}

/// Why a novelty model cannot be built or used.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum NoveltyError {
    /// No training codes, or codes of unequal or zero length.
    #[error("novelty needs training codes of one non-zero length: {0}")]
    BadCodes(String),
    /// A code of another length than the model's.
    #[error("code has {got} values; the novelty model's have {want}")]
    Length {
        /// The model's code length.
        want: usize,
        /// The code's.
        got: usize,
    },
    /// The held-out scores cannot fix a threshold.
    #[error("cannot calibrate the novelty threshold: {0}")]
    Calibration(String),
    /// A factor on the threshold that is not a positive number.
    #[error("the threshold's factor must be a positive number, not {0}")]
    BadFactor(f64),
}

/// `factor`, if it is a positive number: a factor on a novelty threshold.
pub fn check_factor(factor: f64) -> Result<f64, NoveltyError> {
    if factor.is_finite() && factor > 0.0 {
        Ok(factor)
    } else {
        Err(NoveltyError::BadFactor(factor))
    }
}

/// Mean distance from `code` to its `k` nearest rows of `codes` (`dim` values each), skipping
/// rows for which `skip` says so.
fn knn_score(
    codes: &[f32],
    dim: usize,
    k: usize,
    code: &[f32],
    skip: impl Fn(usize) -> bool,
) -> f64 {
    prefix_mean(&knn_distances(codes, dim, k, code, skip), k)
}

/// Mean of the first `k` of the sorted distances `d` (all of them when there are fewer);
/// infinite when there is none.
fn prefix_mean(d: &[f64], k: usize) -> f64 {
    let d = &d[..k.min(d.len())];
    if d.is_empty() {
        return f64::INFINITY;
    }
    d.iter().sum::<f64>() / d.len() as f64
}

/// The distances from `code` to its `k` nearest rows of `codes`, ascending, skipping rows for
/// which `skip` says so.
fn knn_distances(
    codes: &[f32],
    dim: usize,
    k: usize,
    code: &[f32],
    skip: impl Fn(usize) -> bool,
) -> Vec<f64> {
    // The k smallest squared distances, kept sorted (k is small).
    let mut best: Vec<f64> = Vec::with_capacity(k.min(codes.len() / dim.max(1)) + 1);
    for (i, row) in codes.chunks_exact(dim).enumerate() {
        if skip(i) {
            continue;
        }
        let d2: f64 = row
            .iter()
            .zip(code)
            .map(|(a, b)| {
                let d = f64::from(*a) - f64::from(*b);
                d * d
            })
            .sum();
        if best.len() < k || d2 < best[best.len() - 1] {
            let at = best.partition_point(|&b| b <= d2);
            best.insert(at, d2);
            best.truncate(k);
        }
    }
    best.into_iter().map(f64::sqrt).collect()
}

/// Distance to the training codes over distance to the distractors (a code on a distractor
/// is infinitely novel; one on both is not).
fn ratio(near: f64, other: f64) -> f64 {
    if other > 0.0 {
        near / other
    } else if near > 0.0 {
        f64::INFINITY
    } else {
        1.0
    }
}

fn check_codes(codes: &[Vec<f32>]) -> Result<usize, NoveltyError> {
    let dim = codes
        .first()
        .map(Vec::len)
        .ok_or_else(|| NoveltyError::BadCodes("none given".into()))?;
    if dim == 0 || codes.iter().any(|c| c.len() != dim) {
        return Err(NoveltyError::BadCodes("lengths differ or are zero".into()));
    }
    Ok(dim)
}

impl NoveltyModel {
    /// The raw score of `code`: mean distance to its `k` nearest training codes.
    pub fn score(&self, code: &[f32]) -> Result<f64, NoveltyError> {
        self.score_without(code, |_| false, |_| false)
    }

    /// The novelty of `code` ([`NoveltyModel::novelty`]) as if the training codes `skip`
    /// names and the distractor codes `skip_other` names (by row, in the order they were
    /// calibrated) had never been stored: with a fold's rows skipped, how the model judges an
    /// object of an instance it never saw, as the calibration's held-out folds do.
    pub fn novelty_without(
        &self,
        code: &[f32],
        skip: impl Fn(usize) -> bool,
        skip_other: impl Fn(usize) -> bool,
    ) -> Result<f64, NoveltyError> {
        Ok(self.score_without(code, skip, skip_other)? / self.threshold)
    }

    fn score_without(
        &self,
        code: &[f32],
        skip: impl Fn(usize) -> bool,
        skip_other: impl Fn(usize) -> bool,
    ) -> Result<f64, NoveltyError> {
        if code.len() != self.dim {
            return Err(NoveltyError::Length {
                want: self.dim,
                got: code.len(),
            });
        }
        let code = self.as_stored(code);
        let code = &code[..];
        let near = knn_score(&self.codes, self.dim, self.k, code, skip);
        Ok(match self.method {
            Method::Distance => near,
            Method::Ratio => ratio(
                near,
                knn_score(&self.other, self.dim, self.k, code, skip_other),
            ),
        })
    }

    /// Add training codes (a category taught later): stored as the calibrated ones are, with
    /// the shape part weighted.
    pub fn add_codes(&mut self, codes: &[Vec<f32>]) -> Result<(), NoveltyError> {
        if let Some(c) = codes.iter().find(|c| c.len() != self.dim) {
            return Err(NoveltyError::Length {
                want: self.dim,
                got: c.len(),
            });
        }
        for c in codes {
            self.codes.extend_from_slice(&self.as_stored(c));
        }
        Ok(())
    }

    /// `code` as the model stores and compares codes: its shape part weighted.
    pub fn as_stored<'a>(&self, code: &'a [f32]) -> Cow<'a, [f32]> {
        weighted(&self.shape, code)
    }

    /// The score as a multiple of the threshold: above 1 is unknown ([`gpsort_sort::Belief::novelty`]).
    pub fn novelty(&self, code: &[f32]) -> Result<f64, NoveltyError> {
        Ok(self.score(code)? / self.threshold)
    }

    /// Move the threshold to `factor` times what it is: above 1 fewer objects are unknown,
    /// below 1 more. Novelty figures are then multiples of the moved threshold;
    /// [`NoveltyModel::calibration`] still describes the calibrated one. A factor that is not
    /// positive ([`check_factor`]) or takes the threshold out of range leaves it as it is.
    pub fn scale_threshold(&mut self, factor: f64) -> Result<(), NoveltyError> {
        let threshold = check_factor(factor)? * self.threshold;
        if !threshold.is_normal() {
            return Err(NoveltyError::BadFactor(factor));
        }
        self.threshold = threshold;
        Ok(())
    }

    /// Training codes held.
    pub fn len(&self) -> usize {
        self.codes.len() / self.dim.max(1)
    }

    /// Whether it holds no training code.
    pub fn is_empty(&self) -> bool {
        self.codes.is_empty()
    }
}

/// Held-out scores: every in-class code against the codes of the folds it is not in, and every
/// distractor code against the codes of the folds its own fold number is not.
#[derive(Clone, Debug, Default)]
pub struct HeldOut {
    /// Scores of held-out in-class views.
    pub in_class: Vec<f64>,
    /// Scores of held-out distractor views.
    pub distractors: Vec<f64>,
}

/// Score the training codes (`fold[i]` is code `i`'s instance fold) and the distractor codes
/// (`distractor_fold[j]` likewise) out of fold: against the training and distractor codes of
/// the other folds only.
pub fn held_out_scores(
    method: Method,
    codes: &[Vec<f32>],
    fold: &[usize],
    distractors: &[Vec<f32>],
    distractor_fold: &[usize],
    k: usize,
) -> Result<HeldOut, NoveltyError> {
    Ok(HeldOutNeighbours::find(codes, fold, distractors, distractor_fold, k)?.scores(method, k))
}

/// Each held-out code's nearest out-of-fold codes, found once for every number of neighbours
/// up to the largest tried: the sorted distances to the training codes and to the distractor
/// codes of the other folds, for the in-class codes and for the distractors.
struct HeldOutNeighbours {
    /// Per in-class code: (to training codes, to distractor codes).
    in_class: Vec<(Vec<f64>, Vec<f64>)>,
    /// Per distractor code: the same.
    distractors: Vec<(Vec<f64>, Vec<f64>)>,
}

impl HeldOutNeighbours {
    fn find(
        codes: &[Vec<f32>],
        fold: &[usize],
        distractors: &[Vec<f32>],
        distractor_fold: &[usize],
        kmax: usize,
    ) -> Result<Self, NoveltyError> {
        let dim = check_codes(codes)?;
        if fold.len() != codes.len() || distractor_fold.len() != distractors.len() {
            return Err(NoveltyError::BadCodes("one fold per code".into()));
        }
        if distractors.iter().any(|c| c.len() != dim) {
            return Err(NoveltyError::BadCodes(
                "distractor codes of another length".into(),
            ));
        }
        let flat: Vec<f32> = codes.iter().flatten().copied().collect();
        let dflat: Vec<f32> = distractors.iter().flatten().copied().collect();
        let near = |code: &[f32], f: usize| {
            (
                knn_distances(&flat, dim, kmax, code, |i| fold[i] == f),
                knn_distances(&dflat, dim, kmax, code, |j| distractor_fold[j] == f),
            )
        };
        Ok(HeldOutNeighbours {
            in_class: codes.iter().zip(fold).map(|(c, &f)| near(c, f)).collect(),
            distractors: distractors
                .iter()
                .zip(distractor_fold)
                .map(|(c, &f)| near(c, f))
                .collect(),
        })
    }

    /// The held-out scores of `method` with `k` neighbours (at most the largest found).
    fn scores(&self, method: Method, k: usize) -> HeldOut {
        let score = |(near, other): &(Vec<f64>, Vec<f64>)| {
            let near = prefix_mean(near, k);
            match method {
                Method::Distance => near,
                Method::Ratio => ratio(near, prefix_mean(other, k)),
            }
        };
        HeldOut {
            in_class: self.in_class.iter().map(score).collect(),
            distractors: self.distractors.iter().map(score).collect(),
        }
    }
}

/// Area under the ROC curve: the probability that a random distractor scores above a random
/// in-class view (ties count half).
pub fn auroc(in_class: &[f64], distractors: &[f64]) -> f64 {
    if in_class.is_empty() || distractors.is_empty() {
        return f64::NAN;
    }
    let mut wins = 0.0;
    for &d in distractors {
        for &c in in_class {
            wins += if d > c {
                1.0
            } else if d == c {
                0.5
            } else {
                0.0
            };
        }
    }
    wins / (in_class.len() * distractors.len()) as f64
}

/// The threshold with the largest (distractors above) − (in-class above) share among those
/// that put at most `max_false_unknown` of the in-class scores above it; candidates are the
/// midpoints between consecutive distinct scores, and above the largest in-class score.
pub fn choose_threshold(
    held: &HeldOut,
    max_false_unknown: f64,
) -> Result<(f64, NoveltyCalibration), NoveltyError> {
    let finite = |v: &[f64]| v.iter().all(|s| s.is_finite());
    if held.in_class.is_empty() || held.distractors.is_empty() {
        return Err(NoveltyError::Calibration(
            "needs held-out in-class and distractor scores".into(),
        ));
    }
    if !finite(&held.in_class) || !finite(&held.distractors) {
        return Err(NoveltyError::Calibration(
            "a held-out score is not finite".into(),
        ));
    }
    let mut all: Vec<f64> = held
        .in_class
        .iter()
        .chain(&held.distractors)
        .copied()
        .collect();
    all.sort_by(f64::total_cmp);
    all.dedup();
    let mut candidates: Vec<f64> = all.windows(2).map(|w| 0.5 * (w[0] + w[1])).collect();
    candidates.push(all[all.len() - 1] * 1.000_001 + 1e-12);
    let above = |v: &[f64], t: f64| v.iter().filter(|&&s| s > t).count();
    let (n_in, n_out) = (held.in_class.len() as f64, held.distractors.len() as f64);
    let mut best: Option<(f64, f64)> = None;
    for t in candidates {
        let fu = above(&held.in_class, t) as f64 / n_in;
        if fu > max_false_unknown {
            continue;
        }
        let j = above(&held.distractors, t) as f64 / n_out - fu;
        // Ties go to the lower threshold: more distractors caught for the same margin.
        if best.is_none_or(|(_, bj)| j > bj) {
            best = Some((t, j));
        }
    }
    let (t, _) = best.ok_or_else(|| NoveltyError::Calibration("no threshold qualifies".into()))?;
    Ok((
        t,
        NoveltyCalibration {
            in_class: held.in_class.len(),
            in_class_unknown: above(&held.in_class, t),
            distractors: held.distractors.len(),
            distractors_unknown: above(&held.distractors, t),
            auroc: auroc(&held.in_class, &held.distractors),
            auroc_by_method: Vec::new(),
            auroc_by_k: Vec::new(),
            auroc_by_shape_weight: Vec::new(),
            tuned: None,
        },
    ))
}

/// The novelty model of `codes` (all training views), with its threshold calibrated out of
/// fold as the module documentation says. Each shape weight, [`Method`] and number of
/// neighbours of `search` is calibrated; the one whose held-out scores separate distractors
/// from in-class views best (largest AUROC) is kept, ties going to the earlier weight, to the
/// distance and to fewer neighbours.
pub fn calibrate(
    codes: &[Vec<f32>],
    fold: &[usize],
    distractors: &[Vec<f32>],
    distractor_fold: &[usize],
    search: &Search,
) -> Result<NoveltyModel, NoveltyError> {
    let dim = check_codes(codes)?;
    if search.queries.is_some_and(|q| q.len() != codes.len()) {
        return Err(NoveltyError::Calibration(format!(
            "{} query flags for {} codes",
            search.queries.map_or(0, <[bool]>::len),
            codes.len()
        )));
    }
    let ks = neighbour_counts(fold, search.ks)?;
    let weights: Vec<Option<ShapeWeight>> = match search.shape {
        Some((from, ws)) if from < dim && !ws.is_empty() => ws
            .iter()
            .map(|&weight| Some(ShapeWeight { from, weight }))
            .collect(),
        _ => vec![None],
    };
    let weigh = |rows: &[Vec<f32>], w: &Option<ShapeWeight>| -> Vec<Vec<f32>> {
        rows.iter().map(|c| weighted(w, c).into_owned()).collect()
    };
    let mut best: Option<Kept> = None;
    let mut by_weight = Vec::new();
    let mut last_error = None;
    for w in &weights {
        let (wc, wd) = (weigh(codes, w), weigh(distractors, w));
        let tried = match calibrate_weighted(&wc, fold, &wd, distractor_fold, &ks, search) {
            Ok(t) => t,
            Err(e) => {
                last_error = Some(e);
                continue;
            }
        };
        if let Some(w) = w {
            by_weight.push((w.weight, tried.calibration.auroc));
        }
        if best
            .as_ref()
            .is_none_or(|b| tried.calibration.auroc > b.tried.calibration.auroc)
        {
            best = Some(Kept {
                shape: *w,
                tried,
                codes: wc,
                distractors: wd,
            });
        }
    }
    let Kept {
        shape,
        tried,
        codes: wc,
        distractors: wd,
    } = best.ok_or_else(|| last_error.expect("at least one weight was tried"))?;
    let mut calibration = tried.calibration;
    calibration.auroc_by_shape_weight = by_weight;
    Ok(NoveltyModel {
        method: tried.method,
        dim,
        shape,
        codes: wc.iter().flatten().copied().collect(),
        other: match tried.method {
            Method::Ratio => wd.iter().flatten().copied().collect(),
            Method::Distance => Vec::new(),
        },
        k: tried.k,
        threshold: tried.threshold,
        calibration,
    })
}

/// The numbers of neighbours worth trying: ascending, once each, none above what every fold
/// leaves to compare with (held out, a code would be scored with fewer neighbours than it is
/// at run time).
fn neighbour_counts(fold: &[usize], ks: &[usize]) -> Result<Vec<usize>, NoveltyError> {
    let fewest = (0..=fold.iter().copied().max().unwrap_or(0))
        .map(|f| fold.iter().filter(|&&g| g != f).count())
        .min()
        .unwrap_or(0);
    let mut ks: Vec<usize> = ks.iter().copied().filter(|&k| k > 0).collect();
    ks.sort_unstable();
    ks.dedup();
    if let Some(&smallest) = ks.first() {
        ks.retain(|&k| k <= fewest.max(smallest));
    }
    if ks.is_empty() {
        return Err(NoveltyError::Calibration(
            "needs at least one number of neighbours above 0".into(),
        ));
    }
    Ok(ks)
}

/// The shape weight kept so far, its calibration, and the codes it weighted (the model's).
struct Kept {
    shape: Option<ShapeWeight>,
    tried: Tried,
    codes: Vec<Vec<f32>>,
    distractors: Vec<Vec<f32>>,
}

/// The best method and number of neighbours for codes already weighted.
#[derive(Clone)]
struct Tried {
    method: Method,
    k: usize,
    threshold: f64,
    calibration: NoveltyCalibration,
}

fn calibrate_weighted(
    codes: &[Vec<f32>],
    fold: &[usize],
    distractors: &[Vec<f32>],
    distractor_fold: &[usize],
    ks: &[usize],
    search: &Search,
) -> Result<Tried, NoveltyError> {
    let kmax = *ks.last().expect("neighbour_counts gives at least one");
    let near = HeldOutNeighbours::find(codes, fold, distractors, distractor_fold, kmax)?;
    // Every pair that calibrates, in order; a pair that cannot (a ratio made infinite by a
    // duplicated distractor) is passed over.
    let mut tried = Vec::new();
    let mut last_error = None;
    for method in [Method::Distance, Method::Ratio] {
        for &k in ks {
            let mut held = near.scores(method, k);
            if let Some(q) = search.queries {
                held.in_class = held
                    .in_class
                    .into_iter()
                    .zip(q)
                    .filter_map(|(s, &q)| q.then_some(s))
                    .collect();
            }
            match choose_threshold(&held, search.max_false_unknown) {
                Ok((threshold, calibration)) => tried.push(Tried {
                    method,
                    k,
                    threshold,
                    calibration,
                }),
                Err(e) => last_error = Some(e),
            }
        }
    }
    if tried.is_empty() {
        return Err(last_error.expect("at least one pair was tried"));
    }
    let best = tried.iter().enumerate().fold(0, |b, (i, t)| {
        if t.calibration.auroc > tried[b].calibration.auroc {
            i
        } else {
            b
        }
    });
    let mut kept = tried[best].clone();
    kept.calibration.auroc_by_method = [Method::Distance, Method::Ratio]
        .into_iter()
        .filter_map(|m| {
            let t = tried.iter().find(|t| t.method == m && t.k == kept.k)?;
            Some((m, t.calibration.auroc))
        })
        .collect();
    kept.calibration.auroc_by_k = tried
        .iter()
        .filter(|t| t.method == kept.method)
        .map(|t| (t.k, t.calibration.auroc))
        .collect();
    if !(kept.threshold.is_finite() && kept.threshold > 0.0) {
        return Err(NoveltyError::Calibration(format!(
            "threshold {} is not positive and finite (duplicate codes?)",
            kept.threshold
        )));
    }
    Ok(kept)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A search over `ks` neighbours, no shape part, at most 5 % false unknowns.
    fn plain(ks: &[usize]) -> Search<'_> {
        Search {
            ks,
            shape: None,
            max_false_unknown: 0.05,
            queries: None,
        }
    }

    #[test]
    fn knn_score_is_the_mean_distance_to_the_nearest_codes() {
        let codes = [0.0f32, 0.0, 3.0, 0.0, 0.0, 4.0, 10.0, 10.0];
        // From the origin: 0, 3, 4, √200 → mean of the two nearest is 1.5.
        assert_eq!(knn_score(&codes, 2, 2, &[0.0, 0.0], |_| false), 1.5);
        // Skipping the first row: 3 and 4.
        assert_eq!(knn_score(&codes, 2, 2, &[0.0, 0.0], |i| i == 0), 3.5);
        // Asking for more neighbours than rows averages all.
        let all = knn_score(&codes, 2, 9, &[0.0, 0.0], |_| false);
        assert!((all - (7.0 + 200f64.sqrt()) / 4.0).abs() < 1e-12);
        assert!(knn_score(&codes, 2, 2, &[0.0, 0.0], |_| true).is_infinite());
    }

    #[test]
    fn auroc_counts_pairs() {
        assert_eq!(auroc(&[0.0, 1.0], &[2.0, 3.0]), 1.0);
        assert_eq!(auroc(&[2.0, 3.0], &[0.0, 1.0]), 0.0);
        assert_eq!(auroc(&[1.0], &[1.0]), 0.5);
        assert_eq!(auroc(&[0.0, 2.0], &[1.0]), 0.5);
    }

    #[test]
    fn threshold_separates_when_it_can_and_respects_the_false_unknown_cap() {
        // Separable: any threshold in (1, 5) is perfect; the lowest midpoint, 3, is chosen.
        let held = HeldOut {
            in_class: vec![0.5, 1.0, 0.8],
            distractors: vec![5.0, 6.0],
        };
        let (t, cal) = choose_threshold(&held, 0.05).unwrap();
        assert_eq!(t, 3.0);
        assert_eq!((cal.in_class_unknown, cal.distractors_unknown), (0, 2));
        assert_eq!(cal.auroc, 1.0);
        // Overlap: 20 in-class scores 1..=20, distractors 15..=24. With at most 5% false
        // unknowns (one view) the threshold sits between 19 and 20.
        let held = HeldOut {
            in_class: (1..=20).map(f64::from).collect(),
            distractors: (15..=24).map(f64::from).collect(),
        };
        let (t, cal) = choose_threshold(&held, 0.05).unwrap();
        assert_eq!(t, 19.5);
        assert_eq!((cal.in_class_unknown, cal.distractors_unknown), (1, 5));
        // With a 25% cap, 5 in-class views may be lost: the best J is at 15.5 (25% lost, 90%
        // found: J = 0.65) over 19.5 (0.45).
        let (t, _) = choose_threshold(&held, 0.25).unwrap();
        assert_eq!(t, 15.5);
    }

    #[test]
    fn calibration_refuses_what_it_cannot_use() {
        let e = choose_threshold(
            &HeldOut {
                in_class: vec![1.0],
                distractors: vec![],
            },
            0.05,
        );
        assert!(matches!(e, Err(NoveltyError::Calibration(_))));
        assert!(matches!(
            calibrate(&[], &[], &[], &[], &plain(&[3])),
            Err(NoveltyError::BadCodes(_))
        ));
        assert!(matches!(
            calibrate(
                &[vec![1.0], vec![1.0, 2.0]],
                &[0, 1],
                &[],
                &[],
                &plain(&[3])
            ),
            Err(NoveltyError::BadCodes(_))
        ));
    }

    /// Neighbours found once up to the largest number serve every smaller one exactly, and
    /// calibration keeps the number whose held-out AUROC is largest.
    #[test]
    fn the_number_of_neighbours_is_chosen_by_held_out_auroc() {
        // In-class codes on a line, distractors scattered near and far.
        let codes: Vec<Vec<f32>> = (0..40)
            .map(|i| vec![0.1 * i as f32, (i % 3) as f32 * 0.05])
            .collect();
        let fold: Vec<usize> = (0..40).map(|i| (i / 4) % 4).collect();
        let distractors: Vec<Vec<f32>> = (0..12)
            .map(|i| vec![0.35 * i as f32, 0.3 + 0.1 * (i % 4) as f32])
            .collect();
        let dfold: Vec<usize> = (0..12).map(|i| i % 4).collect();
        let near = HeldOutNeighbours::find(&codes, &fold, &distractors, &dfold, 10).unwrap();
        for method in [Method::Distance, Method::Ratio] {
            for k in [1, 3, 10] {
                let once = near.scores(method, k);
                let alone =
                    held_out_scores(method, &codes, &fold, &distractors, &dfold, k).unwrap();
                assert_eq!(once.in_class, alone.in_class);
                assert_eq!(once.distractors, alone.distractors);
            }
        }
        let m = calibrate(&codes, &fold, &distractors, &dfold, &plain(&[1, 3, 10])).unwrap();
        let by_k = &m.calibration.auroc_by_k;
        assert_eq!(by_k.iter().map(|x| x.0).collect::<Vec<_>>(), [1, 3, 10]);
        let best = by_k.iter().map(|x| x.1).fold(f64::NEG_INFINITY, f64::max);
        assert_eq!(m.calibration.auroc, best);
        assert_eq!(by_k.iter().find(|x| x.1 == best).map(|x| x.0), Some(m.k));
        assert!(matches!(
            calibrate(&codes, &fold, &distractors, &dfold, &plain(&[])),
            Err(NoveltyError::Calibration(_))
        ));
        // Candidates are taken ascending, once each, and none above the 30 codes every fold
        // leaves to compare with.
        let m2 = calibrate(
            &codes,
            &fold,
            &distractors,
            &dfold,
            &plain(&[10, 1, 3, 3, 0, 50]),
        )
        .unwrap();
        assert_eq!(m2.calibration.auroc_by_k, m.calibration.auroc_by_k);
    }

    /// 40 in-class codes in two tight clusters at (0, 0, 0) and (1, 1, 0), two instances per
    /// fold pair, dealt to four folds.
    fn two_clusters() -> (Vec<Vec<f32>>, Vec<usize>) {
        (0..40)
            .map(|i| {
                let c = if i % 2 == 0 { 0.0 } else { 1.0 };
                let wobble = 0.01 * (i as f32 % 7.0);
                (vec![c + wobble, c - wobble, 0.0], (i / 2) % 4)
            })
            .unzip()
    }

    /// Codes flagged as neighbours only do not move the threshold, yet a new code near them
    /// is known; the in-class counts are of the queries alone; a flag per code is required.
    #[test]
    fn neighbour_only_codes_count_as_neighbours_not_as_held_out_views() {
        // Two tight clusters of 40 held-out views, and 12 loose codes (views seen in a
        // heap, say) at (3, 3), spread over 0.6, in the same instance folds.
        let (mut codes, mut fold) = two_clusters();
        for i in 0..12 {
            let t = i as f32 * 0.05;
            codes.push(vec![3.0 + t, 3.0 - t, 0.0]);
            fold.push(i % 4);
        }
        let queries: Vec<bool> = (0..codes.len()).map(|i| i < 40).collect();
        let distractors: Vec<Vec<f32>> = (0..8)
            .map(|i| vec![0.5, 0.5, 2.0 + 0.1 * i as f32])
            .collect();
        let dfold: Vec<usize> = (0..8).map(|i| i % 4).collect();
        let all = calibrate(&codes, &fold, &distractors, &dfold, &plain(&[3])).unwrap();
        let search = Search {
            queries: Some(&queries),
            ..plain(&[3])
        };
        let tight = calibrate(&codes, &fold, &distractors, &dfold, &search).unwrap();
        assert_eq!(all.calibration.in_class, 52);
        assert_eq!(tight.calibration.in_class, 40);
        assert_eq!(tight.len(), 52);
        // The loose codes held out push the threshold up; as neighbours only they do not.
        assert!(
            tight.threshold < all.threshold,
            "{} {}",
            tight.threshold,
            all.threshold
        );
        assert_eq!(tight.calibration.distractors_unknown, 8);
        // A new code among the loose ones is known: they are neighbours.
        assert!(tight.novelty(&[3.2, 2.8, 0.0]).unwrap() < 1.0);
        let short = Search {
            queries: Some(&queries[..10]),
            ..plain(&[3])
        };
        assert!(matches!(
            calibrate(&codes, &fold, &distractors, &dfold, &short),
            Err(NoveltyError::Calibration(m)) if m.contains("10 query flags for 52 codes")
        ));
    }

    /// Two tight clusters of in-class codes in four folds and distractors far away: held out,
    /// in-class views score about their cluster's spread and distractors their distance, so the
    /// calibrated model calls the distractors (and new far codes) unknown and new cluster
    /// codes known, with a novelty of score / threshold.
    #[test]
    fn calibrated_model_calls_far_codes_unknown() {
        let (codes, fold) = two_clusters();
        let distractors: Vec<Vec<f32>> = (0..8)
            .map(|i| vec![0.5, 0.5, 2.0 + 0.1 * i as f32])
            .collect();
        let dfold: Vec<usize> = (0..8).map(|i| i % 4).collect();
        let m = calibrate(&codes, &fold, &distractors, &dfold, &plain(&[3])).unwrap();
        assert_eq!(m.len(), 40);
        assert_eq!(m.calibration.auroc_by_method.len(), 2);
        assert_eq!(m.calibration.distractors_unknown, 8);
        assert_eq!(m.calibration.in_class_unknown, 0);
        assert!(m.novelty(&[0.02, -0.01, 0.0]).unwrap() < 1.0);
        assert!(m.novelty(&[0.5, 0.5, 3.0]).unwrap() > 1.0);
        let s = m.score(&[0.5, 0.5, 3.0]).unwrap();
        assert!((m.novelty(&[0.5, 0.5, 3.0]).unwrap() - s / m.threshold).abs() < 1e-12);
        assert_eq!(
            m.score(&[1.0]),
            Err(NoveltyError::Length { want: 3, got: 1 })
        );
    }

    /// Codes whose last value (the "shape part") is what tells distractors apart, the first
    /// two being noise: calibration weighs the shape part up, and a model's score of a new
    /// code is the distance with that weight applied to the query as to the stored codes.
    #[test]
    fn the_shape_weight_is_chosen_by_held_out_auroc_and_applied_to_queries() {
        // A fixed pseudo-random spread in the first two values.
        let noise = |i: usize, j: usize| {
            let h = ((i as f32) * 12.9898 + (j as f32) * 78.233).sin() * 43758.547;
            2.0 * (h - h.floor())
        };
        let codes: Vec<Vec<f32>> = (0..40)
            .map(|i| vec![noise(i, 0), noise(i, 1), 0.01 * (i % 5) as f32])
            .collect();
        let fold: Vec<usize> = (0..40).map(|i| i % 4).collect();
        let distractors: Vec<Vec<f32>> = (0..12)
            .map(|i| vec![noise(i, 2), noise(i, 3), 0.15 + 0.01 * (i % 3) as f32])
            .collect();
        let dfold: Vec<usize> = (0..12).map(|i| i % 4).collect();
        let search = Search {
            shape: Some((2, &[1.0, 4.0])),
            ..plain(&[3])
        };
        let m = calibrate(&codes, &fold, &distractors, &dfold, &search).unwrap();
        let by_w = &m.calibration.auroc_by_shape_weight;
        assert_eq!(by_w.iter().map(|x| x.0).collect::<Vec<_>>(), [1.0, 4.0]);
        assert!(by_w[1].1 > by_w[0].1, "{by_w:?}");
        assert_eq!(
            m.shape,
            Some(ShapeWeight {
                from: 2,
                weight: 4.0
            })
        );
        // The stored codes are weighted, and so is the query.
        assert_eq!(m.codes[2], 4.0 * codes[0][2]);
        let q = [0.1f32, 0.2, 0.05];
        let mean_nearest = |rows: &[Vec<f32>]| {
            let mut d: Vec<f64> = rows
                .iter()
                .map(|c| {
                    let w = [1.0, 1.0, 4.0];
                    (0..3)
                        .map(|j| (w[j] * (f64::from(c[j]) - f64::from(q[j]))).powi(2))
                        .sum::<f64>()
                        .sqrt()
                })
                .collect();
            d.sort_by(f64::total_cmp);
            d[..m.k].iter().sum::<f64>() / m.k as f64
        };
        let want = match m.method {
            Method::Distance => mean_nearest(&codes),
            Method::Ratio => mean_nearest(&codes) / mean_nearest(&distractors),
        };
        assert!((m.score(&q).unwrap() - want).abs() < 1e-5);
        // Without a shape part in the search the weight is not searched.
        let m1 = calibrate(&codes, &fold, &distractors, &dfold, &plain(&[3])).unwrap();
        assert_eq!(m1.shape, None);
        assert!(m1.calibration.auroc_by_shape_weight.is_empty());
    }

    /// Codes added later are weighted as the calibrated ones: a taught view is at distance
    /// zero from itself, whatever the shape weight.
    #[test]
    fn added_codes_are_weighted_like_the_calibrated_ones() {
        let mut m = NoveltyModel {
            method: Method::Distance,
            dim: 3,
            shape: Some(ShapeWeight {
                from: 2,
                weight: 2.0,
            }),
            codes: vec![0.0, 0.0, 0.0],
            other: Vec::new(),
            k: 1,
            threshold: 1.0,
            calibration: NoveltyCalibration::default(),
        };
        let taught = vec![5.0f32, 5.0, 1.0];
        assert!(m.score(&taught).unwrap() > 7.0);
        m.add_codes(std::slice::from_ref(&taught)).unwrap();
        assert_eq!(m.len(), 2);
        assert_eq!(&m.codes[3..], &[5.0, 5.0, 2.0]);
        assert_eq!(m.score(&taught).unwrap(), 0.0);
        assert_eq!(
            m.add_codes(&[vec![1.0]]),
            Err(NoveltyError::Length { want: 3, got: 1 })
        );
        assert_eq!(m.len(), 2);
    }

    #[test]
    fn held_out_novelty_skips_the_rows_it_is_told_to() {
        // Training codes at 0, 1 and 10 (one value each), distractor codes at 4 and 20.
        let m = NoveltyModel {
            method: Method::Ratio,
            dim: 1,
            shape: None,
            codes: vec![0.0, 1.0, 10.0],
            other: vec![4.0, 20.0],
            k: 1,
            threshold: 2.0,
            calibration: NoveltyCalibration::default(),
        };
        let q = [1.0f32];
        // Nothing skipped: the score itself, over the threshold (0 / 3 on a training code).
        let none = m.novelty_without(&q, |_| false, |_| false).unwrap();
        assert_eq!(none, m.novelty(&q).unwrap());
        assert_eq!(none, 0.0);
        // The code it sits on skipped: nearest training code 0 (distance 1), nearest
        // distractor 4 (distance 3) → ratio 1/3, novelty 1/6.
        let held = m.novelty_without(&q, |i| i == 1, |_| false).unwrap();
        assert!((held - 1.0 / 6.0).abs() < 1e-12, "{held}");
        // Its nearest distractor skipped too: 1 / 19, over 2.
        let both = m.novelty_without(&q, |i| i == 1, |j| j == 0).unwrap();
        assert!((both - 1.0 / 38.0).abs() < 1e-12, "{both}");
        assert!(matches!(
            m.novelty_without(&[1.0, 2.0], |_| false, |_| false),
            Err(NoveltyError::Length { want: 1, got: 2 })
        ));
    }

    #[test]
    fn a_threshold_factor_divides_every_novelty_and_must_be_positive() {
        let m = NoveltyModel {
            method: Method::Distance,
            dim: 1,
            shape: None,
            codes: vec![0.0, 1.0],
            other: Vec::new(),
            k: 1,
            threshold: 2.0,
            calibration: NoveltyCalibration::default(),
        };
        // 3 is 2 from its nearest code: novelty 1 at the threshold 2, 0.5 at twice it.
        assert_eq!(m.novelty(&[3.0]).unwrap(), 1.0);
        let mut lenient = m.clone();
        lenient.scale_threshold(2.0).unwrap();
        assert_eq!(lenient.novelty(&[3.0]).unwrap(), 0.5);
        assert_eq!((lenient.threshold, &lenient.codes), (4.0, &m.codes));
        for bad in [0.0, -1.0, f64::NAN, f64::INFINITY, 1e308, 1e-320] {
            let mut refused = m.clone();
            assert!(matches!(
                refused.scale_threshold(bad),
                Err(NoveltyError::BadFactor(_))
            ));
            assert_eq!(refused.threshold, 2.0, "a refused factor moves nothing");
        }
    }
}
