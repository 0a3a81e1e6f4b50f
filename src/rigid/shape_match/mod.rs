//! The shape-matching body (Müller et al. 2005, "Meshless deformations
//! based on shape matching").

use rapier3d::geometry::ColliderHandle;

use super::{damping_factor, RigidReport, SubstepClock};
use crate::coupling::{particle_candidates, SurfaceMut};
use crate::math::{outer, polar_rotation, Matrix, Real, Rotation, Vector};
use crate::mesh::{FrameMesh, MeshKind};
use crate::world::sleep::{fastest, resting_bounds, sleep_methods};
use crate::world::{
    Diagnostics, Effect, Health, Lifecycle, ParticleState, Rollback, SleepState, StepContext,
};
use rapier3d::parry::bounding_volume::Aabb;

mod builder;
mod contacts;
mod params;

pub use builder::ShapeMatchBuilder;
pub use params::ShapeMatchParameters;

use crate::coupling::rigid::RigidContacts;
use contacts::Scratch;

/// Half the distance (m) a shape-matching body keeps from other effects' surfaces (see
/// [`Effect::surface`]).
pub(crate) const SURFACE_THICKNESS: Real = 0.005;

/// A body of particles held to a shape by shape matching, colliding particle by particle with
/// every rapier collider.
///
/// Per substep:
/// 1. `v_i += dt g`, damping.
/// 2. Contacts of the particles inside colliders, kept from substep to substep and frame to
///    frame with their impulses, solved by warm-started Gauss-Seidel on velocities
///    (restitution from the approach speed at detection, Coulomb friction on the accumulated
///    impulse) and then on positions (push-out beyond `penetration_slop`); dynamic rapier bodies
///    get the last substep's reactions as forces before rapier's step (see
///    [the coupling layer](crate::coupling#rigid-bodies-impulsebody-and-shapematchbody)). A
///    contact impulse acts on the matched motion with the body's whole mass and inertia (share
///    `alpha`) and on the particle alone (share `1 - alpha`); the reaction goes to dynamic rapier
///    bodies. Applying impulses to the single particle, as the original method does, makes a
///    rigid body respond to a contact with only the contacting particles' mass: a box landing
///    flat then loses most of its bounce.
/// 3. `x_i += dt v_i`.
/// 4. Shape matching: `c = sum m x / M`, `A_pq = sum m (x - c) r^T`, `R` its proper rotation
///    (`det R = +1`, also when `det A_pq < 0`), goal `g_i = c + (beta A + (1 - beta) R) r_i`,
///    `v_i += alpha (g_i - x_i) / dt`, `x_i += alpha (g_i - x_i)`.
#[derive(Clone)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ShapeMatchBody {
    rest: Vec<Vector>,
    masses: Vec<Real>,
    /// `1 / m` per particle, for the contact pass between effects' surfaces.
    inv_masses: Vec<Real>,
    total_mass: Real,
    /// The body's size (m, bounding-box diagonal of the rest shape), which caps the slop.
    size: Real,
    /// `(sum m r r^T)^-1`, when the rest shape has a volume.
    inv_aqq: Option<Matrix>,
    triangles: Vec<[u32; 3]>,
    /// The knobs; may be changed between steps.
    pub params: ShapeMatchParameters,
    state: ParticleState,
    life: Lifecycle<ParticleState>,
    report: RigidReport,
    candidates: Vec<ColliderHandle>,
    contacts: RigidContacts,
    scratch: Scratch,
    /// Asleep or awake, and for how long it has been still.
    sleep: SleepState<ShapeMatchParameters>,
}

pub(super) fn centroid(x: &[Vector], m: &[Real], total: Real) -> Vector {
    x.iter().zip(m).map(|(&x, &m)| x * m).sum::<Vector>() / total
}

/// Inertia of point masses about their origin: `sum m (|r|^2 Id - r r^T)`.
pub(super) fn inertia(r: &[Vector], m: &[Real]) -> Matrix {
    let mut i = Matrix::ZERO;
    for (&r, &m) in r.iter().zip(m) {
        i += (Matrix::IDENTITY * r.length_squared() - outer(r, r)) * m;
    }
    i
}

impl ShapeMatchBody {
    /// Particle positions (m).
    pub fn positions(&self) -> &[Vector] {
        &self.state.positions
    }

    /// Area-weighted vertex normals of the body's triangles at the current positions, into
    /// `out` (its buffer reused: no allocation once it has the size; see
    /// [`vertex_normals_into`](crate::mesh::vertex_normals_into)).
    pub fn normals_into(&self, out: &mut Vec<Vector>) {
        crate::mesh::vertex_normals_into(&self.state.positions, self.triangles(), out);
    }

    /// Particle velocities (m/s).
    pub fn velocities(&self) -> &[Vector] {
        &self.state.velocities
    }

    /// Particle velocities, mutably and unvalidated (fault injection, scripted pushes). A
    /// non-finite value stops the body at the next step.
    pub fn velocities_mut(&mut self) -> &mut [Vector] {
        self.sleep.wake();
        &mut self.state.velocities
    }

    /// Whether the body is asleep ([`ShapeMatchParameters::sleep`]): its frames then cost one
    /// query of rapier's broad phase.
    pub fn is_asleep(&self) -> bool {
        self.sleep.is_asleep()
    }

    /// Wakes the body (and, at its next frame, the rapier bodies that fell asleep with it).
    /// Changing [`ShapeMatchBody::params`] or the particles' state wakes it too.
    pub fn wake(&mut self) {
        self.sleep.wake();
    }

    /// The box in which a moving rapier body wakes the sleeping body: its particles' box grown
    /// by a frame of gravity's fall and 1 mm (the candidates' box at rest).
    fn sleep_bounds(&self, ctx: &StepContext<'_>) -> Option<Aabb> {
        resting_bounds(
            &self.state.positions,
            ctx,
            self.params.gravity_scale,
            1.0e-3,
        )
    }

    /// Triangles for display (empty when built from bare particles).
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }

    /// Total mass (kg).
    pub fn mass(&self) -> Real {
        self.total_mass
    }

    /// Centre of mass (m).
    pub fn center_of_mass(&self) -> Vector {
        centroid(&self.state.positions, &self.masses, self.total_mass)
    }

    /// Velocity of the centre of mass (m/s).
    pub fn linvel(&self) -> Vector {
        centroid(&self.state.velocities, &self.masses, self.total_mass)
    }

    /// Rotation of the matched motion since the start: the proper rotation of
    /// `A_pq = sum m (x - c) r^T` (for a rigid body, its orientation relative to the initial
    /// one).
    pub fn rotation(&self) -> Rotation {
        let c = self.center_of_mass();
        let mut apq = Matrix::ZERO;
        for ((&x, &r), &m) in self
            .state
            .positions
            .iter()
            .zip(&self.rest)
            .zip(&self.masses)
        {
            apq += outer(x - c, r) * m;
        }
        Rotation::from_mat3(&polar_rotation(apq))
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
        let damp = damping_factor(p.linear_damping, dt);
        for v in &mut self.state.velocities {
            *v = (*v + gravity * dt) * damp;
        }
        self.solve_contacts(ctx, dt, resting, lag);
        for (x, v) in self.state.positions.iter_mut().zip(&self.state.velocities) {
            *x += *v * dt;
        }
        self.match_shape(dt);
    }

    fn match_shape(&mut self, dt: Real) {
        let p = self.params;
        let c = centroid(&self.state.positions, &self.masses, self.total_mass);
        let mut apq = Matrix::ZERO;
        for ((&x, &r), &m) in self
            .state
            .positions
            .iter()
            .zip(&self.rest)
            .zip(&self.masses)
        {
            apq += outer(x - c, r) * m;
        }
        let rot = polar_rotation(apq);
        let goal = match self.inv_aqq {
            Some(inv_aqq) if p.beta > 0.0 => {
                let a = apq * inv_aqq;
                let det = a.determinant();
                if det > 0.0 {
                    a * (p.beta / det.cbrt()) + rot * (1.0 - p.beta)
                } else {
                    rot
                }
            }
            _ => rot,
        };
        let alpha = p.stiffness;
        // Corrections relative to the centroid, with their mass-weighted mean removed: shape
        // matching conserves linear momentum exactly, and in f32 the mean of the tiny
        // corrections of a spinning body would otherwise drift it.
        let deltas = &mut self.scratch.dx_local;
        deltas.clear();
        deltas.extend(
            self.state
                .positions
                .iter()
                .zip(&self.rest)
                .map(|(&x, &r)| (goal * r - (x - c)) * alpha),
        );
        let mean = centroid(deltas, &self.masses, self.total_mass);
        for ((x, v), d) in self
            .state
            .positions
            .iter_mut()
            .zip(self.state.velocities.iter_mut())
            .zip(deltas.iter())
        {
            let delta = *d - mean;
            *v += delta / dt;
            *x += delta;
        }
    }
}

pub(super) fn inertia_inverse_about(x: &[Vector], m: &[Real], c: Vector) -> Matrix {
    let mut i = Matrix::ZERO;
    let mut trace = 0.0;
    for (&x, &m) in x.iter().zip(m) {
        let r = x - c;
        i += (Matrix::IDENTITY * r.length_squared() - outer(r, r)) * m;
        trace += m * r.length_squared();
    }
    (i + Matrix::IDENTITY * (1.0e-6 * trace.max(1.0e-12))).inverse()
}

impl Effect for ShapeMatchBody {
    #[cfg(feature = "serde")]
    fn to_saved(&self) -> Option<crate::world::SavedEffect> {
        Some(crate::world::SavedEffect::ShapeMatch(Box::new(
            self.clone(),
        )))
    }

    fn name(&self) -> &'static str {
        "ShapeMatchBody"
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

    fn surface_moved(&mut self) {
        self.sleep.wake();
    }

    /// The particles and, when built from a mesh, its triangles (a closed, outward surface),
    /// for contacts with other effects' surfaces (cloth, FEM bodies), kept 5 mm thick, and for
    /// a water's buoyancy; shape matching then carries what the contacts did to the particles
    /// to the whole body.
    fn surface(&mut self) -> Option<SurfaceMut<'_>> {
        if !self.life.is_active() {
            return None;
        }
        let mut s = SurfaceMut::of_particles(
            &mut self.state,
            self.life.saved(),
            &self.inv_masses,
            &self.triangles,
            SURFACE_THICKNESS,
            self.params.material.friction,
        );
        s.closed = !self.triangles.is_empty();
        Some(s)
    }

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
        let vmax = fastest(&self.state.velocities);
        let sweep = (vmax + gravity.length() * ctx.dt) * ctx.dt;
        particle_candidates(
            &ctx.colliders,
            &self.state.positions,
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
        let bounds = self.sleep_bounds(ctx);
        let p = self.params;
        let (state, life) = (&mut self.state, &mut self.life);
        self.sleep
            .observe_particles(ctx, &p.sleep, &p, p.groups, bounds, state, life);
    }

    fn frame_meshes(&self, out: &mut Vec<FrameMesh>) {
        if !self.triangles.is_empty() {
            out.push(FrameMesh::new(
                "shape_match_body",
                self.state.positions.clone(),
                self.triangles.clone(),
                [96, 160, 214],
                MeshKind::Body,
            ));
        }
    }

    fn diagnostics(&self) -> Diagnostics {
        self.report.diagnostics(self.life.health(), Vec::new())
    }
}
