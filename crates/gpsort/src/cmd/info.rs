//! `gpsort info`: describe point-cloud files.

use anyhow::bail;

/// Arguments of `gpsort info`.
#[derive(clap::Args)]
pub struct Args {}

/// Run `gpsort info`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    bail!("`gpsort info` is not built yet (issue #2)")
}
