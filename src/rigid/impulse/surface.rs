//! The impulse body's published surface ([`Effect::surface`](crate::Effect::surface)): its
//! mesh's vertices moving with the body, each carrying an equal share of its mass; changes
//! another effect makes to their velocities come back as one impulse on the body.

use super::ImpulseBody;
use crate::coupling::SurfaceMut;
use crate::math::{Real, Vector};

/// The vertex buffers the body publishes, refreshed from its state on each publication.
#[derive(Default, Clone)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub(crate) struct Published {
    positions: Vec<Vector>,
    /// The positions at the last publication (the frame's start when published every frame).
    previous: Vec<Vector>,
    velocities: Vec<Vector>,
    /// The velocities as published, to see what the other effect changed.
    sent: Vec<Vector>,
    inverse_masses: Vec<Real>,
}

impl ImpulseBody {
    /// The world vertices with their rigid velocities, for other effects to act on.
    pub(super) fn publish(&mut self) -> Option<SurfaceMut<'_>> {
        if !self.life.is_active() {
            return None;
        }
        let s = self.state;
        let p = &mut self.published;
        // The last publication's positions are where the vertices stood at this frame's start.
        std::mem::swap(&mut p.previous, &mut p.positions);
        p.positions.clear();
        p.velocities.clear();
        for &r in &self.offsets {
            let arm = s.rotation * r;
            p.positions.push(s.center_of_mass + arm);
            p.velocities.push(s.linvel + s.angvel.cross(arm));
        }
        p.sent.clone_from(&p.velocities);
        if p.previous.len() != p.positions.len() {
            p.previous.clone_from(&p.positions);
        }
        let n = self.offsets.len().max(1) as Real;
        p.inverse_masses.clear();
        p.inverse_masses.resize(self.offsets.len(), n / self.mass);
        Some(crate::rigid::closed_surface(
            &mut p.positions,
            &mut p.velocities,
            &p.previous,
            &p.inverse_masses,
            &self.triangles,
            self.params.material.friction,
        ))
    }

    /// The vertex velocity changes since publication, as one impulse: `J = sum m_i dv_i` on
    /// the centre of mass, `L = sum r_i x m_i dv_i` turned by the world inverse inertia.
    pub(super) fn take_back(&mut self) {
        let p = &self.published;
        if p.sent.len() != p.velocities.len() || p.sent.is_empty() {
            return;
        }
        let m = self.mass / p.sent.len() as Real;
        let (mut j, mut l) = (Vector::ZERO, Vector::ZERO);
        for ((&v, &v0), &x) in p.velocities.iter().zip(&p.sent).zip(&p.positions) {
            let dp = (v - v0) * m;
            j += dp;
            l += (x - self.state.center_of_mass).cross(dp);
        }
        let r = crate::math::Matrix::from_quat(self.state.rotation);
        let inv_i = r * self.inv_inertia * r.transpose();
        self.state.linvel += j / self.mass;
        self.state.angvel += inv_i * l;
        let p = &mut self.published;
        p.sent.clone_from(&p.velocities);
    }
}
