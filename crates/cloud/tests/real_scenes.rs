//! Real scenes read with the counts their summary table and their headers imply: the copies
//! that ship in `data/` always, and every scene of `../shared/data/scenes` as well when that
//! folder is beside the project (an extra; it is not part of the project).

mod common;

use std::collections::HashMap;

use gpsort_cloud::io::{self, Format, PcdEncoding};

/// A real scene by its path under `../shared/data/scenes` (`mosd/learn/learn0.pcd`,
/// `pcl_tutorials/…`): its copy in `data/` (io, mosd, real/scenes) where one ships, else the
/// shared folder's when that is there, else nowhere.
fn shipped_or_shared(shared: &str) -> Option<std::path::PathBuf> {
    let file = shared.rsplit('/').next().unwrap();
    let shipped = [
        common::data(file),
        common::repo_data("mosd").join(file),
        common::repo_data("real/scenes").join(file),
    ];
    shipped
        .into_iter()
        .find(|p| p.is_file())
        .or_else(|| common::shared_scenes().map(|root| root.join(shared)))
}

#[test]
fn mosd_learn_scenes_match_their_summary() {
    // The summary of the 23 learn scenes ships in data/mosd; four of them ship in data/ (io,
    // mosd).
    let summary =
        std::fs::read_to_string(common::repo_data("mosd").join("mosd_learn_summary.tsv")).unwrap();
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
        let Some(path) = shipped_or_shared(row[file]) else {
            continue;
        };
        let (cloud, info) = io::read_with_info(&path).unwrap();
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
    // learn0 and learn24 (data/io), learn33 and learn39 (data/mosd) always; all 23 with the
    // shared folder.
    let expected = if common::shared_scenes().is_some() {
        23
    } else {
        4
    };
    assert_eq!(seen, expected);
}

#[test]
fn pcl_tutorial_scenes_read_with_their_header_counts() {
    // file -> (width, height, has colour); four of the six ship in data/ (io, real/scenes).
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
    let mut read = 0;
    for (name, (w, h, colour)) in expect {
        let Some(path) = shipped_or_shared(&format!("pcl_tutorials/{name}")) else {
            continue;
        };
        let cloud = io::read(&path).unwrap();
        read += 1;
        assert_eq!((cloud.width(), cloud.height()), (w, h), "{name}");
        assert_eq!(cloud.rgba().is_some(), colour, "{name}");
        // Every stored coordinate is either a finite valid point or an invalid NaN.
        for (p, &v) in cloud.xyz_raw().iter().zip(cloud.validity()) {
            assert_eq!(v, p.iter().all(|c| c.is_finite()), "{name}");
        }
        eprintln!("{name}: {} valid of {}", cloud.valid_count(), cloud.len());
    }
    let expected = if common::shared_scenes().is_some() {
        6
    } else {
        4
    };
    assert_eq!(read, expected);
}
