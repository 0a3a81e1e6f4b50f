//! The pure numerical kernels of the height field, free of rapier: the wave step, the masked
//! negative Laplacian and its conjugate-gradient solve, the volume-preserving Laplacian update,
//! the zero-volume disturbance profile, and the conversions between the classic lumped rate and
//! physical units.
//!
//! Heights are `f64` here (see [the module docs](super) for why): every function is exact up
//! to `f64` rounding, and the volume-conserving ones conserve `sum h` to about `1e-15`
//! relative per call.

use super::grid::{HeightGrid, Rect};
use crate::math::Real;
use crate::par::{self, Grain};

/// Marks a missing neighbour in [`MaskedLaplacian`].
pub const NONE: u32 = u32::MAX;

// ---------------------------------------------------------------------------------------------
// Wave step

/// One wave step of the whole grid (the scheme of the [module docs](super#the-height-field)):
///
/// `new_h = h + (h - old_h) damping + rate sum_nb (h_nb - h)`,
///
/// with neighbours outside the grid left out (a closed, Neumann boundary). In exact arithmetic
/// the Laplacian term sums to zero over the grid, so `sum new_h - sum h = damping (sum h -
/// sum old_h)`: the sum of heights is conserved once it is at rest.
///
/// Rows are computed in parallel with feature `parallel`; each column reads only its own
/// neighbours (gather form), so the result is bitwise the same for any thread count.
///
/// Stable for `0 < rate <= 0.5` and `0 <= damping <= 1` (von Neumann: the eigenvalues of the
/// discrete Laplacian lie in `[-8, 0]`).
///
/// # Panics
/// If a slice is not `grid.len()` long.
pub fn wave_step(
    grid: &HeightGrid,
    h: &[f64],
    old_h: &[f64],
    new_h: &mut [f64],
    rate: f64,
    damping: f64,
) {
    let (nx, n) = (grid.nx(), grid.len());
    assert!(h.len() == n && old_h.len() == n && new_h.len() == n);
    let nz = grid.nz();
    let row = |j: usize, out: &mut [f64]| wave_row(nx, nz, j, h, old_h, out, rate, damping);
    par::for_each_chunk(Grain::rows(nx), new_h, nx, |j, out| row(j, out));
}

/// One row `j` of [`wave_step`]. The four differences are always added in the order
/// left, right, back, front, in the interior and at the edges alike.
#[allow(clippy::too_many_arguments)]
#[inline]
fn wave_row(
    nx: usize,
    nz: usize,
    j: usize,
    h: &[f64],
    old_h: &[f64],
    out: &mut [f64],
    rate: f64,
    damping: f64,
) {
    let row = &h[j * nx..(j + 1) * nx];
    let old = &old_h[j * nx..(j + 1) * nx];
    let back = (j > 0).then(|| &h[(j - 1) * nx..j * nx]);
    let front = (j + 1 < nz).then(|| &h[(j + 1) * nx..(j + 2) * nx]);
    let edge = |i: usize| -> f64 {
        let c = row[i];
        let mut lap = 0.0;
        if i > 0 {
            lap += row[i - 1] - c;
        }
        if i + 1 < nx {
            lap += row[i + 1] - c;
        }
        if let Some(b) = back {
            lap += b[i] - c;
        }
        if let Some(f) = front {
            lap += f[i] - c;
        }
        c + (c - old[i]) * damping + rate * lap
    };
    out[0] = edge(0);
    out[nx - 1] = edge(nx - 1);
    match (back, front) {
        (Some(b), Some(f)) => {
            // Interior row: the same sums as `edge`, without branches, so it vectorises.
            for i in 1..nx - 1 {
                let c = row[i];
                let lap = (row[i - 1] - c) + (row[i + 1] - c) + (b[i] - c) + (f[i] - c);
                out[i] = c + (c - old[i]) * damping + rate * lap;
            }
        }
        _ => {
            for (i, o) in out.iter_mut().enumerate().take(nx - 1).skip(1) {
                *o = edge(i);
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Masked negative Laplacian

/// The negative grid Laplacian restricted to a set of columns (the *mask*) inside a
/// rectangle: `(A x)_k = n_k x_k - sum_{nb in mask} x_nb`, where `n_k` counts the neighbours of
/// column `k` inside the grid. Neighbours outside the mask are held at zero (Dirichlet), the grid
/// edge is closed (Neumann: a column at the edge simply has fewer neighbours).
///
/// Symmetric; positive definite whenever every connected part of the mask borders a column
/// outside the mask (a mask covering the entire grid is singular: the pure Neumann Laplacian).
/// Unknowns are numbered in the rectangle's row order.
#[derive(Clone, Debug, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct MaskedLaplacian {
    /// Storage index (in the grid) of each unknown.
    pub cells: Vec<usize>,
    /// Grid column `(i, j)` of each unknown.
    pub coords: Vec<(u32, u32)>,
    /// Unknown indices of the four neighbours (left, right, back, front), [`NONE`] where the
    /// neighbour is outside the mask or the grid.
    pub neighbours: Vec<[u32; 4]>,
    /// `n_k`: neighbours inside the grid.
    pub diagonal: Vec<f64>,
    /// Rectangle-local index to unknown index ([`NONE`] off the mask).
    local: Vec<u32>,
}

impl MaskedLaplacian {
    /// Builds the operator for the columns of `rect` where `in_mask(local index)` holds
    /// (reusing this value's allocations).
    pub fn rebuild(&mut self, grid: &HeightGrid, rect: &Rect, in_mask: impl Fn(usize) -> bool) {
        self.cells.clear();
        self.coords.clear();
        self.neighbours.clear();
        self.diagonal.clear();
        self.local.clear();
        self.local.resize(rect.len(), NONE);
        for (l, (i, j)) in rect.cells().enumerate() {
            if in_mask(l) {
                self.local[l] = self.cells.len() as u32;
                self.cells.push(grid.index(i, j));
                self.coords.push((i as u32, j as u32));
                self.diagonal.push(grid.neighbour_count(i, j) as f64);
            }
        }
        let w = rect.width();
        for &(i, j) in &self.coords {
            let (i, j) = (i as usize, j as usize);
            let l = rect.local(i, j);
            let get = |ok: bool, l2: usize| if ok { self.local[l2] } else { NONE };
            self.neighbours.push([
                get(i > rect.i0, l.wrapping_sub(1)),
                get(i < rect.i1, l + 1),
                get(j > rect.j0, l.wrapping_sub(w)),
                get(j < rect.j1, l + w),
            ]);
        }
    }

    /// Number of unknowns (masked columns).
    pub fn len(&self) -> usize {
        self.cells.len()
    }

    /// `true` when the mask is empty.
    pub fn is_empty(&self) -> bool {
        self.cells.is_empty()
    }

    /// The unknown index of rectangle-local column `l`, if it is masked.
    pub fn unknown(&self, l: usize) -> Option<usize> {
        self.local
            .get(l)
            .copied()
            .filter(|&u| u != NONE)
            .map(|u| u as usize)
    }

    /// `out = A x`.
    pub fn apply(&self, x: &[f64], out: &mut [f64]) {
        for k in 0..self.cells.len() {
            let mut s = self.diagonal[k] * x[k];
            for &nb in &self.neighbours[k] {
                if nb != NONE {
                    s -= x[nb as usize];
                }
            }
            out[k] = s;
        }
    }
}

/// What one conjugate-gradient solve did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct CgReport {
    /// Iterations taken.
    pub iterations: u32,
    /// Final relative residual `|b - A x| / |b|` (by the CG recurrence; 0 when `b = 0`).
    pub residual: f64,
    /// Whether the tolerance was reached (before the iteration cap).
    pub converged: bool,
}

/// Work vectors of [`conjugate_gradient`], reused across solves.
#[derive(Clone, Debug, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct CgScratch {
    r: Vec<f64>,
    p: Vec<f64>,
    ap: Vec<f64>,
}

/// Solves `A x = b` by conjugate gradient, starting from the given `x` (warm start), until
/// `|r| <= tolerance |b|` or `max_iterations`.
///
/// Serial and in a fixed order, so a solve is bitwise reproducible. Cost per iteration: one
/// application of `A` (about 10 flops per unknown) and two dot products.
pub fn conjugate_gradient(
    a: &MaskedLaplacian,
    b: &[f64],
    x: &mut [f64],
    tolerance: f64,
    max_iterations: u32,
    scratch: &mut CgScratch,
) -> CgReport {
    let n = a.len();
    let bb = dot(b, b);
    if bb == 0.0 {
        x.fill(0.0);
        return CgReport {
            iterations: 0,
            residual: 0.0,
            converged: true,
        };
    }
    let CgScratch { r, p, ap } = scratch;
    r.resize(n, 0.0);
    p.resize(n, 0.0);
    ap.resize(n, 0.0);
    a.apply(x, ap);
    for k in 0..n {
        r[k] = b[k] - ap[k];
    }
    p.copy_from_slice(r);
    let mut rr = dot(r, r);
    let goal = tolerance * tolerance * bb;
    let mut it = 0;
    while rr > goal && it < max_iterations {
        a.apply(p, ap);
        let pap = dot(p, ap);
        if pap <= 0.0 || pap.is_nan() {
            // Singular direction (a mask covering the whole grid) or breakdown: stop here.
            break;
        }
        let alpha = rr / pap;
        for k in 0..n {
            x[k] += alpha * p[k];
            r[k] -= alpha * ap[k];
        }
        let rr_new = dot(r, r);
        let beta = rr_new / rr;
        for k in 0..n {
            p[k] = r[k] + beta * p[k];
        }
        rr = rr_new;
        it += 1;
    }
    CgReport {
        iterations: it,
        residual: (rr / bb).sqrt(),
        converged: rr <= goal,
    }
}

#[inline]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// `h += scale L y` where `y` is zero off the mask of `a` and `y_k = x_k` on it, and `L` is the
/// grid Laplacian with a closed edge: each masked column loses `scale n_k x_k` and each of its
/// in-grid neighbours gains `scale x_k` (the coupling's update
/// `new_h += rate sum_nb (gamma vh_nb - gamma vh)`, see the
/// [module docs](super#body-to-water-virtual-heights)). Exactly volume-preserving in exact
/// arithmetic, whatever `x`.
pub fn add_laplacian(grid: &HeightGrid, a: &MaskedLaplacian, x: &[f64], scale: f64, h: &mut [f64]) {
    for k in 0..a.len() {
        let y = scale * x[k];
        let (i, j) = a.coords[k];
        h[a.cells[k]] -= a.diagonal[k] * y;
        for nb in grid
            .neighbours(i as usize, j as usize)
            .into_iter()
            .flatten()
        {
            h[nb] += y;
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Disturbances

/// A zero-volume bump centred at world `(x, z)`: a raised cosine `0.5 (1 + cos(pi r / radius))`
/// (1 at the centre) on the columns within `radius`, and a uniform dip on the ring `radius <= r
/// < 2 radius` (clipped to the grid; the rest of the grid if the ring holds no column) that
/// removes exactly the volume the cap adds. Returns `(storage index, value)` pairs whose values
/// sum to zero up to `f64` rounding, or `None` when no column lies within `radius` or nothing
/// is left to compensate.
pub fn zero_volume_bump(
    grid: &HeightGrid,
    x: Real,
    z: Real,
    radius: Real,
) -> Option<Vec<(usize, f64)>> {
    let (x, z, r) = (x as f64, z as f64, radius as f64);
    let mut cap = Vec::new();
    let mut ring = Vec::new();
    let mut rest = Vec::new();
    let mut volume = 0.0;
    for k in 0..grid.len() {
        let (i, j) = grid.cell(k);
        let (cx, cz) = grid.column_xz(i, j);
        let d = ((cx as f64 - x).powi(2) + (cz as f64 - z).powi(2)).sqrt();
        if d < r {
            let v = 0.5 * (1.0 + (std::f64::consts::PI * d / r).cos());
            volume += v;
            cap.push((k, v));
        } else if d < 2.0 * r {
            ring.push(k);
        } else {
            rest.push(k);
        }
    }
    if cap.is_empty() {
        return None;
    }
    let sink = if ring.is_empty() { rest } else { ring };
    if sink.is_empty() {
        return None;
    }
    let dip = -volume / sink.len() as f64;
    cap.extend(sink.into_iter().map(|k| (k, dip)));
    Some(cap)
}

// ---------------------------------------------------------------------------------------------
// Units

/// The classic lumped rate `c^2 dt^2 / dx^2` of waves of speed `speed` (m/s) on a grid of
/// `spacing` (m) stepped every `wave_dt` (s).
pub fn rate_for_speed(speed: Real, spacing: Real, wave_dt: Real) -> Real {
    let c = speed * wave_dt / spacing;
    c * c
}

/// The wave speed (m/s) a lumped `rate` stands for on a grid of `spacing` (m) stepped every
/// `wave_dt` (s): `c = sqrt(rate) dx / dt`.
pub fn speed_of_rate(rate: Real, spacing: Real, wave_dt: Real) -> Real {
    rate.sqrt() * spacing / wave_dt
}

/// Shallow-water theory's wave speed `sqrt(g depth)` (m/s) for water `depth` metres deep under
/// gravity `g` (m/s², magnitude).
pub fn shallow_water_speed(depth: Real, g: Real) -> Real {
    (g * depth).max(0.0).sqrt()
}

/// The per-step damping factor that decays wave velocity by `e` every `time` seconds
/// when stepped every `wave_dt` seconds: `exp(-wave_dt / time)`.
pub fn damping_for_time(time: Real, wave_dt: Real) -> Real {
    (-(wave_dt as f64) / time as f64).exp() as Real
}

/// The decay time (s) of a per-step `damping` factor stepped every `wave_dt` seconds:
/// `-wave_dt / ln(damping)` (infinite for `damping = 1`).
pub fn time_of_damping(damping: Real, wave_dt: Real) -> Real {
    (-(wave_dt as f64) / (damping as f64).ln()) as Real
}
