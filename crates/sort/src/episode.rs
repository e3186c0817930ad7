//! One episode of Algorithm 1: observe, decide, act, observe again, until the table is clear or
//! the step budget is spent. Every step is logged with the truth beside it.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::clearance::dist2;
use crate::perception::BoxError;
use crate::table::{ObjectKey, Reply, Request};
use crate::tracker::Tracker;
use crate::{Bin, Decision, Perception, Policy, Table};

/// Loop settings.
#[derive(Clone, Debug)]
pub struct EpisodeConfig {
    /// Actions (picks and moves) allowed per object on the table at the start; the episode
    /// stops when they are spent, and what is left on the table counts as unsorted.
    pub actions_per_object: usize,
    /// Tracking gate: a detection continues a track whose centroid is within this (metres).
    pub track_gate: f32,
    /// Seed of every random choice in the episode (policy order, move targets).
    pub seed: u64,
}

impl Default for EpisodeConfig {
    fn default() -> Self {
        EpisodeConfig {
            actions_per_object: 3,
            track_gate: 0.04,
            seed: 0,
        }
    }
}

/// A failure that ends an episode.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The table could not be observed or acted on.
    #[error("table: {0}")]
    Table(#[source] BoxError),
    /// Perception failed on an observation.
    #[error("perception: {0}")]
    Perception(#[source] BoxError),
}

/// What one tracked object looked like in an observation, with the truth for the log.
#[derive(Clone, Debug, Serialize)]
pub struct SeenObject {
    /// Track id.
    pub track: usize,
    /// Points in the detection.
    pub points: usize,
    /// Centroid of the detection.
    pub centroid: [f32; 3],
    /// Distance to the nearest other segment, metres (capped).
    pub clearance: f32,
    /// This view's class probabilities.
    pub proba: Vec<f64>,
    /// All views fused.
    pub fused: Vec<f64>,
    /// The physical object a grasp here would take, and its true class (`None`: phantom, or
    /// not of a trained class).
    pub truth: Option<(ObjectKey, Option<usize>)>,
}

/// One logged step.
#[derive(Clone, Debug, Serialize)]
pub struct Step {
    /// Step number from 0.
    pub index: usize,
    /// The objects seen, if the loop observed before this decision.
    pub observation: Option<Vec<SeenObject>>,
    /// The decision and its reason.
    pub decision: Decision,
    /// The object acted on and its true class.
    pub acted_on: Option<(ObjectKey, Option<usize>)>,
    /// The hand's reply (`None` when nothing was asked of it: a stop, a phantom).
    pub reply: Option<Reply>,
    /// What happened (e.g. "binned correctly", "no free space").
    pub result: String,
    /// What the loop noticed in this step's observation and how it reacted (e.g. an object
    /// where one was just picked).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub notes: Vec<String>,
}

/// How an episode ended up.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Outcome {
    /// Objects on the table at the start.
    pub objects: usize,
    /// Objects that ended in the right bin (their class, or unknown for untrained classes).
    pub correct: usize,
    /// Objects binned anywhere but their right bin (a known object in the unknown bin counts
    /// here too).
    pub wrong: usize,
    /// Objects put in the unknown bin.
    pub unknown: usize,
    /// Objects left on the table.
    pub left: usize,
    /// Picks made (including of phantoms).
    pub picks: usize,
    /// Moves made.
    pub moves: usize,
    /// Observations taken.
    pub observations: usize,
    /// Per true class: (objects, correctly binned).
    pub per_class: Vec<(usize, usize)>,
    /// Whether the table knew its objects and their classes, so that `correct`, `wrong`,
    /// `left` and `per_class` mean something (a real table's episode is logged, not scored:
    /// `objects` is then what the first observation saw).
    pub scored: bool,
    /// Actions the hand tried and could not carry out.
    pub failed: usize,
    /// Instructions the hand disputed ("that is not what I see").
    pub disputed: usize,
}

/// A finished episode: its outcome and every step.
#[derive(Clone, Debug, Serialize)]
pub struct Episode {
    /// The policy that ran.
    pub policy: String,
    /// The seed of the episode.
    pub seed: u64,
    /// The result.
    pub outcome: Outcome,
    /// The log.
    pub steps: Vec<Step>,
}

/// Run one episode of `policy` on `table`.
pub fn run_episode(
    table: &mut impl Table,
    perception: &mut impl Perception,
    policy: &Policy,
    config: &EpisodeConfig,
) -> Result<Episode, Error> {
    let classes = perception.classes().len();
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    let mut tracker = Tracker::new(config.track_gate);
    let initial = table.objects_on_table();
    let mut outcome = Outcome {
        objects: initial.as_ref().map_or(0, Vec::len),
        per_class: vec![(0, 0); classes],
        scored: initial.is_some(),
        ..Outcome::default()
    };
    for &o in initial.iter().flatten() {
        if let Some(c) = table.truth(o).filter(|&c| c < classes) {
            outcome.per_class[c].0 += 1;
        }
    }
    let mut steps = Vec::new();
    let mut must_observe = true;
    let mut binned: Vec<(ObjectKey, Bin)> = Vec::new();
    // A table that cannot count its objects gets its budget from what the first look saw.
    let mut budget = initial
        .as_ref()
        .map(|i| config.actions_per_object * i.len().max(1));
    let mut first_seen: Option<usize> = None;
    let mut picks_retried = 0;
    // Where objects were picked since the last look (track, centroid).
    let mut picked_at: Vec<(usize, gpsort_cloud::Point)> = Vec::new();
    while budget.is_none_or(|b| spent(&outcome, b) < b) {
        let mut notes = Vec::new();
        let observation = if must_observe {
            let cloud = table.observe().map_err(Error::Table)?;
            let detections = perception.perceive(&cloud).map_err(Error::Perception)?;
            let detections = merge_placed(perception, &cloud, &tracker, policy, detections)?;
            outcome.observations += 1;
            let before: Vec<usize> = tracker.tracks().iter().map(|t| t.id).collect();
            tracker.update(detections);
            notes = reappeared(&tracker, &before, &picked_at, config.track_gate);
            notes.extend(tracker.take_unmoved().into_iter().map(|t| {
                format!(
                    "#{t} was to be moved but is where it was: its view is not counted as new \
                     (was another object moved?)"
                )
            }));
            for n in &notes {
                if outcome.scored {
                    tracing::debug!("{n}");
                } else {
                    tracing::warn!("{n}");
                }
            }
            picked_at.clear();
            Some(
                tracker
                    .tracks()
                    .iter()
                    .map(|t| SeenObject {
                        track: t.id,
                        points: t.detection.pixels.len(),
                        centroid: t.detection.centroid,
                        clearance: t.detection.clearance,
                        proba: t.latest.proba.clone(),
                        fused: t.fused.proba.clone(),
                        truth: table.resolve(&t.detection).map(|k| (k, table.truth(k))),
                    })
                    .collect::<Vec<_>>(),
            )
        } else {
            None
        };
        let active = tracker.active();
        if budget.is_none() {
            outcome.objects = active.len();
            budget = Some(config.actions_per_object * active.len().max(1));
        }
        let budget_now = budget.expect("set above");
        // Resolve targets now, against the observation the decision is based on.
        // Keep one action per object still seen for picking it: without this reserve a policy
        // that keeps finding looks worth taking (or an object that splits into fresh segments
        // after every move) could spend the whole budget moving and sort nothing.
        // Objects hidden in a heap surface only as others are picked, so the reserve also
        // counts what the first look saw and has not been picked yet (a pick that failed or
        // was disputed took nothing).
        let first_seen = *first_seen.get_or_insert(active.len());
        let picked = outcome.picks - picks_retried;
        let reserve = active.len().max(first_seen.saturating_sub(picked));
        let spent = spent(&outcome, budget_now);
        if spent >= budget_now {
            break;
        }
        let may_move = budget_now - spent > reserve;
        let decision = policy.decide(&active, may_move, &mut rng);
        // `bin` is `Some` for a pick, `None` for a move.
        let (track_id, bin) = match &decision {
            Decision::Stop => {
                steps.push(Step {
                    index: steps.len(),
                    observation,
                    decision,
                    acted_on: None,
                    reply: None,
                    notes,
                    result: if active.is_empty() && !tracker.tracks().is_empty() {
                        "only objects the goal leaves on the table".into()
                    } else {
                        "table clear".into()
                    },
                });
                break;
            }
            Decision::Bin { track, bin, .. } => (*track, Some(*bin)),
            Decision::Move { track, .. } => (*track, None),
        };
        let track = tracker
            .get(track_id)
            .expect("policies choose existing tracks")
            .clone();
        let target = table.resolve(&track.detection);
        let acted_on = target.map(|k| (k, table.truth(k)));
        let request = Request {
            step: steps.len(),
            track: track_id,
            detection: &track.detection,
            belief: match &decision {
                Decision::Bin { on, .. } => on,
                _ => &track.fused,
            },
            reason: decision.reason(),
        };
        let (reply, result) = match (bin, target) {
            (Some(bin), Some(key)) => {
                let reply = table.pick(key, bin, &request).map_err(Error::Table)?;
                let result = match &reply {
                    Reply::Left => {
                        tracker.leave(track_id);
                        must_observe = false;
                        "left on the table by the goal".to_string()
                    }
                    _ => {
                        outcome.picks += 1;
                        match &reply {
                            Reply::Done { .. } | Reply::Fallen { .. } | Reply::NoSpace => {
                                picked_at.push((track_id, track.detection.centroid));
                                tracker.remove(track_id);
                                binned.push((key, bin));
                                must_observe = policy.observes_after_pick();
                                if outcome.scored {
                                    judge(table.truth(key), bin, classes).describe().to_string()
                                } else {
                                    format!("put in {bin}")
                                }
                            }
                            Reply::Failed(why) => {
                                outcome.failed += 1;
                                picks_retried += 1;
                                must_observe = true;
                                format!("pick failed: {why}")
                            }
                            Reply::Disputed(why) => {
                                outcome.disputed += 1;
                                picks_retried += 1;
                                tracker.refused(track_id, bin);
                                must_observe = true;
                                format!("disputed: {why}")
                            }
                            Reply::Left => unreachable!("handled above"),
                        }
                    }
                };
                (Some(reply), result)
            }
            (None, Some(key)) => {
                outcome.moves += 1;
                let seed = config.seed ^ (steps.len() as u64 + 1).wrapping_mul(0x9E37_79B9);
                let reply = table
                    .move_to_clear_spot(key, seed, &request)
                    .map_err(Error::Table)?;
                let result = match &reply {
                    Reply::Done { at: Some(to) } => {
                        tracker.moved(track_id, *to);
                        must_observe = true;
                        "moved to a clear spot".to_string()
                    }
                    Reply::Done { at: None } => {
                        tracker.moved_somewhere(track_id);
                        must_observe = true;
                        "moved somewhere clear".to_string()
                    }
                    Reply::Fallen { at } => {
                        tracker.moved_fallen(track_id, *at);
                        must_observe = true;
                        "moved, but it did not land standing: that view is not trusted".to_string()
                    }
                    Reply::NoSpace => {
                        tracker.mark_immovable(track_id);
                        must_observe = false;
                        "no free space: left where it is".to_string()
                    }
                    Reply::Failed(why) => {
                        outcome.failed += 1;
                        must_observe = true;
                        format!("move failed: {why}")
                    }
                    Reply::Disputed(why) => {
                        // "There is no such object here": a phantom, or two objects seen as
                        // one. Forget the track and look again.
                        outcome.disputed += 1;
                        tracker.remove(track_id);
                        must_observe = true;
                        format!("disputed: {why}")
                    }
                    Reply::Left => {
                        tracker.leave(track_id);
                        must_observe = false;
                        "left on the table by the goal".to_string()
                    }
                };
                (Some(reply), result)
            }
            (_, None) => {
                // A grasp at nothing: count the wasted action and look again.
                if bin.is_some() {
                    outcome.picks += 1;
                } else {
                    outcome.moves += 1;
                }
                tracker.remove(track_id);
                must_observe = true;
                (None, "nothing there to take (phantom segment)".to_string())
            }
        };
        steps.push(Step {
            index: steps.len(),
            observation,
            decision,
            acted_on,
            reply,
            result,
            notes,
        });
        if table.objects_on_table().is_some_and(|o| o.is_empty()) && tracker.tracks().is_empty() {
            break;
        }
        if !must_observe && tracker.active().is_empty() {
            // A single-shot plan is used up; what it missed stays on the table.
            break;
        }
    }
    score(&mut outcome, table, &binned, classes);
    Ok(Episode {
        policy: policy.kind.to_string(),
        seed: config.seed,
        outcome,
        steps,
    })
}

/// Notes on objects seen where one was just picked: it was put back, or the pick took
/// something else. The loop treats it as a new object (a new track, decided afresh).
fn reappeared(
    tracker: &Tracker,
    before: &[usize],
    picked_at: &[(usize, gpsort_cloud::Point)],
    gate: f32,
) -> Vec<String> {
    tracker
        .tracks()
        .iter()
        .filter(|t| !before.contains(&t.id))
        .filter_map(|t| {
            picked_at
                .iter()
                .find(|(_, at)| dist2(at, &t.detection.centroid) <= gate * gate)
                .map(|(old, _)| {
                    format!(
                        "an object (#{}) is where #{old} was just picked: put back, or the pick \
                         took something else? treated as a new object",
                        t.id
                    )
                })
        })
        .collect()
}

/// Actions spent of a budget: an action the hand could not carry out or disputed is retried
/// without using the budget up (one failed grasp must not leave an object unsorted), until
/// such retries alone would have spent it (a hand that always fails ends the episode).
fn spent(outcome: &Outcome, budget: usize) -> usize {
    let actions = outcome.picks + outcome.moves;
    let retries = outcome.failed + outcome.disputed;
    if retries >= budget {
        actions
    } else {
        actions - retries
    }
}

/// An object the loop has just put alone on a clear spot can come back in pieces (segmentation
/// cuts a bowl or a mug at its rim, and a piece is classified as something else): pieces near
/// the spot that touch one another are one object, so perception describes them again as one.
fn merge_placed(
    perception: &mut impl Perception,
    cloud: &gpsort_cloud::Cloud,
    tracker: &Tracker,
    policy: &Policy,
    mut detections: Vec<crate::Detection>,
) -> Result<Vec<crate::Detection>, Error> {
    let radius2 = tracker.placed_radius().powi(2);
    for spot in tracker.placed_spots() {
        let near: Vec<usize> = (0..detections.len())
            .filter(|&i| {
                let d = &detections[i];
                dist2(&d.centroid, &spot) <= radius2 && d.clearance < policy.clear_gap
            })
            .collect();
        if near.len() < 2 {
            continue;
        }
        let parts: Vec<crate::Detection> = near.iter().map(|&i| detections[i].clone()).collect();
        if let Some(merged) = perception.merge(cloud, &parts).map_err(Error::Perception)? {
            for &i in near.iter().rev() {
                detections.swap_remove(i);
            }
            detections.push(merged);
        }
    }
    Ok(detections)
}

/// Whether a bin was the right one for an object.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Verdict {
    Correct,
    UnknownCorrect,
    KnownToUnknown,
    Wrong,
}

impl Verdict {
    fn is_correct(self) -> bool {
        matches!(self, Verdict::Correct | Verdict::UnknownCorrect)
    }

    fn describe(self) -> &'static str {
        match self {
            Verdict::Correct => "binned correctly",
            Verdict::UnknownCorrect => "unknown object to the unknown bin: correct",
            Verdict::KnownToUnknown => "known object to the unknown bin",
            Verdict::Wrong => "binned wrongly",
        }
    }
}

fn judge(truth: Option<usize>, bin: Bin, classes: usize) -> Verdict {
    match (truth.filter(|&c| c < classes), bin) {
        (Some(c), Bin::Class(b)) if c == b => Verdict::Correct,
        (None, Bin::Unknown) => Verdict::UnknownCorrect,
        (Some(_), Bin::Unknown) => Verdict::KnownToUnknown,
        _ => Verdict::Wrong,
    }
}

fn score(outcome: &mut Outcome, table: &impl Table, binned: &[(ObjectKey, Bin)], classes: usize) {
    let Some(left) = table.objects_on_table() else {
        outcome.unknown = binned.iter().filter(|(_, b)| *b == Bin::Unknown).count();
        return;
    };
    for &(key, bin) in binned {
        let truth = table.truth(key).filter(|&c| c < classes);
        if judge(truth, bin, classes).is_correct() {
            outcome.correct += 1;
            if let Some(c) = truth {
                outcome.per_class[c].1 += 1;
            }
        } else {
            outcome.wrong += 1;
        }
        if bin == Bin::Unknown {
            outcome.unknown += 1;
        }
    }
    outcome.left = left.len();
}
