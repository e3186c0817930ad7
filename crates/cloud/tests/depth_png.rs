//! 16-bit depth PNG ↔ organized cloud: the pinhole equations, round trips, a real Kinect scene,
//! and bad input.

mod common;

use gpsort_cloud::Cloud;
use gpsort_cloud::io::depth_png::Intrinsics;
use gpsort_cloud::io::{self, Error, depth_png};

const K: Intrinsics = Intrinsics::KINECT_V1;

#[test]
fn pixels_unproject_by_the_pinhole_equations() {
    // 3×2 image; the centre pixel of a camera whose principal point is (1, 0.5).
    let k = Intrinsics {
        fx: 2.0,
        fy: 4.0,
        cx: 1.0,
        cy: 0.5,
        depth_scale: 1000.0,
    };
    let c = depth_png::from_depth(3, 2, &[0, 1000, 2000, 500, 0, 65535], &k);
    assert_eq!((c.width(), c.height()), (3, 2));
    assert_eq!(c.valid_count(), 4);
    assert_eq!(c.at(0, 0), None); // 0 = no return
    assert_eq!(c.at(1, 0), Some([0.0, -0.5 * 1.0 / 4.0, 1.0]));
    assert_eq!(c.at(2, 0), Some([1.0 * 2.0 / 2.0, -0.5 * 2.0 / 4.0, 2.0]));
    assert_eq!(
        c.at(0, 1),
        Some([(0.0 - 1.0) * 0.5 / 2.0, (1.0 - 0.5) * 0.5 / 4.0, 0.5])
    );
    assert_eq!(c.at(2, 1), Some([65.535 / 2.0, 0.5 * 65.535 / 4.0, 65.535]));
}

#[test]
fn png_to_cloud_to_png_is_exact() {
    let (w, h) = (64, 48);
    let depth: Vec<u16> = (0..w * h)
        .map(|i| {
            if i % 7 == 0 {
                0
            } else {
                (i * 37 % 65535 + 1) as u16
            }
        })
        .collect();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("depth.png");
    std::fs::write(&path, depth_png::encode(w, h, &depth, &path).unwrap()).unwrap();
    let cloud = depth_png::read(&path, &K).unwrap();
    assert_eq!(
        cloud.valid_count(),
        depth.iter().filter(|&&d| d != 0).count()
    );
    let out = dir.path().join("again.png");
    depth_png::write(&out, &cloud, &K).unwrap();
    let (w2, h2, again) = depth_png::decode(&std::fs::read(&out).unwrap(), &out).unwrap();
    assert_eq!((w2, h2), (w, h));
    assert_eq!(again, depth);
}

#[test]
fn real_kinect_scene_survives_a_depth_image() {
    // learn0 is a real Kinect cloud made from a millimetre depth image with PCL's default
    // Kinect intrinsics: quantizing its depths and unprojecting them again gives back every
    // point to float rounding (1e-7 m measured), which checks the equations and conventions
    // (pixel centres, principal point, axis signs) against a real sensor file.
    let scene = io::read(&common::data("learn0.pcd")).unwrap();
    let depth = depth_png::to_depth(&scene, &K).unwrap();
    let back = depth_png::from_depth(scene.width(), scene.height(), &depth, &K);
    assert_eq!(back.validity(), scene.validity());
    let mut worst = [0f32; 3];
    for (i, p) in scene.valid_points() {
        let q = back.point(i).unwrap();
        for k in 0..3 {
            worst[k] = worst[k].max((p[k] - q[k]).abs());
        }
    }
    assert!(worst.iter().all(|&w| w < 1e-6), "{worst:?}");
    eprintln!(
        "learn0 through a depth PNG: worst |dx| {} |dy| {} |dz| {} m",
        worst[0], worst[1], worst[2]
    );
}

#[test]
fn bad_depth_input_and_unwritable_clouds() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("d.png");
    // An 8-bit image is not a depth image.
    let mut eight = Vec::new();
    {
        let mut e = png::Encoder::new(&mut eight, 2, 2);
        e.set_color(png::ColorType::Grayscale);
        e.set_depth(png::BitDepth::Eight);
        let mut w = e.write_header().unwrap();
        w.write_image_data(&[1, 2, 3, 4]).unwrap();
    }
    std::fs::write(&p, &eight).unwrap();
    assert!(matches!(depth_png::read(&p, &K), Err(Error::Png { .. })));
    // Truncated and empty files.
    let good = depth_png::encode(4, 4, &[1000; 16], &p).unwrap();
    for cut in [good.len() / 2, 20, 3] {
        std::fs::write(&p, &good[..cut]).unwrap();
        let e = depth_png::read(&p, &K).unwrap_err();
        assert!(matches!(e, Error::Png { .. }), "{e}");
        assert!(e.to_string().contains("d.png"));
    }
    std::fs::write(&p, b"").unwrap();
    assert!(matches!(depth_png::read(&p, &K), Err(Error::Empty { .. })));
    // io::read refuses a PNG with a pointer to depth_png, since it needs intrinsics.
    std::fs::write(&p, &good).unwrap();
    assert!(matches!(io::read(&p), Err(Error::UnknownFormat { .. })));
    // Bad intrinsics, unorganized clouds and depths 16 bits cannot hold.
    let bad = Intrinsics { fx: 0.0, ..K };
    assert!(matches!(depth_png::read(&p, &bad), Err(Error::Png { .. })));
    let flat = Cloud::from_points(vec![[0.0, 0.0, 1.0]; 4]);
    assert!(matches!(
        depth_png::write(&p, &flat, &K),
        Err(Error::Unwritable { .. })
    ));
    let far = Cloud::organized(2, 2, vec![[0.0, 0.0, 70.0]; 4]);
    assert!(matches!(
        depth_png::write(&p, &far, &K),
        Err(Error::Unwritable { .. })
    ));
    let behind = Cloud::organized(2, 2, vec![[0.0, 0.0, -1.0]; 4]);
    assert!(matches!(
        depth_png::write(&p, &behind, &K),
        Err(Error::Unwritable { .. })
    ));
    assert_eq!(
        std::fs::read(&p).unwrap(),
        good,
        "a failed write leaves the file alone"
    );
}
