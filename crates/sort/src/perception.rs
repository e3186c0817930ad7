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
