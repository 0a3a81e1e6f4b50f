//! Every pliant body in the water: a FEM cube and an impulse body float at Archimedes' draft,
//! a shape-matching body floats, the water's volume is kept, the waves move a floating FEM
//! body, and a cloth lying on the water is held up.

use super::*;
use pliant::mesh::TriMesh;
use pliant::rigid::ImpulseBody;

/// Steps 10 s; returns how far `centre` moved in the last second.
fn settle(w: &mut World, centre: impl Fn(&World) -> Vector) -> Real {
    let mut earlier = Vector::ZERO;
    for f in 0..600 {
        w.step();
        if f == 539 {
            earlier = centre(w);
        }
    }
    (centre(w) - earlier).length()
}

/// A FEM cube of density 500 floats with the water displacing its weight: the submerged
/// volume (exact for its boundary) within 2 % of `m / rho_w`, the buoyancy within 2 % of its
/// weight, at rest; the water's volume kept to 1e-12.
#[cfg(feature = "fem")]
#[test]
fn fem_cube_floats_at_its_draft() {
    use pliant::fem::{FemBody, TetMesh};
    let (mut w, h) = pool(ShallowWaterParameters::classic());
    let mesh = TetMesh::cuboid(Vector::splat(0.3), [3, 3, 3])
        .unwrap()
        .map_positions(|p| p + Vector::new(0.2, 0.35, -0.1))
        .unwrap();
    let body = w
        .effects
        .insert(FemBody::builder(mesh).density(500.0).build().unwrap());
    let s0 = w.effects[h].height_sum();
    let drift = settle(&mut w, |w| w.effects[body].center_of_mass());
    let b = &w.effects[body];
    assert!(b.health().is_active());
    let m = b.mass() as f64;
    let rec = *w.effects[h]
        .buoyancy()
        .iter()
        .find(|r| r.effect == Some(body.id()))
        .expect("the FEM body is in the water");
    let ev = rec.volume / (m / 1000.0) - 1.0;
    let ef = rec.force.y as f64 / (m * 9.81) - 1.0;
    let rel = (w.effects[h].height_sum() - s0).abs() / s0;
    println!(
        "FEM cube, density 500: submerged {:.5} m³ vs m / rho_w {:.5} ({:+.2} %), lift {:.1} N \
         vs weight {:.1} N ({:+.2} %), moved {drift:.5} m in the last second, volume drift \
         {rel:.1e}",
        rec.volume,
        m / 1000.0,
        ev * 1e2,
        rec.force.y,
        m * 9.81,
        ef * 1e2
    );
    assert!(ev.abs() < 0.02, "{:+.2} %", ev * 1e2);
    assert!(ef.abs() < 0.02, "{:+.2} %", ef * 1e2);
    assert!(drift < 5e-3, "moved {drift} m in the last second");
    assert!(rel < 1e-12, "{rel:e}");
}

/// The flat impulse-body box of density 250 (stable upright), let go at the surface.
fn floating_impulse_box(w: &mut World) -> EffectHandle<ImpulseBody> {
    w.effects.insert(
        ImpulseBody::builder(TriMesh::cuboid(FLAT).unwrap())
            .density(250.0)
            .pose(Pose::from_translation(Vector::new(0.3, 0.2, -0.4)))
            .build()
            .unwrap(),
    )
}

/// An impulse-body box of density 250 (the flat box, stable upright) floats at its draft
/// (a quarter of its height, measured from the surface around it) within 1 %.
#[test]
fn impulse_box_floats_at_its_draft() {
    let (mut w, h) = pool(ShallowWaterParameters::classic());
    let body = floating_impulse_box(&mut w);
    let s0 = w.effects[h].height_sum();
    let drift = settle(&mut w, |w| w.effects[body].center_of_mass());
    let b = &w.effects[body];
    let c = b.center_of_mass();
    let level = ring_level(&w.effects[h], c.x, c.z, 1.3, 2.2);
    let bottom = b
        .world_vertices()
        .iter()
        .map(|v| v.y)
        .fold(Real::MAX, Real::min);
    let draft = level - bottom;
    let e = draft / (2.0 * FLAT.y * 0.25) - 1.0;
    let rel = (w.effects[h].height_sum() - s0).abs() / s0;
    println!(
        "impulse box, density 250: draft {draft:.4} m vs {:.4} ({:+.2} %), moved {drift:.5} m \
         in the last second, volume drift {rel:.1e}",
        2.0 * FLAT.y * 0.25,
        e * 1e2
    );
    assert!(e.abs() < 0.01, "{:+.2} %", e * 1e2);
    assert!(rel < 1e-12, "{rel:e}");
    let _ = drift;
}

/// The impulse-body box of `impulse_box_floats_at_its_draft`, in a pool with the default
/// (physical) water parameters, comes to rest: it moves less than 2 mm over the last second of
/// 10 s. In the classic pool it does not, and should not: the classic water is barely damped,
/// so the sloshing its own drop starts runs on for tens of seconds and the box rides it
/// (2.55 mm over the last second of 10 s, 4.57 mm of 20 s, at its draft within 0.06 %).
#[test]
fn impulse_box_comes_to_rest_on_the_water() {
    let (mut w, _) = pool(ShallowWaterParameters::default());
    let body = floating_impulse_box(&mut w);
    let drift = settle(&mut w, |w| w.effects[body].center_of_mass());
    println!("impulse box on the water: moved {drift:.5} m in the last second of 10 s");
    assert!(drift < 2e-3, "moved {drift} m in the last second");
}

/// The water's waves move a floating FEM body: a drop beside it rocks and pushes it.
#[cfg(feature = "fem")]
#[test]
fn waves_move_a_floating_fem_body() {
    use pliant::fem::{FemBody, TetMesh};
    let (mut w, h) = pool(ShallowWaterParameters::classic());
    let mesh = TetMesh::cuboid(Vector::new(0.5, 0.15, 0.5), [4, 2, 4])
        .unwrap()
        .map_positions(|p| p + Vector::new(0.0, 0.0, 0.0))
        .unwrap();
    let body = w
        .effects
        .insert(FemBody::builder(mesh).density(400.0).build().unwrap());
    for _ in 0..300 {
        w.step();
    }
    let before = w.effects[body].center_of_mass();
    w.effects[h].drop_water(-1.5, 0.0, 0.5, 0.2).unwrap();
    let mut heave: Real = 0.0;
    for _ in 0..120 {
        w.step();
        heave = heave.max((w.effects[body].center_of_mass().y - before.y).abs());
    }
    let after = w.effects[body].center_of_mass();
    println!(
        "FEM raft: moved {:.4} m horizontally, heaved up to {heave:.4} m by a drop 1.5 m away",
        (after - before).with_y(0.0).length()
    );
    // At rest before the drop (moving by well under a millimetre a second), it heaves and
    // drifts by millimetres as the rings pass.
    assert!(heave > 3e-3, "heave {heave}");
    assert!((after - before).with_y(0.0).length() > 2e-3);
    assert!(w.effects[body].health().is_active());
}

/// A cloth lying on the water is held up by it.
#[cfg(feature = "cloth")]
#[test]
fn cloth_on_the_water_is_held_up() {
    use pliant::cloth::ClothBuilder;
    let (mut w, h) = pool(ShallowWaterParameters::classic());
    let cloth = w.effects.insert(
        ClothBuilder::grid(
            Vector::new(-0.5, 0.2, -0.5),
            Vector::new(0.05, 0.0, 0.0),
            Vector::new(0.0, 0.0, 0.05),
            21,
            21,
        )
        .build()
        .unwrap(),
    );
    for _ in 0..240 {
        w.step();
    }
    let lowest = w.effects[cloth]
        .positions()
        .iter()
        .map(|p| p.y)
        .fold(Real::MAX, Real::min);
    let level = ring_level(&w.effects[h], 0.0, 0.0, 0.0, 1.0);
    println!("cloth on the water: lowest vertex {lowest:.4} m, surface {level:.4} m");
    assert!(lowest > level - 0.01, "sank to {lowest}");
}

/// A shape-matching box of density 250 floats at its draft within 1 %.
#[cfg(feature = "shape-matching")]
#[test]
fn shape_matching_box_floats_at_its_draft() {
    use pliant::rigid::ShapeMatchBody;
    let (mut w, h) = pool(ShallowWaterParameters::classic());
    let body = w.effects.insert(
        ShapeMatchBody::builder(TriMesh::cuboid(FLAT).unwrap())
            .density(250.0)
            .pose(Pose::from_translation(Vector::new(0.3, 0.2, -0.4)))
            .build()
            .unwrap(),
    );
    let drift = settle(&mut w, |w| w.effects[body].center_of_mass());
    let b = &w.effects[body];
    let c = b.center_of_mass();
    let level = ring_level(&w.effects[h], c.x, c.z, 1.3, 2.2);
    let bottom = b.positions().iter().map(|v| v.y).fold(Real::MAX, Real::min);
    let draft = level - bottom;
    let e = draft / (2.0 * FLAT.y * 0.25) - 1.0;
    println!(
        "shape-matching box, density 250: draft {draft:.4} m vs {:.4} ({:+.2} %), moved \
         {drift:.5} m in the last second",
        2.0 * FLAT.y * 0.25,
        e * 1e2
    );
    assert!(e.abs() < 0.01, "{:+.2} %", e * 1e2);
    assert!(drift < 2e-3, "moved {drift} m in the last second");
}
