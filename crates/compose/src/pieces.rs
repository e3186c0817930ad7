//! What the classifier says about the segments of a labelled scene that are not whole objects.
//!
//! Segmentation scores (`gpsort_segment::eval`) say how well segments match true objects;
//! they do not say what happens to the segments that match none. A piece of an object, or a
//! patch of background, given a class at 0.99 is the failure a user sees. Each detection of a
//! scene is put, by the truth of its points, into one of three kinds —
//!
//! - *whole*: most of its points are one true object's, and it holds more of that object than
//!   any other detection does;
//! - *piece*: most of its points are a true object's that another detection holds more of;
//! - *background*: most of its points are of no true object —
//!
//! and counted by what it was called: a class, unknown, or nothing (a fragment, not
//! described). `gpsort eval segmentation --model` reports these per scene.

use std::collections::BTreeMap;

use gpsort_segment::eval::Truth;
use gpsort_sort::perception::Detection;
use serde::Serialize;

/// What a detection is, by the truth of its points.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// The detection of a true object (the one holding most of it).
    Whole,
    /// Another detection mostly of a true object.
    Piece,
    /// Mostly of no true object.
    Background,
}

/// How many detections of one kind were called what.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct Called {
    /// Given a class.
    pub class: usize,
    /// Called unknown.
    pub unknown: usize,
    /// Not described (fragments): no class.
    pub fragment: usize,
}

impl Called {
    fn add(&mut self, d: &Detection) {
        if d.belief.views == 0 {
            self.fragment += 1;
        } else if d.belief.is_unknown() {
            self.unknown += 1;
        } else {
            self.class += 1;
        }
    }

    fn merge(&mut self, o: &Called) {
        self.class += o.class;
        self.unknown += o.unknown;
        self.fragment += o.fragment;
    }
}

/// The detections of one or more scenes, by kind and by what they were called.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct Pieces {
    /// Scenes counted.
    pub scenes: usize,
    /// True objects in them.
    pub true_objects: usize,
    /// Detections of a true object.
    pub whole: Called,
    /// Other detections mostly of a true object.
    pub pieces: Called,
    /// Detections mostly of no true object.
    pub background: Called,
}

impl Pieces {
    /// Add another scene's (or set's) counts.
    pub fn merge(&mut self, o: &Pieces) {
        self.scenes += o.scenes;
        self.true_objects += o.true_objects;
        self.whole.merge(&o.whole);
        self.pieces.merge(&o.pieces);
        self.background.merge(&o.background);
    }

    /// Pieces and background segments given a class, per scene.
    pub fn with_a_class_per_scene(&self) -> f64 {
        (self.pieces.class + self.background.class) as f64 / self.scenes.max(1) as f64
    }
}

/// The true object of a point, if any.
fn object(truth: &[u32], truth_of: &impl Fn(u32) -> Truth, i: u32) -> Option<u32> {
    match truth.get(i as usize).map(|&l| truth_of(l)) {
        Some(Truth::Object(g)) => Some(g),
        _ => None,
    }
}

/// Each detection's kind; `truth` holds a label per point of the observed cloud, decoded by
/// `truth_of`.
pub fn kinds(truth: &[u32], truth_of: impl Fn(u32) -> Truth, dets: &[Detection]) -> Vec<Kind> {
    // The true object most of each detection's points belong to (None: background), and how
    // many of its points that is.
    let majority: Vec<Option<(u32, usize)>> = dets
        .iter()
        .map(|d| {
            let mut count: BTreeMap<Option<u32>, usize> = BTreeMap::new();
            for &i in &d.pixels {
                *count.entry(object(truth, &truth_of, i)).or_default() += 1;
            }
            let (&g, &n) = count.iter().max_by_key(|&(g, n)| (*n, *g))?;
            g.map(|g| (g, n))
        })
        .collect();
    // Of the detections mostly of one object, the one holding most of it is whole (the first
    // on a tie).
    let mut holder: BTreeMap<u32, (usize, usize)> = BTreeMap::new();
    for (k, m) in majority.iter().enumerate() {
        if let Some((g, n)) = *m {
            let e = holder.entry(g).or_insert((k, n));
            if n > e.1 {
                *e = (k, n);
            }
        }
    }
    majority
        .iter()
        .enumerate()
        .map(|(k, m)| match m {
            None => Kind::Background,
            Some((g, _)) if holder[g].0 == k => Kind::Whole,
            Some(_) => Kind::Piece,
        })
        .collect()
}

/// One scene's counts.
pub fn count(truth: &[u32], truth_of: impl Fn(u32) -> Truth, dets: &[Detection]) -> Pieces {
    let mut objects: Vec<u32> = truth
        .iter()
        .filter_map(|&l| match truth_of(l) {
            Truth::Object(g) => Some(g),
            _ => None,
        })
        .collect();
    objects.sort_unstable();
    objects.dedup();
    let mut p = Pieces {
        scenes: 1,
        true_objects: objects.len(),
        ..Pieces::default()
    };
    for (d, kind) in dets.iter().zip(kinds(truth, &truth_of, dets)) {
        match kind {
            Kind::Whole => p.whole.add(d),
            Kind::Piece => p.pieces.add(d),
            Kind::Background => p.background.add(d),
        }
    }
    p
}

#[cfg(test)]
mod tests {
    use super::*;
    use gpsort_sort::Belief;

    /// A detection of these points, described (`unknown` or not) or a fragment.
    fn det(pixels: Vec<u32>, said: Option<bool>) -> Detection {
        let mut belief = Belief::uniform(2);
        if let Some(unknown) = said {
            belief.views = 1;
            belief.proba = vec![0.9, 0.1];
            belief.novelty = Some(if unknown { 2.0 } else { 0.5 });
        }
        Detection {
            pixels,
            centroid: [0.0; 3],
            belief,
            clearance: 0.05,
        }
    }

    #[test]
    fn whole_objects_pieces_and_background_are_told_apart_and_counted() {
        // Points 0–9 object 1, 10–14 object 2, 15–19 table (0: no object).
        let truth: Vec<u32> = (0..20)
            .map(|i| {
                if i < 10 {
                    1
                } else if i < 15 {
                    2
                } else {
                    0
                }
            })
            .collect();
        let truth_of = |l: u32| {
            if l == 0 {
                Truth::Table
            } else {
                Truth::Object(l)
            }
        };
        let dets = vec![
            det((0..7).collect(), Some(false)),  // most of object 1: whole
            det(vec![7, 8, 9, 15], Some(false)), // the rest of it: a piece, with a class
            det((10..15).collect(), Some(true)), // object 2, unknown
            det(vec![16, 17, 18, 19, 14], None), // table and a point: background fragment
        ];
        assert_eq!(
            kinds(&truth, truth_of, &dets),
            [Kind::Whole, Kind::Piece, Kind::Whole, Kind::Background]
        );
        let p = count(&truth, truth_of, &dets);
        assert_eq!(p.true_objects, 2);
        assert_eq!((p.whole.class, p.whole.unknown), (1, 1));
        assert_eq!(
            p.pieces,
            Called {
                class: 1,
                unknown: 0,
                fragment: 0
            }
        );
        assert_eq!(
            p.background,
            Called {
                class: 0,
                unknown: 0,
                fragment: 1
            }
        );
        let mut all = p;
        all.merge(&p);
        assert_eq!(all.scenes, 2);
        assert_eq!(all.with_a_class_per_scene(), 1.0);
    }
}
