//! How many views does teaching a new category need? (Issue 18 item 5, **simulated**.)
//!
//! For each of the five categories in turn: train a model on the other four (three procedural
//! instances each, a view every 45°, a 32-word codebook, codes with shape — the tests' recipe
//! at three times the instances), teach the held-out category from k turntable views of one new
//! instance with `gpsort_compose::teach::add_category` (k = 1, 2, 4, 8, 18), and score
//! recognition on views of instances never seen: four of the taught category, two of each of the
//! others. Views of one instance are one sample for the interval (a percentile bootstrap over
//! instances, seeded).
//!
//!     cargo run --release -p gpsort-compose --example teach_views [SEED]

use std::sync::Arc;

use gpsort_classify::{ClassMap, Classifier, GpOptions, Mat, SvmOptions};
use gpsort_compose::bundle::Bundle;
use gpsort_compose::study::code_rows;
use gpsort_compose::teach::add_category;
use gpsort_compose::training::{self, DescriptorSpec, ViewDescriptors};
use gpsort_features::{Encoder, KMeansParams};
use gpsort_world::capture::CaptureSpec;
use gpsort_world::{Category, ObjectModel, procedural};
use rand::{RngExt, SeedableRng};

const TEACH_VIEWS: [usize; 5] = [1, 2, 4, 8, 18];

fn instances(c: Category, seeds: std::ops::Range<u64>) -> Vec<Arc<ObjectModel>> {
    seeds
        .map(|s| Arc::new(procedural::generate(c, s).expect("a procedural object")))
        .collect()
}

fn describe(
    models: &[Arc<ObjectModel>],
    yaw_step: f32,
    spec: &DescriptorSpec,
    seed: u64,
) -> Vec<ViewDescriptors> {
    let capture = CaptureSpec {
        yaw_step_deg: yaw_step,
        ..CaptureSpec::default()
    };
    training::describe_views(models, &capture, spec, seed, || {})
        .expect("capture")
        .0
}

/// Per instance: (is it of the taught category, views right, views).
type Scores = Vec<(bool, usize, usize)>;

fn score(bundle: &Bundle, views: &[ViewDescriptors], x: &Mat<f64>, taught: &str) -> Scores {
    let p = bundle.gp.model.predict_proba(x.as_ref()).expect("predict");
    let names = bundle.classes();
    let mut per: Vec<(String, bool, usize, usize)> = Vec::new();
    for (i, v) in views.iter().enumerate() {
        let best = (0..p.ncols())
            .max_by(|&a, &b| p[(i, a)].total_cmp(&p[(i, b)]))
            .expect("classes");
        let right = names[best] == v.category;
        match per.iter_mut().find(|e| e.0 == v.instance) {
            Some(e) => {
                e.2 += usize::from(right);
                e.3 += 1;
            }
            None => per.push((
                v.instance.clone(),
                v.category == taught,
                usize::from(right),
                1,
            )),
        }
    }
    per.into_iter().map(|(_, t, r, n)| (t, r, n)).collect()
}

fn rate(s: &[(bool, usize, usize)]) -> f64 {
    let (r, n) = s.iter().fold((0, 0), |a, e| (a.0 + e.1, a.1 + e.2));
    r as f64 / n.max(1) as f64
}

/// 95% percentile bootstrap over instances.
fn interval(s: &[(bool, usize, usize)], seed: u64) -> (f64, f64) {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut stats: Vec<f64> = (0..2000)
        .map(|_| {
            let draw: Vec<_> = (0..s.len())
                .map(|_| s[rng.random_range(0..s.len())])
                .collect();
            rate(&draw)
        })
        .collect();
    stats.sort_by(f64::total_cmp);
    (stats[50], stats[1949])
}

fn main() {
    let seed: u64 = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(2016);
    println!("teach_views (simulated), seed {seed}");
    let spec = DescriptorSpec {
        shape: true,
        ..DescriptorSpec::default()
    };
    // results[k][held-out category] = (taught-category scores, other-category scores)
    let mut taught_all: Vec<Scores> = vec![Vec::new(); TEACH_VIEWS.len()];
    let mut others_all: Vec<Scores> = vec![Vec::new(); TEACH_VIEWS.len()];
    let mut before_others: Scores = Vec::new();
    for &held in &Category::ALL {
        let known: Vec<Category> = Category::ALL
            .iter()
            .copied()
            .filter(|&c| c != held)
            .collect();
        let train: Vec<_> = known.iter().flat_map(|&c| instances(c, 1..4)).collect();
        let views = describe(&train, 45.0, &spec, seed);
        let names = ClassMap {
            names: known.iter().map(|c| c.name().to_string()).collect(),
        };
        let kmeans = KMeansParams {
            k: 32,
            seed,
            ..KMeansParams::default()
        };
        let codebook = training::learn_codebook(&views, 60, &kmeans).expect("codebook");
        let code = |v: &[ViewDescriptors]| {
            let bow = training::encode_views(v, &codebook, Encoder::HardMax).expect("encode");
            training::with_shape(&bow, v)
        };
        let x = code(&views);
        let y = training::labels(&views, &names).expect("labels");
        let gp_opts = GpOptions {
            seed,
            ..GpOptions::default()
        };
        let gp = training::fit_gp(&x, &y, &names, &gp_opts).expect("GP");
        let svm = training::fit_svm(
            &x,
            &y,
            &names,
            &SvmOptions {
                hyper: Some((10.0, 0.5)),
                ..SvmOptions::default()
            },
        )
        .expect("SVM");
        let base = Bundle {
            descriptors: spec.clone(),
            codebook: codebook.clone(),
            encoder: Encoder::HardMax,
            gp,
            svm,
            seed,
            calibration: None,
            novelty: None,
            split: None,
        };
        // Never-seen instances: four of the held-out category, two of each known one.
        let mut test_models = instances(held, 21..25);
        for &c in &known {
            test_models.extend(instances(c, 21..23));
        }
        let test = describe(&test_models, 45.0, &spec, seed ^ 0xbeef);
        let xt = code(&test);
        let known_test: Vec<ViewDescriptors> = test
            .iter()
            .filter(|v| v.category != held.name())
            .cloned()
            .collect();
        before_others.extend(score(&base, &known_test, &code(&known_test), held.name()));
        let teacher = instances(held, 11..12);
        for (ki, &k) in TEACH_VIEWS.iter().enumerate() {
            let shown = describe(&teacher, 360.0 / k as f32, &spec, seed ^ 0x7eac);
            let codes = code_rows(&code(&shown));
            let taught = add_category(&base, held.name(), &codes).expect("teach");
            let s = score(&taught, &test, &xt, held.name());
            taught_all[ki].extend(s.iter().filter(|e| e.0).copied());
            others_all[ki].extend(s.iter().filter(|e| !e.0).copied());
        }
        eprintln!("{} done", held.name());
    }
    println!(
        "before teaching, the four known classes on unseen instances: {:.1}%",
        100.0 * rate(&before_others)
    );
    println!(
        "| views taught | taught category right (20 unseen instances) | other categories right (40 unseen instances) |"
    );
    println!("|---|---|---|");
    for (ki, &k) in TEACH_VIEWS.iter().enumerate() {
        let (t, o) = (&taught_all[ki], &others_all[ki]);
        let (tl, th) = interval(t, seed);
        let (ol, oh) = interval(o, seed);
        println!(
            "| {k} | {:.1}% [{:.1}, {:.1}] | {:.1}% [{:.1}, {:.1}] |",
            100.0 * rate(t),
            100.0 * tl,
            100.0 * th,
            100.0 * rate(o),
            100.0 * ol,
            100.0 * oh
        );
    }
}
