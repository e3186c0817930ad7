//! Timing of the renderer and the charts on the ray-cast table-top scene, for
//! `bench/show/run.sh`, which hands the same cloud to Open3D.
//!
//! Usage: `bench_render OUT_DIR [REPEATS]`. Writes `OUT_DIR/cloud.bin` (valid points: xyz as
//! f32 then rgb as u8, little-endian, point-major), `OUT_DIR/camera.txt` (width height fx fy
//! cx cy, then the 4×4 world-to-camera matrix row-major), `OUT_DIR/ours.rgb` (the 1-pixel
//! splat render, raw RGB) and prints one JSON line of median times in milliseconds.

#[path = "../tests/common/scene.rs"]
#[allow(dead_code, missing_docs)]
mod scene;

use std::io::Write;
use std::time::Instant;

use gpsort_show::plots::{CellShading, ConfusionMatrix, confusion_matrix};
use gpsort_show::{
    Camera, ClassPalette, Intrinsics, Label, OrganizedStyle, PointSize, Pose, SemanticStyle,
    SplatStyle, colour_by_class, render_organized, render_points,
};

fn median_ms(repeats: usize, mut f: impl FnMut()) -> f64 {
    let mut t: Vec<f64> = (0..repeats)
        .map(|_| {
            let s = Instant::now();
            f();
            s.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t[t.len() / 2]
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let out = std::path::PathBuf::from(args.next().ok_or("usage: bench_render OUT_DIR [REPEATS]")?);
    let repeats: usize = args.next().map_or(Ok(15), |s| s.parse())?;
    std::fs::create_dir_all(&out)?;

    let sensor = scene::sensor(1.0);
    let (cloud, hits) = scene::capture(&sensor);
    let palette = ClassPalette::paper();
    let objs = scene::objects();
    let labels: Vec<Label> = hits
        .iter()
        .map(|h| match h {
            scene::Hit::Nothing => Label::Unlabelled,
            scene::Hit::Table => Label::Table,
            scene::Hit::Object(k) => Label::Class {
                index: palette.index_of(objs[*k].0).unwrap_or(0),
                confidence: Some(0.9),
            },
        })
        .collect();
    let coloured = colour_by_class(&cloud, &labels, &palette, &SemanticStyle::default())?;
    let view = Camera::new(
        Intrinsics::kinect(),
        Pose::look_at([0.7, -0.6, 0.6], [0.0, 0.0, 0.08], [0.0, 0.0, 1.0])?,
    )?;
    let style = SplatStyle {
        point_size: PointSize::Pixels(1),
        depth_shading: false,
        ..SplatStyle::default()
    };

    // The same input for the peer.
    let rgb = coloured.rgba().ok_or("no colours")?;
    let mut bin = Vec::new();
    let mut n = 0usize;
    for (i, p) in coloured.valid_points() {
        for v in p {
            bin.extend_from_slice(&v.to_le_bytes());
        }
        n += 1;
        let _ = i;
    }
    for (i, _) in coloured.valid_points() {
        bin.extend_from_slice(&[rgb[i].r, rgb[i].g, rgb[i].b]);
    }
    std::fs::write(out.join("cloud.bin"), &bin)?;
    let k = view.intrinsics;
    let mut cam = std::fs::File::create(out.join("camera.txt"))?;
    writeln!(
        cam,
        "{} {} {} {} {} {}",
        k.width, k.height, k.fx, k.fy, k.cx, k.cy
    )?;
    // World-to-camera: [Rᵀ | −Rᵀ t].
    let r = view.pose.rotation;
    let t = view.pose.world_to_camera([0.0; 3]);
    for row in 0..3 {
        writeln!(cam, "{} {} {} {}", r[0][row], r[1][row], r[2][row], t[row])?;
    }
    writeln!(cam, "0 0 0 1")?;

    let ours = render_points(&coloured, &view, &style)?;
    std::fs::write(out.join("ours.rgb"), ours.as_raw())?;

    let splat_ms = median_ms(repeats, || {
        std::hint::black_box(render_points(&coloured, &view, &style).unwrap());
    });
    let metric = SplatStyle {
        point_size: PointSize::Metres(0.006),
        ..SplatStyle::default()
    };
    let metric_ms = median_ms(repeats, || {
        std::hint::black_box(render_points(&coloured, &view, &metric).unwrap());
    });
    let organized_ms = median_ms(repeats, || {
        std::hint::black_box(render_organized(&coloured, &OrganizedStyle::default()).unwrap());
    });
    let png_ms = median_ms(repeats, || {
        std::hint::black_box(ours.to_png().unwrap());
    });
    let m = ConfusionMatrix {
        title: "GP".into(),
        classes: palette.names().to_vec(),
        counts: (0..5)
            .map(|i| (0..5).map(|j| if i == j { 40 } else { 3 }).collect())
            .collect(),
        shading: CellShading::RowFraction,
    };
    let confusion_ms = median_ms(repeats, || {
        std::hint::black_box(confusion_matrix(&m, (760, 600)).unwrap());
    });
    println!(
        "{{\"points\": {n}, \"splat_1px_ms\": {splat_ms:.3}, \"splat_metric_ms\": {metric_ms:.3}, \
         \"organized_ms\": {organized_ms:.3}, \"png_encode_ms\": {png_ms:.3}, \
         \"confusion_plot_ms\": {confusion_ms:.3}}}"
    );
    Ok(())
}
