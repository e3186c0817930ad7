//! The sorting experiment: every policy on the same seeded scenes, summarised with confidence
//! intervals (the paper's Table I, on hundreds of scenes instead of two).
//!
//! The same instance appears in many scenes, and an instance that looks like another class is
//! binned wrongly in most of them: its objects are one sample, not independent draws. So the
//! rates and actions per object are pooled over all objects with a percentile **cluster
//! bootstrap** over instances ([`crate::stats::cluster_bootstrap_ratio`], the machinery of
//! the recognition scorecard), seeded, the seed recorded in the [`Summary`].

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::Serialize;

use crate::episode::{self, Episode, EpisodeConfig, Outcome};
use crate::perception::BoxError;
use crate::stats::{DEFAULT_RESAMPLES, Interval, cluster_bootstrap_ratio, mean_ci};
use crate::table::{ObjectKey, Reply};
use crate::{Bin, Decision, Perception, Policy, Table, run_episode};

/// Seed of the summaries' cluster bootstrap unless told otherwise.
pub const BOOTSTRAP_SEED: u64 = 2016;

/// One policy's results over all scenes of a condition, in scene order.
#[derive(Clone, Debug, Serialize)]
pub struct PolicyRuns {
    /// Policy name with parameters.
    pub policy: String,
    /// Scene seeds, in order.
    pub seeds: Vec<u64>,
    /// Outcome per scene.
    pub outcomes: Vec<Outcome>,
    /// Per scene, what became of each object on the table at the start.
    pub objects: Vec<Vec<ObjectResult>>,
}

/// What became of one object of a scene, for intervals by instance.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ObjectResult {
    /// The object, as the table names it.
    pub key: ObjectKey,
    /// Its instance: the cluster of the bootstrap. Objects whose instance the table does not
    /// say are each their own ("scene/key").
    pub instance: String,
    /// Its true class (`None`: not of a trained class).
    pub truth: Option<usize>,
    /// Whether it ended in its right bin.
    pub correct: bool,
    /// Actions spent on it: those acted on it, plus an equal share of the scene's actions on
    /// nothing (phantom segments), so that a scene's objects carry all its actions.
    pub actions: f64,
}

/// A failure while running an experiment.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A scene could not be built.
    #[error("scene {seed}: {source}")]
    Scene {
        /// Its seed.
        seed: u64,
        /// Why.
        #[source]
        source: BoxError,
    },
    /// An episode failed.
    #[error("scene {seed}, policy {policy}: {source}")]
    Episode {
        /// Scene seed.
        seed: u64,
        /// Policy name.
        policy: String,
        /// Why.
        #[source]
        source: episode::Error,
    },
}

/// Run every policy on the scene of every seed. `make(seed)` builds a fresh table and
/// perception for that scene, so each policy starts from the same table. `on_episode` is called
/// after each episode (for progress bars and logs). Each object is its own cluster in the
/// summaries' intervals; [`run_by_instance`] names their instances.
///
/// Episodes run in parallel on rayon's pool: each is a pure function of its seed and policy,
/// so the results (returned in seed order) do not depend on the number of threads.
pub fn run<T: Table, P: Perception>(
    seeds: &[u64],
    policies: &[Policy],
    config: &EpisodeConfig,
    make: impl Fn(u64) -> Result<(T, P), BoxError> + Sync,
    on_episode: impl Fn(&episode::Episode) + Sync,
) -> Result<Vec<PolicyRuns>, Error> {
    run_by_instance(seeds, policies, config, make, |_, _| None, on_episode)
}

/// [`run`], with `instance(table, object)` naming each object's instance (read before the
/// episode starts), so that the summaries' intervals treat the objects of one instance as one
/// sample.
pub fn run_by_instance<T: Table, P: Perception>(
    seeds: &[u64],
    policies: &[Policy],
    config: &EpisodeConfig,
    make: impl Fn(u64) -> Result<(T, P), BoxError> + Sync,
    instance: impl Fn(&T, ObjectKey) -> Option<String> + Sync,
    on_episode: impl Fn(&episode::Episode) + Sync,
) -> Result<Vec<PolicyRuns>, Error> {
    let jobs: Vec<(u64, usize)> = seeds
        .iter()
        .flat_map(|&s| (0..policies.len()).map(move |p| (s, p)))
        .collect();
    let results: Vec<Result<(Outcome, Vec<ObjectResult>), Error>> = jobs
        .par_iter()
        .map(|&(seed, p)| {
            let policy = &policies[p];
            let (mut table, mut perception) =
                make(seed).map_err(|source| Error::Scene { seed, source })?;
            let initial: Vec<(ObjectKey, String, Option<usize>)> = table
                .objects_on_table()
                .unwrap_or_default()
                .into_iter()
                .map(|k| {
                    let name = instance(&table, k).unwrap_or_else(|| format!("{seed}/{k}"));
                    (k, name, table.truth(k))
                })
                .collect();
            let cfg = EpisodeConfig {
                seed,
                ..config.clone()
            };
            let ep = run_episode(&mut table, &mut perception, policy, &cfg).map_err(|source| {
                Error::Episode {
                    seed,
                    policy: policy.kind.to_string(),
                    source,
                }
            })?;
            on_episode(&ep);
            let objects = object_results(&ep, &initial);
            Ok((ep.outcome, objects))
        })
        .collect();
    let mut runs: Vec<PolicyRuns> = policies
        .iter()
        .map(|p| PolicyRuns {
            policy: p.kind.to_string(),
            seeds: Vec::new(),
            outcomes: Vec::new(),
            objects: Vec::new(),
        })
        .collect();
    for (&(seed, p), result) in jobs.iter().zip(results) {
        let (outcome, objects) = result?;
        runs[p].seeds.push(seed);
        runs[p].outcomes.push(outcome);
        runs[p].objects.push(objects);
    }
    Ok(runs)
}

/// What became of each object of `initial` (key, instance, truth) in `episode`, from its log:
/// the actions taken on it and whether the bin it went to was right.
pub fn object_results(
    episode: &Episode,
    initial: &[(ObjectKey, String, Option<usize>)],
) -> Vec<ObjectResult> {
    let classes = episode.outcome.per_class.len();
    let mut results: Vec<ObjectResult> = initial
        .iter()
        .map(|(key, instance, truth)| ObjectResult {
            key: *key,
            instance: instance.clone(),
            truth: truth.filter(|&c| c < classes),
            correct: false,
            actions: 0.0,
        })
        .collect();
    let mut on_nothing = 0usize;
    for step in &episode.steps {
        let (counted, bin) = match &step.decision {
            Decision::Stop => continue,
            // A pick the goal left (`Reply::Left`) was never made; every move is counted.
            Decision::Bin { bin, .. } => (step.reply != Some(Reply::Left), Some(*bin)),
            Decision::Move { .. } => (true, None),
        };
        let target = step
            .acted_on
            .and_then(|(k, _)| results.iter_mut().find(|r| r.key == k));
        match target {
            Some(r) => {
                if counted {
                    r.actions += 1.0;
                }
                let binned = matches!(step.reply, Some(Reply::Done { .. } | Reply::NoSpace));
                if let (Some(bin), true) = (bin, binned) {
                    r.correct = right_bin(r.truth, bin);
                }
            }
            None if counted => on_nothing += 1,
            None => {}
        }
    }
    debug_assert!(
        !episode.outcome.scored
            || results.is_empty()
            || results.iter().filter(|r| r.correct).count() == episode.outcome.correct,
        "the log's verdicts agree with the episode's score"
    );
    if !results.is_empty() {
        let share = on_nothing as f64 / results.len() as f64;
        for r in &mut results {
            r.actions += share;
        }
    }
    results
}

/// The episode's own verdict: a trained class to its bin, anything else to the unknown bin.
fn right_bin(truth: Option<usize>, bin: Bin) -> bool {
    match (truth, bin) {
        (Some(c), Bin::Class(b)) => c == b,
        (None, Bin::Unknown) => true,
        _ => false,
    }
}

/// One row of the Table-I style summary.
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    /// Policy name.
    pub policy: String,
    /// Fraction of all objects correctly binned, with a 95% cluster-bootstrap interval over
    /// instances.
    pub correct: Interval,
    /// Actions (picks + moves) per object, all objects pooled, with a 95% cluster-bootstrap
    /// interval over instances.
    pub actions_per_object: Interval,
    /// Observations per object, mean over scenes with a 95% t interval (an observation sees
    /// the whole table: it belongs to a scene, not to an object).
    pub observations_per_object: Interval,
    /// Actions the hand tried and could not carry out, per object (pooled, no interval).
    pub failed_per_object: f64,
    /// Per class: the fraction of its objects correctly binned, cluster-bootstrap interval
    /// over the class's instances.
    pub per_class: Vec<Interval>,
    /// Objects in all scenes.
    pub objects: usize,
    /// Objects correctly binned in all scenes.
    pub correct_objects: usize,
    /// Instances (clusters of the bootstrap) behind the intervals.
    pub instances: usize,
    /// Seed of the bootstrap.
    pub bootstrap_seed: u64,
    /// Its resamples.
    pub resamples: usize,
}

/// Summarise one policy's runs, the bootstrap seeded with [`BOOTSTRAP_SEED`].
pub fn summarise(runs: &PolicyRuns) -> Summary {
    summarise_with(runs, BOOTSTRAP_SEED, DEFAULT_RESAMPLES)
}

/// Summarise one policy's runs with a cluster bootstrap of `resamples` drawn with `seed`.
pub fn summarise_with(runs: &PolicyRuns, seed: u64, resamples: usize) -> Summary {
    let obs: Vec<f64> = runs
        .outcomes
        .iter()
        .filter(|o| o.objects > 0)
        .map(|o| o.observations as f64 / o.objects as f64)
        .collect();
    let objects: usize = runs.outcomes.iter().map(|o| o.objects).sum();
    let correct: usize = runs.outcomes.iter().map(|o| o.correct).sum();
    let failed: usize = runs.outcomes.iter().map(|o| o.failed).sum();
    let all: Vec<&ObjectResult> = runs.objects.iter().flatten().collect();
    let clusters = by_instance(&all);
    let ratio = |num: &dyn Fn(&Cluster) -> f64, group: &[&Cluster], stream: u64| {
        let n: Vec<f64> = group.iter().map(|c| num(c)).collect();
        let d: Vec<f64> = group.iter().map(|c| c.objects).collect();
        cluster_bootstrap_ratio(&n, &d, resamples, 0.95, seed ^ stream)
    };
    let everyone: Vec<&Cluster> = clusters.iter().collect();
    let classes = runs.outcomes.first().map_or(0, |o| o.per_class.len());
    let per_class = (0..classes)
        .map(|c| {
            let group: Vec<&Cluster> = clusters.iter().filter(|k| k.truth == Some(c)).collect();
            ratio(&|k| k.correct, &group, 3 + c as u64)
        })
        .collect();
    Summary {
        policy: runs.policy.clone(),
        correct: ratio(&|k| k.correct, &everyone, 1),
        actions_per_object: ratio(&|k| k.actions, &everyone, 2),
        observations_per_object: mean_ci(&obs, 0.95),
        failed_per_object: failed as f64 / objects.max(1) as f64,
        per_class,
        objects,
        correct_objects: correct,
        instances: clusters.len(),
        bootstrap_seed: seed,
        resamples,
    }
}

/// One instance's objects over all scenes.
struct Cluster {
    truth: Option<usize>,
    objects: f64,
    correct: f64,
    actions: f64,
}

/// The objects grouped by instance, in order of first appearance (so the bootstrap's draws do
/// not depend on a hash order).
fn by_instance(objects: &[&ObjectResult]) -> Vec<Cluster> {
    let mut index: std::collections::HashMap<&str, usize> = std::collections::HashMap::new();
    let mut clusters: Vec<Cluster> = Vec::new();
    for o in objects {
        let i = *index.entry(&o.instance).or_insert_with(|| {
            clusters.push(Cluster {
                truth: o.truth,
                objects: 0.0,
                correct: 0.0,
                actions: 0.0,
            });
            clusters.len() - 1
        });
        let c = &mut clusters[i];
        c.objects += 1.0;
        c.correct += f64::from(u8::from(o.correct));
        c.actions += o.actions;
    }
    clusters
}

/// The difference in the share of objects binned right, `a − b`, on the same scenes, with a 95%
/// percentile interval from a *pigeonhole* bootstrap (Owen, 2007): an object's outcome depends
/// on its scene (the heap it was in) and on its instance (how it looks), so scenes and
/// instances are both resampled, independently, and each object weighs the product of its
/// scene's and its instance's draws. Seeded with [`BOOTSTRAP_SEED`]. Both runs must cover the
/// same seeds in the same order; objects are paired by scene and key.
pub fn compare(a: &PolicyRuns, b: &PolicyRuns) -> Interval {
    compare_with(a, b, BOOTSTRAP_SEED, DEFAULT_RESAMPLES)
}

/// [`compare`] with a bootstrap of `resamples` drawn with `seed`.
pub fn compare_with(a: &PolicyRuns, b: &PolicyRuns, seed: u64, resamples: usize) -> Interval {
    assert_eq!(a.seeds, b.seeds, "compare runs on the same scenes");
    // (scene, instance, a's correct − b's) per object present in both.
    let mut instances: Vec<&str> = Vec::new();
    let mut objects: Vec<(usize, usize, f64)> = Vec::new();
    for (s, (oa, ob)) in a.objects.iter().zip(&b.objects).enumerate() {
        for x in oa {
            let Some(y) = ob.iter().find(|y| y.key == x.key) else {
                continue;
            };
            let i = match instances.iter().position(|n| *n == x.instance) {
                Some(i) => i,
                None => {
                    instances.push(&x.instance);
                    instances.len() - 1
                }
            };
            let d = f64::from(u8::from(x.correct)) - f64::from(u8::from(y.correct));
            objects.push((s, i, d));
        }
    }
    let scenes = a.objects.len();
    let n = objects.len();
    let mean = objects.iter().map(|o| o.2).sum::<f64>() / n.max(1) as f64;
    let interval = |lo, hi| Interval {
        mean,
        lo,
        hi,
        n: instances.len(),
    };
    if n == 0 {
        return Interval {
            mean: f64::NAN,
            lo: f64::NAN,
            hi: f64::NAN,
            n: 0,
        };
    }
    if resamples == 0 || (scenes < 2 && instances.len() < 2) {
        return interval(mean, mean);
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ DIFFERENCE_STREAM);
    let draw = |k: usize, rng: &mut ChaCha8Rng| -> Vec<f64> {
        let mut w = vec![0.0; k];
        for _ in 0..k {
            w[rng.random_range(0..k)] += 1.0;
        }
        w
    };
    let mut means: Vec<f64> = (0..resamples)
        .map(|_| {
            let ws = draw(scenes, &mut rng);
            let wi = draw(instances.len(), &mut rng);
            let (num, den) = objects.iter().fold((0.0, 0.0), |(num, den), &(s, i, d)| {
                let w = ws[s] * wi[i];
                (num + w * d, den + w)
            });
            // A draw that keeps no object has no difference: count it as the estimate.
            if den > 0.0 { num / den } else { mean }
        })
        .collect();
    means.sort_by(f64::total_cmp);
    let at = |q: f64| means[((q * resamples as f64).ceil() as usize).clamp(1, resamples) - 1];
    interval(at(0.025).min(mean), at(0.975).max(mean))
}

/// Mixed into the bootstrap seed for differences, apart from the summaries' streams.
const DIFFERENCE_STREAM: u64 = 0xd1ff;

/// The header of [`episodes_csv`].
pub const EPISODES_HEADER: &str = "condition,hand,classifier,policy,seed,objects,correct,wrong,unknown,left,picks,moves,observations,failed";

/// One line per episode of each run, labelled by its condition, hand and classifier: the
/// experiment's `episodes.csv` (header [`EPISODES_HEADER`]).
pub fn episodes_csv<'a>(
    runs: impl IntoIterator<Item = (&'a str, &'a str, &'a str, &'a PolicyRuns)>,
) -> String {
    let mut csv = format!("{EPISODES_HEADER}\n");
    for (condition, hand, classifier, r) in runs {
        for (seed, o) in r.seeds.iter().zip(&r.outcomes) {
            csv.push_str(&format!(
                "{condition},{hand},{classifier},{},{seed},{},{},{},{},{},{},{},{},{}\n",
                r.policy,
                o.objects,
                o.correct,
                o.wrong,
                o.unknown,
                o.left,
                o.picks,
                o.moves,
                o.observations,
                o.failed
            ));
        }
    }
    csv
}

/// The paired differences worth printing for one condition's runs: GP-IPM − random (the
/// paper's), then every other policy − GP-IPM, each on the same scenes ([`compare`]). Each is
/// `(a, b, a − b)` by policy name; policies that did not run are left out.
pub fn comparisons(runs: &[PolicyRuns]) -> Vec<(String, String, Interval)> {
    let gp_ipm = runs.iter().find(|r| r.policy.starts_with("gp-ipm"));
    let random = runs.iter().find(|r| r.policy == "random");
    let mut out = Vec::new();
    if let (Some(a), Some(b)) = (gp_ipm, random) {
        out.push((a.policy.clone(), b.policy.clone(), compare(a, b)));
    }
    if let Some(base) = gp_ipm {
        for r in runs
            .iter()
            .filter(|r| !r.policy.starts_with("gp-ipm") && r.policy != "random")
        {
            out.push((r.policy.clone(), base.policy.clone(), compare(r, base)));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Runs of one policy on two scenes: `right[s][k]` says whether object `k` of scene `s`
    /// (of instance `instances[k]`) ended in its bin.
    fn runs(policy: &str, instances: &[&str], right: &[Vec<bool>]) -> PolicyRuns {
        PolicyRuns {
            policy: policy.into(),
            seeds: (0..right.len() as u64).collect(),
            outcomes: Vec::new(),
            objects: right
                .iter()
                .map(|scene| {
                    scene
                        .iter()
                        .enumerate()
                        .map(|(k, &correct)| ObjectResult {
                            key: k as ObjectKey,
                            instance: instances[k].into(),
                            truth: Some(0),
                            correct,
                            actions: 1.0,
                        })
                        .collect()
                })
                .collect(),
        }
    }

    #[test]
    fn the_comparisons_are_gp_ipm_against_random_then_the_others_against_gp_ipm() {
        let inst = ["i0", "i1"];
        let scenes = vec![vec![true, false]; 2];
        let all = [
            runs("random", &inst, &scenes),
            runs("gp-ipm:0.9", &inst, &vec![vec![true, true]; 2]),
            runs("isolate:0.8", &inst, &scenes),
        ];
        let c = comparisons(&all);
        let names: Vec<(&str, &str)> = c.iter().map(|(a, b, _)| (a.as_str(), b.as_str())).collect();
        assert_eq!(
            names,
            [("gp-ipm:0.9", "random"), ("isolate:0.8", "gp-ipm:0.9")]
        );
        assert_eq!((c[0].2.mean, c[1].2.mean), (0.5, -0.5));
        // Without GP-IPM there is nothing to compare with.
        assert!(comparisons(&all[..1]).is_empty());
    }

    #[test]
    fn the_episode_csv_has_a_line_per_scene_under_its_header() {
        let mut r = runs("random", &["i0"], &[vec![true], vec![false]]);
        r.outcomes = vec![
            Outcome {
                objects: 1,
                correct: 1,
                picks: 1,
                observations: 2,
                ..Outcome::default()
            },
            Outcome {
                objects: 1,
                wrong: 1,
                picks: 1,
                failed: 1,
                ..Outcome::default()
            },
        ];
        let csv = episodes_csv([("cluttered", "oracle", "GP", &r)]);
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(lines[0], EPISODES_HEADER);
        assert_eq!(lines[1], "cluttered,oracle,GP,random,0,1,1,0,0,0,1,0,2,0");
        assert_eq!(lines[2], "cluttered,oracle,GP,random,1,1,0,1,0,0,1,0,0,1");
        assert_eq!(lines.len(), 3);
    }

    #[test]
    fn a_difference_is_of_pooled_shares_and_resamples_scenes_and_instances_not_objects() {
        // Eight objects of eight instances, two scenes: a right 16/16, b right 8/16.
        let many: Vec<String> = (0..8).map(|k| format!("i{k}")).collect();
        let many: Vec<&str> = many.iter().map(String::as_str).collect();
        let all = vec![vec![true; 8]; 2];
        let half = vec![[true, false].repeat(4); 2];
        let d = compare_with(&runs("a", &many, &all), &runs("b", &many, &half), 1, 500);
        assert_eq!((d.mean, d.n), (0.5, 8));
        assert!(d.lo > 0.1 && d.hi <= 1.0, "{d}");
        // The same objects from two instances only (each four times per scene): the same
        // difference, but two samples, so a far wider interval.
        let two = ["x", "y", "x", "y", "x", "y", "x", "y"];
        let d2 = compare_with(&runs("a", &two, &all), &runs("b", &two, &half), 1, 500);
        assert_eq!((d2.mean, d2.n), (0.5, 2));
        assert!(d2.hi - d2.lo > d.hi - d.lo, "{d2} vs {d}");
        // Against itself: zero, of zero width.
        let z = compare_with(&runs("a", &many, &half), &runs("a", &many, &half), 1, 500);
        assert_eq!((z.lo, z.mean, z.hi), (0.0, 0.0, 0.0));
        // Scenes that differ (a wins everything on the first, nothing on the second) widen
        // it too: the scene is resampled as well.
        let mixed = vec![vec![true; 8], vec![false; 8]];
        let none = vec![vec![false; 8]; 2];
        let s = compare_with(&runs("a", &many, &mixed), &runs("b", &many, &none), 1, 500);
        assert_eq!(s.mean, 0.5);
        assert!(s.lo <= 0.0 && s.hi >= 1.0 - 1e-12, "{s}");
    }
}
