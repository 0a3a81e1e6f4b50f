//! Rigid impact zones (Provot 1997; Bridson, Fedkiw and Anderson 2002, section 7.4), the
//! fail-safe of cloth self-contact: the vertices of pairs that still collide after the
//! impulses are merged into zones (union–find), and each zone moves as one rigid body over the
//! substep, with the linear and angular momentum its vertices had.
//!
//! Why that ends collisions inside a zone: its vertices' motion `x0 + t (U + Omega x r)` is an
//! affine map of their start positions whose matrix `I + t [Omega]x` has determinant
//! `1 + t^2 |Omega|^2 > 0` at every `t`, and an invertible affine map keeps triangles that did
//! not intersect from intersecting. Zones that collide with each other (or with free vertices)
//! are merged and solved again, at worst into one zone of the whole cloth.

use rapier3d::glamx::{DMat3, DVec3};

use crate::math::{Real, Vector};

/// The zones of one substep: a union–find forest over the vertices.
pub(super) struct Zones {
    parent: Vec<u32>,
    /// `root[i]`: the zone of vertex `i` after the last [`Zones::rigidify`].
    root: Vec<u32>,
}

impl Zones {
    pub(super) fn new(n: usize) -> Zones {
        let id: Vec<u32> = (0..n as u32).collect();
        Zones {
            parent: id.clone(),
            root: id,
        }
    }

    fn find(&mut self, mut i: u32) -> u32 {
        while self.parent[i as usize] != i {
            let p = self.parent[i as usize];
            self.parent[i as usize] = self.parent[p as usize];
            i = p;
        }
        i
    }

    /// Merges the zones of the vertices `v` (the smallest root wins: the same forest for any
    /// order of equal calls).
    pub(super) fn merge(&mut self, v: [u32; 4]) {
        let r = v.map(|i| self.find(i));
        let m = *r.iter().min().unwrap_or(&r[0]);
        for x in r {
            self.parent[x as usize] = m;
        }
    }

    /// Whether the vertices `v` all lie in one zone (as of the last [`Zones::rigidify`]).
    pub(super) fn same(&self, v: [u32; 4]) -> bool {
        let r = self.root[v[0] as usize];
        v.iter().all(|&i| self.root[i as usize] == r)
    }

    /// Moves every zone of two or more vertices rigidly from `x0` (into `x`), with the mass
    /// weighted linear and angular momentum of the displacements `x - x0`. A zone holding a
    /// pinned vertex (`inv_mass == 0`) moves its free vertices by the pinned ones' mean
    /// displacement. Returns the number of vertices in zones.
    pub(super) fn rigidify(
        &mut self,
        x0: &[Vector],
        x: &mut [Vector],
        inv_mass: &[Real],
        masses: &[Real],
    ) -> usize {
        let n = self.parent.len();
        for i in 0..n as u32 {
            self.root[i as usize] = self.find(i);
        }
        let mut members: Vec<(u32, u32)> = Vec::new();
        let mut size = vec![0u32; n];
        for &r in &self.root {
            size[r as usize] += 1;
        }
        members.extend(
            (0..n as u32)
                .filter(|&i| size[self.root[i as usize] as usize] > 1)
                .map(|i| (self.root[i as usize], i)),
        );
        members.sort_unstable();
        let count = members.len();
        for zone in members.chunk_by(|a, b| a.0 == b.0) {
            let idx: Vec<usize> = zone.iter().map(|&(_, i)| i as usize).collect();
            let pinned: Vec<usize> = idx
                .iter()
                .copied()
                .filter(|&i| inv_mass[i] == 0.0)
                .collect();
            if !pinned.is_empty() {
                let u = pinned
                    .iter()
                    .map(|&i| (x[i] - x0[i]).as_dvec3())
                    .sum::<DVec3>()
                    / pinned.len() as f64;
                for &i in idx.iter().filter(|&&i| inv_mass[i] > 0.0) {
                    x[i] = (x0[i].as_dvec3() + u).as_vec3();
                }
                continue;
            }
            let (mut m, mut c, mut p) = (0.0f64, DVec3::ZERO, DVec3::ZERO);
            for &i in &idx {
                let mi = masses[i] as f64;
                m += mi;
                c += x0[i].as_dvec3() * mi;
                p += (x[i] - x0[i]).as_dvec3() * mi;
            }
            let (c, u) = (c / m, p / m);
            let (mut l, mut inertia) = (DVec3::ZERO, DMat3::ZERO);
            for &i in &idx {
                let mi = masses[i] as f64;
                let r = x0[i].as_dvec3() - c;
                l += r.cross((x[i] - x0[i]).as_dvec3() - u) * mi;
                inertia += (DMat3::from_diagonal(DVec3::splat(r.length_squared()))
                    - DMat3::from_cols(r * r.x, r * r.y, r * r.z))
                    * mi;
            }
            // A zone along a line has no inertia about it: regularise by a millionth of the
            // largest moment.
            let scale = inertia.x_axis.x.max(inertia.y_axis.y).max(inertia.z_axis.z);
            let reg = inertia + DMat3::from_diagonal(DVec3::splat(1e-6 * scale + 1e-300));
            let omega = reg.inverse() * l;
            let omega = if omega.is_finite() {
                omega
            } else {
                DVec3::ZERO
            };
            for &i in &idx {
                let r = x0[i].as_dvec3() - c;
                x[i] = (x0[i].as_dvec3() + u + omega.cross(r)).as_vec3();
            }
        }
        count
    }
}
