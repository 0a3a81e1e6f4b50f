//! The [`FemBody`] effect: its parameters, builder, rest data, state and the explicit step.

use rapier3d::geometry::{ColliderHandle, InteractionGroups};

use super::kernel::{self, signed_volume, TetRest};
use super::material::Material;
use super::surface::{SurfaceContacts, SurfaceCoupling};
use super::tet_mesh::{boundary_of, TetMesh};
use crate::collision::ContactMaterial;
use crate::coupling::{particle_candidates, resolve_particle_contacts_at, ContactParameters};
use crate::error::{check_param, PliantError, Result};
use crate::math::{is_finite, Matrix, Pose, Real, Vector};
use crate::mesh::Mass;
use crate::mesh::{FrameMesh, MeshKind};
use crate::par::{self, Grain};
use crate::world::{Diagnostics, Effect, Health, Measure, StepContext};

/// Laplacian velocity smoothing: each substep every vertex's velocity is blended with the mean
/// velocity of its tets' corners, `v_i <- b v_i + (1 - b) (sum over incident tets of the sum of
/// their 4 corner velocities) / (4 x number of incident tets)`.
///
/// It removes the high-frequency oscillation explicit integration cannot damp (the classic scene
/// explodes without it). The blend per substep is `b = beta^(dt_sub / interval)`, so the amount
/// of smoothing per second does not depend on the number of substeps and results converge as
/// the substep shrinks. It keeps uniform translation exactly; it damps rotation and deformation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Smoothing {
    /// Fraction of its own velocity a vertex keeps per `interval` (dimensionless, `[0, 1]`).
    /// Default `0.9` (the classic scene). `1.0` switches smoothing off.
    pub beta: Real,
    /// The time over which `beta` applies (s). Default `0.003` (the classic substep).
    pub interval: Real,
}

impl Smoothing {
    /// No smoothing.
    pub const OFF: Smoothing = Smoothing {
        beta: 1.0,
        interval: 0.003,
    };

    /// The blend `b` for a substep of `dt` seconds.
    pub fn blend(&self, dt: Real) -> Real {
        if self.beta >= 1.0 {
            1.0
        } else {
            self.beta.powf(dt / self.interval)
        }
    }
}

impl Default for Smoothing {
    fn default() -> Self {
        Smoothing {
            beta: 0.9,
            interval: 0.003,
        }
    }
}

/// The knobs of a [`FemBody`]. The defaults are the classic "bouncy house" scene's.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FemParameters {
    /// The elastic material. Default: `lambda = 20000`, `mu = 5000` Pa (E = 14000 Pa,
    /// nu = 0.4), [`super::Model::StVkGreen`].
    pub material: Material,
    /// Explicit substeps per frame: the substep is `dt / substeps`. Default `10` (0.003 s at a
    /// 0.03 s frame). Cost: linear. Accuracy: first order in the substep; stability: the
    /// substep must stay below about [`FemBody::stable_dt_estimate`].
    pub substeps: u32,
    /// Velocity damping (1/s): `v *= 1 / (1 + dt_sub c)` every substep. Default `0.3337`
    /// (the classic factor 0.999 per 0.003 s substep). `0.0` switches it off.
    pub linear_damping: Real,
    /// Laplacian velocity smoothing. Default: beta `0.9` per `0.003` s. [`Smoothing::OFF`]
    /// switches it off.
    pub smoothing: Smoothing,
    /// How vertices touch rapier's colliders (restitution, friction, thickness), through the
    /// shared [`crate::coupling::resolve_particle_contacts`] (each substep against the
    /// colliders rewound to that substep's time, [`resolve_particle_contacts_at`]). Default: restitution `0.5`, friction `0.5`,
    /// thickness `0.01` m, resting speed `0.05` m/s.
    pub contact: ContactParameters,
    /// How the soft surface pushes on dynamic rapier bodies lying on it (see
    /// [`SurfaceCoupling`]). Default on.
    pub surface: SurfaceCoupling,
    /// Multiplier on rapier's gravity. Default `1.0`.
    pub gravity_scale: Real,
    /// Which colliders the body touches, as rapier's collision groups. Default: all.
    pub groups: InteractionGroups,
    /// Instability detection. The body stops ([`Health::Stopped`]) when, within a frame, its
    /// kinetic plus elastic energy exceeds this many times its value at the start of the frame
    /// plus an allowance `A` (the work gravity can do over the body's size, `M |g| L`, the
    /// elastic energy of a uniform 1 % strain, `(lambda + 2 mu) V 1e-4 / 2`, and the kinetic
    /// energy of the dynamic bodies near it); or when its total energy (with gravity's
    /// potential) rises above its value at the first step (or the last
    /// [`FemBody::reset_energy_budget`]) by more than `A` plus, summed over the frames, what the
    /// moving colliders near it could give (`M v²/2` for each, plus a dynamic body's own kinetic
    /// energy) and a quarter of its kinetic plus elastic energy at the reference (the
    /// integrator's energy oscillation). The first catches fast blow-ups, the second slow growth. Default `10`.
    /// `Real::INFINITY` switches both off (non-finite states still stop the body). Cost: sums
    /// over tets and vertices per substep.
    pub instability_ratio: Real,
}

impl Default for FemParameters {
    fn default() -> Self {
        FemParameters {
            material: Material::from_lame(20000.0, 5000.0).expect("valid"),
            substeps: 10,
            linear_damping: 0.3337,
            smoothing: Smoothing::default(),
            contact: ContactParameters {
                material: ContactMaterial {
                    restitution: 0.5,
                    friction: 0.5,
                    ..ContactMaterial::default()
                },
                thickness: 0.01,
                resting_speed: 0.05,
            },
            surface: SurfaceCoupling::default(),
            gravity_scale: 1.0,
            groups: InteractionGroups::all(),
            instability_ratio: 10.0,
        }
    }
}

impl FemParameters {
    /// Checks every range documented on the fields.
    ///
    /// # Errors
    /// [`PliantError::BadParameter`] naming the field.
    pub fn validate(&self) -> Result<()> {
        self.material.validate()?;
        check_param("substeps", self.substeps as Real, ">= 1", |x| x >= 1.0)?;
        check_param("linear_damping", self.linear_damping, ">= 0 (1/s)", |x| {
            x >= 0.0
        })?;
        check_param("smoothing.beta", self.smoothing.beta, "in [0, 1]", |x| {
            (0.0..=1.0).contains(&x)
        })?;
        check_param(
            "smoothing.interval",
            self.smoothing.interval,
            "> 0 (s)",
            |x| x > 0.0,
        )?;
        check_param(
            "contact.restitution",
            self.contact.material.restitution,
            ">= 0",
            |x| x >= 0.0,
        )?;
        check_param(
            "contact.friction",
            self.contact.material.friction,
            ">= 0",
            |x| x >= 0.0,
        )?;
        check_param(
            "contact.thickness",
            self.contact.thickness,
            ">= 0 (m)",
            |x| x >= 0.0,
        )?;
        check_param(
            "contact.resting_speed",
            self.contact.resting_speed,
            ">= 0 (m/s)",
            |x| x >= 0.0,
        )?;
        self.surface.validate()?;
        check_param("gravity_scale", self.gravity_scale, "finite", |_| true)?;
        if self.instability_ratio.is_nan() || self.instability_ratio <= 1.0 {
            return Err(PliantError::BadParameter {
                name: "instability_ratio",
                value: self.instability_ratio,
                expected: "> 1 (or infinity to switch off)",
            });
        }
        Ok(())
    }
}

/// Rest data: topology, `D_m⁻¹`, volumes, masses and the incidence lists of the gather loops.
#[derive(Clone, Debug)]
pub(crate) struct FemRest {
    pub tets: Vec<[u32; 4]>,
    pub rest: Vec<TetRest>,
    /// For vertex `i`, `incidence[start[i]..start[i + 1]]` are `4 tet + corner`.
    pub start: Vec<u32>,
    pub incidence: Vec<u32>,
    pub masses: Vec<Real>,
    pub inv_mass: Vec<Real>,
    pub total_mass: Real,
    pub rest_volume: Real,
    pub boundary: Vec<[u32; 3]>,
    /// The boundary's vertices in increasing order, and its triangles renumbered into them.
    pub surface_vertices: Vec<u32>,
    pub surface_triangles: Vec<[u32; 3]>,
    /// Rest bounding-box diagonal (m).
    pub size: Real,
    pub stable_dt: Real,
}

/// Scratch buffers reused across substeps.
#[derive(Default)]
struct Scratch {
    /// Per tet: corner forces, energy and the sum of its corner velocities.
    tets: Vec<TetOut>,
    /// Each tet's last SVD factor `V`, to warm-start the next.
    tet_v: Vec<Matrix>,
    candidates: Vec<ColliderHandle>,
    surface: SurfaceContacts,
}

/// Builds a [`FemBody`].
pub struct FemBuilder {
    mesh: TetMesh,
    mass: Mass,
    pose: Pose,
    linvel: Vector,
    params: FemParameters,
}

impl FemBuilder {
    /// How the vertex masses are given (see [`Mass`]); the shorthands below set it too.
    /// Default `Mass::PerVertex(1.0)` (the classic scene).
    pub fn mass(mut self, mass: Mass) -> Self {
        self.mass = mass;
        self
    }

    /// Masses from a density (kg/m³): each tet gives `rho V / 4` to each corner (lumped mass).
    pub fn density(mut self, rho: Real) -> Self {
        self.mass = Mass::Density(rho);
        self
    }

    /// The same mass (kg) for every vertex. The default, with 1 kg (the classic scene).
    pub fn vertex_mass(mut self, m: Real) -> Self {
        self.mass = Mass::PerVertex(m);
        self
    }

    /// One mass (kg) per vertex.
    pub fn masses(mut self, masses: Vec<Real>) -> Self {
        self.mass = Mass::List(masses);
        self
    }

    /// A total mass (kg), spread over the vertices like a uniform density.
    pub fn total_mass(mut self, m: Real) -> Self {
        self.mass = Mass::Total(m);
        self
    }

    /// The material (shortcut for `parameters.material`).
    pub fn material(mut self, material: Material) -> Self {
        self.params.material = material;
        self
    }

    /// All the knobs. Default [`FemParameters::default`].
    pub fn parameters(mut self, params: FemParameters) -> Self {
        self.params = params;
        self
    }

    /// Placement of the mesh in the world (the rest shape is the mesh as given, so the pose
    /// moves the body without deforming it). Default identity.
    pub fn pose(mut self, pose: Pose) -> Self {
        self.pose = pose;
        self
    }

    /// Initial velocity of every vertex (m/s). Default zero.
    pub fn linvel(mut self, v: Vector) -> Self {
        self.linvel = v;
        self
    }

    /// Validates and builds.
    ///
    /// # Errors
    /// - a parameter out of range ([`FemParameters::validate`]);
    /// - [`PliantError::NonFinite`] for a non-finite pose or velocity;
    /// - [`PliantError::Degenerate`] (`element: "vertex"`) for a vertex no tet uses
    ///   (see [`TetMesh::compacted`]), or a tet whose volume rounds to zero in `f32`;
    /// - [`PliantError::NonPositiveMass`] for a zero, negative or non-finite mass or density;
    /// - [`PliantError::BadParameter`] (`"masses.len()"`) for a mass list of the wrong length.
    pub fn build(self) -> Result<FemBody> {
        self.params.validate()?;
        if !is_finite(self.linvel) {
            return Err(PliantError::NonFinite {
                what: "velocity",
                index: 0,
            });
        }
        let pose_ok = is_finite(self.pose.translation)
            && self.pose.rotation.is_finite()
            && self.pose.rotation.is_normalized();
        if !pose_ok {
            return Err(PliantError::NonFinite {
                what: "pose",
                index: 0,
            });
        }
        let mesh = self.mesh.transformed(&self.pose);
        let n = mesh.num_vertices();
        if let Some(i) = mesh.used_vertices().iter().position(|u| !u) {
            return Err(PliantError::Degenerate {
                element: "vertex",
                index: i,
                reason: "used by no tetrahedron (see TetMesh::compacted)",
            });
        }
        let rest = mesh.rest_data()?;
        let tets = mesh.tets().to_vec();
        // Lumped volume per vertex.
        let mut lumped: Vec<Real> = vec![0.0; n];
        for (t, r) in tets.iter().zip(&rest) {
            for &v in t {
                lumped[v as usize] += r.volume / 4.0;
            }
        }
        let rest_volume = mesh.volume();
        let masses = self.mass.vertex_masses(&lumped, rest_volume)?;
        let inv_mass = masses.iter().map(|m| 1.0 / m).collect();
        let total_mass = masses.iter().sum();
        // Incidence lists (CSR), in tet order per vertex.
        let mut count = vec![0u32; n + 1];
        for t in &tets {
            for &v in t {
                count[v as usize + 1] += 1;
            }
        }
        for i in 0..n {
            count[i + 1] += count[i];
        }
        let start = count.clone();
        let mut fill = count;
        let mut incidence = vec![0u32; start[n] as usize];
        for (ti, t) in tets.iter().enumerate() {
            for (c, &v) in t.iter().enumerate() {
                let slot = &mut fill[v as usize];
                incidence[*slot as usize] = (4 * ti + c) as u32;
                *slot += 1;
            }
        }
        let (lo, hi) = mesh.aabb();
        let stable_dt = stable_dt_estimate(&mesh, &rest, &masses, &lumped, &self.params.material);
        let positions = mesh.positions().to_vec();
        let velocities = vec![self.linvel; n];
        let nt = tets.len();
        let boundary = boundary_of(&tets);
        let mut surface_vertices: Vec<u32> = boundary.iter().flatten().copied().collect();
        surface_vertices.sort_unstable();
        surface_vertices.dedup();
        let mut map = vec![0u32; n];
        for (k, &v) in surface_vertices.iter().enumerate() {
            map[v as usize] = k as u32;
        }
        let surface_triangles = boundary
            .iter()
            .map(|t| t.map(|v| map[v as usize]))
            .collect();
        Ok(FemBody {
            rest: FemRest {
                boundary,
                surface_vertices,
                surface_triangles,
                tets,
                rest,
                start,
                incidence,
                masses,
                inv_mass,
                total_mass,
                rest_volume,
                size: (hi - lo).length(),
                stable_dt,
            },
            params: self.params,
            last_finite: (positions.clone(), velocities.clone()),
            positions,
            velocities,
            health: Health::Active,
            steps: 0,
            report: Report::default(),
            budget: None,
            scratch: Scratch {
                tets: vec![TetOut::default(); nt],
                tet_v: vec![Matrix::IDENTITY; nt],
                ..Scratch::default()
            },
        })
    }
}

/// A CFL-type estimate of the largest stable explicit substep (s): the smallest, over tets, of
/// the tet's smallest height divided by the P-wave speed `sqrt((lambda + 2 mu) / rho)`, with
/// `rho` the lighter corner's mass over its lumped volume.
fn stable_dt_estimate(
    mesh: &TetMesh,
    rest: &[TetRest],
    masses: &[Real],
    lumped: &[Real],
    material: &Material,
) -> Real {
    let mut best = Real::INFINITY;
    for (i, (t, r)) in mesh.tets().iter().zip(rest).enumerate() {
        let x = mesh.tet_positions(i);
        let mut max_area: Real = 0.0;
        for f in super::tet_mesh::TET_FACES {
            let a = 0.5 * (x[f[1]] - x[f[0]]).cross(x[f[2]] - x[f[0]]).length();
            max_area = max_area.max(a);
        }
        let height = 3.0 * r.volume / max_area;
        let rho = t
            .iter()
            .map(|&v| masses[v as usize] / lumped[v as usize])
            .fold(Real::INFINITY, Real::min);
        let c = (material.p_wave_modulus() / rho).sqrt();
        best = best.min(height / c);
    }
    best
}

/// What the last step measured.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Report {
    contacts: usize,
    surface_contacts: usize,
    max_penetration: Real,
    kinetic: f64,
    elastic: f64,
    min_j: Real,
    inverted: usize,
    volume: Real,
    substep_dt: Real,
}

/// A tetrahedral finite-element soft body, integrated explicitly (symplectic Euler) with
/// substeps, colliding with every rapier collider. See the [module docs](super) for the method,
/// the materials and the coupling with rapier bodies.
pub struct FemBody {
    pub(crate) rest: FemRest,
    /// The knobs; may be changed between steps (the material too).
    pub params: FemParameters,
    positions: Vec<Vector>,
    velocities: Vec<Vector>,
    last_finite: (Vec<Vector>, Vec<Vector>),
    health: Health,
    steps: u64,
    report: Report,
    scratch: Scratch,
    /// `(H_0, allowance)` of the energy-budget check: total energy at the reference time and
    /// what the body may have gained since (J). `None` until the next step sets it.
    budget: Option<(f64, f64)>,
}

impl FemBody {
    /// Starts building a body on `mesh` (its positions are the rest shape).
    pub fn builder(mesh: TetMesh) -> FemBuilder {
        FemBuilder {
            mesh,
            mass: Mass::PerVertex(1.0),
            pose: Pose::IDENTITY,
            linvel: Vector::ZERO,
            params: FemParameters::default(),
        }
    }

    /// Vertex positions (m).
    pub fn positions(&self) -> &[Vector] {
        &self.positions
    }

    /// Vertex positions, mutably and unvalidated (scripted deformation, crushing tests). A
    /// non-finite value stops the body at the next step.
    pub fn positions_mut(&mut self) -> &mut [Vector] {
        self.budget = None;
        &mut self.positions
    }

    /// Vertex velocities (m/s).
    pub fn velocities(&self) -> &[Vector] {
        &self.velocities
    }

    /// Vertex velocities, mutably and unvalidated. A non-finite value stops the body at the
    /// next step.
    pub fn velocities_mut(&mut self) -> &mut [Vector] {
        self.budget = None;
        &mut self.velocities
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
        super::tet_mesh::volume_of(&self.positions, &self.rest.tets)
    }

    /// Centre of mass (m).
    pub fn center_of_mass(&self) -> Vector {
        let mut c = Vector::ZERO;
        for (x, m) in self.positions.iter().zip(&self.rest.masses) {
            c += *x * *m;
        }
        c / self.rest.total_mass
    }

    /// Linear momentum (kg m/s).
    pub fn momentum(&self) -> Vector {
        let mut p = Vector::ZERO;
        for (v, m) in self.velocities.iter().zip(&self.rest.masses) {
            p += *v * *m;
        }
        p
    }

    /// Kinetic energy (J).
    pub fn kinetic_energy(&self) -> Real {
        kinetic(&self.velocities, &self.rest.masses) as Real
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
            &self.positions,
            None,
            &mut out,
            &mut tv,
        );
        let mut f = vec![Vector::ZERO; self.positions.len()];
        par::fill(Grain::ELEMENT, &mut f, |i| {
            gather(&self.rest, i, |k| out[k / 4].forces[k % 4])
        });
        (f, out.iter().map(|o| o.energy as f64).sum::<f64>() as Real)
    }

    /// The estimated largest stable substep (s) for the material given at build time (see
    /// [`FemParameters::substeps`]). A CFL estimate: the real limit also depends on the
    /// deformation (StVK stiffens under stretch, Neo-Hookean under compression).
    pub fn stable_dt_estimate(&self) -> Real {
        self.rest.stable_dt
    }

    /// Health: active, or stopped (non-finite state or detected instability).
    pub fn health(&self) -> &Health {
        &self.health
    }

    /// Frames stepped.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    fn stop(&mut self, reason: String) {
        self.positions.clone_from(&self.last_finite.0);
        self.velocities.iter_mut().for_each(|v| *v = Vector::ZERO);
        self.health = Health::Stopped {
            reason,
            step: self.steps,
        };
    }

    fn state_is_finite(&self) -> bool {
        self.positions.iter().all(|&p| is_finite(p))
            && self.velocities.iter().all(|&v| is_finite(v))
    }

    /// One substep. Returns the energy `K + U` before it, or an error message.
    fn substep(
        &mut self,
        ctx: &mut StepContext<'_>,
        input: Substep,
    ) -> std::result::Result<(f64, f64), String> {
        let Substep {
            dt,
            frame_dt,
            lag,
            gravity,
            limit,
            budget,
        } = input;
        let p = self.params;
        let rest = &self.rest;
        let sc = &mut self.scratch;
        // Pass over the tets: forces, energies and (for the smoothing) velocity sums.
        let b = p.smoothing.blend(dt);
        let smooth = (b < 1.0).then_some(&self.velocities[..]);
        tet_pass(
            rest,
            &p.material,
            &self.positions,
            smooth,
            &mut sc.tets,
            &mut sc.tet_v,
        );
        let elastic: f64 = sc.tets.iter().map(|o| o.energy as f64).sum();
        let kinetic = kinetic(&self.velocities, &rest.masses);
        let energy = elastic + kinetic;
        if !energy.is_finite() {
            return Err("state turned non-finite during a step".into());
        }
        if energy > limit {
            return Err(format!(
                "explicit integration unstable: kinetic + elastic energy {energy:.4e} J exceeds \
                 the limit {limit:.4e} J within one frame (substep {dt:.3e} s, estimated stable \
                 substep {:.3e} s)",
                rest.stable_dt
            ));
        }
        // Total energy, with gravity's potential -sum m g . x.
        let potential: f64 = -self
            .positions
            .iter()
            .zip(&rest.masses)
            .map(|(x, &m)| m as f64 * gravity.dot(*x) as f64)
            .sum::<f64>();
        let total = energy + potential;
        if let Some((h0, allowance)) = budget {
            if total > h0 + allowance {
                return Err(format!(
                    "explicit integration unstable: the total energy rose by {:.4e} J, more than \
                     the {allowance:.4e} J the body can have gained (substep {dt:.3e} s, \
                     estimated stable substep {:.3e} s)",
                    total - h0,
                    rest.stable_dt
                ));
            }
        }
        self.report.kinetic = kinetic;
        self.report.elastic = elastic;

        // Pass over the vertices (gather): Laplacian smoothing of the velocity with the mean
        // corner velocity of the incident tets, then symplectic Euler.
        let damp = 1.0 / (1.0 + dt * p.linear_damping);
        let inv_mass = &rest.inv_mass;
        let out = &sc.tets;
        par::for_each2(
            Grain::ELEMENT,
            &mut self.velocities,
            &mut self.positions,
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
        if !self.positions.iter().all(|&x| is_finite(x))
            || !self.velocities.iter().all(|&v| is_finite(v))
        {
            return Err("state turned non-finite during a step".into());
        }

        // Contacts: vertices against every collider, then the surface against dynamic bodies.
        if !sc.candidates.is_empty() {
            let stats = resolve_particle_contacts_at(
                ctx,
                &sc.candidates,
                &mut self.positions,
                &mut self.velocities,
                inv_mass,
                &p.contact,
                lag,
            );
            self.report.contacts = self.report.contacts.max(stats.contacts);
            self.report.max_penetration = self.report.max_penetration.max(stats.max_depth);
            if p.surface.enabled {
                let n = sc.surface.solve(
                    ctx,
                    &sc.candidates,
                    &rest.boundary,
                    &self.positions,
                    &mut self.velocities,
                    inv_mass,
                    &p.contact,
                    &p.surface,
                    frame_dt,
                    lag,
                );
                self.report.surface_contacts = self.report.surface_contacts.max(n);
            }
        }
        Ok((energy, total))
    }

    fn update_measures(&mut self) {
        let mut min_j = Real::INFINITY;
        let mut inverted = 0;
        for (t, r) in self.rest.tets.iter().zip(&self.rest.rest) {
            let v = signed_volume(t.map(|i| self.positions[i as usize]));
            let j = v / r.volume;
            min_j = min_j.min(j);
            if j <= 0.0 {
                inverted += 1;
            }
        }
        self.report.min_j = min_j;
        self.report.inverted = inverted;
        self.report.volume = self.volume();
    }
}

/// The inputs of one substep.
#[derive(Clone, Copy)]
struct Substep {
    /// Substep (s).
    dt: Real,
    /// Frame time step (s).
    frame_dt: Real,
    /// How long before the colliders' current poses this substep's time is (s).
    lag: Real,
    /// Gravity on the body (m/s²).
    gravity: Vector,
    /// Kinetic + elastic energy limit within the frame (J).
    limit: f64,
    /// `(H_0, allowance)` of the energy budget (J).
    budget: Option<(f64, f64)>,
}

/// What the pass over the tets leaves for the vertex pass.
#[derive(Clone, Copy, Debug, Default)]
struct TetOut {
    forces: [Vector; 4],
    energy: Real,
    vsum: Vector,
}

/// Per-tet forces, energies and, when `velocities` is given, the sum of the four corner
/// velocities (parallel over tets; each writes only its own entry).
fn tet_pass(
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
fn gather(rest: &FemRest, i: usize, value: impl Fn(usize) -> Vector) -> Vector {
    let mut s = Vector::ZERO;
    for &k in &rest.incidence[rest.start[i] as usize..rest.start[i + 1] as usize] {
        s += value(k as usize);
    }
    s
}

fn kinetic(v: &[Vector], m: &[Real]) -> f64 {
    v.iter()
        .zip(m)
        .map(|(v, &m)| 0.5 * m as f64 * v.length_squared() as f64)
        .sum()
}

impl Effect for FemBody {
    fn name(&self) -> &'static str {
        "FemBody"
    }

    fn after_rigid(&mut self, ctx: &mut StepContext<'_>) {
        if !self.health.is_active() {
            return;
        }
        if !self.state_is_finite() {
            self.stop("state was set to a non-finite value".into());
            return;
        }
        self.last_finite.0.clone_from(&self.positions);
        self.last_finite.1.clone_from(&self.velocities);
        let substeps = self.params.substeps.max(1);
        let dt = ctx.dt / substeps as Real;
        let gravity = ctx.gravity * self.params.gravity_scale;
        self.report = Report {
            substep_dt: dt,
            ..Report::default()
        };

        // Candidate colliders for the whole frame: the body's box grown by how far it can move.
        let vmax = self
            .velocities
            .iter()
            .map(|v| v.length())
            .fold(0.0, Real::max);
        let sweep = (vmax + gravity.length() * ctx.dt) * ctx.dt;
        let margin = sweep + self.params.contact.thickness + 0.05 * self.rest.size.min(1.0);
        let view = ctx.colliders;
        particle_candidates(
            &view,
            &self.positions,
            margin,
            self.params.groups,
            &mut self.scratch.candidates,
        );

        // Instability checks. (1) Within a frame: kinetic + elastic energy must stay below
        // `ratio` times its frame-start value plus an allowance: the work gravity can do over
        // the body's size, the elastic energy of a uniform 1 % strain (a floor, so noise in a
        // body at rest is not taken for growth) and the kinetic energy of nearby dynamic bodies.
        // (2) Over the whole run: the total energy (with gravity's potential) may exceed its
        // reference value only by what the body can have gained: the same base allowance, plus,
        // every frame, what the moving colliders near it could give.
        let base = self.rest.total_mass as f64 * gravity.length() as f64 * self.rest.size as f64
            + 0.5e-4 * (self.params.material.p_wave_modulus() * self.rest.rest_volume) as f64;
        let mut gain = 0.0f64;
        for &h in &self.scratch.candidates {
            let co = &view.colliders()[h];
            let parent = co.parent();
            let v = view.velocity_at(parent, co.position().translation);
            let mut e = 0.5 * self.rest.total_mass as f64 * v.length_squared() as f64;
            if let (true, Some(b)) = (view.is_reactive(parent), parent) {
                let body = &view.bodies()[b];
                e += 0.5 * body.mass() as f64 * body.linvel().length_squared() as f64;
            }
            gain += e;
        }
        if let Some((_, allowance)) = &mut self.budget {
            *allowance += gain;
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
                    limit = self.params.instability_ratio as f64 * (energy + base + gain);
                    if self.budget.is_none() && self.params.instability_ratio.is_finite() {
                        // A quarter of the body's own energy as margin for the integrator's
                        // energy oscillation.
                        self.budget = Some((total, base + gain + 0.25 * energy));
                    }
                }
                Ok(_) => {}
                Err(reason) => {
                    self.stop(reason);
                    self.steps += 1;
                    return;
                }
            }
        }
        if !self.state_is_finite() {
            self.stop("state turned non-finite during a step".into());
        }
        self.update_measures();
        self.steps += 1;
    }

    /// The boundary surface, in world coordinates (only the boundary vertices).
    fn frame_meshes(&self, out: &mut Vec<FrameMesh>) {
        out.push(FrameMesh::new(
            "fem_body",
            self.rest
                .surface_vertices
                .iter()
                .map(|&v| self.positions[v as usize])
                .collect(),
            self.rest.surface_triangles.clone(),
            [222, 120, 84],
            MeshKind::Body,
        ));
    }

    fn diagnostics(&self) -> Diagnostics {
        let r = &self.report;
        Diagnostics {
            health: self.health.clone(),
            contacts: r.contacts + r.surface_contacts,
            measures: vec![
                Measure::new("kinetic_energy", r.kinetic, "J"),
                Measure::new("elastic_energy", r.elastic, "J"),
                Measure::new(
                    "volume_ratio",
                    (r.volume / self.rest.rest_volume) as f64,
                    "",
                ),
                Measure::new("min_volume_ratio", r.min_j as f64, ""),
                Measure::new("inverted_tets", r.inverted as f64, ""),
                Measure::new("max_penetration", r.max_penetration as f64, "m"),
                Measure::new("surface_contacts", r.surface_contacts as f64, ""),
                Measure::new("substep_dt", r.substep_dt as f64, "s"),
                Measure::new("stable_dt_estimate", self.rest.stable_dt as f64, "s"),
            ],
        }
    }
}
