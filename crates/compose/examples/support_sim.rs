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
//! A second table chooses [`gpsort_features::support::TIE`]: at the kept threshold, the
//! estimate without the image's up, and with it deciding candidates within each tie, for the
//! upright camera and for one rolled about its optical axis by up to ±20° (the image's up then
//! only roughly the table's).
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
/// Ties decided by the image's up (`None`: not used).
const TIES: [Option<f32>; 7] = [
    None,
    Some(0.05),
    Some(0.1),
    Some(0.2),
    Some(0.3),
    Some(0.5),
    Some(1.0),
];
/// Largest roll of the camera about its optical axis in the rolled rows, degrees.
const ROLL_DEG: f32 = 20.0;

/// `p` turned about the optical axis (z) by `roll` radians.
fn rolled(p: Point, roll: f32) -> Point {
    let (s, c) = roll.sin_cos();
    [c * p[0] - s * p[1], s * p[0] + c * p[1], p[2]]
}

fn print_table(label: &str, rows: &[(String, BTreeMap<String, Vec<f64>>)]) {
    let categories: Vec<String> = rows[0].1.keys().cloned().collect();
    println!("| {label} | {} | all |", categories.join(" | "));
    println!("|---|{}---|", "---|".repeat(categories.len()));
    for (name, errors) in rows {
        let per: Vec<String> = categories
            .iter()
            .map(|c| format!("{:.1}", median(errors[c].clone())))
            .collect();
        let all: Vec<f64> = errors.values().flatten().copied().collect();
        let within = all.iter().filter(|e| **e <= 10.0).count();
        println!(
            "| {name} | {} | {:.1} ({within}/{} within 10°) |",
            per.join(" | "),
            median(all.clone()),
            all.len()
        );
    }
}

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
    // tie_errors[rolled][tie][category]
    let mut tie_errors = vec![vec![BTreeMap::<String, Vec<f64>>::new(); TIES.len()]; 2];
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
                let Some(s) = estimate_up_with(&cloud, Some([0.0; 3]), None, max, support::TIE)
                else {
                    continue;
                };
                let e = f64::from(support::angle_deg(s.up, truth));
                errors[t].entry(category.clone()).or_default().push(e);
            }
            // Drawn for every view, so that both rows see the same views.
            let roll = rng.random_range(-ROLL_DEG..ROLL_DEG).to_radians();
            for (r, roll) in [0.0, roll].into_iter().enumerate() {
                let cloud = Cloud::from_points(
                    cloud.valid_points().map(|(_, p)| rolled(p, roll)).collect(),
                );
                let truth = rolled(truth, roll);
                for (t, tie) in TIES.iter().enumerate() {
                    let image_up = tie.map(|_| [0.0, -1.0, 0.0]);
                    let max = support::MAX_AMBIGUITY;
                    let Some(s) =
                        estimate_up_with(&cloud, Some([0.0; 3]), image_up, max, tie.unwrap_or(0.0))
                    else {
                        continue;
                    };
                    let e = f64::from(support::angle_deg(s.up, truth));
                    tie_errors[r][t]
                        .entry(category.clone())
                        .or_default()
                        .push(e);
                }
            }
        }
    }
    let rows: Vec<(String, BTreeMap<String, Vec<f64>>)> = THRESHOLDS
        .iter()
        .zip(errors)
        .map(|(max, e)| (max.to_string(), e))
        .collect();
    print_table("max ambiguity", &rows);
    println!();
    let mut rows = Vec::new();
    for (r, camera) in ["upright camera", "camera rolled by up to ±20°"]
        .iter()
        .enumerate()
    {
        for (t, tie) in TIES.iter().enumerate() {
            let name = match tie {
                None => format!("{camera}: no image up"),
                Some(x) => format!("{camera}: image up, tie {x}"),
            };
            rows.push((name, tie_errors[r][t].clone()));
        }
    }
    print_table("estimate", &rows);
}
