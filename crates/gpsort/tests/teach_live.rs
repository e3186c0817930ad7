//! `gpsort teach NAME --live FOLDER`: a simulated table in the test process plays camera and
//! operator (through the folder and the page's routes only) while a new kind of object — a toy
//! car, of none of the model's classes — is put on the table and turned as the page asks. The
//! new model must call a view of it at an angle it was not taught from by its new name, still
//! call a known object by its class, and keep the taught views where `gpsort learn` reads them.

mod common;

use std::io::{BufRead, BufReader, Read};
use std::path::Path;
use std::process::{Command, Stdio};
use std::sync::Arc;
use std::time::{Duration, Instant};

use gpsort_world::distractors::{self, Kind};
use gpsort_world::{Arrangement, Category, SceneSpec, World, procedural};
use serde_json::Value;

use common::http;

/// A world of one object, standing at the middle of the table at `yaw`.
fn world_of(model: gpsort_world::ObjectModel, yaw: f32) -> World {
    let spec = SceneSpec {
        objects: 1,
        arrangement: Arrangement::Uncluttered,
        ..SceneSpec::default()
    };
    let (mut w, _) = World::new(spec, &[Arc::new(model)], 5).unwrap();
    w.place_upright(0, 0.0, 0.0, yaw).unwrap();
    w
}

fn snap(world: &mut World, path: &Path) {
    let camera = world.default_camera();
    let mut cloud = world.observe(&camera).cloud;
    cloud.clear_labels();
    gpsort_cloud::io::write(path, &cloud).unwrap();
}

fn classify(frame: &Path, model: &Path) -> Value {
    let out = Command::new(env!("CARGO_BIN_EXE_gpsort"))
        .arg("classify")
        .arg(frame)
        .arg("--model")
        .arg(model)
        .arg("--json")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "classify failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

/// The class of the largest object `classify --json` found.
fn largest_class(report: &Value) -> String {
    let objects = report.as_array().unwrap();
    let big = objects
        .iter()
        .max_by_key(|o| o["points"].as_u64().unwrap())
        .expect("an object");
    big["class"].as_str().unwrap().to_string()
}

#[test]
fn teaching_a_toy_car_by_turning_it_makes_the_next_classify_name_it() {
    let model = common::model();
    let dir = tempfile::tempdir().unwrap();
    let frames = dir.path().join("frames");
    std::fs::create_dir_all(&frames).unwrap();
    let taught = dir.path().join("taught");

    // A known class name is refused before anything starts.
    let refused = Command::new(env!("CARGO_BIN_EXE_gpsort"))
        .args(["teach", "mug", "--live"])
        .arg(&frames)
        .arg("--model")
        .arg(model)
        .arg("--out")
        .arg(&taught)
        .output()
        .unwrap();
    assert!(!refused.status.success());
    assert!(String::from_utf8_lossy(&refused.stderr).contains("already a class"));

    let car = distractors::generate(Kind::Toy, 3).unwrap();
    let views = 6;
    let turn = 60.0f32;
    let mut world = world_of(car.clone(), 0.0);
    let mut frame_no = 0;
    let mut next_frame = |w: &mut World| {
        snap(w, &frames.join(format!("frame{frame_no:03}.pcd")));
        frame_no += 1;
    };
    next_frame(&mut world);
    let mut child = Command::new(env!("CARGO_BIN_EXE_gpsort"))
        .args(["teach", "toy_car", "--live"])
        .arg(&frames)
        .arg("--model")
        .arg(model)
        .arg("--out")
        .arg(&taught)
        .args([
            "--views",
            &views.to_string(),
            "--turn",
            "60",
            "--page",
            "127.0.0.1:0",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut err = BufReader::new(child.stderr.take().unwrap());
    let mut line = String::new();
    let addr = loop {
        line.clear();
        assert!(
            err.read_line(&mut line).unwrap() > 0,
            "gpsort teach exited early"
        );
        if let Some(rest) = line.strip_prefix("gpsort teach: operator page at http://") {
            break rest.trim().trim_end_matches('/').to_string();
        }
    };
    let deadline = Instant::now() + Duration::from_secs(300);
    let mut answered = 0;
    let mut yaw = 0.0f32;
    let mut turns = 0;
    loop {
        assert!(Instant::now() < deadline, "teach did not finish");
        let (_, body) = http(&addr, "GET", "/state", "");
        let s: Value = serde_json::from_str(&body).unwrap();
        if !s["finished"].is_null() {
            break;
        }
        let Some(ins) = s["instruction"]
            .as_object()
            .filter(|i| i["id"].as_u64() > Some(answered))
        else {
            std::thread::sleep(Duration::from_millis(100));
            continue;
        };
        let id = ins["id"].as_u64().unwrap();
        match ins["action"]["kind"].as_str().unwrap() {
            "place" => {}
            "turn" => {
                assert_eq!(ins["action"]["degrees"].as_f64(), Some(60.0));
                yaw += turn.to_radians();
                turns += 1;
                world.place_upright(0, 0.0, 0.0, yaw).unwrap();
            }
            other => panic!("teach asked for {other}"),
        }
        next_frame(&mut world);
        let (code, body) = http(
            &addr,
            "POST",
            "/answer",
            &format!(r#"{{"instruction": {id}, "answer": "done"}}"#),
        );
        assert_eq!(code, 200, "{body}");
        answered = id;
    }
    let status = child.wait().unwrap();
    let mut rest = String::new();
    err.read_to_string(&mut rest).unwrap();
    assert!(status.success(), "teach failed: {rest}");
    assert_eq!(turns, views - 1);

    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(taught.join("taught.json")).unwrap())
            .unwrap();
    assert_eq!(summary["views"], views);
    assert_eq!(summary["classes"].as_array().unwrap().len(), 6);
    assert!(summary["taught_views_called_it"].as_u64().unwrap() >= views as u64 - 1);
    let captures = taught.join("captures/toy_car/taught");
    assert_eq!(std::fs::read_dir(&captures).unwrap().count(), views);

    // An angle it was not taught from (30° off every taught view): now a toy_car.
    let unseen = dir.path().join("unseen.pcd");
    snap(&mut world_of(car, 30f32.to_radians()), &unseen);
    let before = largest_class(&classify(&unseen, model));
    let after = largest_class(&classify(&unseen, &taught));
    assert_eq!(after, "toy_car", "before teaching it was {before}");
    // A known object is still what it was.
    let mug = procedural::generate(Category::Mug, 7).unwrap();
    let mug_frame = dir.path().join("mug.pcd");
    snap(&mut world_of(mug, 0.4), &mug_frame);
    assert_eq!(largest_class(&classify(&mug_frame, &taught)), "mug");
}
