//! `gpsort tune-unknown DIR --model MODEL --out TUNED [--max-unknown S]`: a copy of a model
//! whose "unknown" threshold is moved so that, on the user's own labelled views (the layout of
//! `gpsort learn` and `eval recognition`), at most a share `S` of the in-class objects are called
//! unknown.
//!
//! The demo's threshold is calibrated in simulation (at most 5 % of held-out simulated in-class
//! views unknown). Another camera puts real objects higher or lower against it; this applies the
//! same rule to views from that camera. Only the threshold moves (the codes, classifiers and
//! everything else are copied), by the smallest factor that meets the budget
//! (`gpsort_compose::novelty_trade::factor_for`), and the tuned model's `novelty.json` records
//! where it was tuned (`calibration.tuned`). Out-of-class views in the directory are not used
//! to choose; their figures are printed for information. Every figure printed is on the views
//! the threshold was chosen on: measure the tuned model on other captures before quoting it.

use std::path::{Path, PathBuf};

use anyhow::{Result, bail};
use gpsort_compose::bundle::Bundle;
use gpsort_compose::novelty::Tuning;
use gpsort_compose::novelty_trade::{self, ScoredView};
use gpsort_compose::real::recognise;
use gpsort_compose::scorecard::ViewOutcome;

use super::ClassifierArg;

/// Arguments of `gpsort tune-unknown`.
#[derive(clap::Args)]
pub struct Args {
    /// Labelled views from your camera: DIR/<category>/<instance>/<view> (as for `learn`).
    dir: PathBuf,
    /// The model to tune (`gpsort demo` or `gpsort learn`).
    #[arg(long)]
    model: PathBuf,
    /// Where to write the tuned copy (not the model's own directory).
    #[arg(long)]
    out: PathBuf,
    /// Largest share of in-class objects to leave unknown: a mean over instances of each
    /// instance's share of views (the demo's calibration uses 0.05 on simulated views).
    #[arg(long, default_value_t = 0.05)]
    max_unknown: f64,
    /// The up direction of the object clouds, in their own frame (0,0,1 for a z-up robot
    /// frame), where no frame.json in their directories says it; default: estimated per cloud.
    #[arg(long, value_name = "X,Y,Z", value_parser = super::input::parse_up, allow_hyphen_values = true)]
    up: Option<[f32; 3]>,
}

/// Whether two paths name one directory (the second need not exist yet).
fn same_dir(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    }
}

/// Run `gpsort tune-unknown`.
pub fn run(a: Args) -> Result<()> {
    if !(0.0..1.0).contains(&a.max_unknown) {
        bail!(
            "--max-unknown {}: give a share of in-class objects from 0 (none unknown) to below 1",
            a.max_unknown
        );
    }
    if a.out == a.model || same_dir(&a.out, &a.model) {
        bail!(
            "--out {}: write the tuned model elsewhere; the model it was tuned from stays as it was",
            a.out.display()
        );
    }
    let bundle = Bundle::load(&a.model)?;
    let Some(novelty) = bundle.novelty.as_ref() else {
        bail!(
            "{}: this model has no novelty threshold (it calls nothing unknown): nothing to tune",
            a.model.display()
        );
    };
    let threshold = novelty.threshold;
    let classifier = bundle.classifier(ClassifierArg::Gp.into());
    let r = recognise(&a.dir, a.up, &bundle, classifier, 0, 0, &super::Bars)?;
    for p in &r.problems {
        tracing::warn!("{p}");
    }
    let views: Vec<ScoredView> = r.views.iter().filter_map(ViewOutcome::scored).collect();
    let in_class: Vec<&ScoredView> = views.iter().filter(|v| v.in_class).collect();
    if in_class.is_empty() {
        bail!(
            "{}: no view of the model's classes ({}) to tune on",
            a.dir.display(),
            bundle.classes().join(", ")
        );
    }
    // Nudged up by a part in a billion: the view the factor is read off must stay known
    // when the tuned model divides by the moved threshold in another order.
    let factor = novelty_trade::factor_for(&views, a.max_unknown)
        .map(|f| f * (1.0 + 1e-9))
        .filter(|f| f.is_normal())
        .ok_or_else(|| {
            anyhow::anyhow!(
                "{}: the in-class views' novelty cannot place a threshold (every view scores 0)",
                a.dir.display()
            )
        })?;
    let mut instances: Vec<&str> = in_class.iter().map(|v| v.instance.as_str()).collect();
    instances.sort_unstable();
    instances.dedup();
    // A model tuned before keeps one record: the factor since the calibration, all tunings.
    let before = novelty.calibration.tuned.as_ref().map_or(1.0, |t| t.factor);
    let mut tuned = bundle.with_unknown_above(factor)?;
    if let Some(n) = tuned.novelty.as_mut() {
        std::sync::Arc::make_mut(n).calibration.tuned = Some(Tuning {
            dir: a.dir.display().to_string(),
            factor: before * factor,
            max_unknown: a.max_unknown,
            instances: instances.len(),
            views: in_class.len(),
        });
    }
    tuned.save(&a.out)?;
    let pct = |s: Option<f64>| s.map_or("—".to_string(), |s| format!("{:.1}%", 100.0 * s));
    println!(
        "tuned on {} views of {} in-class instances in {}: threshold × {factor:.3} ({threshold:.3} → {:.3})",
        in_class.len(),
        instances.len(),
        a.dir.display(),
        threshold * factor
    );
    println!(
        "  in-class unknown there: {} → {}; out-of-class unknown there: {} → {}",
        pct(novelty_trade::unknown_share(&views, true, 1.0)),
        pct(novelty_trade::unknown_share(&views, true, factor)),
        pct(novelty_trade::unknown_share(&views, false, 1.0)),
        pct(novelty_trade::unknown_share(&views, false, factor)),
    );
    println!(
        "  (on the views the threshold was chosen on: measure {} on other captures before quoting it)",
        a.out.display()
    );
    println!("wrote {}", a.out.display());
    Ok(())
}
