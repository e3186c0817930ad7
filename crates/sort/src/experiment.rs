//! The sorting experiment: every policy on the same seeded scenes, summarised with confidence
//! intervals (the paper's Table I, on hundreds of scenes instead of two).

use rayon::prelude::*;
use serde::Serialize;

use crate::episode::{self, EpisodeConfig, Outcome};
use crate::perception::BoxError;
use crate::stats::{Interval, mean_ci, paired_diff_ci, wilson};
use crate::{Perception, Policy, Table, run_episode};

/// One policy's results over all scenes of a condition, in scene order.
#[derive(Clone, Debug, Serialize)]
pub struct PolicyRuns {
    /// Policy name with parameters.
    pub policy: String,
    /// Scene seeds, in order.
    pub seeds: Vec<u64>,
    /// Outcome per scene.
    pub outcomes: Vec<Outcome>,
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
/// after each episode (for progress bars and logs).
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
    let jobs: Vec<(u64, usize)> = seeds
        .iter()
        .flat_map(|&s| (0..policies.len()).map(move |p| (s, p)))
        .collect();
    let outcomes: Vec<Result<Outcome, Error>> = jobs
        .par_iter()
        .map(|&(seed, p)| {
            let policy = &policies[p];
            let (mut table, mut perception) =
                make(seed).map_err(|source| Error::Scene { seed, source })?;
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
            Ok(ep.outcome)
        })
        .collect();
    let mut runs: Vec<PolicyRuns> = policies
        .iter()
        .map(|p| PolicyRuns {
            policy: p.kind.to_string(),
            seeds: Vec::new(),
            outcomes: Vec::new(),
        })
        .collect();
    for (&(seed, p), outcome) in jobs.iter().zip(outcomes) {
        runs[p].seeds.push(seed);
        runs[p].outcomes.push(outcome?);
    }
    Ok(runs)
}

/// One row of the Table-I style summary.
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    /// Policy name.
    pub policy: String,
    /// Fraction of objects correctly binned, mean over scenes with a 95% t interval.
    pub correct: Interval,
    /// Correctly binned over all scenes pooled, with a Wilson interval.
    pub correct_pooled: Interval,
    /// Actions (picks + moves) per object.
    pub actions_per_object: Interval,
    /// Observations per object.
    pub observations_per_object: Interval,
    /// Per class: pooled fraction correctly binned with a Wilson interval.
    pub per_class: Vec<Interval>,
    /// Objects in all scenes.
    pub objects: usize,
    /// Objects correctly binned in all scenes.
    pub correct_objects: usize,
}

/// Summarise one policy's runs.
pub fn summarise(runs: &PolicyRuns) -> Summary {
    let per_scene = |f: &dyn Fn(&Outcome) -> f64| -> Vec<f64> {
        runs.outcomes
            .iter()
            .filter(|o| o.objects > 0)
            .map(f)
            .collect()
    };
    let frac = per_scene(&|o| o.correct as f64 / o.objects as f64);
    let actions = per_scene(&|o| (o.picks + o.moves) as f64 / o.objects as f64);
    let obs = per_scene(&|o| o.observations as f64 / o.objects as f64);
    let objects: usize = runs.outcomes.iter().map(|o| o.objects).sum();
    let correct: usize = runs.outcomes.iter().map(|o| o.correct).sum();
    let classes = runs.outcomes.first().map_or(0, |o| o.per_class.len());
    let per_class = (0..classes)
        .map(|c| {
            let (n, k) = runs.outcomes.iter().fold((0, 0), |(n, k), o| {
                (n + o.per_class[c].0, k + o.per_class[c].1)
            });
            wilson(k, n, 0.95)
        })
        .collect();
    // A fraction's interval is clipped to [0, 1] (the t interval is not, with few scenes).
    let mut correct_ci = mean_ci(&frac, 0.95);
    correct_ci.lo = correct_ci.lo.max(0.0);
    correct_ci.hi = correct_ci.hi.min(1.0);
    Summary {
        policy: runs.policy.clone(),
        correct: correct_ci,
        correct_pooled: wilson(correct, objects, 0.95),
        actions_per_object: mean_ci(&actions, 0.95),
        observations_per_object: mean_ci(&obs, 0.95),
        per_class,
        objects,
        correct_objects: correct,
    }
}

/// The paired difference in per-scene fraction correct, `a − b`, with a 95% interval. Both runs
/// must cover the same seeds in the same order.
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
