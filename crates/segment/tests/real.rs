//! The pipeline on real Kinect scenes of the modified Object Segmentation Database: the copies
//! in `data/io` (`learn0.pcd`, `learn24.pcd`; always), and two more stacked scenes of
//! `../shared` when it is there.

use std::path::{Path, PathBuf};

use gpsort_cloud::io;
use gpsort_segment::eval::{mosd_truth, score};
use gpsort_segment::{Params, segment};

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

#[test]
fn learn0_two_boxes_on_a_table() {
    let path = repo().join("data/io/learn0.pcd");
    let cloud = io::read(&path).expect("data/io/learn0.pcd ships with the project");
    let truth = cloud.labels().unwrap().to_vec();
    let seg = segment(&cloud, &Params::default()).unwrap();
    let s = score(&truth, &seg.labels, mosd_truth).unwrap();
    assert_eq!(seg.objects.len(), 2, "{s:?}");
    assert!(seg.objects.iter().all(|o| !o.fragment), "{:?}", seg.objects);
    assert!(s.f_measure > 0.98 && s.detected_075 == 1.0, "{s:?}");
    assert!(s.table_iou > 0.99, "{s:?}");
    // The plane agrees with a least-squares fit to the ground-truth table points.
    let table: Vec<u32> = (0..truth.len() as u32)
        .filter(|&i| (1..=9).contains(&truth[i as usize]))
        .collect();
    let pts: Vec<_> = cloud.xyz_raw().to_vec();
    let lsq = gpsort_segment::refit_plane(&pts, &table).unwrap();
    let n = seg.table.plane.normal;
    let cos = (0..3).map(|k| n[k] * lsq.normal[k]).sum::<f32>().abs();
    assert!(cos > 0.9999, "{:?} vs {lsq:?}", seg.table.plane);
    // Voxel grid and the Euclidean baseline also find both boxes.
    let vox = Params {
        voxel: Some(0.005),
        ..Params::default()
    };
    let v = segment(&cloud, &vox).unwrap();
    assert_eq!(v.objects.len(), 2);
    let e = segment(&cloud, &Params::euclidean_baseline()).unwrap();
    assert_eq!(e.objects.len(), 2);
}

#[test]
fn stacked_scenes_split_where_euclidean_clustering_merges() {
    // learn24 ships in data/io; learn17 and learn21 are read too when the shared scenes are
    // beside the project (an extra).
    let shared = repo().join("../shared/data/scenes/mosd/learn");
    let mut scenes = vec![repo().join("data/io/learn24.pcd")];
    scenes.extend(
        ["learn17.pcd", "learn21.pcd"]
            .iter()
            .map(|n| shared.join(n))
            .filter(|p| Path::new(p).exists()),
    );
    for p in scenes {
        let cloud = io::read(&p).unwrap();
        let truth = cloud.labels().unwrap().to_vec();
        let conv = segment(&cloud, &Params::default()).unwrap();
        let eucl = segment(&cloud, &Params::euclidean_baseline()).unwrap();
        let c = score(&truth, &conv.labels, mosd_truth).unwrap();
        let e = score(&truth, &eucl.labels, mosd_truth).unwrap();
        assert!(
            c.f_measure > 0.9 && c.f_measure > e.f_measure + 0.2,
            "{}: {c:?} vs {e:?}",
            p.display()
        );
    }
}
