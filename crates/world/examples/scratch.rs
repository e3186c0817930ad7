use std::sync::Arc;
use std::time::Instant;
use gpsort_world::*;
fn main() {
    tracing_subscriber::fmt().with_env_filter(tracing_subscriber::EnvFilter::from_default_env()).init();
    let lib: Vec<Arc<ObjectModel>> = procedural::library(4, 1).unwrap().into_iter().map(Arc::new).collect();
    let mode = if std::env::args().nth(1).as_deref() == Some("c") { Arrangement::Cluttered } else { Arrangement::Uncluttered };
    let spec = SceneSpec { objects: 15, arrangement: mode, edge_clutter: true, ..Default::default() };
    let t = Instant::now();
    let (mut w, rep) = World::new(spec, &lib, 3).unwrap();
    println!("settle {:?} {:?}", t.elapsed(), rep);
    let cam = w.default_camera();
    for _ in 0..3 {
        let t = Instant::now();
        let obs = w.observe(&cam);
        println!("render {:?} valid {}", t.elapsed(), obs.cloud.valid_count());
        if true {
            let c = &obs.cloud;
            let mut ppm = format!("P6 {} {} 255\n", c.width()*2, c.height()).into_bytes();
            for v in 0..c.height() { for u in 0..c.width()*2 {
                let i = v*c.width() + (u % c.width());
                if u < c.width() { let r = c.rgba().unwrap()[i]; ppm.extend([r.r,r.g,r.b]); }
                else { match c.point(i) { Some(p) => { let g = ((p[2]-0.5)/1.0*255.0).clamp(0.0,255.0) as u8; ppm.extend([g,g,g]) }, None => ppm.extend([255,0,0]) } }
            }}
            std::fs::write("/tmp/world_scratch.ppm", ppm).unwrap();
        }
    }
}
