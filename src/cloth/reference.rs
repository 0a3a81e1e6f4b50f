//! The `f64` reference of the implicit solver: a test and accuracy oracle, not a solver.
//!
//! [`Objective::minimise`] minimises the same implicit-Euler objective as the `f32` solver,
//! `F(x) = 1/(2h^2) |x - x~|_M^2 + sum_e k/2 (|x_i - x_j| - L_e)^2 - x.Mg` ([`Objective`]), by
//! Newton's method to a tight tolerance; [`Cloth::reference_positions`] sets it up from a
//! cloth's state. The unit tests, the `cloth_accuracy` example and the accuracy report compare
//! the solvers with it. It costs hundreds of gathers per solve.

use rapier3d::glamx::DVec3;

use super::rest::{ClothRest, Spring, SpringKind};
use super::Cloth;
use crate::math::{Real, Vector};

impl Cloth {
    /// The positions one frame of `dt` (s) from now under the implicit method solved to a
    /// relative residual of `tolerance` in `f64` ([`Objective::minimise`]), with pinned
    /// vertices at their current targets and no contacts; one substep of `dt`, whatever
    /// [`ClothParameters::substeps`](super::ClothParameters::substeps) says. A reference for
    /// accuracy checks, not a solver: it costs hundreds of iterations.
    pub fn reference_positions(&self, dt: Real, gravity: Vector, tolerance: f64) -> Vec<Vector> {
        let damp = 1.0 / (1.0 + dt * self.params.linear_damping);
        let x_tilde: Vec<_> = (0..self.state.positions.len())
            .map(|i| {
                let v = if self.inv_mass[i] > 0.0 {
                    self.state.velocities[i] * damp
                } else {
                    Vector::ZERO
                };
                (self.state.positions[i] + v * dt).as_dvec3()
            })
            .collect();
        let mut x_tilde = x_tilde;
        for (k, pin) in self.pins.iter().enumerate() {
            x_tilde[pin.vertex as usize] = self.pin_last[k].as_dvec3();
        }
        Objective {
            rest: &self.rest,
            k: self.params.stiffness as f64,
            k_bend: self.params.bending_stiffness as f64,
            x_tilde: &x_tilde,
            inv_mass: &self.inv_mass,
            h: dt as f64,
            gravity: (gravity * self.params.gravity_scale).as_dvec3(),
        }
        .minimise(tolerance)
        .into_iter()
        .map(|x| x.as_vec3())
        .collect()
    }
}

/// The implicit-Euler objective of one substep `h` from the prediction `x_tilde`, in `f64`:
/// `F(x) = 1/(2h^2) |x - x~|_M^2 + sum_e k_e/2 (|x_a - x_b| - L_e)^2 - x.Mg` over the free
/// vertices (`inv_mass > 0`) and all springs (`k_e` is `k` or `k_bend` by the spring's kind).
#[derive(Clone, Copy)]
pub struct Objective<'a> {
    /// The cloth's rest data (springs, masses).
    pub rest: &'a ClothRest,
    /// Stretch stiffness (N/m).
    pub k: f64,
    /// Bend stiffness (N/m).
    pub k_bend: f64,
    /// The inertial prediction `x~` (m).
    pub x_tilde: &'a [DVec3],
    /// Inverse masses (1/kg); zero for pinned vertices.
    pub inv_mass: &'a [Real],
    /// The substep (s).
    pub h: f64,
    /// Gravity (m/s²).
    pub gravity: DVec3,
}

impl Objective<'_> {
    /// `F(x)` (J).
    pub fn value(&self, x: &[DVec3]) -> f64 {
        let mut f = 0.0;
        for (i, &xi) in x.iter().enumerate() {
            if self.inv_mass[i] > 0.0 {
                let m = self.rest.masses[i] as f64;
                f += 0.5 * m / (self.h * self.h) * (xi - self.x_tilde[i]).length_squared()
                    - m * self.gravity.dot(xi);
            }
        }
        for s in &self.rest.springs {
            let kk = stiffness(s, self.k, self.k_bend);
            let l = (x[s.a as usize] - x[s.b as usize]).length();
            let e = l - s.rest_length as f64;
            f += 0.5 * kk * e * e;
        }
        f
    }

    /// The gradient of [`Objective::value`] (N); zero at pinned vertices.
    pub fn gradient(&self, x: &[DVec3]) -> Vec<DVec3> {
        let mut g: Vec<DVec3> = (0..x.len())
            .map(|i| {
                let m = self.rest.masses[i] as f64;
                (x[i] - self.x_tilde[i]) * (m / (self.h * self.h)) - self.gravity * m
            })
            .collect();
        for s in &self.rest.springs {
            let kk = stiffness(s, self.k, self.k_bend);
            let d = x[s.a as usize] - x[s.b as usize];
            let l = d.length();
            if l > 0.0 {
                let gs = d * (kk * (1.0 - s.rest_length as f64 / l));
                g[s.a as usize] += gs;
                g[s.b as usize] -= gs;
            }
        }
        for (gi, &w) in g.iter_mut().zip(self.inv_mass) {
            if w <= 0.0 {
                *gi = DVec3::ZERO;
            }
        }
        g
    }

    /// Minimises the objective from `self.x_tilde` to a relative gradient norm of `tolerance` by
    /// Newton's method in `f64`: conjugate gradients on the spring Hessian with each spring's
    /// transverse term clamped at zero (positive definite), and a backtracking line search on `F`.
    /// The reference the accuracy report and the tests compare the `f32` solvers with; not meant
    /// for simulation (it costs hundreds of gathers).
    pub fn minimise(&self, tolerance: f64) -> Vec<DVec3> {
        let n = self.x_tilde.len();
        let mut x = self.x_tilde.to_vec();
        let free = |i: usize| self.inv_mass[i] > 0.0;
        let dot = |a: &[DVec3], b: &[DVec3]| a.iter().zip(b).map(|(a, b)| a.dot(*b)).sum::<f64>();
        let g0 = self.gradient(&x);
        let g0n = dot(&g0, &g0).sqrt();
        for _newton in 0..200 {
            let g = self.gradient(&x);
            let gn = dot(&g, &g).sqrt();
            if gn <= tolerance * g0n || gn == 0.0 {
                break;
            }
            // Hessian-vector product.
            let hess = |v: &[DVec3], out: &mut Vec<DVec3>| {
                out.clear();
                let h2 = self.h * self.h;
                out.extend((0..n).map(|i| v[i] * (self.rest.masses[i] as f64 / h2)));
                for s in &self.rest.springs {
                    let kk = stiffness(s, self.k, self.k_bend);
                    let (a, b) = (s.a as usize, s.b as usize);
                    let d = x[a] - x[b];
                    let l = d.length();
                    if l <= 0.0 {
                        continue;
                    }
                    let u = d / l;
                    let t = (1.0 - s.rest_length as f64 / l).max(0.0);
                    let dv = v[a] - v[b];
                    let hv = (u * u.dot(dv) * (1.0 - t) + dv * t) * kk;
                    out[a] += hv;
                    out[b] -= hv;
                }
                for (o, i) in out.iter_mut().zip(0..) {
                    if !free(i) {
                        *o = DVec3::ZERO;
                    }
                }
            };
            // CG on H p = -g.
            let mut p = vec![DVec3::ZERO; n];
            let mut r: Vec<DVec3> = g.iter().map(|&gi| -gi).collect();
            let mut dir = r.clone();
            let mut hd = Vec::with_capacity(n);
            let mut rr = dot(&r, &r);
            let rr0 = rr;
            for _ in 0..2000 {
                if rr <= 1e-24 * rr0 {
                    break;
                }
                hess(&dir, &mut hd);
                let alpha = rr / dot(&dir, &hd);
                for i in 0..n {
                    p[i] += dir[i] * alpha;
                    r[i] -= hd[i] * alpha;
                }
                let rr_new = dot(&r, &r);
                let beta = rr_new / rr;
                rr = rr_new;
                for i in 0..n {
                    dir[i] = r[i] + dir[i] * beta;
                }
            }
            // Backtracking line search on F.
            let f0 = self.value(&x);
            let slope = dot(&g, &p);
            let mut step = 1.0;
            let mut trial = x.clone();
            loop {
                for i in 0..n {
                    trial[i] = x[i] + p[i] * step;
                }
                let f = self.value(&trial);
                if f <= f0 + 1e-4 * step * slope || step < 1e-8 {
                    break;
                }
                step *= 0.5;
            }
            x = trial;
        }
        x
    }
}

/// The stiffness (N/m) of spring `s`: `k` for a stretch spring, `k_bend` for a bend spring.
fn stiffness(s: &Spring, k: f64, k_bend: f64) -> f64 {
    match s.kind {
        SpringKind::Stretch => k,
        SpringKind::Bend => k_bend,
    }
}
