//! Support before rapier's step (co-integrated contacts with [`SurfaceCoupling::support`]):
//! in stage 1 each supported body gets the mean force and torque the contacts gave it, and
//! every substep its shadow gives that support's share back.

use rapier3d::dynamics::RigidBodyHandle;

use super::{v64, Shadow, SurfaceContacts, SurfaceCoupling};
use crate::math::{Real, Vector};
use crate::world::StepContext;

/// A stage-1 support force on a dynamic body: the mean force and torque (about the centre of
/// mass) the co-integrated contacts gave it over the last frame.
#[derive(Clone, Copy)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub(super) struct Support {
    handle: RigidBodyHandle,
    force: Vector,
    torque: Vector,
}

impl SurfaceContacts {
    /// Stage 1 (co-integrated): pushes on each dynamic body the mean force and torque the
    /// contacts gave it over the last frame, so rapier's step (its contacts between that body
    /// and the bodies resting on it) sees the support in the same step.
    pub(crate) fn push_support(&mut self, ctx: &mut StepContext<'_>, params: &SurfaceCoupling) {
        self.support.clear();
        if !(params.enabled && params.co_integrate && params.support) || ctx.dt <= 0.0 {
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

    /// Drops the supports (the body is asleep): the next awake frame starts without one.
    pub(crate) fn forget_support(&mut self) {
        self.last.clear();
        self.prev.clear();
        self.support.clear();
    }

    /// Starts a frame of substeps of `dt` (s): no body has moved off rapier's path yet; each
    /// body supported in stage 1 gets its shadow, with the support's share per substep.
    pub(crate) fn begin_frame(&mut self, ctx: &StepContext<'_>, dt: Real) {
        self.shadows.clear();
        for s in self.support.drain(..) {
            if !ctx.colliders.is_reactive(Some(s.handle)) {
                continue;
            }
            let mut sh = Shadow::new(s.handle, &ctx.colliders.bodies()[s.handle]);
            sh.refund = s.force * dt;
            sh.refund_ang = s.torque * dt;
            self.shadows.push(sh);
        }
    }

    /// Starts a substep of `dt` (s), co-integrated: the shadows move on with the velocity the
    /// earlier substeps gave them, and give back the support's share of this substep.
    pub(crate) fn begin_substep(&mut self, dt: Real) {
        for s in &mut self.shadows {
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

    /// Ends a frame: queues the impulse each co-integrated body received over the frame's
    /// substeps and the displacement it has beyond rapier's path.
    pub(crate) fn end_frame(&mut self, ctx: &mut StepContext<'_>) {
        self.last.clear();
        let mut raw = Vec::with_capacity(self.shadows.len());
        for s in &self.shadows {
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
        for s in &self.shadows {
            if s.disp != Vector::ZERO || s.rot != Vector::ZERO {
                ctx.displace_body(s.handle, s.disp, s.rot);
            }
        }
        self.shadows.clear();
    }
}
