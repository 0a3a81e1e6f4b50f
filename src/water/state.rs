//! The [`ShallowWater`] effect's state: the heights ([`WaterState`], what a stop rolls back),
//! the accessors and disturbances, and the [`Effect`] impl.

use rapier3d::dynamics::RigidBodyHandle;
use rapier3d::geometry::ColliderHandle;

use super::footprint::Footprint;
use super::forces::{BodyBuoyancy, ColumnForce};
use super::grid::{HeightGrid, Rect};
use super::kernels::zero_volume_bump;
use super::params::ShallowWaterParameters;
use super::region::Region;
use super::report::WaterReport;
use crate::error::{check_param, PliantError, Result};
use crate::math::{Real, Vector};
use crate::mesh::{FrameMesh, MeshKind};
use crate::world::SleepState;
use crate::world::{
    Diagnostics, Effect, Health, Lifecycle, PublishedSurface, Rollback, StepContext,
};

/// The time-varying part of a [`ShallowWater`]: the heights of this and the previous wave step.
///
/// Heights are metres of water above the pool floor, one per column in the grid's storage order
/// ([`HeightGrid::index`]). They are `f64` although pliant is otherwise `f32`: with the classic
/// damping 0.996, each rounding error of a wave step is carried on by the velocity term and
/// amplified about `1 / (1 - damping) = 250` times, and an `f32` state loses `1e-3` of its
/// volume over `10^4` wave steps (measured); in `f64` the loss is about `3e-14`.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct WaterState {
    /// Heights after the last wave step (m above the floor).
    pub heights: Vec<f64>,
    /// Heights one wave step earlier (m); `heights - previous` is the surface's motion per wave
    /// step.
    pub previous: Vec<f64>,
}

impl Rollback for WaterState {
    fn is_finite(&self) -> bool {
        all_finite(&self.heights) && all_finite(&self.previous)
    }

    fn copy_into(&self, out: &mut Self) {
        out.heights.clone_from(&self.heights);
        out.previous.clone_from(&self.previous);
    }

    /// The surface at rest where it stands: the previous heights equal to the current ones.
    fn come_to_rest(&mut self) {
        self.previous.copy_from_slice(&self.heights);
    }
}

/// Whether every value is finite, in one pass without an early exit (`0 x` is `0` for a
/// finite `x` and NaN otherwise; four lanes so it vectorises).
fn all_finite(v: &[f64]) -> bool {
    let mut acc = [0.0f64; 4];
    let chunks = v.chunks_exact(4);
    let rest = chunks.remainder();
    for c in chunks {
        for l in 0..4 {
            acc[l] += c[l] * 0.0;
        }
    }
    rest.iter().all(|x| x.is_finite()) && acc.iter().all(|&a| a == 0.0)
}

/// Reused buffers.
#[derive(Clone, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub(super) struct Scratch {
    pub(super) next: Vec<f64>,
    pub(super) candidates: Vec<ColliderHandle>,
    pub(super) footprints: Vec<Footprint>,
    pub(super) regions: Vec<Region>,
    pub(super) last_rects: Vec<Rect>,
    /// Undiminished virtual heights of the last solve, per column: the warm start.
    pub(super) warm: Vec<f64>,
    /// The displacement's integral correction of the last frame, per column (m).
    pub(super) offset: Vec<f64>,
    /// Surface level under the bodies, per column, solved at the start of the frame: what the
    /// mask and the buoyancy read, and the next frame's warm start.
    pub(super) level: Vec<f64>,
    pub(super) forces: Vec<ColumnForce>,
    /// Per dynamic body with buoyancy, the velocity change (linear, angular) and the centre of
    /// mass rapier's coming step gives it from the water's forces and gravity.
    pub(super) kicks: Vec<(RigidBodyHandle, Vector, Vector, Vector)>,
    pub(super) pushes: Vec<(Vec<(usize, f64)>, f64)>,
    /// The published surfaces' footprints, from the end of the last frame.
    pub(super) immersed: super::immerse::Immersed,
}

/// A shallow-water height field coupled two-way with rapier's rigid bodies (feature `water`;
/// the classic "pool ripples" exercise; theory and units in the [module docs](super)).
///
/// The water's frame happens in [`Effect::before_rigid`], once per frame, against the poses
/// rapier left at the end of the last frame (the pliant bodies' buoyancy follows in
/// [`Effect::act_on_surfaces`], see the [module docs](super#pliant-bodies-in-the-water)):
///
/// 1. the colliders whose bounds reach the water are found by rapier's broad phase, and each
///    one's boundary is clipped exactly to the columns under it (with the published surfaces
///    of pliant bodies, kept from the end of the last frame);
/// 2. the surface level around and under them, by conjugate gradient, and the mask: the
///    columns where a body pierces the surface;
/// 3. buoyancy from each submerged column, pushed as forces at the column points for rapier's
///    coming step ([`StepContext::add_force_at_point`]), and the drag: with
///    [`FrameCoupling::Predicted`](super::FrameCoupling::Predicted) (the default) one force and
///    one torque per body, integrated exactly over the frame; with `Held` at the column points;
/// 4. the frame's wave steps ([`ShallowWaterParameters::coefficients`]: from the Courant rule,
///    or the classic 8), each a wave step, then the virtual heights on the mask by conjugate
///    gradient, diminished by `gamma`, and the volume-preserving update of the heights.
///
/// For rendering, build the surface's mesh once from [`ShallowWater::surface_triangles`] and
/// refresh its vertices each frame with [`ShallowWater::heights_into`] (or
/// [`ShallowWater::surface_positions_into`]) and [`ShallowWater::normals_into`]: no allocation
/// per frame.
///
/// A collider whose bounds do not reach the water costs one broad-phase miss and nothing else;
/// a scene with no body in the water runs the wave steps alone.
///
/// The effect stops (through its [`Lifecycle`]) when a height is set to a non-finite value, a
/// parameter is set out of range between frames, or a solve turns non-finite; the heights then
/// go back to where the frame began (the last finite ones), at rest, and stay there.
#[derive(Clone)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ShallowWater {
    pub(super) grid: HeightGrid,
    pub(super) rest_depth: Real,
    /// The knobs; may be changed between frames (validate with
    /// [`ShallowWaterParameters::validate`]; invalid values stop the effect at the next step
    /// with the reason "bad parameters: {error}").
    pub params: ShallowWaterParameters,
    pub(super) state: WaterState,
    pub(super) life: Lifecycle<WaterState>,
    pub(super) initial_sum: f64,
    pub(super) dirty: bool,
    /// The hydrostatic push on each body in the water in the last frame.
    pub(super) buoyancy: Vec<BodyBuoyancy>,
    pub(super) report: WaterReport,
    pub(super) scratch: Scratch,
    /// Asleep or awake, and for how long it has been still.
    pub(super) sleep: SleepState<ShallowWaterParameters>,
}

impl ShallowWater {
    /// The hydrostatic push on each body in the water in the last frame: rapier bodies (from
    /// stage 1) then pliant bodies' surfaces (from stage 3), each its total buoyancy force and
    /// torque and submerged volume. Drag is not included.
    pub fn buoyancy(&self) -> &[BodyBuoyancy] {
        &self.buoyancy
    }

    /// The hydrostatic push on a rapier body in the last frame, if it was in the water.
    pub fn buoyancy_of(&self, body: rapier3d::dynamics::RigidBodyHandle) -> Option<&BodyBuoyancy> {
        self.buoyancy.iter().find(|b| b.body == Some(body))
    }

    /// Whether the water is asleep ([`ShallowWaterParameters::sleep`]): its frames then cost
    /// one query of rapier's broad phase.
    pub fn is_asleep(&self) -> bool {
        self.sleep.is_asleep()
    }

    /// Wakes the water (and, at its next frame, the rapier bodies that fell asleep with it).
    /// Changing [`ShallowWater::params`] or [`ShallowWater::state_mut`] wakes it too.
    pub fn wake(&mut self) {
        self.sleep.wake();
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
        self.sleep.wake();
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
    /// its surface height ([`ShallowWater::surface_positions_into`]), two triangles per grid
    /// cell ([`ShallowWater::surface_triangles`]), counter-clockwise seen from above. Allocates
    /// a whole mesh; a renderer builds its mesh once from
    /// [`surface_triangles`](Self::surface_triangles) and refreshes it each frame with
    /// [`heights_into`](Self::heights_into) or
    /// [`surface_positions_into`](Self::surface_positions_into) and
    /// [`normals_into`](Self::normals_into), which allocate nothing.
    pub fn surface_mesh(&self) -> FrameMesh {
        let mut positions = Vec::new();
        self.surface_positions_into(&mut positions);
        FrameMesh::new(
            "water",
            positions,
            self.surface_triangles(),
            WATER_COLOR,
            MeshKind::Water,
        )
    }

    /// The triangles of the surface grid, the same every frame: two per grid cell,
    /// `[(i, j), (i, j + 1), (i + 1, j)]` and `[(i + 1, j), (i, j + 1), (i + 1, j + 1)]` as
    /// vertex indices in [`HeightGrid::index`] order (one vertex per column), counter-clockwise
    /// seen from above (their normals point up, +y), cells row by row along x.
    /// `2 (nx - 1) (nz - 1)` triangles.
    pub fn surface_triangles(&self) -> Vec<[u32; 3]> {
        let g = &self.grid;
        let mut triangles = Vec::with_capacity(2 * (g.nx() - 1) * (g.nz() - 1));
        for j in 0..g.nz() - 1 {
            for i in 0..g.nx() - 1 {
                let v = |a: usize, b: usize| g.index(a, b) as u32;
                triangles.push([v(i, j), v(i, j + 1), v(i + 1, j)]);
                triangles.push([v(i + 1, j), v(i, j + 1), v(i + 1, j + 1)]);
            }
        }
        triangles
    }

    /// The heights of the last wave step (m above the floor, as [`ShallowWater::heights`]) as
    /// `f32` into `out`, one per column in [`HeightGrid::index`] order; the surface's world y
    /// is `grid().floor() + out[k]`, bitwise the y of [`surface_mesh`](Self::surface_mesh)'s
    /// vertex `k`. No allocation.
    ///
    /// # Panics
    /// If `out.len()` is not the number of columns, [`HeightGrid::len`].
    pub fn heights_into(&self, out: &mut [f32]) {
        assert_eq!(
            out.len(),
            self.state.heights.len(),
            "heights_into: the buffer must hold one value per column"
        );
        for (o, &h) in out.iter_mut().zip(&self.state.heights) {
            *o = h as f32;
        }
    }

    /// The surface's vertices in world coordinates into `out` (cleared and refilled, its
    /// buffer reused: no allocation once it holds [`HeightGrid::len`] values), one per column
    /// in [`HeightGrid::index`] order: the vertices of [`surface_mesh`](Self::surface_mesh).
    pub fn surface_positions_into(&self, out: &mut Vec<Vector>) {
        let g = &self.grid;
        out.clear();
        out.extend(self.state.heights.iter().enumerate().map(|(k, &h)| {
            let (i, j) = g.cell(k);
            g.point(i, j, h as Real)
        }));
    }

    /// Area-weighted vertex normals of the surface into `out` (cleared and refilled, its buffer
    /// reused: no allocation once it holds [`HeightGrid::len`] values), unit length, one per
    /// column in the vertex order of [`surface_mesh`](Self::surface_mesh) and
    /// [`surface_triangles`](Self::surface_triangles): each vertex gets the normalised sum of
    /// the cross products `(b - a) x (c - a)` of the triangles it is in (twice their areas),
    /// computed on the mesh's `f32` vertices. Still water gives `+y`. Cost: one pass over the
    /// grid cells.
    pub fn normals_into(&self, out: &mut Vec<Vector>) {
        let g = &self.grid;
        let (nx, nz) = (g.nx(), g.nz());
        out.clear();
        out.resize(g.len(), Vector::ZERO);
        let p = |i: usize, j: usize| g.point(i, j, self.state.heights[g.index(i, j)] as Real);
        for j in 0..nz - 1 {
            // The two corners at i carried over from the last cell of the row.
            let (mut a, mut b) = (p(0, j), p(0, j + 1));
            for i in 0..nx - 1 {
                let (c, d) = (p(i + 1, j), p(i + 1, j + 1));
                // [(i, j), (i, j + 1), (i + 1, j)] and [(i + 1, j), (i, j + 1), (i + 1, j + 1)].
                let n1 = (b - a).cross(c - a);
                let n2 = (b - c).cross(d - c);
                let (ka, kb) = (g.index(i, j), g.index(i, j + 1));
                let (kc, kd) = (ka + 1, kb + 1);
                out[ka] += n1;
                out[kb] += n1 + n2;
                out[kc] += n1 + n2;
                out[kd] += n2;
                (a, b) = (c, d);
            }
        }
        for n in out.iter_mut() {
            // Every vertex is in a triangle with a positive up component (the grid's
            // triangles never stand vertical), so the sum is never zero for finite heights.
            *n = n.normalize_or(Vector::Y);
        }
    }

    /// Health: active, or stopped (after a non-finite state or a bad parameter), with the
    /// reason.
    pub fn health(&self) -> &Health {
        self.life.health()
    }

    /// Frames stepped.
    pub fn steps(&self) -> u64 {
        self.life.steps()
    }

    /// What the last frame did.
    pub fn report(&self) -> &WaterReport {
        &self.report
    }
}

/// Colour of the water surface in previews.
const WATER_COLOR: [u8; 3] = [60, 130, 200];

impl Effect for ShallowWater {
    #[cfg(feature = "serde")]
    fn to_saved(&self) -> Option<crate::world::SavedEffect> {
        Some(crate::world::SavedEffect::Water(Box::new(self.clone())))
    }

    fn name(&self) -> &'static str {
        "ShallowWater"
    }

    fn is_active(&self) -> bool {
        self.life.is_active()
    }

    /// The water surface ([`ShallowWater::surface_mesh`]).
    fn frame_meshes(&self, out: &mut Vec<FrameMesh>) {
        out.push(self.surface_mesh());
    }

    fn before_rigid(&mut self, ctx: &mut StepContext<'_>) {
        self.step(ctx);
    }

    crate::world::sleep::sleep_methods!();

    /// The water holds up the pliant bodies in it (see the [module docs](super)).
    fn acts_on_surfaces(&self) -> bool {
        true
    }

    fn act_on_surfaces(
        &mut self,
        surfaces: &mut [PublishedSurface<'_>],
        dt: Real,
        gravity: Vector,
    ) {
        self.immerse(surfaces, dt, gravity);
    }

    fn diagnostics(&self) -> Diagnostics {
        Diagnostics {
            health: self.life.health().clone(),
            contacts: self.report.submerged_columns,
            measures: self.report.measures(),
        }
    }
}
