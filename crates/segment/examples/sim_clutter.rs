//! Segmentation of simulated cluttered scenes (objects dropped into a heap on the table, as
//! `gpsort scene --clutter objects`), scored against the renderer's per-pixel truth: scene
//! F-measure, and per object category the matched F, over-segmentation (an object split into
//! fragments) and under-segmentation (merged with a neighbour), see
//! `gpsort_segment::eval::ObjectScore`.
//!
//!     cargo run --release -p gpsort-segment --example sim_clutter -- \
//!         [--scenes 20] [--objects 14] [--first-seed 0] [--no-leftovers] [--no-holes] [--verbose]
//!         [--dump DIR]
//!
//! `--dump DIR` writes each scene's cloud with gpsort's labels (`segN.pcd`) and with the
//! truth (`truthN.pcd`).
//!
//! Scene `k` is the one `gpsort scene --seed (first-seed + k) --objects N --clutter objects`
//! writes (procedural library of 4 instances per category, seeded the same way).

use std::collections::BTreeMap;

use gpsort_segment::eval::{ObjectScore, SceneScore, mosd_truth, object_scores, score};
use gpsort_segment::{Params, segment};
use gpsort_world::{Arrangement, SceneSpec, World, procedural};

struct Options {
    scenes: u64,
    objects: usize,
    first_seed: u64,
    leftovers: bool,
    holes: bool,
    verbose: bool,
    dump: Option<std::path::PathBuf>,
}

fn options() -> Result<Options, Box<dyn std::error::Error>> {
    let mut o = Options {
        scenes: 20,
        objects: 14,
        first_seed: 0,
        leftovers: true,
        holes: true,
        verbose: false,
        dump: None,
    };
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut value = || args.next().ok_or(format!("{a} needs a value"));
        match a.as_str() {
            "--scenes" => o.scenes = value()?.parse()?,
            "--objects" => o.objects = value()?.parse()?,
            "--first-seed" => o.first_seed = value()?.parse()?,
            "--no-leftovers" => o.leftovers = false,
            "--no-holes" => o.holes = false,
            "--verbose" => o.verbose = true,
            "--dump" => o.dump = Some(value()?.into()),
            other => return Err(format!("unknown argument {other}").into()),
        }
    }
    Ok(o)
}

#[derive(Default)]
struct Tally {
    objects: usize,
    f_sum: f64,
    detected: usize,
    over: usize,
    merged: usize,
    missed: usize,
}

impl Tally {
    fn add(&mut self, s: &ObjectScore) {
        self.objects += 1;
        self.f_sum += s.f_measure;
        self.detected += (s.f_measure >= 0.75) as usize;
        self.over += s.over_segmented() as usize;
        self.merged += s.merged as usize;
        self.missed += (s.fragments == 0) as usize;
    }

    fn row(&self, name: &str) {
        let n = self.objects.max(1) as f64;
        println!(
            "{name:<12} {:>7} {:>7.1} {:>7.1} {:>6} {:>6} {:>6}",
            self.objects,
            100.0 * self.f_sum / n,
            100.0 * self.detected as f64 / n,
            self.over,
            self.merged,
            self.missed
        );
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let o = options()?;
    let params = Params {
        absorb_leftovers: o.leftovers,
        merge_across_holes: o.holes,
        ..Params::default()
    };
    let mut scenes: Vec<SceneScore> = Vec::new();
    let mut by_category: BTreeMap<String, Tally> = BTreeMap::new();
    let mut all = Tally::default();
    let mut seconds = 0.0;
    let (mut fragments_total, mut fragments_whole) = (0usize, 0usize);
    for k in 0..o.scenes {
        let seed = o.first_seed + k;
        let lib: Vec<_> = procedural::library(4, seed)?
            .into_iter()
            .map(std::sync::Arc::new)
            .collect();
        let spec = SceneSpec {
            objects: o.objects,
            arrangement: Arrangement::Cluttered,
            ..SceneSpec::default()
        };
        let (mut world, _) = World::new(spec, &lib, seed)?;
        let camera = world.default_camera();
        let obs = world.observe(&camera);
        let truth = obs
            .cloud
            .labels()
            .ok_or("rendered cloud has no labels")?
            .to_vec();
        let t = std::time::Instant::now();
        let seg = segment(&obs.cloud, &params)?;
        seconds += t.elapsed().as_secs_f64();
        let s = score(&truth, &seg.labels, mosd_truth)?;
        if let Some(dir) = &o.dump {
            std::fs::create_dir_all(dir)?;
            let mut c = obs.cloud.clone();
            c.set_labels(seg.labels.clone());
            gpsort_cloud::io::write_pcd(
                &dir.join(format!("seg{seed}.pcd")),
                &c,
                gpsort_cloud::io::PcdEncoding::Binary,
            )?;
            gpsort_cloud::io::write_pcd(
                &dir.join(format!("truth{seed}.pcd")),
                &obs.cloud,
                gpsort_cloud::io::PcdEncoding::Binary,
            )?;
        }
        let objects = object_scores(&truth, &seg.labels, mosd_truth)?;
        let (frag, whole) = fragments(&seg, &truth);
        fragments_total += frag;
        fragments_whole += whole;
        let mut line = format!(
            "seed {seed:>3}: F {:5.1}  objects {:2} predicted / {:2} visible, {frag} fragments ({whole} holding most of an object)",
            100.0 * s.f_measure,
            s.predicted_objects,
            s.true_objects
        );
        for os in &objects {
            let category = obs
                .truth
                .by_label(os.id * 10)
                .map_or("?".to_string(), |t| t.category.clone());
            if o.verbose && (os.over_segmented() || os.merged || os.f_measure < 0.75) {
                line += &format!(
                    "\n    {category:<11} #{:<3} {:>6} px  F {:5.1}  fragments {} {}",
                    os.id,
                    os.points,
                    100.0 * os.f_measure,
                    os.fragments,
                    if os.merged { "merged" } else { "" }
                );
            }
            by_category.entry(category).or_default().add(os);
            all.add(os);
        }
        println!("{line}");
        scenes.push(s);
    }
    let mean_f = scenes.iter().map(|s| s.f_measure).sum::<f64>() / scenes.len().max(1) as f64;
    println!(
        "\n{} scenes, mean scene F {:.1}, segmentation {:.1} ms a scene",
        scenes.len(),
        100.0 * mean_f,
        1e3 * seconds / scenes.len().max(1) as f64
    );
    println!(
        "fragments: {fragments_total} ({fragments_whole} of them holding more than half of a visible object)"
    );
    println!("category     objects  mean F  F≥.75  over  merged missed");
    for (name, t) in &by_category {
        t.row(name);
    }
    all.row("all");
    Ok(())
}

/// Predicted fragments (`Object::fragment`) in `seg`, and how many of them hold more than half
/// of the points of one true object (a whole, if small, object called a fragment).
fn fragments(seg: &gpsort_segment::Segmentation, truth: &[u32]) -> (usize, usize) {
    use gpsort_segment::eval::Truth;
    let id = |l: u32| match mosd_truth(l) {
        Truth::Object(k) => Some(k),
        _ => None,
    };
    let mut size: BTreeMap<u32, usize> = BTreeMap::new();
    for &l in truth {
        if let Some(k) = id(l) {
            *size.entry(k).or_default() += 1;
        }
    }
    let mut whole = 0;
    let frags: Vec<_> = seg.objects.iter().filter(|o| o.fragment).collect();
    for o in &frags {
        let mut held: BTreeMap<u32, usize> = BTreeMap::new();
        for &i in &o.indices {
            if let Some(k) = id(truth[i as usize]) {
                *held.entry(k).or_default() += 1;
            }
        }
        if held.iter().any(|(k, &n)| 2 * n > size[k]) {
            whole += 1;
        }
    }
    (frags.len(), whole)
}
