//! What the classifier says about the segments of real labelled table tops that are not whole
//! objects. Every scene of a directory of mOSD-labelled clouds (real Kinect frames, per-point
//! object labels, no category names) is segmented and classified as `gpsort classify` does;
//! each segment is then, by the truth of its points:
//!
//! - *whole*: most of its points are one true object's, and it holds more of that object than
//!   any other segment does;
//! - *piece*: most of its points are a true object's that another segment holds more of (an
//!   over-segmented part);
//! - *background*: most of its points are of no true object (table, clutter, unlabelled).
//!
//! and it was given a class, called unknown, or left undescribed (a fragment). A piece or a
//! background segment given a class is the failure issue 17 counts as "fragments with a class".
//! The objects of mOSD have no category names, so whether a whole object's class is right is not
//! measured here.
//!
//! ```text
//! cargo run --release -p gpsort-compose --example scene_pieces -- MODEL_DIR SCENE_DIR [--list]
//! ```

use std::collections::BTreeMap;
use std::path::PathBuf;

use gpsort_cloud::io::scene::SceneOptions;
use gpsort_compose::bundle::Bundle;
use gpsort_compose::study;
use gpsort_segment::eval::{Truth, mosd_truth};
use gpsort_sort::perception::Detection;

type Res<T> = Result<T, Box<dyn std::error::Error + Send + Sync>>;

#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Debug)]
enum Kind {
    Whole,
    Piece,
    Background,
}

#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Debug)]
enum Said {
    Class,
    Unknown,
    Fragment,
}

fn said(d: &Detection) -> Said {
    if d.belief.views == 0 {
        Said::Fragment
    } else if d.belief.is_unknown() {
        Said::Unknown
    } else {
        Said::Class
    }
}

/// Each detection's kind, by the truth of its points.
fn kinds(truth: &[u32], dets: &[Detection]) -> Vec<Kind> {
    // The true object most of each detection's points belong to, and how many.
    let majority: Vec<Option<(u32, usize)>> = dets
        .iter()
        .map(|d| {
            let mut count: BTreeMap<Option<u32>, usize> = BTreeMap::new();
            for &i in &d.pixels {
                let g = match mosd_truth(truth[i as usize]) {
                    Truth::Object(g) => Some(g),
                    _ => None,
                };
                *count.entry(g).or_default() += 1;
            }
            let (&g, &n) = count.iter().max_by_key(|&(g, n)| (*n, *g))?;
            g.map(|g| (g, n))
        })
        .collect();
    // Of the detections mostly of one true object, the one holding most of it is whole.
    let mut holder: BTreeMap<u32, (usize, usize)> = BTreeMap::new();
    for (k, m) in majority.iter().enumerate() {
        if let Some((g, n)) = *m {
            let e = holder.entry(g).or_insert((k, n));
            if n > e.1 {
                *e = (k, n);
            }
        }
    }
    majority
        .iter()
        .enumerate()
        .map(|(k, m)| match m {
            None => Kind::Background,
            Some((g, _)) if holder[g].0 == k => Kind::Whole,
            Some(_) => Kind::Piece,
        })
        .collect()
}

fn main() -> Res<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let usage = "usage: scene_pieces MODEL_DIR SCENE_DIR [--list]";
    let model = PathBuf::from(args.first().ok_or(usage)?);
    let dir = PathBuf::from(args.get(1).ok_or(usage)?);
    let list = args.iter().any(|a| a == "--list");
    let bundle = Bundle::load(&model)?;
    let describer = bundle.describer();
    let perception = study::pipeline(&describer, &bundle.gp);
    let classes = bundle.classes();
    let scenes = gpsort_segment::scenes::list(&dir)?;
    let mut total: BTreeMap<(Kind, Said), usize> = BTreeMap::new();
    let mut true_objects = 0;
    println!(
        "scene          true  whole(class/unk/frag)  piece(class/unk/frag)  background(class/unk/frag)"
    );
    for path in &scenes {
        let scene = SceneOptions::default().load(path)?;
        let truth = scene
            .camera
            .labels()
            .ok_or_else(|| format!("{}: no label field", path.display()))?
            .to_vec();
        let (_, dets) = perception.detect(&scene.camera)?;
        let kinds = kinds(&truth, &dets);
        let mut here: BTreeMap<(Kind, Said), usize> = BTreeMap::new();
        for (d, &k) in dets.iter().zip(&kinds) {
            *here.entry((k, said(d))).or_default() += 1;
            if list && k != Kind::Whole {
                let s = d.summary(0, classes);
                println!(
                    "    {k:?}: {} points, {} {:.2}, novelty {:?}, clearance {:.3}",
                    s.points, s.class, s.probability, s.novelty, d.clearance
                );
            }
        }
        let mut gts: Vec<u32> = truth
            .iter()
            .filter_map(|&l| match mosd_truth(l) {
                Truth::Object(g) => Some(g),
                _ => None,
            })
            .collect();
        gts.sort_unstable();
        gts.dedup();
        true_objects += gts.len();
        let cell = |m: &BTreeMap<(Kind, Said), usize>, k| {
            let n = |s| m.get(&(k, s)).copied().unwrap_or(0);
            format!(
                "{}/{}/{}",
                n(Said::Class),
                n(Said::Unknown),
                n(Said::Fragment)
            )
        };
        println!(
            "{:<14} {:>4}  {:>21}  {:>21}  {:>26}",
            path.file_name().unwrap_or_default().to_string_lossy(),
            gts.len(),
            cell(&here, Kind::Whole),
            cell(&here, Kind::Piece),
            cell(&here, Kind::Background)
        );
        for (k, n) in here {
            *total.entry(k).or_default() += n;
        }
    }
    let n = |k, s| total.get(&(k, s)).copied().unwrap_or(0);
    let frames = scenes.len();
    println!(
        "{frames} frames, {true_objects} true objects: whole {} (class {}, unknown {}, fragment {}); \
         pieces {} with a class ({:.2} per frame), {} unknown, {} fragments; background {} with a \
         class ({:.2} per frame), {} unknown, {} fragments",
        n(Kind::Whole, Said::Class)
            + n(Kind::Whole, Said::Unknown)
            + n(Kind::Whole, Said::Fragment),
        n(Kind::Whole, Said::Class),
        n(Kind::Whole, Said::Unknown),
        n(Kind::Whole, Said::Fragment),
        n(Kind::Piece, Said::Class),
        n(Kind::Piece, Said::Class) as f64 / frames as f64,
        n(Kind::Piece, Said::Unknown),
        n(Kind::Piece, Said::Fragment),
        n(Kind::Background, Said::Class),
        n(Kind::Background, Said::Class) as f64 / frames as f64,
        n(Kind::Background, Said::Unknown),
        n(Kind::Background, Said::Fragment),
    );
    Ok(())
}
