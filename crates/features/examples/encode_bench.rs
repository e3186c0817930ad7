//! Encoding speed: a 256-word codebook trained on the FPFH of the committed reference clusters,
//! then every encoder on whole object views, best wall time of 200 runs and mean CPU time, one thread.
//!
//! `cargo run --release -p gpsort-features --example encode_bench` (from the repository root).

use std::path::Path;
use std::time::Instant;

use gpsort_features::{Codebook, Encoder, FpfhParams, KMeansParams, describe};

/// CPU seconds this process has used (user + system), from /proc/self/stat: the wall clock
/// means little on a shared, oversubscribed machine.
fn cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let after = stat.rsplit_once(')').map(|x| x.1).unwrap_or("");
    let f: Vec<f64> = after
        .split_whitespace()
        .filter_map(|t| t.parse().ok())
        .collect();
    // utime and stime (fields 14, 15) are the 11th and 12th numbers after the command name.
    f.get(10)
        .zip(f.get(11))
        .map(|(u, s)| (u + s) / 100.0)
        .unwrap_or(f64::NAN)
}

fn main() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/features");
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    pool.install(|| {
        let mut views = Vec::new();
        for name in ["full_learn33_obj5", "full_learn24_obj4", "v5_learn0_obj2", "v5_learn39_obj5"] {
            let cloud = gpsort_cloud::io::read(&dir.join(format!("{name}.pcd"))).unwrap();
            let d = describe(&cloud, &FpfhParams::new(0.025)).unwrap();
            views.push((name, d.to_flat()));
        }
        let all: Vec<f32> = views.iter().flat_map(|(_, v)| v.iter().copied()).collect();
        let t = Instant::now();
        let cb = Codebook::train(&all, 33, &KMeansParams { k: 256, seed: 1, ..Default::default() })
            .unwrap();
        let r = cb.report().unwrap();
        println!(
            "codebook: k = 256 on {} descriptors in {:.2} s ({} iterations, converged {}, inertia {:.4e})",
            all.len() / 33,
            t.elapsed().as_secs_f64(),
            r.iterations,
            r.converged,
            r.inertia
        );
        let mut small = views[2].1.clone();
        small.truncate(500 * 33);
        views.push(("v5_learn0_obj2[..500]", small));
        for enc in ["hard-max", "hard-sum", "llc-max", "llc-sum"] {
            let e: Encoder = enc.parse().unwrap();
            for (name, rows) in &views {
                let mut best = f64::INFINITY;
                let reps = 200;
                let c0 = cpu_seconds();
                for _ in 0..reps {
                    let t = Instant::now();
                    std::hint::black_box(e.encode(&cb, rows).unwrap());
                    best = best.min(t.elapsed().as_secs_f64());
                }
                let cpu = (cpu_seconds() - c0) / reps as f64;
                let n = rows.len() / 33;
                println!(
                    "{enc:<9} {name:<22} {n:>5} descriptors: best wall {:>8.1} us, mean CPU {:>8.1} us per view ({:.3} us per descriptor)",
                    best * 1e6,
                    cpu * 1e6,
                    cpu * 1e6 / n as f64
                );
            }
        }
    });
}
