//! Realism of the simulated sensor against real scenes: the same measures on real mOSD clouds
//! (given on the command line) and on simulated scenes of a similar make-up, side by side.
//!
//! `cargo run --release -p gpsort-world --example realism -- /path/to/mosd/learn/*.pcd`

use std::sync::Arc;

use gpsort_world::realism::{DepthBin, Realism, measure};
use gpsort_world::{Arrangement, Category, ObjectModel, SceneSpec, World, procedural};

fn mean_bins(
    all: &[Realism],
    f: impl Fn(&Realism) -> &Vec<DepthBin>,
) -> Vec<(f32, f32, usize, f64)> {
    let n_bins = f(&all[0]).len();
    (0..n_bins)
        .map(|b| {
            let (mut n, mut s) = (0usize, 0f64);
            for r in all {
                let bin = f(r)[b];
                if bin.n > 0 {
                    n += bin.n;
                    s += bin.value * bin.n as f64;
                }
            }
            let bin = f(&all[0])[b];
            (
                bin.lo,
                bin.hi,
                n,
                if n > 0 { s / n as f64 } else { f64::NAN },
            )
        })
        .collect()
}

fn main() {
    let files: Vec<String> = std::env::args().skip(1).collect();
    let mut real = Vec::new();
    for f in &files {
        match gpsort_cloud::io::read(std::path::Path::new(f)) {
            Ok(c) => match measure(&c) {
                Some(m) => real.push(m),
                None => eprintln!("{f}: no labelled table"),
            },
            Err(e) => eprintln!("{e}"),
        }
    }
    // mOSD learn scenes: 2-4 boxes and cylinders about 0.6-0.8 m from the camera.
    let lib: Vec<Arc<ObjectModel>> = [
        Category::JuiceBox,
        Category::MilkCarton,
        Category::Bottle,
        Category::Mug,
    ]
    .iter()
    .flat_map(|&c| (0..4).map(move |k| procedural::generate(c, 100 + k).unwrap()))
    .map(Arc::new)
    .collect();
    let mut sim = Vec::new();
    for seed in 0..8u64 {
        let mut spec = SceneSpec {
            objects: 3,
            arrangement: Arrangement::Uncluttered,
            ..SceneSpec::default()
        };
        if let Ok(v) = std::env::var("EDGE_DROPOUT") {
            spec.noise.edge_dropout = v.parse().expect("a probability");
        }
        let (mut w, _) = World::new(spec, &lib, seed).expect("scene");
        let cam = w.default_camera();
        sim.push(measure(&w.observe(&cam).cloud).expect("labelled"));
    }
    println!(
        "realism: {} real scenes, {} simulated scenes",
        real.len(),
        sim.len()
    );
    let avg = |v: &[Realism], f: fn(&Realism) -> f64| {
        v.iter().map(f).sum::<f64>() / v.len().max(1) as f64
    };
    let row = |name: &str, r: f64, s: f64| {
        println!(
            "{name:<40} real {r:>10.4}  sim {s:>10.4}  sim/real {:>6.2}",
            s / r
        );
    };
    row(
        "invalid fraction on the table",
        avg(&real, |r| r.table_invalid),
        avg(&sim, |r| r.table_invalid),
    );
    row(
        "invalid fraction at object edges",
        avg(&real, |r| r.edge_invalid),
        avg(&sim, |r| r.edge_invalid),
    );
    if real.is_empty() {
        return;
    }
    println!("table-plane RMS residual (mm) by depth:");
    let (rr, ss) = (
        mean_bins(&real, |r| &r.table_residual),
        mean_bins(&sim, |r| &r.table_residual),
    );
    for (a, b) in rr.iter().zip(&ss) {
        println!(
            "  {:.1}-{:.1} m  real {:>7.2} (n {:>7})  sim {:>7.2} (n {:>7})  sim/real {:>5.2}",
            a.0,
            a.1,
            a.3 * 1e3,
            a.2,
            b.3 * 1e3,
            b.2,
            b.3 / a.3
        );
    }
    println!("object point density (neighbours within 1 cm) by depth:");
    let (rr, ss) = (
        mean_bins(&real, |r| &r.object_density),
        mean_bins(&sim, |r| &r.object_density),
    );
    for (a, b) in rr.iter().zip(&ss) {
        println!(
            "  {:.1}-{:.1} m  real {:>7.1} (n {:>7})  sim {:>7.1} (n {:>7})  sim/real {:>5.2}",
            a.0,
            a.1,
            a.3,
            a.2,
            b.3,
            b.2,
            b.3 / a.3
        );
    }
}
