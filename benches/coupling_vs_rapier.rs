//! The coupling scenes side by side with rapier 0.36's own soft bodies, at rapier's default step
//! (1/60 s) and each simulator's default parameters:
//!
//! - **trampoline**: a cloth of 21 x 21 vertices over 4 x 4 m (4 kg), pinned at its four
//!   corners 1.5 m up, catches a 1 kg ball (r 0.15 m), a 10 kg box (0.3 m) and the same box
//!   corner-first, each dropped from 1 m above it. pliant: `ClothBuilder::grid` with default
//!   `ClothParameters`; rapier: `SoftBodyBuilder::cloth` with `pinned_particles`.
//! - **box on block**: a soft block 0.8 x 0.4 x 0.8 m (8 x 4 x 8 cells, E 500 kPa, nu 0.4,
//!   256 kg) on the ground, a 0.5 m box dropped onto it from 1 cm at mass ratios box : block of
//!   10 : 1, 1 : 1 and 0.1 : 1. pliant: `FemBody` with default `FemParameters` and that
//!   material; rapier: `SoftBodyBuilder::cuboid` with corotational cells.
//!
//! Per row, over 5 s: whether the body fell through or was thrown off, the deepest it went
//! below the deformable's surface under it (m), its jitter (the range of its height over the
//! last second, m), its speed at 5 s (m/s) and the median time per step (ms, the whole world:
//! rapier's step and pliant's effects, or rapier's step with its soft bodies). The verdict
//! line says, per scene, whether pliant held everything rapier held.
//!
//! Part 2 sweeps each side's contact knobs on the 10 kg box on the trampoline and the 10 : 1 box
//! on the block (pliant: cloth substeps, iterations and contact thickness; FEM substeps and
//! contact thickness, each read from and set on the default parameters; rapier:
//! `num_solver_iterations`) and prints penetration and jitter against cost, with the time at
//! rapier's default penetration interpolated on pliant's curve (the scenes and the sweep are in
//! `benches/compare/coupling.rs`; the accuracy report plots the same sweep).
//!
//! `cargo bench --bench coupling_vs_rapier` (add `-- --quick` for 2 s runs; no timing is
//! asserted).

#[path = "compare/coupling.rs"]
mod coupling;
#[path = "compare/matched.rs"]
mod matched;

use coupling::{box_on_block, simulate, trampoline, Drop, Knobs, Run, BLOCK_MASS};

/// pliant's settings for a cloth that is light against its stiffness (the 4 kg trampoline:
/// 10 g per vertex, stiffness ratio about 900 at one solver step): automatic solver steps
/// (`max_stiffness_ratio` 20) and the touching bodies co-integrated inside them (which also
/// switches on the default `support_damping`).
fn light_cloth(p: &mut pliant::cloth::ClothParameters) {
    p.max_stiffness_ratio = Some(20.0);
    p.co_integrate = true;
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let seconds = if quick { 2.0 } else { 5.0 };
    let frames = (seconds * 60.0) as usize;
    println!("coupling scenes at dt 1/60, {seconds} s, default parameters of each simulator");
    println!();
    println!(
        "| scene | body | simulator | held | deepest below surface (m) | jitter last 1 s (m) | speed at end (m/s) | ms/step |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    let mut verdicts = Vec::new();
    type Scene = fn(Drop, bool, Knobs) -> Run;
    let scenes: [(&str, Scene, Vec<Drop>); 2] = [
        (
            "trampoline",
            trampoline,
            vec![Drop::Ball, Drop::Box, Drop::BoxCorner],
        ),
        (
            "box on block (E 500 kPa)",
            box_on_block,
            vec![
                Drop::BoxOnBlock(10.0 * BLOCK_MASS),
                Drop::BoxOnBlock(BLOCK_MASS),
                Drop::BoxOnBlock(0.1 * BLOCK_MASS),
            ],
        ),
    ];
    for (scene, make, drops) in scenes {
        let mut pliant_holds_all_rapier_holds = true;
        let mut pliant_as_still = true;
        let light_cloth_row = scene == "trampoline";
        let (mut light_holds, mut light_still) = (true, true);
        for drop in drops {
            let mut held = [false; 3];
            let mut jitter = [0.0; 3];
            // pliant at its defaults, rapier, and (trampoline) pliant with its light-cloth
            // settings: automatic solver steps and co-integrated bodies.
            let mut sims = vec![
                ("pliant", false, Knobs::default()),
                ("rapier soft body", true, Knobs::default()),
            ];
            if light_cloth_row {
                sims.push((
                    "pliant, light-cloth settings",
                    false,
                    Knobs {
                        cloth: light_cloth,
                        ..Knobs::default()
                    },
                ));
            }
            for (k, (label, rapier, knobs)) in sims.into_iter().enumerate() {
                let o = simulate(make(drop, rapier, knobs), frames);
                held[k] = !o.lost && !o.stopped;
                jitter[k] = o.jitter;
                println!(
                    "| {scene} | {} | {} | {} | {:.4} | {:.4} | {:.3} | {:.2} |",
                    drop.name(),
                    label,
                    match (o.lost, o.stopped) {
                        (_, true) => "stopped",
                        (true, false) => "NO",
                        (false, false) => "yes",
                    },
                    o.depth,
                    o.jitter,
                    o.speed,
                    o.ms
                );
            }
            if held[1] && !held[0] {
                pliant_holds_all_rapier_holds = false;
            }
            // As still as rapier's, or within the 2 mm the coupling suite asks for.
            if jitter[0] > jitter[1].max(0.002) {
                pliant_as_still = false;
            }
            if held[1] && !held[2] {
                light_holds = false;
            }
            if jitter[2] > jitter[1].max(0.002) {
                light_still = false;
            }
        }
        verdicts.push((scene, pliant_holds_all_rapier_holds, pliant_as_still));
        if light_cloth_row {
            verdicts.push((
                "trampoline (pliant's light-cloth settings)",
                light_holds,
                light_still,
            ));
        }
    }
    // Part 2: each side's contact knobs against cost.
    println!();
    println!(
        "Part 2: contact knobs against cost ({seconds} s each; pliant's knobs read from its default parameters)"
    );
    println!("| scene | knob | setting | held | deepest below surface (m) | jitter last 1 s (m) | ms/step |");
    println!("|---|---|---|---|---:|---:|---:|");
    for (scene, tramp) in [
        ("trampoline, 10 kg box", true),
        ("box 10 : 1 on block", false),
    ] {
        let rows = coupling::knob_sweep(tramp, frames, &mut |s| eprintln!("  {scene}: {s}"));
        for r in &rows {
            println!(
                "| {scene} | {} | {}{} | {} | {:.4} | {:.4} | {:.3} |",
                r.family,
                r.setting,
                if r.default { " (default)" } else { "" },
                match (r.outcome.lost, r.outcome.stopped) {
                    (_, true) => "stopped",
                    (true, false) => "NO",
                    (false, false) => "yes",
                },
                r.outcome.depth,
                r.outcome.jitter,
                r.outcome.ms
            );
        }
        // Penetration as the error: pliant's cheapest way to rapier's default depth.
        let curve = |pred: &dyn Fn(&str) -> bool, name: &str| {
            let mut c = matched::Curve::new(name);
            for r in rows
                .iter()
                .filter(|r| pred(&r.family) && !r.outcome.lost && !r.outcome.stopped)
            {
                c.points.push(matched::Point {
                    knob: r.setting.clone(),
                    ms: r.outcome.ms,
                    error: r.outcome.depth as f64,
                    default: r.default
                        && (name.starts_with("rapier") || r.family.contains("substeps")),
                });
            }
            c
        };
        let ours = curve(&|f| f.starts_with("pliant"), "pliant (any knob)");
        let theirs = curve(&|f| f.starts_with("rapier"), "rapier soft body");
        for l in matched::matched_lines(&format!("{scene}, depth"), &ours, &theirs) {
            println!("{l}");
        }
    }
    println!();
    for (scene, held, still) in verdicts {
        println!(
            "verdict {scene}: pliant {} every body rapier's soft bodies held; as still as rapier's or within 2 mm: {}",
            if held { "held" } else { "MISSED" },
            if still { "yes" } else { "NO" }
        );
    }
}
