//! Score the default pipeline on a directory of mOSD scenes (ground truth in the `label`
//! field), per scene with its fragments and per subset, without building the binary: the
//! numbers of `gpsort eval segmentation` ([`gpsort_segment::scenes`]): a scene that cannot be
//! segmented is reported and scored as labelled nothing, as `eval` scores it.
//!
//!     cargo run --release -p gpsort-segment --example mosd -- DIR [--prior]
//!
//! `--prior` segments each scene a second time with its own first plane as the prior
//! (`segment_with_table`) and reports how many labels differ.

use std::collections::BTreeMap;
use std::path::PathBuf;

use gpsort_segment::eval::{MeanScore, SceneScore, mosd_subset, mosd_truth, score};
use gpsort_segment::scenes::{self, scene_number};
use gpsort_segment::{Params, segment, segment_with_table};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let dir = PathBuf::from(args.next().ok_or("usage: mosd DIR [--prior]")?);
    let prior = args.any(|a| a == "--prior");
    let files = scenes::list(&dir)?;
    let params = Params::default();
    let mut by_subset: BTreeMap<&str, Vec<SceneScore>> = BTreeMap::new();
    let mut all = Vec::new();
    for f in &files {
        let cloud = gpsort_cloud::io::read(f)?;
        let Some(truth) = cloud.labels().map(<[u32]>::to_vec) else {
            eprintln!("{}: no labels, skipped", f.display());
            continue;
        };
        let name = f.file_name().unwrap_or_default().to_string_lossy();
        // (labels, what to say after the score)
        let (labels, detail) = match segment(&cloud, &params) {
            Ok(seg) => {
                let mut detail = format!(
                    "fragments {}",
                    seg.objects.iter().filter(|o| o.fragment).count()
                );
                if prior {
                    let again = segment_with_table(&cloud, &params, &seg.table)?;
                    let differ = again
                        .labels
                        .iter()
                        .zip(&seg.labels)
                        .filter(|(a, b)| a != b)
                        .count();
                    detail += &format!("  prior: {:?}, {differ} labels differ", again.table_source);
                }
                (seg.labels, detail)
            }
            Err(e) => (vec![0; truth.len()], format!("not segmented: {e}")),
        };
        let s = score(&truth, &labels, mosd_truth)?;
        let line = format!(
            "{name:<14} F {:5.1}  objects {:2} / {:2}  {detail}",
            100.0 * s.f_measure,
            s.predicted_objects,
            s.true_objects,
        );
        println!("{line}");
        if let Some(sub) = scene_number(f).and_then(mosd_subset) {
            by_subset.entry(sub).or_default().push(s);
        }
        all.push(s);
    }
    println!("subset       scenes      F      P      R  F≥.75   tIoU");
    let row = |name: &str, m: MeanScore| {
        println!(
            "{name:<12} {:>6} {:>6.1} {:>6.1} {:>6.1} {:>6.1} {:>6.1}",
            m.scenes,
            100.0 * m.f_measure,
            100.0 * m.precision,
            100.0 * m.recall,
            100.0 * m.detected_075,
            100.0 * m.table_iou
        )
    };
    for sub in ["boxes", "stacked", "occluded", "cylindrical"] {
        if let Some(v) = by_subset.get(sub) {
            row(sub, MeanScore::of(v));
        }
    }
    row("mean", MeanScore::of(&all));
    Ok(())
}
