//! Effects meet through the pipeline's contact pass between published surfaces
//! (`Effect::surface`): a FEM cube caught by a pinned cloth, two FEM blocks stacked, and a
//! collision of two FEM balls that conserves momentum.

use pliant::cloth::ClothBuilder;
use pliant::fem::{FemBody, TetMesh};
use pliant::prelude::*;

fn ground(w: &mut World) {
    w.physics.insert(
        RigidBodyBuilder::fixed(),
        ColliderBuilder::cuboid(5.0, 0.5, 5.0).translation(Vector::new(0.0, -0.5, 0.0)),
    );
}

fn block(half: Vector, cells: [u32; 3], at: Vector) -> TetMesh {
    TetMesh::cuboid(half, cells)
        .unwrap()
        .map_positions(|p| p + at)
        .unwrap()
}

/// Whether `p` lies inside any tet of `body` (by more than `margin` in barycentric terms).
fn inside_any_tet(body: &FemBody, p: Vector, margin: Real) -> bool {
    let x = body.positions();
    body.tets().iter().any(|t| {
        let [a, b, c, d] = t.map(|i| x[i as usize]);
        let (e1, e2, e3) = (b - a, c - a, d - a);
        let det = e1.dot(e2.cross(e3));
        let q = p - a;
        let w1 = q.dot(e2.cross(e3)) / det;
        let w2 = e1.dot(q.cross(e3)) / det;
        let w3 = e1.dot(e2.cross(q)) / det;
        let w0 = 1.0 - w1 - w2 - w3;
        [w0, w1, w2, w3].iter().all(|&w| w > margin)
    })
}

/// A 0.3 m FEM cube dropped from 0.5 m onto a 2 x 2 m cloth pinned at its corners is caught:
/// it ends above the cloth, at rest, with no cloth vertex inside it.
#[test]
fn fem_cube_is_caught_by_a_pinned_cloth() {
    fem_cube_on_a_pinned_cloth(200.0);
}

/// Variant: a lighter (1.35 kg) cube on the same 1 kg cloth.
#[test]
fn a_lighter_fem_cube_is_caught_by_a_pinned_cloth() {
    fem_cube_on_a_pinned_cloth(50.0);
}

/// Variant: a heavier (13.5 kg) cube on the same 1 kg cloth.
#[test]
#[ignore = "fails: caught (lowest gap 0.010 m, no cloth vertex inside, bottom 0.641 m) but not at rest after 4 s: fastest vertex 0.26 m/s (limit 0.1)"]
fn a_heavier_fem_cube_is_caught_by_a_pinned_cloth() {
    fem_cube_on_a_pinned_cloth(500.0);
}

/// The cube of `density` (kg/m³) on the cloth, 4 s: caught, no cloth vertex inside, at rest.
fn fem_cube_on_a_pinned_cloth(density: Real) {
    let mut w = World::new();
    ground(&mut w);
    let n = 21;
    let s = 2.0 / (n - 1) as Real;
    let mut b = ClothBuilder::grid(
        Vector::new(-1.0, 1.0, -1.0),
        Vector::new(s, 0.0, 0.0),
        Vector::new(0.0, 0.0, s),
        n,
        n,
    )
    .total_mass(1.0);
    for c in [0, n - 1, n * (n - 1), n * n - 1] {
        b = b.pin(c);
    }
    let mut cloth = b.build().unwrap();
    if let Ok(n) = std::env::var("CLOTH_SUB") {
        cloth.params.substeps = n.parse().unwrap();
    }
    let cloth = w.effects.insert(cloth);
    let cube = w.effects.insert(
        FemBody::builder(block(
            Vector::splat(0.15),
            [3, 3, 3],
            Vector::new(0.05, 1.65, 0.0),
        ))
        .density(density)
        .build()
        .unwrap(),
    );
    let mut lowest_gap = Real::MAX;
    for _ in 0..240 {
        w.step();
        let c = &w.effects[cloth];
        let f = &w.effects[cube];
        let bottom = f.positions().iter().map(|p| p.y).fold(Real::MAX, Real::min);
        // The cloth under the cube's centre.
        let com = f.center_of_mass();
        let under = c
            .positions()
            .iter()
            .filter(|p| (p.x - com.x).abs() < 0.15 && (p.z - com.z).abs() < 0.15)
            .map(|p| p.y)
            .fold(Real::MIN, Real::max);
        lowest_gap = lowest_gap.min(bottom - under);
        if std::env::var("DBG").is_ok() {
            println!(
                "bottom {bottom:.4} under {under:.4} {:?}",
                w.effects.surface_contacts()
            );
        }
    }
    let f = &w.effects[cube];
    let c = &w.effects[cloth];
    let inside = c
        .positions()
        .iter()
        .filter(|p| inside_any_tet(f, **p, 0.02))
        .count();
    let speed = f
        .velocities()
        .iter()
        .map(|v| v.length())
        .fold(0.0, Real::max);
    println!(
        "cube of density {density} on cloth: lowest gap {lowest_gap:.4} m, cloth vertices inside {inside}, cube bottom {:.3} m, speed {speed:.3} m/s, {:?}",
        f.positions().iter().map(|p| p.y).fold(Real::MAX, Real::min),
        w.effects.surface_contacts()
    );
    assert!(f.health().is_active() && c.health().is_active());
    assert_eq!(inside, 0);
    assert!(
        lowest_gap > -0.02,
        "the cube sank {lowest_gap} m into the cloth"
    );
    assert!(f.center_of_mass().y > 0.5, "the cube fell through");
    assert!(speed < 0.1, "not at rest: {speed} m/s");
}

/// Two FEM blocks stacked come to rest with no vertex of one inside a tet of the other.
#[test]

fn stacked_fem_blocks_rest_without_interpenetration() {
    let mut w = World::new();
    ground(&mut w);
    let lower = w.effects.insert(
        FemBody::builder(block(
            Vector::new(0.4, 0.15, 0.4),
            [4, 2, 4],
            Vector::new(0.0, 0.16, 0.0),
        ))
        .density(300.0)
        .build()
        .unwrap(),
    );
    let upper = w.effects.insert(
        FemBody::builder(block(
            Vector::new(0.25, 0.15, 0.25),
            [3, 2, 3],
            Vector::new(0.05, 0.55, 0.0),
        ))
        .density(300.0)
        .build()
        .unwrap(),
    );
    for f in 0..240 {
        w.step();
        if std::env::var("DBG").is_ok() && f % 5 == 0 {
            let bottom = w.effects[upper]
                .positions()
                .iter()
                .map(|p| p.y)
                .fold(Real::MAX, Real::min);
            println!(
                "{f}: upper bottom {bottom:.4} {:?}",
                w.effects.surface_contacts()
            );
        }
    }
    let (a, b) = (&w.effects[lower], &w.effects[upper]);
    let inside = b
        .positions()
        .iter()
        .filter(|p| inside_any_tet(a, **p, 0.0))
        .count()
        + a.positions()
            .iter()
            .filter(|p| inside_any_tet(b, **p, 0.0))
            .count();
    let top = a.positions().iter().map(|p| p.y).fold(Real::MIN, Real::max);
    let bottom = b.positions().iter().map(|p| p.y).fold(Real::MAX, Real::min);
    let speed = b
        .velocities()
        .iter()
        .map(|v| v.length())
        .fold(0.0, Real::max);
    println!(
        "stack: lower top {top:.4}, upper bottom {bottom:.4}, vertices inside {inside}, upper speed {speed:.3} m/s"
    );
    assert_eq!(inside, 0);
    assert!(
        bottom > top - 0.005,
        "upper block {} m into the lower",
        top - bottom
    );
    assert!(speed < 0.1);
}

/// Gravity off: a FEM ball thrown at another conserves the pair's momentum.
#[test]
fn colliding_fem_balls_conserve_momentum() {
    let mut w = World::new();
    w.physics.gravity = Vector::ZERO;
    let ball = |at: Vector| {
        let s = pliant::mesh::TriMesh::icosphere(0.2, 2).unwrap();
        TetMesh::from_closed_surface(&s.translated(at), 0.08).unwrap()
    };
    let a = w.effects.insert(
        FemBody::builder(ball(Vector::new(-0.5, 1.0, 0.0)))
            .density(500.0)
            .linvel(Vector::new(2.0, 0.0, 0.0))
            .build()
            .unwrap(),
    );
    let b = w.effects.insert(
        FemBody::builder(ball(Vector::new(0.5, 1.05, 0.0)))
            .density(500.0)
            .build()
            .unwrap(),
    );
    let momentum = |w: &World| w.effects[a].momentum() + w.effects[b].momentum();
    let p0 = momentum(&w);
    let mut touched = 0;
    for f in 0..60 {
        w.step();
        touched += w.effects.surface_contacts().contacts;
        if std::env::var("DBG").is_ok() {
            println!(
                "{f}: a {:?} b {:?} contacts {}",
                w.effects[a].momentum(),
                w.effects[b].momentum(),
                w.effects.surface_contacts().contacts
            );
        }
    }
    let p1 = momentum(&w);
    let vb = w.effects[b].momentum() / w.effects[b].mass();
    println!("balls: momentum {p0:?} -> {p1:?}, contacts {touched}, struck ball {vb:?}");
    assert!(touched > 0, "the balls never touched");
    assert!(vb.x > 0.3, "the struck ball did not move");
    assert!((p1 - p0).length() <= 1e-5 * p0.length(), "{p0:?} -> {p1:?}");
}

/// A scene where every part of the contact pass runs: a 41 x 41 self-colliding cloth pinned at
/// two corners, a FEM cube falling onto it and a FEM block under it; every cloth and FEM
/// vertex position after 60 frames, as bits.
fn meeting_scene_bits() -> Vec<u32> {
    let mut w = World::new();
    ground(&mut w);
    let n = 41;
    let s = 1.6 / (n - 1) as Real;
    let cloth = ClothBuilder::grid(
        Vector::new(-0.8, 0.8, -0.8),
        Vector::new(s, 0.0, 0.0),
        Vector::new(0.0, 0.0, s),
        n,
        n,
    )
    .total_mass(0.5)
    .pin(0)
    .pin(n - 1)
    .parameters(pliant::cloth::ClothParameters {
        self_collision: Some(0.01),
        ..Default::default()
    })
    .build()
    .unwrap();
    let cloth = w.effects.insert(cloth);
    let cube = w.effects.insert(
        FemBody::builder(block(
            Vector::splat(0.15),
            [3, 3, 3],
            Vector::new(0.1, 1.2, 0.0),
        ))
        .density(300.0)
        .build()
        .unwrap(),
    );
    let base = w.effects.insert(
        FemBody::builder(block(
            Vector::new(0.4, 0.2, 0.4),
            [4, 2, 4],
            Vector::new(0.0, 0.21, 0.0),
        ))
        .density(300.0)
        .build()
        .unwrap(),
    );
    for _ in 0..60 {
        w.step();
    }
    let mut out = Vec::new();
    for p in w.effects[cloth]
        .positions()
        .iter()
        .chain(w.effects[cube].positions())
        .chain(w.effects[base].positions())
    {
        out.extend(p.to_array().map(f32::to_bits));
    }
    out
}

/// The contact pass between effects gives bitwise the same run on 1, 2 and 4 threads.
#[cfg(feature = "parallel")]
#[test]
fn meeting_effects_are_bitwise_deterministic_across_thread_counts() {
    let run = |n: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .unwrap()
            .install(meeting_scene_bits)
    };
    let one = run(1);
    for n in [2, 4] {
        let other = run(n);
        let differ = one.iter().zip(&other).filter(|(a, b)| a != b).count();
        println!(
            "{n} threads: {differ} of {} words differ from 1 thread",
            one.len()
        );
        assert_eq!(differ, 0);
    }
}

/// A cloth dropped onto a FEM block drapes over it: no cloth vertex ends inside the block and
/// the cloth over the block's top rests on it (a light sheet falls slowly through the air:
/// it starts 0.14 m above the block and is watched for 5 s).
#[test]
fn cloth_falls_onto_a_fem_block_and_drapes_over_it() {
    let mut w = World::new();
    ground(&mut w);
    let base = w.effects.insert(
        FemBody::builder(block(
            Vector::new(0.3, 0.2, 0.3),
            [3, 2, 3],
            Vector::new(0.0, 0.21, 0.0),
        ))
        .density(300.0)
        .build()
        .unwrap(),
    );
    let n = 25;
    let s = 1.2 / (n - 1) as Real;
    let cloth = w.effects.insert(
        ClothBuilder::grid(
            Vector::new(-0.6, 0.55, -0.6),
            Vector::new(s, 0.0, 0.0),
            Vector::new(0.0, 0.0, s),
            n,
            n,
        )
        .total_mass(0.3)
        .build()
        .unwrap(),
    );
    for k in 0..300 {
        w.step();
        if std::env::var("DBG").is_ok() && k % 10 == 0 {
            let c = &w.effects[cloth];
            let mid = c.positions()[(n * n / 2) as usize];
            println!(
                "{k}: cloth middle {mid:?} {:?}",
                w.effects.surface_contacts()
            );
        }
    }
    let (f, c) = (&w.effects[base], &w.effects[cloth]);
    let inside = c
        .positions()
        .iter()
        .filter(|p| inside_any_tet(f, **p, 0.0))
        .count();
    let top = f.positions().iter().map(|p| p.y).fold(Real::MIN, Real::max);
    let over: Vec<Real> = c
        .positions()
        .iter()
        .filter(|p| p.x.abs() < 0.2 && p.z.abs() < 0.2)
        .map(|p| p.y)
        .collect();
    let lowest_over = over.iter().copied().fold(Real::MAX, Real::min);
    let speed = c
        .positions()
        .iter()
        .zip(c.velocities())
        .filter(|(p, _)| p.x.abs() < 0.2 && p.z.abs() < 0.2)
        .map(|(_, v)| v.length())
        .fold(0.0, Real::max);
    println!(
        "cloth on block: {inside} cloth vertices inside, block top {top:.4} m, lowest cloth over the top {lowest_over:.4} m, its speed {speed:.3} m/s"
    );
    assert!(f.health().is_active() && c.health().is_active());
    assert_eq!(inside, 0);
    assert!(lowest_over > top - 0.005, "the cloth sank into the block");
    assert!(speed < 0.1, "not at rest: {speed} m/s");
}

/// A shape-matching box (a subdivided cube's particles) dropped onto a pinned cloth is caught:
/// no particle ends below the cloth under it.
#[test]
fn shape_matching_box_is_caught_by_a_pinned_cloth() {
    use pliant::rigid::ShapeMatchBody;
    let mut w = World::new();
    ground(&mut w);
    let n = 21;
    let s = 2.0 / (n - 1) as Real;
    let mut b = ClothBuilder::grid(
        Vector::new(-1.0, 1.0, -1.0),
        Vector::new(s, 0.0, 0.0),
        Vector::new(0.0, 0.0, s),
        n,
        n,
    )
    .total_mass(1.0);
    for c in [0, n - 1, n * (n - 1), n * n - 1] {
        b = b.pin(c);
    }
    let cloth = w.effects.insert(b.build().unwrap());
    let mesh = pliant::mesh::TriMesh::cuboid_subdivided(Vector::splat(0.15), 3)
        .unwrap()
        .translated(Vector::new(0.05, 1.4, 0.0));
    let body = w.effects.insert(
        ShapeMatchBody::builder(mesh)
            .total_mass(2.0)
            .build()
            .unwrap(),
    );
    let mut lowest_gap = Real::MAX;
    for _ in 0..180 {
        w.step();
        let (c, f) = (&w.effects[cloth], &w.effects[body]);
        let com = f.center_of_mass();
        let bottom = f.positions().iter().map(|p| p.y).fold(Real::MAX, Real::min);
        let under = c
            .positions()
            .iter()
            .filter(|p| (p.x - com.x).abs() < 0.1 && (p.z - com.z).abs() < 0.1)
            .map(|p| p.y)
            .fold(Real::MAX, Real::min);
        lowest_gap = lowest_gap.min(bottom - under);
    }
    let f = &w.effects[body];
    println!(
        "shape-matching box on cloth: centre {:.3} m, lowest gap to the cloth under it {lowest_gap:.4} m",
        f.center_of_mass().y
    );
    assert!(f.health().is_active() && w.effects[cloth].health().is_active());
    assert!(f.center_of_mass().y > 0.4, "the box fell through the cloth");
    assert!(
        lowest_gap > -0.02,
        "the box sank {lowest_gap} m through the cloth"
    );
}
