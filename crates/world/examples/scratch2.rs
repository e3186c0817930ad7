//! scratch
use std::sync::Arc;
use std::time::Instant;
use gpsort_world::*;
fn main() {
    let lib: Vec<Arc<ObjectModel>> = procedural::library(4, 1).unwrap().into_iter().map(Arc::new).collect();
    let spec = SceneSpec { objects: 15, arrangement: Arrangement::Cluttered, edge_clutter: false, ..Default::default() };
    let (w, _) = World::new(spec, &lib, 3).unwrap();
    let cam = w.default_camera();
    let mut items = vec![];
    for o in w.objects() { items.push(RenderItem{ model: o.model.clone(), pose: o.pose, label: o.label()}); }
    let which = std::env::args().nth(1).unwrap_or("exact".into());
    let nm = match which.as_str() { "exact" => NoiseModel::exact(), "kinect" => NoiseModel::kinect(), _ => NoiseModel{baseline_m:0.0, ..NoiseModel::kinect()} };
    let t = Instant::now();
    let mut hits = 0;
    for _ in 0..10 { let f = render(&items, &cam, &nm, 1); hits = f.depth.iter().filter(|d| d.is_finite()).count(); }
    println!("{which}: {:?} per frame hits {}", t.elapsed() / 10, hits);
}
