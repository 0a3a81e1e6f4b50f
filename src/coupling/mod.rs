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

mod mass_split;
mod particles;

pub(crate) use mass_split::MassSplit;

pub use particles::{
    particle_candidates, resolve_particle_contacts, resolve_particle_contacts_at,
    resolve_particle_contacts_swept, ContactParameters, ContactStats,
};
