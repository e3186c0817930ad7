//! `gpsort scene`: generate one simulated scene (organized PCD like a real sensor's, labels in
//! mOSD's convention) and its ground truth (sidecar JSON).

use std::path::PathBuf;
use std::sync::Arc;

use anyhow::{Context, bail};
use gpsort_cloud::io::{PcdEncoding, write_pcd};
use gpsort_world::{Arrangement, ObjectModel, SceneSpec, World, load_library, procedural};

/// What clutters the table.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Clutter {
    /// Objects apart and upright, bare table edges.
    None,
    /// Objects dropped into a heap: touching, leaning, partly hidden.
    Objects,
    /// Objects apart, boxes along the table's edges.
    Edges,
    /// A heap of objects and boxes along the edges.
    All,
}

/// Arguments of `gpsort scene`.
#[derive(clap::Args)]
pub struct Args {
    /// Seed of every random choice (objects, poses, sensor noise).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Number of objects on the table.
    #[arg(long, default_value_t = 5)]
    pub objects: usize,
    /// Clutter: none, objects (a heap), edges (boxes at the table edges) or all.
    #[arg(long, value_enum, default_value_t = Clutter::None)]
    pub clutter: Clutter,
    /// Mesh directory laid out as <category>/<file> (optional `meshes.tsv` manifest).
    #[arg(long)]
    pub meshes: Option<PathBuf>,
    /// Procedural instances per category added to the library (default 4 without --meshes).
    #[arg(long)]
    pub procedural: Option<usize>,
    /// Output directory: writes scene.pcd and scene.json.
    #[arg(long)]
    pub out: PathBuf,
}

/// Build the object library from `--meshes` and procedural instances.
pub fn library(
    meshes: Option<&std::path::Path>,
    procedural_per_category: Option<usize>,
    seed: u64,
) -> anyhow::Result<Vec<Arc<ObjectModel>>> {
    let mut models = Vec::new();
    if let Some(dir) = meshes {
        let lib =
            load_library(dir).with_context(|| format!("reading meshes in {}", dir.display()))?;
        for (inst, w) in &lib.warnings {
            eprintln!("gpsort: warning: {inst}: {w}");
        }
        for s in &lib.skipped {
            eprintln!("gpsort: warning: skipped {}", s.error);
        }
        models.extend(lib.models);
    }
    let n = procedural_per_category.unwrap_or(if meshes.is_some() { 0 } else { 4 });
    models.extend(procedural::library(n, seed).context("generating procedural objects")?);
    if models.is_empty() {
        bail!("no usable object models (give --meshes with loadable files or --procedural N)");
    }
    Ok(models.into_iter().map(Arc::new).collect())
}

/// Run `gpsort scene`.
pub fn run(args: Args) -> anyhow::Result<()> {
    eprintln!("gpsort scene: seed {}", args.seed);
    let lib = library(args.meshes.as_deref(), args.procedural, args.seed)?;
    let spec = SceneSpec {
        objects: args.objects,
        arrangement: match args.clutter {
            Clutter::Objects | Clutter::All => Arrangement::Cluttered,
            Clutter::None | Clutter::Edges => Arrangement::Uncluttered,
        },
        edge_clutter: matches!(args.clutter, Clutter::Edges | Clutter::All),
        ..SceneSpec::default()
    };
    let (mut world, report) = World::new(spec, &lib, args.seed)?;
    if !report.fell_off.is_empty() {
        eprintln!(
            "gpsort: warning: objects {:?} fell off the table while settling",
            report.fell_off
        );
    }
    let camera = world.default_camera();
    let obs = world.observe(&camera);
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let pcd = args.out.join("scene.pcd");
    write_pcd(&pcd, &obs.cloud, PcdEncoding::Binary)?;
    let json = args.out.join("scene.json");
    obs.truth.write_json(&json)?;
    println!(
        "{}: {} objects on the table ({} valid points); truth in {}",
        pcd.display(),
        world.on_table().len(),
        obs.cloud.valid_count(),
        json.display()
    );
    Ok(())
}
