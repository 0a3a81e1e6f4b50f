//! The cloth's state and its [`Effect`] impl: the [`Cloth`] type, its accessors and energies,
//! the [`ClothReport`] of the last step, and the part of the state the lifecycle rolls back.

use std::time::Duration;

use rapier3d::geometry::ColliderHandle;

use super::builder::{ClothBuilder, Pin, PinTarget};
use super::contacts::Clamp;
use super::kernels::{spring_energy, strain};
use super::params::ClothParameters;
use super::rest::{ClothRest, SpringKind};
use super::workspace::{RhoState, Workspace};
use crate::coupling::SurfaceMut;
use crate::error::{PliantError, Result};
use crate::math::{is_finite, Real, Vector};
use crate::mesh::TriMesh;
use crate::mesh::{FrameMesh, MeshKind};
use crate::par::{self, Grain};
use crate::world::{
    Diagnostics, Effect, FrameSlice, Health, Lifecycle, Measure, ParticleState, StepContext,
};

/// What the last step of a [`Cloth`] measured (also in [`Effect::diagnostics`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ClothReport {
    /// Implicit solver: residual `|g|` (N) of the objective's gradient after the last substep's
    /// iterations, over the free vertices; `0` for PBD.
    pub residual: f64,
    /// That residual divided by the residual at the start of the same solve (`x = x~`).
    pub relative_residual: f64,
    /// PBD: norm of the last iteration's correction (m); `0` for the implicit solver.
    pub pbd_correction: f64,
    /// Chebyshev restarts in the last frame (all substeps).
    pub restarts: u32,
    /// Substeps of the last frame whose
    /// [`DiagonalHessian::Classic`](super::DiagonalHessian::Classic) solve diverged and were
    /// solved again with [`DiagonalHessian::Degree`](super::DiagonalHessian::Degree).
    pub fallbacks: u32,
    /// The Chebyshev `rho` of the last substep (`0` without acceleration).
    pub rho: Real,
    /// Largest `| |x_i - x_j| / L - 1 |` over the stretch springs after the step.
    pub max_strain: Real,
    /// Mean of the same.
    pub mean_strain: Real,
    /// Vertices in contact, summed over the substeps.
    pub contacts: usize,
    /// Deepest penetration corrected (m).
    pub max_depth: Real,
    /// Triangle–collider contacts corrected, summed over the substeps (see
    /// [`ClothParameters::triangle_contacts`]).
    pub triangle_contacts: usize,
    /// Deepest triangle overlap found before correction, `thickness - distance` (m): how far
    /// a collider's surface had come into a triangle's contact skin.
    pub max_overlap: Real,
    /// What self-collision ([`ClothParameters::self_collision`]) did in the frame; all zero
    /// when it is off.
    pub self_collision: super::SelfCollisionReport,
    /// Wall time of the frame in [`Effect::after_rigid`].
    pub time: Duration,
}

/// A mass-spring cloth coupled two-way with rapier (see the [module docs](super)).
#[derive(Clone)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Cloth {
    pub(super) rest: ClothRest,
    /// The knobs; may be changed between steps (checked at the start of each step: a bad value
    /// stops the cloth with the reason "bad parameters: ...").
    pub params: ClothParameters,
    pub(super) state: ClothState,
    /// Health, step count and the last finite [`ClothState`].
    pub(super) life: Lifecycle<ClothState>,
    pub(super) inv_mass: Vec<Real>,
    pub(super) pins: Vec<Pin>,
    /// Pinned-vertex positions at the end of the last frame.
    pub(super) pin_last: Vec<Vector>,
    pub(super) report: ClothReport,
    pub(super) rho_state: RhoState,
    pub(super) history: Vec<f64>,
    pub(super) ws: Workspace,
    pub(super) x_start: Vec<Vector>,
    pub(super) pbd_next: Vec<Vector>,
    pub(super) candidates: Vec<ColliderHandle>,
    pub(super) clamps: Vec<Clamp>,
    pub(super) tethers: super::tethers::Tethers,
    pub(super) self_contact: super::self_contact::SelfContact,
    /// The frame in progress when stage 3 is cut into slices.
    pub(super) frame: Option<super::step::ClothFrame>,
    /// Asleep or awake, and for how long it has been still.
    pub(super) sleep: crate::world::SleepState<ClothParameters>,
    /// Display colour (sRGB) for [`Effect::frame_meshes`]. Default a warm red.
    pub color: [u8; 3],
    /// The co-integrated bodies of the frame and their stage-1 supports
    /// ([`ClothParameters::co_integrate`]).
    #[cfg_attr(feature = "serde", serde(default))]
    pub(super) shadows: crate::coupling::shadow::BodyShadows,
    /// The dynamic bodies the cloth's contacts pushed in the last frame and their impulses
    /// (for [`ClothParameters::support_damping`]).
    #[cfg_attr(feature = "serde", serde(default))]
    pub(super) carried_last: Vec<(rapier3d::dynamics::RigidBodyHandle, crate::math::Vector)>,
    /// Scratch: the shadows' shifts for the collider view of a solver step.
    #[cfg_attr(feature = "serde", serde(default))]
    pub(super) shifts: Vec<crate::collision::BodyShift>,
}

/// The part of a cloth's state that can turn non-finite: what its [`Lifecycle`] saves at the
/// start of each frame and restores (at rest) on a stop.
pub(super) type ClothState = ParticleState;

impl Cloth {
    /// Starts building a cloth from a mesh ([`ClothBuilder::from_mesh`]).
    pub fn builder(mesh: TriMesh) -> ClothBuilder {
        ClothBuilder::from_mesh(mesh)
    }

    /// Vertex positions (m).
    pub fn positions(&self) -> &[Vector] {
        &self.state.positions
    }

    /// Area-weighted vertex normals of the cloth's triangles at the current positions, into
    /// `out` (its buffer reused: no allocation once it has the size; see
    /// [`vertex_normals_into`](crate::mesh::vertex_normals_into)).
    pub fn normals_into(&self, out: &mut Vec<Vector>) {
        crate::mesh::vertex_normals_into(&self.state.positions, self.triangles(), out);
    }

    /// Vertex velocities (m/s).
    pub fn velocities(&self) -> &[Vector] {
        &self.state.velocities
    }

    /// Vertex positions, mutably and unvalidated (scripted moves, fault injection). A
    /// non-finite value stops the cloth at the next step.
    pub fn positions_mut(&mut self) -> &mut [Vector] {
        self.sleep.wake();
        self.self_contact.forget();
        &mut self.state.positions
    }

    /// Vertex velocities, mutably and unvalidated. A non-finite value stops the cloth at the
    /// next step.
    pub fn velocities_mut(&mut self) -> &mut [Vector] {
        self.sleep.wake();
        &mut self.state.velocities
    }

    /// The rest data: springs, masses, triangles.
    pub fn rest(&self) -> &ClothRest {
        &self.rest
    }

    /// The triangles (for display and export).
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.rest.triangles
    }

    /// The pins.
    pub fn pins(&self) -> &[Pin] {
        &self.pins
    }

    /// Pins `vertex` at run time, or changes the target of its pin: [`PinTarget::Fixed`] holds
    /// it at a world point (setting a new point every frame makes it a kinematic target: the
    /// vertex moves there over the next frame, interpolated over the substeps), and
    /// [`PinTarget::Body`] attaches it to a rapier body at a local point (grabbing, hooking a
    /// cape to a character): it follows the body and a dynamic body receives the pull, as a pin
    /// given to the builder does. A body that no longer exists frees the pin at the next step.
    /// [`Cloth::release_pin`] detaches it.
    ///
    /// # Errors
    /// [`PliantError::BadIndex`] for a vertex out of range; [`PliantError::NonFinite`] for a
    /// non-finite point.
    pub fn set_pin(&mut self, vertex: u32, target: PinTarget) -> Result<()> {
        let n = self.state.positions.len();
        if vertex as usize >= n {
            return Err(PliantError::BadIndex {
                element: "pin",
                index: self.pins.len(),
                vertex: vertex as usize,
                count: n,
            });
        }
        let finite = match target {
            PinTarget::Fixed(p) => is_finite(p),
            PinTarget::Body { local, .. } => is_finite(local),
        };
        if !finite {
            return Err(PliantError::NonFinite {
                what: "pin target",
                index: vertex as usize,
            });
        }
        match self.pins.iter().position(|p| p.vertex == vertex) {
            Some(k) => self.pins[k].target = target,
            None => {
                self.sleep.wake();
                self.pins.push(Pin { vertex, target });
                self.pin_last.push(self.state.positions[vertex as usize]);
                self.inv_mass[vertex as usize] = 0.0;
                self.state.velocities[vertex as usize] = Vector::ZERO;
            }
        }
        Ok(())
    }

    /// Pins `vertex` where it is now ([`Cloth::set_pin`] with its current position).
    ///
    /// # Errors
    /// [`PliantError::BadIndex`] for a vertex out of range.
    pub fn pin_here(&mut self, vertex: u32) -> Result<()> {
        let p = self
            .state
            .positions
            .get(vertex as usize)
            .copied()
            .unwrap_or(Vector::ZERO);
        self.set_pin(vertex, PinTarget::Fixed(p))
    }

    /// Releases the pin of `vertex` (it keeps its current velocity); `false` if it was not
    /// pinned.
    pub fn release_pin(&mut self, vertex: u32) -> bool {
        let Some(k) = self.pins.iter().position(|p| p.vertex == vertex) else {
            return false;
        };
        self.sleep.wake();
        self.pins.remove(k);
        self.pin_last.remove(k);
        self.inv_mass[vertex as usize] = 1.0 / self.rest.masses[vertex as usize];
        true
    }

    /// Whether the cloth is asleep ([`ClothParameters::sleep`]): its frames then cost one
    /// query of rapier's broad phase and a look at its pins.
    pub fn is_asleep(&self) -> bool {
        self.sleep.is_asleep()
    }

    /// Wakes the cloth (and, at its next frame, the rapier bodies that fell asleep with it).
    /// Changing [`Cloth::params`], a pin ([`Cloth::set_pin`], [`Cloth::release_pin`], a pin's
    /// target moving), [`Cloth::positions_mut`] and [`Cloth::velocities_mut`] wake it too.
    pub fn wake(&mut self) {
        self.sleep.wake();
    }

    /// Health: active, or stopped (after a non-finite state, a diverged solve or bad
    /// parameters) with the reason.
    pub fn health(&self) -> &Health {
        self.life.health()
    }

    /// What the last step measured.
    pub fn report(&self) -> &ClothReport {
        &self.report
    }

    /// The residual after every iteration of the last frame's substeps (each substep: the
    /// residual of every iterate, then the final one), when
    /// [`ClothParameters::record_residuals`] is on; empty otherwise.
    pub fn residual_history(&self) -> &[f64] {
        &self.history
    }

    /// The current Chebyshev `rho` of [`super::SpectralRadius::Estimated`] or
    /// [`super::SpectralRadius::Adaptive`].
    pub fn rho_estimate(&self) -> Real {
        self.rho_state.rho
    }

    /// Frames stepped.
    pub fn steps(&self) -> u64 {
        self.life.steps()
    }

    /// Total mass (kg), pinned vertices included.
    pub fn mass(&self) -> Real {
        self.rest.total_mass()
    }

    /// Per-vertex masses (kg).
    pub fn masses(&self) -> &[Real] {
        &self.rest.masses
    }

    /// Total linear momentum of the cloth (kg m/s), pinned vertices included.
    pub fn momentum(&self) -> Vector {
        let p: rapier3d::glamx::DVec3 = self
            .state
            .velocities
            .iter()
            .zip(&self.rest.masses)
            .map(|(v, &m)| v.as_dvec3() * m as f64)
            .sum();
        p.as_vec3()
    }

    /// Kinetic energy (J).
    pub fn kinetic_energy(&self) -> f64 {
        self.state
            .velocities
            .iter()
            .zip(&self.rest.masses)
            .map(|(v, &m)| 0.5 * m as f64 * v.as_dvec3().length_squared())
            .sum()
    }

    /// Elastic energy of all springs (J) at the current stiffnesses.
    pub fn elastic_energy(&self) -> f64 {
        self.rest
            .springs
            .iter()
            .map(|s| {
                let k = match s.kind {
                    SpringKind::Stretch => self.params.stiffness,
                    SpringKind::Bend => self.params.bending_stiffness,
                };
                let d = self.state.positions[s.a as usize] - self.state.positions[s.b as usize];
                spring_energy(d, s.rest_length, k) as f64
            })
            .sum()
    }

    /// Gravitational potential energy (J) in gravity `g` (m/s²), zero at the origin.
    pub fn potential_energy(&self, g: Vector) -> f64 {
        self.state
            .positions
            .iter()
            .zip(&self.rest.masses)
            .map(|(x, &m)| -(m as f64) * x.as_dvec3().dot(g.as_dvec3()))
            .sum()
    }

    /// Max and mean `| |x_i - x_j| / L - 1 |` over the stretch springs.
    pub fn edge_strain(&self) -> (Real, Real) {
        let (mut max, mut sum, mut n): (Real, f64, usize) = (0.0, 0.0, 0);
        for s in &self.rest.springs {
            if s.kind != SpringKind::Stretch {
                continue;
            }
            let e = strain(
                self.state.positions[s.a as usize] - self.state.positions[s.b as usize],
                s.rest_length,
            )
            .abs();
            max = max.max(e);
            sum += e as f64;
            n += 1;
        }
        (max, if n > 0 { (sum / n as f64) as Real } else { 0.0 })
    }

    /// Inverse masses (1/kg); zero for pinned vertices.
    pub fn inverse_masses(&self) -> &[Real] {
        &self.inv_mass
    }
}

impl Effect for Cloth {
    #[cfg(feature = "serde")]
    fn to_saved(&self) -> Option<crate::world::SavedEffect> {
        Some(crate::world::SavedEffect::Cloth(Box::new(self.clone())))
    }

    fn name(&self) -> &'static str {
        "Cloth"
    }

    fn is_active(&self) -> bool {
        self.life.is_active()
    }

    /// Stage 1: the support of the co-integrated bodies (see
    /// [`ClothParameters::co_integrate`]).
    fn before_rigid(&mut self, ctx: &mut StepContext<'_>) {
        if self.life.is_active() {
            if self.sleep.is_asleep() {
                // Asleep, the bodies resting on it sleep in rapier too: a support would wake
                // them, and after the nap it would be stale.
                self.shadows.forget_support();
            } else {
                self.shadows.push_support(ctx, self.params.co_integrate);
            }
        }
    }

    /// The cloth's triangles (a two-sided sheet), for contacts with other effects' surfaces;
    /// pinned vertices have inverse mass 0 and are not moved.
    fn surface(&mut self) -> Option<SurfaceMut<'_>> {
        if !self.life.is_active() {
            return None;
        }
        let s = SurfaceMut::of_particles(
            &mut self.state,
            self.life.saved(),
            &self.inv_mass,
            &self.rest.triangles,
            self.params.contact.thickness,
            self.params.contact.material.friction,
        );
        Some(s)
    }

    fn substeps(&self, dt: Real) -> u32 {
        let _ = dt;
        self.params.substeps.max(1)
    }

    crate::world::sleep::sleep_methods!();

    fn surface_moved(&mut self) {
        self.sleep.wake();
    }

    fn after_rigid_slice(&mut self, ctx: &mut StepContext<'_>, slice: FrameSlice) {
        if Grain::QUERY.splits(self.state.positions.len()) {
            par::on_pool(|| self.step_slice(ctx, slice));
        } else {
            self.step_slice(ctx, slice);
        }
    }

    fn after_rigid(&mut self, ctx: &mut StepContext<'_>) {
        // Run the whole step on a rayon worker: the solver's many short parallel loops then
        // fork from inside the pool instead of each handing its work over from this thread
        // and blocking until it is done (which cost more than the loops on small cloths).
        if Grain::QUERY.splits(self.state.positions.len()) {
            par::on_pool(|| self.step(ctx));
        } else {
            self.step(ctx);
        }
    }

    /// The cloth's triangles at the current vertex positions, as one [`MeshKind::Body`] mesh
    /// named "cloth" (the colour is [`Cloth::color`]).
    fn frame_meshes(&self, out: &mut Vec<FrameMesh>) {
        out.push(FrameMesh::new(
            "cloth",
            self.state.positions.clone(),
            self.rest.triangles.clone(),
            self.color,
            MeshKind::Body,
        ));
    }

    fn diagnostics(&self) -> Diagnostics {
        let r = &self.report;
        Diagnostics {
            health: self.life.health().clone(),
            contacts: r.contacts,
            measures: vec![
                Measure::new("residual", r.residual, "N"),
                Measure::new("relative_residual", r.relative_residual, ""),
                Measure::new("pbd_correction", r.pbd_correction, "m"),
                Measure::new("max_strain", r.max_strain as f64, ""),
                Measure::new("mean_strain", r.mean_strain as f64, ""),
                Measure::new("max_depth", r.max_depth as f64, "m"),
                Measure::new("restarts", r.restarts as f64, ""),
                Measure::new("fallbacks", r.fallbacks as f64, ""),
                Measure::new("time", r.time.as_secs_f64(), "s"),
            ],
        }
    }
}
