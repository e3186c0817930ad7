//! Scoring a segmentation against per-point ground truth with the overlap measures of
//! unseen-object segmentation papers on OSD (Xie et al., "Unseen Object Instance
//! Segmentation for Robotic Environments", T-RO 2021, after Dave et al. 2019).
//!
//! For every predicted object `c_i` and ground-truth object `g_j` (point sets, ignored points
//! left out) let `P_ij = |c_i ∩ g_j| / |c_i|`, `R_ij = |c_i ∩ g_j| / |g_j|` and `F_ij` their
//! harmonic mean. Objects are matched one-to-one by the Hungarian method maximising the sum of
//! `F_ij`. Then
//! - overlap precision `P = Σ_matched |c_i ∩ g_j| / Σ_all |c_i|`,
//! - overlap recall `R = Σ_matched |c_i ∩ g_j| / Σ_all |g_j|`,
//! - overlap F-measure `2PR / (P + R)`,
//! - `%F≥0.75`: the fraction of ground-truth objects whose match has `F_ij ≥ 0.75`,
//! - table IoU: `|T_pred ∩ T_true| / |T_pred ∪ T_true|`.
//!
//! A scene with no ground-truth objects and no predicted objects scores 1 everywhere; with
//! predictions but no truth (or the reverse) the empty side's measure is 0.

use std::collections::BTreeMap;

use pathfinding::prelude::{Matrix, kuhn_munkres};
use serde::Serialize;

use crate::segmentation::{LABEL_FIRST_OBJECT, LABEL_TABLE};

/// What a ground-truth label means.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Truth {
    /// Not scored (invalid point or unlabelled).
    Ignore,
    /// Part of the supporting table.
    Table,
    /// Part of the object with this id.
    Object(u32),
}

/// The modified Object Segmentation Database's labels: 0 ignore, 1–9 table, ≥ 20 object
/// `label / 10` (so the parts 40, 41 of a severely occluded object are one object, 4).
pub fn mosd_truth(label: u32) -> Truth {
    use gpsort_cloud::mosd::{MosdLabel, decode};
    match decode(label) {
        MosdLabel::Table => Truth::Table,
        MosdLabel::Object(n) => Truth::Object(n),
        MosdLabel::Ignore => Truth::Ignore,
    }
}

/// gpsort's (and the PCL harness's) predicted labels: 1 table, ≥ 2 object, 0 nothing.
fn predicted(label: u32) -> Option<Result<(), u32>> {
    match label {
        LABEL_TABLE => Some(Ok(())),
        l if l >= LABEL_FIRST_OBJECT => Some(Err(l)),
        _ => None,
    }
}

/// Scores of one scene.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct SceneScore {
    /// Overlap precision.
    pub precision: f64,
    /// Overlap recall.
    pub recall: f64,
    /// Overlap F-measure.
    pub f_measure: f64,
    /// Fraction of ground-truth objects matched with F ≥ 0.75.
    pub detected_075: f64,
    /// Table intersection over union.
    pub table_iou: f64,
    /// Ground-truth objects.
    pub true_objects: usize,
    /// Predicted objects.
    pub predicted_objects: usize,
}

/// Why two label sets cannot be compared.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum EvalError {
    /// Different point counts.
    #[error("ground truth has {truth} points, prediction has {predicted}")]
    SizeMismatch {
        /// Ground-truth length.
        truth: usize,
        /// Prediction length.
        predicted: usize,
    },
}

/// Point counts of a labelling against ground truth: object sizes, their intersections, and
/// the table's intersection and union.
struct Counts {
    true_size: BTreeMap<u32, usize>,
    pred_size: BTreeMap<u32, usize>,
    overlap: BTreeMap<(u32, u32), usize>,
    table_inter: usize,
    table_union: usize,
}

impl Counts {
    fn of(
        truth: &[u32],
        predicted_labels: &[u32],
        truth_of: impl Fn(u32) -> Truth,
    ) -> Result<Counts, EvalError> {
        if truth.len() != predicted_labels.len() {
            return Err(EvalError::SizeMismatch {
                truth: truth.len(),
                predicted: predicted_labels.len(),
            });
        }
        let mut c = Counts {
            true_size: BTreeMap::new(),
            pred_size: BTreeMap::new(),
            overlap: BTreeMap::new(),
            table_inter: 0,
            table_union: 0,
        };
        for (&t, &p) in truth.iter().zip(predicted_labels) {
            let t = truth_of(t);
            if t == Truth::Ignore {
                continue;
            }
            let p = predicted(p);
            let (tt, pt) = (t == Truth::Table, p == Some(Ok(())));
            c.table_inter += (tt && pt) as usize;
            c.table_union += (tt || pt) as usize;
            let g = match t {
                Truth::Object(g) => {
                    *c.true_size.entry(g).or_default() += 1;
                    Some(g)
                }
                _ => None,
            };
            if let Some(Err(k)) = p {
                *c.pred_size.entry(k).or_default() += 1;
                if let Some(g) = g {
                    *c.overlap.entry((g, k)).or_default() += 1;
                }
            }
        }
        Ok(c)
    }

    /// F-measure and intersection of true object `g` and predicted object `c`.
    fn f(&self, g: u32, c: u32) -> (f64, usize) {
        let i = self.overlap.get(&(g, c)).copied().unwrap_or(0);
        if i == 0 {
            return (0.0, 0);
        }
        let p = i as f64 / self.pred_size[&c] as f64;
        let r = i as f64 / self.true_size[&g] as f64;
        (2.0 * p * r / (p + r), i)
    }

    fn matches(&self) -> Vec<(u32, u32)> {
        let gts: Vec<u32> = self.true_size.keys().copied().collect();
        let preds: Vec<u32> = self.pred_size.keys().copied().collect();
        hungarian(&gts, &preds, |g, c| self.f(g, c).0)
    }
}

/// Score `predicted` labels (gpsort's convention) against ground truth decoded by `truth_of`.
pub fn score(
    truth: &[u32],
    predicted_labels: &[u32],
    truth_of: impl Fn(u32) -> Truth,
) -> Result<SceneScore, EvalError> {
    let counts = Counts::of(truth, predicted_labels, truth_of)?;
    let (gts, preds) = (counts.true_size.len(), counts.pred_size.len());
    let matches = counts.matches();
    let matched_inter: usize = matches.iter().map(|&(g, c)| counts.f(g, c).1).sum();
    let detected = matches
        .iter()
        .filter(|&&(g, c)| counts.f(g, c).0 >= 0.75)
        .count();
    let all_pred: usize = counts.pred_size.values().sum();
    let all_true: usize = counts.true_size.values().sum();
    let ratio = |num: usize, den: usize, empty: f64| {
        if den == 0 {
            empty
        } else {
            num as f64 / den as f64
        }
    };
    let both_empty = gts == 0 && preds == 0;
    let empty = if both_empty { 1.0 } else { 0.0 };
    let precision = ratio(matched_inter, all_pred, empty);
    let recall = ratio(matched_inter, all_true, empty);
    let f_measure = if both_empty {
        1.0
    } else if precision + recall > 0.0 {
        2.0 * precision * recall / (precision + recall)
    } else {
        0.0
    };
    Ok(SceneScore {
        precision,
        recall,
        f_measure,
        detected_075: ratio(detected, gts, empty),
        table_iou: ratio(counts.table_inter, counts.table_union, 1.0),
        true_objects: gts,
        predicted_objects: preds,
    })
}

/// A predicted object "holds" a share of a true object when it has at least this fraction of
/// the true object's points (see [`ObjectScore`]).
pub const SHARE: f64 = 0.1;

/// How one ground-truth object came out.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ObjectScore {
    /// Its id (as decoded by the truth function, e.g. mOSD `label / 10`).
    pub id: u32,
    /// Its scored points.
    pub points: usize,
    /// F-measure of its Hungarian match (as in [`score`]); 0 when unmatched.
    pub f_measure: f64,
    /// Predicted objects holding at least [`SHARE`] of its points: 1 is right, 0 missed,
    /// ≥ 2 over-segmented (split into fragments).
    pub fragments: usize,
    /// Whether the predicted object holding most of its points also holds at least
    /// [`SHARE`] of another true object's points: under-segmented (merged with a neighbour).
    pub merged: bool,
}

impl ObjectScore {
    /// Split into two or more predicted objects.
    pub fn over_segmented(&self) -> bool {
        self.fragments >= 2
    }
}

/// Per-object scores of `predicted` labels against ground truth (objects by id): the
/// matched F-measure and the over-/under-segmentation of each true object.
pub fn object_scores(
    truth: &[u32],
    predicted_labels: &[u32],
    truth_of: impl Fn(u32) -> Truth,
) -> Result<Vec<ObjectScore>, EvalError> {
    let counts = Counts::of(truth, predicted_labels, truth_of)?;
    let matched: BTreeMap<u32, u32> = counts.matches().into_iter().collect();
    let holds = |c: u32, g: u32| {
        counts.overlap.get(&(g, c)).copied().unwrap_or(0) as f64
            >= SHARE * counts.true_size[&g] as f64
    };
    Ok(counts
        .true_size
        .iter()
        .map(|(&g, &points)| {
            let fragments = counts
                .pred_size
                .keys()
                .filter(|&&c| counts.overlap.contains_key(&(g, c)) && holds(c, g))
                .count();
            let main = counts
                .overlap
                .range((g, 0)..=(g, u32::MAX))
                .max_by_key(|&(&(_, c), &n)| (n, std::cmp::Reverse(c)))
                .map(|(&(_, c), _)| c);
            let merged = main.is_some_and(|c| {
                counts
                    .true_size
                    .keys()
                    .any(|&other| other != g && holds(c, other))
            });
            ObjectScore {
                id: g,
                points,
                f_measure: matched.get(&g).map_or(0.0, |&c| counts.f(g, c).0),
                fragments,
                merged,
            }
        })
        .collect())
}

/// One-to-one matching of `rows` to `cols` maximising the total `weight` (in `[0, 1]`), as
/// `(row, col)` pairs; pairs of weight 0 are left out.
fn hungarian(rows: &[u32], cols: &[u32], weight: impl Fn(u32, u32) -> f64) -> Vec<(u32, u32)> {
    if rows.is_empty() || cols.is_empty() {
        return Vec::new();
    }
    // kuhn_munkres wants integer weights and no more rows than columns.
    let scale = |w: f64| (w * 1e9).round() as i64;
    let transpose = rows.len() > cols.len();
    let (a, b) = if transpose {
        (cols, rows)
    } else {
        (rows, cols)
    };
    let at = |x: u32, y: u32| if transpose { (y, x) } else { (x, y) };
    let m = Matrix::from_fn(a.len(), b.len(), |(i, j)| {
        let (r, c) = at(a[i], b[j]);
        scale(weight(r, c))
    });
    let (_, assign) = kuhn_munkres(&m);
    assign
        .iter()
        .enumerate()
        .map(|(i, &j)| at(a[i], b[j]))
        .filter(|&(r, c)| weight(r, c) > 0.0)
        .collect()
}

/// The mOSD learn subsets by scene number.
pub fn mosd_subset(scene: usize) -> Option<&'static str> {
    match scene {
        0..=16 => Some("boxes"),
        17..=24 => Some("stacked"),
        25..=32 => Some("occluded"),
        33..=44 => Some("cylindrical"),
        _ => None,
    }
}

/// The subsets a summary reports, in order: mOSD's four ([`mosd_subset`]) and `other` for
/// scenes outside them.
pub const SUBSETS: [&str; 5] = ["boxes", "stacked", "occluded", "cylindrical", "other"];

/// Mean scores per subset of [`SUBSETS`] that has scenes, in that order, then `mean` over
/// every scene: the table `gpsort eval segmentation` prints. A scene's subset is its name in
/// `scenes`; one outside [`SUBSETS`] counts in the mean only.
pub fn by_subset<'a>(
    scenes: impl IntoIterator<Item = (&'a str, &'a SceneScore)> + Clone,
) -> Vec<(String, MeanScore)> {
    let of = |want: Option<&str>| {
        MeanScore::of(
            scenes
                .clone()
                .into_iter()
                .filter(|(s, _)| want.is_none_or(|w| *s == w))
                .map(|(_, score)| score),
        )
    };
    let mut out: Vec<(String, MeanScore)> = SUBSETS
        .iter()
        .map(|s| (s.to_string(), of(Some(s))))
        .filter(|(_, m)| m.scenes > 0)
        .collect();
    out.push(("mean".to_string(), of(None)));
    out
}

/// Mean scores over a set of scenes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct MeanScore {
    /// Scenes averaged.
    pub scenes: usize,
    /// Mean overlap precision.
    pub precision: f64,
    /// Mean overlap recall.
    pub recall: f64,
    /// Mean overlap F-measure.
    pub f_measure: f64,
    /// Mean fraction of objects with F ≥ 0.75.
    pub detected_075: f64,
    /// Mean table IoU.
    pub table_iou: f64,
}

impl MeanScore {
    /// The mean of `scores` (all zero for none).
    pub fn of<'a>(scores: impl IntoIterator<Item = &'a SceneScore>) -> MeanScore {
        let mut m = MeanScore::default();
        for s in scores {
            m.scenes += 1;
            m.precision += s.precision;
            m.recall += s.recall;
            m.f_measure += s.f_measure;
            m.detected_075 += s.detected_075;
            m.table_iou += s.table_iou;
        }
        if m.scenes > 0 {
            let n = m.scenes as f64;
            m.precision /= n;
            m.recall /= n;
            m.f_measure /= n;
            m.detected_075 /= n;
            m.table_iou /= n;
        }
        m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn subsets_average_their_own_scenes_and_the_mean_all() {
        let truth = [1, 1, 20, 20, 30, 30];
        let perfect = score(&truth, &[1, 1, 2, 2, 3, 3], mosd_truth).unwrap();
        // Both objects merged: F = 1/2 for the two-object scene.
        let merged = score(&truth, &[1, 1, 2, 2, 2, 2], mosd_truth).unwrap();
        assert!(merged.f_measure < 1.0);
        let rows = [
            ("boxes", &perfect),
            ("boxes", &merged),
            ("cylindrical", &perfect),
            ("not a subset", &merged),
        ];
        let summary = by_subset(rows.iter().copied());
        let names: Vec<&str> = summary.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(names, ["boxes", "cylindrical", "mean"]);
        let boxes = summary[0].1;
        assert_eq!(boxes.scenes, 2);
        assert!((boxes.f_measure - (1.0 + merged.f_measure) / 2.0).abs() < 1e-12);
        assert_eq!(summary[1].1.scenes, 1);
        assert_eq!(summary[1].1.f_measure, 1.0);
        let mean = summary[2].1;
        assert_eq!(mean.scenes, 4);
        assert!((mean.f_measure - (2.0 + 2.0 * merged.f_measure) / 4.0).abs() < 1e-12);
    }

    #[test]
    fn perfect_prediction_scores_one() {
        let truth = [0, 1, 1, 20, 20, 30, 31];
        let pred = [5, 1, 1, 2, 2, 3, 3];
        let s = score(&truth, &pred, mosd_truth).unwrap();
        assert_eq!((s.precision, s.recall, s.f_measure), (1.0, 1.0, 1.0));
        assert_eq!(s.detected_075, 1.0);
        assert_eq!(s.table_iou, 1.0);
        assert_eq!((s.true_objects, s.predicted_objects), (2, 2));
    }

    #[test]
    fn merged_objects_score_by_hand() {
        // Truth: object 2 has 4 points, object 3 has 2; prediction merges them into one.
        let truth = [20, 20, 20, 20, 30, 30, 1, 1];
        let pred = [2, 2, 2, 2, 2, 2, 1, 2];
        let s = score(&truth, &pred, mosd_truth).unwrap();
        // The merged 7-point segment matches object 2: intersection 4.
        assert!((s.precision - 4.0 / 7.0).abs() < 1e-12);
        assert!((s.recall - 4.0 / 6.0).abs() < 1e-12);
        let f = 2.0 * (4.0 / 7.0) * (4.0 / 6.0) / (4.0 / 7.0 + 4.0 / 6.0);
        assert!((s.f_measure - f).abs() < 1e-12);
        // F of the match is 2·(4/7)(1)/(4/7 + 1) = 0.727 < 0.75: nothing detected.
        assert_eq!(s.detected_075, 0.0);
        assert!((s.table_iou - 0.5).abs() < 1e-12);
    }

    #[test]
    fn hungarian_prefers_the_best_total_not_the_greedy_pair() {
        // Greedy would take (a, x) = 0.9 and leave (b, y) = 0.1; optimum is 0.8 + 0.8.
        let w = |r: u32, c: u32| match (r, c) {
            (0, 0) => 0.9,
            (0, 1) => 0.8,
            (1, 0) => 0.8,
            (1, 1) => 0.1,
            _ => 0.0,
        };
        let mut m = hungarian(&[0, 1], &[0, 1], w);
        m.sort();
        assert_eq!(m, vec![(0, 1), (1, 0)]);
        // More rows than columns.
        let m = hungarian(&[0, 1], &[0], w);
        assert_eq!(m, vec![(0, 0)]);
    }

    #[test]
    fn object_scores_count_fragments_and_merges() {
        // Object 2 (6 points) split into predictions 2 and 3; objects 3 and 4 (3 points each)
        // merged into prediction 4; object 5 missed.
        let truth = [20, 20, 20, 20, 20, 20, 30, 30, 30, 40, 40, 40, 50, 1];
        let pred = [2, 2, 2, 2, 3, 3, 4, 4, 4, 4, 4, 4, 1, 1];
        let o = object_scores(&truth, &pred, mosd_truth).unwrap();
        let by = |id: u32| *o.iter().find(|s| s.id == id).unwrap();
        assert_eq!(o.len(), 4);
        assert_eq!(by(2).fragments, 2);
        assert!(by(2).over_segmented() && !by(2).merged);
        // F of object 2 and prediction 2: P = 1, R = 4/6.
        assert!((by(2).f_measure - 0.8).abs() < 1e-12);
        assert!(by(3).merged && by(4).merged);
        assert_eq!((by(3).fragments, by(4).fragments), (1, 1));
        // Only one of 3 and 4 gets prediction 4 in the matching: F = 2·0.5·1/1.5.
        let f34 = [by(3).f_measure, by(4).f_measure];
        assert!(f34.contains(&0.0) && f34.iter().any(|f| (f - 2.0 / 3.0).abs() < 1e-12));
        assert_eq!((by(5).fragments, by(5).f_measure), (0, 0.0));
        assert!(!by(5).merged);
    }

    #[test]
    fn empty_cases_and_size_mismatch() {
        let s = score(&[1, 1], &[1, 0], mosd_truth).unwrap();
        assert_eq!(s.f_measure, 1.0, "no objects anywhere");
        assert_eq!(s.table_iou, 0.5);
        let s = score(&[20, 20], &[0, 0], mosd_truth).unwrap();
        assert_eq!((s.precision, s.recall, s.f_measure), (0.0, 0.0, 0.0));
        assert!(score(&[1], &[1, 1], mosd_truth).is_err());
        assert_eq!(mosd_subset(20), Some("stacked"));
        assert_eq!(mosd_truth(10), Truth::Ignore);
    }
}
