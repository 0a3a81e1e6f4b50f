//! Flat vertex stars: the pairs of two triangles that share a vertex are most of the pairs
//! whose boxes meet (a triangle's box meets those of its dozen neighbours whatever the
//! shape), and every such pair lies in the star of a shared vertex (the triangles around it).
//! A star that is flat over the substep, in the sense of the patches in [`bvh`](super::bvh),
//! holds no pair that can touch: its triangles' normals over the motion lie in a cone of
//! half-angle below [`MAX_CONE`](super::bvh::MAX_CONE) with `cos(angle)` times their smallest
//! height above the reach, and its outline (the ring of edges opposite the vertex),
//! projected along the cone's axis, does not wind around the vertex twice: seen along the
//! axis, every triangle of the star turns the same way about the vertex (the cone), so
//! their angles there add up to a multiple of a full turn for an inner vertex, one turn if
//! each is below `4 pi / k` for `k` triangles (and below `2 pi / k` at the cloth's border,
//! where they must not add up to a turn). At an inner vertex the sum cannot jump from one
//! multiple to another while every triangle keeps turning the same way, so the test at the
//! end of the motion holds for all of it; at a border vertex it is made at both ends.

use super::bvh::MAX_CONE;
use crate::math::{Real, Vector};

/// The triangles around each vertex and what their angles there may reach.
#[derive(Clone, Debug, Default)]
pub(super) struct Stars {
    start: Vec<u32>,
    /// The incident triangles: `(triangle, the other two corners)`.
    tris: Vec<(u32, [u32; 2])>,
    /// Per vertex: the cosine of the largest projected angle a triangle may have there, and
    /// whether the vertex is on the cloth's border.
    limit: Vec<(Real, bool)>,
}

impl Stars {
    pub(super) fn new(triangles: &[[u32; 3]], vertices: usize) -> Stars {
        let mut count = vec![0u32; vertices + 1];
        for t in triangles {
            for &v in t {
                count[v as usize + 1] += 1;
            }
        }
        for i in 1..count.len() {
            count[i] += count[i - 1];
        }
        let start = count.clone();
        let mut fill = count;
        let mut tris = vec![(0, [0, 0]); start[vertices] as usize];
        for (ti, t) in triangles.iter().enumerate() {
            for k in 0..3 {
                let v = t[k] as usize;
                tris[fill[v] as usize] = (ti as u32, [t[(k + 1) % 3], t[(k + 2) % 3]]);
                fill[v] += 1;
            }
        }
        let mut limit = Vec::with_capacity(vertices);
        for v in 0..vertices {
            let star = &tris[start[v] as usize..start[v + 1] as usize];
            // On the border if an edge at `v` has one triangle only.
            let mut ends: Vec<u32> = star.iter().flat_map(|(_, o)| *o).collect();
            ends.sort_unstable();
            let border = ends.chunk_by(|a, b| a == b).any(|c| c.len() != 2);
            let k = star.len().max(1) as Real;
            let turn = if border { 2.0 } else { 4.0 } * std::f32::consts::PI / k;
            let c = if turn >= std::f32::consts::PI {
                -1.0
            } else {
                turn.cos()
            };
            limit.push((c, border));
        }
        Stars { start, tris, limit }
    }

    /// The triangles around `v`.
    pub(super) fn triangles(&self, v: usize) -> impl Iterator<Item = u32> + '_ {
        self.tris[self.start[v] as usize..self.start[v + 1] as usize]
            .iter()
            .map(|&(t, _)| t)
    }

    /// Whether the vertices `w` and `v` are joined by an edge (`v` is in the star of `w`).
    pub(super) fn joined(&self, w: usize, v: u32) -> bool {
        self.tris[self.start[w] as usize..self.start[w + 1] as usize]
            .iter()
            .any(|&(_, o)| o.contains(&v))
    }

    /// Whether the star of `v` is flat over the motion from `x0` to `x1` (see the module
    /// docs): `normals` are the triangles' unit control normals and smallest heights (m),
    /// `reach` the distance (m) its features must keep.
    pub(super) fn flat(
        &self,
        v: usize,
        normals: &[([Vector; 3], Real)],
        x: [&[Vector]; 2],
        reach: Real,
    ) -> bool {
        let star = &self.tris[self.start[v] as usize..self.start[v + 1] as usize];
        if star.is_empty() {
            return false;
        }
        let mut sum = Vector::ZERO;
        let mut h = Real::MAX;
        for &(t, _) in star {
            let (n, ht) = normals[t as usize];
            sum += n[0] + n[1] + n[2];
            h = h.min(ht);
        }
        let ls = sum.length();
        if ls.is_nan() || ls <= 1e-6 {
            return false;
        }
        let axis = sum / ls;
        let mut c: Real = 1.0;
        for &(t, _) in star {
            let n = normals[t as usize].0;
            c = c
                .min(axis.dot(n[0]))
                .min(axis.dot(n[1]))
                .min(axis.dot(n[2]));
        }
        // `c` is NaN for a degenerate triangle: not flat.
        if !(c > MAX_CONE.cos() && (c - 1e-5) * h > reach) {
            return false;
        }
        let (limit, border) = self.limit[v];
        if limit <= -1.0 {
            return true;
        }
        let ends: &[&[Vector]] = if border { &x } else { &x[1..] };
        ends.iter().all(|x| {
            let w = x[v];
            star.iter().all(|&(_, [p, q])| {
                let (p, q) = (x[p as usize] - w, x[q as usize] - w);
                let (p, q) = (p - axis * p.dot(axis), q - axis * q.dot(axis));
                let (d, m) = (
                    p.dot(q),
                    limit * limit * p.length_squared() * q.length_squared(),
                );
                if limit >= 0.0 {
                    d > 0.0 && d * d > m
                } else {
                    d >= 0.0 || d * d < m
                }
            })
        })
    }
}
