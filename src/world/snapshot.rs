//! Snapshots of an [`EffectSet`] or a whole [`World`]: in memory (`Clone`, no feature) and, with
//! feature `serde`, as a serializable value for any serde format (save games, rollback over a
//! network).
//!
//! A snapshot holds everything a step reads: every effect's state with its warm starts and
//! solver caches, the forces queued for the next stage 1, and (for a [`World`]) rapier's sets
//! (bodies, colliders, joints, islands, broad and narrow phase with its contact manifolds).
//! rapier's `PhysicsPipeline` and `CollisionPipeline` are workspaces and are not part of it: a
//! restored world gets fresh ones. Stepping a restored world gives bitwise the positions the
//! original gave from the same point (`tests/snapshot.rs` checks every vertex and body over 120
//! frames of a game scene, in memory and through bytes).
//!
//! ```
//! use pliant::prelude::*;
//!
//! let mut world = World::new();
//! world.physics.insert(
//!     RigidBodyBuilder::dynamic().translation(Vector::new(0.0, 2.0, 0.0)),
//!     ColliderBuilder::ball(0.5),
//! );
//! let saved = world.clone(); // a snapshot
//! for _ in 0..10 {
//!     world.step();
//! }
//! world = saved; // rolled back
//! assert_eq!(world.steps(), 0);
//! ```

use rapier3d::pipeline::{CollisionPipeline, PhysicsPipeline, PhysicsWorld};

use super::set::Slot;
use super::{EffectSet, World};
use crate::error::{PliantError, Result};

impl EffectSet {
    /// A copy of the set and all its effects (a snapshot in memory); restore it by assigning it
    /// back. Cost: one copy of every effect's state.
    ///
    /// # Errors
    /// [`PliantError::NotSnapshottable`] naming the first effect that cannot be copied (see
    /// [`EffectClone`](super::EffectClone)).
    pub fn try_clone(&self) -> Result<EffectSet> {
        let copies = self.map_effects(
            |e| e.clone_effect(),
            "it is not Clone (EffectClone::clone_effect returned None)",
        )?;
        let slots = copies
            .into_iter()
            .zip(&self.slots)
            .map(|((generation, effect), s)| Slot {
                generation,
                effect,
                ledger: s.ledger.clone(),
            })
            .collect();
        Ok(EffectSet {
            slots,
            live: self.live,
            ledger: self.ledger.clone(),
            saved_forces: self.saved_forces.clone(),
            rapier_stepped: self.rapier_stepped,
            timings: self.timings.clone(),
            surface_params: self.surface_params,
            surface_stats: self.surface_stats,
            // Refilled at the start of every slice that meets: nothing to carry.
            previous: Vec::new(),
            exchanged: Vec::new(),
            exchanged_last: self.exchanged_last.clone(),
        })
    }

    /// Each slot's generation and `f` of its effect (`None` for an empty slot); an effect for
    /// which `f` gives `None` fails with [`PliantError::NotSnapshottable`] saying `what`.
    pub(super) fn map_effects<T>(
        &self,
        f: impl Fn(&dyn super::Effect) -> Option<T>,
        what: &'static str,
    ) -> Result<Vec<(u32, Option<T>)>> {
        self.slots
            .iter()
            .map(|s| {
                let Some(e) = s.effect.as_deref() else {
                    return Ok((s.generation, None));
                };
                let copy = f(e).ok_or(PliantError::NotSnapshottable {
                    effect: e.name(),
                    what,
                })?;
                Ok((s.generation, Some(copy)))
            })
            .collect()
    }
}

impl Clone for EffectSet {
    /// [`EffectSet::try_clone`].
    ///
    /// # Panics
    /// If an effect cannot be copied ([`EffectSet::try_clone`] returns the error instead).
    fn clone(&self) -> Self {
        self.try_clone()
            .unwrap_or_else(|e| panic!("EffectSet::clone: {e}"))
    }
}

/// rapier's world without its workspaces (the pipelines, which a step refills).
fn copy_physics(p: &PhysicsWorld) -> PhysicsWorld {
    PhysicsWorld {
        gravity: p.gravity,
        integration_parameters: p.integration_parameters,
        physics_pipeline: PhysicsPipeline::new(),
        collision_pipeline: CollisionPipeline::new(),
        islands: p.islands.clone(),
        broad_phase: p.broad_phase.clone(),
        narrow_phase: p.narrow_phase.clone(),
        bodies: p.bodies.clone(),
        colliders: p.colliders.clone(),
        impulse_joints: p.impulse_joints.clone(),
        multibody_joints: p.multibody_joints.clone(),
        soft_bodies: p.soft_bodies.clone(),
        ccd_solver: p.ccd_solver.clone(),
    }
}

impl World {
    /// A copy of the world: rapier's sets and every effect (a snapshot in memory); restore it
    /// by assigning it back. rapier's pipelines are workspaces: the copy gets fresh ones.
    ///
    /// # Errors
    /// [`PliantError::NotSnapshottable`] naming the first effect that cannot be copied.
    pub fn try_clone(&self) -> Result<World> {
        Ok(World {
            physics: copy_physics(&self.physics),
            effects: self.effects.try_clone()?,
            queries_fresh: self.queries_fresh,
            steps: self.steps,
            time: self.time,
        })
    }
}

impl Clone for World {
    /// [`World::try_clone`].
    ///
    /// # Panics
    /// If an effect cannot be copied ([`World::try_clone`] returns the error instead).
    fn clone(&self) -> Self {
        self.try_clone()
            .unwrap_or_else(|e| panic!("World::clone: {e}"))
    }
}

#[cfg(feature = "serde")]
pub use saved::{EffectRegistry, SavedEffect, SavedEffectSet, SavedWorld};

#[cfg(feature = "serde")]
mod saved;
