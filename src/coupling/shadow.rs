//! Dynamic rapier bodies co-integrated inside an effect's substeps (the FEM's surface contacts,
//! the cloth's contacts): each touched body gets a *shadow*, its motion within the frame beyond
//! rapier's path (the velocity change the contacts gave it so far and the displacement and
//! rotation that change caused since), queued at the end of the frame with
//! [`StepContext::displace_body`]; and a *support*: in stage 1 the body gets the mean force and
//! torque the contacts gave it over the last frame (the weaker of the last two frames), so that
//! rapier does not first integrate gravity into a body resting on the effect and rapier's own
//! contacts (a stack on the body) see the support in the same step, and every substep the
//! shadow gives that support's share back, so the body receives exactly the contacts'
//! impulses.
//!
//! Two ways to keep the shadow's velocity: the effect adds the contacts' impulses to the
//! shadow itself and they are queued once at the end of the frame ([`BodyShadows::begin_substep`],
//! the FEM), or the effect queues them on the ledger as it goes and the shadow reads its
//! velocity change from there ([`BodyShadows::begin_substep_ledger`], the cloth).

// Used by the cloth and the FEM body; which parts a build uses depends on its features.
#![cfg_attr(not(all(feature = "cloth", feature = "fem")), allow(dead_code))]

use rapier3d::dynamics::{RigidBody, RigidBodyHandle};

use crate::collision::BodyShift;
use crate::math::{Matrix, Real, Vector};
use crate::world::StepContext;

/// A vector from its f64 sum.
pub(crate) const fn v64(s: [f64; 3]) -> Vector {
    Vector::new(s[0] as Real, s[1] as Real, s[2] as Real)
}

/// A dynamic body's motion within the frame beyond rapier's path: the velocity change the
/// contacts gave it so far and the displacement and rotation that change caused since.
#[derive(Clone)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub(crate) struct Shadow {
    pub(crate) handle: RigidBodyHandle,
    pub(crate) dv: Vector,
    pub(crate) dw: Vector,
    pub(crate) disp: Vector,
    pub(crate) rot: Vector,
    /// The frame's impulse and angular impulse about the centre of mass on the body so far,
    /// summed in f64 and queued once at the end of the frame (net of the support refunds).
    pub(crate) lin: [f64; 3],
    pub(crate) ang: [f64; 3],
    /// The contacts' impulse and angular impulse over the frame (the next frame's support is
    /// their mean force).
    pub(crate) contact_lin: [f64; 3],
    pub(crate) contact_ang: [f64; 3],
    /// The stage-1 support's share of one substep (impulse, angular impulse), taken back from
    /// the body at every substep: what the contacts give it replaces it.
    refund: Vector,
    refund_ang: Vector,
    /// Ledger mode: the refunds queued on the ledger so far this frame.
    #[cfg_attr(feature = "serde", serde(default))]
    refunded: [f64; 6],
    inv_mass: Vector,
    inv_inertia: Matrix,
}

impl Shadow {
    pub(crate) fn new(handle: RigidBodyHandle, rb: &RigidBody) -> Shadow {
        let mp = rb.mass_properties();
        Shadow {
            handle,
            dv: Vector::ZERO,
            dw: Vector::ZERO,
            disp: Vector::ZERO,
            rot: Vector::ZERO,
            lin: [0.0; 3],
            ang: [0.0; 3],
            contact_lin: [0.0; 3],
            contact_ang: [0.0; 3],
            refund: Vector::ZERO,
            refund_ang: Vector::ZERO,
            refunded: [0.0; 6],
            inv_mass: mp.effective_inv_mass,
            inv_inertia: mp.effective_world_inv_inertia.mul_mat(Matrix::IDENTITY),
        }
    }
}

/// A stage-1 support force on a dynamic body: the mean force and torque (about the centre of
/// mass) the co-integrated contacts gave it over the last frame.
#[derive(Clone, Copy)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub(crate) struct Support {
    handle: RigidBodyHandle,
    force: Vector,
    torque: Vector,
}

/// The shadows of one effect's co-integrated bodies and their supports.
#[derive(Clone, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub(crate) struct BodyShadows {
    /// This frame's shadows.
    pub(crate) list: Vec<Shadow>,
    /// The last frame's contact forces per body (the next stage 1's supports).
    last: Vec<Support>,
    /// The contact impulses of the last frame, per body.
    prev: Vec<Support>,
    /// The supports pushed in this frame's stage 1.
    support: Vec<Support>,
}

impl BodyShadows {
    /// The index of `handle`'s shadow, if it has one.
    pub(crate) fn find(&self, handle: RigidBodyHandle) -> Option<usize> {
        self.list.iter().position(|s| s.handle == handle)
    }

    /// The index of `handle`'s shadow, made if it has none.
    pub(crate) fn ensure(&mut self, handle: RigidBodyHandle, rb: &RigidBody) -> usize {
        match self.find(handle) {
            Some(k) => k,
            None => {
                self.list.push(Shadow::new(handle, rb));
                self.list.len() - 1
            }
        }
    }

    /// The shadows' displacements, for [`ColliderView`](crate::collision::ColliderView)'s
    /// shifted poses.
    pub(crate) fn shifts(&self, out: &mut Vec<BodyShift>) {
        out.clear();
        out.extend(self.list.iter().map(|s| BodyShift {
            body: s.handle,
            disp: s.disp,
            rot: s.rot,
            seen: (s.dv, s.dw),
        }));
    }

    /// Stage 1 (`on`: co-integrated with support): pushes on each dynamic body the mean force
    /// and torque the contacts gave it over the last frame, so rapier's step (its contacts
    /// between that body and the bodies resting on it) sees the support in the same step.
    pub(crate) fn push_support(&mut self, ctx: &mut StepContext<'_>, on: bool) {
        self.support.clear();
        if !on || ctx.dt <= 0.0 {
            self.last.clear();
            return;
        }
        for s in self.last.drain(..) {
            if !ctx.colliders.is_reactive(Some(s.handle)) {
                continue;
            }
            let (force, torque) = (s.force / ctx.dt, s.torque / ctx.dt);
            if !(crate::math::is_finite(force) && crate::math::is_finite(torque)) {
                continue;
            }
            ctx.add_force(s.handle, force);
            ctx.add_torque(s.handle, torque);
            self.support.push(Support {
                handle: s.handle,
                force,
                torque,
            });
        }
    }

    /// Drops the supports (the effect is asleep): the next awake frame starts without one.
    pub(crate) fn forget_support(&mut self) {
        self.last.clear();
        self.prev.clear();
        self.support.clear();
    }

    /// Starts a frame of substeps of `dt` (s): no body has moved off rapier's path yet; each
    /// body supported in stage 1 gets its shadow, with the support's share per substep.
    pub(crate) fn begin_frame(&mut self, ctx: &StepContext<'_>, dt: Real) {
        self.list.clear();
        for s in self.support.drain(..) {
            if !ctx.colliders.is_reactive(Some(s.handle)) {
                continue;
            }
            let mut sh = Shadow::new(s.handle, &ctx.colliders.bodies()[s.handle]);
            sh.refund = s.force * dt;
            sh.refund_ang = s.torque * dt;
            self.list.push(sh);
        }
    }

    /// Starts a substep of `dt` (s): the shadows move on with the velocity the earlier
    /// substeps gave them, and give back the support's share of this substep.
    pub(crate) fn begin_substep(&mut self, dt: Real) {
        for s in &mut self.list {
            s.disp += s.dv * dt;
            s.rot += s.dw * dt;
            let (j, l) = (s.refund, s.refund_ang);
            if j != Vector::ZERO || l != Vector::ZERO {
                s.dv -= s.inv_mass * j;
                s.dw -= s.inv_inertia * l;
                for a in 0..3 {
                    s.lin[a] -= j[a] as f64;
                    s.ang[a] -= l[a] as f64;
                }
            }
        }
    }

    /// Ledger mode, at the start of a substep of `dt` (s): each shadow's velocity change is
    /// what the effect queued on the body so far this frame (contacts and refunds), the shadow
    /// moves on with it, and the support's share of this substep is queued back.
    pub(crate) fn begin_substep_ledger(&mut self, ctx: &mut StepContext<'_>, dt: Real) {
        for s in &mut self.list {
            (s.dv, s.dw) = ctx.pending_velocity(s.handle);
            s.disp += s.dv * dt;
            s.rot += s.dw * dt;
            let (j, l) = (s.refund, s.refund_ang);
            if j != Vector::ZERO || l != Vector::ZERO {
                ctx.apply_impulse(s.handle, -j);
                ctx.apply_torque_impulse(s.handle, -l);
                for a in 0..3 {
                    s.refunded[a] += j[a] as f64;
                    s.refunded[3 + a] += l[a] as f64;
                }
            }
        }
    }

    /// Ledger mode, before [`BodyShadows::end_frame`]: the contacts' impulses over the frame
    /// are what the effect queued on each body beyond the refunds.
    pub(crate) fn collect_ledger(&mut self, ctx: &StepContext<'_>) {
        for s in &mut self.list {
            let (lin, ang) = ctx.queued_impulse(s.handle);
            for a in 0..3 {
                s.contact_lin[a] = lin[a] + s.refunded[a];
                s.contact_ang[a] = ang[a] + s.refunded[3 + a];
            }
        }
    }

    /// The contacts' impulse on `handle` over this frame (after
    /// [`BodyShadows::collect_ledger`] in ledger mode), if it has a shadow.
    pub(crate) fn contact_impulse(&self, handle: RigidBodyHandle) -> Option<Vector> {
        self.list
            .iter()
            .find(|s| s.handle == handle)
            .map(|s| v64(s.contact_lin))
    }

    /// Ends a frame: queues the impulse each co-integrated body received over the frame's
    /// substeps and the displacement it has beyond rapier's path.
    pub(crate) fn end_frame(&mut self, ctx: &mut StepContext<'_>) {
        self.last.clear();
        let mut raw = Vec::with_capacity(self.list.len());
        for s in &self.list {
            if s.lin != [0.0; 3] {
                ctx.apply_impulse(s.handle, v64(s.lin));
            }
            if s.ang != [0.0; 3] {
                ctx.apply_torque_impulse(s.handle, v64(s.ang));
            }
            if s.contact_lin != [0.0; 3] {
                raw.push(Support {
                    handle: s.handle,
                    force: v64(s.contact_lin),
                    torque: v64(s.contact_ang),
                });
            }
        }
        // The weaker of this frame's and the last one's: a support pushed too strong lets the
        // body leave the surface in the frame's first substeps and take less from it, and the
        // next frame's support is then too weak (a two-frame swing); the weaker of two frames
        // damps that and equals both when the body rests.
        for r in &raw {
            let pick = match self.prev.iter().find(|p| p.handle == r.handle) {
                Some(p) if p.force.length_squared() < r.force.length_squared() => *p,
                Some(_) => *r,
                None => continue,
            };
            self.last.push(pick);
        }
        self.prev = raw;
        for s in &self.list {
            if s.disp != Vector::ZERO || s.rot != Vector::ZERO {
                ctx.displace_body(s.handle, s.disp, s.rot);
            }
        }
        self.list.clear();
    }
}
