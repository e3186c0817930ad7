//! The pipeline on rendered table-top scenes with known answers: separated, stacked, touching
//! and many objects, a hidden table, walls, holes, unorganized input, bad input, determinism.

mod common;

use common::{Scene, Shape, cuboid};
use gpsort_cloud::{Cloud, Point};
use gpsort_segment::eval::{SceneScore, mosd_truth, score};
use gpsort_segment::{AxisConstraint, Error, LABEL_TABLE, Method, Params, Segmentation, segment};

fn run(scene: &Scene, params: &Params) -> (Segmentation, SceneScore, Vec<u32>) {
    let (cloud, truth) = scene.render();
    let seg = segment(&cloud, params).expect("segments");
    let s = score(&truth, &seg.labels, mosd_truth).unwrap();
    (seg, s, truth)
}

fn euclidean() -> Params {
    Params::euclidean_baseline()
}

fn apart() -> Scene {
    Scene {
        shapes: vec![
            cuboid(-0.25, 0.0, [0.10, 0.08, 0.15]),
            cuboid(0.0, 0.15, [0.12, 0.12, 0.06]),
            Shape::Cylinder {
                centre: [0.22, -0.05, 0.0],
                radius: 0.04,
                height: 0.12,
            },
            Shape::Box {
                centre: [0.05, -0.15, 0.0],
                size: [0.08, 0.05, 0.20],
                yaw: 0.6,
            },
        ],
        ..Scene::default()
    }
}

#[test]
fn separated_objects_are_found_with_their_geometry() {
    let scene = apart();
    for params in [Params::default(), euclidean()] {
        let (seg, s, _) = run(&scene, &params);
        assert_eq!(seg.objects.len(), 4, "{:?}: {s:?}", params.method);
        assert!(s.f_measure > 0.9, "{:?}: {s:?}", params.method);
        assert_eq!(s.detected_075, 1.0, "{:?}: {s:?}", params.method);
        assert!(s.table_iou > 0.97, "{s:?}");
        let table = seg.table_indices();
        assert_eq!(table.len(), seg.table.inliers);
        assert!(table.is_sorted());
        assert!(table.iter().all(|&i| seg.labels[i as usize] == LABEL_TABLE));
        // Plane: normal towards the camera, offset = camera height above the table.
        let (n, d) = scene.table_plane();
        let p = seg.table.plane;
        let cos = p.normal[0] * n[0] + p.normal[1] * n[1] + p.normal[2] * n[2];
        assert!(cos > 0.9995, "{p:?} vs {n:?}");
        assert!((p.d - d).abs() < 0.005, "{p:?}");
        // Heights of the objects: 0.15, 0.06, 0.12, 0.20 (within noise), found in size order.
        let mut heights: Vec<f32> = seg.objects.iter().map(|o| o.height).collect();
        heights.sort_by(f32::total_cmp);
        for (h, want) in heights.iter().zip([0.06, 0.12, 0.15, 0.20]) {
            assert!((h - want).abs() < 0.01, "{heights:?}");
        }
        let sizes: Vec<usize> = seg.objects.iter().map(|o| o.indices.len()).collect();
        assert!(sizes.windows(2).all(|w| w[0] >= w[1]), "{sizes:?}");
        for (k, o) in seg.objects.iter().enumerate() {
            assert_eq!(o.label, 2 + k as u32);
            assert!(o.indices.iter().all(|&i| seg.labels[i as usize] == o.label));
        }
        // The unturned 10 × 8 cm box: its extents along the table frame.
        let tall = seg
            .objects
            .iter()
            .find(|o| (o.height - 0.15).abs() < 0.01)
            .unwrap();
        let e = tall.extents();
        // Base recovery may add a few millimetres of blended table pixels around the foot.
        assert!((e[0] - 0.10).abs() < 0.02 && e[1] < 0.10, "{e:?}");
    }
}

/// A small box on a big one and a tall box touching a low one.
fn stacked_and_touching() -> Scene {
    Scene {
        shapes: vec![
            cuboid(-0.15, 0.05, [0.20, 0.16, 0.08]),
            Shape::Box {
                centre: [-0.15, 0.06, 0.08],
                size: [0.10, 0.08, 0.08],
                yaw: 0.3,
            },
            cuboid(0.15, 0.05, [0.10, 0.10, 0.18]),
            cuboid(0.25, 0.05, [0.10, 0.14, 0.06]),
        ],
        ..Scene::default()
    }
}

#[test]
fn convexity_splits_what_euclidean_clustering_merges() {
    let scene = stacked_and_touching();
    let (e, es, _) = run(&scene, &euclidean());
    assert_eq!(
        e.objects.len(),
        2,
        "Euclidean clustering merges both pairs: {es:?}"
    );
    let (c, cs, _) = run(&scene, &Params::default());
    assert_eq!(c.objects.len(), 4, "{cs:?}");
    assert!(cs.detected_075 == 1.0 && cs.f_measure > 0.9, "{cs:?}");
    assert!(cs.f_measure > es.f_measure + 0.2, "{cs:?} vs {es:?}");
}

#[test]
fn the_table_is_kept_when_a_big_object_hides_most_of_it() {
    // An 80 × 66 cm slab 5 cm high covers most of the table; the table shows around it.
    let scene = Scene {
        table_half: [0.55, 0.45],
        shapes: vec![
            cuboid(0.0, 0.0, [0.80, 0.66, 0.05]),
            cuboid(0.0, 0.0, [0.08, 0.08, 0.10]),
        ],
        ..Scene::default()
    };
    let (cloud, truth) = scene.render();
    let top = truth.iter().filter(|&&t| t == 20).count();
    let table = truth.iter().filter(|&&t| t == 1).count();
    assert!(
        top > table,
        "the slab top must out-number the table: {top} vs {table}"
    );
    let seg = segment(&cloud, &Params::default()).unwrap();
    let (_, d) = scene.table_plane();
    assert!(
        (seg.table.plane.d - d).abs() < 0.005,
        "{:?}",
        seg.table.plane
    );
    let s = score(&truth, &seg.labels, mosd_truth).unwrap();
    assert!(s.table_iou > 0.95, "{s:?}");
    // Without the search below the best plane, the slab is taken for the table.
    let naive = Params {
        table_below_steps: 0,
        ..Params::default()
    };
    let seg = segment(&cloud, &naive).unwrap();
    assert!((seg.table.plane.d - (d - 0.05)).abs() < 0.005);
}

#[test]
fn an_axis_constraint_rejects_a_wall_that_outnumbers_the_table() {
    let scene = Scene {
        eye_height: 0.5,
        eye_back: 1.0,
        table_half: [0.4, 0.3],
        wall_y: Some(0.35),
        shapes: vec![cuboid(0.0, 0.0, [0.1, 0.1, 0.1])],
        ..Scene::default()
    };
    let (cloud, truth) = scene.render();
    let wall = cloud.valid_count() - truth.iter().filter(|&&t| t != 0).count();
    assert!(wall > truth.iter().filter(|&&t| t == 1).count());
    let free = segment(&cloud, &Params::default()).unwrap();
    let (n, _) = scene.table_plane();
    let cos = |p: Point| (p[0] * n[0] + p[1] * n[1] + p[2] * n[2]).abs();
    assert!(
        cos(free.table.plane.normal) < 0.9,
        "unconstrained: the wall wins"
    );
    let mut p = Params::default();
    p.ransac.axis = Some(AxisConstraint {
        axis: [0.0, -1.0, 0.0],
        max_angle_deg: 45.0,
    });
    let seg = segment(&cloud, &p).unwrap();
    assert!(cos(seg.table.plane.normal) > 0.999, "{:?}", seg.table.plane);
    assert_eq!(seg.objects.len(), 1);
    // Only the wall in view: no table, and the error says so.
    let wall_only = Scene {
        table_half: [0.0, 0.0],
        shapes: Vec::new(),
        ..scene
    };
    let (cloud, _) = wall_only.render();
    match segment(&cloud, &p) {
        Err(Error::NoTable { constrained, .. }) => assert!(constrained),
        Err(e) => panic!("expected NoTable, got {e}"),
        Ok(s) => panic!("expected NoTable, got a plane {:?}", s.table.plane),
    }
}

#[test]
fn fifty_objects_and_objects_cut_by_the_border() {
    let mut shapes = Vec::new();
    for i in 0..10 {
        for j in 0..5 {
            shapes.push(cuboid(
                -0.36 + 0.08 * i as f32,
                -0.14 + 0.07 * j as f32,
                [0.04, 0.035, 0.03 + 0.004 * (i + j) as f32],
            ));
        }
    }
    let scene = Scene {
        table_half: [1.0, 0.8],
        shapes,
        ..Scene::default()
    };
    let (seg, s, _) = run(&scene, &Params::default());
    assert_eq!(seg.objects.len(), 50, "{s:?}");
    assert!(s.detected_075 > 0.95, "{s:?}");

    // A box half out of the image on the left.
    let scene = Scene {
        shapes: vec![
            cuboid(-0.62, 0.1, [0.2, 0.1, 0.1]),
            cuboid(0.0, 0.0, [0.1, 0.1, 0.1]),
        ],
        table_half: [1.0, 0.6],
        ..Scene::default()
    };
    let (seg, s, _) = run(&scene, &Params::default());
    assert_eq!(seg.objects.len(), 2, "{s:?}");
    assert!(s.detected_075 == 1.0, "{s:?}");
}

#[test]
fn holes_voxels_and_unorganized_input_give_the_same_objects() {
    let scene = Scene {
        dropout: 0.2,
        ..apart()
    };
    let (cloud, truth) = scene.render();
    let grid = segment(&cloud, &Params::default()).unwrap();
    let s = score(&truth, &grid.labels, mosd_truth).unwrap();
    assert_eq!(grid.objects.len(), 4, "{s:?}");
    assert!(s.detected_075 == 1.0, "20 % holes: {s:?}");

    // Unorganized: the valid points only, in a shuffled order; kd-tree paths.
    let sub = cloud.valid_subset();
    let mut order: Vec<usize> = (0..sub.index.len()).collect();
    let n = order.len();
    order.sort_by_key(|&k| (k * 7919) % n);
    let pts: Vec<Point> = order.iter().map(|&k| sub.cloud.point(k).unwrap()).collect();
    let flat_truth: Vec<u32> = order
        .iter()
        .map(|&k| truth[sub.index[k] as usize])
        .collect();
    let flat = Cloud::from_points(pts);
    for method in [Method::Convex, Method::Euclidean] {
        let p = Params {
            method,
            ..Params::default()
        };
        let seg = segment(&flat, &p).unwrap();
        assert_eq!((seg.width, seg.height), (flat.len(), 1));
        let s = score(&flat_truth, &seg.labels, mosd_truth).unwrap();
        assert_eq!(seg.objects.len(), 4, "{method:?} {s:?}");
        assert!(s.f_measure > 0.9, "{method:?} {s:?}");
    }

    // Voxel grid first: labels still cover the input grid.
    let p = Params {
        voxel: Some(0.005),
        ..Params::default()
    };
    let seg = segment(&cloud, &p).unwrap();
    assert_eq!(seg.labels.len(), cloud.len());
    let s = score(&truth, &seg.labels, mosd_truth).unwrap();
    assert_eq!(seg.objects.len(), 4, "{s:?}");
    assert!(s.f_measure > 0.85, "{s:?}");
    let counted: usize = seg.objects.iter().map(|o| o.indices.len()).sum();
    assert_eq!(counted, seg.labels.iter().filter(|&&l| l >= 2).count());
}

#[test]
fn bad_input_gets_typed_answers() {
    let nan = Cloud::organized(4, 3, vec![[f32::NAN; 3]; 12]);
    assert_eq!(
        segment(&nan, &Params::default()),
        Err(Error::NoValidPoints { total: 12 })
    );
    let far = Cloud::from_points(vec![[0.0, 0.0, 5.0]; 10]);
    assert!(matches!(
        segment(&far, &Params::default()),
        Err(Error::NothingInRange { valid: 10, .. })
    ));
    // A ball of points: no plane with enough support.
    let ball: Vec<Point> = (0..5000)
        .map(|i| {
            let t = i as f32 * 0.618_034 * std::f32::consts::TAU;
            let z = 1.0 - 2.0 * (i as f32 + 0.5) / 5000.0;
            let r = (1.0 - z * z).sqrt();
            [0.1 * r * t.cos(), 0.1 * r * t.sin(), 1.0 + 0.1 * z]
        })
        .collect();
    assert!(matches!(
        segment(&Cloud::from_points(ball), &Params::default()),
        Err(Error::NoTable { .. })
    ));
    let p = Params {
        max_height: 0.0,
        ..Params::default()
    };
    assert!(matches!(segment(&nan, &p), Err(Error::BadParams(_))));
    // A bare table: a table and no objects.
    let (cloud, _) = Scene::default().render();
    let seg = segment(&cloud, &Params::default()).unwrap();
    assert!(seg.objects.is_empty());
    assert!(seg.labels.iter().all(|&l| l <= LABEL_TABLE));
}

#[test]
fn same_seed_same_labels_on_every_run_and_thread() {
    let (cloud, _) = stacked_and_touching().render();
    let p = Params::default();
    let first = segment(&cloud, &p).unwrap();
    let others: Vec<Vec<u32>> = std::thread::scope(|s| {
        let hs: Vec<_> = (0..2)
            .map(|_| s.spawn(|| segment(&cloud, &p).unwrap().labels))
            .collect();
        hs.into_iter().map(|h| h.join().unwrap()).collect()
    });
    for o in others {
        assert_eq!(o, first.labels);
    }
    // Normals run on rayon: one worker or three, the same labels.
    for threads in [1, 3] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let labels = pool.install(|| segment(&cloud, &p).unwrap().labels);
        assert_eq!(labels, first.labels, "{threads} threads");
    }
    let mut q = p.clone();
    q.ransac.seed = 1234;
    let other_seed = segment(&cloud, &q).unwrap();
    assert_eq!(other_seed.objects.len(), first.objects.len());
}

#[test]
fn random_and_degenerate_clouds_never_panic() {
    use rand::{RngExt, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let mut params = Params {
        min_table_points: 10,
        ..Params::default()
    };
    for case in 0..120 {
        let (w, h) = match case % 4 {
            0 => (rng.random_range(0..300), 1),
            1 => (rng.random_range(1..40), rng.random_range(2..30)),
            2 => (1, rng.random_range(2..50)),
            _ => (rng.random_range(2..60), 2),
        };
        let same = rng.random_range(0.0..1.0) < 0.2;
        let pts: Vec<Point> = (0..w * h)
            .map(|_| {
                if rng.random_range(0.0..1.0) < 0.1 {
                    [f32::NAN; 3]
                } else if same {
                    [0.1, 0.2, 1.0]
                } else {
                    let y = if rng.random_range(0.0..1.0) < 0.6 {
                        0.4
                    } else {
                        rng.random_range(-0.5..0.5)
                    };
                    [rng.random_range(-0.5..0.5), y, rng.random_range(0.2..2.5)]
                }
            })
            .collect();
        let cloud = if h == 1 {
            Cloud::from_points(pts)
        } else {
            Cloud::organized(w, h, pts)
        };
        params.method = if case % 2 == 0 {
            Method::Convex
        } else {
            Method::Euclidean
        };
        params.voxel = (case % 5 == 0).then_some(0.01);
        if let Ok(seg) = segment(&cloud, &params) {
            assert_eq!(seg.labels.len(), cloud.len());
            for (k, o) in seg.objects.iter().enumerate() {
                assert_eq!(o.label, 2 + k as u32);
            }
        }
    }
}
