//! `gpsort scene`: generate one simulated scene.

use anyhow::bail;

/// Arguments of `gpsort scene`.
#[derive(clap::Args)]
pub struct Args {}

/// Run `gpsort scene`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    bail!("`gpsort scene` is not built yet (issue #6)")
}
