//! Time predicting one view at a time with a saved model (used by `bench/classify/run.py`).
//!
//! usage: latency MODEL FEATURES.csv [REPEATS]
//! Prints the median and 90th-percentile wall time of one single-row prediction (latent
//! moments plus probabilities by the model's method).

use gpsort_classify::{Classifier, Dataset, Mat, Par, SavedModel};
use std::path::Path;
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    if args.len() < 3 {
        return Err("usage: latency MODEL FEATURES.csv [REPEATS]".into());
    }
    let saved = SavedModel::load(Path::new(&args[1]), Par::Seq)?;
    let data = Dataset::read(Path::new(&args[2]))?;
    let repeats: usize = args.get(3).map_or(Ok(200), |s| s.parse())?;
    let mut times = Vec::with_capacity(repeats);
    for r in 0..repeats {
        let i = r % data.x.nrows();
        let row = Mat::from_fn(1, data.x.ncols(), |_, j| data.x[(i, j)]);
        let t = Instant::now();
        let p = saved.model.predict_proba(row.as_ref())?;
        times.push(t.elapsed().as_secs_f64());
        assert!(p.nrows() == 1);
    }
    times.sort_by(f64::total_cmp);
    println!(
        "{{\"median_s\": {:e}, \"p90_s\": {:e}, \"repeats\": {repeats}}}",
        times[repeats / 2],
        times[repeats * 9 / 10]
    );
    Ok(())
}
