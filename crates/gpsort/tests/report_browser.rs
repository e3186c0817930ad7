//! The demo's report, opened in a real browser (Debian's headless Chromium): every figure must
//! decode and every table must have rows. Runs when `chromium` is on PATH; under `CI` a missing
//! browser is a failure, not a skip.

mod common;

use std::path::Path;

use common::{chromium, dump_dom};

fn attr<'a>(dom: &'a str, name: &str) -> Option<&'a str> {
    let key = format!("{name}=\"");
    let start = dom.find(&key)? + key.len();
    let end = dom[start..].find('"')? + start;
    Some(&dom[start..end])
}

#[test]
fn quick_report_loads_every_figure_and_table_in_chromium() {
    let Some(browser) = chromium() else {
        gpsort_peers::missing("chromium", "apt-get install chromium");
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("demo");
    let meshes = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/meshes");
    let status = assert_cmd::Command::cargo_bin("gpsort")
        .unwrap()
        .args(["demo", "--quick", "--scenes", "2", "--out"])
        .arg(&out)
        .arg("--meshes")
        .arg(&meshes)
        .timeout(std::time::Duration::from_secs(1200))
        .output()
        .unwrap();
    assert!(
        status.status.success(),
        "demo failed: {}",
        String::from_utf8_lossy(&status.stderr)
    );
    let html = out.join("report.html");
    assert!(html.is_file());
    let profile = dir.path().join("profile");
    let dom = dump_dom(
        browser,
        &format!("file://{}", html.display()),
        &profile,
        10000,
    );
    assert_eq!(
        attr(&dom, "data-checked"),
        Some("yes"),
        "the page's check did not run"
    );
    let total: usize = attr(&dom, "data-images-total").unwrap().parse().unwrap();
    let loaded: usize = attr(&dom, "data-images-loaded").unwrap().parse().unwrap();
    assert!(total >= 8, "the report has {total} figures");
    assert_eq!(
        loaded, total,
        "{loaded} of {total} figures decoded in the browser"
    );
    let tables: usize = attr(&dom, "data-tables-total").unwrap().parse().unwrap();
    assert!(tables >= 5, "the report has {tables} tables");
    assert_eq!(
        attr(&dom, "data-tables-empty"),
        Some(""),
        "tables without rows"
    );
    recognition_of_the_saved_model_matches_the_report(&out, &meshes);
    real_clutter_agrees_with_eval_segmentation(&out);
    every_real_scene_is_read_as_classify_reads_it(&out);
}

/// The report's real scenes go through `gpsort classify`'s reader: PCL's milk scene, whose
/// camera looks along −z, is segmented into objects, not refused for its frame.
fn every_real_scene_is_read_as_classify_reads_it(demo: &Path) {
    let report = std::fs::read_to_string(demo.join("report.md")).unwrap();
    for scene in [
        "milk_cartoon_all_small_clorox.pcd",
        "table_scene_mug_stereo_textured.pcd",
    ] {
        let row = format!("| {scene} | ");
        let line = report
            .lines()
            .find(|l| l.starts_with(&row))
            .unwrap_or_else(|| panic!("no row for {scene} in the real scenes"));
        let objects: usize = line[row.len()..]
            .split(" | ")
            .next()
            .and_then(|n| n.trim().parse().ok())
            .unwrap_or_else(|| panic!("{scene}: no object count in {line:?}"));
        assert!(objects >= 1 && !line.contains("failed"), "{scene}: {line}");
    }
}

/// The report's labelled real clutter (data/mosd) judges each object as `gpsort eval
/// segmentation --categories` does with the demo's model: the same call, object by object.
fn real_clutter_agrees_with_eval_segmentation(demo: &Path) {
    let report = std::fs::read_to_string(demo.join("report.md")).unwrap();
    let rows: Vec<Vec<String>> = report
        .lines()
        .filter(|l| l.starts_with("| learn"))
        .map(|l| {
            l.trim_matches('|')
                .split(" | ")
                .map(|c| c.trim().to_string())
                .collect()
        })
        .filter(|r: &Vec<String>| r.len() == 6)
        .collect();
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/mosd");
    let out = assert_cmd::Command::cargo_bin("gpsort")
        .unwrap()
        .args(["eval", "segmentation", "--json", "--model"])
        .arg(demo.join("model"))
        .arg("--categories")
        .arg(data.join("categories.tsv"))
        .arg(&data)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let mut calls = Vec::new();
    for s in v["classified"]["scenes"].as_array().unwrap() {
        for o in s["objects"].as_array().unwrap() {
            calls.push((
                s["scene"].as_str().unwrap().to_string(),
                o["object"].to_string(),
                o["called"].as_str().unwrap().to_string(),
                if o["right"] == true { "yes" } else { "no" },
            ));
        }
    }
    // data/mosd/categories.tsv labels 5 + 4 objects of its two scenes.
    assert_eq!(rows.len(), 9, "{rows:?}");
    assert_eq!(calls.len(), 9);
    for (row, (scene, object, called, right)) in rows.iter().zip(&calls) {
        assert_eq!(
            (&row[0], &row[1], row[5].as_str()),
            (scene, object, *right),
            "{row:?}"
        );
        assert!(row[3].starts_with(called.as_str()), "{row:?} vs {called}");
    }
}

/// `gpsort experiment recognition` re-describes the demo's unseen views from scratch: with the
/// saved model it must reproduce the report's recognition rate, and its per-instance counts
/// must add up to it.
fn recognition_of_the_saved_model_matches_the_report(demo: &Path, meshes: &Path) {
    let out = demo.join("recognition");
    let run = assert_cmd::Command::cargo_bin("gpsort")
        .unwrap()
        .args(["experiment", "recognition", "--quick", "--model"])
        .arg(demo.join("model"))
        .arg("--meshes")
        .arg(meshes)
        .arg("--out")
        .arg(&out)
        .timeout(std::time::Duration::from_secs(600))
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "experiment recognition failed: {}",
        String::from_utf8_lossy(&run.stderr)
    );
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("recognition.json")).unwrap()).unwrap();
    let report = std::fs::read_to_string(demo.join("report.md")).unwrap();
    for entry in json.as_array().unwrap() {
        let clf = entry["classifier"].as_str().unwrap();
        let instances = entry["instances"].as_array().unwrap();
        let views: u64 = instances.iter().map(|i| i["views"].as_u64().unwrap()).sum();
        let correct: u64 = instances
            .iter()
            .map(|i| i["correct"].as_u64().unwrap())
            .sum();
        let mean = entry["accuracy"]["mean"].as_f64().unwrap();
        assert!(
            (mean - correct as f64 / views as f64).abs() < 1e-12,
            "{clf}: {entry}"
        );
        let row = format!("| {clf} recognition rate | ");
        let line = report.lines().find(|l| l.starts_with(&row)).unwrap();
        assert!(
            line.contains(&format!("| {:.1}% [", 100.0 * mean)),
            "{clf}: the report says {line:?}, the saved model {:.1}%",
            100.0 * mean
        );
    }
}
