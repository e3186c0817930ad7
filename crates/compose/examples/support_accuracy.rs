//! How well the support direction of a pre-segmented object is estimated
//! (`gpsort_features::support::estimate_up`, what `gpsort classify --object` does without
//! `--up`) on the real object views of `data/real/objects`, against the true up:
//!
//! - RGB-D frames with a mask (`view0-depth.png` …): the object is cut out by its mask and
//!   handed over without the table; the truth is the table plane fitted around it
//!   (`ObjectView::from_frame`).
//! - iCub clouds (`icub_*/view0.pcd`): a z-up robot frame, so the truth is +z; the estimate
//!   sees the cloud moved into a camera frame (the iCub's eyes are not at the frame's origin,
//!   so the virtual camera of `gpsort_cloud::frame` stands in for them).
//! - PCL's milk carton (`pcl_milk/view0.pcd`, cut from a −z camera scene): the truth is the
//!   table plane of `data/real/scenes/milk_cartoon_all_small_clorox.pcd` segmented by gpsort.
//!
//! Each object is also turned about the camera's optical axis by 0°, 90°, 180° and 270°
//! (the camera rolled): the estimate should not depend on it.
//!
//! `cargo run --release -p gpsort-compose --example support_accuracy [DATA_DIR]`

use std::path::{Path, PathBuf};

use gpsort_cloud::frame::{self, Convention};
use gpsort_cloud::{Cloud, Point};
use gpsort_compose::views::{self, ObjectView};
use gpsort_features::support;

fn angle_deg(a: Point, b: Point) -> f64 {
    let d: f64 = (0..3).map(|k| f64::from(a[k]) * f64::from(b[k])).sum();
    let n = |v: Point| (0..3).map(|k| f64::from(v[k]).powi(2)).sum::<f64>().sqrt();
    (d / (n(a) * n(b))).clamp(-1.0, 1.0).acos().to_degrees()
}

/// `cloud` and `up` turned by `quarter` quarter turns about the optical (z) axis.
fn rolled(cloud: &Cloud, up: Point, quarter: usize) -> (Cloud, Point) {
    let turn = |p: Point| -> Point {
        let mut q = p;
        for _ in 0..quarter {
            q = [-q[1], q[0], q[2]];
        }
        q
    };
    let points: Vec<Point> = cloud.valid_points().map(|(_, p)| turn(p)).collect();
    (Cloud::from_points(points), turn(up))
}

/// An object cloud in a camera frame (sensor at the origin) and its true up.
struct Case {
    name: String,
    cloud: Cloud,
    up: Point,
}

fn frames(dir: &Path, out: &mut Vec<Case>) {
    let Ok((frame, path)) = views::load_frame_stem(dir, "view0").map(|f| f.unwrap()) else {
        return;
    };
    let Some(mask) = frame.mask.as_ref() else {
        return;
    };
    let name = path.parent().unwrap().display().to_string();
    match ObjectView::from_frame(&frame.cloud, mask, &name) {
        Ok(v) => out.push(Case {
            name,
            cloud: v.cloud,
            up: v.table.normal,
        }),
        Err(e) => eprintln!("{name}: {e}"),
    }
}

fn main() {
    let data = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("data/real"));
    let mut cases = Vec::new();
    let mut dirs: Vec<PathBuf> = glob(&data.join("objects"));
    dirs.sort();
    for dir in &dirs {
        let pcd = dir.join("view0.pcd");
        let inst = dir.file_name().unwrap().to_string_lossy().to_string();
        if dir.join("view0-depth.png").is_file() {
            frames(dir, &mut cases);
        } else if pcd.is_file() && inst.starts_with("icub_") {
            let cloud = gpsort_cloud::io::read(&pcd).unwrap();
            let (cam, m) = frame::to_camera(&cloud, Convention::ZUp);
            cases.push(Case {
                name: dir.display().to_string(),
                cloud: cam,
                up: m.rotate([0.0, 0.0, 1.0]),
            });
        } else if pcd.is_file() && inst == "pcl_milk" {
            let scene =
                gpsort_cloud::io::read(&data.join("scenes/milk_cartoon_all_small_clorox.pcd"))
                    .unwrap();
            let (scene_cam, m) = frame::to_camera(&scene, Convention::CameraGl);
            let seg =
                gpsort_segment::segment(&scene_cam, &gpsort_segment::Params::default()).unwrap();
            let cloud = gpsort_cloud::io::read(&pcd).unwrap();
            cases.push(Case {
                name: dir.display().to_string(),
                cloud: m.apply_cloud(&cloud),
                up: seg.table.plane.normal,
            });
        }
    }
    println!(
        "| object | points | error at roll 0°, 90°, 180°, 270° (degrees) | source | upright camera, the image's up deciding ties |"
    );
    println!("|---|---|---|---|---|");
    let mut all = Vec::new();
    let mut uprights = Vec::new();
    for c in &cases {
        let mut errs = Vec::new();
        let mut source = String::new();
        for q in 0..4 {
            let (cloud, up) = rolled(&c.cloud, c.up, q);
            match support::estimate_up(&cloud, Some([0.0; 3])) {
                Some(s) => {
                    errs.push(angle_deg(s.up, up));
                    source = format!("{:?} ({:.2})", s.source, s.consistency);
                }
                None => errs.push(f64::NAN),
            }
        }
        all.extend(errs.iter().copied());
        let e: Vec<String> = errs.iter().map(|e| format!("{e:.1}")).collect();
        let upright =
            support::estimate_up_in_camera(&c.cloud).map_or(f64::NAN, |s| angle_deg(s.up, c.up));
        uprights.push(upright);
        println!(
            "| {} | {} | {} | {source} | {upright:.1} |",
            c.name,
            c.cloud.valid_count(),
            e.join(", ")
        );
    }
    all.sort_by(f64::total_cmp);
    let within = |d: f64| all.iter().filter(|e| **e <= d).count();
    println!(
        "\n{} estimates: median {:.1}°, within 10°: {}, within 20°: {}, worst {:.1}°",
        all.len(),
        all[all.len() / 2],
        within(10.0),
        within(20.0),
        all[all.len() - 1]
    );
    uprights.sort_by(f64::total_cmp);
    println!(
        "upright camera, the image's up deciding ties: {} estimates, median {:.1}°, within 10°: {}, worst {:.1}°",
        uprights.len(),
        uprights[uprights.len() / 2],
        uprights.iter().filter(|e| **e <= 10.0).count(),
        uprights[uprights.len() - 1]
    );
}

/// The instance directories `objects/<category>/<instance>`.
fn glob(objects: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for cat in std::fs::read_dir(objects).unwrap().flatten() {
        if let Ok(rd) = std::fs::read_dir(cat.path()) {
            out.extend(rd.flatten().map(|e| e.path()).filter(|p| p.is_dir()));
        }
    }
    out
}
