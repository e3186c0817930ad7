//! The ROS 2 node's transport alone: the same subscription, hand-off and outputs as
//! `gpsort serve --ros2` (`serve::ros2_source`, `staged::run_staged`, `Outputs::ros2`), with the
//! ground-truth stand-in (`truth_labelling`, ≈ free) in place of segmentation and the
//! classifier. Run against `bench/ros/ros2_peer.py` (bench/ros/ros2.sh does) it shows what the
//! DDS hops cost in CPU and time on their own. Prints one JSON line when no sample came for
//! IDLE seconds.
//!
//!     ROS_LOCALHOST_ONLY=1 cargo run --release -p gpsort-ros --example ros2_transport -- TOPIC [IDLE]

use std::time::Duration;

use gpsort_ros::ros2::{Ros2Config, Ros2Node};
use gpsort_ros::serve::{Outputs, ros2_source};
use gpsort_ros::staged::{Handoff, run_staged};
use gpsort_ros::truth_labelling;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(topic) = args.first() else {
        return Err("usage: ros2_transport TOPIC [IDLE_SECONDS]".into());
    };
    let idle: f64 = match args.get(1) {
        Some(v) => v
            .parse()
            .map_err(|_| format!("IDLE `{v}` is not seconds"))?,
        None => 5.0,
    };
    let node = Ros2Node::start(Ros2Config::from_env("/gpsort")?)?;
    let mut out = Outputs {
        ros1: None,
        ros2: Some((&node, "/gpsort/labelled", "/gpsort/markers")),
        live: None,
        record: None,
        table_colour: gpsort_show::palette::TABLE,
        other_colour: gpsort_show::palette::UNLABELLED,
    };
    let (source, sub) = ros2_source(&node, topic, &out, Some(Duration::from_secs_f64(idle)))?;
    let stats = run_staged(
        source,
        |c: &gpsort_cloud::Cloud| Ok::<_, String>(truth_labelling(c)),
        |_: &gpsort_cloud::Cloud, l| Ok::<_, String>(l),
        &mut out,
        Handoff::Inline,
        None,
        || false,
    );
    let seen = *sub.lock().map_err(|_| "stats lock poisoned")?;
    println!(
        "{}",
        serde_json::json!({
            "frames": stats.frames.len(),
            "frames_per_second": stats.frames_per_second(),
            "failed": stats.failed,
            "received": seen.received,
            "replaced_unread": seen.dropped,
        })
    );
    Ok(())
}
