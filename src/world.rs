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
//!      apply        ledger -> rapier: impulses on dynamic bodies, in the order they were pushed
//! ```
//!
//! Users with their own rapier loop call [`EffectSet::before_rigid`] and
//! [`EffectSet::after_rigid`] around their own `PhysicsPipeline::step`, lending their sets
//! through a [`RapierView`].

use std::any::Any;
use std::collections::{HashMap, HashSet};
use std::marker::PhantomData;
use std::ops::{Index, IndexMut};
use std::time::{Duration, Instant};

use rapier3d::dynamics::{IntegrationParameters, RigidBodyHandle, RigidBodySet};
use rapier3d::geometry::{BroadPhaseBvh, ColliderSet, NarrowPhase};
use rapier3d::pipeline::{EventHandler, PhysicsHooks, PhysicsWorld};

use crate::collision::ColliderView;
use crate::error::{PliantError, Result};
use crate::export::{collider_mesh, Frame, FrameMesh, MeshKind};
use crate::math::{is_finite, Real, Vector};

// ---------------------------------------------------------------------------------------------
// The effect trait

/// A solver stepped beside rapier: cloth, a soft body, water, a force field of your own.
///
/// Every method has a default that does nothing, so an effect implements only the stages it
/// needs. Effects hold no rapier borrows between steps; during a stage they get a
/// [`StepContext`] with a read-only [`ColliderView`] and a write-only ledger for rigid bodies.
///
/// ```
/// use pliant::prelude::*;
///
/// /// A constant wind that pushes every dynamic body with a force proportional to its mass.
/// struct Wind { accel: Vector }
///
/// impl Effect for Wind {
///     fn before_rigid(&mut self, ctx: &mut StepContext<'_>) {
///         let bodies = ctx.colliders.bodies();
///         let pushes: Vec<_> = bodies
///             .iter()
///             .filter(|(_, b)| b.is_dynamic())
///             .map(|(h, b)| (h, self.accel * b.mass()))
///             .collect();
///         for (h, f) in pushes {
///             ctx.add_force(h, f);
///         }
///     }
/// }
///
/// let mut world = World::new();
/// world.physics.gravity = Vector::ZERO;
/// let (body, _) = world.physics.insert(
///     RigidBodyBuilder::dynamic(),
///     ColliderBuilder::ball(0.5).density(1.0),
/// );
/// world.effects.insert(Wind { accel: Vector::new(1.0, 0.0, 0.0) });
/// for _ in 0..60 {
///     world.step();
/// }
/// // One second of 1 m/s^2.
/// let v = world.physics.bodies[body].linvel();
/// assert!((v.x - 1.0).abs() < 1e-3);
/// ```
pub trait Effect: Any + Send {
    /// A short name for timings and diagnostics. Default: the type's name.
    fn name(&self) -> &'static str {
        std::any::type_name::<Self>()
    }

    /// Stage 1, before rapier's step: push forces rapier should integrate this frame.
    fn before_rigid(&mut self, ctx: &mut StepContext<'_>) {
        let _ = ctx;
    }

    /// Stage 3, after rapier's step: advance this effect against the new collider poses and
    /// push contact reactions as impulses.
    fn after_rigid(&mut self, ctx: &mut StepContext<'_>) {
        let _ = ctx;
    }

    /// What the last step measured: health, contact count, the solver's accuracy measures.
    fn diagnostics(&self) -> Diagnostics {
        Diagnostics::default()
    }

    /// Appends this effect's surfaces, in world coordinates, for mesh sequences and previews
    /// ([`World::frame`]). Default: nothing to draw.
    fn frame_meshes(&self, out: &mut Vec<FrameMesh>) {
        let _ = out;
    }
}

/// Whether an effect is still being simulated.
#[derive(Clone, Debug, Default, PartialEq)]
pub enum Health {
    /// Stepping normally.
    #[default]
    Active,
    /// Stopped after its state turned non-finite (or another unrecoverable failure); it no
    /// longer moves and no longer touches rapier. The world keeps stepping.
    Stopped {
        /// What went wrong, in words.
        reason: String,
        /// The effect's own step count when it stopped.
        step: u64,
    },
}

impl Health {
    /// `true` unless stopped.
    pub fn is_active(&self) -> bool {
        matches!(self, Health::Active)
    }
}

/// One named accuracy or cost measure of an effect's last step.
#[derive(Clone, Debug, PartialEq)]
pub struct Measure {
    /// Name, e.g. `"residual"`, `"max_strain"`, `"cg_iterations"`.
    pub name: &'static str,
    /// Value.
    pub value: f64,
    /// Unit, e.g. `"m"`, `"N"`, `""` for dimensionless.
    pub unit: &'static str,
}

impl Measure {
    /// A measure called `name` with `value` in `unit` (`""` for dimensionless).
    pub fn new(name: &'static str, value: f64, unit: &'static str) -> Self {
        Measure { name, value, unit }
    }
}

/// What an effect reports after each step (see [`Effect::diagnostics`]).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Diagnostics {
    /// Active or stopped.
    pub health: Health,
    /// Number of contacts handled in the last step.
    pub contacts: usize,
    /// The solver's accuracy and cost measures of the last step.
    pub measures: Vec<Measure>,
}

impl Diagnostics {
    /// The value of the measure called `name`, if reported.
    pub fn measure(&self, name: &str) -> Option<f64> {
        self.measures
            .iter()
            .find(|m| m.name == name)
            .map(|m| m.value)
    }
}

// ---------------------------------------------------------------------------------------------
// Step context and ledger

/// Which stage of the pipeline is running.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    /// Before rapier's step.
    BeforeRigid,
    /// After rapier's step.
    AfterRigid,
}

/// What an effect sees during a stage: the time step, gravity, a read-only view of rapier's
/// colliders and bodies, and a write-only ledger of impulses and forces for rigid bodies.
///
/// Ledger entries on bodies that are not dynamic (fixed, kinematic, rapier soft-body frames) are
/// ignored. Non-finite entries are refused and counted (see [`EffectTiming::rejected`]): nothing
/// non-finite reaches rapier.
pub struct StepContext<'a> {
    /// Time step of this frame (s).
    pub dt: Real,
    /// Gravity (m/s²), rapier's.
    pub gravity: Vector,
    /// Read-only view of rapier's colliders and bodies.
    pub colliders: ColliderView<'a>,
    ledger: &'a mut Ledger,
    stage: Stage,
}

impl StepContext<'_> {
    /// The stage that is running.
    pub fn stage(&self) -> Stage {
        self.stage
    }

    /// Queue an impulse `impulse` (N s) at world point `point` on `body`. Applied after this
    /// stage; [`StepContext::body_velocity_at`] already includes it.
    pub fn apply_impulse_at_point(
        &mut self,
        body: RigidBodyHandle,
        impulse: Vector,
        point: Vector,
    ) {
        let Some(b) = self.reactive(body) else { return };
        let ang = (point - b.mass_properties().world_com).cross(impulse);
        self.ledger
            .push_impulse(self.colliders.bodies(), body, impulse, ang);
    }

    /// Queue an impulse (N s) through `body`'s centre of mass.
    pub fn apply_impulse(&mut self, body: RigidBodyHandle, impulse: Vector) {
        if self.reactive(body).is_some() {
            self.ledger
                .push_impulse(self.colliders.bodies(), body, impulse, Vector::ZERO);
        }
    }

    /// Queue an angular impulse (N m s) on `body`.
    pub fn apply_torque_impulse(&mut self, body: RigidBodyHandle, impulse: Vector) {
        if self.reactive(body).is_some() {
            self.ledger
                .push_impulse(self.colliders.bodies(), body, Vector::ZERO, impulse);
        }
    }

    /// Queue a force (N) at world point `point` on `body` for the next rapier step (this frame's
    /// when called in [`Stage::BeforeRigid`], the next frame's otherwise). The force lasts for
    /// exactly that one step; forces the user set on the body are kept.
    pub fn add_force_at_point(&mut self, body: RigidBodyHandle, force: Vector, point: Vector) {
        let Some(b) = self.reactive(body) else { return };
        let torque = (point - b.mass_properties().world_com).cross(force);
        self.ledger.push_force(body, force, torque);
    }

    /// Queue a force (N) through `body`'s centre of mass for the next rapier step.
    pub fn add_force(&mut self, body: RigidBodyHandle, force: Vector) {
        if self.reactive(body).is_some() {
            self.ledger.push_force(body, force, Vector::ZERO);
        }
    }

    /// Queue a torque (N m) on `body` for the next rapier step.
    pub fn add_torque(&mut self, body: RigidBodyHandle, torque: Vector) {
        if self.reactive(body).is_some() {
            self.ledger.push_force(body, Vector::ZERO, torque);
        }
    }

    /// Velocity of `body`'s material at world point `p`, including the impulses queued so far in
    /// this stage (so several contacts on one body in one stage see each other's effect).
    pub fn body_velocity_at(&self, body: Option<RigidBodyHandle>, p: Vector) -> Vector {
        let Some(h) = body else { return Vector::ZERO };
        let Some(b) = self.colliders.bodies().get(h) else {
            return Vector::ZERO;
        };
        let mut v = b.velocity_at_point(p);
        if let Some(&(dv, dw)) = self.ledger.pending.get(&h) {
            v += dv + dw.cross(p - b.mass_properties().world_com);
        }
        v
    }

    fn reactive(&self, body: RigidBodyHandle) -> Option<&rapier3d::dynamics::RigidBody> {
        self.colliders
            .bodies()
            .get(body)
            .filter(|b| b.is_dynamic() && !b.is_soft_frame())
    }
}

/// The write-only record of what effects do to rapier's bodies during one stage.
#[derive(Default)]
struct Ledger {
    /// `(body, linear impulse, angular impulse about the centre of mass)`, in push order.
    impulses: Vec<(RigidBodyHandle, Vector, Vector)>,
    /// `(body, force, torque about the centre of mass)`, in push order.
    forces: Vec<(RigidBodyHandle, Vector, Vector)>,
    /// Velocity change `(dv, dw)` the queued impulses will cause, per body.
    pending: HashMap<RigidBodyHandle, (Vector, Vector)>,
    /// Entries refused because they were not finite.
    rejected: usize,
}

impl Ledger {
    fn push_impulse(
        &mut self,
        bodies: &RigidBodySet,
        body: RigidBodyHandle,
        lin: Vector,
        ang: Vector,
    ) {
        if !(is_finite(lin) && is_finite(ang)) {
            self.rejected += 1;
            return;
        }
        self.impulses.push((body, lin, ang));
        let mp = bodies[body].mass_properties();
        let dv = mp.effective_inv_mass * lin;
        let dw = mp.effective_world_inv_inertia * ang;
        let e = self
            .pending
            .entry(body)
            .or_insert((Vector::ZERO, Vector::ZERO));
        e.0 += dv;
        e.1 += dw;
    }

    fn push_force(&mut self, body: RigidBodyHandle, force: Vector, torque: Vector) {
        if !(is_finite(force) && is_finite(torque)) {
            self.rejected += 1;
            return;
        }
        self.forces.push((body, force, torque));
    }
}

// ---------------------------------------------------------------------------------------------
// Effect set

/// A typed handle to an effect in an [`EffectSet`]: `set[handle]` is a `T`.
pub struct EffectHandle<T> {
    index: u32,
    generation: u32,
    _marker: PhantomData<fn() -> T>,
}

impl<T> EffectHandle<T> {
    /// The untyped id of this effect.
    pub fn id(&self) -> EffectId {
        EffectId {
            index: self.index,
            generation: self.generation,
        }
    }
}

impl<T> Clone for EffectHandle<T> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<T> Copy for EffectHandle<T> {}
impl<T> PartialEq for EffectHandle<T> {
    fn eq(&self, other: &Self) -> bool {
        self.index == other.index && self.generation == other.generation
    }
}
impl<T> Eq for EffectHandle<T> {}
impl<T> std::fmt::Debug for EffectHandle<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "EffectHandle({}, {})", self.index, self.generation)
    }
}

/// The untyped identity of an effect in an [`EffectSet`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct EffectId {
    index: u32,
    generation: u32,
}

struct Slot {
    generation: u32,
    effect: Option<Box<dyn Effect>>,
}

/// Time spent by one effect in the last step.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct EffectTiming {
    /// The effect.
    pub id: Option<EffectId>,
    /// Its [`Effect::name`].
    pub name: &'static str,
    /// Time in [`Effect::before_rigid`].
    pub before_rigid: Duration,
    /// Time in [`Effect::after_rigid`].
    pub after_rigid: Duration,
    /// Ledger entries it pushed that were refused as non-finite.
    pub rejected: usize,
}

/// Stage timings of the last step, readable after each step
/// ([`World::timings`], [`EffectSet::timings`]).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StepTimings {
    /// All effects' `before_rigid`, plus applying their forces.
    pub before_rigid: Duration,
    /// rapier's `PhysicsPipeline::step`.
    pub rigid: Duration,
    /// All effects' `after_rigid`, plus applying their impulses.
    pub after_rigid: Duration,
    /// The whole step.
    pub total: Duration,
    /// Per effect, in stepping order.
    pub effects: Vec<EffectTiming>,
}

/// The effects of a scene, stepped in insertion order.
///
/// An empty set costs nothing per step: [`World::step`] then runs rapier alone.
#[derive(Default)]
pub struct EffectSet {
    slots: Vec<Slot>,
    live: usize,
    ledger: Ledger,
    /// The user's own force and torque on each body the ledger added forces to before the last
    /// rapier step, restored exactly after it.
    saved_forces: Vec<(RigidBodyHandle, Vector, Vector)>,
    timings: StepTimings,
}

/// rapier's sets lent to an [`EffectSet`] for one stage, for users who run their own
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
    /// after teleporting bodies. See [`ColliderView::scanning`].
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

/// Runs `f` on a worker of rayon's current pool (feature `parallel`), or here.
///
/// Effects run many short parallel loops. Started from a thread outside the pool, each one hands
/// its work to the pool and blocks until it is done, and the pool's threads spin between loops
/// beside the caller; on a 2-core machine that made a 441-vertex cloth 2 to 4 times slower than
/// the same work run on a worker (measured 1.29 and 2.50 ms against 0.50 and 0.43 ms with 2 and
/// 1 threads). One hand-over per stage (tens of microseconds) replaces all of them.
fn on_pool<R: Send>(f: impl FnOnce() -> R + Send) -> R {
    #[cfg(feature = "parallel")]
    {
        rayon::scope(|_| f())
    }
    #[cfg(not(feature = "parallel"))]
    {
        f()
    }
}

fn check_dt(dt: Real) -> Result<bool> {
    if !dt.is_finite() || dt < 0.0 {
        return Err(PliantError::BadParameter {
            name: "dt",
            value: dt,
            expected: "finite and >= 0",
        });
    }
    Ok(dt > 0.0)
}

impl EffectSet {
    /// An empty set.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds an effect; it is stepped after the effects inserted before it.
    pub fn insert<T: Effect>(&mut self, effect: T) -> EffectHandle<T> {
        let boxed: Box<dyn Effect> = Box::new(effect);
        self.live += 1;
        if let Some(index) = self.slots.iter().position(|s| s.effect.is_none()) {
            let slot = &mut self.slots[index];
            slot.generation += 1;
            slot.effect = Some(boxed);
            return EffectHandle {
                index: index as u32,
                generation: slot.generation,
                _marker: PhantomData,
            };
        }
        self.slots.push(Slot {
            generation: 0,
            effect: Some(boxed),
        });
        EffectHandle {
            index: self.slots.len() as u32 - 1,
            generation: 0,
            _marker: PhantomData,
        }
    }

    /// Removes an effect and gives it back; `None` if the handle is stale.
    pub fn remove<T: Effect>(&mut self, handle: EffectHandle<T>) -> Option<T> {
        let slot = self.slots.get_mut(handle.index as usize)?;
        if slot.generation != handle.generation {
            return None;
        }
        let boxed = slot.effect.take()?;
        self.live -= 1;
        let any: Box<dyn Any> = boxed;
        any.downcast::<T>().ok().map(|b| *b)
    }

    /// The effect behind `handle`, or `None` if it was removed.
    pub fn get<T: Effect>(&self, handle: EffectHandle<T>) -> Option<&T> {
        let slot = self.slots.get(handle.index as usize)?;
        if slot.generation != handle.generation {
            return None;
        }
        let e: &dyn Any = slot.effect.as_deref()?;
        e.downcast_ref::<T>()
    }

    /// The effect behind `handle`, mutably, or `None` if it was removed.
    pub fn get_mut<T: Effect>(&mut self, handle: EffectHandle<T>) -> Option<&mut T> {
        let slot = self.slots.get_mut(handle.index as usize)?;
        if slot.generation != handle.generation {
            return None;
        }
        let e: &mut dyn Any = slot.effect.as_deref_mut()?;
        e.downcast_mut::<T>()
    }

    /// Number of effects.
    pub fn len(&self) -> usize {
        self.live
    }

    /// `true` when there are no effects.
    pub fn is_empty(&self) -> bool {
        self.live == 0
    }

    /// The effects in stepping order.
    pub fn iter(&self) -> impl Iterator<Item = (EffectId, &dyn Effect)> {
        self.slots.iter().enumerate().filter_map(|(i, s)| {
            s.effect.as_deref().map(|e| {
                (
                    EffectId {
                        index: i as u32,
                        generation: s.generation,
                    },
                    e,
                )
            })
        })
    }

    /// Every effect's diagnostics, in stepping order.
    pub fn diagnostics(&self) -> Vec<(EffectId, &'static str, Diagnostics)> {
        self.iter()
            .map(|(id, e)| (id, e.name(), e.diagnostics()))
            .collect()
    }

    /// Timings of the last step.
    pub fn timings(&self) -> &StepTimings {
        &self.timings
    }

    /// A snapshot of the scene at `time` (s) for mesh sequences and previews: every effect's
    /// surfaces ([`Effect::frame_meshes`]) and every rapier collider except sensors,
    /// triangulated. Colliders of fixed bodies are grey, kinematic ones blue-grey, dynamic ones
    /// get a colour from their handle; the surfaces of rapier's own soft bodies count as bodies.
    pub fn frame(&self, bodies: &RigidBodySet, colliders: &ColliderSet, time: Real) -> Frame {
        let mut frame = Frame::new(time);
        for (_, effect) in self.iter() {
            effect.frame_meshes(&mut frame.meshes);
        }
        for (h, co) in colliders.iter() {
            if co.is_sensor() || !co.is_enabled() {
                continue;
            }
            let parent = co.parent().and_then(|b| bodies.get(b));
            let (color, kind) = match parent {
                Some(b) if b.is_soft_frame() => ([205, 150, 80], MeshKind::Body),
                Some(b) if b.is_dynamic() => (palette(h.into_raw_parts().0), MeshKind::Collider),
                Some(b) if b.is_kinematic() => ([125, 140, 170], MeshKind::Collider),
                _ => ([165, 165, 165], MeshKind::Collider),
            };
            let name = format!("collider_{}", h.into_raw_parts().0);
            if let Some(mut m) = collider_mesh(co.shape(), co.position(), name, color) {
                m.kind = kind;
                frame.meshes.push(m);
            }
        }
        frame
    }

    /// Stage 1 for a hand-written rapier loop: every effect's `before_rigid`, then their forces
    /// are added to rapier's bodies (for the coming step only). A zero `dt` is a no-op.
    ///
    /// # Errors
    /// [`PliantError::BadParameter`] if `dt` is negative or not finite.
    pub fn before_rigid(&mut self, view: RapierView<'_>) -> Result<()> {
        on_pool(|| self.before_rigid_here(view))
    }

    fn before_rigid_here(&mut self, view: RapierView<'_>) -> Result<()> {
        if !check_dt(view.dt)? {
            return Ok(());
        }
        let start = Instant::now();
        self.run_stage(Stage::BeforeRigid, &view);
        self.apply_ledger(view.bodies, Stage::BeforeRigid);
        self.timings.before_rigid = start.elapsed();
        Ok(())
    }

    /// Stage 3 for a hand-written rapier loop, right after `PhysicsPipeline::step`: the forces of
    /// stage 1 are taken back out, every effect's `after_rigid` runs, then their impulses are
    /// applied to rapier's bodies. A zero `dt` is a no-op.
    ///
    /// # Errors
    /// [`PliantError::BadParameter`] if `dt` is negative or not finite.
    pub fn after_rigid(&mut self, view: RapierView<'_>) -> Result<()> {
        on_pool(|| self.after_rigid_here(view))
    }

    fn after_rigid_here(&mut self, view: RapierView<'_>) -> Result<()> {
        if !check_dt(view.dt)? {
            return Ok(());
        }
        let start = Instant::now();
        self.remove_applied_forces(view.bodies);
        self.run_stage(Stage::AfterRigid, &view);
        self.apply_ledger(view.bodies, Stage::AfterRigid);
        self.timings.after_rigid = start.elapsed();
        Ok(())
    }

    fn run_stage(&mut self, stage: Stage, view: &RapierView<'_>) {
        let mut colliders = ColliderView::new(
            view.bodies,
            view.colliders,
            view.broad_phase,
            view.narrow_phase,
        );
        if view.scan {
            colliders = colliders.scanning();
        }
        let timings = &mut self.timings.effects;
        timings.resize_with(self.slots.len(), EffectTiming::default);
        for (i, slot) in self.slots.iter_mut().enumerate() {
            let t = &mut timings[i];
            let Some(effect) = slot.effect.as_deref_mut() else {
                *t = EffectTiming::default();
                continue;
            };
            let id = EffectId {
                index: i as u32,
                generation: slot.generation,
            };
            if t.id != Some(id) {
                *t = EffectTiming {
                    id: Some(id),
                    name: effect.name(),
                    ..Default::default()
                };
            }
            let rejected_before = self.ledger.rejected;
            let mut ctx = StepContext {
                dt: view.dt,
                gravity: view.gravity,
                colliders,
                ledger: &mut self.ledger,
                stage,
            };
            let start = Instant::now();
            match stage {
                Stage::BeforeRigid => {
                    effect.before_rigid(&mut ctx);
                    t.before_rigid = start.elapsed();
                    t.rejected = 0;
                }
                Stage::AfterRigid => {
                    effect.after_rigid(&mut ctx);
                    t.after_rigid = start.elapsed();
                }
            }
            t.rejected += self.ledger.rejected - rejected_before;
        }
    }

    /// Applies the queued impulses now. Forces go to rapier only right before its step (stage
    /// 1): forces queued in stage 3 wait in the ledger until then, so no user code runs between
    /// adding them and taking them back out.
    fn apply_ledger(&mut self, bodies: &mut RigidBodySet, stage: Stage) {
        let ledger = &mut self.ledger;
        for &(h, lin, ang) in &ledger.impulses {
            if let Some(b) = bodies.get_mut(h) {
                if lin != Vector::ZERO {
                    b.apply_impulse(lin, true);
                }
                if ang != Vector::ZERO {
                    b.apply_torque_impulse(ang, true);
                }
            }
        }
        ledger.impulses.clear();
        ledger.pending.clear();
        ledger.rejected = 0;
        if stage == Stage::AfterRigid {
            return;
        }
        let mut saved: HashSet<RigidBodyHandle> = HashSet::new();
        for &(h, f, t) in &ledger.forces {
            if let Some(b) = bodies.get_mut(h) {
                if saved.insert(h) {
                    self.saved_forces.push((h, b.user_force(), b.user_torque()));
                }
                b.add_force(f, true);
                b.add_torque(t, true);
            }
        }
        ledger.forces.clear();
    }

    /// Puts back the user's own forces exactly as they were before stage 1 (taking the
    /// ledger's forces back out by subtraction would leave `f32` rounding behind, a force that
    /// never goes away).
    fn remove_applied_forces(&mut self, bodies: &mut RigidBodySet) {
        for (h, f, t) in self.saved_forces.drain(..) {
            if let Some(b) = bodies.get_mut(h) {
                b.reset_forces(false);
                b.reset_torques(false);
                b.add_force(f, false);
                b.add_torque(t, false);
            }
        }
    }
}

impl<T: Effect> Index<EffectHandle<T>> for EffectSet {
    type Output = T;

    /// # Panics
    /// If the effect was removed.
    fn index(&self, handle: EffectHandle<T>) -> &T {
        self.get(handle)
            .expect("stale EffectHandle: the effect was removed")
    }
}

impl<T: Effect> IndexMut<EffectHandle<T>> for EffectSet {
    /// # Panics
    /// If the effect was removed.
    fn index_mut(&mut self, handle: EffectHandle<T>) -> &mut T {
        self.get_mut(handle)
            .expect("stale EffectHandle: the effect was removed")
    }
}

// ---------------------------------------------------------------------------------------------
// World

/// A stable colour per index, for telling dynamic bodies apart in previews.
fn palette(i: u32) -> [u8; 3] {
    const COLORS: [[u8; 3]; 6] = [
        [90, 140, 200],
        [210, 120, 70],
        [110, 170, 100],
        [190, 90, 140],
        [200, 180, 80],
        [120, 110, 190],
    ];
    COLORS[i as usize % COLORS.len()]
}

/// rapier's [`PhysicsWorld`] plus pliant's effects, stepped together.
///
/// `physics` is rapier's own world, public and untouched: build the rigid scene with rapier's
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
    ///   left them at the end of the previous frame, and *write forces* (buoyancy, force fields).
    ///   The forces are added to the dynamic bodies' user forces for this one step and taken back
    ///   out right after it, so forces you set on a body yourself are kept.
    /// - **Stage 2, rapier's step.** rapier integrates its bodies, with those forces, and solves
    ///   its own contacts and joints. pliant's deformables are not rapier colliders: rapier's
    ///   bodies feel them only through the forces and impulses of stages 1 and 3.
    /// - **Stage 3, after rapier's step.** Effects read the *new* collider poses and body
    ///   velocities and advance their own state (with their own substeps) against them. Contacts
    ///   with dynamic bodies push *impulses*, equal and opposite to what the effect's vertices
    ///   received, at the contact points; they are applied to the bodies' velocities at the end
    ///   of the stage. Momentum exchanged in a contact balances.
    /// - **The one-frame lag.** A rigid body's reaction to a stage-3 contact changes its velocity
    ///   now but its position only in the next rapier step; and a deformable sees a body's motion
    ///   of frame *n* only in stage 3 of frame *n*. Contacts are therefore resolved against
    ///   poses that are at most one frame old. Fast relative motion (more than about the
    ///   effect's contact margin per frame) should be handled with the effect's substeps.
    /// - Effects step in insertion order, and ledger entries are applied in the order they were
    ///   pushed, so a scene replays bitwise identically.
    /// - Nothing non-finite reaches rapier: an effect whose state turns non-finite stops
    ///   ([`Health::Stopped`]) and the ledger refuses non-finite entries.
    /// - A zero `dt` is a no-op (nothing moves, rapier is not stepped).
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
    /// [`PliantError::BadParameter`] naming `dt`.
    pub fn try_step(&mut self) -> Result<()> {
        self.step_with_events(&(), &())
    }

    /// [`World::try_step`] with rapier physics hooks and an event handler.
    ///
    /// # Errors
    /// [`PliantError::BadParameter`] naming `dt`.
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

    /// A snapshot of the scene for mesh sequences and previews: every effect's surfaces
    /// and every rapier collider except sensors (see [`EffectSet::frame`]).
    pub fn frame(&self) -> Frame {
        self.effects.frame(
            &self.physics.bodies,
            &self.physics.colliders,
            self.time as Real,
        )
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
