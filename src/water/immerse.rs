//! Pliant bodies in the water: the surfaces other effects publish
//! ([`Effect::surface`](crate::Effect::surface)), read after every effect's stage 3
//! ([`Effect::act_on_surfaces`](crate::Effect::act_on_surfaces)).
//!
//! A closed surface (a FEM body's boundary, an impulse or shape-matching body's mesh) is cut
//! into the columns under it exactly as a rapier collider is ([`super::clip`]); its footprint
//! is kept for the next frame's wave steps, where it displaces the water like a rapier body,
//! and the hydrostatic pressure `rho_w g (level - y)` on its triangles below each column's
//! level is pushed into its vertices' velocities (`dv = F dt / m`) as the consistent load of
//! each triangle, so the forces' sum and moment are the buoyancy's exactly. A linear drag on
//! the vertices' mean velocity over the frame, shared among the wet vertices in proportion to
//! their pressure forces, lets it settle. An
//! open surface (a cloth) is held up: its vertices below the surface are put back on it and
//! lose their downward velocity.

use super::clip::{self, lift};
use super::footprint::{rect_under, Footprint};
use super::forces::BodyBuoyancy;
use super::ShallowWater;
use crate::math::{Real, Vector};
use crate::world::PublishedSurface;

/// The published surfaces' footprints, from the end of the last frame.
#[derive(Clone, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub(super) struct Immersed {
    pub(super) footprints: Vec<Footprint>,
    vertices: Vec<[f64; 3]>,
    forces: Vec<[f64; 3]>,
}

impl ShallowWater {
    /// The surface level over column `(i, j)`: the solved level under the bodies of this
    /// frame's regions, the heights elsewhere (m above the floor).
    fn level_at(&self, i: usize, j: usize) -> f64 {
        let g = &self.grid;
        let k = g.index(i, j);
        let s = &self.scratch;
        for r in &s.regions {
            if r.rect.contains(i, j) && r.hit[r.rect.local(i, j)] {
                return s.level[k];
            }
        }
        self.state.heights[k]
    }

    /// Buoyancy and drag on every published surface, and their footprints for the next frame.
    pub(super) fn immerse(
        &mut self,
        surfaces: &mut [PublishedSurface<'_>],
        dt: Real,
        gravity: Vector,
    ) {
        let mut immersed = std::mem::take(&mut self.scratch.immersed);
        immersed.footprints.clear();
        self.buoyancy.retain(|b| b.effect.is_none());
        for published in surfaces.iter_mut() {
            if published.surface.closed {
                if let Some(b) = self.float(published, dt, gravity, &mut immersed) {
                    self.buoyancy.push(b);
                }
            } else if self.hold_up(published) {
                published.moved = true;
            }
        }
        self.scratch.immersed = immersed;
    }

    /// One closed surface: its footprint, and the pressure and drag on its vertices.
    fn float(
        &mut self,
        published: &mut PublishedSurface<'_>,
        dt: Real,
        gravity: Vector,
        immersed: &mut Immersed,
    ) -> Option<BodyBuoyancy> {
        let g = self.grid;
        let floor = g.floor() as f64;
        let s = &mut published.surface;
        let (mut mins, mut maxs) = (Vector::splat(Real::MAX), Vector::splat(Real::MIN));
        for t in s.triangles {
            for &v in t {
                let p = *s.positions.get(v as usize)?;
                mins = mins.min(p);
                maxs = maxs.max(p);
            }
        }
        let rect = rect_under(&g, mins, maxs)?;
        let local_top = rect
            .cells()
            .map(|(i, j)| self.state.heights[g.index(i, j)])
            .fold(f64::MIN, f64::max);
        if mins.y as f64 - floor >= local_top {
            return None;
        }
        immersed.vertices.clear();
        immersed
            .vertices
            .extend(s.positions.iter().map(|&p| lift(p, floor)));
        let mut fp = Footprint {
            rect,
            ..Default::default()
        };
        clip::cut(
            &g,
            &rect,
            &immersed.vertices,
            s.triangles,
            true,
            &mut fp.pieces,
            &mut fp.start,
        );
        let dx = g.spacing() as f64;
        if !fp.summarise(dx * dx) {
            return None;
        }
        // Pressure on the triangles, per vertex.
        let p = self.params;
        let rho = p.density as f64;
        let rho_g = rho * (-gravity.y).max(0.0) as f64;
        let forces = &mut immersed.forces;
        forces.clear();
        forces.resize(s.positions.len(), [0.0; 3]);
        let mut volume = 0.0;
        for (l, (i, j)) in rect.cells().enumerate() {
            let column = fp.column(l);
            if column.is_empty() {
                continue;
            }
            let level = self.level_at(i, j);
            volume += clip::wet(column, level).0;
            for piece in column {
                let tri = s.triangles[piece.triangle as usize];
                let corners = tri.map(|v| immersed.vertices[v as usize]);
                let f = clip::pressure(piece, corners, level, rho_g);
                for (c, &v) in tri.iter().enumerate() {
                    for d in 0..3 {
                        forces[v as usize][d] += f[c][d];
                    }
                }
            }
        }
        immersed.footprints.push(fp);
        if rho <= 0.0 || volume <= 0.0 {
            return None;
        }
        let total: f64 = forces
            .iter()
            .map(|f| (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt())
            .sum();
        if total <= 0.0 || !total.is_finite() {
            return None;
        }
        let (kv, kh) = (p.drag.vertical as f64, p.drag.horizontal as f64);
        let dt = dt as f64;
        let mut reference = Vector::ZERO;
        let mut wet = 0usize;
        for (v, f) in forces.iter().enumerate() {
            if f != &[0.0; 3] {
                reference += s.positions[v];
                wet += 1;
            }
        }
        let mut record = BodyBuoyancy {
            effect: Some(published.effect),
            reference: reference / wet.max(1) as Real,
            ..Default::default()
        };
        for (v, f) in forces.iter().enumerate() {
            if f == &[0.0; 3] {
                continue;
            }
            let force = Vector::new(f[0] as Real, f[1] as Real, f[2] as Real);
            record.add(s.positions[v], force, 0.0);
            let inv_m = s.inverse_masses.get(v).copied().unwrap_or(0.0) as f64;
            if inv_m <= 0.0 {
                continue;
            }
            // This vertex's share of the body's drag `-rho_w V k v`, on its mean velocity over
            // the frame (from the frame's start, when published: a body at rest feels none),
            // at most stopping it.
            let share = rho * volume * (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt() / total;
            let now = s.positions[v];
            let mean = match s.previous.get(v) {
                Some(&p0) if s.previous.len() == s.positions.len() && dt > 0.0 => {
                    (now - p0) / dt as Real
                }
                _ => s.velocities[v],
            };
            let vel = &mut s.velocities[v];
            let mut u = [vel.x as f64, vel.y as f64, vel.z as f64];
            let m = [mean.x as f64, mean.y as f64, mean.z as f64];
            for (d, k) in [(0, kh), (1, kv), (2, kh)] {
                let c = (dt * inv_m * share * k).min(1.0);
                u[d] += dt * inv_m * f[d] - c * m[d];
            }
            *vel = Vector::new(u[0] as Real, u[1] as Real, u[2] as Real);
        }
        record.volume = volume;
        published.moved = true;
        Some(record)
    }

    /// An open surface (a sheet): the vertices below the water's surface are put back on it
    /// and lose their downward velocity. Returns whether one moved.
    fn hold_up(&self, published: &mut PublishedSurface<'_>) -> bool {
        let g = self.grid;
        let s = &mut published.surface;
        let mut moved = false;
        let all = s.vertices.is_empty();
        let n = if all {
            s.positions.len()
        } else {
            s.vertices.len()
        };
        for k in 0..n {
            let v = if all { k } else { s.vertices[k] as usize };
            if s.inverse_masses.get(v).copied().unwrap_or(0.0) <= 0.0 {
                continue;
            }
            let p = s.positions[v];
            let Some((i, j)) = g.nearest(p.x, p.z) else {
                continue;
            };
            let y = g.floor() + self.level_at(i, j) as Real;
            if p.y < y {
                s.positions[v].y = y;
                let vel = &mut s.velocities[v];
                vel.y = vel.y.max(0.0);
                moved = true;
            }
        }
        moved
    }
}
