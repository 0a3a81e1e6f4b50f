//! Serializable snapshots (feature `serde`): [`SavedWorld`], [`SavedEffectSet`], the tagged
//! [`SavedEffect`] and the [`EffectRegistry`] that rebuilds user effects.

use std::collections::HashMap;

use rapier3d::dynamics::RigidBodyHandle;
use rapier3d::pipeline::PhysicsWorld;
use serde::{Deserialize, Serialize};

use super::copy_physics;
use crate::coupling::SurfaceContactParameters;
use crate::error::{PliantError, Result};
use crate::math::Vector;
use crate::world::context::Ledger;
use crate::world::set::Slot;
use crate::world::{Effect, EffectSet, World};

/// One effect of a serialized snapshot: pliant's effects by kind, user effects as a tag and
/// bytes ([`Effect::to_saved`]).
#[derive(Clone, Serialize, Deserialize)]
#[non_exhaustive]
pub enum SavedEffect {
    /// A [`Cloth`](crate::cloth::Cloth).
    #[cfg(feature = "cloth")]
    Cloth(Box<crate::cloth::Cloth>),
    /// A [`FemBody`](crate::fem::FemBody).
    #[cfg(feature = "fem")]
    Fem(Box<crate::fem::FemBody>),
    /// A [`ShallowWater`](crate::water::ShallowWater).
    #[cfg(feature = "water")]
    Water(Box<crate::water::ShallowWater>),
    /// An [`ImpulseBody`](crate::rigid::ImpulseBody).
    Impulse(Box<crate::rigid::ImpulseBody>),
    /// A [`ShapeMatchBody`](crate::rigid::ShapeMatchBody).
    #[cfg(feature = "shape-matching")]
    ShapeMatch(Box<crate::rigid::ShapeMatchBody>),
    /// A user effect: the tag it is registered under in an [`EffectRegistry`] and its state in
    /// whatever encoding the effect chose (the registered loader reads it back).
    User {
        /// The loader's tag (a stable name, not the type's path).
        tag: String,
        /// The effect's state.
        bytes: Vec<u8>,
    },
}

type Loader = Box<dyn Fn(&[u8]) -> Result<Box<dyn Effect>> + Send + Sync>;

/// How to rebuild user effects from [`SavedEffect::User`]: a loader per tag. pliant's own
/// effects need no registration.
///
/// ```
/// # #[cfg(feature = "serde")] {
/// use pliant::prelude::*;
/// use pliant::world::{EffectRegistry, SavedEffect};
///
/// #[derive(Clone)]
/// struct Wind { accel: f32 }
/// impl Effect for Wind {
///     fn to_saved(&self) -> Option<SavedEffect> {
///         Some(SavedEffect::User { tag: "wind".into(), bytes: self.accel.to_le_bytes().to_vec() })
///     }
/// }
///
/// let mut registry = EffectRegistry::new();
/// registry.register("wind", |bytes| {
///     let accel = f32::from_le_bytes(bytes.try_into().map_err(|_| {
///         pliant::PliantError::Snapshot { reason: "wind: 4 bytes expected".into() }
///     })?);
///     Ok(Box::new(Wind { accel }))
/// });
/// let mut effects = EffectSet::new();
/// let wind = effects.insert(Wind { accel: 2.0 });
/// let saved = effects.save().unwrap();
/// let back = EffectSet::load(saved, &registry).unwrap();
/// assert_eq!(back[wind].accel, 2.0);
/// # }
/// ```
#[derive(Default)]
pub struct EffectRegistry {
    loaders: HashMap<String, Loader>,
}

impl EffectRegistry {
    /// No user loaders (enough for sets holding only pliant's effects).
    pub fn new() -> Self {
        Self::default()
    }

    /// Registers the loader of the user effects saved under `tag` (replacing any before it).
    pub fn register(
        &mut self,
        tag: impl Into<String>,
        loader: impl Fn(&[u8]) -> Result<Box<dyn Effect>> + Send + Sync + 'static,
    ) -> &mut Self {
        self.loaders.insert(tag.into(), Box::new(loader));
        self
    }

    fn rebuild(&self, saved: SavedEffect) -> Result<Box<dyn Effect>> {
        Ok(match saved {
            #[cfg(feature = "cloth")]
            SavedEffect::Cloth(e) => e,
            #[cfg(feature = "fem")]
            SavedEffect::Fem(e) => e,
            #[cfg(feature = "water")]
            SavedEffect::Water(e) => e,
            SavedEffect::Impulse(e) => e,
            #[cfg(feature = "shape-matching")]
            SavedEffect::ShapeMatch(e) => e,
            SavedEffect::User { tag, bytes } => {
                let load = self
                    .loaders
                    .get(&tag)
                    .ok_or_else(|| PliantError::Snapshot {
                        reason: format!("no loader registered for user effect tag {tag:?}"),
                    })?;
                load(&bytes)?
            }
        })
    }
}

/// A serializable snapshot of an [`EffectSet`] ([`EffectSet::save`], [`EffectSet::load`]).
#[derive(Clone, Serialize, Deserialize)]
pub struct SavedEffectSet {
    slots: Vec<(u32, Option<SavedEffect>)>,
    live: usize,
    ledger: Ledger,
    saved_forces: Vec<(RigidBodyHandle, Vector, Vector)>,
    rapier_stepped: bool,
    surface_params: SurfaceContactParameters,
    /// The contact pass's impulses of the last frame (its support damping's `J_prev`).
    #[serde(default)]
    exchanged_last: Vec<((usize, usize), Vector)>,
}

impl EffectSet {
    /// A serializable snapshot of the set (feature `serde`): every effect through
    /// [`Effect::to_saved`], and the forces queued for the next stage 1. Handles stay valid in
    /// the set [`EffectSet::load`] rebuilds. Cost: one copy of every effect's state.
    ///
    /// # Errors
    /// [`PliantError::NotSnapshottable`] naming the first effect whose `to_saved` is `None`.
    pub fn save(&self) -> Result<SavedEffectSet> {
        let slots = self.map_effects(|e| e.to_saved(), "Effect::to_saved returned None")?;
        Ok(SavedEffectSet {
            slots,
            live: self.live,
            ledger: self.ledger.clone(),
            saved_forces: self.saved_forces.clone(),
            rapier_stepped: self.rapier_stepped,
            surface_params: self.surface_params,
            exchanged_last: self.exchanged_last.clone(),
        })
    }

    /// The set a [`SavedEffectSet`] was taken of; user effects are rebuilt by `registry`.
    /// Timings and contact statistics start empty.
    ///
    /// # Errors
    /// [`PliantError::Snapshot`] for a user effect whose tag has no loader, or the loader's
    /// error.
    pub fn load(saved: SavedEffectSet, registry: &EffectRegistry) -> Result<EffectSet> {
        let mut slots = Vec::with_capacity(saved.slots.len());
        for (generation, effect) in saved.slots {
            slots.push(Slot {
                generation,
                effect: effect.map(|e| registry.rebuild(e)).transpose()?,
                ledger: Ledger::default(),
            });
        }
        Ok(EffectSet {
            slots,
            live: saved.live,
            ledger: saved.ledger,
            saved_forces: saved.saved_forces,
            rapier_stepped: saved.rapier_stepped,
            surface_params: saved.surface_params,
            exchanged_last: saved.exchanged_last,
            ..EffectSet::default()
        })
    }
}

/// A serializable snapshot of a [`World`] ([`World::save`], [`World::load`]): rapier's world
/// through its own serde support (without its pipelines, which are workspaces) and the effects.
#[derive(Serialize, Deserialize)]
pub struct SavedWorld {
    physics: PhysicsWorld,
    effects: SavedEffectSet,
    queries_fresh: bool,
    steps: u64,
    time: f64,
}

impl World {
    /// A serializable snapshot of the world (feature `serde`): rapier's sets and
    /// [`EffectSet::save`]. Cost: one copy of rapier's sets and every effect.
    ///
    /// # Errors
    /// [`PliantError::NotSnapshottable`] naming the first effect that does not save itself.
    pub fn save(&self) -> Result<SavedWorld> {
        Ok(SavedWorld {
            physics: copy_physics(&self.physics),
            effects: self.effects.save()?,
            queries_fresh: self.queries_fresh,
            steps: self.steps,
            time: self.time,
        })
    }

    /// The world a [`SavedWorld`] was taken of, with fresh rapier pipelines; user effects are
    /// rebuilt by `registry`.
    ///
    /// # Errors
    /// As [`EffectSet::load`].
    pub fn load(saved: SavedWorld, registry: &EffectRegistry) -> Result<World> {
        Ok(World {
            physics: saved.physics,
            effects: EffectSet::load(saved.effects, registry)?,
            queries_fresh: saved.queries_fresh,
            steps: saved.steps,
            time: saved.time,
        })
    }
}
