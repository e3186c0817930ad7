//! `gpsort robot-sim`: a simulated robot at a simulated table, on ROS 2 — what `gpsort sort
//! --live ros2:TOPIC --robot ros2` can sort through the middleware alone, and a stand-in to
//! develop a robot's side of the interface against. It publishes its camera's frames as
//! sensor_msgs/PointCloud2, carries out each instruction that arrives on /gpsort/instruction in
//! `gpsort-world` (a pick into the named bin, a move to a clear spot) and answers on
//! /gpsort/answer. The payloads are in docs/live.md.

use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use gpsort_ros::pointcloud2::{Header, PointCloud2, Stamp};
use gpsort_ros::ros2::text::{STRING, encode_string};
use gpsort_ros::ros2::{POINTCLOUD2, Ros2Config, Ros2Node};
use gpsort_world::hand::{Hand, Landing, MoveOutcome, PickOutcome};
use gpsort_world::{Arrangement, Camera, Category, SceneSpec, World, procedural};
use serde::Serialize;
use serde_json::Value;

use gpsort_live::robot::{ANSWER_TOPIC, INSTRUCTION_TOPIC, RobotAnswer};

/// Arguments of `gpsort robot-sim`.
#[derive(clap::Args)]
pub struct Args {
    /// Objects on the table.
    #[arg(long, default_value_t = 5)]
    objects: usize,
    /// `uncluttered` (apart) or `cluttered` (a heap).
    #[arg(long, default_value = "uncluttered", value_parser = ["uncluttered", "cluttered"])]
    condition: String,
    /// Seed of the scene (which objects, where).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Seed of the procedural objects (one per category) the scene is made of.
    #[arg(long, default_value_t = 7)]
    object_seed: u64,
    /// Topic the camera's frames go out on.
    #[arg(long, default_value = "/camera/points")]
    topic: String,
    /// Frames per second.
    #[arg(long, default_value_t = 2.0)]
    rate: f64,
    /// Keep a JSON record of the table and every action here (rewritten after each action).
    #[arg(long)]
    report: Option<PathBuf>,
    /// `oracle` (every action done exactly) or `realistic` (grasps miss, objects slip, land
    /// tilted or fall off, with gpsort-world's documented probabilities; docs/world.md).
    #[arg(long, default_value = "oracle")]
    hand: gpsort_world::hand::Hand,
    /// Exit this many seconds after the table became empty (default: run until stopped).
    #[arg(long, value_name = "SECONDS")]
    exit_when_clear: Option<f64>,
}

/// One action carried out.
#[derive(Clone, Serialize)]
struct Action {
    instruction: u64,
    kind: String,
    object: Option<u32>,
    category: Option<String>,
    bin: Option<String>,
    answer: String,
    note: String,
}

/// What the report holds.
#[derive(Serialize)]
struct Report<'a> {
    objects: Vec<ObjectState>,
    actions: &'a [Action],
    /// The last instruction as received, for whoever checks the payload.
    last_instruction: Option<&'a Value>,
}

#[derive(Serialize)]
struct ObjectState {
    id: u32,
    category: String,
    on_table: bool,
    bin: Option<String>,
}

/// The world as the camera last saw it.
struct Frame {
    cdr: Vec<u8>,
    /// Each visible object's centroid in the camera frame.
    centroids: HashMap<u32, [f32; 3]>,
}

fn snap(world: &mut World, camera: &Camera, index: u32) -> Frame {
    let obs = world.observe(camera);
    let centroids = obs.object_centroids();
    let mut cloud = obs.cloud;
    cloud.clear_labels();
    let header = Header {
        seq: index,
        stamp: Stamp::from_nanos(
            std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.as_nanos() as u64),
        ),
        frame_id: "camera_depth_optical_frame".into(),
    };
    Frame {
        cdr: gpsort_ros::codec::encode_cdr(&PointCloud2::from_cloud(&cloud, header)),
        centroids,
    }
}

/// The object whose visible points are centred nearest `c`, if within 8 cm.
fn object_at(frame: &Frame, c: [f32; 3]) -> Option<u32> {
    let d2 = |p: &[f32; 3]| (0..3).map(|k| (p[k] - c[k]).powi(2)).sum::<f32>();
    frame
        .centroids
        .iter()
        .map(|(id, p)| (*id, d2(p)))
        .filter(|(_, d)| *d <= 0.08 * 0.08)
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(id, _)| id)
}

/// Bin numbers for the world's record: `bin 2` is 2, any other name a stable number above 100.
fn bin_number(name: &str, bins: &mut Vec<String>) -> u32 {
    if let Some(n) = name
        .strip_prefix("bin ")
        .and_then(|n| n.trim().parse().ok())
    {
        return n;
    }
    let i = bins.iter().position(|b| b == name).unwrap_or_else(|| {
        bins.push(name.to_string());
        bins.len() - 1
    });
    100 + i as u32
}

/// Carry out one instruction; the answer and what was done.
fn carry_out(
    world: &mut World,
    hand: &Hand,
    frame: &Frame,
    ins: &Value,
    bins: &mut Vec<String>,
) -> (RobotAnswer, Action) {
    let id = ins["id"].as_u64().unwrap_or(0);
    let kind = ins["action"]["kind"].as_str().unwrap_or("").to_string();
    let centroid: Option<[f32; 3]> = serde_json::from_value(ins["centroid"].clone()).ok();
    let target = centroid.and_then(|c| object_at(frame, c));
    let category = target.and_then(|t| world.object(t).map(|o| o.model.category.clone()));
    let mut action = Action {
        instruction: id,
        kind: kind.clone(),
        object: target,
        category,
        bin: None,
        answer: "done".into(),
        note: String::new(),
    };
    let seed = 0x5eed ^ id;
    // Ok(Some(how)): done, but the object came to rest tilted or lying.
    let pick = |world: &mut World, t: u32, n: u32| match world.pick_with(t, n, hand, seed) {
        Ok(PickOutcome::Picked { .. }) => Ok(None),
        Ok(PickOutcome::Missed { .. }) => Err("the grasp missed".to_string()),
        Ok(PickOutcome::Slipped { .. }) => Err("it slipped out of the gripper".to_string()),
        Err(e) => Err(e.to_string()),
    };
    let result: Result<Option<String>, String> = match (kind.as_str(), target) {
        (_, None) => Err("nothing there".into()),
        ("bin", Some(t)) => {
            let bin = ins["action"]["bin"]
                .as_str()
                .unwrap_or("unknown")
                .to_string();
            action.bin = Some(bin.clone());
            let n = bin_number(&bin, bins);
            pick(world, t, n)
        }
        ("ask", Some(t)) => {
            // A robot cannot say what it is: it goes to the place for objects it was asked about.
            action.bin = Some("asked".into());
            let n = bin_number("asked", bins);
            pick(world, t, n)
        }
        ("move", Some(t)) => match world.move_with(t, hand, seed) {
            Ok(MoveOutcome::Placed { landing, .. }) => Ok(match landing {
                Landing::Upright => None,
                Landing::Tilted => Some("it landed tilted".to_string()),
                Landing::Lying => Some("it landed on its side".to_string()),
            }),
            Ok(MoveOutcome::NoSpace) => Err("no free space".into()),
            Ok(MoveOutcome::Missed { .. }) => Err("the grasp missed".into()),
            Ok(MoveOutcome::SlidOff) => Err("dropped it off the table".into()),
            Err(e) => Err(e.to_string()),
        },
        (other, Some(_)) => Err(format!("unknown action {other:?}")),
    };
    let answer = match result {
        Ok(None) => "done",
        Ok(Some(how)) => {
            action.note = how;
            "done_fallen"
        }
        Err(note) if target.is_none() => {
            action.note = note;
            "not_what_i_see"
        }
        Err(note) => {
            action.note = note;
            "could_not"
        }
    };
    action.answer = answer.into();
    (
        RobotAnswer {
            instruction: id,
            answer: answer.into(),
            note: action.note.clone(),
        },
        action,
    )
}

/// Run `gpsort robot-sim`.
pub fn run(args: Args) -> Result<()> {
    let models = Category::ALL
        .iter()
        .map(|&c| procedural::generate(c, args.object_seed).map(Arc::new))
        .collect::<Result<Vec<_>, _>>()?;
    let spec = SceneSpec {
        objects: args.objects,
        arrangement: if args.condition == "cluttered" {
            Arrangement::Cluttered
        } else {
            Arrangement::Uncluttered
        },
        ..SceneSpec::default()
    };
    let (mut world, _) = World::new(spec, &models, args.seed).context("building the table")?;
    let camera = world.default_camera();
    let node = Ros2Node::start(Ros2Config::from_env("gpsort_robot_sim")?)
        .context("starting the ROS 2 node")?;
    node.advertise(&args.topic, POINTCLOUD2)?;
    node.advertise(ANSWER_TOPIC, STRING)?;
    let mut instructions = node.subscribe_text(INSTRUCTION_TOPIC)?;
    eprintln!(
        "gpsort robot-sim: {} objects ({}, seed {}), {} hand, frames on {} at {} Hz; instructions on {INSTRUCTION_TOPIC}",
        world.on_table().len(),
        args.condition,
        args.seed,
        args.hand,
        args.topic,
        args.rate
    );
    let period = Duration::from_secs_f64(1.0 / args.rate.max(0.01));
    let mut index = 0;
    let mut frame = snap(&mut world, &camera, index);
    let mut last_frame: Option<Instant> = None;
    let mut answered: HashMap<u64, RobotAnswer> = HashMap::new();
    let mut actions: Vec<Action> = Vec::new();
    let mut bins = Vec::new();
    let mut last_instruction: Option<Value> = None;
    let mut clear_since: Option<Instant> = None;
    loop {
        if last_frame.is_none_or(|t| t.elapsed() >= period) {
            // Every frame is a new rendering with its own sensor noise, as a real camera's
            // are: the loop's settle rule must find a still table in frames that differ.
            index += 1;
            frame = snap(&mut world, &camera, index);
            node.publish(&args.topic, frame.cdr.clone());
            last_frame = Some(Instant::now());
        }
        match instructions.next(Duration::from_millis(50)) {
            None => {}
            Some(Err(e)) => tracing::warn!("{INSTRUCTION_TOPIC}: {e}"),
            Some(Ok(text)) => {
                let ins: Value = match serde_json::from_str(&text) {
                    Ok(v) => v,
                    Err(e) => {
                        tracing::warn!("{INSTRUCTION_TOPIC}: not JSON: {e}");
                        continue;
                    }
                };
                let id = ins["id"].as_u64().unwrap_or(0);
                // A repeated instruction is answered from the record, never carried out twice.
                if let std::collections::hash_map::Entry::Vacant(slot) = answered.entry(id) {
                    let (answer, action) =
                        carry_out(&mut world, &args.hand, &frame, &ins, &mut bins);
                    eprintln!(
                        "instruction {id}: {} → {}{}",
                        ins["text"].as_str().unwrap_or(""),
                        answer.answer,
                        if answer.note.is_empty() {
                            String::new()
                        } else {
                            format!(" ({})", answer.note)
                        }
                    );
                    actions.push(action);
                    index += 1;
                    // The camera sees the result before the answer goes out.
                    frame = snap(&mut world, &camera, index);
                    node.publish(&args.topic, frame.cdr.clone());
                    last_frame = Some(Instant::now());
                    slot.insert(answer);
                    last_instruction = Some(ins);
                    if let Some(path) = &args.report {
                        write_report(path, &world, &actions, last_instruction.as_ref())?;
                    }
                }
                let answer = serde_json::to_string(&answered[&id])?;
                node.publish(ANSWER_TOPIC, encode_string(&answer));
            }
        }
        if world.on_table().is_empty() {
            let since = *clear_since.get_or_insert_with(Instant::now);
            if args
                .exit_when_clear
                .is_some_and(|s| since.elapsed().as_secs_f64() >= s)
            {
                break;
            }
        }
    }
    node.flush(Duration::from_secs(2));
    if let Some(path) = &args.report {
        write_report(path, &world, &actions, last_instruction.as_ref())?;
    }
    Ok(())
}

fn write_report(
    path: &std::path::Path,
    world: &World,
    actions: &[Action],
    last_instruction: Option<&Value>,
) -> Result<()> {
    let binned: HashMap<u32, String> = actions
        .iter()
        .filter(|a| a.answer == "done")
        .filter_map(|a| Some((a.object?, a.bin.clone()?)))
        .collect();
    let on_table = world.on_table();
    let objects = world
        .objects()
        .iter()
        .map(|o| ObjectState {
            id: o.id,
            category: o.model.category.clone(),
            on_table: on_table.contains(&o.id),
            bin: binned.get(&o.id).cloned(),
        })
        .collect();
    let report = Report {
        objects,
        actions,
        last_instruction,
    };
    gpsort_atomic::write(path, serde_json::to_string_pretty(&report)?.as_bytes())
        .with_context(|| format!("writing {}", path.display()))
}
