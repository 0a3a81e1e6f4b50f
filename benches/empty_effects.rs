//! The cost of pliant's pipeline when a scene inserts no effects: `World::step` with an empty
//! `EffectSet` against rapier's bare `PhysicsWorld::step` on the same scene of about 1000 bodies,
//! run side by side (interleaved) in one process. Target: ratio of medians at most 1.02.
//!
//! Run: `cargo bench --bench empty_effects`.

use std::time::{Duration, Instant};

use pliant::World;
use rapier3d::prelude::*;

/// About 1000 boxes and balls settling in a pile on a fixed ground.
fn scene() -> PhysicsWorld {
    let mut w = PhysicsWorld::new();
    w.insert(
        RigidBodyBuilder::fixed(),
        ColliderBuilder::cuboid(30.0, 0.5, 30.0).translation(Vector::new(0.0, -0.5, 0.0)),
    );
    let n = 10;
    for i in 0..n {
        for j in 0..n {
            for k in 0..n {
                let p = Vector::new(
                    (i as Real - n as Real / 2.0) * 1.1,
                    0.6 + k as Real * 1.1,
                    (j as Real - n as Real / 2.0) * 1.1,
                );
                let collider = if (i + j + k) % 2 == 0 {
                    ColliderBuilder::cuboid(0.5, 0.5, 0.5)
                } else {
                    ColliderBuilder::ball(0.5)
                };
                w.insert(RigidBodyBuilder::dynamic().translation(p), collider);
            }
        }
    }
    w
}

fn median(v: &mut [Duration]) -> Duration {
    v.sort_unstable();
    v[v.len() / 2]
}

fn main() {
    // Accept and ignore cargo-bench's arguments (e.g. `--bench`).
    let steps = 400;
    let warmup = 50;
    let mut bare = scene();
    let mut world = World::from_physics(scene());
    let mut t_bare = Vec::with_capacity(steps);
    let mut t_world = Vec::with_capacity(steps);
    for s in 0..steps + warmup {
        // Alternate which one goes first so drifts in machine load hit both alike.
        let (a, b) = if s % 2 == 0 {
            let t0 = Instant::now();
            bare.step();
            let a = t0.elapsed();
            let t0 = Instant::now();
            world.step();
            (a, t0.elapsed())
        } else {
            let t0 = Instant::now();
            world.step();
            let b = t0.elapsed();
            let t0 = Instant::now();
            bare.step();
            (t0.elapsed(), b)
        };
        if s >= warmup {
            t_bare.push(a);
            t_world.push(b);
        }
    }
    // Paired per-step ratios are less sensitive to load drifting during the run.
    let mut paired: Vec<f64> = t_world
        .iter()
        .zip(&t_bare)
        .map(|(w, b)| w.as_secs_f64() / b.as_secs_f64())
        .collect();
    paired.sort_by(f64::total_cmp);
    let paired_median = paired[paired.len() / 2];
    let (mb, mw) = (median(&mut t_bare), median(&mut t_world));
    println!("scene: 1000 dynamic bodies on a ground, {steps} steps after {warmup} warm-up");
    println!(
        "bare PhysicsWorld::step   median {:8.3} ms",
        mb.as_secs_f64() * 1e3
    );
    println!(
        "World::step (no effects)  median {:8.3} ms",
        mw.as_secs_f64() * 1e3
    );
    println!(
        "ratio of medians          {:8.4}   (target <= 1.02)",
        mw.as_secs_f64() / mb.as_secs_f64()
    );
    println!("median of paired ratios   {paired_median:8.4}");
    // Both worlds must have simulated the same thing.
    let a: Vec<_> = bare.bodies.iter().map(|(_, b)| b.translation()).collect();
    let b: Vec<_> = world
        .physics
        .bodies
        .iter()
        .map(|(_, b)| b.translation())
        .collect();
    assert_eq!(a, b, "the empty pipeline changed rapier's result");
}
