//! The shape-matching body (methods.md section 2; Müller et al. 2005, "Meshless deformations
//! based on shape matching").

use rapier3d::dynamics::RigidBodyHandle;
use rapier3d::geometry::{ColliderHandle, InteractionGroups};

use super::damping_factor;
use super::impulse::checked_inverse_inertia;
use crate::collision::{points_aabb, ContactMaterial};
use crate::error::{check_param, PliantError, Result};
use crate::math::{
    cross_matrix, is_finite, outer, polar_rotation, Matrix, Pose, Real, Rotation, Vector,
};
use crate::mesh::TriMesh;
use crate::mesh::{FrameMesh, MeshKind};
use crate::world::{Diagnostics, Effect, Health, Measure, StepContext};

/// The knobs of a [`ShapeMatchBody`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShapeMatchParameters {
    /// Deformation blend `beta` in `[0, 1]`: the goal shape is `beta A + (1 - beta) R`, with `A`
    /// the best linear fit scaled to unit determinant (volume preserving) and `R` its rotation.
    /// Default `0.0`: rigid.
    pub beta: Real,
    /// Stiffness `alpha` in `(0, 1]`: the fraction of the way to the goal each substep. Also the
    /// share of a contact impulse that acts through the matched (rigid) motion rather than on the
    /// particle alone. Default `1.0`.
    pub stiffness: Real,
    /// Restitution and friction, combined with each collider's by rapier's rules.
    /// Default: restitution `0.5`, friction `0.2`, both `Average`.
    pub material: ContactMaterial,
    /// Linear damping of particle velocities (1/s), `v *= 1 / (1 + dt c)` per substep.
    /// Default `0.0667` (the classic decay 0.999 per 0.015 s step). `0.0` switches it off.
    pub linear_damping: Real,
    /// Resting-contact threshold (m/s), as [`ImpulseParameters::resting_speed`](super::ImpulseParameters::resting_speed).
    /// `None` (default): `3 |g| dt_sub`.
    pub resting_speed: Option<Real>,
    /// Substeps per frame. Default `4`. Cost: linear.
    pub substeps: u32,
    /// Gauss-Seidel passes over the contacts per substep, for velocities and for positions.
    /// Default `10`. Cost: linear in contacts; accuracy: with several contacts (a face landing
    /// flat) fewer passes under-resolve the bounce.
    pub contact_iterations: u32,
    /// Multiplier on rapier's gravity. Default `1.0`.
    pub gravity_scale: Real,
    /// Which colliders this body collides with, as rapier's collision groups. Default: all.
    pub groups: InteractionGroups,
}

impl Default for ShapeMatchParameters {
    fn default() -> Self {
        Self {
            beta: 0.0,
            stiffness: 1.0,
            material: ContactMaterial {
                restitution: 0.5,
                friction: 0.2,
                ..ContactMaterial::default()
            },
            linear_damping: 0.0667,
            resting_speed: None,
            substeps: 4,
            contact_iterations: 10,
            gravity_scale: 1.0,
            groups: InteractionGroups::all(),
        }
    }
}

impl ShapeMatchParameters {
    fn validate(&self) -> Result<()> {
        check_param("beta", self.beta, "in [0, 1]", |x| (0.0..=1.0).contains(&x))?;
        check_param("stiffness", self.stiffness, "in (0, 1]", |x| {
            x > 0.0 && x <= 1.0
        })?;
        check_param("restitution", self.material.restitution, ">= 0", |x| {
            x >= 0.0
        })?;
        check_param("friction", self.material.friction, ">= 0", |x| x >= 0.0)?;
        check_param("linear_damping", self.linear_damping, ">= 0", |x| x >= 0.0)?;
        if let Some(r) = self.resting_speed {
            check_param("resting_speed", r, ">= 0", |x| x >= 0.0)?;
        }
        check_param("substeps", self.substeps as Real, ">= 1", |x| x >= 1.0)?;
        check_param("gravity_scale", self.gravity_scale, "finite", |_| true)
    }
}

/// A body of particles held to a shape by shape matching, colliding particle by particle with
/// every rapier collider.
///
/// Per substep:
/// 1. `v_i += dt g`, damping.
/// 2. Contacts of the particles inside colliders, solved by Gauss-Seidel on velocities
///    (restitution from the approach speed at detection, Coulomb friction on the accumulated
///    impulse) and then on positions (push-out). A contact impulse acts on the matched motion with
///    the body's whole mass and inertia (share `alpha`) and on the particle alone (share
///    `1 - alpha`); the reaction goes to dynamic rapier bodies. Applying impulses to the single
///    particle, as the original method does, makes a rigid body respond to a contact with only
///    the contacting particles' mass: a box landing flat then loses most of its bounce.
/// 3. `x_i += dt v_i`.
/// 4. Shape matching: `c = sum m x / M`, `A_pq = sum m (x - c) r^T`, `R` its proper rotation
///    (`det R = +1`, also when `det A_pq < 0`), goal `g_i = c + (beta A + (1 - beta) R) r_i`,
///    `v_i += alpha (g_i - x_i) / dt`, `x_i += alpha (g_i - x_i)`.
pub struct ShapeMatchBody {
    rest: Vec<Vector>,
    masses: Vec<Real>,
    total_mass: Real,
    /// `(sum m r r^T)^-1`, when the rest shape has a volume.
    inv_aqq: Option<Matrix>,
    triangles: Vec<[u32; 3]>,
    /// The knobs; may be changed between steps.
    pub params: ShapeMatchParameters,
    positions: Vec<Vector>,
    velocities: Vec<Vector>,
    last_finite: (Vec<Vector>, Vec<Vector>),
    health: Health,
    steps: u64,
    contacts: usize,
    max_penetration: Real,
    candidates: Vec<ColliderHandle>,
    scratch: Scratch,
}

#[derive(Default)]
struct Scratch {
    contacts: Vec<ParticleContact>,
    dv_local: Vec<Vector>,
    dx_local: Vec<Vector>,
    bodies: Vec<BodyDelta>,
}

struct ParticleContact {
    particle: usize,
    normal: Vector,
    point: Vector,
    depth: Real,
    /// Index into `Scratch::bodies` for a reactive collider body.
    body: Option<usize>,
    /// Normal velocity target after the solve.
    target: Real,
    friction: Real,
    lambda_n: Real,
    lambda_t: Vector,
    lambda_p: Real,
}

/// A dynamic rapier body touched in this substep, with its velocity change so far.
struct BodyDelta {
    handle: RigidBodyHandle,
    com: Vector,
    inv_mass: Vector,
    inv_inertia: Matrix,
    dv: Vector,
    dw: Vector,
}

/// Builds a [`ShapeMatchBody`].
pub struct ShapeMatchBuilder {
    particles: Vec<Vector>,
    triangles: Vec<[u32; 3]>,
    masses: Option<Vec<Real>>,
    total_mass: Option<Real>,
    pose: Pose,
    linvel: Vector,
    angvel: Vector,
    params: ShapeMatchParameters,
}

impl ShapeMatchBuilder {
    /// Per-particle masses (kg). Default: 1 kg each unless [`ShapeMatchBuilder::mass`] is given.
    pub fn masses(mut self, masses: Vec<Real>) -> Self {
        self.masses = Some(masses);
        self
    }

    /// Total mass (kg), shared equally by the particles.
    pub fn mass(mut self, total: Real) -> Self {
        self.total_mass = Some(total);
        self
    }

    /// Placement of the particles' coordinate frame in the world. Default identity.
    pub fn pose(mut self, pose: Pose) -> Self {
        self.pose = pose;
        self
    }

    /// Initial velocity of the centre of mass (m/s). Default zero.
    pub fn linvel(mut self, v: Vector) -> Self {
        self.linvel = v;
        self
    }

    /// Initial angular velocity about the centre of mass, world frame (rad/s). Default zero.
    pub fn angvel(mut self, w: Vector) -> Self {
        self.angvel = w;
        self
    }

    /// The knobs. Default [`ShapeMatchParameters::default`].
    pub fn parameters(mut self, params: ShapeMatchParameters) -> Self {
        self.params = params;
        self
    }

    /// Validates and builds.
    ///
    /// # Errors
    /// No particles, a non-finite particle, pose or velocity, a non-positive mass, a mass list of
    /// the wrong length, collinear particles (degenerate inertia), coplanar particles with
    /// `beta > 0`, or a parameter out of range.
    pub fn build(self) -> Result<ShapeMatchBody> {
        self.params.validate()?;
        let n = self.particles.len();
        if n == 0 {
            return Err(PliantError::Empty {
                what: "particle set",
            });
        }
        if let Some(i) = self.particles.iter().position(|&p| !is_finite(p)) {
            return Err(PliantError::NonFinite {
                what: "particle",
                index: i,
            });
        }
        for (what, v) in [("velocity", self.linvel), ("angular velocity", self.angvel)] {
            if !is_finite(v) {
                return Err(PliantError::NonFinite { what, index: 0 });
            }
        }
        let masses = match (self.masses, self.total_mass) {
            (Some(m), _) => {
                if m.len() != n {
                    return Err(PliantError::BadParameter {
                        name: "masses.len()",
                        value: m.len() as Real,
                        expected: "one mass per particle",
                    });
                }
                m
            }
            (None, Some(total)) => vec![total / n as Real; n],
            (None, None) => vec![1.0; n],
        };
        if let Some((i, &m)) = masses
            .iter()
            .enumerate()
            .find(|(_, m)| !(m.is_finite() && **m > 0.0))
        {
            return Err(PliantError::NonPositiveMass {
                what: format!("particle {i}"),
                value: m,
            });
        }
        let total_mass: Real = masses.iter().sum();
        let world: Vec<Vector> = self
            .particles
            .iter()
            .map(|&p| self.pose.transform_point(p))
            .collect();
        let c = centroid(&world, &masses, total_mass);
        // Rest offsets in the initial orientation: matching finds the rotation since the start.
        let rest: Vec<Vector> = world.iter().map(|&x| x - c).collect();
        checked_inverse_inertia(inertia(&rest, &masses))?;
        let mut aqq = Matrix::ZERO;
        for (&r, &m) in rest.iter().zip(&masses) {
            aqq += outer(r, r) * m;
        }
        let scale = aqq.col(0).length() + aqq.col(1).length() + aqq.col(2).length();
        let inv_aqq = (aqq.determinant().abs() > 1.0e-9 * scale.powi(3)).then(|| aqq.inverse());
        if self.params.beta > 0.0 && inv_aqq.is_none() {
            return Err(PliantError::BadParameter {
                name: "beta",
                value: self.params.beta,
                expected: "0 for coplanar particles (deformable matching needs a volume)",
            });
        }
        let velocities: Vec<Vector> = world
            .iter()
            .map(|&x| self.linvel + self.angvel.cross(x - c))
            .collect();
        Ok(ShapeMatchBody {
            rest,
            masses,
            total_mass,
            inv_aqq,
            triangles: self.triangles,
            params: self.params,
            last_finite: (world.clone(), velocities.clone()),
            positions: world,
            velocities,
            health: Health::Active,
            steps: 0,
            contacts: 0,
            max_penetration: 0.0,
            candidates: Vec::new(),
            scratch: Scratch::default(),
        })
    }
}

fn centroid(x: &[Vector], m: &[Real], total: Real) -> Vector {
    x.iter().zip(m).map(|(&x, &m)| x * m).sum::<Vector>() / total
}

/// Inertia of point masses about their origin: `sum m (|r|^2 Id - r r^T)`.
fn inertia(r: &[Vector], m: &[Real]) -> Matrix {
    let mut i = Matrix::ZERO;
    for (&r, &m) in r.iter().zip(m) {
        i += (Matrix::IDENTITY * r.length_squared() - outer(r, r)) * m;
    }
    i
}

impl ShapeMatchBody {
    /// Starts building a body from particle positions (in the frame set by
    /// [`ShapeMatchBuilder::pose`]).
    pub fn builder(particles: Vec<Vector>) -> ShapeMatchBuilder {
        ShapeMatchBuilder {
            particles,
            triangles: Vec::new(),
            masses: None,
            total_mass: None,
            pose: Pose::IDENTITY,
            linvel: Vector::ZERO,
            angvel: Vector::ZERO,
            params: ShapeMatchParameters::default(),
        }
    }

    /// Starts building a body whose particles are `mesh`'s vertices (its triangles are kept for
    /// display).
    pub fn builder_from_mesh(mesh: TriMesh) -> ShapeMatchBuilder {
        let (positions, triangles) = mesh.into_parts();
        ShapeMatchBuilder {
            triangles,
            ..Self::builder(positions)
        }
    }

    /// Particle positions (m).
    pub fn positions(&self) -> &[Vector] {
        &self.positions
    }

    /// Particle velocities (m/s).
    pub fn velocities(&self) -> &[Vector] {
        &self.velocities
    }

    /// Particle velocities, mutably and unvalidated (fault injection, scripted pushes). A
    /// non-finite value stops the body at the next step.
    pub fn velocities_mut(&mut self) -> &mut [Vector] {
        &mut self.velocities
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
        centroid(&self.positions, &self.masses, self.total_mass)
    }

    /// Velocity of the centre of mass (m/s).
    pub fn linvel(&self) -> Vector {
        centroid(&self.velocities, &self.masses, self.total_mass)
    }

    /// Rotation of the matched motion since the start: the proper rotation of
    /// `A_pq = sum m (x - c) r^T` (for a rigid body, its orientation relative to the initial
    /// one).
    pub fn rotation(&self) -> Rotation {
        let c = self.center_of_mass();
        let mut apq = Matrix::ZERO;
        for ((&x, &r), &m) in self.positions.iter().zip(&self.rest).zip(&self.masses) {
            apq += outer(x - c, r) * m;
        }
        Rotation::from_mat3(&polar_rotation(apq))
    }

    /// Health: active, or stopped after a non-finite state.
    pub fn health(&self) -> &Health {
        &self.health
    }

    fn stop(&mut self, reason: &str) {
        self.positions.clone_from(&self.last_finite.0);
        self.velocities.iter_mut().for_each(|v| *v = Vector::ZERO);
        self.health = Health::Stopped {
            reason: reason.to_string(),
            step: self.steps,
        };
    }

    fn is_finite(&self) -> bool {
        self.positions.iter().all(|&p| is_finite(p))
            && self.velocities.iter().all(|&v| is_finite(v))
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
        for v in &mut self.velocities {
            *v = (*v + gravity * dt) * damp;
        }
        self.solve_contacts(ctx, resting, lag);
        for (x, v) in self.positions.iter_mut().zip(&self.velocities) {
            *x += *v * dt;
        }
        self.match_shape(dt);
    }

    fn solve_contacts(&mut self, ctx: &mut StepContext<'_>, resting: Real, lag: Real) {
        let view = ctx.colliders;
        let sc = &mut self.scratch;
        sc.contacts.clear();
        sc.bodies.clear();
        if self.candidates.is_empty() {
            return;
        }
        for (i, &x) in self.positions.iter().enumerate() {
            let Some(c) = view.deepest_contact_at(&self.candidates, x, 0.0, lag) else {
                continue;
            };
            if c.distance >= 0.0 {
                continue;
            }
            let collider = &view.colliders()[c.collider];
            let (e, mu) = self.params.material.combined_with(collider);
            let body = if view.is_reactive(c.body) {
                let h = c.body.expect("reactive implies a body");
                Some(match sc.bodies.iter().position(|b| b.handle == h) {
                    Some(k) => k,
                    None => {
                        let mp = view.bodies()[h].mass_properties();
                        sc.bodies.push(BodyDelta {
                            handle: h,
                            com: mp.world_com,
                            inv_mass: mp.effective_inv_mass,
                            inv_inertia: mp.effective_world_inv_inertia.mul_mat(Matrix::IDENTITY),
                            dv: Vector::ZERO,
                            dw: Vector::ZERO,
                        });
                        sc.bodies.len() - 1
                    }
                })
            } else {
                None
            };
            let vn0 = (self.velocities[i] - ctx.body_velocity_at(c.body, c.point)).dot(c.normal);
            let target = if -vn0 >= resting { -e * vn0 } else { 0.0 };
            sc.contacts.push(ParticleContact {
                particle: i,
                normal: c.normal,
                point: c.point,
                depth: -c.distance,
                body,
                target: target.max(0.0),
                friction: mu,
                lambda_n: 0.0,
                lambda_t: Vector::ZERO,
                lambda_p: 0.0,
            });
        }
        if sc.contacts.is_empty() {
            return;
        }
        self.contacts += sc.contacts.len();

        let alpha = self.params.stiffness;
        let c = centroid(&self.positions, &self.masses, self.total_mass);
        let inv_i = inertia_inverse_about(&self.positions, &self.masses, c);
        let inv_m = 1.0 / self.total_mass;
        sc.dv_local.clear();
        sc.dv_local.resize(self.positions.len(), Vector::ZERO);
        sc.dx_local.clear();
        sc.dx_local.resize(self.positions.len(), Vector::ZERO);
        let (mut dv_c, mut dw) = (Vector::ZERO, Vector::ZERO);
        let (mut dx_c, mut dth) = (Vector::ZERO, Vector::ZERO);

        // Base collider velocities (including impulses other effects queued).
        let base_vel: Vec<Vector> = sc
            .contacts
            .iter()
            .map(|k| {
                let body = k.body.map(|b| sc.bodies[b].handle);
                ctx.body_velocity_at(body, k.point)
            })
            .collect();

        let iters = self.params.contact_iterations.max(1);
        // Velocities.
        for _ in 0..iters {
            for (k, bv) in sc.contacts.iter_mut().zip(&base_vel) {
                let i = k.particle;
                let r = self.positions[i] - c;
                let rx = cross_matrix(r);
                let mut kmat = (Matrix::IDENTITY * inv_m - rx * inv_i * rx) * alpha
                    + Matrix::IDENTITY * ((1.0 - alpha) / self.masses[i]);
                let mut vb = *bv;
                if let Some(b) = k.body {
                    let bd = &sc.bodies[b];
                    let rb = cross_matrix(k.point - bd.com);
                    kmat += Matrix::from_diagonal(bd.inv_mass) - rb * bd.inv_inertia * rb;
                    vb += bd.dv + bd.dw.cross(k.point - bd.com);
                }
                let vel = |dv_c: Vector, dw: Vector, local: Vector| {
                    self.velocities[i] + (dv_c + dw.cross(r)) * alpha + local * (1.0 - alpha) - vb
                };
                let apply = |j: Vector,
                             dv_c: &mut Vector,
                             dw: &mut Vector,
                             local: &mut Vector,
                             bodies: &mut Vec<BodyDelta>| {
                    *dv_c += j * inv_m;
                    *dw += inv_i * r.cross(j);
                    *local += j / self.masses[i];
                    if let Some(b) = k.body {
                        let bd = &mut bodies[b];
                        bd.dv -= bd.inv_mass * j;
                        bd.dw -= bd.inv_inertia * (k.point - bd.com).cross(j);
                    }
                };
                // Normal.
                let u = vel(dv_c, dw, sc.dv_local[i]);
                let kn = k.normal.dot(kmat * k.normal);
                let new_n = (k.lambda_n + (k.target - u.dot(k.normal)) / kn).max(0.0);
                let dn = new_n - k.lambda_n;
                k.lambda_n = new_n;
                apply(
                    k.normal * dn,
                    &mut dv_c,
                    &mut dw,
                    &mut sc.dv_local[i],
                    &mut sc.bodies,
                );
                // Friction, on the accumulated impulse inside the Coulomb cone.
                let vb2 = match k.body {
                    Some(b) => {
                        let bd = &sc.bodies[b];
                        *bv + bd.dv + bd.dw.cross(k.point - bd.com)
                    }
                    None => *bv,
                };
                let u = self.velocities[i]
                    + (dv_c + dw.cross(r)) * alpha
                    + sc.dv_local[i] * (1.0 - alpha)
                    - vb2;
                let ut = u - k.normal * u.dot(k.normal);
                let ut_len = ut.length();
                if ut_len > 1.0e-9 {
                    let t = ut / ut_len;
                    let kt = t.dot(kmat * t);
                    let mut lt = k.lambda_t - t * (ut_len / kt);
                    let max = k.friction * k.lambda_n;
                    if lt.length() > max {
                        lt = lt.normalize_or_zero() * max;
                    }
                    let dj = lt - k.lambda_t;
                    k.lambda_t = lt;
                    apply(dj, &mut dv_c, &mut dw, &mut sc.dv_local[i], &mut sc.bodies);
                }
            }
        }
        // Positions: push out along the normals (rapier bodies are not moved).
        for _ in 0..iters {
            for k in sc.contacts.iter_mut() {
                let i = k.particle;
                let r = self.positions[i] - c;
                let rx = cross_matrix(r);
                let kmat = (Matrix::IDENTITY * inv_m - rx * inv_i * rx) * alpha
                    + Matrix::IDENTITY * ((1.0 - alpha) / self.masses[i]);
                let moved = (dx_c + dth.cross(r)) * alpha + sc.dx_local[i] * (1.0 - alpha);
                let depth = k.depth - moved.dot(k.normal);
                let kn = k.normal.dot(kmat * k.normal);
                let new_p = (k.lambda_p + depth / kn).max(0.0);
                let dp = k.normal * (new_p - k.lambda_p);
                k.lambda_p = new_p;
                dx_c += dp * inv_m;
                dth += inv_i * r.cross(dp);
                sc.dx_local[i] += dp / self.masses[i];
            }
        }
        for (i, (x, v)) in self
            .positions
            .iter_mut()
            .zip(self.velocities.iter_mut())
            .enumerate()
        {
            let r = *x - c;
            *v += (dv_c + dw.cross(r)) * alpha + sc.dv_local[i] * (1.0 - alpha);
            *x += (dx_c + dth.cross(r)) * alpha + sc.dx_local[i] * (1.0 - alpha);
        }
        for k in &sc.contacts {
            self.max_penetration = self.max_penetration.max(k.depth);
            if let Some(b) = k.body {
                let j = k.normal * k.lambda_n + k.lambda_t;
                ctx.apply_impulse_at_point(sc.bodies[b].handle, -j, k.point);
            }
        }
    }

    fn match_shape(&mut self, dt: Real) {
        let p = self.params;
        let c = centroid(&self.positions, &self.masses, self.total_mass);
        let mut apq = Matrix::ZERO;
        for ((&x, &r), &m) in self.positions.iter().zip(&self.rest).zip(&self.masses) {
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
            self.positions
                .iter()
                .zip(&self.rest)
                .map(|(&x, &r)| (goal * r - (x - c)) * alpha),
        );
        let mean = centroid(deltas, &self.masses, self.total_mass);
        for ((x, v), d) in self
            .positions
            .iter_mut()
            .zip(self.velocities.iter_mut())
            .zip(deltas.iter())
        {
            let delta = *d - mean;
            *v += delta / dt;
            *x += delta;
        }
    }
}

fn inertia_inverse_about(x: &[Vector], m: &[Real], c: Vector) -> Matrix {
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
    fn name(&self) -> &'static str {
        "ShapeMatchBody"
    }

    fn after_rigid(&mut self, ctx: &mut StepContext<'_>) {
        if !self.health.is_active() {
            return;
        }
        if !self.is_finite() {
            self.stop("state was set to a non-finite value");
            return;
        }
        self.last_finite.0.clone_from(&self.positions);
        self.last_finite.1.clone_from(&self.velocities);
        self.contacts = 0;
        self.max_penetration = 0.0;
        let substeps = self.params.substeps.max(1);
        let dt = ctx.dt / substeps as Real;
        let gravity = ctx.gravity * self.params.gravity_scale;
        let resting = self
            .params
            .resting_speed
            .unwrap_or(3.0 * gravity.length() * dt);
        let vmax = self
            .velocities
            .iter()
            .map(|v| v.length())
            .fold(0.0, Real::max);
        let sweep = (vmax + gravity.length() * ctx.dt) * ctx.dt;
        if let Some(aabb) = points_aabb(&self.positions, sweep + 1.0e-3) {
            ctx.colliders
                .candidates(&aabb, self.params.groups, &mut self.candidates);
        }
        for k in 0..substeps {
            // Substep k meets moving colliders where they were at its time.
            let lag = (substeps - 1 - k) as Real * dt;
            self.substep(ctx, dt, gravity, resting, lag);
            if !self.is_finite() {
                self.stop("state turned non-finite during a step");
                return;
            }
        }
        self.steps += 1;
    }

    fn frame_meshes(&self, out: &mut Vec<FrameMesh>) {
        if !self.triangles.is_empty() {
            out.push(FrameMesh::new(
                "shape_match_body",
                self.positions.clone(),
                self.triangles.clone(),
                [96, 160, 214],
                MeshKind::Body,
            ));
        }
    }

    fn diagnostics(&self) -> Diagnostics {
        Diagnostics {
            health: self.health.clone(),
            contacts: self.contacts,
            measures: vec![Measure::new(
                "max_penetration",
                self.max_penetration as f64,
                "m",
            )],
        }
    }
}
