//! The paper's training capture in simulation: each object alone on the table, turned in 20°
//! steps (18 views per camera elevation), each view cut to the object's points with the
//! ground-truth labels; optionally the same object dropped and come to rest lying or upside
//! down, turned in coarser steps ([`RestingViews`]); and the split of instances into known
//! and unknown.

use std::collections::BTreeMap;
use std::sync::Arc;

use gpsort_cloud::Cloud;
use rand::seq::SliceRandom;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::model::ObjectModel;
use crate::sensor::{Camera, Intrinsics, NoiseModel};
use crate::world::{Arrangement, SceneError, SceneSpec, TableSpec, World};
use rapier3d::math::Rotation as Quat;

/// How views are taken.
#[derive(Clone, Debug, PartialEq)]
pub struct CaptureSpec {
    /// Camera elevations above the table, degrees.
    pub elevations_deg: Vec<f32>,
    /// Turntable step, degrees (20 gives the paper's 18 views per elevation).
    pub yaw_step_deg: f32,
    /// Camera distance from the object's centre, metres.
    pub distance: f32,
    /// Sensor intrinsics.
    pub intrinsics: Intrinsics,
    /// Sensor error model.
    pub noise: NoiseModel,
    /// Draw the sensor, its distance, elevation and resolution afresh for every view
    /// ([`SensorVariety`]) instead of the fixed `noise`, `distance` and `intrinsics`.
    pub variety: Option<SensorVariety>,
    /// Views of the object lying as it came to rest after a drop, after the upright ones
    /// (`None`: upright only, the paper's capture).
    pub resting: Option<RestingViews>,
}

/// Views of an object that is not upright: on a real table bottles and boxes lie on their
/// side and mugs and bowls stand upside down, and a turntable of upright views never shows
/// them. Each drop tilts the object (on its side, or upside down, turned about its own axis
/// by a seeded angle), lets physics bring it to rest — a pose that cannot stand falls to one
/// that can — and turns the table under it.
#[derive(Clone, Debug, PartialEq)]
pub struct RestingViews {
    /// Drops per object.
    pub drops: usize,
    /// Whether every other drop starts upside down (else all start on their side).
    pub upside_down: bool,
    /// Turntable step around each resting pose, degrees.
    pub yaw_step_deg: f32,
    /// Camera elevation of these views, degrees (jittered as the upright ones are).
    pub elevation_deg: f32,
}

impl RestingViews {
    /// Turntable step around each resting pose of gpsort's captures, degrees: four views per
    /// drop (a lying object's sides differ less with yaw than an upright one's do to the camera).
    pub const YAW_STEP_DEG: f32 = 90.0;

    /// `drops` drops, every other one upside down, turned in [`RestingViews::YAW_STEP_DEG`]
    /// steps and seen from the mean of the upright turntable's `elevations_deg` (jittered per
    /// view as those are).
    pub fn among(drops: usize, elevations_deg: &[f32]) -> RestingViews {
        RestingViews {
            drops,
            upside_down: true,
            yaw_step_deg: Self::YAW_STEP_DEG,
            elevation_deg: elevations_deg.iter().sum::<f32>() / elevations_deg.len().max(1) as f32,
        }
    }

    /// Turntable yaws around a resting pose, degrees.
    pub fn yaws_deg(&self) -> Vec<f32> {
        turntable(self.yaw_step_deg)
    }

    /// The rotation of drop `k` before it falls: the object turned about its own axis by
    /// `roll`, then tipped onto its side (or, odd `k` with [`RestingViews::upside_down`],
    /// upside down), a little off square so that it does not start balanced.
    fn tilt(&self, k: usize, roll: f32, wobble: f32) -> Quat {
        let tip = if self.upside_down && k % 2 == 1 {
            std::f32::consts::PI
        } else {
            std::f32::consts::FRAC_PI_2
        };
        Quat::from_rotation_x(tip + wobble) * Quat::from_rotation_z(roll)
    }
}

/// `360 / step` evenly spaced yaws, degrees.
fn turntable(step_deg: f32) -> Vec<f32> {
    let n = (360.0 / step_deg.max(1.0)).round().max(1.0) as usize;
    (0..n).map(|k| k as f32 * 360.0 / n as f32).collect()
}

/// What a simulator cannot know about the user's camera, drawn per view: the sensor kind
/// (structured light, active stereo, time of flight) with its error magnitudes jittered, the
/// distance, the elevation around each nominal one, the resolution and focal length, and a
/// calibration scale error. Training across them keeps the descriptors from fitting one
/// simulated sensor (see `docs/world.md`).
#[derive(Clone, Debug, PartialEq)]
pub struct SensorVariety {
    /// Camera distance range, metres (drawn log-uniformly).
    pub distance: [f32; 2],
    /// Elevation jitter around each nominal elevation, ± degrees.
    pub elevation_jitter_deg: f32,
    /// Factor range applied to the axial noise of the drawn sensor.
    pub noise_scale: [f32; 2],
    /// Largest calibration scale error, ± (fraction of depth).
    pub scale_error: f32,
    /// Share of views taken at quarter resolution (320 × 240, half the focal length).
    pub low_resolution: f32,
}

impl Default for SensorVariety {
    /// 0.45–2 m, ±12°, noise ×0.7–2, ±1 % scale, a fifth of the views at QVGA.
    fn default() -> Self {
        SensorVariety {
            distance: [0.45, 2.0],
            elevation_jitter_deg: 12.0,
            noise_scale: [0.7, 2.0],
            scale_error: 0.01,
            low_resolution: 0.2,
        }
    }
}

/// One view's camera setting, as [`SensorVariety::draw`] makes it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SensorDraw {
    /// Which kind of sensor was drawn (`"kinect"`, `"stereo"`, `"tof"`); `None` for the
    /// capture's one fixed sensor.
    pub sensor: Option<&'static str>,
    /// Error model.
    pub noise: NoiseModel,
    /// Intrinsics.
    pub intrinsics: Intrinsics,
    /// Distance to the object's centre, metres.
    pub distance: f32,
    /// Elevation, degrees.
    pub elevation_deg: f32,
}

impl SensorVariety {
    /// The setting of one view at nominal elevation `elevation_deg`.
    pub fn draw<R: rand::RngExt>(&self, rng: &mut R, elevation_deg: f32) -> SensorDraw {
        let (sensor, mut noise) = match rng.random_range(0..3u32) {
            0 => ("kinect", NoiseModel::kinect()),
            1 => ("stereo", NoiseModel::stereo()),
            _ => ("tof", NoiseModel::tof()),
        };
        let f = rng.random_range(self.noise_scale[0]..=self.noise_scale[1]);
        noise.axial = [noise.axial[0] * f, noise.axial[1] * f, noise.axial[2]];
        noise.edge_dropout = (noise.edge_dropout * rng.random_range(0.5..=2.0f32)).min(0.9);
        noise.scale_error = rng.random_range(-self.scale_error..=self.scale_error);
        let [lo, hi] = self.distance;
        let distance = (lo.ln() + rng.random::<f32>() * (hi / lo).ln()).exp();
        // Close views need a sensor that can see that near.
        noise.range[0] = noise.range[0].min(distance * 0.6);
        let j = self.elevation_jitter_deg;
        let elevation_deg = (elevation_deg + rng.random_range(-j..=j)).clamp(5.0, 80.0);
        let mut intrinsics = Intrinsics::default();
        let focal = rng.random_range(0.9..=1.1f32);
        intrinsics.fx *= focal;
        intrinsics.fy *= focal;
        if rng.random::<f32>() < self.low_resolution {
            intrinsics = Intrinsics {
                width: 320,
                height: 240,
                fx: intrinsics.fx / 2.0,
                fy: intrinsics.fy / 2.0,
                cx: 159.5,
                cy: 119.5,
            };
        }
        SensorDraw {
            sensor: Some(sensor),
            noise,
            intrinsics,
            distance,
            elevation_deg,
        }
    }
}

impl Default for CaptureSpec {
    fn default() -> Self {
        CaptureSpec {
            elevations_deg: vec![30.0],
            yaw_step_deg: 20.0,
            distance: 0.9,
            intrinsics: Intrinsics::default(),
            noise: NoiseModel::kinect(),
            variety: None,
            resting: None,
        }
    }
}

impl CaptureSpec {
    /// Turntable yaws, degrees.
    pub fn yaws_deg(&self) -> Vec<f32> {
        turntable(self.yaw_step_deg)
    }

    /// Views per object (at most: a drop whose object leaves the table gives none).
    pub fn views_per_object(&self) -> usize {
        self.yaws_deg().len() * self.elevations_deg.len()
            + self
                .resting
                .as_ref()
                .map_or(0, |r| r.drops * r.yaws_deg().len())
    }
}

/// One captured view of one object.
#[derive(Clone, Debug)]
pub struct CapturedView {
    /// View number within the object, elevation-major.
    pub view: usize,
    /// Turntable yaw, degrees.
    pub yaw_deg: f32,
    /// Camera elevation, degrees.
    pub elevation_deg: f32,
    /// The object's points (unorganized, camera frame), with rgb and labels.
    pub cloud: Cloud,
    /// The table top in the camera frame: unit normal `n` pointing up and offset `d`, so that
    /// `n · p + d` is a point's height above the table.
    pub table_plane: ([f32; 3], f32),
    /// The kind of sensor drawn for the view ([`SensorDraw::sensor`]).
    pub sensor: Option<&'static str>,
    /// The drop the object lies as ([`RestingViews`]); `None` when it stands upright.
    pub drop: Option<usize>,
}

/// Capture every view of `model` alone on the table, calling `sink` with each view as it is
/// made (so a caller can write and drop it): the upright turntable, then the resting poses of
/// [`CaptureSpec::resting`]. Deterministic for a seed.
pub fn capture(
    model: Arc<ObjectModel>,
    spec: &CaptureSpec,
    seed: u64,
    mut sink: impl FnMut(CapturedView),
) -> Result<(), SceneError> {
    let scene = SceneSpec {
        objects: 1,
        arrangement: Arrangement::Uncluttered,
        edge_clutter: false,
        table: TableSpec::default(),
        noise: spec.noise,
        gap: 0.02,
    };
    let height = model.height();
    let (mut world, _) = World::with_models(scene, vec![model], seed)?;
    let mut shooter = Shooter {
        spec,
        seed,
        view: 0,
    };
    let spec_err = |e: crate::world::ActionError| SceneError::Spec(e.to_string());
    for &elev in &spec.elevations_deg {
        for yaw in spec.yaws_deg() {
            world
                .place_upright(0, 0.0, 0.0, yaw.to_radians())
                .map_err(spec_err)?;
            let centre = [0.0, 0.0, height / 2.0];
            sink(shooter.shoot(&world, centre, yaw, elev, None));
        }
    }
    let Some(resting) = &spec.resting else {
        return Ok(());
    };
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x0d60_9ed0);
    for k in 0..resting.drops {
        let roll = rng.random_range(0.0..std::f32::consts::TAU);
        let wobble = rng.random_range(-0.15..0.15f32);
        world
            .drop_at(0, 0.0, 0.0, resting.tilt(k, roll, wobble))
            .map_err(spec_err)?;
        let object = &world.objects()[0];
        if object.status != crate::world::Status::OnTable {
            // It rolled off the table: no views of this drop, nor of later ones.
            break;
        }
        let rest = object.pose;
        for yaw in resting.yaws_deg() {
            world
                .turn_from(0, rest, yaw.to_radians())
                .map_err(spec_err)?;
            let centre = world.objects()[0].hull_centre();
            sink(shooter.shoot(&world, centre, yaw, resting.elevation_deg, Some(k)));
        }
    }
    Ok(())
}

/// Takes the numbered views of one capture: the sensor drawn per view, the camera orbiting
/// the object's centre, the object's points cut out by their labels.
struct Shooter<'a> {
    spec: &'a CaptureSpec,
    seed: u64,
    view: usize,
}

impl Shooter<'_> {
    fn shoot(
        &mut self,
        world: &World,
        centre: [f32; 3],
        yaw: f32,
        elev: f32,
        drop: Option<usize>,
    ) -> CapturedView {
        let spec = self.spec;
        let noise_seed = self.seed.wrapping_mul(7919).wrapping_add(self.view as u64);
        let draw = match &spec.variety {
            Some(v) => v.draw(
                &mut ChaCha8Rng::seed_from_u64(noise_seed ^ 0x5e25_0a11),
                elev,
            ),
            None => SensorDraw {
                sensor: None,
                noise: spec.noise,
                intrinsics: spec.intrinsics,
                distance: spec.distance,
                elevation_deg: elev,
            },
        };
        let object = &world.objects()[0];
        let cam = Camera::orbit(
            draw.intrinsics,
            centre,
            draw.distance,
            draw.elevation_deg.to_radians(),
            0.0,
        );
        let obs = world.observe_with(&cam, &draw.noise, noise_seed);
        let label = object.label();
        let idx: Vec<u32> = obs
            .cloud
            .labels()
            .unwrap_or(&[])
            .iter()
            .enumerate()
            .filter(|(i, l)| **l == label && obs.cloud.is_valid(*i))
            .map(|(i, _)| i as u32)
            .collect();
        let view = CapturedView {
            view: self.view,
            yaw_deg: yaw,
            elevation_deg: draw.elevation_deg,
            cloud: obs.cloud.select(idx).cloud,
            table_plane: table_plane_in(&cam),
            sensor: draw.sensor,
            drop,
        };
        self.view += 1;
        view
    }
}

/// The table top (world z = 0, up = +z) in `camera`'s frame: a camera point `p` is at world
/// height `e_z · (R p + t)`, so the plane's normal is `Rᵀ e_z` and its offset `t_z`.
fn table_plane_in(camera: &Camera) -> ([f32; 3], f32) {
    let n = camera.pose.rotation.inverse() * rapier3d::math::Vec3::Z;
    (n.to_array(), camera.pose.translation.z)
}

/// Whether an instance is seen in training.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Split {
    /// In the training set.
    Known,
    /// Held out: an unseen instance of a known category.
    Unknown,
}

/// Split instances per category: a seeded shuffle, the first `round(fraction · n)` of each
/// category unknown, but always at least one known instance per category (and one unknown
/// when the category has two or more and `fraction > 0`).
pub fn split_instances(
    instances: &[(String, String)],
    unknown_fraction: f32,
    seed: u64,
) -> BTreeMap<String, Split> {
    let mut by_cat: BTreeMap<&str, Vec<&str>> = BTreeMap::new();
    for (c, i) in instances {
        by_cat.entry(c.as_str()).or_default().push(i.as_str());
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out = BTreeMap::new();
    for (_, mut list) in by_cat {
        list.sort_unstable();
        list.dedup();
        list.shuffle(&mut rng);
        let n = list.len();
        let mut unknown = (unknown_fraction.clamp(0.0, 1.0) * n as f32).round() as usize;
        if unknown_fraction > 0.0 && n >= 2 {
            unknown = unknown.max(1);
        }
        unknown = unknown.min(n.saturating_sub(1));
        for (k, inst) in list.into_iter().enumerate() {
            let s = if k < unknown {
                Split::Unknown
            } else {
                Split::Known
            };
            out.insert(inst.to_string(), s);
        }
    }
    out
}

/// One row of a dataset index (`index.csv`).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct IndexRow {
    /// View file, relative to the index.
    pub file: String,
    /// Category.
    pub category: String,
    /// Instance id.
    pub instance: String,
    /// View number within the instance.
    pub view: usize,
    /// Turntable yaw, degrees.
    pub yaw_deg: f32,
    /// Camera elevation, degrees.
    pub elevation_deg: f32,
    /// Object points in the view.
    pub points: usize,
    /// Known or unknown instance.
    pub split: Split,
    /// The drop the object lies as ([`RestingViews`]); empty when it stands upright.
    pub drop: Option<usize>,
}

/// Write index rows as CSV with a header, atomically.
pub fn write_index(
    path: &std::path::Path,
    rows: &[IndexRow],
) -> Result<(), crate::truth::WriteError> {
    let err = |e: csv::Error| crate::truth::WriteError {
        path: path.to_owned(),
        source: std::io::Error::other(e),
    };
    let mut w = csv::Writer::from_writer(Vec::new());
    for r in rows {
        w.serialize(r).map_err(err)?;
    }
    let bytes = w.into_inner().map_err(|e| crate::truth::WriteError {
        path: path.to_owned(),
        source: std::io::Error::other(e.to_string()),
    })?;
    crate::truth::write_atomic(path, &bytes)
}

/// Why a dataset could not be written.
#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    /// An object could not be captured.
    #[error("capturing {instance}: {source}")]
    Capture {
        /// The object.
        instance: String,
        /// Why.
        source: SceneError,
    },
    /// A view, a directory or the index could not be written.
    #[error(transparent)]
    Write(#[from] crate::truth::WriteError),
    /// A view could not be written as PCD.
    #[error(transparent)]
    Pcd(#[from] gpsort_cloud::io::Error),
}

/// Capture every view of every model and write a dataset under `out`: one binary PCD per view
/// (`<category>/<instance>/view_NNN.pcd`, the instance's slashes made underscores) and
/// `index.csv`, a row per view with its split ([`split_instances`] with `unknown_fraction`).
/// Object `k` is captured with seed `seed + k`; `on_view` is called after each view (for
/// progress). Returns the index rows.
pub fn write_dataset(
    models: &[Arc<ObjectModel>],
    spec: &CaptureSpec,
    unknown_fraction: f32,
    seed: u64,
    out: &std::path::Path,
    mut on_view: impl FnMut(),
) -> Result<Vec<IndexRow>, DatasetError> {
    let pairs: Vec<(String, String)> = models
        .iter()
        .map(|m| (m.category.clone(), m.instance.clone()))
        .collect();
    let split = split_instances(&pairs, unknown_fraction, seed);
    let mut rows = Vec::new();
    for (k, model) in models.iter().enumerate() {
        let rel_dir = std::path::PathBuf::from(&model.category)
            .join(model.instance.replace(['/', '\\'], "_"));
        let dir = out.join(&rel_dir);
        std::fs::create_dir_all(&dir).map_err(|source| crate::truth::WriteError {
            path: dir.clone(),
            source,
        })?;
        let mut failure = None;
        capture(model.clone(), spec, seed.wrapping_add(k as u64), |view| {
            if failure.is_some() {
                return;
            }
            let name = format!("view_{:03}.pcd", view.view);
            let path = dir.join(&name);
            if let Err(e) = gpsort_cloud::io::write_pcd(
                &path,
                &view.cloud,
                gpsort_cloud::io::PcdEncoding::Binary,
            ) {
                failure = Some(e);
                return;
            }
            rows.push(IndexRow {
                file: rel_dir.join(&name).to_string_lossy().into_owned(),
                category: model.category.clone(),
                instance: model.instance.clone(),
                view: view.view,
                yaw_deg: view.yaw_deg,
                elevation_deg: view.elevation_deg,
                points: view.cloud.valid_count(),
                split: split[&model.instance],
                drop: view.drop,
            });
            on_view();
        })
        .map_err(|source| DatasetError::Capture {
            instance: model.instance.clone(),
            source,
        })?;
        if let Some(e) = failure {
            return Err(e.into());
        }
    }
    write_index(&out.join("index.csv"), &rows)?;
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_dataset_holds_a_pcd_per_view_and_an_index_that_lists_them() {
        let models: Vec<Arc<ObjectModel>> = [crate::Category::Mug, crate::Category::Bowl]
            .iter()
            .flat_map(|&c| {
                (0..2).map(move |s| Arc::new(crate::procedural::generate(c, s).unwrap()))
            })
            .collect();
        let spec = CaptureSpec {
            yaw_step_deg: 180.0,
            ..CaptureSpec::default()
        };
        let dir = tempfile::tempdir().unwrap();
        let mut views = 0;
        let rows = write_dataset(&models, &spec, 0.5, 3, dir.path(), || views += 1).unwrap();
        assert_eq!((rows.len(), views), (4 * 2, 8));
        for r in &rows {
            let cloud = gpsort_cloud::io::read(&dir.path().join(&r.file)).unwrap();
            assert_eq!(cloud.valid_count(), r.points);
        }
        // One known and one unknown instance per category.
        let unknown = rows.iter().filter(|r| r.split == Split::Unknown).count();
        assert_eq!(unknown, 4);
        let index = std::fs::read_to_string(dir.path().join("index.csv")).unwrap();
        assert_eq!(index.lines().count(), 1 + rows.len());
    }

    #[test]
    fn split_keeps_a_known_instance_per_category_and_is_seeded() {
        let inst: Vec<(String, String)> = [("a", 5), ("b", 1), ("c", 2)]
            .iter()
            .flat_map(|(c, n)| (0..*n).map(move |k| (c.to_string(), format!("{c}{k}"))))
            .collect();
        let s = split_instances(&inst, 0.4, 7);
        let count = |c: &str, want: Split| {
            s.iter()
                .filter(|(k, v)| k.starts_with(c) && **v == want)
                .count()
        };
        assert_eq!(count("a", Split::Unknown), 2);
        assert_eq!(count("b", Split::Unknown), 0);
        assert_eq!(count("c", Split::Unknown), 1);
        assert_eq!(s, split_instances(&inst, 0.4, 7));
        let differs = (0..20).any(|seed| split_instances(&inst, 0.4, seed) != s);
        assert!(differs, "the seed must matter");
    }

    #[test]
    fn yaw_steps_of_twenty_degrees_give_eighteen_views() {
        let spec = CaptureSpec {
            elevations_deg: vec![20.0, 45.0],
            ..Default::default()
        };
        assert_eq!(spec.yaws_deg().len(), 18);
        assert_eq!(spec.yaws_deg()[1], 20.0);
        assert_eq!(spec.views_per_object(), 36);
    }

    #[test]
    fn the_table_plane_puts_captured_points_between_the_table_and_the_object_top() {
        let model = Arc::new(crate::procedural::generate(crate::Category::MilkCarton, 3).unwrap());
        let top = model.height();
        let spec = CaptureSpec {
            elevations_deg: vec![30.0],
            ..Default::default()
        };
        let mut views = 0;
        capture(model, &spec, 5, |v| {
            let (n, _) = v.table_plane;
            assert!(((n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt() - 1.0).abs() < 1e-5);
            let h = heights(&v);
            // Sensor noise is millimetres at this range.
            assert!(h[0] > -0.01, "a point below the table: {}", h[0]);
            let high = h[(h.len() * 99) / 100];
            assert!(
                (high - top).abs() < 0.012,
                "top {high} vs model height {top}"
            );
            views += 1;
        })
        .unwrap();
        assert_eq!(views, 18);
    }

    /// Heights of a view's points above its table plane, sorted.
    fn heights(v: &CapturedView) -> Vec<f32> {
        let (n, d) = v.table_plane;
        let mut h: Vec<f32> = v
            .cloud
            .valid_points()
            .map(|(_, p)| n[0] * p[0] + n[1] * p[1] + n[2] * p[2] + d)
            .collect();
        h.sort_by(f32::total_cmp);
        h
    }

    #[test]
    fn a_bottle_dropped_comes_to_rest_lying_and_its_views_follow_the_upright_ones() {
        let model = Arc::new(crate::procedural::generate(crate::Category::Bottle, 4).unwrap());
        let tall = model.height();
        let spec = CaptureSpec {
            elevations_deg: vec![30.0],
            yaw_step_deg: 90.0,
            resting: Some(RestingViews {
                drops: 2,
                upside_down: true,
                yaw_step_deg: 120.0,
                elevation_deg: 35.0,
            }),
            ..Default::default()
        };
        assert_eq!(spec.views_per_object(), 4 + 2 * 3);
        let mut views = Vec::new();
        capture(model.clone(), &spec, 9, |v| views.push(v)).unwrap();
        assert_eq!(views.len(), 10);
        for (i, v) in views.iter().enumerate() {
            assert_eq!(v.view, i);
            assert_eq!(v.drop, if i < 4 { None } else { Some((i - 4) / 3) });
            let h = heights(v);
            assert!(h.len() > 200, "view {i}: {} points", h.len());
            // Robust ends, as the shape descriptor takes them: a lying object's silhouette
            // grazes the table, where the sensor's mixed pixels fall a centimetre either side.
            let low = h[h.len() / 100];
            assert!(low > -0.005, "view {i}: points below the table: {low}");
            let top = h[(h.len() * 99) / 100];
            if v.drop.is_none() {
                assert!((top - tall).abs() < 0.012, "upright top {top} vs {tall}");
            } else {
                // On its side (this bottle, stood on its cap, topples too; some stay standing
                // upside down): as high as it is wide.
                assert!(
                    top < 0.6 * tall,
                    "view {i} of a drop: top {top}, height {tall}"
                );
            }
        }
        // The same seed drops it the same way.
        let mut again = Vec::new();
        capture(model, &spec, 9, |v| again.push(v)).unwrap();
        for (a, b) in views.iter().zip(&again) {
            assert_eq!(heights(a), heights(b));
        }
    }
}
