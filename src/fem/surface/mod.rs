//! Rigid bodies on the soft surface: contacts between the boundary triangles of a
//! [`super::FemBody`] and dynamic rapier colliders, solved on velocities with the reaction
//! shared between the rigid body and the triangle's three vertices.
//!
//! Why this and not vertex tests alone: a vertex-in-collider test only sees a rapier body where
//! a soft vertex is inside it. A box corner or a ball smaller than an element can sit between
//! the vertices and sink through the faces without ever containing one. Here each boundary
//! triangle is a parry [`Triangle`] and `parry::query::contact` finds its deepest contact with
//! the collider's own shape, anywhere on the face, so the surface is closed to rapier bodies at
//! any element size.
//!
//! Why not hand the surface to rapier as a collider: rapier would then solve the contact with a
//! triangle mesh of infinite mass (a fixed or kinematic collider does not move when pushed), and
//! reading its contact impulses back would give the soft vertices the reaction one frame late.
//! Solving the contact here, every substep, with the triangle's true inverse mass
//! `sum_i b_i² / m_i` (barycentric weights `b_i`) and the body's `K = M⁻¹ - [r]x I⁻¹ [r]x`,
//! gives both sides their share at once: what the body gains, the vertices lose.
//!
//! Per substep, for every dynamic collider among the body's candidates and every boundary
//! triangle whose box reaches it:
//! 1. contact (parry) within the contact thickness: normal `n` from the triangle to the body
//!    (one-sided: if it points into the soft body, the triangle's outward normal is used), depth
//!    `d = thickness - distance`, points on both sides;
//! 2. target normal velocity of the body relative to the surface point: co-integrated, `0`
//!    (the position pass of step 5 removes the penetration); classic,
//!    `push_out d / dt_frame` capped at `max_push_speed` (the body's position only changes in
//!    rapier's next step, hence the frame time step);
//! 3. projected Gauss–Seidel over all contacts, `iterations` passes: accumulated normal impulse
//!    `>= 0`, Coulomb friction on the accumulated tangential impulse (`|j_t| <= mu j_n`);
//! 4. the vertex velocities change at once, the body's impulses go to the ledger at the end of
//!    the substep (so the next substep sees the body's new velocity);
//! 5. co-integrated ([`SurfaceCoupling::co_integrate`]): a position pass moves each contact's
//!    triangle vertices and the body's shadow apart by `push_out x d`, in proportion to their
//!    inverse masses (Jacobi mean per vertex and per body); the body's shadow moves on with its
//!    new velocity in the later substeps, and its displacement beyond rapier's path is queued
//!    at the end of the frame ([`StepContext::displace_body`]).
//! 6. co-integrated, with [`SurfaceCoupling::support`]: in stage 1 each body gets the mean
//!    force and torque the contacts gave it (the weaker of the last two frames), and every
//!    substep its shadow gives that support's share back, so it receives exactly the contacts'
//!    impulses while rapier's own contacts (a stack on the body) see the support in the same
//!    step.

use rapier3d::dynamics::RigidBodyHandle;
use rapier3d::geometry::ColliderHandle;
use rapier3d::parry::bounding_volume::{Aabb, BoundingVolume};
use rapier3d::parry::query;
use rapier3d::parry::shape::Triangle;

use crate::collision::body_inverse_mass_matrix;
use crate::coupling::shadow::{v64, BodyShadows};
use crate::coupling::ContactParameters;
use crate::math::{Matrix, Pose, Real, Rotation, Vector};
use crate::par::{self, Grain};
use crate::world::StepContext;

mod params;
mod support;

pub use params::SurfaceCoupling;

#[derive(Clone)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
struct Contact {
    tri: [u32; 3],
    /// The boundary triangle's index.
    face: u32,
    depth: Real,
    bary: [Real; 3],
    body: usize,
    normal: Vector,
    point: Vector,
    k: Matrix,
    w_tri: Real,
    target: Real,
    friction: Real,
    jn: Real,
    jt: Vector,
}

#[derive(Clone)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
struct Body {
    handle: RigidBodyHandle,
    linvel: Vector,
    angvel: Vector,
    com: Vector,
    /// The centre of mass at this substep's time (rewound, and moved by the shadow).
    com_now: Vector,
    inv_mass: Vector,
    inv_inertia: Matrix,
    dv: Vector,
    dw: Vector,
}

/// Scratch of the surface contact solve.
#[derive(Clone, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub(crate) struct SurfaceContacts {
    contacts: Vec<Contact>,
    bodies: Vec<Body>,
    colliders: Vec<(ColliderHandle, usize, Aabb, Pose)>,
    shadows: BodyShadows,
    moves: Vec<(u32, Vector)>,
    /// Per boundary triangle: the normal impulse its contacts gave over the frame so far (N s;
    /// empty until the first contact).
    #[cfg_attr(feature = "serde", serde(default))]
    frame_jn: Vec<Real>,
    /// Per vertex: the velocity change of this substep's solve, added once at its end (so the
    /// f32 rounding of the many small changes is not taken on the whole velocity each time).
    delta: Vec<Vector>,
    /// The last solve's contacts are this substep's (set at the end of a solve with contacts,
    /// taken by [`SurfaceContacts::leaning`]).
    #[cfg_attr(feature = "serde", serde(default))]
    fresh: bool,
}

/// A vertex a rigid body leans on (see [`SurfaceContacts::leaning`]): the body, an index into
/// the bodies list `leaning` fills.
#[derive(Clone, Copy, Debug)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub(crate) struct Lean {
    pub vertex: u32,
    pub body: u32,
}

/// A body that leans on the surface (see [`SurfaceContacts::leaning`]): the `jn`-weighted mean
/// normal `n` of its pushing contacts (from the surface to the body), their `jn`-weighted mean
/// point relative to its centre of mass (m), its mass along `n` there (kg) and its index among
/// the last solve's bodies.
#[derive(Clone, Copy, Debug)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub(crate) struct LeanBody {
    pub normal: Vector,
    pub arm: Vector,
    pub mass: Real,
    pub index: u32,
}

fn barycentric(p: Vector, a: Vector, b: Vector, c: Vector) -> [Real; 3] {
    let (v0, v1, v2) = (b - a, c - a, p - a);
    let (d00, d01, d11) = (v0.dot(v0), v0.dot(v1), v1.dot(v1));
    let (d20, d21) = (v2.dot(v0), v2.dot(v1));
    let den = d00 * d11 - d01 * d01;
    if den.abs() <= Real::EPSILON * d00 * d11 {
        return [1.0 / 3.0; 3];
    }
    let v = ((d11 * d20 - d01 * d21) / den).clamp(0.0, 1.0);
    let w = ((d00 * d21 - d01 * d20) / den).clamp(0.0, 1.0 - v);
    [1.0 - v - w, v, w]
}

impl SurfaceContacts {
    /// Finds and solves this substep's surface contacts; returns how many there were.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn solve(
        &mut self,
        ctx: &mut StepContext<'_>,
        candidates: &[ColliderHandle],
        boundary: &[[u32; 3]],
        x: &mut [Vector],
        v: &mut [Vector],
        inv_mass: &[Real],
        contact: &ContactParameters,
        params: &SurfaceCoupling,
        frame_dt: Real,
        lag: Real,
    ) -> usize {
        let view = ctx.colliders;
        self.contacts.clear();
        self.bodies.clear();
        self.colliders.clear();
        let thickness = contact.thickness;
        let coint = params.co_integrate;
        for &h in candidates {
            let co = &view.colliders()[h];
            if !view.is_reactive(co.parent()) {
                continue;
            }
            let handle = co.parent().expect("reactive implies a body");
            let body = match self.bodies.iter().position(|b| b.handle == handle) {
                Some(k) => k,
                None => {
                    let rb = &view.bodies()[handle];
                    let mp = rb.mass_properties();
                    self.bodies.push(Body {
                        handle,
                        linvel: rb.linvel(),
                        angvel: rb.angvel(),
                        com: mp.world_com,
                        com_now: mp.world_com,
                        inv_mass: mp.effective_inv_mass,
                        inv_inertia: mp.effective_world_inv_inertia.mul_mat(Matrix::IDENTITY),
                        dv: Vector::ZERO,
                        dw: Vector::ZERO,
                    });
                    self.bodies.len() - 1
                }
            };
            // The collider where it was at this substep's time (`lag` before its current pose),
            // rewound with its body's velocity about the centre of mass (and, co-integrated,
            // moved on by what this frame's contacts gave the body).
            let b = &self.bodies[body];
            let (shift, turn) = if coint {
                let k = self.shadows.ensure(handle, &view.bodies()[handle]);
                let s = &self.shadows.list[k];
                (s.disp, Rotation::from_scaled_axis(s.rot))
            } else {
                (Vector::ZERO, Rotation::IDENTITY)
            };
            let pose = if lag > 0.0 || coint {
                let back = turn * Rotation::from_scaled_axis(-b.angvel * lag);
                let t = co.position().translation;
                Pose::from_parts(
                    b.com - b.linvel * lag + shift + back * (t - b.com),
                    back * co.position().rotation,
                )
            } else {
                *co.position()
            };
            let com_now = b.com - b.linvel * lag + shift;
            self.bodies[body].com_now = com_now;
            let aabb = co.shape().compute_aabb(&pose).loosened(thickness);
            self.colliders.push((h, body, aabb, pose));
        }
        if self.colliders.is_empty() {
            return 0;
        }
        // Detection, in parallel over (collider, triangle) pairs.
        let nt = boundary.len();
        let pairs = self.colliders.len() * nt;
        let xs: &[Vector] = x;
        let colliders = &self.colliders;
        let found: Vec<(usize, usize, query::Contact)> =
            par::filter_map(Grain::ELEMENT, pairs, |k| {
                let (c, t) = (k / nt, k % nt);
                let (h, _, aabb, pose) = &colliders[c];
                let [a, b, cc] = boundary[t].map(|i| xs[i as usize]);
                let tri_box = Aabb::new(a.min(b).min(cc), a.max(b).max(cc));
                if !tri_box.intersects(aabb) {
                    return None;
                }
                // parry's EPA panics on some triangles far larger than the collider (a body
                // blowing up within a frame, which its instability check then stops): a
                // triangle beyond the largest body pliant builds, or without area, is skipped.
                let span = (tri_box.maxs - tri_box.mins).max_element();
                let area2 = (b - a).cross(cc - a).length_squared();
                if !(span <= crate::validate::MAX_BODY_SIZE && area2 > 0.0) {
                    return None;
                }
                let co = &view.colliders()[*h];
                let tri = Triangle::new(a, b, cc);
                let hit = query::contact(&Pose::IDENTITY, &tri, pose, co.shape(), thickness)
                    .ok()
                    .flatten()?;
                (hit.dist < thickness).then_some((c, t, hit))
            });
        for (c, t, hit) in found {
            let (h, body, _, _) = self.colliders[c];
            let tri = boundary[t];
            let [a, b, cc] = tri.map(|i| x[i as usize]);
            let face = (b - a).cross(cc - a).normalize_or_zero();
            let mut n = hit.normal1;
            if n.dot(face) < 0.0 {
                n = face;
            }
            if n == Vector::ZERO {
                continue;
            }
            let bary = barycentric(hit.point1, a, b, cc);
            // The body's contact point, carried forward to the body's current pose (where the
            // impulse is applied).
            let point = {
                let bd = &self.bodies[body];
                if params.co_integrate {
                    // The lever arm at the substep's time.
                    bd.com + (hit.point2 - bd.com_now)
                } else {
                    let r = hit.point2 - (bd.com - bd.linvel * lag);
                    bd.com + Rotation::from_scaled_axis(bd.angvel * lag) * r
                }
            };
            let w_tri: Real = (0..3)
                .map(|i| bary[i] * bary[i] * inv_mass[tri[i] as usize])
                .sum();
            let bd = &self.bodies[body];
            let k = body_inverse_mass_matrix(&view.bodies()[bd.handle], point);
            let co = &view.colliders()[h];
            let (_, mu) = contact.material.combined_with(co);
            let depth = thickness - hit.dist;
            let push = if coint {
                0.0
            } else {
                (params.push_out * depth / frame_dt).min(params.max_push_speed)
            };
            self.contacts.push(Contact {
                tri,
                face: t as u32,
                depth,
                bary,
                body,
                normal: n,
                point,
                k,
                w_tri,
                target: push,
                friction: mu,
                jn: 0.0,
                jt: Vector::ZERO,
            });
        }
        if self.contacts.is_empty() {
            return 0;
        }
        // Base body velocities at the contact points: rapier's (with what is already in the
        // ledger), and, co-integrated, what the earlier substeps of this frame gave the body
        // (its shadow; those impulses are queued at the end of the frame).
        let shadows = &self.shadows.list;
        let bodies = &self.bodies;
        let base: Vec<Vector> = self
            .contacts
            .iter()
            .map(|c| {
                let b = &bodies[c.body];
                let v0 = ctx.body_velocity_at(Some(b.handle), c.point);
                match shadows.iter().find(|s| coint && s.handle == b.handle) {
                    Some(s) => v0 + s.dv + s.dw.cross(c.point - b.com),
                    None => v0,
                }
            })
            .collect();
        self.delta.resize(v.len(), Vector::ZERO);
        let delta = &mut self.delta;
        for _ in 0..params.iterations.max(1) {
            for (c, vb0) in self.contacts.iter_mut().zip(&base) {
                let bd = &mut self.bodies[c.body];
                let rel = |bd: &Body, dv: &[Vector]| -> Vector {
                    let vb = *vb0 + bd.dv + bd.dw.cross(c.point - bd.com);
                    let vt: Vector = (0..3)
                        .map(|i| {
                            let k = c.tri[i] as usize;
                            (v[k] + dv[k]) * c.bary[i]
                        })
                        .sum();
                    vb - vt
                };
                let apply = |j: Vector, bd: &mut Body, dv: &mut [Vector]| {
                    bd.dv += bd.inv_mass * j;
                    bd.dw += bd.inv_inertia * (c.point - bd.com).cross(j);
                    for i in 0..3 {
                        let vi = c.tri[i] as usize;
                        dv[vi] -= j * (c.bary[i] * inv_mass[vi]);
                    }
                };
                let n = c.normal;
                // Normal.
                let u = rel(bd, delta);
                let kn = n.dot(c.k * n) + c.w_tri;
                if kn <= 0.0 {
                    continue;
                }
                let jn = (c.jn + (c.target - u.dot(n)) / kn).max(0.0);
                let dj = jn - c.jn;
                c.jn = jn;
                apply(n * dj, bd, delta);
                // Friction on the accumulated tangential impulse.
                let u = rel(bd, delta);
                let ut = u - n * u.dot(n);
                let len = ut.length();
                if len > 1.0e-9 {
                    let t = ut / len;
                    let kt = t.dot(c.k * t) + c.w_tri;
                    let mut jt = c.jt - t * (len / kt);
                    let max = c.friction * c.jn;
                    if jt.length() > max {
                        jt = jt.normalize_or_zero() * max;
                    }
                    let dj = jt - c.jt;
                    c.jt = jt;
                    apply(dj, bd, delta);
                }
            }
        }
        self.frame_jn.resize(boundary.len(), 0.0);
        for c in &self.contacts {
            for &i in &c.tri {
                let i = i as usize;
                v[i] += delta[i];
                delta[i] = Vector::ZERO;
            }
            self.frame_jn[c.face as usize] += c.jn;
        }
        // One impulse per body: the contacts' impulses and moments summed in f64, queued now or
        // (co-integrated) at the end of the frame.
        for (k, b) in self.bodies.iter().enumerate() {
            let (mut lin, mut ang) = ([0.0f64; 3], [0.0f64; 3]);
            let mut any = false;
            for c in self.contacts.iter().filter(|c| c.body == k) {
                let j = c.normal * c.jn + c.jt;
                let m = (c.point - b.com).cross(j);
                for a in 0..3 {
                    lin[a] += j[a] as f64;
                    ang[a] += m[a] as f64;
                }
                any = true;
            }
            if !any {
                continue;
            }
            match self
                .shadows
                .list
                .iter_mut()
                .find(|s| coint && s.handle == b.handle)
            {
                Some(s) => {
                    for a in 0..3 {
                        s.lin[a] += lin[a];
                        s.ang[a] += ang[a];
                        s.contact_lin[a] += lin[a];
                        s.contact_ang[a] += ang[a];
                    }
                }
                None => {
                    ctx.apply_impulse(b.handle, v64(lin));
                    ctx.apply_torque_impulse(b.handle, v64(ang));
                }
            }
        }
        self.fresh = true;
        if coint {
            self.project(x, inv_mass, params.push_out);
            for b in &self.bodies {
                if let Some(s) = self.shadows.list.iter_mut().find(|s| s.handle == b.handle) {
                    s.dv += b.dv;
                    s.dw += b.dw;
                }
            }
        }
        self.contacts.len()
    }

    /// The vertices the rigid bodies lean on through the last solve's pushing contacts, if that
    /// solve was the last substep's (once: a second call before the next solve finds none).
    /// A body's mass along the mean normal `n` of its pushing contacts is taken at their mean
    /// point: `1 / (n K n)`, `K` its inverse mass matrix there; its vertices are the corners of
    /// its pushing contacts' triangles with a positive barycentric weight.
    pub(crate) fn leaning(&mut self, leans: &mut Vec<Lean>, bodies: &mut Vec<LeanBody>) {
        leans.clear();
        bodies.clear();
        if !std::mem::take(&mut self.fresh) {
            return;
        }
        for (k, bd) in self.bodies.iter().enumerate() {
            let (mut normal, mut point, mut total) = (Vector::ZERO, Vector::ZERO, 0.0);
            for c in self.contacts.iter().filter(|c| c.body == k && c.jn > 0.0) {
                normal += c.normal * c.jn;
                point += c.point * c.jn;
                total += c.jn;
            }
            if !(total > 0.0 && total.is_finite()) {
                continue;
            }
            let n = normal.normalize_or_zero();
            if n == Vector::ZERO {
                continue;
            }
            let rn = (point / total - bd.com).cross(n);
            let w = n.dot(bd.inv_mass * n) + rn.dot(bd.inv_inertia * rn);
            if !(w > 0.0 && w.is_finite()) {
                continue;
            }
            let b = bodies.len() as u32;
            bodies.push(LeanBody {
                normal: n,
                arm: point / total - bd.com,
                mass: 1.0 / w,
                index: k as u32,
            });
            for c in self.contacts.iter().filter(|c| c.body == k && c.jn > 0.0) {
                for i in 0..3 {
                    if c.bary[i] > 0.0 {
                        leans.push(Lean {
                            vertex: c.tri[i],
                            body: b,
                        });
                    }
                }
            }
        }
    }

    /// The velocity (m/s) of body `index` of the last solve (see [`LeanBody::index`]) at `arm`
    /// from its centre of mass: rapier's with what is in the ledger and, co-integrated
    /// (`coint`), what its shadow got this frame; `None` for a body no longer there.
    pub(crate) fn body_velocity(
        &self,
        ctx: &StepContext<'_>,
        index: usize,
        arm: Vector,
        coint: bool,
    ) -> Option<Vector> {
        let b = self.bodies.get(index)?;
        ctx.colliders.bodies().get(b.handle)?;
        let mut v = ctx.body_velocity_at(Some(b.handle), b.com + arm);
        if let Some(s) = self
            .shadows
            .list
            .iter()
            .find(|s| coint && s.handle == b.handle)
        {
            v += s.dv + s.dw.cross(arm);
        }
        Some(v)
    }

    /// Gives body `index` of the last solve (see [`LeanBody::index`]) the impulse `lin` (N s)
    /// through its centre of mass now: co-integrated
    /// (`coint`) through its shadow, as the contacts' impulses are (the next solve sees its new
    /// velocity, the impulse is queued at the end of the frame), else on the ledger.
    pub(crate) fn give_body(
        &mut self,
        ctx: &mut StepContext<'_>,
        index: usize,
        lin: [f64; 3],
        coint: bool,
    ) {
        let Some(b) = self.bodies.get(index) else {
            return;
        };
        if ctx.colliders.bodies().get(b.handle).is_none() {
            return;
        }
        let l = v64(lin);
        if !l.is_finite() {
            return;
        }
        if coint {
            // A frame's first substep: the body has no shadow of this frame yet.
            let k = self
                .shadows
                .ensure(b.handle, &ctx.colliders.bodies()[b.handle]);
            let s = &mut self.shadows.list[k];
            for (k, &x) in lin.iter().enumerate() {
                s.lin[k] += x;
                s.contact_lin[k] += x;
            }
            s.dv += b.inv_mass * l;
        } else {
            ctx.apply_impulse(b.handle, l);
        }
    }

    /// The largest mean normal pressure (Pa) on a boundary triangle over a frame of `frame_dt`
    /// seconds: the normal impulse its contacts gave over the frame, over `frame_dt` and the
    /// triangle's area at `x`; and starts the next frame's sums.
    pub(crate) fn take_frame_pressure(
        &mut self,
        x: &[Vector],
        boundary: &[[u32; 3]],
        frame_dt: Real,
    ) -> Real {
        let mut max: Real = 0.0;
        if frame_dt > 0.0 {
            for (t, jn) in self.frame_jn.iter_mut().enumerate() {
                if *jn > 0.0 {
                    let [a, b, c] = boundary[t].map(|i| x[i as usize]);
                    let area = 0.5 * (b - a).cross(c - a).length();
                    let p = *jn / (frame_dt * area);
                    if area > 0.0 && p.is_finite() {
                        max = max.max(p);
                    }
                }
                *jn = 0.0;
            }
        }
        max
    }

    /// The position pass of co-integrated contacts: each contact's depth below the thickness,
    /// times `fraction`, is removed by moving the triangle's vertices and the body's shadow
    /// apart along the normal in proportion to their inverse masses (no velocity changes, so no
    /// momentum is exchanged). Jacobi: each vertex and each body takes the mean of the
    /// corrections its contacts ask for.
    fn project(&mut self, x: &mut [Vector], inv_mass: &[Real], fraction: Real) {
        self.moves.clear();
        let mut body_moves = vec![(Vector::ZERO, Vector::ZERO, 0u32); self.bodies.len()];
        for c in &self.contacts {
            let n = c.normal;
            let bd = &self.bodies[c.body];
            let r = c.point - bd.com;
            let wb = n.dot(c.k * n);
            let w = wb + c.w_tri;
            if w <= 0.0 || c.depth <= 0.0 {
                continue;
            }
            let s = fraction * c.depth / w;
            let bm = &mut body_moves[c.body];
            bm.0 += bd.inv_mass * (n * s);
            bm.1 += bd.inv_inertia * r.cross(n * s);
            bm.2 += 1;
            for i in 0..3 {
                let vi = c.tri[i];
                self.moves
                    .push((vi, -n * (s * c.bary[i] * inv_mass[vi as usize])));
            }
        }
        // Mean per vertex, in a fixed order.
        self.moves.sort_by_key(|m| m.0);
        let mut k = 0;
        while k < self.moves.len() {
            let vi = self.moves[k].0;
            let mut sum = Vector::ZERO;
            let mut count = 0;
            while k < self.moves.len() && self.moves[k].0 == vi {
                sum += self.moves[k].1;
                count += 1;
                k += 1;
            }
            x[vi as usize] += sum / count as Real;
        }
        for (b, (dx, dr, count)) in self.bodies.iter().zip(body_moves) {
            if count == 0 {
                continue;
            }
            if let Some(s) = self.shadows.list.iter_mut().find(|s| s.handle == b.handle) {
                s.disp += dx / count as Real;
                s.rot += dr / count as Real;
            }
        }
    }
}
