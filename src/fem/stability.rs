//! Instability detection of the explicit integration (see
//! [`super::FemParameters::instability_ratio`]).
//!
//! (1) Within a frame: kinetic + elastic energy must stay below `ratio` times its frame-start
//! value plus an allowance: the work gravity can do over the body's size, the elastic energy of
//! a uniform 1 % strain (a floor, so noise in a body at rest is not taken for growth) and the
//! kinetic energy of nearby dynamic bodies. (2) Over the whole run: the total energy (with
//! gravity's potential) may exceed its reference value only by what the body can have gained:
//! the same base allowance, plus, every frame, what the moving colliders near it could give.

use rapier3d::geometry::ColliderHandle;

use super::material::Material;
use super::rest::FemRest;
use super::step::Substep;
use crate::collision::ColliderView;
use crate::math::{Real, Vector};

/// The allowances of one frame (J).
#[derive(Clone)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub(super) struct FrameBudget {
    /// `M |g| L + (lambda + 2 mu) V 1e-4 / 2`.
    base: f64,
    /// What the moving colliders near the body could give it this frame: `M v²/2` for each,
    /// plus a dynamic body's own kinetic energy.
    pub gain: f64,
}

impl FrameBudget {
    /// The allowances for a body with rest data `rest` under `gravity`, near `candidates`.
    pub fn new(
        rest: &FemRest,
        material: &Material,
        gravity: Vector,
        view: &ColliderView<'_>,
        candidates: &[ColliderHandle],
    ) -> FrameBudget {
        let base = rest.total_mass as f64 * gravity.length() as f64 * rest.size as f64
            + 0.5e-4 * (material.p_wave_modulus() * rest.rest_volume) as f64;
        let mut gain = 0.0f64;
        for &h in candidates {
            let co = &view.colliders()[h];
            let parent = co.parent();
            let v = view.velocity_at(parent, co.position().translation);
            let mut e = 0.5 * rest.total_mass as f64 * v.length_squared() as f64;
            if let (true, Some(b)) = (view.is_reactive(parent), parent) {
                let body = &view.bodies()[b];
                e += 0.5 * body.mass() as f64 * body.linvel().length_squared() as f64;
            }
            gain += e;
        }
        FrameBudget { base, gain }
    }

    /// The within-frame limit (1) on kinetic + elastic energy, from its value `energy` at the
    /// frame's first substep.
    pub fn limit(&self, ratio: Real, energy: f64) -> f64 {
        ratio as f64 * (energy + self.base + self.gain)
    }

    /// A new reference `(H_0, allowance)` of the budget (2) from the first substep's energy
    /// `K + U` and total energy: a quarter of the body's own energy as margin for the
    /// integrator's energy oscillation.
    pub fn reference(&self, energy: f64, total: f64) -> (f64, f64) {
        (total, self.base + self.gain + 0.25 * energy)
    }
}

/// Checks the energy `K + U` at the start of a substep against the frame's limit and the
/// budget, and returns the total energy (with gravity's potential `-sum m g . x`), or why the
/// body must stop.
pub(super) fn check_energy(
    energy: f64,
    positions: &[Vector],
    masses: &[Real],
    input: &Substep,
    stable_dt: Real,
) -> Result<f64, String> {
    let Substep {
        dt,
        gravity,
        limit,
        budget,
        ..
    } = *input;
    if !energy.is_finite() {
        return Err("state turned non-finite during a step".into());
    }
    if energy > limit {
        return Err(format!(
            "explicit integration unstable: kinetic + elastic energy {energy:.4e} J exceeds \
             the limit {limit:.4e} J within one frame (substep {dt:.3e} s, estimated stable \
             substep {:.3e} s)",
            stable_dt
        ));
    }
    // Total energy, with gravity's potential -sum m g . x.
    let potential: f64 = -positions
        .iter()
        .zip(masses)
        .map(|(x, &m)| m as f64 * gravity.dot(*x) as f64)
        .sum::<f64>();
    let total = energy + potential;
    if let Some((h0, allowance)) = budget {
        if total > h0 + allowance {
            return Err(format!(
                "explicit integration unstable: the total energy rose by {:.4e} J, more than \
                 the {allowance:.4e} J the body can have gained (substep {dt:.3e} s, \
                 estimated stable substep {:.3e} s)",
                total - h0,
                stable_dt
            ));
        }
    }
    Ok(total)
}
