//! Shallow water: a height field of water columns coupled two-way with rapier's rigid bodies
//! (feature `water`; the classic "pool ripples" height-field exercise, its scheme written out
//! below).
//!
//! [`ShallowWater`] is the effect; [`HeightGrid`] says where its columns stand;
//! [`ShallowWaterParameters`] holds its knobs; [`WaterReport`] says what its last frame did
//! ([`ShallowWater::report`]); [`kernels`] are the pure numerical pieces (wave step, masked
//! Laplacian, conjugate gradient), usable and tested on their own. A stop (a non-finite height,
//! a parameter set out of range, a solve gone non-finite) rolls the heights back to the last
//! finite ones, at rest ([`Lifecycle`](crate::world::Lifecycle)).
//!
//! ```
//! use pliant::prelude::*;
//! use pliant::water::ShallowWater;
//!
//! let mut world = World::new();
//! // A 1 x 0.4 x 1 m box of density 500 (20 kg/m² of footprint), just above the still surface.
//! let (body, _) = world.physics.insert(
//!     RigidBodyBuilder::dynamic().translation(Vector::new(0.0, 0.3, 0.0)),
//!     ColliderBuilder::cuboid(0.5, 0.2, 0.5).density(500.0),
//! );
//! let water = world.effects.insert(ShallowWater::classic_pool().build().unwrap());
//! world.effects[water].drop_water(2.0, 2.0, 0.5, 0.1).unwrap();
//! for _ in 0..300 {
//!     world.step();
//! }
//! // Archimedes: it floats half submerged, its centre near the surface (y = 0).
//! let y = world.physics.bodies[body].translation().y;
//! assert!(y.abs() < 0.03, "{y}");
//! ```
//!
//! A game's water is set in physical units ([`ShallowWaterParameters`]: the wave speed in m/s,
//! the damping in 1/s; the wave steps per frame follow from the frame's `dt` and the spacing),
//! and a renderer builds the surface's mesh once and refreshes it in place each frame:
//!
//! ```
//! use pliant::math::Vector;
//! use pliant::water::{ShallowWater, ShallowWaterParameters};
//!
//! let params = ShallowWaterParameters {
//!     wave_speed: 2.0, // m/s
//!     damping: 1.0,    // 1/s: waves lose a factor e of their height in 2 s
//!     ..Default::default()
//! };
//! let water = ShallowWater::builder(64, 64, 0.1)
//!     .parameters(params)
//!     .build()
//!     .unwrap();
//! let triangles = water.surface_triangles(); // once: the index buffer
//! let (mut positions, mut normals) = (Vec::<Vector>::new(), Vec::<Vector>::new());
//! // Every frame, no allocation after the first:
//! water.surface_positions_into(&mut positions);
//! water.normals_into(&mut normals);
//! assert_eq!((positions.len(), normals.len()), (64 * 64, 64 * 64));
//! assert_eq!(triangles.len(), 2 * 63 * 63);
//! // 1 wave step per frame at 60 Hz (Courant number 2 / 60 / 0.1 = 0.33 <= 0.5).
//! assert_eq!(water.params.coefficients(1.0 / 60.0, 0.1).wave_steps, 1);
//! ```
//!
//! # The height field
//!
//! Column `(i, j)` holds `h` metres of water above a flat floor. A wave step is the classic
//! explicit scheme
//!
//! ```text
//! new_h = h + (h - old_h) damping + rate sum_nb (h_nb - h)
//! ```
//!
//! over the four neighbours inside the grid (a closed wall: the missing neighbours are left
//! out, which makes the Laplacian term sum to zero, so `sum h` is conserved). Heights are `f64`
//! (see [`WaterState`]).
//!
//! # Body to water: virtual heights
//!
//! Every rapier collider whose bounds reach the water (dynamic, kinematic or fixed), and every
//! closed surface a pliant effect publishes ([`Effect::surface`](crate::Effect::surface)), is
//! cut into the vertical prisms of the columns under it, exactly: each triangle of its
//! boundary (a box's 12, a convex polyhedron's or triangle mesh's own, a ball or capsule
//! tessellated and scaled to its exact volume) is clipped to each column's square. Per column
//! this gives `cover`, the fraction of the square under the body, `low`, its mean bottom over
//! that part, and `top`, its highest top, all above the floor. The *mask* is the set of
//! columns where the body pierces the surface, `low < level < top`, with `level` the surface
//! around the body (below). After each wave step, `A vh = (cover (new_h - low) + o) / rate` is
//! solved on the mask by conjugate gradient, `A` the negative Laplacian restricted to the mask
//! (zero outside it, closed at the grid edge), warm-started from the last solution, on the
//! rectangle of columns under the body only (bodies whose rectangles touch share one system;
//! on frames of several wave steps the bottoms move with the bodies from one wave step to the
//! next, [`FrameCoupling::Predicted`]). Then
//! `new_h += rate sum_nb (gamma vh_nb - gamma vh)`: with `gamma = 1` this would bring the
//! masked columns to the body's bottom in one step, the water going to their neighbours; the
//! classic `gamma = 0.004` does a small part of it each step, which keeps the waves gentle. The
//! update conserves `sum h` exactly, for any `vh`. A body moving through the water pushes it
//! aside and makes waves.
//!
//! Departures from the classic exercise, each documented where it acts:
//!
//! - The mask is decided once per frame from the geometry and the surrounding level
//!   (`low < level < top`), not from the moving water (`low < new_h`), so the masked
//!   Laplacian is built once per frame. In the classic mask the water under a floating body
//!   overshoots the body's bottom, leaves the mask and returns, and those flickering columns
//!   send noise into the waves: measured on the calm `pool_ripples` scene after 3 s, the
//!   visible surface of a run with a CG tolerance of `1e-4` is 1.8 cm off the `1e-12`
//!   reference with the classic mask, 1.8 mm with this one (both reach `1e-6` m at a tolerance
//!   of `1e-6`). The water on the mask is held at the body's bottom from both sides (the
//!   right-hand side is negative where it has fallen below). Columns where the surrounding
//!   water is above the body's top are left out, so a sunken body holds no hole in the
//!   surface.
//! - A column at a body's edge enters with its exact covered fraction `cover`, so the coupling
//!   changes smoothly as an edge sweeps over columns.
//! - The integral correction `o` (m, per masked column): with the classic `gamma` the wave step
//!   brings back into a body's edge columns about as much water as the virtual heights push
//!   out, so the water under a floating body held only about 73 % of its displaced volume.
//!   Once per frame each masked column's excess over its target `level - V / dx^2` (`V` the
//!   submerged volume over it) is added to `o` times a gain of 0.02 (`o` bounded by four times
//!   the displaced depth, so a body thrown in does not wind it up). In the steady state the
//!   pool rises by the displaced volume over its area (within 0.1 %, measured); `o` only
//!   changes `vh`, so the update still conserves `sum h` exactly.
//! - A bottom below the floor counts as the floor.
//!
//! # Water to body
//!
//! Buoyancy is Archimedes' principle, in SI units with the water's density: each column under
//! a dynamic body contributes the weight of the water its submerged part displaces,
//! `rho_w g V`, applied at the centroid of that part, so rapier integrates it and the torque
//! follows from the offsets. `V` and its centroid are exact for the boundary at a flat level
//! over the column: a closed boundary crosses a vertical line alternately going in (faces
//! pointing down) and out (faces up), so the line's length inside the body and between the
//! floor and `level` is `sum sign(n_y) clamp(y, 0, level)` over its crossings, and
//! `V = sum int clamp(y, 0, level) dA` over the column's boundary pieces with the signed
//! projected area; `y` is linear on a piece, so one more clip at `level` and at the floor
//! makes the integrals (of degree 2 for the centroid) exact with the edge-midpoint rule. So a
//! box held at its draft gets `rho_w g V` to rounding at any yaw and position over the columns,
//! and the torque of a tilted one is the exact one. Each body's total is
//! [`ShallowWater::buoyancy`] ([`BodyBuoyancy`]: force, torque about its centre of mass,
//! submerged volume). `level` is the surface the
//! water has around the body, carried in under it: the discrete harmonic extension of the
//! heights of the columns around the footprint (`L level = 0` under the body, `level = h`
//! around it; a second conjugate-gradient solve on the same kind of operator, once per frame,
//! from the heights at the start of the frame, for the deviation from the rest depth so the
//! tolerance is relative to the waves). The surface's slope adds the horizontal part of the
//! hydrostatic force, `-rho_w g V grad(level)`: waves push bodies downhill.
//!
//! A linear drag, `-rho_w V (k_h v_x, k_v v_y, k_h v_z)` per column with `v` the body's velocity
//! at the column point ([`WaterDrag`]), lets bodies settle. The forces are computed once per
//! frame from the poses at its start and held through rapier's step (explicit coupling); the
//! drag is integrated exactly over the frame with them ([`FrameCoupling::Predicted`], the
//! default: the same damping at any frame rate, and never a reversed velocity), or scaled by
//! `1 / (1 + dt c)`, `c` an upper bound of the rate at which it slows the body
//! ([`FrameCoupling::Held`], the classic).
//!
//! # Units
//!
//! The parameters are physical ([`ShallowWaterParameters`]): the wave speed `c` (m/s), the
//! decay rate of the wave motion (1/s) and the push rate of bodies on the water (1/s). The
//! scheme above runs on the classic method's *per-wave-step* numbers ([`WaveCoefficients`]),
//! derived from them each frame for its `dt` and the spacing `dx`
//! ([`ShallowWaterParameters::coefficients`]): `wave_steps` from the Courant rule
//! (`c dt_w / dx <= courant`, `dt_w = dt / wave_steps`), `damping = exp(-k dt_w)`,
//! `rate = (c dt_w / dx)^2 sqrt(damping)` (the square root takes out the damped scheme's
//! first-order error in the wave frequency), `gamma = (push_rate dt_w)^2`. So the waves are the
//! same at any frame rate and spacing.
//!
//! The classic exercise states its numbers per wave step (rate 0.005, damping 0.996,
//! gamma 0.004, 8 wave steps per frame), and [`ShallowWaterParameters::classic`] keeps them so
//! ([`ShallowWaterParameters::per_step`]): at 60 Hz on 0.1 m columns they are waves of
//! `c = sqrt(rate) dx / dt_w = 3.39` m/s ([`kernels::speed_of_rate`]), the speed `sqrt(g d)` of
//! shallow water `d = 1.17` m deep ([`kernels::shallow_water_speed`]), decaying by `e` in
//! 0.52 s; at another frame rate or spacing the same numbers are other waves (rescale them
//! with [`WaveCoefficients::with_wave_steps`], [`kernels::rate_for_speed`]). The virtual
//! heights `vh` are in metres divided by `rate` and never leave the height field.
//!
//! # Pliant bodies in the water
//!
//! After the contact pass of stage 3, the water reads the surfaces the other effects publish
//! ([`Effect::act_on_surfaces`](crate::Effect::act_on_surfaces)), without knowing their types:
//! a closed surface (a FEM body's boundary, an [`ImpulseBody`](crate::rigid::ImpulseBody)'s or
//! a shape-matching body's mesh) is cut into the columns like a collider; its footprint
//! displaces the water in the next frame's wave steps, and the hydrostatic pressure
//! `rho_w g (level - y)` on its triangles below each column's level is pushed into its
//! vertices' velocities (`dv = F dt / m`) as each triangle's consistent load (the pressure times
//! the barycentric weights, exact with the edge-midpoint rule), so the net force and torque
//! are the buoyancy's exactly, for a rigid or a deformable body alike. The drag
//! `-rho_w V (k_h, k_v, k_h) v` is shared among the wet vertices in proportion to their
//! pressure forces, on their mean velocity over the frame (so a body at rest feels none), at
//! most stopping them. An open surface (a cloth) is held up: its vertices below the surface
//! are put back on it and lose their downward velocity (it does not displace the water).
//!
//! The forces on bodies are physical and depend on neither `rate` nor `gamma`: they read only
//! the surface *around* a body, not the heights under it (which the coupling holds somewhere
//! between the surface and the body's bottom, by an amount that depends on `gamma`). The two
//! halves meet in the steady state: the water pushed out from under a floating body raises the
//! pool by the displaced volume over the pool's area, as real water would, and the body floats
//! at the draft where the weight of that water equals its own.
//!
//! # Limitations
//!
//! - Linear waves on a flat floor; no horizontal currents, so bodies drift only by the surface
//!   slope; the heights may go negative in extreme waves (no wet/dry handling).
//! - The submerged volume is exact for closed boundaries (a cup closed by its rim is not
//!   filled in, but its mask column is decided from the lowest bottom and highest top); balls
//!   and capsules are tessellations scaled to their exact volume (a ball's cap a quarter of its
//!   height deep is 0.17 % off, half submerged exact by symmetry); an open triangle mesh gives
//!   meaningless volumes. Shapes with no closed boundary (height fields, half spaces, round
//!   shapes) are sampled by vertical lines (`footprint_samples`). The level over one column is
//!   flat. Overlapping colliders of one body count their overlap twice, as rapier's mass
//!   properties do. Outside the grid a body gets no buoyancy.
//! - A pliant body's buoyancy is a velocity change at the end of the frame (its own integrator
//!   is not told of it), from the level solved at the start of the frame.
//! - A fully submerged column does not displace the surface (a sunken body raises no water).
//! - Colliders must not cover the whole pool above its floor (a ground slab belongs at or below
//!   `floor`): the mask would then have no border and its system is singular. A collider whose
//!   top is within 1 mm of the floor is not touching the water.
//! - The buoyancy is explicit in the frame: a body whose heave frequency `sqrt(g rho_w /
//!   (rho_b h))` exceeds about `2 / dt` would oscillate unstably (for a 1 m body at 60 Hz,
//!   densities below about 1 kg/m³). Light bodies also gain energy where they cross the
//!   surface (the force of the frame's start is held while they enter or leave): dropped from
//!   5 cm above the default water at 60 Hz, a 1 x 0.2 x 1 m box of density 100 still bobs
//!   between 0.03 and 0.26 m (its centre) 2.5 to 3 s later, a 1 x 0.01 x 1 m plank of density
//!   50 between -0.02 and 0.39 m (with [`FrameCoupling::Held`]: 0.08 to 0.57 m, and 1.1 to
//!   1.6 m).

mod builder;
mod clip;
mod footprint;
mod forces;
mod grid;
mod immerse;
pub mod kernels;
mod params;
mod region;
mod report;
mod shapes;
mod state;
mod step;
#[cfg(test)]
mod tests;

pub use builder::ShallowWaterBuilder;
pub use forces::BodyBuoyancy;
pub use grid::{HeightGrid, Rect};
pub use params::{
    CgParameters, FrameCoupling, ShallowWaterParameters, WaterDrag, WaveCoefficients, MAX_COURANT,
};
pub use report::{StageTimes, WaterReport};
pub use state::{ShallowWater, WaterState};
