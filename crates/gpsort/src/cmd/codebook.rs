//! `gpsort codebook`: k-means codebooks.

use anyhow::bail;

/// Arguments of `gpsort codebook`.
#[derive(clap::Args)]
pub struct Args {}

/// Run `gpsort codebook`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    bail!("`gpsort codebook` is not built yet (issue #4)")
}
