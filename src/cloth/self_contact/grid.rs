//! The broad phase of cloth self-contact: every vertex's motion over the substep as a box
//! (its start and end, grown by a margin), a dense spatial hash of the triangles' and edges'
//! boxes (the union of their vertices'), and the vertex–triangle and edge–edge pairs whose
//! boxes meet, skipping pairs that share a vertex and pairs of pinned vertices only.
//!
//! The pairs stay valid while every vertex's end stays inside its box less the contact
//! tolerance ([`Candidates::holds`]): two features whose boxes do not meet cannot then come
//! within that tolerance, so impulses that move the ends a little do not need a new search.

use super::ccd::{Kind, Pair};
use crate::math::{Real, Vector};
use crate::par::{self, Grain};

/// Boxes spanning more cells than this are kept out of the hash and tested against every query.
const BIG: usize = 512;
/// Queries per task of the broad phase.
const CHUNK: usize = 128;

/// The candidate pairs of a substep, in a fixed order (vertex–triangle by vertex, then
/// edge–edge by first edge; each list sorted), and the vertex boxes they were found with.
#[derive(Default)]
pub(super) struct Candidates {
    pub pairs: Vec<Pair>,
    lo: Vec<Vector>,
    hi: Vec<Vector>,
}

/// A dense spatial hash of boxes: `start[h]..start[h + 1]` of `items` are the boxes of the
/// cells hashed to `h`, in box order; boxes over more than [`BIG`] cells are in `big`.
struct BoxHash {
    cell: Real,
    mask: usize,
    start: Vec<u32>,
    items: Vec<u32>,
    big: Vec<u32>,
}

fn hash(c: [i32; 3]) -> usize {
    (c[0].wrapping_mul(73_856_093) ^ c[1].wrapping_mul(19_349_663) ^ c[2].wrapping_mul(83_492_791))
        as u32 as usize
}

impl BoxHash {
    fn key(&self, p: Vector) -> [i32; 3] {
        // Offset by a fraction of a cell, so that a sheet in a coordinate plane (a cloth built
        // flat at z = 0) does not lie on cell boundaries.
        (p / self.cell + Vector::splat(0.371))
            .floor()
            .to_array()
            .map(|x| x as i32)
    }

    fn span(&self, lo: Vector, hi: Vector) -> ([i32; 3], [i32; 3], usize) {
        let (a, b) = (self.key(lo), self.key(hi));
        let n = (0..3).map(|k| (b[k] - a[k] + 1) as usize).product();
        (a, b, n)
    }

    fn cells(a: [i32; 3], b: [i32; 3]) -> impl Iterator<Item = [i32; 3]> {
        (a[0]..=b[0]).flat_map(move |x| {
            (a[1]..=b[1]).flat_map(move |y| (a[2]..=b[2]).map(move |z| [x, y, z]))
        })
    }

    fn new(boxes: &[(Vector, Vector)], cell: Real) -> BoxHash {
        let mut g = BoxHash {
            cell,
            mask: 0,
            start: Vec::new(),
            items: Vec::new(),
            big: Vec::new(),
        };
        let mut count = 0;
        for (i, &(lo, hi)) in boxes.iter().enumerate() {
            let n = g.span(lo, hi).2;
            if n > BIG {
                g.big.push(i as u32);
            } else {
                count += n;
            }
        }
        // Twice as many buckets as entries.
        let mask = (2 * count).next_power_of_two() - 1;
        g.mask = mask;
        g.start = vec![0; mask + 2];
        for &(lo, hi) in boxes {
            let (a, b, n) = g.span(lo, hi);
            if n > BIG {
                continue;
            }
            for c in Self::cells(a, b) {
                g.start[(hash(c) & mask) + 1] += 1;
            }
        }
        for h in 1..g.start.len() {
            g.start[h] += g.start[h - 1];
        }
        let mut fill = g.start.clone();
        g.items = vec![0; g.start[mask + 1] as usize];
        for (i, &(lo, hi)) in boxes.iter().enumerate() {
            let (a, b, n) = g.span(lo, hi);
            if n > BIG {
                continue;
            }
            for c in Self::cells(a, b) {
                let h = hash(c) & mask;
                g.items[fill[h] as usize] = i as u32;
                fill[h] += 1;
            }
        }
        g
    }

    /// The boxes meeting `(lo, hi)` for which `keep` holds, sorted without repeats, into `out`.
    fn query(
        &self,
        boxes: &[(Vector, Vector)],
        lo: Vector,
        hi: Vector,
        keep: impl Fn(u32) -> bool,
        out: &mut Vec<u32>,
    ) {
        out.clear();
        let meets = |i: u32| {
            let (blo, bhi) = boxes[i as usize];
            lo.cmple(bhi).all() && blo.cmple(hi).all() && keep(i)
        };
        let (a, b, n) = self.span(lo, hi);
        if n > BIG {
            out.extend((0..boxes.len() as u32).filter(|&i| meets(i)));
            return;
        }
        for c in Self::cells(a, b) {
            let h = hash(c) & self.mask;
            let items = &self.items[self.start[h] as usize..self.start[h + 1] as usize];

            out.extend(items.iter().copied().filter(|&i| meets(i)));
        }
        out.extend(self.big.iter().copied().filter(|&i| meets(i)));
        out.sort_unstable();
        out.dedup();
    }
}

/// Which of its vertices and edges (`t[k]`, and `t[k] t[k + 1]`) each triangle owns: the
/// first triangle a vertex or an edge belongs to, so that a pair of triangles whose boxes meet
/// yields each vertex–triangle and edge–edge pair exactly once.
#[derive(Clone, Debug, Default)]
pub(super) struct Ownership {
    /// Per triangle: bit `k` the vertex `t[k]`, bit `3 + k` the edge `t[k] t[(k + 1) % 3]`.
    owns: Vec<u8>,
}

impl Ownership {
    pub(super) fn new(triangles: &[[u32; 3]], vertices: usize) -> Ownership {
        let mut seen = vec![false; vertices];
        let mut edges = std::collections::HashSet::new();
        let owns = triangles
            .iter()
            .map(|t| {
                let mut bits = 0u8;
                for k in 0..3 {
                    if !std::mem::replace(&mut seen[t[k] as usize], true) {
                        bits |= 1 << k;
                    }
                    let (a, b) = (t[k], t[(k + 1) % 3]);
                    if edges.insert((a.min(b), a.max(b))) {
                        bits |= 1 << (3 + k);
                    }
                }
                bits
            })
            .collect();
        Ownership { owns }
    }

    pub(super) fn is_empty(&self) -> bool {
        self.owns.is_empty()
    }
}

impl Candidates {
    /// The pairs of the motion from `x0` to `x1`, every vertex's box grown by `grow` (m).
    pub(super) fn find(
        &mut self,
        x0: &[Vector],
        x1: &[Vector],
        inv_mass: &[Real],
        triangles: &[[u32; 3]],
        own: &Ownership,
        grow: Real,
    ) {
        let g = Vector::splat(grow);
        self.lo.clear();
        self.hi.clear();
        self.lo
            .extend(x0.iter().zip(x1).map(|(a, b)| a.min(*b) - g));
        self.hi
            .extend(x0.iter().zip(x1).map(|(a, b)| a.max(*b) + g));
        let (lo, hi) = (&self.lo, &self.hi);
        let union = |v: &[u32]| {
            v.iter().fold(
                (Vector::splat(Real::MAX), Vector::splat(Real::MIN)),
                |(l, h), &i| (l.min(lo[i as usize]), h.max(hi[i as usize])),
            )
        };
        let boxes: Vec<(Vector, Vector)> = triangles.iter().map(|t| union(t)).collect();
        // Cell: the mean edge length, at least twice the margin.
        let length: Real = triangles
            .iter()
            .map(|t| (x1[t[0] as usize] - x1[t[1] as usize]).length())
            .sum();
        let cell = (length / triangles.len().max(1) as Real)
            .max(2.0 * grow)
            .max(1e-6);
        let grid = BoxHash::new(&boxes, cell);
        let meets = |(l, h): (Vector, Vector), (bl, bh): (Vector, Vector)| {
            l.cmple(bh).all() && bl.cmple(h).all()
        };
        let free = |v: &[u32]| v.iter().any(|&i| inv_mass[i as usize] > 0.0);
        let found = par::filter_map(Grain::CHUNK, triangles.len().div_ceil(CHUNK), |chunk| {
            let mut near = Vec::new();
            let mut out = Vec::new();
            for a in chunk * CHUNK..triangles.len().min((chunk + 1) * CHUNK) {
                let ta = triangles[a];
                grid.query(
                    &boxes,
                    boxes[a].0,
                    boxes[a].1,
                    |b| b as usize > a,
                    &mut near,
                );
                for &b in &near {
                    let b = b as usize;
                    let tb = triangles[b];
                    // Vertices against faces, both ways.
                    for (s, f, bits, fb) in [
                        (ta, tb, own.owns[a], boxes[b]),
                        (tb, ta, own.owns[b], boxes[a]),
                    ] {
                        for (k, &v) in s.iter().enumerate() {
                            if bits & (1 << k) == 0 || f.contains(&v) {
                                continue;
                            }
                            if meets((lo[v as usize], hi[v as usize]), fb)
                                && free(&[v, f[0], f[1], f[2]])
                            {
                                out.push(Pair {
                                    kind: Kind::VertexFace,
                                    v: [v, f[0], f[1], f[2]],
                                });
                            }
                        }
                    }
                    // Edges against edges.
                    for i in 0..3 {
                        if own.owns[a] & (1 << (3 + i)) == 0 {
                            continue;
                        }
                        let ea = [ta[i], ta[(i + 1) % 3]];
                        let box_a = union(&ea);
                        for j in 0..3 {
                            if own.owns[b] & (1 << (3 + j)) == 0 {
                                continue;
                            }
                            let eb = [tb[j], tb[(j + 1) % 3]];
                            if eb.contains(&ea[0]) || eb.contains(&ea[1]) {
                                continue;
                            }
                            if meets(box_a, union(&eb)) && free(&[ea[0], ea[1], eb[0], eb[1]]) {
                                out.push(Pair {
                                    kind: Kind::EdgeEdge,
                                    v: [ea[0], ea[1], eb[0], eb[1]],
                                });
                            }
                        }
                    }
                }
            }
            (!out.is_empty()).then_some(out)
        });
        self.pairs.clear();
        self.pairs.extend(found.into_iter().flatten());
    }

    /// Whether the pairs still hold every pair that can come within `eps` on the way from the
    /// boxes' starts to `x1`.
    pub(super) fn holds(&self, x1: &[Vector], eps: Real) -> bool {
        let e = Vector::splat(eps);
        x1.iter()
            .zip(self.lo.iter().zip(&self.hi))
            .all(|(x, (lo, hi))| (*lo + e).cmple(*x).all() && x.cmple(*hi - e).all())
    }
}
