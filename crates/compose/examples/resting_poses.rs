//! Development experiment (issue 17, objects that do not stand upright): train the study's
//! model with the resting poses of a number of drops per training instance besides the
//! upright turntable (0: the paper's capture) and compare what can be chosen on — the GP's
//! held-out accuracy on objects of cluttered training scenes (heaps, where most objects lie
//! or stand upside down) and on the turntable views, the novelty AUROC and detection with
//! distractors held out by kind — and, for information only, the simulated unseen-instance
//! accuracy (upright turntable views) and the real views of `data/real/objects`.
//!
//! ```text
//! cargo run --release -p gpsort-compose --example resting_poses -- [--full] [DROPS[side]…]
//! ```
//!
//! `3` is three drops, every other one upside down; `3side` three drops all on the side.

use std::path::PathBuf;

mod common;

use gpsort_compose::progress::Quiet;
use gpsort_compose::study::{self, StudyConfig};
use gpsort_world::capture::RestingViews;

type Res<T> = Result<T, Box<dyn std::error::Error + Send + Sync>>;

fn main() -> Res<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let full = args.iter().any(|a| a == "--full");
    let drops: Vec<(usize, bool)> = args
        .iter()
        .filter(|a| !a.starts_with("--"))
        .map(|a| match a.strip_suffix("side") {
            Some(n) => n.parse::<usize>().map(|n| (n, false)),
            None => a.parse::<usize>().map(|n| (n, true)),
        })
        .collect::<Result<_, _>>()?;
    let drops = if drops.is_empty() {
        vec![(0, true), (3, true)]
    } else {
        drops
    };
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data");
    let mut cfg = StudyConfig::new(!full, 2016, Some(root.join("meshes")));
    let set = study::object_set(&cfg)?;
    common::print_study(&cfg, &set);
    let base = cfg.resting.clone().expect("the study's resting poses");
    for (d, upside_down) in drops {
        cfg.resting = (d > 0).then(|| RestingViews {
            drops: d,
            upside_down,
            ..base.clone()
        });
        let label = format!("{d}{}", if upside_down { "" } else { "side" });
        let views = study::describe(&cfg, &set, &Quiet)?;
        let run = common::Run::of_study(
            &cfg,
            &set,
            &views,
            &format!("gpsort-resting-{label}"),
            &root,
        )?;
        println!(
            "drops {label}: {} training views | {}",
            views.train.len(),
            run.figures()
        );
    }
    Ok(())
}
