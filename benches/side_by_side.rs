//! Effects side by side on rayon's pool: a scene of four 32 x 32 cloths and two FEM bodies of
//! about 1000 tets each, dropped onto fixed balls and the ground (sleeping off), stepped with 1
//! and 2 threads; the speedup of the whole frame (rapier's step included) beside the machine's
//! own two-thread speedups: on pure arithmetic (integer and floating point), and on this very
//! work cut in two independent worlds, each on its own thread, which bounds what running
//! effects side by side can reach (on a shared or loaded machine all of them fall below 2).
//!
//! `cargo bench --bench side_by_side` (add `-- --quick` for fewer frames).

use std::time::{Duration, Instant};

#[path = "compare/side_by_side.rs"]
mod side_by_side;

use pliant::prelude::*;
use side_by_side::{half_scene, scene};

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

/// The machine's own two-thread speedup on pure arithmetic: the same loop twice, one after the
/// other on one thread against one per thread, best of three. `latency` is one dependent chain
/// of integer multiply-adds (bound by latency: two threads sharing one core's units would still
/// reach 2x); otherwise 32 independent floating-point multiply-add chains, which the compiler
/// vectorises (bound by the floating-point units' throughput, as the solvers' loops are).
fn machine_parallelism(latency: bool) -> f64 {
    fn spin(n: u64) -> u64 {
        let mut s = 1u64;
        for i in 0..n {
            s = std::hint::black_box(s.wrapping_mul(6364136223846793005).wrapping_add(i));
        }
        s
    }
    fn flops(n: u64) -> u64 {
        let mut a = [1.0f32; 32];
        for _ in 0..n / 32 {
            for x in a.iter_mut() {
                *x = *x * 0.999_999 + 1.0e-7;
            }
            a = std::hint::black_box(a);
        }
        a.iter().map(|x| x.to_bits() as u64).sum()
    }
    let work = if latency { spin } else { flops };
    let n = if latency { 40_000_000 } else { 400_000_000 };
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
            let (a, b) = pool.install(|| rayon::join(|| work(n), || work(n)));
            std::hint::black_box(a ^ b);
            best[k] = best[k].min(t.elapsed().as_secs_f64());
        }
    }
    best[0] / best[1]
}

/// The machine's two-thread speedup on this very work: the scene cut in two independent halves
/// (two cloths and one FEM body each, two worlds), stepped one after the other on one thread
/// against each on its own thread, `frames` frames, best of three. What side by side can reach
/// is bounded by this (shared caches, memory bandwidth and clock under two busy cores), not by
/// the arithmetic check.
fn machine_on_this_work(frames: usize) -> f64 {
    let halves = || [half_scene(0..2, 0..1), half_scene(2..4, 1..2)];
    let pool = || {
        rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .expect("pool")
    };
    let run = |w: &mut World| {
        for _ in 0..frames {
            w.step();
        }
    };
    let mut best = [f64::MAX; 2];
    for _ in 0..3 {
        let [mut a, mut b] = halves();
        let p = pool();
        let t = Instant::now();
        p.install(|| {
            run(&mut a);
            run(&mut b);
        });
        best[0] = best[0].min(t.elapsed().as_secs_f64());
        let [mut a, mut b] = halves();
        let t = Instant::now();
        std::thread::scope(|s| {
            for w in [&mut a, &mut b] {
                s.spawn(move || pool().install(|| run(w)));
            }
        });
        best[1] = best[1].min(t.elapsed().as_secs_f64());
    }
    best[0] / best[1]
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let frames = if quick { 60 } else { 240 };
    let machine = machine_parallelism(true);
    let machine_fp = machine_parallelism(false);
    let on_work = machine_on_this_work(frames);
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
        "speedup 1 -> 2 threads {:.2}x (target >= 1.7x on a quiet machine; stage 3 alone {:.2}x); this machine's own two-thread speedup on pure arithmetic {machine:.2}x (integer, latency-bound), {machine_fp:.2}x (floating point, throughput-bound)",
        t1.frame / t2.frame,
        t1.after / t2.after
    );
    println!(
        "this machine's two-thread speedup on this work (the scene's two independent halves, each on its own thread): {on_work:.2}x; side by side reaches {:.0} % of it",
        1e2 * t1.frame / t2.frame / on_work
    );
}
