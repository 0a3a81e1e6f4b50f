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
//!
//! A vertex's own mass is small beside a rapier body leaning on it, so limited by it the
//! damping barely reached the body (a 256 kg box dropped 1 m on a 256 kg, 500 kPa block came
//! back up 285 mm). The vertices `S` a body leans on (the corners of the last substep's
//! pushing surface contacts) move with it along the contacts' mean normal `n`: the common part
//! of their viscous forces along `n`, `F = sum_S n . f_i`, moves the body and them as one node,
//! `dv = dt F' / (M + m_S + dt G_S)` (`M` the body's mass along `n` at the contacts' mean
//! point, `m_S` the vertices', `G_S` the node's Gershgorin bound from the summed gradient
//! `g_S` of each tet's corners in `S`, [`Viscosity::group_bound`]), with `F' = F + K_S
//! (v_S - v_B)` the force at the body's normal velocity `v_B` for the vertices' mean `v_S`
//! (`K_S` the node's own viscous stiffness, [`Viscosity::group_stiffness`]: a vertex that
//! moves off the body does not kick it); what is left of each vertex's force (`n . f_i - m_i
//! F / m_S` and the tangential part) keeps the per-vertex limit. The body takes `M dv` as an
//! impulse through its centre of mass and the block gives it as a uniform velocity change, so
//! the momentum of block and body is kept and the block is not turned (given at the contacts'
//! point, it made a three-box stack sway). A body lighter than `m_S + dt G_S` is reached by the
//! vertices' own limited changes and keeps the per-vertex limit whole (as one node, a 1.4 kg
//! ball dropped on a jelly bounced off it, and a stack of 25.6 kg boxes swayed more).
//!
//! The geometry (`D_s⁻¹`, the volume `v` and the bounds `G`) is taken once per frame, at its
//! first substep, and the substeps apply the damping matrix of that shape to their own
//! velocities: the force stays linear in the velocities with one symmetric, positive
//! semi-definite matrix and its own Gershgorin bound, so it still only removes energy and stays
//! stable at any substep, at less than half the cost per substep (the per-tet determinant,
//! inverse and bounds once per frame instead of every substep; the `fem_vs_rapier` house,
//! 1404 tets at 15 substeps: 1.70-1.82 -> 1.38-1.52 ms per frame, medians of five interleaved
//! runs on the loaded 2-core machine, against 1.0-1.2 ms without strain-rate damping).

use super::kernel::edge_matrix;
use super::material::Material;
use super::rest::FemRest;
use crate::math::{Matrix, Real, Vector};
use crate::par::{self, Grain};

/// One tet's geometry for the viscous stress, fixed over a frame: `D_s⁻¹` at the frame's start,
/// its current volume (0 for a tet too flat to damp) and its corners' stiffness bounds `G`
/// (N s/m).
#[derive(Clone, Copy, Debug, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub(super) struct ViscousGeometry {
    inv: Matrix,
    volume: Real,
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

    /// Every tet's [`ViscousGeometry`] at positions `x` (parallel over tets), and each
    /// vertex's bound: the sum of its corners' (in incidence order).
    pub fn geometry(
        &self,
        rest: &FemRest,
        x: &[Vector],
        geom: &mut [ViscousGeometry],
        vertex_bound: &mut [Real],
    ) {
        par::fill(Grain::ELEMENT, geom, |t| {
            let tet = rest.tets[t];
            self.tet_geometry(edge_matrix(tet.map(|i| x[i as usize])), rest.rest[t].volume)
        });
        let g: &[ViscousGeometry] = geom;
        par::fill(Grain::ELEMENT, vertex_bound, |i| {
            let mut b = 0.0;
            for &k in &rest.incidence[rest.start[i] as usize..rest.start[i + 1] as usize] {
                b += g[k as usize / 4].bound[k as usize % 4];
            }
            b
        });
    }

    /// The viscous forces of every tet at velocities `v` on the frame's geometry `geom`
    /// (parallel over tets).
    pub fn pass(
        &self,
        rest: &FemRest,
        geom: &[ViscousGeometry],
        v: &[Vector],
        out: &mut [[Vector; 4]],
    ) {
        par::fill(Grain::ELEMENT, out, |t| {
            let tet = rest.tets[t];
            let vd = edge_matrix(tet.map(|i| v[i as usize]));
            self.tet_forces(&geom[t], vd)
        });
    }

    /// One tet's geometry from its edge matrix `ds` and its rest volume (m³).
    #[inline]
    pub fn tet_geometry(&self, ds: Matrix, rest_volume: Real) -> ViscousGeometry {
        let det = ds.determinant();
        let volume = det / 6.0;
        if volume <= FLAT * rest_volume {
            return ViscousGeometry::default();
        }
        let inv = ds.inverse();
        let it = inv.transpose();
        // Shape-function gradients: the rows of D_s⁻¹ for corners 1..3, minus their sum for 0.
        let g = [
            -(it.x_axis + it.y_axis + it.z_axis),
            it.x_axis,
            it.y_axis,
            it.z_axis,
        ]
        .map(|g| g.length());
        let sum: Real = g.iter().sum();
        let k = volume * self.modulus * sum;
        ViscousGeometry {
            inv,
            volume,
            bound: g.map(|gi| k * gi),
        }
    }

    /// The stiffness bound (N s/m) of the corners `group` of one tet taken as one node (moving
    /// together along a normal, as the vertices a rigid body leans on do): the per-corner
    /// bound's form with the group's summed shape-function gradient `g_S`,
    /// `v beta (lambda + 2 mu) |g_S| (|g_S| + sum of |g_b| over the other corners)`. The
    /// gradients of a face's corners largely cancel, so this is far below the sum of their own
    /// bounds.
    pub fn group_bound(&self, geom: &ViscousGeometry, group: [bool; 4]) -> Real {
        if geom.volume <= 0.0 {
            return 0.0;
        }
        let g = corner_gradients(geom);
        let (mut gs, mut others) = (Vector::ZERO, 0.0);
        for c in 0..4 {
            if group[c] {
                gs += g[c];
            } else {
                others += g[c].length();
            }
        }
        let l = gs.length();
        geom.volume * self.modulus * l * (l + others)
    }

    /// The viscous stiffness (N s/m) of the corners `group` of one tet moving together along
    /// the unit normal `n`: the group's force along `n` per unit of that common velocity,
    /// `v (beta (lambda + mu) (n . g_S)² + beta mu |g_S|²)` (`g_S` the group's summed
    /// shape-function gradient); below [`Viscosity::group_bound`].
    pub fn group_stiffness(&self, geom: &ViscousGeometry, group: [bool; 4], n: Vector) -> Real {
        if geom.volume <= 0.0 {
            return 0.0;
        }
        let g = corner_gradients(geom);
        let mut gs = Vector::ZERO;
        for c in 0..4 {
            if group[c] {
                gs += g[c];
            }
        }
        let ng = n.dot(gs);
        geom.volume * ((self.lambda + self.mu) * ng * ng + self.mu * gs.length_squared())
    }

    /// One tet's viscous corner forces (N) on its geometry `geom` from the edges of the
    /// velocities `vd`.
    #[inline]
    pub fn tet_forces(&self, geom: &ViscousGeometry, vd: Matrix) -> [Vector; 4] {
        if geom.volume <= 0.0 {
            return [Vector::ZERO; 4];
        }
        let l = vd * geom.inv;
        let d = (l + l.transpose()) * 0.5;
        let tr = d.x_axis.x + d.y_axis.y + d.z_axis.z;
        let sigma = Matrix::from_diagonal(Vector::splat(self.lambda * tr)) + d * (2.0 * self.mu);
        let h = sigma * geom.inv.transpose() * (-geom.volume);
        let (f1, f2, f3) = (h.x_axis, h.y_axis, h.z_axis);
        [-(f1 + f2 + f3), f1, f2, f3]
    }
}

/// The shape-function gradients of a tet's four corners, from its inverse rest shape matrix:
/// `-(sum of the rows)`, then the rows of `D_m^-T`.
fn corner_gradients(geom: &ViscousGeometry) -> [Vector; 4] {
    let it = geom.inv.transpose();
    [
        -(it.x_axis + it.y_axis + it.z_axis),
        it.x_axis,
        it.y_axis,
        it.z_axis,
    ]
}
