//! Speed of the simulated world: settling a cluttered 15-object scene and rendering one
//! 640×480 view of it, on a pool of 2 threads; and the scene exported for the Open3D peer
//! (`bench/world/run.sh` runs both and prints the ratio).
//!
//! `cargo run --release -p gpsort-world --example world_bench -- OUT_DIR`

use std::io::Write;
use std::sync::Arc;
use std::time::{Duration, Instant};

use gpsort_world::{
    Arrangement, NoiseModel, ObjectModel, RenderItem, SceneSpec, World, procedural, render,
};

/// CPU time of this process (user + system), from /proc; zero where unavailable.
fn cpu_time() -> Duration {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let after = stat.rsplit(')').next().unwrap_or("");
    let f: Vec<&str> = after.split_whitespace().collect();
    // Fields 14 and 15 (utime, stime) are the 12th and 13th after the command name.
    let field = |i: usize| f.get(i).and_then(|x| x.parse::<u64>().ok()).unwrap_or(0);
    let ticks = field(11) + field(12);
    Duration::from_millis(ticks * 10)
}

fn median(mut v: Vec<Duration>) -> Duration {
    v.sort();
    v[v.len() / 2]
}

fn main() {
    let out =
        std::path::PathBuf::from(std::env::args().nth(1).unwrap_or("/tmp/world_bench".into()));
    std::fs::create_dir_all(&out).expect("output directory");
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .expect("pool");
    let lib: Vec<Arc<ObjectModel>> = procedural::library(4, 1)
        .expect("procedural objects")
        .into_iter()
        .map(Arc::new)
        .collect();
    let spec = SceneSpec {
        objects: 15,
        arrangement: Arrangement::Cluttered,
        edge_clutter: true,
        ..SceneSpec::default()
    };

    let mut settle = Vec::new();
    let mut world = None;
    let mut steps = 0;
    for seed in 0..5u64 {
        let t = Instant::now();
        let (w, report) = World::new(spec, &lib, seed).expect("scene");
        settle.push(t.elapsed());
        steps += report.steps;
        if seed == 0 {
            world = Some(w);
        }
    }
    let world = world.expect("a world");
    let cam = world.default_camera();
    let mut items = Vec::new();
    for o in world.objects() {
        if o.status == gpsort_world::Status::OnTable {
            items.push(RenderItem {
                model: o.model.clone(),
                pose: o.pose,
                label: o.label(),
            });
        }
    }
    let time_render = |noise: &NoiseModel, with_scene: bool| {
        let mut wall = Vec::new();
        let cpu0 = cpu_time();
        let n = 15;
        for k in 0..n {
            let t = Instant::now();
            let frame = pool.install(|| {
                if with_scene {
                    world.observe_with_seed(&cam, k).cloud.len()
                } else {
                    render(&items, &cam, noise, k).depth.len()
                }
            });
            assert_eq!(frame, 640 * 480);
            wall.push(t.elapsed());
        }
        (median(wall), (cpu_time() - cpu0) / n as u32)
    };
    let (exact_wall, exact_cpu) = time_render(&NoiseModel::exact(), false);
    let (kinect_wall, kinect_cpu) = time_render(&NoiseModel::kinect(), false);
    let (obs_wall, obs_cpu) = time_render(&NoiseModel::kinect(), true);
    println!("world bench: 15-object cluttered scene, 640x480, rayon pool of 2 threads");
    println!(
        "  settle (build + settle, median of 5 seeds): {:>8.1} ms  ({} steps in all)",
        median(settle).as_secs_f64() * 1e3,
        steps
    );
    println!(
        "  ray cast, exact depth:       wall {:>7.1} ms  cpu {:>7.1} ms",
        exact_wall.as_secs_f64() * 1e3,
        exact_cpu.as_secs_f64() * 1e3
    );
    println!(
        "  sensor render (Kinect model): wall {:>7.1} ms  cpu {:>7.1} ms",
        kinect_wall.as_secs_f64() * 1e3,
        kinect_cpu.as_secs_f64() * 1e3
    );
    println!(
        "  observe (render + cloud + truth, with table and clutter): wall {:>7.1} ms  cpu {:>7.1} ms",
        obs_wall.as_secs_f64() * 1e3,
        obs_cpu.as_secs_f64() * 1e3
    );

    // Export the objects (world frame), the camera, and our exact depth for the peer.
    let mut obj = String::new();
    let mut base = 1;
    for it in &items {
        for v in &it.model.mesh.vertices {
            let p = it.pose.transform_point(gpsort_world::Vec3::from_array(*v));
            obj.push_str(&format!("v {} {} {}\n", p.x, p.y, p.z));
        }
        for t in &it.model.mesh.triangles {
            obj.push_str(&format!(
                "f {} {} {}\n",
                t[0] + base,
                t[1] + base,
                t[2] + base
            ));
        }
        base += it.model.mesh.vertices.len() as u32;
    }
    std::fs::write(out.join("scene.obj"), obj).expect("write scene.obj");
    let k = cam.intrinsics;
    let inv = cam.pose.inverse().to_mat4();
    let cols = inv.to_cols_array();
    // Row-major world-to-camera extrinsic.
    let ext: Vec<f32> = (0..4)
        .flat_map(|r| (0..4).map(move |c| cols[c * 4 + r]))
        .collect();
    let json = format!(
        "{{\"width\": {}, \"height\": {}, \"fx\": {}, \"fy\": {}, \"cx\": {}, \"cy\": {}, \"extrinsic\": {:?}, \"triangles\": {}, \"rust_exact_ms\": {}}}",
        k.width,
        k.height,
        k.fx,
        k.fy,
        k.cx,
        k.cy,
        ext,
        base - 1,
        exact_wall.as_secs_f64() * 1e3
    );
    std::fs::write(out.join("camera.json"), json).expect("write camera.json");
    let depth = render(&items, &cam, &NoiseModel::exact(), 0).depth;
    let mut f = std::fs::File::create(out.join("depth_f32.raw")).expect("write depth");
    for d in depth {
        f.write_all(&d.to_le_bytes()).expect("write depth");
    }
}
