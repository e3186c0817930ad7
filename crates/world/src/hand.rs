//! The hand that carries out the sorting loop's two actions: an **oracle** that always does
//! exactly what it is told (the paper's study), or a **realistic** one that fails the way real
//! grippers do, with seeded, documented probabilities.
//!
//! A realistic grasp misses more often for small, flat and buried objects; a pick can drag or
//! topple a neighbour that touched the object, or lose the object on the way up so it falls
//! back onto the table; a move can set the object down off target (so it may touch another),
//! tilted or lying down, or drop it off the table. Everything that happens physically — where
//! a dropped or toppled object comes to rest, what else moves — is left to the physics; the hand
//! model only decides, with its probabilities, what the hand does.
//!
//! The probabilities (see [`HandModel::default`] for each and where it comes from) are taken
//! from what is published about table-top grasping with a parallel-jaw gripper, not tuned to
//! any result of this project. Every draw comes from the seed of the action, so an episode
//! replays exactly from its seed.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use rapier3d::math::{Pose, Rotation as Quat, Vec3};
use rapier3d::prelude::RigidBodyHandle;
use serde::{Deserialize, Serialize};

use crate::events;
use crate::world::{ActionError, Placement, SettleReport, Status, World, upright};

/// Which hand carries out the actions.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub enum Hand {
    /// Picks take exactly the chosen object; moves stand it upright on a clear spot. Never
    /// fails (the paper's study).
    #[default]
    Oracle,
    /// Fails the way real hands do, with the probabilities of its [`HandModel`].
    Realistic(HandModel),
}

impl Hand {
    /// The realistic hand with the documented default probabilities.
    pub fn realistic() -> Hand {
        Hand::Realistic(HandModel::default())
    }

    /// Its name in tables and on the command line: `oracle` or `realistic`.
    pub fn name(&self) -> &'static str {
        match self {
            Hand::Oracle => "oracle",
            Hand::Realistic(_) => "realistic",
        }
    }
}

impl std::fmt::Display for Hand {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A hand name that is neither `oracle` nor `realistic`.
#[derive(Debug, thiserror::Error)]
#[error("unknown hand {0:?}: oracle or realistic")]
pub struct UnknownHand(String);

impl std::str::FromStr for Hand {
    type Err = UnknownHand;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim() {
            "oracle" => Ok(Hand::Oracle),
            "realistic" => Ok(Hand::realistic()),
            other => Err(UnknownHand(other.to_string())),
        }
    }
}

/// The probabilities and errors of the realistic hand. Probabilities are per action; causes of
/// a missed grasp combine as independent causes: `1 − Π(1 − pᵢ)`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct HandModel {
    /// Miss probability of a graspable object standing free (neither small, flat nor covered).
    pub miss: f64,
    /// Added miss probability of a small object (fully at a footprint radius of
    /// `small_radius.0` or less, none from `small_radius.1`, linear between).
    pub miss_small: f64,
    /// Footprint radii (m) between which an object goes from small to not small.
    pub small_radius: (f32, f32),
    /// Added miss probability of a flat object (fully at a height, as it lies now, of
    /// `flat_height.0` or less, none from `flat_height.1`, linear between).
    pub miss_flat: f64,
    /// Heights (m) between which an object goes from flat to not flat.
    pub flat_height: (f32, f32),
    /// Added miss probability of an object fully covered by others; scaled by how much of it
    /// is covered ([`Grasp::cover`]).
    pub miss_buried: f64,
    /// Probability that a grasp that held loses the object while lifting it: it falls back onto
    /// the table near where it was (or off the table, if physics takes it there).
    pub slip: f64,
    /// Probability that a pick of an object touching others disturbs one of them.
    pub disturb: f64,
    /// Share of disturbances that topple the neighbour (the rest drag it).
    pub topple: f64,
    /// How far a dragged neighbour is pulled towards the picked object, metres (uniform).
    pub drag: (f32, f32),
    /// Placement error of a move, metres, standard deviation per horizontal axis.
    pub place_error: f32,
    /// Tilt of a set-down object, radians, standard deviation (about a random horizontal axis).
    pub tilt_error: f32,
    /// Probability that a moved object is let go badly and ends lying on its side.
    pub lying: f64,
    /// Probability that a moved object is dropped on the way and leaves the table.
    pub slide_off: f64,
}

impl Default for HandModel {
    /// The documented probabilities (docs/world.md, "The realistic hand"):
    ///
    /// - `miss` 7%: a parallel-jaw gripper with a learned grasp planner succeeds on about 93%
    ///   of attempts on known household objects in isolation (Mahler et al., Dex-Net 2.0,
    ///   RSS 2017).
    /// - `miss_small` 15% (radius ≤ 1.5 cm, none from 3 cm) and `miss_flat` 20% (height ≤ 2 cm,
    ///   none from 5 cm): the same work reports about 80% success on its "adversarial" set of
    ///   thin and small parts, and the Amazon Picking Challenge teams name small and flat items
    ///   as the hardest for parallel jaws (Correll et al., IEEE T-ASE 2018); a flat object has
    ///   to be pinched from the table.
    /// - `miss_buried` 35% at full cover: grasp-only policies in dense clutter succeed on
    ///   about 60–70% of attempts (Zeng et al., "Learning synergies between pushing and
    ///   grasping", IROS 2018), against the ~93% above in isolation.
    /// - `slip` 3%, `slide_off` 1%, `lying` 3%: drops in transit are a few percent of grasps
    ///   in the grasping studies above; our judgement, not a measured figure.
    /// - `disturb` 25% of picks of a touching object (half topple, half drag 2–5 cm): picks in
    ///   clutter often move neighbours (the reason push-grasp work exists); no published rate
    ///   we know of — our judgement.
    /// - `place_error` 1 cm per axis and `tilt_error` 3°: the hand-eye calibration error of a
    ///   Kinect-class camera and an arm is of the order of a centimetre.
    fn default() -> Self {
        HandModel {
            miss: 0.07,
            miss_small: 0.15,
            small_radius: (0.015, 0.03),
            miss_flat: 0.20,
            flat_height: (0.02, 0.05),
            miss_buried: 0.35,
            slip: 0.03,
            disturb: 0.25,
            topple: 0.5,
            drag: (0.02, 0.05),
            place_error: 0.01,
            tilt_error: 3f32.to_radians(),
            lying: 0.03,
            slide_off: 0.01,
        }
    }
}

/// What a grasp of one object faces: what the hand model's miss probability depends on.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Grasp {
    /// The object's footprint radius (upright), metres.
    pub radius: f32,
    /// Its height as it lies now (extent of its colliders along z), metres.
    pub height: f32,
    /// How much of it is covered by objects resting on it: the share of its xy extent that
    /// objects whose bottom is above its middle overlap, summed and capped at 1.
    pub cover: f32,
    /// Objects touching it (bounds within 5 mm), which a pick may disturb.
    pub neighbours: Vec<u32>,
}

impl HandModel {
    /// Probability that a grasp of an object facing `grasp` misses.
    pub fn miss_probability(&self, grasp: &Grasp) -> f64 {
        let small = self.miss_small * below(grasp.radius, self.small_radius);
        let flat = self.miss_flat * below(grasp.height, self.flat_height);
        let buried = self.miss_buried * f64::from(grasp.cover.clamp(0.0, 1.0));
        1.0 - [self.miss, small, flat, buried]
            .iter()
            .map(|p| 1.0 - p.clamp(0.0, 1.0))
            .product::<f64>()
    }
}

/// 1 at or below `lo`, 0 at or above `hi`, linear between.
fn below(x: f32, (lo, hi): (f32, f32)) -> f64 {
    if x <= lo {
        1.0
    } else if x >= hi {
        0.0
    } else {
        f64::from((hi - x) / (hi - lo))
    }
}

/// A neighbour a pick disturbed.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Disturbance {
    /// The neighbour.
    pub neighbour: u32,
    /// What happened to it.
    pub kind: DisturbanceKind,
}

/// How a pick disturbed a neighbour.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum DisturbanceKind {
    /// Pulled along towards where the picked object was.
    Dragged,
    /// Knocked over.
    Toppled,
}

/// What became of a pick.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum PickOutcome {
    /// The object is in the bin; a neighbour may have been disturbed.
    Picked {
        /// The neighbour disturbed, if any.
        disturbed: Option<Disturbance>,
        /// What settling did.
        settle: SettleReport,
    },
    /// The grasp missed: nothing moved.
    Missed {
        /// The miss probability the grasp had.
        probability: f64,
    },
    /// The object was lifted and lost: it fell back onto the table (or off it, as
    /// `settle.fell_off` says).
    Slipped {
        /// What settling did.
        settle: SettleReport,
    },
}

/// How a set-down object came to rest.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum Landing {
    /// Its up axis within 10° of vertical.
    Upright,
    /// Between 10° and 60°.
    Tilted,
    /// More than 60°: on its side.
    Lying,
}

/// What became of a move.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum MoveOutcome {
    /// The object was set down and settled.
    Placed {
        /// Where (the model's origin) and what settling did.
        placement: Placement,
        /// The middle of its settled bounds (world), where a sensor will see it.
        centre: [f32; 3],
        /// How it came to rest.
        landing: Landing,
        /// Objects it touches after settling.
        touching: Vec<u32>,
    },
    /// No free spot: the object stays where it was.
    NoSpace,
    /// The grasp missed: nothing moved.
    Missed {
        /// The miss probability the grasp had.
        probability: f64,
    },
    /// The object was dropped on the way and left the table.
    SlidOff,
}

/// Separates the hand's random stream from the choice of spot, so that the realistic hand
/// aims a move at the same spot as the oracle.
const HAND_STREAM: u64 = 0x4a4e_d5ee_d0f0_4a4d;
/// Objects whose bounds are this close touch.
const TOUCH_M: f32 = 0.005;

impl World {
    /// What a grasp of object `id` faces now.
    pub fn grasp(&self, id: u32) -> Result<Grasp, ActionError> {
        let body = self.body_on_table(id)?;
        let (lo, hi) = self.bounds(body);
        let area = ((hi.x - lo.x) * (hi.y - lo.y)).max(1e-6);
        let middle = 0.5 * (lo.z + hi.z);
        let mut cover = 0.0f32;
        let mut neighbours = Vec::new();
        for o in &self.objects {
            let Some(b) = o.body.filter(|_| o.id != id) else {
                continue;
            };
            let (olo, ohi) = self.bounds(b);
            if olo.z > middle {
                cover +=
                    overlap(lo.x, hi.x, olo.x, ohi.x) * overlap(lo.y, hi.y, olo.y, ohi.y) / area;
            }
            let near = (0..3).all(|k| olo[k] <= hi[k] + TOUCH_M && ohi[k] >= lo[k] - TOUCH_M);
            if near {
                neighbours.push(o.id);
            }
        }
        Ok(Grasp {
            radius: self.objects[id as usize].model.footprint_radius(),
            height: hi.z - lo.z,
            cover: cover.min(1.0),
            neighbours,
        })
    }

    /// Put object `id` into `bin` with `hand`, its draws from `seed`. The oracle hand is
    /// [`World::pick`] (and ignores the seed).
    pub fn pick_with(
        &mut self,
        id: u32,
        bin: u32,
        hand: &Hand,
        seed: u64,
    ) -> Result<PickOutcome, ActionError> {
        let model = match hand {
            Hand::Oracle => {
                let settle = self.pick(id, bin)?;
                return Ok(PickOutcome::Picked {
                    disturbed: None,
                    settle,
                });
            }
            Hand::Realistic(m) => m,
        };
        let grasp = self.grasp(id)?;
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ HAND_STREAM);
        let probability = model.miss_probability(&grasp);
        if rng.random_bool(probability) {
            tracing::debug!("object {id}: grasp missed (p = {probability:.2})");
            return Ok(PickOutcome::Missed { probability });
        }
        if rng.random_bool(model.slip.clamp(0.0, 1.0)) {
            self.drop_near(id, &mut rng)?;
            let settle = self.settle();
            tracing::debug!("object {id}: slipped from the grasp");
            return Ok(PickOutcome::Slipped { settle });
        }
        let body = self.body_on_table(id)?;
        let from = self.physics.bodies[body].translation();
        self.physics.remove_body(body);
        let o = &mut self.objects[id as usize];
        o.body = None;
        o.status = Status::InBin(bin);
        let disturbed = if !grasp.neighbours.is_empty() && rng.random_bool(model.disturb) {
            let neighbour = grasp.neighbours[rng.random_range(0..grasp.neighbours.len())];
            let kind = if rng.random_bool(model.topple.clamp(0.0, 1.0)) {
                DisturbanceKind::Toppled
            } else {
                DisturbanceKind::Dragged
            };
            self.disturb(neighbour, kind, from, model, &mut rng)?;
            tracing::debug!("object {id}: the pick {kind:?} object {neighbour}");
            Some(Disturbance { neighbour, kind })
        } else {
            None
        };
        self.physics.wake_up_all(true);
        Ok(PickOutcome::Picked {
            disturbed,
            settle: self.settle(),
        })
    }

    /// Move object `id` to a clear spot with `hand`, its draws from `seed`. Both hands aim at
    /// the same spot for the same seed; the oracle hand is [`World::move_to_clear_spot`].
    pub fn move_with(
        &mut self,
        id: u32,
        hand: &Hand,
        seed: u64,
    ) -> Result<MoveOutcome, ActionError> {
        let model = match hand {
            Hand::Oracle => {
                return Ok(match self.move_to_clear_spot(id, seed)? {
                    Some(placement) => {
                        let body = self.body_on_table(id)?;
                        let centre = self.centre(body);
                        MoveOutcome::Placed {
                            placement,
                            centre,
                            landing: Landing::Upright,
                            touching: self.grasp(id)?.neighbours,
                        }
                    }
                    None => MoveOutcome::NoSpace,
                });
            }
            Hand::Realistic(m) => m,
        };
        let grasp = self.grasp(id)?;
        let mut spot_rng = ChaCha8Rng::seed_from_u64(seed);
        let Some((x, y, yaw)) = self.choose_clear_spot(id, &mut spot_rng) else {
            return Ok(MoveOutcome::NoSpace);
        };
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ HAND_STREAM);
        let probability = model.miss_probability(&grasp);
        if rng.random_bool(probability) {
            return Ok(MoveOutcome::Missed { probability });
        }
        if rng.random_bool(model.slide_off.clamp(0.0, 1.0)) {
            self.take_off_table(id)?;
            return Ok(MoveOutcome::SlidOff);
        }
        let place = normal(model.place_error);
        let (dx, dy) = (place.sample(&mut rng), place.sample(&mut rng));
        let lying = rng.random_bool(model.lying.clamp(0.0, 1.0));
        let tilt = if lying {
            std::f32::consts::FRAC_PI_2
        } else {
            normal(model.tilt_error).sample(&mut rng).abs()
        };
        let axis_angle = rng.random_range(0.0..std::f32::consts::TAU);
        let axis = Vec3::new(axis_angle.cos(), axis_angle.sin(), 0.0);
        let rotation = Quat::from_axis_angle(axis, tilt) * Quat::from_rotation_z(yaw);
        let body = self.body_on_table(id)?;
        let mut pose = upright(x + dx, y + dy, 0.0);
        pose.rotation = rotation;
        pose.translation.z = 0.0005 - self.lowest(id, rotation);
        self.set_still(body, pose);
        self.physics.wake_up_all(true);
        let settle = self.settle();
        if settle.fell_off.contains(&id) {
            return Ok(MoveOutcome::SlidOff);
        }
        let centre = self.centre(body);
        let o = &self.objects[id as usize];
        let up = o.pose.rotation * Vec3::Z;
        let landing = match up.z.clamp(-1.0, 1.0).acos().to_degrees() {
            a if a < 10.0 => Landing::Upright,
            a if a < 60.0 => Landing::Tilted,
            _ => Landing::Lying,
        };
        let placement = Placement {
            position: o.pose.translation.to_array(),
            yaw,
            settle,
        };
        Ok(MoveOutcome::Placed {
            placement,
            centre,
            landing,
            touching: self.grasp(id)?.neighbours,
        })
    }

    /// The object was lifted and lost: it falls from 10 cm above where it was, a few
    /// centimetres off, in a random orientation.
    fn drop_near(&mut self, id: u32, rng: &mut ChaCha8Rng) -> Result<(), ActionError> {
        let body = self.body_on_table(id)?;
        let (lo, hi) = self.bounds(body);
        let off = normal(0.03);
        let (dx, dy) = (off.sample(rng), off.sample(rng));
        let rotation = Quat::from_axis_angle(
            random_horizontal(rng),
            rng.random_range(0.0..std::f32::consts::PI),
        ) * Quat::from_rotation_z(rng.random_range(0.0..std::f32::consts::TAU));
        let p = self.physics.bodies[body].translation();
        let mut pose = Pose::from_parts(Vec3::new(p.x + dx, p.y + dy, 0.0), rotation);
        pose.translation.z = hi.z.max(lo.z) + 0.10 - self.lowest(id, rotation);
        self.set_still(body, pose);
        self.physics.wake_up_all(true);
        Ok(())
    }

    /// Disturb a neighbour of a picked object that stood at `from`.
    fn disturb(
        &mut self,
        neighbour: u32,
        kind: DisturbanceKind,
        from: Vec3,
        model: &HandModel,
        rng: &mut ChaCha8Rng,
    ) -> Result<(), ActionError> {
        let body = self.body_on_table(neighbour)?;
        let (lo, _) = self.bounds(body);
        let mut pose = *self.physics.bodies[body].position();
        let towards = Vec3::new(
            from.x - pose.translation.x,
            from.y - pose.translation.y,
            0.0,
        );
        let towards = if towards.length() > 1e-4 {
            towards.normalize()
        } else {
            random_horizontal(rng)
        };
        match kind {
            DisturbanceKind::Dragged => {
                let d = rng.random_range(model.drag.0..=model.drag.1.max(model.drag.0));
                pose.translation += towards * d + Vec3::new(0.0, 0.0, 0.005);
            }
            DisturbanceKind::Toppled => {
                // Knocked towards the gap the picked object left.
                let axis = Vec3::Z.cross(towards).normalize();
                pose.rotation =
                    Quat::from_axis_angle(axis, std::f32::consts::FRAC_PI_2) * pose.rotation;
                pose.translation.z = lo.z.max(0.0) + 0.005 - self.lowest(neighbour, pose.rotation);
            }
        }
        self.set_still(body, pose);
        Ok(())
    }

    /// Take an object off the table (to the floor), as a fall during settling would.
    fn take_off_table(&mut self, id: u32) -> Result<(), ActionError> {
        let body = self.body_on_table(id)?;
        self.physics.remove_body(body);
        let o = &mut self.objects[id as usize];
        o.body = None;
        o.status = Status::FellOff;
        events::count_fell_off(1);
        tracing::debug!("object {id} slid off the table");
        self.physics.wake_up_all(true);
        self.settle();
        Ok(())
    }

    /// The world bounds of a body's colliders.
    fn bounds(&self, body: RigidBodyHandle) -> (Vec3, Vec3) {
        let mut lo = Vec3::splat(f32::INFINITY);
        let mut hi = Vec3::splat(f32::NEG_INFINITY);
        for &c in self.physics.bodies[body].colliders() {
            let a = self.physics.colliders[c].compute_aabb();
            lo = lo.min(Vec3::new(a.mins.x, a.mins.y, a.mins.z));
            hi = hi.max(Vec3::new(a.maxs.x, a.maxs.y, a.maxs.z));
        }
        (lo, hi)
    }

    fn centre(&self, body: RigidBodyHandle) -> [f32; 3] {
        let (lo, hi) = self.bounds(body);
        (0.5 * (lo + hi)).to_array()
    }
}

fn overlap(a0: f32, a1: f32, b0: f32, b1: f32) -> f32 {
    (a1.min(b1) - a0.max(b0)).max(0.0)
}

fn normal(sd: f32) -> Normal<f32> {
    Normal::new(0.0, sd.max(0.0)).expect("a finite, non-negative standard deviation")
}

fn random_horizontal(rng: &mut ChaCha8Rng) -> Vec3 {
    let a = rng.random_range(0.0..std::f32::consts::TAU);
    Vec3::new(a.cos(), a.sin(), 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grasp(radius: f32, height: f32, cover: f32) -> Grasp {
        Grasp {
            radius,
            height,
            cover,
            neighbours: Vec::new(),
        }
    }

    #[test]
    fn causes_of_a_miss_combine_as_independent_causes() {
        let m = HandModel::default();
        assert!((m.miss_probability(&grasp(0.05, 0.2, 0.0)) - 0.07).abs() < 1e-12);
        // Small (radius 1 cm) and flat (1 cm): 1 − 0.93 · 0.85 · 0.80.
        let p = m.miss_probability(&grasp(0.01, 0.01, 0.0));
        assert!((p - (1.0 - 0.93 * 0.85 * 0.80)).abs() < 1e-9, "{p}");
        // Half covered: half the buried term.
        let p = m.miss_probability(&grasp(0.05, 0.2, 0.5));
        assert!((p - (1.0 - 0.93 * (1.0 - 0.175))).abs() < 1e-6, "{p}");
        // The ramps are monotone.
        assert!(
            m.miss_probability(&grasp(0.02, 0.2, 0.0))
                > m.miss_probability(&grasp(0.025, 0.2, 0.0))
        );
        assert_eq!("realistic".parse::<Hand>().unwrap(), Hand::realistic());
        assert!("magic".parse::<Hand>().is_err());
    }
}
