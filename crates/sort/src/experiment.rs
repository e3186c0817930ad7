//! The sorting experiment: every policy on the same seeded scenes, summarised with confidence
//! intervals (the paper's Table I, on hundreds of scenes instead of two).
//!
//! The same instance appears in many scenes, and an instance that looks like another class is
//! binned wrongly in most of them: its objects are one sample, not independent draws. So the
//! rates and actions per object are pooled over all objects with a percentile **cluster
//! bootstrap** over instances ([`crate::scorecard::cluster_bootstrap_ratio`], the machinery of
//! the recognition scorecard), seeded, the seed recorded in the [`Summary`].

use rayon::prelude::*;
use serde::Serialize;

use crate::episode::{self, Episode, EpisodeConfig, Outcome};
use crate::perception::BoxError;
use crate::scorecard::{DEFAULT_RESAMPLES, cluster_bootstrap_ratio};
use crate::stats::{Interval, mean_ci, paired_diff_ci};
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

/// The paired difference in per-scene fraction correct, `a − b`, with a 95% t interval over
/// scenes (the pairing unit: both policies met the same table). Both runs must cover the same
/// seeds in the same order.
pub fn compare(a: &PolicyRuns, b: &PolicyRuns) -> Interval {
    assert_eq!(a.seeds, b.seeds, "compare runs on the same scenes");
    let frac = |r: &PolicyRuns| -> Vec<f64> {
        r.outcomes
            .iter()
            .map(|o| o.correct as f64 / o.objects.max(1) as f64)
            .collect()
    };
    paired_diff_ci(&frac(a), &frac(b), 0.95)
}
