//! Body to grid: each collider reaching the water cut by vertical lines through the columns
//! under it (its [`Footprint`]), with sub-rays at its edges for the buoyancy quadrature.

use rapier3d::dynamics::RigidBodyHandle;
use rapier3d::geometry::ColliderHandle;
use rapier3d::parry::bounding_volume::Aabb;
use rapier3d::parry::query::Ray;
use rapier3d::parry::shape::Shape;

use super::grid::{HeightGrid, Rect};
use super::ShallowWater;
use crate::collision::ColliderView;
use crate::math::{Pose, Real, Vector};
use crate::par::{self, Grain};

/// One collider's shadow on the grid: the height of its bottom and top above each column of
/// the rectangle under its bounding box.
#[derive(Clone)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub(super) struct Footprint {
    pub(super) body: Option<RigidBodyHandle>,
    pub(super) reactive: bool,
    pub(super) rect: Rect,
    /// Bottom of the collider above each column (m above the floor; the mean over the samples
    /// that hit it at an edge column), `+inf` where nothing hit.
    pub(super) low: Vec<f64>,
    /// Top of the collider above each column (m above the floor), `-inf` where nothing hit.
    pub(super) top: Vec<f64>,
    /// Fraction of each column's cell under the collider (1 inside, the share of sub-rays that
    /// hit at an edge column, 0 outside).
    pub(super) cover: Vec<f64>,
    /// The buoyancy quadrature: per column, its samples are `samples[start[l]..start[l + 1]]`.
    pub(super) samples: Vec<Sample>,
    pub(super) start: Vec<u32>,
    pub(super) rays: usize,
}

/// One vertical line through a collider for the buoyancy quadrature: the centre of an inner
/// column (weight 1), or one of the `s x s` sub-rays of a column at the collider's edge
/// (weight `1 / s^2`).
#[derive(Clone, Copy)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub(super) struct Sample {
    pub(super) x: Real,
    pub(super) z: Real,
    pub(super) low: f64,
    pub(super) top: f64,
    pub(super) weight: f64,
}

impl ShallowWater {
    /// Step 1: the colliders reaching the water and their footprints.
    pub(super) fn find_footprints(&mut self, view: &ColliderView<'_>) {
        let g = self.grid;
        let s = &mut self.scratch;
        s.footprints.clear();
        let top = self.report.max_height;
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
        let candidates = &s.candidates;
        let found = par::filter_map(Grain::COLLIDER, candidates.len(), |c| {
            footprint(view, &g, heights, candidates[c], samples)
        });
        self.report.lines_cast = 0;
        for f in found {
            self.report.lines_cast += f.rays;
            s.footprints.push(f);
        }
        self.report.colliders_touching = s.footprints.len();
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
