//! `gpsort sort --live FOLDER` against a table it cannot see inside: a simulated table in this
//! test process plays camera and operator. It writes each frame into the folder, reads the
//! instruction from the operator page (its JSON, and the page itself in headless Chromium),
//! carries it out in `gpsort-world` — a pick into the bin the instruction names, a move to a
//! clear spot — and answers through the page's own route. Everything between the two goes
//! through files and HTTP only, as with a person at a real table. Under `CI` a missing Chromium
//! is a failure, not a skip.

mod common;

use std::collections::HashMap;
use std::io::{BufRead, BufReader, Read};
use std::path::Path;
use std::process::{Command, Stdio};
use std::sync::Arc;
use std::time::{Duration, Instant};

use gpsort_world::{Arrangement, Category, SceneSpec, World, procedural};
use serde_json::Value;

use common::{Killed, chromium, dump_dom, http, http_bytes};

fn state(addr: &str) -> Value {
    let (code, body) = http(addr, "GET", "/state", "");
    assert_eq!(code, 200, "{body}");
    serde_json::from_str(&body).unwrap()
}

/// The simulated table: the world, its camera, and the frames written so far.
struct Sim {
    world: World,
    camera: gpsort_world::Camera,
    frames: usize,
    /// The centroid (camera frame) of each object in the latest frame.
    centroids: HashMap<u32, [f32; 3]>,
}

impl Sim {
    fn snap(&mut self, dir: &Path) {
        let obs = self.world.observe(&self.camera);
        self.centroids = obs.object_centroids();
        let mut cloud = obs.cloud;
        cloud.clear_labels();
        // gpsort's own write is atomic: the folder never shows a half-written frame. Binary,
        // uncompressed: its data block is a PointCloud2's (the ROS 1 camera peer sends it so).
        let path = dir.join(format!("frame{:03}.pcd", self.frames));
        gpsort_cloud::io::write_pcd(&path, &cloud, gpsort_cloud::io::PcdEncoding::Binary).unwrap();
        self.frames += 1;
    }

    /// The object whose points in the latest frame are centred nearest `c`.
    fn object_at(&self, c: [f32; 3]) -> u32 {
        let d2 = |p: &[f32; 3]| (0..3).map(|k| (p[k] - c[k]).powi(2)).sum::<f32>();
        *self
            .centroids
            .iter()
            .min_by(|a, b| d2(a.1).total_cmp(&d2(b.1)))
            .unwrap()
            .0
    }
}

/// The value of attribute `name` in the element with id `id` of a dumped DOM.
fn attr_of(dom: &str, id: &str, name: &str) -> Option<String> {
    let at = dom.find(&format!("id=\"{id}\""))?;
    let start = dom[..at].rfind('<')?;
    let end = at + dom[at..].find('>')?;
    let tag = &dom[start..end];
    let key = format!("{name}=\"");
    let v = tag.find(&key)? + key.len();
    Some(tag[v..v + tag[v..].find('"')?].to_string())
}

/// Four of the common model's objects (one per category it was trained on), apart, and the
/// first frame of them in `frames`.
fn table_of_four(frames: &Path) -> Sim {
    let models: Vec<_> = Category::ALL
        .iter()
        .map(|&c| Arc::new(procedural::generate(c, 7).unwrap()))
        .collect();
    let spec = SceneSpec {
        objects: 4,
        arrangement: Arrangement::Uncluttered,
        ..SceneSpec::default()
    };
    let (world, _) = World::new(spec, &models, 31).unwrap();
    let camera = world.default_camera();
    let mut sim = Sim {
        world,
        camera,
        frames: 0,
        centroids: HashMap::new(),
    };
    assert_eq!(sim.world.on_table().len(), 4);
    sim.snap(frames);
    sim
}

/// `gpsort sort --live SOURCE` with the common model, `goal` and the page on a free port;
/// the page's address, and the rest of its stderr once it ends.
fn start_sort(
    source: &std::ffi::OsStr,
    goal: &str,
    out: &Path,
    env: &[(&str, &str)],
) -> (Killed, String, std::thread::JoinHandle<String>) {
    let mut child = Killed(
        Command::new(env!("CARGO_BIN_EXE_gpsort"))
            .args(["sort", "--live"])
            .arg(source)
            .args(["--model"])
            .arg(common::model())
            .args(["--goal", goal, "--page", "127.0.0.1:0", "--out"])
            .arg(out)
            .envs(env.iter().copied())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap(),
    );
    let mut err = BufReader::new(child.0.stderr.take().unwrap());
    let mut line = String::new();
    let addr = loop {
        line.clear();
        assert!(err.read_line(&mut line).unwrap() > 0, "gpsort exited early");
        if let Some(rest) = line.strip_prefix("gpsort sort: operator page at http://") {
            break rest.trim().trim_end_matches('/').to_string();
        }
    };
    let log = std::thread::spawn(move || {
        let mut rest = String::new();
        err.read_to_string(&mut rest).unwrap();
        rest
    });
    (child, addr, log)
}

/// Carry out instruction `ins` as asked — a pick into the bin it names (an object asked about
/// goes to bin 0), a move to a clear spot — recording what was binned where; the answer.
fn carry_out(sim: &mut Sim, ins: &Value, binned: &mut Vec<(u32, String)>) -> &'static str {
    let id = ins["id"].as_u64().unwrap();
    let target = sim.object_at(serde_json::from_value(ins["centroid"].clone()).unwrap());
    match ins["action"]["kind"].as_str().unwrap() {
        "bin" => {
            let bin = ins["action"]["bin"].as_str().unwrap().to_string();
            let number: u32 = bin.trim_start_matches("bin ").parse().unwrap_or(9);
            sim.world.pick(target, number).unwrap();
            binned.push((target, bin));
        }
        "ask" => {
            sim.world.pick(target, 0).unwrap();
            binned.push((target, "asked".into()));
        }
        "move" => {
            sim.world
                .move_to_clear_spot(target, 1000 + id)
                .unwrap()
                .expect("room on a table of four");
        }
        other => panic!("unknown action {other}"),
    }
    "done"
}

/// Answer instruction `id` on the page.
fn answer(addr: &str, id: u64, answer: &str) {
    let (code, body) = http(
        addr,
        "POST",
        "/answer",
        &format!(r#"{{"instruction": {id}, "answer": "{answer}", "note": "test"}}"#),
    );
    assert_eq!(code, 200, "{body}");
}

/// Follow the page until the loop finishes: each new instruction goes to `act`, which carries
/// it out (or not) and says the answer, which is then given on the page. The loop's summary
/// and the number of instructions answered.
fn follow(addr: &str, mut act: impl FnMut(&Value) -> &'static str) -> (Value, u64) {
    let deadline = Instant::now() + Duration::from_secs(600);
    let mut answered = 0u64;
    loop {
        assert!(Instant::now() < deadline, "the loop did not finish in time");
        let s = state(addr);
        if !s["finished"].is_null() {
            return (s["finished"].clone(), answered);
        }
        let Some(ins) = s["instruction"]
            .as_object()
            .filter(|i| i["id"].as_u64() > Some(answered))
        else {
            std::thread::sleep(Duration::from_millis(100));
            continue;
        };
        let ins = Value::Object(ins.clone());
        let id = ins["id"].as_u64().unwrap();
        let reply = act(&ins);
        answer(addr, id, reply);
        answered = id;
    }
}

#[test]
fn a_person_following_the_page_sorts_a_table_through_files_and_http_only() {
    let browser = chromium();
    if browser.is_none() {
        gpsort_peers::missing(
            "chromium (the operator page's part)",
            "apt-get install chromium",
        );
    }
    let dir = tempfile::tempdir().unwrap();
    let frames = dir.path().join("frames");
    let out = dir.path().join("out");
    std::fs::create_dir_all(&frames).unwrap();

    let mut sim = table_of_four(&frames);

    let goal = "mug,bowl -> bin 2; * -> bin 1; unknown -> ask";
    let (mut child, addr, log) = start_sort(frames.as_os_str(), goal, &out, &[]);

    // Ask for a bin that does not fit what the instruction is about: refused with why.
    let (code, body) = http(
        &addr,
        "POST",
        "/answer",
        r#"{"instruction": 99, "answer": "done"}"#,
    );
    assert_eq!(code, 409, "{body}");
    let (code, body) = http(&addr, "POST", "/answer", "not json");
    assert_eq!(code, 400, "{body}");

    let mut disputed: Option<(u64, String)> = None;
    let mut binned: Vec<(u32, String)> = Vec::new();
    let mut page_checked = false;
    let mut could_not = false;
    let (summary, answered) = follow(&addr, |ins| {
        let id = ins["id"].as_u64().unwrap();
        let text = ins["text"].as_str().unwrap().to_string();
        if let (Some(b), false) = (browser, page_checked) {
            // The page as a person sees it: the instruction, and buttons that answer it.
            let dom = dump_dom(
                b,
                &format!("http://{addr}/"),
                &dir.path().join("profile"),
                3000,
            );
            assert!(
                dom.contains(&text),
                "the page does not show {text:?}:\n{dom}"
            );
            assert_eq!(
                attr_of(&dom, "done", "data-instruction"),
                Some(id.to_string())
            );
            assert_eq!(
                attr_of(&dom, "done", "data-answer").as_deref(),
                Some("done")
            );
            assert_eq!(
                attr_of(&dom, "not-what", "data-answer").as_deref(),
                Some("not_what_i_see")
            );
            assert!(attr_of(&dom, "view", "src").is_some_and(|s| s.starts_with("/view.png")));
            assert!(
                dom.contains(
                    "Goal: bottle,milk_carton,juice_box -&gt; bin 1; bowl,mug -&gt; bin 2"
                ),
                "the page does not show the goal:\n{dom}"
            );
            let (code, png) = http_bytes(&addr, "GET", "/view.png", "");
            assert_eq!(code, 200);
            assert!(png.starts_with(b"\x89PNG"), "/view.png is no PNG");
            page_checked = true;
        }
        let answer = match ins["action"]["kind"].as_str().unwrap() {
            "bin" | "ask" if disputed.is_none() => {
                // "That is not what I see", once: the loop must look again, not repeat it.
                disputed = Some((ins["track"].as_u64().unwrap(), text.clone()));
                "not_what_i_see"
            }
            "move" if !could_not => {
                could_not = true;
                "could_not"
            }
            _ => carry_out(&mut sim, ins, &mut binned),
        };
        if let Some((track, first)) = &disputed
            && answer == "done"
            && ins["track"].as_u64() == Some(*track)
        {
            assert_ne!(&text, first, "a disputed instruction was given again");
        }
        // The camera keeps sending: a new frame after every answer, as a real one would.
        sim.snap(&frames);
        answer
    });
    let status = child.0.wait().unwrap();
    let stderr = log.join().unwrap();
    assert!(status.success(), "gpsort sort --live failed: {stderr}");
    assert!(
        browser.is_none() || page_checked,
        "no instruction reached the page"
    );

    // Every object left the table, each into the bin the goal gives its class (the model
    // was trained on these very objects, so most are named right).
    assert!(
        sim.world.on_table().is_empty(),
        "left: {:?}",
        sim.world.on_table()
    );
    assert_eq!(binned.len(), 4);
    let right = binned
        .iter()
        .filter(|(id, bin)| {
            let cat = &sim.world.object(*id).unwrap().model.category;
            let want = if cat == "mug" || cat == "bowl" {
                "bin 2"
            } else {
                "bin 1"
            };
            bin == want
        })
        .count();
    assert!(
        right >= 2,
        "only {right} of 4 in the goal's bin: {binned:?}"
    );

    // The summary and the log: what was asked, answered, and how the loop reacted.
    let written: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    // (The page's JSON and the file's print the f32 centroids differently; the rest is equal.)
    assert_eq!(written["text"], summary["text"]);
    assert_eq!(written["outcome"], summary["outcome"]);
    let outcome = &summary["outcome"];
    assert_eq!(outcome["scored"], Value::Bool(false));
    assert_eq!(outcome["disputed"], 1);
    assert_eq!(outcome["failed"], 1);
    // What the first look saw: the four objects, perhaps a piece of one more.
    assert!(outcome["objects"].as_u64().unwrap() >= 4, "{outcome}");
    let instructions = summary["instructions"].as_array().unwrap();
    assert_eq!(instructions.len() as u64, answered);
    assert!(
        summary["text"]
            .as_str()
            .unwrap()
            .contains("the table is clear")
    );
    assert!(summary["latency_seconds"]["median"].as_f64().unwrap() >= 0.0);
    for k in 1..=answered {
        assert!(out.join(format!("instruction{k:03}.png")).is_file());
    }
    let episode: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("episode.json")).unwrap()).unwrap();
    assert_eq!(
        episode["steps"].as_array().unwrap().last().unwrap()["result"],
        "table clear"
    );
}

/// The same table seen through ROS 1: Debian's rospy publishes the frames as a camera driver
/// would (`ros_camera_peer.py`, through a rosmaster of this test), `sort --live ros1:TOPIC`
/// subscribes, and the person still follows the page.
#[test]
fn a_table_seen_over_ros1_is_sorted_by_a_person() {
    if !common::ros1() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let frames = dir.path().join("frames");
    let out = dir.path().join("out");
    std::fs::create_dir_all(&frames).unwrap();
    let mut sim = table_of_four(&frames);
    let master = common::rosmaster(dir.path());
    let env = [
        ("ROS_MASTER_URI", master.uri.as_str()),
        ("ROS_HOSTNAME", "127.0.0.1"),
        ("ROS_HOME", dir.path().to_str().unwrap()),
    ];
    let camera = Killed(
        Command::new("/usr/bin/python3")
            .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/ros_camera_peer.py"))
            .arg(&frames)
            .arg("/camera/points")
            .envs(env)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap(),
    );
    let (mut child, addr, log) = start_sort(
        std::ffi::OsStr::new("ros1:/camera/points"),
        "* -> bin 1; unknown -> ask",
        &out,
        &env,
    );
    let mut binned = Vec::new();
    let (summary, answered) = follow(&addr, |ins| {
        let reply = carry_out(&mut sim, ins, &mut binned);
        sim.snap(&frames);
        reply
    });
    let status = child.0.wait().unwrap();
    let stderr = log.join().unwrap();
    assert!(status.success(), "gpsort sort --live failed: {stderr}");
    std::fs::write(frames.join("stop"), b"").unwrap();
    let mut camera = camera;
    let peer = camera.0.wait().unwrap();
    let mut said = String::new();
    camera
        .0
        .stdout
        .take()
        .unwrap()
        .read_to_string(&mut said)
        .unwrap();
    assert!(peer.success(), "the rospy camera failed");
    assert!(said.starts_with("published "), "{said}");

    assert!(
        sim.world.on_table().is_empty(),
        "left: {:?}",
        sim.world.on_table()
    );
    assert_eq!(binned.len(), 4, "{binned:?}");
    let outcome = &summary["outcome"];
    assert_eq!(outcome["scored"], Value::Bool(false));
    assert_eq!(
        summary["instructions"].as_array().unwrap().len() as u64,
        answered
    );
    assert!(
        summary["text"]
            .as_str()
            .unwrap()
            .contains("the table is clear"),
        "{summary}"
    );
}

/// Whether `rosbags` (PyPI) can write the recording; under `CI` it must.
fn have_rosbags() -> bool {
    let ok = gpsort_peers::python_imports("python3", "rosbags.rosbag2, numpy");
    if !ok {
        gpsort_peers::missing(
            "the Python package rosbags",
            "python3 -m pip install rosbags numpy",
        );
    }
    ok
}

/// A recorded table replayed: a table is cleared one object at a time in `gpsort-world`, each
/// state in two messages (a camera records many of each), and `rosbags` — the writer of ROS 2
/// tools, not gpsort — records them as one ROS 2 MCAP. `sort --live FILE.mcap:/TOPIC` replays
/// it a message each time the loop looks; a person answering "done" to every instruction sees
/// the table cleared, one instruction per recorded state. A recording that ends before the
/// table is clear stops the loop with the end named and the summary written.
#[test]
fn a_recorded_table_is_replayed_a_state_each_time_the_loop_looks() {
    if !have_rosbags() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let frames = dir.path().join("frames");
    std::fs::create_dir_all(&frames).unwrap();
    let mut sim = table_of_four(&frames);
    sim.snap(&frames);
    for id in sim.world.on_table() {
        sim.world.pick(id, 1).unwrap();
        sim.snap(&frames);
        sim.snap(&frames);
    }
    assert!(sim.world.on_table().is_empty());
    let mut pcds: Vec<_> = std::fs::read_dir(&frames)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    pcds.sort();
    assert_eq!(pcds.len(), 10, "five states, two messages each");
    let record = |name: &str, files: &[std::path::PathBuf]| {
        let mcap = dir.path().join(name);
        let status = Command::new("python3")
            .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/pcds_to_mcap.py"))
            .arg(&mcap)
            .arg("/camera/depth/points")
            .args(files)
            .status()
            .unwrap();
        assert!(status.success(), "pcds_to_mcap.py failed");
        mcap
    };
    let goal = "mug,bowl -> bin 2; * -> bin 1; unknown -> ask";

    // The whole recording: cleared in four instructions, one per state after the first.
    let whole = record("table.mcap", &pcds);
    let mut source = whole.clone().into_os_string();
    source.push(":/camera/depth/points");
    let out = dir.path().join("out");
    let (mut child, addr, log) = start_sort(&source, goal, &out, &[]);
    let (summary, answered) = follow(&addr, |_| "done");
    let status = child.0.wait().unwrap();
    let stderr = log.join().unwrap();
    assert!(
        status.success(),
        "gpsort sort --live FILE.mcap failed: {stderr}"
    );
    assert_eq!(answered, 4, "{summary}");
    let text = summary["text"].as_str().unwrap();
    assert!(text.contains("the table is clear"), "{text}");

    // Only the first two states (the only PointCloud2 topic, so no topic given): two
    // instructions, then the recording ends and the loop says so.
    let short = record("short.mcap", &pcds[..4]);
    let out = dir.path().join("out-short");
    let (mut child, addr, log) = start_sort(short.as_os_str(), goal, &out, &[]);
    let (summary, answered) = follow(&addr, |_| "done");
    let status = child.0.wait().unwrap();
    let stderr = log.join().unwrap();
    assert!(!status.success(), "a recording that ends early is a fault");
    assert!(stderr.contains("ended after 4 frames"), "{stderr}");
    assert_eq!(answered, 2, "{summary}");
    let written: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let text = written["text"].as_str().unwrap();
    assert!(text.starts_with("stopped after 2 instructions"), "{text}");
}
