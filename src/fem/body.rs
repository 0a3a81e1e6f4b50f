//! The [`FemBody`] effect: its state, what a step reports, the accessors and the [`Effect`]
//! impl (the step itself is in `step.rs`).

use super::kernel::TetRest;
use super::params::FemParameters;
use super::rest::FemRest;
use super::step::{gather, kinetic, tet_pass, Scratch, TetOut};
use crate::coupling::SurfaceMut;
use crate::math::{Matrix, Real, Vector};
use crate::mesh::{FrameMesh, MeshKind};
use crate::par::{self, Grain};
use crate::world::{
    Diagnostics, Effect, FrameSlice, Health, Lifecycle, Measure, ParticleState, SleepState,
    StepContext,
};

/// The state a stop rolls back: vertex positions (m) and velocities (m/s).
pub(super) type FemState = ParticleState;

/// What the last step of a [`FemBody`] measured (also in [`Effect::diagnostics`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct FemReport {
    /// Vertices in contact with a collider: the most over the frame's substeps.
    pub contacts: usize,
    /// Boundary-triangle contacts with dynamic bodies: the most over the frame's substeps.
    pub surface_contacts: usize,
    /// Largest mean normal pressure dynamic bodies put on a boundary triangle over the frame:
    /// the normal impulse of its contacts over the frame time and its area (Pa). At or above
    /// the material's Young's modulus the next frame takes more substeps (see
    /// [`FemParameters::auto_substeps`](super::FemParameters::auto_substeps)).
    pub max_surface_pressure: Real,
    /// Deepest vertex penetration below the contact thickness, before projection (m).
    pub max_penetration: Real,
    /// Kinetic energy at the start of the last substep (J).
    pub kinetic_energy: f64,
    /// Elastic energy at the start of the last substep (J).
    pub elastic_energy: f64,
    /// Smallest `J = V / V_rest` over the tets after the step.
    pub min_volume_ratio: Real,
    /// Tets with `J <= 0` after the step.
    pub inverted_tets: usize,
    /// Volume after the step (m³).
    pub volume: Real,
    /// The substep (s).
    pub substep_dt: Real,
}

/// A tetrahedral finite-element soft body, integrated explicitly (symplectic Euler) with
/// substeps, colliding with every rapier collider. See the [module docs](super) for the method,
/// the materials and the coupling with rapier bodies.
#[derive(Clone)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct FemBody {
    pub(super) rest: FemRest,
    /// The knobs; may be changed between steps (the material too). Validated at the start of
    /// every step: a bad value stops the body ([`FemParameters::validate`]).
    pub params: FemParameters,
    pub(super) state: FemState,
    pub(super) life: Lifecycle<FemState>,
    pub(super) report: FemReport,
    pub(super) scratch: Scratch,
    /// `(H_0, allowance)` of the energy-budget check: total energy at the reference time and
    /// what the body may have gained since (J). `None` until the next step sets it.
    pub(super) budget: Option<(f64, f64)>,
    /// The frame in progress when stage 3 is cut into slices.
    pub(super) frame: Option<super::step::FemFrame>,
    /// Asleep or awake, and for how long it has been still.
    pub(super) sleep: SleepState<FemParameters>,
}

impl FemBody {
    /// A body at rest data `rest` in `state`, not stepped yet.
    pub(super) fn new(rest: FemRest, params: FemParameters, state: FemState) -> FemBody {
        let nt = rest.tets.len();
        FemBody {
            rest,
            params,
            life: Lifecycle::new(&state),
            state,
            report: FemReport::default(),
            scratch: Scratch::new(nt),
            budget: None,
            frame: None,
            sleep: SleepState::default(),
        }
    }

    /// Vertex positions (m).
    pub fn positions(&self) -> &[Vector] {
        &self.state.positions
    }

    /// Vertex positions, mutably and unvalidated (scripted deformation, crushing tests). A
    /// non-finite value stops the body at the next step.
    pub fn positions_mut(&mut self) -> &mut [Vector] {
        self.budget = None;
        self.sleep.wake();
        &mut self.state.positions
    }

    /// Vertex velocities (m/s).
    pub fn velocities(&self) -> &[Vector] {
        &self.state.velocities
    }

    /// Vertex velocities, mutably and unvalidated. A non-finite value stops the body at the
    /// next step.
    pub fn velocities_mut(&mut self) -> &mut [Vector] {
        self.budget = None;
        self.sleep.wake();
        &mut self.state.velocities
    }

    /// Whether the body is asleep ([`FemParameters::sleep`]): its frames then cost one query
    /// of rapier's broad phase.
    pub fn is_asleep(&self) -> bool {
        self.sleep.is_asleep()
    }

    /// Wakes the body (and, at its next frame, the rapier bodies that fell asleep with it).
    /// Changing [`FemBody::params`], [`FemBody::positions_mut`] and [`FemBody::velocities_mut`]
    /// wake it too.
    pub fn wake(&mut self) {
        self.sleep.wake();
    }

    /// Restarts the energy budget of the instability check from the current state at the next
    /// step (see [`FemParameters::instability_ratio`]). [`FemBody::positions_mut`] and
    /// [`FemBody::velocities_mut`] do it themselves; call it after changing gravity, the
    /// material or the parameters in a way that changes the body's energy.
    pub fn reset_energy_budget(&mut self) {
        self.budget = None;
    }

    /// The tets (positively oriented at rest).
    pub fn tets(&self) -> &[[u32; 4]] {
        &self.rest.tets
    }

    /// Rest data of the tets.
    pub fn tet_rest(&self) -> &[TetRest] {
        &self.rest.rest
    }

    /// The boundary triangles (outward at rest), indices into [`FemBody::positions`].
    pub fn boundary_triangles(&self) -> &[[u32; 3]] {
        &self.rest.boundary
    }

    /// Vertex masses (kg).
    pub fn masses(&self) -> &[Real] {
        &self.rest.masses
    }

    /// Inverse vertex masses (1/kg).
    pub fn inverse_masses(&self) -> &[Real] {
        &self.rest.inv_mass
    }

    /// Total mass (kg).
    pub fn mass(&self) -> Real {
        self.rest.total_mass
    }

    /// Rest volume (m³).
    pub fn rest_volume(&self) -> Real {
        self.rest.rest_volume
    }

    /// Current volume (m³): the sum of signed tet volumes.
    pub fn volume(&self) -> Real {
        super::tet_mesh::volume_of(&self.state.positions, &self.rest.tets)
    }

    /// Centre of mass (m).
    pub fn center_of_mass(&self) -> Vector {
        let mut c = Vector::ZERO;
        for (x, m) in self.state.positions.iter().zip(&self.rest.masses) {
            c += *x * *m;
        }
        c / self.rest.total_mass
    }

    /// Linear momentum (kg m/s), summed in `f64`.
    pub fn momentum(&self) -> Vector {
        let mut p = [0.0f64; 3];
        for (v, &m) in self.state.velocities.iter().zip(&self.rest.masses) {
            for (a, pa) in p.iter_mut().enumerate() {
                *pa += v[a] as f64 * m as f64;
            }
        }
        Vector::new(p[0] as Real, p[1] as Real, p[2] as Real)
    }

    /// Kinetic energy (J).
    pub fn kinetic_energy(&self) -> Real {
        kinetic(&self.state.velocities, &self.rest.masses) as Real
    }

    /// Elastic energy of the current positions (J).
    pub fn elastic_energy(&self) -> Real {
        self.elastic_forces().1
    }

    /// Elastic forces on every vertex (N) and the elastic energy (J) of the current positions,
    /// computed by the same gather loop as the step. Allocates; for tests and tools.
    pub fn elastic_forces(&self) -> (Vec<Vector>, Real) {
        let nt = self.rest.tets.len();
        let mut out = vec![TetOut::default(); nt];
        let mut tv = vec![Matrix::IDENTITY; nt];
        tet_pass(
            &self.rest,
            &self.params.material,
            &self.state.positions,
            None,
            &mut out,
            &mut tv,
        );
        let mut f = vec![Vector::ZERO; self.state.positions.len()];
        par::fill(Grain::ELEMENT, &mut f, |i| {
            gather(&self.rest, i, |k| out[k / 4].forces[k % 4])
        });
        (f, out.iter().map(|o| o.energy as f64).sum::<f64>() as Real)
    }

    /// The estimated largest stable substep (s) for the current material (see
    /// [`FemParameters::substeps`] and [`FemParameters::auto_substeps`]): a CFL estimate made at
    /// build time, rescaled by the square root of the ratio of P-wave moduli when the material
    /// changed since. The real limit also depends on the deformation (StVK stiffens under
    /// stretch, Neo-Hookean under compression).
    pub fn stable_dt_estimate(&self) -> Real {
        let now = self.params.material.p_wave_modulus();
        if now == self.rest.stable_modulus || now <= 0.0 {
            self.rest.stable_dt
        } else {
            self.rest.stable_dt * (self.rest.stable_modulus / now).sqrt()
        }
    }

    /// The substeps the next frame of `dt` seconds will take (see
    /// [`FemParameters::auto_substeps`]).
    pub fn substeps(&self, dt: Real) -> u32 {
        self.substeps_for(dt)
    }

    /// What the last step measured.
    pub fn report(&self) -> &FemReport {
        &self.report
    }

    /// Health: active, or stopped (non-finite state, detected instability or bad parameters).
    pub fn health(&self) -> &Health {
        self.life.health()
    }

    /// Frames stepped.
    pub fn steps(&self) -> u64 {
        self.life.steps()
    }
}

impl Effect for FemBody {
    #[cfg(feature = "serde")]
    fn to_saved(&self) -> Option<crate::world::SavedEffect> {
        Some(crate::world::SavedEffect::Fem(Box::new(self.clone())))
    }

    fn name(&self) -> &'static str {
        "FemBody"
    }

    fn is_active(&self) -> bool {
        self.life.is_active()
    }

    /// Stage 1: the support of the co-integrated surface contacts (see
    /// [`super::SurfaceCoupling::support`]).
    fn before_rigid(&mut self, ctx: &mut StepContext<'_>) {
        if self.life.is_active() {
            if self.sleep.is_asleep() {
                // Asleep, the bodies resting on it sleep in rapier too: a support force would
                // wake them, and after the nap it would be stale.
                self.scratch.surface.forget_support();
            } else {
                let params = self.params.surface;
                self.scratch.surface.push_support(ctx, &params);
            }
        }
    }

    fn after_rigid(&mut self, ctx: &mut StepContext<'_>) {
        self.step(ctx);
    }

    fn substeps(&self, dt: Real) -> u32 {
        self.substeps_for(dt)
    }

    fn after_rigid_slice(&mut self, ctx: &mut StepContext<'_>, slice: FrameSlice) {
        self.step_slice(ctx, slice);
    }

    crate::world::sleep::sleep_methods!();

    fn surface_moved(&mut self) {
        self.sleep.wake();
        self.reset_energy_budget();
        if let Some(frame) = &mut self.frame {
            // Mid-frame: the within-frame limit restarts from the next substep's energy.
            frame.rebase = true;
        }
    }

    /// The boundary surface (closed, outward), for contacts with other effects; the contact
    /// distance is the body's contact thickness.
    fn surface(&mut self) -> Option<SurfaceMut<'_>> {
        if !self.life.is_active() {
            return None;
        }
        Some(SurfaceMut {
            positions: &mut self.state.positions,
            velocities: &mut self.state.velocities,
            previous: &self.life.saved().positions,
            inverse_masses: &self.rest.inv_mass,
            triangles: &self.rest.boundary,
            vertices: &self.rest.surface_vertices,
            thickness: self.params.contact.thickness,
            closed: true,
            self_contact: false,
            self_thickness: 0.0,
            friction: self.params.contact.material.friction,
        })
    }

    /// The boundary surface, in world coordinates (only the boundary vertices).
    fn frame_meshes(&self, out: &mut Vec<FrameMesh>) {
        out.push(FrameMesh::new(
            "fem_body",
            self.rest
                .surface_vertices
                .iter()
                .map(|&v| self.state.positions[v as usize])
                .collect(),
            self.rest.surface_triangles.clone(),
            [222, 120, 84],
            MeshKind::Body,
        ));
    }

    fn diagnostics(&self) -> Diagnostics {
        let r = &self.report;
        Diagnostics {
            health: self.health().clone(),
            contacts: r.contacts + r.surface_contacts,
            measures: vec![
                Measure::new("kinetic_energy", r.kinetic_energy, "J"),
                Measure::new("elastic_energy", r.elastic_energy, "J"),
                Measure::new(
                    "volume_ratio",
                    (r.volume / self.rest.rest_volume) as f64,
                    "",
                ),
                Measure::new("min_volume_ratio", r.min_volume_ratio as f64, ""),
                Measure::new("inverted_tets", r.inverted_tets as f64, ""),
                Measure::new("max_penetration", r.max_penetration as f64, "m"),
                Measure::new("surface_contacts", r.surface_contacts as f64, ""),
                Measure::new("max_surface_pressure", r.max_surface_pressure as f64, "Pa"),
                Measure::new("substep_dt", r.substep_dt as f64, "s"),
                Measure::new("stable_dt_estimate", self.rest.stable_dt as f64, "s"),
            ],
        }
    }
}
