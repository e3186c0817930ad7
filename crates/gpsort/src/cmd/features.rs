//! `gpsort features`: local descriptors for a cloud.
//!
//! `gpsort features fpfh IN.pcd --radius R --out F.csv` writes one CSV row per point with a
//! valid descriptor: the point's index in the file, then the 33 FPFH values. Normals come from
//! the file's normal_x/normal_y/normal_z fields when it has them, otherwise they are estimated
//! (PCA over `--normal-radius`, or `--normal-k` nearest points, or the organized-grid method).

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, bail};
use gpsort_cloud::Cloud;
use gpsort_features::{
    Descriptors, FpfhParams, FpfhVariant, NormalParams, OrganizedParams, estimate_normals, fpfh,
    organized_normals,
};

/// Arguments of `gpsort features`.
#[derive(clap::Args)]
pub struct Args {
    #[command(subcommand)]
    what: What,
}

#[derive(clap::Subcommand)]
enum What {
    /// Fast Point Feature Histograms (PCL 1.13's by default), one CSV row per point.
    Fpfh(FpfhArgs),
}

/// How to get descriptors out of a cloud: shared by `features`, `codebook` and `encode`.
#[derive(clap::Args, Clone, Debug)]
pub struct DescribeArgs {
    /// FPFH search radius in metres.
    #[arg(long)]
    pub radius: Option<f64>,
    /// Radius of the PCA normals when the file has none [default: radius / 2.5].
    #[arg(long, conflicts_with = "normal_k")]
    pub normal_radius: Option<f64>,
    /// Use the k nearest points for the PCA normals instead of a radius.
    #[arg(long)]
    pub normal_k: Option<usize>,
    /// Estimate normals from the sensor grid (organized clouds only; fast, less accurate).
    #[arg(long, conflicts_with_all = ["normal_radius", "normal_k"])]
    pub organized_normals: bool,
    /// Ignore normals stored in the file and estimate them.
    #[arg(long)]
    pub estimate_normals: bool,
    /// How neighbours' SPFH are combined: pcl, paper or open3d.
    #[arg(long, default_value = "pcl")]
    pub variant: FpfhVariant,
}

#[derive(clap::Args)]
struct FpfhArgs {
    /// Input cloud (PCD or PLY).
    input: PathBuf,
    #[command(flatten)]
    describe: DescribeArgs,
    /// Output CSV: index, then 33 values.
    #[arg(long)]
    out: PathBuf,
    /// Worker threads [default: all cores].
    #[arg(long)]
    threads: Option<usize>,
}

impl DescribeArgs {
    /// Descriptors of one cloud file.
    pub fn describe_file(&self, path: &Path) -> anyhow::Result<Descriptors> {
        let cloud = gpsort_cloud::io::read(path)?;
        self.describe(&cloud)
            .with_context(|| format!("{}: computing FPFH", path.display()))
    }

    /// Descriptors of one cloud.
    pub fn describe(&self, cloud: &Cloud) -> anyhow::Result<Descriptors> {
        let Some(radius) = self.radius else {
            bail!("--radius is needed to compute FPFH from a cloud");
        };
        let params = FpfhParams {
            variant: self.variant,
            ..FpfhParams::new(radius)
        };
        let normals = match cloud.normals() {
            Some(n) if !self.estimate_normals => n.clone(),
            _ if self.organized_normals => organized_normals(cloud, &OrganizedParams::default())?,
            _ => {
                let p = match (self.normal_k, self.normal_radius) {
                    (Some(k), _) => NormalParams::knn(k),
                    (None, Some(r)) => NormalParams::radius(r),
                    (None, None) => params.normals,
                };
                estimate_normals(cloud, &p)?
            }
        };
        Ok(fpfh(cloud, &normals, radius, params.variant)?)
    }
}

/// Run `f` on a rayon pool of `threads` workers (all cores when `None`).
pub fn with_threads<T: Send>(
    threads: Option<usize>,
    f: impl FnOnce() -> T + Send,
) -> anyhow::Result<T> {
    let mut b = rayon::ThreadPoolBuilder::new();
    if let Some(t) = threads {
        if t == 0 {
            bail!("--threads must be at least 1");
        }
        b = b.num_threads(t);
    }
    Ok(b.build()?.install(f))
}

/// Run `gpsort features`.
pub fn run(args: Args) -> anyhow::Result<()> {
    match args.what {
        What::Fpfh(a) => run_fpfh(a),
    }
}

fn run_fpfh(a: FpfhArgs) -> anyhow::Result<()> {
    let t0 = Instant::now();
    let d = with_threads(a.threads, || a.describe.describe_file(&a.input))??;
    gpsort_features::csv::write(&a.out, &d)?;
    eprintln!(
        "{}: {} of {} points described ({} variant, radius {} m, {} pairs) in {:.3} s -> {}",
        a.input.display(),
        d.valid_count(),
        d.len(),
        a.describe.variant,
        a.describe.radius.unwrap_or_default(),
        d.report.pairs,
        t0.elapsed().as_secs_f64(),
        a.out.display()
    );
    Ok(())
}
