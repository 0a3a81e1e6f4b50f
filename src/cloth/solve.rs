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
    chebyshev_omega, inertial_gradient, pbd_edge_target, spring_gradient, strain_limit_target,
};
use super::params::{Chebyshev, DiagonalHessian, SpectralRadius, StrainLimits};
use super::rest::ClothRest;
use crate::math::{Real, Vector};
use crate::par::{self, Grain};
use rapier3d::glamx::{DVec3, Vec3A, Vec4};

/// Vertices per parallel task and per partial sum. Fixed, so sums do not depend on threads.
pub(super) const CHUNK: usize = 256;

/// Residual growth (ratio to the previous iteration's) above which Chebyshev restarts.
pub(super) const RESTART_GROWTH: f64 = 1.0;

/// One incidence slot, packed for the gather: the spring, and `+1` or `-1` for the end.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct Slot {
    pub spring: u32,
    pub sign: Real,
}

/// One spring, packed for the force pass.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct SpringData {
    pub a: u32,
    pub b: u32,
    pub rest: Real,
    pub k: Real,
}

/// Scratch buffers of the solvers, reused across steps.
#[derive(Default, Clone)]
pub(super) struct Workspace {
    pub x_tilde: Vec<Vector>,
    pub delta: Vec<Vector>,
    pub delta_prev: Vec<Vector>,
    pub delta_next: Vec<Vector>,
    pub inv_diag: Vec<Real>,
    /// Each incidence slot's spring and sign, packed for the gather.
    pub slot: Vec<Slot>,
    /// Each spring's ends, rest length and stiffness.
    pub spring: Vec<SpringData>,
    /// The `(k, k_bend)` that `slot` and `spring` were packed for.
    pub packed_for: Option<(Real, Real)>,
    /// Each spring's `x~_a - x~_b` for the substep (m).
    pub spring_dt: Vec<Vector>,
    /// Each spring's gradient with respect to its `a` end at the current `delta` (N), in
    /// 16-byte SIMD vectors for the gather.
    pub spring_f: Vec<Vec3A>,
    pub partials: Vec<f64>,
    /// Contact planes of clamped vertices: outward normal (zero = not clamped) and offset `c`,
    /// the constraint being `n . x >= c`.
    pub clamp_n: Vec<Vector>,
    pub clamp_c: Vec<Real>,
    /// A dynamic body's share of mass behind each clamp, over `h^2` (N/m): the clamp is then
    /// soft, the vertex pushing the body's share along; `INFINITY` for colliders that do not
    /// move in response (a hard clamp).
    pub clamp_k: Vec<Real>,
    /// PBD: the fraction of a clamp violation the vertex takes, `M / (m + M)` (1 for hard).
    pub clamp_share: Vec<Real>,
    /// Whether any vertex is clamped this substep.
    pub any_clamp: bool,
    /// PBD: normal push (m) the clamps gave each vertex, summed over the iterations.
    pub clamp_push: Vec<Real>,
    /// Spring damping: `c / h` (N/m, 0 = off), per-vertex `x~ - x_start`, per-spring direction.
    pub damping_c: Real,
    pub u: Vec<Vector>,
    pub d_hat: Vec<Vector>,
}

impl Workspace {
    pub fn resize(&mut self, n: usize, slots: usize) {
        for v in [
            &mut self.x_tilde,
            &mut self.delta,
            &mut self.delta_prev,
            &mut self.delta_next,
        ] {
            v.resize(n, Vector::ZERO);
        }
        self.inv_diag.resize(n, 0.0);
        self.slot.resize(slots, Slot::default());
        self.clamp_n.resize(n, Vector::ZERO);
        self.clamp_c.resize(n, 0.0);
        self.clamp_k.resize(n, Real::INFINITY);
        self.clamp_share.resize(n, 1.0);
        self.clamp_push.resize(n, 0.0);
    }

    /// Removes every clamp.
    pub fn clear_clamps(&mut self) {
        if self.any_clamp {
            self.clamp_n.fill(Vector::ZERO);
            self.any_clamp = false;
        }
    }
}

/// The state of an estimated or adaptive Chebyshev `rho`, kept across steps.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct RhoState {
    pub rho: Real,
    /// Adaptive: step in `ln(1 - rho)`, its direction, and the last mean reduction factor.
    pub step: Real,
    pub dir: Real,
    pub last_factor: Option<f64>,
}

impl RhoState {
    pub fn new(rho: Real) -> Self {
        Self {
            rho,
            step: 0.3,
            dir: -1.0,
            last_factor: None,
        }
    }

    /// One adaptive update from a solve's mean reduction factor per iteration.
    fn adapt(&mut self, factor: f64, max: Real) {
        if let Some(last) = self.last_factor {
            if factor > last {
                self.dir = -self.dir;
                self.step = (self.step * 0.5).max(0.05);
            } else {
                self.step = (self.step * 1.2).min(0.5);
            }
        }
        self.last_factor = Some(factor);
        let u = (1.0 - self.rho).ln() + self.dir * self.step;
        self.rho = (1.0 - u.exp()).clamp(0.5, max);
    }
}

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
        ..
    } = ws;
    let (delta, spring, spring_dt, u, d_hat, c) =
        (&*delta, &*spring, &*spring_dt, &*u, &*d_hat, *damping_c);
    par::map_chunks(Grain::CHUNK, spring_f, CHUNK, partials, |first, out| {
        if c > 0.0 {
            for (o, e) in out.iter_mut().zip(first..) {
                let sp = spring[e];
                let (a, b) = (sp.a as usize, sp.b as usize);
                let dd = delta[a] - delta[b];
                let mut f = spring_gradient(spring_dt[e] + dd, sp.rest, sp.k);
                let n = d_hat[e];
                f += n * (c * n.dot(u[a] - u[b] + dd));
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

/// Sets up spring damping `c` (N s/m) for a substep of `h` from `x_start` (call after
/// `ws.x_tilde` is filled); `c = 0` switches it off.
pub(super) fn prepare_damping(
    rest: &ClothRest,
    ws: &mut Workspace,
    x_start: &[Vector],
    c: Real,
    h: Real,
) {
    ws.damping_c = if c > 0.0 { c / h } else { 0.0 };
    if ws.damping_c == 0.0 {
        return;
    }
    ws.u.resize(x_start.len(), Vector::ZERO);
    for ((u, xt), x0) in ws.u.iter_mut().zip(&ws.x_tilde).zip(x_start) {
        *u = *xt - *x0;
    }
    // The damping adds at most `c/h` per spring to the diagonal.
    for (i, d) in ws.inv_diag.iter_mut().enumerate() {
        if *d > 0.0 {
            let extra = ws.damping_c * rest.slots(i).len() as Real;
            *d = 1.0 / (1.0 / *d + extra);
        }
    }
    ws.d_hat.clear();
    ws.d_hat.extend(
        ws.spring
            .iter()
            .map(|sp| (x_start[sp.a as usize] - x_start[sp.b as usize]).normalize_or_zero()),
    );
}

/// Projects displacement `d` of vertex `i` (implicit form, `x = x~ + d`) onto its clamp plane.
#[inline]
fn clamp_delta(n: Vector, c: Real, x_tilde: Vector, d: Vector) -> Vector {
    let b = c - n.dot(x_tilde);
    let s = n.dot(d);
    if s < b {
        d + n * (b - s)
    } else {
        d
    }
}

/// The gradient with its normal part removed where a clamp holds the vertex against it (the
/// part the contact balances).
#[inline]
fn projected(g: Vector, n: Vector, c: Real, x: Vector) -> Vector {
    if n != Vector::ZERO && n.dot(x) - c <= CLAMP_ACTIVE {
        let gn = g.dot(n);
        if gn > 0.0 {
            return g - n * gn;
        }
    }
    g
}

/// One Jacobi step of a vertex softly clamped against a dynamic body: below its plane
/// (`s = n . x - c < 0`) the vertex carries the body's share of mass `k h^2` along `n`, an
/// inertial term `k s` in the gradient and `k` in the diagonal. Returns the gradient (for the
/// residual) and the new displacement.
#[inline]
fn soft_clamp_step(
    g: Vector,
    n: Vector,
    c: Real,
    k: Real,
    x_tilde: Vector,
    d: Vector,
    w: Real,
) -> (Vector, Vector) {
    let s = n.dot(x_tilde + d) - c;
    let g = g + n * (k * s.min(0.0));
    let gn = g.dot(n);
    let gt = g - n * gn;
    let wn = if s < 0.0 || s - gn * w < 0.0 {
        1.0 / (1.0 / w + k)
    } else {
        w
    };
    (g, d - gt * w - n * (gn * wn))
}

/// The depth `min(n . x - c, 0)` (m) of a clamped vertex below its plane.
pub(super) fn clamp_depth(ws: &Workspace, i: usize) -> Real {
    (ws.clamp_n[i].dot(ws.x_tilde[i] + ws.delta[i]) - ws.clamp_c[i]).min(0.0)
}

/// A clamped vertex this close (m) to its plane counts as touching it.
pub(super) const CLAMP_ACTIVE: Real = 1.0e-5;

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
/// `ws.delta`. `history`, if given, receives the residual of every iterate (before each update,
/// then the final one).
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
) -> ImplicitReport {
    let inv_h2 = 1.0 / (h * h);
    ws.delta.fill(Vector::ZERO);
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
            report.initial_residual = r;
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
        report.initial_residual = report.residual;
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

/// One Jacobi PBD iteration over all free vertices, from `x` into `next`, projecting clamped
/// vertices onto their contact planes (and adding that push to `ws.clamp_push`); returns the
/// `f64` norm of the correction (m).
#[allow(clippy::too_many_arguments)]
pub(super) fn pbd_iteration(
    rest: &ClothRest,
    inv_mass: &[Real],
    x: &[Vector],
    next: &mut [Vector],
    ws: &mut Workspace,
    alpha: Real,
    limits: StrainLimits,
) -> f64 {
    let Workspace {
        partials,
        clamp_n,
        clamp_c,
        clamp_share,
        clamp_push,
        any_clamp,
        ..
    } = ws;
    let (clamp_n, clamp_c, clamp_share, any_clamp) =
        (&*clamp_n, &*clamp_c, &*clamp_share, *any_clamp);
    par::map_chunks2(
        Grain::CHUNK,
        next,
        clamp_push,
        CHUNK,
        partials,
        |first, out, push| {
            let mut c2 = 0.0f64;
            for ((o, p), i) in out.iter_mut().zip(push.iter_mut()).zip(first..) {
                let wi = inv_mass[i];
                let xi = x[i];
                if wi <= 0.0 {
                    *o = xi;
                    continue;
                }
                let mut sum = xi * alpha;
                let mut count = alpha;
                for s in rest.slots(i) {
                    let j = rest.inc_other[s] as usize;
                    let xj = x[j];
                    let len = (xi - xj).length();
                    let Some(target) =
                        strain_limit_target(len, rest.inc_rest[s], limits.compress, limits.stretch)
                    else {
                        continue;
                    };
                    sum += pbd_edge_target(xi, xj, wi, inv_mass[j], target);
                    count += 1.0;
                }
                let mut new = sum / count;
                if any_clamp {
                    let n = clamp_n[i];
                    if n != Vector::ZERO {
                        let s = n.dot(new);
                        if s < clamp_c[i] {
                            // The vertex takes its mass-weighted share of the correction; the rest
                            // is the body's, which rapier moves in the next frame.
                            let push = (clamp_c[i] - s) * clamp_share[i];
                            new += n * push;
                            *p += push;
                        }
                    }
                }
                c2 += (new - xi).as_dvec3().length_squared();
                *o = new;
            }
            c2
        },
    )
    .sqrt()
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

/// The impulse-times-`h` (kg m) that the edges of pinned vertex `p` give its free neighbours in
/// one Jacobi PBD iteration from `x`: each neighbour `j` moves by
/// `(t_pj - x_j) / (alpha + n_j)` because of that edge, `t_pj` the edge's target for `j` and
/// `n_j` the number of `j`'s active edges. Summed over the iterations and divided by `h`, it is
/// the momentum the pin injects into the cloth.
pub(super) fn pbd_pin_impulse(
    rest: &ClothRest,
    inv_mass: &[Real],
    x: &[Vector],
    p: usize,
    alpha: Real,
    limits: StrainLimits,
) -> Vector {
    let mut total = Vector::ZERO;
    for s in rest.slots(p) {
        let j = rest.inc_other[s] as usize;
        let wj = inv_mass[j];
        if wj <= 0.0 {
            continue;
        }
        let xj = x[j];
        let Some(target) = strain_limit_target(
            (xj - x[p]).length(),
            rest.inc_rest[s],
            limits.compress,
            limits.stretch,
        ) else {
            continue;
        };
        let mut count = alpha;
        for t in rest.slots(j) {
            let o = rest.inc_other[t] as usize;
            let len = (xj - x[o]).length();
            if strain_limit_target(len, rest.inc_rest[t], limits.compress, limits.stretch).is_some()
            {
                count += 1.0;
            }
        }
        let moved = (pbd_edge_target(xj, x[p], wj, inv_mass[p], target) - xj) / count;
        total += moved / wj;
    }
    total
}

/// The implicit-Euler objective `F(x)` (J) in `f64` at positions `x`, for one substep `h` from
/// the prediction `x_tilde`, over the free vertices (`inv_mass > 0`) and all springs.
#[allow(clippy::too_many_arguments)]
pub fn objective64(
    rest: &ClothRest,
    k: f64,
    k_bend: f64,
    x: &[DVec3],
    x_tilde: &[DVec3],
    inv_mass: &[Real],
    h: f64,
    gravity: DVec3,
) -> f64 {
    let mut f = 0.0;
    for i in 0..x.len() {
        if inv_mass[i] > 0.0 {
            let m = rest.masses[i] as f64;
            f += 0.5 * m / (h * h) * (x[i] - x_tilde[i]).length_squared() - m * gravity.dot(x[i]);
        }
    }
    for s in &rest.springs {
        let kk = if s.kind == super::SpringKind::Bend {
            k_bend
        } else {
            k
        };
        let l = (x[s.a as usize] - x[s.b as usize]).length();
        let e = l - s.rest_length as f64;
        f += 0.5 * kk * e * e;
    }
    f
}

/// The gradient of [`objective64`] (N); zero at pinned vertices.
#[allow(clippy::too_many_arguments)]
pub fn gradient64(
    rest: &ClothRest,
    k: f64,
    k_bend: f64,
    x: &[DVec3],
    x_tilde: &[DVec3],
    inv_mass: &[Real],
    h: f64,
    gravity: DVec3,
) -> Vec<DVec3> {
    let mut g: Vec<DVec3> = (0..x.len())
        .map(|i| {
            let m = rest.masses[i] as f64;
            (x[i] - x_tilde[i]) * (m / (h * h)) - gravity * m
        })
        .collect();
    for s in &rest.springs {
        let kk = if s.kind == super::SpringKind::Bend {
            k_bend
        } else {
            k
        };
        let d = x[s.a as usize] - x[s.b as usize];
        let l = d.length();
        if l > 0.0 {
            let gs = d * (kk * (1.0 - s.rest_length as f64 / l));
            g[s.a as usize] += gs;
            g[s.b as usize] -= gs;
        }
    }
    for (gi, &w) in g.iter_mut().zip(inv_mass) {
        if w <= 0.0 {
            *gi = DVec3::ZERO;
        }
    }
    g
}

/// Minimises [`objective64`] from `x_tilde` to a relative gradient norm of `tolerance` by
/// Newton's method in `f64`: conjugate gradients on the spring Hessian with each spring's
/// transverse term clamped at zero (positive definite), and a backtracking line search on `F`.
/// The reference the accuracy report and the tests compare the `f32` solvers with; not meant
/// for simulation (it costs hundreds of gathers).
#[allow(clippy::too_many_arguments)]
pub fn reference_solve(
    rest: &ClothRest,
    k: f64,
    k_bend: f64,
    x_tilde: &[DVec3],
    inv_mass: &[Real],
    h: f64,
    gravity: DVec3,
    tolerance: f64,
) -> Vec<DVec3> {
    let n = x_tilde.len();
    let mut x = x_tilde.to_vec();
    let free = |i: usize| inv_mass[i] > 0.0;
    let dot = |a: &[DVec3], b: &[DVec3]| a.iter().zip(b).map(|(a, b)| a.dot(*b)).sum::<f64>();
    let g0 = gradient64(rest, k, k_bend, &x, x_tilde, inv_mass, h, gravity);
    let g0n = dot(&g0, &g0).sqrt();
    for _newton in 0..200 {
        let g = gradient64(rest, k, k_bend, &x, x_tilde, inv_mass, h, gravity);
        let gn = dot(&g, &g).sqrt();
        if gn <= tolerance * g0n || gn == 0.0 {
            break;
        }
        // Hessian-vector product.
        let hess = |v: &[DVec3], out: &mut Vec<DVec3>| {
            out.clear();
            out.extend((0..n).map(|i| v[i] * (rest.masses[i] as f64 / (h * h))));
            for s in &rest.springs {
                let kk = if s.kind == super::SpringKind::Bend {
                    k_bend
                } else {
                    k
                };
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
        let f0 = objective64(rest, k, k_bend, &x, x_tilde, inv_mass, h, gravity);
        let slope = dot(&g, &p);
        let mut step = 1.0;
        let mut trial = x.clone();
        loop {
            for i in 0..n {
                trial[i] = x[i] + p[i] * step;
            }
            let f = objective64(rest, k, k_bend, &trial, x_tilde, inv_mass, h, gravity);
            if f <= f0 + 1e-4 * step * slope || step < 1e-8 {
                break;
            }
            step *= 0.5;
        }
        x = trial;
    }
    x
}
