//! Contacts between the surfaces effects publish ([`Effect::surface`](crate::Effect::surface)):
//! one effect's vertices against another's triangles (cloth against a FEM body, two FEM
//! bodies), and a cloth against itself, resolved with equal and opposite impulses.
//!
//! After every effect's stage 3, the pipeline collects the published surfaces
//! ([`SurfaceMut`]) and calls [`resolve_surface_contacts`]:
//!
//! 1. **Broad phase**: a uniform hash grid over every triangle's bounding box grown by the
//!    contact distance (cell size: the mean triangle extent, at least twice the largest
//!    thickness). A scene where no two surfaces come near costs one pass over the triangles.
//! 2. **Narrow phase**: each vertex against the triangles of the cells it falls in (of other
//!    surfaces, and of its own when the surface asks for self-contact, skipping the triangles
//!    it is a corner of): the closest point on the triangle and its barycentric weights `w`.
//!    The contact distance is the sum of the two thicknesses. The side a vertex belongs on is
//!    the side it was on at the start of the frame (`previous` positions), so a vertex that
//!    crossed a thin sheet within the frame is brought back, not pushed through; on a closed
//!    surface (a FEM body's boundary) it is the outside.
//! 3. **Response**, Gauss-Seidel over the contacts in a fixed order (surface, vertex,
//!    triangle), [`SurfaceContactParameters::iterations`] passes: the gap below the contact
//!    distance is closed by moving the vertex and the triangle's corners along the normal in
//!    proportion to their inverse masses (`1/m_eff = 1/m_v + sum w_i^2 / m_i`), and the
//!    approaching normal velocity is removed with an inelastic impulse `j n` on the vertex and
//!    `-w_i j n` on the corners, with Coulomb friction on the tangential velocity. What one
//!    side gains the other loses: momentum is conserved to rounding.

use std::collections::HashMap;

use crate::error::{check_param, Result};
use crate::math::{Real, Vector};

/// What an effect lets other effects touch, borrowed for the contact pass after stage 3.
pub struct SurfaceMut<'a> {
    /// Vertex positions (m), moved by the contact pass.
    pub positions: &'a mut [Vector],
    /// Vertex velocities (m/s), changed by the contact pass.
    pub velocities: &'a mut [Vector],
    /// Positions at the start of the frame (m), which side of a sheet a vertex was on.
    pub previous: &'a [Vector],
    /// Inverse vertex masses (1/kg); `0` for pinned vertices, which are not moved.
    pub inverse_masses: &'a [Real],
    /// Triangles over `positions`.
    pub triangles: &'a [[u32; 3]],
    /// Vertices that take part (a FEM body's boundary vertices); empty: all.
    pub vertices: &'a [u32],
    /// Half the contact distance this surface keeps (m): two surfaces stay `thickness_a +
    /// thickness_b` apart.
    pub thickness: Real,
    /// Whether the triangles bound a closed, outward-wound surface (vertices belong outside),
    /// rather than a two-sided sheet.
    pub closed: bool,
    /// Whether the surface's own vertices collide with its own triangles (cloth
    /// self-collision).
    pub self_contact: bool,
    /// Coulomb friction coefficient of this surface; a contact uses the mean of its two.
    pub friction: Real,
}

/// The accuracy knobs of the surface contact pass.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct SurfaceContactParameters {
    /// Gauss-Seidel passes over the contacts (default `4`). Cost: linear; more passes settle
    /// stacks of contacts (a vertex touching two triangles) more exactly. At least 1, at most
    /// 64.
    pub iterations: u32,
}

impl Default for SurfaceContactParameters {
    fn default() -> Self {
        Self { iterations: 4 }
    }
}

impl SurfaceContactParameters {
    /// Checks the knobs.
    ///
    /// # Errors
    /// [`PliantError::BadParameter`](crate::PliantError::BadParameter) naming the knob.
    pub fn validate(&self) -> Result<()> {
        check_param("iterations", self.iterations as Real, "in 1..=64", |x| {
            (1.0..=64.0).contains(&x)
        })
    }
}

/// What a contact pass did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SurfaceContactStats {
    /// Vertex-triangle pairs within the contact distance.
    pub contacts: usize,
    /// The largest gap closed, below the contact distance (m).
    pub max_depth: Real,
}

struct Contact {
    a: usize,
    v: usize,
    b: usize,
    tri: [usize; 3],
    w: [Real; 3],
    normal: Vector,
    distance: Real,
    friction: Real,
}

/// Closest point of triangle `t` to `p`: the barycentric weights (Ericson, "Real-Time
/// Collision Detection", 5.1.5).
fn closest_on_triangle(p: Vector, t: [Vector; 3]) -> [Real; 3] {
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

fn weighted(x: &[Vector], tri: [usize; 3], w: [Real; 3]) -> Vector {
    x[tri[0]] * w[0] + x[tri[1]] * w[1] + x[tri[2]] * w[2]
}

/// Finds and resolves the contacts between `surfaces` (and within those that ask for it).
/// Cost: nothing beyond building the hash grid when no two surfaces come near.
///
/// `touched` is set to one flag per surface: whether the pass moved any of its vertices (so the
/// effect can tell its own energy checks that the change came from outside).
pub fn resolve_surface_contacts(
    surfaces: &mut [SurfaceMut<'_>],
    params: &SurfaceContactParameters,
    touched: &mut Vec<bool>,
) -> SurfaceContactStats {
    touched.clear();
    touched.resize(surfaces.len(), false);
    let mut stats = SurfaceContactStats::default();
    if surfaces.is_empty() || !(surfaces.len() > 1 || surfaces.iter().any(|s| s.self_contact)) {
        return stats;
    }
    let max_thickness = surfaces.iter().map(|s| s.thickness).fold(0.0, Real::max);
    // Cell size: the mean triangle extent, at least twice the largest contact distance.
    let (mut extent, mut count) = (0.0, 0usize);
    for s in surfaces.iter() {
        for t in s.triangles {
            let [a, b, c] = t.map(|i| s.positions[i as usize]);
            extent += (a - b).length().max((b - c).length()).max((c - a).length());
            count += 1;
        }
    }
    if count == 0 {
        return stats;
    }
    let cell = (extent / count as Real).max(4.0 * max_thickness).max(1e-4);
    let key = |p: Vector| -> [i32; 3] { (p / cell).floor().to_array().map(|x| x as i32) };
    let mut grid: HashMap<[i32; 3], Vec<(u32, u32)>> = HashMap::new();
    for (si, s) in surfaces.iter().enumerate() {
        let reach = 2.0 * max_thickness;
        for (ti, t) in s.triangles.iter().enumerate() {
            let [a, b, c] = t.map(|i| s.positions[i as usize]);
            let (lo, hi) = (
                key(a.min(b).min(c) - Vector::splat(reach)),
                key(a.max(b).max(c) + Vector::splat(reach)),
            );
            for x in lo[0]..=hi[0] {
                for y in lo[1]..=hi[1] {
                    for z in lo[2]..=hi[2] {
                        grid.entry([x, y, z])
                            .or_default()
                            .push((si as u32, ti as u32));
                    }
                }
            }
        }
    }
    // Narrow phase, in a fixed order.
    let mut contacts = Vec::new();
    let mut seen: Vec<(u32, u32)> = Vec::new();
    for (a, sa) in surfaces.iter().enumerate() {
        let n = sa.positions.len();
        let all: Vec<u32>;
        let vertices = if sa.vertices.is_empty() {
            all = (0..n as u32).collect();
            &all
        } else {
            sa.vertices
        };
        for &v in vertices {
            let v = v as usize;
            let p = sa.positions[v];
            // The cells of the vertex now and at the start of the frame, so a vertex that went
            // through a triangle within the frame still meets it.
            seen.clear();
            for q in [p, sa.previous[v]] {
                if let Some(cands) = grid.get(&key(q)) {
                    seen.extend(cands.iter().copied().filter(|&(b, _)| {
                        let b = b as usize;
                        b != a || sa.self_contact
                    }));
                }
            }
            if seen.is_empty() {
                continue;
            }
            seen.sort_unstable();
            seen.dedup();
            for &(b, ti) in &seen {
                let (b, ti) = (b as usize, ti as usize);
                let sb = &surfaces[b];
                let tri = sb.triangles[ti].map(|i| i as usize);
                if b == a && tri.contains(&v) {
                    continue;
                }
                if sa.inverse_masses[v] == 0.0 && tri.iter().all(|&i| sb.inverse_masses[i] == 0.0) {
                    continue;
                }
                let reach = sa.thickness + sb.thickness;
                let corners = tri.map(|i| sb.positions[i]);
                let w = closest_on_triangle(p, corners);
                let c = weighted(sb.positions, tri, w);
                let d = p - c;
                let dist = d.length();
                if dist >= reach {
                    continue;
                }
                // The side the vertex belongs on: the side it was on at the start of the frame
                // (a sheet), or the outside (a closed surface).
                let face = (corners[1] - corners[0]).cross(corners[2] - corners[0]);
                let prev = sb.previous;
                let pf = (prev[tri[1]] - prev[tri[0]]).cross(prev[tri[2]] - prev[tri[0]]);
                let was = (sa.previous[v] - weighted(prev, tri, w)).dot(pf.normalize_or_zero());
                let side = if sb.closed || was >= 0.0 { face } else { -face };
                let Some(side) = side.try_normalize() else {
                    continue;
                };
                // Signed distance on the vertex's side.
                let signed = d.dot(side);
                if sb.closed && was < -reach && signed < -reach {
                    continue; // inside the closed body since before this frame: not this face's
                }
                let normal = if signed > 1e-6 && dist > 1e-9 {
                    d / dist
                } else {
                    side
                };
                contacts.push(Contact {
                    a,
                    v,
                    b,
                    tri,
                    w,
                    normal,
                    distance: if signed > 1e-6 { dist } else { signed },
                    friction: 0.5 * (sa.friction + sb.friction),
                });
            }
        }
    }
    stats.contacts = contacts.len();
    for k in &contacts {
        touched[k.a] = true;
        touched[k.b] = true;
        let reach = surfaces[k.a].thickness + surfaces[k.b].thickness;
        stats.max_depth = stats.max_depth.max(reach - k.distance);
    }
    // Response.
    for _ in 0..params.iterations.max(1) {
        for k in &contacts {
            let im_v = surfaces[k.a].inverse_masses[k.v];
            let im_t = k.tri.map(|i| surfaces[k.b].inverse_masses[i]);
            let denom = im_v
                + k.w[0] * k.w[0] * im_t[0]
                + k.w[1] * k.w[1] * im_t[1]
                + k.w[2] * k.w[2] * im_t[2];
            if denom <= 0.0 {
                continue;
            }
            let reach = surfaces[k.a].thickness + surfaces[k.b].thickness;
            let p = surfaces[k.a].positions[k.v];
            let c = weighted(surfaces[k.b].positions, k.tri, k.w);
            let gap = (p - c).dot(k.normal);
            let push = reach - gap;
            if push > 0.0 {
                let s = push / denom;
                surfaces[k.a].positions[k.v] += k.normal * (s * im_v);
                for ((&i, &w), &im) in k.tri.iter().zip(&k.w).zip(&im_t) {
                    surfaces[k.b].positions[i] -= k.normal * (s * w * im);
                }
            }
            let vv = surfaces[k.a].velocities[k.v];
            let vt = weighted(surfaces[k.b].velocities, k.tri, k.w);
            let rel = vv - vt;
            let vn = rel.dot(k.normal);
            if vn >= 0.0 {
                continue;
            }
            let jn = -vn / denom;
            let tangential = rel - k.normal * vn;
            let tl = tangential.length();
            let jt = if tl > 1e-9 {
                (tl / denom).min(k.friction * jn)
            } else {
                0.0
            };
            let impulse = k.normal * jn
                - if tl > 1e-9 {
                    tangential * (jt / tl)
                } else {
                    Vector::ZERO
                };
            surfaces[k.a].velocities[k.v] += impulse * im_v;
            for ((&i, &w), &im) in k.tri.iter().zip(&k.w).zip(&im_t) {
                surfaces[k.b].velocities[i] -= impulse * (w * im);
            }
        }
    }
    stats
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closest_point_regions() {
        let t = [Vector::ZERO, Vector::X, Vector::Y];
        let w = closest_on_triangle(Vector::new(0.2, 0.2, 1.0), t);
        assert!(
            (w[0] - 0.6).abs() < 1e-6 && (w[1] - 0.2).abs() < 1e-6 && (w[2] - 0.2).abs() < 1e-6
        );
        assert_eq!(
            closest_on_triangle(Vector::new(-1.0, -1.0, 0.0), t),
            [1.0, 0.0, 0.0]
        );
        assert_eq!(
            closest_on_triangle(Vector::new(2.0, -0.5, 0.0), t),
            [0.0, 1.0, 0.0]
        );
        let w = closest_on_triangle(Vector::new(0.5, -1.0, 0.3), t);
        assert!((w[0] - 0.5).abs() < 1e-6 && (w[1] - 0.5).abs() < 1e-6 && w[2] == 0.0);
        let w = closest_on_triangle(Vector::new(1.0, 1.0, 0.0), t);
        assert!((w[1] - 0.5).abs() < 1e-6 && (w[2] - 0.5).abs() < 1e-6);
    }

    /// A particle falling onto a free sheet: the impulse conserves momentum exactly and the
    /// particle ends on its side, the contact distance away.
    #[test]
    fn vertex_on_sheet_conserves_momentum_and_stays_on_its_side() {
        let mut sheet_x = vec![
            Vector::new(-1.0, 0.0, -1.0),
            Vector::new(1.0, 0.0, -1.0),
            Vector::new(0.0, 0.0, 1.0),
        ];
        let sheet_prev = sheet_x.clone();
        let mut sheet_v = vec![Vector::ZERO; 3];
        let tri = [[0u32, 2, 1]];
        // The particle came from above and ended 1 mm below the sheet.
        let mut px = vec![Vector::new(0.1, -0.001, -0.2)];
        let pprev = vec![Vector::new(0.1, 0.05, -0.2)];
        let mut pv = vec![Vector::new(0.3, -2.0, 0.0)];
        let (m_sheet, m_p) = (0.5, 0.2);
        let p0 = pv[0] * m_p + sheet_v.iter().sum::<Vector>() * m_sheet;
        let mut surfaces = [
            SurfaceMut {
                positions: &mut px,
                velocities: &mut pv,
                previous: &pprev,
                inverse_masses: &[1.0 / m_p],
                triangles: &[],
                vertices: &[],
                thickness: 0.005,
                closed: false,
                self_contact: false,
                friction: 0.3,
            },
            SurfaceMut {
                positions: &mut sheet_x,
                velocities: &mut sheet_v,
                previous: &sheet_prev,
                inverse_masses: &[1.0 / m_sheet; 3],
                triangles: &tri,
                vertices: &[],
                thickness: 0.005,
                closed: false,
                self_contact: false,
                friction: 0.3,
            },
        ];
        let mut touched = Vec::new();
        let stats = resolve_surface_contacts(
            &mut surfaces,
            &SurfaceContactParameters::default(),
            &mut touched,
        );
        assert_eq!(touched, [true, true]);
        assert_eq!(stats.contacts, 1);
        let p1 = surfaces[0].velocities[0] * m_p
            + surfaces[1].velocities.iter().sum::<Vector>() * m_sheet;
        println!("momentum before {p0:?} after {p1:?}");
        assert!((p1 - p0).length() < 1e-6 * p0.length());
        // Above the sheet by the contact distance, no longer approaching it.
        let sheet_y = surfaces[1].positions.iter().map(|p| p.y).sum::<Real>() / 3.0;
        let gap = surfaces[0].positions[0].y - sheet_y;
        assert!((gap - 0.01).abs() < 1e-4, "gap {gap}");
        let corners = [0, 1, 2].map(|i| surfaces[1].positions[i]);
        let w = closest_on_triangle(
            surfaces[0].positions[0],
            [corners[0], corners[2], corners[1]],
        );
        let at = weighted(surfaces[1].velocities, [0, 2, 1], w);
        let rel = surfaces[0].velocities[0].y - at.y;
        assert!(rel >= -1e-5, "still approaching at {rel}");
    }
}
