//! `gpsort encode`: one Bag-of-Words vector per object view.
//!
//! `gpsort encode VIEWS... --codebook CB.json --encoder llc-max --out codes.csv` writes one CSV
//! row per view: the view's path, then `k` L2-normalised values.

use std::fmt::Write as _;
use std::path::PathBuf;

use gpsort_features::{Codebook, Encoder};

use super::codebook::{collect_views, view_descriptors};
use super::features::{DescribeArgs, with_threads};

/// Arguments of `gpsort encode`.
#[derive(clap::Args)]
pub struct Args {
    /// Views: FPFH CSV files, clouds (PCD/PLY), or directories of them (searched recursively).
    #[arg(required = true)]
    views: Vec<PathBuf>,
    /// Codebook from `gpsort codebook build`.
    #[arg(long)]
    codebook: PathBuf,
    /// hard-max, hard-sum, hard-sqrt, llc-max or llc-sum.
    #[arg(long, default_value = "llc-max")]
    encoder: Encoder,
    /// Output CSV: view, then one value per word.
    #[arg(long)]
    out: PathBuf,
    #[command(flatten)]
    describe: DescribeArgs,
    /// Worker threads [default: all cores].
    #[arg(long)]
    threads: Option<usize>,
}

/// Run `gpsort encode`.
pub fn run(a: Args) -> anyhow::Result<()> {
    let cb = Codebook::load(&a.codebook)?;
    let views = collect_views(&a.views)?;
    eprintln!(
        "encode: {} views, {} encoder, {} words",
        views.len(),
        a.encoder,
        cb.k()
    );
    let bar = super::progress(views.len() as u64, "encoding");
    let mut codes = Vec::with_capacity(views.len());
    for v in &views {
        let rows = with_threads(a.threads, || view_descriptors(v, &a.describe))??;
        codes.push(a.encoder.encode(&cb, &rows)?);
        bar.inc(1);
    }
    bar.finish_and_clear();
    let cols: Vec<String> = (0..cb.k()).map(|i| format!("w{i}")).collect();
    let mut csv = format!("view,{}\n", cols.join(","));
    for (v, code) in views.iter().zip(&codes) {
        // Quote the path: it may contain commas.
        write!(csv, "\"{}\"", v.display().to_string().replace('"', "\"\""))?;
        for x in code {
            write!(csv, ",{x}")?;
        }
        csv.push('\n');
    }
    super::write_file(&a.out, csv.as_bytes())?;
    eprintln!("encode: {} codes -> {}", codes.len(), a.out.display());
    Ok(())
}
