//! Effects of one stage run side by side (feature `parallel`), each writing its own ledger,
//! merged in insertion order: a scene of several effects that share rapier bodies replays
//! bitwise with 1, 2 and 4 threads.

use pliant::cloth::ClothBuilder;
use pliant::fem::{FemBody, TetMesh};
use pliant::mesh::TriMesh;
use pliant::prelude::*;
use pliant::rigid::ImpulseBody;

/// Two cloths and a FEM block under one dynamic box that lands across all three, an impulse
/// body on the box, a pool with a floating box: every effect's state and every body after 90
/// frames.
fn scene() -> Vec<Vector> {
    let mut w = World::new();
    w.physics.insert(
        RigidBodyBuilder::fixed(),
        ColliderBuilder::cuboid(6.0, 0.5, 6.0).translation(Vector::new(0.0, -0.5, 0.0)),
    );
    let (big, _) = w.physics.insert(
        RigidBodyBuilder::dynamic().translation(Vector::new(0.0, 1.6, 0.0)),
        ColliderBuilder::cuboid(1.2, 0.1, 0.4).density(200.0),
    );
    let mut cloths = Vec::new();
    for x in [-0.8, 0.8] {
        let mut b = ClothBuilder::grid(
            Vector::new(x - 0.5, 1.2, -0.5),
            Vector::new(0.1, 0.0, 0.0),
            Vector::new(0.0, 0.0, 0.1),
            11,
            11,
        )
        .total_mass(0.5);
        for c in [0, 10, 110, 120] {
            b = b.pin(c);
        }
        cloths.push(w.effects.insert(b.build().unwrap()));
    }
    let block = TetMesh::cuboid(Vector::new(0.3, 0.3, 0.3), [3, 3, 3])
        .unwrap()
        .map_positions(|p| p + Vector::new(0.0, 0.3, 0.0))
        .unwrap();
    let fem = w
        .effects
        .insert(FemBody::builder(block).density(300.0).build().unwrap());
    let imp = w.effects.insert(
        ImpulseBody::builder(TriMesh::cuboid(Vector::splat(0.1)).unwrap())
            .density(500.0)
            .pose(Pose::from_translation(Vector::new(0.2, 2.2, 0.0)))
            .build()
            .unwrap(),
    );
    let mut all = Vec::new();
    for _ in 0..90 {
        w.step();
    }
    for c in &cloths {
        all.extend_from_slice(w.effects[*c].positions());
    }
    all.extend_from_slice(w.effects[fem].positions());
    all.push(w.effects[imp].center_of_mass());
    all.push(w.physics.bodies[big].translation());
    all.push(w.physics.bodies[big].linvel());
    all
}

#[test]
fn a_scene_of_several_effects_replays_bitwise_across_thread_counts() {
    let base = scene();
    assert!(base.iter().all(|v| v.is_finite()));
    #[cfg(feature = "parallel")]
    for threads in [1, 2, 4] {
        let run = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(scene);
        assert_eq!(run, base, "{threads} threads differ");
        println!("{threads} threads: bitwise equal ({} vectors)", run.len());
    }
}
