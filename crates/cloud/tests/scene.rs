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
