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

mod mass_split;
mod particles;
mod surfaces;

pub(crate) use mass_split::MassSplit;

pub use particles::{
    particle_candidates, resolve_particle_contacts, resolve_particle_contacts_at,
    resolve_particle_contacts_swept, ContactParameters, ContactStats,
};
pub use surfaces::{
    resolve_surface_contacts, SurfaceContactParameters, SurfaceContactStats, SurfaceMut,
};
