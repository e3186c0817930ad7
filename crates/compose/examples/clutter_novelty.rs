//! Development experiment (issue 17, "unknown" in clutter): the novelty threshold is calibrated
//! on isolated turntable views, but a real table shows objects half hidden by others, leaning
//! and lying. How often does the demo's novelty model call an in-class object of a scene
//! unknown, and how often an out-of-class one? Simulated training data throughout, each object
//! held out as the calibration holds a view out (`study::scene_novelty`): in-class objects of
//! scenes of training instances without the training codes of their instance's fold,
//! distractors lying among training instances in scenes of their own without those of their
//! kind's fold. Objects standing clear of every other segment and objects touching one are
//! counted apart.
//!
//! ```text
//! cargo run --release -p gpsort-compose --example clutter_novelty -- [--full] [--uncluttered] [--scenes N] [--dump FILE.json]
//! ```
//!
//! Scenes are the study's cluttered heaps of 14 objects, or with `--uncluttered` 9 objects
//! apart; N scenes of each kind (default: the policies' calibration scenes). `--dump` writes
//! every code with its category, instance, fold and (for scene objects) clearance, for trying
//! calibrations outside gpsort.

use std::path::PathBuf;

use gpsort_compose::calibrate::{SceneView, instance_folds};
use gpsort_compose::pipeline::Describer;
use gpsort_compose::progress::Quiet;
use gpsort_compose::study::{
    self, CALIBRATION_FOLDS, SceneObject, StudyConfig, UnknownCounts, code_rows,
};
use gpsort_compose::training;

type Res<T> = Result<T, Box<dyn std::error::Error + Send + Sync>>;

/// "a/b = x%".
fn share(a: usize, b: usize) -> String {
    format!("{a}/{b} = {:.1}%", 100.0 * a as f64 / b.max(1) as f64)
}

fn counts_line(name: &str, c: &UnknownCounts) -> String {
    format!(
        "  {name}: in-class unknown {}, distractors unknown {}",
        share(c.in_class_unknown, c.in_class),
        share(c.distractors_unknown, c.distractors)
    )
}

fn main() -> Res<()> {
    let args: Vec<String> = std::env::args().collect();
    let value = |flag: &str| {
        args.iter()
            .skip_while(|a| *a != flag)
            .nth(1)
            .map(String::as_str)
    };
    let full = args.iter().any(|a| a == "--full");
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data");
    let cfg = StudyConfig::new(!full, 2016, Some(root.join("meshes")));
    let condition = if args.iter().any(|a| a == "--uncluttered") {
        &study::CONDITIONS[0]
    } else {
        &study::CONDITIONS[1]
    };
    let scenes = value("--scenes").map_or(Ok(study::calibration_scenes(cfg.quick)), str::parse)?;
    let set = study::object_set(&cfg)?;
    println!(
        "{} mode, seed {}: {} known instances, {} distractors; {scenes} + {scenes} {} scenes",
        if cfg.quick { "quick" } else { "full" },
        cfg.seed,
        set.known.len(),
        set.distractors.len(),
        condition.name
    );
    let mut views = study::describe(&cfg, &set, &Quiet)?;
    let codebook = cfg.learn_codebook(&views.train, cfg.codebook_k)?;
    // "Unknown" is calibrated on the views of objects alone (the heap views follow them).
    views.train.truncate(study::turntable_len(&views.train)?);
    let shape = views.descriptors.shape;
    let xtr = training::codes(&views.train, &codebook, cfg.encoder, shape)?;
    let xd = training::codes(&views.distractors, &codebook, cfg.encoder, shape)?;
    let model = study::novelty_model(&xtr, &views.train, &xd, &views.distractors, shape)?;
    let describer = Describer {
        spec: views.descriptors.clone(),
        codebook: codebook.clone(),
        encoder: cfg.encoder,
        novelty: None,
    };
    let in_class = study::scene_views(condition, &set.known, &describer, scenes, cfg.seed)?;
    let distractors = study::distractors_in_scenes(condition, &set, &describer, scenes, cfg.seed)?;
    let sc = study::scene_novelty(
        &model,
        &views.train,
        &views.distractors,
        &in_class,
        &distractors,
    )?;
    let c = &model.calibration;
    println!(
        "novelty model: k {}, shape weight {:?}, threshold {:.3}",
        model.k,
        model.shape.map(|w| w.weight),
        model.threshold
    );
    println!(
        "  turntable views (the calibration's held-out folds): in-class unknown {}, distractors unknown {}; AUROC {:.3}",
        share(c.in_class_unknown, c.in_class),
        share(c.distractors_unknown, c.distractors),
        c.auroc
    );
    println!(
        "scene objects held out: AUROC {:.3}\n{}\n{}",
        sc.auroc,
        counts_line("standing clear", &sc.clear),
        counts_line("touching another", &sc.touching)
    );

    if let Some(path) = value("--dump") {
        let fold = instance_folds(&views.train, CALIBRATION_FOLDS);
        let dfold = study::distractor_folds(&views.distractors);
        let view = |v: &training::ViewDescriptors, c: &Vec<f32>, f: usize| {
            serde_json::json!({"class": v.category, "instance": v.instance, "fold": f,
                "view": v.view, "code": c})
        };
        let scene_view = |o: &SceneView| {
            serde_json::json!({"truth": o.truth, "instance": o.instance,
                "clearance": o.clearance, "code": o.code})
        };
        let scene_object = |o: &SceneObject| {
            serde_json::json!({"class": o.category, "instance": o.instance,
                "clearance": o.clearance, "code": o.code})
        };
        let out = serde_json::json!({
            "k": model.k,
            "shape": model.shape.map(|w| (w.from, w.weight)),
            "threshold": model.threshold,
            "train": views.train.iter().zip(&code_rows(&xtr)).zip(&fold).map(|((v, c), &f)| view(v, c, f)).collect::<Vec<_>>(),
            "distractors": views.distractors.iter().zip(&code_rows(&xd)).zip(&dfold).map(|((v, c), &f)| view(v, c, f)).collect::<Vec<_>>(),
            "scene_in_class": in_class.iter().map(scene_view).collect::<Vec<_>>(),
            "scene_distractors": distractors.iter().map(scene_object).collect::<Vec<_>>(),
        });
        std::fs::write(path, serde_json::to_vec(&out)?)?;
        println!("wrote {path}");
    }
    Ok(())
}
