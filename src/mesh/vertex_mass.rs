//! [`Mass`]: how the vertex masses of a deformable (cloth, FEM body, shape-matching body) are
//! given, in one form for every effect.

use crate::error::{PliantError, Result};
use crate::math::Real;

/// How a deformable's vertex masses are given.
///
/// Every builder of a body made of vertices takes one (`.mass(Mass::...)`, with shorthands
/// `.density()`, `.total_mass()`, `.vertex_mass()` and `.masses()`). The lumped measure of a
/// vertex is its share of the body's volume (FEM: a quarter of each incident tet) or area
/// (cloth: a third of each incident triangle); bodies without one (a point cloud) share equally.
#[derive(Clone, Debug, PartialEq)]
pub enum Mass {
    /// A density: kg/m³ for solids, kg/m² (areal density) for cloth. Each vertex gets the
    /// density times its lumped measure.
    Density(Real),
    /// A total mass (kg), spread over the vertices like a uniform density.
    Total(Real),
    /// The same mass (kg) at every vertex.
    PerVertex(Real),
    /// One mass (kg) per vertex.
    List(Vec<Real>),
}

impl Mass {
    /// The vertex masses of a body of `lumped.len()` vertices whose lumped measures are
    /// `lumped`, summing to `measure` (m³ or m²). Every mass must come out positive and finite.
    ///
    /// # Errors
    /// [`PliantError::NonPositiveMass`] for a density, total or vertex mass that is not
    /// positive (naming it), [`PliantError::TooLarge`] for one that overflows `f32`; [`PliantError::BadParameter`] (`masses.len()`) for a
    /// list of the wrong length.
    #[cfg_attr(
        not(any(feature = "fem", feature = "cloth", feature = "shape-matching")),
        allow(dead_code)
    )]
    pub(crate) fn vertex_masses(self, lumped: &[Real], measure: Real) -> Result<Vec<Real>> {
        let positive = crate::validate::check_mass;
        let n = lumped.len();
        let masses = match self {
            Mass::Density(rho) => {
                positive("density", rho)?;
                lumped.iter().map(|&v| rho * v).collect()
            }
            Mass::Total(m) => {
                positive("body", m)?;
                lumped.iter().map(|&v| m * v / measure).collect()
            }
            Mass::PerVertex(m) => vec![m; n],
            Mass::List(list) => {
                if list.len() != n {
                    return Err(PliantError::BadParameter {
                        name: "masses.len()",
                        value: list.len() as Real,
                        expected: "one mass per vertex",
                    });
                }
                list
            }
        };
        for (i, &m) in masses.iter().enumerate() {
            positive(&format!("vertex {i}"), m)?;
        }
        Ok(masses)
    }
}
