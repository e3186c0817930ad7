//! `gpsort segment` and `gpsort eval segmentation` end to end on a real Kinect scene
//! (`data/io/learn0.pcd`, mOSD, with ground truth) and on bad input.

use std::path::PathBuf;

use assert_cmd::Command;
use gpsort_cloud::Cloud;
use gpsort_cloud::io::{self, PcdEncoding};
use gpsort_segment::eval::{mosd_truth, score};

fn learn0() -> PathBuf {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/io/learn0.pcd");
    assert!(p.is_file(), "{} ships with the project", p.display());
    p
}

#[test]
fn segment_writes_labels_on_the_input_grid_and_reports_json() {
    let input = learn0();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("labels.pcd");
    let assert = Command::cargo_bin("gpsort")
        .unwrap()
        .args(["segment"])
        .arg(&input)
        .arg("--out")
        .arg(&out)
        .arg("--json")
        .assert()
        .success();
    let json: serde_json::Value = serde_json::from_slice(&assert.get_output().stdout).unwrap();
    let plane: Vec<f64> = json["plane"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    // Normal towards the sensor (up in the image is -y), offset about 0.6 m.
    assert!(
        plane[1] < -0.7 && plane[2] < -0.5 && (plane[3] - 0.61).abs() < 0.03,
        "{plane:?}"
    );
    assert!(json["table_inliers"].as_u64().unwrap() > 140_000);
    let objects = json["objects"].as_array().unwrap();
    assert_eq!(objects.len(), 2, "learn0 has two boxes");
    assert_eq!(objects[0]["id"], 2);
    assert!(objects[0]["points"].as_u64() >= objects[1]["points"].as_u64());
    let h = objects[0]["height"].as_f64().unwrap();
    assert!(h > 0.2 && h < 0.3, "the tall box is about 25 cm: {h}");

    let labels = io::read(&out).unwrap();
    assert_eq!((labels.width(), labels.height()), (640, 480));
    let truth = io::read(&input).unwrap();
    let s = score(
        truth.labels().unwrap(),
        labels.labels().unwrap(),
        mosd_truth,
    )
    .unwrap();
    assert!(s.f_measure > 0.95 && s.table_iou > 0.98, "{s:?}");
}

#[test]
fn eval_prints_a_row_per_subset_and_the_mean() {
    let input = learn0();
    let scenes = tempfile::tempdir().unwrap();
    std::fs::copy(&input, scenes.path().join("learn0.pcd")).unwrap();
    let saved = tempfile::tempdir().unwrap();
    let assert = Command::cargo_bin("gpsort")
        .unwrap()
        .args(["eval", "segmentation"])
        .arg(scenes.path())
        .arg("--save")
        .arg(saved.path())
        .assert()
        .success();
    let text = String::from_utf8_lossy(&assert.get_output().stdout).to_string();
    assert!(text.contains("boxes") && text.contains("mean"), "{text}");
    // Scoring the saved labels as a second method gives the same numbers.
    let assert = Command::cargo_bin("gpsort")
        .unwrap()
        .args(["eval", "segmentation", "--json"])
        .arg(scenes.path())
        .arg(format!("--pred=again={}", saved.path().display()))
        .assert()
        .success();
    let json: serde_json::Value = serde_json::from_slice(&assert.get_output().stdout).unwrap();
    let rows = json["scenes"].as_array().unwrap();
    assert_eq!(rows.len(), 2);
    assert_eq!(rows[0]["score"], rows[1]["score"]);
    assert!(rows[0]["score"]["f_measure"].as_f64().unwrap() > 0.95);
}

#[test]
fn bad_input_fails_with_a_clear_message() {
    let dir = tempfile::tempdir().unwrap();
    let nan = dir.path().join("nan.pcd");
    io::write_pcd(
        &nan,
        &Cloud::organized(4, 3, vec![[f32::NAN; 3]; 12]),
        PcdEncoding::Ascii,
    )
    .unwrap();
    let assert = Command::cargo_bin("gpsort")
        .unwrap()
        .arg("segment")
        .arg(&nan)
        .assert()
        .failure();
    let err = String::from_utf8_lossy(&assert.get_output().stderr).to_string();
    assert!(
        err.contains("nan.pcd") && err.contains("no valid points"),
        "{err}"
    );

    let missing = dir.path().join("missing.pcd");
    let assert = Command::cargo_bin("gpsort")
        .unwrap()
        .arg("segment")
        .arg(&missing)
        .assert()
        .failure();
    let err = String::from_utf8_lossy(&assert.get_output().stderr).to_string();
    assert!(err.contains("missing.pcd"), "{err}");
}
