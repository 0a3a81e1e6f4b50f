//! The explicit step of a [`FemBody`]: per frame the candidate search, the energy allowance and
//! the substeps; per substep the pass over the tets (forces, energies, velocity sums), the
//! gather pass over the vertices (smoothing, symplectic Euler) and the contacts.

use rapier3d::geometry::ColliderHandle;

use super::body::{FemBody, FemReport};
use super::kernel::{self, signed_volume};
use super::material::Material;
use super::momenta::Momenta;
use super::rest::FemRest;
use super::stability::{check_energy, FrameBudget};
use super::surface::{Lean, LeanBody, SurfaceContacts};
use super::viscosity::{Viscosity, ViscousGeometry};
use crate::math::{Matrix, Real, Vector};
use crate::par::{self, Grain};
use crate::world::{FrameSlice, Rollback, StepContext};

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
    /// The vertex that takes the momentum's rounding residual this substep.
    pub dither: usize,
    /// Per tet: the strain-rate damping's forces.
    pub viscous: Vec<[Vector; 4]>,
    /// Per tet: the strain-rate damping's geometry over the frame; per vertex, its bound.
    #[cfg_attr(feature = "serde", serde(default))]
    pub viscous_geometry: Vec<ViscousGeometry>,
    #[cfg_attr(feature = "serde", serde(default))]
    pub viscous_bound: Vec<Real>,
    /// The next substep takes the strain-rate damping's geometry anew (a frame's first).
    #[cfg_attr(feature = "serde", serde(default))]
    pub viscous_stale: bool,
    /// The vertices rapier bodies lean on (the last substep's pushing surface contacts), the
    /// bodies, per vertex (empty when none) its body plus one (0: none) and per body its
    /// [`Group`].
    #[cfg_attr(feature = "serde", serde(default))]
    pub leans: Vec<Lean>,
    #[cfg_attr(feature = "serde", serde(default))]
    pub lean_bodies: Vec<LeanBody>,
    #[cfg_attr(feature = "serde", serde(default))]
    pub carry: Vec<u32>,
    #[cfg_attr(feature = "serde", serde(default))]
    pub groups: Vec<Group>,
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

/// What a frame's first slice leaves for the others (see [`FemBody::step_slice`]).
#[derive(Clone)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub(super) struct FemFrame {
    substeps: u32,
    dt: Real,
    gravity: Vector,
    budget: FrameBudget,
    limit: f64,
    /// Something outside moved the body since the last substep: the next one sets the limit
    /// and the budget's reference again.
    pub rebase: bool,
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
        self.step_slice(ctx, FrameSlice::WHOLE);
    }

    /// The substeps of `slice` of a frame (see [`FrameSlice`]): the first slice begins the
    /// frame (validation, candidates, the energy allowance), the last ends it.
    pub(super) fn step_slice(&mut self, ctx: &mut StepContext<'_>, slice: FrameSlice) {
        if slice.is_first() {
            self.frame = None;
            if self.life.is_active() && self.stays_asleep(ctx) {
                return;
            }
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
            let budget = FrameBudget::new(
                &self.rest,
                &self.params.material,
                gravity,
                &ctx.colliders,
                &self.scratch.candidates,
            );
            if let Some((_, allowance)) = &mut self.budget {
                *allowance += budget.gain;
            }
            self.scratch.surface.begin_frame(ctx, dt);
            self.scratch.viscous_stale = true;
            self.frame = Some(FemFrame {
                substeps,
                dt,
                gravity,
                budget,
                limit: f64::INFINITY,
                rebase: true,
            });
        }
        let Some(frame) = self.frame.take() else {
            return; // stopped earlier in the frame
        };
        let FemFrame {
            substeps,
            dt,
            gravity,
            ..
        } = frame;
        let (mut limit, mut rebase) = (frame.limit, frame.rebase);
        for k in slice.range(substeps) {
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
                Ok((energy, total)) if rebase => {
                    rebase = false;
                    limit = frame.budget.limit(self.params.instability_ratio, energy);
                    if self.budget.is_none() && self.params.instability_ratio.is_finite() {
                        self.budget = Some(frame.budget.reference(energy, total));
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
        if !slice.is_last() {
            self.frame = Some(FemFrame {
                limit,
                rebase,
                ..frame
            });
            return;
        }
        self.scratch.surface.end_frame(ctx);
        self.report.max_surface_pressure = self.scratch.surface.take_frame_pressure(
            &self.state.positions,
            &self.rest.boundary,
            ctx.dt,
        );
        if !self.state.is_finite() {
            self.life
                .stop(&mut self.state, "state turned non-finite during a step");
        }
        self.update_measures();
        self.life.end();
        if self.life.is_active() {
            self.observe_sleep(ctx);
        }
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
            let mut squeeze = if j > 0.0 && j < 1.0 {
                j.powf(1.5) / (1.0 - j.ln()).sqrt()
            } else if j <= 0.0 && self.steps() > 0 {
                0.1
            } else {
                1.0
            };
            // A rapier body pressing on the surface at the material's Young's modulus or more
            // squeezes the tets under it to the clamp (or would, within the frame, at a
            // coarser substep): the most compressed tets' substep from the start.
            if self.report.max_surface_pressure >= p.material.young_modulus() {
                squeeze = squeeze.min(0.1);
            }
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
                    let s = gather_tets(rest, out, &[], i);
                    if b < 1.0 {
                        let count = (rest.start[i + 1] - rest.start[i]) as Real;
                        let avg = s.vsum / (4.0 * count);
                        *v = *v * b + avg * (1.0 - b);
                    }
                    *v = (*v + (s.force * inv_mass[i] + gravity) * dt) * damp;
                    *x += *v * dt;
                },
            );
        } else {
            // Smoothing, damping and strain-rate damping; then the body's linear and angular
            // momentum are set to what gravity alone makes of their values at the substep's
            // start, with a rigid velocity field: what the internal forces and the damping did
            // to them (the damping's share, and the f32 rounding of everything) is undone, so
            // the damping acts on the motion relative to the body's rigid motion only and the
            // internal forces exchange no momentum.
            let damp = 1.0 / (1.0 + dt * p.damping);
            let mut start = Momenta::of(&state.positions, &rest.masses, &state.velocities);
            let mean = start.mean_velocity();
            // Strain-rate damping from the substep's starting velocities.
            let viscosity = Viscosity::new(&p.material, p.strain_damping);
            if let Some(visc) = &viscosity {
                let (nt, nv) = (rest.tets.len(), state.positions.len());
                if sc.viscous_stale || sc.viscous_geometry.len() != nt {
                    sc.viscous_geometry.resize(nt, ViscousGeometry::default());
                    sc.viscous_bound.resize(nv, 0.0);
                    visc.geometry(
                        rest,
                        &state.positions,
                        &mut sc.viscous_geometry,
                        &mut sc.viscous_bound,
                    );
                    sc.viscous_stale = false;
                }
                sc.viscous.resize(nt, [Vector::ZERO; 4]);
                visc.pass(
                    rest,
                    &sc.viscous_geometry,
                    &state.velocities,
                    &mut sc.viscous,
                );
            }
            let visc: &[[Vector; 4]] = if viscosity.is_some() {
                &sc.viscous
            } else {
                &[]
            };
            let visc_bound: &[Real] = &sc.viscous_bound;
            // The vertices rapier bodies lean on move with the body along the contacts' normal:
            // the common part of their viscous forces along it moves the body and them as one
            // node (see `super::viscosity`).
            sc.carry.clear();
            sc.groups.clear();
            if let Some(vz) = &viscosity {
                sc.surface.leaning(&mut sc.leans, &mut sc.lean_bodies);
                if !sc.leans.is_empty() {
                    sc.carry.resize(state.positions.len(), 0);
                    sc.groups.resize(sc.lean_bodies.len(), Group::default());
                    for l in &sc.leans {
                        let e = &mut sc.carry[l.vertex as usize];
                        if *e == 0 {
                            *e = l.body + 1;
                            let g = &mut sc.groups[l.body as usize];
                            g.vertex_mass += rest.masses[l.vertex as usize];
                            let n = sc.lean_bodies[l.body as usize].normal;
                            g.force +=
                                n.dot(gather_tets(rest, out, visc, l.vertex as usize).viscous);
                            g.momentum += rest.masses[l.vertex as usize]
                                * n.dot(state.velocities[l.vertex as usize]);
                        }
                    }
                    for (t, tet) in rest.tets.iter().enumerate() {
                        let Some(b) = tet.iter().map(|&i| sc.carry[i as usize]).find(|&b| b > 0)
                        else {
                            continue;
                        };
                        let group = tet.map(|i| sc.carry[i as usize] == b);
                        let n = sc.lean_bodies[b as usize - 1].normal;
                        let g = &mut sc.groups[b as usize - 1];
                        g.bound += vz.group_bound(&sc.viscous_geometry[t], group);
                        g.stiffness += vz.group_stiffness(&sc.viscous_geometry[t], group, n);
                    }
                    for (g, lb) in sc.groups.iter_mut().zip(&sc.lean_bodies) {
                        // A body whose vertices all lean on others first has no node; a body
                        // lighter than what limits its vertices' own changes (`m_S + dt G_S`)
                        // is reached by them already and keeps the per-vertex limit (as one
                        // node, a 1.4 kg ball dropped on a jelly bounced off it and rolled
                        // away, and a stack of 25.6 kg boxes swayed more).
                        if g.vertex_mass <= 0.0 || lb.mass < g.vertex_mass + dt * g.bound {
                            continue;
                        }
                        // The force with the body's velocity for the vertices' common one.
                        let Some(vb) = sc.surface.body_velocity(
                            ctx,
                            lb.index as usize,
                            lb.arm,
                            p.surface.co_integrate,
                        ) else {
                            continue;
                        };
                        let slip = g.momentum / g.vertex_mass - lb.normal.dot(vb);
                        let force = g.force + g.stiffness * slip;
                        g.dv = force * (dt / (lb.mass + g.vertex_mass + dt * g.bound));
                        g.active = g.dv.is_finite();
                        if !g.active {
                            g.dv = 0.0;
                        }
                    }
                }
            }
            let (carry, groups, lean_bodies) = (&sc.carry[..], &sc.groups[..], &sc.lean_bodies[..]);
            par::for_each_chunk(Grain::ELEMENT, &mut state.velocities, CHUNK, |c, chunk| {
                for (k, v) in chunk.iter_mut().enumerate() {
                    let i = c * CHUNK + k;
                    let s = gather_tets(rest, out, visc, i);
                    // Strain-rate damping, limited per vertex (see `super::viscosity`).
                    let dv_visc = if viscosity.is_some() {
                        let own = dt / (rest.masses[i] + dt * visc_bound[i]);
                        match carry.get(i) {
                            Some(&b) if b > 0 && groups[b as usize - 1].active => {
                                let (g, n) =
                                    (&groups[b as usize - 1], lean_bodies[b as usize - 1].normal);
                                let f_n = n.dot(s.viscous);
                                let own_part = f_n - g.force * (rest.masses[i] / g.vertex_mass);
                                (s.viscous - n * f_n) * own + n * (g.dv + own_part * own)
                            }
                            _ => s.viscous * own,
                        }
                    } else {
                        Vector::ZERO
                    };
                    // Relative to the body's mean velocity, so that a body in rigid motion is
                    // not rounded toward a biased velocity every substep.
                    let mut u = *v - mean;
                    if b < 1.0 {
                        let count = (rest.start[i + 1] - rest.start[i]) as Real;
                        let avg = s.vsum / (4.0 * count);
                        u += (avg - *v) * (1.0 - b);
                    }
                    u = (u + s.force * (inv_mass[i] * dt)) * damp + dv_visc;
                    *v = mean + gravity * dt + u;
                }
            });
            // Each leaning body takes its mass times its group's common velocity change, as an
            // impulse through its centre of mass (with the torque of the contacts' mean point,
            // a three-box stack on the block swayed 2-3 mm and grew at strain_damping 0.1 s;
            // without, 0.9-1.2 mm). It leaves the soft body as a uniform velocity change (the
            // momentum correction keeps it given and turns nothing).
            if !groups.is_empty() {
                let mut total = rapier3d::na::Vector3::<f64>::zeros();
                for (g, lb) in groups.iter().zip(lean_bodies).filter(|(g, _)| g.active) {
                    let j = lb.normal * (lb.mass * g.dv);
                    total += rapier3d::na::Vector3::new(j.x as f64, j.y as f64, j.z as f64);
                    sc.surface.give_body(
                        ctx,
                        lb.index as usize,
                        [j.x as f64, j.y as f64, j.z as f64],
                        p.surface.co_integrate,
                    );
                }
                start.exchange(total);
            }
            let (c, dv, dw) = start.correction(
                &state.positions,
                &rest.masses,
                &state.velocities,
                gravity * dt,
            );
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
            if p.air_drag == 0.0 {
                // The last f32 rounding of a body in near-rigid motion is correlated over its
                // vertices; what it left of the linear momentum goes to one vertex (a
                // different one each substep), where it is a few ulps of velocity.
                sc.dither = (sc.dither + 1) % state.velocities.len().max(1);
                start.settle(&rest.masses, &mut state.velocities, gravity * dt, sc.dither);
            }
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

/// A body leaning on the surface and the vertices under it, as one node along the contacts'
/// normal for the strain-rate damping: their common velocity change `dv = dt F / (M + m + dt
/// G_S)` (m/s) from the sum `F` (N) of the vertices' viscous forces along the normal, the
/// body's mass `M` along it, the vertices' `m` and the group's bound `G_S` (N s/m).
#[derive(Clone, Copy, Debug, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub(super) struct Group {
    vertex_mass: Real,
    /// The vertices' momentum along the normal (N s).
    momentum: Real,
    force: Real,
    bound: Real,
    /// The group's viscous stiffness along the normal (N s/m).
    stiffness: Real,
    dv: Real,
    /// The node takes part (else its vertices keep the per-vertex limit and the body gets
    /// nothing).
    active: bool,
}

/// What the incident corners of one vertex sum to.
struct Gathered {
    /// Elastic force (N).
    force: Vector,
    /// Sum of the incident tets' corner-velocity sums (m/s).
    vsum: Vector,
    /// Strain-rate damping force (N).
    viscous: Vector,
}

/// The sums of [`Gathered`] over the incident corners of vertex `i`, in incidence order, in
/// one walk over them (`visc` empty: no strain-rate damping).
#[inline(always)]
fn gather_tets(rest: &FemRest, out: &[TetOut], visc: &[[Vector; 4]], i: usize) -> Gathered {
    let mut s = Gathered {
        force: Vector::ZERO,
        vsum: Vector::ZERO,
        viscous: Vector::ZERO,
    };
    for &k in &rest.incidence[rest.start[i] as usize..rest.start[i + 1] as usize] {
        let (t, c) = (k as usize / 4, k as usize % 4);
        s.force += out[t].forces[c];
        s.vsum += out[t].vsum;
        if let Some(w) = visc.get(t) {
            s.viscous += w[c];
        }
    }
    s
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

/// Vertices per chunk of the parallel vertex pass.
const CHUNK: usize = 256;
