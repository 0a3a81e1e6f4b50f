//! Frame assembly: what a [`World`] or an [`EffectSet`] looks like at one instant, as a
//! [`Frame`] of world-space meshes for the writers and the preview.

use rapier3d::dynamics::RigidBodySet;
use rapier3d::geometry::ColliderSet;

use super::{collider_mesh, Frame, MeshKind};
use crate::math::Real;
use crate::world::{EffectSet, World};

impl Frame {
    /// The scene of `world` now: every effect's surfaces and every rapier collider except
    /// sensors (see [`Frame::of_sets`]), at the world's simulated time.
    pub fn of(world: &World) -> Frame {
        Frame::of_sets(
            &world.effects,
            &world.physics.bodies,
            &world.physics.colliders,
            world.time() as Real,
        )
    }

    /// A snapshot at `time` (s) of a hand-written rapier loop's sets and its effects: every
    /// effect's surfaces ([`Effect::frame_meshes`](crate::Effect::frame_meshes)) and every
    /// enabled rapier collider except sensors, triangulated. Colliders of fixed bodies are grey,
    /// kinematic ones blue-grey, dynamic ones get a colour from their handle ([`palette`]); the
    /// surfaces of rapier's own soft bodies count as bodies.
    pub fn of_sets(
        effects: &EffectSet,
        bodies: &RigidBodySet,
        colliders: &ColliderSet,
        time: Real,
    ) -> Frame {
        let mut frame = Frame::new(time);
        for (_, effect) in effects.iter() {
            effect.frame_meshes(&mut frame.meshes);
        }
        for (h, co) in colliders.iter() {
            if co.is_sensor() || !co.is_enabled() {
                continue;
            }
            let parent = co.parent().and_then(|b| bodies.get(b));
            let (color, kind) = match parent {
                Some(b) if b.is_soft_frame() => ([205, 150, 80], MeshKind::Body),
                Some(b) if b.is_dynamic() => (palette(h.into_raw_parts().0), MeshKind::Collider),
                Some(b) if b.is_kinematic() => ([125, 140, 170], MeshKind::Collider),
                _ => ([165, 165, 165], MeshKind::Collider),
            };
            let name = format!("collider_{}", h.into_raw_parts().0);
            if let Some(mut m) = collider_mesh(co.shape(), co.position(), name, color) {
                m.kind = kind;
                frame.meshes.push(m);
            }
        }
        frame
    }
}

/// A stable colour per index, for telling dynamic bodies apart in previews.
pub fn palette(i: u32) -> [u8; 3] {
    const COLORS: [[u8; 3]; 6] = [
        [90, 140, 200],
        [210, 120, 70],
        [110, 170, 100],
        [190, 90, 140],
        [200, 180, 80],
        [120, 110, 190],
    ];
    COLORS[i as usize % COLORS.len()]
}
