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
#[derive(Clone, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub(super) struct Scratch {
    /// Per tet: corner forces, energy and the sum of its corner velocities.
    pub tets: Vec<TetOut>,
    /// Each tet's last SVD factor `V`, to warm-start the next.
    pub tet_v: Vec<Matrix>,
    pub candidates: Vec<ColliderHandle>,
    /// The candidates that are not dynamic bodies.
    pub passive: Vec<ColliderHandle>,
    pub surface: SurfaceContacts,
    /// Per vertex: the velocity the smoothing and damping took this substep.
    pub taken: Vec<Vector>,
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
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub(super) struct TetOut {
    pub forces: [Vector; 4],
    pub energy: Real,
    pub vsum: Vector,
}

impl FemBody {
    /// One frame: validation, candidate colliders, the energy allowance, then `substeps`
    /// substeps; a failed check stops the body through its lifecycle.
    pub(super) fn step(&mut self, ctx: &mut StepContext<'_>) {
        if !self
            .life
            .begin_checked(&mut self.state, self.params.validate())
        {
            return;
        }
        let substeps = self.substeps_for(ctx.dt);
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
        self.scratch.surface.begin_frame();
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
        self.scratch.surface.end_frame(ctx);
        if !self.state.is_finite() {
            self.life
                .stop(&mut self.state, "state turned non-finite during a step");
        }
        self.update_measures();
        self.life.end();
    }

    /// The substeps of a frame of `frame_dt` seconds (see [`super::FemParameters::substeps`]
    /// and [`super::FemParameters::auto_substeps`]).
    pub(super) fn substeps_for(&self, frame_dt: Real) -> u32 {
        let p = &self.params;
        let mut n = p.substeps.max(1);
        if let Some(f) = p.auto_substeps {
            // Compressed elements are stiffer and shorter: the CFL estimate shrinks about as
            // J^1.5 / sqrt(1 - ln J) for the most compressed tet of the last frame.
            let j = self.report.min_volume_ratio;
            let squeeze = if j > 0.0 && j < 1.0 {
                j.powf(1.5) / (1.0 - j.ln()).sqrt()
            } else if j <= 0.0 && self.steps() > 0 {
                0.1
            } else {
                1.0
            };
            let stable = self.stable_dt_estimate() * squeeze.max(0.1);
            if stable > 0.0 && stable.is_finite() {
                let want = (frame_dt / (f * stable)).ceil();
                let want = if want.is_finite() {
                    want.min(p.max_substeps as Real)
                } else {
                    1.0
                };
                n = n.max(want as u32);
            }
        }
        n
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
        // corner velocity of the incident tets, then symplectic Euler with damping.
        let inv_mass = &rest.inv_mass;
        let out = &sc.tets;
        if !p.rigid_frame {
            // The classic path: smoothing and damping on absolute velocities (drag).
            let damp = 1.0 / (1.0 + dt * (p.damping + p.air_drag));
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
        } else {
            // Smoothing and damping, then the linear and angular momentum they took restored
            // with a rigid velocity field: what is left damps the motion relative to the body's
            // rigid motion only.
            let damp = 1.0 / (1.0 + dt * p.damping);
            sc.taken.resize(state.velocities.len(), Vector::ZERO);
            par::for_each2(
                Grain::ELEMENT,
                &mut state.velocities,
                &mut sc.taken,
                |i, v, taken| {
                    let f = gather(rest, i, |k| out[k / 4].forces[k % 4]);
                    let free = *v + (f * inv_mass[i] + gravity) * dt;
                    if b < 1.0 {
                        let count = (rest.start[i + 1] - rest.start[i]) as Real;
                        let avg = gather(rest, i, |k| out[k / 4].vsum) / (4.0 * count);
                        *v = *v * b + avg * (1.0 - b);
                    }
                    *v = (*v + (f * inv_mass[i] + gravity) * dt) * damp;
                    *taken = free - *v;
                },
            );
            let (c, dv, dw) = rigid_restore(&state.positions, &rest.masses, &sc.taken);
            let drag = 1.0 / (1.0 + dt * p.air_drag);
            par::for_each2(
                Grain::ELEMENT,
                &mut state.velocities,
                &mut state.positions,
                |_, v, x| {
                    *v = (*v + dv + dw.cross(*x - c)) * drag;
                    *x += *v * dt;
                },
            );
        }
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

/// The rigid velocity field `dv + dw x (x - c)` that carries the linear and angular momentum of
/// the velocity changes `taken` (`c` the centre of mass): `dv = sum m taken / M`,
/// `dw = I⁻¹ sum m (x - c) x taken`. Sums in `f64`, relative to the first vertex.
pub(super) fn rigid_restore(
    x: &[Vector],
    m: &[Real],
    taken: &[Vector],
) -> (Vector, Vector, Vector) {
    use rapier3d::na::{Matrix3, Vector3};
    let Some(&o) = x.first() else {
        return (Vector::ZERO, Vector::ZERO, Vector::ZERO);
    };
    let mut total = 0.0f64;
    let mut first = Vector3::<f64>::zeros();
    let mut second = Matrix3::<f64>::zeros();
    let mut p = Vector3::<f64>::zeros();
    let mut l = Vector3::<f64>::zeros();
    for ((xi, &mi), ti) in x.iter().zip(m).zip(taken) {
        let r = *xi - o;
        let r = Vector3::new(r.x as f64, r.y as f64, r.z as f64);
        let t = Vector3::new(ti.x as f64, ti.y as f64, ti.z as f64);
        let mi = mi as f64;
        total += mi;
        first += r * mi;
        second += r * r.transpose() * mi;
        p += t * mi;
        l += r.cross(&t) * mi;
    }
    if total <= 0.0 {
        return (Vector::ZERO, Vector::ZERO, Vector::ZERO);
    }
    let c = first / total;
    // Second moment about the centre of mass, then the inertia tensor.
    let s = second - c * c.transpose() * total;
    let inertia = Matrix3::identity() * s.trace() - s;
    let l_c = l - c.cross(&p);
    let dw = inertia
        .try_inverse()
        .map_or(Vector3::zeros(), |inv| inv * l_c);
    let dv = p / total;
    let to = |v: Vector3<f64>| Vector::new(v.x as Real, v.y as Real, v.z as Real);
    (o + to(c), to(dv), to(dw))
}
