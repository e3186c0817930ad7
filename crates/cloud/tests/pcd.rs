//! PCD reading and writing on the real files in `data/io`, and round trips between the three
//! encodings on real and on every-channel synthetic clouds.

mod common;

use std::path::Path;

use common::{assert_same, assert_same_data, every_channel_cloud};
use gpsort_cloud::io::{self, PcdEncoding, pcd};
use gpsort_cloud::{Cloud, RgbStorage, Rgba, Viewpoint};

const ENCODINGS: [PcdEncoding; 3] = [
    PcdEncoding::Ascii,
    PcdEncoding::Binary,
    PcdEncoding::BinaryCompressed,
];

fn reparse(bytes: &[u8]) -> Cloud {
    pcd::parse(bytes, Path::new("memory.pcd")).unwrap().0
}

#[test]
fn real_mosd_scene_has_the_counts_of_its_summary() {
    let (cloud, info) = io::read_with_info(&common::data("learn0.pcd")).unwrap();
    assert_eq!(info.format.to_string(), "PCD v0.7 binary_compressed");
    let names: Vec<&str> = info.fields.iter().map(|f| f.name.as_str()).collect();
    assert_eq!(names, ["label", "x", "y", "z", "rgba"]);
    assert_eq!((cloud.width(), cloud.height()), (640, 480));
    assert!(cloud.is_organized());
    // mosd_learn_summary.tsv: 182292 valid points, 124908 with label 0, none NaN and labelled.
    assert_eq!(cloud.valid_count(), 182_292);
    let labels = cloud.labels().unwrap();
    assert_eq!(labels.iter().filter(|&&l| l == 0).count(), 124_908);
    assert!((0..cloud.len()).all(|i| cloud.is_valid(i) || labels[i] == 0));
    assert_eq!(cloud.rgb_storage(), RgbStorage::U32Rgba);
    assert_eq!(cloud.viewpoint(), Viewpoint::default());
    // A Kinect looks down +z: every valid depth is positive and within its range.
    let (lo, hi) = cloud.bounds().unwrap();
    assert!(lo[2] > 0.3 && hi[2] < 10.0, "{lo:?} {hi:?}");
}

#[test]
fn real_ascii_file_with_crlf_and_old_version_reads() {
    let (cloud, info) =
        io::read_with_info(&common::data("min_cut_segmentation_tutorial.pcd")).unwrap();
    assert_eq!(info.format.to_string(), "PCD v.7 ascii");
    assert_eq!((cloud.width(), cloud.height()), (9311, 1));
    assert_eq!(cloud.valid_count(), 9311);
    // The first data line of the file is `72.250        -18.179        0.850`.
    assert_eq!(cloud.point(0), Some([72.25, -18.179, 0.85]));
    assert!(cloud.rgba().is_none() && cloud.labels().is_none());
}

#[test]
fn real_files_round_trip_bit_exactly_through_every_encoding() {
    for name in [
        "learn0.pcd",
        "milk.pcd",
        "min_cut_segmentation_tutorial.pcd",
    ] {
        let original = io::read(&common::data(name)).unwrap();
        let reference = pcd::to_bytes(&original, PcdEncoding::Binary);
        for enc in ENCODINGS {
            let back = reparse(&pcd::to_bytes(&original, enc));
            assert_same(&original, &back);
            // Re-encoding what was read gives the very same binary file.
            assert_eq!(
                pcd::to_bytes(&back, PcdEncoding::Binary),
                reference,
                "{name} {enc:?}"
            );
            for enc2 in ENCODINGS {
                let twice = reparse(&pcd::to_bytes(&back, enc2));
                assert_eq!(pcd::to_bytes(&twice, PcdEncoding::Binary), reference);
            }
        }
    }
}

#[test]
fn every_channel_round_trips_bit_exactly_through_every_encoding() {
    let c = every_channel_cloud();
    for storage in [
        RgbStorage::FloatRgb,
        RgbStorage::U32Rgb,
        RgbStorage::U32Rgba,
        RgbStorage::FloatRgba,
    ] {
        let mut c = c.clone();
        let rgba = c.rgba().unwrap().to_vec();
        c.set_rgba(rgba, storage);
        for enc in ENCODINGS {
            let back = reparse(&pcd::to_bytes(&c, enc));
            assert_same_data(&c, &back);
            let float = matches!(storage, RgbStorage::FloatRgb | RgbStorage::FloatRgba);
            if enc == PcdEncoding::Ascii && float {
                // Text stores packed colour as TYPE U, as PCL does.
                let expect = match storage {
                    RgbStorage::FloatRgb => RgbStorage::U32Rgb,
                    _ => RgbStorage::U32Rgba,
                };
                assert_eq!(back.rgb_storage(), expect);
            } else {
                assert_eq!(back.rgb_storage(), storage);
            }
        }
    }
}

#[test]
fn write_is_atomic_and_readable_from_disk() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("scene.pcd");
    let c = every_channel_cloud();
    for enc in ENCODINGS {
        io::write_pcd(&path, &c, enc).unwrap();
        assert_same_data(&c, &io::read(&path).unwrap());
    }
    io::write(&path, &c).unwrap();
    let written = std::fs::read(&path).unwrap();
    assert!(written.windows(22).any(|w| w == b"DATA binary_compressed"));
    // Only the final file is left: the temporary was renamed, not copied.
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, ["scene.pcd"]);
    // A failed write leaves the existing file alone.
    let bad = dir.path().join("missing-dir/scene.pcd");
    assert!(matches!(
        io::write_pcd(&bad, &c, PcdEncoding::Binary),
        Err(io::Error::Io { .. })
    ));
    assert_eq!(std::fs::read(&path).unwrap(), written);
}

#[test]
fn rgb_without_alpha_reads_opaque_and_pcl_padding_is_accepted() {
    // x y z rgb, binary, one point, colour 0x00102030 in a float; then PCL's zero padding.
    let mut bytes = b"VERSION 0.7\nFIELDS x y z rgb\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\n\
WIDTH 1\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 1\nDATA binary\n"
        .to_vec();
    for v in [1.0f32, 2.0, 3.0, f32::from_bits(0x0010_2030)] {
        bytes.extend_from_slice(&v.to_le_bytes());
    }
    bytes.extend_from_slice(&[0u8; 100]);
    let c = reparse(&bytes);
    assert_eq!(c.rgba().unwrap()[0], Rgba::rgb(0x10, 0x20, 0x30));
    assert_eq!(c.point(0), Some([1.0, 2.0, 3.0]));
}

#[test]
fn old_headers_get_pcl_defaults() {
    // v0.5 style: no SIZE/TYPE/COUNT (all one float), no WIDTH/HEIGHT, no VIEWPOINT.
    let c = reparse(b"# old\nVERSION .5\nFIELDS x y z\nPOINTS 2\nDATA ascii\n1 2 3\n4 5 nan\n");
    assert_eq!((c.width(), c.height()), (2, 1));
    assert_eq!(c.valid_count(), 1);
    assert_eq!(c.point(0), Some([1.0, 2.0, 3.0]));
    // COLUMNS is the old name of FIELDS; tabs and CRLF separate values.
    let c = reparse(b"COLUMNS x y z intensity\r\nPOINTS 1\r\nDATA ascii\r\n1\t2\t3\t0.5\r\n");
    assert_eq!(c.intensity(), Some(&[0.5f32][..]));
}

#[test]
fn unknown_and_unusual_fields_are_carried_not_refused() {
    // Doubles for xyz, a label of 2 bytes, a padding field, a normal missing its z, and a
    // second `x`: all read, none an error.
    let text = b"FIELDS x y z label _ normal_x normal_y x\nSIZE 8 8 8 2 1 4 4 4\n\
TYPE F F F U U F F F\nCOUNT 1 1 1 1 4 1 1 1\nWIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n\
0.5 1.5 2.5 7 0 0 0 0 0.25 0.75 9\n";
    let c = reparse(text);
    assert_eq!(c.point(0), Some([0.5, 1.5, 2.5]));
    assert_eq!(c.labels(), Some(&[7u32][..]));
    assert!(c.normals().is_none());
    let extras: Vec<&str> = c.extra_fields().iter().map(|e| e.name.as_str()).collect();
    assert_eq!(extras, ["normal_x", "normal_y", "x"]);
    // PCL writes packed colour in text as an integer with TYPE U; it reads as the same bits.
    let c = reparse(b"FIELDS x y z rgb\nSIZE 4 4 4 4\nTYPE F F F U\nWIDTH 1\nPOINTS 1\nDATA ascii\n0 0 1 4283190348\n");
    assert_eq!(c.rgba().unwrap()[0], Rgba::from_packed(4_283_190_348));
    assert_eq!(c.rgb_storage(), RgbStorage::U32Rgb);
}

#[test]
fn empty_cloud_round_trips() {
    let c = Cloud::from_points(Vec::new());
    for enc in ENCODINGS {
        let back = reparse(&pcd::to_bytes(&c, enc));
        assert!(back.is_empty());
    }
}
