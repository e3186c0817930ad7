//! The paper's study in simulation, shared by `demo`, `experiment`, `sort` and `learn`: build
//! the object library, capture and describe the training views, learn the codebook, train the GP
//! and the SVM, evaluate them on unseen instances, calibrate the policies and "unknown", and run
//! sorting episodes under Table I's conditions.
//!
//! Everything here is seeded by [`StudyConfig::seed`]; long stages report through a
//! [`Progress`], and failures say which stage failed ([`StudyError`]).

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

use gpsort_classify::{
    ClassMap, GpOptions, Model, ModelOptions, OptimiserOptions, SavedModel, SvmOptions,
};
use gpsort_features::shape::SHAPE_LEN;
use gpsort_features::{Encoder, KMeansParams};
use gpsort_sort::experiment::{self, PolicyRuns};
use gpsort_sort::perception::BoxError;
use gpsort_sort::{Detection, Table};
use gpsort_sort::{EpisodeConfig, Policy, PolicyKind};
use gpsort_world::capture::{CaptureSpec, RestingViews, SensorVariety, Split, split_instances};
use gpsort_world::{Arrangement, Category, Hand, ObjectModel, SceneSpec, World, procedural};

use crate::bundle::{Bundle, Calibrations, StudyRecipe, StudySplit};
use crate::calibrate::{self, PolicyCalibration, SceneView};
use crate::heap_views;
use crate::novelty::{self, NoveltyModel};
use crate::pipeline::{Describer, Pipeline, ViewClassifier, describe_scene};
use crate::progress::Progress;
use crate::recognition::{Evaluation, evaluate_views};
use crate::sim::SimTable;
use crate::training::{self, DescriptorSpec, ViewDescriptors};

/// A stage of the study failed.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    /// `what` failed for the reason in `source`.
    #[error("{what}: {source}")]
    Stage {
        /// The stage, e.g. "capturing views".
        what: String,
        /// Why.
        #[source]
        source: BoxError,
    },
    /// A policy name that is none of the policies.
    #[error(transparent)]
    Policy(#[from] gpsort_sort::policy::UnknownPolicy),
}

/// Results of the study's stages.
pub type Result<T> = std::result::Result<T, StudyError>;

/// Turns a stage's error into a [`StudyError`] naming the stage.
pub(crate) fn at<E: Into<BoxError>>(what: impl Into<String>) -> impl FnOnce(E) -> StudyError {
    let what = what.into();
    move |e| StudyError::Stage {
        what,
        source: e.into(),
    }
}

/// How big the study is.
#[derive(Clone, Debug)]
pub struct StudyConfig {
    /// The quick first look (smaller everything).
    pub quick: bool,
    /// Seed of everything.
    pub seed: u64,
    /// Procedural instances per category.
    pub per_category: usize,
    /// Mesh directory (`<category>/<file>`), if any.
    pub meshes: Option<PathBuf>,
    /// Share of each category's instances held out as unseen.
    pub unknown_fraction: f32,
    /// Camera elevations of the capture, degrees.
    pub elevations: Vec<f32>,
    /// Turntable step of the training instances' upright views, degrees (the unseen
    /// instances' test views keep the paper's 20°).
    pub yaw_step_deg: f32,
    /// Codebook size.
    pub codebook_k: usize,
    /// Descriptors sampled per training view for the codebook.
    pub sample_per_view: usize,
    /// Encoder.
    pub encoder: Encoder,
    /// Extra GP optimiser starts.
    pub gp_restarts: usize,
    /// Append the views' global shape to their codes.
    pub shape: bool,
    /// FPFH radius, metres.
    pub fpfh_radius: f64,
    /// Radius of the neighbourhood each normal is estimated over, metres (below
    /// `fpfh_radius`: the pair features compare normals inside that radius).
    pub normal_radius: f64,
    /// Simulated out-of-class objects whose views calibrate "unknown" ([`gpsort_world::distractors`]).
    pub distractors: usize,
    /// Draw the sensor, distance, elevation and resolution per view (sim-to-real training).
    pub sensor_variety: bool,
    /// Resting poses (lying, upside down) of each training instance captured besides the
    /// upright turntable; `None`: upright only, the paper's capture.
    pub resting: Option<RestingViews>,
    /// Cluttered scenes of the training instances whose whole segmented objects are added to
    /// the training views ([`crate::heap_views`]); 0: the turntable's views only.
    pub heap_scenes: usize,
}

impl StudyConfig {
    /// The full study, or a quick first look.
    pub fn new(quick: bool, seed: u64, meshes: Option<PathBuf>) -> Self {
        let elevations = if quick { vec![30.0] } else { vec![20.0, 40.0] };
        let resting = Some(RestingViews::among(3, &elevations));
        StudyConfig {
            quick,
            seed,
            // Procedural instances per class; the 18 shipped meshes add the rest of the variety.
            per_category: if quick { 4 } else { 6 },
            meshes,
            unknown_fraction: 0.3,
            elevations,
            yaw_step_deg: CaptureSpec::default().yaw_step_deg,
            codebook_k: 256,
            sample_per_view: if quick { 60 } else { 150 },
            // The histogram's square root: chosen on the training data's held-out figures
            // (turntable and clutter accuracy, novelty AUROC) over the paper's presence
            // vector; measured in docs/classify.md ("Hellinger codes").
            encoder: Encoder::HardSqrt,
            gp_restarts: if quick { 0 } else { 1 },
            // gpsort's design; the codes without it are an ablation row (the paper's: presence
            // vectors of the Bag-of-Words alone).
            shape: true,
            // Normals over 3 cm and FPFH over 3.5 cm, not the paper's 1 and 2.5 cm: chosen on
            // the training data's held-out figures over a grid of both radii (the normals'
            // below the FPFH's); measured in docs/classify.md ("Smoother normals").
            fpfh_radius: 0.035,
            normal_radius: 0.03,
            distractors: if quick { 12 } else { 30 },
            sensor_variety: true,
            resting,
            // The whole objects of 48 heaps (about 340 views) besides the turntable's: chosen
            // on the held-out accuracy on objects of other cluttered scenes (0.654 with none,
            // 0.729 with 24, 0.748 with 48); docs/classify.md, "Views from heaps".
            heap_scenes: if quick { 8 } else { 48 },
        }
    }

    /// How the study describes a view: [`DescriptorSpec::default`]'s FPFH variant and voxel
    /// grid, with the study's radii and shape.
    pub fn descriptors(&self) -> DescriptorSpec {
        let mut spec = DescriptorSpec {
            shape: self.shape,
            ..DescriptorSpec::default()
        };
        spec.fpfh.radius = self.fpfh_radius;
        spec.fpfh.normals = gpsort_features::NormalParams::radius(self.normal_radius);
        spec
    }

    /// A codebook of `k` words learnt from `views` as the study learns its own: from its
    /// sample of descriptors per view, seeded with its seed.
    pub fn learn_codebook(
        &self,
        views: &[ViewDescriptors],
        k: usize,
    ) -> std::result::Result<gpsort_features::Codebook, BoxError> {
        let kmeans = KMeansParams {
            k,
            seed: self.seed,
            ..KMeansParams::default()
        };
        training::learn_codebook(views, self.sample_per_view, &kmeans)
    }

    /// How the study fits its GP: hyper-parameters by evidence, with its extra starts.
    pub fn gp_options(&self) -> GpOptions {
        GpOptions {
            optimiser: OptimiserOptions {
                restarts: self.gp_restarts,
                ..OptimiserOptions::default()
            },
            seed: self.seed,
            ..GpOptions::default()
        }
    }

    /// How the study fits its SVM: C and γ by cross-validation.
    pub fn svm_options(&self) -> SvmOptions {
        SvmOptions {
            seed: self.seed,
            ..SvmOptions::default()
        }
    }

    /// The capture of the training views: the upright turntable and the resting poses.
    pub fn capture(&self) -> CaptureSpec {
        CaptureSpec {
            resting: self.resting.clone(),
            yaw_step_deg: self.yaw_step_deg,
            ..self.test_capture()
        }
    }

    /// The capture of the unseen instances' test views: the paper's upright turntable, so
    /// that the recognition rate means what the paper's does (objects lying in a heap are
    /// the cluttered scenes' test).
    pub fn test_capture(&self) -> CaptureSpec {
        CaptureSpec {
            elevations_deg: self.elevations.clone(),
            variety: self.sensor_variety.then(SensorVariety::default),
            ..CaptureSpec::default()
        }
    }

    /// The capture of the distractors: the same sensors and resting poses as the training
    /// views, a third of the upright turntable steps (their views only calibrate a threshold):
    /// half of a distractor's views are resting, a quarter of a training instance's.
    pub fn distractor_capture(&self) -> CaptureSpec {
        CaptureSpec {
            yaw_step_deg: 60.0,
            ..self.capture()
        }
    }

    /// What the bundle records of how its training views were made.
    pub fn recipe(&self) -> StudyRecipe {
        StudyRecipe {
            per_category: self.per_category,
            unknown_fraction: self.unknown_fraction,
            elevations: self.elevations.clone(),
            yaw_step_deg: self.yaw_step_deg,
            drops: self.resting.as_ref().map_or(0, |r| r.drops),
            heap_scenes: self.heap_scenes,
            distractors: self.distractors,
            sensor_variety: self.sensor_variety,
        }
    }

    /// The mesh directory as the bundle records it.
    pub fn meshes_label(&self) -> Option<String> {
        self.meshes.as_ref().map(|p| p.display().to_string())
    }
}

/// The objects of the study, split into seen and unseen instances.
pub struct ObjectSet {
    /// Instances the classifiers train on.
    pub known: Vec<Arc<ObjectModel>>,
    /// Instances kept apart for testing.
    pub unknown: Vec<Arc<ObjectModel>>,
    /// Mesh files that could not be used, with why.
    pub skipped: Vec<String>,
    /// Out-of-class objects (category `other`) for the novelty calibration.
    pub distractors: Vec<Arc<ObjectModel>>,
}

/// The class names, in the paper's order.
pub fn classes() -> ClassMap {
    ClassMap {
        names: Category::ALL.iter().map(|c| c.name().to_string()).collect(),
    }
}

/// Procedural instances plus the meshes of `cfg.meshes`, split by instance.
pub fn object_set(cfg: &StudyConfig) -> Result<ObjectSet> {
    let mut models: Vec<Arc<ObjectModel>> = Vec::new();
    for cat in Category::ALL {
        for k in 0..cfg.per_category as u64 {
            let seed = cfg.seed.wrapping_mul(1000).wrapping_add(k);
            models.push(Arc::new(
                procedural::generate(cat, seed).map_err(at("procedural objects"))?,
            ));
        }
    }
    let mut skipped = Vec::new();
    if let Some(dir) = &cfg.meshes {
        let lib = gpsort_world::load_library(dir)
            .map_err(at(format!("reading meshes from {}", dir.display())))?;
        for s in &lib.skipped {
            skipped.push(format!("{}: {}", s.path.display(), s.error));
        }
        let names = classes();
        for m in lib.models {
            if names.index(&m.category).is_some() {
                models.push(Arc::new(m));
            } else {
                skipped.push(format!(
                    "{}: category {:?} is not a class",
                    m.instance, m.category
                ));
            }
        }
    }
    let ids: Vec<(String, String)> = models
        .iter()
        .map(|m| (m.category.clone(), m.instance.clone()))
        .collect();
    let split = split_instances(&ids, cfg.unknown_fraction, cfg.seed);
    let (unknown, known) = models
        .into_iter()
        .partition(|m| split.get(&m.instance) == Some(&Split::Unknown));
    let distractors = gpsort_world::distractors::generate_all(cfg.distractors, cfg.seed)
        .map_err(at("distractor objects"))?
        .into_iter()
        .map(Arc::new)
        .collect();
    Ok(ObjectSet {
        known,
        unknown,
        skipped,
        distractors,
    })
}

/// The views of a study, described.
#[derive(Clone)]
pub struct Views {
    /// Training views (known instances): the turntable's, then the heap views
    /// ([`crate::heap_views`]; [`turntable_len`] says where they start).
    pub train: Vec<ViewDescriptors>,
    /// Test views (unseen instances).
    pub test: Vec<ViewDescriptors>,
    /// Views of the distractors (no class).
    pub distractors: Vec<ViewDescriptors>,
    /// Views too thin to describe.
    pub skipped: usize,
    /// How views were described.
    pub descriptors: DescriptorSpec,
    /// Time taken.
    pub took: Duration,
}

/// Capture and describe every view of every object.
pub fn describe(cfg: &StudyConfig, set: &ObjectSet, progress: &dyn Progress) -> Result<Views> {
    let capture = cfg.capture();
    let test_capture = cfg.test_capture();
    let descriptors = cfg.descriptors();
    let dcapture = cfg.distractor_capture();
    let total = set.known.len() * capture.views_per_object()
        + set.unknown.len() * test_capture.views_per_object()
        + set.distractors.len() * dcapture.views_per_object();
    let bar = progress.stage(total as u64, "views");
    let start = Instant::now();
    let (mut train, s1) =
        training::describe_views(&set.known, &capture, &descriptors, cfg.seed, || bar.step())
            .map_err(at("capturing views"))?;
    let (test, s2) = training::describe_views(
        &set.unknown,
        &test_capture,
        &descriptors,
        cfg.seed ^ TEST_NOISE,
        || bar.step(),
    )
    .map_err(at("capturing views"))?;
    let (distractors, s3) = training::describe_views(
        &set.distractors,
        &dcapture,
        &descriptors,
        cfg.seed ^ DISTRACTOR_NOISE,
        || bar.step(),
    )
    .map_err(at("capturing views"))?;
    drop(bar);
    // No heaps without objects to build them of (`learn --with-sim` of classes the simulator
    // has none of: `describe_heaps` gives none).
    if cfg.heap_scenes > 0 {
        train.extend(describe_heaps(cfg, set, &descriptors, progress)?.0);
    }
    Ok(Views {
        train,
        test,
        distractors,
        skipped: s1 + s2 + s3,
        descriptors,
        took: start.elapsed(),
    })
}

/// The training views [`describe`] cuts from `cfg.heap_scenes` cluttered scenes of the known
/// instances ([`crate::heap_views`]), seen by cameras drawn as the training capture's are.
pub fn describe_heaps(
    cfg: &StudyConfig,
    set: &ObjectSet,
    descriptors: &DescriptorSpec,
    progress: &dyn Progress,
) -> Result<(Vec<ViewDescriptors>, heap_views::HeapCount)> {
    // The heaps' seeds must stay below the calibration scenes'.
    let most = (CALIBRATION_STREAM - HEAP_STREAM) as usize;
    if cfg.heap_scenes > most {
        return Err(at("heap scenes")(format!(
            "{} heaps asked for, at most {most}",
            cfg.heap_scenes
        )));
    }
    if set.known.is_empty() {
        return Ok((Vec::new(), heap_views::HeapCount::default()));
    }
    let bar = progress.stage(cfg.heap_scenes as u64, "heap scenes");
    let (views, count) = heap_views::heap_views(
        &CONDITIONS[1],
        &set.known,
        descriptors,
        cfg.sensor_variety.then(SensorVariety::default).as_ref(),
        &stream_seeds(cfg.seed, HEAP_STREAM, cfg.heap_scenes),
        || bar.step(),
    )
    .map_err(at("describing heap views"))?;
    drop(bar);
    tracing::info!(
        "heap views: {} of {} segments of {} scenes kept",
        count.kept,
        count.segments,
        count.scenes
    );
    Ok((views, count))
}

/// The turntable views of `unknown` that [`describe`] takes as the test set (same capture,
/// same noise seeds), described as `descriptors` says.
pub fn describe_test_views(
    cfg: &StudyConfig,
    unknown: &[Arc<ObjectModel>],
    descriptors: &DescriptorSpec,
    progress: &dyn Progress,
) -> Result<Vec<ViewDescriptors>> {
    let capture = cfg.test_capture();
    let bar = progress.stage((unknown.len() * capture.views_per_object()) as u64, "views");
    let (views, _) = training::describe_views(
        unknown,
        &capture,
        descriptors,
        cfg.seed ^ TEST_NOISE,
        || bar.step(),
    )
    .map_err(at("capturing views"))?;
    drop(bar);
    Ok(views)
}

/// Views of `cfg`'s simulated distractors (objects of no class), described as `descriptors`
/// says, with the same capture and noise seeds as [`describe`] gives them.
pub fn describe_distractors(
    cfg: &StudyConfig,
    descriptors: &DescriptorSpec,
    progress: &dyn Progress,
) -> Result<Vec<ViewDescriptors>> {
    let objects: Vec<Arc<ObjectModel>> =
        gpsort_world::distractors::generate_all(cfg.distractors, cfg.seed)
            .map_err(at("distractor objects"))?
            .into_iter()
            .map(Arc::new)
            .collect();
    let capture = cfg.distractor_capture();
    let bar = progress.stage(
        (objects.len() * capture.views_per_object()) as u64,
        "distractor views",
    );
    let (views, _) = training::describe_views(
        &objects,
        &capture,
        descriptors,
        cfg.seed ^ DISTRACTOR_NOISE,
        || bar.step(),
    )
    .map_err(at("capturing distractor views"))?;
    drop(bar);
    Ok(views)
}

/// The streams of scene seeds ([`stream_seeds`]): the sorting experiment's scenes from 0, the
/// training heaps', the policies' calibration scenes' and the scenes of distractors among
/// training instances apart from each other and from every other study seed's.
pub const HEAP_STREAM: u64 = 3_000;
/// See [`HEAP_STREAM`].
pub const CALIBRATION_STREAM: u64 = 5_000;
/// See [`HEAP_STREAM`].
pub const DISTRACTOR_SCENE_STREAM: u64 = 7_000;
/// The most sorting scenes a study runs: the training heaps' seeds follow.
pub const MAX_SORTING_SCENES: usize = HEAP_STREAM as usize;

/// Seeds of `scenes` scenes of stream `stream` of a study seeded `seed`: `seed · 10000 +
/// stream + 0, 1, …`.
pub fn stream_seeds(seed: u64, stream: u64, scenes: usize) -> Vec<u64> {
    (0..scenes as u64)
        .map(|s| seed * 10_000 + stream + s)
        .collect()
}

/// Mixed into the study seed for the test views' sensor noise.
const TEST_NOISE: u64 = 0xFEED;
/// Mixed into the study seed for the distractor views' sensor noise.
const DISTRACTOR_NOISE: u64 = 0xD157;

/// A trained bundle and how it does on unseen instances.
pub struct Trained {
    /// Codebook, GP and SVM.
    pub bundle: Bundle,
    /// GP on the test views.
    pub gp: Evaluation,
    /// SVM on the test views.
    pub svm: Evaluation,
    /// Time for the codebook.
    pub codebook_took: Duration,
    /// Time to train the GP (hyper-parameters included).
    pub gp_took: Duration,
    /// Time to train the SVM (cross-validation included).
    pub svm_took: Duration,
    /// Time for the calibration cross-validation of both classifiers.
    pub calibration_took: Duration,
    /// The GP's confidence threshold τ for the interactive policies (see `calibrate_policies`).
    pub gp_tau: f64,
    /// The SVM's τ.
    pub svm_tau: f64,
    /// The novelty methods compared on held-out training and distractor views.
    pub novelty_methods: NoveltyComparison,
}

/// Folds of the instance-grouped cross-validation that calibrates the policies.
pub const CALIBRATION_FOLDS: usize = 4;

/// Held-out accuracy τ must reach: an object is binned when views as confident as it were
/// right this often on instances the classifier had not seen.
pub const TAU_TARGET: f64 = 0.95;

/// Cluttered scenes of training instances whose segmented objects calibrate the policies.
pub fn calibration_scenes(quick: bool) -> usize {
    if quick { 4 } else { 8 }
}

/// One segmented object of a simulated scene, as the sorting loop sees it, with the world
/// object it mostly covers.
#[derive(Clone, Debug)]
pub struct SceneObject {
    /// Its code.
    pub code: Vec<f32>,
    /// The category of the world object it mostly covers (a class name or
    /// [`gpsort_world::distractors::OTHER`]).
    pub category: String,
    /// That object's instance id.
    pub instance: String,
    /// Its distance to the nearest other segment, metres, up to
    /// [`gpsort_sort::clearance::CLEARANCE_CAP`].
    pub clearance: f32,
}

/// The segmented, described objects of `scenes` scenes of `condition` built from `objects`,
/// seeds [`stream_seeds`]`(seed, stream, scenes)`. Segments too small to describe, or that cover no world
/// object, are left out.
pub fn scene_objects(
    condition: &Condition,
    objects: &[Arc<ObjectModel>],
    describer: &Describer,
    scenes: usize,
    seed: u64,
    stream: u64,
) -> Result<Vec<SceneObject>> {
    let names = classes();
    let mut out = Vec::new();
    for scene_seed in stream_seeds(seed, stream, scenes) {
        let world = scene(condition, objects, scene_seed)?;
        let camera = world.default_camera();
        let mut table = SimTable::new(world, camera, names.names.clone());
        let cloud = table.observe().map_err(at("scene"))?;
        let params = gpsort_segment::Params::default();
        let (_, found) =
            describe_scene(&cloud, &params, describer, MIN_OBJECT_POINTS).map_err(at("scene"))?;
        for o in found {
            let Some(code) = o.code else { continue };
            let probe = Detection {
                pixels: o.pixels,
                centroid: o.centroid,
                belief: gpsort_sort::Belief::uniform(names.names.len()),
                clearance: o.clearance,
            };
            let Some(key) = table.resolve(&probe) else {
                continue;
            };
            let model = &table.world().objects()[key as usize].model;
            out.push(SceneObject {
                code,
                category: model.category.clone(),
                instance: model.instance.clone(),
                clearance: o.clearance,
            });
        }
    }
    Ok(out)
}

/// The objects of scenes of `condition` built from `known` instances ([`scene_objects`],
/// the [`CALIBRATION_STREAM`]), each with its class.
pub fn scene_views(
    condition: &Condition,
    known: &[Arc<ObjectModel>],
    describer: &Describer,
    scenes: usize,
    seed: u64,
) -> Result<Vec<SceneView>> {
    let names = classes();
    Ok(scene_objects(
        condition,
        known,
        describer,
        scenes,
        seed,
        CALIBRATION_STREAM,
    )?
    .into_iter()
    .filter_map(|o| {
        Some(SceneView {
            truth: names.index(&o.category)?,
            code: o.code,
            instance: o.instance,
            clearance: o.clearance,
        })
    })
    .collect())
}

/// Calibrate both classifiers for the policies: instance-grouped cross-validation on the
/// training views at the final models' hyper-parameters (so each fold costs one fit, not an
/// optimisation); then τ and the view model from held-out beliefs — on the objects of
/// cluttered scenes of training instances, each classified by the fold model that never saw
/// it, because that is what the sorting loop meets (isolated turntable views are easier).
fn calibrate_policies(
    xtr: &gpsort_classify::Mat<f64>,
    ytr: &[usize],
    views: &[ViewDescriptors],
    clutter: &[SceneView],
    gp: &SavedModel,
    svm: &SavedModel,
    seed: u64,
    progress: &dyn Progress,
) -> Result<(Calibrations, calibrate::CrossValidation)> {
    let names = classes();
    let c = names.names.len();
    let bar = progress.stage(2 * CALIBRATION_FOLDS as u64, "calibration folds");
    let (gp_cv, svm_cv) = cross_validate_at(
        xtr,
        ytr,
        views,
        CALIBRATION_FOLDS,
        &names,
        (gp, svm),
        seed,
        &|| bar.step(),
    )?;
    drop(bar);
    let n_turntable = turntable_len(views)?;
    let settle = |cv: &calibrate::CrossValidation| -> Result<PolicyCalibration> {
        // The view model is of a look at an object standing alone: turntable views only.
        let alone = cv
            .heldout_first(n_turntable)
            .map_err(at("calibration folds"))?;
        let turntable = calibrate::calibrate(&alone, c, TAU_TARGET);
        let scenes = cv
            .classify_heldout(clutter)
            .map_err(at("calibration scenes"))?;
        if scenes.views.len() < MIN_CLUTTER_VIEWS {
            return Ok(PolicyCalibration {
                placed_tau: Some(turntable.tau),
                ..turntable
            });
        }
        // τ from what the loop first meets (objects in a heap); the view model from what a
        // look after a move gives (an object alone at a clear spot, like a turntable view).
        let mut cal = calibrate::calibrate(&scenes, c, TAU_TARGET);
        cal.source = format!(
            "τ: {} objects of cluttered training scenes; view model: {} turntable views",
            scenes.views.len(),
            alone.views.len()
        );
        cal.view_model = turntable.view_model;
        cal.turntable_accuracy = Some(turntable.heldout_accuracy);
        // The isolate policy: an object it placed alone looks like a turntable view; a first
        // look at an object found standing clear in a heap is trusted only if such held-out
        // objects reached the target.
        cal.placed_tau = Some(turntable.tau);
        let clear: Vec<SceneView> = clutter
            .iter()
            .filter(|v| v.clearance >= gpsort_sort::policy::CLEAR_GAP)
            .cloned()
            .collect();
        let clear = cv
            .classify_heldout(&clear)
            .map_err(at("calibration scenes"))?;
        cal.first_look_tau =
            calibrate::strict_threshold(&clear, c, TAU_TARGET, MIN_CLUTTER_VIEWS / 2);
        Ok(cal)
    };
    Ok((
        Calibrations {
            gp: settle(&gp_cv)?,
            svm: settle(&svm_cv)?,
        },
        gp_cv,
    ))
}

/// Both classifiers cross-validated by instance (`folds` instance-grouped folds) at the final
/// models' hyper-parameters, so that each fold costs one fit, not an optimisation: the GP keeps
/// its kernel and, when it has them, its per-class amplitudes; the SVM its C and γ. `on_fold`
/// is called before each fit.
#[allow(clippy::too_many_arguments)]
pub(crate) fn cross_validate_at(
    x: &gpsort_classify::Mat<f64>,
    y: &[usize],
    views: &[ViewDescriptors],
    folds: usize,
    names: &ClassMap,
    (gp, svm): (&SavedModel, &SavedModel),
    seed: u64,
    on_fold: &dyn Fn(),
) -> Result<(calibrate::CrossValidation, calibrate::CrossValidation)> {
    let gp_opts = match &gp.model {
        Model::Gp(g) => GpOptions {
            theta: Some(g.hyper()),
            model: ModelOptions {
                ard: g.kernel().is_ard(),
                class_amplitudes: g.has_class_amplitudes(),
            },
            seed,
            ..GpOptions::default()
        },
        _ => return Err(at("calibration")("the GP slot holds another model")),
    };
    let svm_opts = match &svm.model {
        Model::Svm(m) => SvmOptions {
            hyper: Some((m.c, m.gamma)),
            seed,
            ..SvmOptions::default()
        },
        _ => return Err(at("calibration")("the SVM slot holds another model")),
    };
    let gp_cv = calibrate::cross_validate(x.as_ref(), y, views, folds, |x, y| {
        on_fold();
        training::fit_gp(&x.to_owned(), y, names, &gp_opts)
    })
    .map_err(at("GP cross-validation"))?;
    let svm_cv = calibrate::cross_validate(x.as_ref(), y, views, folds, |x, y| {
        on_fold();
        training::fit_svm(&x.to_owned(), y, names, &svm_opts)
    })
    .map_err(at("SVM cross-validation"))?;
    Ok((gp_cv, svm_cv))
}

/// How well a novelty score separates held-out distractor views from held-out in-class views
/// (area under the ROC curve), for each candidate method, on training data only.
#[derive(Clone, Debug)]
pub struct NoveltyComparison {
    /// Mean distance to the nearest training codes (as many as the calibration kept).
    pub distance: f64,
    /// That over the mean distance to as many nearest distractor codes.
    pub ratio: f64,
    /// The method the model uses (the better of the two).
    pub chosen: novelty::Method,
    /// The GP's latent predictive variance.
    pub gp_variance: f64,
    /// One minus the GP's largest class probability.
    pub gp_confidence: f64,
    /// The kept score on the objects of cluttered scenes (`None` without calibration scenes).
    pub scenes: Option<SceneNovelty>,
    /// The distance score plus λ × (1 − the GP's largest class probability), held out, for
    /// each λ of [`CONFIDENCE_WEIGHTS`]: (λ, AUROC, distractors called unknown at the
    /// calibration's false-unknown cap).
    pub with_confidence: Vec<(f64, f64, usize)>,
}

/// Weights of the GP's doubt added to the distance score in [`NoveltyComparison::with_confidence`].
pub const CONFIDENCE_WEIGHTS: &[f64] = &[0.0, 0.1, 0.25, 0.5, 1.0, 2.0];

/// "Unknown" among other objects: the calibrated novelty of the segmented objects of scenes,
/// held out as the calibration holds views out ([`scene_novelty`]), counted apart for objects
/// that stand clear of their neighbours and objects that touch one: a segment pressed against
/// another is often a part of its object, or two objects, and its code may be like neither a
/// whole object nor a distractor.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SceneNovelty {
    /// Objects at least [`gpsort_sort::policy::CLEAR_GAP`] from every other segment.
    pub clear: UnknownCounts,
    /// Objects nearer another segment than that.
    pub touching: UnknownCounts,
    /// Area under the ROC curve of the score, distractors against in-class objects, all of
    /// them.
    pub auroc: f64,
}

/// How many in-class objects and distractors were scored, and how many of each called unknown.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct UnknownCounts {
    /// In-class objects scored.
    pub in_class: usize,
    /// Of them, called unknown.
    pub in_class_unknown: usize,
    /// Distractors scored.
    pub distractors: usize,
    /// Of them, called unknown.
    pub distractors_unknown: usize,
}

impl UnknownCounts {
    /// Count one object: a distractor or not, called unknown or not.
    fn add(&mut self, distractor: bool, unknown: bool) {
        let (scored, called) = if distractor {
            (&mut self.distractors, &mut self.distractors_unknown)
        } else {
            (&mut self.in_class, &mut self.in_class_unknown)
        };
        *scored += 1;
        *called += usize::from(unknown);
    }
}

impl SceneNovelty {
    /// The counts an object `clearance` metres from every other segment goes to.
    fn side(&mut self, clearance: f32) -> &mut UnknownCounts {
        if clearance >= gpsort_sort::policy::CLEAR_GAP {
            &mut self.clear
        } else {
            &mut self.touching
        }
    }

    /// "standing clear 11/29 in-class and 11/18 distractors unknown; touching another 36/78
    /// and 20/34; AUROC 0.570": the counts in one line.
    pub fn summary(&self) -> String {
        let (c, t) = (&self.clear, &self.touching);
        format!(
            "standing clear {}/{} in-class and {}/{} distractors unknown; touching another {}/{} \
             and {}/{}; AUROC {:.3}",
            c.in_class_unknown,
            c.in_class,
            c.distractors_unknown,
            c.distractors,
            t.in_class_unknown,
            t.in_class,
            t.distractors_unknown,
            t.distractors,
            self.auroc
        )
    }
}

/// The distractors among the segmented objects of `scenes` scenes of `condition` where the
/// distractors of `set` lie among its known instances (the [`DISTRACTOR_SCENE_STREAM`]).
pub fn distractors_in_scenes(
    condition: &Condition,
    set: &ObjectSet,
    describer: &Describer,
    scenes: usize,
    seed: u64,
) -> Result<Vec<SceneObject>> {
    let names = classes();
    let mixed: Vec<Arc<ObjectModel>> = set.known.iter().chain(&set.distractors).cloned().collect();
    Ok(scene_objects(
        condition,
        &mixed,
        describer,
        scenes,
        seed,
        DISTRACTOR_SCENE_STREAM,
    )?
    .into_iter()
    .filter(|o| names.index(&o.category).is_none())
    .collect())
}

/// The calibrated novelty of scene objects, each held out as [`novelty::calibrate`] holds a
/// view out: scored without the training and distractor codes of its fold — an in-class
/// object's instance fold (`views`, whose codes in this order made `model`), a distractor's
/// kind fold (`distractor_views`, likewise) —, counted apart for objects standing clear and
/// objects touching another. Objects of an instance or kind `model` was not calibrated on
/// are left out.
pub fn scene_novelty(
    model: &NoveltyModel,
    views: &[ViewDescriptors],
    distractor_views: &[ViewDescriptors],
    in_class: &[SceneView],
    distractors: &[SceneObject],
) -> Result<SceneNovelty> {
    let fold = calibrate::instance_folds(views, CALIBRATION_FOLDS);
    let dfold = distractor_folds(distractor_views);
    let instance_fold: HashMap<&str, usize> = views
        .iter()
        .zip(&fold)
        .map(|(v, &f)| (v.instance.as_str(), f))
        .collect();
    let group_fold: HashMap<&str, usize> = distractor_views
        .iter()
        .zip(&dfold)
        .map(|(v, &f)| (distractor_group(&v.instance), f))
        .collect();
    let held_out = |code: &[f32], f: usize| {
        model
            .novelty_without(
                code,
                |i| fold.get(i) == Some(&f),
                |j| dfold.get(j) == Some(&f),
            )
            .map_err(at("scene novelty"))
    };
    // Each object with its fold, clearance and whether it is a distractor.
    let seen = in_class.iter().filter_map(|v| {
        let f = *instance_fold.get(v.instance.as_str())?;
        Some((&v.code, f, v.clearance, false))
    });
    let others = distractors.iter().filter_map(|o| {
        let f = *group_fold.get(distractor_group(&o.instance))?;
        Some((&o.code, f, o.clearance, true))
    });
    let mut out = SceneNovelty::default();
    // Scores of in-class objects [0] and distractors [1].
    let mut scores: [Vec<f64>; 2] = Default::default();
    for (code, f, clearance, distractor) in seen.chain(others) {
        let n = held_out(code, f)?;
        out.side(clearance).add(distractor, n > 1.0);
        scores[usize::from(distractor)].push(n);
    }
    out.auroc = novelty::auroc(&scores[0], &scores[1]);
    Ok(out)
}

/// How many of the training `views` lead before the heap views (which [`describe`] appends):
/// the views of objects alone, which "unknown" and the view model are calibrated on. A view
/// of an object alone after a heap view is an error.
pub fn turntable_len(views: &[ViewDescriptors]) -> Result<usize> {
    let n = views.iter().take_while(|v| !v.heap).count();
    match views[n..].iter().find(|v| !v.heap) {
        Some(v) => Err(at("training views")(format!(
            "turntable view {} of {} follows a heap view",
            v.view, v.instance
        ))),
        None => Ok(n),
    }
}

/// The codes (one row per view of `views`) and the views of the objects alone, the heap
/// views left out ([`turntable_len`]): what "unknown" is calibrated on.
pub fn turntable_part<'a>(
    x: &gpsort_classify::Mat<f64>,
    views: &'a [ViewDescriptors],
) -> Result<(gpsort_classify::Mat<f64>, &'a [ViewDescriptors])> {
    let n = turntable_len(views)?;
    Ok((x.as_ref().subrows(0, n).to_owned(), &views[..n]))
}

/// The rows of a code matrix.
pub fn code_rows(x: &gpsort_classify::Mat<f64>) -> Vec<Vec<f32>> {
    (0..x.nrows())
        .map(|i| (0..x.ncols()).map(|j| x[(i, j)] as f32).collect())
        .collect()
}

/// Each distractor view's calibration fold: its kind's (cans, fruit, …), dealt round-robin in
/// the order the kinds first appear, so that a held-out distractor is scored against
/// distractors of other kinds only. The objects a user calls "unknown" are of categories the
/// simulator never made — a toy car, a drill, a tin of a shape no can generator draws — not
/// new instances of a simulated distractor category; scored with its own kind's other
/// instances at hand, a held-out distractor looks more "other" than such an object does, and the
/// threshold chosen on it is too high. Views whose instance names no kind are dealt by
/// instance.
pub fn distractor_folds(distractor_views: &[ViewDescriptors]) -> Vec<usize> {
    fn group(v: &ViewDescriptors) -> &str {
        distractor_group(&v.instance)
    }
    let mut groups: Vec<&str> = Vec::new();
    for v in distractor_views {
        if !groups.contains(&group(v)) {
            groups.push(group(v));
        }
    }
    distractor_views
        .iter()
        .map(|v| groups.iter().position(|g| *g == group(v)).unwrap_or(0) % CALIBRATION_FOLDS)
        .collect()
}

/// What a distractor instance is dealt to a fold with: its kind's name, or the instance id
/// when it names no kind.
fn distractor_group(instance: &str) -> &str {
    gpsort_world::distractors::Kind::of_instance(instance).map_or(instance, |k| k.name())
}

/// The novelty model of training codes `x` (one row per view of `views`), its threshold from
/// instance-grouped folds (the policy calibration's folds) against the distractor codes `xd`
/// (one row per view of `distractor_views`), dealt to folds round-robin by kind.
pub fn novelty_model(
    x: &gpsort_classify::Mat<f64>,
    views: &[ViewDescriptors],
    xd: &gpsort_classify::Mat<f64>,
    distractor_views: &[ViewDescriptors],
    shape: bool,
) -> Result<NoveltyModel> {
    // With shape, a code ends in the view's SHAPE_LEN shape values (`training::with_shape`).
    let shape_from = shape.then(|| x.ncols().saturating_sub(SHAPE_LEN));
    novelty::calibrate(
        &code_rows(x),
        &calibrate::instance_folds(views, CALIBRATION_FOLDS),
        &code_rows(xd),
        &distractor_folds(distractor_views),
        &novelty::Search::study(shape_from),
    )
    .map_err(at("novelty"))
}

/// [`novelty_model`], and the candidate methods (the GP's own uncertainty among them)
/// compared on the same held-out views.
fn calibrate_novelty(
    xtr: &gpsort_classify::Mat<f64>,
    views: &[ViewDescriptors],
    distractors: &gpsort_classify::Mat<f64>,
    distractor_views: &[ViewDescriptors],
    shape: bool,
    gp_cv: &calibrate::CrossValidation,
) -> Result<(NoveltyModel, NoveltyComparison)> {
    let model = novelty_model(xtr, views, distractors, distractor_views, shape)?;
    let dcodes = code_rows(distractors);
    let dfold = distractor_folds(distractor_views);
    // The GP's own uncertainty on the same held-out views: in-class views from the
    // cross-validation, distractors from the fold model of their fold.
    // `views` lead the cross-validated views (the heap views, if any, follow).
    let held = gp_cv
        .heldout_first(views.len())
        .map_err(at("novelty comparison"))?
        .views;
    let in_var: Vec<f64> = held.iter().map(|p| p.latent_var.unwrap_or(0.0)).collect();
    let in_conf: Vec<f64> = held.iter().map(|p| 1.0 - p.predicted().1).collect();
    let (mut d_var, mut d_conf) = (Vec::new(), Vec::new());
    for (code, &f) in dcodes.iter().zip(&dfold) {
        let b = gp_cv.models[f]
            .classify(code)
            .map_err(at("novelty comparison"))?;
        d_var.push(b.latent_var.unwrap_or(0.0));
        d_conf.push(1.0 - b.best().1);
    }
    let of = |m: novelty::Method| {
        model
            .calibration
            .auroc_by_method
            .iter()
            .find(|(k, _)| *k == m)
            .map_or(f64::NAN, |(_, a)| *a)
    };
    let comparison = NoveltyComparison {
        distance: of(novelty::Method::Distance),
        ratio: of(novelty::Method::Ratio),
        chosen: model.method,
        gp_variance: novelty::auroc(&in_var, &d_var),
        gp_confidence: novelty::auroc(&in_conf, &d_conf),
        scenes: None,
        with_confidence: with_confidence(&model, views, &dcodes, &dfold, &in_conf, &d_conf)?,
    };
    Ok((model, comparison))
}

/// [`NoveltyComparison::with_confidence`]: the model's held-out distance scores (its k and
/// shape weight) plus λ × the GP's held-out doubt.
fn with_confidence(
    model: &NoveltyModel,
    views: &[ViewDescriptors],
    dcodes: &[Vec<f32>],
    dfold: &[usize],
    in_doubt: &[f64],
    d_doubt: &[f64],
) -> Result<Vec<(f64, f64, usize)>> {
    // The model holds the training codes weighted, in the order of `views`.
    let codes: Vec<Vec<f32>> = model
        .codes
        .chunks_exact(model.dim)
        .map(<[f32]>::to_vec)
        .collect();
    let dcodes: Vec<Vec<f32>> = dcodes
        .iter()
        .map(|c| model.as_stored(c).into_owned())
        .collect();
    let fold = calibrate::instance_folds(views, CALIBRATION_FOLDS);
    let held = novelty::held_out_scores(
        novelty::Method::Distance,
        &codes,
        &fold,
        &dcodes,
        dfold,
        model.k,
    )
    .map_err(at("novelty comparison"))?;
    let plus = |scores: &[f64], doubt: &[f64], l: f64| -> Vec<f64> {
        scores.iter().zip(doubt).map(|(d, c)| d + l * c).collect()
    };
    let mut out = Vec::new();
    for &l in CONFIDENCE_WEIGHTS {
        let h = novelty::HeldOut {
            in_class: plus(&held.in_class, in_doubt, l),
            distractors: plus(&held.distractors, d_doubt, l),
        };
        let caught = novelty::choose_threshold(&h, novelty::MAX_FALSE_UNKNOWN)
            .map_or(0, |(_, c)| c.distractors_unknown);
        out.push((l, novelty::auroc(&h.in_class, &h.distractors), caught));
    }
    Ok(out)
}

/// Fewer segmented objects than this and the policies are calibrated on turntable views.
const MIN_CLUTTER_VIEWS: usize = 30;

/// Learn the codebook and both classifiers on the training views; evaluate on the test views.
pub fn train(
    cfg: &StudyConfig,
    set: &ObjectSet,
    views: &Views,
    encoder: Encoder,
    k: usize,
    progress: &dyn Progress,
) -> Result<Trained> {
    let names = classes();
    let t = Instant::now();
    let codebook = cfg
        .learn_codebook(&views.train, k)
        .map_err(at("codebook"))?;
    let codebook_took = t.elapsed();
    let shape = views.descriptors.shape;
    let xtr = training::codes(&views.train, &codebook, encoder, shape).map_err(at("encoding"))?;
    let xte = training::codes(&views.test, &codebook, encoder, shape).map_err(at("encoding"))?;
    let ytr = training::labels(&views.train, &names).map_err(at("labels"))?;
    let yte = training::labels(&views.test, &names).map_err(at("labels"))?;
    let t = Instant::now();
    let gp_opts = cfg.gp_options();
    let gp = training::fit_gp(&xtr, &ytr, &names, &gp_opts).map_err(at("GP"))?;
    let gp_took = t.elapsed();
    let t = Instant::now();
    let svm_opts = cfg.svm_options();
    let svm = training::fit_svm(&xtr, &ytr, &names, &svm_opts).map_err(at("SVM"))?;
    let svm_took = t.elapsed();
    let gp_eval = evaluate_views(&gp, xte.as_ref(), &yte, &views.test).map_err(at("GP test"))?;
    let svm_eval = evaluate_views(&svm, xte.as_ref(), &yte, &views.test).map_err(at("SVM test"))?;
    let t = Instant::now();
    let describer = Describer {
        spec: views.descriptors.clone(),
        codebook: codebook.clone(),
        encoder,
        novelty: None,
    };
    let known = &set.known;
    let clutter = scene_views(
        &CONDITIONS[1],
        known,
        &describer,
        calibration_scenes(cfg.quick),
        cfg.seed,
    )?;
    let (calibration, gp_cv) = calibrate_policies(
        &xtr,
        &ytr,
        &views.train,
        &clutter,
        &gp,
        &svm,
        cfg.seed,
        progress,
    )?;
    let xd =
        training::codes(&views.distractors, &codebook, encoder, shape).map_err(at("encoding"))?;
    // "Unknown" is calibrated on the turntable views alone: measured with the heap views
    // held out or kept as neighbours, it caught fewer held-out distractors (docs/classify.md,
    // "Views from heaps").
    let (xnov, turntable) = turntable_part(&xtr, &views.train)?;
    let (novelty, mut novelty_methods) =
        calibrate_novelty(&xnov, turntable, &xd, &views.distractors, shape, &gp_cv)?;
    if !clutter.is_empty() {
        let scenes = calibration_scenes(cfg.quick);
        let distractors = distractors_in_scenes(&CONDITIONS[1], set, &describer, scenes, cfg.seed)?;
        novelty_methods.scenes = Some(scene_novelty(
            &novelty,
            turntable,
            &views.distractors,
            &clutter,
            &distractors,
        )?);
    }
    let calibration_took = t.elapsed();
    let mut known_ids: Vec<String> = known.iter().map(|m| m.instance.clone()).collect();
    known_ids.sort();
    let (gp_tau, svm_tau) = (calibration.gp.tau, calibration.svm.tau);
    let bundle = Bundle {
        descriptors: views.descriptors.clone(),
        codebook,
        encoder,
        gp,
        svm,
        seed: cfg.seed,
        calibration: Some(calibration),
        novelty: Some(Arc::new(novelty)),
        split: Some(StudySplit {
            seed: cfg.seed,
            quick: cfg.quick,
            meshes: cfg.meshes_label(),
            known: known_ids,
            recipe: Some(cfg.recipe()),
        }),
    };
    Ok(Trained {
        bundle,
        gp: gp_eval,
        svm: svm_eval,
        codebook_took,
        gp_took,
        svm_took,
        calibration_took,
        gp_tau,
        svm_tau,
        novelty_methods,
    })
}

/// Policies from their names (all five when `specs` is empty), set up with a classifier's
/// calibration when the bundle has one: its τ for `gp-ipm`/`fused` named without a τ, and its
/// view model for `info-gain`.
pub fn policies(
    specs: &[String],
    calibration: Option<&PolicyCalibration>,
    classes: usize,
) -> Result<Vec<Policy>> {
    let named: Vec<(PolicyKind, bool)> = if specs.is_empty() {
        PolicyKind::all().into_iter().map(|k| (k, false)).collect()
    } else {
        specs
            .iter()
            .map(|s| Ok((s.parse::<PolicyKind>()?, s.contains(':'))))
            .collect::<Result<_>>()?
    };
    Ok(named
        .into_iter()
        .map(|(kind, explicit)| match calibration {
            Some(c) => c.policy(kind, explicit),
            None => Policy::new(kind, classes),
        })
        .collect())
}

/// A sorting condition of Table I.
#[derive(Clone, Copy, Debug)]
pub struct Condition {
    /// Name in tables.
    pub name: &'static str,
    /// Objects per scene.
    pub objects: usize,
    /// Arrangement.
    pub arrangement: Arrangement,
}

/// The paper's two conditions: 9 objects apart, 14 in a heap.
pub const CONDITIONS: [Condition; 2] = [
    Condition {
        name: "uncluttered",
        objects: 9,
        arrangement: Arrangement::Uncluttered,
    },
    Condition {
        name: "cluttered",
        objects: 14,
        arrangement: Arrangement::Cluttered,
    },
];

/// The world of scene `seed` under `condition`, made of `objects`.
pub fn scene(condition: &Condition, objects: &[Arc<ObjectModel>], seed: u64) -> Result<World> {
    let spec = SceneSpec {
        objects: condition.objects,
        arrangement: condition.arrangement,
        ..SceneSpec::default()
    };
    let (world, _) = World::new(spec, objects, seed)
        .map_err(at(format!("building {} scene {seed}", condition.name)))?;
    Ok(world)
}

/// Segments smaller than this are sensor debris, not objects.
pub const MIN_OBJECT_POINTS: usize = 150;

/// The perception pipeline of a bundle with one of its classifiers.
pub fn pipeline<C: ViewClassifier>(describer: &Describer, classifier: C) -> Pipeline<C> {
    Pipeline::new(
        gpsort_segment::Params::default(),
        describer.clone(),
        classifier,
        MIN_OBJECT_POINTS,
    )
}

/// The seeds of the sorting experiment's `scenes` scenes for a study seeded `seed`:
/// `seed · 10 000 + 0, 1, …` (apart from every other stream of the study up to
/// [`MAX_SORTING_SCENES`]; the demo's Table I and `gpsort experiment sorting` run the same
/// scenes).
pub fn scene_seeds(seed: u64, scenes: usize) -> Vec<u64> {
    stream_seeds(seed, 0, scenes)
}

/// Run `policies` with `classifier` on `scenes` seeded scenes of `condition`, built from
/// `objects`, acting with `hand` (its draws seeded by each scene's seed, which is the
/// episode's); `label` names the run's progress stage. Intervals are by instance.
#[allow(clippy::too_many_arguments)]
pub fn sorting(
    condition: &Condition,
    objects: &[Arc<ObjectModel>],
    describer: &Describer,
    classifier: &SavedModel,
    policies: &[Policy],
    seeds: &[u64],
    hand: &Hand,
    label: &str,
    progress: &dyn Progress,
) -> Result<Vec<PolicyRuns>> {
    let bar = progress.stage((seeds.len() * policies.len()) as u64, label);
    let names = classes().names;
    let runs = experiment::run_by_instance(
        seeds,
        policies,
        &EpisodeConfig::default(),
        |seed| {
            let world = scene(condition, objects, seed).map_err(|e| e.to_string())?;
            let camera = world.default_camera();
            Ok((
                SimTable::new(world, camera, names.clone()).with_hand(*hand, seed),
                pipeline(describer, classifier),
            ))
        },
        |table: &SimTable, key| table.world().object(key).map(|o| o.model.instance.clone()),
        |_| bar.step(),
    )
    .map_err(at("sorting"))?;
    drop(bar);
    Ok(runs)
}

/// Write a bundle into `dir/model`.
pub fn save_bundle(bundle: &Bundle, dir: &Path) -> Result<PathBuf> {
    let path = dir.join("model");
    bundle
        .save(&path)
        .map_err(at(format!("saving the model to {}", path.display())))?;
    Ok(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scene_seeds_follow_the_study_seed_and_do_not_overlap_between_studies() {
        assert_eq!(scene_seeds(2016, 3), [20_160_000, 20_160_001, 20_160_002]);
        let a = scene_seeds(1, 200);
        let b = scene_seeds(2, 200);
        assert!(a.iter().all(|s| !b.contains(s)));
    }

    /// The study's radii reach the descriptors (and so every bundle it saves, `gpsort learn`'s
    /// too); the normals stay inside the FPFH's support, and the report says both.
    #[test]
    fn the_study_describes_with_its_own_radii() {
        let mut cfg = StudyConfig::new(true, 1, None);
        let spec = cfg.descriptors();
        assert_eq!(spec.fpfh.radius, cfg.fpfh_radius);
        assert_eq!(
            spec.fpfh.normals.neighbourhood,
            gpsort_features::Neighbourhood::Radius(cfg.normal_radius)
        );
        assert!(cfg.normal_radius < cfg.fpfh_radius);
        assert_eq!(spec.shape, cfg.shape);
        assert_eq!(spec.voxel, DescriptorSpec::default().voxel);
        cfg.fpfh_radius = 0.025;
        cfg.normal_radius = 0.01;
        assert_eq!(
            cfg.descriptors().summary(),
            "FPFH r = 0.025 m, normals over r = 0.01 m, on a 0.005 m voxel grid"
        );
    }

    /// Training instances and distractors are captured resting as well as upright; the
    /// unseen instances' test views are the paper's upright turntable only.
    #[test]
    fn training_captures_resting_poses_and_the_test_stays_upright() {
        for quick in [true, false] {
            let cfg = StudyConfig::new(quick, 1, None);
            let (train, test) = (cfg.capture(), cfg.test_capture());
            let resting = train.resting.as_ref().expect("resting poses in training");
            assert!(resting.drops > 0 && resting.upside_down);
            assert_eq!(test.resting, None);
            assert_eq!(
                train.views_per_object(),
                test.views_per_object() + resting.drops * resting.yaws_deg().len()
            );
            let lo = cfg.elevations.iter().copied().fold(f32::INFINITY, f32::min);
            let hi = cfg.elevations.iter().copied().fold(0.0, f32::max);
            assert!((lo..=hi).contains(&resting.elevation_deg));
            assert_eq!(cfg.distractor_capture().resting.as_ref(), Some(resting));
            assert_eq!(train.elevations_deg, test.elevations_deg);
        }
    }

    #[test]
    fn the_views_of_objects_alone_lead_and_one_after_a_heap_view_is_an_error() {
        let heap = |category: &str, instance: &str| ViewDescriptors {
            heap: true,
            ..view(category, instance)
        };
        let mut views = vec![view("mug", "m0"), view("mug", "m1"), heap("mug", "m0")];
        assert_eq!(turntable_len(&views).unwrap(), 2);
        assert_eq!(turntable_len(&views[..2]).unwrap(), 2);
        assert_eq!(turntable_len(&views[2..]).unwrap(), 0);
        assert_eq!(turntable_len(&[]).unwrap(), 0);
        views.push(view("bowl", "b0"));
        let err = turntable_len(&views).unwrap_err().to_string();
        assert!(err.contains("view 0 of b0 follows a heap view"), "{err}");
    }

    #[test]
    fn heaps_stay_below_the_calibration_seeds_and_none_are_built_of_nothing() {
        let mut cfg = StudyConfig::new(true, 1, None);
        let empty = ObjectSet {
            known: Vec::new(),
            unknown: Vec::new(),
            skipped: Vec::new(),
            distractors: Vec::new(),
        };
        let (views, count) =
            describe_heaps(&cfg, &empty, &cfg.descriptors(), &crate::progress::Quiet).unwrap();
        assert!(views.is_empty());
        assert_eq!(count.scenes, 0);
        cfg.heap_scenes = (CALIBRATION_STREAM - HEAP_STREAM) as usize + 1;
        let err = describe_heaps(&cfg, &empty, &cfg.descriptors(), &crate::progress::Quiet)
            .unwrap_err()
            .to_string();
        assert!(err.contains("2001 heaps asked for, at most 2000"), "{err}");
        let last = stream_seeds(1, HEAP_STREAM, 2000).pop().unwrap();
        assert!(last < stream_seeds(1, CALIBRATION_STREAM, 1)[0]);
    }

    #[test]
    fn ablation_variants_start_with_the_main_design_and_try_each_encoder_once() {
        let cfg = StudyConfig::new(true, 1, None);
        let v = crate::ablation::variants(&cfg);
        assert_eq!(v[0].encoder.to_string(), cfg.encoder.to_string());
        assert_eq!(
            (v[0].k, v[0].ard, v[0].shape),
            (cfg.codebook_k, false, cfg.shape)
        );
        let mut encoders: Vec<String> = v
            .iter()
            .filter(|x| x.group == crate::ablation::Group::Encoder)
            .map(|x| x.encoder.to_string())
            .collect();
        let n = encoders.len();
        encoders.sort();
        encoders.dedup();
        assert_eq!((n, encoders.len()), (5, 5));
    }

    fn view(category: &str, instance: &str) -> ViewDescriptors {
        ViewDescriptors {
            category: category.into(),
            instance: instance.into(),
            view: 0,
            points: 0,
            rows: Vec::new(),
            shape: Default::default(),
            sensor: None,
            heap: false,
        }
    }

    fn calibration(tau: f64) -> PolicyCalibration {
        PolicyCalibration {
            tau,
            target: TAU_TARGET,
            heldout_accuracy: 0.9,
            views: 10,
            above_tau: 5,
            view_model: gpsort_sort::ViewModel::symmetric(5, 0.9),
            source: String::new(),
            turntable_accuracy: None,
            placed_tau: Some(0.6),
            first_look_tau: None,
        }
    }

    #[test]
    fn policies_by_name_take_the_calibrated_tau_unless_one_is_named() {
        let all = policies(&[], None, 5).unwrap();
        let kinds: Vec<PolicyKind> = all.iter().map(|p| p.kind).collect();
        assert_eq!(kinds, PolicyKind::all());

        let cal = calibration(0.83);
        let named = ["gp-ipm".to_string(), "gp-ipm:0.5".into(), "isolate".into()];
        let got: Vec<PolicyKind> = policies(&named, Some(&cal), 5)
            .unwrap()
            .iter()
            .map(|p| p.kind)
            .collect();
        assert_eq!(
            got,
            [
                PolicyKind::GpIpm { tau: 0.83 },
                PolicyKind::GpIpm { tau: 0.5 },
                PolicyKind::Isolate { tau: 0.6 },
            ]
        );
        let bad = policies(&["greedy".to_string()], None, 5).unwrap_err();
        assert!(matches!(bad, StudyError::Policy(_)), "{bad}");
    }

    #[test]
    fn scene_objects_are_scored_without_their_fold_and_counted_by_clearance() {
        // Instance folds: bottles b0..b3 → 0..3, mugs m0..m3 → 0..3. Every training code is
        // 5 but b0's, which is 0.
        let views: Vec<ViewDescriptors> = ["b0", "b1", "b2", "b3", "m0", "m1", "m2", "m3"]
            .iter()
            .map(|i| view(if i.starts_with('b') { "bottle" } else { "mug" }, i))
            .collect();
        let distractor_views = [view("other", "other/can/1"), view("other", "other/fruit/2")];
        let model = NoveltyModel {
            method: novelty::Method::Distance,
            dim: 1,
            shape: None,
            codes: vec![0.0, 5.0, 5.0, 5.0, 5.0, 5.0, 5.0, 5.0],
            other: Vec::new(),
            k: 1,
            threshold: 2.0,
            calibration: Default::default(),
        };
        let seen = |code: f32, instance: &str, clearance: f32| SceneView {
            code: vec![code],
            truth: 0,
            instance: instance.into(),
            clearance,
        };
        let other = |code: f32, instance: &str, clearance: f32| SceneObject {
            code: vec![code],
            category: "other".into(),
            instance: instance.into(),
            clearance,
        };
        let in_class = [
            // On b0's own code, but b0's fold is held out: 5 away, novelty 2.5.
            seen(0.0, "b0", 0.05),
            // m1 held out, the others of its class still at 5: novelty 0.
            seen(5.0, "m1", 0.0),
            // An instance the model never had: left out.
            seen(0.0, "bowl/x", 0.05),
        ];
        let distractors = [
            // A can (fold 0) on the training codes: novelty 0.
            other(5.0, "other/can/9", 0.001),
            // A fruit (fold 1) far from them: novelty 7.5.
            other(20.0, "other/fruit/3", 0.05),
            // A kind the calibration never had: left out.
            other(20.0, "other/ball/4", 0.05),
        ];
        let sc = scene_novelty(&model, &views, &distractor_views, &in_class, &distractors).unwrap();
        let counts = |i, iu, d, du| UnknownCounts {
            in_class: i,
            in_class_unknown: iu,
            distractors: d,
            distractors_unknown: du,
        };
        assert_eq!(sc.clear, counts(1, 1, 1, 1));
        assert_eq!(sc.touching, counts(1, 0, 1, 0));
        // In-class scores 2.5 and 0, distractors 0 and 7.5: 2.5 of 4 pairs ordered right.
        assert!((sc.auroc - 0.625).abs() < 1e-12, "{}", sc.auroc);
    }

    #[test]
    fn distractor_views_of_one_kind_share_a_fold() {
        let views: Vec<ViewDescriptors> = [
            "other/can/1",
            "other/can/1",
            "other/fruit/2",
            "other/banana/3",
            "other/can/7",
            "other/tool/4",
            "other/toy/5",
            "other/ball/6",
            "other/fruit/8",
        ]
        .iter()
        .map(|i| view("other", i))
        .collect();
        // Kinds in order of appearance: can 0, fruit 1, banana 2, tool 3, toy 4 → 0, ball 5 → 1.
        assert_eq!(distractor_folds(&views), [0, 0, 1, 2, 0, 3, 0, 1, 1]);
        // Instances that name no kind are grouped by instance.
        let views: Vec<ViewDescriptors> = ["a", "a", "b", "c", "c", "d", "e", "e"]
            .iter()
            .map(|i| view("other", i))
            .collect();
        assert_eq!(distractor_folds(&views), [0, 0, 1, 2, 2, 3, 0, 0]);
    }

    #[test]
    fn the_object_set_is_seeded_and_never_tests_on_a_training_instance() {
        let cfg = StudyConfig::new(true, 7, None);
        let set = object_set(&cfg).unwrap();
        let known: Vec<&str> = set.known.iter().map(|m| m.instance.as_str()).collect();
        let unknown: Vec<&str> = set.unknown.iter().map(|m| m.instance.as_str()).collect();
        assert_eq!(known.len() + unknown.len(), 5 * cfg.per_category);
        assert!(unknown.iter().all(|u| !known.contains(u)));
        for category in classes().names {
            let held_out = set.unknown.iter().filter(|m| m.category == category);
            assert!(held_out.count() >= 1, "{category} has unseen instances");
        }
        assert_eq!(set.distractors.len(), cfg.distractors);

        let again = object_set(&cfg).unwrap();
        let again: Vec<&str> = again.unknown.iter().map(|m| m.instance.as_str()).collect();
        assert_eq!(unknown, again);
    }

    #[test]
    fn a_scene_holds_its_condition_s_objects() {
        let set = object_set(&StudyConfig::new(true, 7, None)).unwrap();
        let world = scene(&CONDITIONS[0], &set.known, 3).unwrap();
        assert_eq!(world.objects().len(), CONDITIONS[0].objects);
        let err = scene(&CONDITIONS[1], &[], 3).unwrap_err();
        assert!(
            err.to_string().starts_with("building cluttered scene 3"),
            "{err}"
        );
    }
}
