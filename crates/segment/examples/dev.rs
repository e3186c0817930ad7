//! Development aid (temporary): segment mOSD scenes or a synthetic scene, print scores and
//! write a label image.
#[path = "../tests/common/mod.rs"]
mod common;

use gpsort_segment::eval::{mosd_subset, mosd_truth, score, MeanScore};
use gpsort_segment::{segment, Method, Params};
use std::io::Write;

fn ppm(path: &str, w: usize, h: usize, labels: &[u32]) {
    let mut f = std::fs::File::create(path).unwrap();
    write!(f, "P6\n{w} {h}\n255\n").unwrap();
    for &l in labels {
        let c = match l {
            0 => [0u8, 0, 0],
            1 => [80, 80, 80],
            l => {
                let x = l.wrapping_mul(2654435761);
                [(x >> 8) as u8 | 64, (x >> 16) as u8 | 64, (x >> 24) as u8 | 64]
            }
        };
        f.write_all(&c).unwrap();
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let method = if args.iter().any(|a| a == "--euclid") { Method::Euclidean } else { Method::Convex };
    let mut p = if method == Method::Euclidean { Params::euclidean_baseline() } else { Params::default() };
    for a in &args {
        if let Some(v) = a.strip_prefix("--flat=") { p.convex.flat_angle_deg = v.parse().unwrap(); }
        if let Some(v) = a.strip_prefix("--frag=") { p.convex.min_fragment = v.parse().unwrap(); }
        if let Some(v) = a.strip_prefix("--tol=") { p.convex.tolerance = v.parse().unwrap(); }
        if let Some(v) = a.strip_prefix("--tolz=") { p.convex.tolerance_per_m2 = v.parse().unwrap(); }
        if let Some(v) = a.strip_prefix("--r=") { p.normals.radius_px = v.parse().unwrap(); }
        if let Some(v) = a.strip_prefix("--minh=") { p.min_height = v.parse().unwrap(); }
        if a == "--nobase" { p.base_recovery_deg = None; }
        if let Some(v) = a.strip_prefix("--base=") { p.base_recovery_deg = Some(v.parse().unwrap()); }
    }
    let files: Vec<&String> = args.iter().filter(|a| !a.starts_with("--")).collect();
    let mut rows = Vec::new();
    for f in files {
        let (cloud, truth) = if f == "stacked" {
            let s = common::Scene {
                shapes: vec![
                    common::cuboid(-0.15, 0.05, [0.20, 0.16, 0.08]),
                    common::Shape::Box { centre: [-0.15, 0.06, 0.08], size: [0.10, 0.08, 0.08], yaw: 0.3 },
                    common::cuboid(0.15, 0.05, [0.10, 0.10, 0.18]),
                    common::cuboid(0.25, 0.05, [0.10, 0.14, 0.06]),
                ],
                ..Default::default()
            };
            s.render()
        } else {
            let c = gpsort_cloud::io::read(std::path::Path::new(f)).unwrap();
            let t = c.labels().unwrap().to_vec();
            (c, t)
        };
        let t = std::time::Instant::now();
        let seg = match segment(&cloud, &p) { Ok(s) => s, Err(e) => { println!("{f}: {e}"); continue; } };
        let ms = t.elapsed().as_secs_f64() * 1e3;
        let s = score(&truth, &seg.labels, mosd_truth).unwrap();
        let name = std::path::Path::new(f).file_stem().unwrap().to_string_lossy().to_string();
        let num: usize = name.trim_start_matches(|c: char| !c.is_ascii_digit()).parse().unwrap_or(99);
        println!("{name:>8} {:>11} F {:.3} P {:.3} R {:.3} F75 {:.2} tIoU {:.3} gt {} pred {} {:.1} ms {:?}",
            mosd_subset(num).unwrap_or("-"), s.f_measure, s.precision, s.recall, s.detected_075, s.table_iou, s.true_objects, s.predicted_objects, ms,
            seg.timings);
        if args.iter().any(|a| a == "--sizes") { println!("   sizes {:?}", seg.objects.iter().map(|o| o.indices.len()).collect::<Vec<_>>()); }
        ppm(&format!("/tmp/seg_{name}.ppm"), cloud.width(), cloud.height(), &seg.labels);
        rows.push((mosd_subset(num).unwrap_or("-"), s));
    }
    for sub in ["boxes", "stacked", "occluded", "cylindrical"] {
        let m = MeanScore::of(rows.iter().filter(|r| r.0 == sub).map(|r| &r.1));
        if m.scenes > 0 { println!("{sub:>12} F {:.3} P {:.3} R {:.3} F75 {:.3} tIoU {:.3}", m.f_measure, m.precision, m.recall, m.detected_075, m.table_iou); }
    }
    let m = MeanScore::of(rows.iter().map(|r| &r.1));
    println!("{:>12} F {:.3} P {:.3} R {:.3} F75 {:.3} tIoU {:.3}", "mean", m.f_measure, m.precision, m.recall, m.detected_075, m.table_iou);
}
// sizes printer appended for debugging
