//! What a live stream relies on, on the real Kinect frame `data/io/learn0.pcd` (mOSD learn0,
//! two boxes on a table): a known table plane gives the full search's answer, a moved one is
//! refined, a wrong one is rejected; one thread and two give the same labels; the fast grid
//! normals equal the per-pixel windows.

use std::path::PathBuf;

use gpsort_cloud::Cloud;
use gpsort_cloud::io;
use gpsort_segment::eval::{mosd_truth, score};
use gpsort_segment::{
    NormalParams, Params, Plane, Segmentation, Table, TableSource, organized_normals, pixel_normal,
    segment, segment_with_table,
};

fn learn0() -> Cloud {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/io/learn0.pcd");
    io::read(&path).expect("data/io/learn0.pcd ships with the project and reads")
}

/// The table with its plane turned by `deg` about the sensor's x axis and moved `shift`
/// metres along its normal.
fn moved(table: &Table, deg: f32, shift: f32) -> Table {
    let (s, c) = deg.to_radians().sin_cos();
    let n = table.plane.normal;
    let normal = [n[0], c * n[1] - s * n[2], s * n[1] + c * n[2]];
    Table {
        plane: Plane {
            normal,
            d: table.plane.d + shift,
        },
        ..table.clone()
    }
}

/// Object point sets (not their table-frame boxes, which follow the plane's last digits).
fn object_points(s: &Segmentation) -> Vec<&[u32]> {
    s.objects.iter().map(|o| &o.indices[..]).collect()
}

#[test]
fn a_known_table_gives_the_full_search_answer() {
    let cloud = learn0();
    let p = Params::default();
    let full = segment(&cloud, &p).unwrap();
    assert_eq!(full.table_source, TableSource::Search);
    let again = segment_with_table(&cloud, &p, &full.table).unwrap();
    assert_eq!(again.table_source, TableSource::Prior);
    assert_eq!(again.ransac_iterations, 0, "no search");
    assert!(again.labels == full.labels, "labels differ");
    assert!(
        object_points(&again) == object_points(&full),
        "objects differ"
    );
    let (a, b) = (again.table.plane, full.table.plane);
    let cos: f32 = (0..3).map(|k| a.normal[k] * b.normal[k]).sum();
    assert!(
        cos > 0.999_999 && (a.d - b.d).abs() < 1e-4,
        "{a:?} vs {b:?}"
    );
}

#[test]
fn a_moved_table_is_refined_and_a_wrong_one_is_searched_for() {
    let cloud = learn0();
    let truth = cloud.labels().unwrap().to_vec();
    let p = Params::default();
    let full = segment(&cloud, &p).unwrap();
    let f_full = score(&truth, &full.labels, mosd_truth).unwrap().f_measure;
    // The table of a previous frame, a little off: accepted, refined to the same plane.
    let near = segment_with_table(&cloud, &p, &moved(&full.table, 0.5, 0.004)).unwrap();
    assert_eq!(near.table_source, TableSource::Prior);
    let same = near
        .labels
        .iter()
        .zip(&full.labels)
        .filter(|(a, b)| a == b)
        .count();
    assert!(same as f64 >= 0.999 * full.labels.len() as f64, "{same}");
    assert_eq!(near.objects.len(), full.objects.len());
    let f_near = score(&truth, &near.labels, mosd_truth).unwrap().f_measure;
    assert!((f_near - f_full).abs() < 0.002, "{f_near} vs {f_full}");
    // Tilted by 20° or 30 cm away (the camera moved): rejected, the search runs.
    for (deg, shift) in [(20.0, 0.0), (0.0, 0.3)] {
        let s = segment_with_table(&cloud, &p, &moved(&full.table, deg, shift)).unwrap();
        assert_eq!(
            s.table_source,
            TableSource::PriorRejected,
            "{deg}° {shift} m"
        );
        assert!(s.labels == full.labels, "{deg}° {shift} m: labels differ");
    }
}

#[test]
fn one_thread_two_threads_or_none_give_the_same_labels() {
    let cloud = learn0();
    let p = Params::default();
    let serial = Params {
        parallel: false,
        ..p.clone()
    };
    let pool = |n| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .unwrap()
    };
    let one = pool(1).install(|| segment(&cloud, &p).unwrap());
    let two = pool(2).install(|| segment(&cloud, &p).unwrap());
    let off = pool(2).install(|| segment(&cloud, &serial).unwrap());
    assert!(one.labels == two.labels && one.labels == off.labels);
    assert!(one.table == two.table && one.table == off.table);
}

#[test]
fn grid_normals_from_box_sums_equal_the_per_pixel_windows() {
    let cloud = learn0();
    let params = NormalParams::default();
    // Every valid pixel in the sensor's range: table, boxes, and the silhouettes between them.
    let mask: Vec<bool> = (0..cloud.len())
        .map(|i| cloud.point(i).is_some_and(|p| p[2] > 0.3 && p[2] < 2.0))
        .collect();
    let fast = organized_normals(&cloud, &mask, &params);
    let mut compared = 0;
    for (i, &m) in mask.iter().enumerate() {
        let slow = if m {
            pixel_normal(&cloud, i, &params)
        } else {
            None
        };
        assert_eq!(fast.valid[i], slow.is_some(), "pixel {i}");
        if let Some((n, curvature)) = slow {
            let cos: f32 = (0..3).map(|k| n[k] * fast.normal[i][k]).sum();
            assert!(cos > 0.9999, "pixel {i}: {n:?} vs {:?}", fast.normal[i]);
            let c = fast.curvature.as_ref().unwrap()[i];
            assert!(
                (c - curvature).abs() < 1e-3,
                "pixel {i}: {c} vs {curvature}"
            );
            compared += 1;
        }
    }
    assert!(compared > 100_000, "{compared}");
}
