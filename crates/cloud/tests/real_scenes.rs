//! Every real scene in `../shared/data/scenes` reads, with the counts its summary table and its
//! header imply. Skips (with a note) when the shared folder is absent; `pcd.rs` covers the copies
//! in `data/io` that always ship.

mod common;

use std::collections::HashMap;

use gpsort_cloud::io::{self, Format, PcdEncoding};

#[test]
fn mosd_learn_scenes_match_their_summary() {
    let Some(root) = common::shared_scenes() else {
        eprintln!("skipped: ../shared/data/scenes is not there");
        return;
    };
    let summary = std::fs::read_to_string(root.join("mosd_learn_summary.tsv")).unwrap();
    let mut lines = summary.lines();
    let head: Vec<&str> = lines.next().unwrap().split('\t').collect();
    let col = |name: &str| head.iter().position(|h| *h == name).unwrap();
    let (file, valid, label0, nan_labelled) = (
        col("file"),
        col("n_valid_points"),
        col("n_label0_points"),
        col("n_nan_points_with_nonzero_label"),
    );
    let mut seen = 0;
    for row in lines {
        let row: Vec<&str> = row.split('\t').collect();
        let (cloud, info) = io::read_with_info(&root.join(row[file])).unwrap();
        assert_eq!(
            info.format,
            Format::Pcd {
                version: "0.7".into(),
                encoding: PcdEncoding::BinaryCompressed
            }
        );
        assert_eq!((cloud.width(), cloud.height()), (640, 480), "{}", row[file]);
        assert_eq!(
            cloud.valid_count(),
            row[valid].parse::<usize>().unwrap(),
            "{}",
            row[file]
        );
        let labels = cloud.labels().expect("label field");
        let zero = labels.iter().filter(|&&l| l == 0).count();
        assert_eq!(zero, row[label0].parse::<usize>().unwrap(), "{}", row[file]);
        let invalid_labelled = (0..cloud.len())
            .filter(|&i| !cloud.is_valid(i) && labels[i] != 0)
            .count();
        assert_eq!(
            invalid_labelled,
            row[nan_labelled].parse::<usize>().unwrap()
        );
        assert_eq!(cloud.rgb_storage(), gpsort_cloud::RgbStorage::U32Rgba);
        seen += 1;
    }
    assert_eq!(seen, 23);
}

#[test]
fn pcl_tutorial_scenes_read_with_their_header_counts() {
    let Some(root) = common::shared_scenes() else {
        eprintln!("skipped: ../shared/data/scenes is not there");
        return;
    };
    // file -> (width, height, has colour)
    let expect: HashMap<&str, (usize, usize, bool)> = [
        ("table_scene_mug_stereo_textured.pcd", (640, 480, true)),
        ("correspondence_grouping/milk.pcd", (12575, 1, true)),
        (
            "correspondence_grouping/milk_cartoon_all_small_clorox.pcd",
            (640, 480, true),
        ),
        ("region_growing_rgb_tutorial.pcd", (640, 480, true)),
        ("region_growing_tutorial.pcd", (108104, 1, true)),
        ("min_cut_segmentation_tutorial.pcd", (9311, 1, false)),
    ]
    .into_iter()
    .collect();
    for (name, (w, h, colour)) in expect {
        let path = root.join("pcl_tutorials").join(name);
        let cloud = io::read(&path).unwrap();
        assert_eq!((cloud.width(), cloud.height()), (w, h), "{name}");
        assert_eq!(cloud.rgba().is_some(), colour, "{name}");
        // Every stored coordinate is either a finite valid point or an invalid NaN.
        for (p, &v) in cloud.xyz_raw().iter().zip(cloud.validity()) {
            assert_eq!(v, p.iter().all(|c| c.is_finite()), "{name}");
        }
        eprintln!("{name}: {} valid of {}", cloud.valid_count(), cloud.len());
    }
}
