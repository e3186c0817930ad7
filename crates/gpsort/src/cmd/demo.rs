//! `gpsort demo`: the paper reproduced from one command, as a report people can read
//! (`gpsort_report::demo` does the work).

use std::path::PathBuf;

use anyhow::Result;
use gpsort_report::demo::{DemoConfig, run as run_demo};

/// Arguments of `gpsort demo`.
#[derive(clap::Args)]
pub struct Args {
    /// Where the report and the model go.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// A first look: fewer objects, one camera elevation, few scenes.
    #[arg(long)]
    quick: bool,
    /// Seed of every random choice (printed and written in the report).
    #[arg(long, default_value_t = 2016)]
    seed: u64,
    /// Object meshes laid out as `<category>/<file>` (default: `./data/meshes`, else the
    /// source tree's `data/meshes`).
    #[arg(long)]
    meshes: Option<PathBuf>,
    /// Real captures of the "Real data" section, laid out as the repository's `data/real`
    /// (default: `./data/real`, else the source tree's).
    #[arg(long)]
    real: Option<PathBuf>,
    /// Real labelled table tops for the "Real data" section, laid out as the repository's
    /// `data/mosd` (`*.pcd` with object labels and a `categories.tsv`; default: `./data/mosd`,
    /// else the source tree's).
    #[arg(long)]
    clutter: Option<PathBuf>,
    /// Scenes per condition in the sorting experiment (default 2 with --quick, 12 without).
    #[arg(long)]
    scenes: Option<usize>,
    /// Stop after training and saving the model (no experiments, no report).
    #[arg(long)]
    model_only: bool,
}

/// Run `gpsort demo`.
pub fn run(args: Args) -> Result<()> {
    let config = DemoConfig {
        meshes: super::data::meshes(args.meshes.as_deref()),
        real: args.real.or_else(|| super::data::find("real")),
        clutter: args.clutter.or_else(|| super::data::find("mosd")),
        out: args.out,
        quick: args.quick,
        seed: args.seed,
        scenes: args.scenes,
        model_only: args.model_only,
        command_line: std::env::args().collect::<Vec<_>>().join(" "),
    };
    if config.meshes.is_none() || config.real.is_none() {
        tracing::warn!(
            "no data/meshes or data/real here or in the source tree: the demo trains on \
             procedural objects only and has no real data to show; give --meshes DIR and \
             --real DIR (the repository's data/meshes and data/real)"
        );
    }
    run_demo(&config, &super::Bars)?;
    Ok(())
}
