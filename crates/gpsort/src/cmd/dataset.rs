//! `gpsort dataset`: the paper's training capture in simulation — each object alone on the
//! table, turned in 20° steps at one or more camera elevations, each view cut to the object's
//! points and written as PCD, with an index CSV (file, category, instance, view, split, drop);
//! with `--resting N`, also the object dropped N times and turned where it comes to rest.

use std::path::PathBuf;

use anyhow::bail;
use gpsort_world::capture::{CaptureSpec, RestingViews, write_dataset};

/// Arguments of `gpsort dataset`.
#[derive(clap::Args)]
pub struct Args {
    /// Mesh directory laid out as <category>/<file> (optional `meshes.tsv` manifest).
    #[arg(long)]
    pub meshes: Option<PathBuf>,
    /// Procedural instances per category added to the meshes (default 0 with --meshes, 4
    /// without).
    #[arg(long)]
    pub procedural: Option<usize>,
    /// Output directory: <category>/<instance>/view_NNN.pcd and index.csv.
    #[arg(long)]
    pub out: PathBuf,
    /// Camera elevations above the table, degrees, comma separated.
    #[arg(long, value_delimiter = ',', default_value = "30")]
    pub elevations: Vec<f32>,
    /// Turntable step, degrees (20 gives 18 views per elevation).
    #[arg(long, default_value_t = 20.0)]
    pub yaw_step: f32,
    /// Camera distance from the object, metres.
    #[arg(long, default_value_t = 0.9)]
    pub distance: f32,
    /// Fraction of each category's instances held out as unknown.
    #[arg(long, default_value_t = 0.3)]
    pub unknown_fraction: f32,
    /// Seed of every random choice (procedural shapes, sensor noise, split).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Draw the sensor (structured light, stereo, ToF), its noise, distance (0.45–2 m, replacing
    /// --distance), elevation (±12° around each of --elevations) and resolution per view, as
    /// `gpsort demo` trains (see docs/world.md).
    #[arg(long)]
    pub sensor_variety: bool,
    /// Also drop each object this many times (on its side, every other drop upside down), let
    /// it come to rest and turn it there in 90° steps at the middle of --elevations, as the
    /// demo's training capture does with 3 (docs/world.md, "Resting poses").
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub resting: usize,
}

/// Run `gpsort dataset`.
pub fn run(args: Args) -> anyhow::Result<()> {
    eprintln!("gpsort dataset: seed {}", args.seed);
    if args.elevations.is_empty() || args.elevations.iter().any(|e| !(0.0..=90.0).contains(e)) {
        bail!("--elevations must be degrees between 0 and 90");
    }
    if !(args.yaw_step > 0.0 && args.yaw_step <= 360.0) {
        bail!("--yaw-step must be in (0, 360]");
    }
    let lib = super::scene::library(args.meshes.as_deref(), args.procedural, args.seed)?;
    let spec = CaptureSpec {
        elevations_deg: args.elevations.clone(),
        yaw_step_deg: args.yaw_step,
        distance: args.distance,
        variety: args
            .sensor_variety
            .then(gpsort_world::capture::SensorVariety::default),
        resting: (args.resting > 0).then(|| RestingViews::among(args.resting, &args.elevations)),
        ..CaptureSpec::default()
    };
    let bar = super::progress((lib.len() * spec.views_per_object()) as u64, "capturing");
    let rows = write_dataset(
        &lib,
        &spec,
        args.unknown_fraction,
        args.seed,
        &args.out,
        || bar.inc(1),
    )?;
    bar.finish_and_clear();
    let index = args.out.join("index.csv");
    let mut unknown: Vec<&str> = rows
        .iter()
        .filter(|r| r.split == gpsort_world::capture::Split::Unknown)
        .map(|r| r.instance.as_str())
        .collect();
    unknown.dedup();
    let unknown = unknown.len();
    println!(
        "{}: {} views of {} instances ({} held out as unknown)",
        index.display(),
        rows.len(),
        lib.len(),
        unknown
    );
    Ok(())
}
