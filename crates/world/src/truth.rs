//! Ground truth that goes with an observation: per-pixel labels live in the cloud (mOSD's
//! convention), everything else — camera, table, each object's category, instance and pose —
//! in a sidecar JSON document.

use std::path::{Path, PathBuf};

use gpsort_cloud::Cloud;
use rapier3d::math::Pose;

use crate::sensor::Intrinsics;
use crate::world::{Status, TableSpec};

/// A pose as translation and unit quaternion `[w, x, y, z]`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PoseTruth {
    /// Translation, metres.
    pub translation: [f32; 3],
    /// Rotation `[w, x, y, z]`.
    pub rotation_wxyz: [f32; 4],
}

impl PoseTruth {
    /// From a rapier/parry pose.
    pub fn from_pose(p: &Pose) -> Self {
        let q = p.rotation;
        PoseTruth {
            translation: p.translation.to_array(),
            rotation_wxyz: [q.w, q.x, q.y, q.z],
        }
    }
}

/// One object's ground truth at the time of an observation.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ObjectTruth {
    /// Object id in the world.
    pub id: u32,
    /// Its label in the cloud (20, 30, …).
    pub label: u32,
    /// Category.
    pub category: String,
    /// Instance id.
    pub instance: String,
    /// Where it is.
    pub status: Status,
    /// Pose in the world (table top is z = 0).
    pub pose_world: PoseTruth,
    /// Pose in the camera's optical frame (the cloud's frame).
    pub pose_camera: PoseTruth,
    /// Pixels whose ray hit it (before dropouts).
    pub hit_pixels: usize,
    /// Valid points labelled with it.
    pub valid_points: usize,
}

/// Everything known about an observation besides its pixels.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GroundTruth {
    /// The world's seed.
    pub seed: u64,
    /// The sensor-noise seed of this frame.
    pub noise_seed: u64,
    /// Camera intrinsics.
    pub intrinsics: Intrinsics,
    /// World-from-camera pose.
    pub camera_pose: PoseTruth,
    /// The table.
    pub table: TableSpec,
    /// Every object of the world (those not on the table have no pixels).
    pub objects: Vec<ObjectTruth>,
}

/// What the sensor returned, and the truth about it.
#[derive(Clone, Debug)]
pub struct Observation {
    /// Organized cloud in the camera frame: NaN where invalid, rgb, labels (table 1, clutter
    /// 2, objects 20, 30, …, 0 for invalid pixels).
    pub cloud: Cloud,
    /// Sidecar truth.
    pub truth: GroundTruth,
}

impl Observation {
    /// The centroid (camera frame) of the visible points of each object in view, by object id:
    /// where a robot or a person who sees the table would say each object is.
    pub fn object_centroids(&self) -> std::collections::HashMap<u32, [f32; 3]> {
        let mut sums: std::collections::HashMap<u32, ([f64; 3], f64)> = Default::default();
        if let Some(labels) = self.cloud.labels() {
            for (i, p) in self.cloud.valid_points() {
                if let Some(id) = crate::world::object_of_label(labels[i]) {
                    let e = sums.entry(id).or_default();
                    for k in 0..3 {
                        e.0[k] += f64::from(p[k]);
                    }
                    e.1 += 1.0;
                }
            }
        }
        sums.into_iter()
            .map(|(id, (s, n))| (id, s.map(|v| (v / n) as f32)))
            .collect()
    }
}

/// A file could not be written.
#[derive(Debug, thiserror::Error)]
#[error("{path}: {source}")]
pub struct WriteError {
    /// The file.
    pub path: PathBuf,
    /// What failed.
    pub source: std::io::Error,
}

/// Write `bytes` to `path` atomically ([`gpsort_atomic::write`]).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), WriteError> {
    let err = |source| WriteError {
        path: path.to_owned(),
        source,
    };
    gpsort_atomic::write(path, bytes).map_err(err)
}

impl GroundTruth {
    /// Write as pretty JSON, atomically.
    pub fn write_json(&self, path: &Path) -> Result<(), WriteError> {
        let text = serde_json::to_vec_pretty(self).map_err(|e| WriteError {
            path: path.to_owned(),
            source: std::io::Error::other(e),
        })?;
        write_atomic(path, &text)
    }

    /// The truth of the object with `label`, if any.
    pub fn by_label(&self, label: u32) -> Option<&ObjectTruth> {
        self.objects.iter().find(|o| o.label == label)
    }
}
