//! Real Kinect data: an mOSD scene (`data/io/learn0.pcd`) coloured by its ground-truth
//! instances, rendered, and exported through the cloud crate's PCD and PLY writers.

mod common;

use std::path::PathBuf;

use common::{out_dir, through_png};
use gpsort_cloud::io::{PcdEncoding, read, write_pcd};
use gpsort_show::palette::{self, ClassPalette};
use gpsort_show::*;

fn scene() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/io/learn0.pcd")
}

#[test]
fn mosd_scene_renders_its_instances_and_exports_its_classes() {
    let path = scene();
    let cloud = read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert_eq!((cloud.width(), cloud.height()), (640, 480));
    let labels = cloud.labels().expect("mOSD clouds carry labels").to_vec();
    // mOSD: 0 invalid/none, 1..9 table, 20.. objects (id = label / 10).
    let ids: Vec<Option<u32>> = labels
        .iter()
        .map(|&l| (l >= 20).then_some(l / 10))
        .collect();
    let by_instance =
        colour_by_instance(&cloud, &ids, palette::UNLABELLED, Default::default()).unwrap();
    let dir = out_dir("real");
    let img = render_organized(&by_instance, &OrganizedStyle::default()).unwrap();
    let img = through_png(&img, &dir, "mosd_learn0_instances.png");
    let mut objects = 0;
    for (i, id) in ids.iter().enumerate() {
        let (x, y) = ((i % 640) as i64, (i / 640) as i64);
        let got = img.pixel(x, y).unwrap();
        match (cloud.is_valid(i), id) {
            (false, _) => assert_eq!(got, palette::BACKGROUND),
            (true, Some(id)) => {
                assert_eq!(got, palette::instance_colour(*id));
                objects += 1;
            }
            (true, None) => {}
        }
    }
    assert!(objects > 1000, "{objects} object pixels");

    // Table and objects as classes, through the PCD writer and back.
    let p = ClassPalette::new(&["box"]);
    let sem: Vec<Label> = labels
        .iter()
        .map(|&l| match l {
            1..=9 => Label::Table,
            l if l >= 20 => Label::Class {
                index: 0,
                confidence: Some(0.9),
            },
            _ => Label::Unlabelled,
        })
        .collect();
    let coloured = export::semantic_cloud(&cloud, &sem, &p, false).unwrap();
    let out = dir.path.join("learn0_semantic.pcd");
    write_pcd(&out, &coloured, PcdEncoding::Binary).unwrap();
    let back = read(&out).unwrap();
    let (a, b) = (coloured.rgba().unwrap(), back.rgba().unwrap());
    for i in (0..cloud.len()).filter(|&i| cloud.is_valid(i)) {
        assert_eq!(
            (a[i].r, a[i].g, a[i].b),
            (b[i].r, b[i].g, b[i].b),
            "point {i}"
        );
    }

    // The dense export (no NaN points) as PLY, which CloudCompare and Open3D open.
    let dense = export::semantic_cloud(&cloud, &sem, &p, true).unwrap();
    assert_eq!(dense.len(), cloud.valid_count());
    let out = dir.path.join("learn0_semantic.ply");
    gpsort_cloud::io::write(&out, &dense).unwrap();
    let back = read(&out).unwrap();
    assert_eq!(back.len(), dense.len());
    let (a, b) = (dense.rgba().unwrap(), back.rgba().unwrap());
    for i in 0..dense.len() {
        assert_eq!(
            (a[i].r, a[i].g, a[i].b),
            (b[i].r, b[i].g, b[i].b),
            "point {i}"
        );
    }
    let table_points = a.iter().filter(|c| **c == palette::TABLE).count();
    assert!(table_points > 10_000, "{table_points} table points");
}
