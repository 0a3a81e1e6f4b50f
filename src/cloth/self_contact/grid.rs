//! The broad phase of cloth self-contact: every vertex's motion over the substep, less the
//! cloth's mean motion, as a box (its start and end, grown by a margin), a dense spatial hash of the triangles' boxes (the
//! union of their vertices'), and one query per triangle: for each pair of triangles whose
//! boxes meet (each reported once, from the cell that holds the low corner of the boxes'
//! overlap), the vertices and edges each owns (a vertex or an edge is owned by the first
//! triangle it appears in) against the other's triangle and owned edges, pairs sharing a
//! vertex and pairs of pinned vertices only skipped. Then an exact filter: a pair is kept
//! only if its features are closer than the thickness at the substep's start (a proximity)
//! or could come within the contact tolerance on the way, by a bound on the distance its
//! vertices move relative to one another (most pairs of a smooth sheet are neither: their
//! boxes meet only where the triangles are neighbours).
//!
//! The pairs stay valid while every vertex's end stays within [`Candidates::holds`]'s slack
//! of the end it was found with: the boxes and the bound include that slack, so impulses
//! that move the ends a little do not need a new search, and [`Candidates::update`] finds
//! again only the pairs of the triangles whose vertices moved farther.

use super::ccd::{closest, Kind, Pair};
use crate::math::{Real, Vector};
use crate::par::{self, Grain};

/// Boxes spanning more cells than this are kept out of the hash and tested against every query.
const BIG: usize = 512;
/// Queries per task of the broad phase.
const CHUNK: usize = 128;
const CELL: Real = 1.5;
/// A local update runs while fewer than one vertex in this many moved beyond the slack.
const LOCAL: usize = 8;

/// The candidate pairs of a substep, in a fixed order (vertex–triangle by vertex, then
/// edge–edge by first edge), and the ends they were found with.
#[derive(Clone, Debug, Default)]
pub(super) struct Candidates {
    pub pairs: Vec<Pair>,
    /// The vertices' ends when the pairs were found.
    x1: Vec<Vector>,
    /// How far (m) an end may move from `x1` before the pairs must be found again.
    slack: Real,
    /// The common motion (m) taken out of every vertex's motion box: the mean motion over the
    /// substep (zero around the ends). Whether two features come close depends only on their
    /// vertices' relative motion, which a common motion does not change, so the boxes of the
    /// motions `x0 -> x1 - shift` meet wherever those of `x0 -> x1` had to; a cloth falling
    /// or flying as a whole then has boxes about the size of its triangles, not of its flight.
    shift: Vector,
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
    /// The triangles whose boxes in `tris` are out of date (moved since the search), as
    /// flags and in order.
    stale: Vec<bool>,
    stale_list: Vec<u32>,
    /// Searches and local updates run (for the report).
    pub searches: usize,
    pub updates: usize,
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
    ///
    /// Only boxes of index `from` or above are reported.
    fn for_each(
        &self,
        boxes: &[(Vector, Vector)],
        (lo, hi): (Vector, Vector),
        from: u32,
        mut f: impl FnMut(u32),
    ) {
        let meets = |i: u32| {
            let (blo, bhi) = boxes[i as usize];
            i >= from && lo.cmple(bhi).all() && blo.cmple(hi).all()
        };
        let (a, b, n) = self.span(lo, hi);
        if n > BIG {
            (0..boxes.len() as u32).filter(|&i| meets(i)).for_each(f);
            return;
        }
        Self::cells(a, b, |c| {
            let h = hash(c) & self.mask;
            let items = &self.items[self.start[h] as usize..self.start[h + 1] as usize];
            // A bucket's boxes are in index order: skip those below `from` at once.
            let items = &items[items.partition_point(|e| e.index < from)..];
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
    /// Per triangle, bit `k`: it owns the vertex `t[k]` (the first triangle it appears in).
    vertices: Vec<u8>,
}

impl Topology {
    pub(super) fn new(triangles: &[[u32; 3]]) -> Topology {
        let mut seen = std::collections::HashSet::new();
        let mut vseen = std::collections::HashSet::new();
        let mut top = Topology::default();
        top.start.push(0);
        for t in triangles {
            let mut bits = 0u8;
            for (k, &v) in t.iter().enumerate() {
                if vseen.insert(v) {
                    bits |= 1 << k;
                }
            }
            top.vertices.push(bits);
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

/// What the pair generator reads (see [`Candidates::find`]).
struct Scan<'a> {
    x0: &'a [Vector],
    /// The ends the pairs are found with.
    x1: &'a [Vector],
    /// `x1 - x0`.
    u: &'a [Vector],
    inv_mass: &'a [Real],
    triangles: &'a [[u32; 3]],
    top: &'a Topology,
    vbox: &'a [(Vector, Vector)],
    tbox: &'a [(Vector, Vector)],
    ebox: &'a [(Vector, Vector)],
    thickness: Real,
    eps: Real,
    slack: Real,
    around: bool,
}

fn meets((l, h): (Vector, Vector), (bl, bh): (Vector, Vector)) -> bool {
    l.cmple(bh).all() && bl.cmple(h).all()
}

impl Scan<'_> {
    /// The exact filter. Found for a substep: with every end within the slack of `x1`,
    /// vertex `i` moves relative to the pair's first vertex by at most `|u_i - u_0| + 2
    /// slack`, so a pair farther apart at the start than those motions allow cannot touch
    /// (and one closer than the thickness there is a proximity). Found around `x1`: every
    /// point of either feature stays within the slack of where it is at `x1`, so the distance
    /// falls by at most twice the slack.
    fn keep(&self, kind: Kind, v: [u32; 4]) -> bool {
        if !v.iter().any(|&i| self.inv_mass[i as usize] > 0.0) {
            return false;
        }
        let idx = v.map(|i| i as usize);
        let (t, eps, slack) = (self.thickness, self.eps, self.slack);
        if self.around {
            let p = idx.map(|i| self.x1[i] - self.x1[idx[0]]);
            let reach = (t + eps + 2.0 * slack) * 1.01 + 1e-6;
            return closest(kind, p).1.length() < reach;
        }
        let u = self.u;
        let r = |k: usize| (u[idx[k]] - u[idx[0]]).length() + 2.0 * slack;
        let reach = match kind {
            Kind::VertexFace => r(1).max(r(2)).max(r(3)),
            Kind::EdgeEdge => r(1) + r(2).max(r(3)),
        };
        // A hundredth more, and a micrometre, for rounding; closer than the thickness at the
        // start is a proximity.
        let reach = ((eps + reach) * 1.01 + 1e-6).max(t);
        let p = idx.map(|i| self.x0[i] - self.x0[idx[0]]);
        closest(kind, p).1.length() < reach
    }

    /// The pairs of the triangles `a` and `b` (whose boxes meet): the vertices each owns
    /// against the other, and the edges each owns against the other's; with `only`, just
    /// the pairs with a vertex it marks.
    fn pairs_of(&self, a: usize, b: usize, only: Option<&[bool]>, out: &mut Vec<Pair>) {
        let (ta, tb) = (self.triangles[a], self.triangles[b]);
        let wanted = |v: &[u32; 4]| only.is_none_or(|m| v.iter().any(|&i| m[i as usize]));
        for (s, bits, face, fb) in [
            (ta, self.top.vertices[a], tb, b),
            (tb, self.top.vertices[b], ta, a),
        ] {
            let mut bits = bits;
            while bits != 0 {
                let k = bits.trailing_zeros() as usize;
                bits &= bits - 1;
                let v = s[k];
                if face.contains(&v) || !meets(self.vbox[v as usize], self.tbox[fb]) {
                    continue;
                }
                let pv = [v, face[0], face[1], face[2]];
                if wanted(&pv) && self.keep(Kind::VertexFace, pv) {
                    out.push(Pair {
                        kind: Kind::VertexFace,
                        v: pv,
                    });
                }
            }
        }
        let edges = &self.top.edges;
        for &ea in self.top.owned(a) {
            let (ia, eab) = (ea as usize, edges[ea as usize]);
            for &eb in self.top.owned(b) {
                let (ib, ebb) = (eb as usize, edges[eb as usize]);
                if ebb.contains(&eab[0])
                    || ebb.contains(&eab[1])
                    || !meets(self.ebox[ia], self.ebox[ib])
                {
                    continue;
                }
                // The edge of the lower index first, whichever triangle was queried.
                let pv = if ia < ib {
                    [eab[0], eab[1], ebb[0], ebb[1]]
                } else {
                    [ebb[0], ebb[1], eab[0], eab[1]]
                };
                if wanted(&pv) && self.keep(Kind::EdgeEdge, pv) {
                    out.push(Pair {
                        kind: Kind::EdgeEdge,
                        v: pv,
                    });
                }
            }
        }
    }
}

impl Candidates {
    fn grow(f: &Features<'_>, slack: Real, around: bool) -> Real {
        if around {
            0.5 * (f.thickness + f.eps) + slack
        } else {
            (0.5 * f.thickness).max(slack + 0.5 * f.eps)
        }
    }

    fn vertex_box(&self, x0: Vector, x1: Vector, g: Real) -> (Vector, Vector) {
        let g = Vector::splat(g);
        if self.around {
            (x1 - g, x1 + g)
        } else {
            let x1 = x1 - self.shift;
            (x0.min(x1) - g, x0.max(x1) + g)
        }
    }

    fn union(vbox: &[(Vector, Vector)], v: &[u32]) -> (Vector, Vector) {
        v.iter().fold(
            (Vector::splat(Real::MAX), Vector::splat(Real::MIN)),
            |(l, h), &i| (l.min(vbox[i as usize].0), h.max(vbox[i as usize].1)),
        )
    }

    fn scan<'a>(&'a self, f: &Features<'a>) -> Scan<'a> {
        Scan {
            x0: f.x0,
            x1: &self.x1,
            u: &self.u,
            inv_mass: f.inv_mass,
            triangles: f.triangles,
            top: f.topology,
            vbox: &self.vbox,
            tbox: &self.tbox,
            ebox: &self.ebox,
            thickness: f.thickness,
            eps: f.eps,
            slack: self.slack,
            around: self.around,
        }
    }

    /// The pairs of the motion from `f.x0` to `f.x1` that are closer than the thickness at
    /// the start or may come within `f.eps` on the way, with ends free to move by `slack` (m).
    ///
    /// With `around`, the pairs are instead every pair closer than the thickness, the
    /// tolerance and twice the slack at `f.x1` (which `f.x0` must be within the slack of):
    /// they then hold while every vertex stays within the slack of `f.x1`, for this substep
    /// and the next ones (a cloth at rest or moving slowly searches once in many substeps).
    ///
    /// Every triangle's box is tested against the hash of the triangles' boxes: for each
    /// pair of triangles whose boxes meet (once, from the lower index), the vertices each
    /// owns against the other, and the edges each owns against the other's (a vertex's and an
    /// edge's box lie inside the box of the triangle that owns it, so no pair is missed).
    pub(super) fn find(&mut self, f: &Features<'_>, slack: Real, around: bool) {
        self.searches += 1;
        let (x0, x1) = (f.x0, f.x1);
        self.slack = slack;
        self.around = around;
        self.x1.clear();
        self.x1.extend_from_slice(x1);
        self.u.clear();
        self.u.extend(x0.iter().zip(x1).map(|(a, b)| *b - *a));
        // The mean motion, summed in vertex order (the same for any thread count).
        self.shift = if around || self.u.is_empty() {
            Vector::ZERO
        } else {
            self.u.iter().copied().sum::<Vector>() / self.u.len() as Real
        };
        let edges = &f.topology.edges;
        let g = Self::grow(f, slack, around);
        let vbox: Vec<(Vector, Vector)> = x0
            .iter()
            .zip(x1)
            .map(|(a, b)| self.vertex_box(*a, *b, g))
            .collect();
        self.vbox = vbox;
        self.tbox.clear();
        self.tbox
            .extend(f.triangles.iter().map(|t| Self::union(&self.vbox, t)));
        self.ebox.clear();
        self.ebox
            .extend(edges.iter().map(|e| Self::union(&self.vbox, e)));
        // Cell: 1.5 times the mean edge length (measured best), at least twice the margin.
        let length: Real = edges
            .iter()
            .map(|e| (x1[e[0] as usize] - x1[e[1] as usize]).length())
            .sum();
        let cell = (CELL * length / edges.len().max(1) as Real)
            .max(4.0 * g)
            .max(1e-6);
        self.tris.rebuild(&self.tbox, cell);
        self.stale.clear();
        self.stale.resize(f.triangles.len(), false);
        self.stale_list.clear();
        let scan = self.scan(f);
        let tris = &self.tris;
        let nt = f.triangles.len();
        let found = par::filter_map(Grain::CHUNK, nt.div_ceil(CHUNK), |chunk| {
            let mut out = Vec::new();
            for a in chunk * CHUNK..nt.min((chunk + 1) * CHUNK) {
                tris.for_each(scan.tbox, scan.tbox[a], a as u32 + 1, |b| {
                    scan.pairs_of(a, b as usize, None, &mut out);
                });
            }
            (!out.is_empty()).then_some(out)
        });
        self.pairs.clear();
        self.pairs.extend(found.into_iter().flatten());
    }

    /// Brings the pairs up to date with the ends `f.x1` when few vertices moved beyond the
    /// slack (a search otherwise, or when the pairs were found around the ends): the pairs
    /// with a vertex that moved are dropped and found again, from the triangles with such a
    /// vertex, against the hash (for the triangles whose boxes it holds are still valid) and
    /// against a small hash of the triangles whose boxes changed since the search.
    pub(super) fn update(&mut self, f: &Features<'_>) {
        let s2 = self.slack * self.slack;
        let moved: Vec<bool> =
            f.x1.iter()
                .zip(&self.x1)
                .map(|(a, b)| (*a - *b).length_squared() > s2)
                .collect();
        let count = moved.iter().filter(|&&m| m).count();
        if self.around || self.x1.len() != f.x1.len() || count * LOCAL > f.x1.len() {
            let (slack, around) = (self.slack, false);
            self.find(f, slack, around);
            return;
        }
        self.updates += 1;
        let g = Self::grow(f, self.slack, false);
        for i in (0..moved.len()).filter(|&i| moved[i]) {
            self.x1[i] = f.x1[i];
            self.u[i] = f.x1[i] - f.x0[i];
            self.vbox[i] = self.vertex_box(f.x0[i], f.x1[i], g);
        }
        let affected: Vec<u32> = (0..f.triangles.len() as u32)
            .filter(|&t| f.triangles[t as usize].iter().any(|&i| moved[i as usize]))
            .collect();
        for &t in &affected {
            let t = t as usize;
            self.tbox[t] = Self::union(&self.vbox, &f.triangles[t]);
            for &e in f.topology.owned(t) {
                self.ebox[e as usize] = Self::union(&self.vbox, &f.topology.edges[e as usize]);
            }
            if !std::mem::replace(&mut self.stale[t], true) {
                self.stale_list.push(t as u32);
            }
        }
        // Edges owned by an unaffected triangle but with a moved end cannot exist (an edge's
        // ends are corners of its owner), so the boxes above are all that changed.
        self.pairs
            .retain(|p| !p.v.iter().any(|&i| moved[i as usize]));
        let stale_boxes: Vec<(Vector, Vector)> = self
            .stale_list
            .iter()
            .map(|&t| self.tbox[t as usize])
            .collect();
        let mut local = BoxHash::default();
        local.rebuild(&stale_boxes, 1.0 / self.tris.inv);
        let scan = self.scan(f);
        let (tris, stale, list) = (&self.tris, &self.stale, &self.stale_list);
        let is_affected = |t: usize| f.triangles[t].iter().any(|&i| moved[i as usize]);
        let found = par::filter_map(Grain::CHUNK, affected.len().div_ceil(CHUNK), |chunk| {
            let mut out = Vec::new();
            for &a in &affected[chunk * CHUNK..affected.len().min((chunk + 1) * CHUNK)] {
                let a = a as usize;
                let bounds = scan.tbox[a];
                // Triangles whose boxes in the hash are valid.
                tris.for_each(scan.tbox, bounds, 0, |b| {
                    if !stale[b as usize] {
                        scan.pairs_of(a, b as usize, Some(&moved), &mut out);
                    }
                });
                // The others, with their boxes now; two affected ones from the lower index.
                local.for_each(&stale_boxes, bounds, 0, |k| {
                    let b = list[k as usize] as usize;
                    if b != a && (b > a || !is_affected(b)) {
                        scan.pairs_of(a, b, Some(&moved), &mut out);
                    }
                });
            }
            (!out.is_empty()).then_some(out)
        });
        self.pairs.extend(found.into_iter().flatten());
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

#[cfg(test)]
mod tests {
    use super::super::ccd::tests::Rng;
    use super::super::ccd::{proximity, time_of_impact};
    use super::*;

    /// Every pair that is a proximity at `x0` or collides on the way to `x1`, by testing all
    /// pairs.
    fn relevant(
        x0: &[Vector],
        x1: &[Vector],
        tris: &[[u32; 3]],
        top: &Topology,
        t: Real,
        eps: Real,
    ) -> Vec<Pair> {
        let mut out = Vec::new();
        let mut test = |kind: Kind, v: [u32; 4]| {
            let (a, b) = (v.map(|i| x0[i as usize]), v.map(|i| x1[i as usize]));
            if proximity(kind, a, b, t).is_some() || time_of_impact(kind, a, b, eps).is_some() {
                out.push(Pair { kind, v });
            }
        };
        for v in 0..x0.len() as u32 {
            for tr in tris {
                if !tr.contains(&v) {
                    test(Kind::VertexFace, [v, tr[0], tr[1], tr[2]]);
                }
            }
        }
        for (i, ea) in top.edges.iter().enumerate() {
            for eb in &top.edges[i + 1..] {
                if !eb.contains(&ea[0]) && !eb.contains(&ea[1]) {
                    test(Kind::EdgeEdge, [ea[0], ea[1], eb[0], eb[1]]);
                }
            }
        }
        out
    }

    fn missing(cand: &Candidates, want: &[Pair]) -> usize {
        want.iter().filter(|p| !cand.pairs.contains(p)).count()
    }

    /// A crumpled 12 x 12 sheet moving at random (and, but in the first round, as a whole):
    /// the search, a local update after some
    /// ends moved beyond the slack, and a search around the end miss no pair that is a
    /// proximity or a collision.
    #[test]
    fn searches_and_updates_miss_no_pair() {
        let n = 12;
        let mut rng = Rng(0x2545_f491_4f6c_dd1d);
        let s = 0.02;
        let mut x0 = Vec::new();
        for j in 0..n {
            for i in 0..n {
                // Folded over itself along x, so layers lie close.
                let (u, v) = (i as Real * s, j as Real * s);
                let fold = if u < 0.11 { u } else { 0.22 - u };
                let z = if u < 0.11 { 0.0 } else { 0.012 };
                x0.push(Vector::new(fold, v, z) + rng.vec(0.002));
            }
        }
        let mut tris = Vec::new();
        for j in 0..n - 1 {
            for i in 0..n - 1 {
                let a = (j * n + i) as u32;
                tris.push([a, a + 1, a + n as u32 + 1]);
                tris.push([a, a + n as u32 + 1, a + n as u32]);
            }
        }
        let top = Topology::new(&tris);
        let inv_mass = vec![1.0; x0.len()];
        let (t, eps) = (0.008, 0.00008);
        let slack = 0.45 * t;
        let mut total = 0;
        for round in 0..4 {
            // From the second round, with a common motion (taken out of the boxes) of up
            // to 15 cm: several times the triangles' size.
            let common = Vector::new(0.02, -0.05, 0.03) * round as Real;
            let x1: Vec<Vector> = x0.iter().map(|p| *p + common + rng.vec(0.01)).collect();
            let f = Features {
                x0: &x0,
                x1: &x1,
                inv_mass: &inv_mass,
                triangles: &tris,
                topology: &top,
                thickness: t,
                eps,
            };
            let mut cand = Candidates::default();
            cand.find(&f, slack, false);
            let want = relevant(&x0, &x1, &tris, &top, t, eps);
            total += want.len();
            assert_eq!(missing(&cand, &want), 0, "search, round {round}");
            // A few ends moved beyond the slack.
            let mut x2 = x1.clone();
            for k in 0..6 {
                x2[(k * 23 + round * 7) % x0.len()] += rng.vec(0.02);
            }
            let f2 = Features { x1: &x2, ..f };
            cand.update(&f2);
            assert_eq!(cand.updates, 1, "round {round}");
            let want = relevant(&x0, &x2, &tris, &top, t, eps);
            assert_eq!(missing(&cand, &want), 0, "update, round {round}");
            // Around the end: a small motion, then others within the slack of the end.
            let x3: Vec<Vector> = x1.iter().map(|p| *p + rng.vec(0.0009)).collect();
            let f3 = Features {
                x0: &x1,
                x1: &x3,
                ..f
            };
            cand.find(&f3, slack, true);
            let x4: Vec<Vector> = x3.iter().map(|p| *p + rng.vec(0.0009)).collect();
            let want = relevant(&x3, &x4, &tris, &top, t, eps);
            assert!(cand.holds(&x3) && cand.holds(&x4));
            assert_eq!(missing(&cand, &want), 0, "around, round {round}");
        }
        assert!(total > 100, "{total} relevant pairs");
    }
}
