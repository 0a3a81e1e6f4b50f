//! [`EffectSet`]: the effects of a scene with their typed handles, and the two stage calls
//! that run them around rapier's step.

use std::any::Any;
use std::collections::HashSet;
use std::marker::PhantomData;
use std::ops::{Index, IndexMut};
use std::time::Instant;

use rapier3d::dynamics::{RigidBodyHandle, RigidBodySet};

mod immerse;

use super::context::Ledger;
use super::{
    Diagnostics, Effect, EffectTiming, FrameSlice, RapierView, Stage, StepContext, StepTimings,
};
use crate::collision::ColliderView;
use crate::coupling::{SurfaceContactParameters, SurfaceContactStats};
use crate::error::{PliantError, Result};
use crate::math::{Pose, Real, Rotation, Vector};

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
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct EffectId {
    index: u32,
    generation: u32,
}

pub(super) struct Slot {
    pub(super) generation: u32,
    pub(super) effect: Option<Box<dyn Effect>>,
    /// What the effect pushed in the running stage, merged into the set's ledger after it.
    pub(super) ledger: Ledger,
}
/// The effects of a scene, stepped in insertion order.
///
/// An empty set costs nothing per step: [`World::step`](super::World::step) then runs rapier alone.
#[derive(Default)]
pub struct EffectSet {
    pub(super) slots: Vec<Slot>,
    pub(super) live: usize,
    pub(super) ledger: Ledger,
    /// The user's own force and torque on each body the ledger added forces to before the last
    /// rapier step, restored exactly after it.
    pub(super) saved_forces: Vec<(RigidBodyHandle, Vector, Vector)>,
    /// Whether a stage 3 has followed a rapier step: until then rapier's broad phase is empty
    /// and stage 1 scans every collider.
    pub(super) rapier_stepped: bool,
    pub(super) timings: StepTimings,
    /// The knobs of the contact pass between published surfaces.
    pub(super) surface_params: SurfaceContactParameters,
    pub(super) surface_stats: SurfaceContactStats,
    /// Per slot: the published surface's positions at the start of the running slice of
    /// stage 3.
    pub(super) previous: Vec<Vec<Vector>>,
    /// The impulse the contact pass gave each surface (receiving slot, touching slot) over
    /// this frame's slices, and over the last frame (for
    /// [`SurfaceContactParameters::support_damping`]).
    pub(super) exchanged: Vec<((usize, usize), Vector)>,
    pub(super) exchanged_last: Vec<((usize, usize), Vector)>,
}

pub(super) fn check_dt(dt: Real) -> Result<bool> {
    if !dt.is_finite() || dt < 0.0 {
        return Err(PliantError::BadParameter {
            name: "dt",
            value: dt,
            expected: "finite and >= 0",
        });
    }
    Ok(dt > 0.0)
}

impl EffectId {
    pub(super) fn new(index: u32, generation: u32) -> Self {
        Self { index, generation }
    }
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
            ledger: Ledger::default(),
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

    /// Wakes every sleeping effect ([`Effect::wake`]); each wakes the rapier bodies that slept
    /// with it at its next frame.
    pub fn wake_all(&mut self) {
        for effect in self
            .slots
            .iter_mut()
            .filter_map(|s| s.effect.as_deref_mut())
        {
            effect.wake();
        }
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

    /// Stage 1 for a hand-written rapier loop: every effect's `before_rigid`, then their forces
    /// are added to rapier's bodies (for the coming step only). A zero `dt` is a no-op.
    ///
    /// Until the first [`EffectSet::after_rigid`] with a positive `dt` (that is, before rapier's
    /// first step, whose broad phase is empty until then) its queries scan every collider, as
    /// [`RapierView::scanning`] asks for.
    ///
    /// # Errors
    /// [`PliantError::BadParameter`] if `dt` is negative or not finite.
    pub fn before_rigid(&mut self, view: RapierView<'_>) -> Result<()> {
        crate::par::on_pool(|| self.before_rigid_here(view))
    }

    fn before_rigid_here(&mut self, mut view: RapierView<'_>) -> Result<()> {
        if !check_dt(view.dt)? {
            return Ok(());
        }
        let start = Instant::now();
        // A stage 1 that no stage 3 followed leaves its forces on the bodies: take them off
        // before adding this frame's, so they never pile up.
        self.remove_applied_forces(view.bodies);
        if !self.rapier_stepped {
            // rapier's broad phase is filled by its first step.
            view.scan = true;
        }
        self.run_stage(Stage::BeforeRigid, &view, FrameSlice::WHOLE);
        self.apply_ledger(view.bodies, Stage::BeforeRigid);
        self.timings.before_rigid = start.elapsed();
        Ok(())
    }

    /// Stage 3 for a hand-written rapier loop, right after `PhysicsPipeline::step`: the forces of
    /// stage 1 are taken back out, every effect's `after_rigid` runs, then their impulses are
    /// applied to rapier's bodies.
    ///
    /// The forces of stage 1 come off whatever `dt` this call gets: a host tick in which no
    /// rapier step ran calls it with `dt = 0`, which takes them off and advances nothing.
    ///
    /// # Errors
    /// [`PliantError::BadParameter`] if `dt` is negative or not finite.
    pub fn after_rigid(&mut self, view: RapierView<'_>) -> Result<()> {
        crate::par::on_pool(|| self.after_rigid_here(view))
    }

    fn after_rigid_here(&mut self, view: RapierView<'_>) -> Result<()> {
        self.remove_applied_forces(view.bodies);
        if !check_dt(view.dt)? {
            return Ok(());
        }
        self.rapier_stepped = true;
        let start = Instant::now();
        let (count, meets) = self.plan_slices(view.dt, view.gravity);
        self.surface_stats = SurfaceContactStats::default();
        self.exchanged.clear();
        for index in 0..count {
            let slice = FrameSlice { index, count };
            if meets {
                self.save_previous();
            }
            self.run_stage(Stage::AfterRigid, &view, slice);
            if meets {
                self.meet(count > 1);
            }
        }
        self.damp_supports(view.dt);
        self.immerse(view.dt, view.gravity);
        self.apply_ledger(view.bodies, Stage::AfterRigid);
        self.timings.after_rigid = start.elapsed();
        Ok(())
    }

    /// Runs one stage of every effect. Each effect writes its own ledger and sees rapier's
    /// bodies as the stage found them plus its own queued impulses, so effects are independent
    /// within a stage: with feature `parallel` they run side by side on rayon's pool
    /// ([`crate::par::side_by_side`]: heaviest first, each on one thread), and their ledgers are
    /// merged in insertion order afterwards, so the result is bitwise the same for any thread
    /// count.
    fn run_stage(&mut self, stage: Stage, view: &RapierView<'_>, slice: FrameSlice) {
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
        let run = |(i, (slot, t)): (usize, (&mut Slot, &mut EffectTiming))| {
            let Some(effect) = slot.effect.as_deref_mut() else {
                *t = EffectTiming::default();
                return;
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
            let was_active = effect.is_active();
            let mut ctx = StepContext {
                dt: view.dt,
                gravity: view.gravity,
                colliders,
                ledger: &mut slot.ledger,
                stage,
            };
            let start = Instant::now();
            match stage {
                Stage::BeforeRigid => {
                    effect.before_rigid(&mut ctx);
                    slot.ledger.stage1.clone_from(&slot.ledger.forces);
                    t.before_rigid = start.elapsed();
                    t.rejected = 0;
                    t.discarded = 0;
                }
                Stage::AfterRigid => {
                    if slice.is_first() {
                        t.after_rigid = Default::default();
                    }
                    effect.after_rigid_slice(&mut ctx, slice);
                    t.after_rigid += start.elapsed();
                }
            }
            if slice.is_last() {
                t.rejected += slot.ledger.rejected;
            }
            if was_active && !effect.is_active() {
                // The frame in which an effect stops is the one that went wrong: none of what it
                // pushed reaches rapier (its bodies move as if the effect had not been there).
                let stage1 = std::mem::take(&mut slot.ledger.stage1);
                t.discarded += slot.ledger.clear();
                if stage == Stage::AfterRigid {
                    // The velocity its stage-1 forces gave the bodies in rapier's step comes back
                    // off.
                    for (h, f, torque) in stage1 {
                        slot.ledger
                            .impulses
                            .push((h, -f * view.dt, -torque * view.dt));
                    }
                }
            }
        };
        // The cost of each effect's last run of this stage, to start the heaviest first.
        let weight = |_: usize, slot: &Slot, t: &EffectTiming| {
            slot.effect.as_ref().map(|_| {
                match stage {
                    Stage::BeforeRigid => t.before_rigid,
                    Stage::AfterRigid => t.after_rigid,
                }
                .as_secs_f64()
            })
        };
        crate::par::side_by_side(&mut self.slots, timings, weight, |i, slot, t| {
            run((i, (slot, t)))
        });
        if slice.is_last() {
            for slot in &mut self.slots {
                self.ledger.merge(&mut slot.ledger);
            }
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
        // Bodies falling asleep with an effect (see `Sleep`): the moves and forces queued on them
        // would wake them again (rapier), so they are dropped with them.
        let mut slept = HashSet::new();
        for &(h, sleep) in &ledger.rests {
            if let Some(b) = bodies.get_mut(h) {
                if sleep {
                    b.sleep();
                    slept.insert(h);
                } else {
                    b.wake_up(true);
                    slept.remove(&h);
                }
            }
        }
        ledger.rests.clear();
        if !slept.is_empty() {
            ledger.forces.retain(|(h, _, _)| !slept.contains(h));
            ledger.moves.retain(|(h, _, _)| !slept.contains(h));
        }
        for &(h, dx, rot) in &ledger.moves {
            if let Some(b) = bodies.get_mut(h) {
                let com = b.mass_properties().world_com;
                let pose = *b.position();
                let turn = Rotation::from_scaled_axis(rot);
                let rotation = (turn * pose.rotation).normalize();
                let translation = com + dx + turn * (pose.translation - com);
                b.set_position(Pose::from_parts(translation, rotation), true);
            }
        }
        ledger.moves.clear();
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
