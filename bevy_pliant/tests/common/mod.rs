//! Headless apps (MinimalPlugins, transforms, assets, meshes; no renderer; a manual clock so
//! each `app.update()` is one tick of 1/60 s) and the plain rapier loop they are compared with.

#![allow(dead_code)]

use std::time::Duration;

use bevy::app::App;
use bevy::asset::AssetPlugin;
use bevy::ecs::prelude::*;
use bevy::math::{Quat, Vec3};
use bevy::mesh::MeshPlugin;
use bevy::time::TimeUpdateStrategy;
use bevy::transform::components::{GlobalTransform, Transform};
use bevy::transform::TransformPlugin;
use bevy::MinimalPlugins;
use bevy_pliant::prelude::*;
use bevy_rapier3d::prelude::*;
use bevy_rapier3d::rapier::prelude as rp;

pub const DT: f32 = 1.0 / 60.0;

/// A headless app with bevy_rapier and pliant in `PostUpdate`, one rapier step of `DT` per
/// `update()`.
pub fn app() -> App {
    let mut app = App::new();
    app.add_plugins((
        MinimalPlugins,
        TransformPlugin,
        AssetPlugin::default(),
        MeshPlugin,
        RapierPhysicsPlugin::<NoUserData>::default(),
        PliantPlugin::default(),
    ));
    app.insert_resource(TimeUpdateStrategy::ManualDuration(Duration::from_secs_f64(
        1.0 / 60.0,
    )));
    app.insert_resource(TimestepMode::Fixed {
        dt: DT,
        substeps: 1,
    });
    app
}

/// The default context entity.
pub fn context(app: &mut App) -> Entity {
    let mut q = app
        .world_mut()
        .query_filtered::<Entity, With<DefaultRapierContext>>();
    q.single(app.world()).unwrap()
}

pub fn effects(app: &mut App) -> &PliantEffects {
    let c = context(app);
    app.world().get::<PliantEffects>(c).unwrap()
}

pub fn rapier_bodies(app: &mut App) -> &RapierRigidBodySet {
    let c = context(app);
    app.world().get::<RapierRigidBodySet>(c).unwrap()
}

pub fn handle_of(app: &mut App, e: Entity) -> rp::RigidBodyHandle {
    *rapier_bodies(app).entity2body().get(&e).unwrap()
}

/// A rigid body both sides build the same way.
#[derive(Clone, Copy)]
pub struct BodySpec {
    pub kind: rp::RigidBodyType,
    pub translation: Vec3,
    pub rotation: Quat,
    pub shape: Shape,
    pub density: f32,
    pub friction: f32,
}

#[derive(Clone, Copy)]
pub enum Shape {
    Ball(f32),
    Cuboid(Vec3),
}

impl BodySpec {
    pub fn spawn(&self, commands: &mut Commands) -> Entity {
        let rb = match self.kind {
            rp::RigidBodyType::Fixed => RigidBody::Fixed,
            rp::RigidBodyType::Dynamic => RigidBody::Dynamic,
            rp::RigidBodyType::KinematicPositionBased => RigidBody::KinematicPositionBased,
            rp::RigidBodyType::KinematicVelocityBased => RigidBody::KinematicVelocityBased,
            other => panic!("no bevy_rapier body type for {other:?}"),
        };
        let collider = match self.shape {
            Shape::Ball(r) => Collider::ball(r),
            Shape::Cuboid(h) => Collider::cuboid(h.x, h.y, h.z),
        };
        commands
            .spawn((
                rb,
                collider,
                ColliderMassProperties::Density(self.density),
                Friction::coefficient(self.friction),
                Transform::from_translation(self.translation).with_rotation(self.rotation),
            ))
            .id()
    }

    /// The pose bevy_rapier gives the body: from the entity's `GlobalTransform`, decomposed
    /// back into a translation and a rotation (as `init_rigid_bodies` does).
    pub fn pose(&self) -> rp::Pose {
        let t = Transform::from_translation(self.translation).with_rotation(self.rotation);
        let t = GlobalTransform::from(t).compute_transform();
        rp::Pose::from_parts(t.translation, t.rotation)
    }

    pub fn builders(&self) -> (rp::RigidBodyBuilder, rp::ColliderBuilder) {
        let shape = match self.shape {
            Shape::Ball(r) => rp::ColliderBuilder::ball(r),
            Shape::Cuboid(h) => rp::ColliderBuilder::cuboid(h.x, h.y, h.z),
        };
        (
            rp::RigidBodyBuilder::new(self.kind).pose(self.pose()),
            shape.density(self.density).friction(self.friction),
        )
    }
}

/// The plain loop: rapier's sets and pliant's `EffectSet::step` in place of
/// `PhysicsPipeline::step`.
pub struct Plain {
    pub pipeline: rp::PhysicsPipeline,
    pub params: rp::IntegrationParameters,
    pub gravity: Vec3,
    pub islands: rp::IslandManager,
    pub broad_phase: rp::BroadPhaseBvh,
    pub narrow_phase: rp::NarrowPhase,
    pub bodies: rp::RigidBodySet,
    pub colliders: rp::ColliderSet,
    pub impulse_joints: rp::ImpulseJointSet,
    pub multibody_joints: rp::MultibodyJointSet,
    pub soft_bodies: rp::SoftBodySet,
    pub ccd: rp::CCDSolver,
    pub effects: pliant::EffectSet,
}

impl Plain {
    /// The bodies in the order given (bodies first, then their colliders, as bevy_rapier
    /// inserts them in one tick), with the app's integration parameters and gravity.
    pub fn new(app: &mut App, specs: &[BodySpec]) -> (Plain, Vec<rp::RigidBodyHandle>) {
        let c = context(app);
        let mut params = app
            .world()
            .get::<RapierContextSimulation>(c)
            .unwrap()
            .integration_parameters;
        params.dt = DT;
        let gravity = app.world().get::<RapierConfiguration>(c).unwrap().gravity;
        let mut plain = Plain {
            pipeline: rp::PhysicsPipeline::new(),
            params,
            gravity,
            islands: rp::IslandManager::new(),
            broad_phase: rp::BroadPhaseBvh::new(),
            narrow_phase: rp::NarrowPhase::new(),
            bodies: rp::RigidBodySet::new(),
            colliders: rp::ColliderSet::new(),
            impulse_joints: rp::ImpulseJointSet::new(),
            multibody_joints: rp::MultibodyJointSet::new(),
            soft_bodies: rp::SoftBodySet::new(),
            ccd: rp::CCDSolver::new(),
            effects: pliant::EffectSet::new(),
        };
        let built: Vec<_> = specs.iter().map(|s| s.builders()).collect();
        let handles: Vec<_> = built
            .iter()
            .map(|(b, _)| plain.bodies.insert(b.clone()))
            .collect();
        for ((_, c), h) in built.into_iter().zip(&handles) {
            plain.colliders.insert_with_parent(c, *h, &mut plain.bodies);
        }
        (plain, handles)
    }

    pub fn step(&mut self) {
        self.effects
            .step(
                &mut self.pipeline,
                self.gravity,
                &self.params,
                &mut self.islands,
                &mut self.broad_phase,
                &mut self.narrow_phase,
                &mut self.bodies,
                &mut self.colliders,
                &mut self.impulse_joints,
                &mut self.multibody_joints,
                &mut self.soft_bodies,
                &mut self.ccd,
                &(),
                &(),
            )
            .unwrap();
    }
}

/// Spawns with a one-shot closure through the world's commands.
pub fn spawn_with<R>(app: &mut App, f: impl FnOnce(&mut Commands) -> R) -> R {
    let world = app.world_mut();
    let mut queue = bevy::ecs::world::CommandQueue::default();
    let r = {
        let mut commands = Commands::new(&mut queue, world);
        f(&mut commands)
    };
    queue.apply(world);
    r
}

pub fn bits(v: &[Vec3]) -> Vec<[u32; 3]> {
    v.iter()
        .map(|p| [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()])
        .collect()
}

pub fn pose_bits(p: &rp::Pose) -> [u32; 7] {
    let (t, r) = (p.translation, p.rotation);
    [t.x, t.y, t.z, r.x, r.y, r.z, r.w].map(f32::to_bits)
}

/// Largest coordinate difference between two point lists.
pub fn max_diff(a: &[Vec3], b: &[Vec3]) -> f32 {
    a.iter()
        .zip(b)
        .map(|(p, q)| (*p - *q).abs().max_element())
        .fold(0.0, f32::max)
}
