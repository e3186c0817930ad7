//! Time GP training on a feature CSV (used by `bench/classify/run.py` and `docs/classify.md`).
//!
//! usage: train_time TRAIN.csv [THREADS] [ALPHA,BETA]
//! With ALPHA,BETA: one Laplace fit at those hyper-parameters; without: the full fit with
//! hyper-parameter optimisation. Prints one JSON line: wall and CPU seconds (process user +
//! system time, all threads), evaluations, Newton steps, log q and the chosen α, β.

use gpsort_classify::{ClassMap, Dataset, GpClassifier, GpOptions};
use std::path::Path;
use std::time::Instant;

/// User + system CPU seconds of this process, from /proc/self/stat (Linux).
fn cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let after = stat.rsplit(')').next().unwrap_or("");
    let f: Vec<&str> = after.split_whitespace().collect();
    let ticks = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    // Fields 14 and 15 of stat (utime, stime) are 12 and 13 after the command name.
    (ticks(11) + ticks(12)) / 100.0
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    if args.len() < 2 {
        return Err("usage: train_time TRAIN.csv [THREADS] [ALPHA,BETA]".into());
    }
    let data = Dataset::read(Path::new(&args[1]))?;
    let threads: usize = args.get(2).map_or(Ok(1), |s| s.parse())?;
    let par = gpsort_classify::linalg::parallelism(threads);
    let classes = ClassMap::from_labels(&data.labels);
    let y = classes.indices(&data.labels, Path::new(&args[1]))?;
    let mut opts = GpOptions::default();
    // Solver knobs for measurements (defaults otherwise): TRAIN_TIME_DIRECT=1 factorises every
    // Newton step (the previous method), TRAIN_TIME_CG_TOL and TRAIN_TIME_CG_F32=1 tune CG.
    let env = |name: &str| std::env::var(name).ok();
    if env("TRAIN_TIME_DIRECT").is_some() {
        opts.newton.krylov = false;
    }
    if let Some(t) = env("TRAIN_TIME_CG_TOL") {
        opts.newton.cg_tol = t.parse()?;
    }
    if let Some(v) = env("TRAIN_TIME_CG_F32") {
        opts.newton.cg_f32 = v == "1";
    }
    if let Some(h) = args.get(3) {
        let v: Vec<f64> = h.split(',').map(|s| s.parse()).collect::<Result<_, _>>()?;
        opts.theta = Some(v.iter().map(|x| x.ln()).collect());
    }
    let (t, c) = (Instant::now(), cpu_seconds());
    let verbose = std::env::var_os("TRAIN_TIME_VERBOSE").is_some();
    let (gp, report) = GpClassifier::fit_observed(
        data.x.as_ref(),
        &y,
        classes.names.len(),
        &opts,
        par,
        &mut |e| {
            if verbose {
                eprintln!(
                    "eval {:2} logq {:.6} alpha {:.4} beta {:.4} newton {} cpu {:.2}",
                    e.evaluation,
                    e.logq,
                    e.theta[0].exp(),
                    e.theta[1].exp(),
                    e.newton_steps,
                    cpu_seconds()
                );
            }
        },
    )?;
    let (wall, cpu) = (t.elapsed().as_secs_f64(), cpu_seconds() - c);
    let th = &gp.kernel().theta;
    println!(
        "{{\"n\": {}, \"threads\": {threads}, \"wall_s\": {wall:.3}, \"cpu_s\": {cpu:.2}, \
         \"evaluations\": {}, \"newton_steps\": {}, \"final_newton_steps\": {}, \"logq\": {:.6}, \
         \"alpha\": {:.6}, \"beta\": {:.6}, \"message\": \"{}\"}}",
        data.x.nrows(),
        report.evaluations,
        report.newton_steps,
        gp.newton_steps(),
        gp.logq(),
        th[0].exp(),
        th[1].exp(),
        report.message
    );
    Ok(())
}
