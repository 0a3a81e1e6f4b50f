//! Triangle contacts: every cloth triangle near a collider is kept the contact thickness away
//! from the collider's *shape* (parry's contact query between a [`Triangle`] and the collider's
//! shape, so it works for every rapier shape: a ball between vertices, a box's corner or edge
//! in a triangle's face, a capsule's segment, a hull's vertices). The correction and the
//! impulses act on the triangle's vertices by barycentric weights, and the opposite impulse
//! goes to a dynamic rapier body.

use rapier3d::dynamics::RigidBodyHandle;
use rapier3d::geometry::ColliderHandle;
use rapier3d::parry::bounding_volume::{Aabb, BoundingVolume};
use rapier3d::parry::query;
use rapier3d::parry::shape::Triangle;

use super::Cloth;
use crate::collision::body_inverse_mass_matrix;
use crate::math::{Pose, Real, Vector};
use crate::par::{self, Grain};
use crate::world::StepContext;

/// Gauss-Seidel passes over the triangle contacts of a substep (the first one with the contacts
/// found in parallel, later ones re-query the touching pairs after the corrections).
const PASSES: usize = 2;

/// What the triangle contacts of one substep did.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct TriangleStats {
    /// Triangle–collider pairs that were corrected.
    pub(super) contacts: usize,
    /// Deepest overlap found, `thickness - distance` (m).
    pub(super) max_overlap: Real,
}

/// A candidate collider as the triangle contacts see it in one substep.
struct Target {
    collider: ColliderHandle,
    body: Option<RigidBodyHandle>,
    reactive: bool,
    pose: Pose,
    bounds: Aabb,
    friction: Real,
    /// The shape's centre (its bounding box's, at `pose`).
    com: Option<Vector>,
}

/// The barycentric coordinates of `p` (on or near the triangle) in `abc`, clamped to the
/// triangle.
fn barycentric(a: Vector, b: Vector, c: Vector, p: Vector) -> [Real; 3] {
    let (v0, v1, v2) = (b - a, c - a, p - a);
    let d00 = v0.dot(v0);
    let d01 = v0.dot(v1);
    let d11 = v1.dot(v1);
    let d20 = v2.dot(v0);
    let d21 = v2.dot(v1);
    let den = d00 * d11 - d01 * d01;
    if den.abs() <= Real::EPSILON * d00 * d11 {
        return [1.0 / 3.0; 3];
    }
    let v = ((d11 * d20 - d01 * d21) / den).clamp(0.0, 1.0);
    let w = ((d00 * d21 - d01 * d20) / den).clamp(0.0, 1.0);
    let s = v + w;
    let (v, w) = if s > 1.0 { (v / s, w / s) } else { (v, w) };
    [1.0 - v - w, v, w]
}

impl Cloth {
    /// Keeps every triangle `thickness` away from every candidate collider at the end of this
    /// substep (colliders met `lag` before rapier's end-of-frame pose). For each touching pair:
    /// the triangle point nearest the shape is moved out along the contact normal (positions
    /// only, by barycentric weights scaled by the inverse masses; by the overlap less what the
    /// dynamic body's queued impulses will move it within `h`, but always at least out of the
    /// shape itself), and an inelastic impulse
    /// with Coulomb friction removes the approaching part of the relative velocity, shared
    /// between the triangle (generalised inverse mass `sum b_i^2 w_i`) and a dynamic body (its
    /// inverse mass matrix at the point), the opposite impulse going to the body.
    pub(super) fn triangle_contacts(
        &mut self,
        ctx: &mut StepContext<'_>,
        h: Real,
        lag: Real,
    ) -> TriangleStats {
        let mut stats = TriangleStats::default();
        if self.candidates.is_empty() || self.rest.triangles.is_empty() {
            return stats;
        }
        let t = self.params.contact.thickness;
        let material = self.params.contact.material;
        let view = ctx.colliders;
        let which = self.params.triangle_contacts;
        let targets: Vec<Target> =
            self.candidates
                .iter()
                .filter_map(|&h| {
                    let co = view.colliders().get(h)?;
                    let body = co.parent();
                    if !which.meets(view.is_reactive(body)) {
                        return None;
                    }
                    let pose = view.previous_pose(h, lag)?;
                    Some(Target {
                        collider: h,
                        body,
                        reactive: view.is_reactive(body),
                        com: co.shape().is_convex().then(|| {
                            pose.transform_point(co.shape().compute_local_aabb().center())
                        }),
                        bounds: co.shape().compute_aabb(&pose).loosened(t),
                        pose,
                        friction: material.combined_with(co).1,
                    })
                })
                .collect();
        // Pairs whose bounds meet (sequential: cheap), then their contacts (parallel: parry).
        let x = &self.state.positions;
        let tris = &self.rest.triangles;
        // A triangle attached to a body (one of its vertices pinned to it) does not collide
        // with that body: the pin holds it there, and pushing it off would pump energy
        // between the two.
        let attached: Vec<(u32, RigidBodyHandle)> = self
            .pins
            .iter()
            .filter_map(|p| match p.target {
                super::PinTarget::Body { body, .. } => Some((p.vertex, body)),
                super::PinTarget::Fixed(_) => None,
            })
            .collect();
        let mut pairs: Vec<(u32, u32)> = Vec::new();
        for (k, tri) in tris.iter().enumerate() {
            let [a, b, c] = tri.map(|v| x[v as usize]);
            let tb = Aabb::new(a.min(b).min(c), a.max(b).max(c));
            for (j, target) in targets.iter().enumerate() {
                let own = target.body.is_some_and(|body| {
                    attached.iter().any(|&(v, b)| b == body && tri.contains(&v))
                });
                if !own && target.bounds.intersects(&tb) {
                    pairs.push((k as u32, j as u32));
                }
            }
        }
        if pairs.is_empty() {
            return stats;
        }
        let query_pair = |x: &[Vector], k: u32, j: u32| -> Option<query::Contact> {
            let target = &targets[j as usize];
            let co = view.colliders().get(target.collider)?;
            let [a, b, c] = tris[k as usize].map(|v| x[v as usize]);
            let tri = Triangle::new(a, b, c);
            let contact =
                query::contact(&Pose::IDENTITY, &tri, &target.pose, co.shape(), t).ok()??;
            (contact.dist < t).then_some(contact)
        };
        let mut touching: Vec<(u32, u32, query::Contact)> =
            par::filter_map(Grain::QUERY, pairs.len(), |p| {
                let (k, j) = pairs[p];
                query_pair(x, k, j).map(|c| (k, j, c))
            });
        for pass in 0..PASSES {
            if pass > 0 {
                touching.retain_mut(
                    |(k, j, c)| match query_pair(&self.state.positions, *k, *j) {
                        Some(n) => {
                            *c = n;
                            true
                        }
                        None => false,
                    },
                );
            }
            for &(k, j, c) in &touching {
                let overlap = t - c.dist;
                if overlap <= 1.0e-5 {
                    continue;
                }
                if pass == 0 {
                    stats.contacts += 1;
                }
                stats.max_overlap = stats.max_overlap.max(overlap);
                let verts = tris[k as usize].map(|v| v as usize);
                resolve_triangle(
                    ctx,
                    &targets[j as usize],
                    verts,
                    (&mut self.state.positions, &mut self.state.velocities),
                    (&self.inv_mass, &self.rest.masses),
                    (&c, overlap, lag, h, t),
                );
            }
        }
        stats
    }
}

/// One triangle–collider contact (see [`Cloth::triangle_contacts`]).
fn resolve_triangle(
    ctx: &mut StepContext<'_>,
    target: &Target,
    tri: [usize; 3],
    (positions, velocities): (&mut [Vector], &mut [Vector]),
    (inv_mass, masses): (&[Real], &[Real]),
    (c, overlap, lag, h, t): (&query::Contact, Real, Real, Real, Real),
) {
    let x = &*positions;
    let bary = barycentric(x[tri[0]], x[tri[1]], x[tri[2]], c.point1);
    let w = tri.map(|i| inv_mass[i]);
    // The generalised inverse mass `sum b_i^2 w_i`, but never below any one vertex's
    // `b_i w_i`: a contact near pinned vertices, with a small weight on the only free one, would
    // otherwise move that vertex by `overlap / b_i` (no vertex moves further than the overlap).
    let w_tri: Real = (0..3)
        .map(|q| bary[q] * bary[q] * w[q])
        .sum::<Real>()
        .max((0..3).map(|q| bary[q] * w[q]).fold(0.0, Real::max));
    if w_tri <= 0.0 {
        return;
    }
    // Outward: from the shape towards the triangle.
    let n = -c.normal1;
    // A triangle deep in a shape may be told to leave through the far side: never push a
    // triangle towards the shape's centre (that is how a cloth would pass through it).
    if let Some(com) = target.com {
        if n.dot(c.point1 - com) < 0.0 {
            return;
        }
    }
    // The contact point on the body, where that material point is in rapier's current pose
    // (the collider was met `lag` earlier): its lever arm and velocity are the contact's.
    let point = ctx.colliders.point_at_frame_end(target.body, c.point2, lag);
    let k_body = match (target.reactive, target.body) {
        (true, Some(b)) => body_inverse_mass_matrix(&ctx.colliders.bodies()[b], point),
        _ => crate::math::Matrix::ZERO,
    };
    let w_n = w_tri + n.dot(k_body * n);
    // The overlap as it is now: the triangle's point may have moved since the query (its
    // neighbours' corrections move shared vertices), and a dynamic body will move by the
    // impulses already queued on it (other triangles of this pass, the clamps): neither is
    // corrected twice (without this a light ball in a pocket of triangles was thrown out at
    // 56 m/s).
    let p_now: Vector = (0..3).map(|q| positions[tri[q]] * bary[q]).sum();
    let mut overlap = overlap - n.dot(p_now - c.point1);
    // How far the shape is inside the triangle now (beyond the contact thickness `t`).
    let cut = overlap - t;
    if let (true, Some(b)) = (target.reactive, target.body) {
        let rb = &ctx.colliders.bodies()[b];
        let mut queued = ctx.body_velocity_at(Some(b), point) - rb.velocity_at_point(point);
        // Co-integrated, what the body's shift already carried does not move it again.
        if let Some(s) = ctx.colliders.shift_of(Some(b)) {
            queued -= s.seen.0 + s.seen.1.cross(point - rb.mass_properties().world_com);
        }
        overlap += n.dot(queued) * h;
    }
    if overlap <= 0.0 {
        overlap = 0.0;
    }
    // The queued motion may restore the thickness, but never the shape's own way out: the
    // cloth leaves the shape at once. Counting on the queued velocity for that left a 10 kg box
    // arriving at 4.4 m/s (7.7 cm into the cloth after rapier's step) 3.0 cm inside the
    // default trampoline at the end of its first-contact frame.
    let moved = overlap.max(cut);
    let mut impulse = Vector::ZERO;
    let v_before = tri.map(|i| velocities[i]);
    // Position: the triangle point moves out by `moved` (the rapier body cannot move before
    // its next step), positions only. Velocity: the part of the overlap that the body's own
    // share of the pair's inverse mass would have removed (`w_body / (w_tri + w_body)`)
    // becomes an impulse, given to the cloth and, opposite, to the body: a light body is
    // pushed back out of the cloth it sank into during rapier's step, a heavy one (whose share
    // is ~0) does not kick the light vertices away from under it.
    for q in 0..3 {
        positions[tri[q]] += n * (moved * bary[q] * w[q] / w_tri);
    }
    let w_body = w_n - w_tri;
    if w_body > 0.0 {
        let p = overlap * (w_body / w_n) / w_n;
        for q in 0..3 {
            velocities[tri[q]] += n * (p * bary[q] * w[q] / h);
        }
        impulse += n * (p / h);
    }
    // Velocity: an inelastic impulse on the approaching part, with Coulomb friction.
    let v_tri: Vector = (0..3).map(|q| velocities[tri[q]] * bary[q]).sum();
    let v_body = ctx.body_velocity_at(target.body, point) - k_body * impulse;
    let v_rel = v_tri - v_body;
    let vn = v_rel.dot(n);
    let jn = (-vn / w_n).max(0.0);
    let vt = v_rel - n * vn;
    let vt_len = vt.length();
    let mut contact = n * jn;
    let jn_total = jn + impulse.length();
    if vt_len > 1.0e-9 {
        let dir = vt / vt_len;
        let w_t = w_tri + dir.dot(k_body * dir);
        let jt = (vt_len / w_t).min(target.friction * jn_total);
        contact -= dir * jt;
    }
    for q in 0..3 {
        velocities[tri[q]] += contact * (bary[q] * w[q]);
    }
    if target.reactive {
        // Exactly what the cloth received (summed in f64), so that cloth plus body conserve
        // momentum to rounding.
        let received: rapier3d::glamx::DVec3 = (0..3)
            .map(|q| (velocities[tri[q]] - v_before[q]).as_dvec3() * (masses[tri[q]] as f64))
            .sum();
        let body = target.body.expect("reactive implies a body");
        ctx.apply_impulse_at_point(body, -received.as_vec3(), point);
    }
}
