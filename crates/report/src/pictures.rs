//! Detections as the objects of a picture: what the report's figures and the commands that
//! draw a classified scene (`sort`) show.

use gpsort_show::{Label, ObjectView};
use gpsort_sort::Detection;

/// Each detection as a picture's object: coloured by its most probable class, shaded by its
/// confidence, labelled "class 0.93".
pub fn object_views<'a>(detections: &'a [Detection], classes: &[String]) -> Vec<ObjectView<'a>> {
    detections
        .iter()
        .map(|d| {
            let (c, p) = d.belief.best();
            ObjectView {
                points: &d.pixels,
                label: Label::Class {
                    index: c,
                    confidence: Some(p as f32),
                },
                text: format!("{} {:.2}", classes[c], p),
            }
        })
        .collect()
}
