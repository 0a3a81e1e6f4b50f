//! FEM soft bodies in scenes: the classic house drop, crush-to-flat and release, slivers,
//! instability detection, energy with damping off, determinism across thread counts, rigid
//! bodies resting on a soft block, momentum balance of the surface coupling, bad input.

#![cfg(feature = "fem")]

use pliant::fem::{FemBody, FemParameters, Material, Model, Smoothing, SurfaceCoupling, TetMesh};
use pliant::prelude::*;
use pliant::PliantError;

fn floor(world: &mut World, top: Real) {
    world.physics.insert(
        RigidBodyBuilder::fixed().translation(Vector::new(0.0, top - 0.5, 0.0)),
        ColliderBuilder::cuboid(20.0, 0.5, 20.0)
            .restitution(0.5)
            .friction(0.5),
    );
}

fn classic_world() -> World {
    let mut world = World::new();
    world.physics.gravity = Vector::new(0.0, -9.8, 0.0);
    world.physics.integration_parameters.dt = 0.03;
    floor(&mut world, -3.0);
    world
}

fn lowest(b: &FemBody) -> Real {
    b.positions().iter().map(|p| p.y).fold(Real::MAX, Real::min)
}

fn all_finite(b: &FemBody) -> bool {
    b.positions()
        .iter()
        .chain(b.velocities())
        .all(|v| v.is_finite())
}

#[test]
fn classic_house_falls_bounces_and_stays_upright() {
    for model in [Model::StVkGreen, Model::NeoHookean, Model::Corotated] {
        let mut world = classic_world();
        let mut params = FemParameters::classic();
        params.material.model = model;
        let h = world.effects.insert(classic_house(params));
        let start = world.effects[h].center_of_mass().y;
        let (mut impact, mut low, mut apex) = (None, Real::MAX, Real::MIN);
        for f in 0..150 {
            world.step();
            let b = &world.effects[h];
            let y = b.center_of_mass().y;
            if impact.is_none() && lowest(b) < -2.98 {
                impact = Some(f);
            }
            if let Some(i) = impact {
                if f < i + 10 {
                    low = low.min(y);
                } else if f < i + 30 {
                    apex = apex.max(y);
                }
            }
        }
        let b = &world.effects[h];
        assert!(b.health().is_active(), "{model:?}: {:?}", b.health());
        assert!(impact.is_some(), "{model:?} reached the floor");
        // It bounces: after the deepest squash the centre of mass rises again by > 10 cm.
        assert!(apex > low + 0.1, "{model:?}: low {low}, apex {apex}");
        // It comes to rest on the floor, upright, near its rest volume.
        let com = b.center_of_mass();
        assert!(
            com.y < start - 0.8 && com.y > -3.0 + 1.3,
            "{model:?}: com {com:?}"
        );
        assert!(
            (lowest(b) + 2.99).abs() < 0.02,
            "{model:?}: lowest {}",
            lowest(b)
        );
        // The mesh's diagonals are not symmetric, so friction walks it a little.
        assert!(
            com.x.abs() < 0.1 && com.z.abs() < 0.1,
            "{model:?} stays put: {com:?}"
        );
        let ridge = b.positions().iter().map(|p| p.y).fold(Real::MIN, Real::max);
        let top: Vec<Vector> = b
            .positions()
            .iter()
            .copied()
            .filter(|p| p.y > ridge - 0.05)
            .collect();
        let top_mean = top.iter().copied().sum::<Vector>() / top.len() as Real;
        assert!(
            (top_mean.x - com.x).abs() < 0.05,
            "{model:?}: the ridge is above the centre"
        );
        let ratio = b.volume() / b.rest_volume();
        assert!(
            (ratio - 1.0).abs() < 0.02,
            "{model:?}: volume ratio {ratio}"
        );
    }
}

/// The classic house (1 kg per vertex) with `params`, dropped from 0.92 m above the floor.
fn classic_house(params: FemParameters) -> FemBody {
    let house = TetMesh::house().translated(Vector::new(0.0, -3.0 + 0.92, 0.0));
    FemBody::builder(house)
        .vertex_mass(1.0)
        .parameters(params)
        .build()
        .unwrap()
}

/// A free cube of 384 tets, without gravity or colliders.
fn free_cube(model: Model, substeps: u32, damping_off: bool) -> (World, EffectHandle<FemBody>) {
    let mut world = World::new();
    world.physics.gravity = Vector::ZERO;
    let mesh = TetMesh::cuboid(Vector::splat(0.5), [4, 4, 4]).unwrap();
    let mut params = FemParameters {
        substeps,
        ..FemParameters::classic()
    };
    params.material.model = model;
    if damping_off {
        params.damping = 0.0;
        params.smoothing = Smoothing::OFF;
    }
    let h = world.effects.insert(
        FemBody::builder(mesh)
            .vertex_mass(1.0)
            .parameters(params)
            .build()
            .unwrap(),
    );
    (world, h)
}

#[test]
fn crush_to_flat_and_release() {
    // Every vertex projected onto the plane y = 0, then released.
    let mut outcome = Vec::new();
    for model in Model::ALL {
        let (mut world, h) = free_cube(model, 20, false);
        for p in world.effects[h].positions_mut() {
            p.y = 0.0;
        }
        let mut min_ratio = Real::MAX;
        for _ in 0..180 {
            world.step();
            let b = &world.effects[h];
            assert!(all_finite(b), "{model:?}: non-finite state");
            min_ratio = min_ratio.min(b.volume() / b.rest_volume());
        }
        let b = &world.effects[h];
        assert!(b.health().is_active(), "{model:?}: {:?}", b.health());
        outcome.push((model, b.volume() / b.rest_volume()));
    }
    for (model, ratio) in outcome {
        match model {
            // The inversion-handling models recover their volume.
            Model::NeoHookean | Model::Corotated | Model::StVk => {
                assert!((ratio - 1.0).abs() < 0.05, "{model:?} recovered to {ratio}");
            }
            // Green StVK has no stress normal to a flat element (P = F S and F maps that
            // direction to zero): it stays flat, its known failure.
            Model::StVkGreen => assert!(ratio.abs() < 0.05, "Green StVK stays flat: {ratio}"),
        }
    }
}

#[test]
fn sliver_tets_stay_finite() {
    // A regular-ish tet on top of a sliver 1 % of its size thick, on the floor.
    let x = vec![
        Vector::new(0.0, 0.0, 0.0),
        Vector::new(1.0, 0.0, 0.0),
        Vector::new(0.5, 0.0, 0.866),
        Vector::new(0.5, 0.8, 0.3),
        Vector::new(0.4, -0.01, 0.3),
    ];
    let mesh = TetMesh::new(x, vec![[0, 1, 2, 3], [0, 2, 1, 4]]).unwrap();
    for model in Model::ALL {
        // The classic substep is far above the sliver's limit: either the body stays finite or
        // it stops with the instability report; never a NaN.
        let mut world = World::new();
        world.physics.gravity = Vector::new(0.0, -9.8, 0.0);
        world.physics.integration_parameters.dt = 0.03;
        floor(&mut world, -0.5);
        let mut params = FemParameters::classic();
        params.material.model = model;
        let body = FemBody::builder(mesh.clone())
            .vertex_mass(1.0)
            .parameters(params)
            .build()
            .unwrap();
        let limit = body.stable_dt_estimate();
        assert!(
            limit < 0.003,
            "{model:?}: the sliver's limit {limit} is below the classic substep"
        );
        let h = world.effects.insert(body);
        for _ in 0..100 {
            world.step();
            assert!(all_finite(&world.effects[h]), "{model:?}");
        }
        // Below the estimated limit it simply works.
        let mut world = World::new();
        world.physics.gravity = Vector::new(0.0, -9.8, 0.0);
        world.physics.integration_parameters.dt = 0.03;
        floor(&mut world, -0.5);
        let substeps = (0.03 / (0.5 * limit)).ceil() as u32;
        params.substeps = substeps;
        let h = world.effects.insert(
            FemBody::builder(mesh.clone())
                .vertex_mass(1.0)
                .parameters(params)
                .build()
                .unwrap(),
        );
        for _ in 0..40 {
            world.step();
        }
        let b = &world.effects[h];
        assert!(
            b.health().is_active(),
            "{model:?} at {substeps} substeps: {:?}",
            b.health()
        );
        assert!(all_finite(b));
        let ratio = b.volume() / b.rest_volume();
        assert!(
            (ratio - 1.0).abs() < 0.05,
            "{model:?}: volume ratio {ratio}"
        );
        assert!(
            lowest(b) > -0.52,
            "{model:?} rests on the floor: {}",
            lowest(b)
        );
    }
}

#[test]
fn explicit_step_above_the_stability_limit_is_detected_and_reported() {
    let mut world = classic_world();
    // A dynamic rapier box resting on the floor beside the house: it must never see a NaN.
    let (boxh, _) = world.physics.insert(
        RigidBodyBuilder::dynamic().translation(Vector::new(3.5, -2.7, 0.0)),
        ColliderBuilder::cuboid(0.3, 0.3, 0.3).density(100.0),
    );
    let params = FemParameters {
        substeps: 2, // 0.015 s substeps: 5x the classic, 3x the estimated limit
        ..FemParameters::classic()
    };
    let house = TetMesh::house().translated(Vector::new(0.0, -3.0 + 0.92, 0.0));
    let body = FemBody::builder(house)
        .vertex_mass(1.0)
        .parameters(params)
        .build()
        .unwrap();
    assert!(body.stable_dt_estimate() < 0.015);
    let h = world.effects.insert(body);
    let mut stopped_at = None;
    for f in 0..200 {
        world.step();
        let t = world.timings();
        assert!(
            t.effects.iter().all(|e| e.rejected == 0),
            "a non-finite impulse was offered"
        );
        let b = &world.effects[h];
        assert!(
            all_finite(b),
            "frame {f}: the stopped body keeps a finite state"
        );
        let rb = &world.physics.bodies[boxh];
        assert!(rb.translation().is_finite() && rb.linvel().is_finite());
        if stopped_at.is_none() && !b.health().is_active() {
            stopped_at = Some(f);
        }
    }
    let b = &world.effects[h];
    match b.health() {
        Health::Stopped { reason, .. } => {
            assert!(reason.contains("unstable"), "{reason}");
        }
        Health::Active => panic!("the unstable step was not detected"),
    }
    assert!(
        stopped_at.unwrap() < 100,
        "detected at frame {stopped_at:?}"
    );
    // The world kept stepping: the rapier box is at rest on the floor.
    let rb = &world.physics.bodies[boxh];
    assert!((rb.translation().y + 2.7).abs() < 0.02);
}

#[test]
fn energy_is_bounded_with_damping_off() {
    for model in Model::ALL {
        // Stretched by 10 % along x and released: it oscillates.
        let (mut world, h) = free_cube(model, 20, true);
        for p in world.effects[h].positions_mut() {
            p.x *= 1.1;
        }
        let e0 = world.effects[h].elastic_energy() as f64;
        assert!(e0 > 1.0);
        let (mut lo, mut hi) = (f64::MAX, f64::MIN);
        for _ in 0..120 {
            world.step();
            let b = &world.effects[h];
            let e = b.elastic_energy() as f64 + b.kinetic_energy() as f64;
            lo = lo.min(e);
            hi = hi.max(e);
        }
        let b = &world.effects[h];
        // Symplectic Euler: the energy oscillates around its start without drifting.
        assert!(
            hi < 1.03 * e0 && lo > 0.97 * e0,
            "{model:?}: energy in [{lo}, {hi}] from {e0}"
        );
        // Internal forces sum to zero: no momentum appears.
        assert!(
            b.momentum().length() < 1e-3,
            "{model:?}: momentum {:?}",
            b.momentum()
        );
        assert!(
            b.center_of_mass().length() < 1e-4,
            "{model:?}: com {:?}",
            b.center_of_mass()
        );
    }
}

#[cfg(feature = "parallel")]
fn house_scene_positions(threads: usize) -> Vec<Vector> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let mut world = classic_world();
        let mut params = FemParameters::classic();
        params.material.model = Model::NeoHookean;
        let h = world.effects.insert(classic_house(params));
        for _ in 0..40 {
            world.step();
        }
        world.effects[h].positions().to_vec()
    })
}

#[cfg(feature = "parallel")]
#[test]
fn determinism_one_vs_two_threads() {
    let a = house_scene_positions(1);
    let b = house_scene_positions(2);
    assert!(
        a.iter().zip(&b).all(|(p, q)| p.to_array() == q.to_array()),
        "positions differ"
    );
}

/// A soft block 1.2 x 0.5 x 1.2 m on a fixed floor at y = 0 (cells 0.2 m), settled.
fn soft_block(coupling: bool) -> (World, EffectHandle<FemBody>) {
    let mut world = World::new();
    floor(&mut world, 0.0);
    let mesh = TetMesh::cuboid(Vector::new(0.6, 0.25, 0.6), [6, 3, 6])
        .unwrap()
        .translated(Vector::new(0.0, 0.25 + 0.01, 0.0));
    let params = FemParameters {
        material: Material::from_young_poisson(5.0e4, 0.3)
            .unwrap()
            .with_model(Model::Corotated),
        substeps: 10,
        surface: SurfaceCoupling {
            enabled: coupling,
            ..SurfaceCoupling::default()
        },
        ..FemParameters::classic()
    };
    let h = world.effects.insert(
        FemBody::builder(mesh)
            .density(200.0)
            .parameters(params)
            .build()
            .unwrap(),
    );
    for _ in 0..60 {
        world.step();
    }
    (world, h)
}

fn top_under(b: &FemBody, r: Real) -> Real {
    b.positions()
        .iter()
        .filter(|p| p.x.abs() < r && p.z.abs() < r)
        .map(|p| p.y)
        .fold(Real::MIN, Real::max)
}

#[test]
fn a_dynamic_box_comes_to_rest_on_a_soft_block_and_compresses_it() {
    let (mut world, h) = soft_block(true);
    let free_top = top_under(&world.effects[h], 0.1);
    assert!(
        (free_top - 0.51).abs() < 0.02,
        "settled block top {free_top}"
    );
    // A 0.5 m box of 100 kg (800 kg/m³), just above the top.
    let (bh, _) = world.physics.insert(
        RigidBodyBuilder::dynamic().translation(Vector::new(0.0, free_top + 0.25 + 0.02, 0.0)),
        ColliderBuilder::cuboid(0.25, 0.25, 0.25).density(800.0),
    );
    let mut track = Vec::new();
    for _ in 0..360 {
        world.step();
        track.push(world.physics.bodies[bh].translation());
    }
    let b = &world.effects[h];
    assert!(b.health().is_active());
    let rb = &world.physics.bodies[bh];
    // At rest: over the last second the box moves less than 2 mm. (Its velocity read after a
    // step is not zero: it holds the support impulse rapier's gravity will use up.)
    let still = track[300..]
        .iter()
        .map(|p| (*p - track[359]).length())
        .fold(0.0, Real::max);
    assert!(still < 0.002, "box still moving: {still} m");
    let bottom = rb.translation().y - 0.25;
    let top = top_under(b, 0.2);
    // The block is compressed under the box...
    assert!(top < free_top - 0.005, "top {top} vs free {free_top}");
    // ...and the box rests on it: not sunk in (within 3 cm of the surface under it), at rest.
    assert!(
        (bottom - top).abs() < 0.03,
        "box bottom {bottom}, block top {top}"
    );
    assert!(bottom > 0.3, "far above the floor");
    let tilt = (rb.rotation() * Vector::Y).angle_between(Vector::Y);
    // The mesh's diagonal splits make the block slightly anisotropic: the box settles a few
    // centimetres off centre with a small tilt.
    assert!(tilt < 0.1, "level: {tilt} rad");
}

#[test]
fn a_ball_smaller_than_the_elements_does_not_fall_through() {
    for coupling in [true, false] {
        let (mut world, h) = soft_block(coupling);
        let top = top_under(&world.effects[h], 0.3);
        // Radius 5 cm against 20 cm elements, dropped from 30 cm above, between the vertices.
        let (bh, _) = world.physics.insert(
            RigidBodyBuilder::dynamic().translation(Vector::new(0.1, top + 0.3, 0.1)),
            ColliderBuilder::ball(0.05).density(2000.0),
        );
        let mut track = Vec::new();
        for _ in 0..300 {
            world.step();
            track.push(world.physics.bodies[bh].translation());
        }
        let ball = world.physics.bodies[bh].translation();
        let y = ball.y;
        if coupling {
            // The surface right around the ball (it may roll a little on the dent it makes).
            let top = world.effects[h]
                .positions()
                .iter()
                .filter(|p| (p.x - ball.x).abs() < 0.2 && (p.z - ball.z).abs() < 0.2)
                .map(|p| p.y)
                .fold(Real::MIN, Real::max);
            assert!((y - 0.05 - top).abs() < 0.03, "ball at {y}, surface {top}");
            assert!(
                ball.x.abs() < 0.6 && ball.z.abs() < 0.6,
                "still on the block: {ball:?}"
            );
            let still = track[240..]
                .iter()
                .map(|p| (p.y - track[299].y).abs())
                .fold(0.0, Real::max);
            assert!(still < 0.003, "ball still moving vertically: {still} m");
        } else {
            // Vertex tests alone cannot catch it: it falls into the block.
            assert!(
                y < top - 0.1,
                "without the surface coupling the ball sinks: {y} vs {top}"
            );
        }
    }
}

#[test]
fn surface_contact_balances_momentum() {
    // No gravity: a ball hits a free soft block; what the ball loses, the block gains.
    let mut world = World::new();
    world.physics.gravity = Vector::ZERO;
    let mesh = TetMesh::cuboid(Vector::new(0.5, 0.2, 0.5), [5, 2, 5]).unwrap();
    // Damping and Laplacian smoothing do not conserve momentum (they are drag): off.
    let params = FemParameters {
        material: Material::from_young_poisson(5.0e4, 0.3)
            .unwrap()
            .with_model(Model::NeoHookean),
        damping: 0.0,
        smoothing: Smoothing::OFF,
        ..FemParameters::classic()
    };
    let h = world.effects.insert(
        FemBody::builder(mesh)
            .density(100.0)
            .parameters(params)
            .build()
            .unwrap(),
    );
    let (bh, _) = world.physics.insert(
        RigidBodyBuilder::dynamic()
            .translation(Vector::new(0.05, 0.5, -0.05))
            .linvel(Vector::new(0.0, -2.0, 0.0)),
        ColliderBuilder::ball(0.06).density(3000.0),
    );
    let m_ball = world.physics.bodies[bh].mass();
    let p0 = m_ball * world.physics.bodies[bh].linvel();
    for _ in 0..60 {
        world.step();
    }
    let rb = &world.physics.bodies[bh];
    assert!(
        rb.linvel().y > -1.5,
        "the ball was stopped or bounced: {:?}",
        rb.linvel()
    );
    let p1 = m_ball * rb.linvel() + world.effects[h].momentum();
    assert!((p1 - p0).length() < 0.01 * p0.length(), "{p0:?} -> {p1:?}");
}

#[test]
fn bad_input_is_a_typed_error() {
    let mesh = TetMesh::cuboid(Vector::splat(0.5), [1, 1, 1]).unwrap();
    let n = mesh.num_vertices();
    assert!(matches!(
        FemBody::builder(mesh.clone())
            .masses(vec![1.0; n - 1])
            .build(),
        Err(PliantError::BadParameter {
            name: "masses.len()",
            ..
        })
    ));
    let mut masses = vec![1.0; n];
    masses[3] = -1.0;
    assert!(matches!(
        FemBody::builder(mesh.clone()).masses(masses).build(),
        Err(PliantError::NonPositiveMass { .. })
    ));
    assert!(matches!(
        FemBody::builder(mesh.clone()).density(0.0).build(),
        Err(PliantError::NonPositiveMass { .. })
    ));
    let params = FemParameters {
        substeps: 0,
        ..FemParameters::classic()
    };
    assert!(matches!(
        FemBody::builder(mesh.clone()).parameters(params).build(),
        Err(PliantError::BadParameter {
            name: "substeps",
            ..
        })
    ));
    let mut extra = mesh.positions().to_vec();
    extra.push(Vector::splat(3.0));
    let with_unused = TetMesh::new(extra, mesh.tets().to_vec()).unwrap();
    assert!(matches!(
        FemBody::builder(with_unused.clone()).build(),
        Err(PliantError::Degenerate { element: "vertex", index, .. }) if index == n
    ));
    assert!(FemBody::builder(with_unused.compacted()).build().is_ok());
    // A NaN set at run time stops the body; the world keeps stepping.
    let mut world = World::new();
    let h = world
        .effects
        .insert(FemBody::builder(mesh).build().unwrap());
    world.effects[h].velocities_mut()[2].x = Real::NAN;
    world.step();
    world.step();
    assert!(!world.effects[h].health().is_active());
    assert!(all_finite(&world.effects[h]));
}

/// Default masses come from a density (1000 kg/m³), not from the vertex count: a 0.5 m cube
/// weighs 125 kg at any mesh resolution.
#[test]
fn default_mass_is_from_density() {
    for cells in [2, 4, 6] {
        let mesh = TetMesh::cuboid(Vector::splat(0.25), [cells; 3]).unwrap();
        let b = FemBody::builder(mesh).build().unwrap();
        println!("0.5 m cube, {cells}³ cells: {:.3} kg", b.mass());
        assert!((b.mass() - 125.0).abs() < 1e-3 * 125.0, "{}", b.mass());
    }
    assert_eq!(pliant::fem::DEFAULT_DENSITY, 1000.0);
}
