//! # pliant: deformables and water for rapier3d
//!
//! pliant adds solvers that rapier does not have, as *effects* stepped beside rapier's own
//! `PhysicsPipeline`, coupled two-way with rapier's rigid bodies: rapier's bodies push pliant's
//! bodies, and are pushed back with equal and opposite impulses. rapier stays the rigid-body
//! engine; parry (through rapier) answers every geometric question.
//!
//! | effect | module | feature | method |
//! |---|---|---|---|
//! | impulse-method rigid body | [`rigid::ImpulseBody`] | always on | one averaged contact impulse per collider, Coulomb on impulses |
//! | shape-matching body | [`rigid::ShapeMatchBody`] | `shape-matching` | Müller et al. 2005, rigid or volume-preserving deformable |
//! | cloth | [`cloth::Cloth`] | `cloth` | implicit mass-spring (Jacobi-Newton, Chebyshev acceleration) or PBD with strain limiting; swept vertex contacts, pins on rapier bodies |
//! | FEM soft body | [`fem::FemBody`] | `fem` | explicit tet FEM: Green StVK, SVD StVK / Neo-Hookean / corotated with inversion handling; surface contacts hold rapier bodies; TetGen and Gmsh loaders, tetrahedralisation |
//! | shallow water | [`water::ShallowWater`] | `water` | height field, virtual heights by CG, Archimedes buoyancy on rapier bodies |
//! | your own effect | [`Effect`] | always on | implement the trait |
//!
//! Feature `parallel` (default) runs effect loops on rayon and turns on `rapier3d/parallel`.
//! Every solver is its own feature, so unused solvers do not compile; an effect that is not
//! inserted costs nothing, and a [`World`] without effects is rapier's `PhysicsWorld::step`.
//!
//! ## Quick start
//!
//! ```
//! use pliant::mesh::TriMesh;
//! use pliant::prelude::*;
//! use pliant::rigid::ImpulseBody;
//!
//! let mut world = World::new(); // rapier's PhysicsWorld inside, public: world.physics
//! world.physics.insert(
//!     RigidBodyBuilder::fixed(),
//!     ColliderBuilder::cuboid(10.0, 0.5, 10.0).translation(Vector::new(0.0, -0.5, 0.0)),
//! );
//! let body = ImpulseBody::builder(TriMesh::cuboid(Vector::splat(0.25))?)
//!     .density(500.0)
//!     .pose(Pose::from_translation(Vector::new(0.0, 2.0, 0.0)))
//!     .build()?;
//! let handle = world.effects.insert(body); // a typed handle: world.effects[handle] is an ImpulseBody
//! for _ in 0..120 {
//!     world.step();
//! }
//! let rest = world.effects[handle].state().center_of_mass;
//! assert!((rest.y - 0.25).abs() < 0.01); // resting on the ground
//! println!("stage timings: {:?}", world.timings());
//! # Ok::<(), pliant::PliantError>(())
//! ```
//!
//! ## The coupling contract
//!
//! Stage 1 (before rapier's step) effects push forces, stage 2 is rapier's step, stage 3 (after
//! it) effects advance against the new collider poses and push contact reactions as impulses.
//! The full contract, with the one-frame lag it implies, is in the docs of [`World::step`]. Users
//! with their own rapier loop call [`EffectSet::before_rigid`] and [`EffectSet::after_rigid`]
//! around their own `PhysicsPipeline::step` (see [`RapierView`]).
//!
//! ## The same word for the same thing
//!
//! Every effect's public API uses these names (rapier's where rapier has one):
//!
//! | thing | name |
//! |---|---|
//! | build one | `X::builder(..) -> XBuilder`, `.pose(Pose)`, `.parameters(XParameters)`, `.build() -> Result<X>` |
//! | initial velocity | `.linvel(Vector)` (m/s), `.angvel(Vector)` (rad/s) on the builder |
//! | vertex masses | `.mass(`[`mesh::Mass`]`)` on the builder, or `.density(..)` (kg/m³; kg/m² for cloth), `.total_mass(kg)`, `.vertex_mass(kg)`, `.masses(Vec)` |
//! | mass read back | `mass()` (kg, total), `masses()` (kg per vertex), `inverse_masses()` |
//! | per-vertex state | `positions()`, `velocities()` and their `_mut` versions (m, m/s, world frame) |
//! | a rigid body's state | `center_of_mass()`, `rotation()`, `linvel()`, `angvel()` |
//! | the knobs | `pub params: XParameters`, with `XParameters::validate()`; checked at build and before every step (a bad value set between steps stops the effect with the reason) |
//! | what the last step measured | `report() -> &XReport` ([`cloth::ClothReport`], [`fem::FemReport`], [`water::WaterReport`], [`rigid::RigidReport`]), and [`Effect::diagnostics`] built from it |
//! | alive or not | `health()` ([`Health`]), `steps()` (frames stepped); a stop rolls the state back to the last finite one ([`world::Lifecycle`]) |
//! | contact knobs | `params.contact: `[`coupling::ContactParameters`] (material, thickness, resting speed), validated by [`coupling::ContactParameters::validate`] |
//!
//! ## Modules
//!
//! - [`world`]: the pipeline ([`World`], [`EffectSet`], [`Effect`], [`StepContext`]), the
//!   lifecycle every effect shares ([`world::Lifecycle`]).
//! - [`collision`]: the geometry layer: signed distance, normals and velocities on rapier's
//!   colliders, and the contact response kernel. It answers questions and pushes nothing.
//! - [`coupling`]: contacts between pliant's bodies and rapier's colliders, resolved with equal
//!   and opposite impulses in the ledger (the shared particle-contact routine).
//! - [`mesh`]: triangle meshes, generators, OBJ, exact mass properties, the vertex-mass
//!   specification [`mesh::Mass`] and [`mesh::FrameMesh`], the form effects hand out their
//!   surfaces in.
//! - [`rigid`]: the impulse-method and shape-matching bodies.
//! - [`cloth`]: the cloth effect, its solvers, kernels and the f64 reference solve.
//! - [`fem`]: tetrahedral FEM soft bodies, their materials and tet meshes.
//! - [`water`]: the shallow-water height field and its two-way coupling with rapier's bodies.
//! - [`export`]: mesh sequences (OBJ/PLY per frame), a headless software preview, PNG and GIF.
//! - [`math`]: glam/nalgebra glue, SVD with rotation factors, proper polar decomposition.
//! - [`validate`]: the checks every builder shares, and their documented caps (substeps,
//!   iterations, wave steps, body sizes).
//!
//! ## Errors and numerical trouble
//!
//! Builders validate their input and return a [`PliantError`] naming the offending element (the
//! shared checks and caps are in [`validate`]). At
//! run time an effect whose state turns non-finite stops ([`Health::Stopped`]), reports it in
//! its [`Diagnostics`], and no longer touches rapier; the ledger refuses non-finite impulses
//! and forces, so nothing non-finite reaches rapier. A zero time step is a no-op.

#![warn(missing_docs)]

#[cfg(feature = "cloth")]
pub mod cloth;
pub mod collision;
pub mod coupling;
pub mod error;
#[cfg(feature = "export")]
pub mod export;
#[cfg(feature = "fem")]
pub mod fem;
pub mod math;
pub mod mesh;
mod par;
pub mod rigid;
pub mod validate;
#[cfg(feature = "water")]
pub mod water;
pub mod world;

pub use error::{PliantError, Result};
pub use world::{
    Diagnostics, Effect, EffectHandle, EffectId, EffectSet, EffectTiming, Health, Measure,
    RapierView, Stage, StepContext, StepTimings, World,
};

/// The names most scenes need: pliant's pipeline and rapier's builders and math.
pub mod prelude {
    #[cfg(feature = "cloth")]
    pub use crate::cloth::{Cloth, ClothBuilder, ClothParameters, ClothSolver};
    pub use crate::collision::{ColliderView, ContactMaterial, PointContact};
    #[cfg(feature = "fem")]
    pub use crate::fem::{FemBody, FemParameters, Material, Model, TetMesh};
    #[cfg(feature = "water")]
    pub use crate::water::{ShallowWater, ShallowWaterParameters};
    pub use crate::world::{
        Diagnostics, Effect, EffectHandle, EffectSet, Health, RapierView, Sleep, StepContext, World,
    };
    pub use rapier3d::math::{Pose, Real, Rotation, Vector};
    pub use rapier3d::prelude::{
        ColliderBuilder, ColliderHandle, InteractionGroups, RigidBodyBuilder, RigidBodyHandle,
    };
}
