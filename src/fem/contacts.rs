//! The contacts of a [`FemBody`]: the candidate colliders of a frame (through the shared
//! [`particle_candidates`]), then per substep the vertices against every collider (the shared
//! [`resolve_particle_contacts_at`]) and the boundary triangles against dynamic bodies
//! ([`super::surface`]).

use super::body::FemBody;
use super::step::Substep;
use crate::coupling::{particle_candidates, resolve_particle_contacts_at};
use crate::math::{Real, Vector};
use crate::world::sleep::{fastest, resting_bounds};
use crate::world::StepContext;
use rapier3d::parry::bounding_volume::Aabb;

impl FemBody {
    /// The margin (m) of the candidate box around the vertices for a frame of `dt` seconds at
    /// the fastest vertex speed `vmax` (m/s) and gravity `gravity`.
    fn candidate_margin(&self, vmax: Real, gravity: Vector, dt: Real) -> Real {
        let sweep = (vmax + gravity.length() * dt) * dt;
        sweep + self.params.contact.thickness + 0.05 * self.rest.size.min(1.0)
    }

    /// Candidate colliders for the whole frame: the body's box grown by how far it can move.
    pub(super) fn find_candidates(&mut self, ctx: &StepContext<'_>, gravity: Vector) {
        let vmax = fastest(&self.state.velocities);
        let margin = self.candidate_margin(vmax, gravity, ctx.dt);
        particle_candidates(
            &ctx.colliders,
            &self.state.positions,
            margin,
            self.params.groups,
            &mut self.scratch.candidates,
        );
    }

    /// The box in which a moving rapier body wakes the sleeping body (the candidates' box at
    /// rest).
    fn sleep_bounds(&self, ctx: &StepContext<'_>) -> Option<Aabb> {
        let margin = self.params.contact.thickness + 0.05 * self.rest.size.min(1.0);
        resting_bounds(
            &self.state.positions,
            ctx,
            self.params.gravity_scale,
            margin,
        )
    }

    /// Start of a frame: `true` if the body stays asleep (see [`crate::world::Sleep`]).
    pub(super) fn stays_asleep(&mut self, ctx: &mut StepContext<'_>) -> bool {
        let bounds = self.sleep_bounds(ctx);
        let groups = self.params.groups;
        self.sleep
            .stays_asleep(ctx, &self.params, bounds, groups, false)
    }

    /// End of an awake frame: counts the still time (see [`crate::world::Sleep`]).
    pub(super) fn observe_sleep(&mut self, ctx: &mut StepContext<'_>) {
        let bounds = self.sleep_bounds(ctx);
        let p = self.params;
        let (state, life) = (&mut self.state, &mut self.life);
        self.sleep
            .observe_particles(ctx, &p.sleep, &p, p.groups, bounds, state, life);
    }

    /// The contacts of one substep: vertices against every candidate collider, then the
    /// surface against the dynamic ones.
    pub(super) fn resolve_contacts(&mut self, ctx: &mut StepContext<'_>, input: &Substep) {
        let Substep {
            frame_dt, lag, dt, ..
        } = *input;
        let p = &self.params;
        let sc = &mut self.scratch;
        let inv_mass = &self.rest.inv_mass;
        if p.surface.enabled && p.surface.co_integrate {
            sc.surface.begin_substep(dt);
        }
        if sc.candidates.is_empty() {
            return;
        }
        // Co-integrated, dynamic bodies meet the surface triangles only.
        let vertex_candidates = if p.surface.enabled && p.surface.co_integrate {
            sc.passive.clear();
            sc.passive
                .extend(sc.candidates.iter().copied().filter(|&h| {
                    !ctx.colliders
                        .is_reactive(ctx.colliders.colliders()[h].parent())
                }));
            &sc.passive
        } else {
            &sc.candidates
        };
        let stats = resolve_particle_contacts_at(
            ctx,
            vertex_candidates,
            &mut self.state.positions,
            &mut self.state.velocities,
            inv_mass,
            &p.contact,
            lag,
        );
        self.report.contacts = self.report.contacts.max(stats.contacts);
        self.report.max_penetration = self.report.max_penetration.max(stats.max_depth);
        if p.surface.enabled {
            let n = sc.surface.solve(
                ctx,
                &sc.candidates,
                &self.rest.boundary,
                &mut self.state.positions,
                &mut self.state.velocities,
                inv_mass,
                &p.contact,
                &p.surface,
                frame_dt,
                lag,
            );
            self.report.surface_contacts = self.report.surface_contacts.max(n);
        }
    }
}
