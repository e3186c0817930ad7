//! `io::scene`: a scene file in any form and convention, read and moved into gpsort's camera
//! frame, on the real files of `data/real` (see its README).

use std::path::PathBuf;

use gpsort_cloud::frame::Convention;
use gpsort_cloud::io::scene::{SceneError, SceneOptions};

fn data_real() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/real")
}

#[test]
fn an_opengl_camera_cloud_is_detected_moved_in_front_and_back() {
    let path = data_real().join("scenes/milk_cartoon_all_small_clorox.pcd");
    let scene = SceneOptions::default().load(&path).unwrap();
    assert_eq!(scene.convention, Convention::CameraGl);
    assert_eq!(scene.camera.valid_count(), scene.input.valid_count());
    // Every point is in front of the camera now; a point goes back where it came from.
    assert!(scene.camera.valid_points().all(|(_, p)| p[2] > 0.0));
    let (i, p) = scene.camera.valid_points().nth(1000).unwrap();
    let back = scene.to_input(p);
    let orig = scene.input.point(i).unwrap();
    assert!(
        (0..3).all(|k| (back[k] - orig[k]).abs() < 1e-5),
        "{back:?} {orig:?}"
    );
    // Said to be a +z camera, it is taken as given: nothing moves.
    let given = SceneOptions {
        frame: Some(Convention::Camera),
        ..SceneOptions::default()
    };
    let as_given = given.load(&path).unwrap();
    assert_eq!(as_given.convention, Convention::Camera);
    assert!(as_given.camera.valid_points().all(|(_, p)| p[2] < 0.0));
}

#[test]
fn a_depth_png_finds_its_intrinsics_beside_it_and_says_when_it_cannot() {
    let dir = data_real().join("objects/bowl/green_bowl");
    let scene = SceneOptions::default()
        .load(&dir.join("view0-depth.png"))
        .unwrap();
    assert_eq!(scene.convention, Convention::Camera);
    assert!(scene.camera.is_organized() && scene.camera.valid_count() > 10_000);
    // Copied away from its intrinsics file, it is refused, naming the file.
    let tmp = tempfile::tempdir().unwrap();
    let lonely = tmp.path().join("x-depth.png");
    std::fs::copy(dir.join("view0-depth.png"), &lonely).unwrap();
    match SceneOptions::default().load(&lonely) {
        Err(SceneError::NoIntrinsics { path }) => assert_eq!(path, lonely),
        other => panic!("{:?}", other.map(|s| s.convention)),
    }
    // Depth-PNG options on a cloud file are a mistake, not ignored.
    let with_rgb = SceneOptions {
        rgb: Some(dir.join("view0-color.png")),
        ..SceneOptions::default()
    };
    let cloud = data_real().join("scenes/table_scene_mug_stereo_textured.pcd");
    assert!(matches!(
        with_rgb.load(&cloud),
        Err(SceneError::NotAPng { .. })
    ));
}

/// A cloud stored in millimetres (PCL's stereo mug scene, written ×1000) read with its unit
/// comes back as the metre file's points; a unit for a depth PNG, or one that is not positive,
/// is refused naming the file.
#[test]
fn a_cloud_in_millimetres_is_read_into_metres() {
    let metres = data_real().join("scenes/table_scene_mug_stereo_textured.pcd");
    let original = gpsort_cloud::io::read(&metres).unwrap();
    let mut mm = original.clone();
    mm.scale_coordinates(1000.0);
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join("mug_mm.pcd");
    gpsort_cloud::io::write(&path, &mm).unwrap();
    let in_mm = SceneOptions {
        unit: Some(0.001),
        ..SceneOptions::default()
    };
    let scene = in_mm.load(&path).unwrap();
    assert_eq!(scene.convention, Convention::Camera);
    assert_eq!(scene.input.valid_count(), original.valid_count());
    for ((i, p), (j, q)) in scene.input.valid_points().zip(original.valid_points()) {
        assert_eq!(i, j);
        assert!((0..3).all(|k| (p[k] - q[k]).abs() <= 1e-6 * q[k].abs().max(1.0)));
    }
    // Read as metres, the same file is 1000 times as far.
    let as_metres = SceneOptions::default().load(&path).unwrap();
    let (_, far) = as_metres.input.valid_points().next().unwrap();
    let (_, near) = original.valid_points().next().unwrap();
    assert!((far[2] / near[2] - 1000.0).abs() < 1e-2);
    let png = data_real().join("objects/bowl/green_bowl/view0-depth.png");
    assert!(matches!(in_mm.load(&png), Err(SceneError::BadUnit { path: p, .. }) if p == png));
    let zero = SceneOptions {
        unit: Some(0.0),
        ..SceneOptions::default()
    };
    assert!(matches!(zero.load(&path), Err(SceneError::BadUnit { path: p, .. }) if p == path));
}
