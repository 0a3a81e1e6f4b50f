//! The impulse-method rigid body: per-vertex persistent contacts solved by warm-started
//! sequential impulses each substep (Mirtich and Canny 1995, "Impulse-based simulation of rigid
//! bodies"; the contact solve is [`crate::coupling::rigid`]'s).

use rapier3d::geometry::{ColliderHandle, InteractionGroups};

use super::{damping_factor, integrate_rotation, RigidReport};
use crate::collision::ContactMaterial;
use crate::coupling::particle_candidates;
use crate::coupling::rigid::{Contact, Responder, RigidContacts, SolveParams};
use crate::error::{check_param, PliantError, Result};
use crate::math::{cross_matrix, is_finite, to_na64, Matrix, Pose, Real, Rotation, Vector};
use crate::mesh::TriMesh;
use crate::mesh::{FrameMesh, MeshKind};
use crate::world::{Diagnostics, Effect, Health, Lifecycle, Measure, Rollback, StepContext};

/// Where an [`ImpulseBody`]'s mass and inertia come from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MassModel {
    /// A solid of uniform `density` (kg/m³) bounded by the (closed) mesh, by exact volume
    /// integrals: the same mass and inertia rapier gives a collider of that shape and density.
    Solid {
        /// Density in kg/m³.
        density: Real,
    },
    /// The classic exercise's model: equal point masses at the mesh vertices, `total_mass` kg in
    /// all, `I = sum m (|r|^2 Id - r r^T)`. The mesh need not be closed.
    Vertices {
        /// Total mass in kg.
        total_mass: Real,
    },
    /// Given directly.
    Explicit {
        /// Mass in kg.
        mass: Real,
        /// Centre of mass in mesh coordinates (m).
        center_of_mass: Vector,
        /// Inertia tensor about the centre of mass, mesh axes (kg m²).
        inertia: Matrix,
    },
}

impl Default for MassModel {
    fn default() -> Self {
        MassModel::Solid { density: 1000.0 }
    }
}

/// The accuracy and contact knobs of an [`ImpulseBody`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImpulseParameters {
    /// Restitution and friction, combined with each collider's by rapier's rules.
    /// Default: rapier's collider defaults (restitution `0.0`, friction `0.5`, both `Average`),
    /// so a pliant body behaves like a rapier body of the same shape;
    /// [`ImpulseParameters::classic`] has the classic exercise's `0.5` and `0.2`.
    pub material: ContactMaterial,
    /// Linear damping (1/s), applied as rapier does: `v *= 1 / (1 + dt c)` per substep.
    /// Default `0.0` (rapier's default); the classic exercise's `0.0667` (per-step decay 0.999 at
    /// dt = 0.015) is in [`ImpulseParameters::classic`]. Damping acts on the body's motion: it
    /// slows a sliding or falling body too (`0.0667` takes 7 % off a 3 m/s² slide at 3 m/s).
    pub linear_damping: Real,
    /// Angular damping (1/s), as `linear_damping`. Default `0.0` (rapier's); classic `1.36`,
    /// the per-step decay 0.98 at dt = 0.015.
    pub angular_damping: Real,
    /// Resting-contact threshold (m/s): below this approach speed a contact gets no restitution,
    /// which stops the jitter of a body at rest. `None` (default) uses `3 |g| dt_sub`, three
    /// substeps' worth of gravity; `Some(0.0)` switches it off.
    pub resting_speed: Option<Real>,
    /// Gauss-Seidel passes over the substep's contacts, for velocities and for positions.
    /// Default `10`. Cost: linear in the contacts, and the passes stop once the impulses stop
    /// changing (a warm-started resting body takes one or two); accuracy: with several contacts
    /// (a face landing or resting flat, a body on a ramp) fewer passes under-resolve the bounce
    /// and the friction (4 passes: the flat-drop apex 5 % high, the tumbling launch on another
    /// face).
    pub contact_iterations: u32,
    /// Substeps per frame (each: gravity, damping, contacts, integration). Default `4`, as
    /// rapier's default `num_solver_iterations`. Cost: linear; accuracy: the penetration depth at
    /// an impact and the bounce height error shrink with the substep.
    pub substeps: u32,
    /// Fraction (0..=1) of the penetration depth removed by moving the body out along the contact
    /// normal after each contact. Default `1.0`; `0.0` is the classic method without projection
    /// (vertices then rest a little inside the collider).
    pub position_correction: Real,
    /// Penetration depth (m) left uncorrected, as rapier's allowed linear error: correcting the
    /// tiny penetrations of a resting or sliding body would turn its rocking into lift (and
    /// extra friction). Default `0.001`.
    pub penetration_slop: Real,
    /// Multiplier on rapier's gravity. Default `1.0`.
    pub gravity_scale: Real,
    /// Which colliders this body collides with, as rapier's collision groups. Default: all.
    pub groups: InteractionGroups,
}

impl Default for ImpulseParameters {
    fn default() -> Self {
        Self {
            material: ContactMaterial::default(),
            linear_damping: 0.0,
            angular_damping: 0.0,
            resting_speed: None,
            contact_iterations: 10,
            substeps: 4,
            position_correction: 1.0,
            penetration_slop: 1.0e-3,
            gravity_scale: 1.0,
            groups: InteractionGroups::all(),
        }
    }
}

impl ImpulseParameters {
    /// The classic "angry bunny" exercise's settings (the defaults before the coupling work of
    /// issue 11): restitution `0.5`, friction `0.2`, linear damping `0.0667`, angular damping
    /// `1.36`; the rest as [`ImpulseParameters::default`].
    pub fn classic() -> Self {
        Self {
            material: ContactMaterial {
                restitution: 0.5,
                friction: 0.2,
                ..ContactMaterial::default()
            },
            linear_damping: 0.0667,
            angular_damping: 1.36,
            ..Self::default()
        }
    }

    /// Checks every knob (also done before every step: a bad value set between steps stops
    /// the body with the reason).
    ///
    /// # Errors
    /// [`PliantError::BadParameter`] naming the knob.
    pub fn validate(&self) -> Result<()> {
        self.material.validate()?;
        check_param("linear_damping", self.linear_damping, ">= 0", |x| x >= 0.0)?;
        check_param("angular_damping", self.angular_damping, ">= 0", |x| {
            x >= 0.0
        })?;
        if let Some(r) = self.resting_speed {
            check_param("resting_speed", r, ">= 0", |x| x >= 0.0)?;
        }
        check_param("substeps", self.substeps as Real, ">= 1", |x| x >= 1.0)?;
        check_param(
            "contact_iterations",
            self.contact_iterations as Real,
            ">= 1",
            |x| x >= 1.0,
        )?;
        check_param(
            "position_correction",
            self.position_correction,
            "in [0, 1]",
            |x| (0.0..=1.0).contains(&x),
        )?;
        check_param("penetration_slop", self.penetration_slop, ">= 0", |x| {
            x >= 0.0
        })?;
        check_param("gravity_scale", self.gravity_scale, "finite", |_| true)
    }
}

/// Position, orientation and velocities of a rigid body.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RigidState {
    /// World position of the centre of mass (m).
    pub center_of_mass: Vector,
    /// Orientation (mesh axes to world).
    pub rotation: Rotation,
    /// Linear velocity of the centre of mass (m/s).
    pub linvel: Vector,
    /// Angular velocity, world frame (rad/s).
    pub angvel: Vector,
}

impl Rollback for RigidState {
    fn is_finite(&self) -> bool {
        is_finite(self.center_of_mass)
            && is_finite(self.linvel)
            && is_finite(self.angvel)
            && self.rotation.is_finite()
    }

    fn copy_into(&self, out: &mut Self) {
        *out = *self;
    }

    fn come_to_rest(&mut self) {
        self.linvel = Vector::ZERO;
        self.angvel = Vector::ZERO;
    }
}

/// A rigid body made of mesh vertices, integrated by pliant with the impulse method
/// (Mirtich and Canny 1995) and colliding vertex by vertex with every rapier collider.
///
/// Per substep: gravity and damping; every vertex inside a collider (`phi < 0`) is a contact,
/// kept from substep to substep and frame to frame with its accumulated impulse; the contacts
/// are solved together by projected Gauss-Seidel on velocities, warm-started from the kept
/// impulses (normal impulse `>= 0` towards the restitution target, Coulomb friction on the
/// accumulated impulse, `K = K_self + K_collider` where the collider's term is zero unless it is
/// a dynamic rapier body, which receives the reactions at the contact points); a position pass
/// pushes the depth beyond `penetration_slop` out (moving and turning the body); then
/// `x += dt v`, `q += dt/2 [0, w] q`. Before rapier's step the body pushes its last substep's
/// reactions on dynamic rapier bodies as forces (see
/// [the coupling layer](crate::coupling#rigid-bodies-impulsebody-and-shapematchbody)), so a
/// body resting on a rapier box is carried by rapier's own contacts under that box.
pub struct ImpulseBody {
    /// Vertex offsets from the centre of mass, mesh axes.
    offsets: Vec<Vector>,
    triangles: Vec<[u32; 3]>,
    mass: Real,
    /// Inertia about the centre of mass, mesh axes, and its inverse.
    inertia: Matrix,
    inv_inertia: Matrix,
    /// Centre of mass in mesh coordinates.
    com_local: Vector,
    /// The knobs; may be changed between steps.
    pub params: ImpulseParameters,
    state: RigidState,
    life: Lifecycle<RigidState>,
    report: RigidReport,
    contacts: RigidContacts,
    // scratch
    candidates: Vec<ColliderHandle>,
    rotated: Vec<Vector>,
}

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

    /// The current state.
    pub fn state(&self) -> &RigidState {
        &self.state
    }

    /// The state, mutably and unvalidated (teleports, scripted motion, fault injection). A
    /// non-finite value stops the body at the next step.
    pub fn state_mut(&mut self) -> &mut RigidState {
        &mut self.state
    }

    /// World pose of the mesh's coordinate frame.
    pub fn pose(&self) -> Pose {
        let r = self.state.rotation;
        Pose::from_parts(self.state.center_of_mass - r * self.com_local, r)
    }

    /// World position of the centre of mass (m).
    pub fn center_of_mass(&self) -> Vector {
        self.state.center_of_mass
    }

    /// Orientation (mesh axes to world).
    pub fn rotation(&self) -> Rotation {
        self.state.rotation
    }

    /// Linear velocity of the centre of mass (m/s).
    pub fn linvel(&self) -> Vector {
        self.state.linvel
    }

    /// Angular velocity, world frame (rad/s).
    pub fn angvel(&self) -> Vector {
        self.state.angvel
    }

    /// Mass (kg).
    pub fn mass(&self) -> Real {
        self.mass
    }

    /// Inertia tensor about the centre of mass, in mesh axes (kg m²).
    pub fn local_inertia(&self) -> Matrix {
        self.inertia
    }

    /// Centre of mass in mesh coordinates (m).
    pub fn local_center_of_mass(&self) -> Vector {
        self.com_local
    }

    /// World positions of the vertices.
    pub fn world_vertices(&self) -> Vec<Vector> {
        let s = &self.state;
        self.offsets
            .iter()
            .map(|&r| s.center_of_mass + s.rotation * r)
            .collect()
    }

    /// The mesh's triangles (indices into [`ImpulseBody::world_vertices`]).
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }

    /// Kinetic plus gravitational potential energy (J) for gravity `g`, with zero potential at
    /// height 0.
    pub fn energy(&self, g: Vector) -> Real {
        let s = &self.state;
        let r = Matrix::from_quat(s.rotation);
        let i_world = r * self.inertia * r.transpose();
        0.5 * self.mass * s.linvel.length_squared() + 0.5 * s.angvel.dot(i_world * s.angvel)
            - self.mass * g.dot(s.center_of_mass)
    }

    /// What the last step measured.
    pub fn report(&self) -> &RigidReport {
        &self.report
    }

    /// Health: active, or stopped after a non-finite state.
    pub fn health(&self) -> &Health {
        self.life.health()
    }

    /// Frames stepped.
    pub fn steps(&self) -> u64 {
        self.life.steps()
    }

    fn substep(
        &mut self,
        ctx: &mut StepContext<'_>,
        dt: Real,
        gravity: Vector,
        resting: Real,
        lag: Real,
    ) {
        let p = self.params;
        let s = &mut self.state;
        s.linvel = (s.linvel + gravity * dt) * damping_factor(p.linear_damping, dt);
        s.angvel *= damping_factor(p.angular_damping, dt);

        let rot = Matrix::from_quat(s.rotation);
        let inv_i_world = rot * self.inv_inertia * rot.transpose();
        self.rotated.clear();
        self.rotated
            .extend(self.offsets.iter().map(|&r| s.rotation * r));

        let view = ctx.colliders;
        let contacts = &mut self.contacts;
        contacts.begin_substep();
        for &ch in &self.candidates {
            let Some(collider) = view.colliders().get(ch) else {
                continue;
            };
            let (e, mu) = p.material.combined_with(collider);
            for (i, &r) in self.rotated.iter().enumerate() {
                let x = s.center_of_mass + r;
                let Some(c) = view.contact_at(ch, x, 0.0, lag) else {
                    continue;
                };
                if c.distance >= 0.0 {
                    continue;
                }
                let v = s.linvel + s.angvel.cross(r);
                contacts.add(ctx, i, r, v, &c, e, mu, resting);
            }
        }
        if !contacts.contacts.is_empty() {
            self.report.contacts += contacts.contacts.len();
            let mut body = Response {
                inv_mass: 1.0 / self.mass,
                inv_inertia: inv_i_world,
                ..Response::default()
            };
            let depth = contacts.solve(
                ctx,
                &mut body,
                SolveParams {
                    iterations: p.contact_iterations,
                    dt,
                    slop: p.penetration_slop,
                    correction: p.position_correction,
                },
            );
            self.report.max_penetration = self.report.max_penetration.max(depth);
            s.linvel += body.dv;
            s.angvel += body.dw;
            s.center_of_mass += body.dx;
            s.rotation = integrate_rotation(s.rotation, body.dth, 1.0);
        } else {
            contacts.solve(ctx, &mut Response::default(), SolveParams::idle(dt));
        }

        s.center_of_mass += s.linvel * dt;
        s.rotation = integrate_rotation(s.rotation, s.angvel, dt);
    }
}

/// How an [`ImpulseBody`] responds to contact impulses within one solve: the changes of its
/// velocities and of its pose, linearised at the substep's pose.
#[derive(Default)]
struct Response {
    inv_mass: Real,
    inv_inertia: Matrix,
    dv: Vector,
    dw: Vector,
    dx: Vector,
    dth: Vector,
}

impl Responder for Response {
    fn k(&self, c: &Contact) -> Matrix {
        let rx = cross_matrix(c.offset);
        Matrix::IDENTITY * self.inv_mass - rx * self.inv_inertia * rx
    }

    fn dv(&self, c: &Contact) -> Vector {
        self.dv + self.dw.cross(c.offset)
    }

    fn apply(&mut self, c: &Contact, j: Vector) {
        self.dv += j * self.inv_mass;
        self.dw += self.inv_inertia * c.offset.cross(j);
    }

    fn dx(&self, c: &Contact) -> Vector {
        self.dx + self.dth.cross(c.offset)
    }

    fn push(&mut self, c: &Contact, p: Vector) {
        self.dx += p * self.inv_mass;
        self.dth += self.inv_inertia * c.offset.cross(p);
    }
}

impl Effect for ImpulseBody {
    fn name(&self) -> &'static str {
        "ImpulseBody"
    }

    fn is_active(&self) -> bool {
        self.life.is_active()
    }

    fn before_rigid(&mut self, ctx: &mut StepContext<'_>) {
        if self.life.is_active() {
            self.contacts.push_support(ctx);
        }
    }

    fn after_rigid(&mut self, ctx: &mut StepContext<'_>) {
        if !self.life.begin(&mut self.state) {
            return;
        }
        if let Err(e) = self.params.validate() {
            self.life
                .stop(&mut self.state, format!("bad parameters: {e}"));
            return;
        }
        self.report = RigidReport::default();
        let substeps = self.params.substeps.max(1);
        let dt = ctx.dt / substeps as Real;
        let gravity = ctx.gravity * self.params.gravity_scale;
        let resting = self
            .params
            .resting_speed
            .unwrap_or(3.0 * gravity.length() * dt);

        // Candidates once per frame: the vertices' bounds swept by this frame's motion.
        let world = self.world_vertices();
        let radius = self.offsets.iter().map(|r| r.length()).fold(0.0, Real::max);
        let sweep = (self.state.linvel.length()
            + self.state.angvel.length() * radius
            + gravity.length() * ctx.dt)
            * ctx.dt;
        particle_candidates(
            &ctx.colliders,
            &world,
            sweep + 1.0e-3,
            self.params.groups,
            &mut self.candidates,
        );

        self.contacts.begin_frame(dt);
        for k in 0..substeps {
            // Substep k meets moving colliders where they were at its time.
            let lag = (substeps - 1 - k) as Real * dt;
            self.substep(ctx, dt, gravity, resting, lag);
            if !self.state.is_finite() {
                self.life
                    .stop(&mut self.state, "state turned non-finite during a step");
                return;
            }
        }
        self.life.end();
    }

    fn frame_meshes(&self, out: &mut Vec<FrameMesh>) {
        out.push(FrameMesh::new(
            "impulse_body",
            self.world_vertices(),
            self.triangles.clone(),
            [214, 96, 77],
            MeshKind::Body,
        ));
    }

    fn diagnostics(&self) -> Diagnostics {
        let speed = Measure::new("speed", self.state.linvel.length() as f64, "m/s");
        self.report.diagnostics(self.life.health(), vec![speed])
    }
}
