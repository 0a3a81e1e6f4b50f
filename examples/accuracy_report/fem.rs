//! The FEM soft body over its substeps per frame, for every material: the classic house drop
//! (lambda 20000, mu 5000, 1 kg per vertex, smoothing beta 0.9 per 0.003 s, damping 0.999 per
//! 0.003 s, floor at y = -3 with e = 0.5 and mu = 0.5, released 0.92 m above it), frames of
//! 0.02 s, against a reference with 1000 substeps per frame (2e-5 s).

use std::time::Instant;

use pliant::fem::{FemBody, FemParameters, Model, TetMesh};
use pliant::prelude::*;

use crate::report::{Progress, Row, Sweep};

const FRAME: Real = 0.02;
const FRAMES: usize = 50;
const SWEEP: [u32; 9] = [3, 4, 5, 6, 8, 10, 16, 32, 64];
const REFERENCE: u32 = 1000;

/// Progress steps this sweep announces.
pub const STEPS: usize = 4 * (1 + SWEEP.len());

/// Runs the drop; returns the vertex positions at t = 1 s, the median milliseconds per frame
/// spent in the body and whether it stayed healthy.
fn run(model: Model, substeps: u32) -> (Vec<Vector>, f64, bool) {
    let mut world = World::new();
    world.physics.gravity = Vector::new(0.0, -9.8, 0.0);
    world.physics.integration_parameters.dt = FRAME;
    world.physics.insert(
        RigidBodyBuilder::fixed().translation(Vector::new(0.0, -3.5, 0.0)),
        ColliderBuilder::cuboid(8.0, 0.5, 8.0)
            .restitution(0.5)
            .friction(0.5),
    );
    let mut params = FemParameters {
        substeps,
        ..FemParameters::classic()
    };
    params.material.model = model;
    let house = TetMesh::house().translated(Vector::new(0.0, -3.0 + 0.92, 0.0));
    let h = world.effects.insert(
        FemBody::builder(house)
            .vertex_mass(1.0)
            .parameters(params)
            .build()
            .expect("house"),
    );
    let mut ms = Vec::with_capacity(FRAMES);
    for _ in 0..FRAMES {
        let t0 = Instant::now();
        world.step();
        ms.push(t0.elapsed().as_secs_f64() * 1e3);
    }
    ms.sort_by(|a, b| a.total_cmp(b));
    let b = &world.effects[h];
    (
        b.positions().to_vec(),
        ms[ms.len() / 2],
        b.health().is_active(),
    )
}

pub fn sweep(progress: &mut Progress) -> Sweep {
    let mut rows = Vec::new();
    let mut unstable = Vec::new();
    for model in Model::ALL {
        progress.step(&format!(
            "fem {}: reference, {REFERENCE} substeps",
            model.name()
        ));
        let (reference, _, ok) = run(model, REFERENCE);
        assert!(ok, "the reference run of {} must be stable", model.name());
        for n in SWEEP {
            progress.step(&format!("fem {}: {n} substeps", model.name()));
            let (x, ms, ok) = run(model, n);
            let dt_ms = 1000.0 * FRAME as f64 / n as f64;
            if !ok {
                unstable.push(format!("{} at {n} ({dt_ms:.2} ms)", model.name()));
                continue;
            }
            let (mut sum, mut max) = (0.0f64, 0.0f64);
            for (p, q) in x.iter().zip(&reference) {
                let d = (*p - *q).length() as f64;
                sum += d * d;
                max = max.max(d);
            }
            rows.push(Row {
                variant: model.name().into(),
                knob: format!("{n} (dt {dt_ms:.2} ms)"),
                ms,
                error: (sum / x.len() as f64).sqrt(),
                extra: vec![("max error (m)".into(), format!("{max:.4}"))],
            });
        }
    }
    let mut notes = vec![
        "Green StVK (`stvk-green`) and principal-stretch StVK (`stvk`) are the same energy: \
         their errors agree to the last digit; StVK and Neo-Hookean run in closed form wherever \
         the inversion clamp cannot act, so they cost about what Green StVK costs, while \
         corotated needs an SVD per tet."
            .into(),
        "Convergence is first order at best and slower at coarse substeps: the floor contact \
         (projection, restitution 0.5 above a resting speed) is resolved once per substep."
            .into(),
    ];
    if !unstable.is_empty() {
        notes.push(format!(
            "Unstable, detected by the energy checks and stopped (no row): {}.",
            unstable.join(", ")
        ));
    }
    Sweep {
        id: "fem",
        title: "FEM soft body (house drop): substeps per frame, every material".into(),
        setup: format!(
            "The classic bouncy house (357 vertices, 1404 tets) dropped 0.92 m on a floor, \
             frames of {FRAME} s, {FRAMES} frames. Error: RMS distance of the vertices at \
             t = 1 s (after the impact at 0.43 s) from a reference run with {REFERENCE} \
             substeps per frame. Cost: median time of a whole frame (world step)."
        ),
        knob: "substeps".into(),
        cost_unit: "frame".into(),
        error_name: "RMS vertex error at 1 s (m)".into(),
        rows,
        notes,
    }
}
