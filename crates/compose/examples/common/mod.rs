//! What the development experiments share: the line naming the study they run, a trained
//! bundle saved where it can be looked at, and the real views of `data/real/objects`
//! recognised with it, in one line.

use std::path::Path;

use gpsort_compose::bundle::Bundle;
use gpsort_compose::progress::Quiet;
use gpsort_compose::study::{self, ObjectSet, StudyConfig};

type Res<T> = Result<T, Box<dyn std::error::Error + Send + Sync>>;

/// The line an experiment opens with: mode, seed and the object set's sizes.
pub fn print_study(cfg: &StudyConfig, set: &ObjectSet) {
    println!(
        "{} mode, seed {}: {} known, {} unseen instances, {} distractors",
        if cfg.quick { "quick" } else { "full" },
        cfg.seed,
        set.known.len(),
        set.unknown.len(),
        set.distractors.len()
    );
}

/// Save `bundle` under the temporary directory as `name` and recognise the real views under
/// `data` (the repository's `data/`) with its GP; the line the experiments print ("real
/// in-class right …, top …, unknown …; out-of-class unknown … | model DIR").
pub fn save_and_recognise_real(bundle: &Bundle, name: &str, data: &Path, seed: u64) -> Res<String> {
    let dir = std::env::temp_dir().join(name);
    study::save_bundle(bundle, &dir)?;
    let real = gpsort_compose::real::recognise(
        &data.join("real/objects"),
        bundle,
        &bundle.gp,
        2000,
        seed,
        &Quiet,
    )?;
    let card = &real.card;
    let out = card
        .out_of_class
        .as_ref()
        .map_or(f64::NAN, |o| o.called_unknown.mean);
    Ok(format!(
        "real in-class right {:.2}, top {:.2}, unknown {:.2}; out-of-class unknown {out:.2} | model {}",
        card.in_class.accuracy.mean,
        card.in_class.top_class_accuracy.mean,
        card.in_class.unknown_rate.mean,
        dir.display()
    ))
}
