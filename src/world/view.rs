//! [`RapierView`]: rapier's sets lent to an [`EffectSet`](super::EffectSet) for one stage.

use rapier3d::dynamics::{IntegrationParameters, RigidBodySet};
use rapier3d::geometry::{BroadPhaseBvh, ColliderSet, NarrowPhase};
use rapier3d::pipeline::PhysicsWorld;

use crate::math::{Real, Vector};

/// rapier's sets lent to an [`EffectSet`](super::EffectSet) for one stage, for users who run their own
/// `PhysicsPipeline::step`.
///
/// ```
/// use pliant::prelude::*;
/// use rapier3d::prelude::*;
///
/// let mut bodies = RigidBodySet::new();
/// let mut colliders = ColliderSet::new();
/// let (mut islands, mut broad_phase, mut narrow_phase) =
///     (IslandManager::new(), BroadPhaseBvh::new(), NarrowPhase::new());
/// let (mut joints, mut multibody_joints, mut soft_bodies, mut ccd) = (
///     ImpulseJointSet::new(), MultibodyJointSet::new(), SoftBodySet::new(), CCDSolver::new(),
/// );
/// let mut pipeline = PhysicsPipeline::new();
/// let params = IntegrationParameters::default();
/// let gravity = Vector::new(0.0, -9.81, 0.0);
/// let mut effects = EffectSet::new();
///
/// for _ in 0..3 {
///     effects
///         .before_rigid(RapierView::new(gravity, &params, &mut bodies, &colliders,
///                                       &broad_phase, &narrow_phase))
///         .unwrap();
///     pipeline.step(gravity, &params, &mut islands, &mut broad_phase, &mut narrow_phase,
///         &mut bodies, &mut colliders, &mut joints, &mut multibody_joints, &mut soft_bodies,
///         &mut ccd, &(), &());
///     effects
///         .after_rigid(RapierView::new(gravity, &params, &mut bodies, &colliders,
///                                      &broad_phase, &narrow_phase))
///         .unwrap();
/// }
/// ```
pub struct RapierView<'a> {
    /// Gravity (m/s²).
    pub gravity: Vector,
    /// Time step of the frame (s).
    pub dt: Real,
    /// Bodies: effects read them; the ledger writes impulses and forces into them.
    pub bodies: &'a mut RigidBodySet,
    /// Colliders (read-only).
    pub colliders: &'a ColliderSet,
    /// rapier's broad phase, for spatial queries (read-only).
    pub broad_phase: &'a BroadPhaseBvh,
    /// rapier's narrow phase, for its query dispatcher (read-only).
    pub narrow_phase: &'a NarrowPhase,
    /// Find colliders by scanning them all rather than through rapier's broad phase (see
    /// [`RapierView::scanning`]).
    pub scan: bool,
}

impl<'a> RapierView<'a> {
    /// Lends the sets of a hand-written rapier loop; `dt` is `params.dt`.
    pub fn new(
        gravity: Vector,
        params: &IntegrationParameters,
        bodies: &'a mut RigidBodySet,
        colliders: &'a ColliderSet,
        broad_phase: &'a BroadPhaseBvh,
        narrow_phase: &'a NarrowPhase,
    ) -> Self {
        Self {
            gravity,
            dt: params.dt,
            bodies,
            colliders,
            broad_phase,
            narrow_phase,
            scan: false,
        }
    }

    /// Queries scan every collider instead of using rapier's broad phase: needed for the
    /// `before_rigid` stage before rapier's first step (its broad phase is empty until then) and
    /// after teleporting bodies. See [`ColliderView::scanning`](crate::collision::ColliderView::scanning).
    pub fn scanning(mut self) -> Self {
        self.scan = true;
        self
    }

    /// Lends the sets of a rapier [`PhysicsWorld`].
    pub fn of(world: &'a mut PhysicsWorld) -> Self {
        Self {
            gravity: world.gravity,
            dt: world.integration_parameters.dt,
            bodies: &mut world.bodies,
            colliders: &world.colliders,
            broad_phase: &world.broad_phase,
            narrow_phase: &world.narrow_phase,
            scan: false,
        }
    }
}
