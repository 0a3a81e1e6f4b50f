//! The contact pass between effects' published surfaces, as the pipeline runs it: when to cut
//! stage 3 into slices, and the pass after each slice (see
//! [the coupling layer](crate::coupling#effects-against-effects)).

use super::set::EffectSet;
use crate::coupling::{
    resolve_surface_contacts, SurfaceContactParameters, SurfaceContactStats, SurfaceMut,
};
use crate::error::Result;
use crate::math::{Real, Vector};

impl EffectSet {
    /// How many slices stage 3 is cut into this frame, and whether the contact pass between
    /// published surfaces runs at all. It runs when two surfaces' bounding boxes, grown by how
    /// far their vertices can go in the frame (`|v|max dt + |g| dt² + 2 thickness`), overlap,
    /// or a surface asks for self-contact (otherwise no contact can arise in the frame); the
    /// frame is then cut into as many slices as the most substeps of the publishing effects
    /// ([`Effect::substeps`]), and more if a vertex could go farther than half its contact
    /// distance in a slice (up to [`SurfaceContactParameters::max_slices`]), so contacts act
    /// within the frame and none is stepped over.
    pub(super) fn plan_slices(&mut self, dt: Real, gravity: Vector) -> (u32, bool) {
        let (mut most, mut fine) = (1u32, 1u32);
        let mut boxes: Vec<(Vector, Vector)> = Vec::new();
        let mut self_contact = false;
        for slot in &mut self.slots {
            let Some(e) = slot.effect.as_deref_mut() else {
                continue;
            };
            let n = e.substeps(dt);
            let Some(s) = e.surface() else {
                continue;
            };
            most = most.max(n);
            self_contact |= s.self_contact;
            let (mut lo, mut hi, mut speed) =
                (Vector::splat(Real::MAX), Vector::splat(Real::MIN), 0.0);
            let mut grow = |i: usize| {
                lo = lo.min(s.positions[i]);
                hi = hi.max(s.positions[i]);
                speed = Real::max(speed, s.velocities[i].length_squared());
            };
            if s.vertices.is_empty() {
                (0..s.positions.len()).for_each(&mut grow);
            } else {
                s.vertices.iter().for_each(|&i| grow(i as usize));
            }
            let travel = speed.sqrt() * dt + gravity.length() * dt * dt;
            let reach = travel + 2.0 * s.thickness;
            boxes.push((lo - Vector::splat(reach), hi + Vector::splat(reach)));
            // Slices in which no vertex goes farther than half the contact distance.
            let distance = if s.self_contact {
                s.self_thickness.min(2.0 * s.thickness)
            } else {
                2.0 * s.thickness
            };
            if distance > 0.0 {
                let need = (travel / (0.5 * distance)).ceil();
                fine = fine.max(need.min(self.surface_params.max_slices as Real) as u32);
            }
        }
        let near = self_contact
            || boxes.iter().enumerate().any(|(i, a)| {
                boxes[i + 1..]
                    .iter()
                    .any(|b| a.0.cmple(b.1).all() && b.0.cmple(a.1).all())
            });
        (if near { most.max(fine) } else { 1 }, near)
    }

    /// Keeps the published surfaces' positions at the start of a slice: which side of a sheet
    /// a vertex was on, for the contact pass that follows the slice.
    pub(super) fn save_previous(&mut self) {
        self.previous.resize_with(self.slots.len(), Vec::new);
        for (slot, kept) in self.slots.iter_mut().zip(&mut self.previous) {
            kept.clear();
            if let Some(s) = slot.effect.as_deref_mut().and_then(|e| e.surface()) {
                kept.extend_from_slice(s.positions);
            }
        }
    }

    /// The contact pass between the surfaces effects publish ([`Effect::surface`]), after
    /// a slice of stage 3 (see [`EffectSet::plan_slices`]); `sliced`: the surfaces' `previous`
    /// positions are those at the start of the slice, kept by [`EffectSet::save_previous`].
    pub(super) fn meet(&mut self, sliced: bool) {
        let mut published = Vec::new();
        let mut surfaces: Vec<SurfaceMut<'_>> = Vec::new();
        for (i, slot) in self.slots.iter_mut().enumerate() {
            if let Some(mut s) = slot.effect.as_deref_mut().and_then(|e| e.surface()) {
                if sliced {
                    if let Some(p) = self.previous.get(i) {
                        if p.len() == s.positions.len() {
                            s.previous = p;
                        }
                    }
                }
                published.push(i);
                surfaces.push(s);
            }
        }
        let mut touched = Vec::new();
        let mut exchanged = Vec::new();
        let stats = resolve_surface_contacts(
            &mut surfaces,
            &self.surface_params,
            &mut touched,
            &mut exchanged,
        );
        drop(surfaces);
        for ((a, b), j) in exchanged {
            let key = (published[a], published[b]);
            match self.exchanged.iter_mut().find(|(k, _)| *k == key) {
                Some((_, e)) => *e += j,
                None => self.exchanged.push((key, j)),
            }
        }
        self.surface_stats.contacts += stats.contacts;
        self.surface_stats.max_depth = self.surface_stats.max_depth.max(stats.max_depth);
        for (i, _) in published.into_iter().zip(touched).filter(|(_, t)| *t) {
            if let Some(e) = self.slots[i].effect.as_deref_mut() {
                e.surface_moved();
            }
        }
    }

    /// [`SurfaceContactParameters::support_damping`] at the end of stage 3: each free body
    /// (a surface without pinned vertices) that a surface with pinned vertices carried in this
    /// frame and the last gets `beta (J - J_prev) / dt` as one velocity change of its free
    /// vertices, where that opposes its mean velocity relative to the pinned vertices, at
    /// most stopping it. The frame's impulses are kept for the next frame.
    pub(super) fn damp_supports(&mut self, dt: Real) {
        let beta = self.surface_params.support_damping;
        let now = std::mem::take(&mut self.exchanged);
        if beta > 0.0 && dt > 0.0 {
            for &((carried, anchor), j) in &now {
                let Some(&(_, j_prev)) = self
                    .exchanged_last
                    .iter()
                    .find(|(k, _)| *k == (carried, anchor))
                else {
                    continue;
                };
                self.damp_support(carried, anchor, (j - j_prev) * (beta / dt));
            }
        }
        self.exchanged_last = now;
    }

    /// Gives slot `carried`'s surface the impulse `d` (N s) where it opposes its mean velocity
    /// relative to the pinned vertices of slot `anchor`'s surface (skipped unless `carried`
    /// has no pinned vertex and `anchor` has one), as one velocity change of its vertices.
    fn damp_support(&mut self, carried: usize, anchor: usize, d: Vector) {
        let len = d.length();
        if !(len > 0.0 && len.is_finite()) {
            return;
        }
        let dir = d / len;
        let pinned_velocity = {
            let Some(s) = self.slots[anchor]
                .effect
                .as_deref_mut()
                .and_then(|e| e.surface())
            else {
                return;
            };
            let (mut sum, mut n) = (Vector::ZERO, 0u32);
            for (v, &w) in s.velocities.iter().zip(s.inverse_masses) {
                if w <= 0.0 {
                    sum += *v;
                    n += 1;
                }
            }
            if n == 0 {
                return;
            }
            sum / n as Real
        };
        let Some(e) = self.slots[carried].effect.as_deref_mut() else {
            return;
        };
        {
            let Some(s) = e.surface() else { return };
            if s.inverse_masses.iter().any(|&w| w <= 0.0) {
                return;
            }
            let (mut p, mut m) = (Vector::ZERO, 0.0);
            for (v, &w) in s.velocities.iter().zip(s.inverse_masses) {
                p += *v / w;
                m += 1.0 / w;
            }
            if m.is_nan() || m <= 0.0 {
                return;
            }
            let along = (p / m - pinned_velocity).dot(dir);
            if along >= 0.0 {
                return;
            }
            let dv = dir * (len.min(-along * m) / m);
            for v in s.velocities.iter_mut() {
                *v += dv;
            }
        }
        e.surface_moved();
    }

    /// The knobs of the contact pass between effects' surfaces (see
    /// [`resolve_surface_contacts`]).
    pub fn surface_contact_parameters(&self) -> &SurfaceContactParameters {
        &self.surface_params
    }

    /// Sets the knobs of the contact pass between effects' surfaces.
    ///
    /// # Errors
    /// [`PliantError::BadParameter`](crate::PliantError::BadParameter) naming a knob out of
    /// range (nothing is changed).
    pub fn set_surface_contact_parameters(&mut self, p: SurfaceContactParameters) -> Result<()> {
        p.validate()?;
        self.surface_params = p;
        Ok(())
    }

    /// What the last contact pass between effects' surfaces did.
    pub fn surface_contacts(&self) -> &SurfaceContactStats {
        &self.surface_stats
    }
}
