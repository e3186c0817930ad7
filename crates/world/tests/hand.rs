//! The hands that carry out pick and move: the oracle does exactly what it is told; the
//! realistic hand fails at its documented rates, more for small, flat and buried objects, and
//! what it disturbs moves physically.

mod common;

use std::sync::Arc;

use gpsort_world::*;

use common::{box_model, model};

/// A big upright box (10 × 10 × 20 cm) and a small flat one (2 × 2 × 1 cm), apart.
fn big_and_small() -> World {
    let models = vec![
        box_model("test/big", [-0.05, -0.05, 0.0], [0.05, 0.05, 0.2]),
        box_model("test/small", [-0.01, -0.01, 0.0], [0.01, 0.01, 0.01]),
    ];
    let spec = SceneSpec {
        objects: 2,
        ..SceneSpec::default()
    };
    World::with_models(spec, models, 3).unwrap().0
}

fn heap(seed: u64) -> World {
    let lib: Vec<Arc<ObjectModel>> = Category::ALL
        .iter()
        .flat_map(|&c| (0..3).map(move |k| model(c, k)))
        .collect();
    let spec = SceneSpec {
        objects: 14,
        arrangement: Arrangement::Cluttered,
        ..SceneSpec::default()
    };
    World::new(spec, &lib, seed).unwrap().0
}

/// Fraction of `trials` picks of `id` (each on a fresh world) whose grasp missed.
fn miss_rate(make: impl Fn() -> World, id: u32, trials: u64) -> f64 {
    let hand = Hand::realistic();
    let mut world = make();
    let mut missed = 0;
    for seed in 0..trials {
        match world.pick_with(id, 0, &hand, seed).unwrap() {
            PickOutcome::Missed { .. } => missed += 1,
            // The world changed: start the next trial from the same table.
            _ => world = make(),
        }
    }
    missed as f64 / trials as f64
}

#[test]
fn small_flat_objects_miss_more_often_and_near_the_documented_rate() {
    let m = HandModel::default();
    let w = big_and_small();
    let (big, small) = (w.grasp(0).unwrap(), w.grasp(1).unwrap());
    assert!(big.cover == 0.0 && small.cover == 0.0, "{big:?} {small:?}");
    let (p_big, p_small) = (m.miss_probability(&big), m.miss_probability(&small));
    assert!((p_big - m.miss).abs() < 1e-9, "a big upright box: {p_big}");
    assert!(
        (p_small - (1.0 - (1.0 - m.miss) * (1.0 - m.miss_small) * (1.0 - m.miss_flat))).abs()
            < 1e-9,
        "a 2 cm, 1 cm flat box is fully small and flat: {p_small}"
    );
    let trials = 1500;
    let sd = |p: f64| (p * (1.0 - p) / trials as f64).sqrt();
    let r_big = miss_rate(big_and_small, 0, trials);
    let r_small = miss_rate(big_and_small, 1, trials);
    assert!(
        (r_big - p_big).abs() < 4.0 * sd(p_big),
        "big: {r_big} vs {p_big}"
    );
    assert!(
        (r_small - p_small).abs() < 4.0 * sd(p_small),
        "small: {r_small} vs {p_small}"
    );
    assert!(r_small > r_big + 0.15, "{r_small} vs {r_big}");
}

#[test]
fn buried_objects_are_covered_and_miss_more() {
    let m = HandModel::default();
    // Five heaps of 14: in some of them an object lies under others.
    let grasps: Vec<(u32, Grasp)> = (5..10)
        .flat_map(|seed| {
            let w = heap(seed);
            w.on_table()
                .into_iter()
                .map(|id| (id, w.grasp(id).unwrap()))
                .collect::<Vec<_>>()
        })
        .collect();
    let buried = grasps
        .iter()
        .max_by(|a, b| a.1.cover.total_cmp(&b.1.cover))
        .unwrap();
    assert!(
        buried.1.cover > 0.2,
        "someone in five heaps of 14 is covered: {grasps:?}"
    );
    let free = Grasp {
        cover: 0.0,
        ..buried.1.clone()
    };
    assert!(m.miss_probability(&buried.1) > m.miss_probability(&free) + 0.05);
    assert!(
        grasps.iter().any(|(_, g)| !g.neighbours.is_empty()),
        "objects in a heap touch"
    );
}

#[test]
fn the_oracle_never_fails_and_is_the_plain_pick_and_move() {
    for seed in 0..4 {
        let (mut a, mut b) = (heap(seed), heap(seed));
        let ids = a.on_table();
        for (k, &id) in ids.iter().enumerate() {
            if k % 2 == 0 {
                let placed = a.move_to_clear_spot(id, seed * 100 + k as u64).unwrap();
                match b
                    .move_with(id, &Hand::Oracle, seed * 100 + k as u64)
                    .unwrap()
                {
                    MoveOutcome::Placed { placement, .. } => {
                        assert_eq!(Some(placement), placed)
                    }
                    MoveOutcome::NoSpace => assert_eq!(placed, None),
                    other => panic!("the oracle hand failed: {other:?}"),
                }
            } else {
                let settle = a.pick(id, 1).unwrap();
                match b.pick_with(id, 1, &Hand::Oracle, k as u64).unwrap() {
                    PickOutcome::Picked {
                        disturbed,
                        settle: s,
                    } => {
                        assert_eq!(disturbed, None);
                        assert_eq!(s, settle);
                    }
                    other => panic!("the oracle hand failed: {other:?}"),
                }
            }
            for (x, y) in a.objects().iter().zip(b.objects()) {
                assert_eq!((x.status, x.pose), (y.status, y.pose));
            }
        }
    }
}

#[test]
fn a_missed_pick_leaves_the_object_where_it_was() {
    let w0 = big_and_small();
    let hand = Hand::realistic();
    let seed = (0..200)
        .find(|&s| {
            matches!(
                big_and_small().pick_with(1, 0, &hand, s).unwrap(),
                PickOutcome::Missed { .. }
            )
        })
        .expect("a 37% miss shows up in 200 tries");
    let mut w = big_and_small();
    let out = w.pick_with(1, 0, &hand, seed).unwrap();
    assert!(matches!(out, PickOutcome::Missed { probability } if probability > 0.3));
    assert!(w.on_table().contains(&1));
    for (x, y) in w.objects().iter().zip(w0.objects()) {
        assert_eq!((x.status, x.pose), (y.status, y.pose));
    }
}

#[test]
fn a_pick_in_a_heap_drags_or_topples_a_neighbour_physically() {
    // What the same pick does to the neighbour with the oracle hand (what leaned on the
    // picked object settles either way) is the baseline a disturbance must exceed.
    let hand = Hand::realistic();
    let mut seen = (false, false);
    'search: for scene in 0..6 {
        let ids = heap(scene).on_table();
        // The hand's draws depend on the seed, not on the object: vary both.
        for &id in ids.iter().take(4) {
            for seed in 0..40 {
                let mut w = heap(scene);
                let before: Vec<Pose> = w.objects().iter().map(|o| o.pose).collect();
                let PickOutcome::Picked {
                    disturbed: Some(d), ..
                } = w.pick_with(id, 0, &hand, seed).unwrap()
                else {
                    continue;
                };
                assert_eq!(w.object(id).unwrap().status, Status::InBin(0));
                let mut oracle = heap(scene);
                oracle.pick(id, 0).unwrap();
                let (o, q) = (
                    w.object(d.neighbour).unwrap(),
                    oracle.object(d.neighbour).unwrap(),
                );
                if o.status != Status::OnTable || q.status != Status::OnTable {
                    continue;
                }
                let old = before[d.neighbour as usize];
                match d.kind {
                    DisturbanceKind::Toppled => {
                        let turned = old.rotation.angle_between(o.pose.rotation);
                        let settled = old.rotation.angle_between(q.pose.rotation);
                        seen.0 |= turned > 0.5 && settled < 0.3;
                    }
                    DisturbanceKind::Dragged => {
                        let moved = (o.pose.translation - old.translation).length();
                        let settled = (q.pose.translation - old.translation).length();
                        seen.1 |= moved > settled + 0.01;
                    }
                }
                if seen.0 && seen.1 {
                    break 'search;
                }
            }
        }
    }
    assert!(
        seen.0 && seen.1,
        "a topple turned a neighbour over and a drag moved one further than the pick alone: {seen:?}"
    );
}

#[test]
fn realistic_moves_land_off_target_sometimes_badly_and_replay_from_their_seed() {
    let hand = Hand::realistic();
    let mut outcomes = Vec::new();
    let mut off_target = 0;
    for seed in 0..60 {
        let mut oracle = big_and_small();
        let aim = oracle.move_to_clear_spot(0, seed).unwrap().unwrap();
        let mut w = big_and_small();
        let out = w.move_with(0, &hand, seed).unwrap();
        let again = big_and_small().move_with(0, &hand, seed).unwrap();
        assert_eq!(out, again, "seed {seed} replays");
        if let MoveOutcome::Placed { placement, .. } = &out {
            let d = (placement.position[0] - aim.position[0])
                .hypot(placement.position[1] - aim.position[1]);
            if d > 0.002 {
                off_target += 1;
            }
        }
        outcomes.push(out);
    }
    let placed = outcomes
        .iter()
        .filter(|o| matches!(o, MoveOutcome::Placed { .. }))
        .count();
    assert!(
        placed > 45,
        "most moves of a big box succeed: {placed} of 60"
    );
    assert!(
        off_target > placed / 2,
        "1 cm placement error: {off_target}"
    );
    assert!(
        outcomes
            .iter()
            .any(|o| matches!(o, MoveOutcome::Missed { .. })),
        "a 7% miss in 60 moves"
    );
}
