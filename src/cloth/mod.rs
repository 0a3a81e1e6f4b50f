//! Cloth: an implicit mass-spring solver with Chebyshev acceleration and a position-based solver
//! with strain limiting, coupled two-way with rapier.
//!
//! A [`Cloth`] is a triangle mesh whose unique edges are springs (optionally plus bending
//! springs across shared edges). It is an [`Effect`](crate::Effect): it advances in
//! [`Stage::AfterRigid`](crate::Stage), against the collider poses rapier just computed.
//!
//! # Per frame
//!
//! For each of [`ClothParameters::substeps`] substeps of `h = dt / substeps`:
//!
//! 1. Pinned vertices move to their targets (fixed points, or anchors on rapier bodies,
//!    interpolated between the body's previous and current pose).
//! 2. The solver ([`ClothSolver`]):
//!    - **Implicit**: `v *= 1/(1 + h c)` (air drag, off by default), `x~ = x + h v`, then minimise
//!      `F(x) = 1/(2h^2) |x - x~|_M^2 + sum_e k/2 (|x_i - x_j| - L_e)^2 - x.Mg`
//!      by `iterations` Jacobi-Newton steps `x <- x - D^-1 g` with a diagonal Hessian `D`
//!      ([`DiagonalHessian`]), optionally Chebyshev-accelerated ([`Chebyshev`]):
//!      `x^(k+1) = omega_k (x^k - D^-1 g^k) + (1 - omega_k) x^(k-1)`, with `omega_k` carried
//!      across iterations, a delay of plain iterations before it starts, and a restart (back to
//!      plain iterations) whenever the residual grows.
//!    - **Pbd**: `v += h g`, air drag, `x += h v`, then `iterations` Jacobi passes that move
//!      every free vertex to `(alpha x_i + sum of its edges' targets) / (alpha + n_i)`, each
//!      edge outside its strain limits asking for the nearest limit length (mass-weighted, so a
//!      pinned end does not move); by default ([`ClothParameters::pbd_balanced`]) each edge's
//!      correction is weighted `1 / (alpha + max(n_i, n_j))` at both ends instead, so every
//!      pass conserves linear momentum.
//!    - With [`ClothParameters::max_stiffness_ratio`] (opt-in) the substep is split into
//!      solver steps (this item, 1 and the reactions of 3 each time) until the stiffness
//!      ratio `4 k h^2 / m` of a step is small enough for the iterations to converge; the
//!      vertex and triangle contacts run once per substep.
//!    - Then, for both, the strain limit ([`ClothParameters::stretch_limit`], default 10 %):
//!      tethers hold every free vertex within `1 + s` of its rest distance to its nearest fixed
//!      pins, and (implicit) Gauss–Seidel passes shorten springs stretched beyond `1 + s`. An
//!      implicit cloth that nothing holds gets the exact momentum of free flight
//!      ([`ClothParameters::exact_free_flight`]: the iterate's mass-weighted mean displacement
//!      set to `h^2 g`).
//! 3. `v = (x - x_start) / h`; PBD then applies the spring damping
//!    ([`ClothParameters::spring_damping`]) as one pass of equal and opposite impulses along
//!    the springs (the implicit solver has it inside the solve).
//! 4. Pins on dynamic bodies push the impulse that held their vertex onto the body.
//! 5. Contacts, in two parts, both through the collision layer:
//!    - *inside the solve*: vertices that start the substep within twice the contact thickness
//!      of a collider are held on its tangent plane at the thickness (a *clamp*). Against a
//!      fixed or kinematic collider the clamp is hard (a projection each iteration); against a
//!      dynamic rapier body it is soft: below the plane the vertex carries its share of the
//!      body's effective mass (the body's mass split among the vertices touching it), so the
//!      solve moves vertex and body share together, and the momentum the share received goes
//!      to the body as an impulse. A heavy box on a light cloth is carried by the springs'
//!      tension this way, and a light body is never kicked harder than its share allows,
//!      which keeps the one-frame lag of the coupling stable. Coulomb friction bounded by the
//!      clamp's impulse slows the sliding.
//!    - *after the solve*: [`resolve_particle_contacts_swept`](crate::coupling::resolve_particle_contacts_swept)
//!      keeps every vertex `thickness` outside every collider (swept, see below), with
//!      restitution and friction relative to the collider's velocity and mass-split reactions
//!      on dynamic bodies: new contacts, fast ones, and whatever the solve left inside.
//!
//!    - *triangle contacts* ([`ClothParameters::triangle_contacts`], on by default): every
//!      triangle near a collider is kept
//!      `thickness` from the collider's shape (parry's triangle–shape contact), by barycentric
//!      weights, with the opposite impulse on a dynamic body.
//!
//!    - *self-collision* ([`ClothParameters::self_collision`], off by default): last in the
//!      contact substep, the motion from where the last such pass left the cloth to the
//!      substep's end is made free of self-intersection (proximity impulses, continuous
//!      collisions, rigid impact zones; see the parameter's docs).
//!
//!    Colliders are met where they were at the end of each substep (rewound from rapier's
//!    end-of-frame pose by their velocity; with
//!    [`ClothParameters::co_integrate`] a dynamic body's colliders also moved on by what the
//!    cloth's impulses of the frame did to it). Momentum: without fixed pins, the impulses of the
//!    clamps and body pins are made to add up exactly to the momentum the solve gave the cloth,
//!    so cloth plus rapier bodies conserve linear momentum (tested to `1e-7`).
//!
//! # What pliant guarantees about passing through colliders
//!
//! Vertices collide, and by default triangles too ([`ClothParameters::triangle_contacts`]:
//! a collider smaller than a cell cannot pass between the vertices of a triangle that touches
//! it, and an edge or corner does not cut into a face). With [`ClothParameters::swept_contacts`] on (the
//! default), each substep sweeps each vertex's motion relative to each collider's motion over
//! that substep (rapier keeps no previous pose; it is extrapolated back from the body's
//! velocity): a vertex whose path entered a collider is put back at the entry point on the side
//! it came from, however fast the collider or the vertex moved and however thin the collider
//! is. So **no vertex passes through a collider**, as long as the collider started the frame
//! within [`ClothParameters::sweep_reach`] of the cloth's bounds (tested: a ball at 50 m/s,
//! a 1 cm plate at 30 m/s, a 100 kg box on a cloth of 1 g vertices).
//!
//! What is not guaranteed: a collider can pass *between* vertices where the triangles are
//! larger than it, which happens when a violent impact stretches the cloth by several times
//! (a 50 m/s ball of radius 0.3 m into a 0.1 m grid at one substep: the contact ring stretches
//! past the ball; at 8 substeps it holds); and a collider's sharp edge or corner may poke
//! through a triangle between vertices (make the mesh finer than the features that touch it).
//! Substeps are the remedy for both: each one re-solves the springs before the collider
//! moves further.
//!
//! # Accuracy and cost
//!
//! Each implicit iteration is one gather over the springs (two per spring, one from each end).
//! The [`ClothReport`] of every step gives the residual `|g|` and its ratio to the starting
//! residual; the crate's `cloth_accuracy` example prints the error against a converged
//! reference for every solver and iteration count. The implicit solver iterates on
//! `x - x~` rather than `x` to keep `f32` rounding from stalling it near a relative residual of
//! `1e-3` (see [`solve`]'s docs, and the accuracy report for the measured floors).
//!
//! # Parallelism
//!
//! With the `parallel` feature the solver loops run on rayon in gather form (each vertex sums
//! its own springs in a fixed order; reductions are summed per fixed chunk in `f64`), so a run
//! is bitwise identical for any number of threads.
//!
//! ```
//! use pliant::prelude::*;
//! use pliant::cloth::{Cloth, ClothBuilder};
//!
//! let mut world = World::new();
//! world.physics.integration_parameters.dt = 1.0 / 30.0;
//! let cloth = world.effects.insert(ClothBuilder::classic(0.0).build().unwrap());
//! for _ in 0..30 {
//!     world.step();
//! }
//! let c: &Cloth = &world.effects[cloth];
//! assert_eq!(c.positions().len(), 441);
//! assert!(c.positions()[220].y < -1.0, "the free corner swung down");
//! // The two pins carry the whole 441 kg: the edges next to them stretch most.
//! assert!(c.report().max_strain < 0.5);
//! ```

mod builder;
mod carried;
mod contacts;
pub mod kernels;
mod limit;
mod params;
mod pbd;
pub mod reference;
mod rest;
mod self_contact;
pub mod solve;
mod state;
mod step;
mod tethers;
mod triangles;
mod workspace;

#[cfg(test)]
mod tests;

pub use builder::{ClothBuilder, Pin, PinTarget};
pub use params::{
    Chebyshev, ClothParameters, ClothSolver, DiagonalHessian, SpectralRadius, StrainLimits,
    TriangleContacts, AUTO_SUBSTEPS_MAX,
};
pub use rest::{ClothRest, Spring, SpringKind, DEGENERATE_SPRING_RATIO};
pub use self_contact::SelfCollisionReport;
pub use solve::ImplicitReport;
pub use state::{Cloth, ClothReport};
