//! The default pipeline on the real frames in `data/real` (sensors other than mOSD's Kinect):
//! segments per scene with their size and whether they are fragments, and for each object
//! frame (depth PNG + mask) the IoU of the best segment with the mask and the number of
//! segments that hold ≥ 10 % of the mask. Times are the segmenter's alone (fastest of 10 runs),
//! I/O excluded.
//!
//!     cargo run --release -p gpsort-segment --example real [-- ROOT]
//!
//! ROOT defaults to the repository's `data/real`. `SEG_DUMP=DIR` writes each labelling as a
//! colour PNG into DIR; `SEG_RAW=1` turns off the merges after the convexity split (insides,
//! occluded parts, left-overs) to show the segments they start from. A fragment's size is
//! printed with an `f`.

use std::path::PathBuf;
use std::time::Instant;

use gpsort_cloud::Cloud;
use gpsort_segment::{Params, Segmentation, segment};

#[path = "../tests/frames/mod.rs"]
mod frames;

fn summary(seg: &Segmentation) -> String {
    seg.objects
        .iter()
        .map(|o| format!("{}{}", o.indices.len(), if o.fragment { "f" } else { "" }))
        .collect::<Vec<_>>()
        .join(" ")
}

/// Write the labels as a colour PNG (objects in colours, table grey, invalid black).
fn dump(
    path: &std::path::Path,
    cloud: &Cloud,
    seg: &Segmentation,
) -> Result<(), Box<dyn std::error::Error>> {
    let mut rgb = Vec::with_capacity(3 * seg.labels.len());
    for (i, &l) in seg.labels.iter().enumerate() {
        let c = match l {
            0 if cloud.is_valid(i) => [40, 40, 40],
            0 => [0, 0, 0],
            1 => [110, 110, 110],
            l => {
                let h = l.wrapping_mul(2654435761);
                [
                    (h >> 24) as u8 | 64,
                    (h >> 16) as u8 | 64,
                    (h >> 8) as u8 | 64,
                ]
            }
        };
        rgb.extend(c);
    }
    let mut enc = png::Encoder::new(
        std::io::BufWriter::new(std::fs::File::create(path)?),
        seg.width as u32,
        seg.height as u32,
    );
    enc.set_color(png::ColorType::Rgb);
    enc.write_header()?.write_image_data(&rgb)?;
    Ok(())
}

fn run(cloud: &Cloud) -> Result<(Segmentation, f64), Box<dyn std::error::Error>> {
    let mut params = Params::default();
    if std::env::var_os("SEG_RAW").is_some() {
        params.merge_interiors = false;
        params.merge_occluded = false;
        params.merge_across_holes = false;
        params.absorb_leftovers = false;
    }
    let mut best = f64::INFINITY;
    let mut seg = None;
    for _ in 0..10 {
        let t = Instant::now();
        let s = segment(cloud, &params)?;
        best = best.min(t.elapsed().as_secs_f64() * 1e3);
        seg = Some(s);
    }
    Ok((seg.expect("ran"), best))
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let root = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(frames::data_real);
    let mug = root.join("scenes/table_scene_mug_stereo_textured.pcd");
    let cloud = gpsort_cloud::io::read(&mug)?;
    let (seg, ms) = run(&cloud)?;
    let out = std::env::var_os("SEG_DUMP").map(PathBuf::from);
    if let Some(d) = &out {
        dump(&d.join("stereo_mug.png"), &cloud, &seg)?;
    }
    println!(
        "{:<24} {:2} segments [{}]  {ms:6.1} ms",
        "stereo mug",
        seg.objects.len(),
        summary(&seg)
    );
    for f in frames::all(&root)? {
        let (seg, ms) = run(&f.cloud)?;
        if let Some(d) = &out {
            dump(
                &d.join(format!("{}.png", f.name.replace('/', "_"))),
                &f.cloud,
                &seg,
            )?;
        }
        let area = f.mask.iter().filter(|&&m| m).count();
        let mut best = (0.0f64, 0u32);
        let mut holding = 0;
        for o in &seg.objects {
            let inter = o.indices.iter().filter(|&&i| f.mask[i as usize]).count();
            if inter * 10 >= area {
                holding += 1;
            }
            let iou = frames::iou(&o.indices, &f.mask);
            if iou > best.0 {
                best = (iou, o.label);
            }
        }
        println!(
            "{:<24} {:2} segments [{}]  IoU {:.3} (label {})  {} hold ≥10 %  {ms:6.1} ms",
            f.name,
            seg.objects.len(),
            summary(&seg),
            best.0,
            best.1,
            holding
        );
    }
    Ok(())
}
