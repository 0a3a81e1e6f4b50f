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

mod mass_split;
mod particles;
pub(crate) mod rigid;

pub(crate) use mass_split::MassSplit;

pub use particles::{
    particle_candidates, resolve_particle_contacts, resolve_particle_contacts_at,
    resolve_particle_contacts_swept, ContactParameters, ContactStats,
};
