//! How well the support direction of a segmented object is estimated on *simulated* views, to
//! choose [`gpsort_features::support::MAX_AMBIGUITY`] (when a round object's own axis is
//! trusted) on data of the training generators rather than on the real views it is reported
//! on (`support_accuracy`).
//!
//! Each object of the study's procedural library (the five classes) and of its distractors
//! stands alone on the table; a camera at 0.5–1.2 m looks at it from 20°–70° above the table
//! and from any side. The object's labelled points are cut out and handed over without the
//! table; the truth is the table's normal in the camera frame. For each candidate threshold
//! the median error per category and overall are printed.
//!
//! `cargo run --release -p gpsort-compose --example support_sim [SEED]`

use std::collections::BTreeMap;
use std::sync::Arc;

use gpsort_cloud::{Cloud, Point};
use gpsort_features::support::{self, estimate_up_with};
use gpsort_world::sensor::Camera;
use gpsort_world::{SceneSpec, World, distractors, object_of_label, procedural};
use rand::{RngExt, SeedableRng};

const THRESHOLDS: [f64; 6] = [0.0, 0.25, 0.35, 0.5, 0.75, 1.0];

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        f64::NAN
    } else {
        v[v.len() / 2]
    }
}

fn main() {
    let seed: u64 = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(2016);
    eprintln!("support_sim: seed {seed}");
    let mut models: Vec<_> = procedural::library(4, seed).expect("procedural objects");
    models.extend(distractors::generate_all(12, seed).expect("distractors"));
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    // errors[threshold][category]
    let mut errors: Vec<BTreeMap<String, Vec<f64>>> = vec![BTreeMap::new(); THRESHOLDS.len()];
    for (i, model) in models.into_iter().enumerate() {
        let category = model.category.clone();
        let spec = SceneSpec {
            objects: 1,
            ..SceneSpec::default()
        };
        let Ok((mut world, _)) = World::new(spec, &[Arc::new(model)], seed + i as u64) else {
            continue;
        };
        for _ in 0..3 {
            let elevation = rng.random_range(20.0f32..70.0).to_radians();
            let distance = rng.random_range(0.5f32..1.2);
            let azimuth = rng.random_range(0.0f32..std::f32::consts::TAU);
            let target = world.objects()[0].pose.translation.to_array();
            let camera = Camera::orbit(
                gpsort_world::Intrinsics::default(),
                target,
                distance,
                elevation,
                azimuth,
            );
            let obs = world.observe(&camera);
            let labels = obs.cloud.labels().expect("labelled");
            let points: Vec<Point> = obs
                .cloud
                .valid_points()
                .filter(|(k, _)| object_of_label(labels[*k]).is_some())
                .map(|(_, p)| p)
                .collect();
            if points.len() < 100 {
                continue;
            }
            let cloud = Cloud::from_points(points);
            let o = camera.to_camera(target);
            let z = camera.to_camera([target[0], target[1], target[2] + 1.0]);
            let truth = [z[0] - o[0], z[1] - o[1], z[2] - o[2]];
            for (t, &max) in THRESHOLDS.iter().enumerate() {
                let Some(s) = estimate_up_with(&cloud, Some([0.0; 3]), max) else {
                    continue;
                };
                let e = f64::from(support::angle_deg(s.up, truth));
                errors[t].entry(category.clone()).or_default().push(e);
            }
        }
    }
    let categories: Vec<String> = errors[0].keys().cloned().collect();
    println!("| max ambiguity | {} | all |", categories.join(" | "));
    println!("|---|{}---|", "---|".repeat(categories.len()));
    for (t, max) in THRESHOLDS.iter().enumerate() {
        let per: Vec<String> = categories
            .iter()
            .map(|c| format!("{:.1}", median(errors[t][c].clone())))
            .collect();
        let all: Vec<f64> = errors[t].values().flatten().copied().collect();
        let within = all.iter().filter(|e| **e <= 10.0).count();
        println!(
            "| {max} | {} | {:.1} ({within}/{} within 10°) |",
            per.join(" | "),
            median(all.clone()),
            all.len()
        );
    }
}
