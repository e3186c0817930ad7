//! `gpsort segment`: segment a table-top scene.

use anyhow::bail;

/// Arguments of `gpsort segment`.
#[derive(clap::Args)]
pub struct Args {}

/// Run `gpsort segment`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    bail!("`gpsort segment` is not built yet (issue #3)")
}
