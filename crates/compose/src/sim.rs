//! The simulated table top as the loop's [`Table`]: observations reach perception with the
//! ground truth stripped off, and actions are resolved to the world's objects through the
//! truth that perception never sees.
//!
//! Actions go through a [`Hand`]: the oracle (the default, the paper's study) does exactly what
//! it is told; the realistic hand misses grasps, drops objects and disturbs neighbours with the
//! probabilities of [`gpsort_world::HandModel`], and its outcomes become the loop's [`Reply`]s
//! (a missed or lost grasp is [`Reply::Failed`]: the object is still there, or gone from the
//! table, and the loop looks again).

use gpsort_cloud::Cloud;
use gpsort_world::{Camera, Hand, MoveOutcome, Observation, PickOutcome, World, object_of_label};

use gpsort_sort::perception::{BoxError, Detection};
use gpsort_sort::table::{Bin, ObjectKey, Reply, Request, Table};

/// Bin number the world records for the unknown bin.
pub const UNKNOWN_BIN: u32 = u32::MAX;

/// Spreads the steps of an episode over the hand's seeds for picks.
const PICK_STREAM: u64 = 0xD6E8_FEB8_6659_FD93;

/// A [`World`] seen through one camera, with its categories mapped to the classifier's classes.
pub struct SimTable {
    world: World,
    camera: Camera,
    classes: Vec<String>,
    last_labels: Vec<u32>,
    hand: Hand,
    hand_seed: u64,
    /// Keep every observation (cloud with truth) for pictures and replays.
    pub keep_observations: bool,
    /// The observations kept, in order.
    pub observations: Vec<Observation>,
}

impl SimTable {
    /// Wrap `world`, observed by `camera`; `classes` are the classifier's class names, which a
    /// model's category must equal to count as that class.
    pub fn new(world: World, camera: Camera, classes: Vec<String>) -> Self {
        SimTable {
            world,
            camera,
            classes,
            last_labels: Vec::new(),
            hand: Hand::Oracle,
            hand_seed: 0,
            keep_observations: false,
            observations: Vec::new(),
        }
    }

    /// Carry out actions with `hand`. A pick's draws come from `seed` and the step of the
    /// episode (pass the episode's seed: the episode then replays from its seed); a move's come
    /// from the seed the loop passes.
    pub fn with_hand(mut self, hand: Hand, seed: u64) -> Self {
        self.hand = hand;
        self.hand_seed = seed;
        self
    }

    /// The hand that carries out the actions.
    pub fn hand(&self) -> &Hand {
        &self.hand
    }

    /// The world, for inspection.
    pub fn world(&self) -> &World {
        &self.world
    }

    /// The camera.
    pub fn camera(&self) -> &Camera {
        &self.camera
    }
}

/// How many of `pixels` each world object holds by the frame's truth `labels` (one per
/// pixel), most first, ties to the lower id: what a segment is of.
pub(crate) fn object_votes(pixels: &[u32], labels: &[u32]) -> Vec<(u32, usize)> {
    let mut votes: Vec<(u32, usize)> = Vec::new();
    for &i in pixels {
        let Some(id) = labels.get(i as usize).and_then(|&l| object_of_label(l)) else {
            continue;
        };
        match votes.iter_mut().find(|(k, _)| *k == id) {
            Some((_, n)) => *n += 1,
            None => votes.push((id, 1)),
        }
    }
    votes.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
    votes
}

impl Table for SimTable {
    fn observe(&mut self) -> Result<Cloud, BoxError> {
        let obs = self.world.observe(&self.camera);
        let mut cloud = obs.cloud.clone();
        self.last_labels = cloud.labels().map(<[u32]>::to_vec).unwrap_or_default();
        cloud.clear_labels();
        if self.keep_observations {
            self.observations.push(obs);
        }
        Ok(cloud)
    }

    fn resolve(&self, detection: &Detection) -> Option<ObjectKey> {
        let on_table = self.world.on_table();
        object_votes(&detection.pixels, &self.last_labels)
            .into_iter()
            .find(|(id, _)| on_table.contains(id))
            .map(|(id, _)| id)
    }

    fn pick(&mut self, object: ObjectKey, bin: Bin, request: &Request) -> Result<Reply, BoxError> {
        let bin = match bin {
            Bin::Class(c) => c as u32,
            Bin::Unknown => UNKNOWN_BIN,
        };
        if self.hand == Hand::Oracle {
            self.world.pick(object, bin)?;
            return Ok(Reply::Done { at: None });
        }
        // One stream per step of the episode, apart from the loop's own move seeds.
        let seed = self.hand_seed ^ (request.step as u64 + 1).wrapping_mul(PICK_STREAM);
        Ok(match self.world.pick_with(object, bin, &self.hand, seed)? {
            PickOutcome::Picked { .. } => Reply::Done { at: None },
            PickOutcome::Missed { probability } => {
                Reply::Failed(format!("the grasp missed (p = {probability:.2})"))
            }
            PickOutcome::Slipped { settle } if settle.fell_off.contains(&object) => {
                Reply::Failed("lost from the grasp, it fell off the table".into())
            }
            PickOutcome::Slipped { .. } => {
                Reply::Failed("lost from the grasp, it fell back onto the table".into())
            }
        })
    }

    fn move_to_clear_spot(
        &mut self,
        object: ObjectKey,
        seed: u64,
        _: &Request,
    ) -> Result<Reply, BoxError> {
        if self.hand == Hand::Oracle {
            let Some(placed) = self.world.move_to_clear_spot(object, seed)? else {
                return Ok(Reply::NoSpace);
            };
            // Expect the object's middle, not its base, where the sensor will see it.
            let half = self
                .world
                .object(object)
                .map_or(0.0, |o| o.model.height() / 2.0);
            let p = placed.position;
            return Ok(Reply::Done {
                at: Some(self.camera.to_camera([p[0], p[1], p[2] + half])),
            });
        }
        Ok(match self.world.move_with(object, &self.hand, seed)? {
            // Where it really settled (tilted, lying, or against another object).
            MoveOutcome::Placed {
                centre, landing, ..
            } => {
                let at = Some(self.camera.to_camera(centre));
                // The hand knows how it set the object down, as a robot checking its
                // placement would.
                if landing == gpsort_world::hand::Landing::Upright {
                    Reply::Done { at }
                } else {
                    Reply::Fallen { at }
                }
            }
            MoveOutcome::NoSpace => Reply::NoSpace,
            MoveOutcome::Missed { probability } => {
                Reply::Failed(format!("the grasp missed (p = {probability:.2})"))
            }
            MoveOutcome::SlidOff => Reply::Failed("dropped on the way, it left the table".into()),
        })
    }

    fn objects_on_table(&self) -> Option<Vec<ObjectKey>> {
        Some(self.world.on_table())
    }

    fn truth(&self, object: ObjectKey) -> Option<usize> {
        let o = self.world.object(object)?;
        self.classes.iter().position(|c| *c == o.model.category)
    }
}
