//! One real object is one segment on sensors other than mOSD's Kinect: PCL's textured-light
//! stereo mug, and RealSense-class frames of single objects on a wooden table (the copies in
//! `data/real`, see its README). Invariants, not recorded outputs.

mod frames;

use gpsort_segment::{Params, segment};

#[test]
fn the_stereo_mug_is_one_segment_with_its_handle_and_inside() {
    let path = frames::data_real().join("scenes/table_scene_mug_stereo_textured.pcd");
    let cloud = gpsort_cloud::io::read(&path).unwrap();
    let seg = segment(&cloud, &Params::default()).unwrap();
    let objects: Vec<_> = seg.objects.iter().filter(|o| !o.fragment).collect();
    assert_eq!(objects.len(), 1, "{:?}", sizes(&seg));
    let mug = objects[0];
    // It holds (nearly) everything found above the table: body, inside, handle.
    let all: usize = seg.objects.iter().map(|o| o.indices.len()).sum();
    assert!(mug.indices.len() * 20 >= all * 19, "{:?}", sizes(&seg));
    // And it is mug-sized: 6–20 cm tall, at most 25 cm across.
    let [du, dv, dh] = mug.extents();
    assert!(
        (0.06..0.2).contains(&dh) && du < 0.25 && dv < 0.25,
        "{:?}",
        mug.extents()
    );
    // The region it covers: every point standing more than 2 cm above the table within 12 cm
    // (in the table plane) of the mug's centre is in it, but for at most 5 %.
    let frame = &seg.table.frame;
    let c = frame.to_local(mug.centroid);
    let near: Vec<usize> = (0..cloud.len())
        .filter(|&i| {
            cloud.point(i).is_some_and(|p| {
                let l = frame.to_local(p);
                l[2] > 0.02 && l[2] < 0.2 && (l[0] - c[0]).hypot(l[1] - c[1]) < 0.12
            })
        })
        .collect();
    let covered = near.iter().filter(|&&i| seg.labels[i] == mug.label).count();
    assert!(
        covered * 20 >= near.len() * 19,
        "{covered} of {}",
        near.len()
    );
}

#[test]
fn each_realsense_object_is_one_segment_matching_its_mask() {
    let frames = frames::all(&frames::data_real()).unwrap();
    assert!(frames.len() >= 10, "{} frames", frames.len());
    for f in &frames {
        let seg = segment(&f.cloud, &Params::default()).unwrap();
        let area = f.mask.iter().filter(|&&m| m).count();
        // No second segment holds a tenth of the object.
        let holding: Vec<_> = seg
            .objects
            .iter()
            .filter(|o| o.indices.iter().filter(|&&i| f.mask[i as usize]).count() * 10 >= area)
            .collect();
        assert_eq!(holding.len(), 1, "{}: {:?}", f.name, sizes(&seg));
        let o = holding[0];
        let iou = frames::iou(&o.indices, &f.mask);
        assert!(iou >= 0.8, "{}: IoU {iou:.3}, {:?}", f.name, sizes(&seg));
        assert!(!o.fragment, "{}: the object is marked a fragment", f.name);
    }
}

/// PCL's Kinect milk scene (camera looking along −z) shows, 1.5 m away behind the objects, a
/// chair's caster and the leg it hangs from (one piece of metal and plastic, 900 points). At
/// that range the normals of a 7 × 7 window are noisy enough to draw a fake concave seam
/// between them; with angle thresholds that grow with range they stay one segment, and the
/// objects near the camera are segmented as before.
#[test]
fn a_far_chair_leg_and_its_caster_are_one_segment() {
    let path = frames::data_real().join("scenes/milk_cartoon_all_small_clorox.pcd");
    let raw = gpsort_cloud::io::read(&path).unwrap();
    let (cloud, _) =
        gpsort_cloud::frame::to_camera(&raw, gpsort_cloud::frame::Convention::CameraGl);
    let seg = segment(&cloud, &Params::default()).unwrap();
    let w = seg.width;
    let label_at = |row: usize, col: usize| seg.labels[row * w + col];
    // Pixels (row, col) on the leg and on the caster, 23 rows apart.
    let (leg, caster) = (label_at(31, 172), label_at(54, 166));
    assert!(leg >= 2, "the leg is in no object: {:?}", sizes(&seg));
    assert_eq!(leg, caster, "leg and caster apart: {:?}", sizes(&seg));
    let o = seg.objects.iter().find(|o| o.label == leg).unwrap();
    assert!(o.centroid[2] > 1.4, "{:?}", o.centroid);
    // The three objects near the camera (0.6–0.8 m) are each one large segment.
    let near = seg
        .objects
        .iter()
        .filter(|o| o.centroid[2] < 1.0 && o.indices.len() > 5000)
        .count();
    assert_eq!(near, 3, "{:?}", sizes(&seg));
}

fn sizes(seg: &gpsort_segment::Segmentation) -> Vec<(usize, bool)> {
    seg.objects
        .iter()
        .map(|o| (o.indices.len(), o.fragment))
        .collect()
}
