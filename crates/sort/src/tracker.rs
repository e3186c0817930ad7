//! Keeping track of which detection is which object across observations, from geometry alone
//! (no ground truth): nearest centroid within a gate, with a moved object expected at the spot
//! it was moved to, or (when a person moved it "somewhere clear") at the clearest new segment.

use gpsort_cloud::Point;
use serde::Serialize;

use crate::clearance::dist2;
use crate::{Belief, Bin, Detection};

/// One object followed across observations.
#[derive(Clone, Debug, Serialize)]
pub struct Track {
    /// Stable id within an episode.
    pub id: usize,
    /// The latest detection of this object.
    pub detection: Detection,
    /// The latest view's belief alone.
    pub latest: Belief,
    /// The views of this object fused, one per pose it was seen in.
    pub fused: Belief,
    /// The latest belief from each pose: re-observing an object that has not moved gives a
    /// nearly identical view, not independent evidence, so it replaces that pose's belief
    /// instead of being fused again.
    pub poses: Vec<Belief>,
    /// The clearance of the detection each pose's belief came from (parallel to `poses`).
    pub pose_clearance: Vec<f32>,
    /// Whether the object was moved since the last observation.
    pub new_pose: bool,
    /// How often the loop has moved it.
    pub moves: usize,
    /// True once a move failed for lack of space.
    pub immovable: bool,
    /// Whether the spot it was last moved to is known ([`Tracker::moved`]) or not
    /// ([`Tracker::moved_somewhere`]).
    pub spot_known: bool,
    /// Bins the hand refused for this object ("that is not what I see").
    pub refused: Vec<Bin>,
    /// The sorting goal leaves this object on the table: no more actions on it.
    pub left: bool,
    /// Its last move left it tilted or lying: the view of that pose is not trusted as a view
    /// of an object standing clear.
    pub fallen: bool,
}

/// Associates detections with tracks.
#[derive(Clone, Debug)]
pub struct Tracker {
    tracks: Vec<Track>,
    next_id: usize,
    gate: f32,
    unmoved: Vec<usize>,
}

/// How much wider the gate is for an object the loop has just moved.
const MOVED_GATE_FACTOR: f32 = 3.0;

impl Tracker {
    /// A tracker matching detections to tracks whose centroid is within `gate` metres.
    pub fn new(gate: f32) -> Self {
        Tracker {
            tracks: Vec::new(),
            next_id: 0,
            gate,
            unmoved: Vec::new(),
        }
    }

    /// The current tracks, one per object in the latest observation.
    pub fn tracks(&self) -> &[Track] {
        &self.tracks
    }

    /// Look up a track by id.
    pub fn get(&self, id: usize) -> Option<&Track> {
        self.tracks.iter().find(|t| t.id == id)
    }

    /// Replace the tracks by the detections of a new observation. Each detection continues the
    /// nearest unclaimed track within the gate (closest pairs first) and fuses its belief into
    /// that track's; the rest start new tracks. Tracks seen in no detection are dropped.
    pub fn update(&mut self, detections: Vec<Detection>) {
        let mut pairs: Vec<(f32, usize, usize)> = Vec::new();
        for (d, det) in detections.iter().enumerate() {
            for (t, track) in self.tracks.iter().enumerate() {
                let e = dist2(&det.centroid, &track.detection.centroid);
                // A moved object is expected where it was put, but what the sensor sees of it
                // from there (hence its centroid) is not known in advance: a wider gate. The
                // spot was chosen clear of everything else, so nothing else is near.
                let gate = if track.new_pose {
                    MOVED_GATE_FACTOR * self.gate
                } else {
                    self.gate
                };
                if e <= gate * gate {
                    pairs.push((e, d, t));
                }
            }
        }
        pairs.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
        let mut det_track = vec![None; detections.len()];
        let mut claimed = vec![false; self.tracks.len()];
        for (_, d, t) in pairs {
            if det_track[d].is_none() && !claimed[t] {
                det_track[d] = Some(t);
                claimed[t] = true;
            }
        }
        // An object a person moved "somewhere clear" is where nothing was before: it takes the
        // new segment standing clearest of the others (the instruction asked for a clear spot).
        for (t, track) in self.tracks.iter().enumerate() {
            if claimed[t] || !track.new_pose || track.spot_known {
                continue;
            }
            let new_segment = (0..detections.len())
                .filter(|&d| det_track[d].is_none())
                .filter(|&d| {
                    self.tracks.iter().all(|o| {
                        dist2(&detections[d].centroid, &o.detection.centroid)
                            > self.gate * self.gate
                    })
                })
                .max_by(|&a, &b| {
                    detections[a]
                        .clearance
                        .total_cmp(&detections[b].clearance)
                        .then(b.cmp(&a))
                });
            if let Some(d) = new_segment {
                det_track[d] = Some(t);
                claimed[t] = true;
            }
        }
        let old = std::mem::take(&mut self.tracks);
        for (det, t) in detections.into_iter().zip(det_track) {
            let track = match t {
                Some(t) => {
                    let prev = &old[t];
                    let mut poses = prev.poses.clone();
                    let mut pose_clearance = prev.pose_clearance.clone();
                    // Said to be moved "somewhere clear", yet where it was: not a new pose, so
                    // not new evidence (a person may have moved another object instead).
                    let unmoved = prev.new_pose
                        && !prev.spot_known
                        && dist2(&det.centroid, &prev.detection.centroid) <= self.gate * self.gate;
                    if unmoved {
                        self.unmoved.push(prev.id);
                    }
                    if (prev.new_pose && !unmoved) || poses.is_empty() {
                        poses.push(det.belief.clone());
                        // A pose it fell into is fused as evidence, never trusted as a view
                        // of it standing clear (see `placed_clear_belief`).
                        pose_clearance.push(if prev.fallen { 0.0 } else { det.clearance });
                    } else {
                        *poses.last_mut().expect("not empty") = det.belief.clone();
                        *pose_clearance.last_mut().expect("parallel to poses") =
                            if prev.fallen { 0.0 } else { det.clearance };
                    }
                    Track {
                        id: prev.id,
                        fused: fuse_all(&poses),
                        poses,
                        pose_clearance,
                        new_pose: false,
                        latest: det.belief.clone(),
                        detection: det,
                        moves: prev.moves,
                        immovable: prev.immovable,
                        spot_known: true,
                        refused: prev.refused.clone(),
                        left: prev.left,
                        fallen: prev.fallen,
                    }
                }
                None => {
                    self.next_id += 1;
                    Track {
                        id: self.next_id - 1,
                        fused: det.belief.clone(),
                        poses: vec![det.belief.clone()],
                        pose_clearance: vec![det.clearance],
                        new_pose: false,
                        latest: det.belief.clone(),
                        detection: det,
                        moves: 0,
                        immovable: false,
                        spot_known: true,
                        refused: Vec::new(),
                        left: false,
                        fallen: false,
                    }
                }
            };
            self.tracks.push(track);
        }
    }

    /// Tracks whose object was said to be moved to an unknown spot but was seen where it was,
    /// since the last call (their views were not counted as new).
    pub fn take_unmoved(&mut self) -> Vec<usize> {
        std::mem::take(&mut self.unmoved)
    }

    /// Where the objects moved since the last observation are expected.
    pub fn placed_spots(&self) -> Vec<Point> {
        self.tracks
            .iter()
            .filter(|t| t.new_pose && t.spot_known)
            .map(|t| t.detection.centroid)
            .collect()
    }

    /// How far from its expected spot a detection may lie and still be a moved object's.
    pub fn placed_radius(&self) -> f32 {
        MOVED_GATE_FACTOR * self.gate
    }

    /// Forget a track (its object was picked).
    pub fn remove(&mut self, id: usize) {
        self.tracks.retain(|t| t.id != id);
    }

    /// Record that a track's object was moved to `to`, so the next observation finds it there.
    pub fn moved(&mut self, id: usize, to: Point) {
        if let Some(t) = self.tracks.iter_mut().find(|t| t.id == id) {
            t.moves += 1;
            t.new_pose = true;
            t.spot_known = true;
            t.fallen = false;
            t.detection.centroid = to;
        }
    }

    /// Record that a track's object was moved to a spot the loop does not know (a person put it
    /// "somewhere clear"): the next observation gives it the clearest new segment.
    pub fn moved_somewhere(&mut self, id: usize) {
        if let Some(t) = self.tracks.iter_mut().find(|t| t.id == id) {
            t.moves += 1;
            t.new_pose = true;
            t.spot_known = false;
            t.fallen = false;
        }
    }

    /// Record that a track's object was moved to `to` but did not land standing.
    pub fn moved_fallen(&mut self, id: usize, to: Option<Point>) {
        match to {
            Some(p) => self.moved(id, p),
            None => self.moved_somewhere(id),
        }
        if let Some(t) = self.tracks.iter_mut().find(|t| t.id == id) {
            t.fallen = true;
        }
    }

    /// Record that the hand refused to put a track's object into `bin`.
    pub fn refused(&mut self, id: usize, bin: Bin) {
        if let Some(t) = self.tracks.iter_mut().find(|t| t.id == id)
            && !t.refused.contains(&bin)
        {
            t.refused.push(bin);
        }
    }

    /// Record that the goal leaves a track's object on the table.
    pub fn leave(&mut self, id: usize) {
        if let Some(t) = self.tracks.iter_mut().find(|t| t.id == id) {
            t.left = true;
        }
    }

    /// The tracks the loop may still act on (not left on the table by the goal).
    pub fn active(&self) -> Vec<Track> {
        self.tracks.iter().filter(|t| !t.left).cloned().collect()
    }

    /// Record that a track's object could not be moved.
    pub fn mark_immovable(&mut self, id: usize) {
        if let Some(t) = self.tracks.iter_mut().find(|t| t.id == id) {
            t.immovable = true;
        }
    }
}

impl Track {
    /// The novelty to judge the object by: of its views taken standing at least `gap` metres
    /// clear of every other segment, fused, when it has any; else of all its views. Touching
    /// another, a segment is often a part of its object or two objects, and its novelty is
    /// nearly uninformative (docs/classify.md, "Unknown in a heap").
    pub fn judged_novelty(&self, gap: f32) -> Option<f64> {
        self.clear_belief(gap, 0)
            .map_or(self.fused.novelty, |b| b.novelty)
    }

    /// The views of this object taken after the loop placed it (every pose but the first comes
    /// from a move) while it stood at least `gap` metres clear of every other segment, fused
    /// (`None`: no such view yet).
    pub fn placed_clear_belief(&self, gap: f32) -> Option<Belief> {
        self.clear_belief(gap, 1)
    }

    /// The poses after the first `skip` whose view stood at least `gap` clear, fused (`None`:
    /// none).
    fn clear_belief(&self, gap: f32, skip: usize) -> Option<Belief> {
        let clear: Vec<Belief> = self
            .poses
            .iter()
            .zip(&self.pose_clearance)
            .skip(skip)
            .filter(|(_, c)| **c >= gap)
            .map(|(b, _)| b.clone())
            .collect();
        (!clear.is_empty()).then(|| fuse_all(&clear))
    }

    /// The view of the pose the object was found in, if it stood at least `gap` clear there.
    pub fn first_look_clear(&self, gap: f32) -> Option<&Belief> {
        match (self.poses.first(), self.pose_clearance.first()) {
            (Some(b), Some(&c)) if c >= gap => Some(b),
            _ => None,
        }
    }
}

fn fuse_all(poses: &[Belief]) -> Belief {
    let (first, rest) = poses.split_first().expect("a track has a view");
    rest.iter().fold(first.clone(), |f, b| f.fuse(b))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn det(c: Point, p0: f64) -> Detection {
        Detection {
            pixels: vec![],
            centroid: c,
            belief: Belief::new(vec![p0, 1.0 - p0], None),
            clearance: crate::clearance::CLEARANCE_CAP,
        }
    }

    #[test]
    fn tracks_follow_objects_and_moves_and_fuse_views() {
        let mut tr = Tracker::new(0.03);
        tr.update(vec![det([0.0, 0.0, 1.0], 0.6), det([0.2, 0.0, 1.0], 0.3)]);
        assert_eq!(tr.tracks().len(), 2);
        let (a, b) = (tr.tracks()[0].id, tr.tracks()[1].id);
        tr.moved(b, [0.5, 0.1, 1.0]);
        // Next observation: a jittered, b at its new spot, listed in the other order.
        tr.update(vec![det([0.49, 0.1, 1.0], 0.2), det([0.01, 0.0, 1.0], 0.6)]);
        let ta = tr.get(a).unwrap();
        let tb = tr.get(b).unwrap();
        assert_eq!(tb.moves, 1);
        assert_eq!(tb.fused.views, 2);
        assert!(tb.fused.proba[1] > tb.latest.proba[1]);
        assert_eq!(
            ta.fused.views, 1,
            "an unmoved object is one view, however often seen"
        );
        assert!((ta.fused.proba[0] - 0.6).abs() < 1e-12);
        // Seeing an unmoved object again replaces its view rather than fusing it twice.
        tr.update(vec![det([0.49, 0.1, 1.0], 0.2), det([0.01, 0.0, 1.0], 0.6)]);
        assert_eq!(tr.get(a).unwrap().fused.views, 1);
        assert_eq!(tr.get(b).unwrap().fused.views, 2);
        // A person moved b somewhere the loop does not know: it takes the clearest new segment,
        // not a nearer one that stands in a heap.
        tr.moved_somewhere(b);
        let mut crowded = det([0.3, 0.3, 1.0], 0.5);
        crowded.clearance = 0.001;
        tr.update(vec![
            det([0.01, 0.0, 1.0], 0.6),
            crowded,
            det([-0.6, 0.4, 1.0], 0.1),
        ]);
        let tb = tr.get(b).unwrap();
        assert_eq!(tb.moves, 2);
        assert_eq!(tb.detection.centroid, [-0.6, 0.4, 1.0]);
        assert_eq!(tb.fused.views, 3);
        assert_eq!(tr.tracks().len(), 3);
        // Said to be moved, but still where it was: not a new view.
        tr.moved_somewhere(b);
        tr.update(vec![det([-0.6, 0.41, 1.0], 0.9)]);
        assert_eq!(tr.take_unmoved(), vec![b]);
        assert_eq!(tr.get(b).unwrap().fused.views, 3);
        assert!(tr.take_unmoved().is_empty());
        // An object that vanished is dropped; a new one gets a new id.
        tr.update(vec![det([0.9, 0.0, 1.0], 0.5)]);
        assert_eq!(tr.tracks().len(), 1);
        assert!(tr.tracks()[0].id > b.max(a));
    }

    #[test]
    fn a_pose_the_object_fell_into_is_fused_but_never_trusted_as_standing_clear() {
        let mut tr = Tracker::new(0.03);
        tr.update(vec![det([0.0, 0.0, 1.0], 0.6)]);
        let id = tr.tracks()[0].id;
        tr.moved_fallen(id, Some([0.3, 0.0, 1.0]));
        tr.update(vec![det([0.3, 0.0, 1.0], 0.9)]);
        let t = tr.get(id).unwrap();
        assert_eq!(t.fused.views, 2, "the fallen view is still evidence");
        assert!(
            t.placed_clear_belief(0.01).is_none(),
            "but not a trusted placed view"
        );
        // Seen again where it lies: still untrusted.
        tr.update(vec![det([0.3, 0.0, 1.0], 0.9)]);
        assert!(tr.get(id).unwrap().placed_clear_belief(0.01).is_none());
        // Moved again and standing: trusted.
        tr.moved(id, [0.6, 0.0, 1.0]);
        tr.update(vec![det([0.6, 0.0, 1.0], 0.8)]);
        let t = tr.get(id).unwrap();
        assert_eq!(t.fused.views, 3);
        assert_eq!(t.placed_clear_belief(0.01).unwrap().views, 1);
    }
}
