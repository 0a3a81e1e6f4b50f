//! The coupling layer: contacts between pliant's bodies and rapier's colliders, resolved with
//! equal and opposite impulses.
//!
//! It sits above the pipeline and beside the effects: it asks the geometry layer
//! ([`crate::collision`], which answers questions and pushes nothing) where the colliders are,
//! moves the effect's particles out of them, and queues the reactions on rapier's bodies in the
//! [`StepContext`](crate::StepContext)'s ledger. Effects call it; they never import each other.
//!
//! - [`ContactParameters`]: how an effect's particles touch colliders (material, thickness,
//!   resting threshold), validated in one place ([`ContactParameters::validate`]).
//! - [`particle_candidates`]: the colliders an effect's particles can reach this step (one
//!   broad-phase query per effect and step).
//! - [`resolve_particle_contacts`] and its variants at a substep's time and swept along each
//!   particle's motion.
//!
//! # FEM soft bodies and rapier bodies: co-integration
//!
//! A [`FemBody`](crate::fem::FemBody) (with the default
//! [`SurfaceCoupling`](crate::fem::SurfaceCoupling)) integrates the motion of every dynamic
//! rapier body it touches inside its own substeps, instead of leaving it on the path rapier's
//! step gave it:
//!
//! - **When the contact is computed.** Every substep, between the body's boundary triangles and
//!   the dynamic collider at that substep's time: rapier's pose rewound along the body's
//!   velocity, *plus* the displacement and rotation the contacts of the earlier substeps of this
//!   frame gave it (a "shadow" of the body, moving with its updated velocity).
//! - **How.** A velocity pass (projected Gauss–Seidel on the accumulated normal impulse, `>= 0`,
//!   and Coulomb friction, with the triangle's inverse mass and the body's inverse mass matrix),
//!   then a position pass that removes the penetration below the contact thickness by moving
//!   the triangle's vertices and the body's shadow apart in proportion to their inverse masses
//!   (no velocity change, no momentum).
//! - **When each side feels it.** The soft vertices at once, in the substep. The rapier body
//!   through the ledger at the end of the stage: the impulses (its velocity) and the
//!   displacement its shadow has beyond rapier's path
//!   ([`StepContext::displace_body`](crate::StepContext::displace_body)), so it ends the frame
//!   where the substepped motion has it, not one frame late.
//! - **Why it rests.** A resting body is caught within the substep its gravity-driven path
//!   reaches the contact thickness, and stays there: its end-of-frame position no longer sinks
//!   by the frame's `g dt²` nor bounces on a lagged correction (box on a 500 kPa block,
//!   box : block 1 : 1 and 0.1 : 1: < 0.1 mm of jitter). Its velocity after the stage holds the
//!   support rapier's next gravity step uses up.
//! - **Why it adds no energy and keeps momentum.** Every impulse is applied equal and opposite
//!   to the triangle's vertices and the body; the position pass and the displacement exchange
//!   no momentum and only remove penetration. Damping acts on deformation only
//!   ([`FemParameters::damping`](crate::fem::FemParameters::damping)). Measured (tests/coupling):
//!   a box pushed into a free block at 1 m/s, gravity off, never has more kinetic plus elastic
//!   energy than at the start; the pair's momentum drifts 2.5e-6 to 6.4e-6 relative in 1 s
//!   (f32 rounding).
//! - **Limits.** Vertices do not test dynamic colliders (the triangles do); a body touched by
//!   two FEM bodies gets each one's displacement; rapier's own contacts between bodies stacked
//!   on the FEM body still see the support one frame late (a stack of three topples); a sharp
//!   heavy box (load above about 0.2 E) crushes the corner elements of a coarse mesh.

//! # Rigid bodies: ImpulseBody and ShapeMatchBody
//!
//! pliant's rigid bodies ([`ImpulseBody`](crate::rigid::ImpulseBody),
//! [`ShapeMatchBody`](crate::rigid::ShapeMatchBody)) keep **persistent contacts**: one per body
//! point (mesh vertex or particle) inside a collider, keyed by `(point, collider)`, with the
//! accumulated impulse `lambda` (normal and friction) it carried in the last substep.
//!
//! - **How the force is computed.** Each substep, the contacts are solved together by projected
//!   Gauss-Seidel on velocities (up to `contact_iterations` passes, fewer once no impulse
//!   changes by more than 1e-4 of the largest: a warm-started resting body takes one or two,
//!   an impact all of them): the normal impulse is kept `>= 0`
//!   and brings the approach speed to the restitution target (0 below the resting threshold),
//!   the friction impulse stays inside Coulomb's cone `|lambda_t| <= mu lambda_n` on the
//!   accumulated impulse. It starts from the kept impulses (warm start), and each pass may lower
//!   an impulse as well as raise it. A dynamic rapier body's own response (its `M^-1` and
//!   `I^-1` at the contact point) is part of the solve, so an impact shares momentum the way a
//!   two-body collision does. A position pass then pushes the depth beyond the slop out of the
//!   colliders (pliant's body moves; rapier's bodies are not moved).
//! - **When each side feels it.** The pliant body gets every impulse in its own substeps
//!   (stage 3). A dynamic rapier body gets, in stage 1, the reaction of the last substep's
//!   contacts as a *force* (`-lambda / dt_sub` at the contact point) for rapier's step, so
//!   rapier's solver carries the pliant body's weight down to what the rapier body rests on
//!   within that same step, instead of integrating gravity into it first and being pushed back a
//!   frame later. In stage 3 the solve treats that force as paid: the rapier body gets
//!   `-(lambda - p)` as an impulse per contact and substep (`p`: the force's share of the
//!   substep), and `+p` back for a contact that has gone.
//! - **Why it balances and rests.** The pliant body receives `sum lambda`, the rapier body
//!   `-F dt - sum (lambda - p) = -sum lambda`: momentum balances exactly (to f32 rounding: 1e-9
//!   to 1e-6 relative across a collision, gravity off). In resting contact `lambda` equals the
//!   force already paid, the stage-3 impulse is zero and nothing is lagged; a contact that
//!   separates takes its support back in the same frame. Friction solved per contact brings the
//!   tangential velocity to zero at every contact of a resting body, so it does not creep (the
//!   old averaged single contact point crept 11 to 73 mm in 2 s on 10 to 25 degree ramps).
//! - **Energy.** Impacts are solved with the restitution target and the two bodies' masses, so a
//!   collision (gravity off) loses energy as a two-body collision with that restitution does;
//!   the support force is the last substep's impulse, which is small right after an impact (the
//!   impact is taken in its first substep).
//! - **Known limit.** The pliant body's inertia is invisible to rapier's step: its support is
//!   one frame old. A heavy body of large tilt inertia on a light rapier box that itself rests on
//!   another light box can excite the top box's tilt and walk off (the shape-matching cube, its
//!   mass at the corners, at 5 : 1 on a stack of two; an impulse body with the same inertia too).
//!   A solid impulse-body cube holds there (11 mm of drift in 5 s).
//!
//! # Cloth
//!
//! A [`Cloth`](crate::cloth::Cloth) meets rapier's colliders in [`Stage::AfterRigid`](crate::Stage),
//! at each substep, in three layers (see the [cloth module](crate::cloth) for the details):
//!
//! 1. *Clamps inside the solve*: vertices within twice the thickness of a collider are held on
//!    its tangent plane; against a dynamic body each carries its share of the body's effective
//!    mass (mass splitting), and the clamp's multiplier goes to the body as an impulse, so a
//!    heavy body on a light cloth is carried by the springs' tension.
//! 2. *Vertex contacts after the solve*: [`resolve_particle_contacts_swept`] keeps every vertex
//!    the thickness outside every collider, swept along its motion, with mass-split reactions.
//! 3. *Triangle contacts* (on by default,
//!    [`ClothParameters::triangle_contacts`](crate::cloth::ClothParameters::triangle_contacts)):
//!    parry's contact query between each nearby cloth triangle and the collider's shape (any
//!    rapier shape). The triangle moves out of the shape by the overlap (vertices by
//!    barycentric weights); the body's share of that overlap (by inverse masses) becomes an
//!    impulse on the vertices and, opposite, on a dynamic body; an inelastic impulse with
//!    Coulomb friction removes the approach, the body receiving exactly the momentum the
//!    vertices received. Each contact's overlap is re-evaluated after the earlier ones of the
//!    pass (shared vertices, impulses already queued on a dynamic body), so nothing is pushed
//!    twice: that is what keeps a light body in a pocket of many triangles from being thrown
//!    out.
//!
//! Every reaction reaches rapier through the ledger after rapier's step, so a body feels the
//! cloth one frame late (the lag of [`World::step`](crate::World::step)'s contract, unchanged).
//! How long a cloth keeps bouncing under a body is set by
//! [`ClothParameters::spring_damping`](crate::cloth::ClothParameters::spring_damping) (implicit
//! solver: it damps the springs' stretching rate, not the motion) and
//! [`ClothParameters::linear_damping`](crate::cloth::ClothParameters::linear_damping) (both
//! solvers: it damps absolute velocities, so it also slows free flight, about 3 m/s per second
//! at 10 m/s with its default 0.303 /s).
//!
//! # Effects against effects
//!
//! Effects meet each other through the surfaces they publish ([`Effect::surface`](crate::Effect::surface):
//! cloth, FEM bodies' boundaries, shape-matching bodies' particles), never through each other's
//! types. When two published surfaces' bounding boxes, grown by how far their vertices can go
//! in the frame, overlap (or a cloth asks for self-collision), the pipeline cuts stage 3 into
//! slices: at least as many as the most substeps of those effects, more when vertices move
//! farther than half their contact distance per slice (up to
//! [`SurfaceContactParameters::max_slices`]). Each effect advances the substeps of a slice
//! ([`Effect::after_rigid_slice`](crate::Effect::after_rigid_slice); a cloth of fewer substeps
//! takes one per slice), then [`resolve_surface_contacts`] resolves vertex–triangle contacts
//! between them with equal and opposite impulses, in a fixed order, so a stack of soft bodies is
//! held within the frame and runs are bitwise the same for any thread count. A scene whose
//! surfaces stay apart pays one pass over their vertices per frame (the bounding boxes); an
//! effect that publishes nothing pays nothing.

mod mass_split;
mod particles;
pub(crate) mod rigid;
mod surface_grid;
mod surfaces;

pub(crate) use mass_split::MassSplit;

pub use particles::{
    particle_candidates, resolve_particle_contacts, resolve_particle_contacts_at,
    resolve_particle_contacts_swept, ContactParameters, ContactStats,
};
pub use surfaces::{
    resolve_surface_contacts, SurfaceContactParameters, SurfaceContactStats, SurfaceMut,
};
