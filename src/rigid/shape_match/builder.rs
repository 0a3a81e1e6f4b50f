//! [`ShapeMatchBuilder`]: validation and the rest data of a shape-matching body.

use super::contacts::Scratch;
use super::{centroid, inertia, ShapeMatchBody, ShapeMatchParameters};
use crate::error::{PliantError, Result};
use crate::math::{is_finite, outer, Matrix, Pose, Real, Vector};
use crate::mesh::{Mass, TriMesh};
use crate::rigid::RigidReport;
use crate::validate::{
    check_body_size, check_mass, check_pose, check_vector, checked_inverse_inertia, extent,
};
use crate::world::{Lifecycle, ParticleState};

/// Builds a [`ShapeMatchBody`].
pub struct ShapeMatchBuilder {
    particles: Vec<Vector>,
    triangles: Vec<[u32; 3]>,
    mass: Mass,
    pose: Pose,
    linvel: Vector,
    angvel: Vector,
    params: ShapeMatchParameters,
}

impl ShapeMatchBuilder {
    /// How the particle masses are given (see [`Mass`]); the shorthands below set it too.
    /// Default `Mass::PerVertex(1.0)`. Every particle stands for an equal share of the body:
    /// [`Mass::Total`] splits the total equally, and [`Mass::Density`] (kg/m³) needs a closed
    /// mesh (its volume, split equally).
    pub fn mass(mut self, mass: Mass) -> Self {
        self.mass = mass;
        self
    }

    /// Per-particle masses (kg).
    pub fn masses(self, masses: Vec<Real>) -> Self {
        self.mass(Mass::List(masses))
    }

    /// Total mass (kg), shared equally by the particles.
    pub fn total_mass(self, total: Real) -> Self {
        self.mass(Mass::Total(total))
    }

    /// The same mass (kg) for every particle.
    pub fn vertex_mass(self, m: Real) -> Self {
        self.mass(Mass::PerVertex(m))
    }

    /// A uniform density (kg/m³) over the volume of the closed mesh the body was built from.
    pub fn density(self, rho: Real) -> Self {
        self.mass(Mass::Density(rho))
    }

    /// Placement of the particles' coordinate frame in the world. Default identity.
    pub fn pose(mut self, pose: Pose) -> Self {
        self.pose = pose;
        self
    }

    /// Initial velocity of the centre of mass (m/s). Default zero.
    pub fn linvel(mut self, v: Vector) -> Self {
        self.linvel = v;
        self
    }

    /// Initial angular velocity about the centre of mass, world frame (rad/s). Default zero.
    pub fn angvel(mut self, w: Vector) -> Self {
        self.angvel = w;
        self
    }

    /// The knobs. Default [`ShapeMatchParameters::default`].
    pub fn parameters(mut self, params: ShapeMatchParameters) -> Self {
        self.params = params;
        self
    }

    /// Validates and builds.
    ///
    /// # Errors
    /// No particles, a non-finite particle, pose or velocity, a non-positive mass, a mass list of
    /// the wrong length, collinear particles (degenerate inertia), coplanar particles with
    /// `beta > 0`, or a parameter out of range.
    pub fn build(self) -> Result<ShapeMatchBody> {
        self.params.validate()?;
        let n = self.particles.len();
        if n == 0 {
            return Err(PliantError::Empty {
                what: "particle set",
            });
        }
        if let Some(i) = self.particles.iter().position(|&p| !is_finite(p)) {
            return Err(PliantError::NonFinite {
                what: "particle",
                index: i,
            });
        }
        check_vector("velocity", self.linvel)?;
        check_vector("angular velocity", self.angvel)?;
        check_pose(&self.pose)?;
        let size = extent(&self.particles);
        check_body_size(size)?;
        // Each particle stands for an equal share of the body.
        let measure = match self.mass {
            Mass::Density(_) => TriMesh::new(self.particles.clone(), self.triangles.clone())
                .and_then(|m| m.mass_properties(1.0))
                .map(|p| p.volume)
                .map_err(|_| PliantError::BadParameter {
                    name: "density",
                    value: 0.0,
                    expected: "a closed mesh (use ShapeMatchBody::builder with a closed TriMesh)",
                })?,
            _ => n as Real,
        };
        let masses = self
            .mass
            .vertex_masses(&vec![measure / n as Real; n], measure)?;
        let total_mass: Real = masses.iter().sum();
        check_mass("shape-matching body", total_mass)?;
        let world: Vec<Vector> = self
            .particles
            .iter()
            .map(|&p| self.pose.transform_point(p))
            .collect();
        let c = centroid(&world, &masses, total_mass);
        // Rest offsets in the initial orientation: matching finds the rotation since the start.
        let rest: Vec<Vector> = world.iter().map(|&x| x - c).collect();
        checked_inverse_inertia(inertia(&rest, &masses))?;
        let mut aqq = Matrix::ZERO;
        for (&r, &m) in rest.iter().zip(&masses) {
            aqq += outer(r, r) * m;
        }
        let scale = aqq.col(0).length() + aqq.col(1).length() + aqq.col(2).length();
        let inv_aqq = (aqq.determinant().abs() > 1.0e-9 * scale.powi(3)).then(|| aqq.inverse());
        if self.params.beta > 0.0 && inv_aqq.is_none() {
            return Err(PliantError::BadParameter {
                name: "beta",
                value: self.params.beta,
                expected: "0 for coplanar particles (deformable matching needs a volume)",
            });
        }
        let velocities: Vec<Vector> = world
            .iter()
            .map(|&x| self.linvel + self.angvel.cross(x - c))
            .collect();
        let state = ParticleState::new(world, velocities);
        Ok(ShapeMatchBody {
            rest,
            inv_masses: masses.iter().map(|&m| 1.0 / m).collect(),
            masses,
            total_mass,
            size,
            inv_aqq,
            triangles: self.triangles,
            params: self.params,
            life: Lifecycle::new(&state),
            state,
            report: RigidReport::default(),
            candidates: Vec::new(),
            contacts: Default::default(),
            scratch: Scratch::default(),
            sleep: Default::default(),
        })
    }
}

impl ShapeMatchBody {
    /// Starts building a body from bare particle positions (in the frame set by
    /// [`ShapeMatchBuilder::pose`]); nothing is drawn for it.
    pub fn builder_from_points(particles: Vec<Vector>) -> ShapeMatchBuilder {
        ShapeMatchBuilder {
            particles,
            triangles: Vec::new(),
            mass: Mass::PerVertex(1.0),
            pose: Pose::IDENTITY,
            linvel: Vector::ZERO,
            angvel: Vector::ZERO,
            params: ShapeMatchParameters::default(),
        }
    }

    /// Starts building a body whose particles are `mesh`'s vertices (its triangles are kept for
    /// display).
    pub fn builder(mesh: TriMesh) -> ShapeMatchBuilder {
        let (positions, triangles) = mesh.into_parts();
        ShapeMatchBuilder {
            triangles,
            ..Self::builder_from_points(positions)
        }
    }
}
