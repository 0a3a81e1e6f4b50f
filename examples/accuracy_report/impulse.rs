//! The impulse-method body over its substep (its time step): a box thrown onto a floor, against
//! a reference with 512 substeps per frame; the error over the whole run, and over the first
//! impact and the flight after it alone.

use pliant::collision::ContactMaterial;
use pliant::mesh::TriMesh;
use pliant::prelude::*;
use pliant::rigid::{ImpulseBody, ImpulseParameters};

use crate::report::{Progress, Row, Sweep};

const FRAMES: usize = 90;
/// Frames up to just before the second impact (0.85 s): the first impact and the flight after.
const FIRST_BOUNCE_FRAMES: usize = 51;

/// Runs the drop with `substeps` per 1/60 s frame; returns the centre of mass per frame and the
/// mean milliseconds per frame spent in the body.
fn run(substeps: u32) -> (Vec<Vector>, f64) {
    let mut w = World::new();
    w.physics.insert(
        RigidBodyBuilder::fixed(),
        ColliderBuilder::cuboid(20.0, 0.5, 20.0)
            .translation(Vector::new(0.0, -0.5, 0.0))
            .restitution(0.5)
            .friction(0.3),
    );
    let params = ImpulseParameters {
        substeps,
        // A fixed resting threshold: the default (3 g dt_sub) changes the model with the
        // substep, and then the late rocking phase does not converge.
        resting_speed: Some(0.1),
        material: ContactMaterial {
            restitution: 0.5,
            friction: 0.3,
            ..Default::default()
        },
        ..ImpulseParameters::classic()
    };
    let h = w.effects.insert(
        ImpulseBody::builder(TriMesh::cuboid(Vector::new(0.3, 0.15, 0.2)).expect("box"))
            .pose(Pose::from_parts(
                Vector::new(0.0, 1.2, 0.0),
                Rotation::IDENTITY,
            ))
            .linvel(Vector::new(1.0, 0.0, 0.0))
            .parameters(params)
            .build()
            .expect("body"),
    );
    let mut path = Vec::with_capacity(FRAMES);
    let mut spent = 0.0;
    for _ in 0..FRAMES {
        w.step();
        spent += w.timings().after_rigid.as_secs_f64();
        path.push(w.effects[h].state().center_of_mass);
    }
    (path, spent * 1e3 / FRAMES as f64)
}

pub fn sweep(progress: &mut Progress) -> Sweep {
    progress.step("impulse body: reference, 512 substeps");
    let (reference, _) = run(512);
    let mut rows = Vec::new();
    for substeps in [1u32, 2, 4, 8, 16, 32, 64] {
        progress.step(&format!("impulse body: {substeps} substeps"));
        // Repeat short runs and keep the fastest, to keep noise out of sub-millisecond costs.
        let mut best = f64::MAX;
        let mut path = Vec::new();
        for _ in 0..5 {
            let (p, ms) = run(substeps);
            best = best.min(ms);
            path = p;
        }
        let error = |frames: usize| {
            path.iter()
                .zip(&reference)
                .take(frames)
                .map(|(a, b)| (*a - *b).length() as f64)
                .fold(0.0, f64::max)
        };
        let knob = format!("{substeps} (dt {:.2} ms)", 1000.0 / 60.0 / substeps as f64);
        rows.push(Row {
            variant: "whole run (1.5 s)".into(),
            knob: knob.clone(),
            ms: best,
            error: error(FRAMES),
            extra: vec![],
        });
        rows.push(Row {
            variant: "first impact and flight (0.85 s)".into(),
            knob,
            ms: best,
            error: error(FIRST_BOUNCE_FRAMES),
            extra: vec![],
        });
    }
    let first = |substeps: u32| {
        rows.iter()
            .find(|r| r.variant.starts_with("first") && r.knob.starts_with(&format!("{substeps} ")))
            .map_or("-".to_string(), |r| format!("{:.1e}", r.error))
    };
    let first_note = format!(
        "Over the first impact and flight the error falls steadily with the substep \
         ({} m at 1, {} m at 8, {} m at 64); over the whole run it does not until 16 \
         substeps: from the second impact on, a tumbling box's contacts amplify small \
         differences and the paths part.",
        first(1),
        first(8),
        first(64)
    );
    Sweep {
        id: "impulse",
        title: "Impulse-method rigid body: substeps per frame".into(),
        setup: "A 0.6 x 0.3 x 0.4 m box thrown at 1 m/s from 1.2 m onto a floor \
                (e = 0.5, mu = 0.3), 90 frames of 1/60 s. Error: the largest distance between \
                its centre of mass and that of a reference run with 512 substeps per frame, \
                over the whole 1.5 s and over the first 0.85 s (the first impact and the flight \
                after it, before the second). Cost: time in the body's stage per frame (best of 5 runs)."
            .into(),
        knob: "substeps".into(),
        cost_unit: "frame".into(),
        error_name: "max com error (m)".into(),
        rows,
        notes: vec![
            first_note,
            "The resting-contact threshold is fixed at 0.1 m/s here. With the default \
             (3 |g| dt_sub, which shrinks with the substep) the model itself changes with the \
             knob, and the box's late rocking phase ends in a different place at every setting."
                .into(),
        ],
    }
}
