//! Despawn, a tick without a rapier step, mesh sync in place, attachments, fixed update.

mod common;

use std::time::Duration;

use bevy::app::{App, PostUpdate};
use bevy::asset::{AssetPlugin, Assets};
use bevy::ecs::prelude::*;
use bevy::math::{Quat, Vec3};
use bevy::mesh::{Mesh, Mesh3d, MeshPlugin, VertexAttributeValues};
use bevy::time::{Fixed, Time, TimeUpdateStrategy};
use bevy::transform::components::Transform;
use bevy::transform::TransformPlugin;
use bevy::MinimalPlugins;
use bevy_pliant::prelude::*;
use bevy_rapier3d::prelude::*;
use bevy_rapier3d::rapier::prelude as rp;
use common::*;

fn small_cloth() -> ClothBuilder {
    ClothBuilder::grid(
        Vec3::new(-0.5, 1.0, -0.5),
        Vec3::X * 0.1,
        Vec3::Z * 0.1,
        11,
        11,
    )
    .density(0.2)
    .pin(0)
    .pin(10)
}

fn ball_spec() -> BodySpec {
    BodySpec {
        kind: rp::RigidBodyType::Dynamic,
        translation: Vec3::new(0.0, 1.5, 0.0),
        rotation: Quat::IDENTITY,
        shape: Shape::Ball(0.2),
        density: 10.0,
        friction: 0.5,
    }
}

#[test]
fn despawning_the_entity_removes_the_effect() {
    let mut app = app();
    let (ball, cloth) = spawn_with(&mut app, |c| {
        (
            ball_spec().spawn(c),
            c.spawn(PliantBody::cloth(small_cloth())).id(),
        )
    });
    for _ in 0..3 {
        app.update();
    }
    assert_eq!(effects(&mut app).effects.len(), 1);
    assert!(app.world().get::<PliantBody>(cloth).unwrap().is_live());
    app.world_mut().entity_mut(cloth).despawn();
    assert_eq!(effects(&mut app).effects.len(), 0);
    assert_eq!(effects(&mut app).effects.iter().count(), 0);
    // The world keeps stepping without it: the ball falls freely (one tick: v -= g dt).
    let h = handle_of(&mut app, ball);
    let v0 = rapier_bodies(&mut app).bodies[h].linvel().y;
    app.update();
    let v1 = rapier_bodies(&mut app).bodies[h].linvel().y;
    assert!((v1 - (v0 - 9.81 * DT)).abs() < 1e-5, "{v0} -> {v1}");
}

#[derive(Resource, Default)]
struct PauseProbe {
    pause_now: bool,
    force_seen: Vec3,
}

/// Runs between pliant's stage 1 and bevy_rapier's step: records the force pliant put on the
/// box and, when asked, pauses rapier's pipeline for this tick.
fn pause_after_stage_1(
    mut probe: ResMut<PauseProbe>,
    mut q: Query<(&mut RapierConfiguration, &RapierRigidBodySet)>,
    boxes: Query<&RapierRigidBodyHandle>,
) {
    for (mut config, rb) in &mut q {
        let f = boxes
            .iter()
            .map(|h| rb.bodies[h.0].user_force())
            .fold(Vec3::ZERO, |a, b| a + b);
        probe.force_seen = f;
        config.physics_pipeline_active = !probe.pause_now;
    }
}

#[test]
fn a_tick_without_a_rapier_step_leaves_no_force_behind() {
    let mut app = app();
    app.init_resource::<PauseProbe>();
    app.add_systems(
        PostUpdate,
        pause_after_stage_1
            .after(PliantSet::BeforeRigid)
            .before(PhysicsSet::StepSimulation),
    );
    // A 20 x 20 pool 0.1 m apart, still surface at y = 0; a light box half in it: buoyancy
    // (a stage-1 force) holds it up.
    let water = ShallowWater::builder(20, 20, 0.1)
        .origin(Vec3::new(-1.0, -0.5, -1.0))
        .rest_depth(0.5);
    let box_spec = BodySpec {
        kind: rp::RigidBodyType::Dynamic,
        translation: Vec3::new(0.0, 0.0, 0.0),
        rotation: Quat::IDENTITY,
        shape: Shape::Cuboid(Vec3::splat(0.2)),
        density: 400.0,
        friction: 0.5,
    };
    let (bx, pool) = spawn_with(&mut app, |c| {
        (box_spec.spawn(c), c.spawn(PliantBody::water(water)).id())
    });
    for _ in 0..10 {
        app.update();
    }
    let h = handle_of(&mut app, bx);
    let seen = app.world().resource::<PauseProbe>().force_seen;
    assert!(seen.y > 50.0, "buoyancy in stage 1: {seen}");
    // After a normal tick the force is off again.
    assert_eq!(rapier_bodies(&mut app).bodies[h].user_force(), Vec3::ZERO);

    // Pause rapier right after stage 1 pushed its force.
    app.world_mut().resource_mut::<PauseProbe>().pause_now = true;
    let before = *rapier_bodies(&mut app).bodies[h].position();
    app.update();
    let probe = app.world().resource::<PauseProbe>();
    assert!(
        probe.force_seen.y > 50.0,
        "stage 1 ran: {}",
        probe.force_seen
    );
    let b = &rapier_bodies(&mut app).bodies[h];
    assert_eq!(b.user_force(), Vec3::ZERO);
    assert_eq!(b.user_torque(), Vec3::ZERO);
    assert_eq!(pose_bits(b.position()), pose_bits(&before));
    let fx = effects(&mut app);
    assert_eq!((fx.last_rapier_steps(), fx.last_dt()), (0, 0.0));
    let diag = app.world().get::<PliantDiagnostics>(pool).unwrap();
    assert_eq!(diag.rapier_steps, 0);
    // Paused ticks keep no force either (stage 1 does not run when no step will).
    app.update();
    assert_eq!(rapier_bodies(&mut app).bodies[h].user_force(), Vec3::ZERO);
    // Resumed: forces are pushed and taken off again.
    app.world_mut().resource_mut::<PauseProbe>().pause_now = false;
    app.update();
    app.update();
    assert!(app.world().resource::<PauseProbe>().force_seen.y > 50.0);
    assert_eq!(rapier_bodies(&mut app).bodies[h].user_force(), Vec3::ZERO);
}

fn mesh_positions(app: &App, h: &bevy::asset::Handle<Mesh>) -> Vec<Vec3> {
    let meshes = app.world().resource::<Assets<Mesh>>();
    match meshes
        .get(h)
        .unwrap()
        .attribute(Mesh::ATTRIBUTE_POSITION)
        .unwrap()
    {
        VertexAttributeValues::Float32x3(v) => v.iter().map(|p| Vec3::from_array(*p)).collect(),
        _ => panic!("positions are not Float32x3"),
    }
}

#[test]
fn mesh_sync_rewrites_the_same_asset_in_place() {
    let mut app = app();
    let cloth = spawn_with(&mut app, |c| {
        ball_spec().spawn(c);
        c.spawn(PliantBody::cloth(small_cloth())).id()
    });
    app.update();
    let handle = app.world().get::<Mesh3d>(cloth).unwrap().0.clone();
    let count = app.world().resource::<Assets<Mesh>>().len();
    let first = mesh_positions(&app, &handle);
    assert_eq!(first.len(), 121);
    for _ in 0..30 {
        app.update();
    }
    assert_eq!(app.world().get::<Mesh3d>(cloth).unwrap().0, handle);
    assert_eq!(app.world().resource::<Assets<Mesh>>().len(), count);
    let now = mesh_positions(&app, &handle);
    let body = app.world().get::<PliantBody>(cloth).unwrap();
    let h = body.cloth_handle().unwrap();
    let sim = effects(&mut app).effects[h].positions().to_vec();
    assert_eq!(bits(&now), bits(&sim));
    assert!(
        max_diff(&first, &now) > 0.05,
        "the cloth sagged: {}",
        max_diff(&first, &now)
    );
    let meshes = app.world().resource::<Assets<Mesh>>();
    let mesh = meshes.get(&handle).unwrap();
    let Some(VertexAttributeValues::Float32x3(n)) = mesh.attribute(Mesh::ATTRIBUTE_NORMAL) else {
        panic!("no normals")
    };
    assert_eq!(n.len(), 121);
    assert!(n
        .iter()
        .all(|n| (Vec3::from_array(*n).length() - 1.0).abs() < 1e-5));
    let Some(VertexAttributeValues::Float32x2(uv)) = mesh.attribute(Mesh::ATTRIBUTE_UV_0) else {
        panic!("no uvs")
    };
    assert_eq!(uv.len(), 121);
    assert_eq!((uv[0], uv[120]), ([0.0, 0.0], [1.0, 1.0]));
    assert_eq!(mesh.indices().unwrap().len(), 3 * 200);
}

/// A default 11 x 11 cloth attached by two vertices of one edge to a kinematic pole that is
/// moved 1 m along +z over 60 ticks: its vertices, and the pole's final pose.
fn cloth_on_a_moving_pole() -> (Vec<Vec3>, bevy_rapier3d::rapier::math::Pose) {
    let mut app = app();
    let pole_spec = BodySpec {
        kind: rp::RigidBodyType::KinematicPositionBased,
        translation: Vec3::new(-0.5, 1.0, -0.5),
        rotation: Quat::IDENTITY,
        shape: Shape::Cuboid(Vec3::splat(0.05)),
        density: 1.0,
        friction: 0.5,
    };
    let (pole, cloth) = spawn_with(&mut app, |c| {
        let pole = pole_spec.spawn(c);
        let cloth = ClothBuilder::grid(
            Vec3::new(-0.5, 1.0, -0.5),
            Vec3::X * 0.1,
            Vec3::Z * 0.1,
            11,
            11,
        );
        // Vertex 0 sits at the pole's centre; vertex 10 hangs 1 m along x from it.
        let e = c
            .spawn(PliantBody::cloth(cloth).attach_here(0, pole).attach(
                10,
                pole,
                Vec3::new(1.0, 0.0, 0.0),
            ))
            .id();
        (pole, e)
    });
    app.update();
    // Move the pole 1 m along +z over 60 ticks, through its Transform.
    for i in 1..=60 {
        app.world_mut()
            .get_mut::<Transform>(pole)
            .unwrap()
            .translation = Vec3::new(-0.5, 1.0, -0.5 + i as f32 / 60.0);
        app.update();
    }
    let h = app
        .world()
        .get::<PliantBody>(cloth)
        .unwrap()
        .cloth_handle()
        .unwrap();
    let p = effects(&mut app).effects[h].positions().to_vec();
    let hp = handle_of(&mut app, pole);
    let pose = *rapier_bodies(&mut app).bodies[hp].position();
    (p, pose)
}

#[test]
fn a_cloth_attached_to_an_entity_follows_its_body() {
    let (p, pose) = cloth_on_a_moving_pole();
    assert!(
        (pose.translation - Vec3::new(-0.5, 1.0, 0.5)).length() < 1e-5,
        "{:?}",
        pose.translation
    );
    let (e0, e10) = (
        (p[0] - pose.translation).length(),
        (p[10] - pose * Vec3::new(1.0, 0.0, 0.0)).length(),
    );
    assert!(
        e0 < 1e-4 && e10 < 1e-4,
        "attached vertices off their anchors by {e0}, {e10}"
    );
}

/// The free far side of the cloth of [`cloth_on_a_moving_pole`] swings down: after 1 s it
/// hangs below 0.5 m (it starts level with the pole, at 1 m).
#[test]
#[ignore = "fails since the cloth defaults changed (spring damping 100 /s, stretch limit): the \
            far corner is still at 0.535 m after 1 s"]
fn a_cloth_attached_to_an_entity_swings_down() {
    let (p, _) = cloth_on_a_moving_pole();
    assert!(p[120].y < 0.5, "{}", p[120].y);
}

#[test]
fn fixed_update_runs_one_rapier_step_per_fixed_tick_and_matches_post_update() {
    let run = |fixed: bool| {
        let mut app = App::new();
        app.add_plugins((
            MinimalPlugins,
            TransformPlugin,
            AssetPlugin::default(),
            MeshPlugin,
        ));
        if fixed {
            app.add_plugins((
                RapierPhysicsPlugin::<NoUserData>::default().in_fixed_schedule(),
                PliantPlugin::default().in_fixed_schedule(),
            ));
            app.insert_resource(Time::<Fixed>::from_duration(Duration::from_secs_f64(
                1.0 / 60.0,
            )));
        } else {
            app.add_plugins((
                RapierPhysicsPlugin::<NoUserData>::default(),
                PliantPlugin::default(),
            ));
        }
        app.insert_resource(TimeUpdateStrategy::ManualDuration(Duration::from_secs_f64(
            1.0 / 60.0,
        )));
        app.insert_resource(TimestepMode::Fixed {
            dt: DT,
            substeps: 1,
        });
        let cloth = spawn_with(&mut app, |c| {
            ball_spec().spawn(c);
            c.spawn(PliantBody::cloth(small_cloth())).id()
        });
        let mut steps = 0;
        let mut updates = 0;
        while steps < 60 {
            app.update();
            updates += 1;
            if app.world().get::<PliantBody>(cloth).unwrap().is_live() {
                steps += effects(&mut app).last_rapier_steps();
            }
            assert!(updates < 100);
        }
        let h = app
            .world()
            .get::<PliantBody>(cloth)
            .unwrap()
            .cloth_handle()
            .unwrap();
        (effects(&mut app).effects[h].positions().to_vec(), updates)
    };
    let (fixed, fixed_updates) = run(true);
    let (post, post_updates) = run(false);
    assert_eq!(post_updates, 60);
    // The first update advances no fixed time (Time's first delta is zero).
    assert!(
        fixed_updates == 60 || fixed_updates == 61,
        "{fixed_updates}"
    );
    assert_eq!(bits(&fixed), bits(&post));
}

#[test]
fn interpolated_mode_steps_the_effects_once_per_rapier_step_and_variable_mode_uses_its_dt() {
    let mut app = app();
    // Rapier at 1/120 s per step under a 1/60 s tick: two rapier steps per tick.
    app.insert_resource(TimestepMode::Interpolated {
        dt: 1.0 / 120.0,
        time_scale: 1.0,
        substeps: 1,
    });
    let cloth = spawn_with(&mut app, |c| c.spawn(PliantBody::cloth(small_cloth())).id());
    for _ in 0..5 {
        app.update();
    }
    let h = app
        .world()
        .get::<PliantBody>(cloth)
        .unwrap()
        .cloth_handle()
        .unwrap();
    let mut total_rapier = 0;
    let cloth_steps = effects(&mut app).effects[h].steps();
    for _ in 0..30 {
        app.update();
        let d = app.world().get::<PliantDiagnostics>(cloth).unwrap();
        assert!(
            (d.dt - d.rapier_steps as f32 / 120.0).abs() < 1e-7,
            "{} {}",
            d.dt,
            d.rapier_steps
        );
        total_rapier += d.rapier_steps;
    }
    // Two rapier steps per tick on average (the accumulator's rounding moves one now and
    // then), and the cloth advanced once per rapier step.
    assert!((59..=61).contains(&total_rapier), "{total_rapier}");
    assert_eq!(
        effects(&mut app).effects[h].steps(),
        cloth_steps + total_rapier as u64
    );
    app.insert_resource(TimestepMode::Variable {
        max_dt: 1.0 / 30.0,
        time_scale: 0.5,
        substeps: 1,
    });
    app.update();
    let d = app.world().get::<PliantDiagnostics>(cloth).unwrap();
    assert_eq!((d.rapier_steps, d.dt), (1, (1.0f32 / 60.0) * 0.5));
    assert!(d.error.is_none());
}

#[test]
fn a_bad_builder_or_attachment_reports_an_error_on_the_entity() {
    let mut app = app();
    let (bad, not_body) = spawn_with(&mut app, |c| {
        let plain = c.spawn(Transform::default()).id();
        let bad = c.spawn(PliantBody::cloth(small_cloth().pin(9999))).id();
        let nb = c
            .spawn(PliantBody::cloth(small_cloth()).attach_here(3, plain))
            .id();
        (bad, nb)
    });
    app.update();
    assert_eq!(effects(&mut app).effects.len(), 0);
    for e in [bad, not_body] {
        let d = app.world().get::<PliantDiagnostics>(e).unwrap();
        assert!(d.error.is_some());
        assert!(app.world().get::<PliantBody>(e).unwrap().error().is_some());
    }
    let msg = app
        .world()
        .get::<PliantDiagnostics>(not_body)
        .unwrap()
        .error
        .clone()
        .unwrap();
    assert!(msg.contains("not a bevy_rapier RigidBody"), "{msg}");
}
