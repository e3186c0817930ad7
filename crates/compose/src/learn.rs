//! A model directory from a user's own labelled captures (`gpsort learn`): describe the real
//! views as the study describes its simulated ones, optionally add the simulated turntable
//! capture of the same categories, learn the codebook, fit the GP and the SVM, calibrate the
//! policies by instance-grouped cross-validation and "unknown" against simulated distractors.
//!
//! The user's out-of-class views are never used here: they are what `eval recognition` reports
//! "unknown" on. Problems with single views become [`labelled::Problem`]s and learning goes on;
//! a calibration that cannot be made is left out with a warning (the model still classifies).

use std::sync::Arc;

use gpsort_classify::{ClassMap, Mat, SavedModel};

use crate::bundle::{Bundle, Calibrations};
use crate::calibrate::{self, PolicyCalibration};
use crate::labelled::{self, LabelledView};
use crate::novelty::NoveltyModel;
use crate::progress::Progress;
use crate::study::{self, Result, StudyConfig, at};
use crate::training::{self, DescriptorSpec, ViewDescriptors};

/// The real views that could be described, and what happened to the others.
pub struct RealViews {
    /// Described views, in listing order.
    pub described: Vec<ViewDescriptors>,
    /// Views (and other entries) that could not be used, with why.
    pub problems: Vec<labelled::Problem>,
}

/// The views of `listing` split into those of classes and those of no class: the
/// [`labelled::OUT_OF_CLASS`] category and the categories named in `out_of_class` (views of
/// objects of no class, which test "unknown" and are never trained on).
pub fn split_out_of_class<'a>(
    views: &'a [LabelledView],
    out_of_class: &[String],
) -> (Vec<&'a LabelledView>, Vec<&'a LabelledView>) {
    views
        .iter()
        .partition(|v| v.category != labelled::OUT_OF_CLASS && !out_of_class.contains(&v.category))
}

/// The categories of `views` none of whose views is among `described`: they cannot be
/// classes.
pub fn undescribed_categories(
    views: &[&LabelledView],
    described: &[ViewDescriptors],
) -> Vec<String> {
    let mut categories: Vec<&str> = views.iter().map(|v| v.category.as_str()).collect();
    categories.sort_unstable();
    categories.dedup();
    categories
        .into_iter()
        .filter(|c| !described.iter().any(|d| d.category == *c))
        .map(str::to_string)
        .collect()
}

/// Read and describe every view of `views`; a view that fails becomes a problem.
pub fn describe_real(
    views: &[&LabelledView],
    spec: &DescriptorSpec,
    progress: &dyn Progress,
) -> RealViews {
    let stage = progress.stage(views.len() as u64, "real views");
    let mut out = RealViews {
        described: Vec::new(),
        problems: Vec::new(),
    };
    for (i, v) in views.iter().enumerate() {
        let described = labelled::load(v).map_err(|e| e.to_string()).and_then(|o| {
            labelled::describe(v, i, &o.cloud, &o.table, spec).map_err(|e| e.to_string())
        });
        match described {
            Ok(d) => out.described.push(d),
            Err(e) => out.problems.push(labelled::Problem {
                path: v.source.path().to_owned(),
                why: format!("{e}; view skipped"),
            }),
        }
        stage.step();
    }
    out
}

/// The classes learnt from `categories` (in-class ones with a described view): the paper's
/// classes first in the paper's order, then the others by name.
pub fn class_order(categories: impl IntoIterator<Item = String>) -> ClassMap {
    let paper = study::classes().names;
    let mut names: Vec<String> = categories.into_iter().collect();
    names.sort_by_key(|n| {
        (
            paper.iter().position(|p| p == n).unwrap_or(usize::MAX),
            n.clone(),
        )
    });
    names.dedup();
    ClassMap { names }
}

/// The simulated training views of the categories of `classes` that the simulator has: the
/// turntable and resting poses, then the views from heaps of them.
pub struct SimulatedViews {
    /// Every view of their seen and unseen instances alike: all of them train here.
    pub views: Vec<ViewDescriptors>,
    /// Instances they are views of.
    pub instances: usize,
    /// Classes the simulator has no objects of (they learn from the real views alone).
    pub missing: Vec<String>,
}

/// The study's simulated capture of the categories of `classes`.
pub fn simulated_views(
    cfg: &StudyConfig,
    classes: &ClassMap,
    progress: &dyn Progress,
) -> Result<SimulatedViews> {
    let sim_classes = study::classes();
    let missing = classes
        .names
        .iter()
        .filter(|c| sim_classes.index(c).is_none())
        .cloned()
        .collect();
    let mut set = study::object_set(cfg)?;
    let keep = |m: &Arc<gpsort_world::ObjectModel>| classes.index(&m.category).is_some();
    // Every simulated instance trains here (the demo holds some out to test): all of them
    // are captured as the demo's training views, resting poses included.
    let unseen = std::mem::take(&mut set.unknown);
    set.known.extend(unseen);
    set.known.retain(keep);
    // `novelty` captures the distractors itself.
    set.distractors.clear();
    let sim = study::describe(cfg, &set, progress)?;
    Ok(SimulatedViews {
        views: sim.train,
        instances: set.known.len(),
        missing,
    })
}

/// Codebook, GP, SVM and (when the instances allow it) the policy calibration.
pub fn fit(
    cfg: &StudyConfig,
    classes: &ClassMap,
    views: &[ViewDescriptors],
    spec: DescriptorSpec,
    progress: &dyn Progress,
) -> Result<Bundle> {
    let rows = views
        .iter()
        .map(|v| v.rows.len() / gpsort_features::FPFH_LEN)
        .map(|n| n.min(cfg.sample_per_view))
        .sum::<usize>();
    // A handful of views can hold fewer sampled descriptors than the demo's codebook has words.
    let k = cfg.codebook_k.min(rows);
    if k < cfg.codebook_k {
        tracing::warn!(
            "only {rows} descriptors to learn the codebook from: {k} words instead of {}",
            cfg.codebook_k
        );
    }
    let codebook = cfg.learn_codebook(views, k).map_err(at("codebook"))?;
    let x = training::codes(views, &codebook, cfg.encoder, spec.shape).map_err(at("encoding"))?;
    let y = training::labels(views, classes).map_err(at("labels"))?;
    let gp_opts = cfg.gp_options();
    let gp = training::fit_gp(&x, &y, classes, &gp_opts).map_err(at("GP"))?;
    let svm_opts = cfg.svm_options();
    let svm = training::fit_svm(&x, &y, classes, &svm_opts).map_err(at("SVM"))?;
    let calibration = match calibrate_by_instance(&x, &y, views, classes, &gp, &svm, cfg.seed) {
        Ok(c) => Some(c),
        Err(e) => {
            tracing::warn!("the policies are not calibrated (they will use their default τ): {e}");
            None
        }
    };
    let novelty = match novelty(cfg, views, &x, &codebook, &spec, progress) {
        Ok(n) => Some(Arc::new(n)),
        Err(e) => {
            tracing::warn!("the model cannot call objects unknown: {e}");
            None
        }
    };
    Ok(Bundle {
        descriptors: spec,
        codebook,
        encoder: cfg.encoder,
        gp,
        svm,
        seed: cfg.seed,
        calibration,
        novelty,
        // Not a split of the simulated study: `experiment` and `sort` check nothing.
        split: None,
    })
}

/// "Unknown" for the learnt classes: the novelty threshold from instance-grouped folds of the
/// training views against simulated distractors (never against the user's out-of-class views,
/// which are what `eval recognition` reports on).
pub fn novelty(
    cfg: &StudyConfig,
    views: &[ViewDescriptors],
    x: &Mat<f64>,
    codebook: &gpsort_features::Codebook,
    spec: &DescriptorSpec,
    progress: &dyn Progress,
) -> Result<NoveltyModel> {
    let distractors = study::describe_distractors(cfg, spec, progress)?;
    let xd = training::codes(&distractors, codebook, cfg.encoder, spec.shape)
        .map_err(at("encoding the distractor views"))?;
    let (x, views) = study::turntable_part(x, views)?;
    study::novelty_model(&x, views, &xd, &distractors, spec.shape)
}

/// τ and the view model of both classifiers from instance-grouped cross-validation at the
/// final models' hyper-parameters (one fit per fold), as the demo calibrates on turntable
/// views: every held-out view is classified by a model that never saw its instance.
pub fn calibrate_by_instance(
    x: &Mat<f64>,
    y: &[usize],
    views: &[ViewDescriptors],
    classes: &ClassMap,
    gp: &SavedModel,
    svm: &SavedModel,
    seed: u64,
) -> Result<Calibrations> {
    let mut instances: Vec<&str> = views.iter().map(|v| v.instance.as_str()).collect();
    instances.sort_unstable();
    instances.dedup();
    let folds = study::CALIBRATION_FOLDS.min(instances.len());
    if folds < 2 {
        return Err(at("calibration")(
            "cross-validation by instance needs at least two instances",
        ));
    }
    let c = classes.names.len();
    // The views of objects alone, as the demo's view model (the heap views, if any, follow).
    let alone = study::turntable_len(views)?;
    let (gp_cv, svm_cv) =
        study::cross_validate_at(x, y, views, folds, classes, (gp, svm), seed, &|| {})?;
    let settle = |cv: &calibrate::CrossValidation| -> Result<PolicyCalibration> {
        let held = cv.heldout_first(alone).map_err(at("calibration"))?;
        let mut cal = calibrate::calibrate(&held, c, study::TAU_TARGET);
        cal.placed_tau = Some(cal.tau);
        cal.source = format!(
            "{} held-out views of {} instances ({folds}-fold cross-validation by instance)",
            held.views.len(),
            instances.len()
        );
        Ok(cal)
    };
    Ok(Calibrations {
        gp: settle(&gp_cv)?,
        svm: settle(&svm_cv)?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn labelled(category: &str, instance: &str) -> LabelledView {
        LabelledView {
            category: category.into(),
            instance: format!("{category}/{instance}"),
            name: "view0".into(),
            source: labelled::ViewSource::Object {
                path: format!("{category}/{instance}/view0.pcd").into(),
                up: None,
            },
        }
    }

    #[test]
    fn out_of_class_views_are_set_apart_and_categories_without_a_described_view_named() {
        let views = vec![
            labelled("mug", "a"),
            labelled("other", "car"),
            labelled("bowl", "b"),
            labelled("toys", "duck"),
        ];
        let (inside, outside) = split_out_of_class(&views, &["toys".to_string()]);
        let names = |v: &[&LabelledView]| v.iter().map(|v| v.instance.clone()).collect::<Vec<_>>();
        assert_eq!(names(&inside), ["mug/a", "bowl/b"]);
        assert_eq!(names(&outside), ["other/car", "toys/duck"]);
        let described = vec![ViewDescriptors {
            category: "mug".into(),
            instance: "mug/a".into(),
            view: 0,
            points: 100,
            rows: Vec::new(),
            shape: Default::default(),
            sensor: None,
            heap: false,
        }];
        assert_eq!(undescribed_categories(&inside, &described), ["bowl"]);
    }

    #[test]
    fn the_paper_s_classes_come_first_in_its_order_then_the_rest_by_name() {
        let found = ["toy_car", "mug", "bottle", "apple", "mug", "bowl"];
        let classes = class_order(found.iter().map(|s| s.to_string()));
        assert_eq!(
            classes.names,
            ["bottle", "bowl", "mug", "apple", "toy_car"].map(String::from)
        );
    }
}
