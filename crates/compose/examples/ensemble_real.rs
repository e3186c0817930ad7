//! Development measurement: do models of the same recipe trained with different seeds, averaged,
//! call the real objects better than each alone? Each model describes and classifies every
//! labelled object of the real mOSD scenes (the segment holding most of its points, each model
//! segmenting with the default parameters) and every view of `data/real/objects`; the average
//! of their class probabilities and of their novelty figures (multiples of each model's own
//! threshold) makes the ensemble's call, by the rule of one model (above 1: unknown; else the
//! most probable class). One line per model and one for the ensemble, each with the novelty
//! AUROC (out-of-class against in-class objects, any threshold). The counts are simpler
//! than `gpsort eval`'s: an object's segment is the one holding most of its points even when
//! it holds a neighbour too (eval counts a merged object as missed), an object some model
//! leaves undescribed is left out (the line says how many), and real views are counted one by
//! one, not per instance.
//!
//! ```text
//! cargo run --release -p gpsort-compose --example ensemble_real -- SCENE_DIR CATEGORIES MODEL…
//! ```

use std::path::PathBuf;

mod common;

use gpsort_compose::bundle::Bundle;
use gpsort_compose::labelled;
use gpsort_compose::pieces::TrueCategories;
use gpsort_compose::pipeline::{Describer, ViewClassifier, describe_scene};
use gpsort_compose::study::MIN_OBJECT_POINTS;

type Res<T> = Result<T, Box<dyn std::error::Error + Send + Sync>>;

/// One model's call on one object: class probabilities and novelty.
type Call = (Vec<f64>, f64);

/// Count `call` of an object of category `truth` (the model's `classes`) in `tally`.
fn tally(t: &mut common::Tally, truth: &str, classes: &[String], (proba, novelty): &Call) {
    let best = (0..proba.len()).max_by(|&a, &b| proba[a].total_cmp(&proba[b]));
    t.add(
        classes.iter().any(|c| c == truth),
        *novelty > 1.0,
        best.is_some_and(|b| classes[b] == truth),
        Some(*novelty),
    );
}

fn call(describer: &Describer, bundle: &Bundle, code: &[f32]) -> Res<Call> {
    let belief = bundle.gp.classify(code)?;
    Ok((belief.proba, describer.novelty(code)?.unwrap_or(0.0)))
}

fn mean(calls: &[Call]) -> Call {
    let n = calls.len() as f64;
    let mut proba = vec![0.0; calls[0].0.len()];
    for (p, _) in calls {
        for (a, b) in proba.iter_mut().zip(p) {
            *a += b / n;
        }
    }
    (proba, calls.iter().map(|c| c.1).sum::<f64>() / n)
}

fn main() -> Res<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [dir, categories, models @ ..] = args.as_slice() else {
        return Err("usage: ensemble_real SCENE_DIR CATEGORIES MODEL…".into());
    };
    if models.is_empty() {
        return Err("usage: ensemble_real SCENE_DIR CATEGORIES MODEL… (at least one model)".into());
    }
    let bundles: Vec<Bundle> = models
        .iter()
        .map(|m| Bundle::load(&PathBuf::from(m)))
        .collect::<Result<_, _>>()?;
    let describers: Vec<Describer> = bundles.iter().map(Bundle::describer).collect();
    let classes = bundles[0].gp.classes.names.clone();
    if bundles.iter().any(|b| b.gp.classes.names != classes) {
        return Err(
            "the models' classes differ (names or order): their probabilities cannot be averaged"
                .into(),
        );
    }
    let mut left_out = 0usize;
    // Per object: (truth, one call per model).
    let mut objects: Vec<(String, Vec<Call>)> = Vec::new();
    let cats = TrueCategories::read(&PathBuf::from(categories))?;
    common::for_each_labelled_scene(
        dir,
        &cats,
        |_| true,
        |scene| {
            let described: Vec<_> = describers
                .iter()
                .map(|d| {
                    describe_scene(
                        &scene.cloud,
                        &gpsort_segment::Params::default(),
                        d,
                        MIN_OBJECT_POINTS,
                    )
                })
                .collect::<Result<_, _>>()?;
            for (&object, category) in scene.objects {
                let mut calls = Vec::new();
                for (m, (_, objs)) in described.iter().enumerate() {
                    let best = common::segment_holding(objs, &scene.truth, object);
                    if let Some(code) = best.and_then(|o| o.code.as_ref()) {
                        calls.push(call(&describers[m], &bundles[m], code)?);
                    }
                }
                if calls.len() == bundles.len() {
                    objects.push((category.clone(), calls));
                } else {
                    left_out += 1;
                }
            }
            Ok(())
        },
    )?;
    let real = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/real/objects");
    let listing = labelled::list(&real)?;
    let mut views: Vec<(String, Vec<Call>)> = Vec::new();
    for v in &listing.views {
        let o = match labelled::load(v) {
            Ok(o) => o,
            Err(e) => {
                eprintln!("skipped a real view: {e}");
                continue;
            }
        };
        let calls = describers
            .iter()
            .zip(&bundles)
            .map(|(d, b)| call(d, b, &d.code_on(&o.cloud, Some(&o.table))?))
            .collect::<Res<Vec<_>>>()?;
        views.push((v.category.clone(), calls));
    }
    println!(
        "mOSD: {} labelled objects, {left_out} left out (undescribed by a model)",
        objects.len()
    );
    for (name, set) in [("mOSD", &objects), ("data/real", &views)] {
        for (m, model) in models.iter().enumerate() {
            let mut t = common::Tally::default();
            for (truth, calls) in set {
                tally(&mut t, truth, &classes, &calls[m]);
            }
            println!("{name} {model}: {}", t.line());
        }
        let mut t = common::Tally::default();
        for (truth, calls) in set {
            tally(&mut t, truth, &classes, &mean(calls));
        }
        println!("{name} ensemble of {}: {}", models.len(), t.line());
    }
    Ok(())
}
