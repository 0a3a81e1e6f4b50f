//! The cloth's contacts and its two-way coupling with rapier: the candidate colliders of a
//! frame, the clamps held inside the solve (with the mass split of dynamic bodies), their
//! reactions and friction, the pins' reactions, the momentum sharing that makes cloth plus
//! bodies conserve momentum, and the vertex contacts after the solve.

use rapier3d::dynamics::RigidBodyHandle;
use rapier3d::parry::bounding_volume::{Aabb, BoundingVolume};

use super::step::PinnedStep;
use super::Cloth;
use crate::collision::points_aabb;
use crate::coupling::{
    particle_candidates, resolve_particle_contacts_at, resolve_particle_contacts_swept,
    ContactStats, MassSplit,
};
use crate::math::{Real, Vector};
use crate::par::{self, Grain};
use crate::world::sleep::{fastest, resting_bounds};
use crate::world::StepContext;

impl Cloth {
    /// The box in which a moving rapier body wakes the sleeping cloth (the candidates' box at
    /// rest).
    fn sleep_bounds(&self, ctx: &StepContext<'_>) -> Option<Aabb> {
        let p = &self.params;
        resting_bounds(
            &self.state.positions,
            ctx,
            p.gravity_scale,
            p.contact.thickness + 1.0e-3,
        )
    }

    /// Start of a frame: `true` if the cloth stays asleep (see [`crate::world::Sleep`]); a pin
    /// whose target moved since the last frame (or whose body is gone) wakes it.
    pub(super) fn stays_asleep(&mut self, ctx: &mut StepContext<'_>) -> bool {
        if !self.sleep.is_asleep() {
            return self
                .sleep
                .stays_asleep(ctx, &self.params, None, self.params.groups, false);
        }
        let moved = (0..self.pins.len()).any(|k| self.pin_target(ctx, k) != Some(self.pin_last[k]));
        let bounds = self.sleep_bounds(ctx);
        let groups = self.params.groups;
        self.sleep
            .stays_asleep(ctx, &self.params, bounds, groups, moved)
    }

    /// End of an awake frame: counts the still time (see [`crate::world::Sleep`]).
    pub(super) fn observe_sleep(&mut self, ctx: &mut StepContext<'_>) {
        let bounds = self.sleep_bounds(ctx);
        let p = self.params;
        let (state, life) = (&mut self.state, &mut self.life);
        self.sleep
            .observe_particles(ctx, &p.sleep, &p, p.groups, bounds, state, life);
    }

    /// The candidate colliders of the frame, once per frame: those near the cloth's bounds
    /// grown by its own motion (and, with swept contacts, those whose motion over the frame
    /// reaches them).
    pub(super) fn find_candidates(&mut self, ctx: &StepContext<'_>, gravity: Vector) {
        let p = &self.params;
        let vmax = fastest(&self.state.velocities);
        let margin = (vmax + gravity.length() * ctx.dt) * ctx.dt + p.contact.thickness + 1.0e-3;
        if !p.swept_contacts {
            particle_candidates(
                &ctx.colliders,
                &self.state.positions,
                margin,
                p.groups,
                &mut self.candidates,
            );
            return;
        }
        self.candidates.clear();
        if let Some(aabb) = points_aabb(&self.state.positions, margin) {
            ctx.colliders.swept_candidates(
                &aabb,
                p.sweep_reach,
                ctx.dt,
                p.groups,
                &mut self.candidates,
            );
        }
    }

    /// After the solve: every vertex is kept `thickness` outside every candidate collider.
    /// Colliders are met where they were at the end of this substep (rewound from rapier's
    /// end-of-frame pose by `lag`), and swept over the substep's motion.
    pub(super) fn vertex_contacts(
        &mut self,
        ctx: &mut StepContext<'_>,
        h: Real,
        lag: Real,
    ) -> ContactStats {
        let p = &self.params;
        if p.swept_contacts {
            resolve_particle_contacts_swept(
                ctx,
                &self.candidates,
                &self.x_start,
                &mut self.state.positions,
                &mut self.state.velocities,
                &self.inv_mass,
                &p.contact,
                h,
                lag,
            )
        } else {
            resolve_particle_contacts_at(
                ctx,
                &self.candidates,
                &mut self.state.positions,
                &mut self.state.velocities,
                &self.inv_mass,
                &p.contact,
                lag,
            )
        }
    }

    /// Vertices within twice the contact thickness of a collider at the start of the substep
    /// are held, during the solve, on the collider's tangent plane at the thickness (at the
    /// collider's pose `lag` before rapier's end of frame). The solver then feels the contact
    /// as a constraint, and its multiplier is the contact force, so a heavy body resting on a
    /// light cloth is carried by the springs' tension rather than by the light vertices'
    /// momentum.
    pub(super) fn find_clamps(&mut self, ctx: &StepContext<'_>, lag: Real, h: Real) {
        self.ws.clear_clamps();
        self.clamps.clear();
        if self.candidates.is_empty() {
            return;
        }
        let view = ctx.colliders;
        let t = self.params.contact.thickness;
        let reach = 2.0 * t + 1.0e-4;
        let (x, w, cands) = (&self.state.positions, &self.inv_mass, &self.candidates);
        let material = self.params.contact.material;
        let mut bounds = Vec::new();
        view.candidate_bounds(cands, lag, reach, &mut bounds);
        let find = |i: usize| -> Option<Clamp> {
            if w[i] <= 0.0 {
                return None;
            }
            let p = Aabb::new(x[i], x[i]);
            if !bounds.iter().any(|b| b.intersects(&p)) {
                return None;
            }
            let c = view.deepest_contact_at(cands, x[i], reach, lag)?;
            (c.distance < reach).then(|| Clamp {
                vertex: i,
                normal: c.normal,
                point: c.point,
                body: c.body,
                reactive: view.is_reactive(c.body),
                friction: material.combined_with(&view.colliders()[c.collider]).1,
                impulse: Vector::ZERO,
            })
        };
        self.clamps = par::filter_map(Grain::QUERY, x.len(), find);
        // Mass splitting: a dynamic body touched by `n` clamps lends each the share `1/n` of
        // its effective mass along the normal at that point.
        let split = MassSplit::new(
            self.clamps
                .iter()
                .filter(|c| c.reactive)
                .map(|c| c.body.expect("reactive implies a body")),
        );
        for c in &self.clamps {
            let i = c.vertex;
            self.ws.clamp_n[i] = c.normal;
            self.ws.clamp_c[i] = c.normal.dot(c.point) + t;
            let (k, share) = match (c.reactive, c.body) {
                (true, Some(b)) => {
                    let at = view.point_at_frame_end(Some(b), c.point, lag);
                    let w_body = split.inverse_mass(&view, b, at, c.normal);
                    let m = self.rest.masses[i];
                    if w_body > 0.0 {
                        let mass = 1.0 / w_body;
                        (mass / (h * h), mass / (m + mass))
                    } else {
                        (Real::INFINITY, 1.0)
                    }
                }
                _ => (Real::INFINITY, 1.0),
            };
            self.ws.clamp_k[i] = k;
            self.ws.clamp_share[i] = share;
        }
        self.ws.any_clamp = !self.clamps.is_empty();
    }

    /// After the solve: the clamps' impulses go (negated) to dynamic bodies, and Coulomb
    /// friction bounded by them slows the vertices' sliding relative to the collider. Returns
    /// the number of clamps that pushed.
    pub(super) fn clamp_reactions(&mut self, ctx: &mut StepContext<'_>, lag: Real) -> usize {
        let mut count = 0;
        for c in &self.clamps {
            let jn = c.impulse.length();
            if jn <= 0.0 {
                continue;
            }
            count += 1;
            let i = c.vertex;
            let m = self.rest.masses[i];
            // The contact point where that material point of the body is at the end of the
            // frame (the collider was met `lag` earlier): its velocity and lever arm.
            let at = ctx.colliders.point_at_frame_end(c.body, c.point, lag);
            let v_body = ctx.body_velocity_at(c.body, at);
            let v_rel = self.state.velocities[i] - v_body;
            let vt = v_rel - c.normal * v_rel.dot(c.normal);
            let vt_len = vt.length();
            let mut friction = Vector::ZERO;
            if vt_len > 1.0e-9 {
                let dv = vt_len.min(c.friction * jn / m);
                friction = -vt * (dv / vt_len);
                self.state.velocities[i] += friction;
            }
            if c.reactive {
                let body = c.body.expect("reactive implies a body");
                ctx.apply_impulse_at_point(body, -(c.impulse + friction * m), at);
            }
        }
        count
    }

    /// Impulses on dynamic bodies holding pinned vertices: what holding the vertex took this
    /// substep, the cloth's pull plus the vertex's weight less its own momentum change,
    /// `pull + h m g - m (v_new - v_old)`.
    pub(super) fn pin_reactions(
        &mut self,
        ctx: &mut StepContext<'_>,
        h: Real,
        gravity: Vector,
        pinned: &[PinnedStep],
        lag: Real,
    ) {
        for pin in pinned {
            let Some(body) = pin.body else { continue };
            let m = self.rest.masses[pin.vertex];
            let onto_body = pin.pull + gravity * (m * h) - (pin.v_new - pin.v_old) * m;
            // The pin's point as of the end of the frame (its target follows the body through
            // the frame, `lag` behind rapier's pose): the pull's lever arm it had then.
            let at =
                ctx.colliders
                    .point_at_frame_end(Some(body), self.state.positions[pin.vertex], lag);
            ctx.apply_impulse_at_point(body, onto_body, at);
        }
    }
}

/// Makes the impulses of the pins and clamps add up to `injected` (N s), the momentum the solve
/// actually gave the free vertices beyond gravity. Each constraint's own estimate (a pin's
/// spring pull, a clamp's contact multiplier) is kept, and the difference (the unconverged part
/// of the solve) goes to the fixed pins when there are any (the world absorbs it, as it absorbs
/// everything fixed pins do), and is otherwise shared by all constraints in proportion to their
/// estimates' sizes, so that cloth plus rapier bodies conserve linear momentum exactly.
pub(super) fn share_injected_momentum(
    pinned: &mut [PinnedStep],
    clamps: &mut [Clamp],
    injected: rapier3d::glamx::DVec3,
) {
    use rapier3d::glamx::DVec3;
    // Pins: `pull` is what the cloth does to the pin, so the pin gives the cloth `-pull`.
    let estimated: DVec3 = clamps.iter().map(|c| c.impulse.as_dvec3()).sum::<DVec3>()
        - pinned.iter().map(|p| p.pull.as_dvec3()).sum::<DVec3>();
    let weights: f64 = clamps
        .iter()
        .map(|c| c.impulse.length() as f64)
        .sum::<f64>()
        + pinned.iter().map(|p| p.pull.length() as f64).sum::<f64>();
    let count = clamps.len() + pinned.len();
    if count == 0 {
        return;
    }
    let missing = injected - estimated;
    let fixed = pinned.iter().filter(|p| p.body.is_none()).count();
    if fixed > 0 {
        // Fixed pins push nothing onto bodies: only their bookkeeping changes.
        return;
    }
    let share = |size: Real| -> Vector {
        let w = if weights > 0.0 {
            size as f64 / weights
        } else {
            1.0 / count as f64
        };
        (missing * w).as_vec3()
    };
    for c in clamps.iter_mut() {
        c.impulse += share(c.impulse.length());
    }
    for p in pinned.iter_mut() {
        p.pull -= share(p.pull.length());
    }
}

/// A vertex held on a collider's tangent plane during one substep's solve.
#[derive(Clone, Copy, Debug)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub(super) struct Clamp {
    pub(super) vertex: usize,
    pub(super) normal: Vector,
    /// Surface point (at the substep's end pose).
    pub(super) point: Vector,
    pub(super) body: Option<RigidBodyHandle>,
    pub(super) reactive: bool,
    pub(super) friction: Real,
    /// Impulse (N s) the contact gave the vertex in the solve.
    pub(super) impulse: Vector,
}
