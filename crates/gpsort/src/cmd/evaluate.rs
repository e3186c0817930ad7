//! `gpsort evaluate`: evaluate a trained model.

use anyhow::bail;

/// Arguments of `gpsort evaluate`.
#[derive(clap::Args)]
pub struct Args {}

/// Run `gpsort evaluate`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    bail!("`gpsort evaluate` is not built yet (issue #5)")
}
