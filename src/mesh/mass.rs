//! Exact mass properties of a closed triangle mesh by polyhedral volume integrals.
//!
//! Each triangle `(a, b, c)` spans a signed tetrahedron with a reference point `r` (the centre
//! of the bounding box, which keeps the sums well conditioned far from the origin). With
//! `a, b, c` taken relative to `r` and `d = a . (b x c)` (six times the signed volume):
//!
//! - volume: `V = sum d / 6`
//! - first moment: `S = sum d / 24 (a + b + c)`
//! - second moment: `C = sum d / 120 (a a^T + b b^T + c c^T + s s^T)` with `s = a + b + c`
//!
//! which is the divergence theorem applied to the polyhedron: the tetrahedra outside the body
//! cancel. The inertia about the centre of mass `g = S / V` is
//! `I = tr(C_g) 1 - C_g` with `C_g = rho (C - V g g^T)`. All sums run in `f64`.

use rapier3d::dynamics::MassProperties;
use rapier3d::na;

use super::TriMesh;
use crate::error::{check_param, PliantError, Result};
use crate::math::{Matrix, Real, Rotation, Vector};

/// Volume, mass, centre of mass and inertia of a solid body.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeshMassProperties {
    /// Volume (m³).
    pub volume: Real,
    /// Mass (kg): density times volume.
    pub mass: Real,
    /// Centre of mass (m), in the mesh's coordinates.
    pub center_of_mass: Vector,
    /// Inertia tensor about the centre of mass, in the mesh's axes (kg m²). Symmetric.
    pub inertia: Matrix,
}

impl MeshMassProperties {
    /// The principal moments of inertia (kg m²), sorted in increasing order.
    pub fn principal_moments(&self) -> Vector {
        self.principal_frame().0
    }

    /// The principal moments (increasing, kg m²) and the rotation whose columns are the matching
    /// principal axes, so that `inertia = R diag(moments) R^T`. The rotation is proper
    /// (determinant +1). Computed in `f64`.
    pub fn principal_frame(&self) -> (Vector, Rotation) {
        let m = na::Matrix3::<f64>::from_fn(|i, j| self.inertia.col(j)[i] as f64);
        let eig = m.symmetric_eigen();
        let mut order = [0usize, 1, 2];
        order.sort_by(|&i, &j| eig.eigenvalues[i].total_cmp(&eig.eigenvalues[j]));
        let col = |k: usize| {
            let c = eig.eigenvectors.column(order[k]);
            Vector::new(c[0] as Real, c[1] as Real, c[2] as Real)
        };
        let (e0, e1) = (col(0), col(1));
        // Build the third axis from the first two so the frame is right-handed.
        let e2 = e0.cross(e1);
        let moments = Vector::new(
            eig.eigenvalues[order[0]] as Real,
            eig.eigenvalues[order[1]] as Real,
            eig.eigenvalues[order[2]] as Real,
        );
        let rot = Rotation::from_mat3(&Matrix::from_cols(e0, e1, e2)).normalize();
        (moments, rot)
    }

    /// rapier's mass properties with these values, for
    /// `RigidBodyBuilder::additional_mass_properties` or `ColliderBuilder::mass_properties`.
    /// The centre of mass is taken as given, so the mesh's coordinates must be the body's
    /// local frame.
    pub fn to_rapier(&self) -> MassProperties {
        MassProperties::with_inertia_matrix(self.center_of_mass, self.mass, self.inertia)
    }
}

impl TriMesh {
    /// Volume, mass, centre of mass and inertia about the centre of mass of the solid bounded by
    /// this closed mesh, exactly (up to rounding) for the polyhedron.
    ///
    /// - `density`: mass per volume (kg/m³), must be finite and `> 0`; water is 1000.
    ///
    /// # Errors
    /// - [`PliantError::BadParameter`] (`name: "density"`) for a non-positive or non-finite
    ///   density;
    /// - [`PliantError::NotClosed`] if [`TriMesh::is_closed`] fails;
    /// - [`PliantError::Degenerate`] (`element: "triangle mesh"`) when the enclosed signed
    ///   volume is not positive, which is what an inside-out (clockwise) mesh gives;
    /// - [`PliantError::NonFinite`] (`what: "vertex"`) if a vertex was made non-finite through
    ///   [`TriMesh::positions_mut`].
    pub fn mass_properties(&self, density: Real) -> Result<MeshMassProperties> {
        check_param("density", density, "finite and > 0 (kg/m^3)", |d| d > 0.0)?;
        if let Some(index) = self
            .positions()
            .iter()
            .position(|&p| !crate::math::is_finite(p))
        {
            return Err(PliantError::NonFinite {
                what: "vertex",
                index,
            });
        }
        self.is_closed()?;

        let (lo, hi) = self.aabb();
        let r = ((lo.as_dvec3() + hi.as_dvec3()) * 0.5).to_array();
        let p = |i: u32| {
            let v = self.positions()[i as usize];
            [v.x as f64 - r[0], v.y as f64 - r[1], v.z as f64 - r[2]]
        };

        let mut vol6 = 0.0f64; // 6 V
        let mut s24 = [0.0f64; 3]; // 24 S
        let mut c120 = [[0.0f64; 3]; 3]; // 120 C
        for t in self.triangles() {
            let (a, b, c) = (p(t[0]), p(t[1]), p(t[2]));
            let d = a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
                + a[2] * (b[0] * c[1] - b[1] * c[0]);
            let s = [a[0] + b[0] + c[0], a[1] + b[1] + c[1], a[2] + b[2] + c[2]];
            vol6 += d;
            for i in 0..3 {
                s24[i] += d * s[i];
                for j in i..3 {
                    c120[i][j] += d * (a[i] * a[j] + b[i] * b[j] + c[i] * c[j] + s[i] * s[j]);
                }
            }
        }
        let volume = vol6 / 6.0;
        if volume < 0.0 {
            return Err(PliantError::Degenerate {
                element: "triangle mesh",
                index: 0,
                reason: "inside out: the enclosed volume is negative, so the triangles wind \
                         clockwise seen from outside (reverse every triangle's vertex order)",
            });
        }
        if !volume.is_finite() || volume == 0.0 {
            return Err(PliantError::Degenerate {
                element: "triangle mesh",
                index: 0,
                reason: "enclosed volume is zero or not finite",
            });
        }
        let g = [
            s24[0] / 24.0 / volume,
            s24[1] / 24.0 / volume,
            s24[2] / 24.0 / volume,
        ];
        let rho = density as f64;
        // Second moment about the centre of mass, times density.
        let mut cg = [[0.0f64; 3]; 3];
        for i in 0..3 {
            for j in i..3 {
                let v = rho * (c120[i][j] / 120.0 - volume * g[i] * g[j]);
                cg[i][j] = v;
                cg[j][i] = v;
            }
        }
        let trace = cg[0][0] + cg[1][1] + cg[2][2];
        let inertia_entry = |i: usize, j: usize| {
            let delta = if i == j { trace } else { 0.0 };
            (delta - cg[i][j]) as Real
        };
        let inertia = Matrix::from_cols(
            Vector::new(
                inertia_entry(0, 0),
                inertia_entry(1, 0),
                inertia_entry(2, 0),
            ),
            Vector::new(
                inertia_entry(0, 1),
                inertia_entry(1, 1),
                inertia_entry(2, 1),
            ),
            Vector::new(
                inertia_entry(0, 2),
                inertia_entry(1, 2),
                inertia_entry(2, 2),
            ),
        );
        Ok(MeshMassProperties {
            volume: volume as Real,
            mass: (rho * volume) as Real,
            center_of_mass: Vector::new(
                (g[0] + r[0]) as Real,
                (g[1] + r[1]) as Real,
                (g[2] + r[2]) as Real,
            ),
            inertia,
        })
    }
}
