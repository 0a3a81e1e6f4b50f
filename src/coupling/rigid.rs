//! Persistent, warm-started contacts of pliant's rigid bodies
//! ([`ImpulseBody`](crate::rigid::ImpulseBody), [`ShapeMatchBody`](crate::rigid::ShapeMatchBody))
//! with rapier's colliders.
//!
//! A contact is one body point (mesh vertex or particle) inside one collider. Its accumulated
//! impulse (normal and friction, world vector) is kept from substep to substep and from frame to
//! frame, keyed by `(point, collider)`, and the contacts of a substep are solved together by
//! projected Gauss-Seidel on velocities (normal impulse `>= 0`, friction inside Coulomb's cone
//! on the accumulated impulse), starting from the kept impulses, then on positions (push-out of
//! the depth beyond the slop; rapier's bodies are not moved).
//!
//! **Support before rapier's step.** In stage 1 the reactions of the contacts of the last
//! substep are pushed on dynamic rapier bodies as forces (`-lambda / dt_sub`), so rapier's own
//! solver carries a pliant body's weight down to whatever its body rests on within the same step.
//! In stage 3 every substep's solve treats that force as already paid: the rapier body gets only
//! the difference `-(lambda - p)` as an impulse, where `p` is the prepaid share of the substep
//! (and `+p` back for a prepaid contact that is gone), so the solve may lower the support as well
//! as raise it, and momentum balances exactly: the pliant body gets `sum lambda`, the rapier body
//! `-sum lambda`.
//!
//! **Speculative contacts.** A body point within the body's contact margin of a collider, not
//! yet touching it, has a contact too: its target normal velocity lets it close the gap within
//! the substep and no more (one approaching fast enough to bounce is left to meet the surface
//! first), and the position pass leaves it alone. A point hovering at the surface keeps its
//! contact, its warm-started impulse and its stage-1 support from substep to substep rather
//! than flickering in and out of contact, each drop refunding its support to the rapier body at
//! once.
//!
//! **Static friction.** Friction is solved per contact on the accumulated impulse, together
//! with the normal impulses of every other contact, so a body at rest has its tangential
//! velocity brought to zero at every contact (not at one averaged point), and the warm start
//! carries the holding impulse from substep to substep: a cube on a 25 degree ramp with mu 0.5
//! creeps 0.07 mm in 2 s (the averaged single contact point crept 73 mm).

use rapier3d::dynamics::RigidBodyHandle;
use rapier3d::geometry::ColliderHandle;

use crate::collision::PointContact;
use crate::math::{cross_matrix, is_finite, Matrix, Real, Vector};
use crate::world::StepContext;

/// How a pliant body responds to a contact impulse.
pub(crate) trait Responder {
    /// The body's inverse effective mass at contact `c`: an impulse `j` there changes the point's
    /// velocity by `K j`.
    fn k(&self, c: &Contact) -> Matrix;
    /// Velocity change of contact `c`'s point from the impulses applied so far in this solve.
    fn dv(&self, c: &Contact) -> Vector;
    /// Applies impulse `j` at contact `c`.
    fn apply(&mut self, c: &Contact, j: Vector);
    /// Displacement of contact `c`'s point from the position pass so far.
    fn dx(&self, c: &Contact) -> Vector;
    /// Applies a position impulse (impulse times time, kg m) `p` at contact `c`.
    fn push(&mut self, c: &Contact, p: Vector);
}

/// One contact of a substep.
#[derive(Clone)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub(crate) struct Contact {
    /// Index of the body point (vertex or particle).
    pub index: usize,
    /// Offset of the body point from the body's centre of mass (m).
    pub offset: Vector,
    collider: ColliderHandle,
    handle: Option<RigidBodyHandle>,
    normal: Vector,
    /// Closest point on the collider's surface.
    point: Vector,
    depth: Real,
    /// Index into `RigidContacts::bodies` for a reactive rapier body.
    body: Option<usize>,
    /// Velocity of the body point relative to the collider at detection.
    v0: Vector,
    /// Normal velocity target.
    target: Real,
    friction: Real,
    /// Accumulated impulse on the pliant body (N s, world).
    lambda: Vector,
    /// The share of `lambda` the rapier body already received as a stage-1 force.
    prepaid: Vector,
    /// Accumulated position impulse along the normal.
    lambda_p: Real,
}

impl Contact {
    /// The normal velocity the solve asks of the point relative to the collider, in a substep
    /// of `dt`: the bounce or rest target of a touching contact; for a speculative one (`depth
    /// < 0`, a gap of `-depth`), an approach that closes the gap within the substep and no more.
    /// `None` for a speculative contact approaching fast enough to bounce: it binds nothing, and
    /// the impact is met once the point touches, with its bounce from the surface (a bounce from
    /// the gap's height would raise the apex by the gap).
    fn target_in(&self, dt: Real) -> Option<Real> {
        if self.depth >= 0.0 {
            Some(self.target)
        } else if self.target > 0.0 {
            None
        } else {
            Some(self.depth / dt)
        }
    }
}

/// A dynamic rapier body touched in this substep, with its velocity change so far.
#[derive(Clone)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
struct BodyDelta {
    handle: RigidBodyHandle,
    com: Vector,
    inv_mass: Vector,
    inv_inertia: Matrix,
    dv: Vector,
    dw: Vector,
}

impl BodyDelta {
    fn k(&self, p: Vector) -> Matrix {
        let rx = cross_matrix(p - self.com);
        Matrix::from_diagonal(self.inv_mass) - rx * self.inv_inertia * rx
    }

    fn velocity(&self, p: Vector) -> Vector {
        self.dv + self.dw.cross(p - self.com)
    }

    /// Applies `j` (the impulse on the rapier body) at `p`.
    fn apply(&mut self, j: Vector, p: Vector) {
        self.dv += self.inv_mass * j;
        self.dw += self.inv_inertia * (p - self.com).cross(j);
    }
}

type Key = (u32, (u32, u32));

fn key(index: usize, collider: ColliderHandle) -> Key {
    (index as u32, collider.into_raw_parts())
}

/// A solved contact kept for warm starting.
#[derive(Clone, Copy)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
struct Cached {
    key: Key,
    handle: Option<RigidBodyHandle>,
    point: Vector,
    lambda: Vector,
}

/// A stage-1 support force.
#[derive(Clone, Copy)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
struct Prepaid {
    key: Key,
    handle: RigidBodyHandle,
    point: Vector,
    /// Force pushed on the rapier body (N).
    force: Vector,
    /// Its share per substep, as an impulse on the pliant body (N s).
    per_substep: Vector,
    /// Whether a contact of the current substep claimed it.
    claimed: bool,
}

/// The knobs of a solve.
#[derive(Clone, Copy)]
pub(crate) struct SolveParams {
    pub iterations: u32,
    pub dt: Real,
    pub slop: Real,
    /// Fraction of the depth beyond the slop removed per substep.
    pub correction: Real,
}

impl SolveParams {
    /// A solve with no contacts (only the refunds of prepaid contacts that are gone).
    pub(crate) fn idle(dt: Real) -> Self {
        Self {
            iterations: 1,
            dt,
            slop: 0.0,
            correction: 0.0,
        }
    }
}

/// A velocity pass changing no impulse by more than this fraction of the largest one ends the
/// solve.
const CONVERGED: Real = 1.0e-4;

/// A position pass moving no contact by more than this (m) ends the position solve.
const POSITION_CONVERGED: Real = 1.0e-6;

/// Persistent contacts of one pliant body.
#[derive(Clone, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub(crate) struct RigidContacts {
    cache: Vec<Cached>,
    next: Vec<Cached>,
    prepaid: Vec<Prepaid>,
    /// Substep length the cache's impulses were solved with.
    cache_dt: Real,
    pub(crate) contacts: Vec<Contact>,
    bodies: Vec<BodyDelta>,
    // scratch
    kmats: Vec<Matrix>,
    kn_self: Vec<Real>,
}

impl RigidContacts {
    /// Stage 1: pushes the support forces of the last substep's contacts on dynamic rapier
    /// bodies.
    pub(crate) fn push_support(&mut self, ctx: &mut StepContext<'_>) {
        self.prepaid.clear();
        if self.cache_dt <= 0.0 {
            return;
        }
        let view = ctx.colliders;
        for c in &self.cache {
            let Some(h) = c.handle else { continue };
            if !view.is_reactive(Some(h)) || c.lambda == Vector::ZERO {
                continue;
            }
            let force = -c.lambda / self.cache_dt;
            if !is_finite(force) {
                continue;
            }
            ctx.add_force_at_point(h, force, c.point);
            self.prepaid.push(Prepaid {
                key: c.key,
                handle: h,
                point: c.point,
                force,
                per_substep: Vector::ZERO,
                claimed: false,
            });
        }
    }

    /// Stage 3, before the first substep: the prepaid share of each substep of `dt_sub` out of a
    /// frame of `dt`.
    pub(crate) fn begin_frame(&mut self, dt_sub: Real) {
        for p in &mut self.prepaid {
            p.per_substep = -p.force * dt_sub;
        }
    }

    /// Starts a substep's contact list.
    pub(crate) fn begin_substep(&mut self) {
        self.contacts.clear();
        self.bodies.clear();
        for p in &mut self.prepaid {
            p.claimed = false;
        }
    }

    /// Adds the contact of body point `index` (offset `offset` from the centre of mass, velocity
    /// `v`) found at `c` (penetrating: `c.distance < 0`; speculative, within the body's contact
    /// margin: `c.distance >= 0`), with restitution `e`, friction `mu` and resting threshold
    /// `resting` (m/s).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn add(
        &mut self,
        ctx: &StepContext<'_>,
        index: usize,
        offset: Vector,
        v: Vector,
        c: &PointContact,
        e: Real,
        mu: Real,
        resting: Real,
    ) {
        let view = ctx.colliders;
        let body = if view.is_reactive(c.body) {
            let h = c.body.expect("reactive implies a body");
            Some(match self.bodies.iter().position(|b| b.handle == h) {
                Some(k) => k,
                None => {
                    let mp = view.bodies()[h].mass_properties();
                    self.bodies.push(BodyDelta {
                        handle: h,
                        com: mp.world_com,
                        inv_mass: mp.effective_inv_mass,
                        inv_inertia: mp.effective_world_inv_inertia.mul_mat(Matrix::IDENTITY),
                        dv: Vector::ZERO,
                        dw: Vector::ZERO,
                    });
                    self.bodies.len() - 1
                }
            })
        } else {
            None
        };
        let v0 = v - ctx.body_velocity_at(c.body, c.point);
        let vn0 = v0.dot(c.normal);
        let target = if -vn0 >= resting { -e * vn0 } else { 0.0 };
        let k = key(index, c.collider);
        let lambda = match self.cache.binary_search_by_key(&k, |x| x.key) {
            Ok(i) => self.cache[i].lambda,
            Err(_) => Vector::ZERO,
        };
        let prepaid = match self.prepaid.binary_search_by_key(&k, |x| x.key) {
            Ok(i) if c.body == Some(self.prepaid[i].handle) => {
                self.prepaid[i].claimed = true;
                self.prepaid[i].per_substep
            }
            _ => Vector::ZERO,
        };
        // Warm start: the kept impulse, re-projected on this contact's cone.
        let ln = lambda.dot(c.normal).max(0.0);
        let mut lt = lambda - c.normal * lambda.dot(c.normal);
        if lt.length() > mu * ln {
            lt = lt.normalize_or_zero() * (mu * ln);
        }
        self.contacts.push(Contact {
            index,
            offset,
            collider: c.collider,
            handle: c.body,
            normal: c.normal,
            point: c.point,
            depth: -c.distance,
            body,
            v0,
            target: target.max(0.0),
            friction: mu,
            lambda: c.normal * ln + lt,
            prepaid,
            lambda_p: 0.0,
        });
    }

    /// Solves the substep's contacts for `body`, pushes the reactions (minus what stage 1 already
    /// paid) into the ledger and keeps the contacts for warm starting. Returns the deepest
    /// penetration.
    pub(crate) fn solve<R: Responder>(
        &mut self,
        ctx: &mut StepContext<'_>,
        body: &mut R,
        sp: SolveParams,
    ) -> Real {
        let mut deepest: Real = 0.0;
        // Warm start.
        for c in &mut self.contacts {
            deepest = deepest.max(c.depth);
            body.apply(c, c.lambda);
            if let Some(b) = c.body {
                self.bodies[b].apply(-(c.lambda - c.prepaid), c.point);
            }
        }
        let mut kmats = std::mem::take(&mut self.kmats);
        let mut kn_self = std::mem::take(&mut self.kn_self);
        kmats.clear();
        kn_self.clear();
        for c in &self.contacts {
            let k = body.k(c);
            // The pliant body's own normal response, for the position pass (rapier's bodies are
            // not moved).
            kn_self.push(c.normal.dot(k * c.normal));
            kmats.push(match c.body {
                Some(b) => k + self.bodies[b].k(c.point),
                None => k,
            });
        }
        let rel = |c: &Contact, body: &R, bodies: &[BodyDelta]| {
            let vb = c.body.map_or(Vector::ZERO, |b| bodies[b].velocity(c.point));
            c.v0 + body.dv(c) - vb
        };
        for _ in 0..sp.iterations.max(1) {
            // Largest impulse change and largest impulse of the pass: a warm-started resting
            // contact set converges in one or two passes, an impact takes all of them.
            let (mut change, mut scale): (Real, Real) = (0.0, 0.0);
            for (i, c) in self.contacts.iter_mut().enumerate() {
                let kmat = kmats[i];
                // Normal.
                let u = rel(c, body, &self.bodies);
                let kn = c.normal.dot(kmat * c.normal);
                if kn <= 0.0 {
                    continue;
                }
                let ln_old = c.lambda.dot(c.normal);
                let ln = match c.target_in(sp.dt) {
                    Some(target) => (ln_old + (target - u.dot(c.normal)) / kn).max(0.0),
                    None => 0.0,
                };
                let dj = c.normal * (ln - ln_old);
                c.lambda += dj;
                body.apply(c, dj);
                if let Some(b) = c.body {
                    self.bodies[b].apply(-dj, c.point);
                }
                // Friction.
                let u = rel(c, body, &self.bodies);
                let ut = u - c.normal * u.dot(c.normal);
                let lt_old = c.lambda - c.normal * ln;
                let mut lt = lt_old;
                let ut_len = ut.length();
                if ut_len > 1.0e-12 {
                    let t = ut / ut_len;
                    let kt = t.dot(kmat * t);
                    if kt > 0.0 {
                        lt -= t * (ut_len / kt);
                    }
                }
                let max = c.friction * ln;
                if lt.length() > max {
                    lt = lt.normalize_or_zero() * max;
                }
                let dj = lt - lt_old;
                c.lambda += dj;
                body.apply(c, dj);
                if let Some(b) = c.body {
                    self.bodies[b].apply(-dj, c.point);
                }
                change = change.max((ln - ln_old).abs()).max(dj.length());
                scale = scale.max(c.lambda.length());
            }
            if change <= CONVERGED * scale {
                break;
            }
        }
        // Positions: push out the depth beyond the slop along the normals.
        for _ in 0..sp.iterations.max(1) {
            let mut moved_most: Real = 0.0;
            for (c, &kn) in self.contacts.iter_mut().zip(&kn_self) {
                if kn <= 0.0 {
                    continue;
                }
                let moved = body.dx(c);
                let depth = (c.depth - sp.slop) * sp.correction - moved.dot(c.normal);
                let new_p = (c.lambda_p + depth / kn).max(0.0);
                let dp = new_p - c.lambda_p;
                c.lambda_p = new_p;
                body.push(c, c.normal * dp);
                moved_most = moved_most.max((dp * kn).abs());
            }
            if moved_most <= POSITION_CONVERGED {
                break;
            }
        }
        self.kmats = kmats;
        self.kn_self = kn_self;
        // Reactions into the ledger; keep the contacts.
        self.next.clear();
        // One linear and one angular impulse per rapier body and substep (the sum of its
        // contacts' reactions about its centre of mass).
        let mut sums = vec![(Vector::ZERO, Vector::ZERO); self.bodies.len()];
        for c in &self.contacts {
            if let Some(b) = c.body {
                let j = -(c.lambda - c.prepaid);
                sums[b].0 += j;
                sums[b].1 += (c.point - self.bodies[b].com).cross(j);
            }
            self.next.push(Cached {
                key: key(c.index, c.collider),
                handle: c.handle,
                point: c.point,
                lambda: c.lambda,
            });
        }
        for (bd, (lin, ang)) in self.bodies.iter().zip(sums) {
            ctx.apply_impulse(bd.handle, lin);
            ctx.apply_torque_impulse(bd.handle, ang);
        }
        for p in &self.prepaid {
            if !p.claimed {
                ctx.apply_impulse_at_point(p.handle, p.per_substep, p.point);
            }
        }
        self.next.sort_unstable_by_key(|c| c.key);
        std::mem::swap(&mut self.cache, &mut self.next);
        self.cache_dt = sp.dt;
        deepest
    }
}
