//! The collision layer: every geometric question a pliant solver asks about rapier's colliders.
//!
//! [`ColliderView`] is a read-only view of rapier's bodies and colliders for the duration of one
//! pipeline stage. Solvers use it in two steps:
//!
//! 1. [`ColliderView::candidates`] once per step: the colliders whose bounds reach the effect's
//!    bounding box (rapier's broad-phase BVH), filtered by the effect's `InteractionGroups`,
//!    skipping sensors, disabled colliders and rapier's own soft-body frames. An effect whose
//!    bounds touch nothing gets an empty list and runs no narrow-phase query at all.
//! 2. [`ColliderView::contact`] per point and candidate: signed distance (negative inside),
//!    outward normal, closest point and the collider's velocity there ([`PointContact`]).
//!
//! The shapes and their inside/outside rules are in [`sdf`]; the restitution and friction
//! response, and the effective mass of a rigid body for the reaction, are in [`response`].
//!
//! Queries see the collider poses of rapier's last broad-phase update: after
//! `PhysicsPipeline::step` they are current. Before rapier's first step its broad phase is
//! empty, so a view made then must [scan](ColliderView::scanning) every collider instead: `World`
//! does that by itself in the `before_rigid` stage of its first frame, and
//! [`RapierView::scanning`](crate::RapierView::scanning) does it for a hand-written loop.
//!
//! Do not call rapier's `PhysicsWorld::detect_collisions` (the collision pipeline) before the
//! first `PhysicsPipeline::step` to fill the broad phase: in rapier 0.36.1 it consumes the
//! bodies' change flags, and the physics pipeline then never activates them (they stay put).

pub mod response;
pub mod sdf;

use rapier3d::dynamics::{RigidBodyHandle, RigidBodySet};
use rapier3d::geometry::{
    BroadPhaseBvh, Collider, ColliderHandle, ColliderSet, InteractionGroups, NarrowPhase,
};
use rapier3d::parry::bounding_volume::{Aabb, BoundingVolume};
use rapier3d::parry::query::Ray;
use rapier3d::pipeline::{QueryFilter, QueryPipeline};

use crate::math::{Pose, Real, Rotation, Vector};
pub use response::{body_inverse_mass_matrix, coulomb_impulse, respond, ContactMaterial};
pub use sdf::{signed_distance, SurfacePoint};

/// A point's relation to one collider, as [`ColliderView::contact`] reports it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointContact {
    /// The collider.
    pub collider: ColliderHandle,
    /// The rigid body the collider is attached to, if any.
    pub body: Option<RigidBodyHandle>,
    /// Signed distance in metres from the query point to the collider's surface, negative inside.
    pub distance: Real,
    /// Unit outward normal of the collider at `point`.
    pub normal: Vector,
    /// Closest point on the collider's surface.
    pub point: Vector,
    /// Velocity (m/s) of the collider's material at `point` (zero for fixed or parentless
    /// colliders).
    pub velocity: Vector,
}

/// Where a moving point first touched a moving collider, as [`ColliderView::swept_contact`]
/// reports it. Point, normal and velocity are given at the collider's *current* pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SweptContact {
    /// The collider.
    pub collider: ColliderHandle,
    /// The rigid body the collider is attached to, if any.
    pub body: Option<RigidBodyHandle>,
    /// Fraction in `[0, 1)` of the relative path at which the point reached the surface.
    pub toi: Real,
    /// Unit outward normal of the surface at the entry point, at the current pose.
    pub normal: Vector,
    /// The entry point on the surface, carried to the collider's current pose.
    pub point: Vector,
    /// Velocity (m/s) of the collider's material at `point`.
    pub velocity: Vector,
}

/// Read-only view of rapier's colliders and bodies for one pipeline stage.
///
/// Cheap to copy; safe to share across rayon threads.
#[derive(Clone, Copy)]
pub struct ColliderView<'a> {
    bodies: &'a RigidBodySet,
    colliders: &'a ColliderSet,
    broad_phase: &'a BroadPhaseBvh,
    narrow_phase: &'a NarrowPhase,
    scan: bool,
    /// Bodies that an effect moves within the frame beyond rapier's path (see
    /// [`BodyShift`]); empty outside such an effect.
    shifts: &'a [BodyShift],
}

/// One contact point rapier's solver saw at its last step (see
/// [`ColliderView::solver_contacts_of`]).
#[derive(Clone, Copy, Debug)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub(crate) struct SolverContactPoint {
    /// World point (m).
    pub(crate) point: Vector,
    /// World normal (unit), from the other body into this one.
    pub(crate) normal: Vector,
    /// The manifold's combined friction coefficient.
    pub(crate) friction: Real,
    /// Speed (m/s) of the body relative to the other along the surface there.
    pub(crate) slip: Real,
    /// The other body (`None`: a collider without one).
    pub(crate) other: Option<RigidBodyHandle>,
}

/// A dynamic body's motion within the frame beyond rapier's path, as an effect that
/// co-integrates the body inside its substeps has it so far: the body's centre of mass is
/// `disp` (m) further and the body turned by the rotation vector `rot` (rad) about it. The
/// view's poses and contacts of that body's colliders include it.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub(crate) struct BodyShift {
    /// The body.
    pub(crate) body: RigidBodyHandle,
    /// Displacement of the centre of mass (m).
    pub(crate) disp: Vector,
    /// Rotation vector about the centre of mass (rad).
    pub(crate) rot: Vector,
    /// The velocity change (m/s, rad/s) already carried into `disp` and `rot`: the part of
    /// the impulses queued on the body that no longer has to move it.
    pub(crate) seen: (Vector, Vector),
}

impl<'a> ColliderView<'a> {
    /// A view of rapier's sets. The broad phase must be current (see the [module docs](self)).
    pub fn new(
        bodies: &'a RigidBodySet,
        colliders: &'a ColliderSet,
        broad_phase: &'a BroadPhaseBvh,
        narrow_phase: &'a NarrowPhase,
    ) -> Self {
        Self {
            bodies,
            colliders,
            broad_phase,
            narrow_phase,
            scan: false,
            shifts: &[],
        }
    }

    /// This view with `shifts`: the colliders of those bodies are met where the shifts put
    /// them (see [`BodyShift`]).
    #[cfg_attr(not(all(feature = "cloth", feature = "fem")), allow(dead_code))]
    pub(crate) fn with_shifts<'b>(&self, shifts: &'b [BodyShift]) -> ColliderView<'b>
    where
        'a: 'b,
    {
        ColliderView {
            bodies: self.bodies,
            colliders: self.colliders,
            broad_phase: self.broad_phase,
            narrow_phase: self.narrow_phase,
            scan: self.scan,
            shifts,
        }
    }

    /// The shift of `body` in this view, if any.
    pub(crate) fn shift_of(&self, body: Option<RigidBodyHandle>) -> Option<&BodyShift> {
        let b = body?;
        self.shifts.iter().find(|s| s.body == b)
    }

    /// This view, finding [candidates](ColliderView::candidates) by testing every collider's
    /// bounds instead of rapier's broad phase (for use before rapier's first step, when the
    /// broad phase is still empty, or after teleporting bodies). Cost: linear in the number of
    /// colliders per call.
    pub fn scanning(mut self) -> Self {
        self.scan = true;
        self
    }

    /// Whether candidates come from a scan of all colliders (see [`ColliderView::scanning`]).
    pub fn is_scanning(&self) -> bool {
        self.scan
    }

    /// rapier's rigid bodies (read-only).
    pub fn bodies(&self) -> &'a RigidBodySet {
        self.bodies
    }

    /// rapier's colliders (read-only).
    pub fn colliders(&self) -> &'a ColliderSet {
        self.colliders
    }

    /// rapier's query pipeline with `filter`, for queries this view does not wrap.
    pub fn query_pipeline(&self, filter: QueryFilter<'a>) -> QueryPipeline<'a> {
        self.broad_phase.as_query_pipeline(
            self.narrow_phase.query_dispatcher(),
            self.bodies,
            self.colliders,
            filter,
        )
    }

    /// Whether an effect with collision groups `groups` interacts with `collider`: enabled, not a
    /// sensor, not attached to a rapier soft-body frame, and `groups.test(collider groups)`.
    pub fn accepts(&self, collider: &Collider, groups: InteractionGroups) -> bool {
        collider.is_enabled()
            && !collider.is_sensor()
            && groups.test(collider.collision_groups())
            && collider
                .parent()
                .and_then(|b| self.bodies.get(b))
                .is_none_or(|b| !b.is_soft_frame())
    }

    /// Fills `out` with the colliders an effect with groups `groups` may touch inside `aabb`,
    /// sorted by handle (so every run visits them in the same order).
    ///
    /// Cost: one BVH traversal of rapier's broad phase (or a scan of all colliders, see
    /// [`ColliderView::scanning`]); a collider's exact bounds are checked after its (enlarged)
    /// BVH bounds.
    pub fn candidates(
        &self,
        aabb: &Aabb,
        groups: InteractionGroups,
        out: &mut Vec<ColliderHandle>,
    ) {
        out.clear();
        let keep = |co: &Collider| self.accepts(co, groups) && co.compute_aabb().intersects(aabb);
        if self.scan {
            out.extend(
                self.colliders
                    .iter()
                    .filter(|(_, co)| keep(co))
                    .map(|(h, _)| h),
            );
        } else {
            let qp = self.query_pipeline(QueryFilter::default());
            out.extend(
                qp.intersect_aabb_conservative(*aabb)
                    .filter(|(_, co)| keep(co))
                    .map(|(h, _)| h),
            );
        }
        out.sort_unstable_by_key(|h| h.into_raw_parts());
        out.dedup();
    }

    /// Signed distance, normal, closest point and velocity of `collider` at `p`, or `None` when
    /// `p` is outside and farther than `max_dist` (m), or the handle is stale.
    ///
    /// See [`sdf`] for the inside rules of each shape.
    pub fn contact(
        &self,
        collider: ColliderHandle,
        p: Vector,
        max_dist: Real,
    ) -> Option<PointContact> {
        self.contact_at(collider, p, max_dist, 0.0)
    }

    /// [`ColliderView::contact`] against the collider where it was `lag` seconds before its
    /// current pose, rewound with its body's current velocity (to first order: the query point
    /// is moved forward along the body's velocity field by `lag`, and the answer moved back).
    ///
    /// Effects that substep through a frame use it so that substep `k` of `n` meets a moving
    /// collider where it was at that time (`lag = (n - 1 - k) dt_sub`) rather than where rapier
    /// left it at the end of the frame; without it a body riding a moving platform leads it by
    /// one frame's motion.
    pub fn contact_at(
        &self,
        collider: ColliderHandle,
        p: Vector,
        max_dist: Real,
        lag: Real,
    ) -> Option<PointContact> {
        let co = self.colliders.get(collider)?;
        let body = co.parent();
        // A shifted body: the point is taken back into the body's frame on rapier's path, and
        // the answer forward again.
        let moved = self.shift_of(body).and_then(|s| {
            let b = self.bodies.get(s.body)?;
            let com = b.mass_properties().world_com - b.linvel() * lag;
            Some((com, s.disp, Rotation::from_scaled_axis(s.rot)))
        });
        let q = match moved {
            Some((com, disp, turn)) => com + turn.inverse() * (p - disp - com),
            None => p,
        };
        let shift = if lag > 0.0 {
            self.velocity_at(body, q) * lag
        } else {
            Vector::ZERO
        };
        let sp = signed_distance(co.shape(), co.position(), q + shift, max_dist)?;
        let (point, normal) = match moved {
            Some((com, disp, turn)) => (
                com + disp + turn * (sp.point - shift - com),
                turn * sp.normal,
            ),
            None => (sp.point - shift, sp.normal),
        };
        Some(PointContact {
            collider,
            body,
            distance: sp.distance,
            normal,
            point,
            velocity: self.velocity_at(body, sp.point),
        })
    }

    /// The pose `collider` had `dt` seconds ago, extrapolated back from its parent body's
    /// current linear and angular velocity (rapier keeps no previous pose). Exact for a body that
    /// moved at constant velocity over `dt`; a body under gravity is off by `g dt^2 / 2` (1.4 mm
    /// at 1/60 s). Colliders without a parent, and fixed or sleeping bodies, did not move.
    /// `None` for a stale handle.
    pub fn previous_pose(&self, collider: ColliderHandle, dt: Real) -> Option<Pose> {
        let co = self.colliders.get(collider)?;
        let pose = *co.position();
        let Some(b) = co.parent().and_then(|h| self.bodies.get(h)) else {
            return Some(pose);
        };
        let moved = self.shift_of(co.parent());
        if moved.is_none() && (dt == 0.0 || b.is_fixed() || b.is_sleeping()) {
            return Some(pose);
        }
        let (v, w) = if dt == 0.0 || b.is_fixed() || b.is_sleeping() {
            (Vector::ZERO, Vector::ZERO)
        } else {
            (b.linvel(), b.angvel())
        };
        if moved.is_none() && v == Vector::ZERO && w == Vector::ZERO {
            return Some(pose);
        }
        // Rotate about the body's centre of mass by -w dt and move it back by v dt (then, for
        // a shifted body, on by its shift).
        let com = b.mass_properties().world_com;
        let (disp, turn) = moved.map_or((Vector::ZERO, Rotation::IDENTITY), |s| {
            (s.disp, Rotation::from_scaled_axis(s.rot))
        });
        let back = turn * Rotation::from_scaled_axis(-w * dt);
        let rotation = (back * pose.rotation).normalize();
        let translation = com - v * dt + disp + back * (pose.translation - com);
        Some(Pose::from_parts(translation, rotation))
    }

    /// A contact point `p` found against `body`'s collider in the pose of
    /// [`ColliderView::previous_pose`]`(_, lag)`, moved by the body's centre of mass's motion
    /// from that pose to rapier's current (end-of-frame) one: its lever arm about the current
    /// centre of mass, and the body's velocity there, are then the ones the contact had when
    /// it happened. (The lever arm is not turned with the body: the angular impulse `r x J`
    /// about the centre of mass does not depend on when it is booked.) The rewound point taken
    /// as it is would be off by the body's motion over `lag` (a ball rolling at 1 m/s: 17 mm at
    /// 1/60 s), and the torque of its support would spin the ball up. `p` itself for no body,
    /// a stale handle, and a fixed or sleeping body that was not shifted.
    pub fn point_at_frame_end(
        &self,
        body: Option<RigidBodyHandle>,
        p: Vector,
        lag: Real,
    ) -> Vector {
        let Some(b) = body.and_then(|h| self.bodies.get(h)) else {
            return p;
        };
        let moved = self.shift_of(body).map_or(Vector::ZERO, |s| s.disp);
        let still = lag == 0.0 || b.is_fixed() || b.is_sleeping();
        let v = if still { Vector::ZERO } else { b.linvel() };
        p + v * lag - moved
    }

    /// Continuous contact of a point that moved from `p0` to `p1` during `dt` seconds against
    /// `collider`, which moved meanwhile from [`ColliderView::previous_pose`]`(lag + dt)` to
    /// `previous_pose(lag)` (`lag = 0`: to its current pose; a substepping effect passes the
    /// lag of its substep as for [`ColliderView::contact_at`]).
    ///
    /// The point's path is taken relative to the collider (from `p0` in the old pose's frame to
    /// `p1` in the new one) and ray-cast against the shape. A hit is reported only when the point
    /// started outside and entered through the surface (`normal . path < 0`), so a point already
    /// inside, or leaving a triangle mesh through the back of a triangle (winding decides),
    /// gives `None`; so does a relative
    /// motion shorter than `min_motion` (m), which the discrete test of
    /// [`ColliderView::contact`] handles alone (pass the contact thickness: a point kept at least
    /// that far outside cannot cross the surface with a shorter move). Cost: one parry ray cast.
    pub fn swept_contact(
        &self,
        collider: ColliderHandle,
        p0: Vector,
        p1: Vector,
        dt: Real,
        lag: Real,
        min_motion: Real,
    ) -> Option<SweptContact> {
        let co = self.colliders.get(collider)?;
        let pose = self.previous_pose(collider, lag)?;
        let old = self.previous_pose(collider, lag + dt)?;
        let l0 = old.inverse_transform_point(p0);
        let l1 = pose.inverse_transform_point(p1);
        let dir = l1 - l0;
        if dir.length() <= min_motion.max(0.0) {
            return None;
        }
        let hit = co
            .shape()
            .cast_local_ray_and_get_normal(&Ray::new(l0, dir), 1.0, true)?;
        if hit.time_of_impact <= 0.0 || hit.normal.dot(dir) >= 0.0 {
            return None;
        }
        // parry turns a mesh triangle's normal toward the ray: use the triangle's own winding to
        // tell entering (through the front) from leaving (through the back).
        if let Some(tm) = co.shape().as_trimesh() {
            let front = tm
                .triangle(hit.subshape)
                .normal()
                .is_some_and(|n| n.dot(dir) < 0.0);
            if !front {
                return None;
            }
        }
        let point = pose.transform_point(l0 + dir * hit.time_of_impact);
        let body = co.parent();
        // The velocity field is rigid: the velocity at the rewound point is the current velocity
        // at the same material point, `lag` later.
        let now = co.position().transform_point(l0 + dir * hit.time_of_impact);
        Some(SweptContact {
            collider,
            body,
            toi: hit.time_of_impact,
            normal: pose.transform_vector(hit.normal).normalize_or(Vector::Y),
            point,
            velocity: self.velocity_at(body, now),
        })
    }

    /// The earliest [`ColliderView::swept_contact`] of the path `p0 -> p1` among `candidates`.
    pub fn earliest_swept_contact(
        &self,
        candidates: &[ColliderHandle],
        p0: Vector,
        p1: Vector,
        dt: Real,
        lag: Real,
        min_motion: Real,
    ) -> Option<SweptContact> {
        let mut best: Option<SweptContact> = None;
        for &h in candidates {
            if let Some(c) = self.swept_contact(h, p0, p1, dt, lag, min_motion) {
                if best.is_none_or(|b| c.toi < b.toi) {
                    best = Some(c);
                }
            }
        }
        best
    }

    /// [`ColliderView::candidates`] for swept queries: the colliders whose bounds over the last
    /// `dt` seconds (the union of their bounds at [`ColliderView::previous_pose`] and now) reach
    /// `aabb`. The broad phase only knows current bounds, so it is searched with `aabb` grown by
    /// `reach` (m): a collider that started farther than `reach` from `aabb` and crossed it
    /// entirely within `dt` is missed. A [scanning](ColliderView::scanning) view tests every
    /// collider instead. Sorted by handle.
    pub fn swept_candidates(
        &self,
        aabb: &Aabb,
        reach: Real,
        dt: Real,
        groups: InteractionGroups,
        out: &mut Vec<ColliderHandle>,
    ) {
        out.clear();
        let keep = |h: ColliderHandle, co: &Collider| {
            if !self.accepts(co, groups) {
                return false;
            }
            let mut swept = co.compute_aabb();
            if let Some(old) = self.previous_pose(h, dt) {
                swept.merge(&co.shape().compute_aabb(&old));
            }
            swept.intersects(aabb)
        };
        if self.scan {
            out.extend(
                self.colliders
                    .iter()
                    .filter(|(h, co)| keep(*h, co))
                    .map(|(h, _)| h),
            );
        } else {
            let qp = self.query_pipeline(QueryFilter::default());
            let wide = aabb.loosened(reach.max(0.0));
            out.extend(
                qp.intersect_aabb_conservative(wide)
                    .filter(|(h, co)| keep(*h, co))
                    .map(|(h, _)| h),
            );
        }
        out.sort_unstable_by_key(|h| h.into_raw_parts());
        out.dedup();
    }

    /// The bounds of each of `candidates` over the time from `back` seconds before its current
    /// pose to now (the union of its bounds at [`ColliderView::previous_pose`]`(back)` and now),
    /// grown by `margin` (m), in the order of `candidates`. A cheap pre-test for many point
    /// queries: a point outside all of them is farther than `margin` from every candidate at
    /// any time of that interval (for motions that stay within the two poses' bounds).
    pub fn candidate_bounds(
        &self,
        candidates: &[ColliderHandle],
        back: Real,
        margin: Real,
        out: &mut Vec<Aabb>,
    ) {
        out.clear();
        for &h in candidates {
            let Some(co) = self.colliders.get(h) else {
                out.push(Aabb::new_invalid());
                continue;
            };
            let mut b = match self.shift_of(co.parent()) {
                Some(_) => self
                    .previous_pose(h, 0.0)
                    .map_or_else(|| co.compute_aabb(), |p| co.shape().compute_aabb(&p)),
                None => co.compute_aabb(),
            };
            if back > 0.0 {
                if let Some(old) = self.previous_pose(h, back) {
                    b.merge(&co.shape().compute_aabb(&old));
                }
            }
            out.push(b.loosened(margin.max(0.0)));
        }
    }

    /// The deepest contact of `p` among `candidates` (smallest signed distance), if any is within
    /// `max_dist`.
    pub fn deepest_contact(
        &self,
        candidates: &[ColliderHandle],
        p: Vector,
        max_dist: Real,
    ) -> Option<PointContact> {
        self.deepest_contact_at(candidates, p, max_dist, 0.0)
    }

    /// [`ColliderView::deepest_contact`] against the colliders `lag` seconds before their current
    /// poses (see [`ColliderView::contact_at`]).
    pub fn deepest_contact_at(
        &self,
        candidates: &[ColliderHandle],
        p: Vector,
        max_dist: Real,
        lag: Real,
    ) -> Option<PointContact> {
        let mut best: Option<PointContact> = None;
        for &h in candidates {
            if let Some(c) = self.contact_at(h, p, max_dist, lag) {
                if best.is_none_or(|b| c.distance < b.distance) {
                    best = Some(c);
                }
            }
        }
        best
    }

    /// Velocity of `body`'s material at world point `p` (zero for `None` or a stale handle).
    pub fn velocity_at(&self, body: Option<RigidBodyHandle>, p: Vector) -> Vector {
        body.and_then(|b| self.bodies.get(b))
            .map_or(Vector::ZERO, |b| b.velocity_at_point(p))
    }

    /// The contacts rapier's solver saw at its last step between `body`'s colliders and other
    /// bodies' colliders (sensors left out): the solver contacts of their manifolds whose
    /// surfaces are at most `max_gap` m apart, into `out` (cleared first), each with its world
    /// point, its normal (from the other body into `body`), its friction, the speed at which it
    /// slides and the other body.
    pub(crate) fn solver_contacts_of(
        &self,
        body: RigidBodyHandle,
        max_gap: Real,
        out: &mut Vec<SolverContactPoint>,
    ) {
        out.clear();
        let Some(b) = self.bodies.get(body) else {
            return;
        };
        for &ch in b.colliders() {
            for pair in self.narrow_phase.contact_pairs_with(ch) {
                let other = if pair.collider1 == ch {
                    pair.collider2
                } else {
                    pair.collider1
                };
                let Some(oc) = self.colliders.get(other) else {
                    continue;
                };
                if oc.parent() == Some(body) || oc.is_sensor() {
                    continue;
                }
                // The manifold's normal points from collider 1 into collider 2: turned to point
                // from the other body into this one.
                let sign = if pair.collider2 == ch { 1.0 } else { -1.0 };
                for m in pair.solver_manifolds() {
                    let n = m.data.normal * sign;
                    for sc in &m.data.solver_contacts {
                        if sc.dist > max_gap {
                            continue;
                        }
                        let (p1, p2) = m.data.solver_contact_world_points(sc, self.bodies);
                        let point = (p1 + p2) * 0.5;
                        let rel = self.velocity_at(Some(body), point)
                            - self.velocity_at(oc.parent(), point);
                        out.push(SolverContactPoint {
                            point,
                            normal: n,
                            friction: m.data.friction,
                            slip: (rel - n * rel.dot(n)).length(),
                            other: oc.parent(),
                        });
                    }
                }
            }
        }
    }

    /// Whether `body` rests, through rapier's solver contacts of its last step (surfaces at
    /// most `max_gap` m apart), on a body that is not dynamic (or a collider without a body),
    /// directly or through at most `hops` dynamic bodies, `from` left out of the chain.
    pub(crate) fn rests_on_fixed(
        &self,
        body: RigidBodyHandle,
        from: RigidBodyHandle,
        max_gap: Real,
        hops: usize,
    ) -> bool {
        let Some(b) = self.bodies.get(body) else {
            return false;
        };
        if !b.is_dynamic() {
            return true;
        }
        if hops == 0 {
            return false;
        }
        let mut points = Vec::new();
        self.solver_contacts_of(body, max_gap, &mut points);
        if points.iter().any(|c| c.other.is_none()) {
            return true;
        }
        // Each body under it once.
        let mut others: Vec<RigidBodyHandle> = points.iter().filter_map(|c| c.other).collect();
        others.sort_unstable_by_key(|h| h.into_raw_parts());
        others.dedup();
        others
            .into_iter()
            .filter(|&o| o != from && o != body)
            .any(|o| self.rests_on_fixed(o, body, max_gap, hops - 1))
    }

    /// Whether `body` reacts to impulses (dynamic, and not a rapier soft-body frame).
    pub fn is_reactive(&self, body: Option<RigidBodyHandle>) -> bool {
        body.and_then(|b| self.bodies.get(b))
            .is_some_and(|b| b.is_dynamic() && !b.is_soft_frame())
    }

    /// First hit of `ray` (direction need not be unit; `max_toi` in units of its length) on
    /// `collider`: the time of impact, or `None`. `solid = true` reports 0 from inside.
    pub fn cast_ray(
        &self,
        collider: ColliderHandle,
        ray: &Ray,
        max_toi: Real,
        solid: bool,
    ) -> Option<Real> {
        let co = self.colliders.get(collider)?;
        co.shape().cast_ray(co.position(), ray, max_toi, solid)
    }
}

/// The bounding box of `points`, grown by `margin` on every side. `None` for an empty slice.
pub fn points_aabb(points: &[Vector], margin: Real) -> Option<Aabb> {
    let first = *points.first()?;
    let (mut lo, mut hi) = (first, first);
    for &p in points {
        lo = lo.min(p);
        hi = hi.max(p);
    }
    Some(Aabb::new(
        lo - Vector::splat(margin),
        hi + Vector::splat(margin),
    ))
}
