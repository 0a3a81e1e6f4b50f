//! The stateful [`ShallowWater`] effect: state, builder, the per-frame coupling with rapier.

use std::time::{Duration, Instant};

use rapier3d::dynamics::RigidBodyHandle;
use rapier3d::geometry::ColliderHandle;
use rapier3d::parry::bounding_volume::Aabb;
use rapier3d::parry::query::Ray;
use rapier3d::parry::shape::Shape;

use super::grid::{HeightGrid, Rect};
use super::kernels::{
    add_laplacian, conjugate_gradient, wave_step, zero_volume_bump, CgReport, CgScratch,
    MaskedLaplacian,
};
use super::params::ShallowWaterParameters;
use crate::collision::ColliderView;
use crate::error::{check_param, PliantError, Result};
use crate::math::{Pose, Real, Vector};
use crate::mesh::{FrameMesh, MeshKind};
use crate::world::{Diagnostics, Effect, Health, Measure, StepContext};

/// The time-varying part of a [`ShallowWater`]: the heights of this and the previous wave step.
///
/// Heights are metres of water above the pool floor, one per column in the grid's storage order
/// ([`HeightGrid::index`]). They are `f64` although pliant is otherwise `f32`: with the classic
/// damping 0.996, each rounding error of a wave step is carried on by the velocity term and
/// amplified about `1 / (1 - damping) = 250` times, and an `f32` state loses `1e-3` of its
/// volume over `10^4` wave steps (measured); in `f64` the loss is about `3e-14`.
#[derive(Clone, Debug, PartialEq)]
pub struct WaterState {
    /// Heights after the last wave step (m above the floor).
    pub heights: Vec<f64>,
    /// Heights one wave step earlier (m); `heights - previous` is the surface's motion per wave
    /// step.
    pub previous: Vec<f64>,
}

/// One collider's shadow on the grid: the height of its bottom and top above each column of
/// the rectangle under its bounding box.
struct Footprint {
    body: Option<RigidBodyHandle>,
    reactive: bool,
    rect: Rect,
    /// Bottom of the collider above each column (m above the floor; the mean over the samples
    /// that hit it at an edge column), `+inf` where nothing hit.
    low: Vec<f64>,
    /// Top of the collider above each column (m above the floor), `-inf` where nothing hit.
    top: Vec<f64>,
    /// Fraction of each column's cell under the collider (1 inside, the share of sub-rays that
    /// hit at an edge column, 0 outside).
    cover: Vec<f64>,
    /// The buoyancy quadrature: per column, its samples are `samples[start[l]..start[l + 1]]`.
    samples: Vec<Sample>,
    start: Vec<u32>,
    rays: usize,
}

/// One vertical line through a collider for the buoyancy quadrature: the centre of an inner
/// column (weight 1), or one of the `s x s` sub-rays of a column at the collider's edge
/// (weight `1 / s^2`).
#[derive(Clone, Copy)]
struct Sample {
    x: Real,
    z: Real,
    low: f64,
    top: f64,
    weight: f64,
}

/// A block of columns under one or more colliders whose (grown) footprints touch, solved as one
/// system.
#[derive(Default)]
struct Region {
    /// The members' rectangles grown by one column: every masked column's neighbours are inside.
    rect: Rect,
    members: Vec<usize>,
    reactive: bool,
    /// Lowest bottom (clamped to the floor), highest top, largest covered fraction, and
    /// whether any member covers the column, per column of `rect`.
    low: Vec<f64>,
    top: Vec<f64>,
    cover: Vec<f64>,
    hit: Vec<bool>,
    mask: MaskedLaplacian,
    b: Vec<f64>,
    x: Vec<f64>,
    cg: CgScratch,
    report: CgReport,
    /// The solution of the wave step before the last, for the extrapolated warm start.
    x_prev: Vec<f64>,
    level: MaskedLaplacian,
    level_report: CgReport,
}

/// A force on a body from one submerged column, before the drag's implicit factor.
struct ColumnForce {
    body: RigidBodyHandle,
    point: Vector,
    buoyancy: Vector,
    drag: Vector,
    volume: f64,
}

/// Reused buffers.
#[derive(Default)]
struct Scratch {
    next: Vec<f64>,
    candidates: Vec<ColliderHandle>,
    footprints: Vec<Footprint>,
    regions: Vec<Region>,
    last_rects: Vec<Rect>,
    /// Undiminished virtual heights of the last solve, per column: the warm start.
    warm: Vec<f64>,
    /// Surface level under the bodies, per column, solved at the start of the frame: what the
    /// mask and the buoyancy read, and the next frame's warm start.
    level: Vec<f64>,
    forces: Vec<ColumnForce>,
    pushes: Vec<(Vec<(usize, f64)>, f64)>,
}

/// What the last frame did, for [`ShallowWater::diagnostics`].
#[derive(Clone, Copy, Debug, Default)]
struct Stats {
    colliders: usize,
    ray_casts: usize,
    masked: usize,
    solves: usize,
    cg_iterations: u32,
    cg_max_iterations: u32,
    cg_residual: f64,
    cg_capped: usize,
    level_iterations: u32,
    level_residual: f64,
    submerged: usize,
    buoyancy: f64,
    sum: f64,
    max_height: f64,
    max_deviation: f64,
    /// Stage times (s): ray casts and regions, surface levels, forces, wave kernel, coupling
    /// solves and updates, summary.
    times: [f64; 6],
}

/// A shallow-water height field coupled two-way with rapier's rigid bodies (feature `water`;
/// methods.md section 5; theory and units in the [module docs](super)).
///
/// Everything happens in [`Effect::before_rigid`], once per frame, against the poses rapier
/// left at the end of the last frame:
///
/// 1. the colliders whose bounds reach the water are found by rapier's broad phase, and each is
///    cut by a vertical line through every column under it (parry ray casts from below and from
///    above, an exact clip for cuboids and balls; a miss means the column does not touch it),
///    with sub-rays at its edges;
/// 2. the surface level around and under them, by conjugate gradient, and the mask: the
///    columns where a body pierces the surface;
/// 3. buoyancy and drag from each submerged column, pushed as forces at the column points for
///    rapier's coming step ([`StepContext::add_force_at_point`]);
/// 4. `wave_steps` times: a wave step, then the virtual heights on the mask by conjugate
///    gradient, diminished by `gamma`, and the volume-preserving update of the heights.
///
/// A collider whose bounds do not reach the water costs one broad-phase miss and nothing else;
/// a scene with no body in the water runs the wave steps alone.
pub struct ShallowWater {
    grid: HeightGrid,
    rest_depth: Real,
    /// The knobs; may be changed between frames (validate with
    /// [`ShallowWaterParameters::validate`]; invalid values stop the effect at the next step).
    pub params: ShallowWaterParameters,
    state: WaterState,
    initial_sum: f64,
    dirty: bool,
    health: Health,
    frames: u64,
    stats: Stats,
    scratch: Scratch,
}

/// Builds a [`ShallowWater`].
#[derive(Clone, Debug)]
pub struct ShallowWaterBuilder {
    nx: usize,
    nz: usize,
    spacing: Real,
    origin: Vector,
    rest_depth: Real,
    params: ShallowWaterParameters,
}

impl ShallowWaterBuilder {
    /// World position of column `(0, 0)` on the pool floor. Default: the origin.
    pub fn origin(mut self, origin: Vector) -> Self {
        self.origin = origin;
        self
    }

    /// Depth of the still water (m above the floor). Default `1.0`.
    pub fn rest_depth(mut self, depth: Real) -> Self {
        self.rest_depth = depth;
        self
    }

    /// The knobs. Default [`ShallowWaterParameters::default`] (the classic exercise's).
    pub fn parameters(mut self, params: ShallowWaterParameters) -> Self {
        self.params = params;
        self
    }

    /// Validates and builds still water at the rest depth.
    ///
    /// # Errors
    /// [`PliantError::BadParameter`] naming `nx`, `nz`, `spacing`, `rest_depth` or a parameter
    /// out of range; [`PliantError::NonFinite`] for a non-finite `origin`.
    pub fn build(self) -> Result<ShallowWater> {
        let grid = HeightGrid::new(self.nx, self.nz, self.spacing, self.origin)?;
        check_param("rest_depth", self.rest_depth, "finite and >= 0", |d| {
            d >= 0.0
        })?;
        self.params.validate()?;
        let n = grid.len();
        let h0 = self.rest_depth as f64;
        let state = WaterState {
            heights: vec![h0; n],
            previous: vec![h0; n],
        };
        let scratch = Scratch {
            next: vec![h0; n],
            warm: vec![0.0; n],
            level: vec![h0; n],
            ..Default::default()
        };
        let mut water = ShallowWater {
            grid,
            rest_depth: self.rest_depth,
            params: self.params,
            state,
            initial_sum: h0 * n as f64,
            dirty: false,
            health: Health::Active,
            frames: 0,
            stats: Stats::default(),
            scratch,
        };
        water.summarise();
        Ok(water)
    }
}

impl ShallowWater {
    /// Starts building a pool of `nx` by `nz` columns `spacing` metres apart.
    pub fn builder(nx: usize, nz: usize, spacing: Real) -> ShallowWaterBuilder {
        ShallowWaterBuilder {
            nx,
            nz,
            spacing,
            origin: Vector::ZERO,
            rest_depth: 1.0,
            params: ShallowWaterParameters::default(),
        }
    }

    /// The classic exercise's pool: 100 x 100 columns 0.1 m apart, x and z in `[-5, 4.9]`,
    /// water 1 m deep with its still surface at `y = 0` (floor at `y = -1`), classic parameters.
    pub fn classic_pool() -> ShallowWaterBuilder {
        Self::builder(100, 100, 0.1).origin(Vector::new(-5.0, -1.0, -5.0))
    }

    /// Where the columns stand.
    pub fn grid(&self) -> &HeightGrid {
        &self.grid
    }

    /// Depth of the still water (m).
    pub fn rest_depth(&self) -> Real {
        self.rest_depth
    }

    /// Heights of the last wave step (m above the floor), in [`HeightGrid::index`] order.
    pub fn heights(&self) -> &[f64] {
        &self.state.heights
    }

    /// The state (heights of the last two wave steps).
    pub fn state(&self) -> &WaterState {
        &self.state
    }

    /// The state, mutably and unvalidated (scripted surfaces, fault injection). A non-finite
    /// height stops the effect at the next step. Changing the volume here changes
    /// [`ShallowWater::volume`]; the drift measure stays relative to the built volume.
    pub fn state_mut(&mut self) -> &mut WaterState {
        self.dirty = true;
        &mut self.state
    }

    /// Height of column `(i, j)` above the floor (m).
    pub fn height(&self, i: usize, j: usize) -> Real {
        self.state.heights[self.grid.index(i, j)] as Real
    }

    /// Sum of all heights (m), in `f64`: what the wave step and the disturbances conserve.
    pub fn height_sum(&self) -> f64 {
        self.state.heights.iter().sum()
    }

    /// Water volume, `spacing^2 sum h` (m³).
    pub fn volume(&self) -> f64 {
        let dx = self.grid.spacing() as f64;
        self.height_sum() * dx * dx
    }

    /// World y of the water surface at world `(x, z)`, bilinear between the four surrounding
    /// columns; `None` outside the grid.
    pub fn surface_at(&self, x: Real, z: Real) -> Option<Real> {
        let g = &self.grid;
        let fx = (x - g.origin().x) / g.spacing();
        let fz = (z - g.origin().z) / g.spacing();
        let (mx, mz) = ((g.nx() - 1) as Real, (g.nz() - 1) as Real);
        if !(fx >= 0.0 && fz >= 0.0 && fx <= mx && fz <= mz) {
            return None;
        }
        let (i, j) = (
            (fx.floor() as usize).min(g.nx() - 2),
            (fz.floor() as usize).min(g.nz() - 2),
        );
        let (u, v) = ((fx - i as Real) as f64, (fz - j as Real) as f64);
        let h = |a, b| self.state.heights[g.index(a, b)];
        let y = (1.0 - v) * ((1.0 - u) * h(i, j) + u * h(i + 1, j))
            + v * ((1.0 - u) * h(i, j + 1) + u * h(i + 1, j + 1));
        Some(g.floor() + y as Real)
    }

    /// Drops water on the surface at world `(x, z)`: the surface is raised by up to `height`
    /// metres (a raised cosine within `radius`) and lowered by the same volume on the ring out to
    /// `2 radius` (see [`zero_volume_bump`](super::kernels::zero_volume_bump)), at rest, so it
    /// falls and sends out rings of waves. Negative `height` presses the surface down instead.
    /// Volume-preserving: the sum of heights is unchanged up to `f64` rounding. Takes effect
    /// now.
    ///
    /// # Errors
    /// [`PliantError::BadParameter`] naming `radius` (not positive, or no column within it, or it
    /// covers the whole pool) or `height` (not finite); [`PliantError::NonFinite`] for the
    /// centre.
    pub fn drop_water(&mut self, x: Real, z: Real, radius: Real, height: Real) -> Result<()> {
        let bump = self.bump(x, z, radius, height)?;
        let h = height as f64;
        for (k, v) in bump {
            self.state.heights[k] += h * v;
            self.state.previous[k] += h * v;
        }
        self.dirty = true;
        Ok(())
    }

    /// Pushes the surface at world `(x, z)`: it gets a vertical velocity of up to `speed` m/s
    /// (positive up) within `radius`, and the opposite volume rate on the ring out to
    /// `2 radius`. Volume-preserving. Applied at the start of the next step (it needs the wave
    /// step's duration), or the first one that runs wave steps.
    ///
    /// # Errors
    /// As [`ShallowWater::drop_water`], naming `speed` for a non-finite speed.
    pub fn push_water(&mut self, x: Real, z: Real, radius: Real, speed: Real) -> Result<()> {
        check_param("speed", speed, "finite", |_| true)?;
        let bump = self.bump(x, z, radius, 1.0)?;
        self.scratch.pushes.push((bump, speed as f64));
        Ok(())
    }

    fn bump(&self, x: Real, z: Real, radius: Real, height: Real) -> Result<Vec<(usize, f64)>> {
        if !(x.is_finite() && z.is_finite()) {
            return Err(PliantError::NonFinite {
                what: "disturbance centre",
                index: 0,
            });
        }
        check_param("height", height, "finite", |_| true)?;
        check_param("radius", radius, "finite and > 0", |r| r > 0.0)?;
        zero_volume_bump(&self.grid, x, z, radius).ok_or(PliantError::BadParameter {
            name: "radius",
            value: radius,
            expected: "a disk that holds a column of the grid and leaves columns outside it",
        })
    }

    /// The water surface as a triangle mesh in world coordinates: one vertex per column at
    /// its surface height, two triangles per grid cell, counter-clockwise seen from above.
    pub fn surface_mesh(&self) -> FrameMesh {
        let g = &self.grid;
        let positions = (0..g.len())
            .map(|k| {
                let (i, j) = g.cell(k);
                g.point(i, j, self.state.heights[k] as Real)
            })
            .collect();
        let mut triangles = Vec::with_capacity(2 * (g.nx() - 1) * (g.nz() - 1));
        for j in 0..g.nz() - 1 {
            for i in 0..g.nx() - 1 {
                let v = |a: usize, b: usize| g.index(a, b) as u32;
                triangles.push([v(i, j), v(i, j + 1), v(i + 1, j)]);
                triangles.push([v(i + 1, j), v(i, j + 1), v(i + 1, j + 1)]);
            }
        }
        FrameMesh::new("water", positions, triangles, WATER_COLOR, MeshKind::Water)
    }

    /// Health: active, or stopped after a non-finite state.
    pub fn health(&self) -> &Health {
        &self.health
    }

    /// Frames stepped.
    pub fn frames(&self) -> u64 {
        self.frames
    }

    fn stop(&mut self, reason: &str) {
        self.health = Health::Stopped {
            reason: reason.to_string(),
            step: self.frames,
        };
    }

    /// Sum, extremes and finiteness of the heights, in one pass. Returns `false` if a height is
    /// not finite.
    fn summarise(&mut self) -> bool {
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
        let mut finite = total.is_finite();
        if self.dirty {
            // Edited by hand: the previous heights may hold anything.
            finite &= self.state.previous.iter().all(|v| v.is_finite());
        }
        self.stats.sum = total;
        self.stats.max_height = max_h;
        self.stats.max_deviation = (max_h - h0).max(h0 - min_h);
        self.dirty = false;
        finite
    }

    /// Step 1: the colliders reaching the water and their footprints.
    fn find_footprints(&mut self, view: &ColliderView<'_>) {
        let g = self.grid;
        let s = &mut self.scratch;
        s.footprints.clear();
        let top = self.stats.max_height;
        let floor = g.floor();
        let far = g.point(g.nx() - 1, g.nz() - 1, 0.0);
        // Touching the floor from below is not touching the water.
        let bottom = floor + 1.0e-3;
        let surface = floor + top as Real;
        if surface.partial_cmp(&bottom) != Some(std::cmp::Ordering::Greater) {
            return;
        }
        let aabb = Aabb::new(
            Vector::new(g.origin().x, bottom, g.origin().z),
            Vector::new(far.x, surface, far.z),
        );
        view.candidates(&aabb, self.params.groups, &mut s.candidates);
        let heights = &self.state.heights;
        let samples = self.params.footprint_samples;
        let cast = |&h: &ColliderHandle| footprint(view, &g, heights, h, samples);
        #[cfg(feature = "parallel")]
        let found: Vec<Option<Footprint>> = {
            use rayon::prelude::*;
            s.candidates.par_iter().map(cast).collect()
        };
        #[cfg(not(feature = "parallel"))]
        let found: Vec<Option<Footprint>> = s.candidates.iter().map(cast).collect();
        self.stats.ray_casts = 0;
        for f in found.into_iter().flatten() {
            self.stats.ray_casts += f.rays;
            s.footprints.push(f);
        }
        self.stats.colliders = s.footprints.len();
    }

    /// Groups footprints whose rectangles (grown by one column) touch into regions.
    fn build_regions(&mut self) {
        let g = self.grid;
        let s = &mut self.scratch;
        let mut groups: Vec<(Rect, Vec<usize>)> = Vec::new();
        for (f, fp) in s.footprints.iter().enumerate() {
            let mut rect = fp.rect.grown(1, &g);
            let mut members = vec![f];
            while let Some(pos) = groups.iter().position(|(r, _)| r.overlaps(&rect)) {
                let (r, m) = groups.remove(pos);
                rect = rect.union(&r);
                members.extend(m);
            }
            groups.push((rect, members));
        }
        s.regions.clear();
        for (rect, mut members) in groups {
            members.sort_unstable();
            let n = rect.len();
            let mut region = Region {
                rect,
                reactive: members.iter().any(|&m| s.footprints[m].reactive),
                low: vec![f64::INFINITY; n],
                top: vec![f64::NEG_INFINITY; n],
                cover: vec![0.0; n],
                hit: vec![false; n],
                ..Default::default()
            };
            for &m in &members {
                let fp = &s.footprints[m];
                for (l, (i, j)) in fp.rect.cells().enumerate() {
                    if fp.cover[l] > 0.0 {
                        let r = rect.local(i, j);
                        region.low[r] = region.low[r].min(fp.low[l].max(0.0));
                        region.top[r] = region.top[r].max(fp.top[l]);
                        region.cover[r] = region.cover[r].max(fp.cover[l]);
                        region.hit[r] = true;
                    }
                }
            }
            region.members = members;
            s.regions.push(region);
        }
        // Warm starts of columns no region covers any more are stale: clear them.
        for old in std::mem::take(&mut s.last_rects) {
            for (i, j) in old.cells() {
                if !s.regions.iter().any(|r| r.rect.contains(i, j)) {
                    s.warm[g.index(i, j)] = 0.0;
                }
            }
        }
        s.last_rects = s.regions.iter().map(|r| r.rect).collect();
    }

    /// Step 4: the wave steps with the body-to-water coupling. Returns `false` if a solve
    /// produced a non-finite value (which is then not applied).
    fn wave_steps(&mut self) -> bool {
        let g = self.grid;
        let p = self.params;
        let (rate, damping) = (p.rate as f64, p.damping as f64);
        let scale = rate * p.gamma as f64;
        let (tol, cap) = (p.cg.tolerance as f64, p.cg.max_iterations);
        let s = &mut self.scratch;
        let couple = p.gamma > 0.0 && p.wave_steps > 0 && !s.regions.is_empty();
        if couple {
            for r in &mut s.regions {
                r.prepare_mask(&g, &s.level, &s.warm);
            }
        }
        let st = &mut self.stats;
        st.masked = s.regions.iter().map(|r| r.mask.len()).sum();
        let state = &mut self.state;
        let (mut kernel, mut coupling) = (Duration::ZERO, Duration::ZERO);
        for _ in 0..p.wave_steps {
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
                let solve = |r: &mut Region| r.solve_virtual_heights(next, rate, tol, cap);
                for_each_region(&mut s.regions, solve);
                for r in s.regions.iter().filter(|r| !r.mask.is_empty()) {
                    if !r.x.iter().all(|v| v.is_finite()) {
                        return false;
                    }
                    st.solves += 1;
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
        st.times[3] = kernel.as_secs_f64();
        st.times[4] = coupling.as_secs_f64();
        true
    }

    /// Step 2: the surface level under the bodies of every region, from the heights at the start of
    /// the frame: the mask and the buoyancy read it. Returns `false` if a solve produced a
    /// non-finite value (which is then not kept).
    fn solve_levels(&mut self) -> bool {
        let g = self.grid;
        let (tol, cap) = (
            self.params.cg.tolerance as f64,
            self.params.cg.max_iterations,
        );
        let s = &mut self.scratch;
        let h = &self.state.heights;
        let level = &s.level;
        let h0 = self.rest_depth as f64;
        let solve = |r: &mut Region| r.solve_level(&g, h, level, h0, tol, cap);
        for_each_region(&mut s.regions, solve);
        for r in &s.regions {
            if !r.x.iter().all(|v| v.is_finite()) {
                return false;
            }
            for (k, &c) in r.level.cells.iter().enumerate() {
                s.level[c] = r.x[k];
            }
            self.stats.level_iterations += r.level_report.iterations;
            self.stats.level_residual = self.stats.level_residual.max(r.level_report.residual);
        }
        true
    }

    /// Step 3: buoyancy and drag on the dynamic bodies, from the surface at the start of the
    /// frame.
    fn push_forces(&mut self, ctx: &mut StepContext<'_>) {
        let g = self.grid;
        let p = self.params;
        let rho = p.density as f64;
        let gy = (-ctx.gravity.y).max(0.0) as f64;
        let dx = g.spacing() as f64;
        let area = dx * dx;
        let (kv, kh) = (p.drag.vertical as f64, p.drag.horizontal as f64);
        let s = &mut self.scratch;
        let h = &self.state.heights;
        s.forces.clear();
        let mut submerged = 0;
        for region in s.regions.iter().filter(|r| r.reactive) {
            let rect = region.rect;
            // The surface: the solved level under bodies, the heights elsewhere.
            let surface = |i: usize, j: usize| -> f64 {
                let k = g.index(i, j);
                if rect.contains(i, j) && region.hit[rect.local(i, j)] {
                    s.level[k]
                } else {
                    h[k]
                }
            };
            let slope = |i: usize, j: usize, along_x: bool| -> f64 {
                let (n, c) = if along_x { (g.nx(), i) } else { (g.nz(), j) };
                let at = |c2: usize| {
                    if along_x {
                        surface(c2, j)
                    } else {
                        surface(i, c2)
                    }
                };
                let (a, b) = (c.saturating_sub(1), (c + 1).min(n - 1));
                (at(b) - at(a)) / ((b - a) as f64 * dx)
            };
            for &m in &region.members {
                let fp = &s.footprints[m];
                let Some(body) = fp.body.filter(|_| fp.reactive) else {
                    continue;
                };
                for (l, (i, j)) in fp.rect.cells().enumerate() {
                    let column = &fp.samples[fp.start[l] as usize..fp.start[l + 1] as usize];
                    if column.is_empty() {
                        continue;
                    }
                    let level = surface(i, j);
                    // The column's submerged volume and the centroid of its samples' wet parts.
                    let (mut volume, mut centroid) = (0.0f64, [0.0f64; 3]);
                    for q in column {
                        let low = q.low.max(0.0);
                        let depth = level.min(q.top) - low;
                        if depth > 0.0 {
                            let v = depth * q.weight * area;
                            volume += v;
                            centroid[0] += v * q.x as f64;
                            centroid[1] += v * (low + 0.5 * depth);
                            centroid[2] += v * q.z as f64;
                        }
                    }
                    if volume <= 0.0 || volume.is_nan() {
                        continue;
                    }
                    submerged += 1;
                    let point = Vector::new(
                        (centroid[0] / volume) as Real,
                        g.floor() + (centroid[1] / volume) as Real,
                        (centroid[2] / volume) as Real,
                    );
                    let (sx, sz) = (slope(i, j, true), slope(i, j, false));
                    let lift = rho * gy * volume;
                    // The samples' velocities are affine in their positions, so the drag of the
                    // column is the drag at the centroid.
                    let v = ctx.body_velocity_at(Some(body), point);
                    let buoyancy =
                        Vector::new((-lift * sx) as Real, lift as Real, (-lift * sz) as Real);
                    let drag = Vector::new(
                        (-rho * volume * kh * v.x as f64) as Real,
                        (-rho * volume * kv * v.y as f64) as Real,
                        (-rho * volume * kh * v.z as f64) as Real,
                    );
                    s.forces.push(ColumnForce {
                        body,
                        point,
                        buoyancy,
                        drag,
                        volume,
                    });
                }
            }
        }
        self.stats.submerged = submerged;
        // The drag's implicit factor, per body: 1 / (1 + dt c), with c an upper bound of the
        // rate at which the drag slows the body (linear and angular).
        let k = rho * kv.max(kh);
        let mut factors: Vec<(RigidBodyHandle, f64)> = Vec::new();
        let bodies = ctx.colliders.bodies();
        let mut start = 0;
        while start < s.forces.len() {
            let body = s.forces[start].body;
            if factors.iter().all(|&(b, _)| b != body) {
                let Some(rb) = bodies.get(body) else {
                    start += 1;
                    continue;
                };
                let mp = rb.mass_properties();
                let com = mp.world_com;
                let (mut lin, mut ang) = (0.0, 0.0);
                for f in s.forces[start..].iter().filter(|f| f.body == body) {
                    lin += k * f.volume;
                    ang += k * f.volume * (f.point - com).length_squared() as f64;
                }
                let inv_m = mp.effective_inv_mass.max_element() as f64;
                let i = &mp.effective_world_inv_inertia;
                let inv_i = (i.m11.abs() + i.m12.abs() + i.m13.abs())
                    .max(i.m12.abs() + i.m22.abs() + i.m23.abs())
                    .max(i.m13.abs() + i.m23.abs() + i.m33.abs())
                    as f64;
                let rate = lin * inv_m + ang * inv_i;
                factors.push((body, 1.0 / (1.0 + ctx.dt as f64 * rate)));
            }
            start += 1;
        }
        let mut lift = 0.0;
        for f in &s.forces {
            let factor = factors
                .iter()
                .find(|(b, _)| *b == f.body)
                .map_or(1.0, |&(_, s)| s);
            lift += f.buoyancy.y as f64;
            ctx.add_force_at_point(f.body, f.buoyancy + f.drag * factor as Real, f.point);
        }
        self.stats.buoyancy = lift;
    }
}

/// Where a vertical line enters and leaves a collider: one clip in the shape's frame for
/// cuboids and balls, two parry ray casts (from below and from above) for every other shape.
enum VerticalLine<'a> {
    Cuboid {
        /// The line `(x, below, z) + t Y` is `pose^-1 (x, below, z) + t dir` in the cuboid's
        /// frame. (It starts below the cuboid: parry's `Aabb::clip_line_parameters` drops
        /// intersections at negative parameters.)
        pose: &'a Pose,
        dir: Vector,
        bounds: Aabb,
        below: Real,
    },
    Ball {
        centre: Vector,
        radius: Real,
    },
    Shape {
        shape: &'a dyn Shape,
        pose: &'a Pose,
        below: Real,
        above: Real,
    },
}

impl<'a> VerticalLine<'a> {
    /// For `shape` at `pose`, whose bounds lie between heights `below` and `above` (world y).
    fn new(shape: &'a dyn Shape, pose: &'a Pose, below: Real, above: Real) -> Self {
        if let Some(c) = shape.as_cuboid() {
            return VerticalLine::Cuboid {
                pose,
                dir: pose.rotation.inverse() * Vector::Y,
                bounds: Aabb::new(-c.half_extents, c.half_extents),
                below,
            };
        }
        if let Some(b) = shape.as_ball() {
            return VerticalLine::Ball {
                centre: pose.translation,
                radius: b.radius,
            };
        }
        VerticalLine::Shape {
            shape,
            pose,
            below,
            above,
        }
    }

    /// World heights `(bottom, top)` of the line at `(x, z)` through the shape, or `None` if
    /// it misses.
    fn cut(&self, x: Real, z: Real) -> Option<(Real, Real)> {
        match *self {
            VerticalLine::Cuboid {
                pose,
                dir,
                bounds,
                below,
            } => {
                let o = pose.inverse_transform_point(Vector::new(x, below, z));
                let (t0, t1) = bounds.clip_line_parameters(o, dir)?;
                (t1 > t0).then_some((below + t0, below + t1))
            }
            VerticalLine::Ball { centre, radius } => {
                let d2 = (x - centre.x).powi(2) + (z - centre.z).powi(2);
                let r2 = radius * radius;
                (d2 < r2).then(|| {
                    let h = (r2 - d2).sqrt();
                    (centre.y - h, centre.y + h)
                })
            }
            VerticalLine::Shape {
                shape,
                pose,
                below,
                above,
            } => {
                let span = above - below;
                let up = Ray::new(Vector::new(x, below, z), Vector::Y);
                let t_up = shape.cast_ray(pose, &up, span, true)?;
                let down = Ray::new(Vector::new(x, above, z), -Vector::Y);
                let t_down = shape
                    .cast_ray(pose, &down, span, true)
                    .unwrap_or(span - t_up);
                Some((below + t_up, above - t_down))
            }
        }
    }
}

/// Casts the rays of one collider over the columns under its bounds: one per column for the
/// mask, and `samples x samples` sub-rays for the columns at its edge (where the 3 x 3
/// neighbourhood holds both hits and misses) for the buoyancy. `None` if it stands over no
/// column, its bottom is above the water there, or no ray hits it.
fn footprint(
    view: &ColliderView<'_>,
    g: &HeightGrid,
    heights: &[f64],
    handle: ColliderHandle,
    samples: u32,
) -> Option<Footprint> {
    let co = view.colliders().get(handle)?;
    let aabb = co.compute_aabb();
    // Every column whose cell (half a spacing around it) overlaps the bounds: the edge
    // columns' sub-rays reach into their cells.
    let half = 0.5 * g.spacing() * 1.001;
    let rect = g.columns_in(
        aabb.mins.x - half,
        aabb.maxs.x + half,
        aabb.mins.z - half,
        aabb.maxs.z + half,
    )?;
    let floor = g.floor();
    // Nothing to do if the water under the bounds is below the collider's bottom.
    let local_top = rect
        .cells()
        .map(|(i, j)| heights[g.index(i, j)])
        .fold(f64::MIN, f64::max);
    if aabb.mins.y as f64 >= floor as f64 + local_top {
        return None;
    }
    let margin = 0.01 * (aabb.maxs.y - aabb.mins.y).max(0.1);
    let below = aabb.mins.y - margin;
    let above = aabb.maxs.y + margin;
    let line = VerticalLine::new(co.shape(), co.position(), below, above);
    let mut rays = 0;
    // Bottom and top above the floor of the vertical line at (x, z), if it hits.
    let mut cast = |x: Real, z: Real| -> Option<(f64, f64)> {
        rays += 1;
        let (lo, hi) = line.cut(x, z)?;
        Some(((lo - floor) as f64, (hi - floor) as f64))
    };
    let n = rect.len();
    let mut low = vec![f64::INFINITY; n];
    let mut top = vec![f64::NEG_INFINITY; n];
    let mut hits = 0;
    for (l, (i, j)) in rect.cells().enumerate() {
        let (x, z) = g.column_xz(i, j);
        if let Some((lo, hi)) = cast(x, z) {
            low[l] = lo;
            top[l] = hi;
            hits += 1;
        }
    }
    if hits == 0 {
        return None;
    }
    let hit = |i: usize, j: usize| rect.contains(i, j) && low[rect.local(i, j)].is_finite();
    let s = samples.max(1) as usize;
    let dx = g.spacing();
    let mut quad = Vec::with_capacity(hits);
    let mut start = Vec::with_capacity(n + 1);
    for (l, (i, j)) in rect.cells().enumerate() {
        start.push(quad.len() as u32);
        let centre = low[l].is_finite();
        let mut edge = false;
        if s > 1 {
            'n: for dj in -1i64..=1 {
                for di in -1i64..=1 {
                    let (ni, nj) = (i as i64 + di, j as i64 + dj);
                    let other = ni >= 0 && nj >= 0 && hit(ni as usize, nj as usize);
                    if other != centre {
                        edge = true;
                        break 'n;
                    }
                }
            }
        }
        let (x, z) = g.column_xz(i, j);
        if edge {
            let w = 1.0 / (s * s) as f64;
            for b in 0..s {
                for a in 0..s {
                    let ox = ((a as Real + 0.5) / s as Real - 0.5) * dx;
                    let oz = ((b as Real + 0.5) / s as Real - 0.5) * dx;
                    if let Some((lo, hi)) = cast(x + ox, z + oz) {
                        quad.push(Sample {
                            x: x + ox,
                            z: z + oz,
                            low: lo,
                            top: hi,
                            weight: w,
                        });
                    }
                }
            }
        } else if centre {
            quad.push(Sample {
                x,
                z,
                low: low[l],
                top: top[l],
                weight: 1.0,
            });
        }
    }
    start.push(quad.len() as u32);
    // Per column, for the mask: the covered fraction of its cell, the mean bottom and the
    // highest top of the samples that hit (the centre ray alone inside the footprint).
    let mut cover = vec![0.0; n];
    for l in 0..n {
        let column = &quad[start[l] as usize..start[l + 1] as usize];
        if column.is_empty() {
            low[l] = f64::INFINITY;
            top[l] = f64::NEG_INFINITY;
            continue;
        }
        let phi: f64 = column.iter().map(|q| q.weight).sum();
        cover[l] = phi;
        low[l] = column.iter().map(|q| q.weight * q.low).sum::<f64>() / phi;
        top[l] = column
            .iter()
            .map(|q| q.top)
            .fold(f64::NEG_INFINITY, f64::max);
    }
    let body = co.parent();
    Some(Footprint {
        body,
        reactive: view.is_reactive(body),
        rect,
        low,
        top,
        cover,
        samples: quad,
        start,
        rays,
    })
}

impl Region {
    /// Builds the mask for this frame: the columns under a member whose bottom is below, and
    /// whose top above, the surface level around it (the body pierces the surface there).
    /// Decided from the geometry and the level at the start of the frame, not from the moving
    /// water, so a column does not flicker in and out of contact between wave steps. Starts
    /// the solution from the last one (`warm`).
    fn prepare_mask(&mut self, g: &HeightGrid, level: &[f64], warm: &[f64]) {
        let rect = self.rect;
        let (low, top, hit) = (&self.low, &self.top, &self.hit);
        self.mask.rebuild(g, &rect, |l| {
            let (i, j) = rect.cell(l);
            let k = g.index(i, j);
            hit[l] && low[l] < level[k] && top[l] > level[k]
        });
        let n = self.mask.len();
        self.b.resize(n, 0.0);
        self.x.resize(n, 0.0);
        for (k, &c) in self.mask.cells.iter().enumerate() {
            self.x[k] = warm[c];
        }
        self.x_prev.clear();
    }

    /// Solves for the virtual heights after a wave step, with the right-hand side
    /// `cover (new_h - low) / rate`: a column at the body's edge, partly covered, is pushed by
    /// its covered fraction, so the coupling changes smoothly as an edge crosses columns; where
    /// the water has fallen below the body's bottom it is negative and pulls the water back up.
    fn solve_virtual_heights(&mut self, next: &[f64], rate: f64, tol: f64, cap: u32) {
        let rect = self.rect;
        for (k, &c) in self.mask.cells.iter().enumerate() {
            let (i, j) = self.mask.coords[k];
            let l = rect.local(i as usize, j as usize);
            self.b[k] = self.cover[l] * (next[c] - self.low[l]) / rate;
        }
        // Warm start: the last frame's solution at the first wave step, then the linear
        // extrapolation of the last two (the solution drifts smoothly within a frame; about 30 %
        // fewer iterations than starting from the last one alone).
        if self.x_prev.len() == self.x.len() {
            for (x, prev) in self.x.iter_mut().zip(&mut self.x_prev) {
                let last = *x;
                *x = 2.0 * last - *prev;
                *prev = last;
            }
        } else {
            self.x_prev.clone_from(&self.x);
        }
        self.report = if self.mask.is_empty() {
            CgReport::default()
        } else {
            conjugate_gradient(&self.mask, &self.b, &mut self.x, tol, cap, &mut self.cg)
        };
    }

    /// The surface level over the columns any member stands over: the discrete harmonic
    /// extension of the surrounding heights (`L level = 0` there, `level = h` on the columns
    /// around), warm-started from the last frame's level. Solved for the deviation from the
    /// rest depth `h0`, `A (level - h0) = sum over the neighbours around (h - h0)`, so the
    /// tolerance is relative to the waves, not to the depth. Leaves the level in `self.x`.
    #[allow(clippy::too_many_arguments)]
    fn solve_level(
        &mut self,
        g: &HeightGrid,
        h: &[f64],
        level: &[f64],
        h0: f64,
        tol: f64,
        cap: u32,
    ) {
        let rect = self.rect;
        let hit = &self.hit;
        self.level.rebuild(g, &rect, |l| hit[l]);
        let n = self.level.len();
        self.b.resize(n, 0.0);
        self.x.resize(n, 0.0);
        let mut boundary = 0usize;
        for k in 0..n {
            let (i, j) = self.level.coords[k];
            let mut b = 0.0;
            for nb in g.neighbours(i as usize, j as usize).into_iter().flatten() {
                let (ni, nj) = g.cell(nb);
                if !(rect.contains(ni, nj) && hit[rect.local(ni, nj)]) {
                    b += h[nb] - h0;
                    boundary += 1;
                }
            }
            self.b[k] = b;
            self.x[k] = level[self.level.cells[k]] - h0;
        }
        if boundary == 0 {
            // The bodies cover the whole pool: no water around them to take the level from.
            let mean = self.level.cells.iter().map(|&c| h[c]).sum::<f64>() / n.max(1) as f64;
            self.x.fill(mean);
            self.level_report = CgReport::default();
            return;
        }
        self.level_report =
            conjugate_gradient(&self.level, &self.b, &mut self.x, tol, cap, &mut self.cg);
        for y in &mut self.x {
            *y += h0;
        }
    }
}

/// Runs `f` on every region: in parallel (feature `parallel`) when there are several and they
/// hold enough work to be worth a thread, serially otherwise. Each region is independent, so
/// the result is the same either way.
fn for_each_region(regions: &mut [Region], f: impl Fn(&mut Region) + Sync + Send) {
    #[cfg(feature = "parallel")]
    {
        let work: usize = regions.iter().map(|r| r.rect.len()).sum();
        if regions.len() > 1 && work >= PARALLEL_REGION_WORK {
            use rayon::prelude::*;
            regions.par_iter_mut().for_each(f);
            return;
        }
    }
    regions.iter_mut().for_each(f);
}

/// Columns (over all regions) from which the per-region solves go to rayon.
#[cfg(feature = "parallel")]
const PARALLEL_REGION_WORK: usize = 600;

/// Colour of the water surface in previews.
const WATER_COLOR: [u8; 3] = [60, 130, 200];

impl Effect for ShallowWater {
    fn name(&self) -> &'static str {
        "ShallowWater"
    }

    /// The water surface ([`ShallowWater::surface_mesh`]).
    fn frame_meshes(&self, out: &mut Vec<FrameMesh>) {
        out.push(self.surface_mesh());
    }

    fn before_rigid(&mut self, ctx: &mut StepContext<'_>) {
        if !self.health.is_active() {
            return;
        }
        if self.params.validate().is_err() {
            self.stop("a parameter was set out of range");
            return;
        }
        if self.dirty && !self.summarise() {
            self.stop("a height was set to a non-finite value");
            return;
        }
        let st = &mut self.stats;
        *st = Stats {
            sum: st.sum,
            max_height: st.max_height,
            max_deviation: st.max_deviation,
            ..Stats::default()
        };
        let steps = self.params.wave_steps;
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
        let t2 = Instant::now();
        if self.params.density > 0.0 {
            self.push_forces(ctx);
        }
        let t3 = Instant::now();
        if !self.wave_steps() {
            self.stop("a virtual-height solve turned non-finite");
            return;
        }
        let t4 = Instant::now();
        if !self.summarise() {
            self.stop("the heights turned non-finite");
            return;
        }
        let st = &mut self.stats;
        st.times[0] = (t1 - t0).as_secs_f64();
        st.times[1] = (t2 - t1).as_secs_f64();
        st.times[2] = (t3 - t2).as_secs_f64();
        // times[3] and [4] (wave kernel, coupling) are split inside `wave_steps`.
        st.times[5] = t4.elapsed().as_secs_f64();
        self.frames += 1;
    }

    fn diagnostics(&self) -> Diagnostics {
        let st = &self.stats;
        Diagnostics {
            health: self.health.clone(),
            contacts: st.submerged,
            measures: vec![
                Measure::new(
                    "volume",
                    st.sum * (self.grid.spacing() as f64).powi(2),
                    "m^3",
                ),
                Measure::new(
                    "relative_volume_change",
                    (st.sum - self.initial_sum) / self.initial_sum.max(f64::MIN_POSITIVE),
                    "",
                ),
                Measure::new("max_deviation", st.max_deviation, "m"),
                Measure::new("max_height", st.max_height, "m"),
                Measure::new("colliders_touching", st.colliders as f64, ""),
                Measure::new("lines_cast", st.ray_casts as f64, ""),
                Measure::new("masked_columns", st.masked as f64, ""),
                Measure::new("cg_solves", st.solves as f64, ""),
                Measure::new("cg_iterations", st.cg_iterations as f64, ""),
                Measure::new("cg_max_iterations", st.cg_max_iterations as f64, ""),
                Measure::new("cg_residual", st.cg_residual, ""),
                Measure::new("cg_capped", st.cg_capped as f64, ""),
                Measure::new("level_iterations", st.level_iterations as f64, ""),
                Measure::new("level_residual", st.level_residual, ""),
                Measure::new("submerged_columns", st.submerged as f64, ""),
                Measure::new("buoyancy", st.buoyancy, "N"),
                Measure::new("ms_bodies", 1e3 * st.times[0], "ms"),
                Measure::new("ms_levels", 1e3 * st.times[1], "ms"),
                Measure::new("ms_forces", 1e3 * st.times[2], "ms"),
                Measure::new("ms_wave_kernel", 1e3 * st.times[3], "ms"),
                Measure::new("ms_coupling", 1e3 * st.times[4], "ms"),
                Measure::new("ms_summary", 1e3 * st.times[5], "ms"),
            ],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rapier3d::parry::shape::{Ball, Cuboid};

    /// The one-clip fast paths for cuboids and balls agree with two parry ray casts.
    #[test]
    fn vertical_line_fast_paths_match_ray_casts() {
        let pose = Pose::from_parts(
            Vector::new(0.3, -0.2, 0.1),
            crate::math::Rotation::from_axis_angle(Vector::new(1.0, 2.0, -0.5).normalize(), 0.7),
        );
        let cuboid = Cuboid::new(Vector::new(0.5, 0.3, 0.4));
        let ball = Ball::new(0.45);
        for shape in [&cuboid as &dyn Shape, &ball as &dyn Shape] {
            let aabb = shape.compute_aabb(&pose);
            let (below, above) = (aabb.mins.y - 0.1, aabb.maxs.y + 0.1);
            let fast = VerticalLine::new(shape, &pose, below, above);
            let slow = VerticalLine::Shape {
                shape,
                pose: &pose,
                below,
                above,
            };
            assert!(!matches!(fast, VerticalLine::Shape { .. }));
            let (mut hits, mut n) = (0, 0);
            for a in 0..40 {
                for b in 0..40 {
                    let x =
                        aabb.mins.x - 0.05 + (aabb.maxs.x - aabb.mins.x + 0.1) * a as Real / 39.0;
                    let z =
                        aabb.mins.z - 0.05 + (aabb.maxs.z - aabb.mins.z + 0.1) * b as Real / 39.0;
                    n += 1;
                    match (fast.cut(x, z), slow.cut(x, z)) {
                        (Some(f), Some(s)) => {
                            hits += 1;
                            assert!(
                                (f.0 - s.0).abs() < 1e-4 && (f.1 - s.1).abs() < 1e-4,
                                "{f:?} {s:?}"
                            );
                        }
                        (None, None) => {}
                        // Grazing lines may differ at the very edge.
                        (f, s) => {
                            let thin = f.or(s).map(|(lo, hi)| hi - lo).unwrap();
                            assert!(thin < 0.02, "at ({x}, {z}): {f:?} vs {s:?}");
                        }
                    }
                }
            }
            assert!(hits > n / 4 && hits < n, "{hits} of {n}");
        }
    }
}
