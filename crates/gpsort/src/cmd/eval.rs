//! `gpsort eval`: score results against ground truth.

use anyhow::bail;

/// Arguments of `gpsort eval`.
#[derive(clap::Args)]
pub struct Args {}

/// Run `gpsort eval`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    bail!("`gpsort eval` is not built yet (issue #3)")
}
