//! Bad values at run time: parameters set between steps are validated before use by every
//! effect (it stops with the reason, and nothing non-finite reaches rapier), a frame whose
//! Courant rule asks for too many wave steps stops the water, and absurd ledger displacements
//! are refused.

use pliant::cloth::ClothBuilder;
use pliant::fem::{FemBody, TetMesh};
use pliant::mesh::TriMesh;
use pliant::prelude::*;
use pliant::rigid::{ImpulseBody, ShapeMatchBody};
use pliant::water::ShallowWater;

fn cube() -> TriMesh {
    TriMesh::cuboid(Vector::splat(0.5)).unwrap()
}

fn tet_cube() -> TetMesh {
    TetMesh::cuboid(Vector::splat(0.5), [1, 1, 1]).unwrap()
}

fn ground(w: &mut World) {
    w.physics.insert(
        RigidBodyBuilder::fixed(),
        ColliderBuilder::cuboid(50.0, 0.5, 50.0).translation(Vector::new(0.0, -0.5, 0.0)),
    );
}

fn stopped_reason(name: &str, h: &Health) -> String {
    match h {
        Health::Stopped { reason, step } => {
            println!("{name}: stopped at step {step}: {reason}");
            reason.clone()
        }
        Health::Active => panic!("{name}: still active"),
    }
}

/// A count set to `u32::MAX` between steps stops the effect at its next step (the frame
/// finishes), for every effect; a water frame whose Courant rule asks for more than
/// `MAX_WAVE_STEPS` wave steps stops the water with the reason.
#[test]
fn uncapped_counts_set_between_steps_stop_the_effect() {
    let mut w = World::new();
    ground(&mut w);
    let at = |x: Real| Pose::from_translation(Vector::new(x, 1.0, 0.0));
    let imp = w
        .effects
        .insert(ImpulseBody::builder(cube()).pose(at(0.0)).build().unwrap());
    let sm = w.effects.insert(
        ShapeMatchBody::builder(cube())
            .pose(at(2.0))
            .build()
            .unwrap(),
    );
    let fem = w
        .effects
        .insert(FemBody::builder(tet_cube()).pose(at(4.0)).build().unwrap());
    let cloth = w.effects.insert(
        ClothBuilder::grid(
            Vector::new(6.0, 1.0, 0.0),
            Vector::X * 0.1,
            Vector::Z * 0.1,
            5,
            5,
        )
        .build()
        .unwrap(),
    );
    let water = w.effects.insert(
        ShallowWater::builder(20, 20, 0.1)
            .origin(Vector::new(-10.0, -1.0, -10.0))
            .build()
            .unwrap(),
    );
    for _ in 0..3 {
        w.step();
    }
    w.effects[imp].params.substeps = u32::MAX;
    w.effects[sm].params.contact_iterations = u32::MAX;
    w.effects[fem].params.max_substeps = u32::MAX;
    w.effects[cloth].params.substeps = u32::MAX;
    w.effects[water].params.wave_speed = 1.0e30;
    w.step();
    for (name, h) in [
        ("ImpulseBody", w.effects[imp].health().clone()),
        ("ShapeMatchBody", w.effects[sm].health().clone()),
        ("FemBody", w.effects[fem].health().clone()),
        ("Cloth", w.effects[cloth].health().clone()),
        ("ShallowWater", w.effects[water].health().clone()),
    ] {
        let reason = stopped_reason(name, &h);
        assert!(reason.starts_with("bad parameters:"), "{name}: {reason}");
    }
    assert!(stopped_reason("water", w.effects[water].health()).contains("MAX_WAVE_STEPS"));
}

/// `NaN` (or an out-of-range value) set on any effect's parameters between steps stops it
/// before use, and nothing non-finite reaches rapier: the bodies resting on the effects stay
/// finite.
#[test]
fn non_finite_parameters_set_between_steps_stop_every_effect() {
    let mut w = World::new();
    ground(&mut w);
    let fem = w.effects.insert(
        FemBody::builder(tet_cube())
            .pose(Pose::from_translation(Vector::new(0.0, 0.5, 0.0)))
            .density(500.0)
            .build()
            .unwrap(),
    );
    let cloth = w.effects.insert(
        ClothBuilder::grid(
            Vector::new(3.0, 1.0, -0.5),
            Vector::X * 0.1,
            Vector::Z * 0.1,
            11,
            11,
        )
        .pin(0)
        .pin(10)
        .build()
        .unwrap(),
    );
    let water = w.effects.insert(
        ShallowWater::builder(40, 40, 0.1)
            .origin(Vector::new(-8.0, -1.0, -2.0))
            .build()
            .unwrap(),
    );
    let boxes: Vec<RigidBodyHandle> = [
        Vector::new(0.0, 1.3, 0.0),
        Vector::new(3.5, 1.3, 0.0),
        Vector::new(-6.0, 0.0, 0.0),
    ]
    .into_iter()
    .map(|p| {
        w.physics
            .insert(
                RigidBodyBuilder::dynamic().translation(p),
                ColliderBuilder::cuboid(0.2, 0.2, 0.2).density(300.0),
            )
            .0
    })
    .collect();
    for _ in 0..20 {
        w.step();
    }
    w.effects[fem].params.damping = Real::NAN;
    w.effects[cloth].params.contact.material.friction = Real::NAN;
    w.effects[water].params.drag.vertical = Real::INFINITY;
    for _ in 0..5 {
        w.step();
    }
    for (name, h) in [
        ("FemBody", w.effects[fem].health().clone()),
        ("Cloth", w.effects[cloth].health().clone()),
        ("ShallowWater", w.effects[water].health().clone()),
    ] {
        let reason = stopped_reason(name, &h);
        assert!(reason.starts_with("bad parameters:"), "{name}: {reason}");
        assert_eq!(
            match h {
                Health::Stopped { step, .. } => step,
                Health::Active => unreachable!(),
            },
            20,
            "{name} stopped at its first step with the bad value"
        );
    }
    for b in boxes {
        let body = &w.physics.bodies[b];
        let (p, v) = (body.translation(), body.linvel());
        println!("box {b:?}: at {p:?}, {v:?} m/s");
        assert!(p.is_finite() && v.is_finite());
    }
}

/// An effect that displaces a body by 1000 km in one frame, and by 1 cm.
#[derive(Clone)]
struct Teleport(RigidBodyHandle);

impl pliant::world::Effect for Teleport {
    fn after_rigid(&mut self, ctx: &mut pliant::world::StepContext<'_>) {
        ctx.displace_body(self.0, Vector::new(1.0e6, 0.0, 0.0), Vector::ZERO);
        ctx.displace_body(self.0, Vector::new(0.0, 0.0, 0.01), Vector::ZERO);
    }
}

/// A ledger displacement farther than `MAX_VELOCITY_CHANGE dt` is refused and counted like an
/// absurd impulse; a sane one is applied.
#[test]
fn absurd_ledger_displacements_are_refused() {
    let mut w = World::new();
    w.physics.gravity = Vector::ZERO;
    let (b, _) = w.physics.insert(
        RigidBodyBuilder::dynamic(),
        ColliderBuilder::ball(0.5).mass(2.0),
    );
    w.effects.insert(Teleport(b));
    w.step();
    let p = w.physics.bodies[b].translation();
    let rejected = w.timings().effects[0].rejected;
    println!("after one frame: {p:?}, rejected {rejected}");
    assert_eq!(rejected, 1);
    assert!((p - Vector::new(0.0, 0.0, 0.01)).length() < 1e-6, "{p:?}");
}
