//! `gpsort train`, `gpsort predict` and `gpsort evaluate` end to end on a small synthetic
//! feature file: model files round trip, outputs are well formed and sensible, bad input is
//! refused with a message naming the file.

use assert_cmd::Command;
use std::path::Path;

fn gpsort() -> Command {
    Command::cargo_bin("gpsort").unwrap()
}

/// Three well-separated classes with names, 4 features.
fn write_features(path: &Path, n: usize, phase: f64) {
    let names = ["mug", "bowl", "box"];
    let mut s = String::from("label,f1,f2,f3,f4\n");
    for i in 0..n {
        let c = i % 3;
        let row: Vec<String> = (0..4)
            .map(|j| {
                let centre = if j == c { 2.0 } else { 0.0 };
                format!(
                    "{:.6}",
                    centre + 0.5 * ((i * 4 + j) as f64 * 0.77 + phase).sin()
                )
            })
            .collect();
        s += &format!("{},{}\n", names[c], row.join(","));
    }
    std::fs::write(path, s).unwrap();
}

fn stdout(cmd: &mut Command) -> String {
    let out = cmd.output().unwrap();
    assert!(
        out.status.success(),
        "failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

#[test]
fn gp_train_predict_evaluate_round_trip() {
    let dir = tempfile::tempdir().unwrap();
    let (train, test, model, probs) = (
        dir.path().join("train.csv"),
        dir.path().join("test.csv"),
        dir.path().join("gp.model"),
        dir.path().join("p.csv"),
    );
    write_features(&train, 60, 0.0);
    write_features(&test, 30, 1.3);
    let out = gpsort()
        .args([
            "train",
            "--classifier",
            "gp",
            "--seed",
            "3",
            "--restarts",
            "1",
        ])
        .arg("--features")
        .arg(&train)
        .arg("--out")
        .arg(&model)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("seed 3") && err.contains("log q"), "{err}");
    stdout(
        gpsort()
            .arg("predict")
            .arg("--model")
            .arg(&model)
            .arg("--features")
            .arg(&test)
            .arg("--out")
            .arg(&probs)
            .args(["--method", "gh"]),
    );
    let text = std::fs::read_to_string(&probs).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        "label,predicted,p_bowl,p_box,p_mug,entropy,latent_var"
    );
    let mut right = 0;
    for line in lines {
        let f: Vec<&str> = line.split(',').collect();
        let p: Vec<f64> = f[2..5].iter().map(|v| v.parse().unwrap()).collect();
        assert!((p.iter().sum::<f64>() - 1.0).abs() < 1e-9, "{line}");
        assert!(f[6].parse::<f64>().unwrap() > 0.0);
        right += usize::from(f[0] == f[1]);
    }
    assert!(right >= 27, "only {right}/30 right on separable data");
    let json = stdout(
        gpsort()
            .arg("evaluate")
            .arg("--model")
            .arg(&model)
            .arg("--features")
            .arg(&test)
            .arg("--json"),
    );
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(v["classes"], serde_json::json!(["bowl", "box", "mug"]));
    let acc = v["metrics"]["accuracy"].as_f64().unwrap();
    assert!(
        (acc - right as f64 / 30.0).abs() < 1e-12,
        "evaluate and predict disagree"
    );
    let text = stdout(
        gpsort()
            .arg("evaluate")
            .arg("--model")
            .arg(&model)
            .arg("--features")
            .arg(&test),
    );
    assert!(
        text.contains("confusion") && text.contains("ece (15)"),
        "{text}"
    );
}

#[test]
fn svm_and_fixed_hyper_gp_train_and_bad_input_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let (train, model) = (dir.path().join("train.csv"), dir.path().join("svm.model"));
    write_features(&train, 45, 0.0);
    stdout(
        gpsort()
            .args(["train", "--classifier", "svm", "--hyper", "10,0.5"])
            .arg("--features")
            .arg(&train)
            .arg("--out")
            .arg(&model),
    );
    let json = stdout(
        gpsort()
            .arg("evaluate")
            .arg("--model")
            .arg(&model)
            .arg("--features")
            .arg(&train)
            .arg("--json"),
    );
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert!(v["metrics"]["accuracy"].as_f64().unwrap() > 0.95);
    let gp = dir.path().join("gp.model");
    stdout(
        gpsort()
            .args(["train", "--hyper", "2,1.5", "--ard"])
            .arg("--features")
            .arg(&train)
            .arg("--out")
            .arg(&gp),
    );
    // A CSV is not a model.
    let out = gpsort()
        .arg("evaluate")
        .arg("--model")
        .arg(&train)
        .arg("--features")
        .arg(&train)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("train.csv") && err.contains("not a gpsort model"),
        "{err}"
    );
    // A truncated model.
    let bytes = std::fs::read(&gp).unwrap();
    std::fs::write(&gp, &bytes[..bytes.len() / 2]).unwrap();
    let out = gpsort()
        .arg("predict")
        .arg("--model")
        .arg(&gp)
        .arg("--features")
        .arg(&train)
        .arg("--out")
        .arg(dir.path().join("p.csv"))
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&out.stderr).contains("truncated"));
    // A malformed CSV names the file and the line.
    let bad = dir.path().join("bad.csv");
    std::fs::write(&bad, "label,f1,f2\nmug,1,2\nbowl,1,oops\n").unwrap();
    let out = gpsort()
        .arg("train")
        .arg("--features")
        .arg(&bad)
        .arg("--out")
        .arg(&model)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("bad.csv") && err.contains("line 3"),
        "{err}"
    );
    // Unknown labels at evaluation time.
    std::fs::write(&bad, "label,f1,f2,f3,f4\nplate,1,2,3,4\n").unwrap();
    let out = gpsort()
        .arg("evaluate")
        .arg("--model")
        .arg(&model)
        .arg("--features")
        .arg(&bad)
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&out.stderr).contains("plate"));
}
