//! Live throughput of the ROS 1 node: a player node publishes a recorded 640×480 stream at a
//! fixed rate through a real `rosmaster`; the gpsort node subscribes, labels (ground-truth
//! stand-in), publishes the labelled cloud and markers; the player receives the labelled
//! clouds and measures latency from the stamp it set at publication. Prints one JSON line.
//!
//! `cargo run --release -p gpsort-ros --example bench_live -- BAG TOPIC MASTER_URI [HZ] [FRAMES] [external]`
//!
//! With `external` no node is started here: the player feeds whatever node subscribes to
//! TOPIC and publishes `/gpsort/labelled` — `gpsort serve --ros1` with a real model, in
//! `bench/ros/pipeline.sh`.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use gpsort_ros::ros1::{Node, NodeConfig};
use gpsort_ros::serve::{Outputs, POINTCLOUD2, run_ros1};
use gpsort_ros::{PointCloud2, Recording, Selection, codec, truth_labelling};

fn now_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
}

fn config(master: &str, name: &str) -> NodeConfig {
    NodeConfig {
        master_uri: master.into(),
        name: name.into(),
        host: "127.0.0.1".into(),
        bind: "127.0.0.1".into(),
    }
}

fn main() {
    let a: Vec<String> = std::env::args().collect();
    if a.len() < 4 {
        eprintln!("usage: bench_live BAG TOPIC MASTER_URI [HZ] [FRAMES]");
        std::process::exit(2);
    }
    let (bag, topic, master) = (&a[1], &a[2], &a[3]);
    let hz: f64 = a.get(4).and_then(|v| v.parse().ok()).unwrap_or(15.0);
    let frames: usize = a.get(5).and_then(|v| v.parse().ok()).unwrap_or(90);
    let external = a.get(6).is_some_and(|v| v == "external");

    // The recorded clouds, as a ROS 1 publisher would send them.
    // At most 120 distinct messages in memory (6 MB each at 640x480); the stream cycles.
    let sel = Selection {
        topic: Some(topic.clone()),
        range: Some(0..frames.clamp(1, 120) as u64),
    };
    let msgs: Vec<Vec<u8>> = Recording::open(std::path::Path::new(bag), &sel)
        .expect("open bag")
        .map(|f| {
            let f = f.expect("frame");
            codec::encode_ros1(&PointCloud2::from_cloud(&f.cloud, f.header))
        })
        .collect();

    let player = Node::start(config(master, "/player")).expect("player node");
    player.advertise(topic, POINTCLOUD2).expect("advertise");
    let done = Arc::new(AtomicBool::new(false));
    let server = (!external).then(|| {
        let gpsort = Node::start(config(master, "/gpsort")).expect("gpsort node");
        let (topic, done) = (topic.clone(), done.clone());
        thread::spawn(move || {
            let mut labeller = |c: &gpsort_cloud::Cloud| Ok::<_, String>(truth_labelling(c));
            let mut out = Outputs {
                ros1: Some((&gpsort, "/gpsort/labelled", "/gpsort/markers")),
                ros2: None,
                live: None,
                record: None,
                table_colour: gpsort_show::palette::TABLE,
                other_colour: gpsort_show::palette::UNLABELLED,
            };
            let mut labelling = Vec::new();
            let stats = run_ros1(
                &gpsort,
                &topic,
                &mut labeller,
                &mut out,
                None,
                Some(Duration::from_secs(3)),
                |r| {
                    if let Ok(t) = r {
                        labelling.push(t.label.as_secs_f64() * 1e3);
                    }
                    if done.load(Ordering::Relaxed) {
                        gpsort.request_stop();
                    }
                },
            )
            .expect("run");
            (stats, gpsort.stats())
        })
    });
    player
        .subscribe("/gpsort/labelled", POINTCLOUD2)
        .expect("subscribe");
    let t = Instant::now();
    while player.subscribers(topic) == 0 || t.elapsed() < Duration::from_secs(2) {
        assert!(t.elapsed() < Duration::from_secs(20), "no subscriber");
        thread::sleep(Duration::from_millis(50));
    }

    // Receive labelled clouds and measure latency from the stamp set at publication.
    let receiver = {
        let player = Arc::new(player);
        let p = player.clone();
        let h = thread::spawn(move || {
            let mut lat = Vec::new();
            while let Some(m) = p.next_message(Duration::from_secs(3)) {
                let sec = u32::from_le_bytes(m[4..8].try_into().unwrap()) as u64;
                let nsec = u32::from_le_bytes(m[8..12].try_into().unwrap()) as u64;
                lat.push((now_ns() - (sec * 1_000_000_000 + nsec)) as f64 / 1e6);
            }
            lat
        });
        (player, h)
    };
    let (player, receiver) = receiver;
    let period = Duration::from_secs_f64(1.0 / hz);
    let start = Instant::now();
    for k in 0..frames {
        let mut m = msgs[k % msgs.len()].clone();
        let ns = now_ns();
        m[0..4].copy_from_slice(&(k as u32).to_le_bytes());
        m[4..8].copy_from_slice(&((ns / 1_000_000_000) as u32).to_le_bytes());
        m[8..12].copy_from_slice(&((ns % 1_000_000_000) as u32).to_le_bytes());
        player.publish(topic, &m);
        let next = start + period * (k as u32 + 1);
        if let Some(wait) = next.checked_duration_since(Instant::now()) {
            thread::sleep(wait);
        }
    }
    let sent_for = start.elapsed().as_secs_f64();
    let mut lat = receiver.join().unwrap();
    done.store(true, Ordering::Relaxed);
    let (stats, node) = match server {
        Some(s) => {
            let (stats, node) = s.join().unwrap();
            (Some(stats), Some(node))
        }
        None => (None, None),
    };
    lat.sort_by(f64::total_cmp);
    let pick = |q: f64| {
        lat.get(((lat.len() as f64 - 1.0) * q) as usize)
            .copied()
            .unwrap_or(0.0)
    };
    println!(
        "{}",
        serde_json::json!({
            "rate_hz": hz,
            "sent": frames,
            "send_seconds": sent_for,
            "processed": stats.map(|s| s.frames),
            "failed": stats.map(|s| s.failed),
            "dropped_by_mailbox": node.map(|n| n.dropped),
            "received_labelled": lat.len(),
            "latency_ms": {"mean": lat.iter().sum::<f64>() / lat.len().max(1) as f64,
                           "p50": pick(0.5), "p95": pick(0.95), "max": pick(1.0)},
        })
    );
}
