//! A trained perception model on disk: codebook, GP and SVM, and the descriptor settings they
//! were trained with, in one versioned directory.
//!
//! ```text
//! model/
//!   bundle.json     format name and version, descriptor and encoder settings, class names
//!   codebook.json   the k-means codebook (gpsort-features' own versioned format)
//!   gp.model        the GP classifier (gpsort-classify's checksummed format)
//!   svm.model       the SVM baseline
//! ```

use std::path::{Path, PathBuf};

use gpsort_classify::{Par, SavedModel};
use gpsort_features::{Codebook, Encoder, FpfhParams, FpfhVariant, NormalParams};
use serde::{Deserialize, Serialize};

use crate::calibrate::PolicyCalibration;
use crate::pipeline::Describer;
use crate::training::DescriptorSpec;

/// Name written in every bundle manifest.
pub const FORMAT_NAME: &str = "gpsort-model-bundle";
/// Version written by this build, and the newest it reads.
pub const FORMAT_VERSION: u32 = 1;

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
}

/// Each classifier's policy settings, from held-out training views ([`crate::calibrate`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Calibrations {
    /// For the GP's probabilities.
    pub gp: PolicyCalibration,
    /// For the SVM's.
    pub svm: PolicyCalibration,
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
}

fn part<E: std::error::Error + Send + Sync + 'static>(path: &Path) -> impl FnOnce(E) -> Error {
    let path = path.to_owned();
    move |e| Error::Part {
        path,
        source: Box::new(e),
    }
}

impl Bundle {
    /// Class names, shared by both classifiers.
    pub fn classes(&self) -> &[String] {
        &self.gp.classes.names
    }

    /// The describer for this bundle's codebook and settings.
    pub fn describer(&self) -> Describer {
        Describer {
            fpfh: self.descriptors.fpfh,
            voxel: self.descriptors.voxel,
            codebook: self.codebook.clone(),
            encoder: self.encoder,
            shape: self.descriptors.shape,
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
        };
        let cb = dir.join("codebook.json");
        self.codebook.save(&cb).map_err(part(&cb))?;
        let gp = dir.join("gp.model");
        self.gp.save(&gp).map_err(part(&gp))?;
        let svm = dir.join("svm.model");
        self.svm.save(&svm).map_err(part(&svm))?;
        let path = dir.join("bundle.json");
        let text = serde_json::to_string_pretty(&manifest).expect("manifest serialises");
        let io = |source| Error::Io {
            path: path.clone(),
            source,
        };
        let mut tmp = tempfile::NamedTempFile::new_in(dir).map_err(io)?;
        std::io::Write::write_all(&mut tmp, text.as_bytes()).map_err(io)?;
        tmp.persist(&path).map_err(|e| io(e.error))?;
        Ok(())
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
        })
    }
}
