//! Building a cloth: [`ClothBuilder`] (mesh, masses, pose, pins, initial velocity, knobs) and
//! the pins it sets up.

use std::path::Path;

use rapier3d::dynamics::RigidBodyHandle;

use super::params::{ClothParameters, ClothSolver, SpectralRadius};
use super::rest::ClothRest;
use super::state::{Cloth, ClothReport, ClothState};
use super::workspace::{RhoState, Workspace};
use crate::error::{PliantError, Result};
use crate::math::{is_finite, Pose, Real, Vector};
use crate::mesh::{Mass, TriMesh};
use crate::validate::{check_body_size, check_pose, extent};
use crate::world::Lifecycle;

/// Where a pinned vertex is held.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum PinTarget {
    /// Fixed at a world position (m).
    Fixed(Vector),
    /// Attached to a rapier rigid body at `local` (m, in the body's frame): the vertex follows
    /// the body (interpolated between the body's last two poses over the substeps), and a
    /// dynamic body receives the impulse that holds the vertex (the cloth's pull, its weight).
    Body {
        /// The body.
        body: RigidBodyHandle,
        /// Anchor in the body's local frame (m).
        local: Vector,
    },
}

/// A pinned vertex.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Pin {
    /// The vertex index.
    pub vertex: u32,
    /// Where it is held.
    pub target: PinTarget,
}

/// Builds a [`Cloth`]: from a grid, a [`TriMesh`] or an OBJ file.
pub struct ClothBuilder {
    mesh: std::result::Result<TriMesh, PliantError>,
    bending: bool,
    mass: Mass,
    pose: Pose,
    pins: Vec<(u32, PinRequest)>,
    linvel: Vector,
    params: ClothParameters,
}

/// A pin as the builder was asked for it (resolved against the posed mesh in `build`).
enum PinRequest {
    /// At the vertex's initial position.
    Here,
    /// At a world position, or on a body at a local anchor.
    At(PinTarget),
    /// On a body, where the vertex starts, given the body's pose.
    BodyHere(RigidBodyHandle, Pose),
}

impl ClothBuilder {
    fn with_mesh(mesh: Result<TriMesh>) -> Self {
        Self {
            mesh,
            bending: false,
            mass: Mass::PerVertex(1.0),
            pose: Pose::IDENTITY,
            pins: Vec::new(),
            linvel: Vector::ZERO,
            params: ClothParameters::default(),
        }
    }

    /// A cloth from any triangle mesh: one stretch spring per unique edge.
    pub fn from_mesh(mesh: TriMesh) -> Self {
        Self::with_mesh(Ok(mesh))
    }

    /// A cloth from vertex positions and triangles, validated as by [`TriMesh::new`] when
    /// building.
    pub fn from_parts(positions: Vec<Vector>, triangles: Vec<[u32; 3]>) -> Self {
        Self::with_mesh(TriMesh::new(positions, triangles))
    }

    /// A cloth from a Wavefront OBJ file (see [`TriMesh::load_obj`]).
    pub fn from_obj(path: impl AsRef<Path>) -> Self {
        Self::with_mesh(TriMesh::load_obj(path))
    }

    /// A cloth from a rectangular grid of `nu x nv` vertices ([`TriMesh::grid`]): vertex
    /// `r * nu + c` at `origin + c * du + r * dv` (m), facing `dv x du`;
    /// `3 (nu - 1)(nv - 1) + (nu - 1) + (nv - 1)` springs.
    pub fn grid(origin: Vector, du: Vector, dv: Vector, nu: u32, nv: u32) -> Self {
        Self::with_mesh(TriMesh::grid(origin, du, dv, nu, nv))
    }

    /// The classic mass-spring cloth exercise (implicit Euler with Jacobi iterations and
    /// Chebyshev acceleration, Wang 2015): 21 x 21 vertices over a horizontal
    /// 10 x 10 m square at height `y` (x and z in `[-5, 5]`), 1 kg per vertex, vertices 0 and
    /// 20 (the two ends of the row at `z = -5`) pinned where they are; 441 vertices, 800
    /// triangles, 1240 springs, no bending springs; the parameters are
    /// [`ClothParameters::classic`] (`k = 8000`, air drag 0.99 per 1/30 s, vertex contacts).
    pub fn classic(y: Real) -> Self {
        Self::grid(
            Vector::new(-5.0, y, -5.0),
            Vector::new(0.5, 0.0, 0.0),
            Vector::new(0.0, 0.0, 0.5),
            21,
            21,
        )
        .vertex_mass(1.0)
        .pin(0)
        .pin(20)
        .parameters(ClothParameters::classic())
    }

    /// Adds bending springs between the opposite vertices of every edge shared by two
    /// triangles. Default off. Their stiffness is
    /// [`ClothParameters::bending_stiffness`]. Cost: about one more spring per edge.
    pub fn bending(mut self, on: bool) -> Self {
        self.bending = on;
        self
    }

    /// How the vertex masses are given (see [`Mass`]); the shorthands below set it too.
    /// Default `Mass::PerVertex(1.0)` (the classic scene). Not yet an areal density: a cloth of
    /// fabric weight (0.3 kg/m², 12 g per vertex on a 0.2 m grid) at the default stiffness and
    /// 1/60 s is far stiffer than its mass (`4 k` is about 700 times `m / h^2` on the solver's
    /// diagonal), so the 32 Jacobi iterations of a substep leave most of the residual (0.4–0.6
    /// of it on the coupling suite's trampoline): the cloth sags 0.6–0.9 m under its own weight
    /// and a 10 kg box tears through (strain 2.1–2.3), with more substeps or iterations too, and
    /// the contacts after the solve let the box drag the light vertices along. Pass
    /// [`ClothBuilder::density`] where a light cloth is wanted (with a lower
    /// [`ClothParameters::stiffness`] or more substeps), for example a flag or a cape. With
    /// [`ClothParameters::max_stiffness_ratio`] and [`ClothParameters::co_integrate`] such a
    /// cloth converges and catches heavy bodies without a cut, but its solver steps grow as
    /// its cells shrink (7 per frame on a 0.2 m grid, 39 on a 64 x 64 grid over 2 m) and a heavy
    /// body keeps bouncing on it: that is why the default is not yet a fabric weight.
    ///
    /// - [`Mass::Density`]: an areal density (kg/m²); each triangle gives a third of its area
    ///   times the density to each corner (lumped mass).
    /// - [`Mass::Total`]: a total mass (kg), shared equally by the vertices (not by area).
    /// - [`Mass::PerVertex`], [`Mass::List`]: as given.
    pub fn mass(mut self, mass: Mass) -> Self {
        self.mass = mass;
        self
    }

    /// Masses from an areal density (kg/m²): each triangle gives `rho A / 3` to each corner.
    pub fn density(mut self, rho: Real) -> Self {
        self.mass = Mass::Density(rho);
        self
    }

    /// The same mass (kg) for every vertex. The default, with 1 kg (the classic scene).
    pub fn vertex_mass(mut self, m: Real) -> Self {
        self.mass = Mass::PerVertex(m);
        self
    }

    /// Total mass (kg), shared equally by the vertices.
    pub fn total_mass(mut self, m: Real) -> Self {
        self.mass = Mass::Total(m);
        self
    }

    /// One mass (kg) per vertex.
    pub fn masses(mut self, masses: Vec<Real>) -> Self {
        self.mass = Mass::List(masses);
        self
    }

    /// Placement of the mesh in the world: its vertices (and the rest shape, so the pose moves
    /// the cloth without deforming it) are transformed by `pose`. Pins given by vertex
    /// ([`ClothBuilder::pin`], [`ClothBuilder::attach_here`]) hold the posed vertex; positions
    /// and anchors given explicitly ([`ClothBuilder::pin_at`], [`ClothBuilder::attach`]) are
    /// not transformed. Default identity.
    pub fn pose(mut self, pose: Pose) -> Self {
        self.pose = pose;
        self
    }

    /// Pins `vertex` at its initial position.
    pub fn pin(mut self, vertex: u32) -> Self {
        self.pins.push((vertex, PinRequest::Here));
        self
    }

    /// Pins `vertex` at a world position (m); it starts there.
    pub fn pin_at(mut self, vertex: u32, position: Vector) -> Self {
        self.pins
            .push((vertex, PinRequest::At(PinTarget::Fixed(position))));
        self
    }

    /// Attaches `vertex` to `body` at `local` (m, the body's frame). The vertex is moved to the
    /// anchor at the first step.
    pub fn attach(mut self, vertex: u32, body: RigidBodyHandle, local: Vector) -> Self {
        self.pins
            .push((vertex, PinRequest::At(PinTarget::Body { body, local })));
        self
    }

    /// Attaches `vertex` to `body` where it is now, given the body's current pose (for example
    /// `*world.physics.bodies[body].position()`).
    pub fn attach_here(mut self, vertex: u32, body: RigidBodyHandle, body_pose: &Pose) -> Self {
        self.pins
            .push((vertex, PinRequest::BodyHere(body, *body_pose)));
        self
    }

    /// Initial velocity of every free vertex (m/s). Default zero.
    pub fn linvel(mut self, v: Vector) -> Self {
        self.linvel = v;
        self
    }

    /// The knobs. Default [`ClothParameters::default`].
    pub fn parameters(mut self, params: ClothParameters) -> Self {
        self.params = params;
        self
    }

    /// Validates and builds.
    ///
    /// # Errors
    /// The mesh's errors ([`TriMesh::new`]: empty, non-finite vertex, bad index, degenerate
    /// triangle); [`PliantError::Degenerate`] (`"spring"`) for a zero-length spring;
    /// [`PliantError::BadIndex`] (`"pin"`) for a pin out of range;
    /// [`PliantError::NonFinite`] for a pin position, the pose or the velocity (and the mesh is
    /// validated again, so one made non-finite through [`TriMesh::positions_mut`] is refused);
    /// [`PliantError::BadParameter`] for a mesh outside the sizes `f32` can step
    /// ([`crate::validate::MIN_BODY_SIZE`], [`crate::validate::MAX_BODY_SIZE`]: `"body size"`)
    /// or a rotation that is not a unit quaternion (`"pose.rotation"`);
    /// [`PliantError::NonPositiveMass`]; [`PliantError::BadParameter`] for a parameter or a mass
    /// list of the wrong length.
    pub fn build(self) -> Result<Cloth> {
        self.params.validate()?;
        let mesh = self.mesh?;
        // Again: a mesh given whole may have been edited through `positions_mut`.
        mesh.validate()?;
        check_body_size(extent(mesh.positions()))?;
        check_pose(&self.pose)?;
        // The identity is skipped, so that a cloth without a pose keeps its mesh bit for bit.
        let mesh = if self.pose == Pose::IDENTITY {
            mesh
        } else {
            mesh.transformed(&self.pose)
        };
        let n = mesh.num_vertices();
        let masses = match self.mass {
            Mass::Density(_) => {
                let lumped = lumped_areas(&mesh);
                let area = lumped.iter().sum();
                self.mass.vertex_masses(&lumped, area)?
            }
            // Equal shares, as a point cloud: `m * 1 / n` is `m / n` bit for bit.
            mass => mass.vertex_masses(&vec![1.0; n], n as Real)?,
        };
        let rest = ClothRest::new(&mesh, self.bending, masses)?;
        if !is_finite(self.linvel) {
            return Err(PliantError::NonFinite {
                what: "velocity",
                index: 0,
            });
        }
        let mut positions = mesh.positions().to_vec();
        let mut pins: Vec<Pin> = Vec::with_capacity(self.pins.len());
        for (index, (vertex, target)) in self.pins.into_iter().enumerate() {
            if vertex as usize >= n {
                return Err(PliantError::BadIndex {
                    element: "pin",
                    index,
                    vertex: vertex as usize,
                    count: n,
                });
            }
            let target = match target {
                PinRequest::Here => PinTarget::Fixed(positions[vertex as usize]),
                PinRequest::BodyHere(body, body_pose) => PinTarget::Body {
                    body,
                    local: body_pose.inverse_transform_point(mesh.positions()[vertex as usize]),
                },
                PinRequest::At(PinTarget::Fixed(p)) => {
                    if !is_finite(p) {
                        return Err(PliantError::NonFinite {
                            what: "pin position",
                            index,
                        });
                    }
                    positions[vertex as usize] = p;
                    PinTarget::Fixed(p)
                }
                PinRequest::At(PinTarget::Body { body, local }) => {
                    if !is_finite(local) {
                        return Err(PliantError::NonFinite {
                            what: "pin anchor",
                            index,
                        });
                    }
                    PinTarget::Body { body, local }
                }
            };
            // A later pin of the same vertex replaces the earlier one.
            pins.retain(|p| p.vertex != vertex);
            pins.push(Pin { vertex, target });
        }
        let mut inv_mass: Vec<Real> = rest.masses.iter().map(|m| 1.0 / m).collect();
        for p in &pins {
            inv_mass[p.vertex as usize] = 0.0;
        }
        let velocities: Vec<Vector> = inv_mass
            .iter()
            .map(|&w| if w > 0.0 { self.linvel } else { Vector::ZERO })
            .collect();
        let pin_last = pins.iter().map(|p| positions[p.vertex as usize]).collect();
        let rho_estimate = match self.params.solver {
            ClothSolver::Implicit {
                chebyshev: Some(c), ..
            } => match c.rho {
                SpectralRadius::Estimated { initial, .. }
                | SpectralRadius::Adaptive { initial, .. } => initial,
                SpectralRadius::Fixed(r) => r,
            },
            _ => 0.98,
        };
        let mut ws = Workspace::default();
        ws.resize(n, rest.inc_other.len());
        let state = ClothState {
            positions: positions.clone(),
            velocities,
        };
        Ok(Cloth {
            life: Lifecycle::new(&state),
            x_start: positions.clone(),
            pbd_next: positions,
            state,
            inv_mass,
            pins,
            pin_last,
            rest,
            params: self.params,
            report: ClothReport::default(),
            rho_state: RhoState::new(rho_estimate),
            history: Vec::new(),
            ws,
            candidates: Vec::new(),
            clamps: Vec::new(),
            tethers: Default::default(),
            self_contact: Default::default(),
            frame: None,
            sleep: crate::world::SleepState::default(),
            color: [200, 70, 60],
            shadows: Default::default(),
            carried_last: Vec::new(),
            shifts: Vec::new(),
        })
    }
}

/// Each vertex's lumped area (m²): a third of the area of each triangle it is a corner of.
fn lumped_areas(mesh: &TriMesh) -> Vec<Real> {
    let x = mesh.positions();
    let mut lumped = vec![0.0; mesh.num_vertices()];
    for t in mesh.triangles() {
        let [a, b, c] = t.map(|v| x[v as usize]);
        let third = (b - a).cross(c - a).length() / 6.0;
        for v in t {
            lumped[*v as usize] += third;
        }
    }
    lumped
}
