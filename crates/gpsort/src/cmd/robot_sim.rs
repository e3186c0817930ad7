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
use gpsort_compose::robot::{self, BinNumbers};
use gpsort_ros::pointcloud2::{Header, PointCloud2, Stamp};
use gpsort_ros::ros2::text::{STRING, encode_string};
use gpsort_ros::ros2::{POINTCLOUD2, Ros2Config, Ros2Node};
use gpsort_sort::live::Answer;
use gpsort_world::hand::Hand;
use gpsort_world::{Arrangement, Camera, Category, SceneSpec, World, procedural};
use serde::Serialize;
use serde_json::Value;

use gpsort_live::robot::{ANSWER_TOPIC, INSTRUCTION_TOPIC, RobotAnswer, RobotInstruction};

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
    /// The instruction in words.
    #[serde(skip)]
    text: String,
}

impl Action {
    /// The record of a payload that was no instruction.
    fn refused(id: u64, answer: &Answer) -> Self {
        let wire = RobotAnswer::new(id, answer);
        Action {
            instruction: id,
            kind: String::new(),
            object: None,
            category: None,
            bin: None,
            answer: wire.answer,
            note: wire.note,
            text: String::new(),
        }
    }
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

/// Carry out one instruction payload; the answer and what was done.
fn carry_out(
    world: &mut World,
    hand: &Hand,
    frame: &Frame,
    text: &str,
    bins: &mut BinNumbers,
) -> Result<(RobotAnswer, Action), String> {
    let ins: RobotInstruction = serde_json::from_str(text).map_err(|e| e.to_string())?;
    let c = robot::carry_out(
        world,
        hand,
        &frame.centroids,
        &ins.action,
        ins.centroid,
        0x5eed ^ ins.id,
        bins,
    );
    let answer = RobotAnswer::new(ins.id, &c.answer);
    let action = Action {
        instruction: ins.id,
        kind: serde_json::to_value(&ins.action)
            .ok()
            .and_then(|v| v["kind"].as_str().map(str::to_string))
            .unwrap_or_default(),
        object: c.object,
        category: c.category,
        bin: c.bin,
        answer: answer.answer.clone(),
        note: answer.note.clone(),
        text: ins.text,
    };
    Ok((answer, action))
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
    let mut bins = BinNumbers::default();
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
                let Some(id) = serde_json::from_str::<Value>(&text)
                    .ok()
                    .and_then(|v| v["id"].as_u64())
                else {
                    tracing::warn!("{INSTRUCTION_TOPIC}: not an instruction: {text}");
                    continue;
                };
                // A repeated instruction is answered from the record, never carried out twice.
                if let std::collections::hash_map::Entry::Vacant(slot) = answered.entry(id) {
                    let (answer, action) =
                        match carry_out(&mut world, &args.hand, &frame, &text, &mut bins) {
                            Ok(done) => done,
                            Err(why) => {
                                tracing::warn!("{INSTRUCTION_TOPIC}: instruction {id}: {why}");
                                let no = Answer::CouldNot(format!("not an instruction: {why}"));
                                (RobotAnswer::new(id, &no), Action::refused(id, &no))
                            }
                        };
                    eprintln!(
                        "instruction {id}: {} → {}{}",
                        action.text,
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
                    last_instruction = serde_json::from_str(&text).ok();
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
    super::write_json(path, &report)
}
