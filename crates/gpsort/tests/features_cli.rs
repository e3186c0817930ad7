//! `gpsort features`, `gpsort codebook` and `gpsort encode` end to end, on a real cluster
//! (data/features/, PCL 1.13 reference output alongside).

use std::path::{Path, PathBuf};

use assert_cmd::Command;

fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../data/features")
        .join(name)
}

fn gpsort() -> Command {
    Command::cargo_bin("gpsort").unwrap()
}

/// Rows of a CSV written by gpsort: (first field, numbers).
fn read_csv(path: &Path) -> Vec<(String, Vec<f32>)> {
    let text = std::fs::read_to_string(path).unwrap();
    text.lines()
        .skip(1)
        .map(|l| {
            let mut f = l.split(',');
            let first = f.next().unwrap().to_string();
            (first, f.map(|v| v.parse().unwrap()).collect())
        })
        .collect()
}

fn pcl_reference(name: &str) -> Vec<Vec<f32>> {
    let bytes = std::fs::read(data(name)).unwrap();
    bytes
        .chunks_exact(33 * 4)
        .map(|c| {
            c.chunks_exact(4)
                .map(|b| f32::from_le_bytes(b.try_into().unwrap()))
                .collect()
        })
        .collect()
}

#[test]
fn fpfh_csv_equals_pcl_with_the_files_normals() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("f.csv");
    gpsort()
        .args(["features", "fpfh"])
        .arg(data("v5_learn0_obj2.pcd"))
        .args(["--radius", "0.025", "--threads", "2", "--out"])
        .arg(&out)
        .assert()
        .success();
    let rows = read_csv(&out);
    let want = pcl_reference("v5_learn0_obj2.fpfh");
    assert_eq!(rows.len(), want.len());
    let mut within = 0;
    for (i, (idx, v)) in rows.iter().enumerate() {
        assert_eq!(idx.parse::<usize>().unwrap(), i);
        assert_eq!(v.len(), 33);
        let worst = v
            .iter()
            .zip(&want[i])
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f32::max);
        within += (worst <= 1e-3) as usize;
    }
    assert!(
        within as f64 >= 0.999 * rows.len() as f64,
        "{within} of {}",
        rows.len()
    );

    // Estimating normals instead (PCA over 1 cm, as the harness did): normals within ~1e-7 rad
    // of PCL's, but FPFH bins are that sensitive, so only most points stay within 1e-2.
    let out2 = dir.path().join("g.csv");
    gpsort()
        .args(["features", "fpfh"])
        .arg(data("v5_learn0_obj2.pcd"))
        .args([
            "--radius",
            "0.025",
            "--estimate-normals",
            "--normal-radius",
            "0.01",
            "--out",
        ])
        .arg(&out2)
        .assert()
        .success();
    let rows2 = read_csv(&out2);
    assert_eq!(rows2.len(), want.len());
    let close = rows2
        .iter()
        .zip(&want)
        .filter(|((_, v), w)| v.iter().zip(w.iter()).all(|(a, b)| (a - b).abs() <= 1e-2))
        .count();
    assert!(close as f64 >= 0.9 * want.len() as f64, "{close}");
}

#[test]
fn codebook_and_encode_over_a_dataset() {
    let dir = tempfile::tempdir().unwrap();
    let views = dir.path().join("views");
    std::fs::create_dir(&views).unwrap();
    // Three "views": descriptors of the cluster at three radii.
    for (i, r) in ["0.015", "0.02", "0.025"].iter().enumerate() {
        gpsort()
            .args(["features", "fpfh"])
            .arg(data("v5_learn0_obj2.pcd"))
            .args(["--radius", r, "--out"])
            .arg(views.join(format!("view{i}.csv")))
            .assert()
            .success();
    }
    let cb = dir.path().join("cb.json");
    let build = gpsort()
        .args(["codebook", "build"])
        .arg(&views)
        .args(["--k", "16", "--seed", "7", "--per-view", "300", "--out"])
        .arg(&cb)
        .assert()
        .success();
    let stderr = String::from_utf8(build.get_output().stderr.clone()).unwrap();
    assert!(stderr.contains("seed 7"), "{stderr}");
    let info = gpsort()
        .args(["codebook", "info"])
        .arg(&cb)
        .assert()
        .success();
    let stdout = String::from_utf8(info.get_output().stdout.clone()).unwrap();
    assert!(stdout.contains("16 words of 33 values") && stdout.contains("trained on 900"));

    // The same seed gives the same codebook.
    let cb2 = dir.path().join("cb2.json");
    gpsort()
        .args(["codebook", "build"])
        .arg(&views)
        .args(["--k", "16", "--seed", "7", "--per-view", "300", "--out"])
        .arg(&cb2)
        .assert()
        .success();
    assert_eq!(std::fs::read(&cb).unwrap(), std::fs::read(&cb2).unwrap());

    for encoder in ["hard-max", "hard-sum", "hard-sqrt", "llc-max", "llc-sum"] {
        let codes = dir.path().join(format!("{encoder}.csv"));
        gpsort()
            .arg("encode")
            .arg(&views)
            .args(["--codebook"])
            .arg(&cb)
            .args(["--encoder", encoder, "--out"])
            .arg(&codes)
            .assert()
            .success();
        let rows = read_csv(&codes);
        assert_eq!(rows.len(), 3, "{encoder}");
        for (view, code) in rows {
            assert!(view.contains("view"));
            assert_eq!(code.len(), 16);
            let norm: f32 = code.iter().map(|v| v * v).sum();
            assert!((norm - 1.0).abs() < 1e-5, "{encoder}: {norm}");
        }
    }
}

#[test]
fn bad_input_gets_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x.csv");
    let fail = |args: &[&str], needle: &str| {
        let a = gpsort().args(args).assert().failure();
        let err = String::from_utf8(a.get_output().stderr.clone()).unwrap();
        assert!(err.contains(needle), "{args:?}: {err}");
    };
    let cluster = data("v5_learn0_obj2.pcd");
    let cluster = cluster.to_str().unwrap();
    let out_s = out.to_str().unwrap();
    fail(
        &["features", "fpfh", cluster, "--radius", "0", "--out", out_s],
        "radius",
    );
    fail(
        &[
            "features",
            "fpfh",
            "/no/such.pcd",
            "--radius",
            "0.02",
            "--out",
            out_s,
        ],
        "/no/such.pcd",
    );
    assert!(!out.exists());
    let bad = dir.path().join("bad.csv");
    std::fs::write(&bad, "index,f0\n0,1.0\n").unwrap();
    let cb = dir.path().join("cb.json");
    fail(
        &[
            "codebook",
            "build",
            bad.to_str().unwrap(),
            "--k",
            "2",
            "--out",
            cb.to_str().unwrap(),
        ],
        "expected index and 33 values",
    );
    std::fs::write(&cb, r#"{"format":"gpsort-codebook","version":99}"#).unwrap();
    fail(&["codebook", "info", cb.to_str().unwrap()], "version 99");
    fail(
        &[
            "encode",
            cluster,
            "--codebook",
            cb.to_str().unwrap(),
            "--encoder",
            "bow",
            "--out",
            out_s,
        ],
        "unknown encoder",
    );
}
