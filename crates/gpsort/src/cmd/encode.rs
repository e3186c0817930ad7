//! `gpsort encode`: Bag-of-Words encoding of object views.

use anyhow::bail;

/// Arguments of `gpsort encode`.
#[derive(clap::Args)]
pub struct Args {}

/// Run `gpsort encode`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    bail!("`gpsort encode` is not built yet (issue #4)")
}
