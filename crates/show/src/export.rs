//! What point-cloud viewers need on top of the cloud crate's PCD / PLY writers: a cloud whose
//! colour says the class (PCL's float `rgb`, which `pcl_viewer`, CloudCompare and Open3D all
//! read), optionally without the invalid points some viewers trip over, and a legend saying
//! which colour is which class, as a picture and as CSV.

use gpsort_cloud::{Cloud, Rgba};

use crate::error::Result;
use crate::image::{Image, Rect};
use crate::palette::ClassPalette;
use crate::semantic::{Label, SemanticStyle, colour_by_class};

/// The colour-coded cloud a viewer should open: every point coloured by its label, lighter
/// when less sure. With `dense`, invalid points are dropped (the result is then unorganized);
/// otherwise the grid is kept, invalid points stay NaN as PCL writes them.
pub fn semantic_cloud(
    cloud: &Cloud,
    labels: &[Label],
    palette: &ClassPalette,
    dense: bool,
) -> Result<Cloud> {
    let coloured = colour_by_class(cloud, labels, palette, &SemanticStyle::default())?;
    Ok(if dense {
        coloured.valid_subset().cloud
    } else {
        coloured
    })
}

/// The legend's lines: each class with its colour, then table and unknown.
pub fn legend_entries(palette: &ClassPalette) -> Vec<(String, Rgba)> {
    let mut v: Vec<(String, Rgba)> = (0..palette.len())
        .map(|i| (palette.name(i).replace('_', " "), palette.colour(i)))
        .collect();
    v.push(("table".into(), palette.table));
    v.push(("unknown / unsure".into(), palette.unknown));
    v
}

/// The legend as CSV (`name,r,g,b`), for a sidecar file next to an exported cloud.
pub fn legend_csv(palette: &ClassPalette) -> String {
    let mut s = String::from("name,r,g,b\n");
    for (name, c) in legend_entries(palette) {
        let name = if name.contains([',', '"']) {
            format!("\"{}\"", name.replace('"', "\"\""))
        } else {
            name
        };
        s.push_str(&format!("{name},{},{},{}\n", c.r, c.g, c.b));
    }
    s
}

/// The legend as a picture: one swatch and name per line, with a note that lighter shades
/// mean less sure. Returns the picture and each swatch's rectangle.
pub fn legend_image(palette: &ClassPalette, text_px: f32) -> Result<(Image, Vec<Rect>)> {
    let entries = legend_entries(palette);
    let note = "lighter = less sure";
    let line = (text_px * 1.6).ceil() as i64;
    let swatch = (text_px * 1.1).ceil() as i64;
    let widest = entries
        .iter()
        .map(|(n, _)| crate::text_size(n, text_px).0 as i64)
        .chain(std::iter::once(
            crate::text_size(note, text_px * 0.85).0 as i64,
        ))
        .max()
        .unwrap_or(0);
    let pad = 10i64;
    let w = (pad * 3 + swatch + widest) as u32;
    let h = (pad * 2 + line * (entries.len() as i64 + 1)) as u32;
    let mut img = Image::new(w, h, palette.background)?;
    let mut swatches = Vec::new();
    for (k, (name, colour)) in entries.iter().enumerate() {
        let y = pad + k as i64 * line;
        let r = Rect::new(pad, y + (line - swatch) / 2, swatch, swatch);
        img.fill_rect(r, *colour);
        img.stroke_rect(r, Rgba::rgb(90, 90, 90), 1);
        swatches.push(r);
        let th = crate::text_size(name, text_px).1 as i64;
        img.draw_text(
            pad * 2 + swatch,
            y + (line - th) / 2,
            name,
            text_px,
            Rgba::rgb(20, 20, 20),
        );
    }
    let y = pad + entries.len() as i64 * line;
    img.draw_text(
        pad,
        y + line / 4,
        note,
        text_px * 0.85,
        Rgba::rgb(90, 90, 90),
    );
    Ok((img, swatches))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dense_export_drops_invalid_points_and_keeps_colours() {
        let c = Cloud::organized(
            2,
            2,
            vec![
                [0.0, 0.0, 1.0],
                [f32::NAN; 3],
                [1.0, 0.0, 1.0],
                [1.0, 1.0, 1.0],
            ],
        );
        let p = ClassPalette::paper();
        let labels = [
            Label::Class {
                index: 3,
                confidence: None,
            },
            Label::Table,
            Label::Table,
            Label::Unknown,
        ];
        let full = semantic_cloud(&c, &labels, &p, false).unwrap();
        assert!(full.is_organized() && full.len() == 4);
        let dense = semantic_cloud(&c, &labels, &p, true).unwrap();
        assert_eq!(dense.len(), 3);
        assert_eq!(dense.valid_count(), 3);
        assert_eq!(dense.rgba().unwrap(), &[p.colour(3), p.table, p.unknown]);
    }

    #[test]
    fn legend_lists_every_class_in_its_colour() {
        let p = ClassPalette::paper();
        let csv = legend_csv(&p);
        assert_eq!(csv.lines().count(), 1 + p.len() + 2);
        assert!(csv.contains("mug,245,210,0"));
        let (img, swatches) = legend_image(&p, 14.0).unwrap();
        assert_eq!(swatches.len(), p.len() + 2);
        for (r, (_, c)) in swatches.iter().zip(legend_entries(&p)) {
            let centre = img.pixel((r.x0 + r.x1) / 2, (r.y0 + r.y1) / 2).unwrap();
            assert_eq!(centre, c);
        }
    }
}
