//! Development experiment (issue 17, "unknown" on real objects): does weighing the code's
//! dimensions help the novelty distance? Candidates, chosen on the training data's held-out
//! AUROC (in-class views by instance folds, distractors by kind, as `study` calibrates):
//! the plain Euclidean distance (gpsort's), Fisher weights (between-class over within-class
//! variance per dimension, the within-class variance shrunk by adding its mean) and within-instance whitening (each dimension
//! over its spread among views of one instance: what a new view or a new sensor moves). For
//! information only, each one's novelty on the real views of `data/real/objects`. Last, the
//! plain distance with 1 to 80 neighbours averaged (what `novelty::calibrate` now chooses
//! among).
//!
//! ```text
//! cargo run --release -p gpsort-compose --example novelty_metric -- [--full] [--dump FILE.json]
//! ```
//!
//! `--dump` also writes every code with its class, instance, fold and sensor (training, test,
//! distractor and real views), for trying other detectors outside gpsort.

use std::path::PathBuf;

use gpsort_compose::calibrate::instance_folds;
use gpsort_compose::labelled;
use gpsort_compose::novelty::{self, Method};
use gpsort_compose::pipeline::Describer;
use gpsort_compose::progress::Quiet;
use gpsort_compose::study::code_rows;
use gpsort_compose::study::{self, CALIBRATION_FOLDS, StudyConfig};
use gpsort_compose::training;

/// Neighbours averaged in the weighting comparison (gpsort's fixed number until the
/// calibration chose it; the last part of the output tries others).
const K: usize = 5;

type Res<T> = Result<T, Box<dyn std::error::Error + Send + Sync>>;

/// Per-dimension variance of the group means (between) and mean variance inside the groups
/// (within), groups given by `group`.
fn spread(codes: &[Vec<f32>], group: &[String]) -> (Vec<f64>, Vec<f64>) {
    let dim = codes[0].len();
    let mut names: Vec<&String> = group.iter().collect();
    names.sort();
    names.dedup();
    let mut grand = vec![0.0; dim];
    for c in codes {
        for d in 0..dim {
            grand[d] += f64::from(c[d]) / codes.len() as f64;
        }
    }
    let (mut between, mut within) = (vec![0.0; dim], vec![0.0; dim]);
    for name in &names {
        let members: Vec<&Vec<f32>> = codes
            .iter()
            .zip(group)
            .filter(|(_, g)| g == name)
            .map(|(c, _)| c)
            .collect();
        let n = members.len() as f64;
        for d in 0..dim {
            let m = members.iter().map(|c| f64::from(c[d])).sum::<f64>() / n;
            between[d] += (m - grand[d]).powi(2) / names.len() as f64;
            within[d] += members
                .iter()
                .map(|c| (f64::from(c[d]) - m).powi(2))
                .sum::<f64>()
                / codes.len() as f64;
        }
    }
    (between, within)
}

/// Mean distance from `code` to its `k` nearest rows of `codes` that `keep` allows.
fn knn(codes: &[Vec<f32>], k: usize, code: &[f32], keep: impl Fn(usize) -> bool) -> f64 {
    let mut d: Vec<f64> = codes
        .iter()
        .enumerate()
        .filter(|(j, _)| keep(*j))
        .map(|(_, c)| {
            c.iter()
                .zip(code)
                .map(|(a, b)| (f64::from(*a) - f64::from(*b)).powi(2))
                .sum::<f64>()
                .sqrt()
        })
        .collect();
    d.sort_by(f64::total_cmp);
    d.truncate(k);
    d.iter().sum::<f64>() / d.len().max(1) as f64
}

/// Held-out scores with a new sensor as well as new instances: each view against the
/// training codes of the other folds taken by the other kinds of sensor only.
fn held_out_by_sensor(
    codes: &[Vec<f32>],
    fold: &[usize],
    sensor: &[Option<&str>],
    distractors: &[Vec<f32>],
    dfold: &[usize],
    dsensor: &[Option<&str>],
) -> novelty::HeldOut {
    let k = K;
    let score = |code: &[f32], f: usize, s: Option<&str>| {
        knn(codes, k, code, |j| {
            fold[j] != f && (s.is_none() || sensor[j] != s)
        })
    };
    novelty::HeldOut {
        in_class: (0..codes.len())
            .map(|i| score(&codes[i], fold[i], sensor[i]))
            .collect(),
        distractors: (0..distractors.len())
            .map(|i| score(&distractors[i], dfold[i], dsensor[i]))
            .collect(),
    }
}

fn scaled(codes: &[Vec<f32>], w: &[f64]) -> Vec<Vec<f32>> {
    codes
        .iter()
        .map(|c| c.iter().zip(w).map(|(v, s)| v * s.sqrt() as f32).collect())
        .collect()
}

fn main() -> Res<()> {
    let full = std::env::args().any(|a| a == "--full");
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data");
    let cfg = StudyConfig::new(!full, 2016, Some(root.join("meshes")));
    let set = study::object_set(&cfg)?;
    let mut views = study::describe(&cfg, &set, &Quiet)?;
    let codebook = cfg.learn_codebook(&views.train, cfg.codebook_k)?;
    // "Unknown" is calibrated on the views of objects alone (the heap views follow them).
    views.train.truncate(study::turntable_len(&views.train)?);
    let shape = views.descriptors.shape;
    let xtr = code_rows(&training::codes(
        &views.train,
        &codebook,
        cfg.encoder,
        shape,
    )?);
    let xd = code_rows(&training::codes(
        &views.distractors,
        &codebook,
        cfg.encoder,
        shape,
    )?);
    let fold = instance_folds(&views.train, CALIBRATION_FOLDS);
    let dfold = study::distractor_folds(&views.distractors);
    let describer = Describer {
        spec: views.descriptors.clone(),
        codebook: codebook.clone(),
        encoder: cfg.encoder,
        novelty: None,
    };
    let dump = std::env::args()
        .skip_while(|a| a != "--dump")
        .nth(1)
        .map(PathBuf::from);
    let listing = labelled::list(&root.join("real/objects"))?;
    let mut real = Vec::new();
    for v in &listing.views {
        let o = labelled::load(v)?;
        real.push((
            v.instance.clone(),
            describer.code_on(&o.cloud, Some(&o.table))?,
        ));
    }
    if let Some(path) = &dump {
        let xte = code_rows(&training::codes(
            &views.test,
            &codebook,
            cfg.encoder,
            shape,
        )?);
        let entry =
            |v: &gpsort_compose::training::ViewDescriptors, code: &Vec<f32>, fold: usize| {
                serde_json::json!({"class": v.category, "instance": v.instance, "fold": fold,
                "sensor": v.sensor, "view": v.view, "code": code})
            };
        let out = serde_json::json!({
            "train": views.train.iter().zip(&xtr).zip(&fold).map(|((v, c), &f)| entry(v, c, f)).collect::<Vec<_>>(),
            "test": views.test.iter().zip(&xte).map(|(v, c)| entry(v, c, 0)).collect::<Vec<_>>(),
            "distractors": views.distractors.iter().zip(&xd).zip(&dfold).map(|((v, c), &f)| entry(v, c, f)).collect::<Vec<_>>(),
            "real": real.iter().map(|(i, c)| serde_json::json!({"instance": i, "code": c})).collect::<Vec<_>>(),
        });
        std::fs::write(path, serde_json::to_vec(&out)?)?;
        println!("wrote {}", path.display());
    }
    let classes: Vec<String> = views.train.iter().map(|v| v.category.clone()).collect();
    let instances: Vec<String> = views.train.iter().map(|v| v.instance.clone()).collect();
    let dim = xtr[0].len();
    let (bc, wc) = spread(&xtr, &classes);
    let (_, wi) = spread(&xtr, &instances);
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let (mwc, mwi) = (mean(&wc), mean(&wi));
    let fisher: Vec<f64> = bc.iter().zip(&wc).map(|(b, w)| b / (w + mwc)).collect();
    let whiten: Vec<f64> = wi.iter().map(|w| 1.0 / (w + mwi)).collect();
    let norm = |w: Vec<f64>| {
        let m = mean(&w);
        w.into_iter().map(|v| v / m).collect::<Vec<f64>>()
    };
    for (name, w) in [
        ("plain", vec![1.0; dim]),
        ("fisher", norm(fisher)),
        ("within-instance whitening", norm(whiten)),
    ] {
        let model = novelty::calibrate(
            &scaled(&xtr, &w),
            &fold,
            &scaled(&xd, &w),
            &dfold,
            &novelty::Search {
                ks: &[K],
                shape: None,
                ..novelty::Search::study(None)
            },
        )?;
        let distance_auroc = model
            .calibration
            .auroc_by_method
            .iter()
            .find(|(m, _)| *m == Method::Distance)
            .map_or(f64::NAN, |x| x.1);
        let sensor: Vec<Option<&str>> = views.train.iter().map(|v| v.sensor).collect();
        let dsensor: Vec<Option<&str>> = views.distractors.iter().map(|v| v.sensor).collect();
        let by_sensor = held_out_by_sensor(
            &scaled(&xtr, &w),
            &fold,
            &sensor,
            &scaled(&xd, &w),
            &dfold,
            &dsensor,
        );
        let sensor_auroc = novelty::auroc(&by_sensor.in_class, &by_sensor.distractors);
        let mut line = format!(
            "{name}: held-out AUROC distance {distance_auroc:.3}, with the sensor held out too {sensor_auroc:.3} ({:?} kept), {}/{} distractors, {}/{} in-class unknown | real:",
            model.method,
            model.calibration.distractors_unknown,
            model.calibration.distractors,
            model.calibration.in_class_unknown,
            model.calibration.in_class
        );
        let (mut in_unknown, mut in_n, mut out_unknown, mut out_n) = (0, 0, 0, 0);
        for (inst, code) in &real {
            let c: Vec<f32> = code
                .iter()
                .zip(&w)
                .map(|(v, s)| v * s.sqrt() as f32)
                .collect();
            let n = model.novelty(&c)?;
            let out = inst.starts_with("other/");
            if out {
                out_n += 1;
                out_unknown += usize::from(n > 1.0);
            } else {
                in_n += 1;
                in_unknown += usize::from(n > 1.0);
            }
            line += &format!(" {}={n:.2}", inst.rsplit('/').next().unwrap_or(inst));
        }
        println!(
            "{line}\n  in-class unknown {in_unknown}/{in_n}, out-of-class unknown {out_unknown}/{out_n}"
        );
    }
    // The number of neighbours averaged, for the plain distance.
    for k in [1, 3, 5, 10, 20, 40, 80] {
        let search = novelty::Search {
            ks: &[k],
            ..novelty::Search::study(None)
        };
        let model = novelty::calibrate(&xtr, &fold, &xd, &dfold, &search)?;
        let auroc = |m: Method| {
            model
                .calibration
                .auroc_by_method
                .iter()
                .find(|(x, _)| *x == m)
                .map_or(f64::NAN, |x| x.1)
        };
        let (mut in_unknown, mut out_unknown) = (0, 0);
        for (inst, code) in &real {
            let unknown = model.novelty(code)? > 1.0;
            if inst.starts_with("other/") {
                out_unknown += usize::from(unknown);
            } else {
                in_unknown += usize::from(unknown);
            }
        }
        println!(
            "k = {k}: held-out AUROC distance {:.3}, ratio {:.3} ({:?} kept) | real: in-class unknown {in_unknown}, out-of-class unknown {out_unknown}",
            auroc(Method::Distance),
            auroc(Method::Ratio),
            model.method
        );
    }
    Ok(())
}
