//! Development experiment (issue 17, "unknown"): instead of a novelty score beside the
//! classifier, an explicit sixth class "other" learnt by the GP from the simulated distractor
//! views; an object is unknown when "other" is its most probable class. Prints the simulated
//! unseen-instance figures and, beside them for information, what it calls each real view of
//! `data/real/objects`.
//!
//! With `--model MODEL` (a model of the same study: `--seed`, default 2016, full) the six-class GP
//! is trained on that model's codes, and the real objects — the views of `data/real/objects`
//! and, given `SCENE_DIR CATEGORIES`, every labelled object of those scenes (the segment holding
//! most of it) — are also judged by the model's own rule (novelty above 1: unknown, else the
//! five-class GP's class) and by the two together (unknown when either says so), with the
//! simulated unseen instances' views called unknown by each rule beside them. `--heldout` first
//! cross-validates the "other" class on the novelty calibration's folds (training instances by
//! instance, distractors by kind): what may be chosen on.
//!
//! ```text
//! cargo run --release -p gpsort-compose --example other_class -- [--quick] [--seed N] [--heldout] [--model MODEL [SCENE_DIR CATEGORIES]]
//! ```

use std::path::PathBuf;

mod common;

use gpsort_classify::{ClassMap, SavedModel};
use gpsort_compose::bundle::Bundle;
use gpsort_compose::labelled;
use gpsort_compose::pieces::TrueCategories;
use gpsort_compose::pipeline::{Describer, ViewClassifier, describe_scene};
use gpsort_compose::progress::Quiet;
use gpsort_compose::study::{self, MIN_OBJECT_POINTS, StudyConfig};
use gpsort_compose::training;

type Res<T> = Result<T, Box<dyn std::error::Error + Send + Sync>>;

/// The three rules' tallies: the model's own (novelty), the "other" class's, either.
#[derive(Default)]
struct Rules([common::Tally; 3]);

const RULES: [&str; 3] = [
    "novelty above 1 (the model's)",
    "'other' most probable",
    "either",
];

/// One object's calls: (novelty above 1, "other" most probable, the five-class GP right).
type Calls = (bool, bool, bool);

impl Rules {
    fn add(&mut self, in_class: bool, (novel, other, right): Calls) {
        for (t, unknown) in self.0.iter_mut().zip([novel, other, novel || other]) {
            t.add(in_class, unknown, right, None);
        }
    }

    fn print(&self, set: &str) {
        for (rule, t) in RULES.iter().zip(&self.0) {
            println!("{set}, {rule}: {}", t.line());
        }
    }
}

/// The calls on `code` of an object of `category`: the model's novelty, the six-class GP,
/// the model's five-class GP.
fn calls(
    describer: &Describer,
    five: &SavedModel,
    six: &SavedModel,
    names: &[String],
    category: &str,
    code: &[f32],
) -> Res<Calls> {
    let novel = describer.novelty(code)?.is_some_and(|n| n > 1.0);
    let other = six.classify(code)?.best().0 == names.len() - 1;
    let right = names[five.classify(code)?.best().0] == category;
    Ok((novel, other, right))
}

/// The "other" class held out as "unknown" is calibrated: the novelty calibration's folds
/// (training instances by instance, distractors by kind), a six-class GP per fold trained on
/// the other folds' views (turntable and heap views, distractors), scoring the fold's
/// turntable views and distractor views. Prints how many of each are called "other".
fn heldout_other(
    cfg: &StudyConfig,
    views: &study::Views,
    x: &gpsort_classify::Mat<f64>,
    y: &[usize],
    names: &ClassMap,
    model: Option<&Bundle>,
) -> Res<()> {
    let other = names.names.len() - 1;
    let n_train = views.train.len();
    let turntable = study::turntable_len(&views.train)?;
    let folds = gpsort_compose::calibrate::instance_folds(&views.train, study::CALIBRATION_FOLDS);
    let kinds = study::distractor_folds(&views.distractors);
    let fold_of = |i: usize| {
        if i < n_train {
            folds[i]
        } else {
            kinds[i - n_train]
        }
    };
    let (mut in_other, mut in_n, mut d_other, mut d_n) = (0, 0, 0, 0);
    let mut by_kind: std::collections::BTreeMap<String, (usize, usize)> = Default::default();
    // Per turntable view and per distractor view: called "other" by the GP that never saw it.
    let mut other_in = vec![false; turntable];
    let mut other_d = vec![false; views.distractors.len()];
    for f in 0..study::CALIBRATION_FOLDS {
        let keep: Vec<usize> = (0..y.len()).filter(|&i| fold_of(i) != f).collect();
        let xf = gpsort_classify::Mat::from_fn(keep.len(), x.ncols(), |r, c| x[(keep[r], c)]);
        let yf: Vec<usize> = keep.iter().map(|&i| y[i]).collect();
        let gp = training::fit_gp(&xf, &yf, names, &cfg.gp_options())?;
        for i in (0..y.len()).filter(|&i| fold_of(i) == f && (i < turntable || i >= n_train)) {
            let row: Vec<f32> = (0..x.ncols()).map(|j| x[(i, j)] as f32).collect();
            let called_other = gp.classify(&row)?.best().0 == other;
            if i < n_train {
                in_n += 1;
                in_other += usize::from(called_other);
                other_in[i] = called_other;
            } else {
                other_d[i - n_train] = called_other;
                d_n += 1;
                d_other += usize::from(called_other);
                let kind = gpsort_world::distractors::Kind::of_instance(
                    &views.distractors[i - n_train].instance,
                )
                .map_or("?", |k| k.name());
                let e = by_kind.entry(kind.to_string()).or_default();
                e.0 += usize::from(called_other);
                e.1 += 1;
            }
        }
        println!("held-out fold {f}: {} training views", keep.len());
    }
    println!(
        "held out (instances by instance, distractors by kind): in-class views called other \
         {in_other}/{in_n}, distractor views called other {d_other}/{d_n}"
    );
    let kinds: Vec<String> = by_kind
        .iter()
        .map(|(k, (o, n))| format!("{k} {o}/{n}"))
        .collect();
    println!("  by kind: {}", kinds.join(", "));
    if let Some(nm) = model.and_then(|b| b.novelty.as_deref()) {
        union_heldout(
            nm,
            x,
            turntable,
            n_train,
            &folds,
            &kinds_of(views),
            &other_in,
            &other_d,
        )?;
    }
    Ok(())
}

fn kinds_of(views: &study::Views) -> Vec<usize> {
    study::distractor_folds(&views.distractors)
}

/// The model's novelty figure held out on the same folds (its own method, neighbours and shape
/// weight), alone at the calibration's in-class budget and joined with the held-out "other"
/// calls: for the union, the novelty threshold is chosen again so that the union calls at most
/// the same share of in-class views unknown, and the distractor views it catches are counted.
#[allow(clippy::too_many_arguments)]
fn union_heldout(
    nm: &gpsort_compose::novelty::NoveltyModel,
    x: &gpsort_classify::Mat<f64>,
    turntable: usize,
    n_train: usize,
    folds: &[usize],
    kinds: &[usize],
    other_in: &[bool],
    other_d: &[bool],
) -> Res<()> {
    use gpsort_compose::novelty::{MAX_FALSE_UNKNOWN, choose_threshold, held_out_scores};
    let row = |i: usize| -> Vec<f32> {
        let r: Vec<f32> = (0..x.ncols()).map(|j| x[(i, j)] as f32).collect();
        nm.as_stored(&r).into_owned()
    };
    let codes: Vec<Vec<f32>> = (0..turntable).map(row).collect();
    let dcodes: Vec<Vec<f32>> = (n_train..x.nrows()).map(row).collect();
    let held = held_out_scores(nm.method, &codes, &folds[..turntable], &dcodes, kinds, nm.k)?;
    let (t, cal) = choose_threshold(&held, MAX_FALSE_UNKNOWN)?;
    println!(
        "held out, novelty alone (threshold {t:.3}): in-class unknown {}/{}, distractors {}/{}",
        cal.in_class_unknown, cal.in_class, cal.distractors_unknown, cal.distractors
    );
    // The union: the largest share of distractors caught at an in-class share within budget.
    let mut candidates: Vec<f64> = held.in_class.clone();
    candidates.push(f64::INFINITY);
    candidates.sort_by(f64::total_cmp);
    let count = |scores: &[f64], other: &[bool], t: f64| {
        scores
            .iter()
            .zip(other)
            .filter(|&(&s, &o)| o || s > t)
            .count()
    };
    let n_in = held.in_class.len() as f64;
    let best = candidates
        .iter()
        .map(|&t| {
            (
                t,
                count(&held.in_class, other_in, t),
                count(&held.distractors, other_d, t),
            )
        })
        .filter(|&(_, i, _)| i as f64 <= MAX_FALSE_UNKNOWN * n_in)
        .max_by_key(|&(_, _, d)| d);
    match best {
        Some((t, i, d)) => println!(
            "held out, novelty or 'other' (novelty threshold {t:.3}): in-class unknown {i}/{}, distractors {d}/{}",
            held.in_class.len(),
            held.distractors.len()
        ),
        None => println!(
            "held out, novelty or 'other': no threshold keeps the in-class views within the budget"
        ),
    }
    Ok(())
}

fn main() -> Res<()> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data");
    let args: Vec<String> = std::env::args().skip(1).collect();
    let quick = args.iter().any(|a| a == "--quick");
    let heldout = args.iter().any(|a| a == "--heldout");
    let mut rest = args.iter().filter(|a| *a != "--quick" && *a != "--heldout");
    let mut model = None;
    let mut seed = 2016u64;
    let mut scenes = Vec::new();
    while let Some(a) = rest.next() {
        match a.as_str() {
            "--model" => model = Some(rest.next().ok_or("--model needs a directory")?.clone()),
            "--seed" => seed = rest.next().ok_or("--seed needs a value")?.parse()?,
            other => scenes.push(other.to_string()),
        }
    }
    if !(scenes.is_empty() || (scenes.len() == 2 && model.is_some())) {
        return Err(
            "usage: other_class [--quick] [--seed N] [--model MODEL [SCENE_DIR CATEGORIES]]".into(),
        );
    }
    let cfg = StudyConfig::new(quick, seed, Some(root.join("meshes")));
    if let Some(b) = &model {
        let b = Bundle::load(&PathBuf::from(b))?;
        if b.split
            .as_ref()
            .is_some_and(|s| s.seed != seed || s.quick != quick)
        {
            return Err("the model is of another study: give its --seed (and --quick)".into());
        }
    }
    let set = study::object_set(&cfg)?;
    let views = study::describe(&cfg, &set, &Quiet)?;
    let bundle = model.map(|m| Bundle::load(&PathBuf::from(m))).transpose()?;
    let describer = match &bundle {
        Some(b) => b.describer(),
        None => Describer {
            spec: views.descriptors.clone(),
            codebook: cfg.learn_codebook(&views.train, cfg.codebook_k)?,
            encoder: cfg.encoder,
            novelty: None,
        },
    };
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
    let x = training::codes(&train, &describer.codebook, cfg.encoder, cfg.shape)?;
    let y = training::labels(&train, &names)?;
    if heldout {
        heldout_other(&cfg, &views, &x, &y, &names, bundle.as_ref())?;
    }
    let t = std::time::Instant::now();
    let gp = training::fit_gp(&x, &y, &names, &cfg.gp_options())?;
    println!(
        "GP with an 'other' class: {} views ({} distractor), fitted in {:.1}s",
        train.len(),
        views.distractors.len(),
        t.elapsed().as_secs_f64()
    );
    // Simulated unseen instances of the five classes.
    let xte = training::codes(&views.test, &describer.codebook, cfg.encoder, cfg.shape)?;
    let yte = training::labels(&views.test, &names)?;
    let (mut right, mut called_other) = (0, 0);
    let mut sim = Rules::default();
    for (i, &truth) in yte.iter().enumerate() {
        let row: Vec<f32> = (0..xte.ncols()).map(|j| xte[(i, j)] as f32).collect();
        let (best, _) = gp.classify(&row)?.best();
        right += usize::from(best == truth);
        called_other += usize::from(best == other);
        if let Some(b) = &bundle {
            sim.add(
                true,
                calls(
                    &describer,
                    &b.gp,
                    &gp,
                    &names.names,
                    &names.names[truth],
                    &row,
                )?,
            );
        }
    }
    println!(
        "simulated unseen instances: {right}/{} right, {called_other} called other",
        yte.len()
    );
    // The real views.
    let listing = labelled::list(&root.join("real/objects"))?;
    let (mut inc, mut inc_right, mut inc_other, mut out, mut out_other) = (0, 0, 0, 0, 0);
    let mut real = Rules::default();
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
        if let Some(m) = &bundle {
            let c = calls(&describer, &m.gp, &gp, &names.names, &v.category, &code)?;
            real.add(v.category != "other", c);
        }
    }
    println!(
        "real: in-class right {inc_right}/{inc}, in-class called other {inc_other}/{inc}, \
         out-of-class called other {out_other}/{out}"
    );
    let Some(model) = &bundle else {
        return Ok(());
    };
    sim.print("simulated unseen instances (all in-class)");
    real.print("data/real");
    if let [dir, categories] = scenes.as_slice() {
        let cats = TrueCategories::read(&PathBuf::from(categories))?;
        let mut mosd = Rules::default();
        common::for_each_labelled_scene(
            dir,
            &cats,
            |_| true,
            |scene| {
                let (_, objs) = describe_scene(
                    &scene.cloud,
                    &gpsort_segment::Params::default(),
                    &describer,
                    MIN_OBJECT_POINTS,
                )?;
                for (&object, category) in scene.objects {
                    let held = common::segment_holding(&objs, &scene.truth, object);
                    let Some(code) = held.and_then(|o| o.code.as_ref()) else {
                        continue;
                    };
                    let c = calls(&describer, &model.gp, &gp, &names.names, category, code)?;
                    mosd.add(category != "other", c);
                }
                Ok(())
            },
        )?;
        mosd.print("mOSD");
    }
    Ok(())
}
