//! Agreement with PCL 1.13 on real object clusters (mOSD, Kinect), from the reference files
//! the PCL harness in `bench/features/` wrote into `data/features/`.

mod common;

use common::{agreement, reference};
use gpsort_features::{FpfhVariant, NormalParams, estimate_normals, fpfh};

/// (reference, normal radius, FPFH radius): the paper's radii on four clusters, and the demo's
/// model's (normals 3 cm, FPFH 3.5 cm: `StudyConfig::descriptors`) on the two voxel-grid ones.
const CLUSTERS: [(&str, f64, f64); 6] = [
    ("full_learn33_obj5", 0.01, 0.025),
    ("full_learn24_obj4", 0.01, 0.025),
    ("v5_learn0_obj2", 0.01, 0.025),
    ("v5_learn39_obj5", 0.01, 0.025),
    ("v5_learn0_obj2_r35", 0.03, 0.035),
    ("v5_learn39_obj5_r35", 0.03, 0.035),
];

#[test]
fn fpfh_equals_pcl_given_the_same_points_normals_and_radius() {
    let (mut within_all, mut total) = (0.0, 0usize);
    for (name, _, fpfh_radius) in CLUSTERS {
        let r = reference(name);
        let cloud = r.cloud_with_normals();
        let d = fpfh(
            &cloud,
            cloud.normals().unwrap(),
            fpfh_radius,
            FpfhVariant::Pcl,
        )
        .unwrap();
        assert_eq!(d.len(), r.fpfh.len());
        let (median, mean, within, worst) = agreement(&d.values, &r.fpfh, 1e-3);
        eprintln!(
            "{name}: {} points, median rel L1 {median:.2e}, mean {mean:.2e}, within 1e-3 {:.4}%, worst bin {worst:.3e}",
            r.points.len(),
            within * 100.0
        );
        // PCL writes zeros for a point without neighbours; so do we, flagged invalid.
        for (v, ok) in d.values.iter().zip(&d.valid) {
            assert_eq!(*ok, v.iter().any(|&x| x != 0.0));
        }
        assert!(median < 1e-5, "{name}: median {median}");
        assert!(mean < 1e-4, "{name}: mean {mean}");
        assert!(within >= 0.999, "{name}: only {within} within 1e-3");
        within_all += within * r.points.len() as f64;
        total += r.points.len();
    }
    eprintln!(
        "all clusters: {:.4}% of {total} points within 1e-3",
        100.0 * within_all / total as f64
    );
}

#[test]
fn pca_normals_match_pcl_closely() {
    for (name, normal_radius, _) in CLUSTERS {
        let r = reference(name);
        let cloud = gpsort_cloud::Cloud::from_points(r.points.clone());
        let n = estimate_normals(&cloud, &NormalParams::radius(normal_radius)).unwrap();
        let mut angles: Vec<f64> = Vec::new();
        let mut curv_diff = 0.0f64;
        for i in 0..r.points.len() {
            assert!(n.valid[i], "{name}: PCL has a normal at {i}");
            let (a, b) = (n.normal[i], r.normals[i]);
            let (a, b) = (a.map(f64::from), b.map(f64::from));
            // atan2(|a × b|, a · b): accurate for tiny angles, unlike acos of the dot product.
            let dot: f64 = (0..3).map(|k| a[k] * b[k]).sum();
            let cross = [
                a[1] * b[2] - a[2] * b[1],
                a[2] * b[0] - a[0] * b[2],
                a[0] * b[1] - a[1] * b[0],
            ];
            angles.push(cross.iter().map(|c| c * c).sum::<f64>().sqrt().atan2(dot));
            let c = n.curvature.as_ref().unwrap()[i];
            curv_diff = curv_diff.max((c - r.curvature[i]).abs() as f64);
        }
        angles.sort_by(f64::total_cmp);
        let q = |f: f64| angles[((angles.len() - 1) as f64 * f) as usize];
        eprintln!(
            "{name}: normal angle to PCL median {:.2e} rad, 99% {:.2e}, 99.9% {:.2e}, max {:.2e}; curvature max diff {curv_diff:.2e}",
            q(0.5),
            q(0.99),
            q(0.999),
            q(1.0)
        );
        assert!(q(0.5) < 1e-6, "{name}");
        assert!(q(0.999) < 1e-5, "{name}");
        assert!(q(1.0) < 1e-4, "{name}");
        assert!(curv_diff < 1e-5, "{name}");
    }
}

#[test]
fn end_to_end_with_gpsort_normals_is_close_to_pcl() {
    // Both pipelines from the same points: gpsort normals + gpsort FPFH against PCL normals +
    // PCL FPFH. Normals agree to ~1e-7 rad, and FPFH bins amplify that at bin edges: this
    // measures by how much, it is not the equality claim (that one is given the same normals).
    for (name, normal_radius, fpfh_radius) in CLUSTERS {
        let r = reference(name);
        let cloud = gpsort_cloud::Cloud::from_points(r.points.clone());
        let n = estimate_normals(&cloud, &NormalParams::radius(normal_radius)).unwrap();
        let d = fpfh(&cloud, &n, fpfh_radius, FpfhVariant::Pcl).unwrap();
        let (median, mean, within, worst) = agreement(&d.values, &r.fpfh, 1e-3);
        let (_, _, within2, _) = agreement(&d.values, &r.fpfh, 1e-2);
        eprintln!(
            "{name} end to end: median rel L1 {median:.2e}, mean {mean:.2e}, within 1e-3 {:.2}%, within 1e-2 {:.2}%, worst {worst:.2e}",
            within * 100.0,
            within2 * 100.0
        );
        assert!(median < 1e-5 && mean < 1e-2 && within2 > 0.8, "{name}");
    }
}
