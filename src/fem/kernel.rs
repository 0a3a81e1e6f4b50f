//! The per-tetrahedron kernel: rest data (`D_m⁻¹`, rest volume), the deformation gradient, and
//! the elastic forces and energy of one tet. Pure functions, no state.
//!
//! For a tet with rest corners `X_0..X_3` and current corners `x_0..x_3`:
//!
//! ```text
//! D_m = [X1 - X0, X2 - X0, X3 - X0]      V = det(D_m) / 6
//! D_s = [x1 - x0, x2 - x0, x3 - x0]      F = D_s D_m⁻¹
//! [f1 f2 f3] = -V P(F) D_m⁻ᵀ             f0 = -(f1 + f2 + f3)
//! ```
//!
//! which is `f_i = -dE/dx_i` for the element energy `E = V psi(F)`, and sums to zero (the
//! element exerts no net force on itself).

use super::material::Material;
use crate::math::{Matrix, Real, Vector};

/// Rest data of one tetrahedron.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct TetRest {
    /// `D_m⁻¹`, the inverse of the rest edge matrix (1/m).
    pub dm_inv: Matrix,
    /// Rest volume `V` (m³), positive.
    pub volume: Real,
}

impl TetRest {
    /// Rest data of the tet with rest corners `x`, or `None` when its volume is not positive.
    pub fn new(x: [Vector; 4]) -> Option<TetRest> {
        let dm = edge_matrix(x);
        let det = dm.determinant();
        (det > 0.0 && det.is_finite()).then(|| TetRest {
            dm_inv: dm.inverse(),
            volume: det / 6.0,
        })
    }
}

/// The edge matrix `[x1 - x0, x2 - x0, x3 - x0]`.
#[inline]
pub fn edge_matrix(x: [Vector; 4]) -> Matrix {
    Matrix::from_cols(x[1] - x[0], x[2] - x[0], x[3] - x[0])
}

/// Signed volume `det[x1 - x0, x2 - x0, x3 - x0] / 6` (m³).
#[inline]
pub fn signed_volume(x: [Vector; 4]) -> Real {
    edge_matrix(x).determinant() / 6.0
}

/// Deformation gradient `F = D_s D_m⁻¹`.
#[inline]
pub fn deformation_gradient(x: [Vector; 4], rest: &TetRest) -> Matrix {
    edge_matrix(x) * rest.dm_inv
}

/// Elastic forces on the four corners (N) and the element energy `V psi(F)` (J).
#[inline]
pub fn tet_forces(material: &Material, x: [Vector; 4], rest: &TetRest) -> ([Vector; 4], Real) {
    let f = deformation_gradient(x, rest);
    let (p, psi) = material.stress_and_energy(f);
    let h = p * rest.dm_inv.transpose() * (-rest.volume);
    let (f1, f2, f3) = (h.x_axis, h.y_axis, h.z_axis);
    ([-(f1 + f2 + f3), f1, f2, f3], rest.volume * psi)
}

/// [`tet_forces`] with the SVD warm-started from the element's previous `V`, updated in place
/// (see [`Material::stress_and_energy_warm`]).
#[inline]
pub fn tet_forces_warm(
    material: &Material,
    x: [Vector; 4],
    rest: &TetRest,
    v: &mut Matrix,
) -> ([Vector; 4], Real) {
    let f = deformation_gradient(x, rest);
    let (p, psi) = material.stress_and_energy_warm(f, v);
    let h = p * rest.dm_inv.transpose() * (-rest.volume);
    let (f1, f2, f3) = (h.x_axis, h.y_axis, h.z_axis);
    ([-(f1 + f2 + f3), f1, f2, f3], rest.volume * psi)
}

/// Element energy `V psi(F)` (J) alone.
#[inline]
pub fn tet_energy(material: &Material, x: [Vector; 4], rest: &TetRest) -> Real {
    rest.volume * material.energy_density(deformation_gradient(x, rest))
}
