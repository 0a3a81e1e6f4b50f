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

pub mod particles;
pub mod response;
pub mod sdf;

use rapier3d::dynamics::{RigidBodyHandle, RigidBodySet};
use rapier3d::geometry::{
    BroadPhaseBvh, Collider, ColliderHandle, ColliderSet, InteractionGroups, NarrowPhase,
};
use rapier3d::parry::bounding_volume::{Aabb, BoundingVolume};
use rapier3d::parry::query::Ray;
use rapier3d::pipeline::{QueryFilter, QueryPipeline};

use crate::math::{Real, Vector};
pub use particles::{
    particle_candidates, resolve_particle_contacts, resolve_particle_contacts_at,
    ParticleContactParameters, ParticleContactStats,
};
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
        }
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
        let shift = if lag > 0.0 {
            self.velocity_at(body, p) * lag
        } else {
            Vector::ZERO
        };
        let sp = signed_distance(co.shape(), co.position(), p + shift, max_dist)?;
        Some(PointContact {
            collider,
            body,
            distance: sp.distance,
            normal: sp.normal,
            point: sp.point - shift,
            velocity: self.velocity_at(body, sp.point),
        })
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
