//! [`ImpulseBodyBuilder`]: validation, mass properties and the initial state of an
//! [`ImpulseBody`].

use super::{ImpulseBody, ImpulseParameters, MassModel, RigidState};
use crate::coupling::rigid::RigidContacts;
use crate::error::{check_param, PliantError, Result};
use crate::math::{is_finite, to_na64, Matrix, Pose, Real, Vector};
use crate::mesh::TriMesh;
use crate::rigid::RigidReport;
use crate::world::Lifecycle;

/// Builds an [`ImpulseBody`] from a mesh.
pub struct ImpulseBodyBuilder {
    mesh: TriMesh,
    mass: MassModel,
    pose: Pose,
    linvel: Vector,
    angvel: Vector,
    params: ImpulseParameters,
}

impl ImpulseBodyBuilder {
    /// How mass and inertia are computed. Default: [`MassModel::Solid`] at 1000 kg/m³.
    pub fn mass_model(mut self, mass: MassModel) -> Self {
        self.mass = mass;
        self
    }

    /// Shorthand for [`MassModel::Solid`] with `density` (kg/m³).
    pub fn density(self, density: Real) -> Self {
        self.mass_model(MassModel::Solid { density })
    }

    /// Placement of the mesh's coordinate frame in the world. Default: identity.
    pub fn pose(mut self, pose: Pose) -> Self {
        self.pose = pose;
        self
    }

    /// Initial linear velocity of the centre of mass (m/s). Default zero.
    pub fn linvel(mut self, v: Vector) -> Self {
        self.linvel = v;
        self
    }

    /// Initial angular velocity, world frame (rad/s). Default zero.
    pub fn angvel(mut self, w: Vector) -> Self {
        self.angvel = w;
        self
    }

    /// The knobs. Default [`ImpulseParameters::default`].
    pub fn parameters(mut self, params: ImpulseParameters) -> Self {
        self.params = params;
        self
    }

    /// Validates and builds.
    ///
    /// # Errors
    /// A non-closed mesh with [`MassModel::Solid`], a non-positive mass or density, a degenerate
    /// inertia tensor, non-finite pose or velocities, or a parameter out of range.
    pub fn build(self) -> Result<ImpulseBody> {
        self.params.validate()?;
        for (what, v) in [("velocity", self.linvel), ("angular velocity", self.angvel)] {
            if !is_finite(v) {
                return Err(PliantError::NonFinite { what, index: 0 });
            }
        }
        if !is_finite(self.pose.translation) || !self.pose.rotation.is_finite() {
            return Err(PliantError::NonFinite {
                what: "pose",
                index: 0,
            });
        }
        let positions = self.mesh.positions();
        let (mass, com_local, inertia) = match self.mass {
            MassModel::Solid { density } => {
                let mp = self.mesh.mass_properties(density)?;
                (mp.mass, mp.center_of_mass, mp.inertia)
            }
            MassModel::Vertices { total_mass } => {
                check_param("total_mass", total_mass, "> 0", |m| m > 0.0)?;
                let m = total_mass / positions.len() as Real;
                let com = positions.iter().copied().sum::<Vector>() / positions.len() as Real;
                let mut inertia = Matrix::ZERO;
                for &p in positions {
                    let r = p - com;
                    inertia +=
                        (Matrix::IDENTITY * r.length_squared() - crate::math::outer(r, r)) * m;
                }
                (total_mass, com, inertia)
            }
            MassModel::Explicit {
                mass,
                center_of_mass,
                inertia,
            } => (mass, center_of_mass, inertia),
        };
        if !(mass.is_finite() && mass > 0.0) {
            return Err(PliantError::NonPositiveMass {
                what: "impulse body".into(),
                value: mass,
            });
        }
        let inv_inertia = checked_inverse_inertia(inertia)?;
        let offsets: Vec<Vector> = positions.iter().map(|&p| p - com_local).collect();
        let state = RigidState {
            center_of_mass: self.pose.transform_point(com_local),
            rotation: self.pose.rotation,
            linvel: self.linvel,
            angvel: self.angvel,
        };
        let n = offsets.len();
        Ok(ImpulseBody {
            offsets,
            triangles: self.mesh.triangles().to_vec(),
            mass,
            inertia,
            inv_inertia,
            com_local,
            params: self.params,
            state,
            life: Lifecycle::new(&state),
            report: RigidReport::default(),
            contacts: RigidContacts::default(),
            candidates: Vec::new(),
            rotated: Vec::with_capacity(n),
            published: Default::default(),
        })
    }
}

/// Inverse of a symmetric inertia tensor, refusing one that is not positive definite.
pub(crate) fn checked_inverse_inertia(inertia: Matrix) -> Result<Matrix> {
    let eig = to_na64(inertia).symmetric_eigen().eigenvalues;
    let smallest = eig.min();
    let largest = eig.max();
    if !(smallest.is_finite() && largest.is_finite()) || smallest <= 1.0e-9 * largest.max(1e-30) {
        return Err(PliantError::DegenerateInertia {
            smallest: smallest as Real,
            largest: largest as Real,
        });
    }
    Ok(inertia.inverse())
}

impl ImpulseBody {
    /// Starts building a body from `mesh` (its vertices collide; its triangles are for display
    /// and, with [`MassModel::Solid`], for the mass properties).
    pub fn builder(mesh: TriMesh) -> ImpulseBodyBuilder {
        ImpulseBodyBuilder {
            mesh,
            mass: MassModel::default(),
            pose: Pose::IDENTITY,
            linvel: Vector::ZERO,
            angvel: Vector::ZERO,
            params: ImpulseParameters::default(),
        }
    }
}
