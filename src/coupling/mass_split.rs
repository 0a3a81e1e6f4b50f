//! Mass splitting among the contacts of one batch: a dynamic body touched by `n` contacts lends
//! each the share `1/n` of its effective mass along the contact normal,
//! `1/m_body = n (n . K n)` with `K` the body's inverse mass matrix at the contact point. The
//! body's total reaction then stays bounded by what the whole contact set can deliver.

use rapier3d::dynamics::RigidBodyHandle;

use crate::collision::{body_inverse_mass_matrix, ColliderView};
use crate::math::{Real, Vector};

/// How many contacts of one batch touch each reactive body.
#[derive(Clone, Debug, Default)]
pub(crate) struct MassSplit {
    per_body: Vec<(RigidBodyHandle, usize)>,
}

impl MassSplit {
    /// Counts the contacts per body: one item of `bodies` per contact on a reactive body.
    pub(crate) fn new(bodies: impl IntoIterator<Item = RigidBodyHandle>) -> Self {
        let mut per_body: Vec<(RigidBodyHandle, usize)> = Vec::new();
        for b in bodies {
            match per_body.iter_mut().find(|(k, _)| *k == b) {
                Some((_, n)) => *n += 1,
                None => per_body.push((b, 1)),
            }
        }
        Self { per_body }
    }

    /// The inverse mass (1/kg) that `body` offers one of its contacts at `point` along
    /// `normal`: `n (normal . K normal)`, `n` its number of contacts (1 if it has none).
    pub(crate) fn inverse_mass(
        &self,
        view: &ColliderView<'_>,
        body: RigidBodyHandle,
        point: Vector,
        normal: Vector,
    ) -> Real {
        let n = self
            .per_body
            .iter()
            .find(|(k, _)| *k == body)
            .map_or(1, |(_, n)| *n);
        let k = body_inverse_mass_matrix(&view.bodies()[body], point);
        normal.dot(k * normal) * n as Real
    }
}
