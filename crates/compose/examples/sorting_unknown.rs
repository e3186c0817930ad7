//! Development experiment (issue 17): sorting a simulated table that also holds objects of no
//! class, as a real one does, with the policy binning what it calls unknown into the unknown bin
//! (`Policy::bin_unknown`, as `sort --live` does). The demo's model (seed 2016) sorts the unseen
//! instances together with distractors it never saw (fresh seeds, every kind), on the demo's
//! cluttered and uncluttered scene seeds, with the oracle hand. Correct: an in-class object in its
//! class bin, a distractor in the unknown bin. Simulated throughout.
//!
//! ```text
//! cargo run --release -p gpsort-compose --example sorting_unknown -- [--full] [--scenes N] [--validate]
//! ```

mod common;

use std::path::PathBuf;
use std::sync::Arc;

use gpsort_compose::progress::Quiet;
use gpsort_compose::study::{self, CONDITIONS};
use gpsort_sort::experiment::PolicyRuns;
use gpsort_world::{Hand, ObjectModel, distractors};

type Res<T> = Result<T, Box<dyn std::error::Error + Send + Sync>>;

/// Seed of the test distractors: apart from the study's calibration distractors.
const TEST_DISTRACTOR_SEED: u64 = 4_242;

/// "a/b = x%".
fn share(a: usize, b: usize) -> String {
    format!("{a}/{b} = {:.1}%", 100.0 * a as f64 / b.max(1) as f64)
}

/// In-class objects and distractors of every scene of `runs`: (in-class right, in-class,
/// distractors right, distractors, distractors given a class bin, in-class to the unknown bin).
fn tally(runs: &PolicyRuns) -> [usize; 6] {
    let mut t = [0; 6];
    for (objects, outcome) in runs.objects.iter().zip(&runs.outcomes) {
        for o in objects {
            match o.truth {
                Some(_) => {
                    t[0] += usize::from(o.correct);
                    t[1] += 1;
                }
                None => {
                    t[2] += usize::from(o.correct);
                    t[3] += 1;
                }
            }
        }
        // The in-class objects sent to the unknown bin are the unknown bin's entries that are
        // not distractors (a distractor is right only there).
        let distractors_right = objects
            .iter()
            .filter(|o| o.truth.is_none() && o.correct)
            .count();
        t[5] += outcome.unknown.saturating_sub(distractors_right);
    }
    t[4] = t[3] - t[2];
    t
}

fn main() -> Res<()> {
    let args: Vec<String> = std::env::args().collect();
    let full = args.iter().any(|a| a == "--full");
    let data = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data");
    let (cfg, set, run) = common::demo_run(full, "gpsort-sorting-unknown", &data)?;
    let scenes: usize = args
        .iter()
        .skip_while(|a| *a != "--scenes")
        .nth(1)
        .map_or(Ok(if cfg.quick { 2 } else { 12 }), |n| n.parse())?;
    let bundle = &run.trained.bundle;
    let fresh: Vec<Arc<ObjectModel>> =
        distractors::generate_all(2 * distractors::Kind::ALL.len(), TEST_DISTRACTOR_SEED)?
            .into_iter()
            .map(Arc::new)
            .collect();
    // --validate: the training instances and the calibration's distractors, to choose on
    // (the model has seen the instances; the distractors' codes are not in its novelty model).
    let validate = args.iter().any(|a| a == "--validate");
    let (in_class, others) = if validate {
        (&set.known, &set.distractors)
    } else {
        (&set.unknown, &fresh)
    };
    let objects: Vec<Arc<ObjectModel>> = in_class.iter().chain(others).cloned().collect();
    println!(
        "{}: {} in-class instances and {} distractors; {scenes} scenes per condition; GP τ {:.3}, novelty threshold {:.3}; {}",
        if validate {
            "validation (training instances, calibration distractors)"
        } else {
            "test (unseen instances, fresh distractors)"
        },
        in_class.len(),
        others.len(),
        run.policies().gp.tau,
        run.novelty().threshold,
        run.real
    );
    let names = ["gp-ipm".to_string(), "isolate".to_string()];
    let mut policies = study::policies(
        &names,
        Some(&run.policies().gp),
        study::classes().names.len(),
    )?;
    for p in &mut policies {
        p.bin_unknown = true;
    }
    let seeds = study::scene_seeds(cfg.seed, scenes);
    for cond in &CONDITIONS {
        let runs = study::sorting(
            cond,
            &objects,
            &bundle.describer(),
            &bundle.gp,
            &policies,
            &seeds,
            &Hand::Oracle,
            cond.name,
            &Quiet,
        )?;
        for r in &runs {
            let [ir, i, dr, d, d_class, i_unknown] = tally(r);
            let actions: f64 = r.objects.iter().flatten().map(|o| o.actions).sum();
            println!(
                "{} {}: in-class right {}, to the unknown bin {i_unknown}; distractors to the unknown bin {}, given a class {d_class}; actions per object {:.2}",
                cond.name,
                r.policy,
                share(ir, i),
                share(dr, d),
                actions / (i + d).max(1) as f64
            );
        }
    }
    Ok(())
}
