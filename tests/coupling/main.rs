//! The coupling hard cases: rapier bodies caught by, stacked on and resting on pliant bodies,
//! and pliant bodies resting on rapier bodies, at rapier's default step (1/60 s) with default
//! parameters. Each case prints its numbers.
//!
//! - [`cloth`]: trampolines (a ball, a box, a box corner-first), drapes over capsules, hulls and
//!   boxes, cloth attached to dynamic bodies.
//! - [`fem`]: rapier boxes on soft and stiff FEM blocks at several mass ratios.
//! - [`rigid`]: impulse and shape-matching bodies on rapier boxes and stacks, on ramps.

mod cloth;
mod fem;
mod rigid;
