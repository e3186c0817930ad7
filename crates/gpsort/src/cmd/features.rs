//! `gpsort features`: local descriptors for a cloud.

use anyhow::bail;

/// Arguments of `gpsort features`.
#[derive(clap::Args)]
pub struct Args {}

/// Run `gpsort features`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    bail!("`gpsort features` is not built yet (issue #4)")
}
