//! The loop and its policies against a mock table and a noisy mock classifier whose errors are
//! known, so that the policies' claimed advantages can be checked (and could fail).

use gpsort_cloud::{Cloud, Point, RgbStorage, Rgba};
use gpsort_sort::experiment::{self, compare, summarise};
use gpsort_sort::perception::BoxError;
use gpsort_sort::table::{ObjectKey, Reply, Request};
use gpsort_sort::{
    Belief, Bin, Detection, EpisodeConfig, Perception, Policy, PolicyKind, Table, run_episode,
};

const CLASSES: usize = 5;

#[derive(Clone)]
struct Obj {
    key: ObjectKey,
    class: usize,
    pos: Point,
    views: u32,
    occluded: bool,
}

/// Objects at known places; observing returns one point per object carrying (in the mock's own
/// private encoding) what the mock classifier needs to simulate its errors.
struct MockTable {
    objects: Vec<Obj>,
    last_keys: Vec<ObjectKey>,
    free_spots: usize,
    moved: u32,
}

impl MockTable {
    fn new(seed: u64, n: usize, occluded_share: f64, free_spots: usize) -> Self {
        let objects = (0..n)
            .map(|i| {
                let h = mix(seed, i as u64, 0);
                Obj {
                    key: i as ObjectKey,
                    class: (h % CLASSES as u64) as usize,
                    pos: [i as f32 * 0.1, 0.0, 1.0],
                    views: 0,
                    occluded: unit(mix(seed, i as u64, 1)) < occluded_share,
                }
            })
            .collect();
        MockTable {
            objects,
            last_keys: Vec::new(),
            free_spots,
            moved: 0,
        }
    }
}

impl Table for MockTable {
    fn observe(&mut self) -> Result<Cloud, BoxError> {
        let mut c = Cloud::from_points(self.objects.iter().map(|o| o.pos).collect());
        c.set_labels(self.objects.iter().map(|o| o.key).collect());
        c.set_intensity(self.objects.iter().map(|o| o.views as f32).collect());
        let colours = self
            .objects
            .iter()
            .map(|o| Rgba::rgb(o.class as u8, o.occluded as u8, 0))
            .collect();
        c.set_rgba(colours, RgbStorage::FloatRgb);
        self.last_keys = self.objects.iter().map(|o| o.key).collect();
        Ok(c)
    }

    fn resolve(&self, d: &Detection) -> Option<ObjectKey> {
        let key = self.last_keys[d.pixels[0] as usize];
        self.objects.iter().any(|o| o.key == key).then_some(key)
    }

    fn pick(&mut self, object: ObjectKey, _bin: Bin, _: &Request) -> Result<Reply, BoxError> {
        self.objects.retain(|o| o.key != object);
        Ok(Reply::Done { at: None })
    }

    fn move_to_clear_spot(
        &mut self,
        object: ObjectKey,
        _seed: u64,
        _: &Request,
    ) -> Result<Reply, BoxError> {
        if self.moved as usize >= self.free_spots {
            return Ok(Reply::NoSpace);
        }
        self.moved += 1;
        let spot = [5.0 + self.moved as f32, 1.0, 1.0];
        let o = self
            .objects
            .iter_mut()
            .find(|o| o.key == object)
            .ok_or("no such object")?;
        o.pos = spot;
        o.views += 1;
        o.occluded = false;
        Ok(Reply::Done { at: Some(spot) })
    }

    fn objects_on_table(&self) -> Option<Vec<ObjectKey>> {
        Some(self.objects.iter().map(|o| o.key).collect())
    }

    fn truth(&self, object: ObjectKey) -> Option<usize> {
        // Truth outlives the object's stay on the table: keys encode nothing, so keep a copy.
        Some(TRUTH.with(|t| t.borrow()[object as usize]))
    }
}

thread_local! {
    static TRUTH: std::cell::RefCell<Vec<usize>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// A classifier that is right on 90% of clear views and 35% of occluded ones, and (like a
/// calibrated GP) less confident when wrong. Each view of an object is a fresh draw.
struct MockPerception {
    names: Vec<String>,
    seed: u64,
    /// Wrong views of occluded objects are as confident as right ones (as the GP's are on
    /// objects segmented from real heaps) instead of less confident.
    overconfident_in_heaps: bool,
}

impl Perception for MockPerception {
    fn classes(&self) -> &[String] {
        &self.names
    }

    fn perceive(&mut self, cloud: &Cloud) -> Result<Vec<Detection>, BoxError> {
        let labels = cloud.labels().ok_or("no labels")?;
        let views = cloud.intensity().ok_or("no views")?;
        let rgba = cloud.rgba().ok_or("no truth channel")?;
        Ok(cloud
            .valid_points()
            .map(|(i, p)| {
                let (class, occluded) = (rgba[i].r as usize, rgba[i].g == 1);
                let h = mix(self.seed, labels[i] as u64, 100 + views[i] as u64);
                if class >= CLASSES {
                    // Of no trained class: a nearly flat belief, its favourite random per view.
                    let guess = (h % CLASSES as u64) as usize;
                    let proba = (0..CLASSES)
                        .map(|c| if c == guess { 0.24 } else { 0.19 })
                        .collect();
                    return Detection {
                        pixels: vec![i as u32],
                        centroid: p,
                        belief: Belief::new(proba, None),
                        clearance: clearance(occluded),
                    };
                }
                let right = unit(h) < if occluded { 0.35 } else { 0.9 };
                let top = 0.55 + 0.4 * unit(mix(h, 1, 2));
                let top = if right || (occluded && self.overconfident_in_heaps) {
                    top
                } else {
                    top - 0.2
                };
                let guess = if right {
                    class
                } else {
                    (class + 1 + (mix(h, 3, 4) % (CLASSES as u64 - 1)) as usize) % CLASSES
                };
                let rest = 1.0 - top;
                let mut proba = vec![0.0; CLASSES];
                for (c, p) in proba.iter_mut().enumerate() {
                    *p = if c == guess {
                        top
                    } else if !right && c == class {
                        // The truth is the runner-up of a wrong view.
                        rest * 0.5
                    } else if right {
                        rest / (CLASSES - 1) as f64
                    } else {
                        rest * 0.5 / (CLASSES - 2) as f64
                    };
                }
                Detection {
                    pixels: vec![i as u32],
                    centroid: p,
                    belief: Belief::new(proba, None),
                    clearance: clearance(occluded),
                }
            })
            .collect())
    }
}

/// An occluded object is one in a heap: touching its neighbours.
fn clearance(occluded: bool) -> f32 {
    if occluded {
        0.0
    } else {
        gpsort_sort::clearance::CLEARANCE_CAP
    }
}

fn mix(a: u64, b: u64, c: u64) -> u64 {
    let mut x = a.wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ b.wrapping_mul(0xC2B2_AE3D_27D4_EB4F)
        ^ c.wrapping_mul(0x1656_67B1_9E37_79F9);
    x ^= x >> 31;
    x = x.wrapping_mul(0xBF58_476D_1CE4_E5B9);
    x ^ (x >> 29)
}

fn unit(h: u64) -> f64 {
    (h >> 11) as f64 / (1u64 << 53) as f64
}

fn scene(seed: u64, n: usize, occluded: f64, free: usize) -> (MockTable, MockPerception) {
    let t = MockTable::new(seed, n, occluded, free);
    TRUTH.with(|tr| *tr.borrow_mut() = t.objects.iter().map(|o| o.class).collect());
    let names = (0..CLASSES).map(|c| format!("class{c}")).collect();
    (
        t,
        MockPerception {
            names,
            seed: seed ^ 0xABCD,
            overconfident_in_heaps: false,
        },
    )
}

fn policy(kind: &str) -> Policy {
    Policy::new(kind.parse::<PolicyKind>().unwrap(), CLASSES)
}

#[test]
fn every_policy_clears_the_table_and_single_shot_looks_once() {
    for kind in PolicyKind::all() {
        let (mut t, mut p) = scene(7, 14, 0.5, 100);
        let pol = Policy::new(kind, CLASSES);
        let ep = run_episode(
            &mut t,
            &mut p,
            &pol,
            &EpisodeConfig {
                seed: 7,
                ..Default::default()
            },
        )
        .unwrap();
        let o = &ep.outcome;
        assert_eq!(o.left, 0, "{kind}");
        assert_eq!(o.correct + o.wrong, 14, "{kind}");
        assert_eq!(o.picks, 14, "{kind}");
        assert_eq!(o.per_class.iter().map(|c| c.0).sum::<usize>(), 14);
        if kind == PolicyKind::SingleShot {
            assert_eq!(o.observations, 1);
            assert_eq!(o.moves, 0);
        }
        assert!(
            ep.steps
                .iter()
                .all(|s| s.acted_on.is_some() || matches!(s.decision, gpsort_sort::Decision::Stop))
        );
    }
}

#[test]
fn an_empty_table_stops_at_once() {
    let (mut t, mut p) = scene(1, 0, 0.0, 10);
    let ep = run_episode(&mut t, &mut p, &policy("gp-ipm"), &EpisodeConfig::default()).unwrap();
    assert_eq!(ep.outcome.observations, 1);
    assert_eq!(ep.outcome.picks + ep.outcome.moves, 0);
    assert_eq!(ep.steps.len(), 1);
}

#[test]
fn no_free_space_still_ends_with_every_object_binned() {
    let (mut t, mut p) = scene(3, 9, 1.0, 0);
    let ep = run_episode(
        &mut t,
        &mut p,
        &policy("gp-ipm:0.99"),
        &EpisodeConfig::default(),
    )
    .unwrap();
    assert_eq!(ep.outcome.left, 0);
    assert_eq!(ep.outcome.picks, 9);
    assert!(ep.steps.iter().any(|s| s.result.contains("no free space")));
}

#[test]
fn episodes_are_reproducible_from_their_seed() {
    let run = |seed| {
        let (mut t, mut p) = scene(seed, 14, 0.5, 100);
        let ep = run_episode(
            &mut t,
            &mut p,
            &policy("random"),
            &EpisodeConfig {
                seed,
                ..Default::default()
            },
        )
        .unwrap();
        serde_json_like(&ep.outcome)
    };
    assert_eq!(run(11), run(11));
}

fn serde_json_like(o: &gpsort_sort::Outcome) -> String {
    format!("{o:?}")
}

#[test]
fn interaction_beats_random_and_fusion_and_info_gain_do_better_still() {
    let seeds: Vec<u64> = (0..200).collect();
    let policies: Vec<Policy> = [
        "random",
        "gp-ipm",
        "fused",
        "info-gain:0.02",
        "info-gain:0.05",
        "info-gain:0.1",
    ]
    .iter()
    .map(|k| policy(k))
    .collect();
    let runs = experiment::run(
        &seeds,
        &policies,
        &EpisodeConfig::default(),
        |s| Ok(scene(s, 14, 0.5, 100)),
        |_| {},
    )
    .unwrap();
    let s: Vec<_> = runs.iter().map(summarise).collect();
    for x in &s {
        eprintln!(
            "{} correct {} actions {} obs {}",
            x.policy, x.correct, x.actions_per_object, x.observations_per_object
        );
    }
    let d = compare(&runs[1], &runs[0]);
    assert!(d.lo > 0.0, "gp-ipm − random = {d}");
    let d = compare(&runs[2], &runs[1]);
    assert!(d.lo > 0.0, "fused − gp-ipm = {d}");
    // Info-gain's trade-off curve (accuracy against actions, over its gain threshold) lies
    // below gp-ipm's point: at gp-ipm's accuracy it needs fewer actions.
    let curve: Vec<(f64, f64)> = s[3..6]
        .iter()
        .map(|x| (x.correct.mean, x.actions_per_object.mean))
        .collect();
    let target = s[1].correct.mean;
    let actions_at = curve
        .windows(2)
        .find(|w| (w[1].0 - target) * (w[0].0 - target) <= 0.0)
        .map(|w| w[0].1 + (target - w[0].0) * (w[1].1 - w[0].1) / (w[1].0 - w[0].0))
        .expect("gp-ipm's accuracy lies within info-gain's range");
    assert!(
        actions_at < s[1].actions_per_object.mean - 0.05,
        "info-gain needs {actions_at:.3} actions per object at gp-ipm's accuracy, gp-ipm {}",
        s[1].actions_per_object
    );
    assert!(
        s[3].correct.mean > 0.95,
        "the best policy bins ≥ 95%: {}",
        s[3].correct
    );
    assert!(s.iter().all(|x| x.objects == 200 * 14));
}

#[test]
fn objects_of_no_trained_class_are_moved_at_most_their_budget_then_binned_unknown() {
    let (mut t, mut p) = scene(11, 8, 0.0, 100);
    let strangers: Vec<ObjectKey> = vec![0, 1];
    for o in t.objects.iter_mut().filter(|o| strangers.contains(&o.key)) {
        o.class = CLASSES;
    }
    TRUTH.with(|tr| {
        for &k in &strangers {
            tr.borrow_mut()[k as usize] = CLASSES;
        }
    });
    let pol = Policy {
        unknown_below: Some(0.5),
        ..policy("fused:0.7")
    };
    let ep = run_episode(&mut t, &mut p, &pol, &EpisodeConfig::default()).unwrap();
    for &k in &strangers {
        let moves = ep
            .steps
            .iter()
            .filter(|s| {
                matches!(s.decision, gpsort_sort::Decision::Move { .. })
                    && s.acted_on.map(|a| a.0) == Some(k)
            })
            .count();
        assert_eq!(
            moves, pol.max_moves,
            "object {k} is looked at again, but not forever"
        );
        let binned = ep.steps.iter().find(|s| {
            matches!(s.decision, gpsort_sort::Decision::Bin { .. })
                && s.acted_on.map(|a| a.0) == Some(k)
        });
        assert!(
            matches!(
                binned.map(|s| &s.decision),
                Some(gpsort_sort::Decision::Bin {
                    bin: Bin::Unknown,
                    ..
                })
            ),
            "object {k} belongs in the unknown bin"
        );
    }
    assert_eq!(ep.outcome.left, 0);
    assert!(ep.outcome.unknown >= strangers.len());
    // Both strangers in the unknown bin count as correct.
    assert!(ep.outcome.correct >= strangers.len());
}

#[test]
fn when_heap_views_are_confidently_wrong_isolate_beats_gp_ipm_with_fewer_actions() {
    let seeds: Vec<u64> = (0..200).collect();
    // gp-ipm and fused at their more careful threshold: at 0.7 they are less accurate still.
    let mut policies: Vec<Policy> = ["random", "gp-ipm:0.9", "fused:0.9", "isolate:0.7"]
        .iter()
        .map(|k| policy(k))
        .collect();
    // Clear first looks are as good here as views after a move (calibration would say so).
    policies[3].first_look_tau = 0.7;
    let runs = experiment::run(
        &seeds,
        &policies,
        &EpisodeConfig::default(),
        |s| {
            let (t, mut p) = scene(s, 14, 0.6, 100);
            p.overconfident_in_heaps = true;
            Ok((t, p))
        },
        |_| {},
    )
    .unwrap();
    let s: Vec<_> = runs.iter().map(summarise).collect();
    for x in &s {
        eprintln!(
            "{} correct {} actions {}",
            x.policy, x.correct, x.actions_per_object
        );
    }
    for other in 1..3 {
        let d = compare(&runs[3], &runs[other]);
        assert!(d.lo > 0.0, "isolate − {} = {d}", s[other].policy);
    }
    for other in 1..3 {
        assert!(
            s[3].actions_per_object.hi < s[other].actions_per_object.lo,
            "isolate {} actions per object, {} {}",
            s[3].actions_per_object,
            s[other].policy,
            s[other].actions_per_object
        );
    }
    assert!(s[3].correct.mean > 0.95, "isolate bins {}", s[3].correct);
}

/// The mock table behind a hand that misses its first grasp, disputes the bin of the second
/// object it is asked to pick, and (optionally) cannot count the table, like a person at a real
/// one: a move lands "somewhere clear" that the loop is not told.
struct PersonHand {
    table: MockTable,
    picks_asked: usize,
    counts: bool,
    disputed: Option<(usize, Bin)>,
}

impl Table for PersonHand {
    fn observe(&mut self) -> Result<Cloud, BoxError> {
        self.table.observe()
    }

    fn resolve(&self, d: &Detection) -> Option<ObjectKey> {
        self.table.resolve(d)
    }

    fn pick(&mut self, object: ObjectKey, bin: Bin, r: &Request) -> Result<Reply, BoxError> {
        self.picks_asked += 1;
        match self.picks_asked {
            1 => Ok(Reply::Failed("it slipped".into())),
            2 => {
                self.disputed = Some((r.track, bin));
                Ok(Reply::Disputed("that is not what I see".into()))
            }
            _ => {
                assert_ne!(
                    self.disputed,
                    Some((r.track, bin)),
                    "a disputed bin is not asked for again"
                );
                self.table.pick(object, bin, r)
            }
        }
    }

    fn move_to_clear_spot(
        &mut self,
        object: ObjectKey,
        seed: u64,
        r: &Request,
    ) -> Result<Reply, BoxError> {
        match self.table.move_to_clear_spot(object, seed, r)? {
            Reply::Done { .. } if !self.counts => Ok(Reply::Done { at: None }),
            reply => Ok(reply),
        }
    }

    fn objects_on_table(&self) -> Option<Vec<ObjectKey>> {
        self.counts.then(|| self.table.objects_on_table()).flatten()
    }

    fn truth(&self, object: ObjectKey) -> Option<usize> {
        self.table.truth(object)
    }
}

#[test]
fn failed_and_disputed_actions_are_retried_and_logged_and_a_real_table_is_logged_not_scored() {
    for counts in [true, false] {
        let (table, mut p) = scene(11, 6, 0.0, 100);
        let mut hand = PersonHand {
            table,
            picks_asked: 0,
            counts,
            disputed: None,
        };
        let ep = run_episode(
            &mut hand,
            &mut p,
            &policy("gp-ipm:0.9"),
            &EpisodeConfig::default(),
        )
        .unwrap();
        let o = &ep.outcome;
        assert_eq!((o.failed, o.disputed), (1, 1), "counts {counts}");
        assert!(hand.table.objects.is_empty(), "counts {counts}: {o:?}");
        assert_eq!(o.objects, 6);
        assert_eq!(o.scored, counts);
        if counts {
            assert_eq!(o.correct + o.wrong, 6);
        } else {
            assert_eq!(o.correct + o.wrong, 0, "nothing is judged without truth");
        }
        assert!(ep.steps.iter().any(|s| s.result.starts_with("pick failed")));
        assert!(ep.steps.iter().any(|s| s.result.starts_with("disputed")));
    }
}

/// A person who says "done" to the first pick but puts the object back where it was.
struct PutsBack {
    table: MockTable,
    put_back: bool,
}

impl Table for PutsBack {
    fn observe(&mut self) -> Result<Cloud, BoxError> {
        self.table.observe()
    }
    fn resolve(&self, d: &Detection) -> Option<ObjectKey> {
        self.table.resolve(d)
    }
    fn pick(&mut self, object: ObjectKey, bin: Bin, r: &Request) -> Result<Reply, BoxError> {
        if !self.put_back {
            self.put_back = true;
            return Ok(Reply::Done { at: None });
        }
        self.table.pick(object, bin, r)
    }
    fn move_to_clear_spot(&mut self, o: ObjectKey, s: u64, r: &Request) -> Result<Reply, BoxError> {
        self.table.move_to_clear_spot(o, s, r)
    }
    fn objects_on_table(&self) -> Option<Vec<ObjectKey>> {
        None
    }
    fn truth(&self, _: ObjectKey) -> Option<usize> {
        None
    }
}

#[test]
fn an_object_back_where_one_was_picked_is_noted_and_decided_afresh() {
    let (table, mut p) = scene(5, 3, 0.0, 100);
    let mut t = PutsBack {
        table,
        put_back: false,
    };
    let ep = run_episode(
        &mut t,
        &mut p,
        &policy("gp-ipm:0.5"),
        &EpisodeConfig::default(),
    )
    .unwrap();
    let noted: Vec<&String> = ep.steps.iter().flat_map(|s| &s.notes).collect();
    assert_eq!(noted.len(), 1, "{noted:?}");
    assert!(noted[0].contains("was just picked"));
    assert!(
        t.table.objects.is_empty(),
        "the object put back is sorted after all"
    );
    assert_eq!(ep.outcome.picks, 4);
}
