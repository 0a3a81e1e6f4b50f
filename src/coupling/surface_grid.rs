//! The broad and narrow phases of the contact pass between published surfaces
//! ([`super::resolve_surface_contacts`]): a dense spatial hash of the triangles' swept bounding
//! boxes, and each vertex against the triangles of its cells.

use super::surfaces::SurfaceMut;
use crate::math::{Real, Vector};
use crate::par::{self, Grain};

pub(super) struct Contact {
    pub a: usize,
    pub v: usize,
    pub b: usize,
    pub tri: [usize; 3],
    pub w: [Real; 3],
    pub normal: Vector,
    pub distance: Real,
    pub friction: Real,
}

/// Closest point of triangle `t` to `p`: the barycentric weights (Ericson, "Real-Time
/// Collision Detection", 5.1.5).
pub(crate) fn closest_on_triangle(p: Vector, t: [Vector; 3]) -> [Real; 3] {
    let [a, b, c] = t;
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return [1.0, 0.0, 0.0];
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return [0.0, 1.0, 0.0];
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return [1.0 - v, v, 0.0];
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return [0.0, 0.0, 1.0];
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return [1.0 - w, 0.0, w];
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return [0.0, 1.0 - w, w];
    }
    let denom = 1.0 / (va + vb + vc);
    let (v, w) = (vb * denom, vc * denom);
    [1.0 - v - w, v, w]
}

/// The contact distance between a vertex of `a` and a triangle of `b` (m).
pub(super) fn pair_reach(a: &SurfaceMut<'_>, b: &SurfaceMut<'_>, same: bool) -> Real {
    if same {
        a.self_thickness
    } else {
        a.thickness + b.thickness
    }
}

pub(super) fn weighted(x: &[Vector], tri: [usize; 3], w: [Real; 3]) -> Vector {
    x[tri[0]] * w[0] + x[tri[1]] * w[1] + x[tri[2]] * w[2]
}

/// A dense spatial hash of every triangle's bounding box over its `previous` and current
/// corners, grown by half its surface's contact distance ([`SurfaceMut::grow`]): `start[h]..start[h + 1]` of `entries` are
/// the triangles (as `(surface, triangle)`) of the cells hashed to `h`, in surface and
/// triangle order. Built in two passes (count, fill): no allocation per cell.
pub(super) struct TriangleGrid {
    /// Per surface, how far its boxes are grown (m): half its contact distance.
    grow: Vec<Real>,
    cell: Real,
    mask: usize,
    start: Vec<u32>,
    entries: Vec<(u32, u32)>,
    /// Per surface, the grown box of each triangle.
    boxes: Vec<Vec<(Vector, Vector)>>,
}

fn hash(c: [i32; 3]) -> usize {
    (c[0].wrapping_mul(92_837_111)
        ^ c[1].wrapping_mul(689_287_499)
        ^ c[2].wrapping_mul(283_923_481)) as u32 as usize
}

impl TriangleGrid {
    /// The grid over `surfaces`; `None` when there are no triangles.
    pub fn new(surfaces: &[SurfaceMut<'_>]) -> Option<TriangleGrid> {
        let several = surfaces.len() > 1;
        let grow: Vec<Real> = surfaces.iter().map(|s| s.grow(several)).collect();
        let reach = grow.iter().fold(0.0, |m: Real, &g| m.max(g));
        let (mut extent, mut count) = (0.0, 0usize);
        let mut boxes = Vec::with_capacity(surfaces.len());
        for (s, &g) in surfaces.iter().zip(&grow) {
            let b: Vec<(Vector, Vector)> = s
                .triangles
                .iter()
                .map(|t| {
                    let (mut lo, mut hi) = (Vector::splat(Real::MAX), Vector::splat(Real::MIN));
                    for &i in t {
                        for p in [s.positions[i as usize], s.previous[i as usize]] {
                            lo = lo.min(p);
                            hi = hi.max(p);
                        }
                    }
                    (lo - Vector::splat(g), hi + Vector::splat(g))
                })
                .collect();
            for t in s.triangles {
                let [a, b, c] = t.map(|i| s.positions[i as usize]);
                extent += (a - b).length().max((b - c).length()).max((c - a).length());
            }
            count += b.len();
            boxes.push(b);
        }
        if count == 0 {
            return None;
        }
        // Cell size: the mean triangle extent, at least the largest contact distance.
        let cell = (extent / count as Real).max(4.0 * reach).max(1e-4);
        let key = |p: Vector| -> [i32; 3] { (p / cell).floor().to_array().map(|x| x as i32) };
        let cells = |(lo, hi): (Vector, Vector)| {
            let (lo, hi) = (key(lo), key(hi));
            (lo[0]..=hi[0]).flat_map(move |x| {
                (lo[1]..=hi[1]).flat_map(move |y| (lo[2]..=hi[2]).map(move |z| [x, y, z]))
            })
        };
        let mask = (2 * count).next_power_of_two() - 1;
        let mut start = vec![0u32; mask + 2];
        for b in boxes.iter().flatten() {
            for c in cells(*b) {
                start[(hash(c) & mask) + 1] += 1;
            }
        }
        for h in 1..start.len() {
            start[h] += start[h - 1];
        }
        let mut fill = start.clone();
        let mut entries = vec![(0, 0); start[mask + 1] as usize];
        for (si, b) in boxes.iter().enumerate() {
            for (ti, b) in b.iter().enumerate() {
                for c in cells(*b) {
                    let h = hash(c) & mask;
                    entries[fill[h] as usize] = (si as u32, ti as u32);
                    fill[h] += 1;
                }
            }
        }
        Some(TriangleGrid {
            grow,
            cell,
            mask,
            start,
            entries,
            boxes,
        })
    }

    /// The triangles whose grown box meets the box of the segment from `q0` to `q1` (the
    /// motion of a vertex of surface `a`, grown by that surface's half contact distance),
    /// sorted, without repeats, into `out`.
    fn candidates(
        &self,
        a: usize,
        q0: Vector,
        q1: Vector,
        keep: impl Fn(usize) -> bool,
        out: &mut Vec<(u32, u32)>,
    ) {
        out.clear();
        let g = Vector::splat(self.grow[a]);
        let (lo, hi) = (q0.min(q1) - g, q0.max(q1) + g);
        let key = |p: Vector| -> [i32; 3] { (p / self.cell).floor().to_array().map(|x| x as i32) };
        let (klo, khi) = (key(lo), key(hi));
        // A vertex that moved across more than a few cells is looked up at its two ends only.
        let span = (0..3)
            .map(|k| (khi[k] - klo[k] + 1) as usize)
            .product::<usize>();
        let mut visit = |c: [i32; 3]| {
            let h = hash(c) & self.mask;
            for &(b, t) in &self.entries[self.start[h] as usize..self.start[h + 1] as usize] {
                let (blo, bhi) = self.boxes[b as usize][t as usize];
                if keep(b as usize) && lo.cmple(bhi).all() && blo.cmple(hi).all() {
                    out.push((b, t));
                }
            }
        };
        if span <= 8 {
            for x in klo[0]..=khi[0] {
                for y in klo[1]..=khi[1] {
                    for z in klo[2]..=khi[2] {
                        visit([x, y, z]);
                    }
                }
            }
        } else {
            visit(key(q0));
            visit(key(q1));
        }
        if out.len() > 1 {
            out.sort_unstable();
            out.dedup();
        }
    }
}

/// Every vertex of every surface against the triangles near it, in a fixed order (surface,
/// vertex, then surface and triangle): the same list for any thread count.
pub(super) fn find_contacts(surfaces: &[SurfaceMut<'_>], grid: &TriangleGrid) -> Vec<Contact> {
    let mut work: Vec<(u32, u32)> = Vec::new();
    for (a, s) in surfaces.iter().enumerate() {
        if s.vertices.is_empty() {
            work.extend((0..s.positions.len() as u32).map(|v| (a as u32, v)));
        } else {
            work.extend(s.vertices.iter().map(|&v| (a as u32, v)));
        }
    }
    let found = par::filter_map(Grain::QUERY, work.len(), |i| {
        let (a, v) = (work[i].0 as usize, work[i].1 as usize);
        let mut seen = Vec::new();
        let sa = &surfaces[a];
        grid.candidates(
            a,
            sa.previous[v],
            sa.positions[v],
            |b| b != a || sa.self_contact,
            &mut seen,
        );
        let mut out = Vec::new();
        for &(b, ti) in &seen {
            if let Some(c) = vertex_triangle(surfaces, a, v, b as usize, ti as usize) {
                out.push(c);
            }
        }
        (!out.is_empty()).then_some(out)
    });
    found.into_iter().flatten().collect()
}

/// The contact of vertex `v` of surface `a` with triangle `ti` of surface `b`, if any.
fn vertex_triangle(
    surfaces: &[SurfaceMut<'_>],
    a: usize,
    v: usize,
    b: usize,
    ti: usize,
) -> Option<Contact> {
    let (sa, sb) = (&surfaces[a], &surfaces[b]);
    let p = sa.positions[v];
    let tri = sb.triangles[ti].map(|i| i as usize);
    if b == a && tri.contains(&v) {
        return None;
    }
    if sa.inverse_masses[v] == 0.0 && tri.iter().all(|&i| sb.inverse_masses[i] == 0.0) {
        return None;
    }
    let reach = pair_reach(sa, sb, a == b);
    let corners = tri.map(|i| sb.positions[i]);
    let w = closest_on_triangle(p, corners);
    let c = weighted(sb.positions, tri, w);
    let d = p - c;
    let dist = d.length();
    let prev = sb.previous;
    // How far the vertex and the triangle went since `previous`: a vertex farther
    // than the contact distance is a contact only if it went through the triangle.
    let travel = (p - sa.previous[v]).length()
        + tri
            .iter()
            .map(|&i| (sb.positions[i] - prev[i]).length())
            .fold(0.0, Real::max);
    if dist >= reach + travel {
        return None;
    }
    // The side the vertex belongs on: the side it was on at the start of the frame
    // (a sheet), or the outside (a closed surface).
    let face = (corners[1] - corners[0]).cross(corners[2] - corners[0]);
    let pf = (prev[tri[1]] - prev[tri[0]]).cross(prev[tri[2]] - prev[tri[0]]);
    let was = (sa.previous[v] - weighted(prev, tri, w)).dot(pf.normalize_or_zero());
    let side = if sb.closed || was >= 0.0 { face } else { -face };
    let side = side.try_normalize()?;
    // Signed distance on the vertex's side.
    let signed = d.dot(side);
    if sb.closed && was < -reach && signed < -reach {
        return None; // inside the closed body since before this frame: not this face's
    }
    if dist >= reach {
        // Beyond the contact distance: only a vertex that crossed the triangle (in front of
        // it then and behind it now, over its inside both times).
        let crossed = (!sb.closed || was >= -reach)
            && signed < 0.0
            && signed > -(reach + travel)
            && w.iter().all(|&x| x > 0.0)
            && closest_on_triangle(sa.previous[v], tri.map(|i| prev[i]))
                .iter()
                .all(|&x| x > 0.0);
        if !crossed {
            return None;
        }
    }
    let normal = if signed > 1e-6 && dist > 1e-9 {
        d / dist
    } else {
        side
    };
    Some(Contact {
        a,
        v,
        b,
        tri,
        w,
        normal,
        distance: if signed > 1e-6 { dist } else { signed },
        friction: 0.5 * (sa.friction + sb.friction),
    })
}
