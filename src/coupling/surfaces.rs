//! Contacts between the surfaces effects publish ([`Effect::surface`](crate::Effect::surface)):
//! one effect's vertices against another's triangles (cloth against a FEM body, two FEM
//! bodies), and a surface against itself when it asks for it ([`SurfaceMut::self_contact`]),
//! resolved with equal and opposite impulses. (A cloth's self-collision does not come here: it
//! runs inside the cloth's substeps, see
//! [`ClothParameters::self_collision`](crate::cloth::ClothParameters::self_collision).)
//!
//! After each slice of stage 3 in which published surfaces are near each other (see
//! [the coupling layer](crate::coupling#effects-against-effects)), the pipeline collects the
//! published surfaces ([`SurfaceMut`]) and calls [`resolve_surface_contacts`]:
//!
//! 1. **Broad phase**: a dense spatial hash (a table of twice as many buckets as triangles,
//!    filled in two passes, in triangle order) of every triangle's bounding box over its
//!    `previous` and current corners, grown by half its surface's contact distance (cell size:
//!    the mean triangle extent, at least four times that).
//! 2. **Narrow phase**, in parallel over the vertices, collected in vertex order: each vertex's
//!    motion box against the triangles of the cells it covers (of other
//!    surfaces, and of its own when the surface asks for self-contact, skipping the triangles
//!    it is a corner of): the closest point on the triangle and its barycentric weights `w`.
//!    The contact distance is the sum of the two thicknesses (a surface against itself: its
//!    `self_thickness`). The side a vertex belongs on is
//!    the side it was on at `previous` positions (the start of the frame, or of the slice of
//!    it the pass follows), so a vertex that crossed a thin sheet since then is brought back,
//!    not pushed through, however far behind it is now (by at most how far the two moved,
//!    over the triangle's inside then and now); on a closed surface (a FEM body's boundary) it is the outside.
//! 3. **Response**, Gauss-Seidel over the contacts in a fixed order (surface, vertex,
//!    triangle), [`SurfaceContactParameters::iterations`] passes: the gap below the contact
//!    distance is closed by moving the vertex and the triangle's corners along the normal in
//!    proportion to their inverse masses (`1/m_eff = 1/m_v + sum w_i^2 / m_i`), and the
//!    approaching normal velocity is removed with an inelastic impulse `j n` on the vertex and
//!    `-w_i j n` on the corners, with Coulomb friction on the tangential velocity. What one
//!    side gains the other loses: momentum is conserved to rounding.

use super::surface_grid::{find_contacts, pair_reach, weighted, TriangleGrid};
use crate::error::{check_param, Result};
use crate::math::{Real, Vector};
use crate::world::ParticleState;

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
    /// The whole distance (m) two parts of this surface keep from each other when
    /// `self_contact` is set.
    pub self_thickness: Real,
    /// Coulomb friction coefficient of this surface; a contact uses the mean of its two.
    pub friction: Real,
}

impl<'a> SurfaceMut<'a> {
    /// A two-sided sheet over a particle state (`previous`: the state at the start of the
    /// frame), all vertices taking part, no self-contact; set `closed` and the self-contact
    /// fields after when they differ.
    pub fn of_particles(
        state: &'a mut ParticleState,
        previous: &'a ParticleState,
        inverse_masses: &'a [Real],
        triangles: &'a [[u32; 3]],
        thickness: Real,
        friction: Real,
    ) -> SurfaceMut<'a> {
        SurfaceMut {
            positions: &mut state.positions,
            velocities: &mut state.velocities,
            previous: &previous.positions,
            inverse_masses,
            triangles,
            vertices: &[],
            thickness,
            closed: false,
            self_contact: false,
            self_thickness: 0.0,
            friction,
        }
    }

    /// Half the largest contact distance this surface can take part in (m): its thickness
    /// when it meets other surfaces (`several`), half its self-contact distance.
    pub(super) fn grow(&self, several: bool) -> Real {
        let other = if several { self.thickness } else { 0.0 };
        let own = if self.self_contact {
            0.5 * self.self_thickness
        } else {
            0.0
        };
        other.max(own)
    }
}

/// The accuracy knobs of the surface contact pass.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct SurfaceContactParameters {
    /// Gauss-Seidel passes over the contacts (default `4`). Cost: linear; more passes settle
    /// stacks of contacts (a vertex touching two triangles) more exactly. At least 1, at most
    /// 64.
    pub iterations: u32,
    /// The most slices the pipeline cuts stage 3 of a frame into when surfaces are near each
    /// other (default `8`): enough that no vertex goes farther than half its contact distance
    /// in a slice, but no more than this, nor fewer than the effects' own substeps. Cost: the
    /// effects near each other take at least this many substeps when they move fast (a cloth
    /// of one substep then costs up to this many times its own step), and the contact pass
    /// runs once per slice. At least 1, at most 64.
    pub max_slices: u32,
    /// Kelvin–Voigt damping time `beta` (s) of a support between two surfaces: a free body
    /// (a surface with no pinned vertex, such as a FEM cube) carried by a surface anchored to
    /// the world (one with pinned vertices, such as a cloth hung from its corners). The
    /// anchored surface's effect damps its own deformation, but a light cloth cannot take a
    /// heavy body's momentum through its vertices: a 5.4 kg FEM cube on a 1 kg pinned cloth
    /// bounced for more than 10 s. A support of stress `k (e + beta de/dt)` that is light
    /// against the body gives it its elastic force `F` plus `beta dF/dt`, whose reaction
    /// reaches the pins. Each frame the carried body gets `beta (J - J_prev) / dt` (`J` the
    /// pass's impulse on it over the frame, `J_prev` the last frame's), as one velocity change
    /// of all its free vertices (its mean motion, no deformation), but only the part that
    /// opposes the body's mean velocity relative to the anchored surface's pinned vertices,
    /// and never more than stops it: it only takes energy out, and the world takes the
    /// reaction. Measured on a 5.4 kg FEM cube (0.3 m, density 200) dropped 0.5 m onto a 1 kg
    /// cloth of 21 x 21 over 2 x 2 m pinned at its corners, its fastest vertex after 4 s: `0`:
    /// 2.19 m/s; `0.05`: 0.74; `0.07` to `0.5`: 0.074 (at rest, no cloth vertex inside);
    /// `1.0`: 0.67 (a damping impulse of `beta / dt` times the change is then a hammer blow).
    /// Default `0.1` (as the cloth's support damping for rapier bodies); `0` switches it off.
    /// Cost: a pass over the carried body's vertices per frame.
    #[cfg_attr(feature = "serde", serde(default = "default_support_damping"))]
    pub support_damping: Real,
}

#[cfg(feature = "serde")]
fn default_support_damping() -> Real {
    0.1
}

impl Default for SurfaceContactParameters {
    fn default() -> Self {
        Self {
            iterations: 4,
            max_slices: 8,
            support_damping: 0.1,
        }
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
        })?;
        check_param("max_slices", self.max_slices as Real, "in 1..=64", |x| {
            (1.0..=64.0).contains(&x)
        })?;
        check_param(
            "support_damping",
            self.support_damping,
            "finite and >= 0 (s)",
            |x| x.is_finite() && x >= 0.0,
        )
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

/// Finds and resolves the contacts between `surfaces` (and within those that ask for it).
/// Cost: nothing beyond building the hash grid when no two surfaces come near.
///
/// `touched` is set to one flag per surface: whether the pass moved any of its vertices (so the
/// effect can tell its own energy checks that the change came from outside). `exchanged`
/// gains, per ordered pair of different surfaces `(a, b)` that touched, the impulse (N s) the
/// pass's velocity changes gave `a`'s free vertices in its contacts with `b`.
pub fn resolve_surface_contacts(
    surfaces: &mut [SurfaceMut<'_>],
    params: &SurfaceContactParameters,
    touched: &mut Vec<bool>,
    exchanged: &mut Vec<((usize, usize), Vector)>,
) -> SurfaceContactStats {
    touched.clear();
    touched.resize(surfaces.len(), false);
    let mut stats = SurfaceContactStats::default();
    if surfaces.is_empty() || !(surfaces.len() > 1 || surfaces.iter().any(|s| s.self_contact)) {
        return stats;
    }
    let Some(grid) = TriangleGrid::new(surfaces) else {
        return stats;
    };
    let contacts = find_contacts(surfaces, &grid);
    stats.contacts = contacts.len();
    for k in &contacts {
        touched[k.a] = true;
        touched[k.b] = true;
        let reach = pair_reach(&surfaces[k.a], &surfaces[k.b], k.a == k.b);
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
            let reach = pair_reach(&surfaces[k.a], &surfaces[k.b], k.a == k.b);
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
            if k.a != k.b {
                // The momentum each side's free vertices received.
                let on_a = if im_v > 0.0 { impulse } else { Vector::ZERO };
                let on_b: Vector = k
                    .tri
                    .iter()
                    .zip(&k.w)
                    .zip(&im_t)
                    .filter(|(_, &im)| im > 0.0)
                    .map(|((_, &w), _)| -impulse * w)
                    .sum();
                for (key, j) in [((k.a, k.b), on_a), ((k.b, k.a), on_b)] {
                    match exchanged.iter_mut().find(|(p, _)| *p == key) {
                        Some((_, e)) => *e += j,
                        None => exchanged.push((key, j)),
                    }
                }
            }
        }
    }
    stats
}

#[cfg(test)]
mod tests {
    use super::super::surface_grid::closest_on_triangle;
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
                self_thickness: 0.0,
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
                self_thickness: 0.0,
                friction: 0.3,
            },
        ];
        let mut touched = Vec::new();
        let mut exchanged = Vec::new();
        let v_before = surfaces[0].velocities[0];
        let stats = resolve_surface_contacts(
            &mut surfaces,
            &SurfaceContactParameters::default(),
            &mut touched,
            &mut exchanged,
        );
        assert_eq!(touched, [true, true]);
        assert_eq!(stats.contacts, 1);
        // What the pass reports exchanging: equal and opposite, and the vertex's momentum change.
        let on = |key| exchanged.iter().find(|(k, _)| *k == key).unwrap().1;
        let (on_vertex, on_sheet) = (on((0, 1)), on((1, 0)));
        assert!((on_vertex + on_sheet).length() < 1e-6 * on_vertex.length());
        let dv = (surfaces[0].velocities[0] - v_before) * m_p;
        assert!((on_vertex - dv).length() < 1e-5 * dv.length().max(1e-6));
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
