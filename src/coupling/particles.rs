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
use rapier3d::parry::bounding_volume::{Aabb, BoundingVolume};

use super::MassSplit;
use crate::collision::{points_aabb, respond, ColliderView, ContactMaterial};
use crate::error::check_param;
use crate::math::{Real, Vector};
use crate::par::{self, Grain};
use crate::world::StepContext;

/// How particles touch colliders.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ContactParameters {
    /// Restitution and friction, combined with each collider's by rapier's rules.
    pub material: ContactMaterial,
    /// Contact thickness (m): particles are kept at least this far outside every collider
    /// (cloth thickness, or a skin that hides the gap between particles). Default `0.01`.
    pub thickness: Real,
    /// Resting-contact threshold (m/s): no restitution below this approach speed.
    /// Default `0.05`.
    pub resting_speed: Real,
}

impl ContactParameters {
    /// Checks every field: restitution in `[0, 1]`, friction `>= 0`, thickness `>= 0` (m),
    /// resting speed `>= 0` (m/s), all finite.
    ///
    /// # Errors
    /// [`PliantError::BadParameter`](crate::PliantError::BadParameter) naming the field.
    pub fn validate(&self) -> crate::Result<()> {
        self.material.validate()?;
        check_param("thickness", self.thickness, ">= 0 (m)", |x| x >= 0.0)?;
        check_param("resting_speed", self.resting_speed, ">= 0 (m/s)", |x| {
            x >= 0.0
        })
    }
}

impl Default for ContactParameters {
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
pub struct ContactStats {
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
    /// Where the particle goes: `thickness` outside the surface.
    target: Vector,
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
    params: &ContactParameters,
) -> ContactStats {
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
    params: &ContactParameters,
    lag: Real,
) -> ContactStats {
    resolve(
        ctx, candidates, None, positions, velocities, inv_mass, params, lag,
    )
}

/// [`resolve_particle_contacts_at`] with a continuous (swept) test first: particle `i` moved
/// from `previous[i]` to `positions[i]` during the last `dt` seconds, while every collider moved
/// from where it was `lag + dt` seconds before its current pose to where it was `lag` before it
/// ([`ColliderView::previous_pose`], extrapolated back from the body's velocity). When that
/// relative path enters a collider ([`ColliderView::earliest_swept_contact`]), the particle is
/// put back at the entry point, `thickness` outside the surface, on the side it came from, and
/// responds there; the other particles get the discrete test.
///
/// This is what keeps a fast collider (a ball at 50 m/s) or a thin one from passing through a
/// cloth between two steps, and keeps a point that ended up deep inside from being pushed out of
/// the far side. Extra cost: one ray cast per particle and candidate, only for particles whose
/// motion relative to the collider exceeds `thickness` (shorter moves cannot cross a surface
/// from outside the thickness layer).
///
/// # Panics
/// If `previous` and `positions` differ in length.
#[allow(clippy::too_many_arguments)]
pub fn resolve_particle_contacts_swept(
    ctx: &mut StepContext<'_>,
    candidates: &[ColliderHandle],
    previous: &[Vector],
    positions: &mut [Vector],
    velocities: &mut [Vector],
    inv_mass: &[Real],
    params: &ContactParameters,
    dt: Real,
    lag: Real,
) -> ContactStats {
    assert_eq!(
        previous.len(),
        positions.len(),
        "one previous position per particle"
    );
    resolve(
        ctx,
        candidates,
        Some((previous, dt)),
        positions,
        velocities,
        inv_mass,
        params,
        lag,
    )
}

#[allow(clippy::too_many_arguments)]
fn resolve(
    ctx: &mut StepContext<'_>,
    candidates: &[ColliderHandle],
    sweep: Option<(&[Vector], Real)>,
    positions: &mut [Vector],
    velocities: &mut [Vector],
    inv_mass: &[Real],
    params: &ContactParameters,
    lag: Real,
) -> ContactStats {
    let mut stats = ContactStats::default();
    if candidates.is_empty() {
        return stats;
    }
    let view = ctx.colliders;
    let thickness = params.thickness;
    // Bounds of the candidates over the interval the queries look at, for a cheap pre-test.
    let mut bounds = Vec::with_capacity(candidates.len());
    let back = lag + sweep.map_or(0.0, |(_, dt)| dt);
    view.candidate_bounds(candidates, back, thickness, &mut bounds);
    let find = |i: usize| -> Option<Hit> {
        if inv_mass[i] <= 0.0 {
            return None;
        }
        let p = positions[i];
        let reach = match sweep {
            Some((previous, _)) => {
                let q = previous[i];
                Aabb::new(p.min(q), p.max(q))
            }
            None => Aabb::new(p, p),
        };
        if !bounds.iter().any(|b| b.intersects(&reach)) {
            return None;
        }
        if let Some((previous, dt)) = sweep {
            if let Some(c) =
                view.earliest_swept_contact(candidates, previous[i], p, dt, lag, thickness)
            {
                let target = c.point + c.normal * thickness;
                return Some(Hit {
                    particle: i,
                    collider: c.collider,
                    body: c.body,
                    normal: c.normal,
                    point: c.point,
                    target,
                    depth: (target - p).dot(c.normal).max(0.0),
                    reactive: view.is_reactive(c.body),
                });
            }
        }
        let c = view.deepest_contact_at(candidates, p, thickness, lag)?;
        (c.distance < thickness).then(|| Hit {
            particle: i,
            collider: c.collider,
            body: c.body,
            normal: c.normal,
            point: c.point,
            target: p + c.normal * (thickness - c.distance),
            depth: thickness - c.distance,
            reactive: view.is_reactive(c.body),
        })
    };
    let hits: Vec<Hit> = par::filter_map(Grain::QUERY, positions.len(), find);
    if hits.is_empty() {
        return stats;
    }
    stats.contacts = hits.len();

    // Contacts per reactive body, for mass splitting.
    let split = MassSplit::new(
        hits.iter()
            .filter(|h| h.reactive)
            .map(|h| h.body.expect("reactive implies a body")),
    );

    for h in &hits {
        let i = h.particle;
        stats.max_depth = stats.max_depth.max(h.depth);
        positions[i] = h.target;
        let collider = &view.colliders()[h.collider];
        let (e, mu) = params.material.combined_with(collider);
        // The contact point where that material point of the body is at the end of the frame
        // (the collider was met `lag` earlier): its velocity and lever arm.
        let at = view.point_at_frame_end(h.body, h.point, lag);
        let v_col = ctx.body_velocity_at(h.body, at);
        let v_rel = velocities[i] - v_col;
        if v_rel.dot(h.normal) >= 0.0 {
            continue;
        }
        let v_new = respond(v_rel, h.normal, e, mu, params.resting_speed);
        let m = 1.0 / inv_mass[i];
        let share = if h.reactive {
            let b = h.body.expect("reactive implies a body");
            let w_body = split.inverse_mass(&view, b, at, h.normal);
            // Particle velocity change = share * (v_new - v_rel).
            inv_mass[i] / (inv_mass[i] + w_body)
        } else {
            1.0
        };
        let dv = (v_new - v_rel) * share;
        velocities[i] += dv;
        if h.reactive {
            let b = h.body.expect("reactive implies a body");
            ctx.apply_impulse_at_point(b, -dv * m, at);
        }
    }
    stats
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
    if let Some(aabb) = points_aabb(positions, margin) {
        view.candidates(&aabb, groups, out);
    }
}
