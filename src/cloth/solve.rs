//! The solver loops: implicit Jacobi-Newton with Chebyshev acceleration, and Jacobi PBD.
//!
//! Every loop writes only its own elements, so the work can be split among threads in any way
//! and each result is the same bit for bit. An implicit iteration is two such passes: a *force
//! pass* over the springs (each spring's gradient, one square root per spring, into its own
//! slot) and a *gather pass* over the vertices (each vertex sums its springs' gradients
//! through its incidence slots, see [`ClothRest`], in a fixed order, and takes its Newton
//! step). PBD is one gather pass per iteration. Reductions (residual norms) are summed per
//! fixed-size chunk, in `f64`, and the chunk sums are added in chunk order: the total does not
//! depend on the thread count either. Below a few chunks the loops run on the calling thread.
//!
//! The implicit solver iterates on `delta = x - x~` (the displacement from the inertial
//! prediction) rather than on `x`: in `f32` a position of 10 m carries a rounding of about
//! `1e-6` m, which through a stiffness of `m/h^2 + 4k = 33 000` N/m is a gradient noise of about
//! `0.03` N per vertex, a relative residual floor near `1e-3` on the classic scene. `delta` is
//! centimetres, so its rounding is a thousand times smaller; spring vectors are formed as
//! `(x~_i - x~_j) + (delta_i - delta_j)`, both small differences.

use super::kernels::{
    chebyshev_omega, clamp_delta, inertial_gradient, projected, soft_clamp_step, spring_gradient,
};
use super::params::{Chebyshev, DiagonalHessian, SpectralRadius};
use super::rest::ClothRest;
use super::workspace::{RhoState, Slot, SpringData, Workspace};
use crate::math::{Real, Vector};
use crate::par::{self, Grain};
use rapier3d::glamx::{Vec3A, Vec4};

/// Vertices per parallel task and per partial sum. Fixed, so sums do not depend on threads.
pub(super) const CHUNK: usize = 256;

/// Residual growth (ratio to the previous iteration's) above which Chebyshev restarts.
pub(super) const RESTART_GROWTH: f64 = 1.0;

/// What one implicit solve did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ImplicitReport {
    /// Residual `|g|` (N) at the start (`x = x~`).
    pub initial_residual: f64,
    /// Residual `|g|` (N) at the returned iterate.
    pub residual: f64,
    /// Chebyshev restarts (residual growth) in this solve.
    pub restarts: u32,
    /// The `rho` used (0 without Chebyshev).
    pub rho: Real,
    /// Whether the classic Hessian diverged and the degree form was used instead.
    pub fallback: bool,
}

/// The gradient of the implicit objective at vertex `i` from the spring gradients of the last
/// [`spring_forces`] pass, and its spring (and spring damping) part alone.
#[inline(always)]
fn vertex_gradient(
    rest: &ClothRest,
    slot: &[Slot],
    spring_f: &[Vec3A],
    delta: &[Vector],
    i: usize,
    inv_h2: Real,
    gravity: Vector,
) -> (Vector, Vector) {
    let mut sum = Vec3A::ZERO;
    for sl in &slot[rest.slots(i)] {
        sum += spring_f[sl.spring as usize] * sl.sign;
    }
    let springs = Vector::from(sum);
    let g = inertial_gradient(delta[i], rest.masses[i], inv_h2, gravity) + springs;
    (g, springs)
}

/// The force pass: each spring's gradient with respect to its `a` end at `ws.delta` (plus
/// spring damping), one square root per spring, in parallel over fixed chunks of springs.
pub(super) fn spring_forces(ws: &mut Workspace) {
    let Workspace {
        delta,
        spring,
        spring_dt,
        spring_f,
        partials,
        damping_c,
        u,
        d_hat,
        spring_c,
        ..
    } = ws;
    let (delta, spring, spring_dt, u, d_hat, spring_c, c) = (
        &*delta,
        &*spring,
        &*spring_dt,
        &*u,
        &*d_hat,
        &*spring_c,
        *damping_c,
    );
    par::map_chunks(Grain::CHUNK, spring_f, CHUNK, partials, |first, out| {
        if c > 0.0 {
            for (o, e) in out.iter_mut().zip(first..) {
                let sp = spring[e];
                let (a, b) = (sp.a as usize, sp.b as usize);
                let dd = delta[a] - delta[b];
                let mut f = spring_gradient(spring_dt[e] + dd, sp.rest, sp.k);
                let n = d_hat[e];
                f += n * (spring_c[e] * n.dot(u[a] - u[b] + dd));
                *o = Vec3A::from(f);
            }
            return 0.0;
        }
        // Four springs at a time in SIMD lanes: the square roots and divisions dominate.
        let mut quads = out.chunks_exact_mut(4);
        let mut e0 = first;
        for q in &mut quads {
            let d = |k: usize| {
                let sp = spring[e0 + k];
                spring_dt[e0 + k] + (delta[sp.a as usize] - delta[sp.b as usize])
            };
            let (d0, d1, d2, d3) = (d(0), d(1), d(2), d(3));
            let x = Vec4::new(d0.x, d1.x, d2.x, d3.x);
            let y = Vec4::new(d0.y, d1.y, d2.y, d3.y);
            let z = Vec4::new(d0.z, d1.z, d2.z, d3.z);
            let sp = &spring[e0..e0 + 4];
            let rest = Vec4::new(sp[0].rest, sp[1].rest, sp[2].rest, sp[3].rest);
            let k = Vec4::new(sp[0].k, sp[1].k, sp[2].k, sp[3].k);
            let len2 = x * x + y * y + z * z;
            let s = k - k * rest / len2.sqrt();
            let s = Vec4::select(len2.cmpgt(Vec4::ZERO), s, Vec4::ZERO);
            let (fx, fy, fz) = (s * x, s * y, s * z);
            q[0] = Vec3A::new(fx.x, fy.x, fz.x);
            q[1] = Vec3A::new(fx.y, fy.y, fz.y);
            q[2] = Vec3A::new(fx.z, fy.z, fz.z);
            q[3] = Vec3A::new(fx.w, fy.w, fz.w);
            e0 += 4;
        }
        for (o, e) in quads.into_remainder().iter_mut().zip(e0..) {
            let sp = spring[e];
            let dd = delta[sp.a as usize] - delta[sp.b as usize];
            *o = Vec3A::from(spring_gradient(spring_dt[e] + dd, sp.rest, sp.k));
        }
        0.0
    });
}

/// Fills `ws.spring_dt` (each spring's `x~_a - x~_b`) once `ws.x_tilde` is set for the
/// substep.
pub(super) fn prepare_tilde(ws: &mut Workspace) {
    let (x, spring, out) = (&ws.x_tilde, &ws.spring, &mut ws.spring_dt);
    out.clear();
    out.extend(spring.iter().map(|sp| x[sp.a as usize] - x[sp.b as usize]));
}

/// Sets up spring damping at the rate `rate` (1/s) for a substep of `h` from `x_start` (call
/// after `ws.x_tilde` is filled): each spring gets `c_e = rate mu_e` (N s/m), `mu_e` the
/// reduced mass of its ends' rest masses (see [`damping_coefficient`]); `rate = 0` switches it
/// off.
pub(super) fn prepare_damping(
    rest: &ClothRest,
    ws: &mut Workspace,
    x_start: &[Vector],
    rate: Real,
    h: Real,
    hessian: DiagonalHessian,
) {
    ws.damping_c = if rate > 0.0 { rate / h } else { 0.0 };
    if ws.damping_c == 0.0 {
        return;
    }
    ws.u.resize(x_start.len(), Vector::ZERO);
    for ((u, xt), x0) in ws.u.iter_mut().zip(&ws.x_tilde).zip(x_start) {
        *u = *xt - *x0;
    }
    ws.spring_c.clear();
    ws.spring_c.extend(
        rest.springs
            .iter()
            .map(|sp| damping_coefficient(rest, sp.a as usize, sp.b as usize, rate) / h),
    );
    // The damping adds `c_e / h` per spring to the diagonal; with the classic diagonal the same
    // bound at every vertex (the largest sum), so that a Jacobi step on equal masses keeps
    // conserving linear momentum.
    let sum = |i: usize| -> Real {
        rest.slots(i)
            .map(|s| ws.spring_c[rest.inc_spring[s] as usize])
            .sum()
    };
    let most = (0..ws.inv_diag.len()).map(sum).fold(0.0, Real::max);
    for i in 0..ws.inv_diag.len() {
        let d = ws.inv_diag[i];
        if d > 0.0 {
            let extra = match hessian {
                DiagonalHessian::Classic => most,
                DiagonalHessian::Degree => sum(i),
            };
            ws.inv_diag[i] = 1.0 / (1.0 / d + extra);
        }
    }
    ws.d_hat.clear();
    ws.d_hat.extend(
        ws.spring
            .iter()
            .map(|sp| (x_start[sp.a as usize] - x_start[sp.b as usize]).normalize_or_zero()),
    );
}

/// The damping coefficient (N s/m) of the spring between `a` and `b` at the damping rate
/// `rate` (1/s): `rate m_a m_b / (m_a + m_b)` with the rest masses, so that the relative
/// velocity of two free ends along the spring decays at `rate` whatever the masses.
pub(super) fn damping_coefficient(rest: &ClothRest, a: usize, b: usize, rate: Real) -> Real {
    let (ma, mb) = (rest.masses[a], rest.masses[b]);
    rate * ma * mb / (ma + mb)
}

/// The depth `min(n . x - c, 0)` (m) of a clamped vertex below its plane.
pub(super) fn clamp_depth(ws: &Workspace, i: usize) -> Real {
    (ws.clamp_n[i].dot(ws.x_tilde[i] + ws.delta[i]) - ws.clamp_c[i]).min(0.0)
}

/// Fills `ws.slot` from the rest data and the two stiffnesses and `ws.inv_diag` from the Hessian choice
/// (zero for pinned vertices).
pub(super) fn prepare_implicit(
    rest: &ClothRest,
    ws: &mut Workspace,
    inv_mass: &[Real],
    k: Real,
    k_bend: Real,
    h: Real,
    hessian: DiagonalHessian,
) {
    // The packed slots and springs depend on the stiffnesses only: rebuild them when those
    // change (the first substep, or the user changed them).
    if ws.packed_for != Some((k, k_bend)) || ws.spring.len() != rest.springs.len() {
        for (s, sl) in ws.slot.iter_mut().enumerate() {
            *sl = Slot {
                spring: rest.inc_spring[s],
                sign: if rest.inc_is_a[s] { 1.0 } else { -1.0 },
            };
        }
        ws.spring.clear();
        ws.spring.extend(rest.springs.iter().map(|sp| SpringData {
            a: sp.a,
            b: sp.b,
            rest: sp.rest_length,
            k: match sp.kind {
                super::SpringKind::Stretch => k,
                super::SpringKind::Bend => k_bend,
            },
        }));
        ws.spring_f.resize(rest.springs.len(), Vec3A::ZERO);
        ws.packed_for = Some((k, k_bend));
    }
    let inv_h2 = 1.0 / (h * h);
    for (i, d) in ws.inv_diag.iter_mut().enumerate() {
        if inv_mass[i] <= 0.0 {
            *d = 0.0;
            continue;
        }
        let m = rest.masses[i] * inv_h2;
        let spring = match hessian {
            DiagonalHessian::Classic => 4.0 * k,
            DiagonalHessian::Degree => {
                rest.stretch_degree[i] as Real * k + rest.bend_degree[i] as Real * k_bend
            }
        };
        *d = 1.0 / (m + spring);
    }
}

/// The residual `|g|` (N) of the objective at `ws.delta`, over the free vertices.
/// Runs the force pass first, so [`spring_gradient_at`] and [`gradient_at`] read this `delta`.
pub(super) fn residual(rest: &ClothRest, ws: &mut Workspace, h: Real, gravity: Vector) -> f64 {
    let inv_h2 = 1.0 / (h * h);
    spring_forces(ws);
    let Workspace {
        x_tilde,
        delta,
        inv_diag,
        slot,
        spring_f,
        partials,
        clamp_n,
        clamp_c,
        clamp_k,
        ..
    } = ws;
    let (x_tilde, delta, inv_diag, slot, spring_f) =
        (&*x_tilde, &*delta, &*inv_diag, &*slot, &*spring_f);
    let (clamp_n, clamp_c, clamp_k) = (&*clamp_n, &*clamp_c, &*clamp_k);
    par::sum_chunks(Grain::CHUNK, delta.len(), CHUNK, partials, |range| {
        let mut r2 = 0.0f64;
        for i in range {
            if inv_diag[i] > 0.0 {
                let (g, _) = vertex_gradient(rest, slot, spring_f, delta, i, inv_h2, gravity);
                let n = clamp_n[i];
                let x = x_tilde[i] + delta[i];
                let g = if n != Vector::ZERO && clamp_k[i] < Real::INFINITY {
                    g + n * (clamp_k[i] * (n.dot(x) - clamp_c[i]).min(0.0))
                } else {
                    projected(g, n, clamp_c[i], x)
                };
                r2 += g.as_dvec3().length_squared();
            }
        }
        r2
    })
    .sqrt()
}

/// The spring part of the gradient at vertex `i` (N), from the last force pass (after
/// [`solve_implicit`] or [`residual`]): the negative of the force the springs exert on `i`.
/// Used for pin reactions.
pub(super) fn spring_gradient_at(rest: &ClothRest, ws: &Workspace, i: usize) -> Vector {
    vertex_gradient(
        rest,
        &ws.slot,
        &ws.spring_f,
        &ws.delta,
        i,
        0.0,
        Vector::ZERO,
    )
    .1
}

/// Minimises the implicit-Euler objective from `ws.delta = 0` (`x = x~`), leaving the result in
/// `ws.delta`. `history`, if given, receives the residual
/// of every iterate (before each update, then the final one).
#[allow(clippy::too_many_arguments)]
pub(super) fn solve_implicit(
    rest: &ClothRest,
    ws: &mut Workspace,
    h: Real,
    gravity: Vector,
    iterations: u32,
    chebyshev: Option<Chebyshev>,
    rho_state: &mut RhoState,
    mut history: Option<&mut Vec<f64>>,
    predict_gravity: bool,
) -> ImplicitReport {
    let inv_h2 = 1.0 / (h * h);
    // The start: `x~` itself, or `x~ + h^2 g` for the free vertices (gravity applied in full
    // before the springs are corrected).
    let start = if predict_gravity {
        gravity * (h * h)
    } else {
        Vector::ZERO
    };
    for (d, w) in ws.delta.iter_mut().zip(&ws.inv_diag) {
        *d = if *w > 0.0 { start } else { Vector::ZERO };
    }
    // The scale a diverged solve is judged against: the residual at the start, and with the
    // gravity start at least the weight `|M g|` of the free vertices (a cloth at rest starts
    // nearly converged there, and the f32 floor must not read as growth).
    let weight = if predict_gravity {
        let mut w2 = 0.0f64;
        for (m, w) in rest.masses.iter().zip(&ws.inv_diag) {
            if *w > 0.0 {
                w2 += (gravity * *m).as_dvec3().length_squared();
            }
        }
        w2.sqrt()
    } else {
        0.0
    };
    if ws.any_clamp {
        for i in 0..ws.delta.len() {
            let n = ws.clamp_n[i];
            if n != Vector::ZERO && ws.clamp_k[i] == Real::INFINITY {
                ws.delta[i] = clamp_delta(n, ws.clamp_c[i], ws.x_tilde[i], ws.delta[i]);
            }
        }
    }
    ws.delta_prev.clone_from(&ws.delta);
    let mut report = ImplicitReport::default();
    let rho = match chebyshev.map(|c| c.rho) {
        Some(SpectralRadius::Fixed(r)) => r,
        Some(SpectralRadius::Estimated { .. } | SpectralRadius::Adaptive { .. }) => rho_state.rho,
        None => 0.0,
    };
    report.rho = rho;
    let delay = chebyshev.map_or(u32::MAX, |c| c.delay);
    let mut omega: Real = 1.0;
    // Iterations since the last (re)start of the plain phase; Chebyshev index.
    let mut plain_run = 0u32;
    let mut cheb_k = 0u32;
    let mut last_r = f64::INFINITY;
    let mut delay_residuals: Vec<f64> = Vec::new();
    let mut reached: Option<(f64, u32)> = None;
    for it in 0..iterations {
        let accelerate = chebyshev.is_some() && plain_run >= delay;
        if accelerate {
            omega = chebyshev_omega(cheb_k, omega, rho);
            cheb_k += 1;
        } else {
            omega = 1.0;
        }
        let r = {
            spring_forces(ws);
            let Workspace {
                x_tilde,
                delta,
                delta_prev,
                delta_next,
                inv_diag,
                slot,
                spring_f,
                partials,
                clamp_n,
                clamp_c,
                clamp_k,
                any_clamp,
                ..
            } = &mut *ws;
            let (x_tilde, delta, delta_prev, inv_diag, slot, spring_f) = (
                &*x_tilde,
                &*delta,
                &*delta_prev,
                &*inv_diag,
                &*slot,
                &*spring_f,
            );
            let (clamp_n, clamp_c, clamp_k, any_clamp) =
                (&*clamp_n, &*clamp_c, &*clamp_k, *any_clamp);
            par::map_chunks(Grain::CHUNK, delta_next, CHUNK, partials, |first, out| {
                let mut r2 = 0.0f64;
                for (o, i) in out.iter_mut().zip(first..) {
                    let w = inv_diag[i];
                    if w <= 0.0 {
                        *o = delta[i];
                        continue;
                    }
                    let (g, _) = vertex_gradient(rest, slot, spring_f, delta, i, inv_h2, gravity);
                    let n = if any_clamp { clamp_n[i] } else { Vector::ZERO };
                    let hard = n != Vector::ZERO && clamp_k[i] == Real::INFINITY;
                    let (gr, y) = if n == Vector::ZERO {
                        (g, delta[i] - g * w)
                    } else if hard {
                        let gr = projected(g, n, clamp_c[i], x_tilde[i] + delta[i]);
                        (gr, delta[i] - g * w)
                    } else {
                        soft_clamp_step(g, n, clamp_c[i], clamp_k[i], x_tilde[i], delta[i], w)
                    };
                    r2 += gr.length_squared() as f64;
                    let mut next = if omega == 1.0 {
                        y
                    } else {
                        y * omega + delta_prev[i] * (1.0 - omega)
                    };
                    if hard {
                        next = clamp_delta(n, clamp_c[i], x_tilde[i], next);
                    }
                    *o = next;
                }
                r2
            })
            .sqrt()
        };
        if let Some(h) = history.as_deref_mut() {
            h.push(r);
        }
        if it == 0 {
            report.initial_residual = r.max(weight);
        }
        if reached.is_none() && it > 0 && r <= 1e-3 * report.initial_residual {
            reached = Some((r, it));
        }
        if !accelerate && report.restarts == 0 {
            delay_residuals.push(r);
        }
        // Restart: the residual of the iterate just evaluated grew while accelerating.
        if accelerate && cheb_k > 1 && r > last_r * RESTART_GROWTH {
            report.restarts += 1;
            plain_run = 0;
            cheb_k = 0;
        } else if !accelerate {
            plain_run += 1;
        }
        last_r = r;
        // Rotate: prev <- delta <- next.
        std::mem::swap(&mut ws.delta_prev, &mut ws.delta);
        std::mem::swap(&mut ws.delta, &mut ws.delta_next);
    }
    report.residual = residual(rest, ws, h, gravity);
    if let Some(h) = history {
        h.push(report.residual);
    }
    if iterations == 0 {
        report.initial_residual = report.residual.max(weight);
    }
    // Spectral-radius estimate from the plain phase's last residual ratio.
    if let Some(Chebyshev {
        rho: SpectralRadius::Estimated { max, .. },
        ..
    }) = chebyshev
    {
        if let [.., a, b] = delay_residuals[..] {
            if a > 0.0 && b > 0.0 {
                let measured = (b / a) as Real;
                let blended = 0.8 * rho_state.rho + 0.2 * measured;
                rho_state.rho = blended.clamp(0.5, max);
            }
        }
    }
    if let Some(Chebyshev {
        rho: SpectralRadius::Adaptive { max, .. },
        ..
    }) = chebyshev
    {
        // The mean reduction per iteration until the residual first reached 1e-3 of its
        // start (past that, f32 rounding rather than rho decides), or over the whole solve.
        let (r, n) = reached.unwrap_or((report.residual, iterations));
        if n > 0 && report.initial_residual > 0.0 && r > 0.0 {
            let factor = (r / report.initial_residual).powf(1.0 / n as f64);
            rho_state.adapt(factor, max);
        }
    }
    report
}

/// For a cloth that nothing holds (no pin, no clamp in this substep), sets the mass-weighted
/// mean of `ws.delta` over the free vertices to its exact value `h^2 g`: the springs' forces
/// sum to zero, so the objective's minimiser has exactly that mean, and what the iterations
/// left of it (the uniform mode, the slowest to converge when `4 k` dominates `m / h^2` on the
/// diagonal) is the only error in the cloth's momentum. Free flight is then exact.
pub(super) fn correct_free_momentum(
    rest: &ClothRest,
    ws: &mut Workspace,
    h: Real,
    gravity: Vector,
) {
    let (mut sum, mut mass) = (rapier3d::glamx::DVec3::ZERO, 0.0f64);
    for (i, d) in ws.delta.iter().enumerate() {
        if ws.inv_diag[i] > 0.0 {
            let m = rest.masses[i] as f64;
            sum += d.as_dvec3() * m;
            mass += m;
        }
    }
    if mass <= 0.0 {
        return;
    }
    let shift = (gravity * (h * h)).as_dvec3() - sum / mass;
    let shift = shift.as_vec3();
    for (i, d) in ws.delta.iter_mut().enumerate() {
        if ws.inv_diag[i] > 0.0 {
            *d += shift;
        }
    }
}

/// The full gradient of the objective at vertex `i` (N), from the last force pass (after
/// [`solve_implicit`] or [`residual`]).
pub(super) fn gradient_at(
    rest: &ClothRest,
    ws: &Workspace,
    i: usize,
    h: Real,
    gravity: Vector,
) -> Vector {
    let inv_h2 = 1.0 / (h * h);
    vertex_gradient(rest, &ws.slot, &ws.spring_f, &ws.delta, i, inv_h2, gravity).0
}
