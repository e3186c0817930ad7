//! Training views cut from simulated heaps: the objects of cluttered scenes of the training
//! instances, segmented as a live frame is and described as seen — half hidden behind a
//! neighbour, lying on a long side, resting on another object, their tops or bottoms cut off.
//!
//! A turntable shows each object alone and whole; a real table shows it among others, and the
//! real cluttered frames are where the turntable-trained model called boxes "unknown" (their
//! codes far from every whole, upright training view; `docs/classify.md`). A heap view keeps
//! the label of the world object it shows only when the segment is that object — nearly all
//! of its points the object's ([`MIN_PURITY`]) and most of what the camera saw of the object
//! ([`MIN_COVER`]) — so that merged pairs and torn pieces teach nothing.
//!
//! It knows the world's truth only to label the views; the segmentation and the description
//! are the live pipeline's own.

use std::sync::Arc;

use gpsort_features::shape::{self, Plane};
use gpsort_sort::perception::BoxError;
use gpsort_world::capture::SensorVariety;
use gpsort_world::{Camera, ObjectModel, object_of_label};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::pipeline::{DescribeError, Describer};
use crate::study::{Condition, MIN_OBJECT_POINTS, scene};
use crate::training::{DescriptorSpec, ViewDescriptors};

/// Share of a segment's points that must be of one world object for it to be that object's view.
pub const MIN_PURITY: f64 = 0.9;

/// Share of an object's visible points its segment must hold (less is a piece of it).
pub const MIN_COVER: f64 = 0.6;

/// View numbers of heap views start here (apart from the turntable's `0..`), then count up
/// per instance.
pub const FIRST_VIEW: usize = 10_000;

/// The camera distances to the table centre heap scenes are seen from, metres (the mOSD
/// recordings' camera is 0.92 m from it; `docs/world.md`).
const DISTANCE: [f32; 2] = [0.7, 1.4];

/// The camera's nominal elevation over the table, degrees (jittered by the sensor variety).
const ELEVATION_DEG: f32 = 40.0;

/// Where the heap views came from, for the study's log.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct HeapCount {
    /// Scenes built.
    pub scenes: usize,
    /// Segments big enough to describe.
    pub segments: usize,
    /// Of those, the ones kept as an object's view.
    pub kept: usize,
}

/// The views of the training instances `objects` in `scenes` scenes of `condition` (seeds
/// `seed · 10000 + stream + s`), each seen by one camera drawn from `variety` (or the default
/// Kinect from the default place), segmented with the default parameters and described with
/// `spec`. `on_scene` is called after each scene.
pub fn heap_views(
    condition: &Condition,
    objects: &[Arc<ObjectModel>],
    spec: &DescriptorSpec,
    variety: Option<&SensorVariety>,
    (scenes, seed, stream): (usize, u64, u64),
    mut on_scene: impl FnMut(),
) -> Result<(Vec<ViewDescriptors>, HeapCount), BoxError> {
    let mut out: Vec<ViewDescriptors> = Vec::new();
    let mut count = HeapCount::default();
    for s in 0..scenes as u64 {
        let scene_seed = seed * 10_000 + stream + s;
        let world = scene(condition, objects, scene_seed)?;
        let mut rng = ChaCha8Rng::seed_from_u64(scene_seed ^ 0x4ea9_5eed);
        let (camera, noise, sensor) = match variety {
            Some(v) => {
                let v = SensorVariety {
                    distance: DISTANCE,
                    ..v.clone()
                };
                let draw = v.draw(&mut rng, ELEVATION_DEG);
                let azimuth = rng.random_range(0.0..std::f32::consts::TAU);
                let camera = Camera::orbit(
                    draw.intrinsics,
                    [0.0; 3],
                    draw.distance,
                    draw.elevation_deg.to_radians(),
                    azimuth,
                );
                (camera, draw.noise, draw.sensor)
            }
            None => (world.default_camera(), world.spec().noise, None),
        };
        let obs = world.observe_with(&camera, &noise, scene_seed);
        let labels = obs.cloud.labels().map(<[u32]>::to_vec).unwrap_or_default();
        let mut cloud = obs.cloud;
        cloud.clear_labels();
        count.scenes += 1;
        let seg = match gpsort_segment::segment(&cloud, &gpsort_segment::Params::default()) {
            Ok(seg) => seg,
            Err(gpsort_segment::Error::NoValidPoints { .. }) => {
                on_scene();
                continue;
            }
            Err(e) => return Err(format!("heap scene {scene_seed}: {e}").into()),
        };
        let visible = visible_points(&labels, &cloud);
        let table = Plane::new(seg.table.plane.normal, seg.table.plane.d);
        for obj in seg.objects.iter().filter(|o| !o.fragment) {
            if obj.indices.len() < MIN_OBJECT_POINTS {
                continue;
            }
            count.segments += 1;
            let Some(id) = sole_object(&obj.indices, &labels, &visible) else {
                continue;
            };
            let model = &world.objects()[id as usize].model;
            let view = cloud.select(obj.indices.clone()).cloud;
            let rows = match Describer::rows_of(&view, spec) {
                Ok(rows) => rows,
                Err(DescribeError::NoDescriptors(_)) => continue,
                Err(e) => return Err(format!("heap scene {scene_seed}: {e}").into()),
            };
            let shape = shape::describe_cloud(&view, &table)
                .map_err(|e| format!("heap scene {scene_seed}: {e}"))?;
            let number = FIRST_VIEW + out.iter().filter(|v| v.instance == model.instance).count();
            out.push(ViewDescriptors {
                category: model.category.clone(),
                instance: model.instance.clone(),
                view: number,
                points: view.valid_count(),
                rows,
                shape,
                sensor,
            });
            count.kept += 1;
        }
        on_scene();
    }
    Ok((out, count))
}

/// Valid points per world object id in the frame (index = id).
fn visible_points(labels: &[u32], cloud: &gpsort_cloud::Cloud) -> Vec<usize> {
    let mut visible = Vec::new();
    for (i, &l) in labels.iter().enumerate() {
        let Some(id) = object_of_label(l) else {
            continue;
        };
        if !cloud.is_valid(i) {
            continue;
        }
        let id = id as usize;
        if visible.len() <= id {
            visible.resize(id + 1, 0);
        }
        visible[id] += 1;
    }
    visible
}

/// The world object a segment is a whole view of: the one holding at least [`MIN_PURITY`] of
/// its points, the segment holding at least [`MIN_COVER`] of the object's visible points.
fn sole_object(indices: &[u32], labels: &[u32], visible: &[usize]) -> Option<u32> {
    let mut votes: Vec<(u32, usize)> = Vec::new();
    for &i in indices {
        let Some(id) = labels.get(i as usize).and_then(|&l| object_of_label(l)) else {
            continue;
        };
        match votes.iter_mut().find(|(k, _)| *k == id) {
            Some((_, n)) => *n += 1,
            None => votes.push((id, 1)),
        }
    }
    let &(id, n) = votes
        .iter()
        .max_by_key(|(id, n)| (*n, std::cmp::Reverse(*id)))?;
    let seen = *visible.get(id as usize)?;
    let pure = n as f64 >= MIN_PURITY * indices.len() as f64;
    let whole = n as f64 >= MIN_COVER * seen as f64;
    (pure && whole).then_some(id)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::study::{CONDITIONS, StudyConfig, classes, object_set};

    /// Two heaps of the quick study's instances, seen by drawn sensors: every kept view is of
    /// a training instance of a class, big enough, described, numbered apart from the
    /// turntable's and once per instance; and the same seed gives the same views.
    #[test]
    fn heap_views_are_whole_objects_of_training_instances_and_replay_from_their_seed() {
        let cfg = StudyConfig::new(true, 7, None);
        let set = object_set(&cfg).unwrap();
        let spec = cfg.descriptors();
        let variety = SensorVariety::default();
        let run = || {
            let mut scenes = 0;
            let out = heap_views(
                &CONDITIONS[1],
                &set.known,
                &spec,
                Some(&variety),
                (2, 7, 3_000),
                || scenes += 1,
            )
            .unwrap();
            assert_eq!(scenes, 2);
            out
        };
        let (views, count) = run();
        assert_eq!(count.scenes, 2);
        assert_eq!(count.kept, views.len());
        assert!(count.kept > 0 && count.kept <= count.segments, "{count:?}");
        assert!(
            count.segments <= 2 * CONDITIONS[1].objects + 10,
            "{count:?}"
        );
        let names = classes();
        let mut numbers = std::collections::HashSet::new();
        for v in &views {
            assert!(names.index(&v.category).is_some(), "{}", v.category);
            assert!(set.known.iter().any(|m| m.instance == v.instance));
            assert!(v.points >= MIN_OBJECT_POINTS);
            assert!(!v.rows.is_empty() && v.rows.len() % gpsort_features::FPFH_LEN == 0);
            assert!(
                v.shape[0] > 0.0 && v.shape[0] < 0.5,
                "height {}",
                v.shape[0]
            );
            assert!(v.sensor.is_some());
            assert!(v.view >= FIRST_VIEW);
            assert!(
                numbers.insert((v.instance.clone(), v.view)),
                "{} twice",
                v.view
            );
        }
        let (again, _) = run();
        assert_eq!(again.len(), views.len());
        for (a, b) in views.iter().zip(&again) {
            assert_eq!(
                (&a.instance, a.view, &a.rows, a.shape),
                (&b.instance, b.view, &b.rows, b.shape)
            );
        }
    }

    /// The label the world gives object `id` (mOSD's numbering: objects from 2).
    fn label(id: u32) -> u32 {
        let l = gpsort_cloud::mosd::object_label(id + 2);
        assert_eq!(object_of_label(l), Some(id));
        l
    }

    #[test]
    fn a_segment_is_an_objects_view_only_when_pure_and_most_of_it() {
        let (a, b) = (label(0), label(1));
        // Object 0: 10 visible points; object 1: 10.
        let mut labels = vec![a; 10];
        labels.extend(vec![b; 10]);
        let visible = [10usize, 10];
        // All of object 0: its view.
        assert_eq!(
            sole_object(&(0..10).collect::<Vec<_>>(), &labels, &visible),
            Some(0)
        );
        // Seven of its ten points: still most of it.
        assert_eq!(
            sole_object(&(0..7).collect::<Vec<_>>(), &labels, &visible),
            Some(0)
        );
        // Half of it: a piece.
        assert_eq!(
            sole_object(&(0..5).collect::<Vec<_>>(), &labels, &visible),
            None
        );
        // Both objects merged: not pure.
        assert_eq!(
            sole_object(&(0..20).collect::<Vec<_>>(), &labels, &visible),
            None
        );
        // Object 1 with one point of object 0 in ten: pure enough.
        let idx: Vec<u32> = (9..19).collect();
        assert_eq!(sole_object(&idx, &labels, &visible), Some(1));
        // Two of object 0 in ten: not.
        let idx: Vec<u32> = (8..18).collect();
        assert_eq!(sole_object(&idx, &labels, &visible), None);
    }
}
