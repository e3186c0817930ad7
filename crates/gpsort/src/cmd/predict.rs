//! `gpsort predict`: predict class probabilities.

use anyhow::bail;

/// Arguments of `gpsort predict`.
#[derive(clap::Args)]
pub struct Args {}

/// Run `gpsort predict`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    bail!("`gpsort predict` is not built yet (issue #5)")
}
