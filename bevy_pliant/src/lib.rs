//! `bevy_pliant`: pliant's cloth, FEM soft bodies, shape-matching bodies and shallow water in a
//! Bevy game that uses `bevy_rapier3d`.
//!
//! pliant's effects are stepped around bevy_rapier's own rapier step, in the schedule
//! bevy_rapier runs in:
//!
//! ```text
//! PhysicsSet::SyncBackend      bevy_rapier: components -> rapier (bodies get their handles)
//! PliantSet::Insert            new PliantBody entities -> effects (pins mapped to rapier bodies)
//! PliantSet::BeforeRigid       pliant stage 1: forces for the coming rapier step
//! PhysicsSet::StepSimulation   bevy_rapier: rapier's PhysicsPipeline::step
//! PliantSet::AfterRigid        pliant stage 3: effects advance, impulses on rapier bodies;
//!                              PliantDiagnostics refreshed
//! PhysicsSet::Writeback        bevy_rapier: rapier -> Transform, Velocity
//! PostUpdate: PliantSet::SyncMeshes   each effect's Mesh asset rewritten in place
//! ```
//!
//! Each rapier context entity (the one with `RapierContextSimulation`) gets a
//! [`PliantEffects`] component holding its [`EffectSet`]; several contexts are supported, each
//! stepping its own effects. See the README for the timestep-mode contract.
//!
//! ```no_run
//! use bevy::prelude::*;
//! use bevy_pliant::prelude::*;
//! use bevy_rapier3d::prelude::*;
//!
//! App::new()
//!     .add_plugins((RapierPhysicsPlugin::<NoUserData>::default(), PliantPlugin::default()))
//!     .add_systems(Startup, |mut commands: Commands| {
//!         let pole = commands
//!             .spawn((RigidBody::Fixed, Collider::cuboid(0.05, 1.5, 0.05), Transform::default()))
//!             .id();
//!         let flag = ClothBuilder::grid(Vec3::new(0.0, 1.5, 0.0), Vec3::X * 0.1, Vec3::NEG_Y * 0.1, 12, 8);
//!         commands.spawn(PliantBody::cloth(flag).attach_here(0, pole).attach_here(84, pole));
//!     });
//! ```

mod spawn;
mod step;
mod sync;

use bevy::app::{App, Plugin, PostUpdate};
use bevy::ecs::intern::Interned;
use bevy::ecs::prelude::*;
use bevy::ecs::schedule::ScheduleLabel;
use bevy_rapier3d::plugin::PhysicsSet;

pub use pliant;
pub use spawn::{PliantBody, PliantEffectKind};
pub use step::{timestep_contract, PliantEffects, TimestepSupport};

/// The usual imports: the plugin, its components, and pliant's builders.
pub mod prelude {
    pub use crate::{
        PliantBody, PliantDiagnostics, PliantEffectKind, PliantEffects, PliantPlugin, PliantSet,
    };
    pub use pliant::cloth::{Cloth, ClothBuilder, ClothParameters, ClothSolver};
    pub use pliant::fem::{FemBody, FemParameters, Material, Model, TetMesh};
    pub use pliant::mesh::TriMesh;
    pub use pliant::rigid::{ShapeMatchBody, ShapeMatchParameters};
    pub use pliant::water::{ShallowWater, ShallowWaterParameters};
}

/// What an effect's last step measured, on its entity (refreshed after each stage 3), or why it
/// could not be built.
#[derive(Component, Clone, Debug, Default)]
pub struct PliantDiagnostics {
    /// The effect's name (`Effect::name`).
    pub name: &'static str,
    /// The effect's diagnostics: health, contact count, its solver's accuracy measures.
    pub diagnostics: pliant::Diagnostics,
    /// Its timing in the last step (stage 1 and stage 3 durations, ledger entries refused).
    pub timing: pliant::EffectTiming,
    /// Rapier steps bevy_rapier ran in the last tick of this effect's context.
    pub rapier_steps: usize,
    /// The time step pliant's stage 3 advanced by in the last tick (s; 0 if no rapier step ran).
    pub dt: f32,
    /// The build error, if the effect could not be built (the entity then has no effect).
    pub error: Option<String>,
}

/// pliant's system sets, in the schedule bevy_rapier runs in (except [`PliantSet::SyncMeshes`],
/// always in `PostUpdate`).
#[derive(SystemSet, Debug, Clone, PartialEq, Eq, Hash)]
pub enum PliantSet {
    /// Builds the effects of new [`PliantBody`] entities, after `PhysicsSet::SyncBackend`.
    Insert,
    /// pliant's stage 1 (forces), right before `PhysicsSet::StepSimulation`.
    BeforeRigid,
    /// pliant's stage 3 (effects advance, impulses), right after `PhysicsSet::StepSimulation`
    /// and before `PhysicsSet::Writeback`.
    AfterRigid,
    /// Rewrites each effect's `Mesh` asset in place (`PostUpdate`).
    SyncMeshes,
}

/// Runs pliant's effects around bevy_rapier's step. Use the same schedule as
/// `RapierPhysicsPlugin` (`PostUpdate` by default; [`PliantPlugin::in_fixed_schedule`] beside
/// `RapierPhysicsPlugin::in_fixed_schedule`).
pub struct PliantPlugin {
    schedule: Interned<dyn ScheduleLabel>,
}

impl Default for PliantPlugin {
    fn default() -> Self {
        Self {
            schedule: PostUpdate.intern(),
        }
    }
}

impl PliantPlugin {
    /// pliant's stages in `FixedUpdate` (where `RapierPhysicsPlugin::in_fixed_schedule` puts
    /// rapier's).
    pub fn in_fixed_schedule(self) -> Self {
        self.in_schedule(bevy::app::FixedUpdate)
    }

    /// pliant's stages in `schedule`: it must be the one bevy_rapier's systems run in.
    pub fn in_schedule(mut self, schedule: impl ScheduleLabel) -> Self {
        self.schedule = schedule.intern();
        self
    }
}

impl Plugin for PliantPlugin {
    fn build(&self, app: &mut App) {
        let s = self.schedule;
        app.configure_sets(
            s,
            (PliantSet::Insert, PliantSet::BeforeRigid)
                .chain()
                .after(PhysicsSet::SyncBackend)
                .before(PhysicsSet::StepSimulation),
        );
        app.configure_sets(
            s,
            PliantSet::AfterRigid
                .after(PhysicsSet::StepSimulation)
                .before(PhysicsSet::Writeback),
        );
        app.add_systems(s, spawn::insert_effects.in_set(PliantSet::Insert));
        app.add_systems(s, step::before_rigid.in_set(PliantSet::BeforeRigid));
        app.add_systems(
            s,
            (step::after_rigid, step::write_diagnostics)
                .chain()
                .in_set(PliantSet::AfterRigid),
        );
        app.configure_sets(
            PostUpdate,
            PliantSet::SyncMeshes.before(bevy::asset::AssetEventSystems),
        );
        if s == PostUpdate.intern() {
            app.configure_sets(
                PostUpdate,
                PliantSet::SyncMeshes.after(PliantSet::AfterRigid),
            );
        }
        app.add_systems(PostUpdate, sync::sync_meshes.in_set(PliantSet::SyncMeshes));
        app.add_observer(step::add_effect_set);
        app.add_observer(spawn::remove_effect);
    }
}
