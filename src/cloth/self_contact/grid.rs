//! The broad phase of cloth self-contact: every vertex's motion over the substep, less the
//! cloth's mean motion, as a box (its start and end, grown by a margin), the triangles' boxes
//! (the union of their vertices') refit into a tree of patches built once from the rest shape
//! ([`bvh`](super::bvh)), and the tree tested against itself: the patches whose normal cone
//! and outline show they are flat are skipped (they cannot touch themselves), and for each
//! pair of triangles whose boxes meet (each visited once), the vertices and edges each owns
//! (a vertex or an edge is owned by the first triangle it appears in) against the other's
//! triangle and owned edges, pairs sharing a vertex and pairs of pinned vertices only skipped.
//! Then an exact filter: a pair is kept only if its features are closer than the thickness
//! at the substep's start (a proximity) or could come within the contact tolerance on the
//! way, by a bound on the distance its vertices move relative to one another (most pairs of
//! a smooth sheet are neither: their boxes meet only where the triangles are neighbours).
//!
//! The pairs stay valid while every vertex's end stays within [`Candidates::holds`]'s slack
//! of the end it was found with: the boxes and the bound include that slack, so impulses
//! that move the ends a little do not need a new search, and [`Candidates::update`] finds
//! again only the pairs of the triangles whose vertices moved farther. The skipped patches
//! are tested again ([`Candidates::verify`]) at every detection after the pass moved their
//! vertices, and searched when no longer flat.

use super::bvh::{triangle_normals, Cone, Tree, LEAF, MIN_SKIP};
use super::ccd::{closest, Kind, Pair};
use super::stars::Stars;
use crate::math::{Real, Vector};
use crate::par::{self, Grain};

/// Work items of a search, at least (the tree is split until then).
const TASKS: usize = 64;
/// Triangles per task of a local update.
const CHUNK: usize = 128;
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
    /// Scratch: the vertices', triangles', edges' and tree nodes' boxes.
    vbox: Vec<(Vector, Vector)>,
    tbox: Vec<(Vector, Vector)>,
    ebox: Vec<(Vector, Vector)>,
    nbox: Vec<(Vector, Vector)>,
    /// The triangles' and the tree nodes' boxes of the start and the end and mean motions.
    tmb: Vec<Sweep>,
    nmb: Vec<Sweep>,
    u: Vec<Vector>,
    /// The triangles' control normals and the nodes' normal cones over the motion, with
    /// their smallest heights (m).
    tnormal: Vec<([Vector; 3], Real)>,
    ncone: Vec<(Cone, Real)>,
    /// Per vertex: whether its star has been flat since the search (the pairs of two
    /// triangles sharing such a vertex are skipped).
    flat: Vec<bool>,
    /// Per vertex: whether a local update found its pairs again since the search (all of
    /// them, skipping nothing).
    refound: Vec<bool>,
    /// The patches (tree nodes) skipped as flat, and the ends they were last found flat with.
    culled: Vec<u32>,
    /// Per node, whether it is in `culled` as the search left it.
    flat_node: Vec<bool>,
    verified: Vec<Vector>,
    /// Patches skipped at the searches, and those searched after all (for the report).
    pub skipped: usize,
    pub unskipped: usize,
    /// Searches and local updates run (for the report).
    pub searches: usize,
    pub updates: usize,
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
    /// The patches of triangles, from the rest shape.
    tree: Tree,
    /// The triangles around each vertex.
    stars: Stars,
    /// Per edge, the corners opposite it in its (one or two) triangles (`u32::MAX` if none).
    apex: Vec<[u32; 2]>,
    /// The triangle that owns each vertex and each edge.
    vowner: Vec<u32>,
    eowner: Vec<u32>,
    index: std::collections::HashMap<(u32, u32), u32>,
}

impl Topology {
    /// The topology of `triangles`, its tree built from the rest positions `rest`.
    pub(super) fn new(triangles: &[[u32; 3]], rest: &[Vector]) -> Topology {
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
        top.tree = Tree::new(triangles, rest);
        top.stars = Stars::new(triangles, rest.len());
        let index: std::collections::HashMap<(u32, u32), u32> = top
            .edges
            .iter()
            .enumerate()
            .map(|(i, e)| ((e[0].min(e[1]), e[0].max(e[1])), i as u32))
            .collect();
        top.apex = vec![[u32::MAX; 2]; top.edges.len()];
        top.vowner = vec![u32::MAX; rest.len()];
        top.eowner = vec![u32::MAX; top.edges.len()];
        for (ti, t) in triangles.iter().enumerate() {
            for k in 0..3 {
                let (a, b, c) = (t[k], t[(k + 1) % 3], t[(k + 2) % 3]);
                let e = index[&(a.min(b), a.max(b))] as usize;
                let slot = &mut top.apex[e];
                if slot[0] == u32::MAX {
                    slot[0] = c;
                } else {
                    slot[1] = c;
                }
                if top.eowner[e] == u32::MAX {
                    top.eowner[e] = ti as u32;
                }
                if top.vowner[a as usize] == u32::MAX {
                    top.vowner[a as usize] = ti as u32;
                }
            }
        }
        top.index = index;
        top
    }

    /// The edge joining `a` and `b`.
    fn edge(&self, a: u32, b: u32) -> Option<u32> {
        self.index.get(&(a.min(b), a.max(b))).copied()
    }

    /// A flat star holding the vertex `v` and the triangle `t` (`v` not a corner of it):
    /// `t`'s corners joined to `v` by an edge.
    fn star_of_vertex_face(&self, v: u32, t: [u32; 3], flat: &[bool]) -> bool {
        t.iter()
            .any(|&w| flat[w as usize] && self.stars.joined(w as usize, v))
    }

    /// The stars holding both edges `a` and `b` (by index): vertices that are an end or
    /// the opposite corner of each.
    fn stars_of_edges(&self, a: usize, b: usize) -> impl Iterator<Item = u32> + '_ {
        let (ea, eb) = (self.edges[a], self.edges[b]);
        let (pa, pb) = (self.apex[a], self.apex[b]);
        let sb = [eb[0], eb[1], pb[0], pb[1]];
        [ea[0], ea[1], pa[0], pa[1]]
            .into_iter()
            .filter(move |&w| w != u32::MAX && sb.contains(&w))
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
    /// Per vertex, whether its star is flat: pairs inside a flat star are skipped.
    flat: Option<&'a [bool]>,
}

/// Which pairs [`Scan::pairs_of`] gives: all, those with a vertex marked, or those without.
#[derive(Clone, Copy)]
enum Filter<'a> {
    All,
    Only(&'a [bool]),
    Except(&'a [bool]),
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

    /// The pairs of the triangles `a` and `b` (whose boxes meet) that `filter` lets through:
    /// the vertices each owns against the other, and the edges each owns against the
    /// other's.
    fn pairs_of(&self, a: usize, b: usize, filter: Filter<'_>, out: &mut Vec<Pair>) {
        let (ta, tb) = (self.triangles[a], self.triangles[b]);
        let wanted = |v: &[u32; 4]| match filter {
            Filter::All => true,
            Filter::Only(m) => v.iter().any(|&i| m[i as usize]),
            Filter::Except(m) => !v.iter().any(|&i| m[i as usize]),
        };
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
                if self
                    .flat
                    .is_some_and(|flat| self.top.star_of_vertex_face(v, face, flat))
                {
                    continue;
                }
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
                if self
                    .flat
                    .is_some_and(|flat| self.top.stars_of_edges(ia, ib).any(|w| flat[w as usize]))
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
            flat: None,
        }
    }

    /// The pairs of the motion from `f.x0` to `f.x1` that are closer than the thickness at
    /// the start or may come within `f.eps` on the way, with ends free to move by `slack` (m).
    ///
    /// With `around`, the pairs are instead every pair closer than the thickness, the
    /// tolerance and twice the slack at `f.x1` (which `f.x0` must be within the slack of):
    /// they then hold while every vertex stays within the slack of `f.x1`, for this substep
    /// and the next ones (a cloth at rest or moving slowly searches once in many substeps).
    /// No patch is skipped then (flatness holds for one motion, not for any within the slack).
    ///
    /// The tree of triangle patches is refit to the boxes and tested against itself: a
    /// patch's self-test skipped if it is flat ([`Tree::flat`]), otherwise its two halves'
    /// self-tests and the test of one half against the other, which descends wherever the
    /// boxes meet, down to the leaves' triangles: for each pair of triangles whose boxes
    /// meet (once), the vertices each owns against the other, and the edges each owns
    /// against the other's (a vertex's and an edge's box lie inside the box of the triangle
    /// that owns it, so no pair is missed).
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
        let empty = (Vector::ZERO, Vector::ZERO);
        let mut vbox = std::mem::take(&mut self.vbox);
        vbox.resize(x0.len(), empty);
        par::fill(Grain::ELEMENT, &mut vbox, |i| {
            self.vertex_box(x0[i], x1[i], g)
        });
        self.vbox = vbox;
        let nt = f.triangles.len();
        let (mut tbox, mut tmb) = (
            std::mem::take(&mut self.tbox),
            std::mem::take(&mut self.tmb),
        );
        tbox.resize(nt, empty);
        tmb.resize(nt, Sweep::default());
        let vb = &self.vbox;
        par::for_each2(Grain::ELEMENT, &mut tbox, &mut tmb, |k, tb, m| {
            let t = f.triangles[k];
            *tb = Self::union(vb, &t);
            let p0 = t.map(|i| x0[i as usize]);
            let p1 = t.map(|i| x1[i as usize]);
            let b1 = (p1[0].min(p1[1]).min(p1[2]), p1[0].max(p1[1]).max(p1[2]));
            *m = if around {
                Sweep {
                    b0: b1,
                    b1,
                    c: Vector::ZERO,
                }
            } else {
                Sweep {
                    b0: (p0[0].min(p0[1]).min(p0[2]), p0[0].max(p0[1]).max(p0[2])),
                    b1,
                    c: (p1[0] - p0[0] + p1[1] - p0[1] + p1[2] - p0[2]) / 3.0,
                }
            };
        });
        (self.tbox, self.tmb) = (tbox, tmb);
        let mut ebox = std::mem::take(&mut self.ebox);
        ebox.resize(edges.len(), empty);
        par::fill(Grain::ELEMENT, &mut ebox, |e| Self::union(vb, &edges[e]));
        self.ebox = ebox;
        let tree = &f.topology.tree;
        self.refit_sweeps(tree);
        self.culled.clear();
        self.verified.clear();
        self.refound.clear();
        self.refound.resize(x0.len(), false);
        if !around {
            self.tnormal
                .resize(f.triangles.len(), ([Vector::ZERO; 3], 0.0));
            let tris = f.triangles;
            par::fill(Grain::ELEMENT, &mut self.tnormal, |t| {
                let tr = tris[t];
                triangle_normals(tr.map(|i| x0[i as usize]), tr.map(|i| x1[i as usize]))
            });
            self.ncone.resize(tree.nodes.len(), (Cone::default(), 0.0));
            if !tree.nodes.is_empty() {
                Self::refit_cones(tree, &self.tnormal, &mut self.ncone, 0);
            }
            // The flat patches first (top-down, stopping at the first flat node): the stars
            // of vertices inside them are not needed (left "not flat", which skips nothing).
            let reach = f.thickness * 1.01 + 1e-6;
            let mut culled = Vec::new();
            let mut stack = vec![0u32];
            while let Some(n) = stack.pop() {
                let (n, node) = (n as usize, tree.nodes[n as usize]);
                if node.is_leaf() {
                    continue;
                }
                let (cone, height) = self.ncone[n];
                if tree.flat(n, cone, height, reach, [x0, x1]) {
                    culled.push(n as u32);
                } else {
                    stack.extend([node.right, node.left]);
                }
            }
            let mut need = vec![false; x0.len()];
            let mut inside = vec![false; f.triangles.len()];
            self.flat_node.clear();
            self.flat_node.resize(tree.nodes.len(), false);
            for &n in &culled {
                self.flat_node[n as usize] = true;
                for &t in tree.triangles(n as usize) {
                    inside[t as usize] = true;
                }
            }
            for (t, tr) in f.triangles.iter().enumerate() {
                if !inside[t] {
                    for &v in tr {
                        need[v as usize] = true;
                    }
                }
            }
            self.culled = culled;
            self.flat.resize(x0.len(), false);
            let (stars, normals) = (&f.topology.stars, &self.tnormal);
            par::fill(Grain::ELEMENT, &mut self.flat, |v| {
                need[v] && stars.flat(v, normals, [x0, x1], reach)
            });
        } else {
            self.flat.clear();
            self.flat.resize(x0.len(), false);
        }
        self.pairs.clear();
        if tree.nodes.is_empty() {
            return;
        }
        let walk = Walk {
            tree,
            tmb: &self.tmb,
            nmb: &self.nmb,
            g,
            ncone: &self.ncone,
            flat: &self.flat,
            except: None,
            scan: Scan {
                flat: (!self.around).then_some(&self.flat[..]),
                ..self.scan(f)
            },
            skip: !around,
            reach: f.thickness * 1.01 + 1e-6,
            x: [x0, x1],
            culled: (!around).then_some(&self.flat_node[..]),
        };
        let (tasks, mut culled) = walk.tasks();
        let found = par::filter_map(Grain::CHUNK, tasks.len(), |k| {
            let mut out = (Vec::new(), Vec::new());
            match tasks[k] {
                Task::Own(n) => walk.own(n as usize, &mut out.0, &mut out.1),
                Task::Cross(a, b) => walk.cross(a as usize, b as usize, &mut out.0),
            }
            (!out.0.is_empty() || !out.1.is_empty()).then_some(out)
        });
        for (p, c) in found {
            self.pairs.extend(p);
            culled.extend(c);
        }
        // Found flat before the walk (which skipped them again without listing them).
        culled.extend(std::mem::take(&mut self.culled));
        self.skipped += culled
            .iter()
            .map(|&n| tree.nodes[n as usize].len())
            .sum::<usize>();
        if !around {
            self.verified.extend_from_slice(x1);
        }
        self.culled = culled;
    }

    /// The nodes' sweeps from the triangles' (children after parents, so bottom-up in
    /// reverse).
    fn refit_sweeps(&mut self, tree: &Tree) {
        self.nmb.resize(tree.nodes.len(), Sweep::default());
        for n in (0..tree.nodes.len()).rev() {
            let node = tree.nodes[n];
            self.nmb[n] = if node.is_leaf() {
                let t = tree.triangles(n);
                let first = self.tmb[t[0] as usize];
                let mut m = t[1..]
                    .iter()
                    .fold(first, |m, &t| m.union(&self.tmb[t as usize], 1.0));
                m.c /= t.len() as Real;
                m
            } else {
                let (l, r) = (node.left as usize, node.right as usize);
                let w = tree.nodes[l].len() as Real / node.len() as Real;
                let mut m = self.nmb[l];
                m.c *= w;
                m.union(&self.nmb[r], 1.0 - w)
            };
        }
    }

    /// The nodes' boxes from the triangles' (children after parents, so bottom-up in reverse).
    fn refit_boxes(&mut self, tree: &Tree) {
        let empty = (Vector::splat(Real::MAX), Vector::splat(Real::MIN));
        self.nbox.clear();
        self.nbox.resize(tree.nodes.len(), empty);
        for n in (0..tree.nodes.len()).rev() {
            let node = tree.nodes[n];
            self.nbox[n] = if node.is_leaf() {
                tree.triangles(n).iter().fold(empty, |(l, h), &t| {
                    let (bl, bh) = self.tbox[t as usize];
                    (l.min(bl), h.max(bh))
                })
            } else {
                let (a, b) = (
                    self.nbox[node.left as usize],
                    self.nbox[node.right as usize],
                );
                (a.0.min(b.0), a.1.max(b.1))
            };
        }
    }

    /// The cones and heights of node `n` and of the nodes under it that may be skipped
    /// (of [`bvh::MIN_SKIP`](super::bvh) triangles or more), from the triangles' normals: a
    /// node too small for its halves to be skipped takes its cone from its triangles at once.
    fn refit_cones(
        tree: &Tree,
        tnormal: &[([Vector; 3], Real)],
        ncone: &mut [(Cone, Real)],
        n: usize,
    ) -> (Cone, Real) {
        let node = tree.nodes[n];
        let c = if node.is_leaf() || node.len() <= 2 * (MIN_SKIP - 1) {
            let t = tree.triangles(n);
            let normals = t.iter().flat_map(|&t| tnormal[t as usize].0);
            let h = t
                .iter()
                .fold(Real::MAX, |h, &t| h.min(tnormal[t as usize].1));
            (Cone::of(normals), h)
        } else {
            let a = Self::refit_cones(tree, tnormal, ncone, node.left as usize);
            let b = Self::refit_cones(tree, tnormal, ncone, node.right as usize);
            (a.0.merge(b.0), a.1.min(b.1))
        };
        ncone[n] = c;
        c
    }

    /// Tests the skipped patches again with the current ends `f.x1` when vertices moved since
    /// they were last found flat: a patch no longer flat is searched (its own pairs added,
    /// flat parts of it skipped again). `true` if pairs were added.
    pub(super) fn verify(&mut self, f: &Features<'_>) -> bool {
        if self.verified.len() != f.x1.len() {
            return false;
        }
        let changed: Vec<u32> = (0..f.x1.len() as u32)
            .filter(|&i| f.x1[i as usize] != self.verified[i as usize])
            .collect();
        if changed.is_empty() {
            return false;
        }
        let tree = &f.topology.tree;
        let stars = &f.topology.stars;
        let tris = f.triangles;
        let reach = f.thickness * 1.01 + 1e-6;
        // The triangles with a vertex that moved, and the vertices of those (whose stars
        // changed), in order.
        let mut touched = vec![false; tris.len()];
        let mut check = Vec::new();
        for &v in &changed {
            for t in stars.triangles(v as usize) {
                if !std::mem::replace(&mut touched[t as usize], true) {
                    let tr = tris[t as usize];
                    self.tnormal[t as usize] = triangle_normals(
                        tr.map(|i| f.x0[i as usize]),
                        tr.map(|i| f.x1[i as usize]),
                    );
                    check.extend(tr);
                }
            }
        }
        check.sort_unstable();
        check.dedup();
        // The stars no longer flat.
        let mut lost = Vec::new();
        for &v in &check {
            let v = v as usize;
            if self.flat[v] && !stars.flat(v, &self.tnormal, [f.x0, f.x1], reach) {
                self.flat[v] = false;
                lost.push(v as u32);
            }
        }
        let mut out = Vec::new();
        self.unskipped += lost.len();
        if !lost.is_empty() {
            let scan = self.scan(f);
            let top = f.topology;
            // The pairs inside a lost star that were skipped for it: not inside another star
            // still flat, nor inside one skipped patch (its test below covers them), nor with
            // a vertex a local update found the pairs of again; once (for the lowest star
            // lost now holding them).
            let pos = tree.positions();
            let covered = |a: u32, b: u32| {
                self.culled.iter().any(|&n| {
                    let node = tree.nodes[n as usize];
                    let r = node.lo..node.hi;
                    r.contains(&pos[a as usize]) && r.contains(&pos[b as usize])
                })
            };
            let mut was_lost = vec![false; f.x1.len()];
            for &v in &lost {
                was_lost[v as usize] = true;
            }
            let first = |mut stars: Vec<u32>, v: u32| {
                !stars.iter().any(|&w| self.flat[w as usize]) && {
                    stars.retain(|&w| was_lost[w as usize]);
                    stars.iter().min() == Some(&v)
                }
            };
            for &v in &lost {
                let star: Vec<u32> = stars.triangles(v as usize).collect();
                let mut verts: Vec<u32> = star.iter().flat_map(|&t| tris[t as usize]).collect();
                verts.sort_unstable();
                verts.dedup();
                let mut edges: Vec<u32> = star
                    .iter()
                    .flat_map(|&t| {
                        let t = tris[t as usize];
                        [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])]
                    })
                    .filter_map(|(a, b)| top.edge(a, b))
                    .collect();
                edges.sort_unstable();
                edges.dedup();
                for &p in &verts {
                    for &t in &star {
                        let face = tris[t as usize];
                        if face.contains(&p) || covered(top.vowner[p as usize], t) {
                            continue;
                        }
                        let holding: Vec<u32> = face
                            .iter()
                            .copied()
                            .filter(|&w| stars.joined(w as usize, p))
                            .collect();
                        let pv = [p, face[0], face[1], face[2]];
                        if first(holding, v)
                            && !pv.iter().any(|&i| self.refound[i as usize])
                            && meets(scan.vbox[p as usize], scan.tbox[t as usize])
                            && scan.keep(Kind::VertexFace, pv)
                        {
                            out.push(Pair {
                                kind: Kind::VertexFace,
                                v: pv,
                            });
                        }
                    }
                }
                for (k, &ea) in edges.iter().enumerate() {
                    for &eb in &edges[k + 1..] {
                        let (ia, ib) = (ea as usize, eb as usize);
                        let (e1, e2) = (top.edges[ia], top.edges[ib]);
                        if e2.contains(&e1[0])
                            || e2.contains(&e1[1])
                            || covered(top.eowner[ia], top.eowner[ib])
                        {
                            continue;
                        }
                        let pv = [e1[0], e1[1], e2[0], e2[1]];
                        if first(top.stars_of_edges(ia, ib).collect(), v)
                            && !pv.iter().any(|&i| self.refound[i as usize])
                            && meets(scan.ebox[ia], scan.ebox[ib])
                            && scan.keep(Kind::EdgeEdge, pv)
                        {
                            out.push(Pair {
                                kind: Kind::EdgeEdge,
                                v: pv,
                            });
                        }
                    }
                }
            }
        }
        let culled = std::mem::take(&mut self.culled);
        let mut keep = Vec::with_capacity(culled.len());
        let mut redo = Vec::new();
        for &n in &culled {
            let n = n as usize;
            if !tree.triangles(n).iter().any(|&t| touched[t as usize]) {
                keep.push(n as u32);
                continue;
            }
            Self::refit_cones(tree, &self.tnormal, &mut self.ncone, n);
            let (cone, height) = self.ncone[n];
            if tree.flat(n, cone, height, reach, [f.x0, f.x1]) {
                keep.push(n as u32);
            } else {
                redo.push(n);
            }
        }
        self.unskipped += redo.len();
        if !redo.is_empty() {
            let walk = Walk {
                tree,
                tmb: &self.tmb,
                nmb: &self.nmb,
                g: Self::grow(f, self.slack, false),
                ncone: &self.ncone,
                flat: &self.flat,
                except: Some(&self.refound),
                scan: Scan {
                    flat: (!self.around).then_some(&self.flat[..]),
                    ..self.scan(f)
                },
                skip: true,
                reach,
                x: [f.x0, f.x1],
                culled: None,
            };
            for n in redo {
                walk.own(n, &mut out, &mut keep);
            }
        }
        self.culled = keep;
        self.verified.clear();
        self.verified.extend_from_slice(f.x1);
        let added = !out.is_empty();
        self.pairs.extend(out);
        added
    }

    /// Brings the pairs up to date with the ends `f.x1` when few vertices moved beyond the
    /// slack (a search otherwise, or when the pairs were found around the ends): the pairs
    /// with a vertex that moved are dropped and found again, from the triangles with such a
    /// vertex, against the tree refit to the new boxes (no patch skipped).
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
            self.refound[i] = true;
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
        }
        // Edges owned by an unaffected triangle but with a moved end cannot exist (an edge's
        // ends are corners of its owner), so the boxes above are all that changed.
        self.pairs
            .retain(|p| !p.v.iter().any(|&i| moved[i as usize]));
        let tree = &f.topology.tree;
        self.refit_boxes(tree);
        let scan = self.scan(f);
        let nbox = &self.nbox;
        let is_affected = |t: usize| f.triangles[t].iter().any(|&i| moved[i as usize]);
        let found = par::filter_map(Grain::CHUNK, affected.len().div_ceil(CHUNK), |chunk| {
            let mut out = Vec::new();
            let mut stack = Vec::new();
            for &a in &affected[chunk * CHUNK..affected.len().min((chunk + 1) * CHUNK)] {
                let a = a as usize;
                let bounds = scan.tbox[a];
                stack.clear();
                stack.push(0u32);
                while let Some(n) = stack.pop() {
                    let n = n as usize;
                    if !meets(nbox[n], bounds) {
                        continue;
                    }
                    let node = tree.nodes[n];
                    if !node.is_leaf() {
                        // Right first, so the left is visited first.
                        stack.push(node.right);
                        stack.push(node.left);
                        continue;
                    }
                    for &b in tree.triangles(n) {
                        let b = b as usize;
                        // Two affected ones from the lower index.
                        if b != a && (b > a || !is_affected(b)) && meets(scan.tbox[b], bounds) {
                            scan.pairs_of(a, b, Filter::Only(&moved), &mut out);
                        }
                    }
                }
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

/// The box of the start positions and that of the end positions of some vertices, and a
/// motion `c` typical of them (their mean): the box of their motions less a common motion
/// `c'` lies in `b0` joined with `b1 - c'`. Two sets of features can only meet on the way
/// if those boxes meet, for any `c'` (a common motion changes no distance); the test takes
/// the mean of the two sets' motions, so that parts of the cloth moving alike (a part still
/// falling while another has landed) have boxes the size of their triangles.
#[derive(Clone, Copy, Debug, Default)]
struct Sweep {
    b0: (Vector, Vector),
    b1: (Vector, Vector),
    c: Vector,
}

impl Sweep {
    /// Both sets' boxes, and `self.c + w o.c`.
    fn union(mut self, o: &Sweep, w: Real) -> Sweep {
        self.b0 = (self.b0.0.min(o.b0.0), self.b0.1.max(o.b0.1));
        self.b1 = (self.b1.0.min(o.b1.0), self.b1.1.max(o.b1.1));
        self.c += o.c * w;
        self
    }

    /// The box of the motions less `c`, grown by `g` (m).
    fn relative(&self, c: Vector, g: Real) -> (Vector, Vector) {
        let g = Vector::splat(g);
        (
            self.b0.0.min(self.b1.0 - c) - g,
            self.b0.1.max(self.b1.1 - c) + g,
        )
    }

    /// Whether the boxes, less the mean of the two motions and grown by `g` (m), meet.
    fn meets(&self, o: &Sweep, g: Real) -> bool {
        let c = 0.5 * (self.c + o.c);
        let lo = |m: &Sweep| m.b0.0.min(m.b1.0 - c);
        let hi = |m: &Sweep| m.b0.1.max(m.b1.1 - c);
        let g2 = Vector::splat(2.0 * g);
        (lo(self) - g2).cmple(hi(o)).all() && lo(o).cmple(hi(self) + g2).all()
    }
}

/// A work item of a search: a node's own pairs, or the pairs between two nodes.
#[derive(Clone, Copy)]
enum Task {
    Own(u32),
    Cross(u32, u32),
}

/// The tree's self-test.
struct Walk<'a> {
    tree: &'a Tree,
    tmb: &'a [Sweep],
    nmb: &'a [Sweep],
    /// How much (m) the boxes are grown.
    g: Real,
    ncone: &'a [(Cone, Real)],
    flat: &'a [bool],
    /// Vertices whose pairs are not wanted (found again already by a local update).
    except: Option<&'a [bool]>,
    scan: Scan<'a>,
    /// Whether flat patches are skipped.
    skip: bool,
    /// The distance (m) features of a flat patch must keep (the thickness, and rounding).
    reach: Real,
    x: [&'a [Vector]; 2],
    /// Per node, whether it was found flat (and listed) before the walk, if it was.
    culled: Option<&'a [bool]>,
}

impl Walk<'_> {
    /// Whether node `n` is flat, and whether to list it.
    fn flat(&self, n: usize) -> (bool, bool) {
        if !self.skip {
            return (false, false);
        }
        match self.culled {
            Some(c) => (c[n], false),
            None => {
                let (cone, height) = self.ncone[n];
                (self.tree.flat(n, cone, height, self.reach, self.x), true)
            }
        }
    }

    /// The work of the whole tree split into at least [`TASKS`] items where it can be (the
    /// same split for any thread count), and the patches skipped on the way.
    fn tasks(&self) -> (Vec<Task>, Vec<u32>) {
        let nodes = &self.tree.nodes;
        let mut tasks = vec![Task::Own(0)];
        let mut culled = Vec::new();
        loop {
            let mut next = Vec::with_capacity(3 * tasks.len());
            let mut grew = false;
            for &task in &tasks {
                match task {
                    Task::Own(n) if !nodes[n as usize].is_leaf() => {
                        grew = true;
                        let node = nodes[n as usize];
                        let (flat, list) = self.flat(n as usize);
                        if flat {
                            if list {
                                culled.push(n);
                            }
                        } else {
                            next.extend([
                                Task::Own(node.left),
                                Task::Own(node.right),
                                Task::Cross(node.left, node.right),
                            ]);
                        }
                    }
                    Task::Cross(a, b) => {
                        let (na, nb) = (nodes[a as usize], nodes[b as usize]);
                        if !self.nmb[a as usize].meets(&self.nmb[b as usize], self.g) {
                            grew = true;
                        } else if na.is_leaf() && nb.is_leaf() {
                            next.push(task);
                        } else {
                            grew = true;
                            if nb.is_leaf() || (!na.is_leaf() && na.len() >= nb.len()) {
                                next.extend([Task::Cross(na.left, b), Task::Cross(na.right, b)]);
                            } else {
                                next.extend([Task::Cross(a, nb.left), Task::Cross(a, nb.right)]);
                            }
                        }
                    }
                    _ => next.push(task),
                }
            }
            tasks = next;
            if !grew || tasks.len() >= TASKS {
                return (tasks, culled);
            }
        }
    }

    /// The pairs inside node `n` into `out`, the flat patches skipped into `culled`.
    fn own(&self, n: usize, out: &mut Vec<Pair>, culled: &mut Vec<u32>) {
        let node = self.tree.nodes[n];
        if node.is_leaf() {
            let t = self.tree.triangles(n);
            let c = self.nmb[n].c;
            let mut r = [(Vector::ZERO, Vector::ZERO); LEAF];
            for (r, &a) in r.iter_mut().zip(t) {
                *r = self.tmb[a as usize].relative(c, self.g);
            }
            for (k, &a) in t.iter().enumerate() {
                for (j, &b) in t.iter().enumerate().skip(k + 1) {
                    if meets(r[k], r[j]) {
                        self.pair(a as usize, b as usize, out);
                    }
                }
            }
            return;
        }
        let (flat, list) = self.flat(n);
        if flat {
            if list {
                culled.push(n as u32);
            }
            return;
        }
        self.own(node.left as usize, out, culled);
        self.own(node.right as usize, out, culled);
        self.cross(node.left as usize, node.right as usize, out);
    }

    /// The pairs of the triangles `a` and `b` (whose boxes meet) into `out`, unless they
    /// share a vertex whose star is flat.
    fn pair(&self, a: usize, b: usize, out: &mut Vec<Pair>) {
        let (ta, tb) = (self.scan.triangles[a], self.scan.triangles[b]);
        if ta.iter().any(|&v| self.flat[v as usize] && tb.contains(&v)) {
            return;
        }
        self.scan
            .pairs_of(a, b, self.except.map_or(Filter::All, Filter::Except), out);
    }

    /// The pairs between nodes `a` and `b` (disjoint) into `out`.
    fn cross(&self, a: usize, b: usize, out: &mut Vec<Pair>) {
        if !self.nmb[a].meets(&self.nmb[b], self.g) {
            return;
        }
        let (na, nb) = (self.tree.nodes[a], self.tree.nodes[b]);
        match (na.is_leaf(), nb.is_leaf()) {
            (true, true) => {
                // The triangles' boxes less the mean of the two leaves' motions, once each.
                let c = 0.5 * (self.nmb[a].c + self.nmb[b].c);
                let (ta, tb) = (self.tree.triangles(a), self.tree.triangles(b));
                let mut rb = [(Vector::ZERO, Vector::ZERO); LEAF];
                for (r, &t) in rb.iter_mut().zip(tb) {
                    *r = self.tmb[t as usize].relative(c, 2.0 * self.g);
                }
                let bb = self.nmb[b].relative(c, 2.0 * self.g);
                for &ta in ta {
                    let ra = self.tmb[ta as usize].relative(c, 0.0);
                    if !meets(ra, bb) {
                        continue;
                    }
                    for (r, &tb) in rb.iter().zip(tb) {
                        if meets(ra, *r) {
                            self.pair(ta as usize, tb as usize, out);
                        }
                    }
                }
            }
            (false, true) => {
                self.cross(na.left as usize, b, out);
                self.cross(na.right as usize, b, out);
            }
            (true, false) => {
                self.cross(a, nb.left as usize, out);
                self.cross(a, nb.right as usize, out);
            }
            (false, false) => {
                if na.len() >= nb.len() {
                    self.cross(na.left as usize, b, out);
                    self.cross(na.right as usize, b, out);
                } else {
                    self.cross(a, nb.left as usize, out);
                    self.cross(a, nb.right as usize, out);
                }
            }
        }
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

    /// The features of a sheet at `x0` that does not move, with thickness and tolerance
    /// `(t, eps)`.
    fn at_rest<'a>(
        x0: &'a [Vector],
        inv_mass: &'a [Real],
        triangles: &'a [[u32; 3]],
        topology: &'a Topology,
        (thickness, eps): (Real, Real),
    ) -> Features<'a> {
        Features {
            x0,
            x1: x0,
            inv_mass,
            triangles,
            topology,
            thickness,
            eps,
        }
    }

    /// A search of `f` with `slack`, checked to miss no pair against all pairs tested; the
    /// candidates and how many pairs the check wanted.
    fn searched(f: &Features<'_>, slack: Real, round: usize) -> (Candidates, usize) {
        let mut cand = Candidates::default();
        cand.find(f, slack, false);
        let want = relevant(f.x0, f.x1, f.triangles, f.topology, f.thickness, f.eps);
        assert_eq!(missing(&cand, &want), 0, "search, round {round}");
        (cand, want.len())
    }

    /// The triangles of an `n` x `n` grid of vertices (row by row), two per cell.
    fn grid_triangles(n: usize) -> Vec<[u32; 3]> {
        let mut tris = Vec::new();
        for j in 0..n - 1 {
            for i in 0..n - 1 {
                let a = (j * n + i) as u32;
                tris.push([a, a + 1, a + n as u32 + 1]);
                tris.push([a, a + n as u32 + 1, a + n as u32]);
            }
        }
        tris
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
        let tris = grid_triangles(n);
        let top = Topology::new(&tris, &x0);
        let inv_mass = vec![1.0; x0.len()];
        let (t, eps) = (0.008, 0.00008);
        let slack = 0.45 * t;
        let base = at_rest(&x0, &inv_mass, &tris, &top, (t, eps));
        let mut total = 0;
        for round in 0..4 {
            // From the second round, with a common motion (taken out of the boxes) of up
            // to 15 cm: several times the triangles' size.
            let common = Vector::new(0.02, -0.05, 0.03) * round as Real;
            let x1: Vec<Vector> = x0.iter().map(|p| *p + common + rng.vec(0.01)).collect();
            let f = Features { x1: &x1, ..base };
            let (mut cand, n) = searched(&f, slack, round);
            total += n;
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

    /// A smooth 16 x 16 sheet folded over itself (two flat layers 12 mm apart and the crease),
    /// the upper layer pushed down through the lower one by a smooth bump: the search skips
    /// the flat patches and the pairs of flat stars, yet misses no pair that is a proximity
    /// or a collision; nor after the ends move within the slack (patches and stars tested
    /// again), nor after a local update and more such motion.
    #[test]
    fn skipped_flat_parts_miss_no_pair() {
        let n = 16;
        let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
        let s = 0.02;
        let mut rest = Vec::new();
        let mut x0 = Vec::new();
        for j in 0..n {
            for i in 0..n {
                let (u, v) = (i as Real * s, j as Real * s);
                rest.push(Vector::new(u, v, 0.0));
                let fold = if u < 0.15 { u } else { 0.30 - u };
                let z = if u < 0.15 { 0.0 } else { 0.012 };
                x0.push(Vector::new(fold, v, z));
            }
        }
        let tris = grid_triangles(n);
        let top = Topology::new(&tris, &rest);
        let inv_mass = vec![1.0; x0.len()];
        let (t, eps) = (0.005, 0.00005);
        let slack = 0.45 * t;
        let base = at_rest(&x0, &inv_mass, &tris, &top, (t, eps));
        let (mut total, mut skipped, mut unskipped) = (0, 0, 0);
        for round in 0..4 {
            // A common motion, the bump on the upper layer (deeper each round), and a little
            // noise.
            let common = Vector::new(0.03, -0.02, 0.01) * round as Real;
            let depth = 0.006 * (round + 1) as Real;
            let x1: Vec<Vector> = x0
                .iter()
                .zip(&rest)
                .map(|(p, r)| {
                    let (u, v) = (r.x, r.y);
                    let bump = if u > 0.15 {
                        let d = ((u - 0.22).powi(2) + (v - 0.15).powi(2)) / (0.06 * 0.06);
                        -depth * (-d).exp()
                    } else {
                        0.0
                    };
                    *p + common + Vector::new(0.0, 0.0, bump) + rng.vec(0.0002)
                })
                .collect();
            let f = Features { x1: &x1, ..base };
            let (mut cand, n) = searched(&f, slack, round);
            skipped += cand.skipped + cand.flat.iter().filter(|&&f| f).count();
            total += n;
            // Ends moved within the slack: bent stars and patches are searched.
            let x2: Vec<Vector> = x1.iter().map(|p| *p + rng.vec(0.0012)).collect();
            assert!(cand.holds(&x2));
            let f2 = Features { x1: &x2, ..f };
            cand.verify(&f2);
            let want = relevant(&x0, &x2, &tris, &top, t, eps);
            assert_eq!(missing(&cand, &want), 0, "verify, round {round}");
            // A few ends beyond the slack (a local update), then more motion within it.
            let mut x3 = x2.clone();
            for k in 0..6 {
                x3[(k * 37 + round * 11) % x0.len()] += rng.vec(0.01);
            }
            let f3 = Features { x1: &x3, ..f };
            cand.update(&f3);
            assert_eq!(cand.updates, 1, "round {round}");
            cand.verify(&f3);
            let want = relevant(&x0, &x3, &tris, &top, t, eps);
            assert_eq!(missing(&cand, &want), 0, "update, round {round}");
            let x4: Vec<Vector> = x3.iter().map(|p| *p + rng.vec(0.0012)).collect();
            let f4 = Features { x1: &x4, ..f };
            if !cand.holds(&x4) {
                cand.update(&f4);
            }
            cand.verify(&f4);
            let want = relevant(&x0, &x4, &tris, &top, t, eps);
            assert_eq!(
                missing(&cand, &want),
                0,
                "verify after update, round {round}"
            );
            // No pair twice.
            let mut sorted: Vec<(bool, [u32; 4])> = cand
                .pairs
                .iter()
                .map(|p| (p.kind == Kind::EdgeEdge, p.v))
                .collect();
            sorted.sort_unstable();
            let len = sorted.len();
            sorted.dedup();
            assert_eq!(sorted.len(), len, "duplicate pairs, round {round}");
            unskipped += cand.unskipped;
        }
        println!("{total} relevant pairs, {skipped} triangles and stars skipped, {unskipped} searched again");
        assert!(total > 100, "{total} relevant pairs");
        assert!(skipped > 500, "{skipped} skipped");
    }
}
