//! Figure 2-style pictures in one call: a scene with the table and each object coloured by
//! its class (lighter when less sure), a box around each object and a label such as
//! "mug 0.93" on it — seen from the sensor (organized clouds) or from any camera.

use gpsort_cloud::{Cloud, Point};

use crate::camera::Camera;
use crate::error::Result;
use crate::image::Image;
use crate::palette::ClassPalette;
use crate::render::{
    Annotation, OrganizedStyle, SplatStyle, annotate, grid_bounds, render_organized,
    render_points_with_depth,
};
use crate::semantic::{Label, SemanticStyle, colour_by_class, label_colour, labels_from_segments};

/// One object to show: its points (indices into the cloud), what it is, and its label text
/// (empty for no label; the box is still drawn).
#[derive(Clone, Debug, PartialEq)]
pub struct ObjectView<'a> {
    /// Indices of the object's points in the cloud.
    pub points: &'a [u32],
    /// Class and confidence, or unknown.
    pub label: Label,
    /// Text on the label, e.g. "mug 0.93".
    pub text: String,
}

/// Where the picture is seen from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum View<'a> {
    /// One pixel per grid cell of an organized cloud: the sensor's own view.
    Sensor(OrganizedStyle),
    /// Point splats from a camera.
    Camera(&'a Camera, SplatStyle),
}

/// Draw the scene: `table` points in the table colour, each object in its label's colour,
/// every other point in its own colour (or grey), then boxes and labels. A box covers the
/// object's visible points; an object with none in view gets no box.
pub fn semantic_picture(
    cloud: &Cloud,
    table: &[u32],
    objects: &[ObjectView<'_>],
    palette: &ClassPalette,
    view: View<'_>,
    text_px: f32,
) -> Result<Image> {
    let pairs: Vec<(&[u32], Label)> = objects.iter().map(|o| (o.points, o.label)).collect();
    let labels = labels_from_segments(cloud.len(), table, &pairs)?;
    let style = SemanticStyle::default();
    let coloured = colour_by_class(cloud, &labels, palette, &style)?;
    let (mut image, boxes) = match view {
        View::Sensor(s) => {
            let img = render_organized(&coloured, &s)?;
            let boxes: Vec<_> = objects
                .iter()
                .map(|o| grid_bounds(cloud, o.points))
                .collect();
            (img, boxes)
        }
        View::Camera(cam, s) => {
            let r = render_points_with_depth(&coloured, cam, &s)?;
            let w = cam.intrinsics.width as i64;
            let h = cam.intrinsics.height as i64;
            // Box only what is seen: a point hidden behind another object does not widen its
            // object's box.
            let visible = |p: Point| {
                let (u, v, z) = cam.project(p)?;
                let (x, y) = (u.round() as i64, v.round() as i64);
                if x < 0 || y < 0 || x >= w || y >= h {
                    return None;
                }
                let front = r.depth[(y * w + x) as usize];
                (z <= front + 0.01 + 0.01 * front).then_some(p)
            };
            let boxes = objects
                .iter()
                .map(|o| {
                    let pts = o.points.iter().filter_map(|&i| {
                        let p = ((i as usize) < cloud.len())
                            .then(|| cloud.point(i as usize))
                            .flatten()?;
                        visible(p)
                    });
                    cam.project_bounds(pts)
                })
                .collect();
            (r.image, boxes)
        }
    };
    let notes: Vec<Annotation> = objects
        .iter()
        .zip(boxes)
        .filter_map(|(o, b)| {
            b.map(|rect| Annotation {
                rect,
                text: o.text.clone(),
                // Boxes and labels in the full class colour, not the confidence shade, so
                // the class reads at a glance even for an unsure object.
                colour: label_colour(
                    match o.label {
                        Label::Class { index, .. } => Label::Class {
                            index,
                            confidence: None,
                        },
                        other => other,
                    },
                    palette,
                    &style,
                ),
            })
        })
        .collect();
    annotate(&mut image, &notes, text_px);
    Ok(image)
}
