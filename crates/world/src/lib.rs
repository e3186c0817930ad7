//! A simulated table top: object meshes (loaded and procedural), physically settled scenes, a
//! virtual structured-light depth camera with realistic noise, exact ground truth, and the two
//! actions of Algorithm 1 (pick into a bin, move to a clear spot).
//!
//! Output is a [`gpsort_cloud::Cloud`] like a real sensor's plus labels. This crate knows nothing
//! about segmentation, descriptors, classifiers or policies: it is the world, not the robot.
//!
//! Start with [`World::new`] (a scene from a library of [`ObjectModel`]s, from
//! [`procedural::library`] and/or [`load_library`]), look with [`World::observe`] and act with
//! [`World::pick`] and [`World::move_to_clear_spot`] (an oracle hand), or with [`World::pick_with`]
//! and [`World::move_with`] and a [`Hand`] that fails the way real ones do ([`hand`]). [`capture::capture`] is the training
//! capture protocol; [`realism::measure`] compares simulated and real scenes.

pub mod capture;
pub mod distractors;
pub mod events;
pub mod hand;
pub mod load;
pub mod mesh;
pub mod model;
pub mod procedural;
mod raybins;
pub mod realism;
pub mod sensor;
pub mod truth;
pub mod world;

pub use hand::{
    Disturbance, DisturbanceKind, Grasp, Hand, HandModel, Landing, MoveOutcome, PickOutcome,
};
pub use load::{LoadedMesh, MeshError, MeshOptions, MeshWarning, load_mesh};
pub use mesh::{Mesh, UpAxis};
pub use model::{Category, Library, ModelError, ObjectModel, Origin, Surface, load_library};
pub use sensor::{Camera, Frame, Intrinsics, NoiseModel, RenderItem, render};
pub use truth::{GroundTruth, ObjectTruth, Observation, PoseTruth};
pub use world::{
    ActionError, Arrangement, Placement, SceneError, SceneSpec, SettleReport, Status, TableSpec,
    World, WorldObject, object_label, object_of_label,
};

/// Re-exported so callers can build poses and cameras without naming the physics crates.
pub use rapier3d::math::{Pose, Rotation as Quat, Vec3};
