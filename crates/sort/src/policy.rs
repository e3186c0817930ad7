//! Policies: given the tracked objects and their beliefs, what to do next.
//!
//! Every policy sees only beliefs and geometry, never ground truth.

use std::fmt;
use std::str::FromStr;

use rand::RngExt;
use serde::{Deserialize, Serialize};

use crate::belief::entropy;
use crate::tracker::Track;
use crate::{Belief, Bin};

/// The policies by name.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum PolicyKind {
    /// Classify once, bin every object by its most probable class, no interaction.
    SingleShot,
    /// Objects in random order, each binned by its most probable class at that moment.
    Random,
    /// The paper's Algorithm 1: bin the most confident object if its confidence exceeds `tau`,
    /// otherwise move the least confident one to a clear spot and look again.
    GpIpm {
        /// Confidence threshold τ.
        tau: f64,
    },
    /// As GP-IPM, but the views of each tracked object are fused, so a second look adds to the
    /// first instead of replacing it.
    Fused {
        /// Confidence threshold τ on the fused belief.
        tau: f64,
    },
    /// Decide between binning and each possible move by the expected value of another look,
    /// predicted with a [`ViewModel`]: a move is made when the expected gain in the chance of
    /// binning correctly exceeds `min_gain` per unit of action cost.
    InfoGain {
        /// Smallest expected gain in correct-binning probability per unit cost worth a move.
        min_gain: f64,
    },
    /// Trust only views of an object standing clear of the others where the loop placed it
    /// (and, if calibration says they can be trusted, clear first looks): bin an object when
    /// those views, fused, exceed `tau`; move objects not yet placed to a clear spot first (the
    /// most visible first: in a heap, the one on top), then take another look at placed
    /// objects still below `tau` (least confident first).
    Isolate {
        /// Confidence threshold τ on the fused clear views.
        tau: f64,
    },
}

impl PolicyKind {
    /// Every policy with its default parameters, in report order.
    pub fn all() -> Vec<PolicyKind> {
        vec![
            PolicyKind::SingleShot,
            PolicyKind::Random,
            PolicyKind::GpIpm { tau: 0.7 },
            PolicyKind::Fused { tau: 0.7 },
            PolicyKind::InfoGain { min_gain: 0.02 },
            PolicyKind::Isolate { tau: 0.7 },
        ]
    }

    /// The policy's name, as parsed.
    pub fn name(&self) -> &'static str {
        match self {
            PolicyKind::SingleShot => "single-shot",
            PolicyKind::Random => "random",
            PolicyKind::GpIpm { .. } => "gp-ipm",
            PolicyKind::Fused { .. } => "fused",
            PolicyKind::InfoGain { .. } => "info-gain",
            PolicyKind::Isolate { .. } => "isolate",
        }
    }
}

impl fmt::Display for PolicyKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PolicyKind::GpIpm { tau } | PolicyKind::Fused { tau } | PolicyKind::Isolate { tau } => {
                write!(f, "{}:{}", self.name(), short(*tau))
            }
            PolicyKind::InfoGain { min_gain } => {
                write!(f, "{}:{}", self.name(), short(*min_gain))
            }
            _ => f.write_str(self.name()),
        }
    }
}

/// A parameter with at most three decimals, trailing zeros dropped (names stay readable).
fn short(v: f64) -> String {
    let s = format!("{v:.3}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// A policy name that is not one of ours, or a bad parameter.
#[derive(Debug, thiserror::Error)]
#[error(
    "unknown policy {0:?}: expected single-shot, random, gp-ipm[:TAU], fused[:TAU], info-gain[:GAIN] or isolate[:TAU]"
)]
pub struct UnknownPolicy(String);

impl FromStr for PolicyKind {
    type Err = UnknownPolicy;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let (name, param) = match s.split_once(':') {
            Some((n, p)) => (n, Some(p)),
            None => (s, None),
        };
        let value = |default: f64| -> Result<f64, UnknownPolicy> {
            match param {
                None => Ok(default),
                Some(p) => p
                    .parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite() && *v >= 0.0)
                    .ok_or_else(|| UnknownPolicy(s.to_string())),
            }
        };
        let kind = match name {
            "single-shot" if param.is_none() => PolicyKind::SingleShot,
            "random" if param.is_none() => PolicyKind::Random,
            "gp-ipm" => PolicyKind::GpIpm { tau: value(0.7)? },
            "fused" => PolicyKind::Fused { tau: value(0.7)? },
            "info-gain" => PolicyKind::InfoGain {
                min_gain: value(0.02)?,
            },
            "isolate" => PolicyKind::Isolate { tau: value(0.7)? },
            _ => return Err(UnknownPolicy(s.to_string())),
        };
        Ok(kind)
    }
}

/// How a new view of an object of class `c` tends to be classified: `p[c][k]` is the chance a
/// single view of a class-`c` object comes out as class `k` (the row-normalised confusion
/// matrix of held-out views). The info-gain policy predicts the value of a look with it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ViewModel {
    /// Row-stochastic matrix, true class × predicted class.
    pub p: Vec<Vec<f64>>,
}

impl ViewModel {
    /// From confusion counts (true × predicted), with add-one smoothing so that no outcome is
    /// ever impossible.
    pub fn from_confusion(counts: &[Vec<usize>]) -> Self {
        let p = counts
            .iter()
            .map(|row| {
                let total: usize = row.iter().sum::<usize>() + row.len();
                row.iter().map(|&c| (c + 1) as f64 / total as f64).collect()
            })
            .collect();
        ViewModel { p }
    }

    /// A symmetric model: a view is right with probability `accuracy`, otherwise uniformly
    /// wrong.
    pub fn symmetric(classes: usize, accuracy: f64) -> Self {
        let wrong = (1.0 - accuracy) / (classes.saturating_sub(1).max(1)) as f64;
        let p = (0..classes)
            .map(|c| {
                (0..classes)
                    .map(|k| if k == c { accuracy } else { wrong })
                    .collect()
            })
            .collect();
        ViewModel { p }
    }

    /// Expected value of one more view of an object believed to be `belief`:
    /// `(expected entropy reduction in nats, expected gain in max-probability)`.
    pub fn value_of_a_look(&self, belief: &Belief) -> (f64, f64) {
        let prior = &belief.proba;
        let c_n = prior.len();
        let (h0, a0) = (entropy(prior), belief.best().1);
        let (mut h1, mut a1) = (0.0, 0.0);
        for k in 0..c_n {
            let joint: Vec<f64> = (0..c_n).map(|c| prior[c] * self.p[c][k]).collect();
            let pk: f64 = joint.iter().sum();
            if pk <= 0.0 {
                continue;
            }
            let post: Vec<f64> = joint.iter().map(|j| j / pk).collect();
            h1 += pk * entropy(&post);
            a1 += pk * post.iter().copied().fold(0.0, f64::max);
        }
        (h0 - h1, a1 - a0)
    }
}

/// What to do next.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum Decision {
    /// Put the object of a track into a bin.
    Bin {
        /// Track id.
        track: usize,
        /// The bin.
        bin: Bin,
        /// Why, for the log.
        reason: String,
        /// The belief the choice rests on: the trusted views' for `isolate`, the fused one for
        /// the threshold policies, the latest for single-shot. An instruction names the bin's
        /// class with this confidence. (Not logged: the episode log keeps its fields.)
        #[serde(skip)]
        on: Belief,
    },
    /// Move the object of a track to a clear spot and look again.
    Move {
        /// Track id.
        track: usize,
        /// Why, for the log.
        reason: String,
    },
    /// Nothing left to do.
    Stop,
}

impl Decision {
    /// Why the policy chose this (empty for a stop).
    pub fn reason(&self) -> &str {
        match self {
            Decision::Bin { reason, .. } | Decision::Move { reason, .. } => reason,
            Decision::Stop => "",
        }
    }

    /// The track acted on (`None` for a stop).
    pub fn track(&self) -> Option<usize> {
        match self {
            Decision::Bin { track, .. } | Decision::Move { track, .. } => Some(*track),
            Decision::Stop => None,
        }
    }
}

/// A policy with its shared settings.
#[derive(Clone, Debug)]
pub struct Policy {
    /// Which policy.
    pub kind: PolicyKind,
    /// Moves allowed per object before it must be decided.
    pub max_moves: usize,
    /// When an object must be decided and its confidence is below this, it goes to the
    /// unknown bin instead of a class bin (`None`: always a class bin).
    pub unknown_below: Option<f64>,
    /// Cost of a move (with its extra observation) relative to a pick.
    pub move_cost: f64,
    /// The view model for the info-gain policy.
    pub view_model: ViewModel,
    /// The isolate policy trusts a view of an object at least this far (metres) from every
    /// other segment.
    pub clear_gap: f32,
    /// The isolate policy also trusts the first look at an object standing clear where it was
    /// found when its confidence exceeds this (1 or more: never; views in a heap mislead).
    pub first_look_tau: f64,
    /// Put an object the model calls unknown (every view of it like none of the trained
    /// classes, [`Belief::is_unknown`]) into the unknown bin instead of its most probable
    /// class. Off in the paper's study, whose policies bin by class probabilities alone; on for
    /// a real table, where the goal says what happens to unknown objects.
    pub bin_unknown: bool,
}

/// Default [`Policy::clear_gap`]: the simulated world leaves 2 cm around an object it moves,
/// and sensor noise eats a few millimetres of that.
pub const CLEAR_GAP: f32 = 0.015;

impl Policy {
    /// A policy with default settings over `classes` classes.
    pub fn new(kind: PolicyKind, classes: usize) -> Self {
        Policy {
            kind,
            max_moves: 2,
            unknown_below: None,
            move_cost: 1.5,
            view_model: ViewModel::symmetric(classes, 0.8),
            clear_gap: CLEAR_GAP,
            first_look_tau: 1.0,
            bin_unknown: false,
        }
    }

    /// Whether the loop should observe the table again after a pick. Single-shot plans
    /// everything from its first look.
    pub fn observes_after_pick(&self) -> bool {
        !matches!(self.kind, PolicyKind::SingleShot)
    }

    /// Choose the next action for the current tracks. With `may_move` false no object is moved
    /// (the loop reserves its last actions for picking what is still on the table).
    pub fn decide(&self, tracks: &[Track], may_move: bool, rng: &mut impl rand::Rng) -> Decision {
        let decision = self.choose(tracks, may_move, rng);
        self.heed_the_hand(tracks, may_move, decision)
    }

    /// The unknown bin for an object the model calls unknown (with [`Policy::bin_unknown`]),
    /// and no bin the hand has refused for an object: it is moved for a new look, or, when it
    /// cannot be, goes to the unknown bin.
    fn heed_the_hand(&self, tracks: &[Track], may_move: bool, decision: Decision) -> Decision {
        let Decision::Bin {
            track,
            mut bin,
            mut reason,
            mut on,
        } = decision
        else {
            return decision;
        };
        let t = tracks
            .iter()
            .find(|t| t.id == track)
            .expect("policies choose existing tracks");
        // Judged by its views standing clear when it has any: in a heap a segment is often a
        // part of its object or two objects, and its novelty says little (docs/classify.md,
        // "Unknown in a heap"). The belief the instruction words carries that novelty.
        let novelty = t.judged_novelty(self.clear_gap);
        if self.bin_unknown {
            on = on.with_novelty(novelty);
        }
        if self.bin_unknown && matches!(bin, Bin::Class(_)) && novelty.is_some_and(|n| n > 1.0) {
            bin = Bin::Unknown;
            reason = format!(
                "{reason}, but like none of the trained classes (novelty {:.2})",
                novelty.unwrap_or(f64::NAN)
            );
        }
        if t.refused.contains(&bin) {
            if self.can_move(t, may_move) {
                return Decision::Move {
                    track,
                    reason: format!("the hand refused {bin}: another look"),
                };
            }
            if bin != Bin::Unknown {
                reason = format!("the hand refused {bin} and it cannot be moved");
                bin = Bin::Unknown;
            }
        }
        Decision::Bin {
            track,
            bin,
            reason,
            on,
        }
    }

    fn choose(&self, tracks: &[Track], may_move: bool, rng: &mut impl rand::Rng) -> Decision {
        if tracks.is_empty() {
            return Decision::Stop;
        }
        match self.kind {
            PolicyKind::SingleShot => {
                let t = most_confident(tracks, |t| &t.latest);
                self.bin(t, &t.latest, "single shot: most probable class".into())
            }
            PolicyKind::Random => {
                let t = &tracks[rng.random_range(0..tracks.len())];
                self.bin(t, &t.latest, "random order: most probable class now".into())
            }
            PolicyKind::GpIpm { tau } => self.threshold(tracks, tau, may_move, |t| &t.latest),
            PolicyKind::Fused { tau } => self.threshold(tracks, tau, may_move, |t| &t.fused),
            PolicyKind::InfoGain { min_gain } => self.info_gain(tracks, min_gain, may_move),
            PolicyKind::Isolate { tau } => self.isolate(tracks, tau, may_move),
        }
    }

    fn movable<'a>(
        &'a self,
        tracks: &'a [Track],
        may_move: bool,
    ) -> impl Iterator<Item = &'a Track> + 'a {
        tracks.iter().filter(move |t| self.can_move(t, may_move))
    }

    /// Whether `t` may be moved now: moves are allowed and it has neither used its move budget
    /// nor failed to move.
    fn can_move(&self, t: &Track, may_move: bool) -> bool {
        may_move && !self.must_decide(t)
    }

    fn threshold(
        &self,
        tracks: &[Track],
        tau: f64,
        may_move: bool,
        view: impl Fn(&Track) -> &Belief,
    ) -> Decision {
        let best = most_confident(tracks, &view);
        let conf = view(best).best().1;
        if conf > tau {
            return self.bin(
                best,
                view(best),
                format!("confidence {:.d$} > τ {tau:.d$}", conf, d = digits(tau)),
            );
        }
        let least = self.movable(tracks, may_move).min_by(|a, b| {
            view(a)
                .best()
                .1
                .total_cmp(&view(b).best().1)
                .then(a.id.cmp(&b.id))
        });
        match least {
            Some(t) => Decision::Move {
                track: t.id,
                reason: format!(
                    "no confidence above τ {tau:.d$}; least confident {:.d$}",
                    view(t).best().1,
                    d = digits(tau)
                ),
            },
            None => self.decide_anyway(best, view(best), tau),
        }
    }

    fn info_gain(&self, tracks: &[Track], min_gain: f64, may_move: bool) -> Decision {
        let vm = &self.view_model;
        let candidate = self
            .movable(tracks, may_move)
            .map(|t| (t, vm.value_of_a_look(&t.fused)))
            .max_by(|a, b| a.1.0.total_cmp(&b.1.0).then(b.0.id.cmp(&a.0.id)));
        if let Some((t, (dh, da))) = candidate
            && da / self.move_cost > min_gain
        {
            return Decision::Move {
                track: t.id,
                reason: format!(
                    "a look is worth {dh:.3} nats, +{da:.3} chance of a correct bin (cost {})",
                    self.move_cost
                ),
            };
        }
        let best = most_confident(tracks, |t| &t.fused);
        let conf = best.fused.best().1;
        if self.must_decide(best) {
            return self.decide_anyway(best, &best.fused, 0.0);
        }
        self.bin(
            best,
            &best.fused,
            format!("no look worth its cost; most confident {conf:.3}"),
        )
    }

    /// What the isolate policy believes about a track and the threshold that belief must pass:
    /// its views after being placed clear (τ), else its first look if it stood clear there
    /// (the calibrated first-look threshold), else nothing.
    fn trusted(&self, t: &Track, tau: f64) -> Option<(Belief, f64)> {
        let gap = self.clear_gap;
        t.placed_clear_belief(gap).map(|b| (b, tau)).or_else(|| {
            t.first_look_clear(gap)
                .filter(|_| self.first_look_tau < 1.0)
                .map(|b| (b.clone(), self.first_look_tau))
        })
    }

    fn isolate(&self, tracks: &[Track], tau: f64, may_move: bool) -> Decision {
        let trusted: Vec<(&Track, Belief, f64)> = tracks
            .iter()
            .filter_map(|t| self.trusted(t, tau).map(|(b, th)| (t, b, th)))
            .collect();
        let sure = trusted
            .iter()
            .filter(|(_, b, th)| b.best().1 > *th)
            .max_by(|a, b| {
                a.1.best()
                    .1
                    .total_cmp(&b.1.best().1)
                    .then(b.0.id.cmp(&a.0.id))
            });
        if let Some((t, b, th)) = sure {
            return self.bin(
                t,
                b,
                format!(
                    "trusted view(s) ({}): confidence {:.d$} > τ {th:.d$}",
                    b.views,
                    b.best().1,
                    d = digits(*th)
                ),
            );
        }
        // A view in a heap is not evidence; the first clear look at an object is worth more
        // than a second one at an object already seen placed alone.
        let gap = self.clear_gap;
        let unplaced = self
            .movable(tracks, may_move)
            .filter(|t| t.placed_clear_belief(gap).is_none())
            .max_by(|a, b| {
                a.detection
                    .pixels
                    .len()
                    .cmp(&b.detection.pixels.len())
                    .then(b.id.cmp(&a.id))
            });
        if let Some(t) = unplaced {
            return Decision::Move {
                track: t.id,
                reason: format!(
                    "not yet seen placed clear ({:.1} cm from the nearest segment); most visible",
                    100.0 * t.detection.clearance
                ),
            };
        }
        let unsure = trusted
            .iter()
            .filter(|(t, ..)| self.can_move(t, may_move))
            .min_by(|a, b| {
                a.1.best()
                    .1
                    .total_cmp(&b.1.best().1)
                    .then(a.0.id.cmp(&b.0.id))
            });
        if let Some((t, b, th)) = unsure {
            return Decision::Move {
                track: t.id,
                reason: format!(
                    "placed clear but unsure ({:.d$} ≤ τ {th:.d$}): another look",
                    b.best().1,
                    d = digits(*th)
                ),
            };
        }
        let best_trusted = trusted.iter().max_by(|a, b| {
            a.1.best()
                .1
                .total_cmp(&b.1.best().1)
                .then(b.0.id.cmp(&a.0.id))
        });
        match best_trusted {
            Some((t, b, th)) => self.decide_anyway(t, b, *th),
            None => {
                let t = most_confident(tracks, |t| &t.latest);
                self.decide_anyway(t, &t.latest, tau)
            }
        }
    }

    fn must_decide(&self, t: &Track) -> bool {
        t.immovable || t.moves >= self.max_moves
    }

    /// Bin an object that has used up its moves (or cannot be moved): its class, or the unknown
    /// bin if it is still below `unknown_below`.
    fn decide_anyway(&self, t: &Track, belief: &Belief, tau: f64) -> Decision {
        let (class, conf) = belief.best();
        match self.unknown_below {
            Some(floor) if conf < floor => Decision::Bin {
                track: t.id,
                bin: Bin::Unknown,
                reason: format!("still unsure ({conf:.3} < {floor}) after {} moves", t.moves),
                on: belief.clone(),
            },
            _ => Decision::Bin {
                track: t.id,
                bin: Bin::Class(class),
                reason: {
                    let d = digits(tau);
                    let below = if tau > 0.0 {
                        format!(" ≤ τ {tau:.d$}")
                    } else {
                        String::new()
                    };
                    format!("out of moves: best guess {conf:.d$}{below}")
                },
                on: belief.clone(),
            },
        }
    }

    fn bin(&self, t: &Track, belief: &Belief, reason: String) -> Decision {
        Decision::Bin {
            track: t.id,
            bin: Bin::Class(belief.best().0),
            reason,
            on: belief.clone(),
        }
    }
}

fn most_confident(tracks: &[Track], view: impl Fn(&Track) -> &Belief) -> &Track {
    tracks
        .iter()
        .max_by(|a, b| {
            view(a)
                .best()
                .1
                .total_cmp(&view(b).best().1)
                .then(b.id.cmp(&a.id))
        })
        .expect("tracks is not empty")
}

/// Decimals that show how far a threshold near 1 is from 1 (at least 3, at most 9): a
/// calibrated τ is often 0.99998, which three decimals print as 1.000, and a reason reading
/// "confidence 1.000 > τ 1.000" says nothing. Confidences beside it get as many.
fn digits(tau: f64) -> usize {
    let gap = 1.0 - tau;
    if !(gap > 0.0 && gap < 1.0) {
        return 3;
    }
    ((-gap.log10()).ceil() as usize + 1).clamp(3, 9)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Detection;
    use rand::SeedableRng;

    fn track(id: usize, p: Vec<f64>, moves: usize) -> Track {
        let b = Belief::new(p, None);
        Track {
            id,
            detection: Detection {
                pixels: vec![],
                centroid: [0.0; 3],
                belief: b.clone(),
                clearance: crate::clearance::CLEARANCE_CAP,
            },
            latest: b.clone(),
            fused: b.clone(),
            poses: vec![b],
            pose_clearance: vec![crate::clearance::CLEARANCE_CAP],
            new_pose: false,
            moves,
            immovable: false,
            spot_known: true,
            refused: Vec::new(),
            left: false,
            fallen: false,
        }
    }

    /// A track seen only in a heap: `clearance` from its neighbour, `points` visible.
    fn in_heap(id: usize, p: Vec<f64>, clearance: f32, points: usize) -> Track {
        let mut t = track(id, p, 0);
        t.detection.clearance = clearance;
        t.detection.pixels = (0..points as u32).collect();
        t.pose_clearance = vec![clearance];
        t
    }

    /// A track first seen in a heap, then moved once and seen clear with belief `p`.
    fn placed(id: usize, p: Vec<f64>) -> Track {
        let mut t = track(id, p.clone(), 1);
        t.poses = vec![Belief::new(vec![0.99, 0.01], None), Belief::new(p, None)];
        t.pose_clearance = vec![0.0, crate::clearance::CLEARANCE_CAP];
        t
    }

    #[test]
    fn isolate_trusts_only_placed_clear_views_and_uncovers_the_heap_top_first() {
        let p = Policy::new(PolicyKind::Isolate { tau: 0.8 }, 2);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        // A heap view is ignored however sure; the most visible unplaced object moves first.
        let heap = vec![
            in_heap(0, vec![0.99, 0.01], 0.0, 100),
            in_heap(1, vec![0.6, 0.4], 0.002, 900),
            placed(2, vec![0.3, 0.7]),
        ];
        let decide = |p: &Policy, t: &[Track], may_move, rng: &mut rand_chacha::ChaCha8Rng| match p
            .decide(t, may_move, rng)
        {
            Decision::Bin { track, bin, .. } => (track, Some(bin)),
            Decision::Move { track, .. } => (track, None),
            Decision::Stop => panic!("tracks left"),
        };
        assert_eq!(decide(&p, &heap, true, &mut rng), (1, None));
        // A placed object above τ is binned before anything moves; its heap view does not count.
        let mut sure = heap.clone();
        sure[2] = placed(2, vec![0.1, 0.9]);
        assert_eq!(decide(&p, &sure, true, &mut rng), (2, Some(Bin::Class(1))));
        // Nothing left in a heap: the unsure placed object gets another look.
        assert_eq!(decide(&p, &heap[2..], true, &mut rng), (2, None));
        // No moves left: the placed view decides, not the heap's confident one.
        assert_eq!(decide(&p, &heap, false, &mut rng), (2, Some(Bin::Class(1))));
        // Only heap views and no moves: the best of them, rather than nothing.
        assert_eq!(
            decide(&p, &heap[..2], false, &mut rng),
            (0, Some(Bin::Class(0)))
        );
        // A clear first look is trusted only when calibration gave it a threshold.
        let first = vec![track(3, vec![0.95, 0.05], 0)];
        assert_eq!(decide(&p, &first, true, &mut rng), (3, None));
        let trusting = Policy {
            first_look_tau: 0.9,
            ..p.clone()
        };
        assert_eq!(
            decide(&trusting, &first, true, &mut rng),
            (3, Some(Bin::Class(0)))
        );
    }

    #[test]
    fn names_parse_and_print_back() {
        for k in PolicyKind::all() {
            assert_eq!(k.to_string().parse::<PolicyKind>().unwrap(), k);
        }
        assert_eq!(
            "gp-ipm".parse::<PolicyKind>().unwrap(),
            PolicyKind::GpIpm { tau: 0.7 }
        );
        assert!("gp-ipm:x".parse::<PolicyKind>().is_err());
        assert!("greedy".parse::<PolicyKind>().is_err());
        assert!("random:3".parse::<PolicyKind>().is_err());
    }

    #[test]
    fn gp_ipm_bins_above_tau_and_moves_the_least_confident_below() {
        let p = Policy::new(PolicyKind::GpIpm { tau: 0.7 }, 2);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let ts = vec![track(0, vec![0.8, 0.2], 0), track(1, vec![0.55, 0.45], 0)];
        assert!(matches!(
            p.decide(&ts, true, &mut rng),
            Decision::Bin {
                track: 0,
                bin: Bin::Class(0),
                ..
            }
        ));
        let ts = vec![track(0, vec![0.3, 0.7], 0), track(1, vec![0.55, 0.45], 0)];
        assert!(matches!(
            p.decide(&ts, true, &mut rng),
            Decision::Move { track: 1, .. }
        ));
        // Out of moves: decide anyway, or the unknown bin when asked for one.
        let ts = vec![track(0, vec![0.4, 0.6], 2)];
        assert!(matches!(
            p.decide(&ts, true, &mut rng),
            Decision::Bin {
                bin: Bin::Class(1),
                ..
            }
        ));
        let strict = Policy {
            unknown_below: Some(0.65),
            ..p
        };
        assert!(matches!(
            strict.decide(&ts, true, &mut rng),
            Decision::Bin {
                bin: Bin::Unknown,
                ..
            }
        ));
        assert_eq!(strict.decide(&[], true, &mut rng), Decision::Stop);
    }

    /// A τ near 1 prints with the digits that tell it from 1, and so does the confidence
    /// compared with it; an ordinary τ keeps three decimals.
    #[test]
    fn reasons_print_a_tau_near_one_with_enough_digits() {
        assert_eq!(digits(0.7), 3);
        assert_eq!(digits(0.999_982_9), 6);
        assert_eq!(digits(1.0), 3);
        assert_eq!(digits(f64::NAN), 3);
        assert_eq!(digits(1.0 - 1e-15), 9);
        let p = Policy::new(PolicyKind::GpIpm { tau: 0.999_982_9 }, 2);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let ts = vec![track(0, vec![0.999_999, 0.000_001], 0)];
        let Decision::Bin { reason, .. } = p.decide(&ts, true, &mut rng) else {
            panic!("a confidence above τ is binned");
        };
        assert_eq!(reason, "confidence 0.999999 > τ 0.999983");
        let ts = vec![track(0, vec![0.99, 0.01], 0)];
        let Decision::Move { reason, .. } = p.decide(&ts, true, &mut rng) else {
            panic!("below τ it moves");
        };
        assert_eq!(
            reason,
            "no confidence above τ 0.999983; least confident 0.990000"
        );
    }

    #[test]
    fn without_moves_left_every_policy_bins() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let ts = vec![track(0, vec![0.3, 0.7], 0), track(1, vec![0.55, 0.45], 0)];
        for kind in PolicyKind::all() {
            let p = Policy::new(kind, 2);
            let d = p.decide(&ts, false, &mut rng);
            assert!(matches!(d, Decision::Bin { .. }), "{kind}: {d:?}");
        }
        // With moves allowed the unsure pair is worth another look for the interactive ones.
        let p = Policy::new(PolicyKind::InfoGain { min_gain: 0.02 }, 2);
        assert!(matches!(
            p.decide(&ts, true, &mut rng),
            Decision::Move { .. }
        ));
    }

    #[test]
    fn a_look_is_worth_most_for_an_unsure_object_and_nothing_for_a_blind_sensor() {
        let vm = ViewModel::symmetric(3, 0.8);
        let (dh_unsure, da_unsure) = vm.value_of_a_look(&Belief::new(vec![0.4, 0.35, 0.25], None));
        let (dh_sure, da_sure) = vm.value_of_a_look(&Belief::new(vec![0.98, 0.01, 0.01], None));
        assert!(dh_unsure > dh_sure && da_unsure > da_sure);
        assert!(da_unsure > 0.1);
        let blind = ViewModel::symmetric(3, 1.0 / 3.0);
        let (dh, da) = blind.value_of_a_look(&Belief::new(vec![0.4, 0.35, 0.25], None));
        assert!(dh.abs() < 1e-12 && da.abs() < 1e-12);
    }

    #[test]
    fn confusion_counts_are_smoothed_rows() {
        let vm = ViewModel::from_confusion(&[vec![8, 0], vec![1, 9]]);
        assert!((vm.p[0][0] - 0.9).abs() < 1e-12);
        assert!((vm.p[0][1] - 0.1).abs() < 1e-12);
        assert!((vm.p[1].iter().sum::<f64>() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn a_refused_bin_is_never_chosen_again_and_unknown_objects_go_to_the_unknown_bin() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let mut p = Policy::new(PolicyKind::GpIpm { tau: 0.9 }, 2);
        let mut t = track(0, vec![0.97, 0.03], 0);
        assert!(matches!(
            p.decide(std::slice::from_ref(&t), true, &mut rng),
            Decision::Bin {
                bin: Bin::Class(0),
                ..
            }
        ));
        t.refused.push(Bin::Class(0));
        assert!(matches!(
            p.decide(std::slice::from_ref(&t), true, &mut rng),
            Decision::Move { track: 0, .. }
        ));
        assert!(matches!(
            p.decide(std::slice::from_ref(&t), false, &mut rng),
            Decision::Bin {
                bin: Bin::Unknown,
                ..
            }
        ));
        let novel = unlike(track(1, vec![0.97, 0.03], 0), 1.4);
        assert!(matches!(
            p.decide(std::slice::from_ref(&novel), true, &mut rng),
            Decision::Bin {
                bin: Bin::Class(0),
                ..
            }
        ));
        p.bin_unknown = true;
        assert!(matches!(
            p.decide(std::slice::from_ref(&novel), true, &mut rng),
            Decision::Bin {
                bin: Bin::Unknown,
                ..
            }
        ));
        // Called unknown in a heap and never seen clear: the unknown bin.
        let pressed = unlike(in_heap(2, vec![0.97, 0.03], 0.0, 500), 1.4);
        assert!(matches!(
            p.decide(std::slice::from_ref(&pressed), true, &mut rng),
            Decision::Bin {
                bin: Bin::Unknown,
                ..
            }
        ));
        // Judged by its clear look when it has one: familiar standing clear, its class bin,
        // however unlike the training views it looked in the heap.
        let mut moved = unlike(in_heap(3, vec![0.97, 0.03], 0.0, 500), 1.8);
        let familiar = Belief::new(vec![0.97, 0.03], None).with_novelty(Some(0.6));
        moved.poses.push(familiar.clone());
        moved.pose_clearance.push(2.0 * CLEAR_GAP);
        moved.fused = moved.poses[0].fuse(&familiar);
        assert!(
            moved.fused.is_unknown(),
            "the heap look still weighs in the fused belief"
        );
        let decided = p.decide(std::slice::from_ref(&moved), true, &mut rng);
        let Decision::Bin {
            bin: Bin::Class(0),
            on,
            ..
        } = decided
        else {
            panic!("{decided:?}");
        };
        // The instruction's belief says the novelty it was judged by, not the heap's.
        assert_eq!(on.novelty, Some(0.6));
    }

    /// `t` with every view `novelty` times the threshold unlike the training views.
    fn unlike(mut t: Track, novelty: f64) -> Track {
        for b in &mut t.poses {
            *b = b.clone().with_novelty(Some(novelty));
        }
        t.fused = t.fused.clone().with_novelty(Some(novelty));
        t.latest = t.latest.clone().with_novelty(Some(novelty));
        t
    }
}
