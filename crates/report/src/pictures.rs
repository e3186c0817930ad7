//! Detections as the objects of a picture: what the report's figures and the commands that
//! draw a classified scene (`sort`) show, and the operator's view of a live run with the
//! object of the current instruction marked (`sort --live`, `teach`).

use gpsort_cloud::Cloud;
use gpsort_show::{ClassPalette, Label, LabelStyle, ObjectView, OrganizedStyle, View};
use gpsort_sort::live::Instruction;
use gpsort_sort::{Detection, Summary};

/// Each detection as a picture's object, named by [`Detection::summary`]'s rule: an object
/// called a class is coloured by it, shaded by its confidence and labelled "mug 0.93"; one
/// called unknown is drawn in the unknown colour and labelled "unknown (most like mug)".
pub fn object_views<'a>(detections: &'a [Detection], classes: &[String]) -> Vec<ObjectView<'a>> {
    detections
        .iter()
        .enumerate()
        .map(|(i, d)| {
            let s = d.summary(i + 1, classes);
            ObjectView {
                points: &d.pixels,
                label: label_of(&s),
                text: s.label(),
            }
        })
        .collect()
}

/// How a summarised object is coloured.
fn label_of(s: &Summary) -> Label {
    match s.called {
        Some(index) => Label::Class {
            index,
            confidence: Some(s.probability as f32),
        },
        None => Label::Unknown,
    }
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
            let s = d.summary(i + 1, classes);
            let target = instruction.filter(|ins| ins.pixels == d.pixels);
            let text = match target {
                Some(ins) => format!(">> #{} {} <<", ins.track, s.label()),
                None => format!("{} {}", s.id, s.label()),
            };
            ObjectView {
                points: &d.pixels,
                label: label_of(&s),
                text,
            }
        })
        .collect();
    let caption = instruction.map(|ins| (ins.text.as_str(), 15.0));
    let img = captioned(cloud, table, &views, palette, 13.0, caption)
        .map_err(|e| tracing::warn!("no picture of this view: {e}"))
        .ok()?;
    img.to_png()
        .map_err(|e| tracing::warn!("no picture of this view: {e}"))
        .ok()
}

/// The sensor view of `cloud` coloured by `objects` (labels `text_px` high), with `caption`
/// (its text and size) on white in the top left corner.
pub fn captioned(
    cloud: &Cloud,
    table: &[u32],
    objects: &[ObjectView],
    palette: &ClassPalette,
    text_px: f32,
    caption: Option<(&str, f32)>,
) -> Result<gpsort_show::Image, gpsort_show::Error> {
    let view = View::Sensor(OrganizedStyle::default());
    let mut img = gpsort_show::semantic_picture(cloud, table, objects, palette, view, text_px)?;
    if let Some((text, px)) = caption {
        img.draw_label(
            6,
            6,
            text,
            &LabelStyle {
                text_px: px,
                background: Some(gpsort_cloud::Rgba::rgb(255, 255, 255)),
                ..LabelStyle::default()
            },
        );
    }
    Ok(img)
}
