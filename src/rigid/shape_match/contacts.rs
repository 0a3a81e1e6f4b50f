//! Contacts of a shape-matching body's particles with rapier's colliders: Gauss-Seidel on
//! velocities, then on positions, with the reactions on dynamic rapier bodies.

use rapier3d::dynamics::RigidBodyHandle;

use super::{centroid, inertia_inverse_about, ShapeMatchBody};
use crate::math::{cross_matrix, Matrix, Real, Vector};
use crate::world::StepContext;

#[derive(Default)]
pub(super) struct Scratch {
    contacts: Vec<ParticleContact>,
    dv_local: Vec<Vector>,
    pub(super) dx_local: Vec<Vector>,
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

impl ShapeMatchBody {
    pub(super) fn solve_contacts(&mut self, ctx: &mut StepContext<'_>, resting: Real, lag: Real) {
        let view = ctx.colliders;
        let sc = &mut self.scratch;
        sc.contacts.clear();
        sc.bodies.clear();
        if self.candidates.is_empty() {
            return;
        }
        for (i, &x) in self.state.positions.iter().enumerate() {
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
            let vn0 =
                (self.state.velocities[i] - ctx.body_velocity_at(c.body, c.point)).dot(c.normal);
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
        self.report.contacts += sc.contacts.len();

        let alpha = self.params.stiffness;
        let c = centroid(&self.state.positions, &self.masses, self.total_mass);
        let inv_i = inertia_inverse_about(&self.state.positions, &self.masses, c);
        let inv_m = 1.0 / self.total_mass;
        sc.dv_local.clear();
        sc.dv_local.resize(self.state.positions.len(), Vector::ZERO);
        sc.dx_local.clear();
        sc.dx_local.resize(self.state.positions.len(), Vector::ZERO);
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
                let r = self.state.positions[i] - c;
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
                    self.state.velocities[i] + (dv_c + dw.cross(r)) * alpha + local * (1.0 - alpha)
                        - vb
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
                let u = self.state.velocities[i]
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
                let r = self.state.positions[i] - c;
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
            .state
            .positions
            .iter_mut()
            .zip(self.state.velocities.iter_mut())
            .enumerate()
        {
            let r = *x - c;
            *v += (dv_c + dw.cross(r)) * alpha + sc.dv_local[i] * (1.0 - alpha);
            *x += (dx_c + dth.cross(r)) * alpha + sc.dx_local[i] * (1.0 - alpha);
        }
        for k in &sc.contacts {
            self.report.max_penetration = self.report.max_penetration.max(k.depth);
            if let Some(b) = k.body {
                let j = k.normal * k.lambda_n + k.lambda_t;
                ctx.apply_impulse_at_point(sc.bodies[b].handle, -j, k.point);
            }
        }
    }
}
