//! The broad phase of cloth self-contact, per feature: every vertex's motion over the substep
//! as a box (its start and end, grown by a margin); a dense spatial hash of the triangles'
//! boxes queried with each vertex's box (vertex–triangle pairs) and one of the edges' boxes
//! queried with each edge's box (edge–edge pairs); each pair reported once (in the cell that
//! holds the low corner of the two boxes' overlap), pairs sharing a vertex and pairs of
//! pinned vertices only skipped. Then an exact filter: a pair is kept only if its features
//! are closer than the thickness at the substep's start (a proximity) or could come within
//! the contact tolerance on the way, by a bound on the distance its vertices move relative to
//! one another (most pairs of a flat or gently curved cloth are neither: their boxes meet
//! only at a shared neighbour's corner).
//!
//! The pairs stay valid while every vertex's end stays within [`Candidates::slack`] of the end
//! it was found with ([`Candidates::holds`]): the boxes and the bound include that slack, so
//! impulses that move the ends a little do not need a new search.

use super::ccd::{closest, Kind, Pair};
use crate::math::{Real, Vector};
use crate::par::{self, Grain};

/// Boxes spanning more cells than this are kept out of the hash and tested against every query.
const BIG: usize = 512;
/// Queries per task of the broad phase.
const CHUNK: usize = 128;
const CELL: Real = 1.5;

/// The candidate pairs of a substep, in a fixed order (vertex–triangle by vertex, then
/// edge–edge by first edge), and the ends they were found with.
#[derive(Clone, Debug, Default)]
pub(super) struct Candidates {
    pub pairs: Vec<Pair>,
    /// The vertices' ends when the pairs were found.
    x1: Vec<Vector>,
    /// How far (m) an end may move from `x1` before the pairs must be found again.
    slack: Real,
    /// Whether the pairs were found around `x1` ([`Candidates::find`]'s `around`): they then
    /// hold for any motion that keeps every vertex within the slack of `x1`, over any
    /// number of substeps.
    pub around: bool,
    /// Scratch: the vertices', triangles' and edges' boxes and the triangles' hash.
    vbox: Vec<(Vector, Vector)>,
    tbox: Vec<(Vector, Vector)>,
    ebox: Vec<(Vector, Vector)>,
    u: Vec<Vector>,
    tris: BoxHash,
    /// Searches run (for the report).
    pub searches: usize,
}

/// A dense spatial hash of boxes: `start[h]..start[h + 1]` of `items` are the boxes of the
/// cells hashed to `h`, in box order; boxes over more than [`BIG`] cells are in `big`.
#[derive(Clone, Debug, Default)]
struct BoxHash {
    inv: Real,
    fill: Vec<u32>,
    mask: usize,
    start: Vec<u32>,
    items: Vec<Entry>,
    big: Vec<u32>,
}

/// A box in a bucket, stored there whole so that a query reads its buckets in sequence.
#[derive(Clone, Copy, Debug, Default)]
struct Entry {
    lo: Vector,
    hi: Vector,
    /// The cell of the box's low corner.
    low: [i32; 3],
    index: u32,
}

fn hash(c: [i32; 3]) -> usize {
    (c[0].wrapping_mul(73_856_093) ^ c[1].wrapping_mul(19_349_663) ^ c[2].wrapping_mul(83_492_791))
        as u32 as usize
}

impl BoxHash {
    fn key(&self, p: Vector) -> [i32; 3] {
        // Offset by a fraction of a cell, so that a sheet in a coordinate plane (a cloth built
        // flat at z = 0) does not lie on cell boundaries.
        (p * self.inv + Vector::splat(0.371)).to_array().map(|x| {
            // `floor` without a libm call (coordinates are far inside `i32`).
            let i = x as i32;
            i - (x < i as Real) as i32
        })
    }

    fn span(&self, lo: Vector, hi: Vector) -> ([i32; 3], [i32; 3], usize) {
        let (a, b) = (self.key(lo), self.key(hi));
        let n = (0..3).map(|k| (b[k] - a[k] + 1) as usize).product();
        (a, b, n)
    }

    fn cells(a: [i32; 3], b: [i32; 3], mut f: impl FnMut([i32; 3])) {
        for x in a[0]..=b[0] {
            for y in a[1]..=b[1] {
                for z in a[2]..=b[2] {
                    f([x, y, z]);
                }
            }
        }
    }

    /// Hashes `boxes` with cells of `cell` (m), reusing the buffers.
    fn rebuild(&mut self, boxes: &[(Vector, Vector)], cell: Real) {
        self.inv = 1.0 / cell;
        self.big.clear();
        let mut count = 0;
        for (i, &(lo, hi)) in boxes.iter().enumerate() {
            let n = self.span(lo, hi).2;
            if n > BIG {
                self.big.push(i as u32);
            } else {
                count += n;
            }
        }
        // As many buckets as entries.
        let mask = count.next_power_of_two().max(2) - 1;
        self.mask = mask;
        self.start.clear();
        self.start.resize(mask + 2, 0);
        for &(lo, hi) in boxes {
            let (a, b, n) = self.span(lo, hi);
            if n > BIG {
                continue;
            }
            Self::cells(a, b, |c| self.start[(hash(c) & mask) + 1] += 1);
        }
        for h in 1..self.start.len() {
            self.start[h] += self.start[h - 1];
        }
        self.fill.clear();
        self.fill.extend_from_slice(&self.start);
        self.items.clear();
        self.items
            .resize(self.start[mask + 1] as usize, Entry::default());
        for (i, &(lo, hi)) in boxes.iter().enumerate() {
            let (a, b, n) = self.span(lo, hi);
            if n > BIG {
                continue;
            }
            let e = Entry {
                lo,
                hi,
                low: a,
                index: i as u32,
            };
            Self::cells(a, b, |c| {
                let h = hash(c) & mask;
                self.items[self.fill[h] as usize] = e;
                self.fill[h] += 1;
            });
        }
    }

    /// Calls `f` once for every box meeting `(lo, hi)` (each reported from the cell that holds
    /// the low corner of the overlap, so no box twice), in a fixed order.
    fn for_each(&self, boxes: &[(Vector, Vector)], lo: Vector, hi: Vector, mut f: impl FnMut(u32)) {
        let meets = |i: u32| {
            let (blo, bhi) = boxes[i as usize];
            lo.cmple(bhi).all() && blo.cmple(hi).all()
        };
        let (a, b, n) = self.span(lo, hi);
        if n > BIG {
            (0..boxes.len() as u32).filter(|&i| meets(i)).for_each(f);
            return;
        }
        Self::cells(a, b, |c| {
            let h = hash(c) & self.mask;
            let items = &self.items[self.start[h] as usize..self.start[h + 1] as usize];
            let mut last = u32::MAX;
            for e in items {
                // A box hashed twice into one bucket sits there twice in a row; a box is
                // reported from the cell of the low corner of the overlap, `max(lo, box lo)`.
                if e.index == last
                    || a[0].max(e.low[0]) != c[0]
                    || a[1].max(e.low[1]) != c[1]
                    || a[2].max(e.low[2]) != c[2]
                {
                    continue;
                }
                last = e.index;
                if lo.cmple(e.hi).all() && e.lo.cmple(hi).all() {
                    f(e.index);
                }
            }
        });
        self.big.iter().copied().filter(|&i| meets(i)).for_each(f);
    }
}

/// The cloth's unique edges (each once, in order of first appearance in the triangles) and
/// which triangle owns each (the first it appears in): `owned[start[t]..start[t + 1]]` are
/// the edges triangle `t` owns.
#[derive(Clone, Debug, Default)]
pub(super) struct Topology {
    pub edges: Vec<[u32; 2]>,
    start: Vec<u32>,
    owned: Vec<u32>,
}

impl Topology {
    pub(super) fn new(triangles: &[[u32; 3]]) -> Topology {
        let mut seen = std::collections::HashSet::new();
        let mut top = Topology::default();
        top.start.push(0);
        for t in triangles {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                if seen.insert((a.min(b), a.max(b))) {
                    top.owned.push(top.edges.len() as u32);
                    top.edges.push([a, b]);
                }
            }
            top.start.push(top.owned.len() as u32);
        }
        top
    }

    fn owned(&self, t: usize) -> &[u32] {
        &self.owned[self.start[t] as usize..self.start[t + 1] as usize]
    }
}

/// What a search reads: the substep's start and (current) end, the inverse masses, the
/// triangles and edges, the thickness and tolerance (m).
pub(super) struct Features<'a> {
    pub x0: &'a [Vector],
    pub x1: &'a [Vector],
    pub inv_mass: &'a [Real],
    pub triangles: &'a [[u32; 3]],
    pub topology: &'a Topology,
    pub thickness: Real,
    pub eps: Real,
}

impl Candidates {
    /// The pairs of the motion from `f.x0` to `f.x1` that are closer than the thickness at
    /// the start or may come within `f.eps` on the way, with ends free to move by `slack` (m).
    ///
    /// With `around`, the pairs are instead every pair closer than the thickness, the
    /// tolerance and twice the slack at `f.x1` (which `f.x0` must be within the slack of):
    /// they then hold while every vertex stays within the slack of `f.x1`, for this substep
    /// and the next ones (a cloth at rest or moving slowly searches once in many substeps).
    pub(super) fn find(&mut self, f: &Features<'_>, slack: Real, around: bool) {
        self.searches += 1;
        let (x0, x1, inv_mass) = (f.x0, f.x1, f.inv_mass);
        let edges = &f.topology.edges;
        let grow = if around {
            Vector::splat(0.5 * (f.thickness + f.eps) + slack)
        } else {
            Vector::splat((0.5 * f.thickness).max(slack + 0.5 * f.eps))
        };
        self.vbox.clear();
        if around {
            self.vbox.extend(x1.iter().map(|b| (*b - grow, *b + grow)));
        } else {
            self.vbox.extend(
                x0.iter()
                    .zip(x1)
                    .map(|(a, b)| (a.min(*b) - grow, a.max(*b) + grow)),
            );
        }
        let vbox = &self.vbox;
        let union = |v: &[u32]| {
            v.iter().fold(
                (Vector::splat(Real::MAX), Vector::splat(Real::MIN)),
                |(l, h), &i| (l.min(vbox[i as usize].0), h.max(vbox[i as usize].1)),
            )
        };
        self.tbox.clear();
        self.tbox.extend(f.triangles.iter().map(|t| union(t)));
        self.ebox.clear();
        self.ebox.extend(edges.iter().map(|e| union(e)));
        // Cell: the mean edge length, at least twice the margin.
        let length: Real = edges
            .iter()
            .map(|e| (x1[e[0] as usize] - x1[e[1] as usize]).length())
            .sum();
        let cell = (CELL * length / edges.len().max(1) as Real)
            .max(4.0 * grow.x)
            .max(1e-6);
        self.tris.rebuild(&self.tbox, cell);
        // The exact filter: with every end within `slack` of `x1`, vertex `i` moves relative
        // to the pair's first vertex by at most `|u_i - u_0| + 2 slack` (`u = x1 - x0`), so a
        // pair farther apart at the start than those motions allow cannot touch.
        self.u.clear();
        self.u.extend(x0.iter().zip(x1).map(|(a, b)| *b - *a));
        let u = &self.u;
        let (t, eps) = (f.thickness, f.eps);
        let keep = |kind: Kind, v: [u32; 4]| -> bool {
            if !v.iter().any(|&i| inv_mass[i as usize] > 0.0) {
                return false;
            }
            let idx = v.map(|i| i as usize);
            if around {
                // Every point of either feature stays within the slack of where it is at
                // `x1`, so the distance falls by at most twice the slack.
                let p = idx.map(|i| x1[i] - x1[idx[0]]);
                let d = closest(kind, p).1.length();
                return d < (t + eps + 2.0 * slack) * 1.01 + 1e-6;
            }
            let p = idx.map(|i| x0[i] - x0[idx[0]]);
            let d0 = closest(kind, p).1.length();
            if d0 < t {
                return true;
            }
            let r = |k: usize| (u[idx[k]] - u[idx[0]]).length() + 2.0 * slack;
            let reach = match kind {
                Kind::VertexFace => r(1).max(r(2)).max(r(3)),
                Kind::EdgeEdge => r(1) + r(2).max(r(3)),
            };
            // A hundredth more, and a micrometre, for rounding.
            d0 < (eps + reach) * 1.01 + 1e-6
        };
        let (tris, tbox, ebox) = (&self.tris, &self.tbox, &self.ebox);
        let n = x0.len();
        let vf = par::filter_map(Grain::CHUNK, n.div_ceil(CHUNK), |chunk| {
            let mut out = Vec::new();
            for v in chunk * CHUNK..n.min((chunk + 1) * CHUNK) {
                let (lo, hi) = vbox[v];
                let v = v as u32;
                tris.for_each(tbox, lo, hi, |k| {
                    let tr = f.triangles[k as usize];
                    if tr.contains(&v) {
                        return;
                    }
                    let pv = [v, tr[0], tr[1], tr[2]];
                    if keep(Kind::VertexFace, pv) {
                        out.push(Pair {
                            kind: Kind::VertexFace,
                            v: pv,
                        });
                    }
                });
            }
            (!out.is_empty()).then_some(out)
        });
        // Edges against edges: each edge's box against the triangles' hash, then the edges
        // the triangles found own (an edge's box lies inside its triangle's).
        let m = edges.len();
        let ee = par::filter_map(Grain::CHUNK, m.div_ceil(CHUNK), |chunk| {
            let mut out = Vec::new();
            for a in chunk * CHUNK..m.min((chunk + 1) * CHUNK) {
                let (lo, hi) = ebox[a];
                let ea = edges[a];
                tris.for_each(tbox, lo, hi, |k| {
                    for &b in f.topology.owned(k as usize) {
                        if (b as usize) <= a {
                            continue;
                        }
                        let eb = edges[b as usize];
                        if eb.contains(&ea[0]) || eb.contains(&ea[1]) {
                            continue;
                        }
                        let (blo, bhi) = ebox[b as usize];
                        if !(lo.cmple(bhi).all() && blo.cmple(hi).all()) {
                            continue;
                        }
                        let pv = [ea[0], ea[1], eb[0], eb[1]];
                        if keep(Kind::EdgeEdge, pv) {
                            out.push(Pair {
                                kind: Kind::EdgeEdge,
                                v: pv,
                            });
                        }
                    }
                });
            }
            (!out.is_empty()).then_some(out)
        });
        self.pairs.clear();
        self.pairs.extend(vf.into_iter().flatten());
        self.pairs.extend(ee.into_iter().flatten());
        self.x1.clear();
        self.x1.extend_from_slice(x1);
        self.slack = slack;
        self.around = around;
    }

    /// Whether the pairs still hold every pair that can come within the tolerance on the way
    /// from the substep's start to `x1`: every end within the slack of the one they were
    /// found with.
    pub(super) fn holds(&self, x1: &[Vector]) -> bool {
        let s2 = self.slack * self.slack;
        self.x1.len() == x1.len()
            && x1
                .iter()
                .zip(&self.x1)
                .all(|(a, b)| (*a - *b).length_squared() <= s2)
    }
}
