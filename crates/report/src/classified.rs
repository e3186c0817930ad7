//! A classified scene as files beside each other under one prefix: the cloud coloured by
//! class (`PREFIX.pcd`, `PREFIX.ply`) and, for an organized cloud, the sensor-view picture
//! (`PREFIX.png`) and the label image (`PREFIX.labels.png`: each pixel's object id, the
//! detection's 1-based position, 0 for everything that is no object), what `gpsort classify
//! --out PREFIX` writes. Every write is atomic.

use std::path::{Path, PathBuf};

use gpsort_cloud::Cloud;
use gpsort_show::{ClassPalette, Label, OrganizedStyle, View};
use gpsort_sort::Detection;

use crate::pictures::object_views;
use crate::{ReportError, Result};

/// What was written.
#[derive(Clone, Debug, PartialEq)]
pub struct Written {
    /// The coloured cloud, PCD.
    pub pcd: PathBuf,
    /// The same, PLY.
    pub ply: PathBuf,
    /// The picture and the label image; `None` for an unorganized cloud (no sensor view).
    pub images: Option<(PathBuf, PathBuf)>,
}

/// Write the files of `detections` in `cloud` (whose points `table` are the supporting
/// surface) under `prefix`, making its directory if needed.
pub fn write(
    prefix: &Path,
    cloud: &Cloud,
    table: &[u32],
    detections: &[Detection],
    classes: &[String],
    palette: &ClassPalette,
) -> Result<Written> {
    let with_ext = |ext: &str| {
        let mut p = prefix.as_os_str().to_os_string();
        p.push(ext);
        PathBuf::from(p)
    };
    // `--out results/scene` into a directory that does not exist yet: make it rather than
    // fail after the results were printed.
    if let Some(dir) = prefix.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)
            .map_err(|e| ReportError::step(format!("creating {}", dir.display()), e))?;
    }
    let views = object_views(detections, classes);
    let pairs: Vec<(&[u32], Label)> = views.iter().map(|v| (v.points, v.label)).collect();
    let labels = gpsort_show::labels_from_segments(cloud.len(), table, &pairs)?;
    let coloured = gpsort_show::export::semantic_cloud(cloud, &labels, palette, false)?;
    let (pcd, ply) = (with_ext(".pcd"), with_ext(".ply"));
    for path in [&pcd, &ply] {
        gpsort_cloud::io::write(path, &coloured)
            .map_err(|e| ReportError::step(format!("writing {}", path.display()), e))?;
    }
    if !cloud.is_organized() {
        return Ok(Written {
            pcd,
            ply,
            images: None,
        });
    }
    let (png, ids) = (with_ext(".png"), with_ext(".labels.png"));
    let view = View::Sensor(OrganizedStyle::default());
    gpsort_show::semantic_picture(cloud, table, &views, palette, view, 13.0)?.write_png(&png)?;
    let bytes = gpsort_cloud::io::depth_png::encode(
        cloud.width(),
        cloud.height(),
        &label_ids(cloud.len(), detections, &ids)?,
        &ids,
    )
    .map_err(|e| ReportError::step(format!("encoding {}", ids.display()), e))?;
    gpsort_atomic::write(&ids, &bytes)
        .map_err(|e| ReportError::step(format!("writing {}", ids.display()), e))?;
    Ok(Written {
        pcd,
        ply,
        images: Some((png, ids)),
    })
}

/// Each of `len` points' object id: its detection's 1-based position, 0 elsewhere (`path`
/// names the image in the error when there are too many objects for 16 bits).
pub fn label_ids(len: usize, detections: &[Detection], path: &Path) -> Result<Vec<u16>> {
    if detections.len() > usize::from(u16::MAX) {
        return Err(ReportError::step(
            format!("writing {}", path.display()),
            format!(
                "{} objects do not fit a 16-bit label image",
                detections.len()
            ),
        ));
    }
    let mut ids = vec![0u16; len];
    for (i, d) in detections.iter().enumerate() {
        for &p in &d.pixels {
            let slot = ids.get_mut(p as usize).ok_or_else(|| {
                ReportError::step(
                    format!("writing {}", path.display()),
                    format!("object {} has point {p} of a cloud of {len}", i + 1),
                )
            })?;
            *slot = (i + 1) as u16;
        }
    }
    Ok(ids)
}

#[cfg(test)]
mod tests {
    use super::*;
    use gpsort_sort::Belief;

    fn detection(pixels: Vec<u32>, proba: Vec<f64>, novelty: f64) -> Detection {
        Detection {
            pixels,
            centroid: [0.0, 0.0, 1.0],
            belief: Belief {
                novelty: Some(novelty),
                ..Belief::new(proba, None)
            },
            clearance: 0.1,
        }
    }

    #[test]
    fn label_ids_number_objects_from_one_and_refuse_points_outside() {
        let dets = [
            detection(vec![0, 1], vec![0.9, 0.1], 0.5),
            detection(vec![3], vec![0.2, 0.8], 1.5),
        ];
        let ids = label_ids(5, &dets, Path::new("x.labels.png")).unwrap();
        assert_eq!(ids, [1, 1, 0, 2, 0]);
        let err = label_ids(3, &dets, Path::new("x.labels.png")).unwrap_err();
        assert!(err.to_string().contains("x.labels.png"), "{err}");
    }

    #[test]
    fn an_organized_scene_gets_four_files_and_an_unknown_object_no_class_colour() {
        let dir = tempfile::tempdir().unwrap();
        let (w, h) = (4usize, 3usize);
        let points: Vec<[f32; 3]> = (0..w * h)
            .map(|i| [(i % w) as f32 * 0.01, (i / w) as f32 * 0.01, 1.0])
            .collect();
        let cloud = Cloud::organized(w, h, points);
        let classes: Vec<String> = ["bottle", "mug"].map(String::from).to_vec();
        let palette = ClassPalette::new(&classes);
        let dets = [
            detection(vec![0, 1], vec![0.9, 0.1], 0.5),
            detection(vec![5, 6], vec![0.2, 0.8], 1.5),
        ];
        let prefix = dir.path().join("out/scene");
        let got = write(&prefix, &cloud, &[11], &dets, &classes, &palette).unwrap();
        let (png, ids) = got.images.clone().unwrap();
        for p in [&got.pcd, &got.ply, &png, &ids] {
            assert!(p.exists(), "{}", p.display());
        }
        let (iw, ih, read) =
            gpsort_cloud::io::depth_png::decode(&std::fs::read(&ids).unwrap(), &ids).unwrap();
        assert_eq!((iw, ih), (w, h));
        assert_eq!(read[..8], [1, 1, 0, 0, 0, 2, 2, 0]);
        // The coloured cloud: the confident bottle in the bottle colour, the unknown object in
        // the unknown colour, whatever its most probable class.
        let coloured = gpsort_cloud::io::read(&got.pcd).unwrap();
        let rgb = coloured.rgba().unwrap();
        let colour = |c: gpsort_cloud::Rgba| (c.r, c.g, c.b);
        assert_eq!(colour(rgb[5]), colour(palette.unknown));
        assert_ne!(colour(rgb[5]), colour(palette.colour(1)));
        assert_ne!(colour(rgb[0]), colour(palette.unknown));
    }
}
