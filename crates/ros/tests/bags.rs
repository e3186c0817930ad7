//! Recordings written by robotics tools (rosbags from PyPI, Debian's rosbag) decode to exactly
//! the scene they were made from, read independently from its PCD by gpsort-cloud; damaged and
//! wrong input gets typed errors.

use std::path::{Path, PathBuf};
use std::process::Command;

use gpsort_cloud::Cloud;
use gpsort_peers::{missing, python_imports, python_with};
use gpsort_ros::{BagError, DecodeError, Format, Recording, Selection};

const TOPIC: &str = "/camera/depth_registered/points";
const T0_NS: u64 = 1_700_000_000_000_000_000;
const PERIOD_NS: u64 = 66_666_667;

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data/ros")
        .join(name)
}

fn scene() -> Cloud {
    gpsort_cloud::io::read(&data("learn0_160x120.pcd")).expect("reference scene")
}

fn select(topic: &str) -> Selection {
    Selection {
        topic: Some(topic.into()),
        range: None,
    }
}

/// Same grid, validity, coordinates, colour (r g b) and labels.
fn assert_same_scene(got: &Cloud, want: &Cloud, what: &str) {
    assert_eq!(
        (got.width(), got.height()),
        (want.width(), want.height()),
        "{what}"
    );
    assert_eq!(got.validity(), want.validity(), "{what}: validity");
    for i in 0..want.len() {
        assert_eq!(got.point(i), want.point(i), "{what}: point {i}");
    }
    let (g, w) = (got.rgba().expect("colour"), want.rgba().expect("colour"));
    for i in 0..want.len() {
        assert_eq!(
            (g[i].r, g[i].g, g[i].b),
            (w[i].r, w[i].g, w[i].b),
            "{what}: colour {i}"
        );
    }
    assert_eq!(got.labels(), want.labels(), "{what}: labels");
}

fn read_all(path: &Path, topic: &str) -> Vec<gpsort_ros::Frame> {
    Recording::open(path, &select(topic))
        .unwrap_or_else(|e| panic!("{e}"))
        .map(|f| f.unwrap_or_else(|e| panic!("{e}")))
        .collect()
}

fn check_dir(dir: &Path, debian: bool) {
    let want = scene();
    let mut files = vec![
        ("ros2_scene.mcap", Format::Mcap, 2),
        ("ros1_scene_bz2.bag", Format::Ros1Bag, 2),
        ("ros1_scene_lz4.bag", Format::Ros1Bag, 1),
    ];
    if debian {
        files.push(("debian_rosbag.bag", Format::Ros1Bag, 2));
    }
    for (name, format, count) in files {
        let path = dir.join(name);
        assert_eq!(gpsort_ros::bag::sniff(&path).unwrap(), format, "{name}");
        let rec = Recording::open(&path, &select(TOPIC)).unwrap();
        assert_eq!(rec.expected_frames(), Some(count), "{name}");
        let frames = read_all(&path, TOPIC);
        assert_eq!(frames.len() as u64, count, "{name}");
        for (k, f) in frames.iter().enumerate() {
            assert_eq!(f.index, k as u64);
            assert_eq!(f.log_time_ns, T0_NS + k as u64 * PERIOD_NS, "{name}");
            assert_eq!(
                f.header.stamp.as_nanos(),
                T0_NS + k as u64 * PERIOD_NS,
                "{name}"
            );
            assert_eq!(f.header.frame_id, "camera_rgb_optical_frame");
            assert_same_scene(&f.cloud, &want, name);
        }
    }
    // Unorganized, big-endian, rgb float first, padded points and row: the valid points.
    let frames = read_all(&dir.join("ros2_unorganized_be.mcap"), "/points");
    assert_eq!(frames.len(), 1);
    let got = &frames[0].cloud;
    let valid = want.valid_subset().cloud;
    assert!(!got.is_organized());
    assert_eq!(got.len(), valid.len());
    assert_eq!(got.valid_count(), got.len());
    for i in 0..valid.len() {
        assert_eq!(got.point(i), valid.point(i), "point {i}");
        let (g, w) = (got.rgba().unwrap()[i], valid.rgba().unwrap()[i]);
        assert_eq!((g.r, g.g, g.b, g.a), (w.r, w.g, w.b, 255), "colour {i}");
    }
    assert_eq!(got.labels(), valid.labels());
}

#[test]
fn committed_bags_decode_to_the_scene_they_were_made_from() {
    check_dir(&data(""), true);
    let s = scene();
    assert_eq!((s.width(), s.height()), (160, 120));
    assert!(s.valid_count() > 10_000 && s.valid_count() < s.len());
}

#[test]
fn topics_counts_and_ranges() {
    let t = gpsort_ros::bag::topics(&data("ros2_scene.mcap")).unwrap();
    let names: Vec<(&str, &str, Option<u64>)> = t
        .iter()
        .map(|t| (t.name.as_str(), t.type_name.as_str(), t.messages))
        .collect();
    assert_eq!(
        names,
        [
            (TOPIC, "sensor_msgs/msg/PointCloud2", Some(2)),
            ("/no_xyz", "sensor_msgs/msg/PointCloud2", Some(1)),
            ("/notes", "std_msgs/msg/String", Some(1)),
        ]
    );
    let t1 = gpsort_ros::bag::topics(&data("ros1_scene_bz2.bag")).unwrap();
    assert_eq!(t1[0].name, TOPIC);
    assert_eq!(t1[0].type_name, "sensor_msgs/PointCloud2");
    assert_eq!(t1[0].messages, Some(2));
    for name in ["ros2_scene.mcap", "ros1_scene_bz2.bag"] {
        let sel = Selection {
            topic: Some(TOPIC.into()),
            range: Some(1..5),
        };
        let rec = Recording::open(&data(name), &sel).unwrap();
        assert_eq!(rec.expected_frames(), Some(1));
        let frames: Vec<_> = rec.map(Result::unwrap).collect();
        assert_eq!(frames.len(), 1, "{name}");
        assert_eq!(frames[0].index, 1);
        assert_eq!(frames[0].log_time_ns, T0_NS + PERIOD_NS);
    }
    // The only PointCloud2 topic is picked when none is named.
    let rec = Recording::open(&data("ros1_scene_lz4.bag"), &Selection::default()).unwrap();
    assert_eq!(rec.topic(), TOPIC);
}

#[test]
fn wrong_topics_types_and_fields_are_typed_errors() {
    let mcap = data("ros2_scene.mcap");
    match Recording::open(&mcap, &select("/camera/points")) {
        Err(BagError::NoSuchTopic { available, .. }) => {
            assert_eq!(available, format!("{TOPIC}, /no_xyz"))
        }
        other => panic!("{:?}", other.err()),
    }
    assert!(matches!(
        Recording::open(&mcap, &select("/notes")),
        Err(BagError::WrongType { found, .. }) if found == "std_msgs/msg/String"
    ));
    assert!(matches!(
        Recording::open(&mcap, &Selection::default()),
        Err(BagError::AmbiguousTopic { .. })
    ));
    let mut rec = Recording::open(&mcap, &select("/no_xyz")).unwrap();
    match rec.next() {
        Some(Err(BagError::Message {
            source: DecodeError::MissingXyz { missing, .. },
            ..
        })) => assert_eq!(missing, "x, y, z"),
        other => panic!("{other:?}"),
    }
    let e = BagError::WrongType {
        path: "b.bag".into(),
        topic: "/notes".into(),
        found: "std_msgs/String".into(),
    };
    assert_eq!(
        e.to_string(),
        "b.bag: topic `/notes` carries std_msgs/String, not sensor_msgs/PointCloud2"
    );
    let ros1 = data("ros1_scene_bz2.bag");
    assert!(matches!(
        Recording::open(&ros1, &select("/notes")),
        Err(BagError::WrongType { .. })
    ));
    let dir = tempfile::tempdir().unwrap();
    let junk = dir.path().join("junk.bag");
    std::fs::write(&junk, b"not a bag at all").unwrap();
    assert!(matches!(
        Recording::open(&junk, &Selection::default()),
        Err(BagError::UnknownFormat { .. })
    ));
}

#[test]
fn truncated_recordings_yield_what_is_intact_then_one_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["ros2_scene.mcap", "ros1_scene_bz2.bag", "debian_rosbag.bag"] {
        let bytes = std::fs::read(data(name)).unwrap();
        for frac in [0.3, 0.75, 0.95] {
            let cut = dir.path().join(format!("cut-{frac}-{name}"));
            std::fs::write(&cut, &bytes[..(bytes.len() as f64 * frac) as usize]).unwrap();
            let rec = match Recording::open(&cut, &select(TOPIC)) {
                Ok(r) => r,
                // Cut before any connection record: nothing to list.
                Err(e) => {
                    assert!(
                        matches!(e, BagError::Damaged { .. } | BagError::NoSuchTopic { .. }),
                        "{name} {frac}: {e}"
                    );
                    continue;
                }
            };
            let results: Vec<_> = rec.collect();
            let errors: Vec<_> = results.iter().filter_map(|r| r.as_ref().err()).collect();
            assert_eq!(errors.len(), 1, "{name} cut at {frac}: {results:?}");
            assert!(results.last().unwrap().is_err(), "the error comes last");
            let msg = errors[0].to_string();
            assert!(msg.contains(&cut.display().to_string()), "{msg}");
            assert!(matches!(errors[0], BagError::Damaged { .. }), "{msg}");
            for f in results.iter().filter_map(|r| r.as_ref().ok()) {
                assert_eq!(f.cloud.len(), 160 * 120);
            }
        }
    }
}

#[test]
fn bags_written_now_by_rosbags_and_debian_rosbag_decode_the_same() {
    let Some(py) = python_with("rosbags, numpy") else {
        return missing("the Python package rosbags", "pip install rosbags numpy");
    };
    let debian = python_imports("/usr/bin/python3", "rosbag, sensor_msgs.msg");
    if !debian {
        missing(
            "Debian's python3-rosbag and python3-sensor-msgs",
            "apt-get install python3-rosbag python3-sensor-msgs",
        );
    }
    let dir = tempfile::tempdir().unwrap();
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../bench/ros/make_bags.py");
    let mut cmd = Command::new(py);
    cmd.arg(&script).arg("--out").arg(dir.path());
    if debian {
        cmd.arg("--debian");
    }
    let out = cmd.output().expect("run make_bags.py");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    check_dir(dir.path(), debian);
}

/// The staged pipeline's view of a recording: every intact frame an input numbered by its
/// message, a message that does not decode a skip, damage the end with the error kept.
#[test]
fn a_recording_source_hands_on_frames_skips_bad_messages_and_keeps_the_damage() {
    use gpsort_ros::serve::RecordingSource;
    use gpsort_ros::staged::Next;
    let drain = |mut src: RecordingSource| {
        let (mut frames, mut skips) = (Vec::new(), 0);
        loop {
            match src.next_input() {
                Next::Frame(input) => {
                    assert_eq!(input.step, u32::try_from(input.index).ok());
                    frames.push(input.index);
                }
                Next::Skip(_) => skips += 1,
                Next::End => break,
                Next::Idle => panic!("a recording is never idle"),
            }
        }
        (frames, skips, src.into_fatal())
    };
    let whole = Recording::open(&data("ros2_scene.mcap"), &select(TOPIC)).unwrap();
    let n = whole.expected_frames().unwrap();
    let (frames, skips, fatal) = drain(RecordingSource::new(whole));
    assert_eq!((frames.len() as u64, skips), (n, 0));
    assert_eq!(frames, (0..n).collect::<Vec<_>>());
    assert!(fatal.is_none());
    let no_xyz = data("ros2_scene.mcap");
    let (frames, skips, _) = drain(RecordingSource::new(
        Recording::open(&no_xyz, &select("/no_xyz")).unwrap(),
    ));
    assert!(frames.is_empty() && skips > 0);
    let dir = tempfile::tempdir().unwrap();
    // Cut where the file still lists its topic (as the truncation test finds for each).
    let bytes = std::fs::read(data("ros2_scene.mcap")).unwrap();
    let cut = (1..20)
        .rev()
        .find_map(|k| {
            let cut = dir.path().join(format!("cut{k}.mcap"));
            std::fs::write(&cut, &bytes[..bytes.len() * k / 20]).unwrap();
            Recording::open(&cut, &select(TOPIC)).ok()
        })
        .expect("a cut that still opens");
    let (frames, _, fatal) = drain(RecordingSource::new(cut));
    assert!((frames.len() as u64) < n);
    assert!(matches!(fatal, Some(BagError::Damaged { .. })), "{fatal:?}");
}
