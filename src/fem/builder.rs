//! [`FemBuilder`]: the input checks and the construction of a [`FemBody`].

use super::body::{FemBody, FemState};
use super::material::Material;
use super::params::FemParameters;
use super::rest::FemRest;
use super::tet_mesh::TetMesh;
use crate::error::{PliantError, Result};
use crate::math::{Pose, Real, Vector};
use crate::mesh::Mass;
use crate::validate::{check_body_size, check_pose, check_vector, extent};

/// The default density of a [`FemBody`] (kg/m³): water's.
pub const DEFAULT_DENSITY: Real = 1000.0;

/// Builds a [`FemBody`].
pub struct FemBuilder {
    mesh: TetMesh,
    mass: Mass,
    pose: Pose,
    linvel: Vector,
    params: FemParameters,
}

impl FemBuilder {
    /// How the vertex masses are given (see [`Mass`]); the shorthands below set it too.
    /// Default `Mass::Density(1000.0)`: water's density, 1000 kg/m³ (a 0.5 m jelly cube weighs
    /// 125 kg whatever its mesh resolution). The classic scenes use `vertex_mass(1.0)`.
    pub fn mass(mut self, mass: Mass) -> Self {
        self.mass = mass;
        self
    }

    /// Masses from a density (kg/m³): each tet gives `rho V / 4` to each corner (lumped mass).
    pub fn density(mut self, rho: Real) -> Self {
        self.mass = Mass::Density(rho);
        self
    }

    /// The same mass (kg) for every vertex (the classic scenes: 1 kg). The body's mass then
    /// grows with the mesh resolution; prefer [`FemBuilder::density`].
    pub fn vertex_mass(mut self, m: Real) -> Self {
        self.mass = Mass::PerVertex(m);
        self
    }

    /// One mass (kg) per vertex.
    pub fn masses(mut self, masses: Vec<Real>) -> Self {
        self.mass = Mass::List(masses);
        self
    }

    /// A total mass (kg), spread over the vertices like a uniform density.
    pub fn total_mass(mut self, m: Real) -> Self {
        self.mass = Mass::Total(m);
        self
    }

    /// The material (shortcut for `parameters.material`).
    pub fn material(mut self, material: Material) -> Self {
        self.params.material = material;
        self
    }

    /// All the knobs. Default [`FemParameters::default`].
    pub fn parameters(mut self, params: FemParameters) -> Self {
        self.params = params;
        self
    }

    /// Placement of the mesh in the world (the rest shape is the mesh as given, so the pose
    /// moves the body without deforming it). Default identity.
    pub fn pose(mut self, pose: Pose) -> Self {
        self.pose = pose;
        self
    }

    /// Initial velocity of every vertex (m/s). Default zero.
    pub fn linvel(mut self, v: Vector) -> Self {
        self.linvel = v;
        self
    }

    /// Validates and builds.
    ///
    /// # Errors
    /// - a parameter out of range ([`FemParameters::validate`]);
    /// - [`PliantError::NonFinite`] for a non-finite pose or velocity, or a total mass that
    ///   overflows `f32`; [`PliantError::BadParameter`] (`"pose.rotation"`) for a rotation that
    ///   is not a unit quaternion;
    /// - [`PliantError::BadParameter`] (`"stable substep"`) when the mesh's stable substep
    ///   estimate ([`FemBody::stable_dt_estimate`]) is not positive (a sliver tet or a material
    ///   far too stiff for the mass: no substep count could step it);
    /// - [`PliantError::Degenerate`] (`element: "vertex"`) for a vertex no tet uses
    ///   (see [`TetMesh::compacted`]), or a tet whose volume rounds to zero in `f32`;
    /// - [`PliantError::NonPositiveMass`] for a zero, negative or non-finite mass or density;
    /// - [`PliantError::BadParameter`] (`"masses.len()"`) for a mass list of the wrong length.
    pub fn build(self) -> Result<FemBody> {
        self.params.validate()?;
        check_vector("velocity", self.linvel)?;
        check_pose(&self.pose)?;
        let mesh = self.mesh.transformed(&self.pose);
        check_body_size(extent(mesh.positions()))?;
        let n = mesh.num_vertices();
        if let Some(i) = mesh.used_vertices().iter().position(|u| !u) {
            return Err(PliantError::Degenerate {
                element: "vertex",
                index: i,
                reason: "used by no tetrahedron (see TetMesh::compacted)",
            });
        }
        let rest = FemRest::new(&mesh, self.mass, &self.params.material)?;
        let state = FemState {
            positions: mesh.positions().to_vec(),
            velocities: vec![self.linvel; n],
        };
        Ok(FemBody::new(rest, self.params, state))
    }
}

impl FemBody {
    /// Starts building a body on `mesh` (its positions are the rest shape).
    pub fn builder(mesh: TetMesh) -> FemBuilder {
        FemBuilder {
            mesh,
            mass: Mass::Density(DEFAULT_DENSITY),
            pose: Pose::IDENTITY,
            linvel: Vector::ZERO,
            params: FemParameters::default(),
        }
    }
}
