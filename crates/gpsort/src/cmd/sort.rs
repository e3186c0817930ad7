//! `gpsort sort`: replay one sorting episode on a seeded simulated table and write what a person
//! wants to look at — a picture per observation with every object coloured by class and
//! confidence and the action taken, and the full step log as JSON. With `--live SOURCE` the
//! table is a real one and a person sorts it, instructed on a web page (`sort_live`).

use std::path::PathBuf;

use anyhow::{Context, Result, anyhow};
use gpsort_compose::bundle::Bundle;
use gpsort_compose::sim::SimTable;
use gpsort_show::ClassPalette;
use gpsort_sort::{Decision, EpisodeConfig, run_episode};

use crate::cmd::ClassifierArg;
use crate::cmd::identity::DemoIdentity;
use gpsort_compose::study::{self, CONDITIONS};

/// Arguments of `gpsort sort`.
#[derive(clap::Args)]
pub struct Args {
    /// Scene seed of a simulated table (as listed by `gpsort experiment sorting`).
    #[arg(long, required_unless_present = "live", conflicts_with = "live")]
    scene: Option<u64>,
    /// Sort a real table: a folder frames arrive in (PCD, PLY or depth PNG with
    /// NAME-intrinsics.json, as `classify` reads them; write each atomically), `ros1:TOPIC` or
    /// `ros2:TOPIC` (sensor_msgs/PointCloud2), or a recording `FILE.mcap|FILE.bag[:/TOPIC]`
    /// replayed a frame each time the loop looks. The operator follows on a local web page.
    #[arg(long, value_name = "SOURCE")]
    pub live: Option<String>,
    /// With --live: the sorting goal, e.g. "mug,bowl -> bin 2; * -> bin 1; unknown -> ask"
    /// (`unknown -> leave | ask | BIN`; default: one bin per class and an unknown bin). See
    /// docs/sort.md.
    #[arg(long, requires = "live")]
    pub goal: Option<String>,
    /// With --live: a robot carries the instructions out instead of a person: `ros2` sends
    /// each as JSON on /gpsort/instruction (std_msgs/String) and waits for the answer on
    /// /gpsort/answer (docs/live.md). The page follows along.
    #[arg(long, value_parser = ["ros2"], requires = "live")]
    pub robot: Option<String>,
    /// With --live: where the operator page listens (port 0: any free port).
    #[arg(long, default_value = "127.0.0.1:8088", requires = "live")]
    pub page: String,
    /// With --live: seconds to wait for an answer before counting the action as failed
    /// (default: wait for ever — a person may step away; set it for a robot).
    #[arg(long, value_name = "SECONDS", requires = "live")]
    pub answer_timeout: Option<f64>,
    /// With --live: give up when the camera sends no usable frame for this long.
    #[arg(
        long,
        value_name = "SECONDS",
        default_value_t = 120.0,
        requires = "live"
    )]
    pub camera_timeout: f64,
    /// With --live: at the end, keep the page up until its summary has been shown, at most
    /// this long (not at all if nobody opened the page).
    #[arg(
        long,
        value_name = "SECONDS",
        default_value_t = 10.0,
        requires = "live"
    )]
    pub linger: f64,
    /// With --live: actions allowed per object the first look saw.
    #[arg(long, default_value_t = 3, requires = "live")]
    pub actions_per_object: usize,
    #[command(flatten)]
    pub scene_input: super::input::SceneArgs,
    /// A model directory written by `gpsort demo` (`OUT/model`).
    #[arg(long)]
    pub model: PathBuf,
    /// `cluttered` (14 objects in a heap) or `uncluttered` (9 apart).
    #[arg(long, default_value = "cluttered", value_parser = ["cluttered", "uncluttered"])]
    condition: String,
    /// Policy: single-shot, random, gp-ipm[:TAU], fused[:TAU], info-gain[:GAIN], isolate[:TAU]
    /// (default: gp-ipm, the paper's, on a simulated table; isolate, the best in simulation,
    /// with --live).
    #[arg(long)]
    pub policy: Option<String>,
    /// Classifier of the model to use.
    #[arg(long, value_enum, default_value_t = ClassifierArg::Gp)]
    pub classifier: ClassifierArg,
    #[command(flatten)]
    pub unknown: super::UnknownArg,
    /// (With --live, `--seed` seeds the policy's random choices.)
    #[command(flatten)]
    pub demo: DemoIdentity,
    /// Output directory for the pictures and the log.
    #[arg(long, default_value = "out/episode")]
    pub out: PathBuf,
}

/// Run `gpsort sort`.
pub fn run(args: Args) -> Result<()> {
    if let Some(live) = args.live.clone() {
        return super::sort_live::run(args, &live);
    }
    let scene = args.scene.expect("clap requires --scene without --live");
    let bundle = args.unknown.apply(Bundle::load(&args.model)?)?;
    let (_, set) = args.demo.study_of(&bundle, &args.model)?;
    let condition = CONDITIONS
        .iter()
        .find(|c| c.name == args.condition)
        .expect("clap checked the condition");
    let classes = bundle.classes().to_vec();
    let world = study::scene(condition, &set.unknown, scene)?;
    let camera = world.default_camera();
    let mut table = SimTable::new(world, camera, classes.clone());
    table.keep_observations = true;
    let describer = bundle.describer();
    let model = bundle.classifier(args.classifier.into());
    let mut perception = study::pipeline(&describer, model);
    let calibration = bundle.policy_calibration(args.classifier.into());
    let policy = study::policies(
        &[args.policy.clone().unwrap_or_else(|| "gp-ipm".into())],
        calibration,
        classes.len(),
    )?
    .remove(0);
    let kind = policy.kind;
    eprintln!(
        "gpsort sort: scene {} ({}), policy {kind}, classifier {}, seed {}",
        scene, condition.name, args.classifier, scene
    );
    let episode = run_episode(
        &mut table,
        &mut perception,
        &policy,
        &EpisodeConfig {
            seed: scene,
            ..EpisodeConfig::default()
        },
    )?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let palette = ClassPalette::new(&classes);
    let observed: Vec<&gpsort_sort::Step> = episode
        .steps
        .iter()
        .filter(|s| s.observation.is_some())
        .collect();
    let bar = crate::cmd::progress(observed.len() as u64, "pictures");
    for (k, (step, obs)) in observed.iter().zip(&table.observations).enumerate() {
        let mut cloud = obs.cloud.clone();
        cloud.clear_labels();
        let (seg, dets) = perception
            .detect(&cloud)
            .map_err(|e| anyhow!("re-perceiving observation {k}: {e}"))?;
        let table_idx = seg.as_ref().map(|s| s.table_indices()).unwrap_or_default();
        let views = gpsort_report::pictures::object_views(&dets, &classes);
        let action = match &step.decision {
            Decision::Bin { bin, reason, .. } => {
                let bin = match bin {
                    gpsort_sort::Bin::Class(c) => classes.get(*c).map_or("?", String::as_str),
                    gpsort_sort::Bin::Unknown => "unknown",
                };
                format!("step {}: to the {bin} bin ({reason})", step.index)
            }
            Decision::Move { reason, .. } => {
                format!("step {}: move to a clear spot ({reason})", step.index)
            }
            Decision::Stop => format!("step {}: table clear", step.index),
        };
        let img = gpsort_report::pictures::captioned(
            &cloud,
            &table_idx,
            &views,
            &palette,
            12.0,
            Some((&action, 14.0)),
        )?;
        img.write_png(&args.out.join(format!("step{:03}.png", step.index)))?;
        bar.inc(1);
    }
    bar.finish_and_clear();
    let log = args.out.join("episode.json");
    crate::cmd::write_json(&log, &episode)?;
    let o = &episode.outcome;
    println!(
        "scene {}: {}/{} correctly binned, {} wrong, {} left; {} picks, {} moves, {} observations",
        scene, o.correct, o.objects, o.wrong, o.left, o.picks, o.moves, o.observations
    );
    eprintln!("wrote {} pictures and {}", observed.len(), log.display());
    Ok(())
}
