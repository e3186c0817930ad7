//! Writes fuzz/seeds: small windows of the real scenes (data/io and, for the stereo mug scene,
//! data/real/scenes) in every PCD and PLY encoding. Run: `cargo run --manifest-path
//! fuzz/seedgen/Cargo.toml`. Seeds stay small (under 8 kB) so the fuzzer runs fast on them.

use gpsort_cloud::Cloud;
use gpsort_cloud::io::{self, PcdEncoding, PlyEncoding, pcd, ply};
use std::path::Path;

/// An organized window of an organized cloud, every channel kept.
fn window(c: &Cloud, col0: usize, row0: usize, w: usize, h: usize) -> Cloud {
    let idx: Vec<usize> = (row0..row0 + h)
        .flat_map(|r| (col0..col0 + w).map(move |q| r * c.width() + q))
        .collect();
    let pts = idx.iter().map(|&i| c.xyz_raw()[i]).collect();
    let mut out = Cloud::organized(w, h, pts);
    if let Some(rgba) = c.rgba() {
        out.set_rgba(idx.iter().map(|&i| rgba[i]).collect(), c.rgb_storage());
    }
    if let Some(l) = c.labels() {
        out.set_labels(idx.iter().map(|&i| l[i]).collect());
    }
    out.set_viewpoint(c.viewpoint());
    out
}

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let out = &root.join("fuzz/seeds");
    std::fs::create_dir_all(out.join("pcd")).unwrap();
    std::fs::create_dir_all(out.join("ply")).unwrap();
    let data = &root.join("data/io");
    let learn = io::read(&data.join("learn0.pcd")).unwrap();
    let mug = io::read(&root.join("data/real/scenes/table_scene_mug_stereo_textured.pcd")).unwrap();
    let milk = io::read(&data.join("milk.pcd")).unwrap();
    let mincut = io::read(&data.join("min_cut_segmentation_tutorial.pcd")).unwrap();
    let bottle = io::read(&data.join("fuze_bottle_pr.ply")).unwrap();
    let clouds = [
        ("learn0_window", window(&learn, 300, 200, 16, 12)),
        ("learn0_edge", window(&learn, 0, 0, 8, 4)),
        ("mug_window", window(&mug, 320, 240, 8, 8)),
        ("milk_head", milk.select((0..64).collect()).cloud),
        ("mincut_head", mincut.select((0..64).collect()).cloud),
        ("bottle_head", bottle.select((0..64).collect()).cloud),
    ];
    for (name, c) in &clouds {
        for (tag, enc) in [
            ("ascii", PcdEncoding::Ascii),
            ("binary", PcdEncoding::Binary),
            ("compressed", PcdEncoding::BinaryCompressed),
        ] {
            std::fs::write(
                out.join(format!("pcd/{name}_{tag}.pcd")),
                pcd::to_bytes(c, enc),
            )
            .unwrap();
        }
        for (tag, enc) in [
            ("ascii", PlyEncoding::Ascii),
            ("le", PlyEncoding::BinaryLittleEndian),
            ("be", PlyEncoding::BinaryBigEndian),
        ] {
            std::fs::write(
                out.join(format!("ply/{name}_{tag}.ply")),
                ply::to_bytes(c, enc, Path::new("x")).unwrap(),
            )
            .unwrap();
        }
    }
}
