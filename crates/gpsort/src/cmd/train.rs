//! `gpsort train`: train a classifier.

use anyhow::bail;

/// Arguments of `gpsort train`.
#[derive(clap::Args)]
pub struct Args {}

/// Run `gpsort train`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    bail!("`gpsort train` is not built yet (issue #5)")
}
