//! `gpsort dataset`: capture a training dataset in simulation.

use anyhow::bail;

/// Arguments of `gpsort dataset`.
#[derive(clap::Args)]
pub struct Args {}

/// Run `gpsort dataset`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    bail!("`gpsort dataset` is not built yet (issue #6)")
}
