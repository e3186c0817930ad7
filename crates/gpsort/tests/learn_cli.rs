//! `gpsort learn`, `gpsort eval recognition` and `gpsort tune-unknown` on the real labelled
//! views of `data/real/objects` (copied into the repository, so these never skip): leave one
//! real instance out, learn from the rest, classify the held-out views with the learnt model;
//! move a model's "unknown" threshold to a budget on those views; and bad directory layouts,
//! whose errors must name the files.
//!
//! No recognition rate is asserted: a dozen real views say nothing about accuracy. What is
//! asserted is that it runs end to end, that the model is one `eval recognition` loads, and
//! that the report is consistent with itself.

mod common;

use std::path::{Path, PathBuf};

use assert_cmd::Command;
use serde_json::Value;

fn gpsort() -> Command {
    Command::cargo_bin("gpsort").unwrap()
}

fn real_objects() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/real/objects")
}

/// Copy `from` into `to` recursively.
fn copy_tree(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let p = e.unwrap().path();
        let target = to.join(p.file_name().unwrap());
        if p.is_dir() {
            copy_tree(&p, &target);
        } else {
            std::fs::copy(&p, &target).unwrap();
        }
    }
}

fn run(cmd: &mut Command) -> (bool, String, String) {
    let out = cmd.output().unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).to_string(),
        String::from_utf8_lossy(&out.stderr).to_string(),
    )
}

#[test]
fn leave_one_real_instance_out_learns_and_classifies_the_held_out_views() {
    let t = tempfile::tempdir().unwrap();
    let (train, held, model) = (
        t.path().join("train"),
        t.path().join("held"),
        t.path().join("model"),
    );
    copy_tree(&real_objects(), &train);
    // Hold out one in-class instance and one out-of-class object.
    for rel in ["mug/red_mug", "other/cookie_tin"] {
        std::fs::create_dir_all(held.join(rel).parent().unwrap()).unwrap();
        std::fs::rename(train.join(rel), held.join(rel)).unwrap();
    }
    let (ok, _, err) = run(gpsort()
        .args(["learn", "--seed", "5", "--out"])
        .arg(&model)
        .arg(&train));
    assert!(ok, "learn failed: {err}");
    assert!(err.contains("seed 5"), "the seed is printed: {err}");
    assert!(
        err.contains("out-of-class") && err.contains("other"),
        "says what it does with `other`: {err}"
    );
    for f in [
        "bundle.json",
        "codebook.json",
        "gp.model",
        "svm.model",
        "novelty.json",
    ] {
        assert!(model.join(f).is_file(), "{f} written");
    }
    assert!(
        err.contains("simulated distractor views unknown"),
        "says how unknown was calibrated: {err}"
    );
    let manifest: Value =
        serde_json::from_str(&std::fs::read_to_string(model.join("bundle.json")).unwrap()).unwrap();
    let classes: Vec<&str> = manifest["classes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c.as_str().unwrap())
        .collect();
    assert_eq!(
        classes,
        ["bottle", "milk_carton", "bowl", "mug", "juice_box"],
        "every in-class category of the training set, `other` never"
    );

    for classifier in ["gp", "svm"] {
        let (ok, out, err) = run(gpsort()
            .args([
                "eval",
                "recognition",
                "--json",
                "--seed",
                "9",
                "--classifier",
                classifier,
            ])
            .arg("--model")
            .arg(&model)
            .arg(&held));
        assert!(ok, "eval recognition failed: {err}");
        assert!(err.contains("seed 9"), "{err}");
        let r: Value = serde_json::from_str(&out).unwrap();
        assert_eq!(r["seed"], 9);
        let views = r["views"].as_array().unwrap();
        assert_eq!(views.len(), 2, "both held-out views classified: {out}");
        let mug = views
            .iter()
            .find(|v| v["instance"] == "mug/red_mug")
            .unwrap();
        assert_eq!(mug["truth"], 3, "mug is class 3 of the learnt model");
        let tin = views
            .iter()
            .find(|v| v["instance"] == "other/cookie_tin")
            .unwrap();
        assert!(tin["truth"].is_null(), "other is out-of-class");
        // Every view carries the model's novelty, and "unknown" is exactly a novelty above 1.
        for v in views {
            let n = v["novelty"]
                .as_f64()
                .unwrap_or_else(|| panic!("no novelty: {v}"));
            assert_eq!(v["unknown"], n > 1.0, "{v}");
        }
        // The scores agree with the views they summarise.
        let right = mug["top"] == 3 && mug["unknown"] == false;
        let acc = &r["in_class"]["accuracy"];
        assert_eq!(acc["mean"].as_f64().unwrap(), if right { 1.0 } else { 0.0 });
        assert_eq!(acc["lo"], acc["mean"], "one instance: no spread");
        assert_eq!(acc["hi"], acc["mean"]);
        assert_eq!(r["in_class"]["instances"], 1);
        let per_class = r["per_class"].as_array().unwrap();
        assert_eq!(per_class.len(), 1);
        assert_eq!(per_class[0]["class"], "mug");
        let out_of = &r["out_of_class"];
        assert_eq!(out_of["instances"], 1);
        let unknown = if tin["unknown"] == true { 1.0 } else { 0.0 };
        assert_eq!(out_of["called_unknown"]["mean"].as_f64().unwrap(), unknown);
        let p = mug["probability"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&p) && p >= 1.0 / 5.0 - 1e-9, "{p}");
        assert!(r["skipped"].as_array().unwrap().is_empty(), "{out}");
        // One instance of each kind: the novelty AUROC is whether the tin is the more novel,
        // and the trade's row at the threshold in use repeats the card.
        let trade = &r["novelty_trade"];
        let (nt, nm) = (
            tin["novelty"].as_f64().unwrap(),
            mug["novelty"].as_f64().unwrap(),
        );
        let auroc = if nt > nm {
            1.0
        } else if nt < nm {
            0.0
        } else {
            0.5
        };
        assert_eq!(trade["auroc"]["mean"].as_f64().unwrap(), auroc, "{trade}");
        let one = trade["rows"]
            .as_array()
            .unwrap()
            .iter()
            .find(|row| row["factor"] == 1.0)
            .unwrap();
        assert_eq!(one["out_of_class_unknown"].as_f64().unwrap(), unknown);
        assert_eq!(one["in_class_right"], acc["mean"]);
    }
    // The table output names every held-out instance.
    let (ok, out, err) = run(gpsort()
        .args(["eval", "recognition", "--model"])
        .arg(&model)
        .arg(&held));
    assert!(ok, "{err}");
    assert!(
        out.contains("mug/red_mug") && out.contains("other/cookie_tin"),
        "{out}"
    );
    assert!(out.contains("cluster bootstrap"), "{out}");
}

#[test]
fn learn_names_bad_views_and_empty_categories_and_keeps_going() {
    let t = tempfile::tempdir().unwrap();
    let train = t.path().join("train");
    for rel in [
        "bowl/green_bowl",
        "bowl/white_bowl",
        "mug/blue_mug",
        "mug/red_mug",
    ] {
        copy_tree(&real_objects().join(rel), &train.join(rel));
    }
    std::fs::create_dir_all(train.join("bowl/broken")).unwrap();
    std::fs::write(train.join("bowl/broken/view0.pcd"), "not a point cloud\n").unwrap();
    std::fs::create_dir_all(train.join("bottle")).unwrap();
    std::fs::write(train.join("mug/red_mug/notes.txt"), "shot on a Tuesday").unwrap();
    let model = t.path().join("model");
    let (ok, _, err) = run(gpsort().args(["learn", "--out"]).arg(&model).arg(&train));
    assert!(ok, "learn goes on with the usable views: {err}");
    assert!(
        err.contains("broken/view0.pcd"),
        "names the unreadable view: {err}"
    );
    assert!(
        err.contains("\"bottle\" has no usable view"),
        "names the empty category: {err}"
    );
    assert!(err.contains("notes.txt"), "names the stray file: {err}");
    let manifest = std::fs::read_to_string(model.join("bundle.json")).unwrap();
    assert!(manifest.contains("\"bowl\"") && manifest.contains("\"mug\""));
    assert!(!manifest.contains("\"bottle\""));
}

#[test]
fn learn_refuses_a_single_class_and_eval_an_empty_tree() {
    let t = tempfile::tempdir().unwrap();
    let train = t.path().join("train");
    for rel in ["mug/blue_mug", "mug/red_mug", "other/spice_can"] {
        copy_tree(&real_objects().join(rel), &train.join(rel));
    }
    let (ok, _, err) = run(gpsort()
        .args(["learn", "--out"])
        .arg(t.path().join("model"))
        .arg(&train));
    assert!(!ok, "one class cannot train a classifier");
    assert!(
        err.contains("at least two classes") && err.contains("train") && err.contains("mug"),
        "{err}"
    );
    assert!(!t.path().join("model").exists(), "nothing written");

    let empty = t.path().join("empty");
    std::fs::create_dir_all(empty.join("mug/a")).unwrap();
    std::fs::write(empty.join("mug/a/photo.jpg"), "").unwrap();
    let (ok, _, err) = run(gpsort()
        .args(["learn", "--out"])
        .arg(t.path().join("m2"))
        .arg(&empty));
    assert!(!ok);
    assert!(
        err.contains("no labelled view") && err.contains("photo.jpg"),
        "{err}"
    );
    let (ok, _, err) = run(gpsort()
        .args(["eval", "recognition", "--model"])
        .arg(t.path().join("no-model"))
        .arg(&empty));
    assert!(!ok);
    assert!(err.contains("no-model"), "names the missing model: {err}");
}

/// The in-class views' novelty figures and unknown calls of `eval recognition --json` with
/// `model` on the real objects.
fn in_class_novelty(model: &Path) -> (Vec<f64>, f64) {
    let (ok, out, err) = run(gpsort()
        .args(["eval", "recognition", "--json", "--model"])
        .arg(model)
        .arg(real_objects()));
    assert!(ok, "{err}");
    let r: Value = serde_json::from_str(&out).unwrap();
    let novelty = r["views"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|v| !v["truth"].is_null())
        .map(|v| v["novelty"].as_f64().unwrap())
        .collect();
    (
        novelty,
        r["in_class"]["unknown_rate"]["mean"].as_f64().unwrap(),
    )
}

fn threshold(model: &Path) -> (f64, Value) {
    let n: Value =
        serde_json::from_str(&std::fs::read_to_string(model.join("novelty.json")).unwrap())
            .unwrap();
    (
        n["threshold"].as_f64().unwrap(),
        n["calibration"]["tuned"].clone(),
    )
}

#[test]
fn tune_unknown_moves_the_threshold_to_the_budget_on_the_users_views() {
    let model = common::model();
    let t = tempfile::tempdir().unwrap();
    let (before, _) = in_class_novelty(model);
    // One view per instance here, so a budget is a count of views: 0 leaves none unknown, and
    // the smallest factor that does puts the most novel in-class view at the threshold.
    let mut sorted = before.clone();
    sorted.sort_by(f64::total_cmp);
    for (budget, allowed) in [("0", 0usize), ("0.25", 3)] {
        let tuned = t.path().join(format!("tuned-{budget}"));
        let (ok, out, err) = run(gpsort()
            .args(["tune-unknown", "--max-unknown", budget, "--model"])
            .arg(model)
            .arg("--out")
            .arg(&tuned)
            .arg(real_objects()));
        assert!(ok, "{err}");
        assert!(
            out.contains("tuned on 12 views of 12 in-class instances"),
            "{out}"
        );
        let (after, unknown) = in_class_novelty(&tuned);
        let above = after.iter().filter(|&&n| n > 1.0).count();
        assert!(above <= allowed, "{budget}: {above} unknown of {after:?}");
        assert!(unknown <= budget.parse::<f64>().unwrap() + 1e-12);
        // The smallest such factor: the view it was read off sits at the moved threshold.
        let pivot = sorted[sorted.len() - 1 - allowed];
        let (t0, _) = threshold(model);
        let (t1, record) = threshold(&tuned);
        let factor = record["factor"].as_f64().unwrap();
        assert!(
            (t1 / t0 - factor).abs() < 1e-9 * factor,
            "{t0} {t1} {record}"
        );
        assert!((factor / pivot - 1.0).abs() < 1e-6, "{factor} vs {pivot}");
        assert_eq!(record["views"], 12);
        assert_eq!(
            record["max_unknown"].as_f64().unwrap(),
            budget.parse::<f64>().unwrap()
        );
        // Only the threshold moved: the scores keep their order, scaled by the factor.
        for (b, a) in before.iter().zip(&after) {
            assert!((b / factor - a).abs() < 1e-6 * b.max(1.0), "{b} {a}");
        }
    }
    // Tuning a tuned model again records the factor since the calibration, all tunings.
    let once = t.path().join("tuned-0");
    let twice = t.path().join("twice");
    let (ok, _, err) = run(gpsort()
        .args(["tune-unknown", "--max-unknown", "0.25", "--model"])
        .arg(&once)
        .arg("--out")
        .arg(&twice)
        .arg(real_objects()));
    assert!(ok, "{err}");
    let (t0, _) = threshold(model);
    let (t2, record) = threshold(&twice);
    let total = record["factor"].as_f64().unwrap();
    assert!((t2 / t0 - total).abs() < 1e-9 * total, "{t0} {t2} {record}");
    // And lands where one tuning to the second budget does (the factors compose).
    let (_, direct) = threshold(&t.path().join("tuned-0.25"));
    let direct = direct["factor"].as_f64().unwrap();
    assert!((total / direct - 1.0).abs() < 1e-6, "{total} vs {direct}");
    // Refused, naming what is wrong: the model's own directory, a budget out of range, a
    // directory with no view of the model's classes.
    let (ok, _, err) = run(gpsort()
        .args(["tune-unknown", "--model"])
        .arg(model)
        .arg("--out")
        .arg(model)
        .arg(real_objects()));
    assert!(
        !ok && err.contains("write the tuned model elsewhere"),
        "{err}"
    );
    let (ok, _, err) = run(gpsort()
        .args(["tune-unknown", "--max-unknown", "1", "--model"])
        .arg(model)
        .arg("--out")
        .arg(t.path().join("x"))
        .arg(real_objects()));
    assert!(!ok && err.contains("--max-unknown 1"), "{err}");
    let others = t.path().join("others");
    copy_tree(&real_objects().join("other"), &others.join("other"));
    let (ok, _, err) = run(gpsort()
        .args(["tune-unknown", "--model"])
        .arg(model)
        .arg("--out")
        .arg(t.path().join("y"))
        .arg(&others));
    assert!(
        !ok && err.contains("no view of the model's classes"),
        "{err}"
    );
    assert!(!t.path().join("y").exists(), "nothing written");
}
