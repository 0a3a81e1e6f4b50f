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
//! **Held rapier bodies.** With `hold` (the bodies' `held_supports`), a dynamic rapier body
//! resting on something is held in the solve by its own solver contacts of
//! rapier's last step (see [`Held`]), along their normals and, where they stick, along the
//! surface (up to what friction can take): the held part of the impulses it is sent goes on to
//! what it rests on, not into its velocity, so the momentum balance above holds for what is free;
//! its stage-1 support is the smaller of the last substep's impulse and the frame's mean, and
//! its load is blended from frame to frame ([`RigidContacts::blend_loads`]).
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

use crate::collision::{PointContact, SolverContactPoint};
use crate::math::{cross_matrix, is_finite, Matrix, Real, Vector};
use crate::world::StepContext;

/// A holding contact sliding slower than this (m/s) holds along its surface too.
const HELD_SLIP: Real = 1.0e-2;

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
    /// The body's held directions (see [`Held`]).
    held: Held,
    /// The part of the body's velocity (linear, angular) its holds take off: the motion into
    /// what holds it that rapier's next step stops.
    held_fix: (Vector, Vector),
    /// The mean normal of its holding contacts (from what holds it into it; zero if none).
    held_normal: Vector,
    /// The mean friction coefficient of its holding contacts.
    held_friction: Real,
    dv: Vector,
    dw: Vector,
}

impl BodyDelta {
    fn k(&self, p: Vector) -> Matrix {
        let r = p - self.com;
        let rx = cross_matrix(r);
        let mut k = Matrix::from_diagonal(self.inv_mass) - rx * self.inv_inertia * rx;
        for &(ul, ua) in self.held.basis() {
            let w = ul + ua.cross(r);
            k -= outer(w, w);
        }
        k
    }

    fn velocity(&self, p: Vector) -> Vector {
        self.dv + self.dw.cross(p - self.com)
    }

    /// Applies `j` (the impulse on the rapier body) at `p`.
    fn apply(&mut self, j: Vector, p: Vector) {
        let a = (p - self.com).cross(j);
        self.dv += self.inv_mass * j;
        self.dw += self.inv_inertia * a;
        for &(ul, ua) in self.held.basis() {
            let c = ul.dot(j) + ua.dot(a);
            self.dv -= ul * c;
            self.dw -= ua * c;
        }
    }
}

fn outer(a: Vector, b: Vector) -> Matrix {
    Matrix::from_cols(a * b.x, a * b.y, a * b.z)
}

/// The directions in which a dynamic rapier body is held by its own contacts: the solver
/// contacts of rapier's last step with fixed bodies, or with dynamic ones resting on fixed ones
/// (through at most [`HELD_HOPS`] others), each not opening, holding the body along its normal,
/// and along the surface too where it has friction and slides slower than [`HELD_SLIP`]. As a
/// solve of pliant's sees it, an impulse `f = (j, r x j)` on the body changes its velocity by
/// `K_held f = A f - sum_k u_k (u_k . f)`, `A` its inverse mass and inertia, `u_k = A b_k` with
/// `b_k` an `A`-orthonormal basis of the holding rows (at most six); the part of the body's
/// velocity into what holds it (`sum_k u_k (b_k . V)`, which rapier's next step stops) is not
/// seen; and of the impulses the solve sends the body, only the free part
/// `f - sum_k b_k (u_k . f)` reaches it, plus what the holds take along the surface beyond what
/// friction under the body can take: the held part is what rapier's contacts carry on to what
/// the body rests on (down to the fixed bodies, which take it). A box resting flat on a stack is
/// then, to a body on it, as heavy as the stack under it, as in rapier's own solve.
#[derive(Clone, Copy, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
struct Held {
    /// `u_k = A b_k`.
    u: [(Vector, Vector); 6],
    /// `b_k`.
    b: [(Vector, Vector); 6],
    n: usize,
}

impl Held {
    fn basis(&self) -> &[(Vector, Vector)] {
        &self.u[..self.n]
    }

    /// The held directions of a body of inverse mass `inv_mass` and inverse inertia
    /// `inv_inertia` about `com`, from its holding contacts `contacts`: their normals first,
    /// then the surface directions of those that stick (at most six independent rows).
    fn new<'a>(
        com: Vector,
        inv_mass: Vector,
        inv_inertia: Matrix,
        contacts: impl Iterator<Item = &'a SolverContactPoint>,
    ) -> Self {
        let mut held = Held::default();
        let a = |(l, w): (Vector, Vector)| (inv_mass * l, inv_inertia * w);
        let dot = |(l1, w1): (Vector, Vector), (l2, w2): (Vector, Vector)| l1.dot(l2) + w1.dot(w2);
        let add = |held: &mut Held, mut j: (Vector, Vector)| {
            if held.n == 6 {
                return;
            }
            let norm0 = dot(j, a(j));
            if norm0 <= 0.0 || !norm0.is_finite() {
                return;
            }
            // Modified Gram-Schmidt in the A inner product: <j, b_k>_A = j . u_k.
            for k in 0..held.n {
                let c = dot(j, held.u[k]);
                j = (j.0 - held.b[k].0 * c, j.1 - held.b[k].1 * c);
            }
            let norm = dot(j, a(j));
            if norm > HELD_INDEPENDENT * norm0 && norm.is_finite() {
                let s = 1.0 / norm.sqrt();
                let (ul, ua) = a(j);
                held.b[held.n] = (j.0 * s, j.1 * s);
                held.u[held.n] = (ul * s, ua * s);
                held.n += 1;
            }
        };
        // Normals first, then the surface directions of the contacts that stick.
        let contacts: Vec<&SolverContactPoint> = contacts.collect();
        for c in &contacts {
            add(&mut held, (c.normal, (c.point - com).cross(c.normal)));
        }
        for c in &contacts {
            if c.friction > 0.0 && c.slip < HELD_SLIP {
                let (t1, t2) = c.normal.any_orthonormal_pair();
                let r = c.point - com;
                add(&mut held, (t1, r.cross(t1)));
                add(&mut held, (t2, r.cross(t2)));
            }
        }
        held
    }

    /// The held part `sum_k u_k (b_k . V)` of velocity `V = (linear, angular)`: what the holds
    /// stop of it.
    fn held_velocity(&self, v: (Vector, Vector)) -> (Vector, Vector) {
        let (mut l, mut w) = (Vector::ZERO, Vector::ZERO);
        for k in 0..self.n {
            let (bl, ba) = self.b[k];
            let c = bl.dot(v.0) + ba.dot(v.1);
            l += self.u[k].0 * c;
            w += self.u[k].1 * c;
        }
        (l, w)
    }

    /// Impulse `f = (linear, angular about the centre of mass)` less its held part
    /// `sum_k b_k (u_k . f)`, the share the body's contacts carry on to what it rests on: what
    /// is left moves the body as `K_held f` does.
    fn free_part(&self, f: (Vector, Vector)) -> (Vector, Vector) {
        let (mut l, mut w) = f;
        for k in 0..self.n {
            let (ul, ua) = self.u[k];
            let c = ul.dot(f.0) + ua.dot(f.1);
            l -= self.b[k].0 * c;
            w -= self.b[k].1 * c;
        }
        (l, w)
    }
}

/// A rapier body this body's contacts touched in the current frame.
#[derive(Clone)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
struct FrameBody {
    handle: RigidBodyHandle,
    /// Its solver contacts of rapier's last step with what rests on a fixed body.
    points: Vec<SolverContactPoint>,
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
    /// The sum of the contact's impulses over the substeps of the frame so far (N s).
    #[cfg_attr(feature = "serde", serde(default))]
    frame_sum: Vector,
}

/// The blended load on a held rapier body (see [`RigidContacts::blend_loads`]).
#[derive(Clone, Copy)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
struct Load {
    handle: RigidBodyHandle,
    /// Force (N).
    force: Vector,
    /// Torque about the centre of mass (N m).
    torque: Vector,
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

/// A solver contact of rapier's last step holds a body (see [`Held`]) when its two surfaces are
/// at most this far apart (m).
const HELD_GAP: Real = 1.0e-3;

/// A dynamic body a rapier body rests on holds it when it rests on a fixed body itself through
/// at most this many further dynamic bodies (a stack of five).
const HELD_HOPS: usize = 4;

/// The held directions of rapier body `h` (centre of mass, inverse mass, inverse world
/// inertia `mp`) for this substep: from its solver contacts of rapier's last step with what
/// rests on a fixed body (read once per frame into `frames`), those not separating (a contact
/// opening faster than [`HELD_SEPARATING`] holds nothing: a box rebounding from its support is
/// stopped by the body on it as a free body). With the mean normal of the holding contacts.
fn held_now(
    ctx: &StepContext<'_>,
    frames: &mut Vec<FrameBody>,
    h: RigidBodyHandle,
    mp: (Vector, Vector, Matrix),
) -> (Held, Vector, Real) {
    let view = ctx.colliders;
    let k = match frames.iter().position(|f| f.handle == h) {
        Some(k) => k,
        None => {
            let mut points = Vec::new();
            view.solver_contacts_of(h, HELD_GAP, &mut points);
            // A kinematic body moves what rests on it: only fixed ones, and dynamic ones
            // resting on fixed ones, hold.
            let mut verdicts: Vec<(RigidBodyHandle, bool)> = Vec::new();
            points.retain(|p| match p.other {
                None => true,
                Some(o) => {
                    if let Some(&(_, v)) = verdicts.iter().find(|(k, _)| *k == o) {
                        return v;
                    }
                    let v = match view.bodies().get(o) {
                        Some(b) if b.is_dynamic() => view.rests_on_fixed(o, h, HELD_GAP, HELD_HOPS),
                        Some(b) => b.is_fixed(),
                        None => true,
                    };
                    verdicts.push((o, v));
                    v
                }
            });
            frames.push(FrameBody { handle: h, points });
            frames.len() - 1
        }
    };
    let mut active = [false; MAX_HELD_POINTS];
    let points = &frames[k].points;
    for (a, p) in active.iter_mut().zip(points) {
        let opening = (ctx.body_velocity_at(Some(h), p.point) - view.velocity_at(p.other, p.point))
            .dot(p.normal);
        *a = opening <= HELD_SEPARATING;
    }
    let (com, inv_mass, inv_inertia) = mp;
    let holding = || {
        points
            .iter()
            .zip(active)
            .filter(|(_, a)| *a)
            .map(|(p, _)| p)
    };
    let normal = holding()
        .map(|p| p.normal)
        .sum::<Vector>()
        .normalize_or_zero();
    let count = holding().count().max(1) as Real;
    let friction = holding().map(|p| p.friction).sum::<Real>() / count;
    (
        Held::new(com, inv_mass, inv_inertia, holding()),
        normal,
        friction,
    )
}

/// The share of the change of a held body's support load taken per frame (see
/// [`RigidContacts::blend_loads`]). Measured on a cube 20 times a box's mass on a stack of three
/// boxes: 0.125, 3 mm off the axis in 5 s; 0.25, 3 mm; 0.5, 34 mm; 0.75, 148 mm; 1 (no
/// blending), it falls off.
const LOAD_BLEND: Real = 0.125;

/// A blended load is forgotten once it is this small, as a fraction of the body's weight.
const LOAD_FLOOR: Real = 1.0e-3;

/// A holding contact's row adds a held direction when at least this fraction of it (in the
/// body's inverse-mass norm) is independent of those before.
const HELD_INDEPENDENT: Real = 1.0e-4;

/// Solver contacts considered per held body.
const MAX_HELD_POINTS: usize = 16;

/// A solver contact opening faster than this (m/s) holds nothing.
const HELD_SEPARATING: Real = 1.0e-3;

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
    /// Whether the dynamic rapier bodies touched are held by their own contacts in the solve
    /// (see [`Held`]); set by [`RigidContacts::begin_frame`].
    #[cfg_attr(feature = "serde", serde(default))]
    hold: bool,
    /// The rapier bodies touched in this frame with their held directions.
    #[cfg_attr(feature = "serde", serde(default))]
    frame_bodies: Vec<FrameBody>,
    /// The blended loads on held rapier bodies.
    #[cfg_attr(feature = "serde", serde(default))]
    loads: Vec<Load>,
    /// Substeps solved in this frame.
    #[cfg_attr(feature = "serde", serde(default))]
    frame_substeps: u32,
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
            // Held bodies: the smaller of the last substep's impulse and the frame's mean (an
            // impact in the last substep went on to what the body rests on, and is not support
            // for the next frame).
            let lambda = if self.hold && self.frame_substeps > 0 {
                let mean = c.frame_sum / self.frame_substeps as Real;
                if mean.length() < c.lambda.length() {
                    mean
                } else {
                    c.lambda
                }
            } else {
                c.lambda
            };
            if lambda == Vector::ZERO {
                continue;
            }
            let force = -lambda / self.cache_dt;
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
        if self.hold {
            self.blend_loads(ctx);
        }
    }

    /// Stage 1, for held bodies (see [`Held`]): the load on each body blended from frame to
    /// frame, `M += LOAD_BLEND (E - M)` ([`LOAD_BLEND`] = 1/8) with `E` this frame's support
    /// forces (force, torque about the centre of mass); the difference `M - E` is pushed in the
    /// directions the body is held in only (it goes on to what holds it, and is never
    /// refunded). A body resting on a compliant stack (rapier's stack of three sinks 21 mm
    /// under a load ten times a box) then does not see its load switched on and off from frame
    /// to frame as its support comes and goes, which has the stack breathe and the body lose its
    /// contacts every other frame. A load left by a body that has gone decays by 7/8 a frame.
    fn blend_loads(&mut self, ctx: &mut StepContext<'_>) {
        let view = ctx.colliders;
        let mut est: Vec<Load> = Vec::new();
        for p in &self.prepaid {
            let com = view.bodies()[p.handle].mass_properties().world_com;
            let torque = (p.point - com).cross(p.force);
            match est.iter_mut().find(|l| l.handle == p.handle) {
                Some(l) => {
                    l.force += p.force;
                    l.torque += torque;
                }
                None => est.push(Load {
                    handle: p.handle,
                    force: p.force,
                    torque,
                }),
            }
        }
        for l in &self.loads {
            if !est.iter().any(|e| e.handle == l.handle) {
                est.push(Load {
                    handle: l.handle,
                    force: Vector::ZERO,
                    torque: Vector::ZERO,
                });
            }
        }
        let mut next = Vec::with_capacity(est.len());
        for e in est {
            if !view.is_reactive(Some(e.handle)) {
                continue;
            }
            let m = self
                .loads
                .iter()
                .find(|l| l.handle == e.handle)
                .map_or((Vector::ZERO, Vector::ZERO), |l| (l.force, l.torque));
            let blended = (
                m.0 + (e.force - m.0) * LOAD_BLEND,
                m.1 + (e.torque - m.1) * LOAD_BLEND,
            );
            let extra = (blended.0 - e.force, blended.1 - e.torque);
            let Some(f) = self.frame_bodies.iter().find(|f| f.handle == e.handle) else {
                continue;
            };
            let mp = view.bodies()[e.handle].mass_properties();
            let inv_inertia = mp.effective_world_inv_inertia.mul_mat(Matrix::IDENTITY);
            let held = Held::new(
                mp.world_com,
                mp.effective_inv_mass,
                inv_inertia,
                f.points.iter(),
            );
            if held.n == 0 {
                continue;
            }
            let free = held.free_part(extra);
            let (hf, ht) = (extra.0 - free.0, extra.1 - free.1);
            if is_finite(hf) && is_finite(ht) {
                ctx.add_force(e.handle, hf);
                ctx.add_torque(e.handle, ht);
            }
            let weight = ctx.gravity.length() / mp.effective_inv_mass.max_element().max(1.0e-12);
            if blended.0.length() > LOAD_FLOOR * weight {
                next.push(Load {
                    handle: e.handle,
                    force: blended.0,
                    torque: blended.1,
                });
            }
        }
        self.loads = next;
    }

    /// Stage 3, before the first substep: the prepaid share of each substep of `dt_sub` out of a
    /// frame of `dt`.
    ///
    /// `hold`: whether the dynamic rapier bodies touched in this frame are held by their own
    /// contacts of rapier's last step (see [`Held`]).
    pub(crate) fn begin_frame(&mut self, dt_sub: Real, hold: bool) {
        for p in &mut self.prepaid {
            p.per_substep = -p.force * dt_sub;
        }
        self.hold = hold;
        self.frame_bodies.clear();
        self.frame_substeps = 0;
        for c in &mut self.cache {
            c.frame_sum = Vector::ZERO;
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
                    let (com, inv_mass) = (mp.world_com, mp.effective_inv_mass);
                    let inv_inertia = mp.effective_world_inv_inertia.mul_mat(Matrix::IDENTITY);
                    let (held, held_normal, held_friction) = if self.hold {
                        held_now(ctx, &mut self.frame_bodies, h, (com, inv_mass, inv_inertia))
                    } else {
                        (Held::default(), Vector::ZERO, 0.0)
                    };
                    let held_fix = if held.n > 0 {
                        let b = &view.bodies()[h];
                        let (dv, dw) = ctx.pending_velocity(h);
                        held.held_velocity((b.linvel() + dv, b.angvel() + dw))
                    } else {
                        (Vector::ZERO, Vector::ZERO)
                    };
                    self.bodies.push(BodyDelta {
                        handle: h,
                        com,
                        inv_mass,
                        inv_inertia,
                        held,
                        held_fix,
                        held_normal,
                        held_friction,
                        dv: Vector::ZERO,
                        dw: Vector::ZERO,
                    });
                    self.bodies.len() - 1
                }
            })
        } else {
            None
        };
        let mut v0 = v - ctx.body_velocity_at(c.body, c.point);
        if let Some(b) = body {
            let b = &self.bodies[b];
            if b.held.n > 0 {
                v0 += b.held_fix.0 + b.held_fix.1.cross(c.point - b.com);
            }
        }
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
            let k = key(c.index, c.collider);
            let before = match self.cache.binary_search_by_key(&k, |x| x.key) {
                Ok(i) => self.cache[i].frame_sum,
                Err(_) => Vector::ZERO,
            };
            self.next.push(Cached {
                key: k,
                handle: c.handle,
                point: c.point,
                lambda: c.lambda,
                frame_sum: before + c.lambda,
            });
        }
        for (bd, (lin, ang)) in self.bodies.iter().zip(sums) {
            let (lin, ang) = if bd.held.n > 0 {
                let (mut fl, fa) = bd.held.free_part((lin, ang));
                // What the holds take along the surface, beyond what friction under the
                // body can take (its weight, its stage-1 load and the pressing part of the
                // held impulse), moves the body.
                let n = bd.held_normal;
                let r = lin - fl;
                let rn = r.dot(n);
                let rt = r - n * rn;
                let load: Real = self
                    .prepaid
                    .iter()
                    .filter(|p| p.handle == bd.handle)
                    .map(|p| -p.force.dot(n))
                    .sum();
                let weight = ctx.gravity.length() / bd.inv_mass.max_element().max(1.0e-12);
                let cap = bd.held_friction * ((weight + load.max(0.0)) * sp.dt + (-rn).max(0.0));
                let len = rt.length();
                if len > cap {
                    fl += rt * (1.0 - cap / len);
                }
                (fl, fa)
            } else {
                (lin, ang)
            };
            ctx.apply_impulse(bd.handle, lin);
            ctx.apply_torque_impulse(bd.handle, ang);
        }
        for p in &self.prepaid {
            if !p.claimed {
                let held = match self.bodies.iter().find(|b| b.handle == p.handle) {
                    Some(b) => Some((b.com, b.held)),
                    None if self.hold && ctx.colliders.is_reactive(Some(p.handle)) => {
                        let mp = ctx.colliders.bodies()[p.handle].mass_properties();
                        let com = mp.world_com;
                        let inv_inertia = mp.effective_world_inv_inertia.mul_mat(Matrix::IDENTITY);
                        let (held, _, _) = held_now(
                            ctx,
                            &mut self.frame_bodies,
                            p.handle,
                            (com, mp.effective_inv_mass, inv_inertia),
                        );
                        Some((com, held))
                    }
                    None => None,
                };
                match held {
                    // The stage-1 force went on to what holds the body: so does its refund.
                    Some((com, held)) if held.n > 0 => {
                        let ang = (p.point - com).cross(p.per_substep);
                        let (lin, ang) = held.free_part((p.per_substep, ang));
                        ctx.apply_impulse(p.handle, lin);
                        ctx.apply_torque_impulse(p.handle, ang);
                    }
                    _ => ctx.apply_impulse_at_point(p.handle, p.per_substep, p.point),
                }
            }
        }
        self.frame_substeps += 1;
        self.next.sort_unstable_by_key(|c| c.key);
        std::mem::swap(&mut self.cache, &mut self.next);
        self.cache_dt = sp.dt;
        deepest
    }
}
