//! The [`StepContext`] an effect sees during a stage, and the ledger of impulses and forces
//! it writes for rapier's bodies.

use std::collections::HashMap;

use rapier3d::dynamics::{RigidBodyHandle, RigidBodySet};

use crate::collision::ColliderView;
use crate::math::{is_finite, Real, Vector};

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
/// ignored. Non-finite entries, and finite ones that would change a body's velocity by more
/// than [`MAX_VELOCITY_CHANGE`] (one entry, or the sum of one effect's impulses on a body in a
/// stage; a displacement farther than `MAX_VELOCITY_CHANGE dt`), are refused and counted (see
/// [`EffectTiming::rejected`](super::EffectTiming::rejected)): nothing non-finite or absurd
/// reaches rapier.
pub struct StepContext<'a> {
    /// Time step of this frame (s).
    pub dt: Real,
    /// Gravity (m/s²), rapier's.
    pub gravity: Vector,
    /// Read-only view of rapier's colliders and bodies.
    pub colliders: ColliderView<'a>,
    pub(super) ledger: &'a mut Ledger,
    pub(super) stage: Stage,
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
        self.ledger
            .push_force(self.colliders.bodies(), self.dt, body, force, torque);
    }

    /// Queue a force (N) through `body`'s centre of mass for the next rapier step.
    pub fn add_force(&mut self, body: RigidBodyHandle, force: Vector) {
        if self.reactive(body).is_some() {
            self.ledger
                .push_force(self.colliders.bodies(), self.dt, body, force, Vector::ZERO);
        }
    }

    /// Queue a torque (N m) on `body` for the next rapier step.
    pub fn add_torque(&mut self, body: RigidBodyHandle, torque: Vector) {
        if self.reactive(body).is_some() {
            self.ledger
                .push_force(self.colliders.bodies(), self.dt, body, Vector::ZERO, torque);
        }
    }

    /// Queue a displacement of `body`, applied after this stage's impulses: its centre of mass
    /// moves by `translation` (m) and it turns by the rotation vector `rotation` (rad) about it.
    /// No velocity changes and no momentum is exchanged.
    ///
    /// For effects that integrate a rapier body's motion inside their own substeps: an impulse
    /// the effect gave the body at substep time `t` also moved it by `dv (t_end - t)` by the end
    /// of the frame, which rapier, having stepped already, cannot know. Queuing that
    /// displacement puts the body where the substepped motion has it, instead of one frame
    /// late. The collider poses the other effects read in this stage are not updated; rapier
    /// moves the colliders with the body at its next step.
    pub fn displace_body(&mut self, body: RigidBodyHandle, translation: Vector, rotation: Vector) {
        if self.reactive(body).is_none() {
            return;
        }
        // A move no velocity below MAX_VELOCITY_CHANGE could make in this frame is refused too.
        let reach = MAX_VELOCITY_CHANGE * self.dt;
        if !(is_finite(translation) && is_finite(rotation))
            || translation.length() > reach
            || rotation.length() > reach
        {
            self.ledger.rejected += 1;
            return;
        }
        self.ledger.moves.push((body, translation, rotation));
    }

    /// Queue putting `body` to sleep in rapier (`RigidBody::sleep`: its velocities are zeroed
    /// and rapier stops simulating it until something wakes it), applied after this stage's
    /// impulses and displacements: a sleeping effect holds the bodies resting on it this way.
    pub fn sleep_body(&mut self, body: RigidBodyHandle) {
        if self.reactive(body).is_some() {
            self.ledger.rests.push((body, true));
        }
    }

    /// Queue waking `body` in rapier (`RigidBody::wake_up`), applied after this stage's
    /// impulses and displacements.
    pub fn wake_body(&mut self, body: RigidBodyHandle) {
        if self.reactive(body).is_some() {
            self.ledger.rests.push((body, false));
        }
    }

    /// Velocity of `body`'s material at world point `p`, including the impulses this effect
    /// queued so far in this stage (so its several contacts on one body see each other's
    /// effect; other effects' impulses of the same stage are not seen: effects are independent
    /// within a stage).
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

    /// The velocity change `(dv, dw)` (m/s, rad/s) the impulses this effect queued on `body`
    /// so far in this stage will cause.
    #[cfg_attr(not(all(feature = "cloth", feature = "fem")), allow(dead_code))]
    pub(crate) fn pending_velocity(&self, body: RigidBodyHandle) -> (Vector, Vector) {
        self.ledger
            .pending
            .get(&body)
            .copied()
            .unwrap_or((Vector::ZERO, Vector::ZERO))
    }

    /// The sum of the impulses and angular impulses (about the centre of mass) this effect
    /// queued on `body` so far in this stage, in f64.
    #[cfg_attr(not(all(feature = "cloth", feature = "fem")), allow(dead_code))]
    pub(crate) fn queued_impulse(&self, body: RigidBodyHandle) -> ([f64; 3], [f64; 3]) {
        let (mut lin, mut ang) = ([0.0f64; 3], [0.0f64; 3]);
        for (b, l, a) in &self.ledger.impulses {
            if *b == body {
                for k in 0..3 {
                    lin[k] += l[k] as f64;
                    ang[k] += a[k] as f64;
                }
            }
        }
        (lin, ang)
    }

    /// This context with the colliders of the bodies in `shifts` met where the shifts put
    /// them (see [`BodyShift`](crate::collision::BodyShift)); same ledger.
    #[cfg_attr(not(all(feature = "cloth", feature = "fem")), allow(dead_code))]
    pub(crate) fn with_shifts<'b>(
        &'b mut self,
        shifts: &'b [crate::collision::BodyShift],
    ) -> StepContext<'b> {
        StepContext {
            dt: self.dt,
            gravity: self.gravity,
            colliders: self.colliders.with_shifts(shifts),
            ledger: &mut *self.ledger,
            stage: self.stage,
        }
    }

    fn reactive(&self, body: RigidBodyHandle) -> Option<&rapier3d::dynamics::RigidBody> {
        self.colliders
            .bodies()
            .get(body)
            .filter(|b| b.is_dynamic() && !b.is_soft_frame())
    }
}

/// The largest velocity change (m/s, and rad/s for spin) one ledger entry may give a body: a
/// finite impulse or force past it (an effect blowing up before its state turns non-finite) is
/// refused and counted like a non-finite one. No contact of a game scene comes near it (a
/// body hitting a wall at 1 km/s changes its speed by less).
pub const MAX_VELOCITY_CHANGE: Real = 1.0e4;

/// The write-only record of what effects do to rapier's bodies during one stage.
#[derive(Clone, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub(super) struct Ledger {
    /// `(body, linear impulse, angular impulse about the centre of mass)`, in push order.
    pub(super) impulses: Vec<(RigidBodyHandle, Vector, Vector)>,
    /// `(body, force, torque about the centre of mass)`, in push order.
    pub(super) forces: Vec<(RigidBodyHandle, Vector, Vector)>,
    /// `(body, translation of the centre of mass, rotation vector about it)`, in push order.
    pub(super) moves: Vec<(RigidBodyHandle, Vector, Vector)>,
    /// `(body, sleep)`: put to sleep (`true`) or woken (`false`), in push order.
    #[cfg_attr(feature = "serde", serde(default))]
    pub(super) rests: Vec<(RigidBodyHandle, bool)>,
    /// Velocity change `(dv, dw)` the queued impulses will cause, per body.
    pub(super) pending: HashMap<RigidBodyHandle, (Vector, Vector)>,
    /// Entries refused because they were not finite.
    pub(super) rejected: usize,
    /// The forces this effect pushed in the last stage 1 (taken back off the bodies' velocities
    /// if it stops in the stage 3 that follows).
    #[cfg_attr(feature = "serde", serde(default))]
    pub(super) stage1: Vec<(RigidBodyHandle, Vector, Vector)>,
}

impl Ledger {
    /// Empties the ledger; returns how many impulses, forces and moves it held.
    pub(super) fn clear(&mut self) -> usize {
        let n = self.impulses.len() + self.forces.len() + self.moves.len() + self.rests.len();
        self.rests.clear();
        self.impulses.clear();
        self.forces.clear();
        self.moves.clear();
        self.pending.clear();
        self.rejected = 0;
        n
    }

    /// Moves `other`'s impulses, forces and moves after this ledger's, in their order, and
    /// empties it.
    pub(super) fn merge(&mut self, other: &mut Ledger) {
        self.impulses.append(&mut other.impulses);
        self.forces.append(&mut other.forces);
        self.moves.append(&mut other.moves);
        self.rests.append(&mut other.rests);
        other.pending.clear();
        other.rejected = 0;
    }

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
        let mp = bodies[body].mass_properties();
        let dv = mp.effective_inv_mass * lin;
        let dw = mp.effective_world_inv_inertia * ang;
        // Finite but absurd (a blow-up that has not turned non-finite yet), in one entry or in
        // the sum of this effect's entries on the body in this stage.
        let e = self
            .pending
            .entry(body)
            .or_insert((Vector::ZERO, Vector::ZERO));
        let (total_v, total_w) = (e.0 + dv, e.1 + dw);
        if dv.length() > MAX_VELOCITY_CHANGE
            || dw.length() > MAX_VELOCITY_CHANGE
            || total_v.length() > MAX_VELOCITY_CHANGE
            || total_w.length() > MAX_VELOCITY_CHANGE
        {
            self.rejected += 1;
            return;
        }
        *e = (total_v, total_w);
        self.impulses.push((body, lin, ang));
    }

    fn push_force(
        &mut self,
        bodies: &RigidBodySet,
        dt: Real,
        body: RigidBodyHandle,
        force: Vector,
        torque: Vector,
    ) {
        let mp = bodies[body].mass_properties();
        let dv = (mp.effective_inv_mass * force).length() * dt;
        let dw = (mp.effective_world_inv_inertia * torque).length() * dt;
        if !(is_finite(force) && is_finite(torque))
            || dv > MAX_VELOCITY_CHANGE
            || dw > MAX_VELOCITY_CHANGE
        {
            self.rejected += 1;
            return;
        }
        self.forces.push((body, force, torque));
    }
}
