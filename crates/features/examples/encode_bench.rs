//! Encoding speed on real object views: every object of the mOSD learn scenes (cut by the
//! ground-truth labels, label / 10 = object id ≥ 2), described as the pipeline does (FPFH
//! r = 2.5 cm, normals by PCA over 1 cm) after a 5 mm voxel grid and at full resolution; a
//! 256-word codebook (seed 1) trained on 200 descriptors sampled from each voxel view; then
//! every encoder on every view: best wall time of `REPS` runs per view, on a pool of one
//! thread (or `--threads N`: a view of several chunks is then split over them). Prints the
//! distribution of descriptors per view and of encode time per view.
//!
//! `cargo run --release -p gpsort-features --example encode_bench [SCENES_DIR] [--voxel-only]
//! [--threads N]`
//! (default `$GPSORT_SCENES` or ../shared/data/scenes/mosd/learn beside the project; without the scenes it
//! falls back to the four committed clusters of `data/features/`).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use gpsort_cloud::{Cloud, filter::voxel_grid};
use gpsort_features::{Codebook, Encoder, FpfhParams, KMeansParams, describe};

const REPS: usize = 20;
const SEED: u64 = 1;

/// One object view: where it came from and its descriptor rows.
struct View {
    name: String,
    rows: Vec<f32>,
}

fn views_of_scene(path: &Path) -> Vec<(String, Cloud)> {
    let cloud = gpsort_cloud::io::read(path).expect("scene");
    let Some(labels) = cloud.labels().map(<[u32]>::to_vec) else {
        return Vec::new();
    };
    let mut objects: BTreeMap<u32, Vec<u32>> = BTreeMap::new();
    for (i, _) in cloud.valid_points() {
        let id = labels[i] / 10;
        if id >= 2 {
            objects.entry(id).or_default().push(i as u32);
        }
    }
    let stem = path.file_stem().unwrap().to_string_lossy().to_string();
    objects
        .into_iter()
        .map(|(id, idx)| (format!("{stem}/obj{id}"), cloud.select(idx).cloud))
        .collect()
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}

fn summary(mut v: Vec<f64>) -> String {
    v.sort_by(f64::total_cmp);
    format!(
        "min {:>7.1}  p10 {:>7.1}  median {:>7.1}  p90 {:>7.1}  max {:>7.1}",
        v[0],
        percentile(&v, 0.1),
        percentile(&v, 0.5),
        percentile(&v, 0.9),
        v[v.len() - 1]
    )
}

/// [`summary`] with two decimals (per-descriptor times are fractions of a microsecond).
fn summary_fine(mut v: Vec<f64>) -> String {
    v.sort_by(f64::total_cmp);
    format!(
        "min {:>7.2}  p10 {:>7.2}  median {:>7.2}  p90 {:>7.2}  max {:>7.2}",
        v[0],
        percentile(&v, 0.1),
        percentile(&v, 0.5),
        percentile(&v, 0.9),
        v[v.len() - 1]
    )
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let voxel_only = args.iter().any(|a| a == "--voxel-only");
    let threads: usize = match args.iter().position(|a| a == "--threads") {
        Some(i) => args
            .get(i + 1)
            .and_then(|v| v.parse().ok())
            .filter(|&n| n > 0)
            .expect("--threads takes a positive count"),
        None => 1,
    };
    let dir = args
        .iter()
        .enumerate()
        .find(|&(i, a)| !a.starts_with("--") && (i == 0 || args[i - 1] != "--threads"))
        .map(|(_, a)| a.clone())
        .or_else(|| std::env::var("GPSORT_SCENES").ok())
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/scenes/mosd/learn")
        });
    let params = FpfhParams::new(0.025);
    let (mut voxel, mut full) = (Vec::new(), Vec::new());
    let mut scenes: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map(|d| {
            d.filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|e| e == "pcd"))
                .collect()
        })
        .unwrap_or_default();
    scenes.sort();
    let t = Instant::now();
    if scenes.is_empty() {
        println!("{}: no scenes; using the committed clusters", dir.display());
        let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/features");
        for name in ["full_learn33_obj5", "full_learn24_obj4"] {
            let c = gpsort_cloud::io::read(&data.join(format!("{name}.pcd"))).unwrap();
            scenes_push(&mut voxel, &mut full, name.into(), &c, &params, voxel_only);
        }
    }
    for path in &scenes {
        for (name, c) in views_of_scene(path) {
            scenes_push(&mut voxel, &mut full, name, &c, &params, voxel_only);
        }
    }
    println!(
        "{} views from {} scenes of {} described in {:.1} s (FPFH r = 2.5 cm)",
        voxel.len(),
        scenes.len(),
        dir.display(),
        t.elapsed().as_secs_f64()
    );
    // Codebook: up to 200 evenly spaced descriptors of each voxel view.
    let mut sample = Vec::new();
    for v in &voxel {
        let n = v.rows.len() / 33;
        let step = n.div_ceil(200).max(1);
        for row in v.rows.chunks_exact(33).step_by(step) {
            sample.extend_from_slice(row);
        }
    }
    let t = Instant::now();
    let params = KMeansParams {
        k: 256,
        seed: SEED,
        ..Default::default()
    };
    let cb = Codebook::train(&sample, 33, &params).expect("codebook");
    println!(
        "codebook: k = 256, seed {SEED}, on {} descriptors in {:.2} s",
        sample.len() / 33,
        t.elapsed().as_secs_f64()
    );
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    for (set, views) in [("voxel 5 mm", &voxel), ("full resolution", &full)] {
        if views.is_empty() {
            continue;
        }
        let counts: Vec<f64> = views.iter().map(|v| (v.rows.len() / 33) as f64).collect();
        let largest = views.iter().max_by_key(|v| v.rows.len()).unwrap();
        println!(
            "\n{set}: {} views; descriptors per view: {}  (largest {})",
            views.len(),
            summary(counts),
            largest.name
        );
        for enc in ["hard-max", "hard-sum", "llc-max", "llc-sum"] {
            let e: Encoder = enc.parse().unwrap();
            let (mut per_view, mut per_desc) = (Vec::new(), Vec::new());
            pool.install(|| {
                for v in views.iter() {
                    let mut best = f64::INFINITY;
                    for _ in 0..REPS {
                        let t = Instant::now();
                        std::hint::black_box(e.encode(&cb, &v.rows).unwrap());
                        best = best.min(t.elapsed().as_secs_f64());
                    }
                    per_view.push(best * 1e6);
                    per_desc.push(best * 1e6 / (v.rows.len() / 33).max(1) as f64);
                }
            });
            let under = per_view.iter().filter(|&&t| t < 1000.0).count();
            println!(
                "  {enc:<8} us per view:       {}  (under 1 ms: {under} of {})",
                summary(per_view),
                views.len()
            );
            println!("  {enc:<8} us per descriptor: {}", summary_fine(per_desc));
        }
    }
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    println!(
        "\nbest of {REPS} runs per view, {threads} thread(s); load average {}",
        load.split_whitespace()
            .take(3)
            .collect::<Vec<_>>()
            .join(" ")
    );
}

/// Describe one object cloud after a 5 mm voxel grid and at full resolution.
fn scenes_push(
    voxel: &mut Vec<View>,
    full: &mut Vec<View>,
    name: String,
    c: &Cloud,
    p: &FpfhParams,
    voxel_only: bool,
) {
    let vox = voxel_grid(c, [0.005; 3], 0).expect("voxel grid").cloud;
    for (out, cloud) in [(voxel, &vox), (full, c)] {
        if voxel_only && std::ptr::eq(cloud, c) {
            continue;
        }
        let d = describe(cloud, p).expect("describe");
        out.push(View {
            name: name.clone(),
            rows: d.to_flat(),
        });
    }
}
