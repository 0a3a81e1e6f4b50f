//! One frame of a [`ShallowWater`]: the step script, the wave steps with the body-to-water
//! coupling, and the summary of the heights.

use std::time::{Duration, Instant};

use super::kernels::{add_laplacian, wave_step};
use super::params::FrameWaves;
use super::region::{for_each_region, Region};
use super::{FrameCoupling, ShallowWater};
use crate::math::{Real, Vector};
use crate::world::StepContext;
use rapier3d::parry::bounding_volume::{Aabb, BoundingVolume};

impl ShallowWater {
    /// The frame (see [`ShallowWater`] for the stages), run from
    /// [`Effect::before_rigid`](crate::world::Effect::before_rigid).
    pub(super) fn step(&mut self, ctx: &mut StepContext<'_>) {
        if self.life.is_active() && ctx.dt > 0.0 {
            // A pliant body floating in it keeps the water awake; edits and pushes wake it.
            let floating = !self.scratch.immersed.footprints.is_empty();
            let stirred = floating || self.dirty || !self.scratch.pushes.is_empty();
            let bounds = self.sleep_bounds(ctx);
            let groups = self.params.groups;
            if self
                .sleep
                .stays_asleep(ctx, &self.params, bounds, groups, stirred)
            {
                return;
            }
        }
        if !self.life.begin(&mut self.state) {
            if self.dirty {
                // Stopped by a non-finite edit and rolled back: the summary follows.
                self.summarise();
            }
            return;
        }
        if let Err(e) = self.params.validate() {
            self.stop(format!("bad parameters: {e}"));
            return;
        }
        if self.dirty {
            // Edited by hand (finite: `begin` checked): the summary is stale.
            self.summarise();
        }
        self.report = self.report.next_frame();
        let waves = self.params.frame_waves(ctx.dt, self.grid.spacing());
        if waves.steps > crate::validate::MAX_WAVE_STEPS {
            self.stop(format!(
                "bad parameters: this frame (dt {} s, columns {} m apart) asks for more than \
                 MAX_WAVE_STEPS = {} wave steps (wave_speed {} m/s, push_rate {} /s, courant {})",
                ctx.dt,
                self.grid.spacing(),
                crate::validate::MAX_WAVE_STEPS,
                self.params.wave_speed,
                self.params.push_rate,
                self.params.courant
            ));
            return;
        }
        self.report.wave_steps = waves.steps;
        self.report.courant = waves.courant;
        let steps = waves.steps;
        if steps > 0 {
            let dt_w = ctx.dt as f64 / steps as f64;
            for (bump, speed) in self.scratch.pushes.drain(..) {
                for (k, v) in bump {
                    self.state.previous[k] -= v * speed * dt_w;
                }
            }
        }
        let t0 = Instant::now();
        self.find_footprints(&ctx.colliders);
        self.build_regions();
        let t1 = Instant::now();
        if !self.solve_levels() {
            self.stop("a surface-level solve turned non-finite");
            return;
        }
        self.wet_columns();
        let t2 = Instant::now();
        self.scratch.kicks.clear();
        if self.params.density > 0.0 {
            self.push_forces(ctx);
        }
        if self.params.frame_coupling == FrameCoupling::Predicted && waves.steps > 1 {
            self.predict_bottoms(ctx);
        }
        let t3 = Instant::now();
        if !self.wave_steps(waves, ctx.dt as f64) {
            self.stop("a virtual-height solve turned non-finite");
            return;
        }
        let t4 = Instant::now();
        if !self.summarise() {
            self.stop("the heights turned non-finite");
            return;
        }
        let times = &mut self.report.times;
        times.bodies = (t1 - t0).as_secs_f64();
        times.levels = (t2 - t1).as_secs_f64();
        times.forces = (t3 - t2).as_secs_f64();
        // The wave kernel's and the coupling's times are split inside `wave_steps`.
        times.summary = t4.elapsed().as_secs_f64();
        self.life.end();
        self.observe_sleep(ctx, steps);
    }

    /// The box in which a moving rapier body wakes the sleeping water: the pool from its floor
    /// to its highest column, grown by a frame of gravity's fall and 5 cm.
    fn sleep_bounds(&self, ctx: &StepContext<'_>) -> Option<Aabb> {
        let g = self.grid;
        let far = g.point(g.nx() - 1, g.nz() - 1, 0.0);
        let top = g.floor() + self.report.max_height as Real;
        let margin = ctx.gravity.length() * ctx.dt * ctx.dt + 0.05;
        let lo = Vector::new(g.origin().x, g.floor(), g.origin().z);
        let hi = Vector::new(far.x, top.max(g.floor()), far.z);
        Some(Aabb::new(lo, hi).loosened(margin))
    }

    /// End of an awake frame of `steps` wave steps: counts the still time (the fastest rise or
    /// fall of a column over the last wave step, and the bodies in the pool); falling asleep
    /// leaves the surface where it is, at rest.
    fn observe_sleep(&mut self, ctx: &mut StepContext<'_>, steps: u32) {
        if !self.params.sleep.enabled {
            return;
        }
        let rate = if steps > 0 && self.scratch.immersed.footprints.is_empty() {
            let dh = self
                .state
                .heights
                .iter()
                .zip(&self.state.previous)
                .map(|(h, p)| (h - p).abs())
                .fold(0.0, f64::max);
            (dh * steps as f64 / ctx.dt as f64) as Real
        } else if steps > 0 {
            Real::INFINITY // a pliant body floats in it
        } else {
            0.0
        };
        let bounds = self.sleep_bounds(ctx);
        let p = self.params;
        if self
            .sleep
            .observe(ctx, &p.sleep, &p, rate, bounds, p.groups)
        {
            self.state.previous.clone_from(&self.state.heights);
        }
    }

    /// Stops the water: the heights go back to the last finite ones, at rest, and the summary
    /// follows them.
    fn stop(&mut self, reason: impl Into<String>) {
        self.life.stop(&mut self.state, reason);
        self.summarise();
    }

    /// Sum, extremes and finiteness of the heights, in one pass. Returns `false` if a height is
    /// not finite.
    pub(super) fn summarise(&mut self) -> bool {
        let h0 = self.rest_depth as f64;
        let h = &self.state.heights;
        // Four lanes in a fixed order (so it vectorises and stays reproducible). A NaN or an
        // infinity anywhere makes the sum non-finite.
        let (mut sum, mut lo, mut hi) = ([0.0f64; 4], [f64::INFINITY; 4], [f64::NEG_INFINITY; 4]);
        let chunks = h.chunks_exact(4);
        let rest = chunks.remainder();
        for c in chunks {
            for l in 0..4 {
                sum[l] += c[l];
                lo[l] = lo[l].min(c[l]);
                hi[l] = hi[l].max(c[l]);
            }
        }
        for (l, &v) in rest.iter().enumerate() {
            sum[l] += v;
            lo[l] = lo[l].min(v);
            hi[l] = hi[l].max(v);
        }
        let total = (sum[0] + sum[1]) + (sum[2] + sum[3]);
        let min_h = lo.iter().copied().fold(f64::INFINITY, f64::min);
        let max_h = hi.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let r = &mut self.report;
        r.height_sum = total;
        r.volume = total * (self.grid.spacing() as f64).powi(2);
        r.relative_volume_change =
            (total - self.initial_sum) / self.initial_sum.max(f64::MIN_POSITIVE);
        r.max_height = max_h;
        r.max_deviation = (max_h - h0).max(h0 - min_h);
        self.dirty = false;
        total.is_finite()
    }

    /// Step 4: the wave steps with the body-to-water coupling. Returns `false` if a solve
    /// produced a non-finite value (which is then not applied).
    fn wave_steps(&mut self, waves: FrameWaves, dt: f64) -> bool {
        let g = self.grid;
        let p = self.params;
        let (rate, damping) = (waves.rate, waves.damping);
        let scale = rate * waves.gamma;
        let (tol, cap) = (p.cg.tolerance as f64, p.cg.max_iterations);
        let s = &mut self.scratch;
        let couple = waves.gamma > 0.0 && waves.steps > 0 && !s.regions.is_empty();
        if couple {
            for r in &mut s.regions {
                r.prepare_mask(&g, &s.level, &s.warm, &s.offset, &s.footprints);
            }
        }
        let st = &mut self.report;
        st.masked_columns = s.regions.iter().map(|r| r.mask.len()).sum();
        let state = &mut self.state;
        let (mut kernel, mut coupling) = (Duration::ZERO, Duration::ZERO);
        let dt_w = dt / waves.steps.max(1) as f64;
        for step in 0..waves.steps {
            // The bottoms this wave step starts with (`FrameCoupling::Predicted`; the frame's
            // start, and so the bottoms as found, at the first).
            let elapsed = step as f64 * dt_w;
            let t0 = Instant::now();
            wave_step(
                &g,
                &state.heights,
                &state.previous,
                &mut s.next,
                rate,
                damping,
            );
            let t1 = Instant::now();
            kernel += t1 - t0;
            if couple {
                let next = &s.next;
                let solve = |r: &mut Region| r.solve_virtual_heights(next, rate, elapsed, tol, cap);
                for_each_region(&mut s.regions, solve);
                for r in s.regions.iter().filter(|r| !r.mask.is_empty()) {
                    if !r.x.iter().all(|v| v.is_finite()) {
                        return false;
                    }
                    st.cg_solves += 1;
                    st.cg_iterations += r.report.iterations;
                    st.cg_max_iterations = st.cg_max_iterations.max(r.report.iterations);
                    st.cg_residual = st.cg_residual.max(r.report.residual);
                    st.cg_capped += (!r.report.converged) as usize;
                    add_laplacian(&g, &r.mask, &r.x, scale, &mut s.next);
                }
            }
            coupling += t1.elapsed();
            // old <- h <- new.
            std::mem::swap(&mut state.previous, &mut state.heights);
            std::mem::swap(&mut state.heights, &mut s.next);
        }
        if couple {
            for r in &s.regions {
                for (k, &c) in r.mask.cells.iter().enumerate() {
                    s.warm[c] = r.x[k];
                }
            }
        }
        if couple {
            self.correct_displacement(dt);
        }
        let st = &mut self.report;
        st.times.wave_kernel = kernel.as_secs_f64();
        st.times.coupling = coupling.as_secs_f64();
        true
    }
}
