//! `gpsort`'s ROS 1 node against the real ROS 1: Debian's `rosmaster`, a `rospy` publisher of a
//! real scene (from a bag recorded by Debian's `rosbag`) with bad clouds in between, and `rospy`
//! subscribers checking the labelled cloud and the MarkerArray. Garbage sent to the node's
//! sockets must not stop it.

use std::io::Write;
use std::net::{TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use gpsort_ros::ros1::{Node, NodeConfig};
use gpsort_ros::serve::{Outputs, run_ros1};
use gpsort_ros::{Recording, Selection, truth_labelling};

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data/ros")
        .join(name)
}

struct Master(Child);

impl Drop for Master {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// Debian's ROS 1: rospy and the messages for Debian's python3, and `rosmaster`.
fn have_ros1() -> bool {
    let rospy = gpsort_peers::python_imports(
        "/usr/bin/python3",
        "rospy, rosbag, sensor_msgs.msg, visualization_msgs.msg",
    );
    rospy && gpsort_peers::on_path("rosmaster").is_some()
}

fn free_port() -> u16 {
    TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

#[test]
fn node_talks_to_rospy_through_rosmaster_and_survives_garbage() {
    if !have_ros1() {
        gpsort_peers::missing(
            "Debian's ROS 1 (rosmaster, rospy)",
            "apt-get install python3-rosmaster python3-rospy python3-rosbag python3-sensor-msgs \
             python3-visualization-msgs",
        );
        return;
    }
    let port = free_port();
    let uri = format!("http://127.0.0.1:{port}/");
    let ros_home = tempfile::tempdir().unwrap();
    let master = Master(
        Command::new("rosmaster")
            .args(["--core", "-p", &port.to_string()])
            .env("ROS_MASTER_URI", &uri)
            .env("ROS_HOME", ros_home.path())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("start rosmaster"),
    );
    let start = Instant::now();
    while TcpStream::connect(("127.0.0.1", port)).is_err() {
        assert!(
            start.elapsed() < Duration::from_secs(20),
            "rosmaster did not come up"
        );
        std::thread::sleep(Duration::from_millis(100));
    }

    let node = Node::start(NodeConfig {
        master_uri: uri.clone(),
        name: "/gpsort".into(),
        host: "127.0.0.1".into(),
        bind: "127.0.0.1".into(),
    })
    .unwrap();
    // Garbage at both of the node's sockets before anyone talks to it properly.
    for port in [node.api_port(), node.tcpros_port()] {
        let mut s = TcpStream::connect(("127.0.0.1", port)).unwrap();
        let _ = s.write_all(b"\xff\xff\xff\x7fGARBAGE\r\n\r\n<not xml>");
    }

    let peer = Command::new("/usr/bin/python3")
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/ros1_live_peer.py"))
        .arg(data("debian_rosbag.bag"))
        .args([
            "/camera/depth_registered/points",
            "/gpsort/labelled",
            "/gpsort/markers",
        ])
        .env("ROS_MASTER_URI", &uri)
        .env("ROS_HOSTNAME", "127.0.0.1")
        .env("ROS_HOME", ros_home.path())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();

    let mut labeller = |c: &gpsort_cloud::Cloud| Ok::<_, String>(truth_labelling(c));
    let mut out = Outputs {
        ros1: Some((&node, "/gpsort/labelled", "/gpsort/markers")),
        ros2: None,
        live: None,
        record: None,
        table_colour: gpsort_show::palette::TABLE,
        other_colour: gpsort_show::palette::UNLABELLED,
    };
    let stats = run_ros1(
        &node,
        "/camera/depth_registered/points",
        &mut labeller,
        &mut out,
        Some(2),
        Some(Duration::from_secs(60)),
        |_| {},
    )
    .unwrap();
    let o = peer.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "peer failed: {stderr}");
    assert_eq!(stats.frames, 2, "{stats:?}");
    assert_eq!(stats.failed, 2, "both bad clouds were skipped: {stats:?}");
    assert!(
        node.stats().errors >= 2,
        "garbage connections counted: {:?}",
        node.stats()
    );

    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap_or_else(|e| {
        panic!(
            "peer output: {e}: {} / {stderr}",
            String::from_utf8_lossy(&o.stdout)
        )
    });
    let scene: Vec<_> = Recording::open(&data("debian_rosbag.bag"), &Selection::default())
        .unwrap()
        .map(Result::unwrap)
        .collect();
    let want = truth_labelling(&scene[0].cloud);
    assert!(want.objects.len() >= 2);
    let clouds = v["clouds"].as_array().unwrap();
    assert_eq!(clouds.len(), 2, "{v}");
    for (k, c) in clouds.iter().enumerate() {
        assert_eq!(
            (c["width"].as_u64(), c["height"].as_u64()),
            (Some(160), Some(120))
        );
        assert_eq!(
            c["fields"],
            serde_json::json!(["x", "y", "z", "rgb", "label"])
        );
        assert_eq!(c["bytes"].as_u64(), Some(160 * 120 * 20));
        assert_eq!(c["frame"], "camera_rgb_optical_frame");
        assert_eq!(
            c["stamp_ns"].as_u64(),
            Some(scene[k].header.stamp.as_nanos())
        );
    }
    let arrays = v["markers"].as_array().unwrap();
    assert_eq!(arrays.len(), 2);
    for a in arrays {
        let a = a.as_array().unwrap();
        assert_eq!(
            a.len(),
            1 + 2 * want.objects.len(),
            "DELETEALL, then a box and a label per object"
        );
        assert_eq!(a[0]["action"], 3);
        for (k, o) in want.objects.iter().enumerate() {
            let (cube, text) = (&a[1 + 2 * k], &a[2 + 2 * k]);
            assert_eq!(
                (cube["ns"].as_str(), cube["type"].as_i64()),
                (Some("boxes"), Some(1))
            );
            assert_eq!(text["type"], 9);
            assert_eq!(text["text"], o.caption());
            let size = o.bbox.size();
            for i in 0..3 {
                let s = cube["scale"][i].as_f64().unwrap();
                assert!((s - (size[i] as f64).max(0.005)).abs() < 1e-6);
                let p = cube["position"][i].as_f64().unwrap();
                assert!((p - o.bbox.centre()[i] as f64).abs() < 1e-6);
            }
        }
    }
    drop(node);
    drop(master);
}
