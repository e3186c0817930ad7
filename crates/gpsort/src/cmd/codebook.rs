//! `gpsort codebook`: k-means codebooks of descriptors.
//!
//! `gpsort codebook build VIEWS... --out CB.json` samples descriptors from every view (an FPFH
//! CSV from `gpsort features fpfh`, or a cloud, described on the fly with `--radius`), trains
//! k-means (k-means++ seeding, Lloyd or `--mini-batch`) and writes a versioned codebook;
//! `gpsort codebook info CB.json` describes one.

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use gpsort_features::{Algorithm, Codebook, FPFH_LEN, KMeansParams};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::features::{DescribeArgs, with_threads};

/// Arguments of `gpsort codebook`.
#[derive(clap::Args)]
pub struct Args {
    #[command(subcommand)]
    what: What,
}

#[derive(clap::Subcommand)]
enum What {
    /// Train a codebook on descriptors sampled from views.
    Build(BuildArgs),
    /// Describe a codebook file.
    Info {
        /// Codebook file.
        codebook: PathBuf,
    },
}

#[derive(clap::Args)]
struct BuildArgs {
    /// Views: FPFH CSV files, clouds (PCD/PLY), or directories of them (searched recursively).
    #[arg(required = true)]
    views: Vec<PathBuf>,
    /// Output codebook (JSON, versioned).
    #[arg(long)]
    out: PathBuf,
    /// Number of words.
    #[arg(long, default_value_t = 256)]
    k: usize,
    /// Seed of every random choice (sampling, seeding, mini-batches).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Iteration cap (Lloyd iterations or mini-batch epochs).
    #[arg(long, default_value_t = 100)]
    max_iter: usize,
    /// Convergence tolerance relative to the data's mean variance.
    #[arg(long, default_value_t = 1e-4)]
    tol: f64,
    /// Use mini-batch k-means with this batch size.
    #[arg(long)]
    mini_batch: Option<usize>,
    /// Descriptors sampled from each view at most (0 = all).
    #[arg(long, default_value_t = 200)]
    per_view: usize,
    #[command(flatten)]
    describe: DescribeArgs,
    /// Worker threads [default: all cores].
    #[arg(long)]
    threads: Option<usize>,
}

/// Every view file under `inputs` (files as given, directories searched), sorted.
pub fn collect_views(inputs: &[PathBuf]) -> anyhow::Result<Vec<PathBuf>> {
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) -> anyhow::Result<()> {
        let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
            .with_context(|| format!("{}: cannot list", dir.display()))?
            .map(|e| e.map(|e| e.path()))
            .collect::<Result<_, _>>()?;
        entries.sort();
        for p in entries {
            if p.is_dir() {
                walk(&p, out)?;
            } else if matches!(
                p.extension().and_then(|e| e.to_str()),
                Some("csv" | "pcd" | "ply")
            ) {
                out.push(p);
            }
        }
        Ok(())
    }
    let mut out = Vec::new();
    for p in inputs {
        if p.is_dir() {
            walk(p, &mut out)?;
        } else if p.exists() {
            out.push(p.clone());
        } else {
            bail!("{}: no such file or directory", p.display());
        }
    }
    if out.is_empty() {
        bail!("no views found (looked for .csv, .pcd and .ply files)");
    }
    Ok(out)
}

/// The descriptors of one view, row-major: from a CSV as written, from a cloud computed.
pub fn view_descriptors(path: &Path, describe: &DescribeArgs) -> anyhow::Result<Vec<f32>> {
    if path.extension().and_then(|e| e.to_str()) == Some("csv") {
        Ok(gpsort_features::csv::read(path)?)
    } else {
        Ok(describe.describe_file(path)?.to_flat())
    }
}

/// Run `gpsort codebook`.
pub fn run(args: Args) -> anyhow::Result<()> {
    match args.what {
        What::Build(a) => build(a),
        What::Info { codebook } => {
            let cb = Codebook::load(&codebook)?;
            println!(
                "{}: {} words of {} values",
                codebook.display(),
                cb.k(),
                cb.dim()
            );
            if let Some(r) = cb.report() {
                println!(
                    "trained on {} descriptors, {:?}, seed {}, {} iterations ({}), inertia {:.6e}",
                    r.samples,
                    r.algorithm,
                    r.seed,
                    r.iterations,
                    if r.converged {
                        "converged"
                    } else {
                        "hit the cap"
                    },
                    r.inertia
                );
            }
            Ok(())
        }
    }
}

fn build(a: BuildArgs) -> anyhow::Result<()> {
    let views = collect_views(&a.views)?;
    eprintln!(
        "codebook: {} views, k = {}, seed {}",
        views.len(),
        a.k,
        a.seed
    );
    let mut rng = ChaCha8Rng::seed_from_u64(a.seed);
    let bar = super::progress(views.len() as u64, "describing");
    let mut data = Vec::new();
    for v in &views {
        let rows = with_threads(a.threads, || view_descriptors(v, &a.describe))??;
        let n = rows.len() / FPFH_LEN;
        let take = if a.per_view == 0 {
            n
        } else {
            a.per_view.min(n)
        };
        // Partial Fisher-Yates: a seeded sample without replacement.
        let mut idx: Vec<usize> = (0..n).collect();
        for i in 0..take {
            let j = rng.random_range(i..n);
            idx.swap(i, j);
        }
        let mut chosen = idx[..take].to_vec();
        chosen.sort_unstable();
        for i in chosen {
            data.extend_from_slice(&rows[i * FPFH_LEN..(i + 1) * FPFH_LEN]);
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    let params = KMeansParams {
        k: a.k,
        seed: a.seed,
        max_iter: a.max_iter,
        tol: a.tol,
        algorithm: match a.mini_batch {
            Some(batch) => Algorithm::MiniBatch { batch },
            None => Algorithm::Lloyd,
        },
    };
    eprintln!(
        "codebook: training on {} descriptors",
        data.len() / FPFH_LEN
    );
    let cb = with_threads(a.threads, || Codebook::train(&data, FPFH_LEN, &params))??;
    cb.save(&a.out)?;
    let r = cb.report().expect("trained");
    eprintln!(
        "codebook: {} words, {} iterations ({}), inertia {:.6e}, seed {} -> {}",
        cb.k(),
        r.iterations,
        if r.converged {
            "converged"
        } else {
            "hit the cap"
        },
        r.inertia,
        r.seed,
        a.out.display()
    );
    Ok(())
}
