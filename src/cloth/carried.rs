//! Dissipation at the bodies a cloth carries, once per frame: the Kelvin–Voigt damping of the
//! cloth's stretch as the bodies feel it ([`ClothParameters::support_damping`]) and rolling
//! resistance ([`ClothParameters::rolling_resistance`]).
//!
//! Both act on the frame's total contact impulse `J` the cloth gave each dynamic body (what it
//! queued on the body, or with co-integration its contacts' impulses): a per-body quantity
//! that the contacts' Gauss–Seidel passes and solver steps do not make noisy, since they sum
//! to it. Each takes energy out only (never more than stops the motion it opposes), and the
//! world takes the reaction (the fixed pins for the damping; the ground or the pins through
//! the cloth for rolling resistance, whose angular impulse the cloth's vertices do not receive).

use rapier3d::dynamics::RigidBodyHandle;

use super::builder::PinTarget;
use super::Cloth;
use crate::math::{Real, Vector};
use crate::world::StepContext;

impl Cloth {
    /// The dynamic bodies the cloth's contacts pushed this frame and the impulse (N s) each
    /// received, in the candidates' order.
    fn carried(&self, ctx: &StepContext<'_>) -> Vec<(RigidBodyHandle, Vector)> {
        let view = ctx.colliders;
        let mut out: Vec<(RigidBodyHandle, Vector)> = Vec::new();
        for &c in &self.candidates {
            let Some(body) = view.colliders().get(c).and_then(|co| co.parent()) else {
                continue;
            };
            if !view.is_reactive(Some(body)) || out.iter().any(|(b, _)| *b == body) {
                continue;
            }
            if self
                .pins
                .iter()
                .any(|p| matches!(p.target, PinTarget::Body { body: pb, .. } if pb == body))
            {
                continue; // a pin's pull is not a support
            }
            let j = if self.params.co_integrate {
                self.shadows.contact_impulse(body)
            } else {
                let (lin, _) = ctx.queued_impulse(body);
                Some(crate::coupling::shadow::v64(lin))
            };
            if let Some(j) = j.filter(|j| *j != Vector::ZERO && crate::math::is_finite(*j)) {
                out.push((body, j));
            }
        }
        out
    }

    /// The fixed pins' mean velocity (m/s) over the frame of `dt` ending at `pin_end`, if the
    /// cloth has a fixed pin.
    fn anchor_velocity(&self, dt: Real, pin_end: &[Vector]) -> Option<Vector> {
        let (mut sum, mut n) = (Vector::ZERO, 0u32);
        for (k, pin) in self.pins.iter().enumerate() {
            if matches!(pin.target, PinTarget::Fixed(_)) {
                sum += (pin_end[k] - self.pin_last[k]) / dt;
                n += 1;
            }
        }
        (n > 0).then(|| sum / n as Real)
    }

    /// At the end of a frame (before the co-integrated bodies' shadows are queued): support
    /// damping and rolling resistance on the carried bodies; remembers this frame's impulses.
    pub(super) fn dissipate_at_carried(&mut self, ctx: &mut StepContext<'_>, pin_end: &[Vector]) {
        let (beta, roll) = (self.params.support_damping, self.params.rolling_resistance);
        if ctx.dt <= 0.0 || (beta <= 0.0 && roll <= 0.0) {
            self.carried_last.clear();
            return;
        }
        let now = self.carried(ctx);
        let anchor = self.anchor_velocity(ctx.dt, pin_end);
        for &(body, j) in &now {
            let rb = &ctx.colliders.bodies()[body];
            let (dv, dw) = ctx.pending_velocity(body);
            let (v, w) = (rb.linvel() + dv, rb.angvel() + dw);
            let (mass, com) = (rb.mass(), rb.mass_properties().world_com);
            let inv_inertia = rb.mass_properties().effective_world_inv_inertia;
            // Support damping (co-integrated bodies only): `beta (F - F_prev)`, `F = J / dt`,
            // where it opposes the body's velocity relative to the fixed pins, at most stopping
            // it. Without co-integration the frame's impulse reaches the body after rapier's
            // step, and damping its changes made the default trampoline's box bounce more
            // (0.0089 / 0.042 -> 0.17 / 0.13 m/s in the last second).
            let prev = self.carried_last.iter().find(|(b, _)| *b == body);
            let damped = beta > 0.0 && self.params.co_integrate;
            if let (true, Some(anchor), Some(&(_, j_prev))) = (damped, anchor, prev) {
                let d = (j - j_prev) * (beta / ctx.dt);
                let len = d.length();
                if len > 0.0 && len.is_finite() {
                    let dir = d / len;
                    let along = (v - anchor).dot(dir);
                    if along < 0.0 {
                        ctx.apply_impulse(body, dir * len.min(-along * mass));
                    }
                }
            }
            // Rolling resistance: an angular impulse against the rolling part of the spin (about
            // axes across the support direction), at most `mu_r |J| r` (`r` how far the body
            // reaches from its centre of mass towards the cloth) and at most stopping it.
            if roll > 0.0 {
                let n = j.normalize_or_zero();
                let w_roll = w - n * n.dot(w);
                let size = w_roll.length();
                if size > 0.0 && size.is_finite() && n != Vector::ZERO {
                    let axis = w_roll / size;
                    let reach = self.reach_towards(ctx, body, com, -n);
                    let k = axis.dot(inv_inertia * axis);
                    if reach > 0.0 && k > 0.0 {
                        let l = (roll * j.length() * reach).min(size / k);
                        ctx.apply_torque_impulse(body, -axis * l);
                    }
                }
            }
        }
        self.carried_last = now;
    }

    /// How far (m) `body`'s colliders reach from `com` in the direction `dir` (their support
    /// point; a collider without a support map by its bounding box).
    fn reach_towards(
        &self,
        ctx: &StepContext<'_>,
        body: RigidBodyHandle,
        com: Vector,
        dir: Vector,
    ) -> Real {
        let view = ctx.colliders;
        let mut reach: Real = 0.0;
        for &c in view.bodies()[body].colliders() {
            let Some(co) = view.colliders().get(c) else {
                continue;
            };
            let p = match co.shape().as_support_map() {
                Some(s) => s.support_point(co.position(), dir),
                None => {
                    let aabb = co.compute_aabb();
                    Vector::new(
                        if dir.x >= 0.0 {
                            aabb.maxs.x
                        } else {
                            aabb.mins.x
                        },
                        if dir.y >= 0.0 {
                            aabb.maxs.y
                        } else {
                            aabb.mins.y
                        },
                        if dir.z >= 0.0 {
                            aabb.maxs.z
                        } else {
                            aabb.mins.z
                        },
                    )
                }
            };
            reach = reach.max((p - com).dot(dir));
        }
        reach
    }
}
