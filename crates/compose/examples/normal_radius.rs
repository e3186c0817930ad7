//! Development experiment (issue 17, the sim-to-real gap of the codes): train the study's
//! model with normals estimated over other radii (the paper's: FPFH radius / 2.5 = 1 cm; the
//! study's since 24 Dec: 2 cm) and compare, per radius, what can be chosen on — the held-out figures of the training data
//! (the GP's held-out accuracy on instance folds, the novelty AUROC with distractors held out by
//! kind) — and, beside them for information only, the simulated unseen-instance accuracy and
//! the real views of `data/real/objects`.
//!
//! ```text
//! cargo run --release -p gpsort-compose --example normal_radius -- [--full] [--fpfh CM] [RADII_CM…]
//! ```
//!
//! `--fpfh` sets the FPFH radius too (default: the study's).

use std::path::PathBuf;

mod common;

use gpsort_compose::progress::Quiet;
use gpsort_compose::study::{self, StudyConfig};

type Res<T> = Result<T, Box<dyn std::error::Error + Send + Sync>>;

fn main() -> Res<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let full = args.iter().any(|a| a == "--full");
    let fpfh_cm = args
        .iter()
        .position(|a| a == "--fpfh")
        .map(|i| -> Res<f64> {
            Ok(args
                .get(i + 1)
                .ok_or("--fpfh needs a radius in cm")?
                .parse::<f64>()?)
        })
        .transpose()?;
    let radii: Vec<f64> = args
        .iter()
        .enumerate()
        .filter(|(i, a)| !a.starts_with("--") && (*i == 0 || args[i - 1] != "--fpfh"))
        .map(|(_, a)| a)
        .map(|a| a.parse::<f64>().map(|cm| cm / 100.0))
        .collect::<Result<_, _>>()?;
    let radii = if radii.is_empty() {
        vec![0.01, 0.015, 0.02]
    } else {
        radii
    };
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data");
    let mut cfg = StudyConfig::new(!full, 2016, Some(root.join("meshes")));
    if let Some(cm) = fpfh_cm {
        cfg.fpfh_radius = cm / 100.0;
    }
    let set = study::object_set(&cfg)?;
    common::print_study(&cfg, &set);
    for r in radii {
        cfg.normal_radius = r;
        let views = study::describe(&cfg, &set, &Quiet)?;
        let run = common::Run::of_study(
            &cfg,
            &set,
            &views,
            &format!(
                "gpsort-normal-radius-{}-fpfh-{}",
                (r * 1000.0) as u32,
                (cfg.fpfh_radius * 1000.0) as u32
            ),
            &root,
        )?;
        let (n, cal, real) = (run.novelty(), run.policies(), &run.real);
        println!(
            "FPFH {:.1} cm, normals {:.1} cm | choose on: GP held-out accuracy {:.3} (objects of cluttered training scenes), {:.3} (turntable views), novelty AUROC {:.3} ({:?}) | \
             info: sim unseen acc {:.3}; {real}",
            cfg.fpfh_radius * 100.0,
            r * 100.0,
            cal.gp.heldout_accuracy,
            cal.gp.turntable_accuracy.unwrap_or(f64::NAN),
            n.calibration.auroc,
            n.method,
            run.trained.gp.accuracy.mean,
        );
    }
    Ok(())
}
