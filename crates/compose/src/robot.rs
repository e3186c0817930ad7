//! A simulated robot's hands: an instruction of the live loop (an [`Action`] and the camera-frame
//! centroid of the object it means) carried out in a [`World`] with a [`Hand`], and the
//! outcome as the operator's [`Answer`]. What `gpsort robot-sim` does with each instruction that
//! reaches it over ROS 2; the loop's own simulated table ([`crate::sim::SimTable`]) resolves
//! objects by their pixels instead, as only a simulator can.

use std::collections::HashMap;

use gpsort_cloud::Point;
use gpsort_sort::live::{Action, Answer};
use gpsort_world::hand::{Landing, MoveOutcome, PickOutcome};
use gpsort_world::{Hand, World};

/// How far an instruction's centroid may lie from the centre of an object's visible points,
/// metres: further, and the robot finds nothing there.
pub const REACH: f32 = 0.08;

/// The bin the robot puts an object it was asked about (it cannot say what it is).
pub const ASKED_BIN: &str = "asked";

/// The object whose visible points (`centroids`: each object's, in the camera frame) are
/// centred nearest `at`, if within [`REACH`].
pub fn object_at(centroids: &HashMap<u32, Point>, at: Point) -> Option<u32> {
    let d2 = |p: &Point| (0..3).map(|k| (p[k] - at[k]).powi(2)).sum::<f32>();
    centroids
        .iter()
        .map(|(id, p)| (*id, d2(p)))
        .filter(|(_, d)| *d <= REACH * REACH)
        .min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)))
        .map(|(id, _)| id)
}

/// Bin names as the world's numbers: `bin 2` is 2, any other name a stable number from 100
/// in the order the names are first seen.
#[derive(Clone, Debug, Default)]
pub struct BinNumbers {
    named: Vec<String>,
}

impl BinNumbers {
    /// The number of bin `name`.
    pub fn of(&mut self, name: &str) -> u32 {
        if let Some(n) = name
            .strip_prefix("bin ")
            .and_then(|n| n.trim().parse().ok())
        {
            return n;
        }
        let i = self
            .named
            .iter()
            .position(|b| b == name)
            .unwrap_or_else(|| {
                self.named.push(name.to_string());
                self.named.len() - 1
            });
        100 + i as u32
    }
}

/// What carrying out one instruction did.
#[derive(Clone, Debug, PartialEq)]
pub struct Carried {
    /// The world's object the instruction was taken to mean (`None`: nothing there).
    pub object: Option<u32>,
    /// Its category.
    pub category: Option<String>,
    /// The bin it was put in or meant for (`None` for a move).
    pub bin: Option<String>,
    /// The answer for the operator's side of the loop.
    pub answer: Answer,
}

/// Carry out `action` on the object nearest `at` (camera frame; `centroids` as the camera
/// last saw the objects), its draws from `seed`. A bin or an ask is a pick (into the named
/// bin, or [`ASKED_BIN`]), a move a move to a clear spot; place and turn are for a person
/// teaching a category, and a robot answers that it could not.
pub fn carry_out(
    world: &mut World,
    hand: &Hand,
    centroids: &HashMap<u32, Point>,
    action: &Action,
    at: Point,
    seed: u64,
    bins: &mut BinNumbers,
) -> Carried {
    let object = object_at(centroids, at);
    let category = object.and_then(|t| world.object(t).map(|o| o.model.category.clone()));
    let bin = match action {
        Action::Bin { bin } => Some(bin.clone()),
        Action::Ask => Some(ASKED_BIN.to_string()),
        _ => None,
    };
    let answer = match (action, object) {
        (_, None) => Answer::NotWhatISee("nothing there".into()),
        (Action::Bin { .. } | Action::Ask, Some(t)) => {
            let n = bins.of(bin.as_deref().unwrap_or(ASKED_BIN));
            match world.pick_with(t, n, hand, seed) {
                Ok(PickOutcome::Picked { .. }) => Answer::Done,
                Ok(PickOutcome::Missed { .. }) => Answer::CouldNot("the grasp missed".into()),
                Ok(PickOutcome::Slipped { .. }) => {
                    Answer::CouldNot("it slipped out of the gripper".into())
                }
                Err(e) => Answer::CouldNot(e.to_string()),
            }
        }
        (Action::Move, Some(t)) => match world.move_with(t, hand, seed) {
            Ok(MoveOutcome::Placed { landing, .. }) => match landing {
                Landing::Upright => Answer::Done,
                Landing::Tilted => Answer::DoneFallen("it landed tilted".into()),
                Landing::Lying => Answer::DoneFallen("it landed on its side".into()),
            },
            Ok(MoveOutcome::NoSpace) => Answer::CouldNot("no free space".into()),
            Ok(MoveOutcome::Missed { .. }) => Answer::CouldNot("the grasp missed".into()),
            Ok(MoveOutcome::SlidOff) => Answer::CouldNot("dropped it off the table".into()),
            Err(e) => Answer::CouldNot(e.to_string()),
        },
        (Action::Place | Action::Turn { .. }, Some(_)) => {
            Answer::CouldNot("placing and turning are for a person teaching a category".into())
        }
    };
    Carried {
        object,
        category,
        bin,
        answer,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use gpsort_world::{Arrangement, Category, SceneSpec, procedural};
    use std::sync::Arc;

    fn table(objects: usize) -> (World, gpsort_world::Camera) {
        let models: Vec<_> = Category::ALL
            .iter()
            .map(|&c| Arc::new(procedural::generate(c, 7).unwrap()))
            .collect();
        let spec = SceneSpec {
            objects,
            arrangement: Arrangement::Uncluttered,
            ..SceneSpec::default()
        };
        let (world, _) = World::new(spec, &models, 1).unwrap();
        let camera = world.default_camera();
        (world, camera)
    }

    #[test]
    fn bins_are_numbered_by_name_and_stay_numbered() {
        let mut b = BinNumbers::default();
        assert_eq!(b.of("bin 2"), 2);
        assert_eq!(b.of("recycling"), 100);
        assert_eq!(b.of(ASKED_BIN), 101);
        assert_eq!(b.of("recycling"), 100);
    }

    #[test]
    fn an_object_is_binned_by_its_centroid_and_nothing_far_from_every_object_is_touched() {
        let (mut world, camera) = table(3);
        let seen = world.observe(&camera).object_centroids();
        let (&id, &at) = seen.iter().min_by_key(|(id, _)| **id).unwrap();
        let mut bins = BinNumbers::default();
        // Nothing 1 m away from every object.
        let far = [at[0] + 1.0, at[1], at[2]];
        let bin = Action::Bin {
            bin: "bin 1".into(),
        };
        let none = carry_out(&mut world, &Hand::Oracle, &seen, &bin, far, 1, &mut bins);
        assert!(matches!(none.answer, Answer::NotWhatISee(_)));
        assert_eq!((none.object, world.on_table().len()), (None, 3));
        // A centroid a few centimetres off still finds the object, and the oracle bins it.
        let near = [at[0] + 0.02, at[1], at[2]];
        let done = carry_out(&mut world, &Hand::Oracle, &seen, &bin, near, 1, &mut bins);
        assert_eq!(done.answer, Answer::Done);
        assert_eq!(done.object, Some(id));
        assert_eq!(done.bin.as_deref(), Some("bin 1"));
        assert_eq!(
            done.category,
            world.object(id).map(|o| o.model.category.clone())
        );
        assert!(!world.on_table().contains(&id));
        // Teaching actions are not a robot's.
        let (&other, &at2) = seen.iter().find(|(k, _)| **k != id).unwrap();
        let turn = carry_out(
            &mut world,
            &Hand::Oracle,
            &seen,
            &Action::Turn { degrees: 20.0 },
            at2,
            1,
            &mut bins,
        );
        assert!(matches!(turn.answer, Answer::CouldNot(_)));
        assert!(world.on_table().contains(&other));
    }
}
