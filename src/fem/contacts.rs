//! The contacts of a [`FemBody`]: the candidate colliders of a frame (through the shared
//! [`particle_candidates`]), then per substep the vertices against every collider (the shared
//! [`resolve_particle_contacts_at`]) and the boundary triangles against dynamic bodies
//! ([`super::surface`]).

use super::body::FemBody;
use super::step::Substep;
use crate::coupling::{particle_candidates, resolve_particle_contacts_at};
use crate::math::{Real, Vector};
use crate::world::StepContext;

impl FemBody {
    /// Candidate colliders for the whole frame: the body's box grown by how far it can move.
    pub(super) fn find_candidates(&mut self, ctx: &StepContext<'_>, gravity: Vector) {
        let vmax = self
            .state
            .velocities
            .iter()
            .map(|v| v.length())
            .fold(0.0, Real::max);
        let sweep = (vmax + gravity.length() * ctx.dt) * ctx.dt;
        let margin = sweep + self.params.contact.thickness + 0.05 * self.rest.size.min(1.0);
        particle_candidates(
            &ctx.colliders,
            &self.state.positions,
            margin,
            self.params.groups,
            &mut self.scratch.candidates,
        );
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
