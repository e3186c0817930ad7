//! Detections as `gpsort-ros`'s plain labelled objects: the one place where the pipeline's
//! output meets the transport's input (the two crates know nothing of each other).

use gpsort_cloud::Cloud;
use gpsort_ros::{LabelledObject, Labelling};
use gpsort_segment::Segmentation;
use gpsort_show::{ClassPalette, palette};
use gpsort_sort::Detection;
use gpsort_sort::belief::UNKNOWN;

/// Detections as the ROS crate's plain data: the class an object is called (or "unknown",
/// drawn in the palette's unknown colour), its most probable class's probability, the class
/// colour shaded by that probability; the table's points when a segmentation is given.
pub fn labelling_of(
    cloud: &Cloud,
    seg: Option<&Segmentation>,
    detections: Vec<Detection>,
    palette: &ClassPalette,
) -> Labelling {
    let objects = detections
        .into_iter()
        .map(|d| {
            let (class, p) = d.belief.best();
            match d.belief.called() {
                Some(_) => {
                    let colour = palette::shade(palette.colour(class), p as f32);
                    LabelledObject::new(cloud, d.pixels, palette.name(class), p, colour)
                }
                None => LabelledObject::new(cloud, d.pixels, UNKNOWN, p, palette.unknown),
            }
        })
        .collect();
    Labelling {
        table: seg.map(|s| s.table_indices()).unwrap_or_default(),
        objects,
    }
}

/// Segments as the ROS crate's plain data, without classes: each object named by its label
/// and drawn in its instance colour, with the table's points.
pub fn segments_labelling(cloud: &Cloud, seg: &Segmentation) -> Labelling {
    Labelling {
        table: seg.table_indices(),
        objects: seg
            .objects
            .iter()
            .map(|o| {
                let name = format!("object {}", o.label);
                LabelledObject::new(
                    cloud,
                    o.indices.clone(),
                    &name,
                    1.0,
                    palette::instance_colour(o.label),
                )
            })
            .collect(),
    }
}
