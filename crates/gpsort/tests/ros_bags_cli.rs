//! `gpsort classify`, `gpsort segment` and `gpsort serve` on robot recordings and live ROS 1,
//! with a real (small) trained model: every message of a bag written by `rosbags` or Debian's
//! `rosbag` gives exactly what the same scene gives as a PCD; ranges select messages; bad
//! recordings get clear messages; and the live node, fed a real 640×480 Kinect scene by a
//! `rospy` publisher through Debian's `rosmaster`, publishes the classes and objects that
//! `gpsort classify` finds in the same file.

use std::path::{Path, PathBuf};
use std::process::{Child, Stdio};
use std::time::{Duration, Instant};

use assert_cmd::Command;
use serde_json::Value;

mod common;

const TOPIC: &str = "/camera/depth_registered/points";

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data")
        .join(name)
}

fn gpsort() -> Command {
    Command::cargo_bin("gpsort").unwrap()
}

/// The tests' small real model (`common`), with "unknown": these tests compare what `serve`
/// and `classify` call each object, "unknown" included.
fn model() -> &'static Path {
    common::model()
}

fn run_ok(cmd: &mut Command) -> (String, String) {
    let o = cmd.output().unwrap();
    let (out, err) = (
        String::from_utf8_lossy(&o.stdout).to_string(),
        String::from_utf8_lossy(&o.stderr).to_string(),
    );
    assert!(o.status.success(), "failed: {err}");
    (out, err)
}

fn run_err(cmd: &mut Command) -> String {
    let o = cmd.output().unwrap();
    assert!(!o.status.success(), "should have failed");
    String::from_utf8_lossy(&o.stderr).to_string()
}

fn lines(text: &str) -> Vec<Value> {
    text.lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{e}: {l}")))
        .collect()
}

fn classify(input: &Path) -> Command {
    let mut c = gpsort();
    c.arg("classify").arg("--model").arg(model()).arg(input);
    c
}

/// The objects of a classify report, without the floating-point noise of the JSON round trip.
fn objects(v: &Value) -> Vec<(String, u64, String)> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|o| {
            (
                o["class"].as_str().unwrap().to_owned(),
                o["points"].as_u64().unwrap(),
                format!("{:.9} {}", o["probability"], o["centroid"]),
            )
        })
        .collect()
}

#[test]
fn classify_every_message_of_bags_as_the_pcd_and_ranges() {
    let dir = tempfile::tempdir().unwrap();
    let reference = dir.path().join("ref");
    let (out, _) = run_ok(
        classify(&data("ros/learn0_160x120.pcd"))
            .arg("--json")
            .arg("--out")
            .arg(&reference),
    );
    let want = objects(&serde_json::from_str(&out).unwrap());
    assert!(want.len() >= 2, "the scene has objects: {want:?}");
    let want_pcd = std::fs::read(dir.path().join("ref.pcd")).unwrap();
    let want_cloud = gpsort_cloud::io::read(&dir.path().join("ref.pcd")).unwrap();
    for bag in [
        "ros/ros2_scene.mcap",
        "ros/ros1_scene_bz2.bag",
        "ros/ros1_scene_lz4.bag",
        "ros/debian_rosbag.bag",
    ] {
        let prefix = dir.path().join("per-message");
        let record = dir.path().join("run.mcap");
        let (out, err) = run_ok(
            classify(&data(bag))
                .args(["--json", "--topic", TOPIC, "--out"])
                .arg(&prefix)
                .arg("--record")
                .arg(&record),
        );
        let got = lines(&out);
        let n = if bag.contains("lz4") { 1 } else { 2 };
        assert_eq!(got.len(), n, "{bag}: one line per message: {out}");
        for (k, line) in got.iter().enumerate() {
            assert_eq!(line["message"], k as u64, "{bag}");
            assert_eq!(
                (line["width"].as_u64(), line["height"].as_u64()),
                (Some(160), Some(120))
            );
            assert_eq!(line["frame_id"], "camera_rgb_optical_frame");
            assert_eq!(objects(&line["objects"]), want, "{bag} message {k}");
            let path = gpsort_cloud_path(&prefix, k, "pcd");
            if bag.contains("debian") {
                // Its own colour layout (rgb, alpha 255): same points, other background colours.
                let got = gpsort_cloud::io::read(&path).unwrap();
                let bits = |c: &gpsort_cloud::Cloud| -> Vec<[u32; 3]> {
                    c.xyz_raw().iter().map(|p| p.map(f32::to_bits)).collect()
                };
                assert_eq!(bits(&got), bits(&want_cloud), "{bag} message {k}");
            } else {
                let pcd = std::fs::read(&path).unwrap();
                assert_eq!(pcd, want_pcd, "{bag}: coloured cloud of message {k}");
            }
            assert!(gpsort_cloud_path(&prefix, k, "png").exists());
            assert!(gpsort_cloud_path(&prefix, k, "ply").exists());
        }
        assert!(err.contains(&format!("wrote {n} frames to")), "{err}");
        let mcap = std::fs::read(&record).unwrap();
        assert!(mcap.starts_with(b"\x89MCAP0\r\n") && mcap.ends_with(b"\x89MCAP0\r\n"));
        for f in std::fs::read_dir(dir.path()).unwrap() {
            let f = f.unwrap().path();
            if f.to_string_lossy().contains("per-message") {
                std::fs::remove_file(f).unwrap();
            }
        }
    }
    // Ranges: the second message only, three ways; and a range past the end is empty.
    for range in [
        vec!["--messages", "1..2"],
        vec!["--messages", "1..=1"],
        vec!["--start", "1", "--count", "1"],
        vec!["--messages", "1.."],
    ] {
        let (out, _) = run_ok(
            classify(&data("ros/ros2_scene.mcap"))
                .args(["--json", "--topic", TOPIC])
                .args(&range),
        );
        let got = lines(&out);
        assert_eq!(got.len(), 1, "{range:?}: {out}");
        assert_eq!(got[0]["message"], 1);
    }
    let (out, _) = run_ok(classify(&data("ros/ros2_scene.mcap")).args([
        "--json",
        "--topic",
        TOPIC,
        "--messages",
        "5..9",
    ]));
    assert!(out.is_empty(), "{out}");
    // An unorganized, big-endian, dense cloud (rosbags): classified, clouds written, no picture.
    let prefix = dir.path().join("be");
    let (out, err) = run_ok(
        classify(&data("ros/ros2_unorganized_be.mcap"))
            .arg("--json")
            .arg("--out")
            .arg(&prefix),
    );
    let got = lines(&out);
    assert_eq!(got.len(), 1);
    assert_eq!(got[0]["height"], 1);
    assert!(!got[0]["objects"].as_array().unwrap().is_empty(), "{out}");
    assert!(gpsort_cloud_path(&prefix, 0, "pcd").exists());
    assert!(!gpsort_cloud_path(&prefix, 0, "png").exists());
    assert!(err.contains("no sensor-view pictures"), "{err}");
}

fn gpsort_cloud_path(prefix: &Path, k: usize, ext: &str) -> PathBuf {
    PathBuf::from(format!("{}.{k:06}.{ext}", prefix.display()))
}

#[test]
fn segment_every_message_of_bags_as_the_pcd() {
    let dir = tempfile::tempdir().unwrap();
    let (out, _) = run_ok(
        gpsort()
            .args(["segment", "--json"])
            .arg(data("ros/learn0_160x120.pcd")),
    );
    let want: Value = serde_json::from_str(&out).unwrap();
    let strip = |v: &Value| {
        let mut v = v.clone();
        let o = v.as_object_mut().unwrap();
        for k in ["input", "timings_ms", "message", "log_time_ns"] {
            o.remove(k);
        }
        v
    };
    assert!(want["objects"].as_array().unwrap().len() >= 2);
    for bag in [
        "ros/ros2_scene.mcap",
        "ros/ros1_scene_bz2.bag",
        "ros/debian_rosbag.bag",
    ] {
        let prefix = dir.path().join("labels");
        let (out, _) = run_ok(
            gpsort()
                .args(["segment", "--json", "--topic", TOPIC, "--out"])
                .arg(&prefix)
                .arg(data(bag)),
        );
        let got = lines(&out);
        assert_eq!(got.len(), 2, "{bag}: {out}");
        for (k, line) in got.iter().enumerate() {
            assert_eq!(line["message"], k as u64);
            assert_eq!(strip(line), strip(&want), "{bag} message {k}");
            assert!(gpsort_cloud_path(&prefix, k, "pcd").exists());
        }
    }
    let err = run_err(
        gpsort()
            .args(["segment", "--repeat", "3"])
            .arg(data("ros/ros2_scene.mcap")),
    );
    assert!(err.contains("--repeat"), "{err}");
}

#[test]
fn bad_recordings_get_clear_messages() {
    let dir = tempfile::tempdir().unwrap();
    let bag = data("ros/ros2_scene.mcap");
    // A missing topic names the file, the topic and the PointCloud2 topics there are.
    let err = run_err(classify(&bag).args(["--topic", "/nope"]));
    assert!(
        err.contains("ros2_scene.mcap") && err.contains("no topic `/nope`"),
        "{err}"
    );
    assert!(err.contains(TOPIC), "{err}");
    // A topic of another type.
    let err = run_err(
        gpsort()
            .args(["segment", "--topic", "/notes"])
            .arg(data("ros/ros1_scene_bz2.bag")),
    );
    assert!(
        err.contains("carries std_msgs/String, not sensor_msgs/PointCloud2"),
        "{err}"
    );
    // Two PointCloud2 topics and none named.
    let err = run_err(&mut classify(&bag));
    assert!(err.contains("name a topic with --topic"), "{err}");
    // A cloud without x/y/z: a JSON error line, a message, and a failure since nothing was
    // classified.
    let o = classify(&bag)
        .args(["--json", "--topic", "/no_xyz"])
        .output()
        .unwrap();
    let (out, err) = (
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr),
    );
    assert!(!o.status.success());
    assert!(
        err.contains("lack x, y, z") && err.contains("no message could be classified"),
        "{err}"
    );
    let l = lines(&out);
    assert_eq!(l.len(), 1);
    assert!(
        l[0]["error"].as_str().unwrap().contains("lack x, y, z"),
        "{out}"
    );
    // Recording options on a PCD.
    let err = run_err(classify(&data("ros/learn0_160x120.pcd")).args(["--topic", TOPIC]));
    assert!(err.contains("apply to recordings"), "{err}");
    let err = run_err(classify(&bag).args(["--messages", "3..1"]));
    assert!(err.contains("ends before it starts"), "{err}");
    // Truncated in the second message's chunk: the first message is classified, then the
    // damage is reported with the file and the offset. (These ROS 1 bags hold both messages
    // and their connection records in one chunk, and the index at the end is gone: nothing
    // is left to list.)
    for name in ["ros2_scene.mcap", "ros1_scene_bz2.bag", "debian_rosbag.bag"] {
        let bytes = std::fs::read(data(&format!("ros/{name}"))).unwrap();
        let cut = dir.path().join(format!("cut-{name}"));
        std::fs::write(&cut, &bytes[..bytes.len() * 3 / 4]).unwrap();
        let o = classify(&cut)
            .args(["--json", "--topic", TOPIC])
            .output()
            .unwrap();
        let (out, err) = (
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr),
        );
        assert!(!o.status.success(), "{name}");
        assert!(err.contains(&cut.display().to_string()), "{name}: {err}");
        if name.ends_with(".bag") {
            assert!(err.contains("no topic") || err.contains("damaged"), "{err}");
            continue;
        }
        assert!(err.contains("damaged recording at byte"), "{name}: {err}");
        assert!(
            err.contains("stopped after 1 good messages"),
            "{name}: {err}"
        );
        let l = lines(&out);
        assert_eq!(l.len(), 1, "{name}: {out}");
        assert_eq!(l[0]["message"], 0);
        assert!(!l[0]["objects"].as_array().unwrap().is_empty());
    }
    // `gpsort serve` on the truncated MCAP: the intact frame is labelled and recorded, then
    // the damage is reported.
    let record = dir.path().join("cut.mcap");
    let err = run_err(
        gpsort()
            .args(["serve", "--labeller", "truth", "--bag"])
            .arg(dir.path().join("cut-ros2_scene.mcap"))
            .arg("--record")
            .arg(&record),
    );
    assert!(
        err.contains("wrote 1 frames") && err.contains("damaged recording"),
        "{err}"
    );
    assert!(err.contains("stopped after 1 frames"), "{err}");
    assert!(std::fs::read(&record).unwrap().ends_with(b"\x89MCAP0\r\n"));
}

/// A child process killed when dropped (a test that fails leaves nothing running).
#[test]
fn serve_ros1_with_a_real_model_agrees_with_classify() {
    if !common::ros1() {
        return;
    }
    // The real 640x480 Kinect scene, as `gpsort classify` sees it.
    let dir = tempfile::tempdir().unwrap();
    let scene = data("io/learn0.pcd");
    let (out, _) = run_ok(
        classify(&scene)
            .arg("--json")
            .arg("--out")
            .arg(dir.path().join("learn0")),
    );
    let want: Value = serde_json::from_str(&out).unwrap();
    let want = want.as_array().unwrap().clone();
    assert!(!want.is_empty());
    // The peer publishes it as a PointCloud2 built from an uncompressed binary PCD.
    let plain = dir.path().join("learn0_binary.pcd");
    let cloud = gpsort_cloud::io::read(&scene).unwrap();
    gpsort_cloud::io::write_pcd(&plain, &cloud, gpsort_cloud::io::PcdEncoding::Binary).unwrap();

    let master = common::rosmaster(dir.path());
    let uri = master.uri.clone();
    let node = std::process::Command::new(assert_cmd::cargo::cargo_bin("gpsort"))
        .args([
            "serve",
            "--ros1",
            "--topic",
            TOPIC,
            "--count",
            "3",
            "--idle-timeout",
            "60",
        ])
        .arg("--model")
        .arg(model())
        .env("ROS_MASTER_URI", &uri)
        .env("ROS_HOSTNAME", "127.0.0.1")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let peer = std::process::Command::new("/usr/bin/python3")
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/ros_serve_peer.py"))
        .arg(&plain)
        .args([TOPIC, "/gpsort/labelled", "/gpsort/markers"])
        .env("ROS_MASTER_URI", &uri)
        .env("ROS_HOSTNAME", "127.0.0.1")
        .env("ROS_HOME", dir.path())
        .output()
        .unwrap();
    let node = node.wait_with_output().unwrap();
    let node_err = String::from_utf8_lossy(&node.stderr);
    let peer_err = String::from_utf8_lossy(&peer.stderr);
    assert!(peer.status.success(), "peer: {peer_err}\nnode: {node_err}");
    assert!(node.status.success(), "node: {node_err}");
    assert!(node_err.contains("3 frames in"), "{node_err}");
    assert!(
        node_err.contains("previous frame's plane 1 times, searched 2 times"),
        "the second scene reused the first one's table: {node_err}"
    );
    assert!(
        node_err.contains("2 skipped"),
        "the garbage and the table-less clouds are skipped: {node_err}"
    );
    let v: Value = serde_json::from_slice(&peer.stdout).unwrap();
    check_labelled(&v, &want, "camera_rgb_optical_frame");
    drop(master);
}

fn have_cyclonedds() -> bool {
    gpsort_peers::python_imports("python3", "cyclonedds.domain")
}

#[test]
fn serve_ros2_with_a_real_model_agrees_with_classify() {
    if !have_cyclonedds() {
        gpsort_peers::missing(
            "Cyclone DDS's Python binding (the ROS 2 peer)",
            "python3 -m pip install cyclonedds",
        );
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let scene = data("io/learn0.pcd");
    let (out, _) = run_ok(
        classify(&scene)
            .arg("--json")
            .arg("--out")
            .arg(dir.path().join("learn0")),
    );
    let want: Value = serde_json::from_str(&out).unwrap();
    let want = want.as_array().unwrap().clone();
    assert!(!want.is_empty());
    let plain = dir.path().join("learn0_binary.pcd");
    let cloud = gpsort_cloud::io::read(&scene).unwrap();
    gpsort_cloud::io::write_pcd(&plain, &cloud, gpsort_cloud::io::PcdEncoding::Binary).unwrap();

    // A domain of its own, so that concurrent runs on this machine do not meet; loopback only.
    let domain = (100 + std::process::id() % 100).to_string();
    let node = std::process::Command::new(assert_cmd::cargo::cargo_bin("gpsort"))
        .args([
            "serve",
            "--ros2",
            "--topic",
            TOPIC,
            "--count",
            "3",
            "--idle-timeout",
            "60",
        ])
        .arg("--model")
        .arg(model())
        .env("ROS_DOMAIN_ID", &domain)
        .env("ROS_LOCALHOST_ONLY", "1")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut node = common::Killed(node);
    // Read the node's log while it runs, so that it can never block on a full pipe.
    let mut log = node.0.stderr.take().unwrap();
    let log = std::thread::spawn(move || {
        let mut s = String::new();
        std::io::Read::read_to_string(&mut log, &mut s).unwrap();
        s
    });
    let peer = std::process::Command::new("python3")
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/ros2_serve_peer.py"))
        .arg(&plain)
        .args([TOPIC, "/gpsort/labelled", "/gpsort/markers", &domain])
        .env("TMPDIR", dir.path())
        .output()
        .unwrap();
    let peer_err = String::from_utf8_lossy(&peer.stderr);
    let status = wait_at_most(&mut node.0, Duration::from_secs(60));
    let node_err = log.join().unwrap();
    assert!(peer.status.success(), "peer: {peer_err}\nnode: {node_err}");
    assert!(status.is_some_and(|s| s.success()), "node: {node_err}");
    assert!(node_err.contains("3 frames in"), "{node_err}");
    assert!(
        node_err.contains("previous frame's plane 1 times, searched 2 times"),
        "the second scene reused the first one's table: {node_err}"
    );
    assert!(
        node_err.contains("3 skipped"),
        "the garbage sample, the cloud without x/y/z and the table-less cloud are skipped: {node_err}"
    );
    let v: Value = serde_json::from_slice(&peer.stdout).unwrap();
    check_labelled(&v, &want, "camera_rgb_optical_frame");
}

/// The labelled clouds and markers a live node published (as its peer reports them) carry
/// exactly `gpsort classify`'s objects, three times.
fn check_labelled(v: &Value, want: &[Value], frame_id: &str) {
    let clouds = v["clouds"].as_array().unwrap();
    assert_eq!(clouds.len(), 3, "{v}");
    for c in clouds {
        assert_eq!(
            (c["width"].as_u64(), c["height"].as_u64()),
            (Some(640), Some(480))
        );
        assert_eq!(c["frame_id"], frame_id);
        let counts = c["label_counts"].as_object().unwrap();
        assert!(
            counts.get("1").and_then(Value::as_u64).unwrap_or(0) > 10_000,
            "table: {c}"
        );
        for (k, o) in want.iter().enumerate() {
            assert_eq!(
                counts.get(&(2 + k).to_string()).and_then(Value::as_u64),
                o["points"].as_u64(),
                "object {k}'s points in the labelled cloud"
            );
        }
        assert!(
            !counts.contains_key(&(2 + want.len()).to_string()),
            "no extra object"
        );
    }
    let arrays = v["markers"].as_array().unwrap();
    assert_eq!(arrays.len(), 3);
    for a in arrays {
        let a = a.as_array().unwrap();
        assert_eq!(
            a.len(),
            1 + 2 * want.len(),
            "DELETEALL, then a box and a label per object"
        );
        assert_eq!(a[0]["action"], 3, "DELETEALL first");
        for (k, o) in want.iter().enumerate() {
            let caption = format!(
                "{} {:.2}",
                o["class"].as_str().unwrap(),
                o["probability"].as_f64().unwrap()
            );
            assert_eq!(a[2 + 2 * k]["text"], caption.as_str(), "object {k}");
            assert_eq!(a[1 + 2 * k]["ns"], "boxes");
            assert_eq!(a[1 + 2 * k]["frame_id"], frame_id);
            // The box sits at the object's centroid as `gpsort classify` reports it.
            let centroid = o["centroid"].as_array().unwrap();
            let pos = a[1 + 2 * k]["position"].as_array().unwrap();
            for i in 0..3 {
                let (c, p) = (centroid[i].as_f64().unwrap(), pos[i].as_f64().unwrap());
                assert!(
                    (c - p).abs() < 0.08,
                    "object {k}: box at {pos:?}, centroid {centroid:?}"
                );
            }
        }
    }
}

/// Wait for a child, killing it after `limit`.
fn wait_at_most(child: &mut Child, limit: Duration) -> Option<std::process::ExitStatus> {
    let start = Instant::now();
    while start.elapsed() < limit {
        if let Ok(Some(s)) = child.try_wait() {
            return Some(s);
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    let _ = child.kill();
    None
}
