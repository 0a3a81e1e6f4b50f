//! The height field's rest data: where its columns stand.

use crate::error::{check_param, PliantError, Result};
use crate::math::{is_finite, Real, Vector};

/// The columns of a height field: `nx` by `nz` water columns `spacing` metres apart, column
/// `(i, j)` standing at `x = origin.x + i spacing`, `z = origin.z + j spacing` on a flat pool
/// floor at `y = origin.y`. Heights are measured up from that floor.
///
/// Columns are stored row by row along x: column `(i, j)` is at index `j nx + i`.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct HeightGrid {
    nx: usize,
    nz: usize,
    spacing: Real,
    origin: Vector,
}

impl HeightGrid {
    /// A grid of `nx` by `nz` columns.
    ///
    /// # Errors
    /// [`PliantError::BadParameter`] naming `nx` or `nz` (fewer than 2 columns), `"nx * nz"`
    /// (more than [`MAX_WATER_COLUMNS`](crate::validate::MAX_WATER_COLUMNS), overflow-safe), or
    /// `spacing` (not finite and positive); [`PliantError::NonFinite`] for a non-finite `origin`.
    pub fn new(nx: usize, nz: usize, spacing: Real, origin: Vector) -> Result<Self> {
        check_param("nx", nx as Real, ">= 2", |n| n >= 2.0)?;
        check_param("nz", nz as Real, ">= 2", |n| n >= 2.0)?;
        check_param("spacing", spacing, "finite and > 0", |s| s > 0.0)?;
        crate::validate::check_columns(nx, nz)?;
        if !is_finite(origin) {
            return Err(PliantError::NonFinite {
                what: "origin",
                index: 0,
            });
        }
        Ok(Self {
            nx,
            nz,
            spacing,
            origin,
        })
    }

    /// Columns along x.
    pub fn nx(&self) -> usize {
        self.nx
    }

    /// Columns along z.
    pub fn nz(&self) -> usize {
        self.nz
    }

    /// Number of columns, `nx nz`.
    pub fn len(&self) -> usize {
        self.nx * self.nz
    }

    /// Always `false`: a grid has at least 2 x 2 columns.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Distance between neighbouring columns (m).
    pub fn spacing(&self) -> Real {
        self.spacing
    }

    /// World position of column `(0, 0)` on the pool floor.
    pub fn origin(&self) -> Vector {
        self.origin
    }

    /// Height of the pool floor (world y, m).
    pub fn floor(&self) -> Real {
        self.origin.y
    }

    /// Storage index of column `(i, j)`.
    #[inline]
    pub fn index(&self, i: usize, j: usize) -> usize {
        j * self.nx + i
    }

    /// Column `(i, j)` of storage index `k`.
    #[inline]
    pub fn cell(&self, k: usize) -> (usize, usize) {
        (k % self.nx, k / self.nx)
    }

    /// World x and z of column `(i, j)`.
    #[inline]
    pub fn column_xz(&self, i: usize, j: usize) -> (Real, Real) {
        (
            self.origin.x + i as Real * self.spacing,
            self.origin.z + j as Real * self.spacing,
        )
    }

    /// World point of column `(i, j)` at `height` metres above the floor.
    #[inline]
    pub fn point(&self, i: usize, j: usize, height: Real) -> Vector {
        let (x, z) = self.column_xz(i, j);
        Vector::new(x, self.origin.y + height, z)
    }

    /// Number of neighbours of column `(i, j)` inside the grid (2, 3 or 4).
    #[inline]
    pub fn neighbour_count(&self, i: usize, j: usize) -> u32 {
        (i > 0) as u32 + (i + 1 < self.nx) as u32 + (j > 0) as u32 + (j + 1 < self.nz) as u32
    }

    /// The storage indices of the neighbours of column `(i, j)` inside the grid, in the fixed
    /// order left (-x), right (+x), back (-z), front (+z); `None` where the grid ends.
    #[inline]
    pub fn neighbours(&self, i: usize, j: usize) -> [Option<usize>; 4] {
        let k = self.index(i, j);
        [
            (i > 0).then(|| k - 1),
            (i + 1 < self.nx).then(|| k + 1),
            (j > 0).then(|| k - self.nx),
            (j + 1 < self.nz).then(|| k + self.nx),
        ]
    }

    /// The columns whose x lies in `[x0, x1]` and z in `[z0, z1]`, or `None` if there are none.
    pub fn columns_in(&self, x0: Real, x1: Real, z0: Real, z1: Real) -> Option<Rect> {
        let range = |lo: Real, hi: Real, o: Real, n: usize| -> Option<(usize, usize)> {
            let a = ((lo - o) / self.spacing).ceil();
            let b = ((hi - o) / self.spacing).floor();
            if !(a.is_finite() && b.is_finite()) {
                return None;
            }
            let a = a.max(0.0);
            let b = b.min(n as Real - 1.0);
            (a <= b).then_some((a as usize, b as usize))
        };
        let (i0, i1) = range(x0, x1, self.origin.x, self.nx)?;
        let (j0, j1) = range(z0, z1, self.origin.z, self.nz)?;
        Some(Rect { i0, i1, j0, j1 })
    }

    /// The column nearest to world `(x, z)`, if `(x, z)` is within half a spacing of the grid.
    pub fn nearest(&self, x: Real, z: Real) -> Option<(usize, usize)> {
        let fi = ((x - self.origin.x) / self.spacing).round();
        let fj = ((z - self.origin.z) / self.spacing).round();
        let ok = |f: Real, n: usize| f.is_finite() && f >= 0.0 && f <= n as Real - 1.0;
        (ok(fi, self.nx) && ok(fj, self.nz)).then_some((fi as usize, fj as usize))
    }

    /// The whole grid as a rectangle.
    pub fn full_rect(&self) -> Rect {
        Rect {
            i0: 0,
            i1: self.nx - 1,
            j0: 0,
            j1: self.nz - 1,
        }
    }
}

/// An axis-aligned block of columns, bounds inclusive.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Rect {
    /// First column along x.
    pub i0: usize,
    /// Last column along x.
    pub i1: usize,
    /// First column along z.
    pub j0: usize,
    /// Last column along z.
    pub j1: usize,
}

impl Rect {
    /// Columns along x.
    #[inline]
    pub fn width(&self) -> usize {
        self.i1 - self.i0 + 1
    }

    /// Columns along z.
    #[inline]
    pub fn depth(&self) -> usize {
        self.j1 - self.j0 + 1
    }

    /// Number of columns.
    #[inline]
    pub fn len(&self) -> usize {
        self.width() * self.depth()
    }

    /// Always `false`: a rectangle holds at least one column.
    #[inline]
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Whether column `(i, j)` is inside.
    #[inline]
    pub fn contains(&self, i: usize, j: usize) -> bool {
        (self.i0..=self.i1).contains(&i) && (self.j0..=self.j1).contains(&j)
    }

    /// Index of column `(i, j)` within this rectangle (row by row along x).
    #[inline]
    pub fn local(&self, i: usize, j: usize) -> usize {
        (j - self.j0) * self.width() + (i - self.i0)
    }

    /// Column `(i, j)` of local index `l`.
    #[inline]
    pub fn cell(&self, l: usize) -> (usize, usize) {
        (self.i0 + l % self.width(), self.j0 + l / self.width())
    }

    /// This rectangle grown by `n` columns on every side, clipped to `grid`.
    pub fn grown(&self, n: usize, grid: &HeightGrid) -> Rect {
        Rect {
            i0: self.i0.saturating_sub(n),
            i1: (self.i1 + n).min(grid.nx() - 1),
            j0: self.j0.saturating_sub(n),
            j1: (self.j1 + n).min(grid.nz() - 1),
        }
    }

    /// Whether the two rectangles share a column.
    pub fn overlaps(&self, other: &Rect) -> bool {
        self.i0 <= other.i1 && other.i0 <= self.i1 && self.j0 <= other.j1 && other.j0 <= self.j1
    }

    /// The smallest rectangle holding both.
    pub fn union(&self, other: &Rect) -> Rect {
        Rect {
            i0: self.i0.min(other.i0),
            i1: self.i1.max(other.i1),
            j0: self.j0.min(other.j0),
            j1: self.j1.max(other.j1),
        }
    }

    /// Every column `(i, j)`, row by row along x.
    pub fn cells(&self) -> impl Iterator<Item = (usize, usize)> + '_ {
        (self.j0..=self.j1).flat_map(move |j| (self.i0..=self.i1).map(move |i| (i, j)))
    }
}
