//! The shallow-water effect over its two accuracy knobs, on the calm variant of the
//! `pool_ripples` scene (two flat floating boxes, one pushed, a drop): the conjugate-gradient
//! tolerance of the virtual heights, and the wave steps per frame (with the waves kept
//! physically the same, `WaveCoefficients::with_wave_steps`), each against a tightly
//! solved reference.

#[path = "../pool_ripples/scene.rs"]
mod scene;

use pliant::prelude::*;
use pliant::water::{ShallowWaterParameters, WaveCoefficients};

use crate::report::{Progress, Row, Sweep};
use scene::Pool;

/// 3 s: the boxes settle in, the drop's rings cross the pool and reflect, the push moves the
/// first box through the water.
const FRAMES: usize = 180;

struct Run {
    /// Heights per frame.
    heights: Vec<Vec<f64>>,
    /// Cube positions per frame.
    cubes: Vec<Vec<Vector>>,
    /// Mean milliseconds per frame in the water's stage.
    ms: f64,
    /// Mean CG iterations per solve.
    iterations: f64,
}

fn run(params: ShallowWaterParameters) -> Run {
    let mut pool = Pool::calm(params);
    let (mut heights, mut cubes) = (Vec::new(), Vec::new());
    let (mut spent, mut it, mut solves) = (0.0, 0.0, 0.0);
    for _ in 0..FRAMES {
        pool.step();
        let w = &pool.world;
        spent += w.timings().before_rigid.as_secs_f64();
        let d = w.effects[pool.water].diagnostics();
        it += d.measure("cg_iterations").unwrap_or(0.0);
        solves += d.measure("cg_solves").unwrap_or(0.0);
        heights.push(w.effects[pool.water].heights().to_vec());
        cubes.push(
            pool.bodies
                .iter()
                .map(|&b| w.physics.bodies[b].translation())
                .collect(),
        );
    }
    Run {
        heights,
        cubes,
        ms: spent * 1e3 / FRAMES as f64,
        iterations: it / solves.max(1.0),
    }
}

/// Best of three runs for the cost (the sub-millisecond times are noisy), the last for the
/// state (all three are bitwise equal).
fn measured(params: ShallowWaterParameters) -> Run {
    let mut best = run(params);
    for _ in 0..2 {
        let r = run(params);
        if r.ms < best.ms {
            best.ms = r.ms;
        }
    }
    best
}

/// (largest error of the visible surface over the frames, largest box position error) in m.
/// The visible surface: the columns more than 1 m from every box (in the reference); under a
/// box the heights are the coupling's inner variable, hidden inside the box, where columns
/// touching its bottom enter and leave the mask (which changes the virtual heights at once).
fn errors(r: &Run, reference: &Run) -> (f64, f64) {
    let g = *pliant::water::ShallowWater::classic_pool()
        .build()
        .expect("pool")
        .grid();
    let mut h: f64 = 0.0;
    for (f, (a, b)) in r.heights.iter().zip(&reference.heights).enumerate() {
        for k in 0..g.len() {
            let (i, j) = g.cell(k);
            let p = g.point(i, j, 0.0);
            let near = reference.cubes[f]
                .iter()
                .any(|c| (c.x - p.x).powi(2) + (c.z - p.z).powi(2) < 1.0);
            if !near {
                h = h.max((a[k] - b[k]).abs());
            }
        }
    }
    let c = r
        .cubes
        .iter()
        .zip(&reference.cubes)
        .flat_map(|(a, b)| a.iter().zip(b).map(|(x, y)| (*x - *y).length() as f64))
        .fold(0.0, f64::max);
    (h, c)
}

fn row(variant: &str, knob: String, r: &Run, reference: &Run) -> Row {
    let (h, c) = errors(r, reference);
    let row = Row {
        variant: variant.into(),
        knob,
        ms: r.ms,
        error: h,
        extra: vec![
            ("box error (m)".into(), format!("{c:.2e}")),
            (
                "CG iterations / solve".into(),
                format!("{:.1}", r.iterations),
            ),
        ],
    };
    println!(
        "  {:<28} {:>12} {:>8.3} ms {:>10.2e} m {:>10.2e} m {:>6.1} it",
        row.variant, row.knob, row.ms, h, c, r.iterations
    );
    row
}

/// The two sweeps (CG tolerance, wave steps per frame).
pub fn sweeps(progress: &mut Progress) -> Vec<Sweep> {
    let base = ShallowWaterParameters::classic();
    // The classic numbers rescaled to `n` wave steps per frame.
    let steps = |n: u32| ShallowWaterParameters {
        per_step: Some(WaveCoefficients::classic().with_wave_steps(n)),
        ..base
    };
    println!(
        "shallow water, calm pool_ripples {FRAMES} frames: knob, ms per frame (water), surface \
         error, box error, CG iterations per solve"
    );

    progress.step("shallow water: CG reference (tolerance 1e-12)");
    let tight = |p: ShallowWaterParameters| ShallowWaterParameters {
        cg: pliant::water::CgParameters {
            tolerance: 1e-12,
            max_iterations: 5000,
        },
        ..p
    };
    let reference = run(tight(base));
    let mut cg_rows = Vec::new();
    for tol in [1e-1, 1e-2, 1e-3, 1e-4, 1e-6, 1e-8, 1e-10] {
        progress.step(&format!("shallow water: CG tolerance {tol:.0e}"));
        let p = ShallowWaterParameters {
            cg: pliant::water::CgParameters {
                tolerance: tol,
                max_iterations: 5000,
            },
            ..base
        };
        cg_rows.push(row(
            "virtual heights CG",
            format!("{tol:.0e}"),
            &measured(p),
            &reference,
        ));
    }

    progress.step("shallow water: wave-step reference (64 per frame)");
    let reference = run(tight(steps(64)));
    let mut step_rows = Vec::new();
    for n in [1u32, 2, 4, 8, 16, 32] {
        progress.step(&format!("shallow water: {n} wave steps per frame"));
        step_rows.push(row(
            "wave steps (rescaled)",
            format!("{n}"),
            &measured(steps(n)),
            &reference,
        ));
    }

    let setup = |what: &str| {
        format!(
            "The calm `pool_ripples` scene (100 x 100 columns, two flat 1.2 x 0.5 x 1.2 m boxes \
             of density 500 let go 2 cm above the surface, one pushed, a drop), {FRAMES} frames \
             of 1/60 s. {what} Error: the largest difference of the visible surface (the columns \
             more than 1 m from every box) from the reference over the {FRAMES} frames (m); the \
             boxes' largest position difference is beside it. Cost: the water's stage per frame \
             (best of 3 runs)."
        )
    };
    vec![
        Sweep {
            id: "water_cg",
            title: "Shallow water: CG tolerance of the virtual heights".into(),
            setup: setup(
                "8 wave steps per frame; the tolerance is |r| <= tol |b| per solve (both the \
                 virtual heights and the surface level); reference: 1e-12.",
            ),
            knob: "tolerance".into(),
            cost_unit: "frame".into(),
            error_name: "max surface error (m)".into(),
            rows: cg_rows,
            notes: vec![
                "gamma (0.004) applies a small part of the virtual heights per wave step, so \
                 their error reaches the surface damped by the same factor."
                    .into(),
            ],
        },
        Sweep {
            id: "water_steps",
            title: "Shallow water: wave steps per frame".into(),
            setup: setup(
                "rate, damping and gamma rescaled with the number of wave steps so the waves \
                 are physically the same (3.39 m/s, 0.52 s decay); CG tolerance 1e-6; \
                 reference: 64 wave steps, tolerance 1e-12.",
            ),
            knob: "wave steps".into(),
            cost_unit: "frame".into(),
            error_name: "max surface error (m)".into(),
            rows: step_rows,
            notes: vec![
                "One wave step per frame (rate 0.32) is still stable (the bound is 0.5) but \
                 disperses short waves."
                    .into(),
            ],
        },
    ]
}
