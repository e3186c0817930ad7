//! One estimator interface for every classifier ([`Classifier`] to predict, [`Estimator`] to fit,
//! save and load), in the spirit of scikit-learn's, and the model files behind it.
//!
//! Model files: an 8-byte magic, a format version, the payload length and its CRC-32, then
//! the postcard-encoded model. Written atomically (temporary file in the same directory, then
//! rename); a foreign, truncated, corrupt or newer file is refused with a message saying which.
//!
//! Versions: 1 holds the shared-kernel GP and the SVM; 2 adds the GP with one amplitude per
//! class. A file is written with the lowest version that can hold it, so that older builds
//! still read every model they could represent.

use crate::dataset::ClassMap;
use crate::error::{ClassifyError, Result, invalid};
use crate::gp::GpClassifier;
use crate::kernel::RbfKernel;
use crate::options::GpOptions;
use crate::predict::ProbabilityMethod;
use crate::svm::{Svm, SvmOptions};
use faer::{Mat, MatRef, Par};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// First bytes of every model file.
pub const MAGIC: &[u8; 8] = b"GPSORTCM";
/// Newest format version this build reads and writes.
pub const FORMAT_VERSION: u32 = 2;
const HEADER: usize = 8 + 4 + 8 + 4;

/// Class probabilities for feature rows: what the sorting policies need from any classifier.
pub trait Classifier {
    /// Number of classes.
    fn n_classes(&self) -> usize;
    /// Probabilities (m×C) at the rows of `x`.
    fn predict_proba(&self, x: MatRef<'_, f64>) -> Result<Mat<f64>>;
    /// Probabilities at the rows of `x` and, where the model has one, its uncertainty there.
    fn predict(&self, x: MatRef<'_, f64>) -> Result<Predicted>;
    /// The class of each row of `x`, given its probabilities `proba` (from this model): the
    /// most probable one unless the model decides otherwise (the SVM votes, as scikit-learn's
    /// `SVC.predict` does).
    fn decide(&self, x: MatRef<'_, f64>, proba: MatRef<'_, f64>) -> Vec<usize> {
        let _ = x;
        (0..proba.nrows())
            .map(|i| {
                (0..proba.ncols()).fold(0, |b, k| if proba[(i, k)] > proba[(i, b)] { k } else { b })
            })
            .collect()
    }
}

/// What [`Classifier::predict`] returns.
#[derive(Clone, Debug)]
pub struct Predicted {
    /// Class probabilities (m×C).
    pub proba: Mat<f64>,
    /// The model's own uncertainty per row (`None` for the SVM, which has none).
    pub uncertainty: Option<Uncertainty>,
}

/// A GP's uncertainty at m points (see [`crate::Prediction`]).
#[derive(Clone, Debug)]
pub struct Uncertainty {
    /// Latent contrast variance: large far from the training data.
    pub latent_var: Vec<f64>,
    /// Predictive entropy of the probabilities, in nats.
    pub entropy: Vec<f64>,
}

/// A classifier that can be fitted, saved and loaded.
pub trait Estimator: Classifier + Sized {
    /// Settings of [`Estimator::fit`].
    type Options;
    /// Fit to rows `x` with labels `y` in 0..classes.
    fn fit(x: MatRef<'_, f64>, y: &[usize], classes: usize, opts: &Self::Options) -> Result<Self>;
    /// The model file of this classifier with class names `names`.
    fn to_bytes(&self, names: &ClassMap) -> Result<Vec<u8>>;
    /// This kind of classifier out of a loaded model file, with its class names.
    fn from_saved(saved: SavedModel) -> Result<(Self, ClassMap)>;
    /// Save atomically with class names `names`.
    fn save(&self, names: &ClassMap, path: &Path) -> Result<()> {
        write_atomic(path, &self.to_bytes(names)?)
    }
    /// Load from a model file, refusing one of another kind.
    fn load(path: &Path, par: Par) -> Result<(Self, ClassMap)> {
        Self::from_saved(SavedModel::load(path, par)?)
    }
}

impl Classifier for GpClassifier {
    fn n_classes(&self) -> usize {
        self.classes()
    }
    fn predict_proba(&self, x: MatRef<'_, f64>) -> Result<Mat<f64>> {
        Ok(self.predict_summary(x, self.method)?.proba)
    }
    fn predict(&self, x: MatRef<'_, f64>) -> Result<Predicted> {
        let s = self.predict_summary(x, self.method)?;
        Ok(Predicted {
            proba: s.proba,
            uncertainty: Some(Uncertainty {
                latent_var: s.latent_var,
                entropy: s.entropy,
            }),
        })
    }
}

/// The GP's parallelism is its Newton options' (`opts.newton.par`).
impl Estimator for GpClassifier {
    type Options = GpOptions;
    fn fit(x: MatRef<'_, f64>, y: &[usize], classes: usize, opts: &GpOptions) -> Result<Self> {
        Ok(GpClassifier::fit(x, y, classes, opts, opts.newton.par)?.0)
    }
    fn to_bytes(&self, names: &ClassMap) -> Result<Vec<u8>> {
        let (payload, version) = gp_payload(self);
        encode(names, payload, version)
    }
    fn from_saved(saved: SavedModel) -> Result<(Self, ClassMap)> {
        match saved.model {
            Model::Gp(g) => Ok((*g, saved.classes)),
            Model::Svm(_) => Err(invalid("the model file holds an SVM, not a GP")),
        }
    }
}

impl Classifier for Svm {
    fn n_classes(&self) -> usize {
        self.classes
    }
    fn predict_proba(&self, x: MatRef<'_, f64>) -> Result<Mat<f64>> {
        Svm::predict_proba(self, x)
    }
    fn predict(&self, x: MatRef<'_, f64>) -> Result<Predicted> {
        Ok(Predicted {
            proba: Svm::predict_proba(self, x)?,
            uncertainty: None,
        })
    }
    /// The one-vs-one vote on the decision values, which can differ from the most probable
    /// class of the coupled probabilities.
    fn decide(&self, x: MatRef<'_, f64>, _proba: MatRef<'_, f64>) -> Vec<usize> {
        (0..x.nrows())
            .map(|i| self.predict_vote(&x.row(i).iter().copied().collect::<Vec<_>>()))
            .collect()
    }
}

impl Estimator for Svm {
    type Options = SvmOptions;
    fn fit(x: MatRef<'_, f64>, y: &[usize], classes: usize, opts: &SvmOptions) -> Result<Self> {
        Svm::fit(x, y, classes, opts)
    }
    fn to_bytes(&self, names: &ClassMap) -> Result<Vec<u8>> {
        encode(names, Payload::Svm(self.clone()), 1)
    }
    fn from_saved(saved: SavedModel) -> Result<(Self, ClassMap)> {
        match saved.model {
            Model::Svm(s) => Ok((s, saved.classes)),
            Model::Gp(_) => Err(invalid("the model file holds a GP, not an SVM")),
        }
    }
}

/// A trained classifier of either kind.
pub enum Model {
    /// Laplace GP classifier.
    Gp(Box<GpClassifier>),
    /// One-vs-one SVM.
    Svm(Svm),
}

/// Settings of [`Model`]'s [`Estimator::fit`]: which kind, with its own settings.
#[derive(Clone, Debug)]
pub enum FitOptions {
    /// Fit a GP.
    Gp(GpOptions),
    /// Fit an SVM.
    Svm(SvmOptions),
}

/// The one place that dispatches on the kind of model.
impl Classifier for Model {
    fn n_classes(&self) -> usize {
        match self {
            Model::Gp(m) => m.n_classes(),
            Model::Svm(m) => m.n_classes(),
        }
    }
    fn predict_proba(&self, x: MatRef<'_, f64>) -> Result<Mat<f64>> {
        match self {
            Model::Gp(m) => Classifier::predict_proba(m.as_ref(), x),
            Model::Svm(m) => Classifier::predict_proba(m, x),
        }
    }
    fn predict(&self, x: MatRef<'_, f64>) -> Result<Predicted> {
        match self {
            Model::Gp(m) => Classifier::predict(m.as_ref(), x),
            Model::Svm(m) => Classifier::predict(m, x),
        }
    }
    fn decide(&self, x: MatRef<'_, f64>, proba: MatRef<'_, f64>) -> Vec<usize> {
        match self {
            Model::Gp(m) => m.decide(x, proba),
            Model::Svm(m) => m.decide(x, proba),
        }
    }
}

impl Model {
    /// How a GP turns its latent moments into probabilities from now on; `false` (and
    /// nothing changed) for a model that has no such choice (the SVM).
    pub fn set_probability_method(&mut self, method: ProbabilityMethod) -> bool {
        match self {
            Model::Gp(m) => {
                m.method = method;
                true
            }
            Model::Svm(_) => false,
        }
    }

    /// The GP's probability method, `None` for the SVM.
    pub fn probability_method(&self) -> Option<ProbabilityMethod> {
        match self {
            Model::Gp(m) => Some(m.method),
            Model::Svm(_) => None,
        }
    }
}

impl Estimator for Model {
    type Options = FitOptions;
    fn fit(x: MatRef<'_, f64>, y: &[usize], classes: usize, opts: &FitOptions) -> Result<Self> {
        Ok(match opts {
            FitOptions::Gp(o) => Model::Gp(Box::new(Estimator::fit(x, y, classes, o)?)),
            FitOptions::Svm(o) => Model::Svm(Estimator::fit(x, y, classes, o)?),
        })
    }
    fn to_bytes(&self, names: &ClassMap) -> Result<Vec<u8>> {
        match self {
            Model::Gp(m) => m.to_bytes(names),
            Model::Svm(m) => m.to_bytes(names),
        }
    }
    fn from_saved(saved: SavedModel) -> Result<(Self, ClassMap)> {
        Ok((saved.model, saved.classes))
    }
}

/// A model with the names of its classes, as stored in a file.
pub struct SavedModel {
    /// Class names, index = class.
    pub classes: ClassMap,
    /// The classifier.
    pub model: Model,
}

#[derive(Serialize, Deserialize)]
struct GpState {
    theta: Vec<f64>,
    n: usize,
    d: usize,
    x: Vec<f64>,
    y: Vec<usize>,
    classes: usize,
    f_cols: usize,
    f_hat: Vec<f64>,
    method: ProbabilityMethod,
}

/// Variants are only ever appended: the index is the postcard tag.
#[derive(Serialize, Deserialize)]
enum Payload {
    Gp(GpState),
    Svm(Svm),
    /// A GP with class scales s_c (format version 2).
    GpScaled(GpState, Vec<f64>),
}

#[derive(Serialize, Deserialize)]
struct FileBody {
    classes: ClassMap,
    payload: Payload,
}

fn flat(m: MatRef<'_, f64>) -> Vec<f64> {
    (0..m.nrows())
        .flat_map(|i| (0..m.ncols()).map(move |j| m[(i, j)]))
        .collect()
}

/// Write `bytes` to `path` atomically ([`gpsort_atomic::write`]).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    gpsort_atomic::write(path, bytes).map_err(|source| ClassifyError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// A GP's payload and the lowest format version that holds it.
fn gp_payload(g: &GpClassifier) -> (Payload, u32) {
    let state = GpState {
        theta: g.kernel().theta.clone(),
        n: g.train_x().nrows(),
        d: g.train_x().ncols(),
        x: flat(g.train_x()),
        y: g.train_y().to_vec(),
        classes: g.classes(),
        f_cols: g.f_hat().ncols(),
        f_hat: flat(g.f_hat().as_ref()),
        method: g.method,
    };
    if g.has_class_amplitudes() {
        (Payload::GpScaled(state, g.class_scale().to_vec()), 2)
    } else {
        (Payload::Gp(state), 1)
    }
}

/// The file: header (magic, `version`, length, CRC-32), then the postcard body.
fn encode(names: &ClassMap, payload: Payload, version: u32) -> Result<Vec<u8>> {
    let body = postcard::to_stdvec(&FileBody {
        classes: names.clone(),
        payload,
    })
    .map_err(|e| ClassifyError::Invalid(format!("cannot encode model: {e}")))?;
    let mut out = Vec::with_capacity(HEADER + body.len());
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&u32::to_le_bytes(version));
    out.extend_from_slice(&(body.len() as u64).to_le_bytes());
    out.extend_from_slice(&crc32fast::hash(&body).to_le_bytes());
    out.extend_from_slice(&body);
    Ok(out)
}

impl SavedModel {
    /// Encode to the file format.
    pub fn to_bytes(&self) -> Result<Vec<u8>> {
        self.model.to_bytes(&self.classes)
    }

    /// Save atomically.
    pub fn save(&self, path: &Path) -> Result<()> {
        write_atomic(path, &self.to_bytes()?)
    }

    /// Decode, naming `path` in errors.
    pub fn from_bytes(bytes: &[u8], path: &Path, par: Par) -> Result<Self> {
        let refuse = |msg: String| ClassifyError::Model {
            path: path.to_path_buf(),
            msg,
        };
        if bytes.len() < 8 || &bytes[..8] != MAGIC {
            return Err(refuse("not a gpsort model file (wrong magic bytes)".into()));
        }
        if bytes.len() < HEADER {
            return Err(refuse(format!(
                "truncated: {} bytes, shorter than the header",
                bytes.len()
            )));
        }
        let version = u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes"));
        if version > FORMAT_VERSION {
            return Err(refuse(format!(
                "written by a newer gpsort (model format v{version}; this build reads up to v{FORMAT_VERSION})"
            )));
        }
        if version == 0 {
            return Err(refuse("invalid model format version 0".into()));
        }
        let len = u64::from_le_bytes(bytes[12..20].try_into().expect("8 bytes"));
        let crc = u32::from_le_bytes(bytes[20..24].try_into().expect("4 bytes"));
        let body = &bytes[HEADER..];
        if (body.len() as u64) < len {
            return Err(refuse(format!(
                "truncated: header announces {len} bytes of model, file has {}",
                body.len()
            )));
        }
        if (body.len() as u64) > len {
            return Err(refuse(format!(
                "corrupt: {} bytes of trailing data",
                body.len() as u64 - len
            )));
        }
        if crc32fast::hash(body) != crc {
            return Err(refuse("corrupt: checksum mismatch".into()));
        }
        let file: FileBody =
            postcard::from_bytes(body).map_err(|e| refuse(format!("corrupt: {e}")))?;
        let bad = |what: &str| refuse(format!("corrupt: inconsistent {what}"));
        let gp = |s: GpState, scale: Option<Vec<f64>>| -> Result<Model> {
            if s.x.len() != s.n * s.d || s.y.len() != s.n || s.f_hat.len() != s.n * s.f_cols {
                return Err(bad("GP sizes"));
            }
            let scale = match scale {
                Some(v) if crate::laplace::check_scales(&v, s.classes).is_ok() => v,
                Some(_) => return Err(bad("class scales")),
                None => vec![1.0; s.classes],
            };
            let x = Mat::from_fn(s.n, s.d, |i, j| s.x[i * s.d + j]);
            let f = Mat::from_fn(s.n, s.f_cols, |i, j| s.f_hat[i * s.f_cols + j]);
            let kernel = RbfKernel::from_theta(s.theta, s.d).map_err(|_| bad("kernel"))?;
            let mut g = GpClassifier::from_mode(kernel, scale, x, s.y, s.classes, f, par)
                .map_err(|e| refuse(format!("cannot rebuild the GP: {e}")))?;
            g.method = s.method;
            Ok(Model::Gp(Box::new(g)))
        };
        let model = match file.payload {
            Payload::Gp(s) => gp(s, None)?,
            Payload::GpScaled(_, _) if version < 2 => {
                return Err(bad("payload: class scales in a version-1 file"));
            }
            Payload::GpScaled(s, scale) => gp(s, Some(scale))?,
            Payload::Svm(s) => {
                let pairs = s.classes * s.classes.saturating_sub(1) / 2;
                if s.machines.len() != pairs
                    || s.machines.iter().any(|m| {
                        m.sv.iter().any(|v| v.len() != s.dim) || m.sv.len() != m.coef.len()
                    })
                {
                    return Err(bad("SVM sizes"));
                }
                Model::Svm(s)
            }
        };
        if file.classes.names.len() != model.n_classes() {
            return Err(bad("class names"));
        }
        Ok(Self {
            classes: file.classes,
            model,
        })
    }

    /// Load from a file.
    pub fn load(path: &Path, par: Par) -> Result<Self> {
        let bytes = std::fs::read(path).map_err(|source| ClassifyError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_bytes(&bytes, path, par)
    }
}
