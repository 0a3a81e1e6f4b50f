//! The side-by-side scene (`benches/side_by_side.rs`, the accuracy report's concurrency
//! section): four 32 x 32 cloths pinned at two corners falling onto fixed balls, and two FEM
//! blocks of 1080 tets (density 500) falling onto the ground, none touching another. Sleeping is off, so every effect runs every frame.

use pliant::cloth::{ClothBuilder, ClothParameters};
use pliant::fem::{FemBody, FemParameters, TetMesh};
use pliant::prelude::*;

/// The whole scene.
pub fn scene() -> World {
    half_scene(0..4, 0..2)
}

/// The scene's cloths `cloths` (of 0..4) and FEM bodies `blocks` (of 0..2), at their places.
pub fn half_scene(cloths: std::ops::Range<usize>, blocks: std::ops::Range<usize>) -> World {
    let mut w = World::new();
    w.physics.insert(
        RigidBodyBuilder::fixed(),
        ColliderBuilder::cuboid(20.0, 0.5, 20.0).translation(Vector::new(0.0, -0.5, 0.0)),
    );
    for k in cloths {
        let x = k as Real * 3.0 - 4.5;
        w.physics.insert(
            RigidBodyBuilder::fixed().translation(Vector::new(x, 0.5, 0.0)),
            ColliderBuilder::ball(0.5),
        );
        let s = 2.0 / 31.0;
        let mut b = ClothBuilder::grid(
            Vector::new(x - 1.0, 1.5, -1.0),
            Vector::new(s, 0.0, 0.0),
            Vector::new(0.0, 0.0, s),
            32,
            32,
        )
        .total_mass(1.0)
        .parameters(ClothParameters {
            sleep: Sleep::OFF,
            ..Default::default()
        });
        b = b.pin(0).pin(31);
        w.effects.insert(b.build().expect("cloth"));
    }
    for k in blocks {
        // 6 x 6 x 5 cells of 6 tets: 1080 tets.
        let mesh = TetMesh::cuboid(Vector::new(0.4, 0.3, 0.4), [6, 5, 6])
            .expect("block")
            .map_positions(|p| p + Vector::new(k as Real * 3.0 - 1.5, 0.5, 4.0))
            .expect("block");
        let params = FemParameters {
            sleep: Sleep::OFF,
            ..Default::default()
        };
        let block = FemBody::builder(mesh).density(500.0).parameters(params);
        w.effects.insert(block.build().expect("FEM"));
    }
    w
}
