//! Contacts of free particles (cloth vertices, soft-body vertices) with rapier's colliders:
//! projection out to a contact thickness, the restitution/friction velocity rule of
//! [`respond`], and the equal and opposite reaction on dynamic rapier bodies.
//!
//! One call handles every particle of an effect: the queries run in parallel (feature
//! `parallel`), each particle reading only its own state, and the reactions are pushed to the
//! ledger afterwards in particle order, so the result does not depend on the thread count.
//!
//! **Mass splitting.** When `n` particles touch one light dynamic body in the same call, each
//! particle responds as if it had the body's effective mass divided by `n`
//! (`1/m_eff = 1/m + n n.K n`), so the body's total reaction stays bounded by what the whole
//! contact set can deliver instead of `n` times what each particle alone would push.

use rapier3d::dynamics::RigidBodyHandle;
use rapier3d::geometry::ColliderHandle;

use super::response::{body_inverse_mass_matrix, respond, ContactMaterial};
use super::ColliderView;
use crate::math::{Real, Vector};
use crate::world::StepContext;

/// How particles touch colliders.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParticleContactParameters {
    /// Restitution and friction, combined with each collider's by rapier's rules.
    pub material: ContactMaterial,
    /// Contact thickness (m): particles are kept at least this far outside every collider
    /// (cloth thickness, or a skin that hides the gap between particles). Default `0.01`.
    pub thickness: Real,
    /// Resting-contact threshold (m/s): no restitution below this approach speed.
    /// Default `0.05`.
    pub resting_speed: Real,
}

impl Default for ParticleContactParameters {
    fn default() -> Self {
        Self {
            material: ContactMaterial::default(),
            thickness: 0.01,
            resting_speed: 0.05,
        }
    }
}

/// What a call to [`resolve_particle_contacts`] did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ParticleContactStats {
    /// Particles that were inside the contact thickness of a collider.
    pub contacts: usize,
    /// Deepest penetration below the thickness layer before projection (m).
    pub max_depth: Real,
}

struct Hit {
    particle: usize,
    collider: ColliderHandle,
    body: Option<RigidBodyHandle>,
    normal: Vector,
    point: Vector,
    depth: Real,
    reactive: bool,
}

/// Projects every particle with `inv_mass > 0` out of the colliders in `candidates` to
/// `params.thickness`, applies the restitution/friction rule to its velocity relative to the
/// collider, and queues the reaction on dynamic bodies in `ctx`.
///
/// `inv_mass[i] == 0` marks a pinned particle: it is neither moved nor changed. Cost: one
/// signed-distance query per particle and candidate; nothing at all when `candidates` is empty.
pub fn resolve_particle_contacts(
    ctx: &mut StepContext<'_>,
    candidates: &[ColliderHandle],
    positions: &mut [Vector],
    velocities: &mut [Vector],
    inv_mass: &[Real],
    params: &ParticleContactParameters,
) -> ParticleContactStats {
    resolve_particle_contacts_at(
        ctx, candidates, positions, velocities, inv_mass, params, 0.0,
    )
}

/// [`resolve_particle_contacts`] against the colliders where they were `lag` seconds before
/// their current poses: for substep `k` of `n` in a frame, `lag = (n - 1 - k) dt_sub` (see
/// [`ColliderView::contact_at`]).
pub fn resolve_particle_contacts_at(
    ctx: &mut StepContext<'_>,
    candidates: &[ColliderHandle],
    positions: &mut [Vector],
    velocities: &mut [Vector],
    inv_mass: &[Real],
    params: &ParticleContactParameters,
    lag: Real,
) -> ParticleContactStats {
    let mut stats = ParticleContactStats::default();
    if candidates.is_empty() {
        return stats;
    }
    let view = ctx.colliders;
    let find = |i: usize| -> Option<Hit> {
        if inv_mass[i] <= 0.0 {
            return None;
        }
        let c = view.deepest_contact_at(candidates, positions[i], params.thickness, lag)?;
        (c.distance < params.thickness).then(|| Hit {
            particle: i,
            collider: c.collider,
            body: c.body,
            normal: c.normal,
            point: c.point,
            depth: params.thickness - c.distance,
            reactive: view.is_reactive(c.body),
        })
    };
    let hits: Vec<Hit> = collect_hits(positions.len(), find);
    if hits.is_empty() {
        return stats;
    }
    stats.contacts = hits.len();

    // Contacts per reactive body, for mass splitting.
    let mut per_body: Vec<(RigidBodyHandle, usize)> = Vec::new();
    for h in hits.iter().filter(|h| h.reactive) {
        let b = h.body.expect("reactive implies a body");
        match per_body.iter_mut().find(|(k, _)| *k == b) {
            Some((_, n)) => *n += 1,
            None => per_body.push((b, 1)),
        }
    }

    for h in &hits {
        let i = h.particle;
        stats.max_depth = stats.max_depth.max(h.depth);
        positions[i] += h.normal * h.depth;
        let collider = &view.colliders()[h.collider];
        let (e, mu) = params.material.combined_with(collider);
        let v_col = ctx.body_velocity_at(h.body, h.point);
        let v_rel = velocities[i] - v_col;
        if v_rel.dot(h.normal) >= 0.0 {
            continue;
        }
        let v_new = respond(v_rel, h.normal, e, mu, params.resting_speed);
        let m = 1.0 / inv_mass[i];
        let share = if h.reactive {
            let b = h.body.expect("reactive implies a body");
            let n = per_body
                .iter()
                .find(|(k, _)| *k == b)
                .map_or(1, |(_, n)| *n);
            let k = body_inverse_mass_matrix(&view.bodies()[b], h.point);
            let w_body = h.normal.dot(k * h.normal) * n as Real;
            // Particle velocity change = share * (v_new - v_rel).
            inv_mass[i] / (inv_mass[i] + w_body)
        } else {
            1.0
        };
        let dv = (v_new - v_rel) * share;
        velocities[i] += dv;
        if h.reactive {
            let b = h.body.expect("reactive implies a body");
            ctx.apply_impulse_at_point(b, -dv * m, h.point);
        }
    }
    stats
}

#[cfg(feature = "parallel")]
fn collect_hits(n: usize, find: impl Fn(usize) -> Option<Hit> + Sync + Send) -> Vec<Hit> {
    use rayon::prelude::*;
    (0..n).into_par_iter().filter_map(find).collect()
}

#[cfg(not(feature = "parallel"))]
fn collect_hits(n: usize, find: impl Fn(usize) -> Option<Hit>) -> Vec<Hit> {
    (0..n).filter_map(find).collect()
}

/// The candidate colliders of a particle set: those whose bounds reach the particles' bounding
/// box grown by `margin` (m). Fills `out`; see [`ColliderView::candidates`].
pub fn particle_candidates(
    view: &ColliderView<'_>,
    positions: &[Vector],
    margin: Real,
    groups: rapier3d::geometry::InteractionGroups,
    out: &mut Vec<ColliderHandle>,
) {
    out.clear();
    if let Some(aabb) = super::points_aabb(positions, margin) {
        view.candidates(&aabb, groups, out);
    }
}
