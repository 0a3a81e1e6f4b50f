//! The explicit step of a [`FemBody`]: per frame the candidate search, the energy allowance and
//! the substeps; per substep the pass over the tets (forces, energies, velocity sums), the
//! gather pass over the vertices (smoothing, symplectic Euler) and the contacts.

use rapier3d::geometry::ColliderHandle;

use super::body::{FemBody, FemReport};
use super::kernel::{self, signed_volume};
use super::material::Material;
use super::rest::FemRest;
use super::stability::{check_energy, FrameBudget};
use super::surface::SurfaceContacts;
use crate::math::{Matrix, Real, Vector};
use crate::par::{self, Grain};
use crate::world::{Rollback, StepContext};

/// Scratch buffers reused across substeps.
#[derive(Default)]
pub(super) struct Scratch {
    /// Per tet: corner forces, energy and the sum of its corner velocities.
    pub tets: Vec<TetOut>,
    /// Each tet's last SVD factor `V`, to warm-start the next.
    pub tet_v: Vec<Matrix>,
    pub candidates: Vec<ColliderHandle>,
    pub surface: SurfaceContacts,
}

impl Scratch {
    /// The buffers of a body with `nt` tets.
    pub fn new(nt: usize) -> Scratch {
        Scratch {
            tets: vec![TetOut::default(); nt],
            tet_v: vec![Matrix::IDENTITY; nt],
            ..Scratch::default()
        }
    }
}

/// The inputs of one substep.
#[derive(Clone, Copy)]
pub(super) struct Substep {
    /// Substep (s).
    pub dt: Real,
    /// Frame time step (s).
    pub frame_dt: Real,
    /// How long before the colliders' current poses this substep's time is (s).
    pub lag: Real,
    /// Gravity on the body (m/s²).
    pub gravity: Vector,
    /// Kinetic + elastic energy limit within the frame (J).
    pub limit: f64,
    /// `(H_0, allowance)` of the energy budget (J).
    pub budget: Option<(f64, f64)>,
}

/// What the pass over the tets leaves for the vertex pass.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct TetOut {
    pub forces: [Vector; 4],
    pub energy: Real,
    pub vsum: Vector,
}

impl FemBody {
    /// One frame: validation, candidate colliders, the energy allowance, then `substeps`
    /// substeps; a failed check stops the body through its lifecycle.
    pub(super) fn step(&mut self, ctx: &mut StepContext<'_>) {
        if !self.life.begin(&mut self.state) {
            return;
        }
        if let Err(e) = self.params.validate() {
            self.life
                .stop(&mut self.state, format!("bad parameters: {e}"));
            return;
        }
        let substeps = self.params.substeps.max(1);
        let dt = ctx.dt / substeps as Real;
        let gravity = ctx.gravity * self.params.gravity_scale;
        self.report = FemReport {
            substep_dt: dt,
            ..FemReport::default()
        };
        self.find_candidates(ctx, gravity);
        let frame = FrameBudget::new(
            &self.rest,
            &self.params.material,
            gravity,
            &ctx.colliders,
            &self.scratch.candidates,
        );
        if let Some((_, allowance)) = &mut self.budget {
            *allowance += frame.gain;
        }
        let mut limit = f64::INFINITY;
        for k in 0..substeps {
            // Substep k meets the colliders where they were at its time in the frame.
            let lag = (substeps - 1 - k) as Real * dt;
            let input = Substep {
                dt,
                frame_dt: ctx.dt,
                lag,
                gravity,
                limit,
                budget: self.budget,
            };
            match self.substep(ctx, input) {
                Ok((energy, total)) if k == 0 => {
                    limit = frame.limit(self.params.instability_ratio, energy);
                    if self.budget.is_none() && self.params.instability_ratio.is_finite() {
                        self.budget = Some(frame.reference(energy, total));
                    }
                }
                Ok(_) => {}
                Err(reason) => {
                    self.life.stop(&mut self.state, reason);
                    self.life.end();
                    return;
                }
            }
        }
        if !self.state.is_finite() {
            self.life
                .stop(&mut self.state, "state turned non-finite during a step");
        }
        self.update_measures();
        self.life.end();
    }

    /// One substep. Returns the energy `K + U` before it and the total energy (with gravity's
    /// potential), or an error message.
    fn substep(
        &mut self,
        ctx: &mut StepContext<'_>,
        input: Substep,
    ) -> std::result::Result<(f64, f64), String> {
        let Substep { dt, gravity, .. } = input;
        let p = self.params;
        let rest = &self.rest;
        let sc = &mut self.scratch;
        let state = &mut self.state;
        // Pass over the tets: forces, energies and (for the smoothing) velocity sums.
        let b = p.smoothing.blend(dt);
        let smooth = (b < 1.0).then_some(&state.velocities[..]);
        tet_pass(
            rest,
            &p.material,
            &state.positions,
            smooth,
            &mut sc.tets,
            &mut sc.tet_v,
        );
        let elastic: f64 = sc.tets.iter().map(|o| o.energy as f64).sum();
        let kinetic = kinetic(&state.velocities, &rest.masses);
        let energy = elastic + kinetic;
        let total = check_energy(
            energy,
            &state.positions,
            &rest.masses,
            &input,
            rest.stable_dt,
        )?;
        self.report.kinetic_energy = kinetic;
        self.report.elastic_energy = elastic;

        // Pass over the vertices (gather): Laplacian smoothing of the velocity with the mean
        // corner velocity of the incident tets, then symplectic Euler.
        let damp = 1.0 / (1.0 + dt * p.linear_damping);
        let inv_mass = &rest.inv_mass;
        let out = &sc.tets;
        par::for_each2(
            Grain::ELEMENT,
            &mut state.velocities,
            &mut state.positions,
            |i, v, x| {
                if b < 1.0 {
                    let count = (rest.start[i + 1] - rest.start[i]) as Real;
                    let avg = gather(rest, i, |k| out[k / 4].vsum) / (4.0 * count);
                    *v = *v * b + avg * (1.0 - b);
                }
                let f = gather(rest, i, |k| out[k / 4].forces[k % 4]);
                *v = (*v + (f * inv_mass[i] + gravity) * dt) * damp;
                *x += *v * dt;
            },
        );
        if !state.is_finite() {
            return Err("state turned non-finite during a step".into());
        }

        self.resolve_contacts(ctx, &input);
        Ok((energy, total))
    }

    fn update_measures(&mut self) {
        let mut min_j = Real::INFINITY;
        let mut inverted = 0;
        for (t, r) in self.rest.tets.iter().zip(&self.rest.rest) {
            let v = signed_volume(t.map(|i| self.state.positions[i as usize]));
            let j = v / r.volume;
            min_j = min_j.min(j);
            if j <= 0.0 {
                inverted += 1;
            }
        }
        self.report.min_volume_ratio = min_j;
        self.report.inverted_tets = inverted;
        self.report.volume = self.volume();
    }
}

/// Per-tet forces, energies and, when `velocities` is given, the sum of the four corner
/// velocities (parallel over tets; each writes only its own entry).
pub(super) fn tet_pass(
    rest: &FemRest,
    material: &Material,
    x: &[Vector],
    velocities: Option<&[Vector]>,
    out: &mut [TetOut],
    tet_v: &mut [Matrix],
) {
    par::for_each2(Grain::ELEMENT, out, tet_v, |t, o, v| {
        let tet = rest.tets[t];
        let corners = tet.map(|i| x[i as usize]);
        let (forces, energy) = kernel::tet_forces_warm(material, corners, &rest.rest[t], v);
        let vsum = velocities.map_or(Vector::ZERO, |vel| {
            vel[tet[0] as usize]
                + vel[tet[1] as usize]
                + vel[tet[2] as usize]
                + vel[tet[3] as usize]
        });
        *o = TetOut {
            forces,
            energy,
            vsum,
        };
    });
}

/// Sum of `value(4 tet + corner)` over the incident corners of vertex `i`, in incidence order.
#[inline]
pub(super) fn gather(rest: &FemRest, i: usize, value: impl Fn(usize) -> Vector) -> Vector {
    let mut s = Vector::ZERO;
    for &k in &rest.incidence[rest.start[i] as usize..rest.start[i + 1] as usize] {
        s += value(k as usize);
    }
    s
}

/// Kinetic energy `sum m v² / 2` (J), summed in `f64`.
pub(super) fn kinetic(v: &[Vector], m: &[Real]) -> f64 {
    v.iter()
        .zip(m)
        .map(|(v, &m)| 0.5 * m as f64 * v.length_squared() as f64)
        .sum()
}
