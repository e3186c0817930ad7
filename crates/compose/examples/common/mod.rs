//! What the development experiments share: the line naming the study they run, the study's
//! model trained on their views, saved where it can be looked at, and the real views of
//! `data/real/objects` recognised with it, in one line; the labelled real scenes of a
//! directory, the segment of one that holds a true object, and a tally of calls on them.

// Each example compiles this module on its own and uses only part of it.
#![allow(dead_code)]

use std::path::Path;

use gpsort_compose::bundle::{Bundle, Calibrations};
use gpsort_compose::novelty::NoveltyModel;
use gpsort_compose::progress::Quiet;
use gpsort_compose::study::{self, ObjectSet, StudyConfig, Trained, Views};
use gpsort_features::Encoder;

type Res<T> = Result<T, Box<dyn std::error::Error + Send + Sync>>;

/// Of the described segments of a scene whose per-point mOSD labels are `truth`, the one
/// holding most of true object `object`'s points (`None`: no segment holds any).
pub fn segment_holding<'a>(
    described: &'a [gpsort_compose::pipeline::DescribedObject],
    truth: &[u32],
    object: u32,
) -> Option<&'a gpsort_compose::pipeline::DescribedObject> {
    use gpsort_cloud::mosd::{MosdLabel, decode};
    let share = |d: &&gpsort_compose::pipeline::DescribedObject| {
        d.pixels
            .iter()
            .filter(|&&i| decode(truth[i as usize]) == MosdLabel::Object(object))
            .count()
    };
    described.iter().filter(|d| share(d) > 0).max_by_key(share)
}

/// One labelled real scene of a directory: its file name, its cloud (ground-truth labels
/// cleared, as a camera gives it), the per-point mOSD truth and the categories file's category
/// of each true object.
pub struct LabelledScene<'a> {
    pub name: &'a str,
    pub cloud: gpsort_cloud::Cloud,
    pub truth: Vec<u32>,
    pub objects: &'a std::collections::BTreeMap<u32, String>,
}

/// Call `each` with every scene of `dir` that `categories` labels and `wanted` keeps (by file
/// name, before it is read), in scene-number order (`learn3` before `learn12`).
pub fn for_each_labelled_scene(
    dir: &str,
    categories: &gpsort_compose::pieces::TrueCategories,
    wanted: impl Fn(&str) -> bool,
    mut each: impl FnMut(LabelledScene<'_>) -> Res<()>,
) -> Res<()> {
    let mut scenes: Vec<String> = std::fs::read_dir(dir)?
        .filter_map(|e| Some(e.ok()?.file_name().to_str()?.to_string()))
        .collect();
    scenes.sort_by_key(|s| (s.len(), s.clone()));
    for name in &scenes {
        let Some(objects) = categories.of_scene(name).filter(|_| wanted(name)) else {
            continue;
        };
        let mut cloud = gpsort_cloud::io::read(&Path::new(dir).join(name))?;
        let truth = cloud
            .labels()
            .map(<[u32]>::to_vec)
            .ok_or_else(|| format!("{name}: no labels"))?;
        cloud.clear_labels();
        each(LabelledScene {
            name,
            cloud,
            truth,
            objects,
        })?;
    }
    Ok(())
}

/// Calls on a set of real objects against their truth, and their novelty figures when the
/// caller has them (then the line gives the novelty AUROC, each object one sample).
#[derive(Default)]
pub struct Tally {
    in_class: usize,
    right: usize,
    unknown: usize,
    out: usize,
    out_unknown: usize,
    scored: Vec<gpsort_compose::novelty_trade::ScoredView>,
}

impl Tally {
    /// Count one object: of a class or not, called unknown, its most probable class right.
    pub fn add(&mut self, in_class: bool, unknown: bool, right: bool, novelty: Option<f64>) {
        if in_class {
            self.in_class += 1;
            self.unknown += usize::from(unknown);
            self.right += usize::from(!unknown && right);
        } else {
            self.out += 1;
            self.out_unknown += usize::from(unknown);
        }
        if let Some(novelty) = novelty {
            self.scored.push(gpsort_compose::novelty_trade::ScoredView {
                instance: format!("object {}", self.scored.len()),
                in_class,
                novelty,
                top_right: in_class && right,
            });
        }
    }

    /// The counts in a line.
    pub fn line(&self) -> String {
        let auroc = gpsort_compose::novelty_trade::auroc(&self.scored)
            .map_or(String::new(), |a| format!("; novelty AUROC {a:.3}"));
        format!(
            "in-class right {}/{}, unknown {}; out-of-class unknown {}/{}{auroc}",
            self.right, self.in_class, self.unknown, self.out_unknown, self.out
        )
    }
}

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
        None,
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

/// The demo's study (seed 2016, `--full` or quick, the repository's meshes), its object set
/// named, described and trained with the study's own encoder and codebook size, saved as
/// `name`: what an experiment that varies nothing before training starts from (the others
/// build their own variants).
pub fn demo_run(full: bool, name: &str, data: &Path) -> Res<(StudyConfig, ObjectSet, Run)> {
    let cfg = StudyConfig::new(!full, 2016, Some(data.join("meshes")));
    let set = study::object_set(&cfg)?;
    print_study(&cfg, &set);
    let views = study::describe(&cfg, &set, &Quiet)?;
    let run = Run::of_study(&cfg, &set, &views, name, data)?;
    Ok((cfg, set, run))
}

/// One trained variant of an experiment: the study's model, what it calibrated, and the line
/// of [`save_and_recognise_real`].
pub struct Run {
    /// The model and its evaluation on the unseen instances.
    pub trained: Trained,
    /// The real views' line.
    pub real: String,
}

impl Run {
    /// The study's model trained on `views` with `encoder` and a `k`-word codebook, saved as
    /// `name` and scored on the real views under `data`.
    pub fn train(
        cfg: &StudyConfig,
        set: &ObjectSet,
        views: &Views,
        encoder: Encoder,
        k: usize,
        name: &str,
        data: &Path,
    ) -> Res<Run> {
        let trained = study::train(cfg, set, views, encoder, k, &Quiet)?;
        let real = save_and_recognise_real(&trained.bundle, name, data, cfg.seed)?;
        Ok(Run { trained, real })
    }

    /// [`Run::train`] with the study's own encoder and codebook size.
    pub fn of_study(
        cfg: &StudyConfig,
        set: &ObjectSet,
        views: &Views,
        name: &str,
        data: &Path,
    ) -> Res<Run> {
        Run::train(cfg, set, views, cfg.encoder, cfg.codebook_k, name, data)
    }

    /// The figures the experiments print for a variant: what may be chosen on (the GP's
    /// held-out accuracy on the objects of the cluttered calibration scenes and on the
    /// turntable views; the novelty's AUROC, neighbours, shape weight and detection, distractors
    /// held out by kind), then for information the simulated unseen instances and the real
    /// views' line.
    pub fn figures(&self) -> String {
        let (n, cal) = (self.novelty(), self.policies());
        let c = &n.calibration;
        format!(
            "choose on: GP held-out accuracy {:.3} (objects of cluttered calibration scenes), {:.3} (turntable views), \
             novelty AUROC {:.3} (k {}, shape weight {}), distractors unknown {}/{} at {}/{} in-class | info: sim unseen (upright) GP {:.3}, SVM {:.3}; {}",
            cal.gp.heldout_accuracy,
            cal.gp.turntable_accuracy.unwrap_or(f64::NAN),
            c.auroc,
            n.k,
            n.shape.map_or(1.0, |w| w.weight),
            c.distractors_unknown,
            c.distractors,
            c.in_class_unknown,
            c.in_class,
            self.trained.gp.accuracy.mean,
            self.trained.svm.accuracy.mean,
            self.real,
        )
    }

    /// The novelty model the study calibrated.
    pub fn novelty(&self) -> &NoveltyModel {
        self.trained
            .bundle
            .novelty
            .as_ref()
            .expect("novelty calibrated")
    }

    /// The policies' calibration of both classifiers.
    pub fn policies(&self) -> &Calibrations {
        self.trained
            .bundle
            .calibration
            .as_ref()
            .expect("policies calibrated")
    }
}
