//! Recognition scores on a labelled set of real views (`gpsort eval recognition`), with
//! intervals that treat the views of one instance as one sample.
//!
//! Views of one object are alike: eighteen views of a mug that looks like a bowl are one
//! mistake seen eighteen times, not eighteen independent mistakes. So every rate here is the
//! mean over instances of that instance's rate over its views (each instance weighs the same,
//! however many views it has), and its 95% interval is a percentile **cluster bootstrap**:
//! resample instances with replacement, recompute the mean, take the 2.5% and 97.5% quantiles
//! of the resampled means. The resampling is seeded; the seed is part of the result.
//!
//! A view is *in-class* when its category is one of the model's classes and *out-of-class*
//! otherwise (`other`, or any category the model was not trained on). It is *unknown* when the
//! classifier's novelty figure says so ([`gpsort_sort::Belief::is_unknown`]), and *right* when it is
//! in-class, not unknown, and its most probable class is its category.

use std::collections::BTreeMap;

use serde::Serialize;

use gpsort_sort::Belief;
use gpsort_sort::stats::{Interval, cluster_bootstrap};

use crate::novelty_trade::{self, NoveltyTrade, ScoredView};

/// The label of a view called unknown.
pub const UNKNOWN: &str = "unknown";

/// One classified view.
#[derive(Clone, Debug, Serialize)]
pub struct ViewOutcome {
    /// Its category (directory name).
    pub category: String,
    /// Its instance id (unique across the set).
    pub instance: String,
    /// The view's name.
    pub view: String,
    /// The category's class index, `None` for an out-of-class category.
    pub truth: Option<usize>,
    /// The most probable class.
    pub top: usize,
    /// Its probability.
    pub probability: f64,
    /// The novelty figure (above 1: unknown), when the model has one.
    pub novelty: Option<f64>,
    /// Whether the view was called unknown.
    pub unknown: bool,
}

impl ViewOutcome {
    /// The outcome of a view of `category` (class index `truth`) given `belief`.
    pub fn new(
        category: &str,
        instance: &str,
        view: &str,
        truth: Option<usize>,
        belief: &Belief,
    ) -> Self {
        let (top, probability) = belief.best();
        ViewOutcome {
            category: category.to_string(),
            instance: instance.to_string(),
            view: view.to_string(),
            truth,
            top,
            probability,
            novelty: belief.novelty,
            unknown: belief.is_unknown(),
        }
    }

    /// In-class, not unknown, and the most probable class is the truth.
    pub fn right(&self) -> bool {
        !self.unknown && Some(self.top) == self.truth
    }

    /// The most probable class is the truth, whatever the novelty says.
    pub fn top_right(&self) -> bool {
        Some(self.top) == self.truth
    }

    /// The view as the novelty trade scores it; `None` without a novelty figure.
    pub fn scored(&self) -> Option<ScoredView> {
        Some(ScoredView {
            instance: self.instance.clone(),
            in_class: self.truth.is_some(),
            novelty: self.novelty?,
            top_right: self.top_right(),
        })
    }

    /// What the view was called: a class name or [`UNKNOWN`].
    pub fn called<'a>(&self, classes: &'a [String]) -> &'a str {
        if self.unknown {
            UNKNOWN
        } else {
            &classes[self.top]
        }
    }
}

/// How one instance fared over its views.
#[derive(Clone, Debug, Serialize)]
pub struct InstanceScore {
    /// Instance id.
    pub instance: String,
    /// Its category.
    pub category: String,
    /// Whether its category is a class of the model.
    pub in_class: bool,
    /// Its views.
    pub views: usize,
    /// Views right (in-class only; 0 otherwise).
    pub right: usize,
    /// Views whose most probable class is the truth, ignoring novelty.
    pub top_right: usize,
    /// Views called unknown.
    pub unknown: usize,
    /// What its views were called (class name or "unknown") and how often, most frequent first.
    pub called: Vec<(String, usize)>,
}

/// The rates of one class's instances.
#[derive(Clone, Debug, Serialize)]
pub struct ClassScore {
    /// Class name.
    pub class: String,
    /// Its instances in the set.
    pub instances: usize,
    /// Their views.
    pub views: usize,
    /// Right, not unknown (mean over instances, cluster-bootstrap interval).
    pub accuracy: Interval,
    /// Most probable class right, ignoring novelty.
    pub top_class_accuracy: Interval,
    /// Called unknown.
    pub unknown_rate: Interval,
}

/// The rates of the out-of-class instances.
#[derive(Clone, Debug, Serialize)]
pub struct OutOfClassScore {
    /// Out-of-class instances.
    pub instances: usize,
    /// Their views.
    pub views: usize,
    /// Share called unknown (the target is all of them).
    pub called_unknown: Interval,
}

/// Everything `eval recognition` reports.
#[derive(Clone, Debug, Serialize)]
pub struct Scorecard {
    /// The model's classes.
    pub classes: Vec<String>,
    /// Seed of the bootstrap.
    pub seed: u64,
    /// Bootstrap resamples.
    pub resamples: usize,
    /// Interval level.
    pub level: f64,
    /// All in-class instances together.
    pub in_class: ClassScore,
    /// Per class present in the set, in the model's class order.
    pub per_class: Vec<ClassScore>,
    /// The out-of-class instances (`None`: the set has none).
    pub out_of_class: Option<OutOfClassScore>,
    /// Per instance, in-class first, then by category and id.
    pub instances: Vec<InstanceScore>,
    /// How far the novelty figure separates the out-of-class views from the in-class ones
    /// and what moving its threshold would trade ([`novelty_trade`]; `None` without a
    /// novelty figure or without views of both kinds).
    pub novelty_trade: Option<NoveltyTrade>,
}

/// Per-instance tallies, in first-seen order.
fn tally(views: &[ViewOutcome], classes: &[String]) -> Vec<InstanceScore> {
    let mut order: Vec<String> = Vec::new();
    let mut by: BTreeMap<String, (InstanceScore, BTreeMap<String, usize>)> = BTreeMap::new();
    for v in views {
        let (s, called) = by.entry(v.instance.clone()).or_insert_with(|| {
            order.push(v.instance.clone());
            (
                InstanceScore {
                    instance: v.instance.clone(),
                    category: v.category.clone(),
                    in_class: v.truth.is_some(),
                    views: 0,
                    right: 0,
                    top_right: 0,
                    unknown: 0,
                    called: Vec::new(),
                },
                BTreeMap::new(),
            )
        });
        s.views += 1;
        s.right += usize::from(v.right());
        s.top_right += usize::from(v.top_right());
        s.unknown += usize::from(v.unknown);
        *called.entry(v.called(classes).to_string()).or_default() += 1;
    }
    order
        .into_iter()
        .map(|id| {
            let (mut s, called) = by.remove(&id).expect("tallied");
            let mut called: Vec<(String, usize)> = called.into_iter().collect();
            called.sort_by(|a, b| b.1.cmp(&a.1).then_with(|| a.0.cmp(&b.0)));
            s.called = called;
            s
        })
        .collect()
}

/// Rates of a group of instances; `stream` separates the random streams of the groups so that
/// each group's interval does not depend on which other groups were scored.
fn class_score(
    name: &str,
    group: &[&InstanceScore],
    resamples: usize,
    level: f64,
    seed: u64,
) -> ClassScore {
    let rate = |count: fn(&InstanceScore) -> usize, k: u64| {
        let rates: Vec<f64> = group
            .iter()
            .map(|s| count(s) as f64 / s.views as f64)
            .collect();
        cluster_bootstrap(&rates, resamples, level, stream(seed, name, k))
    };
    ClassScore {
        class: name.to_string(),
        instances: group.len(),
        views: group.iter().map(|s| s.views).sum(),
        accuracy: rate(|s| s.right, 0),
        top_class_accuracy: rate(|s| s.top_right, 1),
        unknown_rate: rate(|s| s.unknown, 2),
    }
}

/// A seed for the statistic `k` of group `name`, derived from the run's seed (FNV-1a of the
/// name, so that it does not change between builds).
fn stream(seed: u64, name: &str, k: u64) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in name.bytes().chain(k.to_le_bytes()) {
        h = (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
    }
    seed ^ h
}

/// Score classified views against their categories (see the module documentation).
pub fn score(
    views: &[ViewOutcome],
    classes: &[String],
    resamples: usize,
    level: f64,
    seed: u64,
) -> Scorecard {
    let mut instances = tally(views, classes);
    instances.sort_by(|a, b| {
        b.in_class
            .cmp(&a.in_class)
            .then_with(|| a.category.cmp(&b.category))
            .then_with(|| a.instance.cmp(&b.instance))
    });
    let in_class: Vec<&InstanceScore> = instances.iter().filter(|s| s.in_class).collect();
    let per_class = classes
        .iter()
        .filter_map(|c| {
            let group: Vec<&InstanceScore> = in_class
                .iter()
                .copied()
                .filter(|s| &s.category == c)
                .collect();
            (!group.is_empty()).then(|| class_score(c, &group, resamples, level, seed))
        })
        .collect();
    let out: Vec<&InstanceScore> = instances.iter().filter(|s| !s.in_class).collect();
    let out_of_class = (!out.is_empty()).then(|| {
        let rates: Vec<f64> = out
            .iter()
            .map(|s| s.unknown as f64 / s.views as f64)
            .collect();
        OutOfClassScore {
            instances: out.len(),
            views: out.iter().map(|s| s.views).sum(),
            called_unknown: cluster_bootstrap(
                &rates,
                resamples,
                level,
                stream(seed, "out-of-class", 0),
            ),
        }
    });
    Scorecard {
        classes: classes.to_vec(),
        seed,
        resamples,
        level,
        in_class: class_score("all in-class", &in_class, resamples, level, seed),
        per_class,
        out_of_class,
        instances,
        novelty_trade: trade(views, resamples, level, stream(seed, "novelty trade", 0)),
    }
}

/// The novelty trade of `views`, when every view has a novelty figure.
fn trade(views: &[ViewOutcome], resamples: usize, level: f64, seed: u64) -> Option<NoveltyTrade> {
    let scored: Option<Vec<ScoredView>> = views.iter().map(ViewOutcome::scored).collect();
    novelty_trade::trade(&scored?, resamples, level, seed)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn classes() -> Vec<String> {
        vec!["mug".into(), "bowl".into()]
    }

    /// `n` views of `instance` (class `truth`), the first `right` of them called the truth, the
    /// rest the other class; `unknown` of the wrong ones called unknown.
    fn views(
        instance: &str,
        truth: Option<usize>,
        n: usize,
        right: usize,
        unknown: usize,
    ) -> Vec<ViewOutcome> {
        let category = match truth {
            Some(0) => "mug",
            Some(_) => "bowl",
            None => "other",
        };
        (0..n)
            .map(|i| {
                let t = truth.unwrap_or(0);
                let top = if i < right { t } else { 1 - t };
                let mut p = vec![0.2, 0.2];
                p[top] = 0.8;
                let novelty = Some(if i >= n - unknown { 2.0 } else { 0.5 });
                let b = Belief::new(p, None).with_novelty(novelty);
                ViewOutcome::new(category, instance, &format!("v{i}"), truth, &b)
            })
            .collect()
    }

    #[test]
    fn all_right_or_all_wrong_collapses_the_interval() {
        let mut v = Vec::new();
        for k in 0..6 {
            v.extend(views(&format!("m{k}"), Some(0), 3 + k, 3 + k, 0));
        }
        let s = score(&v, &classes(), 500, 0.95, 1);
        let a = &s.per_class[0].accuracy;
        assert_eq!((a.mean, a.lo, a.hi, a.n), (1.0, 1.0, 1.0, 6));
        assert_eq!(s.per_class[0].unknown_rate.hi, 0.0);
        let mut w = Vec::new();
        for k in 0..4 {
            w.extend(views(&format!("b{k}"), Some(1), 5, 0, 5));
        }
        let s = score(&w, &classes(), 500, 0.95, 1);
        let b = &s.per_class[0];
        assert_eq!(b.class, "bowl");
        assert_eq!((b.accuracy.lo, b.accuracy.hi), (0.0, 0.0));
        assert_eq!((b.unknown_rate.lo, b.unknown_rate.hi), (1.0, 1.0));
        assert!(s.out_of_class.is_none());
    }

    #[test]
    fn instances_not_views_are_the_samples() {
        // 10 of 20 instances entirely right: the bootstrap of the mean over instances is
        // Binomial(20, 0.5) / 20, whose 2.5% and 97.5% quantiles are 0.30 and 0.70.
        let build = |views_of: &dyn Fn(usize) -> usize| {
            let mut v = Vec::new();
            for k in 0..20 {
                let n = views_of(k);
                v.extend(views(
                    &format!("i{k:02}"),
                    Some(0),
                    n,
                    if k < 10 { n } else { 0 },
                    0,
                ));
            }
            score(&v, &classes(), 4000, 0.95, 7)
        };
        let even = build(&|_| 4);
        let a = even.in_class.accuracy;
        assert_eq!(a.mean, 0.5);
        assert!((a.lo - 0.30).abs() <= 0.05 + 1e-12, "{a}");
        assert!((a.hi - 0.70).abs() <= 0.05 + 1e-12, "{a}");
        // The right instances get many more views: a view-weighted rate would move to 0.9;
        // the instance mean and its interval do not move at all.
        let skewed = build(&|k| if k < 10 { 36 } else { 4 });
        assert_eq!(skewed.in_class.accuracy, a);
        assert_eq!(skewed.in_class.views, 10 * 36 + 10 * 4);
        // A Wilson interval over the 80 views would be far narrower than over 20 instances.
        let w = gpsort_sort::stats::wilson(40, 80, 0.95);
        assert!(a.hi - a.lo > w.hi - w.lo);
    }

    #[test]
    fn the_seed_decides_the_interval_and_is_reported() {
        let mut v = Vec::new();
        for k in 0..8 {
            v.extend(views(&format!("i{k}"), Some(0), 3, k % 4, 0));
        }
        let a = score(&v, &classes(), 300, 0.95, 11);
        let b = score(&v, &classes(), 300, 0.95, 11);
        let c = score(&v, &classes(), 300, 0.95, 12);
        assert_eq!(a.in_class.accuracy, b.in_class.accuracy);
        assert_eq!(a.seed, 11);
        assert_eq!(a.in_class.accuracy.mean, c.in_class.accuracy.mean);
        assert!(a.in_class.accuracy.lo <= a.in_class.accuracy.mean);
        assert!(a.in_class.accuracy.hi >= a.in_class.accuracy.mean);
    }

    #[test]
    fn unknown_and_out_of_class_views_are_counted_apart() {
        let mut v = views("mug/a", Some(0), 4, 2, 1); // 2 right, 1 wrong, 1 unknown
        v.extend(views("other/x", None, 2, 0, 2)); // both unknown
        v.extend(views("other/y", None, 2, 0, 0)); // both called bowl
        let s = score(&v, &classes(), 200, 0.95, 3);
        assert_eq!(s.per_class.len(), 1);
        let m = &s.per_class[0];
        assert_eq!((m.accuracy.mean, m.unknown_rate.mean), (0.5, 0.25));
        assert_eq!(m.top_class_accuracy.mean, 0.5);
        let o = s.out_of_class.as_ref().unwrap();
        assert_eq!((o.instances, o.views, o.called_unknown.mean), (2, 4, 0.5));
        let names: Vec<&str> = s.instances.iter().map(|i| i.instance.as_str()).collect();
        assert_eq!(names, ["mug/a", "other/x", "other/y"]);
        assert_eq!(s.instances[0].called[0], ("mug".to_string(), 2));
        assert_eq!(s.instances[1].called, [("unknown".to_string(), 2)]);
        assert_eq!(s.instances[2].called, [("bowl".to_string(), 2)]);
        assert_eq!(s.instances[1].right, 0);
        // At the threshold in use (factor 1) the trade's row is the card's own figures.
        let t = s.novelty_trade.as_ref().unwrap();
        assert_eq!((t.in_class_instances, t.out_of_class_instances), (1, 2));
        let one = t.rows.iter().find(|r| r.factor == 1.0).unwrap();
        assert!((one.in_class_right - s.in_class.accuracy.mean).abs() < 1e-12);
        assert!((one.in_class_unknown - s.in_class.unknown_rate.mean).abs() < 1e-12);
        assert!((one.out_of_class_unknown - o.called_unknown.mean).abs() < 1e-12);
        // Without views of both kinds there is no trade.
        assert!(
            score(&v[..4], &classes(), 200, 0.95, 3)
                .novelty_trade
                .is_none()
        );
    }

    #[test]
    fn degenerate_groups_have_defined_intervals() {
        assert!(cluster_bootstrap(&[], 100, 0.95, 0).mean.is_nan());
        let one = cluster_bootstrap(&[0.25], 100, 0.95, 0);
        assert_eq!((one.lo, one.mean, one.hi), (0.25, 0.25, 0.25));
    }
}
