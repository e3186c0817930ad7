//! Episodes on the simulated table with the oracle and the realistic hand: the oracle never
//! fails, the realistic hand's failures reach the loop as failed actions that are retried, and
//! an episode replays from its seed. Perception here is segmentation with a fixed, confident
//! belief: what is tested is the hand, not the classifier.

use std::sync::Arc;

use gpsort_cloud::Cloud;
use gpsort_compose::sim::SimTable;
use gpsort_sort::clearance::clearances;
use gpsort_sort::experiment::{self, summarise};
use gpsort_sort::perception::BoxError;
use gpsort_sort::table::Reply;
use gpsort_sort::{Belief, Detection, EpisodeConfig, Perception, Policy, run_episode};
use gpsort_world::{Arrangement, Category, Hand, ObjectModel, SceneSpec, World, procedural};

/// Segments, each called the first class with probability 0.96.
struct Segments {
    classes: Vec<String>,
}

impl Perception for Segments {
    fn classes(&self) -> &[String] {
        &self.classes
    }

    fn perceive(&mut self, cloud: &Cloud) -> Result<Vec<Detection>, BoxError> {
        let seg = gpsort_segment::segment(cloud, &gpsort_segment::Params::default())?;
        let objects: Vec<_> = seg
            .objects
            .iter()
            .filter(|o| o.indices.len() >= 150)
            .collect();
        let points: Vec<&[u32]> = objects.iter().map(|o| o.indices.as_slice()).collect();
        let clear = clearances(cloud, &points);
        let mut proba = vec![0.01; self.classes.len()];
        proba[0] = 1.0 - 0.01 * (self.classes.len() - 1) as f64;
        Ok(objects
            .iter()
            .zip(clear)
            .map(|(o, clearance)| Detection {
                pixels: o.indices.clone(),
                centroid: o.centroid,
                belief: Belief::new(proba.clone(), None),
                clearance,
            })
            .collect())
    }
}

fn classes() -> Vec<String> {
    Category::ALL.iter().map(|c| c.name().to_string()).collect()
}

fn table(seed: u64, hand: Hand) -> (SimTable, Segments) {
    let lib: Vec<Arc<ObjectModel>> = Category::ALL
        .iter()
        .flat_map(|&c| (0..2).map(move |k| Arc::new(procedural::generate(c, k).unwrap())))
        .collect();
    let spec = SceneSpec {
        objects: 10,
        arrangement: Arrangement::Cluttered,
        ..SceneSpec::default()
    };
    let (world, _) = World::new(spec, &lib, seed).unwrap();
    let camera = world.default_camera();
    (
        SimTable::new(world, camera, classes()).with_hand(hand, seed),
        Segments { classes: classes() },
    )
}

fn policy() -> Policy {
    Policy::new("gp-ipm:0.9".parse().unwrap(), classes().len())
}

fn episode(seed: u64, hand: Hand) -> gpsort_sort::Episode {
    let (mut t, mut p) = table(seed, hand);
    let cfg = EpisodeConfig {
        seed,
        ..EpisodeConfig::default()
    };
    run_episode(&mut t, &mut p, &policy(), &cfg).unwrap()
}

#[test]
fn the_oracle_hand_never_fails_and_the_realistic_one_fails_and_retries() {
    let mut failed = 0;
    for seed in 0..4 {
        let oracle = episode(seed, Hand::Oracle);
        assert_eq!(oracle.outcome.failed, 0, "the oracle never fails");
        assert!(
            oracle
                .steps
                .iter()
                .all(|s| !matches!(s.reply, Some(Reply::Failed(_)))),
            "no failed reply from the oracle"
        );
        let real = episode(seed, Hand::realistic());
        failed += real.outcome.failed;
        // A failed pick of an object still on the table is tried again.
        for (k, s) in real.steps.iter().enumerate() {
            let (Some(Reply::Failed(why)), Some((key, _))) = (&s.reply, s.acted_on) else {
                continue;
            };
            if !why.contains("missed") {
                continue;
            }
            let retried = real.steps[k + 1..]
                .iter()
                .any(|later| later.acted_on.map(|a| a.0) == Some(key));
            let binned_right_after = real.steps[k + 1..].is_empty();
            assert!(
                retried || binned_right_after || real.outcome.left > 0,
                "seed {seed}: object {key} missed at step {k} and never tried again"
            );
        }
    }
    assert!(
        failed > 0,
        "40 objects in heaps, a grasp missing at 7% or more: some fail"
    );
}

#[test]
fn realistic_episodes_replay_from_their_seed() {
    let a = episode(7, Hand::realistic());
    let b = episode(7, Hand::realistic());
    assert_eq!(format!("{:?}", a.outcome), format!("{:?}", b.outcome));
    assert_eq!(format!("{:?}", a.steps), format!("{:?}", b.steps));
}

#[test]
fn sorting_runs_score_objects_by_instance_and_agree_with_the_episodes() {
    let seeds = [1, 2, 3];
    let runs = experiment::run_by_instance(
        &seeds,
        &[policy()],
        &EpisodeConfig::default(),
        |s| Ok(table(s, Hand::realistic())),
        |t: &SimTable, k| t.world().object(k).map(|o| o.model.instance.clone()),
        |_| {},
    )
    .unwrap();
    let r = &runs[0];
    for (o, objects) in r.outcomes.iter().zip(&r.objects) {
        assert_eq!(objects.len(), o.objects);
        assert_eq!(objects.iter().filter(|x| x.correct).count(), o.correct);
        let actions: f64 = objects.iter().map(|x| x.actions).sum();
        assert!(((o.picks + o.moves) as f64 - actions).abs() < 1e-9);
    }
    let s = summarise(r);
    // Ten instances of a library of ten, in every scene: ten clusters, not up to thirty
    // objects (one that rolls off the table while its scene settles is in no outcome).
    assert_eq!(s.instances, 10);
    assert_eq!(s.correct.n, 10);
    let placed: usize = r.outcomes.iter().map(|o| o.objects).sum();
    assert_eq!(s.objects, placed);
    assert!((28..=30).contains(&placed), "{placed}");
    assert!(s.correct.lo <= s.correct.mean && s.correct.mean <= s.correct.hi);
}
