//! Body to grid: each collider reaching the water cut into the vertical prisms of the columns
//! under it (its [`Footprint`]): exactly, from its boundary mesh ([`super::clip`],
//! [`super::shapes`]), or, for shapes without a closed boundary, sampled by vertical lines.

use rapier3d::dynamics::RigidBodyHandle;
use rapier3d::geometry::ColliderHandle;
use rapier3d::parry::bounding_volume::Aabb;
use rapier3d::parry::query::Ray;
use rapier3d::parry::shape::Shape;

use super::clip::{self, Piece, Poly};
use super::grid::{HeightGrid, Rect};
use super::ShallowWater;
use crate::collision::ColliderView;
use crate::math::{Pose, Real, Vector};
use crate::par::{self, Grain};

/// One body's shadow on the grid: the pieces of its boundary over each column of the
/// rectangle under its bounding box, and what the mask reads from them.
#[derive(Default, Clone)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub(super) struct Footprint {
    /// The rapier body (`None` for a fixed collider without one, and for a published surface).
    pub(super) body: Option<RigidBodyHandle>,
    /// Whether rapier's body takes the forces (dynamic).
    pub(super) reactive: bool,
    pub(super) rect: Rect,
    /// Mean bottom of the body over the covered part of each column (m above the floor),
    /// `+inf` where it does not cover the column.
    pub(super) low: Vec<f64>,
    /// Top of the body above each column (m above the floor), `-inf` where it does not.
    pub(super) top: Vec<f64>,
    /// Fraction of each column's square under the body.
    pub(super) cover: Vec<f64>,
    /// The boundary's pieces, by column: column `l`'s are `pieces[start[l]..start[l + 1]]`.
    pub(super) pieces: Vec<Piece>,
    pub(super) start: Vec<u32>,
    /// Vertical lines cast (shapes without a boundary mesh only).
    pub(super) rays: usize,
    /// Per column, the submerged volume (m³) and its first moments at the frame's level
    /// ([`clip::wet`]), from [`ShallowWater::wet_columns`].
    pub(super) wet: Vec<(f64, [f64; 3])>,
}

impl Footprint {
    /// The pieces over local column `l`.
    pub(super) fn column(&self, l: usize) -> &[Piece] {
        &self.pieces[self.start[l] as usize..self.start[l + 1] as usize]
    }

    /// Fills `low`, `top` and `cover` from the pieces. `false` if the body covers no column.
    pub(super) fn summarise(&mut self, cell_area: f64) -> bool {
        let n = self.rect.len();
        self.low = vec![f64::INFINITY; n];
        self.top = vec![f64::NEG_INFINITY; n];
        self.cover = vec![0.0; n];
        let mut any = false;
        for l in 0..n {
            if let Some((c, lo, hi)) = clip::column_extent(self.column(l), cell_area) {
                self.cover[l] = c;
                self.low[l] = lo;
                self.top[l] = hi;
                any = true;
            }
        }
        any
    }
}

impl ShallowWater {
    /// After the level solve: every footprint's submerged volume per column, at the level
    /// (under a body) or the height, once for the buoyancy and the displacement.
    pub(super) fn wet_columns(&mut self) {
        let g = self.grid;
        let s = &mut self.scratch;
        let (level, h) = (&s.level, &self.state.heights);
        for fp in &mut s.footprints {
            fp.wet.clear();
            fp.wet.resize(fp.rect.len(), (0.0, [0.0; 3]));
            for (l, (i, j)) in fp.rect.cells().enumerate() {
                let column = &fp.pieces[fp.start[l] as usize..fp.start[l + 1] as usize];
                if column.is_empty() {
                    continue;
                }
                let k = g.index(i, j);
                let at = if fp.cover[l] > 0.0 { level[k] } else { h[k] };
                fp.wet[l] = clip::wet(column, at);
            }
        }
    }

    /// Step 1: the colliders reaching the water and their footprints, then the published
    /// surfaces' (kept from the end of the last frame).
    pub(super) fn find_footprints(&mut self, view: &ColliderView<'_>) {
        let g = self.grid;
        let s = &mut self.scratch;
        s.footprints.clear();
        self.report.lines_cast = 0;
        self.report.colliders_touching = 0;
        let top = self.report.max_height;
        let floor = g.floor();
        let far = g.point(g.nx() - 1, g.nz() - 1, 0.0);
        // Touching the floor from below is not touching the water.
        let bottom = floor + 1.0e-3;
        let surface = floor + top as Real;
        if surface.partial_cmp(&bottom) == Some(std::cmp::Ordering::Greater) {
            let aabb = Aabb::new(
                Vector::new(g.origin().x, bottom, g.origin().z),
                Vector::new(far.x, surface, far.z),
            );
            view.candidates(&aabb, self.params.groups, &mut s.candidates);
            let heights = &self.state.heights;
            let samples = self.params.footprint_samples;
            let candidates = &s.candidates;
            let found = par::filter_map(Grain::COLLIDER, candidates.len(), |c| {
                footprint(view, &g, heights, candidates[c], samples)
            });
            for f in found {
                self.report.lines_cast += f.rays;
                s.footprints.push(f);
            }
            self.report.colliders_touching = s.footprints.len();
        }
        s.footprints.append(&mut s.immersed.footprints);
    }
}

/// Where a vertical line enters and leaves a shape without a boundary mesh: two parry ray
/// casts, from below and from above.
struct VerticalLine<'a> {
    shape: &'a dyn Shape,
    pose: &'a Pose,
    below: Real,
    above: Real,
}

impl VerticalLine<'_> {
    /// World heights `(bottom, top)` of the line at `(x, z)` through the shape, or `None` if
    /// it misses.
    fn cut(&self, x: Real, z: Real) -> Option<(Real, Real)> {
        let span = self.above - self.below;
        let up = Ray::new(Vector::new(x, self.below, z), Vector::Y);
        let t_up = self.shape.cast_ray(self.pose, &up, span, true)?;
        let down = Ray::new(Vector::new(x, self.above, z), -Vector::Y);
        let t_down = self
            .shape
            .cast_ray(self.pose, &down, span, true)
            .unwrap_or(span - t_up);
        Some((self.below + t_up, self.above - t_down))
    }
}

/// The footprint of one collider over the columns under its bounds. `None` if it stands over
/// no column, its bottom is above the water there, or it covers no column.
fn footprint(
    view: &ColliderView<'_>,
    g: &HeightGrid,
    heights: &[f64],
    handle: ColliderHandle,
    samples: u32,
) -> Option<Footprint> {
    let co = view.colliders().get(handle)?;
    let aabb = co.compute_aabb();
    let rect = rect_under(g, aabb.mins, aabb.maxs)?;
    let floor = g.floor();
    // Nothing to do if the water under the bounds is below the collider's bottom.
    let local_top = rect
        .cells()
        .map(|(i, j)| heights[g.index(i, j)])
        .fold(f64::MIN, f64::max);
    if aabb.mins.y as f64 >= floor as f64 + local_top {
        return None;
    }
    let body = co.parent();
    let mut fp = Footprint {
        body,
        reactive: view.is_reactive(body),
        rect,
        ..Default::default()
    };
    let (mut vertices, mut triangles) = (Vec::new(), Vec::new());
    if super::shapes::append_mesh(
        co.shape(),
        co.position(),
        floor as f64,
        &mut vertices,
        &mut triangles,
    ) {
        clip::cut(
            g,
            &rect,
            &vertices,
            &triangles,
            false,
            &mut fp.pieces,
            &mut fp.start,
        );
    } else {
        let margin = 0.01 * (aabb.maxs.y - aabb.mins.y).max(0.1);
        let line = VerticalLine {
            shape: co.shape(),
            pose: co.position(),
            below: aabb.mins.y - margin,
            above: aabb.maxs.y + margin,
        };
        fp.rays = sampled(g, &rect, &line, samples, &mut fp.pieces, &mut fp.start);
    }
    let dx = g.spacing() as f64;
    fp.summarise(dx * dx).then_some(fp)
}

/// Every column whose square overlaps the bounds `[mins, maxs]` (in x and z).
pub(super) fn rect_under(g: &HeightGrid, mins: Vector, maxs: Vector) -> Option<Rect> {
    let half = 0.5 * g.spacing() * 1.001;
    g.columns_in(mins.x - half, maxs.x + half, mins.z - half, maxs.z + half)
}

/// A shape without a boundary mesh, sampled by `s x s` vertical lines per column; each line
/// that hits it stands for a square of `dx / s` a side from its bottom to its top (a
/// down-facing and an up-facing piece). Returns the number of lines cast.
fn sampled(
    g: &HeightGrid,
    rect: &Rect,
    line: &VerticalLine<'_>,
    samples: u32,
    pieces: &mut Vec<Piece>,
    start: &mut Vec<u32>,
) -> usize {
    let s = samples.max(1) as usize;
    let dx = g.spacing() as f64;
    let side = dx / s as f64;
    let floor = g.floor() as f64;
    let mut rays = 0;
    start.clear();
    for (l, (i, j)) in rect.cells().enumerate() {
        start.push(pieces.len() as u32);
        let (x, z) = g.column_xz(i, j);
        for b in 0..s {
            for a in 0..s {
                let cx = x as f64 + ((a as f64 + 0.5) / s as f64 - 0.5) * dx;
                let cz = z as f64 + ((b as f64 + 0.5) / s as f64 - 0.5) * dx;
                rays += 1;
                let Some((lo, hi)) = line.cut(cx as Real, cz as Real) else {
                    continue;
                };
                for (y, up) in [(lo as f64 - floor, false), (hi as f64 - floor, true)] {
                    let poly = Poly::square(cx, cz, side, y, up);
                    pieces.push(Piece {
                        column: l as u32,
                        triangle: 0,
                        poly,
                    });
                }
            }
        }
    }
    start.push(pieces.len() as u32);
    rays
}
