//! The broad phase's hierarchy: a binary tree over the cloth's triangles built once from the
//! rest shape (each node a patch of neighbouring triangles: median splits of the triangles'
//! rest centroids along the longest axis, leaves of at most [`LEAF`] triangles), whose boxes
//! and normal cones are refit bottom-up at each search (O(n), no hashing).
//!
//! **Flat patches are skipped** (Volino and Magnenat-Thalmann 1994, Provot 1997): a patch
//! cannot intersect itself if some direction sees every one of its triangles from the same
//! side (its normals lie in a cone of half-angle below 90 degrees) and the outline of the
//! patch projected along that direction does not cross itself: it is then the graph of a
//! function over the plane across the direction. Over a substep the cone holds every normal
//! the moving triangles take: the normal of a triangle whose corners move linearly is a
//! quadratic in time, `(1 - t)^2 b0 + 2 t (1 - t) b1 + t^2 b2` with non-negative weights, so
//! it stays in the cone of its three control normals (`b0`, `b2` the normals at the ends,
//! `b1 = b0 + (e1 x d2 + d1 x e2) / 2` for edges `e1, e2` moving by `d1, d2`; Tang, Curtis,
//! Yoon and Manocha 2009). The outline is tested at both ends of the motion. A patch is skipped
//! only with a margin that also keeps its features apart, not only uncrossed: its cone's
//! half-angle `theta` must be below [`MAX_CONE`] and `cos(theta)` times its triangles'
//! smallest height (at both ends) above the contact reach (the thickness), since a
//! vertex and a triangle it is not a corner of, both in a patch seen along the cone's axis, lie
//! at least the projected height of the triangles between them apart. The skipped patches
//! are kept, and tested again whenever the pass moves their vertices.

use crate::math::{Real, Vector};

/// Triangles per leaf, at most.
pub(super) const LEAF: usize = 8;
/// The largest normal-cone half-angle (radians) of a patch that is skipped: 75 degrees.
pub(super) const MAX_CONE: Real = 1.309;
/// A patch smaller than this many triangles is never skipped (its self-test is cheaper than
/// the outline test).
pub(super) const MIN_SKIP: usize = 16;

/// A normal cone: a unit axis and a half-angle (radians, `>= PI` for all directions).
#[derive(Clone, Copy, Debug)]
pub(super) struct Cone {
    pub axis: Vector,
    pub angle: Real,
}

impl Default for Cone {
    fn default() -> Self {
        Cone::FULL
    }
}

impl Cone {
    const FULL: Cone = Cone {
        axis: Vector::Z,
        angle: std::f32::consts::PI,
    };

    /// A cone holding the unit directions `n` (full if any is not finite): around their
    /// normalised sum.
    pub(super) fn of(n: impl Iterator<Item = Vector> + Clone) -> Cone {
        let sum: Vector = n.clone().sum();
        let ls = sum.length();
        if ls.is_nan() || ls <= 1e-6 {
            return Cone::FULL;
        }
        let axis = sum / ls;
        let c: Real = n.fold(1.0, |c, v| c.min(axis.dot(v)));
        if c.is_nan() {
            return Cone::FULL;
        }
        Cone {
            axis,
            // A little wider for rounding.
            angle: c.clamp(-1.0, 1.0).acos() + 1e-5,
        }
    }

    /// The smallest cone holding both cones (bounding-cone merge).
    pub(super) fn merge(self, o: Cone) -> Cone {
        use std::f32::consts::PI;
        if self.angle >= PI || o.angle >= PI {
            return Cone::FULL;
        }
        let gamma = self.axis.dot(o.axis).clamp(-1.0, 1.0).acos();
        if gamma + o.angle <= self.angle {
            return self;
        }
        if gamma + self.angle <= o.angle {
            return o;
        }
        let angle = 0.5 * (gamma + self.angle + o.angle);
        if angle >= PI {
            return Cone::FULL;
        }
        if gamma < 1e-4 {
            return Cone {
                axis: self.axis,
                angle: self.angle.max(o.angle) + gamma + 1e-6,
            };
        }
        // Turn the axis from `self.axis` towards `o.axis` by `angle - self.angle`.
        let phi = angle - self.angle;
        let axis = (self.axis * (gamma - phi).sin() + o.axis * phi.sin()) / gamma.sin();
        let axis = axis.normalize_or_zero();
        if axis == Vector::ZERO {
            return Cone::FULL;
        }
        // A little wider for rounding.
        Cone {
            axis,
            angle: angle * (1.0 + 1e-5) + 1e-6,
        }
    }
}

/// The unit control normals of a triangle moving linearly from `a` to `b` (its normals over
/// the motion lie in their cone; NaN if it is degenerate at an end), and its smallest height
/// at the two ends (m).
pub(super) fn triangle_normals(a: [Vector; 3], b: [Vector; 3]) -> ([Vector; 3], Real) {
    let (e1, e2) = (a[1] - a[0], a[2] - a[0]);
    let (f1, f2) = (b[1] - b[0], b[2] - b[0]);
    let (d1, d2) = (f1 - e1, f2 - e2);
    let b0 = e1.cross(e2);
    let b2 = f1.cross(f2);
    let b1 = b0 + 0.5 * (e1.cross(d2) + d1.cross(e2));
    let longest = |p: [Vector; 3]| {
        (p[1] - p[0])
            .length_squared()
            .max((p[2] - p[1]).length_squared())
            .max((p[0] - p[2]).length_squared())
    };
    let (l0, l2) = (b0.length(), b2.length());
    // Twice the area over the longest edge, the smaller of the two ends.
    let h = (l0 / longest(a).sqrt()).min(l2 / longest(b).sqrt());
    if !(l0 > 1e-30 && l2 > 1e-30) {
        return ([Vector::NAN; 3], 0.0);
    }
    let (n0, n2) = (b0 / l0, b2 / l2);
    // A vanishing middle control normal adds nothing to the positive combinations.
    let l1 = b1.length();
    let n1 = if l1 > 1e-6 * l0.max(l2) { b1 / l1 } else { n0 };
    ([n0, n1, n2], if h.is_finite() { h } else { 0.0 })
}

/// A node: triangles `order[lo..hi]`; children `left`, `right` (`u32::MAX` for a leaf);
/// its outline `outline[edges.0..edges.1]` (edges used by one of its triangles only).
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct Node {
    pub lo: u32,
    pub hi: u32,
    pub left: u32,
    pub right: u32,
    edges: (u32, u32),
    /// Whether the outline passes through a vertex more than once (the patch is never
    /// skipped: the outline test does not look at edges meeting at a vertex).
    pinched: bool,
}

impl Node {
    pub fn is_leaf(&self) -> bool {
        self.left == u32::MAX
    }

    pub fn len(&self) -> usize {
        (self.hi - self.lo) as usize
    }
}

/// The tree (nodes in pre-order: a parent before its children).
#[derive(Clone, Debug, Default)]
pub(super) struct Tree {
    pub order: Vec<u32>,
    pub nodes: Vec<Node>,
    outline: Vec<[u32; 2]>,
}

impl Tree {
    /// Builds the tree of `triangles` from the positions `x` (the rest shape).
    pub(super) fn new(triangles: &[[u32; 3]], x: &[Vector]) -> Tree {
        let centroid: Vec<Vector> = triangles
            .iter()
            .map(|t| t.iter().map(|&i| x[i as usize]).sum::<Vector>() / 3.0)
            .collect();
        let mut tree = Tree {
            order: (0..triangles.len() as u32).collect(),
            nodes: Vec::new(),
            outline: Vec::new(),
        };
        if !triangles.is_empty() {
            tree.build(0, triangles.len(), &centroid, triangles);
        }
        tree
    }

    fn build(&mut self, lo: usize, hi: usize, c: &[Vector], tris: &[[u32; 3]]) -> u32 {
        let id = self.nodes.len() as u32;
        // The outline: edges used once by the node's triangles.
        let mut edges: Vec<[u32; 2]> = self.order[lo..hi]
            .iter()
            .flat_map(|&t| {
                let t = tris[t as usize];
                (0..3).map(move |k| {
                    let (a, b) = (t[k], t[(k + 1) % 3]);
                    [a.min(b), a.max(b)]
                })
            })
            .collect();
        edges.sort_unstable();
        let start = self.outline.len() as u32;
        let mut i = 0;
        while i < edges.len() {
            let mut j = i + 1;
            while j < edges.len() && edges[j] == edges[i] {
                j += 1;
            }
            if j == i + 1 && hi - lo >= MIN_SKIP {
                self.outline.push(edges[i]);
            }
            i = j;
        }
        let end = self.outline.len() as u32;
        let mut ends: Vec<u32> = self.outline[start as usize..]
            .iter()
            .flatten()
            .copied()
            .collect();
        ends.sort_unstable();
        let pinched = ends.chunk_by(|a, b| a == b).any(|c| c.len() > 2);
        self.nodes.push(Node {
            lo: lo as u32,
            hi: hi as u32,
            left: u32::MAX,
            right: u32::MAX,
            edges: (start, end),
            pinched,
        });
        if hi - lo <= LEAF {
            return id;
        }
        let (mut bl, mut bh) = (Vector::splat(Real::MAX), Vector::splat(Real::MIN));
        for &t in &self.order[lo..hi] {
            bl = bl.min(c[t as usize]);
            bh = bh.max(c[t as usize]);
        }
        let ext = bh - bl;
        let axis = if ext.x >= ext.y && ext.x >= ext.z {
            0
        } else if ext.y >= ext.z {
            1
        } else {
            2
        };
        let mid = (lo + hi) / 2;
        self.order[lo..hi].select_nth_unstable_by(mid - lo, |&a, &b| {
            c[a as usize][axis]
                .total_cmp(&c[b as usize][axis])
                .then(a.cmp(&b))
        });
        let left = self.build(lo, mid, c, tris);
        let right = self.build(mid, hi, c, tris);
        let node = &mut self.nodes[id as usize];
        (node.left, node.right) = (left, right);
        id
    }

    /// Each triangle's position in [`Tree::order`].
    pub fn positions(&self) -> Vec<u32> {
        let mut pos = vec![0; self.order.len()];
        for (k, &t) in self.order.iter().enumerate() {
            pos[t as usize] = k as u32;
        }
        pos
    }

    /// The node's triangles.
    pub fn triangles(&self, n: usize) -> &[u32] {
        let node = self.nodes[n];
        &self.order[node.lo as usize..node.hi as usize]
    }

    /// Whether the node may be skipped: larger than [`MIN_SKIP`], its cone narrower than
    /// [`MAX_CONE`] with `cos(angle) * height > reach`, and its outline, projected along the
    /// cone's axis, crossing itself neither at `x0` nor at `x1` (nor passing through a vertex
    /// twice).
    pub fn flat(&self, n: usize, cone: Cone, height: Real, reach: Real, x: [&[Vector]; 2]) -> bool {
        let node = self.nodes[n];
        if node.len() < MIN_SKIP
            || node.pinched
            || cone.angle >= MAX_CONE
            || cone.angle.cos() * height <= reach
        {
            return false;
        }
        let edges = &self.outline[node.edges.0 as usize..node.edges.1 as usize];
        x.iter().all(|x| outline_simple(edges, cone.axis, x))
    }
}

/// Whether the edges `edges`, projected along `axis`, cross only where they share a vertex.
fn outline_simple(edges: &[[u32; 2]], axis: Vector, x: &[Vector]) -> bool {
    let (e1, e2) = axis.any_orthonormal_pair();
    let seg: Vec<([Real; 2], [Real; 2], [Real; 4])> = edges
        .iter()
        .map(|e| {
            let (p, q) = (x[e[0] as usize], x[e[1] as usize]);
            let (a, b) = ([p.dot(e1), p.dot(e2)], [q.dot(e1), q.dot(e2)]);
            (
                a,
                b,
                [
                    a[0].min(b[0]),
                    a[0].max(b[0]),
                    a[1].min(b[1]),
                    a[1].max(b[1]),
                ],
            )
        })
        .collect();
    // Sweep along the first coordinate.
    let mut idx: Vec<u32> = (0..seg.len() as u32).collect();
    idx.sort_unstable_by(|&a, &b| seg[a as usize].2[0].total_cmp(&seg[b as usize].2[0]));
    let orient = |a: [Real; 2], b: [Real; 2], c: [Real; 2]| {
        (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
    };
    for (k, &i) in idx.iter().enumerate() {
        let (a, b, bi) = seg[i as usize];
        for &j in &idx[k + 1..] {
            let (c, d, bj) = seg[j as usize];
            if bj[0] > bi[1] {
                break;
            }
            if bj[2] > bi[3] || bi[2] > bj[3] {
                continue;
            }
            let (ei, ej) = (edges[i as usize], edges[j as usize]);
            if ej.contains(&ei[0]) || ej.contains(&ei[1]) {
                continue;
            }
            // Touching counts as crossing.
            let (o1, o2) = (orient(a, b, c), orient(a, b, d));
            let (o3, o4) = (orient(c, d, a), orient(c, d, b));
            if o1 * o2 <= 0.0 && o3 * o4 <= 0.0 {
                return false;
            }
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cones_hold_their_normals() {
        let a = Cone::of([Vector::Z, Vector::X].into_iter());
        assert!((a.angle - std::f32::consts::FRAC_PI_4).abs() < 2e-5);
        let b = Cone::of([Vector::Y].into_iter());
        let m = a.merge(b);
        for v in [Vector::Z, Vector::X, Vector::Y] {
            assert!(m.axis.dot(v).clamp(-1.0, 1.0).acos() <= m.angle + 1e-5);
        }
        let full = Cone::of([Vector::Z, -Vector::Z].into_iter());
        assert!(full.angle >= std::f32::consts::FRAC_PI_2);
    }

    #[test]
    fn a_crossed_outline_is_found() {
        // A square, then a bow tie.
        let x = [
            Vector::new(0.0, 0.0, 0.0),
            Vector::new(1.0, 0.0, 0.0),
            Vector::new(1.0, 1.0, 0.0),
            Vector::new(0.0, 1.0, 0.0),
        ];
        let sq = [[0, 1], [1, 2], [2, 3], [0, 3]];
        assert!(outline_simple(&sq, Vector::Z, &x));
        let bow = [[0, 1], [1, 3], [2, 3], [0, 2]];
        assert!(!outline_simple(&bow, Vector::Z, &x));
    }
}
