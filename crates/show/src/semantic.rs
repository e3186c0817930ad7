//! Colouring a cloud by what each point is said to be: a class (with how sure), the table,
//! unknown, or an instance id. The result is the same cloud with its colour channel set, ready
//! for `gpsort_cloud::io::write_pcd` / PLY or for [`crate::render`].

use gpsort_cloud::{Cloud, RgbStorage, Rgba};

use crate::error::{Error, Result, check_len};
use crate::palette::{self, ClassPalette, shade};

/// What one point is, as far as the picture is concerned.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum Label {
    /// Neither table nor object (or not segmented): keeps its own colour if it has one.
    #[default]
    Unlabelled,
    /// Part of the supporting surface.
    Table,
    /// Part of an object whose class is unknown or too unsure to say.
    Unknown,
    /// Part of an object of class `index` (into the [`ClassPalette`]).
    Class {
        /// Class index.
        index: usize,
        /// Probability of that class; `Some` shades the colour lighter when less sure.
        confidence: Option<f32>,
    },
}

/// Choices for [`colour_by_class`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SemanticStyle {
    /// Lighter colour for lower confidence (see [`palette::shade`]).
    pub shade_by_confidence: bool,
    /// Unlabelled points keep the cloud's own colour when it has one (else they are drawn in
    /// the palette's `unlabelled` grey).
    pub keep_unlabelled_colour: bool,
    /// How a writer should store the colour; PCL's float `rgb` by default, which PCL's viewer,
    /// CloudCompare and Open3D all read.
    pub storage: RgbStorage,
}

impl Default for SemanticStyle {
    fn default() -> Self {
        SemanticStyle {
            shade_by_confidence: true,
            keep_unlabelled_colour: true,
            storage: RgbStorage::FloatRgb,
        }
    }
}

/// The colour a label gets (unlabelled points get the palette's `unlabelled` colour here).
pub fn label_colour(label: Label, palette: &ClassPalette, style: &SemanticStyle) -> Rgba {
    match label {
        Label::Unlabelled => palette.unlabelled,
        Label::Table => palette.table,
        Label::Unknown => palette.unknown,
        Label::Class { index, confidence } => {
            let c = palette.colour(index);
            match confidence {
                Some(p) if style.shade_by_confidence => shade(c, p),
                _ => c,
            }
        }
    }
}

/// A copy of `cloud` with every point coloured by its label (one label per point, valid or
/// not; invalid points get the background colour).
pub fn colour_by_class(
    cloud: &Cloud,
    labels: &[Label],
    palette: &ClassPalette,
    style: &SemanticStyle,
) -> Result<Cloud> {
    check_len("labels (one per point)", cloud.len(), labels.len())?;
    let own = cloud.rgba();
    let colours = labels
        .iter()
        .enumerate()
        .map(|(i, &label)| {
            if !cloud.is_valid(i) {
                return palette.background;
            }
            match (label, own) {
                (Label::Unlabelled, Some(rgb)) if style.keep_unlabelled_colour => rgb[i],
                _ => label_colour(label, palette, style),
            }
        })
        .collect();
    let mut out = cloud.clone();
    out.set_rgba(colours, style.storage);
    Ok(out)
}

/// A copy of `cloud` with each instance in its own distinct colour ([`palette::instance_colour`]);
/// `None` points keep their own colour, or get `unlabelled`.
pub fn colour_by_instance(
    cloud: &Cloud,
    ids: &[Option<u32>],
    unlabelled: Rgba,
    storage: RgbStorage,
) -> Result<Cloud> {
    check_len("instance ids (one per point)", cloud.len(), ids.len())?;
    let own = cloud.rgba();
    let colours = ids
        .iter()
        .enumerate()
        .map(|(i, id)| match (id, own) {
            _ if !cloud.is_valid(i) => palette::BACKGROUND,
            (Some(id), _) => palette::instance_colour(*id),
            (None, Some(rgb)) => rgb[i],
            (None, None) => unlabelled,
        })
        .collect();
    let mut out = cloud.clone();
    out.set_rgba(colours, storage);
    Ok(out)
}

/// Per-point labels from a segmentation's index lists: `table` points become [`Label::Table`],
/// each object's points its label, everything else [`Label::Unlabelled`]. Later objects win
/// where lists overlap. An index `>= len` is an error naming the object.
pub fn labels_from_segments<I: AsRef<[u32]>>(
    len: usize,
    table: &[u32],
    objects: &[(I, Label)],
) -> Result<Vec<Label>> {
    let mut labels = vec![Label::Unlabelled; len];
    let mut put = |idx: &[u32], label: Label, what: String| -> Result<()> {
        for &i in idx {
            let slot = labels.get_mut(i as usize).ok_or_else(|| {
                Error::Invalid(format!(
                    "{what}: point index {i} is outside a cloud of {len} points"
                ))
            })?;
            *slot = label;
        }
        Ok(())
    };
    put(table, Label::Table, "table".into())?;
    for (k, (idx, label)) in objects.iter().enumerate() {
        put(idx.as_ref(), *label, format!("object {k}"))?;
    }
    Ok(labels)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cloud3() -> Cloud {
        Cloud::from_points(vec![[0.0, 0.0, 1.0], [f32::NAN; 3], [1.0, 0.0, 1.0]])
    }

    #[test]
    fn class_colours_land_on_their_points() {
        let p = ClassPalette::paper();
        let mug = p.index_of("mug").unwrap();
        let labels = [
            Label::Class {
                index: mug,
                confidence: None,
            },
            Label::Table,
            Label::Table,
        ];
        let c = colour_by_class(&cloud3(), &labels, &p, &SemanticStyle::default()).unwrap();
        let rgb = c.rgba().unwrap();
        assert_eq!(rgb[0], palette::YELLOW);
        assert_eq!(rgb[1], p.background, "invalid points are background");
        assert_eq!(rgb[2], palette::TABLE);
        assert_eq!(c.rgb_storage(), RgbStorage::FloatRgb);
        // Geometry and validity are untouched.
        assert_eq!(c.xyz_raw()[2], [1.0, 0.0, 1.0]);
        assert!(!c.is_valid(1));
    }

    #[test]
    fn unsure_objects_are_lighter_and_unlabelled_points_keep_their_colour() {
        let p = ClassPalette::paper();
        let mut cloud = cloud3();
        cloud.set_rgba(vec![Rgba::rgb(9, 8, 7); 3], RgbStorage::U32Rgb);
        let labels = [
            Label::Class {
                index: 0,
                confidence: Some(0.4),
            },
            Label::Unlabelled,
            Label::Unlabelled,
        ];
        let c = colour_by_class(&cloud, &labels, &p, &SemanticStyle::default()).unwrap();
        let rgb = c.rgba().unwrap();
        assert_eq!(rgb[0], shade(p.colour(0), 0.4));
        assert!(rgb[0].g > p.colour(0).g);
        assert_eq!(rgb[2], Rgba::rgb(9, 8, 7));
    }

    #[test]
    fn wrong_lengths_and_indices_are_errors() {
        let p = ClassPalette::paper();
        let e = colour_by_class(&cloud3(), &[Label::Table], &p, &SemanticStyle::default());
        assert!(matches!(
            e,
            Err(Error::LengthMismatch {
                expected: 3,
                got: 1,
                ..
            })
        ));
        let e = labels_from_segments(3, &[0], &[(vec![5u32], Label::Unknown)]);
        assert!(e.unwrap_err().to_string().contains("object 0"));
    }

    #[test]
    fn segments_become_labels() {
        let l = labels_from_segments(4, &[0, 1], &[(vec![1u32, 3], Label::Unknown)]).unwrap();
        assert_eq!(
            l,
            vec![
                Label::Table,
                Label::Unknown,
                Label::Unlabelled,
                Label::Unknown
            ]
        );
    }

    #[test]
    fn instances_get_distinct_colours() {
        let c = colour_by_instance(
            &cloud3(),
            &[Some(0), Some(1), Some(1)],
            palette::UNLABELLED,
            RgbStorage::FloatRgb,
        )
        .unwrap();
        let rgb = c.rgba().unwrap();
        assert_eq!(rgb[0], palette::instance_colour(0));
        assert_eq!(rgb[2], palette::instance_colour(1));
        assert_ne!(rgb[0], rgb[2]);
    }
}
