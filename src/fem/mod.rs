//! Tetrahedral finite-element soft bodies (feature `fem`): [`FemBody`].
//!
//! # The method
//!
//! A body is a [`TetMesh`] with lumped vertex masses. Per substep of `dt = frame_dt / substeps`:
//!
//! 1. elastic forces: per tet `F = D_s D_m⁻¹`, the material's first Piola stress `P(F)`,
//!    `[f1 f2 f3] = -V P D_m⁻ᵀ`, `f0 = -(f1 + f2 + f3)` ([`kernel`]); each vertex then sums over
//!    its incident tets (a gather through precomputed incidence lists, so the result is the same
//!    for any thread count);
//! 2. Laplacian velocity smoothing with blend `beta` ([`Smoothing`]);
//! 3. symplectic Euler: `v = (v + dt (f / m + g)) / (1 + dt c)`, `x += dt v`; by default
//!    ([`FemParameters::rigid_frame`]) the damping `c` and the smoothing act on the velocities
//!    relative to the body's mean velocity, with the strain-rate damping of
//!    [`FemParameters::strain_damping`] (a Kelvin–Voigt viscous stress, limited per vertex so
//!    it is stable at any substep), and the body's linear and angular momentum are then reset
//!    to their values at the substep's start plus gravity's (summed in f64);
//! 4. contacts of the vertices with every rapier collider through the shared
//!    [`crate::coupling::resolve_particle_contacts`] (projection to a thickness, restitution,
//!    Coulomb friction, reactions on dynamic bodies with mass splitting);
//! 5. contacts of the boundary triangles with dynamic rapier bodies ([`surface`]): rigid bodies
//!    rest on the soft surface, whatever the element size.
//!
//! # Materials ([`material`])
//!
//! StVK in the Green-strain form (the classic, no decomposition) and, in principal stretches
//! (`F = U diag(s) Vᵀ` with proper rotations, [`crate::math::rotation_svd`]), StVK,
//! Neo-Hookean and fixed corotated, with Irving et al.'s clamp for inverted elements. Given as
//! `(E, nu)` ([`Material::from_young_poisson`]) or `(lambda, mu)` ([`Material::from_lame`]).
//!
//! # Stability
//!
//! Explicit integration is stable only below a substep of roughly the smallest tet height over
//! the P-wave speed ([`FemBody::stable_dt_estimate`]). Above it the energy grows exponentially:
//! the body detects this ([`FemParameters::instability_ratio`]), restores its last finite state
//! and stops ([`crate::Health::Stopped`] with the measured numbers); nothing non-finite reaches
//! rapier. The parameters are validated at every step as at build time: a value set out of range
//! between steps stops the body the same way, with the reason `bad parameters: ...`. Each step
//! leaves a [`FemReport`] ([`FemBody::report`]: energies, volume, inverted tets, contacts).
//!
//! # Rigid bodies on a soft body
//!
//! A rapier body is pushed by the soft boundary triangles it touches ([`surface`]). With the
//! default [`SurfaceCoupling::co_integrate`] the body's motion is integrated inside the
//! substeps and its end-of-frame displacement is queued with the impulses (the design, and why
//! it rests and adds no energy, is in [`crate::coupling`]); vertices then test only the
//! colliders that are not dynamic bodies. [`FemParameters::classic`] keeps the staggered
//! coupling of before (the body follows rapier's path, vertices inside it pushed out by the
//! shared particle routine, a gentle velocity bias). Both push equal and opposite impulses.
//!
//! # Limitations
//!
//! - Explicit integration: the substep must stay below the stability limit, which shrinks with
//!   the element size and grows with the stiffness (see *Stability*).
//! - With [`FemParameters::rigid_frame`] off (the classic scenes), Laplacian smoothing and
//!   damping are drag: they do not conserve momentum, and the smoothing damps rotation as well
//!   as deformation. On (the default) they damp deformation only.
//! - No self-collision; no collision between two soft bodies.
//! - Mesh files are read as tets only (TetGen `.node`/`.ele`, Gmsh 4.1 `.msh`); Gmsh node tags
//!   that are not sparse are taken in file order (what `mshio` gives).

pub mod kernel;
pub mod material;
pub mod surface;

mod body;
mod builder;
mod contacts;
mod generators;
mod io;
mod momenta;
mod params;
mod rest;
mod skin;
mod stability;
mod step;
mod viscosity;

mod tet_mesh;
mod tetrahedralize;

pub use body::{FemBody, FemReport};
pub use builder::{FemBuilder, DEFAULT_DENSITY};
pub use kernel::TetRest;
pub use material::{Material, Model, DEFAULT_INVERSION_THRESHOLD};
pub use params::{FemParameters, Smoothing};
pub use skin::{FemSurface, Skin};
pub use surface::SurfaceCoupling;
pub use tet_mesh::{TetMesh, DEGENERATE_VOLUME_RATIO, TET_FACES};
pub use tetrahedralize::MAX_TETRAHEDRALIZE_CELLS;

#[cfg(test)]
mod tests;
