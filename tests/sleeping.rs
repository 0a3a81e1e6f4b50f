//! Sleeping effects (issue 14, item 2): effects whose motion stays below their
//! [`Sleep`](pliant::world::Sleep) threshold fall asleep with the rapier bodies resting on them,
//! cost one broad-phase query per frame while asleep, and wake when a rapier body comes, a pin
//! body moves, a parameter changes or on `wake()`. Run in release:
//! `cargo test --release --test sleeping -- --nocapture`.

use pliant::cloth::{ClothBuilder, ClothParameters, PinTarget};
use pliant::fem::{FemBody, FemParameters, Material, TetMesh};
use pliant::prelude::*;
use pliant::world::Sleep;

/// The `jelly` example's scene (examples/jelly.rs): a 1.6 x 0.6 x 1.6 m block of 1152 tets on a
/// fixed floor, three boxes and a ball dropped on it. Returns the world, the block and the
/// bodies with their half sizes.
fn jelly(sleep: Sleep) -> (World, EffectHandle<FemBody>, Vec<(RigidBodyHandle, Real)>) {
    let mut world = World::new();
    world.physics.insert(
        RigidBodyBuilder::fixed().translation(Vector::new(0.0, -0.5, 0.0)),
        ColliderBuilder::cuboid(6.0, 0.5, 6.0).friction(0.6),
    );
    let top = 0.6;
    let block = TetMesh::cuboid(Vector::new(0.8, 0.3, 0.8), [8, 3, 8])
        .unwrap()
        .translated(Vector::new(0.0, 0.31, 0.0));
    let mut params = FemParameters {
        material: Material::from_young_poisson(5.0e4, 0.3).unwrap(),
        substeps: 10,
        sleep,
        ..FemParameters::default()
    };
    params.contact.material.restitution = 0.0;
    params.damping = 4.0;
    let jelly = world.effects.insert(
        FemBody::builder(block)
            .density(200.0)
            .parameters(params)
            .build()
            .unwrap(),
    );
    let mut bodies = Vec::new();
    for (i, (pos, half, density)) in [
        (Vector::new(-0.4, top + 0.3, -0.4), 0.18, 600.0),
        (Vector::new(0.4, top + 0.45, -0.35), 0.15, 900.0),
        (Vector::new(-0.3, top + 0.6, 0.4), 0.22, 400.0),
    ]
    .into_iter()
    .enumerate()
    {
        let rot = Rotation::from_axis_angle(Vector::Y, 0.4 * i as Real);
        let (h, _) = world.physics.insert(
            RigidBodyBuilder::dynamic().pose(Pose::from_parts(pos, rot)),
            ColliderBuilder::cuboid(half, half, half)
                .density(density)
                .friction(0.6),
        );
        bodies.push((h, half));
    }
    let (ball, _) = world.physics.insert(
        RigidBodyBuilder::dynamic().translation(Vector::new(0.45, top + 0.4, 0.45)),
        ColliderBuilder::ball(0.06).density(1500.0),
    );
    bodies.push((ball, 0.06));
    (world, jelly, bodies)
}

/// Steps until `asleep(world)` or `max` frames; returns the frames stepped.
fn step_until(world: &mut World, max: usize, asleep: impl Fn(&World) -> bool) -> usize {
    for f in 0..max {
        if asleep(world) {
            return f;
        }
        world.step();
    }
    max
}

fn heights(world: &World, bodies: &[(RigidBodyHandle, Real)]) -> Vec<Real> {
    bodies
        .iter()
        .map(|(h, _)| world.physics.bodies[*h].translation().y)
        .collect()
}

/// Median of the last `n` after-rigid stage times (ms) over `n` steps.
fn stage_ms(world: &mut World, n: usize) -> f64 {
    let mut ms: Vec<f64> = (0..n)
        .map(|_| {
            world.step();
            world.timings().after_rigid.as_secs_f64() * 1e3
        })
        .collect();
    ms.sort_by(|a, b| a.total_cmp(b));
    ms[n / 2]
}

#[test]
fn jelly_sleeps_wakes_on_a_dropped_box_and_sleeps_again() {
    let (mut world, jelly, bodies) = jelly(Sleep::default());
    let frames = step_until(&mut world, 900, |w| w.effects[jelly].is_asleep());
    let t_sleep = frames as f64 / 60.0;
    println!("jelly asleep after {frames} frames ({t_sleep:.2} s)");
    assert!(world.effects[jelly].is_asleep(), "the jelly never slept in 15 s");
    for (h, _) in &bodies {
        assert!(world.physics.bodies[*h].is_sleeping(), "a box on the jelly is awake");
    }
    // Asleep for 10 s: nothing sinks, and a frame costs a broad-phase query.
    let before = heights(&world, &bodies);
    let asleep_ms = stage_ms(&mut world, 600);
    let after = heights(&world, &bodies);
    let sink = before
        .iter()
        .zip(&after)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, Real::max);
    println!("10 s asleep: largest height change of a resting body {sink:.2e} m; stage 3 median {asleep_ms:.4} ms");
    assert!(world.effects[jelly].is_asleep());
    assert!(sink < 1.0e-4, "a resting body moved {sink} m on the sleeping jelly");

    // A box dropped from 1 m above the block wakes it.
    let (drop, _) = world.physics.insert(
        RigidBodyBuilder::dynamic().translation(Vector::new(0.35, 1.6, 0.35)),
        ColliderBuilder::cuboid(0.12, 0.12, 0.12)
            .density(500.0)
            .friction(0.6),
    );
    world.refresh_queries();
    let woke = step_until(&mut world, 120, |w| !w.effects[jelly].is_asleep());
    let y = world.physics.bodies[drop].translation().y;
    println!("woken {woke} frames after the drop, the box's centre at y = {y:.3} m");
    assert!(woke < 120, "the dropped box did not wake the jelly");
    assert!(y > 0.6 - 0.05, "the jelly woke only after the box sank into it (y {y})");
    let awake_ms = stage_ms(&mut world, 30);
    let again = step_until(&mut world, 900, |w| w.effects[jelly].is_asleep());
    let y = world.physics.bodies[drop].translation().y;
    let b = &world.effects[jelly];
    let top = b.positions().iter().map(|p| p.y).fold(Real::MIN, Real::max);
    println!(
        "asleep again {} frames after the wake; dropped box at y = {y:.3} m (block top {top:.3} m); stage 3 awake {awake_ms:.3} ms, asleep {asleep_ms:.4} ms",
        again + 30
    );
    assert!(b.is_asleep(), "the jelly did not sleep again in 15 s");
    assert!(
        y > 0.4 && y < 0.8,
        "the dropped box is not resting on the block: y {y}"
    );
    assert!(world.physics.bodies[drop].is_sleeping());
}

