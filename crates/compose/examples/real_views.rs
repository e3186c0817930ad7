//! Development check of a model bundle on the real labelled views of `data/real/objects`
//! (`<category>/<instance>/<view>`): each view is built (a masked depth PNG on its table, or a
//! segmented object cloud standing on its lowest points along the frame's up axis), described
//! with the bundle's describer and classified by its GP, and one line per view is printed:
//! truth, class, probability, novelty and the GP's latent variance. The last lines count
//! in-class views right and out-of-class views called unknown.
//!
//! ```text
//! cargo run --release -p gpsort-compose --example real_views -- MODEL_DIR [data/real/objects]
//! ```
//!
//! This is a development tool, not the product's reader of real views (that is the CLI's):
//! the up axis of a pre-segmented cloud is taken from its frame as `data/real/README.md`
//! states it (iCub: z up; PCL's camera frame looking along −z: y up).

use std::path::{Path, PathBuf};

use gpsort_cloud::Cloud;
use gpsort_cloud::io::depth_png::{self, Intrinsics};
use gpsort_compose::bundle::Bundle;
use gpsort_compose::pipeline::ViewClassifier;
use gpsort_features::shape::Plane;
use gpsort_segment::{RansacParams, fit_plane};

type Res<T> = Result<T, Box<dyn std::error::Error + Send + Sync>>;

fn main() -> Res<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let model = PathBuf::from(args.first().ok_or("usage: real_views MODEL [DIR]")?);
    let dir = PathBuf::from(args.get(1).map_or("data/real/objects", String::as_str));
    let bundle = Bundle::load(&model)?;
    let describer = bundle.describer();
    let classes = bundle.classes().to_vec();
    let (mut inc, mut inc_right, mut inc_unknown) = (0, 0, 0);
    let (mut out, mut out_unknown) = (0, 0);
    for (category, instance, view) in views(&dir)? {
        let (cloud, table) = match build(&view) {
            Ok(v) => v,
            Err(e) => {
                println!("{category}/{instance}: {e}");
                continue;
            }
        };
        let code = describer.code_on(&cloud, Some(&table))?;
        let belief = describer.with_novelty(bundle.gp.classify(&code)?, &code)?;
        let (c, p) = belief.best();
        let unknown = belief.is_unknown();
        let said = if unknown { "unknown" } else { &classes[c] };
        println!(
            "{:<12} {:<14} {:>6} pts  → {:<12} ({:<11} {:.2})  novelty {}  latent var {:.1}",
            category,
            instance,
            cloud.valid_count(),
            said,
            classes[c],
            p,
            belief.novelty.map_or("-".into(), |n| format!("{n:.2}")),
            belief.latent_var.unwrap_or(f64::NAN)
        );
        if classes.contains(&category) {
            inc += 1;
            inc_right += usize::from(!unknown && classes[c] == category);
            inc_unknown += usize::from(unknown);
        } else {
            out += 1;
            out_unknown += usize::from(unknown);
        }
    }
    println!("in-class right: {inc_right}/{inc}  (called unknown: {inc_unknown}/{inc})");
    println!("out-of-class called unknown: {out_unknown}/{out}");
    Ok(())
}

/// `(category, instance, view path)` of every view under `dir`, sorted. A scene view is named
/// by its depth PNG.
fn views(dir: &Path) -> Res<Vec<(String, String, PathBuf)>> {
    let mut out = Vec::new();
    for cat in sorted(dir)? {
        for inst in sorted(&cat)? {
            for f in sorted(&inst)? {
                let name = f.file_name().unwrap().to_string_lossy().to_string();
                if name.ends_with("-depth.png") || name.ends_with(".pcd") || name.ends_with(".ply")
                {
                    let n = |p: &Path| p.file_name().unwrap().to_string_lossy().to_string();
                    out.push((n(&cat), n(&inst), f));
                }
            }
        }
    }
    Ok(out)
}

fn sorted(dir: &Path) -> Res<Vec<PathBuf>> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)?
        .map(|e| e.map(|e| e.path()))
        .collect::<Result<_, _>>()?;
    v.sort();
    Ok(v)
}

/// The object's points and the table it stands on.
fn build(view: &Path) -> Res<(Cloud, Plane)> {
    let name = view.to_string_lossy();
    if let Some(stem) = name.strip_suffix("-depth.png") {
        return masked(stem);
    }
    let cloud = gpsort_cloud::io::read(view)?;
    // iCub clouds are in the robot's z-up frame; PCL's milk carton in an OpenGL-style camera
    // frame (y up).
    let up = if name.contains("icub") {
        [0.0, 0.0, 1.0]
    } else {
        [0.0, 1.0, 0.0]
    };
    let low = cloud
        .valid_points()
        .map(|(_, p)| up[0] * p[0] + up[1] * p[1] + up[2] * p[2])
        .fold(f32::INFINITY, f32::min);
    Ok((cloud, Plane::new(up, -low)))
}

/// A depth PNG with its intrinsics and mask: the mask's points, on the plane fitted by RANSAC
/// to the points outside the mask (normal towards the camera).
fn masked(stem: &str) -> Res<(Cloud, Plane)> {
    #[derive(serde::Deserialize)]
    struct K {
        fx: f32,
        fy: f32,
        cx: f32,
        cy: f32,
        depth_scale: f32,
    }
    let k: K = serde_json::from_str(&std::fs::read_to_string(format!("{stem}-intrinsics.json"))?)?;
    let k = Intrinsics {
        fx: k.fx,
        fy: k.fy,
        cx: k.cx,
        cy: k.cy,
        depth_scale: k.depth_scale,
    };
    let cloud = depth_png::read(Path::new(&format!("{stem}-depth.png")), &k)?;
    let mask = read_mask(Path::new(&format!("{stem}-mask.png")))?;
    if mask.len() != cloud.len() {
        return Err(format!("{stem}: mask and depth differ in size").into());
    }
    let object: Vec<u32> = (0..cloud.len())
        .filter(|&i| mask[i] && cloud.is_valid(i))
        .map(|i| i as u32)
        .collect();
    let rest: Vec<[f32; 3]> = cloud
        .valid_points()
        .filter(|(i, _)| !mask[*i])
        .map(|(_, p)| p)
        .collect();
    let fit = fit_plane(&rest, &RansacParams::default()).ok_or("no table plane")?;
    let (n, d) = (fit.plane.normal, fit.plane.d);
    Ok((cloud.select(object).cloud, Plane::new(n, d)))
}

fn read_mask(path: &Path) -> Res<Vec<bool>> {
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path)?));
    let mut reader = decoder.read_info()?;
    let mut buf = vec![0; reader.output_buffer_size().ok_or("mask too large")?];
    let info = reader.next_frame(&mut buf)?;
    let bytes = info.line_size / info.width as usize;
    Ok(buf[..info.buffer_size()]
        .chunks(bytes.max(1))
        .map(|px| px[0] != 0)
        .collect())
}
