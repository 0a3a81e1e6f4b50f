//! Shape matching beyond the rapier cross-check: recovery from an inverted configuration
//! (proper rotation even when det A < 0) and the volume-preserving deformable mode.

use pliant::mesh::TriMesh;
use pliant::prelude::*;
use pliant::rigid::{ShapeMatchBody, ShapeMatchParameters};

fn pairwise(x: &[Vector]) -> Vec<Real> {
    let mut d = Vec::new();
    for i in 0..x.len() {
        for j in i + 1..x.len() {
            d.push((x[i] - x[j]).length());
        }
    }
    d
}

/// Velocities that mirror the body through the plane x = c.x in one frame make `A_pq` a
/// reflection (det < 0). The matched goal must still be a proper rotation of the rest shape, so
/// the body snaps back to its rest distances, not to a mirror image.
#[test]
fn inverted_configuration_recovers_a_proper_rotation() {
    let mesh = TriMesh::asymmetric_body();
    let rest = mesh.positions().to_vec();
    let mut w = World::new();
    w.physics.gravity = Vector::ZERO;
    let params = ShapeMatchParameters {
        linear_damping: 0.0,
        substeps: 1,
        ..Default::default()
    };
    let h = w.effects.insert(
        ShapeMatchBody::builder(mesh)
            .parameters(params)
            .build()
            .unwrap(),
    );
    let dt = w.physics.integration_parameters.dt;
    let c = w.effects[h].center_of_mass();
    let body = &mut w.effects[h];
    let x: Vec<Vector> = body.positions().to_vec();
    for (v, x) in body.velocities_mut().iter_mut().zip(&x) {
        // Move x to 2c - x (mirror in x) in one step.
        *v = Vector::new(2.0 * (c.x - x.x) / dt, 0.0, 0.0);
    }
    w.step();
    let after = w.effects[h].positions().to_vec();
    let (d0, d1) = (pairwise(&rest), pairwise(&after));
    let worst = d0
        .iter()
        .zip(&d1)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, Real::max);
    assert!(worst < 1e-4, "rest distances not recovered: {worst}");
    // Not a mirror image: the signed volume of a non-degenerate vertex triple keeps its sign.
    let (a, b, cc, d) = (0, 1, 2, 5);
    let vol = |p: &[Vector]| (p[b] - p[a]).cross(p[cc] - p[a]).dot(p[d] - p[a]);
    assert!(vol(&rest).abs() > 1e-4);
    assert_eq!(
        vol(&rest) > 0.0,
        vol(&after) > 0.0,
        "the body came back mirrored"
    );
}

/// The volume enclosed by a closed triangle mesh (m³, divergence theorem).
fn enclosed_volume(x: &[Vector], triangles: &[[u32; 3]]) -> Real {
    triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| x[i as usize]);
            a.dot(b.cross(c))
        })
        .sum::<Real>()
        / 6.0
}

/// beta > 0: a deformable body squashes on landing, keeps its volume (det of the matched linear
/// part normalised to 1: the enclosed volume stays within 1 % of the rest volume at rest and
/// within 5 % through the impact) and comes to rest, finite.
#[test]
fn deformable_mode_lands_and_settles() {
    let mut w = World::new();
    w.physics.insert(
        RigidBodyBuilder::fixed(),
        ColliderBuilder::cuboid(10.0, 0.5, 10.0).translation(Vector::new(0.0, -0.5, 0.0)),
    );
    let mesh = TriMesh::cuboid_subdivided(Vector::splat(0.3), 3).unwrap();
    let params = ShapeMatchParameters {
        beta: 0.6,
        stiffness: 0.5,
        ..Default::default()
    };
    let h = w.effects.insert(
        ShapeMatchBody::builder(mesh)
            .pose(Pose::from_translation(Vector::new(0.0, 1.5, 0.0)))
            .total_mass(20.0)
            .parameters(params)
            .build()
            .unwrap(),
    );
    let mut min_height = Real::MAX;
    let v0 = {
        let b = &w.effects[h];
        enclosed_volume(b.positions(), b.triangles())
    };
    let mut worst: Real = 0.0;
    for _ in 0..400 {
        w.step();
        let b = &w.effects[h];
        worst = worst.max((enclosed_volume(b.positions(), b.triangles()) / v0 - 1.0).abs());
        let (lo, hi) = b
            .positions()
            .iter()
            .fold((Real::MAX, Real::MIN), |(lo, hi), p| {
                (lo.min(p.y), hi.max(p.y))
            });
        if b.center_of_mass().y < 0.6 {
            min_height = min_height.min(hi - lo);
        }
    }
    let b = &w.effects[h];
    assert!(b.health().is_active());
    assert!(b.positions().iter().all(|p| p.is_finite()));
    assert!(b.linvel().length() < 0.05, "not at rest: {:?}", b.linvel());
    let lowest = b.positions().iter().map(|p| p.y).fold(Real::MAX, Real::min);
    assert!(lowest > -0.01, "sank into the floor: {lowest}");
    // It deformed on impact (height below the rest 0.6 m) ...
    assert!(min_height < 0.58, "never squashed: {min_height}");
    // ... and recovered most of its height at rest.
    let (lo, hi) = b
        .positions()
        .iter()
        .fold((Real::MAX, Real::MIN), |(lo, hi), p| {
            (lo.min(p.y), hi.max(p.y))
        });
    assert!((hi - lo) > 0.5, "rest height {}", hi - lo);
    let rest = enclosed_volume(b.positions(), b.triangles()) / v0 - 1.0;
    println!(
        "shape matching beta 0.6: squashed to {min_height:.3} m; volume change at rest {:+.3} %, largest {:.3} %",
        100.0 * rest,
        100.0 * worst
    );
    assert!(rest.abs() < 0.01, "volume at rest off by {rest}");
    assert!(worst < 0.05, "volume through the impact off by {worst}");
}
