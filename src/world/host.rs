//! pliant inside a host's own rapier loop: [`EffectSet::step`] replaces the host's
//! `PhysicsPipeline::step` call.

use std::time::Instant;

use rapier3d::dynamics::{
    CCDSolver, ImpulseJointSet, IntegrationParameters, IslandManager, MultibodyJointSet,
    RigidBodySet, SoftBodySet,
};
use rapier3d::geometry::{BroadPhaseBvh, ColliderSet, NarrowPhase};
use rapier3d::pipeline::{EventHandler, PhysicsHooks, PhysicsPipeline};

use super::{EffectSet, RapierView};
use crate::error::Result;
use crate::math::Vector;

impl EffectSet {
    /// One frame of a host's own rapier loop: stage 1 ([`EffectSet::before_rigid`]), rapier's
    /// `pipeline.step` with exactly the arguments given, and stage 3
    /// ([`EffectSet::after_rigid`]). Call it where the host called `pipeline.step(...)`, with
    /// the same arguments after `pipeline`; the first step's empty broad phase is handled here.
    ///
    /// A zero `integration_parameters.dt` runs nothing (rapier is not stepped either). The
    /// coupling contract is that of [`World::step`](super::World::step).
    ///
    /// ```
    /// use pliant::prelude::*;
    /// use rapier3d::prelude::*;
    ///
    /// let (mut bodies, mut colliders) = (RigidBodySet::new(), ColliderSet::new());
    /// let (mut islands, mut broad_phase, mut narrow_phase) =
    ///     (IslandManager::new(), BroadPhaseBvh::new(), NarrowPhase::new());
    /// let (mut joints, mut multibody_joints, mut soft_bodies, mut ccd) = (
    ///     ImpulseJointSet::new(), MultibodyJointSet::new(), SoftBodySet::new(), CCDSolver::new(),
    /// );
    /// let (mut pipeline, params) = (PhysicsPipeline::new(), IntegrationParameters::default());
    /// let gravity = Vector::new(0.0, -9.81, 0.0);
    /// let mut effects = EffectSet::new();
    /// for _ in 0..3 {
    ///     // was: pipeline.step(gravity, &params, ...)
    ///     effects.step(&mut pipeline, gravity, &params, &mut islands, &mut broad_phase,
    ///         &mut narrow_phase, &mut bodies, &mut colliders, &mut joints,
    ///         &mut multibody_joints, &mut soft_bodies, &mut ccd, &(), &())?;
    /// }
    /// # Ok::<(), pliant::PliantError>(())
    /// ```
    ///
    /// # Errors
    /// [`PliantError::BadParameter`](crate::PliantError::BadParameter) if `dt` is negative or
    /// not finite (nothing is stepped).
    #[allow(clippy::too_many_arguments)]
    pub fn step(
        &mut self,
        pipeline: &mut PhysicsPipeline,
        gravity: Vector,
        integration_parameters: &IntegrationParameters,
        islands: &mut IslandManager,
        broad_phase: &mut BroadPhaseBvh,
        narrow_phase: &mut NarrowPhase,
        bodies: &mut RigidBodySet,
        colliders: &mut ColliderSet,
        impulse_joints: &mut ImpulseJointSet,
        multibody_joints: &mut MultibodyJointSet,
        soft_bodies: &mut SoftBodySet,
        ccd_solver: &mut CCDSolver,
        hooks: &dyn PhysicsHooks,
        events: &dyn EventHandler,
    ) -> Result<()> {
        if !super::set::check_dt(integration_parameters.dt)? {
            return Ok(());
        }
        let start = Instant::now();
        // The sets lent to pliant for one stage.
        macro_rules! view {
            () => {
                RapierView::new(
                    gravity,
                    integration_parameters,
                    bodies,
                    colliders,
                    broad_phase,
                    narrow_phase,
                )
            };
        }
        if !self.is_empty() {
            self.before_rigid(view!())?;
        }
        let t0 = Instant::now();
        pipeline.step(
            gravity,
            integration_parameters,
            islands,
            broad_phase,
            narrow_phase,
            bodies,
            colliders,
            impulse_joints,
            multibody_joints,
            soft_bodies,
            ccd_solver,
            hooks,
            events,
        );
        let rigid = t0.elapsed();
        if !self.is_empty() {
            self.after_rigid(view!())?;
        }
        self.timings.rigid = rigid;
        self.timings.total = start.elapsed();
        Ok(())
    }
}
