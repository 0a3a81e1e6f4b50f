//! Sleeping effects (issue 14, item 2): effects whose motion stays below their
//! [`Sleep`](pliant::world::Sleep) threshold fall asleep with the rapier bodies resting on them,
//! cost one broad-phase query per frame while asleep, and wake when a rapier body comes, a pin
//! body moves, a parameter changes or on `wake()`. Run in release:
//! `cargo test --release --test sleeping -- --nocapture`.

use pliant::cloth::{ClothBuilder, ClothParameters};
use pliant::fem::{FemBody, FemParameters, Material, TetMesh};
use pliant::prelude::*;
use pliant::world::Sleep;

/// The `jelly` example's scene (examples/jelly.rs): a 1.6 x 0.6 x 1.6 m block of 1152 tets on a
/// fixed floor, three boxes and a ball dropped on it. Returns the world, the block and the
/// bodies with their half sizes.
fn jelly(sleep: Sleep) -> (World, EffectHandle<FemBody>, Vec<(RigidBodyHandle, Real)>) {
    let mut world = World::new();
    world.physics.insert(
        RigidBodyBuilder::fixed().translation(Vector::new(0.0, -0.5, 0.0)),
        ColliderBuilder::cuboid(6.0, 0.5, 6.0).friction(0.6),
    );
    let top = 0.6;
    let block = TetMesh::cuboid(Vector::new(0.8, 0.3, 0.8), [8, 3, 8])
        .unwrap()
        .translated(Vector::new(0.0, 0.31, 0.0));
    let mut params = FemParameters {
        material: Material::from_young_poisson(5.0e4, 0.3).unwrap(),
        substeps: 10,
        sleep,
        ..FemParameters::default()
    };
    params.contact.material.restitution = 0.0;
    params.damping = 4.0;
    let jelly = world.effects.insert(
        FemBody::builder(block)
            .density(200.0)
            .parameters(params)
            .build()
            .unwrap(),
    );
    let mut bodies = Vec::new();
    for (i, (pos, half, density)) in [
        (Vector::new(-0.4, top + 0.3, -0.4), 0.18, 600.0),
        (Vector::new(0.4, top + 0.45, -0.35), 0.15, 900.0),
        (Vector::new(-0.3, top + 0.6, 0.4), 0.22, 400.0),
    ]
    .into_iter()
    .enumerate()
    {
        let rot = Rotation::from_axis_angle(Vector::Y, 0.4 * i as Real);
        let (h, _) = world.physics.insert(
            RigidBodyBuilder::dynamic().pose(Pose::from_parts(pos, rot)),
            ColliderBuilder::cuboid(half, half, half)
                .density(density)
                .friction(0.6),
        );
        bodies.push((h, half));
    }
    let (ball, _) = world.physics.insert(
        RigidBodyBuilder::dynamic().translation(Vector::new(0.45, top + 0.4, 0.45)),
        ColliderBuilder::ball(0.06).density(1500.0),
    );
    bodies.push((ball, 0.06));
    (world, jelly, bodies)
}

/// Steps until `asleep(world)` or `max` frames; returns the frames stepped.
fn step_until(world: &mut World, max: usize, asleep: impl Fn(&World) -> bool) -> usize {
    for f in 0..max {
        if asleep(world) {
            return f;
        }
        world.step();
    }
    max
}

fn heights(world: &World, bodies: &[(RigidBodyHandle, Real)]) -> Vec<Real> {
    bodies
        .iter()
        .map(|(h, _)| world.physics.bodies[*h].translation().y)
        .collect()
}

/// Median over `n` steps of the effects' time (ms): stage 1 plus stage 3.
fn stage_ms(world: &mut World, n: usize) -> f64 {
    let mut ms: Vec<f64> = (0..n)
        .map(|_| {
            world.step();
            let t = world.timings();
            (t.before_rigid + t.after_rigid).as_secs_f64() * 1e3
        })
        .collect();
    ms.sort_by(|a, b| a.total_cmp(b));
    ms[n / 2]
}

#[test]
fn jelly_sleeps_wakes_on_a_dropped_box_and_sleeps_again() {
    let (mut world, jelly, bodies) = jelly(Sleep::default());
    let frames = step_until(&mut world, 900, |w| w.effects[jelly].is_asleep());
    let t_sleep = frames as f64 / 60.0;
    println!("jelly asleep after {frames} frames ({t_sleep:.2} s)");
    assert!(
        world.effects[jelly].is_asleep(),
        "the jelly never slept in 15 s"
    );
    for (h, _) in &bodies {
        assert!(
            world.physics.bodies[*h].is_sleeping(),
            "a box on the jelly is awake"
        );
    }
    // Asleep for 10 s: nothing sinks, and a frame costs a broad-phase query.
    let before = heights(&world, &bodies);
    let asleep_ms = stage_ms(&mut world, 600);
    let after = heights(&world, &bodies);
    let sink = before
        .iter()
        .zip(&after)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, Real::max);
    println!("10 s asleep: largest height change of a resting body {sink:.2e} m; stage 3 median {asleep_ms:.4} ms");
    assert!(world.effects[jelly].is_asleep());
    assert!(
        sink < 1.0e-4,
        "a resting body moved {sink} m on the sleeping jelly"
    );

    // A box dropped from 1 m above the block wakes it.
    let (drop, _) = world.physics.insert(
        RigidBodyBuilder::dynamic().translation(Vector::new(0.35, 1.6, 0.35)),
        ColliderBuilder::cuboid(0.12, 0.12, 0.12)
            .density(500.0)
            .friction(0.6),
    );
    world.refresh_queries();
    let woke = step_until(&mut world, 120, |w| !w.effects[jelly].is_asleep());
    let y = world.physics.bodies[drop].translation().y;
    println!("woken {woke} frames after the drop, the box's centre at y = {y:.3} m");
    assert!(woke < 120, "the dropped box did not wake the jelly");
    assert!(
        y > 0.6 - 0.05,
        "the jelly woke only after the box sank into it (y {y})"
    );
    let awake_ms = stage_ms(&mut world, 30);
    let again = step_until(&mut world, 900, |w| w.effects[jelly].is_asleep());
    let y = world.physics.bodies[drop].translation().y;
    let b = &world.effects[jelly];
    let top = b.positions().iter().map(|p| p.y).fold(Real::MIN, Real::max);
    println!(
        "asleep again {} frames after the wake; dropped box at y = {y:.3} m (block top {top:.3} m); stage 3 awake {awake_ms:.3} ms, asleep {asleep_ms:.4} ms",
        again + 30
    );
    assert!(b.is_asleep(), "the jelly did not sleep again in 15 s");
    assert!(
        y > 0.4 && y < 0.8,
        "the dropped box is not resting on the block: y {y}"
    );
    assert!(world.physics.bodies[drop].is_sleeping());
    // A parameter change wakes it, and so does `wake()`.
    world.effects[jelly].params.damping = 3.0;
    world.step();
    let woke_by_params = !world.effects[jelly].is_asleep();
    step_until(&mut world, 900, |w| w.effects[jelly].is_asleep());
    world.effects[jelly].wake();
    let woke_by_call = !world.effects[jelly].is_asleep();
    world.step();
    let bodies_woken = !world.physics.bodies[drop].is_sleeping();
    println!("woken by a parameter change {woke_by_params}, by wake() {woke_by_call}, its bodies woken with it {bodies_woken}");
    assert!(woke_by_params && woke_by_call && bodies_woken);
}

/// A 1 x 1 m banner of 16 x 16 vertices hanging from a kinematic rod by its two top corners.
fn banner(sleep: Sleep) -> (World, EffectHandle<pliant::cloth::Cloth>, RigidBodyHandle) {
    let mut world = World::new();
    let (rod, _) = world.physics.insert(
        RigidBodyBuilder::kinematic_position_based().translation(Vector::new(0.0, 2.0, 0.0)),
        ColliderBuilder::cuboid(0.6, 0.02, 0.02).sensor(true),
    );
    let n = 16;
    let pose = *world.physics.bodies[rod].position();
    let params = ClothParameters {
        linear_damping: 1.0,
        sleep,
        ..ClothParameters::default()
    };
    let cloth = ClothBuilder::grid(
        Vector::new(-0.5, 2.0, 0.0),
        Vector::new(1.0 / (n - 1) as Real, 0.0, 0.0),
        Vector::new(0.0, 0.0, 1.0 / (n - 1) as Real),
        n,
        n,
    )
    .density(0.2)
    .attach_here(0, rod, &pose)
    .attach_here(n - 1, rod, &pose)
    .parameters(params)
    .build()
    .unwrap();
    let cloth = world.effects.insert(cloth);
    (world, cloth, rod)
}

#[test]
fn hanging_cloth_sleeps_and_wakes_when_its_pin_body_moves() {
    let (mut world, cloth, rod) = banner(Sleep::default());
    let frames = step_until(&mut world, 1800, |w| w.effects[cloth].is_asleep());
    println!(
        "banner asleep after {frames} frames ({:.2} s)",
        frames as f64 / 60.0
    );
    assert!(
        world.effects[cloth].is_asleep(),
        "the banner never slept in 30 s"
    );
    let asleep_ms = stage_ms(&mut world, 120);
    assert!(world.effects[cloth].is_asleep());
    // The rod starts moving sideways at 0.5 m/s.
    let mut woke = None;
    for f in 0..120 {
        let p = world.physics.bodies[rod].translation();
        world.physics.bodies[rod]
            .set_next_kinematic_translation(p + Vector::new(0.5 / 60.0, 0.0, 0.0));
        world.step();
        if woke.is_none() && !world.effects[cloth].is_asleep() {
            woke = Some(f);
        }
    }
    let c = &world.effects[cloth];
    let rod_x = world.physics.bodies[rod].translation().x;
    let corner = c.positions()[0];
    println!(
        "woken {woke:?} frames after the rod started; after 2 s the rod is at x = {rod_x:.3} m, the pinned corner at x = {:.3} m; stage 3 asleep {asleep_ms:.4} ms",
        corner.x
    );
    assert_eq!(
        woke,
        Some(0),
        "the banner did not wake in the frame its rod moved"
    );
    assert!(
        (corner.x - (rod_x - 0.5)).abs() < 0.01,
        "the pinned corner did not follow"
    );
    // The rod stops; the banner settles and sleeps again.
    let again = step_until(&mut world, 1800, |w| w.effects[cloth].is_asleep());
    println!("asleep again {again} frames after the rod stopped");
    assert!(world.effects[cloth].is_asleep());
    // A pin change wakes it too.
    let c = &mut world.effects[cloth];
    assert!(c.release_pin(0));
    assert!(!c.is_asleep(), "releasing a pin did not wake the banner");
}

#[test]
fn sleeping_off_is_bitwise_the_awake_step_and_sleeping_on_changes_nothing_before_sleep() {
    // Sleeping on changes nothing while the effect is awake: the jelly falls asleep at frame
    // 328 (measured above); the first 300 frames are bitwise those with sleeping off.
    let (mut on, jelly_on, bodies_on) = jelly(Sleep::default());
    let (mut off, jelly_off, bodies_off) = jelly(Sleep::OFF);
    for _ in 0..300 {
        on.step();
        off.step();
    }
    assert!(!on.effects[jelly_on].is_asleep());
    let same_vertices = on.effects[jelly_on].positions() == off.effects[jelly_off].positions();
    let same_bodies = bodies_on.iter().zip(&bodies_off).all(|((a, _), (b, _))| {
        on.physics.bodies[*a].position() == off.physics.bodies[*b].position()
    });
    println!("300 frames, sleeping on (awake) vs off: vertices equal {same_vertices}, bodies equal {same_bodies}");
    assert!(same_vertices && same_bodies);
    // Sleeping off never sleeps and keeps stepping.
    for _ in 0..600 {
        off.step();
    }
    assert!(!off.effects[jelly_off].is_asleep());
    let v = off.effects[jelly_off]
        .velocities()
        .iter()
        .any(|v| *v != Vector::ZERO);
    println!("sleeping off after 15 s: awake, velocities non-zero {v}");
    assert!(v);
}

/// A 0.4 m pliant cube (an impulse body, or a shape-matching body) resting on a 1 m dynamic
/// rapier box on a fixed floor.
fn cube_on_box(shape_matching: bool) -> (World, pliant::world::EffectId, RigidBodyHandle) {
    use pliant::mesh::TriMesh;
    use pliant::rigid::{ImpulseBody, ShapeMatchBody};
    let mut world = World::new();
    world.physics.insert(
        RigidBodyBuilder::fixed().translation(Vector::new(0.0, -0.5, 0.0)),
        ColliderBuilder::cuboid(5.0, 0.5, 5.0),
    );
    let (table, _) = world.physics.insert(
        RigidBodyBuilder::dynamic().translation(Vector::new(0.0, 0.5, 0.0)),
        ColliderBuilder::cuboid(0.5, 0.5, 0.5).density(500.0),
    );
    let mesh = TriMesh::cuboid(Vector::splat(0.2)).unwrap();
    let pose = Pose::from_translation(Vector::new(0.1, 1.25, 0.0));
    let id = if shape_matching {
        world
            .effects
            .insert(
                ShapeMatchBody::builder(mesh)
                    .density(300.0)
                    .pose(pose)
                    .build()
                    .unwrap(),
            )
            .id()
    } else {
        world
            .effects
            .insert(
                ImpulseBody::builder(mesh)
                    .density(300.0)
                    .pose(pose)
                    .build()
                    .unwrap(),
            )
            .id()
    };
    (world, id, table)
}

fn asleep(world: &World, id: pliant::world::EffectId) -> bool {
    world
        .effects
        .iter()
        .find(|(i, _)| *i == id)
        .unwrap()
        .1
        .is_asleep()
}

fn rigid_cube_sleeps_on_a_box_and_wakes_when_hit(shape_matching: bool) {
    let name = if shape_matching {
        "shape-matching"
    } else {
        "impulse"
    };
    let (mut world, id, table) = cube_on_box(shape_matching);
    let frames = step_until(&mut world, 900, |w| asleep(w, id));
    println!(
        "{name} cube asleep after {frames} frames ({:.2} s)",
        frames as f64 / 60.0
    );
    assert!(asleep(&world, id), "the {name} cube never slept in 15 s");
    assert!(
        world.physics.bodies[table].is_sleeping(),
        "the box under it is awake"
    );
    let top = |w: &World| {
        let (_, e) = w.effects.iter().find(|(i, _)| *i == id).unwrap();
        let mut meshes = Vec::new();
        e.frame_meshes(&mut meshes);
        meshes[0]
            .positions
            .iter()
            .map(|p| p.y)
            .fold(Real::MIN, Real::max)
    };
    let y0 = top(&world);
    let asleep_ms = stage_ms(&mut world, 600);
    let y1 = top(&world);
    println!("10 s asleep: top {y0:.4} -> {y1:.4} m; stage 3 median {asleep_ms:.4} ms");
    assert!(asleep(&world, id));
    assert!((y1 - y0).abs() < 1.0e-6);
    // A heavy rapier box thrown at it (its face meets the cube's corners: pliant's rigid
    // bodies touch colliders at their vertices) wakes it and knocks it along.
    world.physics.insert(
        RigidBodyBuilder::dynamic()
            .translation(Vector::new(-1.5, 1.3, 0.0))
            .linvel(Vector::new(4.0, 0.0, 0.0))
            .gravity_scale(0.0),
        ColliderBuilder::cuboid(0.25, 0.25, 0.25).density(1000.0),
    );
    world.refresh_queries();
    let woke = step_until(&mut world, 60, |w| !asleep(w, id));
    for _ in 0..60 {
        world.step();
    }
    let (_, e) = world.effects.iter().find(|(i, _)| *i == id).unwrap();
    let mut meshes = Vec::new();
    e.frame_meshes(&mut meshes);
    let x =
        meshes[0].positions.iter().map(|p| p.x).sum::<Real>() / meshes[0].positions.len() as Real;
    println!("woken {woke} frames after the throw; 1 s later the cube's centre is at x = {x:.3} m");
    assert!(woke < 60, "the thrown box did not wake the {name} cube");
    assert!(x > 0.3, "the {name} cube was not pushed (x {x})");
}

#[test]
fn impulse_cube_sleeps_on_a_box_and_wakes_when_hit() {
    rigid_cube_sleeps_on_a_box_and_wakes_when_hit(false);
}

#[test]
fn shape_matching_cube_sleeps_on_a_box_and_wakes_when_hit() {
    rigid_cube_sleeps_on_a_box_and_wakes_when_hit(true);
}

#[test]
fn still_water_sleeps_a_dropped_box_wakes_it_and_it_holds_the_floating_box() {
    use pliant::water::ShallowWater;
    let mut world = World::new();
    let water = world.effects.insert(
        ShallowWater::builder(40, 40, 0.1)
            .origin(Vector::new(-2.0, -1.0, -2.0))
            .rest_depth(1.0)
            .build()
            .unwrap(),
    );
    let frames = step_until(&mut world, 300, |w| w.effects[water].is_asleep());
    println!("still pool asleep after {frames} frames");
    assert!(world.effects[water].is_asleep());
    let asleep_ms = stage_ms(&mut world, 120);
    // A 0.3 m box of density 500 dropped from 1 m above the surface.
    let (b, _) = world.physics.insert(
        RigidBodyBuilder::dynamic().translation(Vector::new(0.1, 1.0, 0.0)),
        ColliderBuilder::cuboid(0.15, 0.15, 0.15).density(500.0),
    );
    world.refresh_queries();
    let woke = step_until(&mut world, 120, |w| !w.effects[water].is_asleep());
    let y_wake = world.physics.bodies[b].translation().y;
    println!("woken {woke} frames after the drop, the box at y = {y_wake:.3} m (surface at 0)");
    assert!(
        woke < 120 && y_wake > 0.0,
        "the box did not wake the water before reaching it"
    );
    let again = step_until(&mut world, 1800, |w| w.effects[water].is_asleep());
    let y_sleep = world.physics.bodies[b].translation().y;
    println!("asleep again {again} frames later, the box floating at y = {y_sleep:.4} m");
    assert!(
        world.effects[water].is_asleep(),
        "the pool did not sleep again in 30 s"
    );
    // Half submerged (density 500): the centre near the surface.
    assert!(y_sleep.abs() < 0.05, "the box is not floating: y {y_sleep}");
    for _ in 0..600 {
        world.step();
    }
    let y_later = world.physics.bodies[b].translation().y;
    println!("10 s asleep: box at y = {y_later:.4} m; effects' time asleep {asleep_ms:.4} ms");
    assert!(
        (y_later - y_sleep).abs() < 1.0e-4,
        "the floating box moved asleep"
    );
    // Waking the box (a push): the water wakes and holds it up.
    world.physics.bodies[b].apply_impulse(Vector::new(0.0, 0.0, 2.0), true);
    world.step();
    assert!(
        !world.effects[water].is_asleep(),
        "an awake floating box did not wake the water"
    );
    for _ in 0..180 {
        world.step();
    }
    let y = world.physics.bodies[b].translation().y;
    println!("3 s after the push: box at y = {y:.4} m");
    assert!(y.abs() < 0.05, "the pushed box sank: y {y}");
}
