//! `gpsort eval`: score results against ground truth.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, bail};
use gpsort_cloud::io;
use gpsort_segment::eval::{MeanScore, SceneScore, mosd_subset, mosd_truth, score};
use serde::Serialize;

use super::segment::SegmentParams;

/// Arguments of `gpsort eval`.
#[derive(clap::Args)]
pub struct Args {
    #[command(subcommand)]
    what: What,
}

#[derive(clap::Subcommand)]
enum What {
    /// Score table-top segmentation on labelled scenes (mOSD convention).
    ///
    /// Every `*.pcd` in DIR must carry per-point ground truth in its `label` field: 0 = ignore,
    /// 1–9 = table, ≥ 20 = object `label / 10` (the modified Object Segmentation Database). gpsort
    /// segments each scene (unless --no-run); each `--pred NAME=DIR2` also scores the label
    /// clouds of the same file names in DIR2 (fields `label`, 1 = table, ≥ 2 = objects), e.g.
    /// PCL's pipeline from bench/segment.
    ///
    /// Measures (Xie et al., UOIS, on OSD): predicted and true objects are matched one-to-one by
    /// the Hungarian method on the F-measure of their point sets; overlap precision P = matched
    /// intersection / all predicted object points, recall R = matched intersection / all true
    /// object points, F = 2PR/(P+R); F≥.75 = fraction of true objects whose match has F ≥ 0.75;
    /// tIoU = table intersection over union. Ignored points count nowhere. Rows: the mOSD learn
    /// subsets by scene number (boxes 0–16, stacked 17–24, occluded 25–32, cylindrical 33–44) and
    /// the mean over all scenes; each entry is the mean of the per-scene scores.
    Segmentation(SegArgs),
}

#[derive(clap::Args)]
struct SegArgs {
    /// Directory of labelled scenes (`*.pcd`).
    dir: PathBuf,
    /// Also score precomputed label clouds: NAME=DIR (repeatable).
    #[arg(long, value_parser = parse_named)]
    pred: Vec<(String, PathBuf)>,
    /// Do not run gpsort; score only the --pred directories.
    #[arg(long)]
    no_run: bool,
    /// Write gpsort's label clouds into this directory (same file names).
    #[arg(long)]
    save: Option<PathBuf>,
    /// Print per-scene and summary scores as JSON instead of the table.
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    params: SegmentParams,
}

fn parse_named(s: &str) -> Result<(String, PathBuf), String> {
    let (name, dir) = s
        .split_once('=')
        .ok_or_else(|| format!("expected NAME=DIR, got `{s}`"))?;
    Ok((name.to_string(), PathBuf::from(dir)))
}

/// Run `gpsort eval`.
pub fn run(args: Args) -> anyhow::Result<()> {
    match args.what {
        What::Segmentation(a) => segmentation(a),
    }
}

/// The scene number at the end of a file stem (`learn17` → 17).
fn scene_number(path: &Path) -> Option<usize> {
    let stem = path.file_stem()?.to_str()?;
    let digits: String = stem
        .chars()
        .rev()
        .take_while(|c| c.is_ascii_digit())
        .collect();
    digits.chars().rev().collect::<String>().parse().ok()
}

#[derive(Serialize)]
struct SceneRow {
    scene: String,
    subset: &'static str,
    method: String,
    score: SceneScore,
}

fn segmentation(a: SegArgs) -> anyhow::Result<()> {
    let mut scenes: Vec<PathBuf> = std::fs::read_dir(&a.dir)
        .with_context(|| format!("reading directory {}", a.dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e.eq_ignore_ascii_case("pcd")))
        .collect();
    scenes.sort_by_key(|p| (scene_number(p), p.clone()));
    if scenes.is_empty() {
        bail!("{}: no .pcd scenes", a.dir.display());
    }
    if a.no_run && a.pred.is_empty() {
        bail!("--no-run needs at least one --pred NAME=DIR");
    }
    if let Some(dir) = &a.save {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let params = a.params.to_params();
    let mut methods: Vec<String> = Vec::new();
    if !a.no_run {
        methods.push("gpsort".to_string());
        eprintln!("gpsort eval: seed {}", params.ransac.seed);
    }
    methods.extend(a.pred.iter().map(|(n, _)| n.clone()));
    let mut rows: Vec<SceneRow> = Vec::new();
    let mut seg_ms: Vec<f64> = Vec::new();
    let bar = super::progress(scenes.len() as u64, "scenes");
    for path in &scenes {
        let name = path
            .file_name()
            .expect("a file")
            .to_string_lossy()
            .to_string();
        let subset = scene_number(path).and_then(mosd_subset).unwrap_or("other");
        let cloud = io::read(path)?;
        let Some(truth) = cloud.labels() else {
            bail!("{}: no `label` field with ground truth", path.display());
        };
        if !a.no_run {
            let t = Instant::now();
            let labels = match gpsort_segment::segment(&cloud, &params) {
                Ok(s) => s.labels,
                Err(e) => {
                    tracing::warn!("{name}: {e}");
                    vec![0; cloud.len()]
                }
            };
            seg_ms.push(t.elapsed().as_secs_f64() * 1e3);
            if let Some(dir) = &a.save {
                let out = super::segment::label_cloud(&cloud, &labels);
                io::write_pcd(&dir.join(&name), &out, io::PcdEncoding::Binary)?;
            }
            rows.push(SceneRow {
                scene: name.clone(),
                subset,
                method: "gpsort".into(),
                score: score(truth, &labels, mosd_truth)
                    .with_context(|| format!("scoring {}", path.display()))?,
            });
        }
        for (method, dir) in &a.pred {
            let pred_path = dir.join(&name);
            let pred = io::read(&pred_path)?;
            let Some(labels) = pred.labels() else {
                bail!("{}: no `label` field", pred_path.display());
            };
            rows.push(SceneRow {
                scene: name.clone(),
                subset,
                method: method.clone(),
                score: score(truth, labels, mosd_truth)
                    .with_context(|| format!("scoring {}", pred_path.display()))?,
            });
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    let subsets = ["boxes", "stacked", "occluded", "cylindrical", "other"];
    let mut summary: BTreeMap<String, Vec<(String, MeanScore)>> = BTreeMap::new();
    for m in &methods {
        let of = |want: Option<&str>| {
            MeanScore::of(
                rows.iter()
                    .filter(|r| &r.method == m && want.is_none_or(|w| r.subset == w))
                    .map(|r| &r.score),
            )
        };
        let mut v: Vec<(String, MeanScore)> = subsets
            .iter()
            .map(|s| (s.to_string(), of(Some(s))))
            .filter(|(_, s)| s.scenes > 0)
            .collect();
        v.push(("mean".to_string(), of(None)));
        summary.insert(m.clone(), v);
    }
    if a.json {
        #[derive(Serialize)]
        struct Out<'a> {
            seed: u64,
            scenes: &'a [SceneRow],
            summary: &'a BTreeMap<String, Vec<(String, MeanScore)>>,
            gpsort_ms_per_scene: Option<f64>,
        }
        let mean_ms =
            (!seg_ms.is_empty()).then(|| seg_ms.iter().sum::<f64>() / seg_ms.len() as f64);
        println!(
            "{}",
            serde_json::to_string_pretty(&Out {
                seed: params.ransac.seed,
                scenes: &rows,
                summary: &summary,
                gpsort_ms_per_scene: mean_ms,
            })?
        );
        return Ok(());
    }
    print_table(&methods, &summary);
    if !seg_ms.is_empty() {
        println!(
            "gpsort: {:.1} ms per scene (mean, including nothing but segmentation)",
            seg_ms.iter().sum::<f64>() / seg_ms.len() as f64
        );
    }
    Ok(())
}

fn print_table(methods: &[String], summary: &BTreeMap<String, Vec<(String, MeanScore)>>) {
    let mut head = format!("{:<12} {:>6}", "subset", "scenes");
    for m in methods {
        head += &format!(" | {:^34}", m);
    }
    println!("{head}");
    let mut sub = format!("{:<12} {:>6}", "", "");
    for _ in methods {
        sub += &format!(
            " | {:>6} {:>6} {:>6} {:>6} {:>6}",
            "F", "P", "R", "F≥.75", "tIoU"
        );
    }
    println!("{sub}");
    let first = &summary[&methods[0]];
    for (k, (name, s)) in first.iter().enumerate() {
        let mut line = format!("{:<12} {:>6}", name, s.scenes);
        for m in methods {
            let (_, s) = &summary[m][k];
            line += &format!(
                " | {:>6.1} {:>6.1} {:>6.1} {:>6.1} {:>6.1}",
                100.0 * s.f_measure,
                100.0 * s.precision,
                100.0 * s.recall,
                100.0 * s.detected_075,
                100.0 * s.table_iou
            );
        }
        println!("{line}");
    }
}
