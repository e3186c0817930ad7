//! Behaviour of the simulated world: the sensor against known geometry and its noise model,
//! scenes and their physics, actions, and the capture protocol.

mod common;

use std::sync::Arc;

use gpsort_world::capture::{CaptureSpec, capture};
use gpsort_world::realism::measure;
use gpsort_world::world::{CLUTTER_LABEL, TABLE_LABEL};
use gpsort_world::*;

use common::{box_model, model};

/// Bitwise equality of two clouds (NaN != NaN defeats `==`).
fn same_cloud(a: &gpsort_cloud::Cloud, b: &gpsort_cloud::Cloud) -> bool {
    a.validity() == b.validity()
        && a.labels() == b.labels()
        && a.rgba() == b.rgba()
        && a.valid_points().zip(b.valid_points()).all(|(p, q)| p == q)
}

/// A camera 1 m above the origin looking straight down.
fn top_camera() -> Camera {
    Camera::look_at(Intrinsics::default(), [0.0, 0.0, 1.0], [0.0, 0.0, 0.0])
}

#[test]
fn exact_depth_of_a_plane_matches_the_pinhole_equations() {
    // A 2 m square slab with its top at z = 0, seen from 1 m: every pixel's depth is 1 m and
    // its point is ((u - cx) z / fx, (v - cy) z / fy, z).
    let slab = box_model("test/box", [-1.0, -1.0, -0.05], [1.0, 1.0, 0.0]);
    let item = RenderItem {
        model: slab,
        pose: Pose::IDENTITY,
        label: 1,
    };
    let cam = top_camera();
    let frame = render(&[item], &cam, &NoiseModel::exact(), 0);
    let cloud = frame.to_cloud(&cam.intrinsics);
    assert_eq!(cloud.valid_count(), 640 * 480);
    let k = cam.intrinsics;
    for (i, p) in cloud.valid_points().step_by(997) {
        let (u, v) = ((i % 640) as f32, (i / 640) as f32);
        assert!((p[2] - 1.0).abs() < 1e-5, "depth {}", p[2]);
        assert!((p[0] - (u - k.cx) / k.fx).abs() < 1e-5);
        assert!((p[1] - (v - k.cy) / k.fy).abs() < 1e-5);
    }
    assert!(cloud.labels().unwrap().iter().all(|&l| l == 1));
}

#[test]
fn a_box_on_the_plane_shows_its_top_at_its_height_and_hides_the_plane() {
    let slab = box_model("test/box", [-1.0, -1.0, -0.05], [1.0, 1.0, 0.0]);
    let block = box_model("test/box", [-0.05, -0.05, 0.0], [0.05, 0.05, 0.2]);
    let items = vec![
        RenderItem {
            model: slab,
            pose: Pose::IDENTITY,
            label: 1,
        },
        RenderItem {
            model: block,
            pose: Pose::IDENTITY,
            label: 20,
        },
    ];
    let cam = top_camera();
    let cloud = render(&items, &cam, &NoiseModel::exact(), 0).to_cloud(&cam.intrinsics);
    let labels = cloud.labels().unwrap();
    let centre = 240 * 640 + 320;
    assert_eq!(labels[centre], 20);
    assert!((cloud.point(centre).unwrap()[2] - 0.8).abs() < 1e-5);
    // The top face spans 0.1 m at 0.8 m: 0.1 / 0.8 * 570.3 ≈ 71 pixels across.
    let across = (0..640).filter(|&u| labels[240 * 640 + u] == 20).count();
    assert!((across as f32 - 71.3).abs() <= 2.0, "{across}");
}

#[test]
fn noise_on_a_plane_has_the_modelled_spread_and_quantisation() {
    // A wall 1 m in front of the camera, seen head on.
    let wall = box_model("test/box", [-2.0, -2.0, -0.05], [2.0, 2.0, 0.0]);
    let item = RenderItem {
        model: wall,
        pose: Pose::IDENTITY,
        label: 1,
    };
    let cam = top_camera();
    let noise = NoiseModel {
        baseline_m: 0.075,
        ..NoiseModel::kinect()
    };
    let cloud = render(&[item], &cam, &noise, 3).to_cloud(&cam.intrinsics);
    let z: Vec<f64> = cloud.valid_points().map(|(_, p)| p[2] as f64).collect();
    assert!(z.len() > 300_000 * 9 / 10, "few dropouts on a flat wall");
    let mean = z.iter().sum::<f64>() / z.len() as f64;
    let sd = (z.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / z.len() as f64).sqrt();
    // σ(1 m) = 0.0012 + 0.0019 · 0.36 = 1.88 mm, plus quantisation of 1/8 px of disparity:
    // step = z² / (b f) / 8 = 2.9 mm, variance step²/12.
    let step = 1.0 / (0.075 * 570.3) / 8.0;
    let expected = (0.001884f64.powi(2) + step * step / 12.0).sqrt();
    assert!((mean - 1.0).abs() < 5e-4, "mean {mean}");
    assert!(
        (sd - expected).abs() / expected < 0.15,
        "sd {sd} vs {expected}"
    );
    // Depths sit on the disparity lattice bf / (k / 8).
    let bf = 0.075 * 570.3f64;
    for &v in z.iter().step_by(5003) {
        let d8 = bf / v * 8.0;
        assert!((d8 - d8.round()).abs() < 1e-2, "{v} is off the lattice");
    }
}

#[test]
fn projector_shadows_fall_on_the_side_away_from_the_projector() {
    // A tall box on a table, camera looking down: with the projector at +x of the camera,
    // the table just left (−u) of the box is in shadow and the right side is lit.
    let slab = box_model("test/box", [-1.0, -1.0, -0.05], [1.0, 1.0, 0.0]);
    let block = box_model("test/box", [-0.03, -0.03, 0.0], [0.03, 0.03, 0.3]);
    let items = vec![
        RenderItem {
            model: slab,
            pose: Pose::IDENTITY,
            label: 1,
        },
        RenderItem {
            model: block,
            pose: Pose::IDENTITY,
            label: 20,
        },
    ];
    let cam = top_camera();
    let shadows_only = NoiseModel {
        baseline_m: 0.075,
        ..NoiseModel::exact()
    };
    let cloud = render(&items, &cam, &shadows_only, 0).to_cloud(&cam.intrinsics);
    let row = 240 * 640;
    let labels = cloud.labels().unwrap();
    let first = (0..640).find(|&u| labels[row + u] == 20).unwrap();
    let last = (0..640).rev().find(|&u| labels[row + u] == 20).unwrap();
    // Shadow width on the table: b · (depth_table − depth_top) / depth_top in metres at the
    // table, i.e. 0.075 · 0.3 / 0.7 m = 3.2 cm → 3.2 cm · f / 1 m ≈ 18 px.
    let shadowed = (0..first)
        .rev()
        .take_while(|&u| !cloud.is_valid(row + u))
        .count();
    assert!(
        (shadowed as f32 - 18.3).abs() <= 2.0,
        "shadow {shadowed} px"
    );
    assert!(cloud.is_valid(row + last + 2), "the lit side has returns");
    let mirrored = NoiseModel {
        baseline_m: -0.075,
        ..NoiseModel::exact()
    };
    let cloud = render(&items, &cam, &mirrored, 0).to_cloud(&cam.intrinsics);
    assert!(cloud.is_valid(row + first - 2));
    assert!(!cloud.is_valid(row + last + 5));
}

#[test]
fn grazing_surfaces_and_specular_highlights_lose_returns() {
    let plane = box_model("test/box", [-3.0, -3.0, -0.05], [3.0, 3.0, 0.0]);
    let item = |shiny: bool, tilt: f32| {
        let mut m = (*plane).clone();
        m.surfaces[0].shiny = shiny;
        RenderItem {
            model: Arc::new(m),
            pose: Pose::from_parts(Vec3::ZERO, Quat::from_rotation_x(tilt)),
            label: 1,
        }
    };
    let cam = top_camera();
    let graze_only = NoiseModel {
        grazing_start_deg: 72.0,
        grazing_max_deg: 85.0,
        ..NoiseModel::exact()
    };
    // Tilted 80° the plane is seen at grazing incidence nearly everywhere.
    let steep = render(&[item(false, 80f32.to_radians())], &cam, &graze_only, 1);
    let flat = render(&[item(false, 0.0)], &cam, &graze_only, 1);
    let valid = |f: &Frame| f.depth.iter().filter(|d| d.is_finite()).count();
    assert_eq!(valid(&flat), 640 * 480);
    assert!(valid(&steep) < valid(&flat) / 2, "{}", valid(&steep));
    // Head-on, a shiny plane mirrors the projector back into the camera: the middle is lost.
    let spec = NoiseModel {
        shiny_cone_deg: 10.0,
        shiny_dropout: 0.0,
        baseline_m: 0.075,
        ..NoiseModel::exact()
    };
    let shiny = render(&[item(true, 0.0)], &cam, &spec, 1);
    assert!(shiny.depth[240 * 640 + 320].is_nan());
    assert!(
        shiny.depth[0].is_finite(),
        "outside the cone returns survive"
    );
}

#[test]
fn scenes_are_deterministic_labelled_like_mosd_and_apart_when_uncluttered() {
    let lib: Vec<Arc<ObjectModel>> = procedural::library(2, 5)
        .unwrap()
        .into_iter()
        .map(Arc::new)
        .collect();
    let spec = SceneSpec {
        objects: 6,
        edge_clutter: true,
        ..SceneSpec::default()
    };
    let (mut a, ra) = World::new(spec, &lib, 11).unwrap();
    let (mut b, _) = World::new(spec, &lib, 11).unwrap();
    let (c, _) = World::new(spec, &lib, 12).unwrap();
    assert!(ra.fell_off.is_empty(), "{ra:?}");
    let poses = |w: &World| w.objects().iter().map(|o| o.pose).collect::<Vec<_>>();
    assert_eq!(poses(&a), poses(&b));
    assert_ne!(poses(&a), poses(&c));
    let cam = a.default_camera();
    let oa = a.observe(&cam);
    let ob = b.observe(&cam);
    assert!(same_cloud(&oa.cloud, &ob.cloud), "same seed, same frame");
    // Upright and apart: every object stands (its z axis within 10° of vertical), and
    // footprints are separated.
    for o in a.objects() {
        let up = o.pose.rotation * Vec3::Z;
        assert!(
            up.z > 10f32.to_radians().cos(),
            "{} tipped",
            o.model.instance
        );
    }
    let fp = a.footprints();
    for (i, (_, r)) in fp.iter().enumerate() {
        for (_, s) in &fp[i + 1..] {
            let apart = r[2] < s[0] || s[2] < r[0] || r[3] < s[1] || s[3] < r[1];
            let (cr, cs) = (
                [(r[0] + r[2]) / 2.0, (r[1] + r[3]) / 2.0],
                [(s[0] + s[2]) / 2.0, (s[1] + s[3]) / 2.0],
            );
            let far = (cr[0] - cs[0]).hypot(cr[1] - cs[1]) > 0.05;
            assert!(apart || far, "footprints {r:?} {s:?} overlap");
        }
    }
    // Labels: table 1, clutter 2, objects 20, 30, …; invalid pixels are NaN with label 0.
    let labels = oa.cloud.labels().unwrap();
    let mut seen: Vec<u32> = labels.to_vec();
    seen.sort_unstable();
    seen.dedup();
    assert!(seen.contains(&0) && seen.contains(&TABLE_LABEL));
    for l in &seen {
        assert!(
            *l == 0 || *l == TABLE_LABEL || *l == CLUTTER_LABEL || (*l >= 20 && l % 10 == 0),
            "label {l}"
        );
    }
    for (i, &l) in labels.iter().enumerate() {
        assert_eq!(l == 0, !oa.cloud.is_valid(i));
    }
    let visible = oa
        .truth
        .objects
        .iter()
        .filter(|o| o.valid_points > 100)
        .count();
    assert!(visible >= 5, "{visible} objects visible");
    // Truth poses in the camera frame are the world poses seen from the camera.
    for o in &oa.truth.objects {
        let w = Vec3::from_array(o.pose_world.translation);
        let c = cam.to_camera(w.to_array());
        for k in 0..3 {
            assert!((c[k] - o.pose_camera.translation[k]).abs() < 1e-4);
        }
    }
    // Each visible object's centroid is that of its labelled points, near its pose (the
    // centre of its base: objects are at most 33 cm long, a family-size cereal box) and in
    // front of the camera.
    let centroids = oa.object_centroids();
    for o in oa.truth.objects.iter().filter(|o| o.valid_points > 0) {
        let c = centroids[&o.id];
        let t = o.pose_camera.translation;
        let d = (0..3).map(|k| (c[k] - t[k]).powi(2)).sum::<f32>().sqrt();
        assert!(
            d < 0.3 && c[2] > 0.0,
            "object {} at {c:?}, pose {t:?}",
            o.id
        );
    }
    assert_eq!(
        centroids.len(),
        oa.truth
            .objects
            .iter()
            .filter(|o| o.valid_points > 0)
            .count()
    );
    // Each new observation draws fresh noise.
    assert!(!same_cloud(&a.observe(&cam).cloud, &oa.cloud));
}

#[test]
fn cluttered_scenes_touch_lean_and_hide_each_other() {
    let lib: Vec<Arc<ObjectModel>> = procedural::library(3, 2)
        .unwrap()
        .into_iter()
        .map(Arc::new)
        .collect();
    let spec = SceneSpec {
        objects: 10,
        arrangement: Arrangement::Cluttered,
        ..SceneSpec::default()
    };
    let (mut w, report) = World::new(spec, &lib, 4).unwrap();
    assert!(report.settled, "{report:?}");
    let on = w.on_table();
    assert!(on.len() + report.fell_off.len() == 10);
    // Touching: some pairs of footprints overlap (impossible when apart).
    let fp = w.footprints();
    let overlapping = fp
        .iter()
        .enumerate()
        .flat_map(|(i, (_, r))| fp[i + 1..].iter().map(move |(_, s)| (*r, *s)))
        .filter(|(r, s)| !(r[2] < s[0] || s[2] < r[0] || r[3] < s[1] || s[3] < r[1]))
        .count();
    assert!(overlapping >= 3, "{overlapping} overlapping footprints");
    // Leaning or lying: some objects are far from upright.
    let tilted = w
        .objects()
        .iter()
        .filter(|o| (o.pose.rotation * Vec3::Z).z < 0.9)
        .count();
    assert!(tilted >= 2, "{tilted} tilted");
    // Partly hidden: some objects show far fewer pixels than each would alone, where it is.
    let cam = w.default_camera();
    let obs = w.observe(&cam);
    let alone = |o: &gpsort_world::WorldObject| {
        let item = RenderItem {
            model: o.model.clone(),
            pose: o.pose,
            label: o.label(),
        };
        let f = render(&[item], &cam, &NoiseModel::exact(), 1);
        f.hit_label.iter().filter(|&&l| l == o.label()).count()
    };
    let seen: Vec<(usize, usize)> = w
        .objects()
        .iter()
        .filter(|o| o.status == Status::OnTable)
        .map(|o| {
            let t = obs.truth.objects.iter().find(|t| t.id == o.id).unwrap();
            (t.hit_pixels, alone(o))
        })
        .collect();
    let hidden = seen
        .iter()
        .filter(|(v, a)| (*v as f64) < 0.7 * *a as f64)
        .count();
    assert!(hidden >= 1, "(seen, alone): {seen:?}");
    // Everything at rest is above the table top (no deep interpenetration with it).
    for o in w.objects().iter().filter(|o| o.status == Status::OnTable) {
        assert!(o.pose.translation.z > -0.01);
    }
}

#[test]
fn pick_and_move_update_the_world_and_its_truth() {
    let models = vec![
        model(Category::Bottle, 1),
        model(Category::Mug, 1),
        model(Category::JuiceBox, 1),
        model(Category::Bowl, 1),
    ];
    let (mut w, _) = World::with_models(SceneSpec::default(), models, 9).unwrap();
    let cam = w.default_camera();
    let before = w.observe(&cam);
    let mug_label = object_label(1);
    assert!(before.cloud.labels().unwrap().contains(&mug_label));
    w.pick(1, 3).unwrap();
    assert_eq!(w.object(1).unwrap().status, Status::InBin(3));
    let after = w.observe(&cam);
    assert!(!after.cloud.labels().unwrap().contains(&mug_label));
    assert_eq!(
        after.truth.by_label(mug_label).unwrap().status,
        Status::InBin(3)
    );
    assert_eq!(
        w.pick(1, 0),
        Err(ActionError::NotOnTable {
            id: 1,
            status: Status::InBin(3)
        })
    );
    assert_eq!(w.pick(42, 0), Err(ActionError::NoSuchObject(42)));

    // Move the bowl: it lands upright, clear of the others' footprints, where the truth says.
    let old = w.object(3).unwrap().pose.translation;
    let placed = w
        .move_to_clear_spot(3, 77)
        .unwrap()
        .expect("room on the table");
    let new = w.object(3).unwrap().pose;
    assert!((new.translation - old).length() > 1e-3 || placed.settle.steps > 0);
    assert!((new.rotation * Vec3::Z).z > 0.98);
    let fp = w.footprints();
    let mine = fp.iter().find(|(id, _)| *id == 3).unwrap().1;
    for (id, r) in fp.iter().filter(|(id, _)| *id != 3) {
        let apart = r[2] < mine[0] || mine[2] < r[0] || r[3] < mine[1] || mine[3] < r[1];
        assert!(apart, "moved bowl overlaps object {id}");
    }
    let obs = w.observe(&cam);
    let t = obs.truth.by_label(object_label(3)).unwrap();
    assert_eq!(t.pose_world.translation, new.translation.to_array());
    // Same seed, same spot.
    let (mut w2, _) = World::with_models(
        SceneSpec::default(),
        w.objects().iter().map(|o| o.model.clone()).collect(),
        9,
    )
    .unwrap();
    w2.pick(1, 3).unwrap();
    let again = w2.move_to_clear_spot(3, 77).unwrap().unwrap();
    assert_eq!(again.position, placed.position);
}

#[test]
fn objects_that_fall_off_a_small_table_are_reported() {
    let models: Vec<Arc<ObjectModel>> = (0..8).map(|k| model(Category::Bottle, k)).collect();
    let spec = SceneSpec {
        objects: 8,
        arrangement: Arrangement::Cluttered,
        table: TableSpec {
            size: [0.2, 0.2],
            ..TableSpec::default()
        },
        ..SceneSpec::default()
    };
    let (w, report) = World::with_models(spec, models, 1).unwrap();
    assert!(
        !report.fell_off.is_empty(),
        "eight bottles on a 20 cm table"
    );
    for id in &report.fell_off {
        assert_eq!(w.object(*id).unwrap().status, Status::FellOff);
    }
    // Each fall is counted for the caller's summary line (the only test that takes the count;
    // others may add to it meanwhile).
    let counted = gpsort_world::events::take();
    assert!(
        counted.fell_off >= report.fell_off.len() as u64,
        "{counted:?}"
    );
    assert!(counted.summary().unwrap().contains("fell off the table"));
    // And an uncluttered request that cannot fit is a clear error.
    let spec = SceneSpec {
        objects: 40,
        ..SceneSpec::default()
    };
    let lib = vec![model(Category::Bowl, 0)];
    let e = World::new(spec, &lib, 0).unwrap_err();
    assert!(matches!(e, SceneError::NoRoom { .. }), "{e}");
}

#[test]
fn capture_turns_the_object_and_cuts_each_view_to_it() {
    let m = model(Category::MilkCarton, 4);
    let spec = CaptureSpec {
        elevations_deg: vec![30.0],
        ..CaptureSpec::default()
    };
    let mut views = Vec::new();
    capture(m.clone(), &spec, 5, |v| views.push(v)).unwrap();
    assert_eq!(views.len(), 18);
    for (k, v) in views.iter().enumerate() {
        assert_eq!(v.view, k);
        assert_eq!(v.yaw_deg, 20.0 * k as f32);
        assert!(!v.cloud.is_organized());
        assert!(
            v.cloud.valid_count() > 1500,
            "view {k}: {}",
            v.cloud.valid_count()
        );
        assert!(v.cloud.labels().unwrap().iter().all(|&l| l == 20));
        // The object's points lie within its size of the turntable centre, ~0.9 m away.
        let (lo, hi) = v.cloud.bounds().unwrap();
        assert!((0..3).all(|i| hi[i] - lo[i] < 0.35));
    }
    // A carton seen at 0° and at 40° shows different faces.
    assert_ne!(views[0].cloud.valid_count(), views[2].cloud.valid_count());
}

#[test]
fn realism_measures_see_the_noise_model() {
    let lib: Vec<Arc<ObjectModel>> = procedural::library(1, 8)
        .unwrap()
        .into_iter()
        .map(Arc::new)
        .collect();
    let spec = SceneSpec {
        objects: 5,
        ..SceneSpec::default()
    };
    let (mut w, _) = World::new(spec, &lib, 2).unwrap();
    let cam = w.default_camera();
    let noisy = measure(&w.observe(&cam).cloud).unwrap();
    let exact_spec = SceneSpec {
        noise: NoiseModel::exact(),
        ..spec
    };
    let (mut e, _) = World::new(exact_spec, &lib, 2).unwrap();
    let exact = measure(&e.observe(&cam).cloud).unwrap();
    let near = noisy.table_residual.iter().find(|b| b.n > 1000).unwrap();
    let far = noisy
        .table_residual
        .iter()
        .rev()
        .find(|b| b.n > 1000)
        .unwrap();
    assert!(
        far.value > near.value,
        "residual grows with depth: {noisy:?}"
    );
    assert!(
        exact
            .table_residual
            .iter()
            .all(|b| b.n == 0 || b.value < 1e-4)
    );
    assert!(noisy.table_invalid > exact.table_invalid);
    assert!(noisy.edge_invalid > exact.edge_invalid + 0.05);
}

fn project_meshes() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/meshes")
}

#[test]
fn the_project_meshes_load_upright_in_metres_and_make_a_scene() {
    let lib = load_library(&project_meshes()).unwrap();
    assert!(lib.skipped.is_empty(), "{:?}", lib.skipped);
    // Every mesh the library's table lists.
    let listed = std::fs::read_to_string(project_meshes().join("meshes.tsv"))
        .unwrap()
        .lines()
        .skip(1)
        .filter(|l| !l.trim().is_empty())
        .count();
    assert!(listed >= 18, "{listed}");
    assert_eq!(lib.models.len(), listed);
    for m in &lib.models {
        assert!(Category::from_name(&m.category).is_some(), "{}", m.category);
        assert!(m.instance.starts_with(&m.category));
        let [x, y, z] = m.mesh.extents();
        assert!((0.02..0.3).contains(&z), "{} is {z} m tall", m.instance);
        assert!(x < 0.3 && y < 0.3);
    }
    // Every mug stands with its handle to the side: lower than its footprint is long (the
    // body's diameter and the handle). The pybullet mug stands 0.10 m tall (its file's z
    // extent); turned Y-up, as the shared manifest says, it lay on its side, handle up.
    for mug in lib.models.iter().filter(|m| m.category == "mug") {
        let [x, y, z] = mug.mesh.extents();
        assert!(
            z < x.max(y),
            "{} stands {z} m tall on {x} × {y} m",
            mug.instance
        );
    }
    let mug = lib
        .models
        .iter()
        .find(|m| m.instance == "mug/mug_pybullet")
        .unwrap();
    assert!((mug.height() - 0.1000).abs() < 1e-3, "{}", mug.height());
    assert!(
        lib.warnings
            .iter()
            .any(|(i, w)| i == "mug/mug_pybullet" && matches!(w, MeshWarning::NotWatertight { .. }))
    );
    let models: Vec<Arc<ObjectModel>> = lib.models.into_iter().map(Arc::new).collect();
    let spec = SceneSpec {
        objects: 6,
        ..SceneSpec::default()
    };
    let (mut w, report) = World::new(spec, &models, 3).unwrap();
    assert!(report.fell_off.is_empty());
    let cam = w.default_camera();
    let obs = w.observe(&cam);
    let seen = obs
        .truth
        .objects
        .iter()
        .filter(|o| o.valid_points > 200)
        .count();
    assert!(seen >= 5, "{seen} of 6 objects seen");
}

/// The names of the files `lib` skipped because they read as centimetres or millimetres.
fn refused_as_wrong_units(lib: &Library) -> Vec<String> {
    lib.skipped
        .iter()
        .filter(|s| matches!(s.error, ModelError::Mesh(MeshError::WrongUnits { .. })))
        .map(|s| s.path.file_name().unwrap().to_string_lossy().into_owned())
        .collect()
}

#[test]
fn a_library_without_a_manifest_skips_a_mesh_in_centimetres_and_keeps_the_rest() {
    // One tetrahedron 10 cm across in metres and the same in centimetres, no meshes.tsv: the
    // second is refused by its size, the first loads.
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("mug")).unwrap();
    let tetra = |s: &str| {
        format!("v 0 0 0\nv {s} 0 0\nv 0 {s} 0\nv 0 0 {s}\nf 1 3 2\nf 1 2 4\nf 2 3 4\nf 1 4 3\n")
    };
    std::fs::write(dir.path().join("mug/metres.obj"), tetra("0.1")).unwrap();
    std::fs::write(dir.path().join("mug/centimetres.obj"), tetra("10")).unwrap();
    let lib = load_library(dir.path()).unwrap();
    assert_eq!(refused_as_wrong_units(&lib), ["centimetres.obj"]);
    assert_eq!(lib.skipped.len(), 1, "{:?}", lib.skipped);
    assert_eq!(lib.models.len(), 1);
    assert_eq!(lib.models[0].category, "mug");
}

#[test]
fn the_shared_meshes_in_centimetres_are_refused_by_name() {
    // An extra on the shared data set when it is beside the project (it is not part of it);
    // the behaviour itself is checked on files of its own by the test above, always.
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/meshes");
    if !dir.exists() {
        eprintln!(
            "not run: {} is absent (an extra; the test above always runs)",
            dir.display()
        );
        return;
    }
    let lib = load_library(&dir).unwrap();
    // The HOPE/LIBERO files are in centimetres and the directory has no manifest to say so.
    let cm = refused_as_wrong_units(&lib);
    for f in [
        "bbq_sauce_libero.ply",
        "milk_hope_libero.ply",
        "cream_cheese_hope_libero.ply",
    ] {
        assert!(cm.iter().any(|c| c == f), "{f} not refused: {cm:?}");
    }
    assert!(lib.models.len() >= 18, "{} usable", lib.models.len());
}

/// A wall at 1 m with a box standing 0.2 m proud of it, seen from above: a depth step.
fn step_scene() -> (Vec<RenderItem>, Camera) {
    let items = vec![
        RenderItem {
            model: box_model("test/box", [-2.0, -2.0, -0.05], [2.0, 2.0, 0.0]),
            pose: Pose::IDENTITY,
            label: 1,
        },
        RenderItem {
            model: box_model("test/box", [-0.1, -0.1, 0.0], [0.1, 0.1, 0.2]),
            pose: Pose::IDENTITY,
            label: 20,
        },
    ];
    (items, top_camera())
}

#[test]
fn scale_error_scales_every_depth_and_speckle_loses_blobs_at_its_rate() {
    let (items, cam) = step_scene();
    let exact = render(&items, &cam, &NoiseModel::exact(), 1);
    let scaled = NoiseModel {
        scale_error: 0.02,
        ..NoiseModel::exact()
    };
    let s = render(&items, &cam, &scaled, 1);
    for (a, b) in exact.depth.iter().zip(&s.depth) {
        assert!((b - a * 1.02).abs() <= 1e-6 * a, "{a} → {b}");
    }
    let speckled = NoiseModel {
        speckle: 0.02,
        ..NoiseModel::exact()
    };
    let f = render(&items, &cam, &speckled, 1);
    let lost: Vec<usize> = (0..f.depth.len())
        .filter(|&i| f.depth[i].is_nan())
        .collect();
    let share = lost.len() as f64 / f.depth.len() as f64;
    // 3 × 3 blobs at centres drawn for 2 % of the area: at most 2 %, a little less where
    // blobs overlap or are cut by the border.
    assert!((0.017..=0.0201).contains(&share), "{share}");
    // Every lost pixel has a lost 4-neighbour (blobs, not single pixels).
    let w = f.width;
    let nan = |i: usize| f.depth.get(i).is_some_and(|z| z.is_nan());
    assert!(
        lost.iter()
            .all(|&i| nan(i + 1) || nan(i.wrapping_sub(1)) || nan(i + w) || nan(i.wrapping_sub(w)))
    );
    // Everything kept is the exact depth.
    assert!(
        (0..f.depth.len())
            .filter(|&i| !f.depth[i].is_nan())
            .all(|i| f.depth[i] == exact.depth[i])
    );
}

#[test]
fn flying_pixels_lie_between_the_two_sides_of_an_edge_and_only_there() {
    let (items, cam) = step_scene();
    let exact = render(&items, &cam, &NoiseModel::exact(), 2);
    let flying = NoiseModel {
        flying_pixels: 1.0,
        edge_jump: 0.03,
        ..NoiseModel::exact()
    };
    let f = render(&items, &cam, &flying, 2);
    let (w, h) = (f.width, f.height);
    let mut moved = 0;
    for v in 0..h {
        for u in 0..w {
            let (z, z0) = (f.depth[v * w + u], exact.depth[v * w + u]);
            if z == z0 {
                continue;
            }
            moved += 1;
            // Its right or lower neighbour is across the step, and z is strictly between.
            let between = [(1, 0), (0, 1)].iter().any(|&(du, dv)| {
                let (uu, vv) = (u + du, v + dv);
                uu < w && vv < h && {
                    let zn = exact.depth[vv * w + uu];
                    (zn - z0).abs() > 0.03 * z0 && z > z0.min(zn) && z < z0.max(zn)
                }
            });
            assert!(between, "pixel ({u}, {v}): {z0} → {z}");
        }
    }
    // The box's outline at 0.8 m is ≈ 4 × 143 pixels; about half of them have their right or
    // lower neighbour across the step.
    assert!((200..=700).contains(&moved), "{moved}");
}

#[test]
fn the_sensor_kinds_order_their_noise_and_variety_draws_stay_in_range() {
    use gpsort_world::capture::SensorVariety;
    use rand::SeedableRng;
    let at = |n: NoiseModel| n.axial_sigma(1.5, 0.0);
    assert!(at(NoiseModel::stereo()) > at(NoiseModel::kinect()));
    assert!(at(NoiseModel::kinect()) > at(NoiseModel::tof()));
    assert_eq!(
        NoiseModel::tof().baseline_m,
        0.0,
        "no projector shadow in ToF"
    );
    let v = SensorVariety::default();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let mut kinds = std::collections::BTreeSet::new();
    let mut low = 0;
    for _ in 0..300 {
        let d = v.draw(&mut rng, 30.0);
        assert!((v.distance[0]..=v.distance[1]).contains(&d.distance));
        assert!((18.0..=42.0).contains(&d.elevation_deg));
        assert!(d.noise.scale_error.abs() <= v.scale_error);
        assert!(d.noise.range[0] < d.distance, "the object is in range");
        kinds.insert((d.noise.baseline_m * 1000.0) as i32);
        low += usize::from(d.intrinsics.width == 320);
    }
    assert_eq!(kinds.len(), 3, "all three sensor kinds are drawn");
    assert!((30..=90).contains(&low), "{low} of 300 at QVGA");
    let a = v.draw(&mut rand_chacha::ChaCha8Rng::seed_from_u64(9), 30.0);
    let b = v.draw(&mut rand_chacha::ChaCha8Rng::seed_from_u64(9), 30.0);
    assert_eq!(a, b, "a seed fixes the draw");
}
