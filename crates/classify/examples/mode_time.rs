//! Time Laplace mode finding at fixed hyper-parameters, inexact-Newton (CG) against the
//! factorised path, and print how far apart their modes, log q and gradients are.
//!
//! usage: mode_time TRAIN.csv THREADS ALPHA,BETA [CG_TOL] [f32] [nodirect]

use gpsort_classify::kernel::RbfKernel;
use gpsort_classify::laplace::{LaplaceMode, NewtonOptions, find_mode, gradient};
use gpsort_classify::{ClassMap, Dataset};
use std::path::Path;
use std::time::Instant;

/// User + system CPU seconds of this process (Linux /proc/self/stat).
fn cpu() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let f: Vec<&str> = stat
        .rsplit(')')
        .next()
        .unwrap_or("")
        .split_whitespace()
        .collect();
    let t = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    (t(11) + t(12)) / 100.0
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    tracing_subscriber::fmt()
        .with_env_filter(tracing_subscriber::EnvFilter::from_default_env())
        .with_writer(std::io::stderr)
        .init();
    let args: Vec<String> = std::env::args().collect();
    if args.len() < 4 {
        return Err(
            "usage: mode_time TRAIN.csv THREADS ALPHA,BETA [CG_TOL] [f32] [nodirect]".into(),
        );
    }
    let data = Dataset::read(Path::new(&args[1]))?;
    let threads: usize = args[2].parse()?;
    let par = gpsort_classify::linalg::parallelism(threads);
    let h: Vec<f64> = args[3]
        .split(',')
        .map(|s| s.parse())
        .collect::<Result<_, _>>()?;
    let classes = ClassMap::from_labels(&data.labels);
    let y = classes.indices(&data.labels, Path::new(&args[1]))?;
    let c = classes.names.len();
    let kern = RbfKernel::isotropic(h[0], h[1]);
    let (t, c0) = (Instant::now(), cpu());
    let k = kern.gram(data.x.as_ref(), par);
    println!(
        "gram {:.3} s wall, {:.2} s cpu",
        t.elapsed().as_secs_f64(),
        cpu() - c0
    );
    let mut opts = NewtonOptions {
        par,
        ..Default::default()
    };
    if let Some(v) = args.get(4) {
        opts.cg_tol = v.parse()?;
    }
    opts.cg_f32 = args.iter().any(|a| a == "f32");
    if let Ok(v) = std::env::var("MODE_TIME_TOL_F") {
        opts.tol_f = v.parse()?;
    }
    let run = |o: &NewtonOptions, what: &str| -> Result<LaplaceMode, Box<dyn std::error::Error>> {
        let (t, c0) = (Instant::now(), cpu());
        let m = find_mode(k.as_ref(), &y, c, None, o)?;
        println!(
            "{what}: {:.3} s wall, {:.2} s cpu, steps {}, factorisations {}, cg products {}, logq {:.10}",
            t.elapsed().as_secs_f64(),
            cpu() - c0,
            m.iterations,
            m.factorisations,
            m.cg_products,
            m.logq
        );
        Ok(m)
    };
    let mut fast = run(&opts, "krylov")?;
    if args.iter().any(|a| a == "nodirect") {
        // What the fit does next: lay the factors out for prediction.
        let t = Instant::now();
        let factors = fast.factors.take().ok_or("no factors")?;
        let pred = gpsort_classify::predictor::PredictiveFactors::new(
            factors,
            gpsort_classify::PredictPrecision::default(),
        );
        println!("prediction factors {:.3} s", t.elapsed().as_secs_f64());
        drop(pred);
        return Ok(());
    }
    let mut direct = run(
        &NewtonOptions {
            krylov: false,
            ..opts
        },
        "direct",
    )?;
    let df = (0..c)
        .flat_map(|j| (0..k.nrows()).map(move |i| (i, j)))
        .map(|(i, j)| (fast.f[(i, j)] - direct.f[(i, j)]).abs())
        .fold(0.0, f64::max);
    let t = Instant::now();
    let g1 = gradient(data.x.as_ref(), &kern, k.as_ref(), &mut fast, par)?;
    println!("gradient {:.3} s", t.elapsed().as_secs_f64());
    let g2 = gradient(data.x.as_ref(), &kern, k.as_ref(), &mut direct, par)?;
    println!(
        "max|f diff| {df:.3e}, logq diff {:.3e}, gradient {g1:?} vs {g2:?}",
        fast.logq - direct.logq
    );
    Ok(())
}
