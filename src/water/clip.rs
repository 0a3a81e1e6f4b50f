//! Exact footprints: a closed triangle mesh cut into the vertical prisms of the columns under
//! it ([`Piece`]s), and the integrals the water needs from them (the submerged volume and its
//! centroid per column, the bottom and cover for the mask, the hydrostatic pressure on each
//! triangle), all exact for the mesh at a flat surface level per column.
//!
//! For a closed, outward-wound mesh, a vertical line through it crosses it at bottoms (faces
//! pointing down) and tops (faces pointing up), alternately. So the length of the line inside
//! the body and below a height `L` is `sum_k sign(n_y) clamp(y_k, 0, L)` over its crossings,
//! and the submerged volume in a column is `sum_pieces int clamp(y, 0, L) dA_xz` with the
//! *signed* projected area (positive for up-facing pieces). Each piece is a triangle clipped
//! to the column's square (Sutherland-Hodgman, 4 edges, at most 7 corners); `y` is linear on
//! it, so after one more clip at `y = L` (and at the floor) the integrals of polynomials of
//! degree 2 are exact with the edge-midpoint rule on a fan of triangles.

use crate::math::Vector;

use super::grid::{HeightGrid, Rect};

/// A corner of a clipped polygon: world position (f64, `y` above the floor).
#[derive(Clone, Copy, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub(super) struct Corner {
    pub(super) p: [f64; 3],
}

/// A clipped polygon, at most 9 corners (a triangle cut by 4 column edges, then by 2 levels).
#[derive(Clone, Copy)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub(super) struct Poly {
    pub(super) n: usize,
    pub(super) c: [Corner; 9],
}

impl Poly {
    fn new() -> Self {
        Poly {
            n: 0,
            c: [Corner::default(); 9],
        }
    }

    /// A horizontal square of side `side` centred on `(x, z)` at height `y`, facing up or down.
    pub(super) fn square(x: f64, z: f64, side: f64, y: f64, up: bool) -> Self {
        let h = 0.5 * side;
        let mut corners = [
            (x - h, z - h),
            (x - h, z + h),
            (x + h, z + h),
            (x + h, z - h),
        ];
        if !up {
            corners.reverse();
        }
        let mut poly = Poly::new();
        for (cx, cz) in corners {
            poly.push(Corner { p: [cx, y, cz] });
        }
        poly
    }

    fn corners(&self) -> &[Corner] {
        &self.c[..self.n]
    }

    /// The part where `sign (p[axis] - value) <= 0`.
    fn clip(&self, axis: usize, value: f64, sign: f64) -> Poly {
        let mut out = Poly::new();
        let n = self.n;
        for k in 0..n {
            let (a, b) = (self.c[k], self.c[(k + 1) % n]);
            let (da, db) = (sign * (a.p[axis] - value), sign * (b.p[axis] - value));
            if da <= 0.0 {
                out.push(a);
            }
            if (da < 0.0 && db > 0.0) || (da > 0.0 && db < 0.0) {
                let t = da / (da - db);
                let mut c = Corner::default();
                for d in 0..3 {
                    c.p[d] = a.p[d] + t * (b.p[d] - a.p[d]);
                }
                c.p[axis] = value;
                out.push(c);
            }
        }
        out
    }

    fn push(&mut self, c: Corner) {
        if self.n < self.c.len() {
            self.c[self.n] = c;
            self.n += 1;
        }
    }

    /// Signed area of the projection on the xz plane, positive for an up-facing polygon.
    pub(super) fn area_xz(&self) -> f64 {
        let c = self.corners();
        let mut a = 0.0;
        for k in 0..c.len() {
            let (p, q) = (c[k].p, c[(k + 1) % c.len()].p);
            a += p[2] * q[0] - p[0] * q[2];
        }
        0.5 * a
    }

    /// Calls `f` with each triangle of a fan over the polygon.
    fn fan(&self, mut f: impl FnMut(&Corner, &Corner, &Corner)) {
        for k in 1..self.n.saturating_sub(1) {
            f(&self.c[0], &self.c[k], &self.c[k + 1]);
        }
    }
}

/// One triangle of a mesh clipped to one column's square.
#[derive(Clone, Copy)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub(super) struct Piece {
    /// Local index of the column in the footprint's rectangle.
    pub(super) column: u32,
    /// Index of the triangle in the mesh.
    pub(super) triangle: u32,
    pub(super) poly: Poly,
}

/// The square of a polygon's largest extent, the scale of its areas.
fn flat_scale(poly: &Poly) -> f64 {
    let c = poly.corners();
    let mut s: f64 = 0.0;
    for a in c {
        for b in c {
            s = s
                .max((a.p[0] - b.p[0]).abs())
                .max((a.p[1] - b.p[1]).abs())
                .max((a.p[2] - b.p[2]).abs());
        }
    }
    s * s
}

/// Cuts a closed mesh (`y` above the floor) into pieces over the columns of `rect` (the
/// triangles' parts outside it are dropped), sorted by column; `start` gets the offsets.
/// Vertical triangles are kept only `with_walls` (for the pressure on a pliant body's sides;
/// the columns' volumes do not need them).
pub(super) fn cut(
    g: &HeightGrid,
    rect: &Rect,
    vertices: &[[f64; 3]],
    triangles: &[[u32; 3]],
    with_walls: bool,
    pieces: &mut Vec<Piece>,
    start: &mut Vec<u32>,
) {
    pieces.clear();
    start.clear();
    let dx = g.spacing() as f64;
    let o = g.origin();
    let (ox, oz) = (o.x as f64, o.z as f64);
    for (t, tri) in triangles.iter().enumerate() {
        let mut poly = Poly::new();
        for &v in tri {
            poly.push(Corner {
                p: vertices[v as usize],
            });
        }
        if !with_walls && poly.area_xz().abs() <= 1e-12 * flat_scale(&poly) {
            // A vertical face adds nothing to the columns' integrals (zero projected area).
            continue;
        }
        let (mut x0, mut x1, mut z0, mut z1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for c in poly.corners() {
            x0 = x0.min(c.p[0]);
            x1 = x1.max(c.p[0]);
            z0 = z0.min(c.p[2]);
            z1 = z1.max(c.p[2]);
        }
        if !(x0.is_finite() && x1.is_finite() && z0.is_finite() && z1.is_finite()) {
            continue;
        }
        // Columns whose squares [c - dx/2, c + dx/2] overlap the triangle's bounds.
        let col = |v: f64, o: f64| ((v - o) / dx + 0.5).floor();
        let i0 = col(x0, ox).max(rect.i0 as f64) as usize;
        let i1 = col(x1, ox).min(rect.i1 as f64);
        let j0 = col(z0, oz).max(rect.j0 as f64) as usize;
        let j1 = col(z1, oz).min(rect.j1 as f64);
        if i1 < i0 as f64 || j1 < j0 as f64 {
            continue;
        }
        let (i1, j1) = (i1 as usize, j1 as usize);
        for i in i0..=i1 {
            let xl = ox + (i as f64 - 0.5) * dx;
            let strip = poly.clip(0, xl, -1.0).clip(0, xl + dx, 1.0);
            if strip.n < 3 {
                continue;
            }
            for j in j0..=j1 {
                let zl = oz + (j as f64 - 0.5) * dx;
                let cell = strip.clip(2, zl, -1.0).clip(2, zl + dx, 1.0);
                if cell.n >= 3 && cell.area_xz() != 0.0 {
                    pieces.push(Piece {
                        column: rect.local(i, j) as u32,
                        triangle: t as u32,
                        poly: cell,
                    });
                }
            }
        }
    }
    // By column (a counting sort: one copy of each piece).
    start.clear();
    start.resize(rect.len() + 1, 0);
    for p in pieces.iter() {
        start[p.column as usize + 1] += 1;
    }
    for l in 0..rect.len() {
        start[l + 1] += start[l];
    }
    if pieces.is_empty() {
        return;
    }
    let mut next = start.clone();
    let mut sorted = vec![pieces[0]; pieces.len()];
    for p in pieces.iter() {
        let k = &mut next[p.column as usize];
        sorted[*k as usize] = *p;
        *k += 1;
    }
    *pieces = sorted;
}

/// The mask's view of one column: the covered fraction of its square, the mean bottom over
/// the covered part and the highest top (m above the floor); `None` if no piece is there.
pub(super) fn column_extent(pieces: &[Piece], cell_area: f64) -> Option<(f64, f64, f64)> {
    let (mut down, mut low, mut top) = (0.0f64, 0.0f64, f64::NEG_INFINITY);
    for p in pieces {
        let a = p.poly.area_xz();
        if a < 0.0 {
            let mut m = 0.0;
            p.poly.fan(|q0, q1, q2| {
                let t = Poly::tri_area_xz(q0, q1, q2);
                m += t * (q0.p[1] + q1.p[1] + q2.p[1]) / 3.0;
            });
            down -= a;
            low -= m;
        } else {
            for c in p.poly.corners() {
                top = top.max(c.p[1]);
            }
        }
    }
    if down <= 0.0 || !top.is_finite() {
        return None;
    }
    Some(((down / cell_area).min(1.0), low / down, top))
}

impl Poly {
    fn tri_area_xz(a: &Corner, b: &Corner, c: &Corner) -> f64 {
        let (u, v) = (
            [b.p[0] - a.p[0], b.p[2] - a.p[2]],
            [c.p[0] - a.p[0], c.p[2] - a.p[2]],
        );
        0.5 * (u[1] * v[0] - u[0] * v[1])
    }
}

/// The submerged part of one column below the level `level` (m above the floor), above the
/// floor: its volume (m³) and its first moments `int (x, y, z) dV` (y above the floor).
pub(super) fn wet(pieces: &[Piece], level: f64) -> (f64, [f64; 3]) {
    let (mut v, mut m) = (0.0f64, [0.0f64; 3]);
    // A fan triangle on which the line's clamped height is `h(p)` at its corners (linear).
    let mut add = |poly: &Poly, h: &dyn Fn(&Corner) -> f64| {
        poly.fan(|a, b, c| {
            let t = Poly::tri_area_xz(a, b, c);
            let (ha, hb, hc) = (h(a), h(b), h(c));
            v += t * (ha + hb + hc) / 3.0;
            // Degree 2, exact with the edge midpoints.
            for (p, q, hp, hq) in [(a, b, ha, hb), (b, c, hb, hc), (c, a, hc, ha)] {
                let hm = 0.5 * (hp + hq);
                m[0] += t / 3.0 * 0.5 * (p.p[0] + q.p[0]) * hm;
                m[1] += t / 3.0 * 0.5 * hm * hm;
                m[2] += t / 3.0 * 0.5 * (p.p[2] + q.p[2]) * hm;
            }
        });
    };
    let level = level.max(0.0);
    for p in pieces {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for c in p.poly.corners() {
            lo = lo.min(c.p[1]);
            hi = hi.max(c.p[1]);
        }
        // Most pieces lie wholly on one side of the level (a body's bottom below, its top
        // above): the clips would return the piece itself and an empty polygon.
        if lo > 0.0 && hi < level {
            add(&p.poly, &|c: &Corner| c.p[1]);
        } else if lo > level {
            add(&p.poly, &|_: &Corner| level);
        } else {
            let below = p.poly.clip(1, level, 1.0).clip(1, 0.0, -1.0);
            add(&below, &|c: &Corner| c.p[1]);
            let above = p.poly.clip(1, level, -1.0);
            add(&above, &|_: &Corner| level);
        }
    }
    (v, m)
}

/// The hydrostatic pressure `rho g (level - y)` on one piece below `level`, as forces on the
/// three corners of its triangle (N): the consistent load `-int p N_i n dA` with `N_i` the
/// barycentric weights, so the forces' sum and moment are the pressure's exactly.
pub(super) fn pressure(
    piece: &Piece,
    corners: [[f64; 3]; 3],
    level: f64,
    rho_g: f64,
) -> [[f64; 3]; 3] {
    let mut f = [[0.0f64; 3]; 3];
    let below = piece.poly.clip(1, level, 1.0);
    // Barycentric weights of a point of the triangle's plane (by sub-areas along its normal).
    let [t0, t1, t2] = corners;
    let n = cross(sub(t1, t0), sub(t2, t0));
    let nn = dot(n, n);
    if nn <= 0.0 {
        return f;
    }
    let bary = |p: [f64; 3]| -> [f64; 3] {
        let b1 = dot(cross(sub(p, t0), sub(t2, t0)), n) / nn;
        let b2 = dot(cross(sub(t1, t0), sub(p, t0)), n) / nn;
        [1.0 - b1 - b2, b1, b2]
    };
    below.fan(|a, b, c| {
        let (u, w) = (sub(b.p, a.p), sub(c.p, a.p));
        // Vector area, outward for an outward-wound mesh (clipping keeps the winding).
        let area = [
            0.5 * (u[1] * w[2] - u[2] * w[1]),
            0.5 * (u[2] * w[0] - u[0] * w[2]),
            0.5 * (u[0] * w[1] - u[1] * w[0]),
        ];
        for (p, q) in [(a, b), (b, c), (c, a)] {
            let mid = [
                0.5 * (p.p[0] + q.p[0]),
                0.5 * (p.p[1] + q.p[1]),
                0.5 * (p.p[2] + q.p[2]),
            ];
            let pr = rho_g * (level - mid[1]) / 3.0;
            let b = bary(mid);
            for i in 0..3 {
                let bi = b[i];
                for d in 0..3 {
                    f[i][d] -= pr * bi * area[d];
                }
            }
        }
    });
    f
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// A world point (f32) as f64 with `y` above `floor`.
pub(super) fn lift(v: Vector, floor: f64) -> [f64; 3] {
    [v.x as f64, v.y as f64 - floor, v.z as f64]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::{Pose, Rotation};
    use rapier3d::parry::shape::{Ball, Capsule, Cuboid, Shape};

    /// Sum over the columns of the wet volume of `shape` at `level`, and of the columns' bottoms
    /// times their cover.
    fn wet_total(shape: &dyn Shape, pose: &Pose, level: f64) -> (f64, [f64; 3]) {
        let g = HeightGrid::new(40, 40, 0.1, Vector::new(-2.0, -1.0, -2.0)).unwrap();
        let (mut v, mut t) = (Vec::new(), Vec::new());
        assert!(super::super::shapes::append_mesh(
            shape, pose, -1.0, &mut v, &mut t
        ));
        let rect = g.full_rect();
        let (mut pieces, mut start) = (Vec::new(), Vec::new());
        cut(&g, &rect, &v, &t, false, &mut pieces, &mut start);
        let (mut vol, mut m) = (0.0, [0.0; 3]);
        for l in 0..rect.len() {
            let (a, b) = wet(&pieces[start[l] as usize..start[l + 1] as usize], level);
            vol += a;
            for d in 0..3 {
                m[d] += b[d];
            }
        }
        (vol, m)
    }

    /// A box cut into columns at any yaw and tilt: the wet volume and its centroid are the
    /// exact ones of the box below the plane.
    #[test]
    fn box_wet_volume_is_exact() {
        let c = Cuboid::new(Vector::new(0.5, 0.2, 0.3));
        for (yaw, tilt, x) in [(0.0, 0.0, 0.0), (0.785, 0.0, 0.001), (0.3, 0.05, 0.037)] {
            let rot = Rotation::from_rotation_y(yaw) * Rotation::from_rotation_x(tilt);
            let pose = Pose::from_parts(Vector::new(x, 0.0, 0.02), rot);
            // Level at the box's centre (y = 0 is 1 m above the floor): for tilt 0 half of it.
            let (v, m) = wet_total(&c, &pose, 1.0);
            if tilt == 0.0 {
                let exact = 0.12;
                println!("yaw {yaw}: {v} vs {exact}");
                assert!((v / exact - 1.0).abs() < 1e-6, "{v} {exact}");
                // Centroid of the lower half: 0.1 m below the centre, 0.9 above the floor.
                assert!((m[1] / v - 0.9).abs() < 1e-6, "{}", m[1] / v);
                assert!((m[0] / v - x as f64).abs() < 1e-6, "{}", m[0] / v);
            }
            // Fully submerged: the whole box.
            let (v, _) = wet_total(&c, &pose, 2.0);
            assert!((v / 0.24 - 1.0).abs() < 1e-6, "{v}");
        }
    }

    /// Balls and capsules: the tessellation is scaled to the exact volume; half submerged
    /// (by symmetry) is exact too, a quarter within 0.2 %.
    #[test]
    fn ball_and_capsule_volumes() {
        let ball = Ball::new(0.25);
        let pi = std::f64::consts::PI;
        let pose = Pose::from_translation(Vector::new(0.013, 0.0, -0.021));
        let full = 4.0 / 3.0 * pi * 0.25f64.powi(3);
        let (v, _) = wet_total(&ball, &pose, 2.0);
        assert!((v / full - 1.0).abs() < 1e-6, "{v} {full}");
        let (v, _) = wet_total(&ball, &pose, 1.0);
        assert!((v / (0.5 * full) - 1.0).abs() < 1e-6, "{v}");
        // Cap of height r/2: pi h^2 (3r - h) / 3.
        let (r, h) = (0.25f64, 0.125f64);
        let cap = pi * h * h * (3.0 * r - h) / 3.0;
        let (v, _) = wet_total(&ball, &pose, 1.0 - 0.125);
        println!("ball cap {v} vs {cap}: {:.2e}", v / cap - 1.0);
        assert!((v / cap - 1.0).abs() < 2e-3, "{v} {cap}");
        let capsule = Capsule::new_x(0.4, 0.2);
        let full = pi * 0.04 * 0.8 + 4.0 / 3.0 * pi * 0.008;
        let (v, _) = wet_total(&capsule, &pose, 2.0);
        assert!((v / full - 1.0).abs() < 1e-6, "{v} {full}");
        let (v, _) = wet_total(&capsule, &pose, 1.0);
        assert!((v / (0.5 * full) - 1.0).abs() < 1e-6, "{v}");
    }
}
