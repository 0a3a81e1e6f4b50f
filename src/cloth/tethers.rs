//! Tethers (long-range attachments, Kim, Tang and Müller 2012): every free vertex is kept
//! within `(1 + s)` times its rest distance from each of its nearest fixed pins.
//!
//! A chain of springs from a pin to a vertex that carries a heavy body (a box's share of mass
//! on a cloth of a few grams per vertex) converges in a number of iterations that grows with
//! the mass ratio: the light vertices move, the heavy one hardly, and the body tears through.
//! A tether is one constraint between the vertex and the pin itself, whose mass is infinite:
//! it pulls the vertex back to its allowed distance in one projection, whatever the masses.
//! It only acts when the vertex is farther than the cloth could reach stretched by `s`, so a
//! cloth within its strain limit never feels it.
//!
//! The rest distance is the straight-line distance in the rest shape when the rest mesh is
//! flat (the geodesic there), otherwise the shortest path along the springs (an upper bound of
//! the geodesic, so a tether never holds a curved cloth tighter than its rest shape allows).

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use super::rest::ClothRest;
use crate::math::{Real, Vector};

/// Pins each vertex is tethered to (its nearest by rest distance).
const PER_VERTEX: usize = 4;

/// The tethers of a cloth for one set of fixed pins.
#[derive(Clone, Debug, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub(super) struct Tethers {
    /// The fixed pins' vertices they were built for.
    key: Vec<u32>,
    /// `(vertex, index into key, rest distance)`.
    links: Vec<(u32, u32, Real)>,
}

impl Tethers {
    /// Rebuilds the tethers when the fixed pins' vertices differ from the last call's.
    pub(super) fn update(&mut self, rest: &ClothRest, inv_mass: &[Real], fixed: &[u32]) {
        if self.key == fixed {
            return;
        }
        self.key = fixed.to_vec();
        self.links.clear();
        if fixed.is_empty() {
            return;
        }
        let x = &rest.rest_positions;
        let dist: Vec<Vec<Real>> = if is_flat(x) {
            fixed
                .iter()
                .map(|&p| x.iter().map(|&q| (q - x[p as usize]).length()).collect())
                .collect()
        } else {
            fixed
                .iter()
                .map(|&p| path_lengths(rest, p as usize))
                .collect()
        };
        let mut near: Vec<(Real, u32)> = Vec::with_capacity(fixed.len());
        for (i, &w) in inv_mass.iter().enumerate() {
            if w <= 0.0 {
                continue;
            }
            near.clear();
            near.extend(
                dist.iter()
                    .enumerate()
                    .filter(|(_, d)| d[i].is_finite())
                    .map(|(k, d)| (d[i], k as u32)),
            );
            near.sort_by(|a, b| a.0.total_cmp(&b.0));
            for &(d, k) in near.iter().take(PER_VERTEX) {
                self.links.push((i as u32, k, d));
            }
        }
    }

    /// Projects every tethered vertex back within `(1 + stretch)` of its rest distance to the
    /// pin positions `pins` (one per fixed pin, in the order given to [`Tethers::update`]). The
    /// positions are `base + d` (the implicit solver's prediction and displacement) or `d`
    /// alone; `d` is changed.
    pub(super) fn apply(
        &self,
        pins: &[Vector],
        stretch: Real,
        base: Option<&[Vector]>,
        d: &mut [Vector],
    ) {
        let limit = 1.0 + stretch;
        for &(i, k, r) in &self.links {
            let p = pins[k as usize];
            let i = i as usize;
            let b = base.map_or(Vector::ZERO, |b| b[i]);
            let v = b + d[i] - p;
            let len = v.length();
            let max = r * limit;
            if len > max {
                d[i] = p + v * (max / len) - b;
            }
        }
    }
}

/// Whether all points lie in one plane (within `1e-5` of their extent).
fn is_flat(x: &[Vector]) -> bool {
    let Some(&a) = x.first() else { return true };
    let extent = x.iter().map(|&p| (p - a).length()).fold(0.0, Real::max);
    if extent == 0.0 {
        return true;
    }
    // The normal from the point farthest from `a` and the one farthest from that line.
    let b = x
        .iter()
        .copied()
        .max_by(|p, q| (*p - a).length().total_cmp(&(*q - a).length()))
        .unwrap_or(a);
    let ab = b - a;
    let Some(n) = x
        .iter()
        .map(|&p| ab.cross(p - a))
        .max_by(|p, q| p.length().total_cmp(&q.length()))
        .and_then(|n| n.try_normalize())
    else {
        return true;
    };
    x.iter().all(|&p| (p - a).dot(n).abs() <= 1e-5 * extent)
}

/// Shortest path lengths (m) along the springs' rest lengths from vertex `from` (Dijkstra).
fn path_lengths(rest: &ClothRest, from: usize) -> Vec<Real> {
    #[derive(PartialEq)]
    struct Item(Real, usize);
    impl Eq for Item {}
    impl PartialOrd for Item {
        fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
            Some(self.cmp(o))
        }
    }
    impl Ord for Item {
        fn cmp(&self, o: &Self) -> Ordering {
            o.0.total_cmp(&self.0)
        }
    }
    let n = rest.rest_positions.len();
    let mut d = vec![Real::INFINITY; n];
    d[from] = 0.0;
    let mut heap = BinaryHeap::from([Item(0.0, from)]);
    while let Some(Item(di, i)) = heap.pop() {
        if di > d[i] {
            continue;
        }
        for s in rest.slots(i) {
            let j = rest.inc_other[s] as usize;
            let dj = di + rest.inc_rest[s];
            if dj < d[j] {
                d[j] = dj;
                heap.push(Item(dj, j));
            }
        }
    }
    d
}
