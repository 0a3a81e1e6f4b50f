//! Strain-rate (Kelvin–Voigt) damping of a [`super::FemBody`]: a viscous stress proportional to
//! the rate of deformation, stiffness-proportional (Rayleigh `beta`):
//!
//! ```text
//! L = [v1 - v0, v2 - v0, v3 - v0] D_s⁻¹          (spatial velocity gradient, D_s current edges)
//! D = (L + Lᵀ) / 2                               (rate of deformation)
//! sigma = beta (lambda tr(D) I + 2 mu D)          (Cauchy viscous stress, Pa)
//! [f1 f2 f3] = -v sigma D_s⁻ᵀ,  f0 = -(f1 + f2 + f3)   (v the current volume)
//! ```
//!
//! A rigid motion has an antisymmetric `L`, so `D = 0`: the damping acts on deformation only,
//! at any rotation. `sigma` is symmetric, so each tet's forces have zero sum and zero torque.
//!
//! Explicitly integrated, this damping would need a substep below `rho h² / (beta E)`. Instead
//! each vertex takes the viscous force limited by its own stiffness bound: the velocity change
//! is `dt f_i / (m_i + dt G_i)`, `G_i = sum over its tets of v beta (lambda + 2 mu) |grad N_i|
//! sum_j |grad N_j|`, a Gershgorin bound of the viscous matrix's row `i`. The update is then a
//! contraction of the deformation velocities at any substep (it only ever removes kinetic
//! energy of deformation; unconditionally stable), equal to the viscous force where the
//! viscosity is weak and to a relaxation toward the neighbours' velocities where it is strong.
//! The per-vertex scaling breaks the exact momentum balance; the step restores the body's
//! linear and angular momentum afterwards with the rest of what damping took.

use rapier3d::glamx::{Mat3A, Vec3A};

use super::material::Material;
use crate::math::{Matrix, Real, Vector};

/// One tet's viscous corner forces (N) and the corners' stiffness bounds `G` (N s/m).
#[derive(Clone, Copy, Debug, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub(super) struct ViscousOut {
    pub forces: [Vector; 4],
    pub bound: [Real; 4],
}

/// Below this volume ratio a tet is too flat for its current `D_s⁻¹`: it gets no viscous
/// force (the elastic forces of its recovery do the work).
const FLAT: Real = 0.05;

/// The viscous coefficients `beta lambda`, `beta mu` (Pa s) and `beta (lambda + 2 mu)`.
#[derive(Clone, Copy, Debug)]
pub(super) struct Viscosity {
    lambda: Real,
    mu: Real,
    modulus: Real,
}

impl Viscosity {
    /// The damping of `beta` seconds on `material`, or `None` when `beta` is not positive.
    pub fn new(material: &Material, beta: Real) -> Option<Viscosity> {
        (beta > 0.0).then(|| {
            let (lambda, mu) = (beta * material.lambda, beta * material.mu);
            Viscosity {
                lambda,
                mu,
                modulus: lambda + 2.0 * mu,
            }
        })
    }

    /// One tet's viscous forces and bounds from its current edge matrix `ds`, the same edges
    /// of the velocities `vd` and its rest volume (m³). Called from the pass over the tets,
    /// which has `ds` and the corner velocities at hand for the elastic forces.
    ///
    /// Evaluated through the cofactor matrix `C = cof(D_s) = det(D_s) D_s⁻ᵀ` (no inverse, one
    /// division): `L = vd Cᵀ / det`, `v D_s⁻ᵀ = C / 6`, so `[f1 f2 f3] = -sigma C / 6`, and
    /// `|grad N_i| = |c_i| / det` (`c_0 = -(c_1 + c_2 + c_3)`), so
    /// `G_i = (lambda + 2 mu) beta (sum_j |c_j|) |c_i| / (6 det)`; in SIMD columns.
    #[inline]
    pub fn tet(&self, ds: Matrix, vd: Matrix, rest_volume: Real) -> ViscousOut {
        let (a, b, c) = (
            Vec3A::from(ds.x_axis),
            Vec3A::from(ds.y_axis),
            Vec3A::from(ds.z_axis),
        );
        let cof = Mat3A::from_cols(b.cross(c), c.cross(a), a.cross(b));
        let det = a.dot(cof.x_axis);
        if det <= 6.0 * FLAT * rest_volume {
            return ViscousOut::default();
        }
        let l = Mat3A::from(vd) * cof.transpose() * (1.0 / det);
        let d = (l + l.transpose()) * 0.5;
        let tr = d.x_axis.x + d.y_axis.y + d.z_axis.z;
        let sigma = Mat3A::from_diagonal(Vector::splat(self.lambda * tr)) + d * (2.0 * self.mu);
        let h = sigma * cof * (-1.0 / 6.0);
        let (f1, f2, f3) = (h.x_axis, h.y_axis, h.z_axis);
        let g = [
            -(cof.x_axis + cof.y_axis + cof.z_axis),
            cof.x_axis,
            cof.y_axis,
            cof.z_axis,
        ]
        .map(|g| g.length());
        let sum: Real = g.iter().sum();
        let k = self.modulus * sum / (6.0 * det);
        ViscousOut {
            forces: [-(f1 + f2 + f3), f1, f2, f3].map(Vector::from),
            bound: g.map(|gi| k * gi),
        }
    }
}
