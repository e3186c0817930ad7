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

use gpsort_cloud::Cloud;
use gpsort_features::shape::Plane;
use gpsort_sort::perception::BoxError;
use gpsort_world::capture::SensorVariety;
use gpsort_world::{Camera, NoiseModel, ObjectModel, World};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::pipeline::{DescribeError, Describer, RowsAndShape};
use crate::sim::object_votes;
use crate::study::{Condition, MIN_OBJECT_POINTS, scene};
use crate::training::{DescriptorSpec, ViewDescriptors};

/// Share of a segment's points that must be of one world object for it to be that object's view.
pub const MIN_PURITY: f64 = 0.9;

/// Share of an object's visible points its segment must hold (less is a piece of it).
pub const MIN_COVER: f64 = 0.6;

/// View numbers of heap views start here (apart from the turntable's `0..`), then count up
/// per instance.
pub const FIRST_VIEW: usize = 10_000;

/// The camera distances to the table centre heap scenes are seen from, metres (the default
/// camera, placed as in the mOSD recordings, is 0.59 m / sin 40° ≈ 0.92 m from it).
const DISTANCE: [f32; 2] = [0.7, 1.4];

/// The camera's nominal elevation over the table, degrees (jittered by the sensor variety).
const ELEVATION_DEG: f32 = 40.0;

/// How many segments the heaps gave and kept, for the study's log.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct HeapCount {
    /// Scenes built.
    pub scenes: usize,
    /// Segments big enough to describe.
    pub segments: usize,
    /// Of those, the ones kept as an object's view.
    pub kept: usize,
}

/// The views of the training instances `objects` in the scenes of `condition` seeded `seeds`
/// (the study's [`crate::study::HEAP_STREAM`]), each seen by one camera ([`camera_of`]),
/// segmented with the default parameters and its whole objects described with `spec`.
/// `on_scene` is called after each scene.
pub fn heap_views(
    condition: &Condition,
    objects: &[Arc<ObjectModel>],
    spec: &DescriptorSpec,
    variety: Option<&SensorVariety>,
    seeds: &[u64],
    mut on_scene: impl FnMut(),
) -> Result<(Vec<ViewDescriptors>, HeapCount), BoxError> {
    let mut out: Vec<ViewDescriptors> = Vec::new();
    let mut count = HeapCount::default();
    for &seed in seeds {
        let world = scene(condition, objects, seed)?;
        let (camera, noise, sensor) = camera_of(&world, variety, seed);
        let obs = world.observe_with(&camera, &noise, seed);
        let labels = obs.cloud.labels().map(<[u32]>::to_vec).unwrap_or_default();
        // What the camera saw of each object, by world id (the truth's objects are in id order).
        let visible: Vec<usize> = obs.truth.objects.iter().map(|o| o.valid_points).collect();
        debug_assert!(
            obs.truth
                .objects
                .iter()
                .enumerate()
                .all(|(i, o)| o.id as usize == i)
        );
        let mut cloud = obs.cloud;
        cloud.clear_labels();
        count.scenes += 1;
        let seg = match gpsort_segment::segment(&cloud, &gpsort_segment::Params::default()) {
            Ok(seg) => seg,
            // A camera that sees no table top gives no views.
            Err(gpsort_segment::Error::NoValidPoints { .. }) => {
                on_scene();
                continue;
            }
            Err(e) => return Err(format!("heap scene {seed}: {e}").into()),
        };
        let table = Plane::new(seg.table.plane.normal, seg.table.plane.d);
        let whole =
            |o: &&gpsort_segment::Object| !o.fragment && o.indices.len() >= MIN_OBJECT_POINTS;
        for obj in seg.objects.iter().filter(whole) {
            count.segments += 1;
            let Some(id) = sole_object(&obj.indices, &labels, &visible) else {
                continue;
            };
            let model = &world.objects()[id as usize].model;
            let view = cloud.select(obj.indices.clone()).cloud;
            let Some((rows, shape)) =
                describe(&view, &table, spec).map_err(|e| format!("heap scene {seed}: {e}"))?
            else {
                continue;
            };
            let number = FIRST_VIEW + out.iter().filter(|v| v.instance == model.instance).count();
            out.push(ViewDescriptors {
                category: model.category.clone(),
                instance: model.instance.clone(),
                view: number,
                points: view.valid_count(),
                rows,
                shape,
                sensor,
                heap: true,
            });
            count.kept += 1;
        }
        on_scene();
    }
    Ok((out, count))
}

/// The camera a heap scene seeded `seed` is seen by: drawn from `variety` as the training
/// capture draws its sensors (kind, noise, resolution, elevation jitter) but from any side of
/// the table and at [`DISTANCE`] from its centre; without a variety, the scene's own sensor
/// from the default place.
fn camera_of(
    world: &World,
    variety: Option<&SensorVariety>,
    seed: u64,
) -> (Camera, NoiseModel, Option<&'static str>) {
    let Some(v) = variety else {
        return (world.default_camera(), world.spec().noise, None);
    };
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x4ea9_5eed);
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

/// A segment's descriptor rows and shape above `table` ([`Describer::rows_and_shape`]);
/// `None` for a view too thin to give descriptors.
fn describe(
    view: &Cloud,
    table: &Plane,
    spec: &DescriptorSpec,
) -> Result<Option<RowsAndShape>, DescribeError> {
    match Describer::rows_and_shape(view, table, spec) {
        Ok(described) => Ok(Some(described)),
        Err(DescribeError::NoDescriptors(_)) => Ok(None),
        Err(e) => Err(e),
    }
}

/// The world object a segment is a whole view of: the one holding at least [`MIN_PURITY`] of
/// its points, the segment holding at least [`MIN_COVER`] of the object's visible points.
fn sole_object(indices: &[u32], labels: &[u32], visible: &[usize]) -> Option<u32> {
    let &(id, n) = object_votes(indices, labels).first()?;
    let seen = *visible.get(id as usize)?;
    let pure = n as f64 >= MIN_PURITY * indices.len() as f64;
    let whole = n as f64 >= MIN_COVER * seen as f64;
    (pure && whole).then_some(id)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::study::{CONDITIONS, StudyConfig, classes, object_set};
    use gpsort_world::object_of_label;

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
                &crate::study::stream_seeds(7, crate::study::HEAP_STREAM, 2),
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
            assert!(v.sensor.is_some() && v.heap);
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

    /// What a heap view's cover is measured against: the truth's valid points of each object,
    /// in id order, are the valid pixels labelled with it.
    #[test]
    fn the_truth_counts_each_objects_valid_points_in_id_order() {
        let set = object_set(&StudyConfig::new(true, 7, None)).unwrap();
        let world = scene(&CONDITIONS[1], &set.known, 3).unwrap();
        let obs = world.observe_with(&world.default_camera(), &world.spec().noise, 3);
        let labels = obs.cloud.labels().unwrap();
        for (i, o) in obs.truth.objects.iter().enumerate() {
            assert_eq!(o.id as usize, i);
            let counted = (0..labels.len())
                .filter(|&p| obs.cloud.is_valid(p) && object_of_label(labels[p]) == Some(o.id))
                .count();
            assert_eq!(o.valid_points, counted, "object {i}");
        }
        assert!(obs.truth.objects.iter().any(|o| o.valid_points > 0));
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
