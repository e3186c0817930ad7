//! What the loop needs from perception: detections with class beliefs, from one observation.

use gpsort_cloud::{Cloud, Point};
use serde::Serialize;

use crate::Belief;

/// Errors from the parts the loop drives (perception, the table), boxed so that any
/// implementation can report its own typed error.
pub type BoxError = Box<dyn std::error::Error + Send + Sync + 'static>;

/// One object as perceived in one observation.
#[derive(Clone, Debug, Serialize)]
pub struct Detection {
    /// Indices of the object's points in the observed cloud.
    pub pixels: Vec<u32>,
    /// Centroid of those points, in the observation's frame.
    pub centroid: Point,
    /// What the classifier says about this view.
    pub belief: Belief,
    /// Distance from its points to the nearest other segmented object, metres, up to
    /// [`CLEARANCE_CAP`](crate::clearance::CLEARANCE_CAP): whether the view is of an object
    /// standing alone (like the training views) or of one in a heap.
    pub clearance: f32,
}

impl Detection {
    /// How every output reports this detection as object number `id` (classify's JSON, the
    /// operator's page, pictures): one rule for what it is called, so that they agree.
    pub fn summary(&self, id: usize, classes: &[String]) -> Summary {
        let (best, probability) = self.belief.best();
        Summary {
            id,
            points: self.pixels.len(),
            centroid: self.centroid,
            class: self.belief.called_name(classes).to_string(),
            probability,
            probabilities: classes
                .iter()
                .cloned()
                .zip(self.belief.proba.iter().copied())
                .collect(),
            novelty: self.belief.novelty,
            described: self.belief.views > 0,
            latent_variance: self.belief.latent_var,
            clearance: self.clearance,
            called: self.belief.called(),
            best,
            most_like: classes.get(best).cloned().unwrap_or_default(),
        }
    }
}

/// Every detection's [`Detection::summary`], numbered 1, 2, … in order.
pub fn summaries(detections: &[Detection], classes: &[String]) -> Vec<Summary> {
    detections
        .iter()
        .enumerate()
        .map(|(i, d)| d.summary(i + 1, classes))
        .collect()
}

/// One detected object as reported. Serialised in this field order, it is the object of
/// `gpsort classify --json` (an interface scripts rely on: `docs/io.md`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Summary {
    /// 1, 2, … in the order of the output (the value of its pixels in a label image).
    pub id: usize,
    /// Points in view.
    pub points: usize,
    /// Centroid, in the frame of the detection (the caller may move it to its input's).
    pub centroid: Point,
    /// The class it is called ([`Belief::called_name`]): a class name, or
    /// [`UNKNOWN`](crate::belief::UNKNOWN) when it is like none of them or was not described.
    pub class: String,
    /// The probability of its most probable class (also when it is called unknown).
    pub probability: f64,
    /// Every class's probability, in the classifier's order.
    pub probabilities: Vec<(String, f64)>,
    /// How unlike the training views, as a multiple of the calibrated threshold (above 1:
    /// unknown); `None` for a model without novelty calibration.
    pub novelty: Option<f64>,
    /// False for a fragment or a piece too thin to describe: no evidence, so no class.
    pub described: bool,
    /// The classifier's latent predictive variance, when it has one.
    pub latent_variance: Option<f64>,
    /// Distance to the nearest other segmented object, metres, capped
    /// ([`Detection::clearance`]). Under [`CLEAR_GAP`](crate::policy::CLEAR_GAP) the object
    /// touches another, and its segment may be a part of it or two objects: its class and its
    /// novelty are then weaker evidence than for an object standing clear.
    pub clearance: f32,
    /// The index of the class it is called, `None` for unknown (not serialised, nor are the
    /// next two: `class` and the probabilities say them).
    #[serde(skip)]
    pub called: Option<usize>,
    /// The index of its most probable class, whatever it is called.
    #[serde(skip)]
    pub best: usize,
    /// The name of that class.
    #[serde(skip)]
    pub most_like: String,
}

impl Summary {
    /// Whether it is called one of the classes.
    pub fn is_called(&self) -> bool {
        self.called.is_some()
    }

    /// What it is called, in words: "mug", "unknown (most like mug)", or "unknown" (no
    /// evidence).
    pub fn name(&self) -> String {
        if !self.is_called() && self.described && !self.most_like.is_empty() {
            format!("{} (most like {})", self.class, self.most_like)
        } else {
            self.class.clone()
        }
    }

    /// A short label: the name, with the probability when a class is called ("mug 0.93").
    pub fn label(&self) -> String {
        if self.is_called() {
            format!("{} {:.2}", self.class, self.probability)
        } else {
            self.name()
        }
    }
}

/// Turns one observation into detections. Implementations own segmentation, description and
/// classification; the loop only sees the result.
pub trait Perception {
    /// The class names, in the order of every belief's probabilities.
    fn classes(&self) -> &[String];

    /// Segment and classify every object in `cloud`.
    fn perceive(&mut self, cloud: &Cloud) -> Result<Vec<Detection>, BoxError>;

    /// Describe and classify `parts`, detections of the latest [`perceive`](Self::perceive)
    /// call on `cloud`, as one object: the loop knows they are one because it has just put an
    /// object alone where they lie, and segmentation cut it up. `Ok(None)`: this perception
    /// cannot merge (the parts stay as they are).
    fn merge(&mut self, cloud: &Cloud, parts: &[Detection]) -> Result<Option<Detection>, BoxError> {
        let _ = (cloud, parts);
        Ok(None)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn detection(proba: Vec<f64>, views: usize, novelty: Option<f64>) -> Detection {
        Detection {
            pixels: vec![4, 5, 6],
            centroid: [0.1, 0.2, 0.9],
            belief: Belief {
                proba,
                latent_var: None,
                views,
                novelty,
            },
            clearance: 0.1,
        }
    }

    #[test]
    fn one_rule_names_a_confident_an_unknown_and_an_undescribed_object() {
        let classes: Vec<String> = ["bottle", "mug"].map(String::from).to_vec();
        let dets = [
            detection(vec![0.2, 0.8], 1, Some(0.7)),
            detection(vec![0.9, 0.1], 1, Some(1.3)),
            detection(vec![0.5, 0.5], 0, None),
        ];
        let s = summaries(&dets, &classes);
        assert_eq!(s.iter().map(|s| s.id).collect::<Vec<_>>(), [1, 2, 3]);
        assert_eq!((s[0].class.as_str(), s[0].called), ("mug", Some(1)));
        assert_eq!(
            (s[0].label().as_str(), s[0].name().as_str()),
            ("mug 0.80", "mug")
        );
        // Unknown: no class called, but the best probability and class are still reported.
        assert_eq!((s[1].class.as_str(), s[1].called), ("unknown", None));
        assert_eq!((s[1].best, s[1].probability), (0, 0.9));
        assert_eq!(s[1].label(), "unknown (most like bottle)");
        assert!(!s[2].described && !s[2].is_called());
        assert_eq!(s[2].label(), "unknown");
        // The JSON keeps classify's field order and leaves the derived fields out.
        const SERIALISED: [&str; 10] = [
            "id",
            "points",
            "centroid",
            "class",
            "probability",
            "probabilities",
            "novelty",
            "described",
            "latent_variance",
            "clearance",
        ];
        const DERIVED: [&str; 3] = ["called", "best", "most_like"];
        let json = serde_json::to_string(&s[1]).unwrap();
        let keys: Vec<&str> = json
            .split('"')
            .skip(1)
            .step_by(2)
            .filter(|k| SERIALISED.contains(k) || DERIVED.contains(k))
            .collect();
        assert_eq!(keys, SERIALISED);
    }
}
