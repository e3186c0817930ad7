//! Development experiment (issue 17, objects among others): train the study's model with the
//! whole segmented objects of a number of simulated heaps of the training instances added to
//! its turntable views (0: the turntable alone) and compare what can be chosen on — the GP's
//! held-out accuracy on the objects of the policies' cluttered calibration scenes (other
//! scenes than the training heaps) and on the training views, the novelty AUROC and detection
//! with distractors held out by kind — and, for information only, the simulated unseen-instance
//! accuracy (upright turntable views) and the real views of `data/real/objects`. Each model is
//! saved (the line names where) for `gpsort eval segmentation … --categories`.
//!
//! ```text
//! cargo run --release -p gpsort-compose --example heap_training -- [--full] [SCENES…]
//! ```

use std::path::PathBuf;

mod common;

use std::sync::Arc;

use gpsort_compose::calibrate::instance_folds;
use gpsort_compose::novelty::{self, NoveltyModel};
use gpsort_compose::pipeline::Describer;
use gpsort_compose::progress::Quiet;
use gpsort_compose::study::{self, CALIBRATION_FOLDS, CONDITIONS, StudyConfig, Trained, Views};
use gpsort_compose::training::{self, ViewDescriptors};

type Res<T> = Result<T, Box<dyn std::error::Error + Send + Sync>>;

fn main() -> Res<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let full = args.iter().any(|a| a == "--full");
    let mut counts: Vec<usize> = args
        .iter()
        .filter(|a| !a.starts_with("--"))
        .map(|a| a.parse())
        .collect::<Result<_, _>>()?;
    if counts.is_empty() {
        counts = vec![0, 16];
    }
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data");
    let mut cfg = StudyConfig::new(!full, 2016, Some(root.join("meshes")));
    let set = study::object_set(&cfg)?;
    common::print_study(&cfg, &set);
    // The turntable views once; each run adds its own heaps.
    cfg.heap_scenes = 0;
    let turntable = study::describe(&cfg, &set, &Quiet)?;
    for n in counts {
        cfg.heap_scenes = n;
        let (heaps, count) = study::describe_heaps(&cfg, &set, &turntable.descriptors, &Quiet)?;
        let mut views = turntable.clone();
        views.train.extend(heaps);
        let run = common::Run::of_study(&cfg, &set, &views, &format!("gpsort-heaps-{n}"), &root)?;
        println!(
            "heaps {n}: {} training views ({} of {} segments of {} scenes kept) | {}",
            views.train.len(),
            count.kept,
            count.segments,
            count.scenes,
            run.figures()
        );
        if n > 0 {
            novelty_roles(&cfg, &set, &views, run.trained, &root, n)?;
        }
    }
    Ok(())
}

/// The heap views' three possible roles in the novelty model, each calibrated on the same
/// codes and scored on the same held-out objects of simulated cluttered scenes (the
/// policies' calibration scenes, and as many with distractors among the instances): held
/// out like the turntable views when the threshold is chosen, kept as neighbours only, or
/// left out (the study's choice). Each bundle is saved beside the run's.
fn novelty_roles(
    cfg: &StudyConfig,
    set: &study::ObjectSet,
    views: &Views,
    mut trained: Trained,
    root: &std::path::Path,
    n: usize,
) -> Res<()> {
    let shape = views.descriptors.shape;
    let x = training::codes(
        &views.train,
        &trained.bundle.codebook,
        trained.bundle.encoder,
        shape,
    )?;
    let xd = training::codes(
        &views.distractors,
        &trained.bundle.codebook,
        trained.bundle.encoder,
        shape,
    )?;
    let shape_from = shape.then(|| x.ncols() - gpsort_features::shape::SHAPE_LEN);
    let (rows, drows) = (study::code_rows(&x), study::code_rows(&xd));
    let dfold = study::distractor_folds(&views.distractors);
    let turntable: Vec<bool> = views.train.iter().map(|v| !v.heap).collect();
    let describer = Describer {
        spec: views.descriptors.clone(),
        codebook: trained.bundle.codebook.clone(),
        encoder: trained.bundle.encoder,
        novelty: None,
    };
    let scenes = study::calibration_scenes(cfg.quick);
    let in_class = study::scene_views(&CONDITIONS[1], &set.known, &describer, scenes, cfg.seed)?;
    let distractors =
        study::distractors_in_scenes(&CONDITIONS[1], set, &describer, scenes, cfg.seed)?;
    let calibrate = |rows: &[Vec<f32>], views: &[ViewDescriptors], queries: Option<&[bool]>| {
        novelty::calibrate(
            rows,
            &instance_folds(views, CALIBRATION_FOLDS),
            &drows,
            &dfold,
            &novelty::Search {
                queries,
                ..novelty::Search::study(shape_from)
            },
        )
    };
    let kept: Vec<usize> = (0..rows.len()).filter(|&i| turntable[i]).collect();
    let tt_rows: Vec<Vec<f32>> = kept.iter().map(|&i| rows[i].clone()).collect();
    let tt_views: Vec<ViewDescriptors> = kept.iter().map(|&i| views.train[i].clone()).collect();
    let roles: [(&str, NoveltyModel, &[ViewDescriptors]); 3] = [
        (
            "held out",
            calibrate(&rows, &views.train, None)?,
            &views.train,
        ),
        (
            "neighbours only",
            calibrate(&rows, &views.train, Some(&turntable))?,
            &views.train,
        ),
        ("left out", calibrate(&tt_rows, &tt_views, None)?, &tt_views),
    ];
    for (role, model, model_views) in roles {
        let sc = study::scene_novelty(
            &model,
            model_views,
            &views.distractors,
            &in_class,
            &distractors,
        )?;
        let c = &model.calibration;
        trained.bundle.novelty = Some(Arc::new(model.clone()));
        let name = format!("gpsort-heaps-{n}-{}", role.replace(' ', "-"));
        let real = common::save_and_recognise_real(&trained.bundle, &name, root, cfg.seed)?;
        println!(
            "  heap views {role}: k {}, threshold {:.3}; held out: {}/{} in-class and {}/{} distractor views unknown, AUROC {:.3}; \
             scene objects {} | {real}",
            model.k,
            model.threshold,
            c.in_class_unknown,
            c.in_class,
            c.distractors_unknown,
            c.distractors,
            c.auroc,
            sc.summary(),
        );
    }
    Ok(())
}
