//! What several CLI test files share: a small real model, trained the way `gpsort demo` trains
//! one (the same recipe as `ros_bags_cli.rs`).

use std::path::{Path, PathBuf};
use std::sync::{Arc, OnceLock};

use gpsort_classify::{ClassMap, GpOptions, SvmOptions};
use gpsort_features::{Encoder, KMeansParams};
use gpsort_sort::bundle::Bundle;
use gpsort_sort::novelty;
use gpsort_sort::training::{self, DescriptorSpec};
use gpsort_world::capture::CaptureSpec;
use gpsort_world::{Category, distractors, procedural};

/// A real model, trained here the way `gpsort demo` trains one but small: one procedural
/// instance per category, 8 turntable views each, a 32-word codebook (a few seconds); its
/// codes carry the view's shape above the table, as the demo's do, and "unknown" is
/// calibrated against four simulated distractors.
pub fn model() -> &'static Path {
    static MODEL: OnceLock<(tempfile::TempDir, PathBuf)> = OnceLock::new();
    &MODEL.get_or_init(train).1
}

fn train() -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let seed = 7;
    let models: Vec<_> = Category::ALL
        .iter()
        .map(|&c| Arc::new(procedural::generate(c, seed).unwrap()))
        .collect();
    let capture = CaptureSpec {
        yaw_step_deg: 45.0,
        ..CaptureSpec::default()
    };
    let spec = DescriptorSpec {
        shape: true,
        ..DescriptorSpec::default()
    };
    let (views, _) = training::describe_views(&models, &capture, &spec, seed, || {}).unwrap();
    let names = ClassMap {
        names: Category::ALL.iter().map(|c| c.name().to_string()).collect(),
    };
    let kmeans = KMeansParams {
        k: 32,
        seed,
        ..KMeansParams::default()
    };
    let codebook = training::learn_codebook(&views, 60, &kmeans).unwrap();
    let bow = training::encode_views(&views, &codebook, Encoder::HardMax).unwrap();
    let x = training::with_shape(&bow, &views);
    let y = training::labels(&views, &names).unwrap();
    let gp = training::fit_gp(&x, &y, &names, &GpOptions::default()).unwrap();
    let svm_opts = SvmOptions {
        hyper: Some((10.0, 0.5)),
        ..SvmOptions::default()
    };
    let svm = training::fit_svm(&x, &y, &names, &svm_opts).unwrap();
    let novelty = Some({
        let others: Vec<_> = distractors::generate_all(4, seed)
            .unwrap()
            .into_iter()
            .map(Arc::new)
            .collect();
        let (dviews, _) = training::describe_views(&others, &capture, &spec, seed, || {}).unwrap();
        let dbow = training::encode_views(&dviews, &codebook, Encoder::HardMax).unwrap();
        let xd = training::with_shape(&dbow, &dviews);
        let rows = |x: &gpsort_classify::Mat<f64>| -> Vec<Vec<f32>> {
            (0..x.nrows())
                .map(|i| (0..x.ncols()).map(|j| x[(i, j)] as f32).collect())
                .collect()
        };
        // One fold per instance: every view is scored against the other instances.
        let fold: Vec<usize> = y.clone();
        let dfold: Vec<usize> = (0..dviews.len()).map(|i| i * 5 / dviews.len()).collect();
        Arc::new(novelty::calibrate(&rows(&x), &fold, &rows(&xd), &dfold, 3, 0.2).unwrap())
    });
    let bundle = Bundle {
        descriptors: spec,
        codebook,
        encoder: Encoder::HardMax,
        gp,
        svm,
        seed,
        calibration: None,
        novelty,
        split: None,
    };
    let path = dir.path().join("model");
    bundle.save(&path).unwrap();
    (dir, path)
}
