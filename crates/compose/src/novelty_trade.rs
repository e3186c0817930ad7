//! How far "unknown" separates a labelled set's in-class objects from its out-of-class ones, and
//! what moving the novelty threshold would trade there (`gpsort eval recognition`, `gpsort eval
//! segmentation --categories`).
//!
//! The novelty threshold is calibrated in simulation; a user's camera and objects may sit
//! higher or lower against it. Two figures say how, on the user's own labelled views:
//!
//! - the **AUROC** of the novelty figure: the chance that a view of an out-of-class object is
//!   more novel than a view of an in-class one (ties count half), whatever the threshold. As
//!   everywhere in the scorecard, an instance is one sample: every pair of an in-class and an
//!   out-of-class instance weighs the same, however many views each has (scikit-learn's
//!   `roc_auc_score` with each view weighted by one over its instance's views: the tests
//!   check it against scikit-learn). Its interval is a two-sample cluster bootstrap: the
//!   in-class and the out-of-class instances resampled, each with replacement.
//! - **one row per threshold factor** `F` (the factor `--unknown-above F` would apply): the
//!   in-class views right (most probable class the truth, novelty not above `F`), the in-class
//!   views called unknown and the out-of-class views called unknown, each the mean over
//!   instances of the instance's share.
//!
//! A factor read off these rows is chosen on these views: a figure reported for it must come
//! from other views.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use gpsort_sort::stats::{Interval, percentile_interval};

/// The threshold factors a trade reports.
pub const FACTORS: [f64; 8] = [0.8, 0.9, 1.0, 1.1, 1.2, 1.3, 1.5, 2.0];

/// One scored view for the trade: which instance it shows, whether that is of a trained class,
/// its novelty (multiples of the threshold in use: above 1 is unknown) and whether its most
/// probable class is its category.
#[derive(Clone, Debug, PartialEq)]
pub struct ScoredView {
    /// The instance (an object; views of one instance are one sample).
    pub instance: String,
    /// Its category is one of the model's classes.
    pub in_class: bool,
    /// The novelty figure.
    pub novelty: f64,
    /// The most probable class is the truth (always false out of class).
    pub top_right: bool,
}

/// Rates at one threshold factor (means over instances).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct TradeRow {
    /// The factor of the threshold in use.
    pub factor: f64,
    /// In-class views right: most probable class the truth, novelty not above `factor`.
    pub in_class_right: f64,
    /// In-class views called unknown (novelty above `factor`).
    pub in_class_unknown: f64,
    /// Out-of-class views called unknown.
    pub out_of_class_unknown: f64,
}

/// The trade on one labelled set.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct NoveltyTrade {
    /// In-class and out-of-class instances behind it.
    pub in_class_instances: usize,
    /// Out-of-class instances.
    pub out_of_class_instances: usize,
    /// The novelty figure's AUROC, out-of-class against in-class, with its interval.
    pub auroc: Interval,
    /// One row per factor of [`FACTORS`].
    pub rows: Vec<TradeRow>,
}

/// The views of one instance.
struct Instance<'a> {
    views: Vec<&'a ScoredView>,
}

/// Views grouped by instance, in first-seen order, split into in-class and out-of-class.
fn instances(views: &[ScoredView]) -> (Vec<Instance<'_>>, Vec<Instance<'_>>) {
    let mut order: Vec<(&str, bool)> = Vec::new();
    let mut groups: Vec<Instance<'_>> = Vec::new();
    for v in views {
        match order
            .iter()
            .position(|&(i, c)| i == v.instance && c == v.in_class)
        {
            Some(k) => groups[k].views.push(v),
            None => {
                order.push((&v.instance, v.in_class));
                groups.push(Instance { views: vec![v] });
            }
        }
    }
    groups.into_iter().partition(|g| g.views[0].in_class)
}

/// The share of the pairs of views (one of `out`, one of `inn`) where the out-of-class view is
/// the more novel, ties half.
fn pair_share(out: &Instance<'_>, inn: &Instance<'_>) -> f64 {
    let mut above = 0.0;
    for o in &out.views {
        for i in &inn.views {
            above += match o.novelty.total_cmp(&i.novelty) {
                std::cmp::Ordering::Greater => 1.0,
                std::cmp::Ordering::Equal => 0.5,
                std::cmp::Ordering::Less => 0.0,
            };
        }
    }
    above / (out.views.len() * inn.views.len()) as f64
}

/// The instance-weighted AUROC of the novelty figure (see the module documentation); `None`
/// without an in-class or an out-of-class view, or with a novelty that is not a number.
pub fn auroc(views: &[ScoredView]) -> Option<f64> {
    trade(views, 0, 0.95, 0).map(|t| t.auroc.mean)
}

/// The mean of `share[i][o]` over the drawn in-class rows and out-of-class columns.
fn mean_over(share: &[Vec<f64>], rows: &[usize], cols: &[usize]) -> f64 {
    let sum: f64 = rows
        .iter()
        .map(|&i| cols.iter().map(|&o| share[i][o]).sum::<f64>())
        .sum();
    sum / (rows.len() * cols.len()) as f64
}

/// The AUROC and its percentile two-sample cluster bootstrap interval at `level`.
fn auroc_interval(
    inn: &[Instance<'_>],
    out: &[Instance<'_>],
    resamples: usize,
    level: f64,
    seed: u64,
) -> Interval {
    let share: Vec<Vec<f64>> = inn
        .iter()
        .map(|i| out.iter().map(|o| pair_share(o, i)).collect())
        .collect();
    let (ni, no) = (inn.len(), out.len());
    let all_in: Vec<usize> = (0..ni).collect();
    let all_out: Vec<usize> = (0..no).collect();
    let mean = mean_over(&share, &all_in, &all_out);
    // One pair of instances resamples to itself: no draws needed for its zero-width interval.
    let resamples = if ni * no == 1 { 0 } else { resamples };
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let draws: Vec<f64> = (0..resamples)
        .map(|_| {
            let rows: Vec<usize> = (0..ni).map(|_| rng.random_range(0..ni)).collect();
            let cols: Vec<usize> = (0..no).map(|_| rng.random_range(0..no)).collect();
            mean_over(&share, &rows, &cols)
        })
        .collect();
    percentile_interval(draws, mean, level, ni + no)
}

/// The mean over `groups` of each instance's share of views for which `count` holds.
fn instance_mean(groups: &[Instance<'_>], count: impl Fn(&ScoredView) -> bool) -> f64 {
    let sum: f64 = groups
        .iter()
        .map(|g| g.views.iter().filter(|v| count(v)).count() as f64 / g.views.len() as f64)
        .sum();
    sum / groups.len() as f64
}

/// The trade on `views` (see the module documentation), its interval from `resamples`
/// resamples at `level`, seeded by `seed`; `None` without an in-class or an out-of-class view,
/// or when a novelty is not a number.
pub fn trade(
    views: &[ScoredView],
    resamples: usize,
    level: f64,
    seed: u64,
) -> Option<NoveltyTrade> {
    if views.iter().any(|v| v.novelty.is_nan()) {
        return None;
    }
    let (inn, out) = instances(views);
    if inn.is_empty() || out.is_empty() {
        return None;
    }
    let rows = FACTORS
        .iter()
        .map(|&f| TradeRow {
            factor: f,
            in_class_right: instance_mean(&inn, |v| v.top_right && v.novelty <= f),
            in_class_unknown: instance_mean(&inn, |v| v.novelty > f),
            out_of_class_unknown: instance_mean(&out, |v| v.novelty > f),
        })
        .collect();
    Some(NoveltyTrade {
        in_class_instances: inn.len(),
        out_of_class_instances: out.len(),
        auroc: auroc_interval(&inn, &out, resamples, level, seed),
        rows,
    })
}

/// The mean over instances of each one's share of views more novel than `factor`, for the
/// in-class views or for the out-of-class ones; `None` when there is no view of that kind.
pub fn unknown_share(views: &[ScoredView], in_class: bool, factor: f64) -> Option<f64> {
    let (inn, out) = instances(views);
    let groups = if in_class { inn } else { out };
    (!groups.is_empty()).then(|| instance_mean(&groups, |v| v.novelty > factor))
}

/// The smallest factor of the threshold in use at which at most `max_unknown` of the in-class
/// views are unknown (a view is unknown above the factor; the share is the mean over in-class
/// instances of each one's share, as everywhere here). `None` without an in-class view or with
/// a novelty that is not a number. The factor is one of the in-class views' novelties (the
/// largest when `max_unknown` is 0: nothing unknown).
pub fn factor_for(views: &[ScoredView], max_unknown: f64) -> Option<f64> {
    if views.iter().any(|v| v.novelty.is_nan()) {
        return None;
    }
    let (inn, _) = instances(views);
    if inn.is_empty() {
        return None;
    }
    let mut candidates: Vec<f64> = inn
        .iter()
        .flat_map(|g| g.views.iter().map(|v| v.novelty))
        .collect();
    candidates.sort_by(f64::total_cmp);
    candidates.dedup();
    // The share unknown falls as the factor rises: the first candidate within the budget.
    candidates
        .into_iter()
        .find(|&f| instance_mean(&inn, |v| v.novelty > f) <= max_unknown)
}

/// The trade as text lines: the AUROC, then a row per factor.
pub fn lines(t: &NoveltyTrade) -> Vec<String> {
    let mut out = vec![
        format!(
            "novelty AUROC, out-of-class against in-class ({} and {} instances): {}",
            t.out_of_class_instances, t.in_class_instances, t.auroc
        ),
        format!(
            "{:>20} | {:>14} | {:>16} | {:>22}",
            "--unknown-above F", "in-class right", "in-class unknown", "out-of-class unknown"
        ),
    ];
    for r in &t.rows {
        out.push(format!(
            "{:>20} | {:>13.1}% | {:>15.1}% | {:>21.1}%",
            format!("{:.2}", r.factor),
            100.0 * r.in_class_right,
            100.0 * r.in_class_unknown,
            100.0 * r.out_of_class_unknown
        ));
    }
    out.push(
        "(factors of the threshold in use; one chosen on these views must be measured on others)"
            .to_string(),
    );
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn view(instance: &str, in_class: bool, novelty: f64, top_right: bool) -> ScoredView {
        ScoredView {
            instance: instance.into(),
            in_class,
            novelty,
            top_right,
        }
    }

    #[test]
    fn separated_sets_give_one_reversed_zero_and_ties_a_half() {
        let apart = [view("a", true, 0.5, true), view("x", false, 1.5, false)];
        assert_eq!(auroc(&apart), Some(1.0));
        let reversed = [view("a", true, 1.5, true), view("x", false, 0.5, false)];
        assert_eq!(auroc(&reversed), Some(0.0));
        let tied = [view("a", true, 1.0, true), view("x", false, 1.0, false)];
        assert_eq!(auroc(&tied), Some(0.5));
        // Nothing to compare: no out-of-class view, no in-class view, a novelty not a number.
        assert_eq!(auroc(&apart[..1]), None);
        assert_eq!(auroc(&apart[1..]), None);
        assert_eq!(
            auroc(&[apart[0].clone(), view("x", false, f64::NAN, false)]),
            None
        );
    }

    #[test]
    fn an_instance_weighs_the_same_however_many_views_it_has() {
        // In-class instance a: nine views below the out-of-class view; b: one view above it.
        // Per view the out-of-class view beats 9 of 10 (0.9); per instance it beats a and
        // loses to b (0.5).
        let mut views: Vec<ScoredView> = (0..9).map(|_| view("a", true, 0.6, true)).collect();
        views.push(view("b", true, 1.4, true));
        views.push(view("x", false, 1.0, false));
        assert!((auroc(&views).unwrap() - 0.5).abs() < 1e-12);
        // More views of the same out-of-class instance at the same novelty change nothing.
        views.push(view("x", false, 1.0, false));
        assert!((auroc(&views).unwrap() - 0.5).abs() < 1e-12);
    }

    #[test]
    fn rows_count_each_instance_once_at_each_factor() {
        let views = [
            // a: one view right at 0.7, one wrong class at 0.95.
            view("a", true, 0.7, true),
            view("a", true, 0.95, false),
            // b: right at 1.05 (unknown at F ≤ 1, right from 1.1).
            view("b", true, 1.05, true),
            // x: out of class at 1.15; y at 0.85.
            view("x", false, 1.15, false),
            view("y", false, 0.85, false),
        ];
        let t = trade(&views, 200, 0.95, 7).unwrap();
        assert_eq!((t.in_class_instances, t.out_of_class_instances), (2, 2));
        let at = |f: f64| *t.rows.iter().find(|r| r.factor == f).unwrap();
        // F = 1: a half right (0.5), b unknown: right (0.5 + 0) / 2, in unknown (0 + 1) / 2.
        assert_eq!(at(1.0).in_class_right, 0.25);
        assert_eq!(at(1.0).in_class_unknown, 0.5);
        assert_eq!(at(1.0).out_of_class_unknown, 0.5);
        // F = 0.8: a's second view and b unknown, both out-of-class views too.
        assert_eq!(at(0.8).in_class_unknown, 0.75);
        assert_eq!(at(0.8).out_of_class_unknown, 1.0);
        // F = 1.2: nothing unknown; a half right, b right.
        assert_eq!(at(1.2).in_class_right, 0.75);
        assert_eq!(at(1.2).in_class_unknown, 0.0);
        assert_eq!(at(1.2).out_of_class_unknown, 0.0);
        // Pairs: x beats a (2/2) and b (1/1); y beats a's 0.7 only (1/2) and not b: AUROC
        // (1 + 1 + 0.5 + 0) / 4.
        assert!((t.auroc.mean - 0.625).abs() < 1e-12);
        assert!(t.auroc.lo <= t.auroc.mean && t.auroc.mean <= t.auroc.hi);
    }

    #[test]
    fn the_factor_for_a_budget_is_the_smallest_within_it() {
        let views = [
            view("a", true, 0.5, true),
            view("a", true, 0.9, true),
            view("b", true, 1.2, true),
            view("c", true, 0.7, true),
            // Out-of-class views do not count.
            view("x", false, 0.1, false),
        ];
        // Shares unknown (means over a, b, c): above 0.5 → (1/2 + 1 + 1) / 3; above 0.7 →
        // (1/2 + 1 + 0) / 3; above 0.9 → 1/3; above 1.2 → 0.
        assert_eq!(factor_for(&views, 0.0), Some(1.2));
        assert_eq!(factor_for(&views, 0.2), Some(1.2));
        assert_eq!(factor_for(&views, 0.34), Some(0.9));
        assert_eq!(factor_for(&views, 0.5), Some(0.7));
        assert_eq!(factor_for(&views, 0.6), Some(0.7));
        assert_eq!(factor_for(&views, 0.9), Some(0.5));
        assert_eq!(factor_for(&views[4..], 0.1), None);
        assert_eq!(unknown_share(&views, true, 0.7), Some(0.5));
        assert_eq!(unknown_share(&views, false, 0.05), Some(1.0));
        assert_eq!(unknown_share(&views[..4], false, 1.0), None);
    }

    #[test]
    fn the_interval_narrows_with_more_instances_and_is_seeded() {
        // Instances alternate so that the AUROC is 0.75 at every size.
        let set = |n: usize| -> Vec<ScoredView> {
            let mut v = Vec::new();
            for k in 0..n {
                v.push(view(
                    &format!("i{k}"),
                    true,
                    if k % 2 == 0 { 0.5 } else { 1.0 },
                    true,
                ));
                v.push(view(
                    &format!("o{k}"),
                    false,
                    if k % 2 == 0 { 1.5 } else { 0.75 },
                    false,
                ));
            }
            v
        };
        let small = trade(&set(4), 2000, 0.95, 1).unwrap().auroc;
        let large = trade(&set(40), 2000, 0.95, 1).unwrap().auroc;
        assert!((small.mean - 0.75).abs() < 1e-12 && (large.mean - 0.75).abs() < 1e-12);
        assert!(large.hi - large.lo < small.hi - small.lo, "{small} {large}");
        assert_eq!(trade(&set(4), 2000, 0.95, 1), trade(&set(4), 2000, 0.95, 1));
    }
}
