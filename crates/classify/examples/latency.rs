//! Time prediction with a saved model (used by `bench/classify/run.py`).
//!
//! usage: latency MODEL FEATURES.csv [REPEATS]
//! Prints one JSON line: median and 90th-percentile wall time of one single-row prediction by
//! the model's method (`median_s`, `p90_s`), of one single-row `predict_summary` with the
//! plug-in rule (`summary_median_s`), the per-view time of one batched call over all rows
//! (`batch_per_view_s`, CPU seconds), the same with the `f32` prediction stack, and the largest differences
//! of the `f32` path from the `f64` one (probabilities by the model's method, latent variance).

use gpsort_classify::{
    Classifier, Dataset, Mat, Model, Par, PredictPrecision, ProbabilityMethod, SavedModel,
};
use std::path::Path;
use std::time::Instant;

/// User + system CPU seconds of this process, from /proc/self/stat (Linux; 10 ms ticks).
fn cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let after = stat.rsplit(')').next().unwrap_or("");
    let f: Vec<&str> = after.split_whitespace().collect();
    let ticks = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    (ticks(11) + ticks(12)) / 100.0
}

fn median_p90(mut t: Vec<f64>) -> (f64, f64) {
    t.sort_by(f64::total_cmp);
    (t[t.len() / 2], t[t.len() * 9 / 10])
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    if args.len() < 3 {
        return Err("usage: latency MODEL FEATURES.csv [REPEATS]".into());
    }
    let t = Instant::now();
    let saved = SavedModel::load(Path::new(&args[1]), Par::Seq)?;
    let load_s = t.elapsed().as_secs_f64();
    let data = Dataset::read(Path::new(&args[2]))?;
    let repeats: usize = args.get(3).map_or(Ok(200), |s| s.parse())?;
    let row = |i: usize| Mat::from_fn(1, data.x.ncols(), |_, j| data.x[(i % data.x.nrows(), j)]);
    let time_one = |f: &dyn Fn(&Mat<f64>)| {
        let v: Vec<f64> = (0..repeats)
            .map(|r| {
                let x = row(r);
                let t = Instant::now();
                f(&x);
                t.elapsed().as_secs_f64()
            })
            .collect();
        median_p90(v)
    };
    let (median, p90) = time_one(&|x| {
        let p = saved.model.predict_proba(x.as_ref()).expect("predict");
        assert_eq!(p.nrows(), 1);
    });
    let mut out = format!(
        "{{\"load_s\": {load_s:e}, \"median_s\": {median:e}, \"p90_s\": {p90:e}, \"repeats\": {repeats}"
    );
    if let Model::Gp(gp) = saved.model {
        let method = gp.method;
        let m = data.x.nrows();
        let (s_med, _) = time_one(&|x| {
            gp.predict_summary(x.as_ref(), ProbabilityMethod::PlugIn)
                .expect("summary");
        });
        let (full_med, _) = time_one(&|x| {
            gp.predict(x.as_ref(), method).expect("predict");
        });
        // Batches are timed in CPU seconds (a busy machine preempts a long call; the
        // single-view medians above are robust to that, one batch is not).
        let c = cpu_seconds();
        let p64 = gp.predict(data.x.as_ref(), method)?;
        let batch = (cpu_seconds() - c) / m as f64;
        let c = cpu_seconds();
        let s64 = gp.predict_summary(data.x.as_ref(), ProbabilityMethod::PlugIn)?;
        let batch_summary = (cpu_seconds() - c) / m as f64;
        let gp32 = gp.with_predict_precision(PredictPrecision::F32);
        let (full32_med, _) = time_one(&|x| {
            gp32.predict(x.as_ref(), method).expect("predict");
        });
        let c = cpu_seconds();
        let p32 = gp32.predict(data.x.as_ref(), method)?;
        let batch32 = (cpu_seconds() - c) / m as f64;
        let dp = (0..m)
            .flat_map(|j| (0..p64.proba.ncols()).map(move |k| (j, k)))
            .map(|(j, k)| (p64.proba[(j, k)] - p32.proba[(j, k)]).abs())
            .fold(0.0, f64::max);
        let dv = (0..m)
            .map(|j| {
                (p64.latent_var[j] - p32.latent_var[j]).abs() / p64.latent_var[j].abs().max(1e-300)
            })
            .fold(0.0, f64::max);
        let ds = (0..m)
            .map(|j| {
                (p64.latent_var[j] - s64.latent_var[j]).abs() / p64.latent_var[j].abs().max(1e-300)
            })
            .fold(0.0, f64::max);
        out += &format!(
            ", \"n\": {}, \"method\": \"{method:?}\", \"full_median_s\": {full_med:e}, \"summary_median_s\": {s_med:e}, \
             \"batch_per_view_s\": {batch:e}, \"batch_summary_per_view_s\": {batch_summary:e}, \
             \"f32_full_median_s\": {full32_med:e}, \"f32_batch_per_view_s\": {batch32:e}, \
             \"f32_max_abs_dproba\": {dp:e}, \"f32_max_rel_dvar\": {dv:e}, \"summary_max_rel_dvar\": {ds:e}",
            gp32.train_x().nrows()
        );
    }
    println!("{out}}}");
    Ok(())
}
