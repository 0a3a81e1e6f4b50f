//! [`ImpulseBodyBuilder`]: validation, mass properties and the initial state of an
//! [`ImpulseBody`].

use super::{ImpulseBody, ImpulseParameters, MassModel, RigidState};
use crate::coupling::rigid::RigidContacts;
use crate::error::{check_param, Result};
use crate::math::{Matrix, Pose, Real, Vector};
use crate::mesh::TriMesh;
use crate::rigid::RigidReport;
use crate::validate::{
    check_body_size, check_mass, check_pose, check_vector, checked_inverse_inertia, extent,
};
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
    /// A non-closed mesh with [`MassModel::Solid`], a non-positive or overflowing mass or
    /// density, a non-finite or degenerate inertia tensor or centre of mass, a non-finite pose
    /// or velocity, a rotation that is not a unit quaternion, a body smaller than
    /// [`MIN_BODY_SIZE`](crate::validate::MIN_BODY_SIZE), or a parameter out of range (the
    /// shared checks of [`crate::validate`]).
    pub fn build(self) -> Result<ImpulseBody> {
        self.params.validate()?;
        check_vector("velocity", self.linvel)?;
        check_vector("angular velocity", self.angvel)?;
        check_pose(&self.pose)?;
        let positions = self.mesh.positions();
        // First: a body too small for f32 also has an inertia too small to invert.
        let size = extent(positions);
        check_body_size(size)?;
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
            } => {
                check_vector("center of mass", center_of_mass)?;
                (mass, center_of_mass, inertia)
            }
        };
        check_mass("impulse body", mass)?;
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
            size,
            params: self.params,
            state,
            life: Lifecycle::new(&state),
            report: RigidReport::default(),
            contacts: RigidContacts::default(),
            candidates: Vec::new(),
            rotated: Vec::with_capacity(n),
            published: Default::default(),
            sleep: Default::default(),
        })
    }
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
