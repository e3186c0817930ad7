//! gpsort side of `bench/features/run.py`: best-of-N wall time of PCA normals + PCL-exact FPFH
//! on the ASCII PCD files the PCL harness writes, on a rayon pool of the given size.
//!
//! `cargo run --release -p gpsort-features --example fpfh_bench -- THREADS REPEATS NORMAL_R FPFH_R FILE...`
//! prints one JSON line per file.

use std::time::Instant;

use gpsort_cloud::Cloud;
use gpsort_features::{FpfhVariant, NormalParams, estimate_normals, fpfh};

/// x y z of an ASCII PCD (enough for the harness's files; the real reader lives in
/// gpsort-cloud).
fn read_ascii_xyz(path: &str) -> Vec<[f32; 3]> {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let mut lines = text.lines();
    let mut fields: Vec<String> = Vec::new();
    for line in lines.by_ref() {
        if let Some(f) = line.strip_prefix("FIELDS ") {
            fields = f.split_whitespace().map(str::to_string).collect();
        }
        if line.starts_with("DATA") {
            assert_eq!(line.trim(), "DATA ascii", "{path}: only ASCII PCD here");
            break;
        }
    }
    let col = |n: &str| fields.iter().position(|f| f == n).expect("xyz fields");
    let (x, y, z) = (col("x"), col("y"), col("z"));
    lines
        .map(|l| {
            let v: Vec<f32> = l.split_whitespace().map(|t| t.parse().unwrap()).collect();
            [v[x], v[y], v[z]]
        })
        .collect()
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.len() < 5 {
        eprintln!("usage: fpfh_bench THREADS REPEATS NORMAL_R FPFH_R FILE...");
        std::process::exit(2);
    }
    let threads: usize = args[0].parse().unwrap();
    let repeats: usize = args[1].parse().unwrap();
    let nr: f64 = args[2].parse().unwrap();
    let fr: f64 = args[3].parse().unwrap();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    for path in &args[4..] {
        let cloud = Cloud::from_points(read_ascii_xyz(path));
        let (mut best_n, mut best_f) = (f64::INFINITY, f64::INFINITY);
        let mut report = None;
        for _ in 0..repeats {
            pool.install(|| {
                let t0 = Instant::now();
                let normals = estimate_normals(&cloud, &NormalParams::radius(nr)).unwrap();
                let t1 = Instant::now();
                let d = fpfh(&cloud, &normals, fr, FpfhVariant::Pcl).unwrap();
                let t2 = Instant::now();
                best_n = best_n.min((t1 - t0).as_secs_f64());
                let tf = (t2 - t1).as_secs_f64();
                if tf < best_f {
                    best_f = tf;
                    report = Some(d.report);
                }
            });
        }
        let r = report.unwrap();
        println!(
            "{{\"impl\":\"gpsort\",\"file\":\"{path}\",\"points\":{},\"normals_s\":{best_n:.6},\"fpfh_s\":{best_f:.6},\"pairs\":{},\"neighbours\":{},\"grid_s\":{:.6},\"spfh_s\":{:.6},\"weight_s\":{:.6}}}",
            cloud.len(),
            r.pairs,
            r.neighbours,
            r.grid_seconds,
            r.spfh_seconds,
            r.fpfh_seconds
        );
    }
}
