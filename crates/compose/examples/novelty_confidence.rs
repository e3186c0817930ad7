//! Development experiment (issue 17, "unknown"): does adding the GP's doubt (one minus its
//! largest class probability) to the distance score separate distractors from in-class views
//! better than the distance alone? Held out as the calibration holds out (in-class views by
//! instance fold, distractors by kind; the GP's probabilities from the fold models), for each
//! weight of `study::CONFIDENCE_WEIGHTS`: AUROC, and distractor views caught at the
//! calibration's cap of 5% in-class views called unknown.
//!
//! ```text
//! cargo run --release -p gpsort-compose --example novelty_confidence -- [--full]
//! ```

mod common;

use std::path::PathBuf;

type Res<T> = Result<T, Box<dyn std::error::Error + Send + Sync>>;

fn main() -> Res<()> {
    let full = std::env::args().any(|a| a == "--full");
    let data = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data");
    let (_, _, run) = common::demo_run(full, "gpsort-novelty-confidence", &data)?;
    let m = &run.trained.novelty_methods;
    let distractors = run.novelty().calibration.distractors;
    println!(
        "held out: distance AUROC {:.3}, GP doubt alone {:.3}",
        m.distance, m.gp_confidence
    );
    for (l, auroc, caught) in &m.with_confidence {
        println!(
            "  distance + {l} × doubt: AUROC {auroc:.3}, distractors unknown {caught}/{distractors}"
        );
    }
    println!("GP τ {:.3}; {}", run.policies().gp.tau, run.real);
    Ok(())
}
