//! Throughput of reading a recorded PointCloud2 stream: per frame, the time to read and decode
//! the message into a `Cloud`, to label it with a stand-in (ground truth, standing in for
//! perception), and to encode what the ROS 1 node publishes (labelled cloud + MarkerArray).
//! Run by `bench/ros/run.sh`; prints one JSON line.
//!
//! `cargo run --release -p gpsort-ros --example bench_bag -- BAG TOPIC`

use std::time::{Duration, Instant};

use gpsort_ros::{Recording, Selection, codec, labelled_cloud, markers, truth_labelling};

fn stats(mut v: Vec<Duration>) -> serde_json::Value {
    v.sort();
    let ms = |d: Duration| d.as_secs_f64() * 1e3;
    let n = v.len().max(1);
    let mean = v.iter().map(|d| ms(*d)).sum::<f64>() / n as f64;
    serde_json::json!({
        "mean_ms": mean,
        "p50_ms": v.get(n / 2).map_or(0.0, |d| ms(*d)),
        "p95_ms": v.get((n * 95) / 100).map_or(0.0, |d| ms(*d)),
        "max_ms": v.last().map_or(0.0, |d| ms(*d)),
    })
}

/// CPU seconds (user + system) this process has used, from /proc (Linux); 0 elsewhere. Wall
/// times on a loaded machine mostly measure the other jobs; CPU time measures this one.
fn cpu_seconds() -> f64 {
    let Ok(stat) = std::fs::read_to_string("/proc/self/stat") else {
        return 0.0;
    };
    // Fields after the parenthesised command name; utime and stime are the 14th and 15th.
    let rest = stat.rsplit_once(')').map_or("", |(_, r)| r);
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    // USER_HZ is 100 on every Linux configuration gpsort runs on.
    (ticks(11) + ticks(12)) / 100.0
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let (bag, topic) = match args.as_slice() {
        [_, bag, topic] => (bag.clone(), topic.clone()),
        _ => {
            eprintln!("usage: bench_bag BAG TOPIC");
            std::process::exit(2);
        }
    };
    let sel = Selection {
        topic: Some(topic),
        range: None,
    };
    let started = Instant::now();
    let cpu0 = cpu_seconds();
    let mut rec = Recording::open(std::path::Path::new(&bag), &sel).unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(1)
    });
    let (mut decode, mut label, mut encode, mut total) = (vec![], vec![], vec![], vec![]);
    let mut points = 0usize;
    loop {
        let t0 = Instant::now();
        let Some(frame) = rec.next() else { break };
        let frame = frame.unwrap_or_else(|e| {
            eprintln!("{e}");
            std::process::exit(1)
        });
        let t1 = Instant::now();
        let labelling = truth_labelling(&frame.cloud);
        let t2 = Instant::now();
        let coloured = labelled_cloud(
            &frame.cloud,
            &labelling,
            gpsort_show::palette::TABLE,
            gpsort_show::palette::UNLABELLED,
        );
        let msg = gpsort_ros::PointCloud2::from_cloud(&coloured, frame.header.clone());
        let a = codec::encode_ros1(&msg);
        let b = markers::encode_ros1(
            &markers::markers(&labelling, &frame.header.frame_id),
            &frame.header,
        );
        std::hint::black_box((a.len(), b.len()));
        let t3 = Instant::now();
        points = frame.cloud.len();
        decode.push(t1 - t0);
        label.push(t2 - t1);
        encode.push(t3 - t2);
        total.push(t3 - t0);
    }
    let secs = started.elapsed().as_secs_f64();
    let cpu = cpu_seconds() - cpu0;
    let frames = total.len();
    println!(
        "{}",
        serde_json::json!({
            "bag": bag,
            "frames": frames,
            "points_per_frame": points,
            "seconds": secs,
            "frames_per_second": frames as f64 / secs,
            "cpu_ms_per_frame": 1e3 * cpu / frames.max(1) as f64,
            "read_decode": stats(decode),
            "stand_in_label": stats(label),
            "encode_outputs": stats(encode),
            "per_frame": stats(total),
        })
    );
}
