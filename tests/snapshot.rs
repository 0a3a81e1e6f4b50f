//! Snapshots: the `rapier_game` scene (a ramp, a stack of boxes, a ball, a banner pinned to two
//! posts, a jelly and a pool, built as `examples/rapier_game.rs` builds it, here in a
//! `pliant::World`) is run 120 frames, snapshotted, run 120 more and recorded; the snapshot is
//! restored and run 120 frames: every vertex, water height and body pose must be bitwise equal.
//! In memory (`World::clone`) and through bytes (`World::save`, postcard, `World::load`).

use std::time::Instant;

use pliant::cloth::{ClothBuilder, ClothParameters};
use pliant::fem::{FemBody, FemParameters, Material, TetMesh};
use pliant::prelude::*;
use pliant::water::ShallowWater;
use pliant::world::{Effect, EffectClone, EffectRegistry, SavedEffect};
use pliant::PliantError;

const PIT_X: Real = -1.0;
const BALL_RADIUS: Real = 0.3;

fn fixed(world: &mut World, pose: Pose, collider: ColliderBuilder) {
    world
        .physics
        .insert(RigidBodyBuilder::fixed().pose(pose), collider);
}

/// The scene of `examples/rapier_game.rs`.
fn rapier_game() -> World {
    let mut world = World::new();
    fixed(
        &mut world,
        Pose::from_translation(Vector::new(PIT_X - 6.0, -0.5, 0.0)),
        ColliderBuilder::cuboid(6.0, 0.5, 4.0).friction(0.8),
    );
    let (pit_len, pit_half_z) = (4.0, 2.0);
    let pit_cx = PIT_X + pit_len / 2.0;
    fixed(
        &mut world,
        Pose::from_translation(Vector::new(pit_cx, -1.1, 0.0)),
        ColliderBuilder::cuboid(pit_len / 2.0 + 0.1, 0.1, pit_half_z + 0.1),
    );
    fixed(
        &mut world,
        Pose::from_translation(Vector::new(PIT_X + pit_len + 0.1, -0.5, 0.0)),
        ColliderBuilder::cuboid(0.1, 0.5, pit_half_z + 0.2),
    );
    for z in [-1.0, 1.0] {
        fixed(
            &mut world,
            Pose::from_translation(Vector::new(pit_cx, -0.5, z * (pit_half_z + 0.1))),
            ColliderBuilder::cuboid(pit_len / 2.0 + 0.2, 0.5, 0.1),
        );
    }
    let (top, end) = (Vector::new(-9.0, 3.0, 0.0), Vector::new(-5.5, 1.4, 0.0));
    let along = end - top;
    let angle = along.y.atan2(along.x);
    fixed(
        &mut world,
        Pose::from_parts(
            (top + end) * 0.5 - Vector::new(-angle.sin(), angle.cos(), 0.0) * 0.1,
            Rotation::from_axis_angle(Vector::Z, angle),
        ),
        ColliderBuilder::cuboid(along.length() / 2.0, 0.1, 0.7).friction(0.9),
    );
    for (row, n) in [(0, 3), (1, 2), (2, 1)] {
        for i in 0..n {
            let x = -7.0 + (i as Real - (n - 1) as Real / 2.0) * 0.42;
            let y = 0.2 + row as Real * 0.4;
            world.physics.insert(
                RigidBodyBuilder::dynamic().translation(Vector::new(x, y, 2.0)),
                ColliderBuilder::cuboid(0.2, 0.2, 0.2).density(300.0),
            );
        }
    }
    world.physics.insert(
        RigidBodyBuilder::dynamic()
            .translation(top + Vector::new(0.3, BALL_RADIUS + 0.15, 0.0))
            .ccd_enabled(true),
        ColliderBuilder::ball(BALL_RADIUS)
            .density(450.0)
            .friction(0.8)
            .restitution(0.2),
    );
    let banner_x = -5.0;
    let post_top = 2.1;
    for z in [-0.9, 0.9] {
        fixed(
            &mut world,
            Pose::from_translation(Vector::new(banner_x, post_top / 2.0, z)),
            ColliderBuilder::cylinder(post_top / 2.0, 0.05),
        );
    }
    let (nu, nv) = (18u32, 13u32);
    let (width, height) = (1.7, 1.2);
    let banner = ClothBuilder::grid(
        Vector::new(banner_x, post_top, -width / 2.0),
        Vector::new(0.0, 0.0, width / (nu - 1) as Real),
        Vector::new(0.0, -height / (nv - 1) as Real, 0.0),
        nu,
        nv,
    )
    .total_mass(0.6)
    .pin(0)
    .pin(nu - 1)
    .parameters(ClothParameters {
        stiffness: 600.0,
        ..ClothParameters::default()
    })
    .build()
    .unwrap();
    world.effects.insert(banner);
    let jelly = TetMesh::cuboid(Vector::new(0.7, 0.3, 0.6), [7, 3, 6])
        .unwrap()
        .translated(Vector::new(-4.1, 0.31, 0.0));
    let mut fem = FemParameters {
        material: Material::from_young_poisson(3.0e4, 0.3).unwrap(),
        substeps: 10,
        ..FemParameters::default()
    };
    fem.damping = 3.0;
    fem.surface.co_integrate = false;
    world.effects.insert(
        FemBody::builder(jelly)
            .density(250.0)
            .parameters(fem)
            .build()
            .unwrap(),
    );
    world.effects.insert(
        ShallowWater::builder(40, 40, pit_len / 40.0)
            .origin(Vector::new(PIT_X, -1.0, -pit_half_z))
            .rest_depth(0.8)
            .build()
            .unwrap(),
    );
    world
}

/// Every number that says where things are: each effect's vertices (the water's heights) and
/// each body's pose, as bits.
fn record(world: &World) -> Vec<u64> {
    let mut out = record_effects(&world.effects);
    for (_, b) in world.physics.bodies.iter() {
        push_v(b.translation(), &mut out);
        let q = *b.rotation();
        out.extend([q.x, q.y, q.z, q.w].map(|a| a.to_bits() as u64));
        push_v(b.linvel(), &mut out);
    }
    out
}

fn push_v(v: Vector, out: &mut Vec<u64>) {
    out.extend([v.x, v.y, v.z].map(|a| a.to_bits() as u64));
}

/// Each effect's vertices (the water's heights), as bits.
fn record_effects(effects: &EffectSet) -> Vec<u64> {
    let mut out = Vec::new();
    for (_, e) in effects.iter() {
        let any: &dyn std::any::Any = e;
        if let Some(c) = any.downcast_ref::<pliant::cloth::Cloth>() {
            c.positions().iter().for_each(|&p| push_v(p, &mut out));
        } else if let Some(f) = any.downcast_ref::<FemBody>() {
            f.positions().iter().for_each(|&p| push_v(p, &mut out));
        } else if let Some(w) = any.downcast_ref::<ShallowWater>() {
            out.extend(w.heights().iter().map(|h| h.to_bits()));
        } else {
            panic!("unexpected effect {}", e.name());
        }
    }
    out
}

fn run(world: &mut World, frames: usize) -> Vec<Vec<u64>> {
    (0..frames)
        .map(|_| {
            world.step();
            record(world)
        })
        .collect()
}

fn first_difference(a: &[Vec<u64>], b: &[Vec<u64>]) -> Option<(usize, usize)> {
    for (f, (x, y)) in a.iter().zip(b).enumerate() {
        assert_eq!(x.len(), y.len(), "frame {f}: record lengths differ");
        if let Some(i) = x.iter().zip(y).position(|(p, q)| p != q) {
            return Some((f, i));
        }
    }
    None
}

#[test]
fn a_restored_rapier_game_replays_bitwise() {
    let mut world = rapier_game();
    run(&mut world, 120);

    let t = Instant::now();
    let in_memory = world.clone();
    let clone_time = t.elapsed();

    let t = Instant::now();
    let bytes = postcard::to_allocvec(&world.save().unwrap()).unwrap();
    let save_time = t.elapsed();

    let reference = run(&mut world, 120);

    let mut restored = in_memory;
    let replay = run(&mut restored, 120);

    let t = Instant::now();
    let saved = postcard::from_bytes(&bytes).unwrap();
    let mut loaded = World::load(saved, &EffectRegistry::new()).unwrap();
    let load_time = t.elapsed();
    let replay_bytes = run(&mut loaded, 120);

    println!(
        "rapier_game after 120 frames: {} effects, {} bodies; snapshot in memory {:.2} ms, \
         as bytes {} B ({:.1} kB) saved in {:.2} ms, loaded in {:.2} ms; {} numbers compared per frame",
        world.effects.len(),
        world.physics.bodies.len(),
        clone_time.as_secs_f64() * 1e3,
        bytes.len(),
        bytes.len() as f64 / 1024.0,
        save_time.as_secs_f64() * 1e3,
        load_time.as_secs_f64() * 1e3,
        reference[0].len(),
    );
    assert_eq!(
        first_difference(&reference, &replay),
        None,
        "in-memory restore differs (frame, index)"
    );
    assert_eq!(
        first_difference(&reference, &replay_bytes),
        None,
        "byte round-trip restore differs (frame, index)"
    );
    // The scene moved in those frames (a replay of a still scene proves nothing).
    assert_ne!(reference[0], reference[119]);
}

/// A user effect that cannot be copied (a `Mutex` is not `Clone`): it counts its frames.
struct Opaque(std::sync::Mutex<u32>);

impl EffectClone for Opaque {
    fn clone_effect(&self) -> Option<Box<dyn Effect>> {
        None
    }
}

impl Effect for Opaque {
    fn name(&self) -> &'static str {
        "Opaque"
    }

    fn after_rigid(&mut self, _: &mut StepContext<'_>) {
        *self.0.get_mut().unwrap() += 1;
    }
}

#[test]
fn an_effect_set_snapshots_alone_and_names_what_cannot_be_copied() {
    let mut world = rapier_game();
    run(&mut world, 60);
    let before = record_effects(&world.effects);
    let copy = world.effects.clone();
    let bytes = postcard::to_allocvec(&world.effects.save().unwrap()).unwrap();
    let loaded = EffectSet::load(
        postcard::from_bytes(&bytes).unwrap(),
        &EffectRegistry::new(),
    )
    .unwrap();
    println!(
        "effect set alone (banner, jelly, pool) after 60 frames: {} B as postcard bytes",
        bytes.len()
    );
    assert_eq!(record_effects(&copy), before);
    assert_eq!(record_effects(&loaded), before);

    world.effects.insert(Opaque(std::sync::Mutex::new(0)));
    match world.effects.try_clone() {
        Err(PliantError::NotSnapshottable { effect, .. }) => assert_eq!(effect, "Opaque"),
        other => panic!("expected NotSnapshottable, got {:?}", other.err()),
    }
    match world.effects.save() {
        Err(PliantError::NotSnapshottable { effect, .. }) => assert_eq!(effect, "Opaque"),
        other => panic!("expected NotSnapshottable, got {:?}", other.err()),
    }
    // A user tag with no loader is a typed error too.
    let mut user = EffectSet::new();
    user.insert(Tagged);
    let saved = user.save().unwrap();
    assert!(matches!(
        EffectSet::load(saved, &EffectRegistry::new()),
        Err(PliantError::Snapshot { .. })
    ));
}

#[derive(Clone)]
struct Tagged;

impl Effect for Tagged {
    fn to_saved(&self) -> Option<SavedEffect> {
        Some(SavedEffect::User {
            tag: "tagged".into(),
            bytes: Vec::new(),
        })
    }
}
