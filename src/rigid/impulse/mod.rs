//! The impulse-method rigid body: per-vertex persistent contacts solved by warm-started
//! sequential impulses each substep (Mirtich and Canny 1995, "Impulse-based simulation of rigid
//! bodies"; the contact solve is [`crate::coupling::rigid`]'s).

mod builder;
mod params;
mod surface;

pub use builder::ImpulseBodyBuilder;
pub use params::{ImpulseParameters, MassModel};

use rapier3d::geometry::ColliderHandle;

use super::{damping_factor, integrate_rotation, RigidReport, SubstepClock};
use crate::coupling::particle_candidates;
use crate::coupling::rigid::{Contact, Responder, RigidContacts, SolveParams};
use crate::math::{cross_matrix, is_finite, Matrix, Pose, Real, Rotation, Vector};
use crate::mesh::{FrameMesh, MeshKind};
use crate::validate::scaled_slop;
use crate::world::sleep::{resting_bounds, sleep_methods};
use crate::world::{
    Diagnostics, Effect, Health, Lifecycle, Measure, Rollback, SleepState, StepContext,
};
use rapier3d::parry::bounding_volume::Aabb;

/// How fast (m/s) the farthest point, `radius` (m) from the centre of mass, moved over a frame
/// of `dt` seconds from state `a` to state `b`: `(|dx| + angle r) / dt` (rapier's measure of
/// its bodies' motion, by displacement).
fn rigid_displacement_rate(a: &RigidState, b: &RigidState, radius: Real, dt: Real) -> Real {
    if dt <= 0.0 {
        return 0.0;
    }
    let moved = (b.center_of_mass - a.center_of_mass).length();
    (moved + a.rotation.angle_between(b.rotation) * radius) / dt
}

/// Position, orientation and velocities of a rigid body.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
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
#[derive(Clone)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ImpulseBody {
    /// Vertex offsets from the centre of mass, mesh axes.
    pub(super) offsets: Vec<Vector>,
    pub(super) triangles: Vec<[u32; 3]>,
    pub(super) mass: Real,
    /// Inertia about the centre of mass, mesh axes, and its inverse.
    pub(super) inertia: Matrix,
    pub(super) inv_inertia: Matrix,
    /// Centre of mass in mesh coordinates.
    pub(super) com_local: Vector,
    /// The body's size (m, bounding-box diagonal), which caps the penetration slop.
    pub(super) size: Real,
    /// The knobs; may be changed between steps.
    pub params: ImpulseParameters,
    pub(super) state: RigidState,
    pub(super) life: Lifecycle<RigidState>,
    pub(super) report: RigidReport,
    pub(super) contacts: RigidContacts,
    // scratch
    pub(super) candidates: Vec<ColliderHandle>,
    pub(super) rotated: Vec<Vector>,
    /// The vertex buffers of its published surface.
    pub(super) published: surface::Published,
    /// Asleep or awake, and for how long it has been still.
    pub(super) sleep: SleepState<ImpulseParameters>,
}

impl ImpulseBody {
    /// The current state.
    pub fn state(&self) -> &RigidState {
        &self.state
    }

    /// The state, mutably and unvalidated (teleports, scripted motion, fault injection). A
    /// non-finite value stops the body at the next step.
    pub fn state_mut(&mut self) -> &mut RigidState {
        self.sleep.wake();
        &mut self.state
    }

    /// Whether the body is asleep ([`ImpulseParameters::sleep`]): its frames then cost one
    /// query of rapier's broad phase.
    pub fn is_asleep(&self) -> bool {
        self.sleep.is_asleep()
    }

    /// Wakes the body (and, at its next frame, the rapier bodies that fell asleep with it).
    /// Changing [`ImpulseBody::params`] or [`ImpulseBody::state_mut`] wakes it too.
    pub fn wake(&mut self) {
        self.sleep.wake();
    }

    /// The box in which a moving rapier body wakes the sleeping body: its vertices' box grown
    /// by a frame of gravity's fall and 1 mm (the candidates' box at rest).
    fn sleep_bounds(&self, ctx: &StepContext<'_>) -> Option<Aabb> {
        resting_bounds(
            &self.world_vertices(),
            ctx,
            self.params.gravity_scale,
            1.0e-3,
        )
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
                let Some(c) = view.contact_at(ch, x, p.contact_margin, lag) else {
                    continue;
                };
                // Penetrating, or within the margin (speculative).
                if c.distance >= p.contact_margin {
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
                    slop: scaled_slop(p.penetration_slop, self.size),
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
    #[cfg(feature = "serde")]
    fn to_saved(&self) -> Option<crate::world::SavedEffect> {
        Some(crate::world::SavedEffect::Impulse(Box::new(self.clone())))
    }

    fn name(&self) -> &'static str {
        "ImpulseBody"
    }

    fn is_active(&self) -> bool {
        self.life.is_active()
    }

    fn before_rigid(&mut self, ctx: &mut StepContext<'_>) {
        if self.life.is_active() && !self.sleep.is_asleep() {
            self.contacts.push_support(ctx);
        }
    }

    sleep_methods!();

    fn after_rigid(&mut self, ctx: &mut StepContext<'_>) {
        if self.life.is_active() && ctx.dt > 0.0 {
            let bounds = self.sleep_bounds(ctx);
            let groups = self.params.groups;
            if self
                .sleep
                .stays_asleep(ctx, &self.params, bounds, groups, false)
            {
                return;
            }
        }
        if !self
            .life
            .begin_checked(&mut self.state, self.params.validate())
        {
            return;
        }
        self.report = RigidReport::default();
        let SubstepClock {
            substeps,
            dt,
            gravity,
            resting,
        } = SubstepClock::new(
            ctx.dt,
            ctx.gravity,
            self.params.substeps,
            self.params.gravity_scale,
            self.params.resting_speed,
        );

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
            sweep + Real::max(1.0e-3, 2.0 * self.params.contact_margin),
            self.params.groups,
            &mut self.candidates,
        );

        self.contacts.begin_frame(dt, self.params.held_supports);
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
        if self.params.sleep.enabled {
            let radius = self.offsets.iter().map(|r| r.length()).fold(0.0, Real::max);
            let speed = rigid_displacement_rate(self.life.saved(), &self.state, radius, ctx.dt);
            let bounds = self.sleep_bounds(ctx);
            let p = self.params;
            if self
                .sleep
                .observe(ctx, &p.sleep, &p, speed, bounds, p.groups)
            {
                self.state.linvel = Vector::ZERO;
                self.state.angvel = Vector::ZERO;
                // The frame-start state becomes the resting one (see the FEM body's).
                self.life.begin(&mut self.state);
            }
        }
    }

    /// The mesh's vertices moving with the body (closed), for other effects (a water's
    /// buoyancy); what they change comes back as one impulse on the body.
    fn surface(&mut self) -> Option<crate::coupling::SurfaceMut<'_>> {
        self.publish()
    }

    fn surface_moved(&mut self) {
        self.sleep.wake();
        self.take_back();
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
