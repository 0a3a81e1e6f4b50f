//! pliant's cloth against rapier 0.36's own (`SoftBodyBuilder::cloth`, default Constraints
//! solver) and against `rapier-cloth-core` 0.3 (an engine-independent XPBD cloth), side by side
//! in one process: square grids of 21 x 21, 64 x 64 and 128 x 128
//! vertices over 2 x 2 m (1 kg in total) fall from 1 m onto a fixed ball of radius 0.5 m, 300
//! steps at 1/60 s. The simulators run in blocks of 30 steps in rotating order, so changes in
//! machine load hit all alike.
//!
//! Comparable material: one cloth, `K` = 200 N/m per edge (about 1 % strain under its own
//! weight when draped) and 1 kg in total at every resolution. pliant's springs get `k = K`;
//! rapier's edges are soft constraints given by a natural frequency, normalised by the edge's
//! effective mass `m/2`, so they get `f = sqrt(2 K / m) / (2 pi)` (67, 203 and 406 Hz for the
//! three grids) with its default damping ratio 1, same particle masses. Topology is
//! each library's own: rapier's cloth has structural, both shear diagonals and bend edges
//! (i, i + 2) at 10 Hz; pliant's has the mesh edges (structural and one diagonal, 3 per vertex,
//! the classic method, no bending springs) and its default velocity damping (the implicit
//! integration dissipates too). rapier-cloth-core: the same grid and triangles, its area-based
//! masses at 0.25 kg/m² (1 kg), XPBD edge compliance `1 / K`, its default dihedral bending and
//! damping, 32 iterations per 1/60 s step (its default is 8 with one substep) and the fixed
//! ball as a contact source (a unilateral plane per particle near the sphere, at the start or
//! the end of the step). Contact skin 0.01 m for all.
//!
//! Reported: median ms per step (after a 10 % warm-up), max edge strain at rest (over the grid's
//! horizontal and vertical neighbour edges, which both meshes have), lowest distance from the
//! ball's centre, and pliant's implicit 1-to-2-thread speedup (separate interleaved runs).
//!
//! Part 2, at matched accuracy (the scene and sweep are in `benches/compare/cloth.rs`): each
//! simulator's accuracy knob swept on the 64 x 64 grid over 120 steps, all runs interleaved in
//! blocks of 10 steps (pliant: implicit iterations 4 ... 64, and 2 substeps x 16; rapier:
//! `num_solver_iterations` 1 ... 16 with the material fixed; rapier-cloth-core: substeps x
//! iterations from 1 x 8 to 8 x 8), each against its own converged reference (pliant 4
//! substeps x 256 iterations, rapier 32 substeps, rapier-cloth-core 16 x 16): the RMS vertex
//! distance over the first second (the fall, impact and first wrap; the drape after it is
//! chaotic), the max edge strain at the end, and the time ratio at matched error
//! (interpolated on the curves) beside the at-defaults ratio.
//!
//! Run: `cargo bench --bench cloth_vs_rapier` (add `-- --quick` for the 21 and 64 grids only
//! and a 2-point sweep on the 21 x 21 grid over 60 steps; `-- --threads-only` for the thread
//! scaling alone, `-- --sweep-only` for Part 2 alone). No timing is asserted; the 1- and
//! 2-thread runs must agree bitwise.

use std::time::{Duration, Instant};

#[path = "compare/cloth.rs"]
mod cloth;
#[path = "compare/matched.rs"]
mod matched;

use cloth::{
    closest, grid_strain, implicit, pliant_world, rapier_world, xpbd_cloth, xpbd_settings,
    xpbd_step, ITERATIONS,
};
use pliant::cloth::ClothSolver;
use pliant::prelude::*;
use pliant::EffectHandle;
use rapier_cloth_core::Solver as XSolver;

const STEPS: usize = 300;

fn median(v: &mut [Duration]) -> f64 {
    v.sort_unstable();
    v[v.len() / 2].as_secs_f64() * 1e3
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let threads_only = std::env::args().any(|a| a == "--threads-only");
    let sweep_only = std::env::args().any(|a| a == "--sweep-only");
    let sizes: &[u32] = if quick { &[21, 64] } else { &[21, 64, 128] };
    let warm = STEPS / 10;
    println!(
        "cloth over a fixed ball: {STEPS} steps at 1/60 s, 2 x 2 m, 1 kg, edges k = {} N/m (rapier: the same as a frequency), threads: {}",
        cloth::EDGE_K,
        rayon::current_num_threads()
    );
    println!(
        "| grid | solver | median ms/step | max edge strain at rest | closest to ball centre (m) | per-step ratio rapier / this |"
    );
    println!("|---|---|---:|---:|---:|---:|");
    let mut per_size: Vec<(u32, f64, f64)> = Vec::new();
    for &n in sizes.iter().filter(|_| !threads_only && !sweep_only) {
        let (mut wi, hi) = pliant_world(n, implicit(ITERATIONS), 1);
        let (mut wp, hp) = pliant_world(n, ClothSolver::pbd(), 1);
        let (mut wr, hr) = rapier_world(n, 4);
        let mut xc = xpbd_cloth(n);
        let mut xs = XSolver::new();
        let settings = xpbd_settings(ITERATIONS);
        // Blocks of steps in rotating order: close enough in time that load drifts hit all
        // four alike, long enough that one simulator's threads and caches do not disturb the
        // next one's every step.
        const BLOCK: usize = 30;
        let mut times: [Vec<Duration>; 4] = Default::default();
        for b in 0..STEPS / BLOCK {
            for j in 0..4 {
                let k = (b + j) % 4;
                for i in 0..BLOCK {
                    let t0 = Instant::now();
                    match k {
                        0 => wi.step(),
                        1 => wp.step(),
                        2 => wr.step(),
                        _ => {
                            xpbd_step(&mut xc, &mut xs, &settings, 1)
                                .expect("rapier-cloth-core step");
                        }
                    }
                    if b * BLOCK + i >= warm {
                        times[k].push(t0.elapsed());
                    }
                }
            }
        }
        let [mut ti, mut tp, mut tr, mut tx] = times;
        let (mi, mp, mr) = (median(&mut ti), median(&mut tp), median(&mut tr));
        let mx = median(&mut tx);
        let xi = wi.effects[hi].positions().to_vec();
        let xp = wp.effects[hp].positions().to_vec();
        let xr: Vec<Vector> = wr.soft_bodies[hr].particle_positions().collect();
        let xx: Vec<Vector> = xc.positions().to_vec();
        let nn = n as usize;
        for (name, ms, x) in [
            ("pliant implicit (32 it, Chebyshev)", mi, &xi),
            ("pliant PBD (32 it)", mp, &xp),
            ("rapier SoftBodyBuilder::cloth", mr, &xr),
            ("rapier-cloth-core XPBD (32 it)", mx, &xx),
        ] {
            println!(
                "| {n} x {n} | {name} | {ms:.3} | {:.4} | {:.3} | {:.1} |",
                grid_strain(x, nn),
                closest(x),
                mr / ms
            );
        }
        per_size.push((n, mi, mr));
    }
    let at_defaults = per_size.clone();
    if let [(_, a, _), .., (n_last, b, _)] = per_size[..] {
        if per_size.len() >= 3 {
            let (_, m64, _) = per_size[1];
            println!(
                "pliant implicit: {n_last} x {n_last} step costs {:.2} x the 64 x 64 step (vertices x4)",
                b / m64
            );
        }
        let _ = a;
    }

    // Part 2: at matched accuracy.
    if !threads_only {
        let (n, steps) = if quick {
            (21, cloth::TRAJECTORY)
        } else {
            (64, 120)
        };
        println!();
        println!(
            "Part 2: at matched accuracy, {n} x {n}, {steps} steps, every run interleaved; error = RMS vertex distance over the first second from the simulator's own converged reference"
        );
        let curves = cloth::sweep(n, steps, quick, &mut |s| eprintln!("  {s}"));
        println!("| grid | simulator | knob | median ms/step | error (m) | max edge strain |");
        println!("|---|---|---|---:|---:|---:|");
        let scene = format!("{n} x {n}");
        for (c, strains) in &curves {
            for (line, strain) in matched::rows(&scene, c).iter().zip(strains) {
                println!("{line} {strain:.4} |");
            }
        }
        // Enforced (no timing): pliant's curve converges to its reference.
        matched::assert_converges(&curves[0].0);
        for theirs in [1, 2] {
            for l in matched::matched_lines(&scene, &curves[0].0, &curves[theirs].0) {
                println!("{l}");
            }
        }
        if let Some((_, mi, mr)) = at_defaults.iter().find(|(m, _, _)| *m == n) {
            println!(
                "{scene}: at defaults in Part 1 (300 steps) rapier / pliant implicit = {:.2}x",
                mr / mi
            );
        }
    }

    if sweep_only {
        return;
    }
    // Thread scaling of the implicit cloth: one and two rayon threads, interleaved.
    println!();
    println!("| grid | pliant implicit 1 thread ms/step | 2 threads ms/step | speedup |");
    println!("|---|---:|---:|---:|");
    let pool1 = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("pool");
    let pool2 = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .expect("pool");
    for &n in sizes {
        let (mut w1, h1) = pliant_world(n, implicit(ITERATIONS), 1);
        let (mut w2, h2) = pliant_world(n, implicit(ITERATIONS), 1);
        let (mut t1, mut t2) = (Vec::new(), Vec::new());
        for s in 0..STEPS {
            let a = |w: &mut World, h: EffectHandle<pliant::cloth::Cloth>| {
                w.step();
                w.effects[h].report().time
            };
            let (x1, x2) = if s % 2 == 0 {
                let x1 = pool1.install(|| a(&mut w1, h1));
                (x1, pool2.install(|| a(&mut w2, h2)))
            } else {
                let x2 = pool2.install(|| a(&mut w2, h2));
                (pool1.install(|| a(&mut w1, h1)), x2)
            };
            if s >= warm {
                t1.push(x1);
                t2.push(x2);
            }
        }
        assert_eq!(
            w1.effects[h1].positions(),
            w2.effects[h2].positions(),
            "1 and 2 threads must agree bitwise"
        );
        let (m1, m2) = (median(&mut t1), median(&mut t2));
        println!("| {n} x {n} | {m1:.3} | {m2:.3} | {:.2} |", m1 / m2);
    }
    println!("(thread timings are the cloth's own step time; the two runs are bitwise identical)");
}
