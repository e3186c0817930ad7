//! Test helpers: the committed PCL reference files in `data/features/`.
#![allow(dead_code)]

use std::path::PathBuf;

use gpsort_cloud::{Cloud, Normals};

/// `data/features/` of the workspace.
pub fn data_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/features")
}

/// A cluster as the PCL harness wrote it: ASCII PCD with x y z and, when present,
/// normal_x normal_y normal_z curvature.
pub struct Reference {
    pub points: Vec<[f32; 3]>,
    pub normals: Vec<[f32; 3]>,
    pub curvature: Vec<f32>,
    pub fpfh: Vec<[f32; 33]>,
}

/// Read `<name>.pcd` and `<name>.fpfh` from `data/features/`.
pub fn reference(name: &str) -> Reference {
    let dir = data_dir();
    let text = std::fs::read_to_string(dir.join(format!("{name}.pcd"))).unwrap();
    let mut fields = Vec::new();
    let mut lines = text.lines();
    for line in lines.by_ref() {
        if let Some(f) = line.strip_prefix("FIELDS ") {
            fields = f.split_whitespace().map(str::to_string).collect();
        }
        if line.starts_with("DATA") {
            assert_eq!(line.trim(), "DATA ascii");
            break;
        }
    }
    let col = |n: &str| fields.iter().position(|f| f == n);
    let (mut points, mut normals, mut curvature) = (Vec::new(), Vec::new(), Vec::new());
    for line in lines {
        let v: Vec<f32> = line
            .split_whitespace()
            .map(|t| t.parse().unwrap())
            .collect();
        points.push([
            v[col("x").unwrap()],
            v[col("y").unwrap()],
            v[col("z").unwrap()],
        ]);
        if let Some(nx) = col("normal_x") {
            normals.push([v[nx], v[nx + 1], v[nx + 2]]);
            curvature.push(v[col("curvature").unwrap()]);
        }
    }
    let bytes = std::fs::read(dir.join(format!("{name}.fpfh"))).unwrap_or_default();
    let floats: Vec<f32> = bytes
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect();
    let fpfh = floats
        .chunks_exact(33)
        .map(|c| <[f32; 33]>::try_from(c).unwrap())
        .collect();
    Reference {
        points,
        normals,
        curvature,
        fpfh,
    }
}

impl Reference {
    /// The points as a cloud, with PCL's normals attached.
    pub fn cloud_with_normals(&self) -> Cloud {
        let mut c = Cloud::from_points(self.points.clone());
        c.set_normals(Normals {
            normal: self.normals.clone(),
            curvature: Some(self.curvature.clone()),
            valid: vec![true; self.points.len()],
        });
        c
    }
}

/// Agreement of two sets of histograms: (median relative L1, mean relative L1, fraction of
/// points with every bin within `tol`, worst absolute bin difference).
pub fn agreement(ours: &[[f32; 33]], theirs: &[[f32; 33]], tol: f32) -> (f64, f64, f64, f32) {
    assert_eq!(ours.len(), theirs.len());
    let mut rel: Vec<f64> = Vec::new();
    let mut within = 0usize;
    let mut worst = 0.0f32;
    for (a, b) in ours.iter().zip(theirs) {
        let l1: f64 = a.iter().zip(b).map(|(x, y)| (x - y).abs() as f64).sum();
        let norm: f64 = b.iter().map(|y| y.abs() as f64).sum();
        rel.push(if norm > 0.0 { l1 / norm } else { l1 });
        let m = a
            .iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f32::max);
        worst = worst.max(m);
        within += (m <= tol) as usize;
    }
    let mean = rel.iter().sum::<f64>() / rel.len() as f64;
    rel.sort_by(f64::total_cmp);
    (
        rel[rel.len() / 2],
        mean,
        within as f64 / ours.len() as f64,
        worst,
    )
}
