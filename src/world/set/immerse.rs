//! Effects that act on the surfaces the other effects publish (a water holding up the pliant
//! bodies in it), after the contact pass of stage 3.

use super::EffectSet;
use crate::math::{Real, Vector};
use crate::world::{EffectId, PublishedSurface};

impl EffectSet {
    /// Each active effect that [acts on surfaces](crate::Effect::acts_on_surfaces), in stepping
    /// order, gets the surfaces every other effect publishes; those it moved are told so. An
    /// effect set with no such effect pays one pass over its slots.
    pub(super) fn immerse(&mut self, dt: Real, gravity: Vector) {
        for actor in 0..self.slots.len() {
            let acts = self.slots[actor]
                .effect
                .as_deref()
                .is_some_and(|e| e.acts_on_surfaces() && e.is_active());
            if !acts {
                continue;
            }
            let (before, rest) = self.slots.split_at_mut(actor);
            let (slot, after) = rest.split_first_mut().expect("actor is a slot");
            let Some(effect) = slot.effect.as_deref_mut() else {
                continue;
            };
            let mut published: Vec<(usize, PublishedSurface<'_>)> = Vec::new();
            let others = before.iter_mut().enumerate().chain(
                after
                    .iter_mut()
                    .enumerate()
                    .map(|(i, s)| (actor + 1 + i, s)),
            );
            for (i, other) in others {
                let generation = other.generation;
                if let Some(surface) = other.effect.as_deref_mut().and_then(|e| e.surface()) {
                    let effect = EffectId::new(i as u32, generation);
                    published.push((
                        i,
                        PublishedSurface {
                            effect,
                            surface,
                            moved: false,
                        },
                    ));
                }
            }
            if published.is_empty() {
                continue;
            }
            let (index, mut surfaces): (Vec<usize>, Vec<PublishedSurface<'_>>) =
                published.into_iter().unzip();
            effect.act_on_surfaces(&mut surfaces, dt, gravity);
            let moved: Vec<usize> = index
                .into_iter()
                .zip(&surfaces)
                .filter(|(_, s)| s.moved)
                .map(|(i, _)| i)
                .collect();
            drop(surfaces);
            for i in moved {
                if let Some(e) = self.slots[i].effect.as_deref_mut() {
                    e.surface_moved();
                }
            }
        }
    }
}
