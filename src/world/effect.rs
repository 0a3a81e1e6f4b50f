//! The [`Effect`] trait: a solver stepped beside rapier, with defaulted stage methods.

use std::any::Any;

#[cfg(feature = "serde")]
use super::snapshot::SavedEffect;
use super::{Diagnostics, EffectId, StepContext};
use crate::coupling::SurfaceMut;
use crate::math::{Real, Vector};
use crate::mesh::FrameMesh;

/// One part of stage 3 of a frame cut into `count` slices (see [`Effect::after_rigid_slice`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FrameSlice {
    /// Which slice, `0..count`.
    pub index: u32,
    /// How many slices the frame is cut into (at least 1).
    pub count: u32,
}

impl FrameSlice {
    /// The whole frame, as one slice.
    pub const WHOLE: FrameSlice = FrameSlice { index: 0, count: 1 };

    /// Whether this is the frame's first slice (the effect begins its frame here).
    pub fn is_first(&self) -> bool {
        self.index == 0
    }

    /// Whether this is the frame's last slice (the effect ends its frame here).
    pub fn is_last(&self) -> bool {
        self.index + 1 >= self.count
    }

    /// The substeps, of the frame's `substeps`, that this slice advances: the slices split
    /// them in order, as evenly as they go (a slice gets none when there are more slices
    /// than substeps).
    pub fn range(&self, substeps: u32) -> std::ops::Range<u32> {
        let count = self.count.max(1) as u64;
        let at = |i: u64| (i * substeps as u64 / count) as u32;
        at(self.index as u64)..at(self.index as u64 + 1)
    }
}

/// A solver stepped beside rapier: cloth, a soft body, water, a force field of your own.
///
/// Every method has a default that does nothing, so an effect implements only the stages it
/// needs. Effects hold no rapier borrows between steps; during a stage they get a
/// [`StepContext`] with a read-only [`ColliderView`](crate::collision::ColliderView) and a write-only ledger for rigid bodies.
///
/// ```
/// use pliant::prelude::*;
///
/// /// A constant wind that pushes every dynamic body with a force proportional to its mass.
/// #[derive(Clone)]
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
///
/// # Snapshots
///
/// [`EffectSet`](super::EffectSet) and [`World`](super::World) clone (a snapshot in memory,
/// restored by assigning it back) through [`EffectClone`], a supertrait every effect that is
/// `Clone` gets for free: derive `Clone` on your effect and it is part of snapshots, with all the
/// state it keeps (warm starts included, so a restored scene replays bitwise). An effect that
/// cannot be cloned implements [`EffectClone`] itself and returns `None`; cloning a set holding
/// it then fails with [`PliantError::NotSnapshottable`](crate::PliantError::NotSnapshottable)
/// naming it ([`EffectSet::try_clone`](super::EffectSet::try_clone)). For snapshots as bytes
/// (feature `serde`) an effect also says how to save itself: `Effect::to_saved`, which pliant's
/// effects implement and a user effect implements by returning `SavedEffect::User` with a tag
/// and its bytes, rebuilt on load by the loader registered under that tag in an
/// `EffectRegistry`.
pub trait Effect: Any + Send + Sync + EffectClone {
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

    /// `false` once the effect has stopped ([`Health::Stopped`](super::Health::Stopped)). The
    /// pipeline asks after each stage: the ledger entries of a stage in which an effect
    /// stopped are discarded, so nothing of a failing frame reaches rapier. Default: from
    /// [`Effect::diagnostics`]; override it when that is not cheap.
    fn is_active(&self) -> bool {
        self.diagnostics().health.is_active()
    }

    /// What the last step measured: health, contact count, the solver's accuracy measures.
    fn diagnostics(&self) -> Diagnostics {
        Diagnostics::default()
    }

    /// The vertices and triangles this effect lets other effects touch (and itself, for
    /// self-collision), borrowed for the contact pass that follows stage 3
    /// ([`resolve_surface_contacts`](crate::coupling::resolve_surface_contacts)). Default: none.
    /// A stopped effect should publish nothing.
    fn surface(&mut self) -> Option<crate::coupling::SurfaceMut<'_>> {
        None
    }

    /// How many substeps this effect takes in a frame of `dt` seconds, when it can be advanced
    /// a part of a frame at a time ([`Effect::after_rigid_slice`]). The pipeline then cuts
    /// stage 3 into as many slices as the most substeps of the effects whose surfaces are near
    /// each other, and runs the contact pass between effects after each slice, so contacts act
    /// within the frame. Default `1` (the effect is advanced whole in the first slice).
    fn substeps(&self, dt: Real) -> u32 {
        let _ = dt;
        1
    }

    /// Stage 3 cut into slices (see [`Effect::substeps`]): advance this effect over the
    /// substeps of [`FrameSlice::range`], with `ctx.dt` the whole frame's. The slices of a frame
    /// come in order, the first with [`FrameSlice::is_first`]; a frame that is not cut is one
    /// slice. Default: the whole [`Effect::after_rigid`] in the first slice, nothing in the
    /// others.
    fn after_rigid_slice(&mut self, ctx: &mut StepContext<'_>, slice: FrameSlice) {
        if slice.is_first() {
            self.after_rigid(ctx);
        }
    }

    /// Called after the contact pass between effects moved this effect's published surface
    /// (see [`Effect::surface`]): the change came from outside, so checks that watch the
    /// effect's own energy should restart from the new state. When stage 3 is cut into slices
    /// ([`Effect::after_rigid_slice`]) this comes between the slices of a frame too. Default:
    /// nothing.
    fn surface_moved(&mut self) {}

    /// Whether this effect acts on the surfaces the other effects publish
    /// ([`Effect::act_on_surfaces`]; a water holding up the bodies in it). Default: `false`,
    /// and then nothing is collected for it.
    fn acts_on_surfaces(&self) -> bool {
        false
    }

    /// Stage 3, after the contact pass between effects: acts on the surfaces the *other*
    /// effects publish ([`Effect::surface`]), in stepping order, and sets
    /// [`PublishedSurface::moved`] on those it changed (their [`Effect::surface_moved`] is then
    /// called). Called only when [`Effect::acts_on_surfaces`] is `true` and the effect is
    /// active; `dt` (s) and `gravity` (m/s²) are the frame's. Default: nothing.
    fn act_on_surfaces(
        &mut self,
        surfaces: &mut [PublishedSurface<'_>],
        dt: Real,
        gravity: Vector,
    ) {
        let _ = (surfaces, dt, gravity);
    }

    /// Appends this effect's surfaces, in world coordinates, for mesh sequences and previews
    /// (`pliant::export::Frame::of`, feature `export`). Default: nothing to draw.
    fn frame_meshes(&self, out: &mut Vec<FrameMesh>) {
        let _ = out;
    }

    /// Whether the effect is asleep (see [`Sleep`](super::Sleep)): its stage calls then do
    /// only the cheap check that wakes it. Default `false` (an effect that never sleeps).
    fn is_asleep(&self) -> bool {
        false
    }

    /// Wakes the effect if it is asleep; it is stepped again from the next frame, and the rapier
    /// bodies that fell asleep with it are woken then. Default: nothing.
    fn wake(&mut self) {}

    /// This effect as a serializable value, for [`EffectSet`](super::EffectSet)'s and
    /// [`World`](super::World)'s serde snapshots (feature `serde`). pliant's effects return
    /// their own variant of [`SavedEffect`]; a user effect returns
    /// [`SavedEffect::User`] with a tag and its bytes (in any format it likes), and is rebuilt
    /// on load by the function registered under that tag in an
    /// [`EffectRegistry`](super::EffectRegistry). Default: `None`, which makes serializing a
    /// set holding this effect fail with
    /// [`PliantError::NotSnapshottable`](crate::PliantError::NotSnapshottable).
    #[cfg(feature = "serde")]
    fn to_saved(&self) -> Option<SavedEffect> {
        None
    }
}

/// How a boxed effect clones itself: implemented for free for every [`Effect`] that is `Clone`.
///
/// Implement it by hand (returning `None`) only for an effect that cannot be cloned; snapshots
/// of a set holding such an effect then fail with
/// [`PliantError::NotSnapshottable`](crate::PliantError::NotSnapshottable).
pub trait EffectClone {
    /// A boxed copy of this effect, or `None` if it cannot be copied.
    fn clone_effect(&self) -> Option<Box<dyn Effect>>;
}

impl<T: Effect + Clone> EffectClone for T {
    fn clone_effect(&self) -> Option<Box<dyn Effect>> {
        Some(Box::new(self.clone()))
    }
}

/// One effect's published surface ([`Effect::surface`]), handed to an effect that acts on the
/// others' ([`Effect::act_on_surfaces`]).
pub struct PublishedSurface<'a> {
    /// The effect that published it.
    pub effect: EffectId,
    /// Its vertices, velocities, inverse masses and triangles.
    pub surface: SurfaceMut<'a>,
    /// Set by the acting effect when it changed the positions or velocities.
    pub moved: bool,
}
