//! LOO plug-in log-loss (from one fit, `gpsort_classify::loo`) against the held-out log-loss of
//! the plug-in rule, over a list of hyper-parameters: does the LOO estimate rank them as a test
//! set would? (docs/classify.md, session 6.)
//!
//! usage: loo_grid TRAIN.csv TEST.csv THREADS ALPHA,BETA [ALPHA,BETA …]
//! Prints one JSON line per (α, β): log q, LOO log-loss and error, test log-loss and error.

use gpsort_classify::kernel::RbfKernel;
use gpsort_classify::laplace::{NewtonOptions, find_mode, gradient_scaled, unit_scales};
use gpsort_classify::loo::loo_plugin;
use gpsort_classify::{ClassMap, Dataset, Mat};
use std::path::Path;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    if args.len() < 5 {
        return Err("usage: loo_grid TRAIN.csv TEST.csv THREADS ALPHA,BETA [ALPHA,BETA …]".into());
    }
    let train = Dataset::read(Path::new(&args[1]))?;
    let test = Dataset::read(Path::new(&args[2]))?;
    let threads: usize = args[3].parse()?;
    let par = gpsort_classify::linalg::parallelism(threads);
    let classes = ClassMap::from_labels(&train.labels);
    let y = classes.indices(&train.labels, Path::new(&args[1]))?;
    let yt = classes.indices(&test.labels, Path::new(&args[2]))?;
    let c = classes.names.len();
    let newton = NewtonOptions {
        par,
        ..Default::default()
    };
    for ab in &args[4..] {
        let v: Vec<f64> = ab.split(',').map(|s| s.parse()).collect::<Result<_, _>>()?;
        let kern = RbfKernel::isotropic(v[0], v[1]);
        let k = kern.gram(train.x.as_ref(), par);
        let mut mode = find_mode(k.as_ref(), &y, c, None, &newton)?;
        let g = gradient_scaled(
            train.x.as_ref(),
            &kern,
            k.as_ref(),
            &unit_scales(c),
            &mut mode,
            par,
        )?;
        drop(k);
        let loo = loo_plugin(mode.f.as_ref(), mode.pi.as_ref(), &y, &g.posterior_blocks)?;
        // Plug-in test predictions need only μ* = k*ᵀ â.
        let ks = kern.cross(train.x.as_ref(), test.x.as_ref(), par);
        let mut mu = Mat::<f64>::zeros(test.x.nrows(), c);
        gpsort_classify::linalg::gemm(
            mu.as_mut(),
            false,
            ks.transpose(),
            mode.a.as_ref(),
            1.0,
            par,
        );
        let (mut loss, mut wrong) = (0.0, 0);
        for j in 0..mu.nrows() {
            let row: Vec<f64> = (0..c).map(|q| mu[(j, q)]).collect();
            let p = gpsort_classify::likelihood::softmax(&row);
            loss -= p[yt[j]].max(f64::MIN_POSITIVE).ln();
            wrong += usize::from(gpsort_classify::metrics::argmax(&p) != yt[j]);
        }
        let m = mu.nrows() as f64;
        println!(
            "{{\"alpha\": {}, \"beta\": {}, \"logq\": {:.4}, \"loo_log_loss\": {:.5}, \"loo_error\": {:.4}, \
             \"test_log_loss\": {:.5}, \"test_error\": {:.4}, \"test_views\": {}}}",
            v[0],
            v[1],
            mode.logq,
            loo.log_loss,
            loo.error_rate,
            loss / m,
            wrong as f64 / m,
            mu.nrows()
        );
    }
    Ok(())
}
