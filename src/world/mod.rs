//! The pipeline: [`World`], [`EffectSet`], the [`Effect`] trait, the [`StepContext`] and its
//! impulse/force ledger.
//!
//! One frame, top to bottom:
//!
//! ```text
//! World::step()
//!   1. before_rigid every effect, in insertion order: forces rapier should integrate this
//!                   frame (buoyancy, force fields) go into the ledger
//!      apply        ledger -> rapier: add_force / add_torque on dynamic bodies
//!   2. rigid        rapier's PhysicsPipeline::step
//!                   the forces of stage 1 are taken back out (they last exactly one step)
//!   3. after_rigid  every effect advances (its own substeps) against the new collider poses;
//!                   contact reactions go into the ledger as impulses
//!      meet         effects' published surfaces (Effect::surface) that come near each other:
//!                   stage 3 is cut into slices (Effect::after_rigid_slice), each followed by
//!                   the contact pass between them (coupling::resolve_surface_contacts)
//!      apply        ledger -> rapier: impulses on dynamic bodies, in the order they were pushed,
//!                   then displacements (StepContext::displace_body)
//! ```
//!
//! Users with their own rapier loop call [`EffectSet::before_rigid`] and
//! [`EffectSet::after_rigid`] around their own `PhysicsPipeline::step`, lending their sets
//! through a [`RapierView`].

mod context;
mod diagnostics;
mod effect;
mod host;
mod lifecycle;
mod meet;
mod set;
pub(crate) mod sleep;
mod snapshot;
mod view;

pub use context::{Stage, StepContext, MAX_VELOCITY_CHANGE};
pub use diagnostics::{Diagnostics, EffectTiming, Health, Measure, StepTimings};
pub use effect::{Effect, EffectClone, FrameSlice, PublishedSurface};
pub use lifecycle::{Lifecycle, ParticleState, Rollback};
pub use set::{EffectHandle, EffectId, EffectSet};
pub use sleep::{Sleep, SleepState};
#[cfg(feature = "serde")]
pub use snapshot::{EffectRegistry, SavedEffect, SavedEffectSet, SavedWorld};
pub use view::RapierView;

use std::time::Instant;

use rapier3d::pipeline::{EventHandler, PhysicsHooks, PhysicsWorld};

use crate::error::Result;
use crate::math::Real;
use set::check_dt;

/// API. `effects` holds the cloth, soft bodies, water and user effects.
pub struct World {
    /// rapier's world: bodies, colliders, joints, integration parameters, gravity.
    pub physics: PhysicsWorld,
    /// pliant's effects, stepped in insertion order.
    pub effects: EffectSet,
    queries_fresh: bool,
    steps: u64,
    time: f64,
}

impl Default for World {
    fn default() -> Self {
        Self::new()
    }
}

impl World {
    /// An empty world with rapier's defaults (gravity `(0, -9.81, 0)`, `dt = 1/60`).
    pub fn new() -> Self {
        Self::from_physics(PhysicsWorld::new())
    }

    /// Wraps an existing rapier world.
    pub fn from_physics(physics: PhysicsWorld) -> Self {
        Self {
            physics,
            effects: EffectSet::new(),
            queries_fresh: false,
            steps: 0,
            time: 0.0,
        }
    }

    /// Advances one frame of `physics.integration_parameters.dt` seconds.
    ///
    /// # The coupling contract
    ///
    /// - **Stage 1, before rapier's step.** Effects read the bodies and collider poses as rapier
    ///   left them at the end of the previous frame, and *write forces* (buoyancy, force fields,
    ///   and the support of pliant bodies resting on rapier bodies: pliant's rigid bodies push
    ///   the reaction of their last substep's contacts, see
    ///   [the coupling layer](crate::coupling#rigid-bodies-impulsebody-and-shapematchbody);
    ///   and the support of rapier bodies resting on FEM bodies, taken back in stage 3 as the
    ///   substeps' contacts replace it, see
    ///   [co-integration](crate::coupling#fem-soft-bodies-and-rapier-bodies-co-integration)).
    ///   The forces are added to the dynamic bodies' user forces for this one step and taken back
    ///   out right after it, so forces you set on a body yourself are kept.
    /// - **Stage 2, rapier's step.** rapier integrates its bodies, with those forces, and solves
    ///   its own contacts and joints. pliant's deformables are not rapier colliders: rapier's
    ///   bodies feel them only through the forces and impulses of stages 1 and 3.
    /// - **Stage 3, after rapier's step.** Effects read the *new* collider poses and body
    ///   velocities and advance their own state (with their own substeps) against them. Contacts
    ///   with dynamic bodies push *impulses*, equal and opposite to what the effect's vertices
    ///   received, at the contact points, less whatever the effect already pushed on that body
    ///   as a stage-1 force for the same contact (the rigid bodies' support, see
    ///   [`crate::coupling`]); they are applied to the bodies' velocities at the end of the
    ///   stage. Momentum exchanged in a contact balances (force plus impulse). An effect that
    ///   integrates a body's motion inside its own substeps (the FEM soft body's co-integrated
    ///   contacts, which sum a body's impulses over the frame's substeps and queue them once)
    ///   also queues the *displacement* its impulses imply by the end of the frame
    ///   ([`StepContext::displace_body`]): applied after the impulses, it moves the body without
    ///   changing its velocity, so the body is where the substepped contact put it instead of
    ///   one frame late.
    /// - **The one-frame lag.** A rigid body's reaction to a stage-3 contact changes its velocity
    ///   now but its position only in the next rapier step; and a deformable sees a body's motion
    ///   of frame *n* only in stage 3 of frame *n*. Contacts are therefore resolved against
    ///   poses that are at most one frame old. Fast relative motion (more than about the
    ///   effect's contact margin per frame) should be handled with the effect's substeps.
    /// - Within a stage, effects are independent: each sees rapier's bodies as the stage found
    ///   them plus the impulses it queued itself ([`StepContext::body_velocity_at`]), so with
    ///   feature `parallel` they run side by side on rayon's pool, heaviest first (by their
    ///   last time), each with its own loops on one thread; a single effect, or one heavier than
    ///   an even share of the threads, runs alone with its loops split. Their ledgers are applied in
    ///   insertion order, each in the order it was pushed, so a scene replays bitwise
    ///   identically, whatever the thread count.
    /// - Nothing non-finite reaches rapier: an effect whose state turns non-finite stops
    ///   ([`Health::Stopped`]) and the ledger refuses non-finite entries. Whatever an effect
    ///   pushed in the stage in which it stopped (the frame that went wrong: a blow-up, an
    ///   energy-budget breach) is discarded, so rapier's bodies move as if the effect had not
    ///   been there that frame ([`EffectTiming::discarded`] counts it); the velocity its stage-1
    ///   forces gave the bodies in rapier's step is taken back off them.
    /// - A zero `dt` is a no-op (nothing moves, rapier is not stepped).
    /// - **Hosts with their own loop** ([`EffectSet::step`], or [`EffectSet::before_rigid`] and
    ///   [`EffectSet::after_rigid`] around their own `PhysicsPipeline::step`): the forces of
    ///   stage 1 stay on the bodies until the next stage 3, whatever `dt` that call gets, so they
    ///   act on every rapier step the host runs in between: none if it ran none (stage 3 with
    ///   `dt = 0` takes them off and advances nothing), several if it ran several (the effects
    ///   still advance by one frame's `dt`). A second stage 1 with no stage 3 between takes the
    ///   first one's forces off before adding its own. Run exactly one rapier step between the
    ///   two stages for the contract above.
    /// - With no effects, this is rapier's `PhysicsWorld::step` and nothing else.
    ///
    /// # Panics
    /// If `dt` is negative or not finite; [`World::try_step`] returns the error instead.
    pub fn step(&mut self) {
        if let Err(e) = self.try_step() {
            panic!("World::step: {e}");
        }
    }

    /// [`World::step`], returning an error for a negative or non-finite `dt`.
    ///
    /// # Errors
    /// [`PliantError::BadParameter`](crate::PliantError::BadParameter) naming `dt`.
    pub fn try_step(&mut self) -> Result<()> {
        self.step_with_events(&(), &())
    }

    /// [`World::try_step`] with rapier physics hooks and an event handler.
    ///
    /// # Errors
    /// [`PliantError::BadParameter`](crate::PliantError::BadParameter) naming `dt`.
    pub fn step_with_events(
        &mut self,
        hooks: &dyn PhysicsHooks,
        events: &dyn EventHandler,
    ) -> Result<()> {
        let dt = self.physics.integration_parameters.dt;
        if !check_dt(dt)? {
            return Ok(());
        }
        let start = Instant::now();
        if self.effects.is_empty() {
            self.physics.step_with_events(hooks, events);
            let t = &mut self.effects.timings;
            t.rigid = start.elapsed();
            t.total = t.rigid;
            self.finish_step(dt);
            return Ok(());
        }
        let mut view = RapierView::of(&mut self.physics);
        if !self.queries_fresh {
            // rapier's broad phase is filled by its first step: scan until then.
            view = view.scanning();
        }
        self.effects.before_rigid(view)?;
        // rapier's step stays on this thread: with `parallel` it spawns a BVH task and blocks on
        // a channel until it is done, which can deadlock when several steps run on the pool's
        // workers at once (seen with two worlds stepped from two threads).
        let t0 = Instant::now();
        self.physics.step_with_events(hooks, events);
        let rigid = t0.elapsed();
        self.effects
            .after_rigid(RapierView::of(&mut self.physics))?;
        let t = &mut self.effects.timings;
        t.rigid = rigid;
        t.total = start.elapsed();
        self.finish_step(dt);
        Ok(())
    }

    fn finish_step(&mut self, dt: Real) {
        self.queries_fresh = true;
        self.steps += 1;
        self.time += dt as f64;
    }

    /// Makes the next `before_rigid` stage scan every collider instead of trusting rapier's
    /// broad phase, so effect queries see bodies you moved by hand (teleported) since the last
    /// step. (The `after_rigid` stage always follows rapier's step, which refreshes it.)
    pub fn refresh_queries(&mut self) {
        self.queries_fresh = false;
    }

    /// Timings of the last step.
    pub fn timings(&self) -> &StepTimings {
        self.effects.timings()
    }

    /// Number of steps taken (zero-`dt` steps are not counted).
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Simulated time (s).
    pub fn time(&self) -> f64 {
        self.time
    }
}
