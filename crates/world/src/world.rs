//! The table-top world: a finite table, optional clutter at its edges, objects settled by
//! rapier3d (convex colliders, fixed step, single-threaded so a seed gives one answer), the
//! sensor looking at it, and the two actions of the sorting loop.

use std::sync::Arc;

use rand::seq::SliceRandom;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rapier3d::math::{Pose, Rotation as Quat, Vec3};
use rapier3d::prelude::{
    ColliderBuilder, PhysicsWorld, RigidBodyBuilder, RigidBodyHandle, SharedShape,
};

use crate::events;
use crate::mesh::cuboid;
use crate::model::{ObjectModel, Origin, Surface};
use crate::sensor::{Camera, Intrinsics, NoiseModel, RenderItem, render};
use crate::truth::{GroundTruth, ObjectTruth, Observation, PoseTruth};

/// Label of the table's pixels (mOSD).
pub const TABLE_LABEL: u32 = 1;
/// Label of edge clutter (a "table part" in mOSD's convention: not an object to sort).
pub const CLUTTER_LABEL: u32 = 2;

/// The mOSD label of object `id` (20, 30, …): mOSD's object number `id + 2`.
pub const fn object_label(id: u32) -> u32 {
    gpsort_cloud::mosd::object_label(id + 2)
}

/// The object id of an mOSD label, if it is an object's.
pub const fn object_of_label(label: u32) -> Option<u32> {
    match gpsort_cloud::mosd::decode(label) {
        gpsort_cloud::mosd::MosdLabel::Object(n) => Some(n - 2),
        _ => None,
    }
}

/// How objects are arranged.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Arrangement {
    /// Footprints apart, objects upright.
    Uncluttered,
    /// Dropped into a heap: touching, leaning, lying, partly hidden.
    Cluttered,
}

/// The table: a slab whose top is the plane z = 0, centred on the origin.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TableSpec {
    /// Size along x and y, metres.
    pub size: [f32; 2],
    /// Thickness, metres.
    pub thickness: f32,
    /// Colour.
    pub rgb: [u8; 3],
}

impl Default for TableSpec {
    fn default() -> Self {
        TableSpec {
            size: [1.2, 1.0],
            thickness: 0.03,
            rgb: [200, 185, 160],
        }
    }
}

/// What a scene is made of.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SceneSpec {
    /// Number of objects.
    pub objects: usize,
    /// Their arrangement.
    pub arrangement: Arrangement,
    /// Static boxes along the far and side edges of the table.
    pub edge_clutter: bool,
    /// The table.
    pub table: TableSpec,
    /// The sensor's error model.
    pub noise: NoiseModel,
    /// Gap between footprints in uncluttered scenes and around moved objects, metres.
    pub gap: f32,
}

impl Default for SceneSpec {
    fn default() -> Self {
        SceneSpec {
            objects: 5,
            arrangement: Arrangement::Uncluttered,
            edge_clutter: false,
            table: TableSpec::default(),
            noise: NoiseModel::kinect(),
            gap: 0.02,
        }
    }
}

/// Where an object is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Status {
    /// On the table.
    OnTable,
    /// Picked into a bin.
    InBin(u32),
    /// Fell off the table while settling.
    FellOff,
}

/// One object of the world.
#[derive(Clone, Debug)]
pub struct WorldObject {
    /// Id, stable for the world's life; its label is [`object_label`]`(id)`.
    pub id: u32,
    /// Its model.
    pub model: Arc<ObjectModel>,
    /// Where it is.
    pub status: Status,
    /// Pose (world from model) when last settled.
    pub pose: Pose,
    pub(crate) body: Option<RigidBodyHandle>,
}

impl WorldObject {
    /// Its mOSD label.
    pub fn label(&self) -> u32 {
        object_label(self.id)
    }

    /// The centre of the box around its collision hulls as it stands now, world frame.
    pub fn hull_centre(&self) -> [f32; 3] {
        let (lo, hi) = hull_bounds(&self.model, self.pose);
        if lo.is_finite() && hi.is_finite() {
            ((lo + hi) * 0.5).to_array()
        } else {
            self.pose.translation.to_array()
        }
    }
}

/// What settling did.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct SettleReport {
    /// Physics steps taken.
    pub steps: usize,
    /// Whether everything came to rest before the step limit.
    pub settled: bool,
    /// Objects that fell off the table (now [`Status::FellOff`]).
    pub fell_off: Vec<u32>,
}

/// Why a scene cannot be built.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The library is empty.
    #[error("no object models to build a scene from")]
    NoModels,
    /// Not enough free table for an uncluttered scene.
    #[error("only {placed} of {requested} objects fit apart on a {x} x {y} m table")]
    NoRoom {
        /// Placed.
        placed: usize,
        /// Asked for.
        requested: usize,
        /// Table size x.
        x: f32,
        /// Table size y.
        y: f32,
    },
    /// A collider could not be built for a model.
    #[error("{instance}: cannot build a convex collider (degenerate hull)")]
    Collider {
        /// The model.
        instance: String,
    },
    /// A bad specification.
    #[error("bad scene: {0}")]
    Spec(String),
}

/// Why an action cannot be carried out.
#[derive(Debug, PartialEq, thiserror::Error)]
pub enum ActionError {
    /// No such object.
    #[error("no object {0}")]
    NoSuchObject(u32),
    /// The object is not on the table.
    #[error("object {id} is not on the table ({status:?})")]
    NotOnTable {
        /// The object.
        id: u32,
        /// Where it is.
        status: Status,
    },
}

/// Where a moved object was put.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Placement {
    /// Its new position (world), after settling.
    pub position: [f32; 3],
    /// The yaw it was given, radians.
    pub yaw: f32,
    /// What settling did.
    pub settle: SettleReport,
}

/// Fixed physics step, seconds.
const DT: f32 = 1.0 / 120.0;
/// Settling gives up after this many simulated seconds.
const MAX_SETTLE_S: f32 = 6.0;
/// Settled means: over a window of [`REST_S`], no object moved more than [`REST_MOVE_M`] or
/// turned more than [`REST_TURN_RAD`]. (Poses, not velocities: rapier keeps some resting
/// polyhedra in a sub-degree rocking cycle that never lets velocities reach zero.)
const REST_S: f32 = 0.25;
const REST_MOVE_M: f32 = 0.0015;
const REST_TURN_RAD: f32 = 0.026;
/// Object density, kg/m³ (hull volumes of hollow things: a light average).
const DENSITY: f32 = 250.0;

/// The simulated table top.
pub struct World {
    spec: SceneSpec,
    seed: u64,
    pub(crate) physics: PhysicsWorld,
    pub(crate) objects: Vec<WorldObject>,
    statics: Vec<RenderItem>,
    frames: u64,
}

impl std::fmt::Debug for World {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("World")
            .field("seed", &self.seed)
            .field("objects", &self.objects.len())
            .finish()
    }
}

impl World {
    /// A scene of `spec.objects` objects drawn from `library` (without repeats while the
    /// library lasts), arranged and settled. The same spec, library and seed give the same
    /// world.
    pub fn new(
        spec: SceneSpec,
        library: &[Arc<ObjectModel>],
        seed: u64,
    ) -> Result<(World, SettleReport), SceneError> {
        if library.is_empty() {
            return Err(SceneError::NoModels);
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut chosen = Vec::with_capacity(spec.objects);
        while chosen.len() < spec.objects {
            let mut order: Vec<usize> = (0..library.len()).collect();
            order.shuffle(&mut rng);
            chosen.extend(order.into_iter().take(spec.objects - chosen.len()));
        }
        let models = chosen.into_iter().map(|i| library[i].clone()).collect();
        World::with_models(spec, models, seed)
    }

    /// A scene of exactly these models, arranged by `spec.arrangement` and settled.
    pub fn with_models(
        spec: SceneSpec,
        models: Vec<Arc<ObjectModel>>,
        seed: u64,
    ) -> Result<(World, SettleReport), SceneError> {
        if spec.table.size.iter().any(|s| !(s.is_finite() && *s > 0.1)) {
            return Err(SceneError::Spec(format!(
                "table size {:?} must be finite and above 0.1 m",
                spec.table.size
            )));
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x05ee_d0f5_ce7e);
        let mut physics = PhysicsWorld::new();
        physics.gravity = Vec3::new(0.0, 0.0, -9.81);
        physics.integration_parameters.dt = DT;
        // Table-top objects are a few centimetres: scale rapier's tolerances (slop, prediction
        // distance) to 5 cm, or 5 mm of allowed penetration tips bottles over.
        physics.integration_parameters.length_unit = 0.05;
        physics.integration_parameters.num_solver_iterations = 8;
        let [sx, sy] = spec.table.size;
        let t = spec.table.thickness;
        physics.insert(
            RigidBodyBuilder::fixed().translation(Vec3::new(0.0, 0.0, -t / 2.0)),
            ColliderBuilder::cuboid(sx / 2.0, sy / 2.0, t / 2.0).friction(0.6),
        );
        let table = static_box(
            "table",
            [-sx / 2.0, -sy / 2.0, -t],
            [sx / 2.0, sy / 2.0, 0.0],
            spec.table.rgb,
        );
        let mut statics = vec![RenderItem {
            model: table,
            pose: Pose::IDENTITY,
            label: TABLE_LABEL,
        }];
        if spec.edge_clutter {
            for (model, pose) in edge_clutter(&spec.table, &mut rng) {
                let he = model.mesh.extents().map(|e| e / 2.0);
                physics.insert(
                    RigidBodyBuilder::fixed()
                        .pose(pose * Pose::from_translation(Vec3::new(0.0, 0.0, he[2]))),
                    ColliderBuilder::cuboid(he[0], he[1], he[2]),
                );
                statics.push(RenderItem {
                    model,
                    pose,
                    label: CLUTTER_LABEL,
                });
            }
        }
        let poses = match spec.arrangement {
            Arrangement::Uncluttered => {
                let radii: Vec<f32> = models.iter().map(|m| m.footprint_radius()).collect();
                // Big footprints first pack far better; fall back to the whole table.
                let mut order: Vec<usize> = (0..radii.len()).collect();
                order.sort_by(|&a, &b| radii[b].total_cmp(&radii[a]));
                let sorted: Vec<f32> = order.iter().map(|&i| radii[i]).collect();
                let whole = [
                    -sx / 2.0 + 0.04,
                    -sy / 2.0 + 0.04,
                    sx / 2.0 - 0.04,
                    sy / 2.0 - 0.04,
                ];
                let mut spots = Vec::new();
                for region in [placement_region(&spec.table), whole] {
                    spots = scatter_apart(&sorted, &region, spec.gap, &mut rng);
                    if spots.len() == radii.len() {
                        break;
                    }
                }
                let mut placed = vec![(0.0, 0.0); radii.len()];
                for (k, &i) in order.iter().enumerate().take(spots.len()) {
                    placed[i] = spots[k];
                }
                if spots.len() < models.len() {
                    return Err(SceneError::NoRoom {
                        placed: spots.len(),
                        requested: models.len(),
                        x: sx,
                        y: sy,
                    });
                }
                placed
                    .into_iter()
                    .map(|(x, y)| upright(x, y, rng.random_range(0.0..std::f32::consts::TAU)))
                    .collect()
            }
            Arrangement::Cluttered => heap(&models, &spec.table, &mut rng),
        };
        let mut objects = Vec::with_capacity(models.len());
        for (id, (model, pose)) in models.into_iter().zip(poses).enumerate() {
            let body = insert_body(&mut physics, &model, pose)?;
            objects.push(WorldObject {
                id: id as u32,
                model,
                status: Status::OnTable,
                pose,
                body: Some(body),
            });
        }
        let mut world = World {
            spec,
            seed,
            physics,
            objects,
            statics,
            frames: 0,
        };
        let report = world.settle();
        Ok((world, report))
    }

    /// The scene's specification.
    pub fn spec(&self) -> &SceneSpec {
        &self.spec
    }

    /// The seed the world was built with.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// Every object, whatever its status.
    pub fn objects(&self) -> &[WorldObject] {
        &self.objects
    }

    /// Ids of the objects on the table.
    pub fn on_table(&self) -> Vec<u32> {
        self.objects
            .iter()
            .filter(|o| o.status == Status::OnTable)
            .map(|o| o.id)
            .collect()
    }

    /// An object by id.
    pub fn object(&self, id: u32) -> Option<&WorldObject> {
        self.objects.get(id as usize)
    }

    /// A camera placed as in the mOSD recordings (measured from their table planes): 0.59 m
    /// above the table, optical axis 40° below the horizontal, hitting the table centre.
    pub fn default_camera(&self) -> Camera {
        default_camera()
    }

    /// Observe with `camera`; each call draws fresh sensor noise (as a real sensor would),
    /// from a seed derived from the world's seed and the frame count.
    pub fn observe(&mut self, camera: &Camera) -> Observation {
        let frame = self.frames;
        self.frames += 1;
        self.observe_with_seed(
            camera,
            self.seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) ^ frame,
        )
    }

    /// Observe with `camera` and an explicit noise seed (no state changes).
    pub fn observe_with_seed(&self, camera: &Camera, noise_seed: u64) -> Observation {
        self.observe_with(camera, &self.spec.noise, noise_seed)
    }

    /// Observe with `camera` through another sensor's error model than the scene's (the
    /// capture draws one per view), with an explicit noise seed.
    pub fn observe_with(
        &self,
        camera: &Camera,
        noise: &NoiseModel,
        noise_seed: u64,
    ) -> Observation {
        let mut items = self.statics.clone();
        for o in &self.objects {
            if o.status == Status::OnTable {
                items.push(RenderItem {
                    model: o.model.clone(),
                    pose: o.pose,
                    label: o.label(),
                });
            }
        }
        let frame = render(&items, camera, noise, noise_seed);
        let cloud = frame.to_cloud(&camera.intrinsics);
        // Pixel counts per object id, in one pass over the image.
        let n = self.objects.len();
        let (mut hits, mut valid) = (vec![0usize; n], vec![0usize; n]);
        let count = |counts: &mut [usize], label: u32| {
            if let Some(id) = object_of_label(label).filter(|&id| (id as usize) < n)
                && label.is_multiple_of(10)
            {
                counts[id as usize] += 1;
            }
        };
        for &l in &frame.hit_label {
            count(&mut hits, l);
        }
        for &l in cloud.labels().unwrap_or(&[]) {
            count(&mut valid, l);
        }
        let objects = self
            .objects
            .iter()
            .map(|o| {
                let l = o.label();
                ObjectTruth {
                    id: o.id,
                    label: l,
                    category: o.model.category.clone(),
                    instance: o.model.instance.clone(),
                    status: o.status,
                    pose_world: PoseTruth::from_pose(&o.pose),
                    pose_camera: PoseTruth::from_pose(&(camera.pose.inverse() * o.pose)),
                    hit_pixels: hits[o.id as usize],
                    valid_points: valid[o.id as usize],
                }
            })
            .collect();
        let truth = GroundTruth {
            seed: self.seed,
            noise_seed,
            intrinsics: camera.intrinsics,
            camera_pose: PoseTruth::from_pose(&camera.pose),
            table: self.spec.table,
            objects,
        };
        Observation { cloud, truth }
    }

    /// Put an object into `bin`: it leaves the table, and whatever leaned on it settles.
    pub fn pick(&mut self, id: u32, bin: u32) -> Result<SettleReport, ActionError> {
        let body = self.body_on_table(id)?;
        self.physics.remove_body(body);
        let o = &mut self.objects[id as usize];
        o.body = None;
        o.status = Status::InBin(bin);
        self.physics.wake_up_all(true);
        Ok(self.settle())
    }

    /// Move an object to a clear spot of the table: free space is found from the other
    /// objects' footprints, the object is stood upright there with a new yaw, and physics
    /// settles everything. `Ok(None)` if there is no free spot (the object stays put).
    pub fn move_to_clear_spot(
        &mut self,
        id: u32,
        seed: u64,
    ) -> Result<Option<Placement>, ActionError> {
        let body = self.body_on_table(id)?;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let Some((x, y, yaw)) = self.choose_clear_spot(id, &mut rng) else {
            return Ok(None);
        };
        let pose = upright(x, y, yaw);
        self.set_still(body, pose);
        self.physics.wake_up_all(true);
        let settle = self.settle();
        let position = self.objects[id as usize].pose.translation.to_array();
        Ok(Some(Placement {
            position,
            yaw,
            settle,
        }))
    }

    /// A clear spot for object `id` and a yaw for it, `(x, y, yaw)`, drawn with `rng` from the
    /// free spots of [`World::clear_spots`]; `None` if there is none.
    pub(crate) fn choose_clear_spot(
        &self,
        id: u32,
        rng: &mut ChaCha8Rng,
    ) -> Option<(f32, f32, f32)> {
        let free = self.clear_spots(id);
        if free.is_empty() {
            return None;
        }
        let (x, y) = free[rng.random_range(0..free.len())];
        let yaw = rng.random_range(0.0..std::f32::consts::TAU);
        Some((x, y, yaw))
    }

    /// Spots on a 1 cm grid of the placement region where object `id`, stood upright, keeps
    /// the scene's gap from every other object's footprint.
    fn clear_spots(&self, id: u32) -> Vec<(f32, f32)> {
        let radius = self.objects[id as usize].model.footprint_radius();
        let others: Vec<[f32; 4]> = self
            .objects
            .iter()
            .filter(|o| o.id != id && o.status == Status::OnTable)
            .filter_map(|o| o.body)
            .map(|b| self.footprint(b))
            .collect();
        let region = placement_region(&self.spec.table);
        let gap = self.spec.gap;
        let mut free = Vec::new();
        let step = 0.01;
        let mut y = region[1] + radius;
        while y <= region[3] - radius {
            let mut x = region[0] + radius;
            while x <= region[2] - radius {
                if others
                    .iter()
                    .all(|r| circle_clear_of_rect(x, y, radius + gap, r))
                {
                    free.push((x, y));
                }
                x += step;
            }
            y += step;
        }
        free
    }

    /// Stand an object upright at (`x`, `y`) with `yaw`, without physics (a turntable).
    pub fn place_upright(&mut self, id: u32, x: f32, y: f32, yaw: f32) -> Result<(), ActionError> {
        let body = self.body_on_table(id)?;
        let pose = upright(x, y, yaw);
        self.physics.bodies[body].set_position(pose, false);
        self.objects[id as usize].pose = pose;
        Ok(())
    }

    /// Let an object fall from just above (`x`, `y`) with `rotation` and come to rest, as a
    /// dropped or knocked-over object does: lying on its side, upside down, or back upright
    /// if that pose cannot stand. The lowest point of its hull starts 3 mm above the table.
    pub fn drop_at(
        &mut self,
        id: u32,
        x: f32,
        y: f32,
        rotation: Quat,
    ) -> Result<SettleReport, ActionError> {
        let body = self.body_on_table(id)?;
        let lowest = self.lowest(id, rotation);
        let lowest = if lowest.is_finite() { lowest } else { 0.0 };
        let pose = Pose::from_parts(Vec3::new(x, y, 0.003 - lowest), rotation);
        self.set_still(body, pose);
        self.objects[id as usize].pose = pose;
        self.physics.wake_up_all(true);
        Ok(self.settle())
    }

    /// Turn a resting object about the vertical through the world origin by `yaw` from
    /// `rest`, without physics (a turntable under an object lying as it came to rest). The
    /// capture drops objects at the origin and they settle within centimetres of it; one that
    /// rolled far would circle the origin, not turn in place.
    pub fn turn_from(&mut self, id: u32, rest: Pose, yaw: f32) -> Result<(), ActionError> {
        let body = self.body_on_table(id)?;
        let pose = Pose::from_rotation(Quat::from_rotation_z(yaw)) * rest;
        self.physics.bodies[body].set_position(pose, false);
        self.objects[id as usize].pose = pose;
        Ok(())
    }

    /// Put a body at `pose`, at rest.
    pub(crate) fn set_still(&mut self, body: RigidBodyHandle, pose: Pose) {
        let b = &mut self.physics.bodies[body];
        b.set_position(pose, true);
        b.set_linvel(Vec3::ZERO, true);
        b.set_angvel(Vec3::ZERO, true);
    }

    /// The lowest z of object `id`'s hull points turned by `rotation` (model origin at 0).
    pub(crate) fn lowest(&self, id: u32, rotation: Quat) -> f32 {
        hull_bounds(
            &self.objects[id as usize].model,
            Pose::from_rotation(rotation),
        )
        .0
        .z
    }

    /// Step physics until every object rests (or the time limit); objects that leave the
    /// table are taken out and reported.
    pub fn settle(&mut self) -> SettleReport {
        let mut report = SettleReport::default();
        let max_steps = (MAX_SETTLE_S / DT) as usize;
        let window = (REST_S / DT) as usize;
        let mut snapshot = self.body_poses();
        while report.steps < max_steps {
            self.physics.step();
            report.steps += 1;
            if report.steps % window != 0 {
                continue;
            }
            report.fell_off.extend(self.remove_fallen());
            let now = self.body_poses();
            let calm = now.iter().all(|(h, p)| {
                snapshot.iter().find(|(g, _)| g == h).is_some_and(|(_, q)| {
                    (p.translation - q.translation).length() < REST_MOVE_M
                        && p.rotation.angle_between(q.rotation) < REST_TURN_RAD
                })
            });
            snapshot = now;
            // At least two windows, so that a slow start (a tall object beginning to tip) is
            // not mistaken for rest.
            if calm && report.steps >= 2 * window {
                report.settled = true;
                break;
            }
        }
        report.fell_off.extend(self.remove_fallen());
        for o in &mut self.objects {
            if let Some(h) = o.body {
                o.pose = *self.physics.bodies[h].position();
            }
        }
        if !report.fell_off.is_empty() {
            // Scenes settle by the thousand in a study; a fall is a physics event, counted
            // for the caller's summary and detailed only with -v.
            events::count_fell_off(report.fell_off.len());
            tracing::debug!("objects fell off the table: {:?}", report.fell_off);
        }
        if !report.settled {
            tracing::debug!(
                "settling stopped at the step limit ({} steps)",
                report.steps
            );
        }
        report
    }

    fn body_poses(&self) -> Vec<(RigidBodyHandle, Pose)> {
        self.objects
            .iter()
            .filter_map(|o| o.body)
            .map(|h| (h, *self.physics.bodies[h].position()))
            .collect()
    }

    fn remove_fallen(&mut self) -> Vec<u32> {
        let [sx, sy] = self.spec.table.size;
        let mut fallen = Vec::new();
        for o in &mut self.objects {
            let Some(h) = o.body else { continue };
            let p = self.physics.bodies[h].translation();
            let off = p.z < -0.05 || p.x.abs() > sx / 2.0 + 0.02 || p.y.abs() > sy / 2.0 + 0.02;
            if off {
                self.physics.remove_body(h);
                o.body = None;
                o.status = Status::FellOff;
                fallen.push(o.id);
            }
        }
        fallen
    }

    pub(crate) fn body_on_table(&self, id: u32) -> Result<RigidBodyHandle, ActionError> {
        let o = self
            .objects
            .get(id as usize)
            .ok_or(ActionError::NoSuchObject(id))?;
        match (o.status, o.body) {
            (Status::OnTable, Some(b)) => Ok(b),
            (status, _) => Err(ActionError::NotOnTable { id, status }),
        }
    }

    /// The xy bounds `[x0, y0, x1, y1]` of a body's colliders.
    pub(crate) fn footprint(&self, body: RigidBodyHandle) -> [f32; 4] {
        let mut r = [
            f32::INFINITY,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NEG_INFINITY,
        ];
        for &c in self.physics.bodies[body].colliders() {
            let a = self.physics.colliders[c].compute_aabb();
            r = [
                r[0].min(a.mins.x),
                r[1].min(a.mins.y),
                r[2].max(a.maxs.x),
                r[3].max(a.maxs.y),
            ];
        }
        r
    }

    /// Current xy footprints of the objects on the table, `(id, [x0, y0, x1, y1])`.
    pub fn footprints(&self) -> Vec<(u32, [f32; 4])> {
        self.objects
            .iter()
            .filter_map(|o| o.body.map(|b| (o.id, self.footprint(b))))
            .collect()
    }
}

/// The box around `model`'s collision hull points placed at `pose`: its lowest and highest
/// corners (infinite for a model without hull points).
fn hull_bounds(model: &ObjectModel, pose: Pose) -> (Vec3, Vec3) {
    model
        .hulls
        .iter()
        .flatten()
        .map(|p| pose * Vec3::from_array(*p))
        .fold(
            (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
            |(lo, hi), p| (lo.min(p), hi.max(p)),
        )
}

/// The camera placement of [`World::default_camera`].
pub fn default_camera() -> Camera {
    let elevation = 40f32.to_radians();
    Camera::orbit(
        Intrinsics::default(),
        [0.0; 3],
        0.59 / elevation.sin(),
        elevation,
        0.0,
    )
}

pub(crate) fn upright(x: f32, y: f32, yaw: f32) -> Pose {
    Pose::from_parts(Vec3::new(x, y, 0.0005), Quat::from_rotation_z(yaw))
}

/// A static box (table, clutter): rendered with an exact slab test.
fn static_box(name: &str, lo: [f32; 3], hi: [f32; 3], rgb: [u8; 3]) -> Arc<ObjectModel> {
    let mut m = ObjectModel::new(
        name,
        name,
        cuboid(lo, hi, 0),
        vec![Surface { rgb, shiny: false }],
        Vec::new(),
        Origin::Procedural { seed: 0 },
    )
    .expect("a box is a valid model");
    m.exact_box = Some((lo, hi));
    Arc::new(m)
}

/// Boxes along the far and side edges (books, packages): static, never sorted.
fn edge_clutter(table: &TableSpec, rng: &mut ChaCha8Rng) -> Vec<(Arc<ObjectModel>, Pose)> {
    let [sx, sy] = table.size;
    let n = rng.random_range(2..=4);
    (0..n)
        .map(|k| {
            let size = [
                rng.random_range(0.06..0.2f32),
                rng.random_range(0.05..0.15f32),
                rng.random_range(0.03..0.18f32),
            ];
            let rgb = [
                rng.random_range(40..220u8),
                rng.random_range(40..220u8),
                rng.random_range(40..220u8),
            ];
            let (x, y) = match k % 3 {
                0 => (
                    rng.random_range(-sx * 0.4..sx * 0.4),
                    sy / 2.0 - size[1] / 2.0 - 0.01,
                ),
                1 => (
                    -sx / 2.0 + size[0] / 2.0 + 0.01,
                    rng.random_range(0.0..sy * 0.4),
                ),
                _ => (
                    sx / 2.0 - size[0] / 2.0 - 0.01,
                    rng.random_range(0.0..sy * 0.4),
                ),
            };
            let model = static_box(
                "clutter",
                [-size[0] / 2.0, -size[1] / 2.0, 0.0],
                [size[0] / 2.0, size[1] / 2.0, size[2]],
                rgb,
            );
            (model, Pose::translation(x, y, 0.0))
        })
        .collect()
}

/// Where objects go: `[x0, y0, x1, y1]`, the part of the table the default camera sees well
/// (objects in mOSD stand 0.6–0.9 m from the camera).
fn placement_region(table: &TableSpec) -> [f32; 4] {
    let [sx, sy] = table.size;
    let hx = (sx / 2.0 - 0.06).min(0.36);
    let y0 = (-sy / 2.0 + 0.06).max(-0.30);
    let y1 = (sy / 2.0 - 0.06).min(0.25);
    [-hx, y0, hx, y1]
}

/// Random sequential placement of discs with the given radii, `gap` apart, inside `region`.
fn scatter_apart(
    radii: &[f32],
    region: &[f32; 4],
    gap: f32,
    rng: &mut ChaCha8Rng,
) -> Vec<(f32, f32)> {
    let mut placed: Vec<(f32, f32, f32)> = Vec::new();
    for &r in radii {
        let mut ok = None;
        for _ in 0..2000 {
            if region[2] - region[0] < 2.0 * r || region[3] - region[1] < 2.0 * r {
                break;
            }
            let x = rng.random_range(region[0] + r..=region[2] - r);
            let y = rng.random_range(region[1] + r..=region[3] - r);
            if placed
                .iter()
                .all(|&(px, py, pr)| (px - x).hypot(py - y) >= pr + r + gap)
            {
                ok = Some((x, y));
                break;
            }
        }
        match ok {
            Some((x, y)) => placed.push((x, y, r)),
            None => break,
        }
    }
    placed.into_iter().map(|(x, y, _)| (x, y)).collect()
}

/// Initial poses for a heap: a tight disc of drop points, some objects upright and some on
/// their side, stacked in z so that nothing starts interpenetrating.
fn heap(models: &[Arc<ObjectModel>], table: &TableSpec, rng: &mut ChaCha8Rng) -> Vec<Pose> {
    let area: f32 = models
        .iter()
        .map(|m| std::f32::consts::PI * m.footprint_radius().powi(2))
        .sum();
    let region = placement_region(table);
    let spread = (area * 0.5 / std::f32::consts::PI).sqrt().max(0.05);
    let centre = (
        0.5 * (region[0] + region[2]) + rng.random_range(-0.05..0.05f32),
        0.5 * (region[1] + region[3]) + rng.random_range(-0.05..0.05f32),
    );
    // Occupied columns so far: (x, y, radius, top z).
    let mut columns: Vec<(f32, f32, f32, f32)> = Vec::new();
    let mut poses = Vec::with_capacity(models.len());
    for m in models {
        let yaw = Quat::from_rotation_z(rng.random_range(0.0..std::f32::consts::TAU));
        let lying = rng.random_bool(0.4);
        let tilt = if lying {
            Quat::from_rotation_x(std::f32::consts::FRAC_PI_2 + rng.random_range(-0.2..0.2f32))
        } else {
            Quat::from_rotation_x(rng.random_range(-0.15..0.15f32))
        };
        let rot = yaw * tilt;
        let (lo, hi) = hull_bounds(m, Pose::from_rotation(rot));
        let r = 0.5 * (hi.x - lo.x).max(hi.y - lo.y);
        let a = rng.random_range(0.0..std::f32::consts::TAU);
        let d = spread * rng.random::<f32>().sqrt();
        let (x, y) = (centre.0 + d * a.cos(), centre.1 + d * a.sin());
        let floor = columns
            .iter()
            .filter(|c| (c.0 - x).hypot(c.1 - y) < c.2 + r)
            .map(|c| c.3)
            .fold(0.0f32, f32::max)
            + 0.005;
        let cx = x - 0.5 * (lo.x + hi.x);
        let cy = y - 0.5 * (lo.y + hi.y);
        let z = floor - lo.z;
        columns.push((x, y, r, floor + (hi.z - lo.z)));
        poses.push(Pose::from_parts(Vec3::new(cx, cy, z), rot));
    }
    poses
}

fn insert_body(
    physics: &mut PhysicsWorld,
    model: &ObjectModel,
    pose: Pose,
) -> Result<RigidBodyHandle, SceneError> {
    let bad = || SceneError::Collider {
        instance: model.instance.clone(),
    };
    let hulls: Vec<SharedShape> = model
        .hulls
        .iter()
        .map(|h| {
            let pts: Vec<Vec3> = h.iter().map(|p| Vec3::from_array(*p)).collect();
            SharedShape::convex_hull(&pts).ok_or_else(bad)
        })
        .collect::<Result<_, _>>()?;
    let collider = if hulls.len() == 1 {
        ColliderBuilder::new(hulls.into_iter().next().ok_or_else(bad)?)
    } else {
        ColliderBuilder::compound(hulls.into_iter().map(|s| (Pose::IDENTITY, s)).collect())
    };
    let (body, _) = physics.insert(
        RigidBodyBuilder::dynamic()
            .pose(pose)
            .linear_damping(0.3)
            .angular_damping(0.8)
            .can_sleep(false),
        collider.density(DENSITY).friction(0.7).restitution(0.05),
    );
    Ok(body)
}

fn circle_clear_of_rect(x: f32, y: f32, r: f32, rect: &[f32; 4]) -> bool {
    let dx = (rect[0] - x).max(0.0).max(x - rect[2]);
    let dy = (rect[1] - y).max(0.0).max(y - rect[3]);
    dx * dx + dy * dy >= r * r
}
