//! `gpsort info` on the real files in `data/io`: the counts their sources give, in text and JSON.

use std::path::PathBuf;

use assert_cmd::Command;

fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../data/io")
        .join(name)
}

fn gpsort() -> Command {
    Command::cargo_bin("gpsort").unwrap()
}

#[test]
fn json_reports_the_known_counts_of_real_files() {
    let out = gpsort()
        .args(["info", "--json"])
        .arg(data("learn0.pcd"))
        .arg(data("fuze_bottle_pr.ply"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let scene = &v[0];
    assert_eq!(scene["format"], "PCD");
    assert_eq!(scene["encoding"], "binary_compressed");
    assert_eq!(scene["version"], "0.7");
    assert_eq!(
        (scene["width"].as_u64(), scene["height"].as_u64()),
        (Some(640), Some(480))
    );
    assert_eq!(scene["organized"], true);
    // mosd_learn_summary.tsv: 182292 valid points of 307200.
    assert_eq!(scene["valid"], 182_292);
    assert_eq!(scene["invalid"], 307_200 - 182_292);
    let names: Vec<&str> = scene["fields"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["label", "x", "y", "z", "rgba"]);
    assert_eq!(scene["fields"][0]["type"], "U4");
    assert_eq!(
        scene["viewpoint"]["orientation"],
        serde_json::json!([1.0, 0.0, 0.0, 0.0])
    );
    let zmin = scene["bounds"]["min"][2].as_f64().unwrap();
    assert!(
        zmin > 0.3,
        "a Kinect sees nothing nearer than ~0.4 m: {zmin}"
    );

    let mesh = &v[1];
    assert_eq!(mesh["format"], "PLY");
    assert_eq!(mesh["points"], 502);
    assert_eq!(mesh["valid"], 502);
    // Extent along z from the mesh manifest: 0.2151 m.
    let ext =
        mesh["bounds"]["max"][2].as_f64().unwrap() - mesh["bounds"]["min"][2].as_f64().unwrap();
    assert!((ext - 0.2151).abs() < 1e-4, "{ext}");
}

#[test]
fn text_output_names_format_size_and_counts() {
    let out = gpsort()
        .arg("info")
        .arg(data("min_cut_segmentation_tutorial.pcd"))
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("PCD v.7 ascii"), "{text}");
    assert!(
        text.contains("9311 x 1 (unorganized, 9311 points)"),
        "{text}"
    );
    assert!(text.contains("valid      9311 (100.00 %)"), "{text}");
    assert!(text.contains("fields     x F4, y F4, z F4"), "{text}");
}

#[test]
fn unreadable_files_are_named_and_fail_the_command() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("broken.pcd");
    std::fs::write(
        &bad,
        "VERSION 0.7\nFIELDS x y z\nPOINTS 5\nDATA binary\n\x01\x02",
    )
    .unwrap();
    let out = gpsort()
        .arg("info")
        .arg(data("milk.pcd"))
        .arg(&bad)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("broken.pcd") && stderr.contains("truncated"),
        "{stderr}"
    );
    // The readable file is still described.
    assert!(String::from_utf8_lossy(&out.stdout).contains("12575 x 1"));
}
