//! The plugin's run equals the plain loop's (pliant's `EffectSet::step` on the same rapier
//! scene) bit for bit, frame by frame, over 180 frames.

mod common;

use bevy::math::{Quat, Vec3};
use bevy_pliant::prelude::*;
use bevy_rapier3d::rapier::prelude as rp;
use common::*;

const FRAMES: usize = 180;

fn cloth() -> ClothBuilder {
    // 16 x 16 vertices over 2 x 2 m at y = 1.5, pinned at its four corners: a hammock.
    ClothBuilder::grid(
        Vec3::new(-1.0, 1.5, -1.0),
        Vec3::X * (2.0 / 15.0),
        Vec3::Z * (2.0 / 15.0),
        16,
        16,
    )
    .pin(0)
    .pin(15)
    .pin(240)
    .pin(255)
}

#[test]
fn cloth_with_a_ball_is_bitwise_the_plain_loop() {
    let specs = [
        BodySpec {
            kind: rp::RigidBodyType::Fixed,
            translation: Vec3::new(0.0, -0.5, 0.0),
            rotation: Quat::IDENTITY,
            shape: Shape::Cuboid(Vec3::new(4.0, 0.5, 4.0)),
            density: 1.0,
            friction: 0.5,
        },
        BodySpec {
            kind: rp::RigidBodyType::Dynamic,
            translation: Vec3::new(0.1, 2.0, 0.05),
            rotation: Quat::IDENTITY,
            shape: Shape::Ball(0.3),
            density: 20.0,
            friction: 0.5,
        },
    ];
    let mut app = app();
    let entities = spawn_with(&mut app, |c| {
        let e: Vec<_> = specs.iter().map(|s| s.spawn(c)).collect();
        let cloth = c.spawn(PliantBody::cloth(cloth())).id();
        (e, cloth)
    });
    app.update();
    let (mut plain, handles) = Plain::new(&mut app, &specs);
    // bevy_rapier inserted the bodies in the same order: the same handles.
    for (e, h) in entities.0.iter().zip(&handles) {
        assert_eq!(handle_of(&mut app, *e), *h);
    }
    let cloth_h = plain.effects.insert(cloth().build().unwrap());
    plain.step();

    let ball = handles[1];
    let mut most_contacts = 0;
    let mut min_ball_y = f32::INFINITY;
    for frame in 0..FRAMES {
        if frame > 0 {
            app.update();
            plain.step();
        }
        let body = app.world().get::<PliantBody>(entities.1).unwrap();
        let h = body.cloth_handle().unwrap();
        let fx = effects(&mut app);
        let app_cloth = &fx.effects[h];
        let plain_cloth = &plain.effects[cloth_h];
        assert_eq!(
            bits(app_cloth.positions()),
            bits(plain_cloth.positions()),
            "frame {frame}: cloth positions differ by {}",
            max_diff(app_cloth.positions(), plain_cloth.positions())
        );
        assert_eq!(
            bits(app_cloth.velocities()),
            bits(plain_cloth.velocities()),
            "frame {frame}"
        );
        most_contacts = most_contacts.max(plain_cloth.report().contacts);
        let rb = rapier_bodies(&mut app);
        for h in &handles {
            assert_eq!(
                pose_bits(rb.bodies[*h].position()),
                pose_bits(plain.bodies[*h].position()),
                "frame {frame}: body pose"
            );
            assert_eq!(
                bits(&[rb.bodies[*h].linvel(), rb.bodies[*h].angvel()]),
                bits(&[plain.bodies[*h].linvel(), plain.bodies[*h].angvel()]),
                "frame {frame}: body velocity"
            );
        }
        min_ball_y = min_ball_y.min(plain.bodies[ball].translation().y);
    }
    // The ball landed in the cloth and the cloth held it above the ground (radius 0.3).
    assert!(
        most_contacts > 10,
        "most cloth vertices in contact: {most_contacts}"
    );
    assert!(min_ball_y > 0.35, "lowest ball centre {min_ball_y}");
    let diag = app.world().get::<PliantDiagnostics>(entities.1).unwrap();
    assert_eq!(diag.rapier_steps, 1);
    assert_eq!(diag.dt, DT);
    assert!(diag.diagnostics.health.is_active());
}

#[test]
fn jelly_is_bitwise_the_plain_loop() {
    let top = 0.6;
    let mut specs = vec![BodySpec {
        kind: rp::RigidBodyType::Fixed,
        translation: Vec3::new(0.0, -0.5, 0.0),
        rotation: Quat::IDENTITY,
        shape: Shape::Cuboid(Vec3::new(6.0, 0.5, 6.0)),
        density: 1.0,
        friction: 0.6,
    }];
    for (i, (pos, half, density)) in [
        (Vec3::new(-0.4, top + 0.3, -0.4), 0.18, 600.0),
        (Vec3::new(0.4, top + 0.45, -0.35), 0.15, 900.0),
        (Vec3::new(-0.3, top + 0.6, 0.4), 0.22, 400.0),
    ]
    .into_iter()
    .enumerate()
    {
        specs.push(BodySpec {
            kind: rp::RigidBodyType::Dynamic,
            translation: pos,
            rotation: Quat::from_axis_angle(Vec3::Y, 0.4 * i as f32),
            shape: Shape::Cuboid(Vec3::splat(half)),
            density,
            friction: 0.6,
        });
    }
    specs.push(BodySpec {
        kind: rp::RigidBodyType::Dynamic,
        translation: Vec3::new(0.45, top + 0.4, 0.45),
        rotation: Quat::IDENTITY,
        shape: Shape::Ball(0.06),
        density: 1500.0,
        friction: 0.5,
    });
    let jelly = || {
        let block = TetMesh::cuboid(Vec3::new(0.8, 0.3, 0.8), [8, 3, 8])
            .unwrap()
            .translated(Vec3::new(0.0, 0.3 + 0.01, 0.0));
        let mut params = FemParameters {
            material: Material::from_young_poisson(5.0e4, 0.3)
                .unwrap()
                .with_model(Model::Corotated),
            substeps: 10,
            ..FemParameters::default()
        };
        params.contact.material.restitution = 0.0;
        params.damping = 4.0;
        FemBody::builder(block).density(200.0).parameters(params)
    };
    let mut app = app();
    let (entities, jelly_e) = spawn_with(&mut app, |c| {
        let e: Vec<_> = specs.iter().map(|s| s.spawn(c)).collect();
        (e, c.spawn(PliantBody::fem(jelly())).id())
    });
    app.update();
    let (mut plain, handles) = Plain::new(&mut app, &specs);
    for (e, h) in entities.iter().zip(&handles) {
        assert_eq!(handle_of(&mut app, *e), *h);
    }
    // The equivalent scene's poses are those bevy_rapier computes from the entities'
    // transforms: for the rotated boxes they are not the quaternions given to Transform.
    let rotated = specs[2].rotation;
    let through = specs[2].pose().rotation;
    println!(
        "rotation through GlobalTransform: {:?} -> {:?} (bitwise equal: {})",
        rotated,
        through,
        rotated.to_array().map(f32::to_bits) == through.to_array().map(f32::to_bits)
    );
    let jelly_h = plain.effects.insert(jelly().build().unwrap());
    plain.step();
    let mut most_contacts = 0;
    for frame in 0..FRAMES {
        if frame > 0 {
            app.update();
            plain.step();
        }
        let h = app
            .world()
            .get::<PliantBody>(jelly_e)
            .unwrap()
            .fem_handle()
            .unwrap();
        let fx = effects(&mut app);
        let a = &fx.effects[h];
        let b = &plain.effects[jelly_h];
        assert_eq!(
            bits(a.positions()),
            bits(b.positions()),
            "frame {frame}: jelly positions differ by {}",
            max_diff(a.positions(), b.positions())
        );
        most_contacts = most_contacts.max(b.report().surface_contacts + b.report().contacts);
        let rb = rapier_bodies(&mut app);
        for h in &handles {
            assert_eq!(
                pose_bits(rb.bodies[*h].position()),
                pose_bits(plain.bodies[*h].position()),
                "frame {frame}: body pose"
            );
        }
    }
    // The boxes landed on the jelly: contacts, and the heaviest box rests above the block's
    // top (0.61 m) minus a few centimetres of give.
    assert!(most_contacts > 0);
    let y = plain.bodies[handles[2]].translation().y;
    assert!(
        y > 0.61 + 0.15 - 0.08 && y < 0.61 + 0.15 + 0.02,
        "box 2 at y {y}"
    );
}
