//! `gpsort sort`: replay one sorting episode on a seeded simulated table and write what a person
//! wants to look at — a picture per observation with every object coloured by class and
//! confidence and the action taken, and the full step log as JSON.

use std::path::PathBuf;

use anyhow::{Context, Result, anyhow};
use gpsort_cloud::Rgba;
use gpsort_show::{ClassPalette, LabelStyle, OrganizedStyle, View, semantic_picture};
use gpsort_sort::bundle::Bundle;
use gpsort_sort::sim::SimTable;
use gpsort_sort::{Decision, EpisodeConfig, run_episode};

use crate::study::{self, CONDITIONS, DemoIdentity};

/// Arguments of `gpsort sort`.
#[derive(clap::Args)]
pub struct Args {
    /// Scene seed (as listed by `gpsort experiment sorting`).
    #[arg(long)]
    scene: u64,
    /// A model directory written by `gpsort demo` (`OUT/model`).
    #[arg(long)]
    model: PathBuf,
    /// `cluttered` (14 objects in a heap) or `uncluttered` (9 apart).
    #[arg(long, default_value = "cluttered", value_parser = ["cluttered", "uncluttered"])]
    condition: String,
    /// Policy: single-shot, random, gp-ipm[:TAU], fused[:TAU], info-gain[:GAIN], isolate[:TAU].
    #[arg(long, default_value = "gp-ipm")]
    policy: String,
    /// Classifier of the model to use.
    #[arg(long, default_value = "gp", value_parser = ["gp", "svm"])]
    classifier: String,
    #[command(flatten)]
    demo: DemoIdentity,
    /// Output directory for the pictures and the log.
    #[arg(long, default_value = "out/episode")]
    out: PathBuf,
}

/// Run `gpsort sort`.
pub fn run(args: Args) -> Result<()> {
    let bundle = Bundle::load(&args.model)?;
    let (_, set) = args.demo.study_of(&bundle, &args.model)?;
    let condition = CONDITIONS
        .iter()
        .find(|c| c.name == args.condition)
        .expect("clap checked the condition");
    let classes = bundle.classes().to_vec();
    let world = study::scene(condition, &set.unknown, args.scene)?;
    let camera = world.default_camera();
    let mut table = SimTable::new(world, camera, classes.clone());
    table.keep_observations = true;
    let describer = bundle.describer();
    let model = if args.classifier == "gp" {
        &bundle.gp
    } else {
        &bundle.svm
    };
    let mut perception = study::pipeline(&describer, model);
    let calibration = bundle.calibration.as_ref().map(|c| {
        if args.classifier == "gp" {
            &c.gp
        } else {
            &c.svm
        }
    });
    let policy = study::policies(
        std::slice::from_ref(&args.policy),
        calibration,
        classes.len(),
    )?
    .remove(0);
    let kind = policy.kind;
    eprintln!(
        "gpsort sort: scene {} ({}), policy {kind}, classifier {}, seed {}",
        args.scene, condition.name, args.classifier, args.scene
    );
    let episode = run_episode(
        &mut table,
        &mut perception,
        &policy,
        &EpisodeConfig {
            seed: args.scene,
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
        let table_idx = seg.as_ref().map(study::table_indices).unwrap_or_default();
        let views = study::object_views(&dets, &classes);
        let mut img = semantic_picture(
            &cloud,
            &table_idx,
            &views,
            &palette,
            View::Sensor(OrganizedStyle::default()),
            12.0,
        )?;
        let action = match &step.decision {
            Decision::Bin { bin, reason, .. } => {
                format!("step {}: bin → {bin:?} ({reason})", step.index)
            }
            Decision::Move { reason, .. } => {
                format!("step {}: move to a clear spot ({reason})", step.index)
            }
            Decision::Stop => format!("step {}: table clear", step.index),
        };
        img.draw_label(
            6,
            6,
            &action,
            &LabelStyle {
                text_px: 14.0,
                background: Some(Rgba::rgb(255, 255, 255)),
                ..LabelStyle::default()
            },
        );
        img.write_png(&args.out.join(format!("step{:03}.png", step.index)))?;
        bar.inc(1);
    }
    bar.finish_and_clear();
    let log = args.out.join("episode.json");
    gpsort_show::write_atomic(&log, serde_json::to_string_pretty(&episode)?.as_bytes())?;
    let o = &episode.outcome;
    println!(
        "scene {}: {}/{} correctly binned, {} wrong, {} left; {} picks, {} moves, {} observations",
        args.scene, o.correct, o.objects, o.wrong, o.left, o.picks, o.moves, o.observations
    );
    eprintln!("wrote {} pictures and {}", observed.len(), log.display());
    Ok(())
}
