//! Detections as the objects of a picture: what the report's figures and the commands that
//! draw a classified scene (`sort`) show, and the operator's view of a live run with the
//! object of the current instruction marked (`sort --live`, `teach`).

use gpsort_cloud::Cloud;
use gpsort_show::{ClassPalette, Label, LabelStyle, ObjectView, OrganizedStyle, View};
use gpsort_sort::Detection;
use gpsort_sort::live::Instruction;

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

/// The view coloured by class, the instruction's object marked; `None` for an unorganized
/// cloud (no sensor view to draw).
pub fn instruction_picture(
    cloud: &Cloud,
    table: &[u32],
    detections: &[Detection],
    instruction: Option<&Instruction>,
    palette: &ClassPalette,
    classes: &[String],
) -> Option<Vec<u8>> {
    if !cloud.is_organized() {
        return None;
    }
    let views: Vec<ObjectView> = detections
        .iter()
        .enumerate()
        .map(|(i, d)| {
            let (c, p) = d.belief.best();
            let target = instruction.filter(|ins| ins.pixels == d.pixels);
            let text = match (target, d.belief.called()) {
                (Some(ins), _) => format!(">> #{} {} {p:.2} <<", ins.track, classes[c]),
                (None, Some(_)) => format!("{} {} {p:.2}", i + 1, classes[c]),
                (None, None) => format!("{} unknown", i + 1),
            };
            ObjectView {
                points: &d.pixels,
                label: Label::Class {
                    index: c,
                    confidence: Some(p as f32),
                },
                text,
            }
        })
        .collect();
    let mut img = gpsort_show::semantic_picture(
        cloud,
        table,
        &views,
        palette,
        View::Sensor(OrganizedStyle::default()),
        13.0,
    )
    .map_err(|e| tracing::warn!("no picture of this view: {e}"))
    .ok()?;
    if let Some(ins) = instruction {
        img.draw_label(
            6,
            6,
            &ins.text,
            &LabelStyle {
                text_px: 15.0,
                background: Some(gpsort_cloud::Rgba::rgb(255, 255, 255)),
                ..LabelStyle::default()
            },
        );
    }
    img.to_png()
        .map_err(|e| tracing::warn!("no picture of this view: {e}"))
        .ok()
}
