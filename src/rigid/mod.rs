//! Rigid bodies integrated by pliant rather than by rapier: the impulse-method body
//! ([`ImpulseBody`]) and the shape-matching body ([`ShapeMatchBody`], feature `shape-matching`).
//!
//! Both collide vertex by vertex (particle by particle) with every rapier collider through the
//! [collision layer](crate::collision), and push the reaction onto dynamic rapier bodies. They
//! are not rapier colliders themselves: a rapier body is pushed by their vertices, but a rapier
//! body's corner can pass through one of their faces between two vertices.
//!
//! They exist to cross-check the collision layer and the coupling against rapier's own rigid
//! bodies (see `tests/rapier_crosscheck.rs`), and as the classic "angry bunny" exercise.

mod impulse;
#[cfg(feature = "shape-matching")]
mod shape_match;

pub use impulse::{ImpulseBody, ImpulseBodyBuilder, ImpulseParameters, MassModel, RigidState};
#[cfg(feature = "shape-matching")]
pub use shape_match::{ShapeMatchBody, ShapeMatchBuilder, ShapeMatchParameters};

use crate::math::{Real, Rotation, Vector};
use crate::world::{Diagnostics, Health, Measure};

/// The timing of one frame of a rigid body: its substeps, their length (s), the scaled gravity
/// (m/s²) and the resting-contact threshold (m/s: the given one, or `3 |g| dt_sub`).
pub(crate) struct SubstepClock {
    pub substeps: u32,
    pub dt: Real,
    pub gravity: Vector,
    pub resting: Real,
}

impl SubstepClock {
    pub(crate) fn new(
        frame_dt: Real,
        gravity: Vector,
        substeps: u32,
        gravity_scale: Real,
        resting_speed: Option<Real>,
    ) -> Self {
        let substeps = substeps.max(1);
        let dt = frame_dt / substeps as Real;
        let gravity = gravity * gravity_scale;
        let resting = resting_speed.unwrap_or(3.0 * gravity.length() * dt);
        Self {
            substeps,
            dt,
            gravity,
            resting,
        }
    }
}

/// What a rigid body's last step measured ([`ImpulseBody::report`],
/// `ShapeMatchBody::report`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct RigidReport {
    /// Contacts handled in the last frame, summed over its substeps (an impulse body counts one
    /// per collider and substep, a shape-matching body one per particle and substep).
    pub contacts: usize,
    /// Deepest penetration into a collider met in the last frame (m), before the push-out.
    pub max_penetration: Real,
}

impl RigidReport {
    /// The [`Diagnostics`] of a body with this report, plus `extra` measures.
    pub(crate) fn diagnostics(&self, health: &Health, extra: Vec<Measure>) -> Diagnostics {
        let mut measures = vec![Measure::new(
            "max_penetration",
            self.max_penetration as f64,
            "m",
        )];
        measures.extend(extra);
        Diagnostics {
            health: health.clone(),
            contacts: self.contacts,
            measures,
        }
    }
}

/// Integrates an orientation by angular velocity `w` over `dt`: `q += dt/2 [0, w] q`,
/// normalised.
#[inline]
pub(crate) fn integrate_rotation(q: Rotation, w: Vector, dt: Real) -> Rotation {
    let dq = Rotation::from_xyzw(w.x, w.y, w.z, 0.0) * q;
    let h = 0.5 * dt;
    Rotation::from_xyzw(
        q.x + h * dq.x,
        q.y + h * dq.y,
        q.z + h * dq.z,
        q.w + h * dq.w,
    )
    .normalize()
}

/// The damping factor `1 / (1 + dt c)` rapier applies for a damping coefficient `c` (1/s).
#[inline]
pub(crate) fn damping_factor(coefficient: Real, dt: Real) -> Real {
    1.0 / (1.0 + dt * coefficient)
}

/// A rigid-or-particle body's mesh published as a closed surface for other effects (a water's
/// buoyancy): every vertex takes part, no contact thickness, no self-contact.
pub(crate) fn closed_surface<'a>(
    positions: &'a mut [Vector],
    velocities: &'a mut [Vector],
    previous: &'a [Vector],
    inverse_masses: &'a [Real],
    triangles: &'a [[u32; 3]],
    friction: Real,
) -> crate::coupling::SurfaceMut<'a> {
    crate::coupling::SurfaceMut {
        positions,
        velocities,
        previous,
        inverse_masses,
        triangles,
        vertices: &[],
        thickness: 0.0,
        closed: true,
        self_contact: false,
        self_thickness: 0.0,
        friction,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotation_integration_matches_axis_angle() {
        let w = Vector::new(0.0, 2.0, 0.0);
        let mut q = Rotation::IDENTITY;
        let n = 1000;
        for _ in 0..n {
            q = integrate_rotation(q, w, 1.0 / n as Real);
        }
        let exact = Rotation::from_axis_angle(Vector::Y, 2.0);
        assert!(q.angle_between(exact) < 1e-3);
    }
}
