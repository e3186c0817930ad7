//! The three FPFH variants against direct transcriptions of their definitions, Open3D's own
//! output, and the defined behaviour on degenerate input.

mod common;

use common::{agreement, reference};
use gpsort_cloud::{Cloud, Normals, Point};
use gpsort_features::pair::{bins, pair_features};
use gpsort_features::{
    Error, FpfhParams, FpfhVariant, NormalParams, OrganizedParams, describe, estimate_normals,
    fpfh, organized_normals,
};

/// A noisy, curved patch with some exact duplicates, and PCA normals.
fn patch(n: usize, seed: u64) -> (Vec<Point>, Vec<Point>) {
    let mut s = seed;
    let mut r = || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((s >> 40) as f32) / (1u64 << 24) as f32
    };
    let mut pts: Vec<Point> = (0..n)
        .map(|_| {
            let (x, y) = (r() * 0.08 - 0.04, r() * 0.08 - 0.04);
            [x, y, 0.7 + 3.0 * (x * x + y * y) + 0.001 * r()]
        })
        .collect();
    pts.extend_from_within(0..5);
    let cloud = Cloud::from_points(pts.clone());
    let n = estimate_normals(&cloud, &NormalParams::radius(0.01)).unwrap();
    assert!(n.valid.iter().all(|&v| v));
    (pts, n.normal)
}

/// FPFH straight from the definitions, one point at a time, no shortcuts.
fn naive(pts: &[Point], nrm: &[Point], radius: f64, variant: FpfhVariant) -> Vec<[f32; 33]> {
    let r2 = (radius * radius) as f32;
    let d2 = |a: &Point, b: &Point| {
        let (x, y, z) = (a[0] - b[0], a[1] - b[1], a[2] - b[2]);
        x * x + y * y + z * z
    };
    let nb: Vec<Vec<usize>> = pts
        .iter()
        .map(|p| (0..pts.len()).filter(|&j| d2(p, &pts[j]) < r2).collect())
        .collect();
    let spfh: Vec<[f32; 33]> = (0..pts.len())
        .map(|i| {
            let mut h = [0.0f32; 33];
            let incr = 100.0f32 / (nb[i].len() - 1) as f32;
            for &j in &nb[i] {
                if j != i {
                    let b = bins(pair_features(&pts[i], &nrm[i], &pts[j], &nrm[j]));
                    for f in 0..3 {
                        h[f * 11 + b[f] as usize] += incr;
                    }
                }
            }
            h
        })
        .collect();
    (0..pts.len())
        .map(|i| {
            let mut acc = [0.0f64; 33];
            let mut used = 0;
            for &j in &nb[i] {
                let d = d2(&pts[i], &pts[j]);
                if d == 0.0 {
                    continue;
                }
                let w = match variant {
                    FpfhVariant::Paper => 1.0 / (d as f64).sqrt(),
                    _ => 1.0 / d as f64,
                };
                for f in 0..33 {
                    acc[f] += spfh[j][f] as f64 * w;
                }
                used += 1;
            }
            let mut out = [0.0f32; 33];
            let own = spfh[i].map(f64::from);
            let v: Vec<f64> = match variant {
                FpfhVariant::Paper => (0..33).map(|f| own[f] + acc[f] / used as f64).collect(),
                _ => acc.to_vec(),
            };
            for b in 0..3 {
                let s: f64 = v[b * 11..b * 11 + 11].iter().sum();
                for f in b * 11..b * 11 + 11 {
                    out[f] = if s > 0.0 {
                        (v[f] * 100.0 / s) as f32
                    } else {
                        0.0
                    };
                    if variant == FpfhVariant::Open3d {
                        out[f] += spfh[i][f];
                    }
                }
            }
            out
        })
        .collect()
}

#[test]
fn every_variant_equals_its_definition() {
    let (pts, nrm) = patch(1500, 3);
    let mut cloud = Cloud::from_points(pts.clone());
    cloud.set_normals(Normals {
        normal: nrm.clone(),
        curvature: None,
        valid: vec![true; pts.len()],
    });
    for variant in [FpfhVariant::Pcl, FpfhVariant::Paper, FpfhVariant::Open3d] {
        let d = fpfh(&cloud, cloud.normals().unwrap(), 0.02, variant).unwrap();
        let want = naive(&pts, &nrm, 0.02, variant);
        let (median, _, within, worst) = agreement(&d.values, &want, 1e-3);
        eprintln!("{variant}: median rel L1 {median:.1e}, within 1e-3 {within}, worst {worst:.1e}");
        assert_eq!(within, 1.0, "{variant}: worst bin difference {worst}");
        let block = |v: &[f32; 33], b: usize| v[b * 11..b * 11 + 11].iter().sum::<f32>();
        let target = if variant == FpfhVariant::Open3d {
            200.0
        } else {
            100.0
        };
        for v in &d.values {
            for b in 0..3 {
                assert!(
                    (block(v, b) - target).abs() < 0.02,
                    "{variant}: {}",
                    block(v, b)
                );
            }
        }
    }
    // The variants differ from each other: they are not the same formula under three names.
    let a = fpfh(&cloud, cloud.normals().unwrap(), 0.02, FpfhVariant::Pcl).unwrap();
    let b = fpfh(&cloud, cloud.normals().unwrap(), 0.02, FpfhVariant::Paper).unwrap();
    assert!(agreement(&a.values, &b.values, 1e-3).0 > 1e-3);
}

#[test]
fn open3d_variant_matches_open3d() {
    let r = reference("v5_learn0_obj2");
    let bytes = std::fs::read(common::data_dir().join("v5_learn0_obj2.open3d.fpfh")).unwrap();
    let theirs: Vec<[f32; 33]> = bytes
        .chunks_exact(33 * 4)
        .map(|c| {
            std::array::from_fn(|i| f32::from_le_bytes(c[4 * i..4 * i + 4].try_into().unwrap()))
        })
        .collect();
    let cloud = r.cloud_with_normals();
    let d = fpfh(&cloud, cloud.normals().unwrap(), 0.025, FpfhVariant::Open3d).unwrap();
    let (median, mean, within, worst) = agreement(&d.values, &theirs, 1e-3);
    eprintln!(
        "open3d variant vs Open3D 0.20: median rel L1 {median:.2e}, mean {mean:.2e}, within 1e-3 {:.3}%, worst {worst:.2e}",
        within * 100.0
    );
    assert!(median < 1e-5 && mean < 1e-3 && within > 0.99);
    // PCL's variant is far from Open3D's numbers: the option is needed.
    let p = fpfh(&cloud, cloud.normals().unwrap(), 0.025, FpfhVariant::Pcl).unwrap();
    assert!(agreement(&p.values, &theirs, 1e-3).0 > 0.1);
}

#[test]
fn degenerate_input_has_defined_results() {
    // Zero, negative and NaN radius.
    let one = Cloud::from_points(vec![[0.0, 0.0, 1.0]]);
    for r in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert!(matches!(
            describe(&one, &FpfhParams::new(r)),
            Err(Error::BadRadius(_))
        ));
    }
    // One point: no normal, no descriptor, no error.
    let d = describe(&one, &FpfhParams::new(0.025)).unwrap();
    assert_eq!((d.len(), d.valid_count()), (1, 0));
    assert!(d.values[0].iter().all(|&v| v == 0.0));
    // Empty cluster: empty result.
    let empty = Cloud::from_points(vec![]);
    let d = describe(&empty, &FpfhParams::new(0.025)).unwrap();
    assert!(d.is_empty() && d.to_flat().is_empty());
    // NaN coordinates in an unorganized cloud are invalid points, never NaN descriptors.
    let (mut pts, _) = patch(400, 8);
    pts[10] = [f32::NAN, 0.0, 0.7];
    pts[20] = [0.0, f32::INFINITY, 0.7];
    let d = describe(&Cloud::from_points(pts), &FpfhParams::new(0.02)).unwrap();
    assert!(!d.valid[10] && !d.valid[20]);
    assert!(d.values.iter().flatten().all(|v| v.is_finite()));
    assert!(d.valid_count() >= 400);
    // All coplanar, normals all equal: exact swap ties everywhere; each block is a single
    // bin of 100 (f1 = 0, f2 = 0, f3 = 0 give the middle bins).
    let flat: Vec<Point> = (0..20)
        .flat_map(|i| (0..20).map(move |j| [i as f32 * 0.002, j as f32 * 0.002, 0.8]))
        .collect();
    let d = describe(&Cloud::from_points(flat), &FpfhParams::new(0.01)).unwrap();
    assert_eq!(d.valid_count(), 400);
    for v in &d.values {
        for b in 0..3 {
            assert!((v[b * 11 + 5] - 100.0).abs() < 1e-3, "{v:?}");
        }
    }
    // Normals that do not match the cloud are refused.
    let bad = Normals {
        normal: vec![[0.0, 0.0, 1.0]; 2],
        curvature: None,
        valid: vec![true; 2],
    };
    assert!(matches!(
        fpfh(&one, &bad, 0.01, FpfhVariant::Pcl),
        Err(Error::NormalsMismatch { .. })
    ));
}

#[test]
fn organized_normals_are_close_to_pca_on_a_synthetic_scan() {
    // A sphere of radius 0.1 m at 0.8 m seen by a 320×240 pinhole camera.
    let (w, h, f) = (320usize, 240usize, 300.0f32);
    let mut pts = vec![[f32::NAN; 3]; w * h];
    for r in 0..h {
        for c in 0..w {
            let d = [(c as f32 - 160.0) / f, (r as f32 - 120.0) / f, 1.0];
            // Ray-sphere intersection, centre (0, 0, 0.8).
            let dd = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
            let b = d[2] * 0.8;
            let disc = b * b - dd * (0.64 - 0.01);
            if disc > 0.0 {
                let t = (b - disc.sqrt()) / dd;
                pts[r * w + c] = [d[0] * t, d[1] * t, d[2] * t];
            }
        }
    }
    let cloud = Cloud::organized(w, h, pts);
    let fast = organized_normals(&cloud, &OrganizedParams::default()).unwrap();
    let pca = estimate_normals(&cloud, &NormalParams::radius(0.01)).unwrap();
    let mut angles = Vec::new();
    for i in 0..w * h {
        if fast.valid[i] && pca.valid[i] {
            let (a, b) = (fast.normal[i], pca.normal[i]);
            let dot: f32 = (0..3).map(|k| a[k] * b[k]).sum();
            angles.push(dot.clamp(-1.0, 1.0).acos().to_degrees());
        }
    }
    angles.sort_by(f32::total_cmp);
    let med = angles[angles.len() / 2];
    eprintln!(
        "organized vs PCA on a sphere: {} points, median {med:.3} deg",
        angles.len()
    );
    assert!(angles.len() > 3000 && med < 1.0);
}
