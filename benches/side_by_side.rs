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

/// Medians over the frames, in ms: the whole frame, rapier's step, stage 3, and the sum of the
/// effects' own stage-3 times (what runs side by side).
#[derive(Clone, Copy, Default)]
struct Split {
    frame: f64,
    rigid: f64,
    after: f64,
    effects: f64,
}

fn frame_time(threads: usize, frames: usize) -> Split {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("pool");
    pool.install(|| {
        let mut w = scene();
        let mut parts: [Vec<f64>; 4] = Default::default();
        for _ in 0..frames {
            let s = Instant::now();
            w.step();
            let frame = s.elapsed();
            let t = w.timings();
            let own: Duration = t.effects.iter().map(|e| e.after_rigid).sum();
            for (v, d) in parts.iter_mut().zip([frame, t.rigid, t.after_rigid, own]) {
                v.push(d.as_secs_f64() * 1e3);
            }
        }
        let [frame, rigid, after, effects] = parts.map(|mut v| {
            v.sort_by(f64::total_cmp);
            v[v.len() / 2]
        });
        Split {
            frame,
            rigid,
            after,
            effects,
        }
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
    let mid = |v: &mut Vec<Split>| {
        v.sort_by(|a, b| a.frame.total_cmp(&b.frame));
        v[1]
    };
    let (t1, t2) = (mid(&mut one), mid(&mut two));
    println!("four 32 x 32 cloths and two 1080-tet FEM bodies, {frames} frames, median ms/frame");
    println!("| threads | frame | rapier's step | stage 3 | effects' own stage 3 (sum) |");
    println!("|---|---|---|---|---|");
    for (n, t) in [(1, t1), (2, t2)] {
        println!(
            "| {n} | {:.2} | {:.2} | {:.2} | {:.2} |",
            t.frame, t.rigid, t.after, t.effects
        );
    }
    println!(
        "speedup 1 -> 2 threads {:.2}x (target >= 1.7x on a quiet machine; stage 3 alone {:.2}x); this machine's own two-thread speedup on pure arithmetic {machine:.2}x",
        t1.frame / t2.frame,
        t1.after / t2.after
    );
}
