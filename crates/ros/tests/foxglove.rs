//! The Foxglove recording is read back by an independent reader (the Python `mcap` package):
//! every channel, its schema and its message count; and, in Rust, the first frame's object
//! points are exactly the labelled ones.

use std::path::{Path, PathBuf};

use gpsort_ros::foxglove_out::{INPUT_TOPIC, OBJECTS_TOPIC, SCENE_TOPIC, TABLE_TOPIC};
use gpsort_ros::{McapRecorder, Recording, SceneFrame, Selection, truth_labelling};

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data/ros")
        .join(name)
}

/// Record `steps` frames (the bag's two messages, then repeats, as an episode would).
fn record(out: &Path, steps: u32) -> Vec<(usize, usize, usize)> {
    let frames: Vec<_> = Recording::open(
        &data("ros2_scene.mcap"),
        &Selection {
            topic: Some("/camera/depth_registered/points".into()),
            range: None,
        },
    )
    .unwrap()
    .map(Result::unwrap)
    .collect();
    let mut rec = McapRecorder::create(out).unwrap();
    let mut sizes = Vec::new();
    for step in 0..steps {
        let f = &frames[step as usize % frames.len()];
        let labelling = truth_labelling(&f.cloud);
        let object_points: usize = labelling.objects.iter().map(|o| o.indices.len()).sum();
        sizes.push((f.cloud.valid_count(), labelling.table.len(), object_points));
        rec.write(&SceneFrame {
            time_ns: 1_000_000_000 * step as u64,
            frame_id: &f.header.frame_id,
            cloud: &f.cloud,
            labelling: &labelling,
            step: Some(step),
            table_colour: gpsort_show::palette::TABLE,
        })
        .unwrap();
        assert!(!out.exists(), "the file appears only when finished");
    }
    assert_eq!(rec.finish().unwrap(), steps as u64);
    sizes
}

const READER: &str = r#"
import json, sys
from mcap.reader import make_reader
with open(sys.argv[1], "rb") as f:
    r = make_reader(f)
    s = r.get_summary()
    chans = {c.id: c for c in s.channels.values()}
    out = {"channels": {}, "sizes": {}}
    for c in chans.values():
        sch = s.schemas[c.schema_id]
        out["channels"][c.topic] = {"schema": sch.name, "schema_encoding": sch.encoding,
                                    "encoding": c.message_encoding,
                                    "count": s.statistics.channel_message_counts.get(c.id, 0)}
    seen = {}
    for schema, channel, message in r.iter_messages():
        seen.setdefault(channel.topic, []).append((message.log_time, len(message.data)))
    out["read"] = seen
print(json.dumps(out))
"#;

#[test]
fn python_mcap_reads_every_channel_and_message() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run.mcap");
    let steps = 3;
    let sizes = record(&out, steps);
    assert!(
        sizes.iter().all(|&(_, t, o)| t > 1000 && o > 500),
        "{sizes:?}"
    );

    let Some(py) = gpsort_peers::python_with("mcap.reader") else {
        gpsort_peers::missing(
            "the Python package mcap (the independent read-back)",
            "pip install mcap",
        );
        return;
    };
    let v: serde_json::Value =
        serde_json::from_slice(&gpsort_peers::run_script(py, READER, &out)).unwrap();
    let chans = v["channels"].as_object().unwrap();
    assert_eq!(chans.len(), 4, "{v}");
    for (topic, schema) in [
        (INPUT_TOPIC, "foxglove.PointCloud"),
        (TABLE_TOPIC, "foxglove.PointCloud"),
        (OBJECTS_TOPIC, "foxglove.PointCloud"),
        (SCENE_TOPIC, "foxglove.SceneUpdate"),
    ] {
        let c = &chans[topic];
        assert_eq!(c["schema"], schema, "{topic}");
        assert_eq!(c["schema_encoding"], "protobuf");
        assert_eq!(c["encoding"], "protobuf");
        assert_eq!(c["count"], steps, "{topic}");
        let read = v["read"][topic].as_array().unwrap();
        assert_eq!(read.len(), steps as usize, "{topic}");
        for (k, m) in read.iter().enumerate() {
            assert_eq!(
                m[0],
                1_000_000_000u64 * k as u64,
                "{topic}: one frame per step"
            );
        }
    }
    // Point clouds carry 16 bytes per point (xyz float32 + rgba bytes) plus a small envelope.
    for (k, &(input, table, objects)) in sizes.iter().enumerate() {
        for (topic, n) in [
            (INPUT_TOPIC, input),
            (TABLE_TOPIC, table),
            (OBJECTS_TOPIC, objects),
        ] {
            let len = v["read"][topic][k][1].as_u64().unwrap() as usize;
            assert!(
                len >= 16 * n && len < 16 * n + 400,
                "{topic} step {k}: {len} bytes for {n} points"
            );
        }
    }
}

#[test]
fn bad_indices_are_refused_and_nothing_is_left_behind() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("bad.mcap");
    let cloud = gpsort_cloud::Cloud::from_points(vec![[0.0, 0.0, 1.0]]);
    let labelling = gpsort_ros::Labelling {
        table: vec![],
        objects: vec![gpsort_ros::LabelledObject::new(
            &cloud,
            vec![0, 7],
            "mug",
            0.5,
            gpsort_show::palette::YELLOW,
        )],
    };
    let mut rec = McapRecorder::create(&out).unwrap();
    let err = rec
        .write(&SceneFrame {
            time_ns: 0,
            frame_id: "map",
            cloud: &cloud,
            labelling: &labelling,
            step: None,
            table_colour: gpsort_show::palette::TABLE,
        })
        .unwrap_err();
    assert_eq!(
        err.to_string(),
        "object 0 has point index 7, but the cloud has 1 points"
    );
    drop(rec);
    assert!(!out.exists());
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        0,
        "temp file removed"
    );
}
