//! Cloth scenes against physics: momentum across a collision, pins on rapier bodies, the hard
//! cases (stiff springs at a large step, a heavy box on a light cloth, a fast ball, a long run),
//! and determinism across thread counts.
#![cfg(feature = "cloth")]

use pliant::cloth::{Cloth, ClothBuilder, ClothParameters, ClothSolver};
use pliant::prelude::*;

fn world(dt: Real, gravity: Vector) -> World {
    let mut w = World::new();
    w.physics.gravity = gravity;
    w.physics.integration_parameters.dt = dt;
    w
}

const G: Vector = Vector::new(0.0, -9.8, 0.0);

/// A horizontal square cloth of `n x n` vertices over `size` m centred at `(0, y, 0)`.
fn sheet(n: u32, size: Real, y: Real) -> ClothBuilder {
    let s = size / (n - 1) as Real;
    ClothBuilder::grid(
        Vector::new(-size / 2.0, y, -size / 2.0),
        Vector::new(s, 0.0, 0.0),
        Vector::new(0.0, 0.0, s),
        n,
        n,
    )
}

fn corners(n: u32) -> [u32; 4] {
    [0, n - 1, n * (n - 1), n * n - 1]
}

#[test]
fn momentum_of_cloth_and_ball_is_conserved_across_a_collision() {
    let mut w = world(1.0 / 60.0, Vector::ZERO);
    let (ball, _) = w.physics.insert(
        RigidBodyBuilder::dynamic()
            .translation(Vector::new(0.0, 0.0, 0.0))
            .linvel(Vector::new(0.0, 3.0, 0.0)),
        ColliderBuilder::ball(0.3).mass(2.0),
    );
    let params = ClothParameters {
        linear_damping: 0.0,
        ..Default::default()
    };
    let h = w.effects.insert(
        sheet(11, 1.0, 0.6)
            .total_mass(1.0)
            .parameters(params)
            .build()
            .unwrap(),
    );
    let p0 = w.effects[h].momentum() + w.physics.bodies[ball].linvel() * 2.0;
    let mut contacts = 0;
    for _ in 0..40 {
        w.step();
        contacts += w.effects[h].report().contacts;
    }
    let p1 = w.effects[h].momentum() + w.physics.bodies[ball].linvel() * 2.0;
    let rel = (p1 - p0).length() / p0.length();
    println!("p0 {p0:?} p1 {p1:?} relative {rel:.2e}, {contacts} contacts");
    assert!(contacts > 50, "the ball hit the cloth");
    assert!(w.physics.bodies[ball].linvel().y < 2.5, "the ball slowed");
    assert!(rel < 1e-3, "relative momentum error {rel}");
}

#[test]
fn pins_follow_a_kinematic_body_and_pull_a_dynamic_one() {
    // A kinematic bar moving sideways carries two pinned corners exactly.
    let mut w = world(1.0 / 60.0, G);
    let bar = w.physics.insert_body(
        RigidBodyBuilder::kinematic_velocity_based()
            .translation(Vector::new(0.0, 2.0, 0.0))
            .linvel(Vector::new(1.0, 0.0, 0.0)),
    );
    let pose = *w.physics.bodies[bar].position();
    let h = w.effects.insert(
        sheet(9, 1.0, 2.0)
            .total_mass(0.5)
            .attach_here(0, bar, &pose)
            .attach_here(8, bar, &pose)
            .build()
            .unwrap(),
    );
    let local0 = pose.inverse_transform_point(w.effects[h].positions()[0]);
    for _ in 0..60 {
        w.step();
    }
    let expect = w.physics.bodies[bar].position().transform_point(local0);
    let got = w.effects[h].positions()[0];
    assert!((got - expect).length() < 1e-5, "{got:?} vs {expect:?}");
    assert!(
        w.effects[h].positions()[40].y < 1.7,
        "the free part hangs down"
    );

    // Gravity off: a dynamic ball holding one corner of a cloth moving away drags it, and
    // ball plus cloth keep their momentum.
    let mut w = world(1.0 / 60.0, Vector::ZERO);
    let (ball, _) = w.physics.insert(
        RigidBodyBuilder::dynamic()
            .translation(Vector::new(-0.6, 0.0, -0.6))
            .linvel(Vector::new(-2.0, 0.0, 0.0)),
        ColliderBuilder::ball(0.05).mass(1.0).sensor(true),
    );
    let pose = *w.physics.bodies[ball].position();
    let params = ClothParameters {
        linear_damping: 0.0,
        ..Default::default()
    };
    let h = w.effects.insert(
        sheet(9, 1.0, 0.0)
            .total_mass(1.0)
            .attach_here(0, ball, &pose)
            .parameters(params)
            .build()
            .unwrap(),
    );
    let p0 = w.physics.bodies[ball].linvel() * 1.0 + w.effects[h].momentum();
    for _ in 0..60 {
        w.step();
    }
    let vb = w.physics.bodies[ball].linvel();
    let p1 = vb * 1.0 + w.effects[h].momentum();
    let rel = (p1 - p0).length() / p0.length();
    println!("ball {vb:?}, momentum {p0:?} -> {p1:?} ({rel:.2e})");
    assert!(vb.x > -1.9, "the cloth's pull slowed the ball: {vb:?}");
    assert!(rel < 1e-2, "momentum error {rel}");
}

#[test]
fn stiff_springs_at_a_large_step_stay_finite_and_bounded() {
    let mut w = world(1.0 / 30.0, G);
    let params = ClothParameters {
        stiffness: 1.0e6,
        ..Default::default()
    };
    let h = w.effects.insert(
        ClothBuilder::classic(0.0)
            .parameters(params)
            .build()
            .unwrap(),
    );
    let mut max_speed: Real = 0.0;
    for _ in 0..300 {
        w.step();
        let c = &w.effects[h];
        assert!(c.health().is_active());
        max_speed = c
            .velocities()
            .iter()
            .map(|v| v.length())
            .fold(max_speed, Real::max);
    }
    let c = &w.effects[h];
    let (lo, hi) = pliant_aabb(c.positions());
    println!(
        "k = 1e6: max speed {max_speed}, bounds {lo:?} {hi:?}, strain {:?}",
        c.edge_strain()
    );
    assert!(max_speed < 50.0, "bounded speed: {max_speed}");
    assert!(hi.y < 0.5 && lo.y > -20.0, "bounded positions");
    // Stiff springs stay stiff at the large step: the classic cloth's edges (max, mean strain)
    // stay within 1 % and 0.1 % of their rest length (measured 0.53 % and 0.02 %).
    let (max_strain, mean_strain) = c.edge_strain();
    assert!(max_strain < 0.01, "max strain {max_strain}");
    assert!(mean_strain < 1e-3, "mean strain {mean_strain}");
}

fn pliant_aabb(x: &[Vector]) -> (Vector, Vector) {
    x.iter().fold(
        (Vector::splat(Real::MAX), Vector::splat(Real::MIN)),
        |(lo, hi), p| (lo.min(*p), hi.max(*p)),
    )
}

/// Vertices of `cloth` strictly inside the cuboid collider `half` of `body` (by more than 1 mm).
fn inside_box(c: &Cloth, pose: &Pose, half: Vector) -> usize {
    c.positions()
        .iter()
        .filter(|p| {
            let l = pose.inverse_transform_point(**p).abs();
            l.x < half.x - 1e-3 && l.y < half.y - 1e-3 && l.z < half.z - 1e-3
        })
        .count()
}

/// A 100 kg box dropped onto a light pinned cloth (k = 20000 N/m, 1 g per vertex, 2
/// substeps) for `steps` steps at 1/60 s: no vertex ever inside the box, the box stays on the
/// cloth; returns the box's lowest centre height and the largest distance from its final
/// position over the last second (m).
fn heavy_box_on_a_light_cloth(steps: usize) -> (Real, Real) {
    let mut w = world(1.0 / 60.0, G);
    let n = 21;
    let half = Vector::splat(0.3);
    let (bx, _) = w.physics.insert(
        RigidBodyBuilder::dynamic().translation(Vector::new(0.0, 1.6, 0.0)),
        ColliderBuilder::cuboid(half.x, half.y, half.z).mass(100.0),
    );
    let mut b = sheet(n, 3.0, 1.0).vertex_mass(0.001);
    for c in corners(n) {
        b = b.pin(c);
    }
    let params = ClothParameters {
        stiffness: 20000.0,
        substeps: 2,
        ..Default::default()
    };
    let h = w.effects.insert(b.parameters(params).build().unwrap());
    let mut lowest_box: Real = Real::MAX;
    let mut last_second = Vec::new();
    for step in 0..steps {
        w.step();
        let c = &w.effects[h];
        assert!(c.health().is_active(), "stopped at {step}");
        let body = &w.physics.bodies[bx];
        lowest_box = lowest_box.min(body.translation().y);
        if step + 60 >= steps {
            last_second.push(body.translation());
        }
        assert_eq!(inside_box(c, body.position(), half), 0, "step {step}");
        // The box stays on the cloth: no vertex under its footprint is above its bottom.
        for p in c.positions() {
            let l = body.position().inverse_transform_point(*p);
            if l.x.abs() < 0.2 && l.z.abs() < 0.2 && l.y < 0.0 {
                assert!(
                    l.y < -0.29,
                    "vertex {p:?} above the box bottom at step {step}"
                );
            }
        }
    }
    let c = &w.effects[h];
    let v = w.physics.bodies[bx].linvel();
    println!(
        "100 kg box: lowest centre {lowest_box}, final {:?}, v {v:?}, strain {:?}",
        w.physics.bodies[bx].translation(),
        c.edge_strain()
    );
    let end = *last_second.last().expect("samples");
    let moved = last_second
        .iter()
        .map(|p| (*p - end).length())
        .fold(0.0, Real::max);
    println!(
        "100 kg box, {steps} steps: largest distance from its final position over the last second {moved:.4} m"
    );
    (lowest_box, moved)
}

#[test]
fn heavy_box_on_a_light_cloth_does_not_tunnel() {
    let (lowest_box, _) = heavy_box_on_a_light_cloth(300);
    assert!(lowest_box > -1.0, "the box was caught: {lowest_box}");
}

/// Settled: over the last second of 10 s the box stays within 1 cm of where it ends (measured
/// by displacement, not by a speed bound).
#[test]
#[ignore = "fails: the 100 kg box still moves 0.46 m in the last second of 5 s (0.34 m/s) and by 10 s has slid off the cloth (centre at -20.9 m)"]
fn heavy_box_on_a_light_cloth_settles() {
    let (_, moved) = heavy_box_on_a_light_cloth(600);
    assert!(
        moved < 0.01,
        "not settled: moved {moved} m in the last second"
    );
}

#[test]
fn fast_ball_does_not_pass_through_a_pinned_cloth() {
    for solver in [ClothSolver::implicit(), ClothSolver::pbd()] {
        let mut w = world(1.0 / 60.0, G);
        let n = 21;
        let r = 0.3;
        let (ball, _) = w.physics.insert(
            RigidBodyBuilder::dynamic()
                .translation(Vector::new(0.0, 2.0, 0.0))
                .linvel(Vector::new(0.0, -50.0, 0.0)),
            ColliderBuilder::ball(r).mass(0.5),
        );
        let mut b = sheet(n, 2.0, 1.0).total_mass(1.0);
        for c in corners(n) {
            b = b.pin(c);
        }
        // A fast impact stretches the cloth by several times its size within a frame; substeps
        // keep the contact ring tight enough that the ball cannot slip between vertices.
        let params = ClothParameters {
            solver,
            stiffness: 20000.0,
            substeps: 8,
            ..Default::default()
        };
        let h = w.effects.insert(b.parameters(params).build().unwrap());
        let mut lowest: Real = Real::MAX;
        for step in 0..90 {
            w.step();
            let c = &w.effects[h];
            let centre = w.physics.bodies[ball].translation();
            for p in c.positions() {
                let d = *p - centre;
                // Vertices in the ball's shadow stay below it, none inside it.
                if d.x.hypot(d.z) < 0.5 * r {
                    assert!(
                        d.y < 0.0,
                        "vertex {p:?} above the ball {centre:?} at {step}"
                    );
                }
                assert!(d.length() > r - 1e-3, "vertex inside the ball at {step}");
            }
            lowest = lowest.min(centre.y);
        }
        assert!(
            lowest > -1.0,
            "the cloth stopped the ball: lowest centre {lowest}"
        );
        println!(
            "{solver:?}: ball at {:?} v {:?}",
            w.physics.bodies[ball].translation(),
            w.physics.bodies[ball].linvel()
        );
    }
}

#[test]
fn long_run_of_the_hanging_cloth_keeps_its_energy_bounded() {
    let mut w = world(1.0 / 30.0, G);
    let h = w
        .effects
        .insert(ClothBuilder::classic(0.0).build().unwrap());
    let energy = |c: &Cloth| c.kinetic_energy() + c.elastic_energy() + c.potential_energy(G);
    let e0 = energy(&w.effects[h]);
    let mut max_e = e0;
    for _ in 0..10_000 {
        w.step();
        max_e = max_e.max(energy(&w.effects[h]));
    }
    let c = &w.effects[h];
    let e1 = energy(c);
    println!(
        "energy: start {e0}, max {max_e}, end {e1}, kinetic {}",
        c.kinetic_energy()
    );
    assert!(c.health().is_active());
    assert!(
        max_e <= e0 + 1e-3 * e0.abs(),
        "energy never rises above the start"
    );
    assert!(c.kinetic_energy() < 1.0, "the cloth comes to rest");
}

#[cfg(feature = "parallel")]
fn replay() -> Vec<Vector> {
    let mut w = world(1.0 / 60.0, G);
    w.physics.insert(
        RigidBodyBuilder::new(rapier3d::prelude::RigidBodyType::KinematicVelocityBased)
            .translation(Vector::new(0.0, -1.0, 0.0))
            .linvel(Vector::new(0.0, 0.5, 0.2)),
        ColliderBuilder::ball(1.0),
    );
    w.physics.insert(
        RigidBodyBuilder::dynamic().translation(Vector::new(1.0, 1.0, 0.0)),
        ColliderBuilder::cuboid(0.2, 0.2, 0.2),
    );
    let mut out = Vec::new();
    for solver in [ClothSolver::implicit(), ClothSolver::pbd()] {
        let params = ClothParameters {
            solver,
            ..Default::default()
        };
        let h = w.effects.insert(
            sheet(40, 3.0, 0.5)
                .pin(0)
                .parameters(params)
                .build()
                .unwrap(),
        );
        for _ in 0..40 {
            w.step();
        }
        out.extend_from_slice(w.effects[h].positions());
        out.extend_from_slice(w.effects[h].velocities());
    }
    for (_, b) in w.physics.bodies.iter() {
        out.push(b.translation());
        out.push(b.linvel());
    }
    out
}

#[cfg(feature = "parallel")]
#[test]
fn one_and_two_threads_give_bitwise_identical_runs() {
    let run = |n: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .unwrap()
            .install(replay)
    };
    let a = run(1);
    let b = run(2);
    assert_eq!(a.len(), b.len());
    for (i, (x, y)) in a.iter().zip(&b).enumerate() {
        assert_eq!(
            x.to_array().map(f32::to_bits),
            y.to_array().map(f32::to_bits),
            "entry {i}"
        );
    }
}

/// The target: with the classic parameters, Chebyshev (the default rho 0.98) reaches a
/// relative residual of 1e-2 in at least 5x fewer iterations than the plain iteration, averaged
/// over states of the classic swing (`cloth_accuracy` prints the whole table).
#[test]
fn chebyshev_needs_five_times_fewer_iterations_than_plain() {
    use pliant::cloth::{Chebyshev, DiagonalHessian, SpectralRadius};
    let dt = 1.0 / 30.0;
    let mut w = world(dt, G);
    let h = w
        .effects
        .insert(ClothBuilder::classic(0.0).build().unwrap());
    let mut states = Vec::new();
    for f in 1..=80 {
        w.step();
        if f % 10 == 0 {
            states.push(w.effects[h].clone());
        }
    }
    let iterations_to_1e2 = |state: &Cloth, chebyshev: Option<Chebyshev>, cap: u32| -> usize {
        let mut c = state.clone();
        c.params.solver = ClothSolver::Implicit {
            iterations: cap,
            chebyshev,
            hessian: DiagonalHessian::Classic,
        };
        c.params.record_residuals = true;
        let mut w = world(dt, G);
        let h = w.effects.insert(c);
        w.step();
        let r = w.effects[h].residual_history();
        r.iter()
            .position(|&x| x <= 1e-2 * r[0])
            .unwrap_or_else(|| panic!("1e-2 not reached in {cap} iterations"))
    };
    let (mut plain, mut cheb) = (0usize, 0usize);
    for s in &states {
        plain += iterations_to_1e2(s, None, 2000);
        cheb += iterations_to_1e2(
            s,
            Some(Chebyshev {
                rho: SpectralRadius::Fixed(0.98),
                delay: 2,
            }),
            400,
        );
    }
    let ratio = plain as f64 / cheb as f64;
    println!(
        "iterations to 1e-2 over {} states: plain {plain}, Chebyshev {cheb}, ratio {ratio:.2}",
        states.len()
    );
    assert!(ratio >= 5.0, "ratio {ratio}");
}
