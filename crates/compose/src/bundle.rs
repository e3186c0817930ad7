//! A trained perception model on disk: codebook, GP and SVM, and the descriptor settings they
//! were trained with, in one versioned directory.
//!
//! ```text
//! model/
//!   bundle.json     format name and version, descriptor and encoder settings, class names
//!   codebook.json   the k-means codebook (gpsort-features' own versioned format)
//!   gp.model        the GP classifier (gpsort-classify's checksummed format)
//!   svm.model       the SVM baseline
//!   novelty.json    training codes and the calibrated novelty threshold (version 2; optional)
//! ```
//!
//! Version 2 added `novelty.json` and the manifest's `split` (the simulated study that chose
//! the training instances); version 1 bundles load with neither. The split's `recipe` (how the
//! training views were made: instances per class, turntable step, drops, heaps, distractors)
//! is optional within version 2: bundles written before it load without it.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use gpsort_classify::{Par, SavedModel};
use gpsort_features::shape::SHAPE_LEN;
use gpsort_features::{Codebook, Encoder, FpfhParams, FpfhVariant, NormalParams};
use serde::{Deserialize, Serialize};

use crate::calibrate::PolicyCalibration;
use crate::novelty::NoveltyModel;
use crate::pipeline::Describer;
use crate::training::DescriptorSpec;

/// Name written in every bundle manifest.
pub const FORMAT_NAME: &str = "gpsort-model-bundle";
/// Version written by this build, and the newest it reads. 2 added the novelty model; 3 lets
/// it weight the codes' shape part (a reader of 2 would score such a model unweighted).
pub const FORMAT_VERSION: u32 = 3;

/// Why a bundle cannot be read or written.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// File system trouble.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What failed.
        source: std::io::Error,
    },
    /// The manifest is not a bundle manifest this build understands.
    #[error("{path}: {why}")]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        why: String,
    },
    /// A part failed to load or save.
    #[error("{path}: {source}")]
    Part {
        /// The part's file.
        path: PathBuf,
        /// Its error.
        source: Box<dyn std::error::Error + Send + Sync>,
    },
}

#[derive(Serialize, Deserialize)]
struct Manifest {
    format: String,
    version: u32,
    classes: Vec<String>,
    fpfh_radius: f64,
    normal_radius: f64,
    fpfh_variant: String,
    voxel: Option<f32>,
    encoder: String,
    seed: u64,
    /// Whether codes end with the view's shape (absent in older bundles: no).
    #[serde(default)]
    shape: bool,
    /// Absent in bundles written before the policies were calibrated.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    calibration: Option<Calibrations>,
    /// Absent in version 1 bundles and in models not trained on a simulated study.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    split: Option<StudySplit>,
}

/// The simulated study a bundle's training instances came from: `experiment` and `sort`
/// rebuild its split into seen and unseen instances from these, and refuse settings that
/// would rebuild another (testing on instances the model was trained on).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StudySplit {
    /// The study's seed.
    pub seed: u64,
    /// Whether it was the quick study.
    pub quick: bool,
    /// The mesh library it used, as given (`None`: procedural objects only).
    pub meshes: Option<String>,
    /// The instance ids it trained on, sorted.
    pub known: Vec<String>,
    /// How the training views were made beyond the split (`None` in bundles written before it
    /// was recorded: the study's defaults of the time).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub recipe: Option<StudyRecipe>,
}

/// The settings of a study's training capture that do not change which instances train but do
/// change the model: recorded so that a model says how it was made (a development example may
/// change any of them; `gpsort demo` uses the study's defaults).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StudyRecipe {
    /// Procedural instances per category.
    pub per_category: usize,
    /// Share of each category's instances held out as unseen.
    pub unknown_fraction: f32,
    /// Camera elevations of the turntable capture, degrees.
    pub elevations: Vec<f32>,
    /// Turntable step of the upright training views, degrees.
    pub yaw_step_deg: f32,
    /// Resting-pose drops per instance (0: upright views only).
    pub drops: usize,
    /// Simulated heaps whose whole objects were added to the training views.
    pub heap_scenes: usize,
    /// Simulated distractor objects that calibrated "unknown".
    pub distractors: usize,
    /// Whether the sensor, distance, elevation and resolution were drawn per view.
    pub sensor_variety: bool,
}

impl StudySplit {
    /// Why a study of `seed` and `quick` that trains on the instances `known` (built from the
    /// mesh library `meshes`) is not this one (`None`: it is). Mesh libraries are compared by
    /// the instances they give, not by how their path is spelled.
    pub fn mismatch(
        &self,
        seed: u64,
        quick: bool,
        meshes: Option<&str>,
        known: &[String],
    ) -> Option<String> {
        let mut why = Vec::new();
        if seed != self.seed {
            why.push(format!(
                "--seed {seed}, but the model's study used {}",
                self.seed
            ));
        }
        if quick != self.quick {
            why.push(format!(
                "{}, but the model came from {}",
                if quick { "--quick" } else { "no --quick" },
                if self.quick {
                    "a --quick study"
                } else {
                    "a full study"
                }
            ));
        }
        // Order does not matter (a hand-written or older manifest need not be sorted).
        let (mut k, mut ours) = (known.to_vec(), self.known.clone());
        k.sort();
        ours.sort();
        if why.is_empty() && k != ours {
            why.push(format!(
                "meshes {} give other training instances than the model's study (meshes {})",
                meshes.unwrap_or("none"),
                self.meshes.as_deref().unwrap_or("none")
            ));
        }
        (!why.is_empty()).then(|| why.join("; "))
    }
}

/// Each classifier's policy settings, from held-out training views ([`crate::calibrate`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Calibrations {
    /// For the GP's probabilities.
    pub gp: PolicyCalibration,
    /// For the SVM's.
    pub svm: PolicyCalibration,
}

/// Which of a bundle's two classifiers.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Which {
    /// The Gaussian-process classifier (the paper's).
    #[default]
    Gp,
    /// The SVM baseline.
    Svm,
}

impl std::fmt::Display for Which {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Which::Gp => "gp",
            Which::Svm => "svm",
        })
    }
}

/// Everything perception needs besides the segmentation parameters.
pub struct Bundle {
    /// How views are described.
    pub descriptors: DescriptorSpec,
    /// The codebook.
    pub codebook: Codebook,
    /// The encoder.
    pub encoder: Encoder,
    /// The GP classifier.
    pub gp: SavedModel,
    /// The SVM baseline.
    pub svm: SavedModel,
    /// Seed the bundle was trained with.
    pub seed: u64,
    /// τ and view models for the policies (`None` in bundles from before they existed).
    pub calibration: Option<Calibrations>,
    /// What is unknown ([`crate::novelty`]; `None` in version 1 bundles).
    pub novelty: Option<Arc<NoveltyModel>>,
    /// The simulated study the training instances came from (`None`: not recorded).
    pub split: Option<StudySplit>,
}

fn part<E: std::error::Error + Send + Sync + 'static>(path: &Path) -> impl FnOnce(E) -> Error {
    let path = path.to_owned();
    move |e| Error::Part {
        path,
        source: Box::new(e),
    }
}

/// The novelty model's file in a bundle.
pub const NOVELTY_FILE: &str = "novelty.json";

/// Write `text` to `path` atomically ([`gpsort_atomic::write`]).
fn write_atomic(path: &Path, text: &str) -> Result<(), Error> {
    let io = |source| Error::Io {
        path: path.to_owned(),
        source,
    };
    gpsort_atomic::write(path, text.as_bytes()).map_err(io)
}

impl Bundle {
    /// Class names, shared by both classifiers.
    pub fn classes(&self) -> &[String] {
        &self.gp.classes.names
    }

    /// One of the two classifiers.
    pub fn classifier(&self, which: Which) -> &SavedModel {
        match which {
            Which::Gp => &self.gp,
            Which::Svm => &self.svm,
        }
    }

    /// One of the two classifiers, owned (the bundle is used up).
    pub fn into_classifier(self, which: Which) -> SavedModel {
        match which {
            Which::Gp => self.gp,
            Which::Svm => self.svm,
        }
    }

    /// That classifier's policy settings (`None` in bundles from before they existed).
    pub fn policy_calibration(&self, which: Which) -> Option<&PolicyCalibration> {
        self.calibration.as_ref().map(|c| match which {
            Which::Gp => &c.gp,
            Which::Svm => &c.svm,
        })
    }

    /// The bundle with "unknown" moved: an object is unknown when its novelty is above
    /// `factor` times the calibrated threshold ([`NoveltyModel::scale_threshold`]; the model is
    /// moved in place, not copied, when the bundle holds it alone); a bundle without a novelty
    /// model is returned as it is.
    pub fn with_unknown_above(
        mut self,
        factor: f64,
    ) -> Result<Bundle, crate::novelty::NoveltyError> {
        match &mut self.novelty {
            Some(n) => Arc::make_mut(n).scale_threshold(factor)?,
            None => {
                crate::novelty::check_factor(factor)?;
            }
        }
        Ok(self)
    }

    /// The describer for this bundle's codebook and settings.
    pub fn describer(&self) -> Describer {
        Describer {
            spec: self.descriptors.clone(),
            codebook: self.codebook.clone(),
            encoder: self.encoder,
            novelty: self.novelty.clone(),
        }
    }

    /// Write the bundle into `dir` (created if needed); each file is written atomically.
    pub fn save(&self, dir: &Path) -> Result<(), Error> {
        std::fs::create_dir_all(dir).map_err(|source| Error::Io {
            path: dir.to_owned(),
            source,
        })?;
        let normal_radius = match self.descriptors.fpfh.normals.neighbourhood {
            gpsort_features::Neighbourhood::Radius(r) => r,
            gpsort_features::Neighbourhood::Knn(_) => {
                return Err(Error::Format {
                    path: dir.to_owned(),
                    why: "bundles store radius normals only".into(),
                });
            }
        };
        let manifest = Manifest {
            format: FORMAT_NAME.into(),
            version: FORMAT_VERSION,
            classes: self.classes().to_vec(),
            fpfh_radius: self.descriptors.fpfh.radius,
            normal_radius,
            fpfh_variant: self.descriptors.fpfh.variant.to_string(),
            voxel: self.descriptors.voxel,
            encoder: self.encoder.to_string(),
            seed: self.seed,
            shape: self.descriptors.shape,
            calibration: self.calibration.clone(),
            split: self.split.clone(),
        };
        let cb = dir.join("codebook.json");
        self.codebook.save(&cb).map_err(part(&cb))?;
        let gp = dir.join("gp.model");
        self.gp.save(&gp).map_err(part(&gp))?;
        let svm = dir.join("svm.model");
        self.svm.save(&svm).map_err(part(&svm))?;
        let novelty = dir.join(NOVELTY_FILE);
        match &self.novelty {
            Some(m) => write_atomic(
                &novelty,
                &serde_json::to_string(m.as_ref()).expect("novelty serialises"),
            )?,
            // A stale file from an earlier model in the same directory must not be read back.
            None if novelty.exists() => {
                std::fs::remove_file(&novelty).map_err(|source| Error::Io {
                    path: novelty.clone(),
                    source,
                })?
            }
            None => {}
        }
        let text = serde_json::to_string_pretty(&manifest).expect("manifest serialises");
        write_atomic(&dir.join("bundle.json"), &text)
    }

    /// Read a bundle written by [`Bundle::save`]; other formats and newer versions are refused.
    pub fn load(dir: &Path) -> Result<Bundle, Error> {
        let path = dir.join("bundle.json");
        let text = std::fs::read_to_string(&path).map_err(|source| Error::Io {
            path: path.clone(),
            source,
        })?;
        let bad = |why: String| Error::Format {
            path: path.clone(),
            why,
        };
        let m: Manifest = serde_json::from_str(&text)
            .map_err(|e| bad(format!("not a gpsort model bundle manifest: {e}")))?;
        if m.format != FORMAT_NAME {
            return Err(bad(format!(
                "format is {:?}, not {FORMAT_NAME:?}",
                m.format
            )));
        }
        if m.version > FORMAT_VERSION {
            return Err(bad(format!(
                "bundle version {} is newer than this gpsort reads ({FORMAT_VERSION}); upgrade gpsort",
                m.version
            )));
        }
        let variant: FpfhVariant = m
            .fpfh_variant
            .parse()
            .map_err(|_| bad(format!("unknown FPFH variant {:?}", m.fpfh_variant)))?;
        let encoder: Encoder = m
            .encoder
            .parse()
            .map_err(|_| bad(format!("unknown encoder {:?}", m.encoder)))?;
        let cb = dir.join("codebook.json");
        let codebook = Codebook::load(&cb).map_err(part(&cb))?;
        let gp_path = dir.join("gp.model");
        let gp = SavedModel::load(&gp_path, Par::Seq).map_err(part(&gp_path))?;
        let svm_path = dir.join("svm.model");
        let svm = SavedModel::load(&svm_path, Par::Seq).map_err(part(&svm_path))?;
        let novelty_path = dir.join(NOVELTY_FILE);
        let novelty = if m.version >= 2 && novelty_path.exists() {
            let text = std::fs::read_to_string(&novelty_path).map_err(|source| Error::Io {
                path: novelty_path.clone(),
                source,
            })?;
            let model: NoveltyModel = serde_json::from_str(&text).map_err(|e| Error::Format {
                path: novelty_path.clone(),
                why: format!("not a novelty model: {e}"),
            })?;
            let width = codebook.k() + if m.shape { SHAPE_LEN } else { 0 };
            // A weight applies to the shape part, which starts after the Bag-of-Words.
            let bad_weight = model.shape.is_some_and(|w| {
                !m.shape || w.from != codebook.k() || !(w.weight.is_finite() && w.weight > 0.0)
            });
            if model.dim != width
                || bad_weight
                || model.codes.len() != model.dim * model.len()
                || model.is_empty()
                || !(model.threshold.is_finite() && model.threshold > 0.0)
                || model.k == 0
                || (model.method == crate::novelty::Method::Ratio
                    && (model.other.is_empty() || !model.other.len().is_multiple_of(model.dim)))
            {
                return Err(Error::Format {
                    path: novelty_path,
                    why: format!(
                        "novelty model of code length {} ({} values, k = {}, threshold {}{}) does not fit codes of length {width}{}",
                        model.dim,
                        model.codes.len(),
                        model.k,
                        model.threshold,
                        model.shape.map_or(String::new(), |w| format!(
                            ", shape part from {} weighted {}",
                            w.from, w.weight
                        )),
                        if m.shape {
                            format!(" whose shape part starts at {}", codebook.k())
                        } else {
                            " without a shape part".to_string()
                        }
                    ),
                });
            }
            Some(Arc::new(model))
        } else {
            None
        };
        if gp.classes.names != m.classes || svm.classes.names != m.classes {
            return Err(bad(
                "the classifiers' classes differ from the manifest's".into()
            ));
        }
        let fpfh = FpfhParams {
            radius: m.fpfh_radius,
            variant,
            normals: NormalParams::radius(m.normal_radius),
        };
        Ok(Bundle {
            descriptors: DescriptorSpec {
                fpfh,
                voxel: m.voxel,
                shape: m.shape,
            },
            codebook,
            encoder,
            gp,
            svm,
            seed: m.seed,
            calibration: m.calibration,
            novelty,
            split: m.split,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::novelty::{self, Method};
    use crate::training;
    use gpsort_classify::{ClassMap, GpOptions, Mat, SvmOptions};
    use gpsort_features::KMeansParams;

    /// A small trained bundle: an 8-word codebook of random FPFH-like rows, a GP and an SVM on
    /// 24 codes of two classes, and a novelty model calibrated on them.
    fn small_bundle() -> Bundle {
        let rows: Vec<f32> = (0..200 * 33)
            .map(|i| ((i * 37 % 101) as f32) / 101.0)
            .collect();
        let kmeans = KMeansParams {
            k: 8,
            seed: 1,
            ..KMeansParams::default()
        };
        let codebook = Codebook::train(&rows, 33, &kmeans).unwrap();
        let code = |i: usize| -> Vec<f32> {
            let c = i % 2;
            (0..8)
                .map(|j| if j % 2 == c { 0.5 } else { 0.0 } + 0.01 * ((i * 7 + j) % 5) as f32)
                .collect()
        };
        let codes: Vec<Vec<f32>> = (0..24).map(code).collect();
        let x = Mat::from_fn(24, 8, |i, j| codes[i][j] as f64);
        let y: Vec<usize> = (0..24).map(|i| i % 2).collect();
        let names = ClassMap {
            names: vec!["bowl".into(), "mug".into()],
        };
        let gp = training::fit_gp(&x, &y, &names, &GpOptions::default()).unwrap();
        let svm_opts = SvmOptions {
            hyper: Some((1.0, 0.5)),
            ..SvmOptions::default()
        };
        let svm = training::fit_svm(&x, &y, &names, &svm_opts).unwrap();
        let fold: Vec<usize> = (0..24).map(|i| (i / 2) % 4).collect();
        let distractors: Vec<Vec<f32>> = (0..8).map(|i| vec![0.1 * i as f32; 8]).collect();
        let dfold: Vec<usize> = (0..8).map(|i| i % 4).collect();
        let novelty = novelty::calibrate(
            &codes,
            &fold,
            &distractors,
            &dfold,
            &novelty::Search {
                ks: &[3],
                shape: None,
                max_false_unknown: 0.05,
                queries: None,
            },
        )
        .unwrap();
        Bundle {
            descriptors: DescriptorSpec::default(),
            codebook,
            encoder: Encoder::HardMax,
            gp,
            svm,
            seed: 7,
            calibration: None,
            novelty: Some(Arc::new(novelty)),
            split: Some(StudySplit {
                seed: 7,
                quick: true,
                meshes: Some("data/meshes".into()),
                known: vec!["a".into(), "b".into()],
                recipe: Some(StudyRecipe {
                    per_category: 4,
                    unknown_fraction: 0.3,
                    elevations: vec![30.0],
                    yaw_step_deg: 20.0,
                    drops: 3,
                    heap_scenes: 12,
                    distractors: 10,
                    sensor_variety: true,
                }),
            }),
        }
    }

    #[test]
    fn novelty_and_split_survive_a_round_trip_and_set_the_describers_novelty() {
        let dir = tempfile::tempdir().unwrap();
        let b = small_bundle();
        b.save(dir.path()).unwrap();
        let back = Bundle::load(dir.path()).unwrap();
        assert_eq!(back.novelty, b.novelty);
        assert_eq!(back.split, b.split);
        let code = vec![0.5f32, 0.0, 0.5, 0.0, 0.5, 0.0, 0.5, 0.0];
        let n = back.describer().novelty(&code).unwrap().unwrap();
        assert_eq!(n, b.novelty.as_ref().unwrap().novelty(&code).unwrap());
        assert!(matches!(
            back.novelty.as_ref().unwrap().method,
            Method::Distance | Method::Ratio
        ));
        // Saving a bundle without novelty into the same directory removes the stale file.
        let plain = Bundle {
            novelty: None,
            ..small_bundle()
        };
        plain.save(dir.path()).unwrap();
        assert!(!dir.path().join(NOVELTY_FILE).exists());
        assert!(Bundle::load(dir.path()).unwrap().novelty.is_none());
    }

    #[test]
    fn which_picks_the_classifier_it_names() {
        let b = small_bundle();
        for which in [Which::Gp, Which::Svm] {
            let want = match which {
                Which::Gp => &b.gp,
                Which::Svm => &b.svm,
            };
            assert!(std::ptr::eq(b.classifier(which), want));
            assert!(b.policy_calibration(which).is_none());
        }
        assert_eq!(
            (Which::Gp.to_string(), Which::Svm.to_string()),
            ("gp".into(), "svm".into())
        );
        let svm = small_bundle().into_classifier(Which::Svm);
        assert!(matches!(svm.model, gpsort_classify::Model::Svm(_)));
        // With a calibration, each classifier gets its own.
        let cal = |tau: f64| PolicyCalibration {
            tau,
            target: 0.95,
            heldout_accuracy: 0.9,
            views: 10,
            above_tau: 5,
            view_model: gpsort_sort::policy::ViewModel::from_confusion(&[vec![5, 0], vec![0, 5]]),
            source: String::new(),
            turntable_accuracy: None,
            placed_tau: None,
            first_look_tau: None,
        };
        let mut b = small_bundle();
        b.calibration = Some(Calibrations {
            gp: cal(0.8),
            svm: cal(0.6),
        });
        assert_eq!(b.policy_calibration(Which::Gp).map(|c| c.tau), Some(0.8));
        assert_eq!(b.policy_calibration(Which::Svm).map(|c| c.tau), Some(0.6));
    }

    #[test]
    fn a_split_written_before_the_recipe_was_recorded_loads_without_it() {
        let dir = tempfile::tempdir().unwrap();
        let b = small_bundle();
        b.save(dir.path()).unwrap();
        let path = dir.path().join("bundle.json");
        let mut m: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        assert_eq!(m["split"]["recipe"]["heap_scenes"], 12, "{m}");
        m["split"].as_object_mut().unwrap().remove("recipe");
        std::fs::write(&path, serde_json::to_string(&m).unwrap()).unwrap();
        let old = Bundle::load(dir.path()).unwrap().split.unwrap();
        assert!(old.recipe.is_none());
        let mut want = b.split.unwrap();
        want.recipe = None;
        assert_eq!(old, want);
    }

    #[test]
    fn a_version_1_bundle_loads_without_novelty_or_split() {
        let dir = tempfile::tempdir().unwrap();
        small_bundle().save(dir.path()).unwrap();
        // What gpsort wrote before version 2: no split in the manifest; a novelty file beside
        // it (left by someone) is not part of a version 1 bundle and is not read.
        let path = dir.path().join("bundle.json");
        let mut m: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        m["version"] = 1.into();
        m.as_object_mut().unwrap().remove("split");
        std::fs::write(&path, serde_json::to_string(&m).unwrap()).unwrap();
        let old = Bundle::load(dir.path()).unwrap();
        assert!(old.novelty.is_none());
        assert!(old.split.is_none());
        assert!(old.describer().novelty(&[0.0; 8]).unwrap().is_none());
        assert_eq!(old.classes(), ["bowl", "mug"]);
    }

    #[test]
    fn a_novelty_file_that_does_not_fit_the_codes_is_refused_by_name() {
        let dir = tempfile::tempdir().unwrap();
        small_bundle().save(dir.path()).unwrap();
        let path = dir.path().join(NOVELTY_FILE);
        let mut m: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        m["dim"] = 9.into();
        std::fs::write(&path, serde_json::to_string(&m).unwrap()).unwrap();
        let e = Bundle::load(dir.path()).err().unwrap().to_string();
        assert!(e.contains(NOVELTY_FILE) && e.contains("length 8"), "{e}");
        std::fs::write(&path, "{").unwrap();
        let e = Bundle::load(dir.path()).err().unwrap().to_string();
        assert!(e.contains("not a novelty model"), "{e}");
        // A shape weight that starts inside the Bag-of-Words, or is not a positive number.
        small_bundle().save(dir.path()).unwrap();
        let good: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        for shape in [
            serde_json::json!({"from": 0, "weight": 1.5}),
            serde_json::json!({"from": 8, "weight": -1.0}),
        ] {
            let mut m = good.clone();
            m["shape"] = shape;
            std::fs::write(&path, serde_json::to_string(&m).unwrap()).unwrap();
            let e = Bundle::load(dir.path()).err().unwrap().to_string();
            assert!(e.contains(NOVELTY_FILE), "{e}");
        }
    }

    #[test]
    fn another_seed_quick_or_mesh_library_is_a_mismatch() {
        let split = StudySplit {
            seed: 2016,
            quick: false,
            meshes: Some("data/meshes".into()),
            known: vec!["proc/bowl/1".into(), "bowl/bowl_pr".into()],
            recipe: None,
        };
        let known = ["bowl/bowl_pr".to_string(), "proc/bowl/1".to_string()];
        assert_eq!(
            split.mismatch(2016, false, Some("data/meshes"), &known),
            None
        );
        // The same instances from a path spelled otherwise are the same split.
        assert_eq!(
            split.mismatch(2016, false, Some("./data/meshes/"), &known),
            None
        );
        let seed = split
            .mismatch(7, false, Some("data/meshes"), &known)
            .unwrap();
        assert!(seed.contains("--seed 7") && seed.contains("2016"), "{seed}");
        let quick = split
            .mismatch(2016, true, Some("data/meshes"), &known)
            .unwrap();
        assert!(quick.contains("--quick"), "{quick}");
        let meshes = split.mismatch(2016, false, None, &known[1..]).unwrap();
        assert!(meshes.contains("meshes none"), "{meshes}");
    }
}
