//! Sleeping effects: the step time of a soft block with a box resting on it, asleep against
//! awake, in pliant and in rapier 0.36's own soft bodies (the scene of rapier's figure:
//! 0.66 ms asleep against 7.3 ms awake).
//!
//! The scene is `box on block` of `coupling_vs_rapier` (`benches/compare/coupling.rs`): a soft
//! block 0.8 x 0.4 x 0.8 m (8 x 4 x 8 cells, E 500 kPa, nu 0.4, 256 kg) on the ground and a
//! 0.5 m box of the block's mass dropped onto it from 1 cm. pliant: `FemBody` with default
//! `FemParameters` (sleeping on: `Sleep::ON`, or `Sleep::OFF` for the awake row); rapier:
//! `SoftBodyBuilder::cuboid` with `can_sleep(true)` or `can_sleep(false)`.
//!
//! Each world first settles (until it sleeps, at most 20 s; the awake one as long as the
//! sleeping one took), then the four are stepped side by side, frame by frame in rotating
//! order, and the medians are taken: the effects' time (pliant's stages 1 and 3; rapier: its
//! whole step, soft bodies included) and the whole step. The target: pliant's effect time asleep
//! below 2 % of awake. The machine's load (`/proc/loadavg`) is printed beside the numbers.
//!
//! `cargo bench --bench sleeping` (add `-- --quick` for 60 timed frames instead of 300; no
//! timing is asserted).

#[path = "compare/coupling.rs"]
mod coupling;

use std::time::Instant;

use coupling::{box_on_block, Deformable, Drop, Knobs, Run, BLOCK_MASS};

fn asleep(run: &Run) -> bool {
    match &run.soft {
        Deformable::PliantFem(h) => run.world.effects[*h].is_asleep(),
        Deformable::Rapier(h) => run.world.physics.soft_bodies[*h].is_sleeping(),
        Deformable::PliantCloth(h) => run.world.effects[*h].is_asleep(),
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

fn load() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_else(|_| "unknown".into())
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let timed = if quick { 60 } else { 300 };
    let max_settle = 20 * 60;
    println!("soft block (256 kg, E 500 kPa) with a 256 kg box resting on it, dt 1/60");
    println!("load average before: {}", load());
    let mut runs = Vec::new();
    for rapier in [false, true] {
        let mut sleeping = box_on_block(
            Drop::BoxOnBlock(BLOCK_MASS),
            rapier,
            Knobs {
                sleep: true,
                ..Knobs::default()
            },
        );
        let mut settle = max_settle;
        for f in 0..max_settle {
            if asleep(&sleeping) {
                settle = f;
                break;
            }
            sleeping.world.step();
        }
        let mut awake = box_on_block(Drop::BoxOnBlock(BLOCK_MASS), rapier, Knobs::default());
        for _ in 0..settle {
            awake.world.step();
        }
        let name = if rapier {
            "rapier soft body"
        } else {
            "pliant FemBody"
        };
        println!(
            "{name}: {} after {settle} frames ({:.2} s)",
            if asleep(&sleeping) {
                "asleep"
            } else {
                "NOT asleep"
            },
            settle as f64 / 60.0
        );
        runs.push((name, "asleep", sleeping, Vec::new(), Vec::new()));
        runs.push((name, "awake", awake, Vec::new(), Vec::new()));
    }
    let m = runs.len();
    for f in 0..timed {
        for j in 0..m {
            let (_, _, run, effect, whole) = &mut runs[(j + f) % m];
            let t0 = Instant::now();
            run.world.step();
            let total = t0.elapsed().as_secs_f64() * 1e3;
            let effects = match run.soft {
                Deformable::Rapier(_) => total,
                _ => {
                    let t = run.world.timings();
                    (t.before_rigid + t.after_rigid).as_secs_f64() * 1e3
                }
            };
            effect.push(effects);
            whole.push(total);
        }
    }
    println!();
    println!("| simulator | state | still asleep at the end | effect ms/step (median) | whole step ms (median) | asleep / awake (effect) |");
    println!("|---|---|---|---|---|---|");
    let mut ratios = Vec::new();
    for pair in runs.chunks(2) {
        let [(name, _, slept, e_asleep, w_asleep), (_, _, _, e_awake, w_awake)] = pair else {
            unreachable!()
        };
        let (ea, wa) = (median(e_asleep.clone()), median(w_asleep.clone()));
        let (eb, wb) = (median(e_awake.clone()), median(w_awake.clone()));
        let ratio = ea / eb;
        ratios.push((*name, ratio));
        println!(
            "| {name} | asleep | {} | {ea:.4} | {wa:.4} | {:.2} % |",
            asleep(slept),
            100.0 * ratio
        );
        println!("| {name} | awake | - | {eb:.4} | {wb:.4} | |");
    }
    println!();
    println!("load average after: {}", load());
    let pliant = ratios[0].1;
    println!(
        "verdict: pliant's block asleep costs {:.2} % of awake (target < 2 %): {}; rapier's {:.2} %",
        100.0 * pliant,
        if pliant < 0.02 { "met" } else { "NOT met" },
        100.0 * ratios[1].1
    );
}
