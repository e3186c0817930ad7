//! The paper's training recipe in simulation: capture every object alone on the table at 20°
//! turntable steps, describe each view with FPFH, learn a k-means codebook from a sample of
//! the descriptors, encode each view into one code, and fit the classifiers.

use std::sync::Arc;

use gpsort_classify::{
    ClassMap, GpClassifier, GpOptions, Mat, Model, Par, SavedModel, Svm, SvmOptions,
};
use gpsort_features::shape::{Plane, SHAPE_LEN};
use gpsort_features::{Codebook, Encoder, FpfhParams, KMeansParams};
use gpsort_world::ObjectModel;
use gpsort_world::capture::{CaptureSpec, capture};
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;

use crate::pipeline::{DescribeError, Describer, shape_block};
use gpsort_sort::perception::BoxError;

/// How views are described.
#[derive(Clone, Debug)]
pub struct DescriptorSpec {
    /// FPFH and normal parameters.
    pub fpfh: FpfhParams,
    /// Voxel leaf applied to each view before description.
    pub voxel: Option<f32>,
    /// Codes carry the view's global shape after the Bag-of-Words ([`with_shape`]).
    pub shape: bool,
}

impl Default for DescriptorSpec {
    /// FPFH at 2.5 cm on a 5 mm voxel grid, normals at 1 cm; Bag-of-Words only (the paper's).
    fn default() -> Self {
        DescriptorSpec {
            fpfh: FpfhParams::new(0.025),
            voxel: Some(0.005),
            shape: false,
        }
    }
}

impl DescriptorSpec {
    /// The radii and grid in words, for reports ("FPFH r = 0.035 m, normals over r = 0.03 m,
    /// on a 0.005 m voxel grid").
    pub fn summary(&self) -> String {
        let normals = match self.fpfh.normals.neighbourhood {
            gpsort_features::Neighbourhood::Radius(r) => format!("r = {r} m"),
            gpsort_features::Neighbourhood::Knn(k) => format!("the {k} nearest points"),
        };
        let grid = self.voxel.map_or("at full resolution".to_string(), |v| {
            format!("on a {v} m voxel grid")
        });
        format!(
            "FPFH r = {} m, normals over {normals}, {grid}",
            self.fpfh.radius
        )
    }
}

/// The descriptors of one captured view.
#[derive(Clone, Debug)]
pub struct ViewDescriptors {
    /// Category (class name).
    pub category: String,
    /// Instance id.
    pub instance: String,
    /// View number within the instance.
    pub view: usize,
    /// Object points in the view.
    pub points: usize,
    /// Valid FPFH rows, flattened (33 per row).
    pub rows: Vec<f32>,
    /// The view's global shape above the table (`gpsort_features::shape`).
    pub shape: [f32; SHAPE_LEN],
    /// The kind of simulated sensor that took it (`None`: a real view, or one fixed sensor).
    pub sensor: Option<&'static str>,
    /// Cut from a simulated heap ([`crate::heap_views`]) rather than taken of the object alone.
    pub heap: bool,
}

/// Capture and describe every view of every model. `on_view` is called after each view (for
/// progress). Views too thin to describe are skipped and counted in the second return value.
pub fn describe_views(
    models: &[Arc<ObjectModel>],
    capture_spec: &CaptureSpec,
    spec: &DescriptorSpec,
    seed: u64,
    mut on_view: impl FnMut(),
) -> Result<(Vec<ViewDescriptors>, usize), BoxError> {
    let mut out = Vec::new();
    let mut skipped = 0;
    for (m, model) in models.iter().enumerate() {
        let mut failure: Option<DescribeError> = None;
        capture(
            model.clone(),
            capture_spec,
            seed ^ ((m as u64 + 1) * 0x9E37_79B9),
            |v| {
                on_view();
                if failure.is_some() {
                    return;
                }
                let table = Plane::new(v.table_plane.0, v.table_plane.1);
                match Describer::rows_and_shape(&v.cloud, &table, spec) {
                    Ok((rows, shape)) => out.push(ViewDescriptors {
                        category: model.category.clone(),
                        instance: model.instance.clone(),
                        view: v.view,
                        points: v.cloud.valid_count(),
                        rows,
                        shape,
                        sensor: v.sensor,
                        heap: false,
                    }),
                    Err(DescribeError::NoDescriptors(_)) => skipped += 1,
                    Err(e) => failure = Some(e),
                }
            },
        )?;
        if let Some(e) = failure {
            return Err(format!("{}: {e}", model.instance).into());
        }
    }
    Ok((out, skipped))
}

/// A seeded sample of at most `per_view` descriptor rows from each view, flattened.
pub fn sample_rows(views: &[ViewDescriptors], per_view: usize, seed: u64) -> Vec<f32> {
    let dim = gpsort_features::FPFH_LEN;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out = Vec::new();
    for v in views {
        let n = v.rows.len() / dim;
        let mut idx: Vec<usize> = (0..n).collect();
        idx.shuffle(&mut rng);
        for &i in idx.iter().take(per_view) {
            out.extend_from_slice(&v.rows[i * dim..(i + 1) * dim]);
        }
    }
    out
}

/// Learn a codebook from a sample of the views' descriptors.
pub fn learn_codebook(
    views: &[ViewDescriptors],
    per_view: usize,
    params: &KMeansParams,
) -> Result<Codebook, BoxError> {
    let data = sample_rows(views, per_view, params.seed);
    Ok(Codebook::train(&data, gpsort_features::FPFH_LEN, params)?)
}

/// Codes of every view, as an n × k matrix in view order.
pub fn encode_views(
    views: &[ViewDescriptors],
    codebook: &Codebook,
    encoder: Encoder,
) -> Result<Mat<f64>, BoxError> {
    let codes: Vec<Vec<f32>> = views
        .iter()
        .map(|v| encoder.encode(codebook, &v.rows))
        .collect::<Result<_, _>>()?;
    let k = codebook.k();
    Ok(Mat::from_fn(codes.len(), k, |i, j| codes[i][j] as f64))
}

/// `codes` (one row per view, in view order) with each view's scaled shape appended
/// ([`crate::pipeline::shape_block`]), as [`Describer::code_on`] does for a live view.
pub fn with_shape(codes: &Mat<f64>, views: &[ViewDescriptors]) -> Mat<f64> {
    let k = codes.ncols();
    let blocks: Vec<[f32; SHAPE_LEN]> = views.iter().map(|v| shape_block(&v.shape)).collect();
    Mat::from_fn(codes.nrows(), k + SHAPE_LEN, |i, j| {
        if j < k {
            codes[(i, j)]
        } else {
            blocks[i][j - k] as f64
        }
    })
}

/// The classifier's inputs for `views`: their codes, with each view's shape appended when
/// `shape` is set (the training-time twin of [`Describer::code_on`]).
pub fn codes(
    views: &[ViewDescriptors],
    codebook: &Codebook,
    encoder: Encoder,
    shape: bool,
) -> Result<Mat<f64>, BoxError> {
    let x = encode_views(views, codebook, encoder)?;
    Ok(if shape { with_shape(&x, views) } else { x })
}

/// Class indices of the views under `classes` (a view of an unknown category is an error).
pub fn labels(views: &[ViewDescriptors], classes: &ClassMap) -> Result<Vec<usize>, BoxError> {
    views
        .iter()
        .map(|v| {
            classes
                .index(&v.category)
                .ok_or_else(|| format!("category {:?} is not a class", v.category).into())
        })
        .collect()
}

/// Fit the GP classifier.
pub fn fit_gp(
    x: &Mat<f64>,
    y: &[usize],
    classes: &ClassMap,
    opts: &GpOptions,
) -> Result<SavedModel, BoxError> {
    let (gp, _) = GpClassifier::fit(x.as_ref(), y, classes.names.len(), opts, Par::Seq)?;
    Ok(SavedModel {
        classes: classes.clone(),
        model: Model::Gp(Box::new(gp)),
    })
}

/// Fit the SVM baseline.
pub fn fit_svm(
    x: &Mat<f64>,
    y: &[usize],
    classes: &ClassMap,
    opts: &SvmOptions,
) -> Result<SavedModel, BoxError> {
    let svm = Svm::fit(x.as_ref(), y, classes.names.len(), opts)?;
    Ok(SavedModel {
        classes: classes.clone(),
        model: Model::Svm(svm),
    })
}
