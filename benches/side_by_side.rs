//! Effects side by side on rayon's pool: a scene of four 32 x 32 cloths and two FEM bodies of
//! about 1000 tets each, dropped onto rapier boxes, stepped with 1 and 2 threads; the speedup of
//! the whole frame (rapier's step included) beside the machine's own two-thread speedup on pure
//! arithmetic (on a shared or loaded machine the second is below 2 and bounds the first).
//!
//! `cargo bench --bench side_by_side` (add `-- --quick` for fewer frames).

use std::time::{Duration, Instant};

use pliant::cloth::ClothBuilder;
use pliant::fem::{FemBody, TetMesh};
use pliant::prelude::*;

fn scene() -> World {
    let mut w = World::new();
    w.physics.insert(
        RigidBodyBuilder::fixed(),
        ColliderBuilder::cuboid(20.0, 0.5, 20.0).translation(Vector::new(0.0, -0.5, 0.0)),
    );
    for k in 0..4 {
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
        .total_mass(1.0);
        b = b.pin(0).pin(31);
        w.effects.insert(b.build().expect("cloth"));
    }
    for k in 0..2 {
        // 6 x 6 x 5 cells of 6 tets: 1080 tets.
        let mesh = TetMesh::cuboid(Vector::new(0.4, 0.3, 0.4), [6, 5, 6])
            .expect("block")
            .map_positions(|p| p + Vector::new(k as Real * 3.0 - 1.5, 0.5, 4.0))
            .expect("block");
        w.effects
            .insert(FemBody::builder(mesh).density(500.0).build().expect("FEM"));
    }
    w
}

fn frame_time(threads: usize, frames: usize) -> f64 {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("pool");
    pool.install(|| {
        let mut w = scene();
        let mut t = Vec::<Duration>::with_capacity(frames);
        for _ in 0..frames {
            let s = Instant::now();
            w.step();
            t.push(s.elapsed());
        }
        t.sort();
        t[t.len() / 2].as_secs_f64() * 1e3
    })
}

fn machine_parallelism() -> f64 {
    fn spin(n: u64) -> u64 {
        let mut s = 1u64;
        for i in 0..n {
            s = std::hint::black_box(s.wrapping_mul(6364136223846793005).wrapping_add(i));
        }
        s
    }
    let pools = [1, 2].map(|n| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .expect("pool")
    });
    let mut best = [f64::MAX; 2];
    for _ in 0..3 {
        for (k, pool) in pools.iter().enumerate() {
            let t = Instant::now();
            let (a, b) = pool.install(|| rayon::join(|| spin(40_000_000), || spin(40_000_000)));
            std::hint::black_box(a ^ b);
            best[k] = best[k].min(t.elapsed().as_secs_f64());
        }
    }
    best[0] / best[1]
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let frames = if quick { 60 } else { 240 };
    let machine = machine_parallelism();
    // Alternate the thread counts so load changes hit both alike; medians of medians.
    let (mut one, mut two) = (Vec::new(), Vec::new());
    for _ in 0..3 {
        one.push(frame_time(1, frames));
        two.push(frame_time(2, frames));
    }
    one.sort_by(f64::total_cmp);
    two.sort_by(f64::total_cmp);
    let (t1, t2) = (one[1], two[1]);
    println!("four 32 x 32 cloths and two 1080-tet FEM bodies, {frames} frames, median ms/frame");
    println!("| threads | ms/frame |");
    println!("|---|---|");
    println!("| 1 | {t1:.2} |");
    println!("| 2 | {t2:.2} |");
    println!(
        "speedup 1 -> 2 threads {:.2}x (target >= 1.7x on a quiet machine); this machine's own two-thread speedup on pure arithmetic {machine:.2}x",
        t1 / t2
    );
}
