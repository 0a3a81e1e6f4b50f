//! One frame of a cloth: the substep loop of [`Cloth::step`] (pins, clamps, the solver, the
//! velocities, the reactions and the contacts), and the implicit and PBD substeps.

use std::time::Instant;

use rapier3d::dynamics::RigidBodyHandle;

use super::builder::PinTarget;
use super::contacts::share_injected_momentum;
use super::kernels::CLAMP_ACTIVE;
use super::params::{Chebyshev, ClothSolver, DiagonalHessian, StrainLimits};
use super::pbd;
use super::solve::{self, ImplicitReport};
use super::state::ClothReport;
use super::Cloth;
use crate::math::{Real, Vector};
use crate::world::{FrameSlice, Rollback, StepContext};

/// A solve whose residual ends this many times above its start has diverged.
const DIVERGED: f64 = 4.0;

/// Gauss–Seidel passes of [`ClothParameters::stretch_limit`](super::ClothParameters::stretch_limit)
/// per implicit substep.
pub(super) const STRAIN_PASSES: u32 = 4;

impl Cloth {
    /// The substeps of a frame of `dt` (s), by
    /// [`ClothParameters::frame_substeps`](super::ClothParameters::frame_substeps) with the
    /// mean mass of the free vertices.
    pub(super) fn frame_substeps(&self, dt: Real) -> u32 {
        let (mut sum, mut n) = (0.0f64, 0u32);
        if self.params.max_stiffness_ratio.is_some() {
            for (m, w) in self.rest.masses.iter().zip(&self.inv_mass) {
                if *w > 0.0 {
                    sum += *m as f64;
                    n += 1;
                }
            }
        }
        let mean = if n > 0 { (sum / n as f64) as Real } else { 0.0 };
        self.params.frame_substeps(dt, mean)
    }

    /// World position of pin `k`'s target now, or `None` for a body that no longer exists.
    pub(super) fn pin_target(&self, ctx: &StepContext<'_>, k: usize) -> Option<Vector> {
        match self.pins[k].target {
            PinTarget::Fixed(p) => Some(p),
            PinTarget::Body { body, local } => ctx
                .colliders
                .bodies()
                .get(body)
                .map(|b| b.position().transform_point(local)),
        }
    }

    /// Pin targets at the end of the frame; a removed body frees its pins.
    fn frame_pin_targets(&mut self, ctx: &StepContext<'_>) -> Vec<Vector> {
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
        pin_end
    }

    /// The pinned vertices of the substep that ends at the fraction `f` of the frame: their
    /// targets interpolated from the last frame's end to `pin_end`.
    fn pinned_for_substep(&self, pin_end: &[Vector], f: Real, h: Real) -> Vec<PinnedStep> {
        self.pins
            .iter()
            .enumerate()
            .map(|(k, pin)| {
                let i = pin.vertex as usize;
                let target = self.pin_last[k].lerp(pin_end[k], f);
                PinnedStep {
                    vertex: i,
                    target,
                    v_new: (target - self.state.positions[i]) / h,
                    v_old: self.state.velocities[i],
                    body: match pin.target {
                        PinTarget::Body { body, .. } => Some(body),
                        PinTarget::Fixed(_) => None,
                    },
                    pull: Vector::ZERO,
                }
            })
            .collect()
    }

    /// Advances one frame of `ctx.dt` (the body of
    /// [`Effect::after_rigid`](crate::Effect::after_rigid)); public so that tests and tools can
    /// step a cloth inside their own effect.
    ///
    /// A stopped cloth does not move. The cloth stops (back at the frame's start, at rest) when
    /// its state was set non-finite between steps, when [`Cloth::params`] fail
    /// [`ClothParameters::validate`](super::ClothParameters::validate) (the reason is "bad
    /// parameters: " and the error), when the implicit solve diverges, or when the state turns
    /// non-finite during the step.
    pub fn step(&mut self, ctx: &mut StepContext<'_>) {
        self.step_slice(ctx, FrameSlice::WHOLE);
    }

    /// The substeps of `slice` of a frame (see [`FrameSlice`]): the first slice begins the
    /// frame (validation, pin targets, candidate colliders), the last ends it. A frame cut into
    /// more slices than [`ClothParameters::substeps`](super::ClothParameters::substeps) takes
    /// one substep per slice, so the cloth answers contacts with other effects within the
    /// frame.
    pub(super) fn step_slice(&mut self, ctx: &mut StepContext<'_>, slice: FrameSlice) {
        let start = Instant::now();
        if slice.is_first() {
            self.frame = None;
            if ctx.dt > 0.0 && self.life.is_active() && self.stays_asleep(ctx) {
                return;
            }
            if ctx.dt <= 0.0
                || !self
                    .life
                    .begin_checked(&mut self.state, self.params.validate())
            {
                return;
            }
            self.history.clear();
            let p = self.params;
            let substeps = p.substeps.max(slice.count).max(1);
            // Solver steps inside each contact substep, so that the total reaches what
            // `max_stiffness_ratio` asks for.
            let inner = self.frame_substeps(ctx.dt).div_ceil(substeps).max(1);
            let h = ctx.dt / (substeps * inner) as Real;
            let gravity = ctx.gravity * p.gravity_scale;
            let pin_end = self.frame_pin_targets(ctx);
            self.find_candidates(ctx, gravity);
            if p.stretch_limit.is_some() {
                let fixed: Vec<u32> = self
                    .pins
                    .iter()
                    .filter(|q| matches!(q.target, PinTarget::Fixed(_)))
                    .map(|q| q.vertex)
                    .collect();
                self.tethers.update(&self.rest, &self.inv_mass, &fixed);
            }
            let damp = 1.0 / (1.0 + h * p.linear_damping);
            if p.co_integrate {
                self.begin_co_integration(ctx, h);
            }
            self.frame = Some(ClothFrame {
                substeps,
                inner,
                sub: Substep { h, gravity, damp },
                pin_end,
                report: ClothReport::default(),
            });
        }
        let Some(mut frame) = self.frame.take() else {
            return; // stopped earlier in the frame
        };
        if !self.run_substeps(ctx, &mut frame, slice) {
            return; // stopped
        }
        if !slice.is_last() {
            frame.report.time += start.elapsed();
            self.frame = Some(frame);
        } else {
            if self.params.co_integrate {
                self.shadows.collect_ledger(ctx);
            }
            self.dissipate_at_carried(ctx, &frame.pin_end);
            if self.params.co_integrate {
                self.shadows.end_frame(ctx);
            }
            self.pin_last = frame.pin_end;
            let mut report = frame.report;
            (report.max_strain, report.mean_strain) = self.edge_strain();
            self.life.end();
            report.time += start.elapsed();
            self.report = report;
            self.observe_sleep(ctx);
        }
    }

    /// The substeps of `slice`; `false` if the cloth stopped.
    fn run_substeps(
        &mut self,
        ctx: &mut StepContext<'_>,
        frame: &mut ClothFrame,
        slice: FrameSlice,
    ) -> bool {
        let p = self.params;
        let (substeps, inner, sub) = (frame.substeps, frame.inner, frame.sub);
        let h = sub.h * inner as Real;
        let pin_end = &frame.pin_end;
        let report = &mut frame.report;
        let steps = substeps * inner;
        let mut shifts = std::mem::take(&mut self.shifts);
        for s in slice.range(substeps) {
            let lag = (substeps - 1 - s) as Real * h;
            if p.self_collision.is_some() {
                self.self_contact.begin(&self.state.positions);
            }
            for r in 0..inner {
                let k = s * inner + r;
                if p.co_integrate {
                    self.shadows.begin_substep_ledger(ctx, sub.h);
                }
                self.shadows.shifts(&mut shifts);
                let mut ctx = ctx.with_shifts(&shifts);
                if !self.solver_step(&mut ctx, report, pin_end, (k, steps), sub) {
                    return false;
                }
                // Co-integrated, the contacts follow every solver step (the bodies move
                // between them).
                // Co-integrated, the contacts follow every solver step: the bodies move between
                // them, and a light cloth's solver steps would otherwise carry it into a body
                // (a 10 kg box tore through the fabric trampoline).
                if p.co_integrate {
                    let lag = (steps - 1 - k) as Real * sub.h;
                    self.contacts(&mut ctx, report, sub.h, lag);
                }
            }
            if !p.co_integrate {
                self.contacts(ctx, report, h, lag);
            }
            // Self-collision once per contact substep, last (after the collider contacts), on
            // the substep's whole motion, so it ends free of self-intersections.
            if p.self_collision.is_some() {
                self.resolve_self_collision(h, &mut report.self_collision);
            }
        }
        self.shifts = shifts;
        true
    }

    /// The vertex and triangle contacts after a (sub)step of `h` (s) that ends `lag` (s)
    /// before rapier's end of frame.
    fn contacts(
        &mut self,
        ctx: &mut StepContext<'_>,
        report: &mut ClothReport,
        h: Real,
        lag: Real,
    ) {
        let stats = self.vertex_contacts(ctx, h, lag);
        report.contacts += stats.contacts;
        report.max_depth = report.max_depth.max(stats.max_depth);
        if self.params.triangle_contacts != super::TriangleContacts::Off {
            let tri = self.triangle_contacts(ctx, h, lag);
            report.triangle_contacts += tri.contacts;
            report.max_overlap = report.max_overlap.max(tri.max_overlap);
        }
    }

    /// One solver step `k` of the frame's `steps` (of `sub.h` each): clamps, the solve, the
    /// velocities, the pins' and clamps' reactions; `false` if the cloth stopped.
    fn solver_step(
        &mut self,
        ctx: &mut StepContext<'_>,
        report: &mut ClothReport,
        pin_end: &[Vector],
        (k, steps): (u32, u32),
        sub: Substep,
    ) -> bool {
        let p = self.params;
        let (h, gravity) = (sub.h, sub.gravity);
        {
            let s = k;
            let substeps = steps;
            let f = (s + 1) as Real / substeps as Real;
            self.x_start.clone_from(&self.state.positions);
            let mut pinned_v = self.pinned_for_substep(pin_end, f, h);
            let lag = (substeps - 1 - s) as Real * h;
            self.find_clamps(ctx, lag, h);
            match p.solver {
                ClothSolver::Implicit {
                    iterations,
                    chebyshev,
                    hessian,
                } => {
                    let r =
                        self.implicit_substep(sub, &mut pinned_v, iterations, chebyshev, hessian);
                    report.fallbacks += r.fallback as u32;
                    if r.residual > DIVERGED * r.initial_residual {
                        self.life
                            .stop(&mut self.state, "the implicit solve diverged");
                        return false;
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
                    // The clamped dynamic bodies' masses and velocities (with what this
                    // frame queued so far), for the balanced clamp impulses' bound.
                    let bodies: Vec<(RigidBodyHandle, Real, Vector)> = if p.pbd_balanced {
                        let mut out: Vec<(RigidBodyHandle, Real, Vector)> = Vec::new();
                        for c in self.clamps.iter().filter(|c| c.reactive) {
                            let Some(b) = c.body else { continue };
                            if out.iter().any(|o| o.0 == b) {
                                continue;
                            }
                            let Some(rb) = ctx.colliders.bodies().get(b) else {
                                continue;
                            };
                            let com = rb.mass_properties().world_com;
                            out.push((b, rb.mass(), ctx.body_velocity_at(Some(b), com)));
                        }
                        out
                    } else {
                        Vec::new()
                    };
                    report.pbd_correction = self.pbd_substep(
                        sub,
                        &mut pinned_v,
                        (iterations, alpha, strain_limits),
                        &bodies,
                    );
                }
            }
            // PBD in flight (no pin, no clamp): the momentum of the predicted velocities, which
            // the cloth's own constraints must not change (see `exact_free_flight`).
            let pbd_free = matches!(p.solver, ClothSolver::Pbd { .. })
                && p.exact_free_flight
                && pinned_v.is_empty()
                && self.clamps.is_empty();
            let predicted = pbd_free.then(|| self.free_momentum());
            // Velocities from the positions; pinned vertices move with their targets.
            if p.max_stiffness_ratio.is_some() {
                self.displacement_velocities(h);
            } else {
                for ((v, x), x0) in self
                    .state
                    .velocities
                    .iter_mut()
                    .zip(&self.state.positions)
                    .zip(&self.x_start)
                {
                    *v = (*x - *x0) / h;
                }
            }
            if let Some(predicted) = predicted {
                self.restore_free_momentum(predicted);
            }
            if let ClothSolver::Pbd { .. } = p.solver {
                pbd::damp_springs(
                    &self.rest,
                    &self.inv_mass,
                    &self.state.positions,
                    &mut self.state.velocities,
                    p.spring_damping,
                    h,
                );
            }
            if !self.state.is_finite() {
                self.life
                    .stop(&mut self.state, "state turned non-finite during a step");
                return false;
            }
            self.pin_reactions(ctx, h, gravity, &pinned_v, lag);
            report.contacts += self.clamp_reactions(ctx, lag);
        }
        true
    }

    /// Starts co-integrating the frame's bodies (solver steps of `h`, s): the bodies supported
    /// in stage 1 and every other dynamic body among the candidates get a shadow.
    fn begin_co_integration(&mut self, ctx: &StepContext<'_>, h: Real) {
        self.shadows.begin_frame(ctx, h);
        let view = ctx.colliders;
        for &c in &self.candidates {
            let Some(body) = view.colliders().get(c).and_then(|co| co.parent()) else {
                continue;
            };
            if view.is_reactive(Some(body)) {
                self.shadows.ensure(body, &view.bodies()[body]);
            }
        }
    }

    /// The free vertices' linear momentum (kg m/s, summed in f64) and mass (kg).
    fn free_momentum(&self) -> (rapier3d::glamx::DVec3, f64) {
        let (mut p, mut mass) = (rapier3d::glamx::DVec3::ZERO, 0.0f64);
        for ((v, &w), &m) in self
            .state
            .velocities
            .iter()
            .zip(&self.inv_mass)
            .zip(&self.rest.masses)
        {
            if w > 0.0 {
                p += v.as_dvec3() * m as f64;
                mass += m as f64;
            }
        }
        (p, mass)
    }

    /// PBD in flight: shifts the free vertices' velocities uniformly so that their momentum is
    /// `predicted` again (the constraints' corrections carry none; each position update rounds
    /// in f32, and over `h` that rounding becomes momentum: without this, 2.4e-4 of the ball's
    /// in the coupling suite's co-integrated PBD collision, 3.8e-7 with it).
    fn restore_free_momentum(&mut self, (predicted, mass): (rapier3d::glamx::DVec3, f64)) {
        let (now, _) = self.free_momentum();
        if mass <= 0.0 {
            return;
        }
        let shift = ((predicted - now) / mass).as_vec3();
        for (v, &w) in self.state.velocities.iter_mut().zip(&self.inv_mass) {
            if w > 0.0 {
                *v += shift;
            }
        }
    }

    /// The velocities after a solver step of `h`, from the step's displacement beyond the
    /// prediction rather than from the difference of two positions: the free vertices' `v`
    /// (the predicted velocity, which the prediction `x~ = x0 + h v` used) plus the correction
    /// over `h` (implicit: `delta / h`; PBD: `(x - x~) / h`), so that f32 rounding of a
    /// position far from the origin does not enter the velocity (at 50 m and 1/420 s it gave
    /// 10 % of `g`). Pinned vertices move with their targets.
    fn displacement_velocities(&mut self, h: Real) {
        let implicit = matches!(self.params.solver, ClothSolver::Implicit { .. });
        let inv_h = 1.0 / h;
        for i in 0..self.state.velocities.len() {
            let (x, x0) = (self.state.positions[i], self.x_start[i]);
            let v = &mut self.state.velocities[i];
            if self.inv_mass[i] <= 0.0 {
                *v = (x - x0) / h;
            } else if implicit {
                *v += self.ws.delta[i] * inv_h;
            } else {
                *v += (x - (x0 + *v * h)) * inv_h;
            }
        }
    }

    fn implicit_substep(
        &mut self,
        sub: Substep,
        pinned: &mut [PinnedStep],
        iterations: u32,
        chebyshev: Option<Chebyshev>,
        hessian: DiagonalHessian,
    ) -> ImplicitReport {
        let Substep { h, gravity, damp } = sub;
        for (i, (xt, (x, v))) in self
            .ws
            .x_tilde
            .iter_mut()
            .zip(
                self.state
                    .positions
                    .iter()
                    .zip(self.state.velocities.iter_mut()),
            )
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
        let mut r = self.solve_from_tilde(h, gravity, iterations, chebyshev, hessian);
        // The classic diagonal under-estimates the Hessian of strongly stretched springs
        // (each then stiff in every direction, 6k at an interior vertex against 4k), and the
        // Jacobi iteration grows. Solve this substep again with the degree form, which always
        // contracts (the next substep starts with the classic one again).
        if r.residual > DIVERGED * r.initial_residual && hessian == DiagonalHessian::Classic {
            let restarts = r.restarts;
            r = self.solve_from_tilde(h, gravity, iterations, chebyshev, DiagonalHessian::Degree);
            r.restarts += restarts;
            r.fallback = true;
        }
        if self.params.exact_free_flight && pinned.is_empty() && self.clamps.is_empty() {
            solve::correct_free_momentum(&self.rest, &mut self.ws, h, gravity);
        }
        if let Some(stretch) = self.params.stretch_limit {
            let anchors = fixed_targets(pinned);
            self.tethers.apply(
                &anchors,
                stretch,
                Some(&self.ws.x_tilde),
                &mut self.ws.delta,
            );
            super::limit::limit_strain(
                &self.rest,
                &mut self.ws,
                &self.inv_mass,
                stretch,
                None,
                STRAIN_PASSES,
                h,
            );
        }
        for ((x, xt), d) in self
            .state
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
            } else if c.normal.dot(x) - self.ws.clamp_c[i] <= CLAMP_ACTIVE {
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

    /// One implicit solve of a substep from the prediction in `ws.x_tilde`, with the diagonal
    /// `hessian`: the solver's set-up (packing, diagonal, spring damping), then the iterations.
    fn solve_from_tilde(
        &mut self,
        h: Real,
        gravity: Vector,
        iterations: u32,
        chebyshev: Option<Chebyshev>,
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
        solve::prepare_tilde(&mut self.ws);
        solve::prepare_damping(
            &self.rest,
            &mut self.ws,
            &self.x_start,
            p.spring_damping,
            h,
            hessian,
        );
        let history = p.record_residuals.then_some(&mut self.history);
        solve::solve_implicit(
            &self.rest,
            &mut self.ws,
            h,
            gravity,
            iterations,
            chebyshev,
            &mut self.rho_state,
            history,
            p.predict_gravity,
        )
    }

    fn pbd_substep(
        &mut self,
        sub: Substep,
        pinned: &mut [PinnedStep],
        (iterations, alpha, limits): (u32, Real, StrainLimits),
        bodies: &[(RigidBodyHandle, Real, Vector)],
    ) -> f64 {
        let Substep { h, gravity, damp } = sub;
        for (i, (x, v)) in self
            .state
            .positions
            .iter_mut()
            .zip(self.state.velocities.iter_mut())
            .enumerate()
        {
            if self.inv_mass[i] > 0.0 {
                *v = (*v + gravity * h) * damp;
                *x += *v * h;
            }
        }
        for pin in pinned.iter() {
            self.state.positions[pin.vertex] = pin.target;
        }
        if self.ws.any_clamp {
            self.ws.clamp_push.fill(0.0);
        }
        let held = pinned.iter().any(|p| p.body.is_some());
        let balanced = self.params.pbd_balanced;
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
            free_momentum(&self.state.positions, &self.inv_mass, &self.rest.masses)
        } else {
            rapier3d::glamx::DVec3::ZERO
        };
        let mut correction = 0.0;
        for _ in 0..iterations {
            // What the pins' edges deliver to the free neighbours in this iteration.
            for pin in pinned.iter_mut().filter(|_| held) {
                pin.pull -= pbd::pbd_pin_impulse(
                    &self.rest,
                    &self.inv_mass,
                    &self.state.positions,
                    pin.vertex,
                    alpha,
                    limits,
                    balanced,
                ) / h;
            }
            correction = pbd::pbd_iteration(
                &self.rest,
                &self.inv_mass,
                &self.state.positions,
                &mut self.pbd_next,
                &mut self.ws,
                alpha,
                limits,
                balanced,
            );
            std::mem::swap(&mut self.state.positions, &mut self.pbd_next);
        }
        if let Some(stretch) = self.params.stretch_limit {
            let anchors = fixed_targets(pinned);
            self.tethers
                .apply(&anchors, stretch, None, &mut self.state.positions);
        }
        for c in &mut self.clamps {
            let m = self.rest.masses[c.vertex];
            c.impulse = c.normal * (m * self.ws.clamp_push[c.vertex] / h);
        }
        // Balanced: the clamps' impulses on a dynamic body are the sum of their pushes over the
        // iterations, which grows with the iteration count (the springs pull a clamped vertex
        // back each iteration). Bound them, per body, by what stops the body's approach to the
        // clamped vertices and carries its weight for the substep (an inelastic contact):
        // without the bound a 1 kg ball rolling across the coupling suite's PBD trampoline was
        // thrown off at 81 m/s.
        for &(body, mass, v_body) in bodies {
            let mine = |c: &super::contacts::Clamp| c.reactive && c.body == Some(body);
            let (mut total, mut v_cloth, mut n) = (Vector::ZERO, Vector::ZERO, 0.0);
            for c in self.clamps.iter().filter(|c| mine(c)) {
                total += c.impulse;
                v_cloth += (self.state.positions[c.vertex] - self.x_start[c.vertex]) / h;
                n += 1.0;
            }
            let size = total.length();
            if size <= 0.0 || n == 0.0 {
                continue;
            }
            let dir = total / size;
            let approach = (v_body - v_cloth / n).dot(dir).max(0.0);
            let bound = mass * (approach + gravity.dot(dir).max(0.0) * h);
            if size > bound {
                let scale = bound / size;
                for c in self.clamps.iter_mut().filter(|c| mine(c)) {
                    c.impulse *= scale;
                }
            }
        }
        if held || self.clamps.iter().any(|c| c.reactive) {
            let end = free_momentum(&self.state.positions, &self.inv_mass, &self.rest.masses);
            share_injected_momentum(pinned, &mut self.clamps, (end - predicted) / h as f64);
        }
        correction
    }
}

/// The targets of the fixed pins of a substep, in pin order (the order of the tethers' key).
fn fixed_targets(pinned: &[PinnedStep]) -> Vec<Vector> {
    pinned
        .iter()
        .filter(|p| p.body.is_none())
        .map(|p| p.target)
        .collect()
}

/// What the substeps of a frame share: the substep `h` (s), the scaled gravity (m/s²) and the
/// velocity damping factor `1 / (1 + h c)`.
#[derive(Clone, Copy)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
struct Substep {
    h: Real,
    gravity: Vector,
    damp: Real,
}

/// What a frame's first slice leaves for the others (see [`Cloth::step_slice`]).
#[derive(Clone)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub(super) struct ClothFrame {
    substeps: u32,
    /// Solver steps per substep ([`ClothParameters::max_stiffness_ratio`](super::ClothParameters::max_stiffness_ratio)).
    inner: u32,
    sub: Substep,
    /// The pinned vertices' targets at the end of the frame.
    pin_end: Vec<Vector>,
    report: ClothReport,
}

/// A pinned vertex during one substep.
pub(super) struct PinnedStep {
    pub(super) vertex: usize,
    pub(super) target: Vector,
    pub(super) v_new: Vector,
    pub(super) v_old: Vector,
    pub(super) body: Option<RigidBodyHandle>,
    /// Impulse (N s) the cloth's springs exert on the vertex over the substep.
    pub(super) pull: Vector,
}
