//! scratch
use rapier3d::prelude::*;
use gpsort_world::*;
fn env(k: &str, d: f32) -> f32 { std::env::var(k).ok().and_then(|v| v.parse().ok()).unwrap_or(d) }
fn main() {
    let mut worst: f32 = 0.0; let mut unsettled = 0;
    for c in [Category::Bottle, Category::Bowl, Category::Mug, Category::MilkCarton, Category::JuiceBox] {
      for seed in 0..4 {
        let m = procedural::generate(c, seed).unwrap();
        let mut physics = PhysicsWorld::new();
        physics.gravity = Vec3::new(0.0, 0.0, -9.81);
        physics.integration_parameters.dt = 1.0/env("HZ", 120.0);
        physics.integration_parameters.length_unit = env("LU", 0.1);
        physics.integration_parameters.num_solver_iterations = env("IT", 8.0) as usize;
        physics.integration_parameters.warmstart_coefficient = env("WS", 1.0); physics.integration_parameters.num_internal_stabilization_iterations = env("SI", 1.0) as usize; physics.integration_parameters.num_internal_pgs_iterations = env("PI", 1.0) as usize; if env("COUL", 0.0) > 0.0 { physics.integration_parameters.friction_model = FrictionModel::Coulomb; }
        if env("HS", 0.0) > 0.0 { physics.insert(RigidBodyBuilder::fixed(), ColliderBuilder::new(SharedShape::halfspace(Vec3::Z)).friction(0.6)); } else { physics.insert(RigidBodyBuilder::fixed().translation(Vec3::new(0.0, 0.0, -0.015)), ColliderBuilder::cuboid(0.6, 0.5, 0.015).friction(0.6)); }
        let shapes: Vec<(Pose, SharedShape)> = m.hulls.iter().map(|h| { let pts: Vec<Vec3> = h.iter().map(|p| Vec3::from_array(*p)).collect(); (Pose::IDENTITY, SharedShape::convex_hull(&pts).unwrap()) }).collect();
        let (b, _) = physics.insert(RigidBodyBuilder::dynamic().pose(Pose::from_parts(Vec3::new(0.1,0.05,0.0005), Rotation::from_rotation_z(1.7 + seed as f32))).linear_damping(0.3).angular_damping(env("AD", 0.8)).can_sleep(false),
            ColliderBuilder::compound(shapes).density(250.0).friction(0.7).restitution(0.05));
        let steps = (3.0 * env("HZ", 120.0)) as usize;
        for _ in 0..steps { physics.step(); }
        let bb=&physics.bodies[b];
        let w = bb.angvel().length();
        worst = worst.max(w); if w > 0.05 || bb.linvel().length() > 0.004 { unsettled += 1; }
      }
    }
    println!("worst w {worst:.3} unsettled {unsettled}/20");
}
