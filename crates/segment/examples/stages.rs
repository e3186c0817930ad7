//! Per-stage times of `gpsort_segment::segment` on real frames, on a rayon pool of a chosen
//! size (default 1: the single-thread time).
//!
//!     cargo run --release -p gpsort-segment --example stages -- [--threads N] [--repeat N] [--prior] FILE.pcd…
//!
//! `--prior` times `segment_with_table` given each frame's own table (a stream from a fixed
//! camera) instead of the full search.
//!
//! Prints, per file, the fastest over the repeats of every stage (milliseconds; a stage's
//! fastest and the total's fastest may come from different runs), and the mean of those
//! over the files.

use std::time::Duration;

use gpsort_segment::{Params, Timings, segment, segment_with_table};

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

/// The fastest run: on a shared machine the other jobs only ever add time, so the minimum is
/// the steadiest estimate of what a stage costs.
fn fastest(v: Vec<f64>) -> f64 {
    v.into_iter().fold(f64::INFINITY, f64::min)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut threads = 1usize;
    let mut repeat = 10usize;
    let mut prior = false;
    let mut files = Vec::new();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--threads" => threads = args.next().ok_or("--threads N")?.parse()?,
            "--repeat" => repeat = args.next().ok_or("--repeat N")?.parse()?,
            "--prior" => prior = true,
            _ => files.push(a),
        }
    }
    if files.is_empty() {
        return Err("usage: stages [--threads N] [--repeat N] FILE.pcd...".into());
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()?;
    let params = Params::default();
    println!(
        "{:<14} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8}   (ms, fastest of {repeat}, {threads} thread(s))",
        "file", "total", "filter", "plane", "prism", "normals", "cluster"
    );
    let mut fastest_rows: Vec<[f64; 6]> = Vec::new();
    for f in &files {
        let cloud = gpsort_cloud::io::read(std::path::Path::new(f))?;
        let known = if prior {
            Some(segment(&cloud, &params)?.table)
        } else {
            None
        };
        let runs: Vec<Timings> = pool.install(|| {
            (0..repeat)
                .map(|_| match &known {
                    Some(t) => segment_with_table(&cloud, &params, t).map(|s| s.timings),
                    None => segment(&cloud, &params).map(|s| s.timings),
                })
                .collect::<Result<_, _>>()
        })?;
        let col = |g: fn(&Timings) -> Duration| fastest(runs.iter().map(|t| ms(g(t))).collect());
        let row = [
            col(|t| t.total),
            col(|t| t.filter),
            col(|t| t.plane),
            col(|t| t.prism),
            col(|t| t.normals),
            col(|t| t.cluster),
        ];
        let name = std::path::Path::new(f)
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        print_row(&name, &row);
        fastest_rows.push(row);
    }
    if files.len() > 1 {
        let n = fastest_rows.len() as f64;
        let mean: Vec<f64> = (0..6)
            .map(|k| fastest_rows.iter().map(|r| r[k]).sum::<f64>() / n)
            .collect();
        print_row("mean", &mean);
    }
    Ok(())
}

fn print_row(name: &str, v: &[f64]) {
    println!(
        "{:<14} {:>8.1} {:>8.1} {:>8.1} {:>8.1} {:>8.1} {:>8.1}",
        name, v[0], v[1], v[2], v[3], v[4], v[5]
    );
}
