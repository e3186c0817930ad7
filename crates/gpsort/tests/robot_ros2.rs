//! A robot sorts a table through ROS 2 alone: `gpsort robot-sim` (a simulated table and robot,
//! a process of its own) publishes its camera's PointCloud2 frames and carries out what arrives
//! on /gpsort/instruction; `gpsort sort --live ros2:/camera/points --robot ros2` sees only those
//! frames and the robot's answers. Both on a private ROS 2 domain, loopback only.

mod common;

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;

use common::Killed;

#[test]
fn sort_live_sorts_a_simulated_robots_table_over_ros2_only() {
    let model = common::model();
    let dir = tempfile::tempdir().unwrap();
    let report = dir.path().join("robot.json");
    let out = dir.path().join("out");
    // A domain of its own, so that parallel runs of this test never meet.
    let domain = (100 + std::process::id() % 100).to_string();
    let env = [
        ("ROS_DOMAIN_ID", domain.as_str()),
        ("ROS_LOCALHOST_ONLY", "1"),
    ];
    let robot = Killed(
        Command::new(env!("CARGO_BIN_EXE_gpsort"))
            .args(["robot-sim", "--objects", "4", "--seed", "3", "--report"])
            .arg(&report)
            .args(["--exit-when-clear", "30"])
            .envs(env)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap(),
    );
    let sort = Command::new(env!("CARGO_BIN_EXE_gpsort"))
        .args(["sort", "--live", "ros2:/camera/points", "--robot", "ros2"])
        .arg("--model")
        .arg(model)
        .args([
            "--goal",
            "mug,bowl -> bin 2; * -> bin 1; unknown -> bin 3",
            "--page",
            "127.0.0.1:0",
            "--answer-timeout",
            "60",
            "--camera-timeout",
            "60",
            "--out",
        ])
        .arg(&out)
        .envs(env)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let sort = Killed(sort);
    let deadline = Instant::now() + Duration::from_secs(600);
    let mut sort = sort;
    let status = loop {
        if let Some(s) = sort.0.try_wait().unwrap() {
            break s;
        }
        assert!(Instant::now() < deadline, "sort --live did not finish");
        std::thread::sleep(Duration::from_millis(200));
    };
    let mut stderr = String::new();
    std::io::Read::read_to_string(sort.0.stderr.as_mut().unwrap(), &mut stderr).unwrap();
    assert!(status.success(), "sort --live failed: {stderr}");
    drop(robot);

    // The robot's record: every object off the table, in a bin named by the goal.
    let r: Value = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    let objects = r["objects"].as_array().unwrap();
    assert_eq!(objects.len(), 4);
    assert!(
        objects.iter().all(|o| o["on_table"] == false),
        "left on the table: {objects:?}"
    );
    let right = objects
        .iter()
        .filter(|o| {
            let want = match o["category"].as_str().unwrap() {
                "mug" | "bowl" => "bin 2",
                _ => "bin 1",
            };
            o["bin"] == want
        })
        .count();
    assert!(
        right >= 2,
        "only {right} of 4 in the goal's bin: {objects:?}"
    );
    // The payload a robot acts on: the action, the object's centroid and box in the input's
    // frame, named, and the request id its answer refers to.
    let ins = &r["last_instruction"];
    assert_eq!(ins["frame_id"], "camera_depth_optical_frame");
    assert!(ins["id"].as_u64().unwrap() >= 4);
    assert!(matches!(
        ins["action"]["kind"].as_str(),
        Some("bin" | "move" | "ask")
    ));
    let c: [f32; 3] = serde_json::from_value(ins["centroid"].clone()).unwrap();
    let b: [[f32; 3]; 2] = serde_json::from_value(ins["bbox"].clone()).unwrap();
    assert!(
        (0..3).all(|k| b[0][k] <= c[k] && c[k] <= b[1][k]),
        "{c:?} outside {b:?}"
    );
    assert!(c[2] > 0.3, "a centroid in front of the camera");

    // gpsort's side: every instruction answered, the same count as the robot carried out.
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let instructions = summary["instructions"].as_array().unwrap();
    assert_eq!(instructions.len(), r["actions"].as_array().unwrap().len());
    assert!(instructions.iter().all(|i| !i["answer"].is_null()));
    assert!(
        summary["text"]
            .as_str()
            .unwrap()
            .contains("the table is clear")
    );
}
