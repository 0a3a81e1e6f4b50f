//! The stateful cloth effect: builder, pins, the per-frame stages and diagnostics.

use std::path::Path;
use std::time::{Duration, Instant};

use rapier3d::dynamics::RigidBodyHandle;
use rapier3d::geometry::ColliderHandle;
use rapier3d::parry::bounding_volume::{Aabb, BoundingVolume};

use super::kernels::{spring_energy, strain};
use super::params::{ClothParameters, ClothSolver, DiagonalHessian};
use super::rest::{ClothRest, SpringKind};
use super::solve::{self, ImplicitReport, Workspace};
use crate::collision::{body_inverse_mass_matrix, points_aabb};
use crate::coupling::{resolve_particle_contacts_at, resolve_particle_contacts_swept};
use crate::error::{PliantError, Result};
use crate::math::{is_finite, Pose, Real, Vector};
use crate::mesh::TriMesh;
use crate::mesh::{FrameMesh, MeshKind};
use crate::par::{self, Grain};
use crate::world::{Diagnostics, Effect, Health, Measure, StepContext};

/// A solve whose residual ends this many times above its start has diverged.
const DIVERGED: f64 = 4.0;

/// Where a pinned vertex is held.
#[derive(Clone, Copy, Debug, PartialEq)]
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
pub struct Pin {
    /// The vertex index.
    pub vertex: u32,
    /// Where it is held.
    pub target: PinTarget,
}

/// What the last step of a [`Cloth`] measured (also in [`Effect::diagnostics`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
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
    /// Substeps of the last frame whose [`DiagonalHessian::Classic`] solve diverged and were
    /// solved again with [`DiagonalHessian::Degree`].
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
    /// Wall time of the frame in [`Effect::after_rigid`].
    pub time: Duration,
}

/// A mass-spring cloth coupled two-way with rapier (see the [module docs](super)).
#[derive(Clone)]
pub struct Cloth {
    rest: ClothRest,
    /// The knobs; may be changed between steps.
    pub params: ClothParameters,
    positions: Vec<Vector>,
    velocities: Vec<Vector>,
    inv_mass: Vec<Real>,
    pins: Vec<Pin>,
    /// Pinned-vertex positions at the end of the last frame.
    pin_last: Vec<Vector>,
    health: Health,
    steps: u64,
    report: ClothReport,
    rho_state: solve::RhoState,
    history: Vec<f64>,
    last_finite: (Vec<Vector>, Vec<Vector>),
    ws: Workspace,
    x_start: Vec<Vector>,
    pbd_next: Vec<Vector>,
    candidates: Vec<ColliderHandle>,
    clamps: Vec<Clamp>,
    /// Display colour (sRGB) for [`Effect::frame_meshes`]. Default a warm red.
    pub color: [u8; 3],
}

/// Builds a [`Cloth`]: from a grid, a [`TriMesh`] or an OBJ file.
pub struct ClothBuilder {
    mesh: std::result::Result<TriMesh, PliantError>,
    bending: bool,
    masses: Option<Vec<Real>>,
    mass_per_vertex: Option<Real>,
    total_mass: Option<Real>,
    pins: Vec<(u32, Option<PinTarget>)>,
    velocity: Vector,
    params: ClothParameters,
}

impl ClothBuilder {
    fn with_mesh(mesh: Result<TriMesh>) -> Self {
        Self {
            mesh,
            bending: false,
            masses: None,
            mass_per_vertex: None,
            total_mass: None,
            pins: Vec::new(),
            velocity: Vector::ZERO,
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

    /// A rectangular grid of `nu x nv` vertices: vertex `r * nu + c` at
    /// `origin + c * du + r * dv` (m), two triangles per quad (diagonal from `(c, r)` to
    /// `(c + 1, r + 1)`), facing `dv x du`. `(nu - 1)(nv - 1) * 2` triangles and
    /// `3 (nu - 1)(nv - 1) + (nu - 1) + (nv - 1)` springs.
    pub fn grid(origin: Vector, du: Vector, dv: Vector, nu: u32, nv: u32) -> Self {
        Self::with_mesh(grid_mesh(origin, du, dv, nu, nv))
    }

    /// The classic scene's cloth (methods.md section 3): 21 x 21 vertices over a horizontal
    /// 10 x 10 m square at height `y` (x and z in `[-5, 5]`), 1 kg per vertex, vertices 0 and
    /// 20 (the two ends of the row at `z = -5`) pinned where they are; 441 vertices, 800
    /// triangles, 1240 springs, no bending springs; the default parameters are the classic
    /// ones (`k = 8000`, damping 0.99 per 1/30 s).
    pub fn classic(y: Real) -> Self {
        Self::grid(
            Vector::new(-5.0, y, -5.0),
            Vector::new(0.5, 0.0, 0.0),
            Vector::new(0.0, 0.0, 0.5),
            21,
            21,
        )
        .mass_per_vertex(1.0)
        .pin(0)
        .pin(20)
    }

    /// Adds bending springs between the opposite vertices of every edge shared by two
    /// triangles. Default off. Their stiffness is
    /// [`ClothParameters::bending_stiffness`]. Cost: about one more spring per edge.
    pub fn bending(mut self, on: bool) -> Self {
        self.bending = on;
        self
    }

    /// The same mass (kg) for every vertex. Default `1`.
    pub fn mass_per_vertex(mut self, m: Real) -> Self {
        self.mass_per_vertex = Some(m);
        self
    }

    /// Total mass (kg), shared equally by the vertices.
    pub fn total_mass(mut self, m: Real) -> Self {
        self.total_mass = Some(m);
        self
    }

    /// Per-vertex masses (kg).
    pub fn masses(mut self, masses: Vec<Real>) -> Self {
        self.masses = Some(masses);
        self
    }

    /// Pins `vertex` at its initial position.
    pub fn pin(mut self, vertex: u32) -> Self {
        self.pins.push((vertex, None));
        self
    }

    /// Pins `vertex` at a world position (m); it starts there.
    pub fn pin_at(mut self, vertex: u32, position: Vector) -> Self {
        self.pins.push((vertex, Some(PinTarget::Fixed(position))));
        self
    }

    /// Attaches `vertex` to `body` at `local` (m, the body's frame). The vertex is moved to the
    /// anchor at the first step.
    pub fn attach(mut self, vertex: u32, body: RigidBodyHandle, local: Vector) -> Self {
        self.pins
            .push((vertex, Some(PinTarget::Body { body, local })));
        self
    }

    /// Attaches `vertex` to `body` where it is now, given the body's current pose (for example
    /// `*world.physics.bodies[body].position()`).
    pub fn attach_here(self, vertex: u32, body: RigidBodyHandle, body_pose: &Pose) -> Self {
        let p = self
            .mesh
            .as_ref()
            .ok()
            .and_then(|m| m.positions().get(vertex as usize).copied());
        match p {
            Some(p) => self.attach(vertex, body, body_pose.inverse_transform_point(p)),
            // Out of range (or no mesh): let `build` report it.
            None => self.attach(vertex, body, Vector::ZERO),
        }
    }

    /// Initial velocity of every free vertex (m/s). Default zero.
    pub fn velocity(mut self, v: Vector) -> Self {
        self.velocity = v;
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
    /// [`PliantError::NonFinite`] for a pin position or the velocity;
    /// [`PliantError::NonPositiveMass`]; [`PliantError::BadParameter`] for a parameter or a mass
    /// list of the wrong length.
    pub fn build(self) -> Result<Cloth> {
        self.params.validate()?;
        let mesh = self.mesh?;
        let n = mesh.num_vertices();
        let masses = match (self.masses, self.total_mass, self.mass_per_vertex) {
            (Some(m), _, _) => m,
            (None, Some(total), _) => vec![total / n as Real; n],
            (None, None, Some(m)) => vec![m; n],
            (None, None, None) => vec![1.0; n],
        };
        let rest = ClothRest::new(&mesh, self.bending, masses)?;
        if !is_finite(self.velocity) {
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
                None => PinTarget::Fixed(positions[vertex as usize]),
                Some(PinTarget::Fixed(p)) => {
                    if !is_finite(p) {
                        return Err(PliantError::NonFinite {
                            what: "pin position",
                            index,
                        });
                    }
                    positions[vertex as usize] = p;
                    PinTarget::Fixed(p)
                }
                Some(PinTarget::Body { body, local }) => {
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
            .map(|&w| if w > 0.0 { self.velocity } else { Vector::ZERO })
            .collect();
        let pin_last = pins.iter().map(|p| positions[p.vertex as usize]).collect();
        let rho_estimate = match self.params.solver {
            ClothSolver::Implicit {
                chebyshev: Some(c), ..
            } => match c.rho {
                super::SpectralRadius::Estimated { initial, .. }
                | super::SpectralRadius::Adaptive { initial, .. } => initial,
                super::SpectralRadius::Fixed(r) => r,
            },
            _ => 0.98,
        };
        let mut ws = Workspace::default();
        ws.resize(n, rest.inc_other.len());
        Ok(Cloth {
            last_finite: (positions.clone(), velocities.clone()),
            x_start: positions.clone(),
            pbd_next: positions.clone(),
            positions,
            velocities,
            inv_mass,
            pins,
            pin_last,
            rest,
            params: self.params,
            health: Health::Active,
            steps: 0,
            report: ClothReport::default(),
            rho_state: solve::RhoState::new(rho_estimate),
            history: Vec::new(),
            ws,
            candidates: Vec::new(),
            clamps: Vec::new(),
            color: [200, 70, 60],
        })
    }
}

fn grid_mesh(origin: Vector, du: Vector, dv: Vector, nu: u32, nv: u32) -> Result<TriMesh> {
    if nu < 2 || nv < 2 {
        return Err(PliantError::BadParameter {
            name: "grid size",
            value: nu.min(nv) as Real,
            expected: "at least 2 x 2 vertices",
        });
    }
    let mut positions = Vec::with_capacity((nu * nv) as usize);
    for r in 0..nv {
        for c in 0..nu {
            positions.push(origin + du * c as Real + dv * r as Real);
        }
    }
    let mut triangles = Vec::with_capacity(2 * ((nu - 1) * (nv - 1)) as usize);
    let id = |c: u32, r: u32| r * nu + c;
    for r in 0..nv - 1 {
        for c in 0..nu - 1 {
            let (p00, p10, p01, p11) = (id(c, r), id(c + 1, r), id(c, r + 1), id(c + 1, r + 1));
            // Normal (p01 - p00) x (p10 - p00) = dv x du.
            triangles.push([p00, p01, p11]);
            triangles.push([p00, p11, p10]);
        }
    }
    TriMesh::new(positions, triangles)
}

impl Cloth {
    /// Starts building a cloth from a mesh ([`ClothBuilder::from_mesh`]).
    pub fn builder(mesh: TriMesh) -> ClothBuilder {
        ClothBuilder::from_mesh(mesh)
    }

    /// Vertex positions (m).
    pub fn positions(&self) -> &[Vector] {
        &self.positions
    }

    /// Vertex velocities (m/s).
    pub fn velocities(&self) -> &[Vector] {
        &self.velocities
    }

    /// Vertex positions, mutably and unvalidated (scripted moves, fault injection). A
    /// non-finite value stops the cloth at the next step.
    pub fn positions_mut(&mut self) -> &mut [Vector] {
        &mut self.positions
    }

    /// Vertex velocities, mutably and unvalidated. A non-finite value stops the cloth at the
    /// next step.
    pub fn velocities_mut(&mut self) -> &mut [Vector] {
        &mut self.velocities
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

    /// Releases the pin of `vertex` (it keeps its current velocity); `false` if it was not
    /// pinned.
    pub fn release_pin(&mut self, vertex: u32) -> bool {
        let Some(k) = self.pins.iter().position(|p| p.vertex == vertex) else {
            return false;
        };
        self.pins.remove(k);
        self.pin_last.remove(k);
        self.inv_mass[vertex as usize] = 1.0 / self.rest.masses[vertex as usize];
        true
    }

    /// Health: active, or stopped after a non-finite state.
    pub fn health(&self) -> &Health {
        &self.health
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

    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Total linear momentum of the cloth (kg m/s), pinned vertices included.
    pub fn momentum(&self) -> Vector {
        let p: rapier3d::glamx::DVec3 = self
            .velocities
            .iter()
            .zip(&self.rest.masses)
            .map(|(v, &m)| v.as_dvec3() * m as f64)
            .sum();
        p.as_vec3()
    }

    /// Kinetic energy (J).
    pub fn kinetic_energy(&self) -> f64 {
        self.velocities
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
                let d = self.positions[s.a as usize] - self.positions[s.b as usize];
                spring_energy(d, s.rest_length, k) as f64
            })
            .sum()
    }

    /// Gravitational potential energy (J) in gravity `g` (m/s²), zero at the origin.
    pub fn potential_energy(&self, g: Vector) -> f64 {
        self.positions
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
                self.positions[s.a as usize] - self.positions[s.b as usize],
                s.rest_length,
            )
            .abs();
            max = max.max(e);
            sum += e as f64;
            n += 1;
        }
        (max, if n > 0 { (sum / n as f64) as Real } else { 0.0 })
    }

    /// The positions one frame of `dt` (s) from now under the implicit method solved to a
    /// relative residual of `tolerance` in `f64` ([`solve::reference_solve`]), with pinned
    /// vertices at their current targets and no contacts; one substep of `dt`, whatever
    /// [`ClothParameters::substeps`] says. A reference for accuracy checks, not a solver: it
    /// costs hundreds of iterations.
    pub fn reference_positions(&self, dt: Real, gravity: Vector, tolerance: f64) -> Vec<Vector> {
        let damp = 1.0 / (1.0 + dt * self.params.linear_damping);
        let x_tilde: Vec<_> = (0..self.positions.len())
            .map(|i| {
                let v = if self.inv_mass[i] > 0.0 {
                    self.velocities[i] * damp
                } else {
                    Vector::ZERO
                };
                (self.positions[i] + v * dt).as_dvec3()
            })
            .collect();
        let mut x_tilde = x_tilde;
        for (k, pin) in self.pins.iter().enumerate() {
            x_tilde[pin.vertex as usize] = self.pin_last[k].as_dvec3();
        }
        solve::reference_solve(
            &self.rest,
            self.params.stiffness as f64,
            self.params.bending_stiffness as f64,
            &x_tilde,
            &self.inv_mass,
            dt as f64,
            (gravity * self.params.gravity_scale).as_dvec3(),
            tolerance,
        )
        .into_iter()
        .map(|x| x.as_vec3())
        .collect()
    }

    /// Inverse masses (1/kg); zero for pinned vertices.
    pub fn inverse_masses(&self) -> &[Real] {
        &self.inv_mass
    }

    fn stop(&mut self, reason: &str) {
        self.positions.clone_from(&self.last_finite.0);
        self.velocities.iter_mut().for_each(|v| *v = Vector::ZERO);
        self.health = Health::Stopped {
            reason: reason.to_string(),
            step: self.steps,
        };
    }

    fn state_is_finite(&self) -> bool {
        self.positions.iter().all(|&p| is_finite(p))
            && self.velocities.iter().all(|&v| is_finite(v))
    }

    /// World position of pin `k`'s target now, or `None` for a body that no longer exists.
    fn pin_target(&self, ctx: &StepContext<'_>, k: usize) -> Option<Vector> {
        match self.pins[k].target {
            PinTarget::Fixed(p) => Some(p),
            PinTarget::Body { body, local } => ctx
                .colliders
                .bodies()
                .get(body)
                .map(|b| b.position().transform_point(local)),
        }
    }

    /// Advances one frame of `ctx.dt` (the body of [`Effect::after_rigid`]); public so that
    /// tests and tools can step a cloth inside their own effect.
    pub fn step(&mut self, ctx: &mut StepContext<'_>) {
        let start = Instant::now();
        if !self.health.is_active() || ctx.dt <= 0.0 {
            return;
        }
        if !self.state_is_finite() {
            self.stop("state was set to a non-finite value");
            return;
        }
        self.last_finite.0.clone_from(&self.positions);
        self.last_finite.1.clone_from(&self.velocities);
        self.history.clear();
        let p = self.params;
        let substeps = p.substeps.max(1);
        let h = ctx.dt / substeps as Real;
        let gravity = ctx.gravity * p.gravity_scale;
        let mut report = ClothReport::default();

        // Pin targets at the start and end of the frame; a removed body frees its pins.
        let mut pin_end = Vec::with_capacity(self.pins.len());
        let mut k = 0;
        while k < self.pins.len() {
            match self.pin_target(ctx, k) {
                Some(t) => {
                    pin_end.push(t);
                    k += 1;
                }
                None => {
                    let v = self.pins[k].vertex;
                    self.release_pin(v);
                }
            }
        }

        // Candidate colliders once per frame: the cloth's bounds grown by its own motion.
        let vmax = self
            .velocities
            .iter()
            .map(|v| v.length())
            .fold(0.0, Real::max);
        let margin = (vmax + gravity.length() * ctx.dt) * ctx.dt + p.contact.thickness + 1.0e-3;
        self.candidates.clear();
        if let Some(aabb) = points_aabb(&self.positions, margin) {
            if p.swept_contacts {
                ctx.colliders.swept_candidates(
                    &aabb,
                    p.sweep_reach,
                    ctx.dt,
                    p.groups,
                    &mut self.candidates,
                );
            } else {
                ctx.colliders
                    .candidates(&aabb, p.groups, &mut self.candidates);
            }
        }

        let damp = 1.0 / (1.0 + h * p.linear_damping);
        for s in 0..substeps {
            let f = (s + 1) as Real / substeps as Real;
            self.x_start.clone_from(&self.positions);
            let pinned_v: Vec<PinnedStep> = self
                .pins
                .iter()
                .enumerate()
                .map(|(k, pin)| {
                    let i = pin.vertex as usize;
                    let target = self.pin_last[k].lerp(pin_end[k], f);
                    PinnedStep {
                        vertex: i,
                        target,
                        v_new: (target - self.positions[i]) / h,
                        v_old: self.velocities[i],
                        body: match pin.target {
                            PinTarget::Body { body, .. } => Some(body),
                            PinTarget::Fixed(_) => None,
                        },
                        pull: Vector::ZERO,
                    }
                })
                .collect();
            let mut pinned_v = pinned_v;
            let lag = (substeps - 1 - s) as Real * h;
            self.find_clamps(ctx, lag, h);
            match p.solver {
                ClothSolver::Implicit {
                    iterations,
                    chebyshev,
                    hessian,
                } => {
                    let r = self.implicit_substep(
                        h,
                        gravity,
                        damp,
                        &mut pinned_v,
                        iterations,
                        chebyshev,
                        hessian,
                    );
                    report.fallbacks += r.fallback as u32;
                    if r.residual > DIVERGED * r.initial_residual {
                        self.stop("the implicit solve diverged");
                        return;
                    }
                    report.residual = r.residual;
                    report.relative_residual = if r.initial_residual > 0.0 {
                        r.residual / r.initial_residual
                    } else {
                        0.0
                    };
                    report.restarts += r.restarts;
                    report.rho = r.rho;
                }
                ClothSolver::Pbd {
                    iterations,
                    alpha,
                    strain_limits,
                } => {
                    report.pbd_correction = self.pbd_substep(
                        h,
                        gravity,
                        damp,
                        &mut pinned_v,
                        iterations,
                        alpha,
                        strain_limits,
                    );
                }
            }
            // Velocities from the positions; pinned vertices move with their targets.
            for ((v, x), x0) in self
                .velocities
                .iter_mut()
                .zip(&self.positions)
                .zip(&self.x_start)
            {
                *v = (*x - *x0) / h;
            }
            if !self.state_is_finite() {
                self.stop("state turned non-finite during a step");
                return;
            }
            self.pin_reactions(ctx, h, gravity, &pinned_v);
            report.contacts += self.clamp_reactions(ctx, lag);
            // Colliders are met where they were at the end of this substep (rewound from rapier's
            // end-of-frame pose), and swept over the substep's motion.
            let stats = if p.swept_contacts {
                resolve_particle_contacts_swept(
                    ctx,
                    &self.candidates,
                    &self.x_start,
                    &mut self.positions,
                    &mut self.velocities,
                    &self.inv_mass,
                    &p.contact,
                    h,
                    lag,
                )
            } else {
                resolve_particle_contacts_at(
                    ctx,
                    &self.candidates,
                    &mut self.positions,
                    &mut self.velocities,
                    &self.inv_mass,
                    &p.contact,
                    lag,
                )
            };
            report.contacts += stats.contacts;
            report.max_depth = report.max_depth.max(stats.max_depth);
        }
        self.pin_last = pin_end;
        (report.max_strain, report.mean_strain) = self.edge_strain();
        self.steps += 1;
        report.time = start.elapsed();
        self.report = report;
    }

    #[allow(clippy::too_many_arguments)]
    fn implicit_substep(
        &mut self,
        h: Real,
        gravity: Vector,
        damp: Real,
        pinned: &mut [PinnedStep],
        iterations: u32,
        chebyshev: Option<super::Chebyshev>,
        hessian: DiagonalHessian,
    ) -> ImplicitReport {
        let p = self.params;
        solve::prepare_implicit(
            &self.rest,
            &mut self.ws,
            &self.inv_mass,
            p.stiffness,
            p.bending_stiffness,
            h,
            hessian,
        );
        for (i, (xt, (x, v))) in self
            .ws
            .x_tilde
            .iter_mut()
            .zip(self.positions.iter().zip(self.velocities.iter_mut()))
            .enumerate()
        {
            if self.inv_mass[i] > 0.0 {
                *v *= damp;
            }
            *xt = *x + *v * h;
        }
        for pin in pinned.iter() {
            self.ws.x_tilde[pin.vertex] = pin.target;
        }
        solve::prepare_tilde(&mut self.ws);
        solve::prepare_damping(&self.rest, &mut self.ws, &self.x_start, p.spring_damping, h);
        let history = self.params.record_residuals.then_some(&mut self.history);
        let mut r = solve::solve_implicit(
            &self.rest,
            &mut self.ws,
            h,
            gravity,
            iterations,
            chebyshev,
            &mut self.rho_state,
            history,
        );
        // The classic diagonal under-estimates the Hessian of strongly stretched springs
        // (each then stiff in every direction, 6k at an interior vertex against 4k), and the
        // Jacobi iteration grows. Solve this substep again with the degree form, which always
        // contracts (the next substep starts with the classic one again).
        if r.residual > DIVERGED * r.initial_residual && hessian == DiagonalHessian::Classic {
            solve::prepare_implicit(
                &self.rest,
                &mut self.ws,
                &self.inv_mass,
                p.stiffness,
                p.bending_stiffness,
                h,
                DiagonalHessian::Degree,
            );
            solve::prepare_damping(&self.rest, &mut self.ws, &self.x_start, p.spring_damping, h);
            let history = self.params.record_residuals.then_some(&mut self.history);
            let restarts = r.restarts;
            r = solve::solve_implicit(
                &self.rest,
                &mut self.ws,
                h,
                gravity,
                iterations,
                chebyshev,
                &mut self.rho_state,
                history,
            );
            r.restarts += restarts;
            r.fallback = true;
        }
        for ((x, xt), d) in self
            .positions
            .iter_mut()
            .zip(&self.ws.x_tilde)
            .zip(&self.ws.delta)
        {
            *x = *xt + *d;
        }
        // What each clamp gave its vertex: the multiplier of the contact constraint, read off
        // the gradient (`grad F = lambda n` where the vertex touches its plane).
        for c in &mut self.clamps {
            let i = c.vertex;
            let x = self.ws.x_tilde[i] + self.ws.delta[i];
            c.impulse = Vector::ZERO;
            let k = self.ws.clamp_k[i];
            if k < Real::INFINITY {
                // Soft: the body's share moved by the depth, `M depth / h` of momentum.
                c.impulse = c.normal * (-k * h * solve::clamp_depth(&self.ws, i));
            } else if c.normal.dot(x) - self.ws.clamp_c[i] <= solve::CLAMP_ACTIVE {
                let lambda = solve::gradient_at(&self.rest, &self.ws, i, h, gravity).dot(c.normal);
                if lambda > 0.0 {
                    c.impulse = c.normal * (lambda * h);
                }
            }
        }
        // The springs' pull on each pin over the substep (N s), and the momentum the solve gave
        // the free vertices beyond gravity: what all pins and clamps together delivered.
        let held = pinned.iter().any(|p| p.body.is_some());
        if held || self.clamps.iter().any(|c| c.reactive) {
            if held {
                for pin in pinned.iter_mut() {
                    pin.pull = -solve::spring_gradient_at(&self.rest, &self.ws, pin.vertex) * h;
                }
            }
            let mut injected = rapier3d::glamx::DVec3::ZERO;
            let mut free_mass = 0.0f64;
            for (i, d) in self.ws.delta.iter().enumerate() {
                if self.inv_mass[i] > 0.0 {
                    let m = self.rest.masses[i] as f64;
                    injected += d.as_dvec3() * m;
                    free_mass += m;
                }
            }
            let injected = injected / h as f64 - gravity.as_dvec3() * (free_mass * h as f64);
            share_injected_momentum(pinned, &mut self.clamps, injected);
        }
        r
    }

    #[allow(clippy::too_many_arguments)]
    fn pbd_substep(
        &mut self,
        h: Real,
        gravity: Vector,
        damp: Real,
        pinned: &mut [PinnedStep],
        iterations: u32,
        alpha: Real,
        limits: super::StrainLimits,
    ) -> f64 {
        for (i, (x, v)) in self
            .positions
            .iter_mut()
            .zip(self.velocities.iter_mut())
            .enumerate()
        {
            if self.inv_mass[i] > 0.0 {
                *v = (*v + gravity * h) * damp;
                *x += *v * h;
            }
        }
        for pin in pinned.iter() {
            self.positions[pin.vertex] = pin.target;
        }
        if self.ws.any_clamp {
            self.ws.clamp_push.fill(0.0);
        }
        let held = pinned.iter().any(|p| p.body.is_some());
        let free_momentum = |x: &[Vector], inv_mass: &[Real], masses: &[Real]| {
            let mut p = rapier3d::glamx::DVec3::ZERO;
            for ((x, &w), &m) in x.iter().zip(inv_mass).zip(masses) {
                if w > 0.0 {
                    p += x.as_dvec3() * m as f64;
                }
            }
            p
        };
        let predicted = if held || self.clamps.iter().any(|c| c.reactive) {
            free_momentum(&self.positions, &self.inv_mass, &self.rest.masses)
        } else {
            rapier3d::glamx::DVec3::ZERO
        };
        let mut correction = 0.0;
        for _ in 0..iterations {
            // What the pins' edges deliver to the free neighbours in this iteration.
            for pin in pinned.iter_mut().filter(|_| held) {
                pin.pull -= solve::pbd_pin_impulse(
                    &self.rest,
                    &self.inv_mass,
                    &self.positions,
                    pin.vertex,
                    alpha,
                    limits,
                ) / h;
            }
            correction = solve::pbd_iteration(
                &self.rest,
                &self.inv_mass,
                &self.positions,
                &mut self.pbd_next,
                &mut self.ws,
                alpha,
                limits,
            );
            std::mem::swap(&mut self.positions, &mut self.pbd_next);
        }
        for c in &mut self.clamps {
            let m = self.rest.masses[c.vertex];
            c.impulse = c.normal * (m * self.ws.clamp_push[c.vertex] / h);
        }
        if held || self.clamps.iter().any(|c| c.reactive) {
            let end = free_momentum(&self.positions, &self.inv_mass, &self.rest.masses);
            share_injected_momentum(pinned, &mut self.clamps, (end - predicted) / h as f64);
        }
        correction
    }

    /// Vertices within twice the contact thickness of a collider at the start of the substep
    /// are held, during the solve, on the collider's tangent plane at the thickness (at the
    /// collider's pose `lag` before rapier's end of frame). The solver then feels the contact
    /// as a constraint, and its multiplier is the contact force, so a heavy body resting on a
    /// light cloth is carried by the springs' tension rather than by the light vertices'
    /// momentum.
    fn find_clamps(&mut self, ctx: &StepContext<'_>, lag: Real, h: Real) {
        self.ws.clear_clamps();
        self.clamps.clear();
        if self.candidates.is_empty() {
            return;
        }
        let view = ctx.colliders;
        let t = self.params.contact.thickness;
        let reach = 2.0 * t + 1.0e-4;
        let (x, w, cands) = (&self.positions, &self.inv_mass, &self.candidates);
        let material = self.params.contact.material;
        let mut bounds = Vec::new();
        view.candidate_bounds(cands, lag, reach, &mut bounds);
        let find = |i: usize| -> Option<Clamp> {
            if w[i] <= 0.0 {
                return None;
            }
            let p = Aabb::new(x[i], x[i]);
            if !bounds.iter().any(|b| b.intersects(&p)) {
                return None;
            }
            let c = view.deepest_contact_at(cands, x[i], reach, lag)?;
            (c.distance < reach).then(|| Clamp {
                vertex: i,
                normal: c.normal,
                point: c.point,
                body: c.body,
                reactive: view.is_reactive(c.body),
                friction: material.combined_with(&view.colliders()[c.collider]).1,
                impulse: Vector::ZERO,
            })
        };
        self.clamps = par::filter_map(Grain::QUERY, x.len(), find);
        // Mass splitting: a dynamic body touched by `n` clamps lends each the share `1/n` of
        // its effective mass along the normal at that point.
        let mut per_body: Vec<(RigidBodyHandle, usize)> = Vec::new();
        for c in self.clamps.iter().filter(|c| c.reactive) {
            let b = c.body.expect("reactive implies a body");
            match per_body.iter_mut().find(|(k, _)| *k == b) {
                Some((_, n)) => *n += 1,
                None => per_body.push((b, 1)),
            }
        }
        for c in &self.clamps {
            let i = c.vertex;
            self.ws.clamp_n[i] = c.normal;
            self.ws.clamp_c[i] = c.normal.dot(c.point) + t;
            let (k, share) = match (c.reactive, c.body) {
                (true, Some(b)) => {
                    let n = per_body
                        .iter()
                        .find(|(k, _)| *k == b)
                        .map_or(1, |(_, n)| *n);
                    let kmat = body_inverse_mass_matrix(&view.bodies()[b], c.point);
                    let w_body = c.normal.dot(kmat * c.normal) * n as Real;
                    let m = self.rest.masses[i];
                    if w_body > 0.0 {
                        let mass = 1.0 / w_body;
                        (mass / (h * h), mass / (m + mass))
                    } else {
                        (Real::INFINITY, 1.0)
                    }
                }
                _ => (Real::INFINITY, 1.0),
            };
            self.ws.clamp_k[i] = k;
            self.ws.clamp_share[i] = share;
        }
        self.ws.any_clamp = !self.clamps.is_empty();
    }

    /// After the solve: the clamps' impulses go (negated) to dynamic bodies, and Coulomb
    /// friction bounded by them slows the vertices' sliding relative to the collider. Returns
    /// the number of clamps that pushed.
    fn clamp_reactions(&mut self, ctx: &mut StepContext<'_>, lag: Real) -> usize {
        let mut count = 0;
        for c in &self.clamps {
            let jn = c.impulse.length();
            if jn <= 0.0 {
                continue;
            }
            count += 1;
            let i = c.vertex;
            let m = self.rest.masses[i];
            // The body's material point here, `lag` later, moves like this one does now.
            let v_body = ctx.body_velocity_at(c.body, c.point + ctx_velocity_shift(ctx, c, lag));
            let v_rel = self.velocities[i] - v_body;
            let vt = v_rel - c.normal * v_rel.dot(c.normal);
            let vt_len = vt.length();
            let mut friction = Vector::ZERO;
            if vt_len > 1.0e-9 {
                let dv = vt_len.min(c.friction * jn / m);
                friction = -vt * (dv / vt_len);
                self.velocities[i] += friction;
            }
            if c.reactive {
                let body = c.body.expect("reactive implies a body");
                ctx.apply_impulse_at_point(body, -(c.impulse + friction * m), c.point);
            }
        }
        count
    }

    /// Impulses on dynamic bodies holding pinned vertices: what holding the vertex took this
    /// substep, the cloth's pull plus the vertex's weight less its own momentum change,
    /// `pull + h m g - m (v_new - v_old)`.
    fn pin_reactions(
        &mut self,
        ctx: &mut StepContext<'_>,
        h: Real,
        gravity: Vector,
        pinned: &[PinnedStep],
    ) {
        for pin in pinned {
            let Some(body) = pin.body else { continue };
            let m = self.rest.masses[pin.vertex];
            let onto_body = pin.pull + gravity * (m * h) - (pin.v_new - pin.v_old) * m;
            ctx.apply_impulse_at_point(body, onto_body, self.positions[pin.vertex]);
        }
    }
}

/// How far a body's material point moves in `lag` seconds (to query its velocity where the
/// rewound contact point will be at the end of the frame).
fn ctx_velocity_shift(ctx: &StepContext<'_>, c: &Clamp, lag: Real) -> Vector {
    ctx.colliders.velocity_at(c.body, c.point) * lag
}

/// Makes the impulses of the pins and clamps add up to `injected` (N s), the momentum the solve
/// actually gave the free vertices beyond gravity. Each constraint's own estimate (a pin's
/// spring pull, a clamp's contact multiplier) is kept, and the difference (the unconverged part
/// of the solve) goes to the fixed pins when there are any (the world absorbs it, as it absorbs
/// everything fixed pins do), and is otherwise shared by all constraints in proportion to their
/// estimates' sizes, so that cloth plus rapier bodies conserve linear momentum exactly.
fn share_injected_momentum(
    pinned: &mut [PinnedStep],
    clamps: &mut [Clamp],
    injected: rapier3d::glamx::DVec3,
) {
    use rapier3d::glamx::DVec3;
    // Pins: `pull` is what the cloth does to the pin, so the pin gives the cloth `-pull`.
    let estimated: DVec3 = clamps.iter().map(|c| c.impulse.as_dvec3()).sum::<DVec3>()
        - pinned.iter().map(|p| p.pull.as_dvec3()).sum::<DVec3>();
    let weights: f64 = clamps
        .iter()
        .map(|c| c.impulse.length() as f64)
        .sum::<f64>()
        + pinned.iter().map(|p| p.pull.length() as f64).sum::<f64>();
    let count = clamps.len() + pinned.len();
    if count == 0 {
        return;
    }
    let missing = injected - estimated;
    let fixed = pinned.iter().filter(|p| p.body.is_none()).count();
    if fixed > 0 {
        // Fixed pins push nothing onto bodies: only their bookkeeping changes.
        return;
    }
    let share = |size: Real| -> Vector {
        let w = if weights > 0.0 {
            size as f64 / weights
        } else {
            1.0 / count as f64
        };
        (missing * w).as_vec3()
    };
    for c in clamps.iter_mut() {
        c.impulse += share(c.impulse.length());
    }
    for p in pinned.iter_mut() {
        p.pull -= share(p.pull.length());
    }
}

/// A vertex held on a collider's tangent plane during one substep's solve.
#[derive(Clone, Copy, Debug)]
struct Clamp {
    vertex: usize,
    normal: Vector,
    /// Surface point (at the substep's end pose).
    point: Vector,
    body: Option<RigidBodyHandle>,
    reactive: bool,
    friction: Real,
    /// Impulse (N s) the contact gave the vertex in the solve.
    impulse: Vector,
}

/// A pinned vertex during one substep.
struct PinnedStep {
    vertex: usize,
    target: Vector,
    v_new: Vector,
    v_old: Vector,
    body: Option<RigidBodyHandle>,
    /// Impulse (N s) the cloth's springs exert on the vertex over the substep.
    pull: Vector,
}

impl Effect for Cloth {
    fn name(&self) -> &'static str {
        "Cloth"
    }

    fn after_rigid(&mut self, ctx: &mut StepContext<'_>) {
        // Run the whole step on a rayon worker: the solver's many short parallel loops then
        // fork from inside the pool instead of each handing its work over from this thread
        // and blocking until it is done (which cost more than the loops on small cloths).
        if Grain::QUERY.splits(self.positions.len()) {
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
            self.positions.clone(),
            self.rest.triangles.clone(),
            self.color,
            MeshKind::Body,
        ));
    }

    fn diagnostics(&self) -> Diagnostics {
        let r = &self.report;
        Diagnostics {
            health: self.health.clone(),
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
