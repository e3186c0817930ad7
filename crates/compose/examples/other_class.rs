//! Development experiment (issue 17, "unknown"): instead of a novelty score beside the
//! classifier, an explicit sixth class "other" learnt by the GP from the simulated distractor
//! views; an object is unknown when "other" is its most probable class. Prints the simulated
//! unseen-instance figures and, beside them for information, what it calls each real view of
//! `data/real/objects`.
//!
//! ```text
//! cargo run --release -p gpsort-compose --example other_class
//! ```

use std::path::PathBuf;

use gpsort_classify::ClassMap;
use gpsort_compose::labelled;
use gpsort_compose::pipeline::{Describer, ViewClassifier};
use gpsort_compose::progress::Quiet;
use gpsort_compose::study::{self, StudyConfig};
use gpsort_compose::training;

type Res<T> = Result<T, Box<dyn std::error::Error + Send + Sync>>;

fn main() -> Res<()> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data");
    let quick = std::env::args().any(|a| a == "--quick");
    let cfg = StudyConfig::new(quick, 2016, Some(root.join("meshes")));
    let set = study::object_set(&cfg)?;
    let views = study::describe(&cfg, &set, &Quiet)?;
    let codebook = cfg.learn_codebook(&views.train, cfg.codebook_k)?;
    let mut names = study::classes().names;
    names.push("other".into());
    let names = ClassMap { names };
    let other = names.names.len() - 1;
    let train: Vec<_> = views
        .train
        .iter()
        .chain(&views.distractors)
        .cloned()
        .collect();
    let x = training::codes(&train, &codebook, cfg.encoder, cfg.shape)?;
    let y = training::labels(&train, &names)?;
    let t = std::time::Instant::now();
    let gp = training::fit_gp(&x, &y, &names, &cfg.gp_options())?;
    println!(
        "GP with an 'other' class: {} views ({} distractor), fitted in {:.1}s",
        train.len(),
        views.distractors.len(),
        t.elapsed().as_secs_f64()
    );
    let describer = Describer {
        spec: views.descriptors.clone(),
        codebook,
        encoder: cfg.encoder,
        novelty: None,
    };
    // Simulated unseen instances of the five classes.
    let xte = training::codes(&views.test, &describer.codebook, cfg.encoder, cfg.shape)?;
    let yte = training::labels(&views.test, &names)?;
    let (mut right, mut called_other) = (0, 0);
    for (i, &truth) in yte.iter().enumerate() {
        let row: Vec<f32> = (0..xte.ncols()).map(|j| xte[(i, j)] as f32).collect();
        let (best, _) = gp.classify(&row)?.best();
        right += usize::from(best == truth);
        called_other += usize::from(best == other);
    }
    println!(
        "simulated unseen instances: {right}/{} right, {called_other} called other",
        yte.len()
    );
    // The real views.
    let listing = labelled::list(&root.join("real/objects"))?;
    let (mut inc, mut inc_right, mut inc_other, mut out, mut out_other) = (0, 0, 0, 0, 0);
    for v in &listing.views {
        let o = labelled::load(v)?;
        let code = describer.code_on(&o.cloud, Some(&o.table))?;
        let b = gp.classify(&code)?;
        let (best, p) = b.best();
        println!(
            "{:<28} → {:<12} {:.2}  (other {:.2})",
            v.instance, names.names[best], p, b.proba[other]
        );
        if v.category == "other" {
            out += 1;
            out_other += usize::from(best == other);
        } else {
            inc += 1;
            inc_right += usize::from(names.names[best] == v.category);
            inc_other += usize::from(best == other);
        }
    }
    println!(
        "real: in-class right {inc_right}/{inc}, in-class called other {inc_other}/{inc}, \
         out-of-class called other {out_other}/{out}"
    );
    Ok(())
}
