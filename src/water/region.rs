//! Regions: the blocks of columns under colliders whose footprints touch, each one system for
//! the surface level under its bodies and for the virtual heights on its mask.

use super::footprint::Footprint;
use super::grid::{HeightGrid, Rect};
use super::kernels::{conjugate_gradient, CgReport, CgScratch, MaskedLaplacian};
use super::ShallowWater;
use crate::math::Real;
use crate::par::{self, Grain};
use crate::world::StepContext;

/// A block of columns under one or more colliders whose (grown) footprints touch, solved as one
/// system.
#[derive(Clone, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub(super) struct Region {
    /// The members' rectangles grown by one column: every masked column's neighbours are inside.
    pub(super) rect: Rect,
    pub(super) members: Vec<usize>,
    pub(super) reactive: bool,
    /// Lowest bottom (clamped to the floor), highest top, largest covered fraction, and
    /// whether any member covers the column, per column of `rect`.
    pub(super) low: Vec<f64>,
    pub(super) top: Vec<f64>,
    pub(super) cover: Vec<f64>,
    pub(super) hit: Vec<bool>,
    /// Vertical velocity of the lowest bottom over each column over the coming frame (m/s),
    /// [`ShallowWater::predict_bottoms`]; zero when the bottoms are held.
    pub(super) sink: Vec<f64>,
    pub(super) mask: MaskedLaplacian,
    pub(super) b: Vec<f64>,
    pub(super) x: Vec<f64>,
    pub(super) cg: CgScratch,
    pub(super) report: CgReport,
    /// The solution of the wave step before the last, for the extrapolated warm start.
    pub(super) x_prev: Vec<f64>,
    pub(super) level: MaskedLaplacian,
    pub(super) level_report: CgReport,
    /// The members' submerged volume over each mask column at the level, over the column's
    /// area (m): what the water under them must give up.
    pub(super) displaced: Vec<f64>,
    /// The displacement's integral correction, per mask column (m), see
    /// [`ShallowWater::correct_displacement`].
    pub(super) offset: Vec<f64>,
}

/// Rate of the displacement's integral correction (1/s; 0.02 per frame at 60 Hz): slow enough
/// that the water under a body settles without overshoot (the coupling itself relaxes by about
/// 3 % a frame at the classic `gamma`), fast enough to settle in a few seconds. A rate, not a
/// gain per frame, so the water under a body fills the same way at any frame rate.
const DISPLACEMENT_RATE: f64 = 1.2;

impl ShallowWater {
    /// Groups footprints whose rectangles (grown by one column) touch into regions.
    pub(super) fn build_regions(&mut self) {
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
                sink: vec![0.0; n],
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
                    s.offset[g.index(i, j)] = 0.0;
                }
            }
        }
        s.last_rects = s.regions.iter().map(|r| r.rect).collect();
    }

    /// Step 2: the surface level under the bodies of every region, from the heights at the start of
    /// the frame: the mask and the buoyancy read it. Returns `false` if a solve produced a
    /// non-finite value (which is then not kept).
    pub(super) fn solve_levels(&mut self) -> bool {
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
            self.report.level_iterations += r.level_report.iterations;
            self.report.level_residual = self.report.level_residual.max(r.level_report.residual);
        }
        true
    }
}

impl ShallowWater {
    /// After the frame's wave steps: the integral correction of the displacement. The
    /// coupling alone leaves the water under a body's edge columns above its bottom (at the
    /// classic `gamma`, the wave step brings back from the neighbours about as much as the
    /// virtual heights push out), so the pool rose by only about 73 % of the displaced volume.
    /// Each frame, every masked column's excess over its target `level - V / dx^2` (`V` the
    /// members' submerged volume over it) is added, times `DISPLACEMENT_RATE dt`, to the push; in the
    /// steady state the water under a floating body holds exactly its displaced volume. The
    /// correction conserves the water's volume like every push (it only changes `vh`).
    pub(super) fn correct_displacement(&mut self, dt: f64) {
        let gain = (DISPLACEMENT_RATE * dt).min(1.0);
        let g = self.grid;
        let s = &mut self.scratch;
        let h = &self.state.heights;
        for r in &s.regions {
            for (i, j) in r.rect.cells() {
                s.offset[g.index(i, j)] = 0.0;
            }
        }
        for r in &s.regions {
            for (k, &c) in r.mask.cells.iter().enumerate() {
                let depth = r.displaced[k];
                let target = s.level[c] - depth;
                // Bounded by four times the column's displaced depth: a transient (a body
                // thrown in) cannot wind it up.
                s.offset[c] =
                    (r.offset[k] + gain * (h[c] - target)).clamp(-4.0 * depth, 4.0 * depth);
            }
        }
    }
}

impl ShallowWater {
    /// [`FrameCoupling::Predicted`](super::FrameCoupling::Predicted): the vertical velocity of
    /// each region column's lowest bottom over the coming frame, `region.sink`: the body's
    /// velocity at the column's centre and bottom, plus the change rapier's step gives a dynamic
    /// body from the water's forces and gravity (`scratch.kicks`; contacts and the user's own
    /// forces are not foreseen).
    pub(super) fn predict_bottoms(&mut self, ctx: &StepContext<'_>) {
        let g = self.grid;
        let s = &mut self.scratch;
        for r in &mut s.regions {
            let rect = r.rect;
            for &m in &r.members {
                let fp = &s.footprints[m];
                for (l, (i, j)) in fp.rect.cells().enumerate() {
                    let low = fp.low[l];
                    let q = rect.local(i, j);
                    if fp.cover[l] <= 0.0 || low <= 0.0 || low > r.low[q] {
                        continue;
                    }
                    let p = g.point(i, j, low as Real);
                    let mut v = ctx.body_velocity_at(fp.body, p).y;
                    if let Some(&(_, dv, dw, com)) = s.kicks.iter().find(|k| Some(k.0) == fp.body) {
                        v += dv.y + dw.cross(p - com).y;
                    }
                    r.sink[q] = v as f64;
                }
            }
        }
    }
}

impl Region {
    /// Builds the mask for this frame: the columns under a member whose bottom is below, and
    /// whose top above, the surface level around it (the body pierces the surface there).
    /// Decided from the geometry and the level at the start of the frame, not from the moving
    /// water, so a column does not flicker in and out of contact between wave steps. Starts
    /// the solution from the last one (`warm`).
    pub(super) fn prepare_mask(
        &mut self,
        g: &HeightGrid,
        level: &[f64],
        warm: &[f64],
        offset: &[f64],
        footprints: &[Footprint],
    ) {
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
        self.offset.resize(n, 0.0);
        self.displaced.clear();
        self.displaced.resize(n, 0.0);
        let dx2 = (g.spacing() as f64).powi(2);
        for (k, &c) in self.mask.cells.iter().enumerate() {
            self.x[k] = warm[c];
            self.offset[k] = offset[c];
            let (i, j) = self.mask.coords[k];
            let (i, j) = (i as usize, j as usize);
            for &m in &self.members {
                let fp = &footprints[m];
                if fp.rect.contains(i, j) {
                    self.displaced[k] += fp.wet[fp.rect.local(i, j)].0 / dx2;
                }
            }
        }
        self.x_prev.clear();
    }

    /// Solves for the virtual heights after a wave step, with the right-hand side
    /// `cover (new_h - low) / rate`, `low` moved by `sink elapsed`, `elapsed` (s) the time from
    /// the start of the frame to the start of this wave step: a column at the body's edge, partly covered, is pushed by
    /// its covered fraction, so the coupling changes smoothly as an edge crosses columns; where
    /// the water has fallen below the body's bottom it is negative and pulls the water back up.
    pub(super) fn solve_virtual_heights(
        &mut self,
        next: &[f64],
        rate: f64,
        elapsed: f64,
        tol: f64,
        cap: u32,
    ) {
        let rect = self.rect;
        for (k, &c) in self.mask.cells.iter().enumerate() {
            let (i, j) = self.mask.coords[k];
            let l = rect.local(i as usize, j as usize);
            let low = if elapsed > 0.0 {
                (self.low[l] + self.sink[l] * elapsed).max(0.0)
            } else {
                self.low[l]
            };
            self.b[k] = (self.cover[l] * (next[c] - low) + self.offset[k]) / rate;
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
pub(super) fn for_each_region(regions: &mut [Region], f: impl Fn(&mut Region) + Sync + Send) {
    let work: usize = regions.iter().map(|r| r.rect.len()).sum();
    par::for_each_weighted(Grain::REGIONS, regions, work, f);
}
