//! Development experiment (issue 17, shape variety per class): train the study's model with a
//! number of procedural instances per category (the study's: 6 full, 4 quick) and compare what
//! can be chosen on — the GP's held-out accuracy on the objects of the policies' cluttered
//! calibration scenes and on the turntable views (instance folds), the novelty AUROC and
//! detection with distractors held out by kind — and, for information only, the simulated
//! unseen-instance accuracy and the real views of `data/real/objects`. Each model is saved
//! (the line names where) for `gpsort eval segmentation … --categories`.
//!
//! More instances fill the space between the shapes a class can take (a juice box is a drink
//! carton or a grocery box from sugar to family-size cereal), at the cost of more training
//! views: the GP's fit grows as their cube. `COUNT/YAW_STEP` also sets the training
//! turntable's step (degrees; the study's is 20°), so that more instances can be had for as
//! many views. `--all` holds one instance per class out as unseen instead of 30 %, so that
//! nearly every instance (meshes included) trains, as a shipped model's would (its simulated
//! unseen figure is then over five instances: too few to read).
//!
//! ```text
//! cargo run --release -p gpsort-compose --example instances -- [--full] [--all] [--seed N] [COUNT[/YAW_STEP]…]
//! ```

use std::path::PathBuf;

mod common;

use gpsort_compose::progress::Quiet;
use gpsort_compose::study::{self, StudyConfig};

type Res<T> = Result<T, Box<dyn std::error::Error + Send + Sync>>;

fn main() -> Res<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let full = args.iter().any(|a| a == "--full");
    // One unseen instance per category held out for the simulated test (not 30 %): the rest train.
    let all = args.iter().any(|a| a == "--all");
    let mut seed = 2016u64;
    let mut runs: Vec<(usize, Option<f32>)> = Vec::new();
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--full" | "--all" => {}
            "--seed" => seed = it.next().ok_or("--seed needs a value")?.parse()?,
            flag if flag.starts_with("--") => return Err(format!("unknown flag {flag}").into()),
            run => runs.push(match run.split_once('/') {
                Some((n, step)) => {
                    let step: f32 = step.parse()?;
                    if !(step > 0.0 && step <= 360.0) {
                        return Err(format!("{run}: the step must be in (0, 360] degrees").into());
                    }
                    (n.parse()?, Some(step))
                }
                None => (run.parse()?, None),
            }),
        }
    }
    if runs.is_empty() {
        return Err("usage: instances [--full] [--seed N] COUNT[/YAW_STEP]…".into());
    }
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data");
    for (n, step) in runs {
        let mut cfg = StudyConfig::new(!full, seed, Some(root.join("meshes")));
        cfg.per_category = n;
        if all {
            cfg.unknown_fraction = 1e-6;
        }
        if let Some(step) = step {
            cfg.yaw_step_deg = step;
        }
        let mode = if full { "full" } else { "quick" };
        let held = if all { "-all" } else { "" };
        let name = format!("{n}-{}-{seed}-{mode}{held}", cfg.yaw_step_deg);
        let set = study::object_set(&cfg)?;
        common::print_study(&cfg, &set);
        let start = std::time::Instant::now();
        let views = study::describe(&cfg, &set, &Quiet)?;
        let run = common::Run::of_study(
            &cfg,
            &set,
            &views,
            &format!("gpsort-instances-{name}"),
            &root,
        )?;
        println!(
            "instances {n}, turntable step {}°: {} training views in {:.0} s | {}",
            cfg.yaw_step_deg,
            views.train.len(),
            start.elapsed().as_secs_f64(),
            run.figures()
        );
    }
    Ok(())
}
