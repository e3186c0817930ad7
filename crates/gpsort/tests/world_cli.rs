//! `gpsort scene` and `gpsort dataset` end to end: files written, readable, labelled as the
//! real data are, deterministic for a seed, and bad meshes reported by name.

use std::path::Path;

use assert_cmd::Command;

fn gpsort() -> Command {
    Command::cargo_bin("gpsort").expect("the gpsort binary")
}

fn meshes() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/meshes")
}

/// Every file below `dir`.
fn walk(dir: &Path) -> Vec<std::path::PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            out.extend(walk(&p));
        } else {
            out.push(p);
        }
    }
    out
}

#[test]
fn scene_writes_an_organized_labelled_cloud_and_its_truth() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("a");
    let run = gpsort()
        .args([
            "scene",
            "--seed",
            "3",
            "--objects",
            "4",
            "--clutter",
            "all",
            "--out",
        ])
        .arg(&out)
        .assert()
        .success();
    let stderr = String::from_utf8_lossy(&run.get_output().stderr).into_owned();
    assert!(stderr.contains("seed 3"), "the seed is printed: {stderr}");
    let cloud = gpsort_cloud::io::read(&out.join("scene.pcd")).unwrap();
    assert_eq!((cloud.width(), cloud.height()), (640, 480));
    let labels = cloud.labels().expect("labels");
    assert!(labels.contains(&1), "table label");
    for (i, &l) in labels.iter().enumerate() {
        assert_eq!(l == 0, !cloud.is_valid(i), "label 0 exactly where invalid");
    }
    assert!(cloud.valid_count() > 100_000);
    let truth: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("scene.json")).unwrap()).unwrap();
    let objects = truth["objects"].as_array().unwrap();
    assert_eq!(objects.len(), 4);
    for o in objects {
        assert!(o["category"].is_string() && o["instance"].is_string());
        assert_eq!(o["label"].as_u64().unwrap() % 10, 0);
        assert_eq!(
            o["pose_world"]["rotation_wxyz"].as_array().unwrap().len(),
            4
        );
    }
    // Same seed, same scene.
    let again = dir.path().join("b");
    gpsort()
        .args([
            "scene",
            "--seed",
            "3",
            "--objects",
            "4",
            "--clutter",
            "all",
            "--out",
        ])
        .arg(&again)
        .assert()
        .success();
    assert_eq!(
        std::fs::read(out.join("scene.json")).unwrap(),
        std::fs::read(again.join("scene.json")).unwrap()
    );
}

#[test]
fn dataset_captures_turntable_views_with_an_index_and_a_split() {
    let dir = tempfile::tempdir().unwrap();
    gpsort()
        .args([
            "dataset",
            "--procedural",
            "2",
            "--yaw-step",
            "120",
            "--elevations",
            "30",
            "--unknown-fraction",
            "0.5",
            "--seed",
            "1",
            "--out",
        ])
        .arg(dir.path())
        .assert()
        .success();
    let Index { header, rows } = Index::read(dir.path());
    for col in ["file", "category", "instance", "view", "split"] {
        assert!(header.iter().any(|h| h == col), "{col} in {header:?}");
    }
    assert_eq!(
        rows.len(),
        5 * 2 * 3,
        "5 categories x 2 instances x 3 views"
    );
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let unknown = rows.iter().filter(|r| r[col("split")] == "unknown").count();
    assert_eq!(
        unknown,
        5 * 3,
        "one of the two instances of each category is held out"
    );
    for r in rows.iter().step_by(4) {
        let view = gpsort_cloud::io::read(&dir.path().join(&r[col("file")])).unwrap();
        assert!(!view.is_organized());
        assert!(
            view.valid_count() > 300,
            "{}: {}",
            r[col("file")],
            view.valid_count()
        );
        assert!(view.labels().unwrap().iter().all(|&l| l == 20));
    }
}

/// A dataset's `index.csv`: its header and rows. Our index has no quoted fields (ids and
/// paths hold no commas), so a split suffices.
struct Index {
    header: Vec<String>,
    rows: Vec<Vec<String>>,
}

impl Index {
    fn read(dir: &Path) -> Index {
        let text = std::fs::read_to_string(dir.join("index.csv")).unwrap();
        let mut lines = text
            .lines()
            .map(|l| l.split(',').map(String::from).collect());
        let header = lines.next().unwrap();
        Index {
            header,
            rows: lines.collect(),
        }
    }
}

/// `--resting N`: after each instance's upright views, N drops of four views each, marked in
/// the index's `drop` column (empty for the upright views).
#[test]
fn dataset_adds_resting_views_marked_by_their_drop() {
    let dir = tempfile::tempdir().unwrap();
    gpsort()
        .args([
            "dataset",
            "--procedural",
            "1",
            "--yaw-step",
            "180",
            "--resting",
            "2",
            "--seed",
            "3",
            "--out",
        ])
        .arg(dir.path())
        .assert()
        .success();
    let Index { header, rows } = Index::read(dir.path());
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    // 5 categories × 1 instance × (2 upright + 2 drops × 4 views), unless a drop rolled off.
    assert!(
        rows.len() <= 5 * 10 && rows.len() >= 5 * 6,
        "{} rows",
        rows.len()
    );
    for category in ["bottle", "milk_carton", "bowl", "mug", "juice_box"] {
        let drops: Vec<&str> = rows
            .iter()
            .filter(|r| r[col("category")] == category)
            .map(|r| r[col("drop")].as_str())
            .collect();
        assert_eq!(&drops[..2], ["", ""], "{category}: upright first");
        assert!(
            drops[2..].iter().all(|d| *d == "0" || *d == "1"),
            "{category}: {drops:?}"
        );
        assert_eq!(drops.iter().filter(|d| **d == "0").count(), 4, "{category}");
    }
    for r in rows.iter().filter(|r| !r[col("drop")].is_empty()) {
        let view = gpsort_cloud::io::read(&dir.path().join(&r[col("file")])).unwrap();
        assert!(view.valid_count() > 100, "{}", r[col("file")]);
    }
}

#[test]
fn dataset_reads_the_project_meshes_and_names_a_bad_one() {
    let dir = tempfile::tempdir().unwrap();
    gpsort()
        .args(["dataset", "--yaw-step", "180", "--out"])
        .arg(dir.path().join("ok"))
        .arg("--meshes")
        .arg(meshes())
        .assert()
        .success();
    let index = std::fs::read_to_string(dir.path().join("ok/index.csv")).unwrap();
    // Every mesh file of the project's library, two views each (yaw 0° and 180°).
    let files = walk(&meshes())
        .into_iter()
        .filter(|p| {
            p.extension()
                .is_some_and(|e| ["obj", "ply", "stl"].contains(&e.to_str().unwrap()))
        })
        .count();
    assert!(files >= 18, "{files} mesh files");
    assert_eq!(index.lines().count(), 1 + files * 2);

    // A directory whose only mesh is in centimetres: a clear error naming the file.
    let bad = dir.path().join("bad/mug");
    std::fs::create_dir_all(&bad).unwrap();
    let mut obj = String::new();
    for v in [
        [0.0, 0.0, 0.0],
        [9.0, 0.0, 0.0],
        [0.0, 9.0, 0.0],
        [0.0, 0.0, 11.0],
    ] {
        obj.push_str(&format!("v {} {} {}\n", v[0], v[1], v[2]));
    }
    obj.push_str("f 1 3 2\nf 1 2 4\nf 2 3 4\nf 1 4 3\n");
    std::fs::write(bad.join("cm_mug.obj"), obj).unwrap();
    let run = gpsort()
        .args(["dataset", "--out"])
        .arg(dir.path().join("bad_out"))
        .arg("--meshes")
        .arg(dir.path().join("bad"))
        .timeout(std::time::Duration::from_secs(60))
        .assert()
        .failure();
    let stderr = String::from_utf8_lossy(&run.get_output().stderr).into_owned();
    assert!(
        stderr.contains("cm_mug.obj") && stderr.contains("centimetres"),
        "{stderr}"
    );
}
