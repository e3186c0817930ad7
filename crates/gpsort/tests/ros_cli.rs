//! `gpsort serve` on recorded bags: a Foxglove recording comes out, bad topics and bad clouds
//! get clear messages.

use std::path::{Path, PathBuf};

use assert_cmd::Command;

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data/ros")
        .join(name)
}

fn gpsort() -> Command {
    Command::cargo_bin("gpsort").unwrap()
}

#[test]
fn serve_replays_a_bag_into_a_foxglove_recording() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run.mcap");
    for bag in ["ros2_scene.mcap", "ros1_scene_bz2.bag", "debian_rosbag.bag"] {
        let o = gpsort()
            .args(["serve", "--labeller", "truth", "--bag"])
            .arg(data(bag))
            .arg("--record")
            .arg(&out)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(o.status.success(), "{bag}: {err}");
        assert!(err.contains("2 frames in"), "{bag}: {err}");
        assert!(err.contains("wrote 2 frames"), "{bag}: {err}");
        let bytes = std::fs::read(&out).unwrap();
        assert!(bytes.starts_with(b"\x89MCAP0\r\n") && bytes.ends_with(b"\x89MCAP0\r\n"));
    }
    // A range: the second message only.
    let o = gpsort()
        .args([
            "serve",
            "--labeller",
            "truth",
            "--first",
            "1",
            "--count",
            "1",
            "--bag",
        ])
        .arg(data("ros2_scene.mcap"))
        .arg("--record")
        .arg(&out)
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&o.stderr).contains("wrote 1 frames"));
}

#[test]
fn serve_explains_bad_topics_and_skips_bad_clouds() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run.mcap");
    let o = gpsort()
        .args(["serve", "--labeller", "truth", "--topic", "/nope", "--bag"])
        .arg(data("ros2_scene.mcap"))
        .arg("--record")
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(err.contains("no topic `/nope`"), "{err}");
    assert!(err.contains("/camera/depth_registered/points"), "{err}");
    assert!(!out.exists());

    let o = gpsort()
        .args(["serve", "--labeller", "truth", "--topic", "/notes", "--bag"])
        .arg(data("ros1_scene_bz2.bag"))
        .arg("--record")
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(
        err.contains("carries std_msgs/String, not sensor_msgs/PointCloud2"),
        "{err}"
    );

    let o = gpsort()
        .args([
            "serve",
            "--labeller",
            "truth",
            "--topic",
            "/no_xyz",
            "--bag",
        ])
        .arg(data("ros2_scene.mcap"))
        .arg("--record")
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("lack x, y, z"), "{err}");
    assert!(err.contains("1 skipped"), "{err}");
}
