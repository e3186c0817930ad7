//! Development experiment (issue 17, the sim-to-real gap of the codes): train the study's
//! model once per Bag-of-Words encoder on the same described views and compare what can be
//! chosen on — the held-out figures of the training data (the GP's held-out accuracy on the
//! instance folds of the turntable views and on objects of cluttered training scenes, the
//! novelty AUROC with distractors held out by kind) — and, beside them for information only,
//! the simulated unseen-instance accuracy and the real views of `data/real/objects`.
//!
//! ```text
//! cargo run --release -p gpsort-compose --example encoder -- [--full] [--k WORDS] [ENCODER…]
//! ```

use std::path::PathBuf;

mod common;

use gpsort_compose::progress::Quiet;
use gpsort_compose::study::{self, StudyConfig};
use gpsort_features::Encoder;

type Res<T> = Result<T, Box<dyn std::error::Error + Send + Sync>>;

fn main() -> Res<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let full = args.iter().any(|a| a == "--full");
    let k_at = args.iter().position(|a| a == "--k");
    let mut encoders: Vec<Encoder> = args
        .iter()
        .enumerate()
        .filter(|&(i, a)| !a.starts_with("--") && Some(i) != k_at.map(|k| k + 1))
        .map(|(_, a)| a)
        .map(|a| a.parse())
        .collect::<Result<_, _>>()?;
    if encoders.is_empty() {
        encoders = vec![Encoder::HardMax, Encoder::HardSum, Encoder::HardSqrt];
    }
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data");
    let mut cfg = StudyConfig::new(!full, 2016, Some(root.join("meshes")));
    if let Some(i) = k_at {
        cfg.codebook_k = args.get(i + 1).ok_or("--k needs a number")?.parse()?;
    }
    let set = study::object_set(&cfg)?;
    common::print_study(&cfg, &set);
    let views = study::describe(&cfg, &set, &Quiet)?;
    for encoder in encoders {
        let run = common::Run::train(
            &cfg,
            &set,
            &views,
            encoder,
            cfg.codebook_k,
            &format!("gpsort-encoder-{encoder}-{}", cfg.codebook_k),
            &root,
        )?;
        let (n, cal, real) = (run.novelty(), run.policies(), &run.real);
        println!(
            "{encoder}, k {} | choose on: GP held-out accuracy turntable {:.3}, clutter {:.3}; novelty AUROC {:.3} ({:?}), \
             distractors unknown {}/{} | info: sim unseen acc {:.3}; {real}",
            cfg.codebook_k,
            cal.gp.turntable_accuracy.unwrap_or(f64::NAN),
            cal.gp.heldout_accuracy,
            n.calibration.auroc,
            n.method,
            n.calibration.distractors_unknown,
            n.calibration.distractors,
            run.trained.gp.accuracy.mean,
        );
    }
    Ok(())
}
