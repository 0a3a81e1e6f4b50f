//! The shallow-water effect against physics: volume conservation, Archimedes' draft, righting,
//! sinking, waves reaching a probe, stability over gamma and at high speed, no force out of
//! the water, bad input, non-finite containment, determinism across thread counts.
#![cfg(feature = "water")]

use pliant::prelude::*;
use pliant::water::{ShallowWater, ShallowWaterParameters, WaveCoefficients};
use pliant::{Health, PliantError};
use rapier3d::prelude::*;

/// A world with the classic pool (surface at y = 0, floor at y = -1), a fixed slab under its
/// floor and walls just outside its columns (x and z in [-5, 4.9]).
fn pool(params: ShallowWaterParameters) -> (World, EffectHandle<ShallowWater>) {
    let mut w = World::new();
    w.physics.insert(
        RigidBodyBuilder::fixed().translation(Vector::new(0.0, -1.5, 0.0)),
        ColliderBuilder::cuboid(6.0, 0.5, 6.0),
    );
    for (x, z, hx, hz) in [
        (-5.3, 0.0, 0.25, 5.5),
        (5.2, 0.0, 0.25, 5.5),
        (0.0, -5.3, 5.5, 0.25),
        (0.0, 5.2, 5.5, 0.25),
    ] {
        w.physics.insert(
            RigidBodyBuilder::fixed().translation(Vector::new(x, 0.0, z)),
            ColliderBuilder::cuboid(hx, 1.0, hz),
        );
    }
    let water = ShallowWater::classic_pool()
        .parameters(params)
        .build()
        .unwrap();
    let h = w.effects.insert(water);
    (w, h)
}

fn add_box(
    w: &mut World,
    half: Vector,
    density: Real,
    pos: Vector,
    rot: Rotation,
) -> RigidBodyHandle {
    w.physics
        .insert(
            RigidBodyBuilder::dynamic().pose(Pose::from_parts(pos, rot)),
            ColliderBuilder::cuboid(half.x, half.y, half.z).density(density),
        )
        .0
}

/// Mean surface height (world y) on the ring of columns between `r0` and `r1` metres from
/// `(x, z)`.
fn ring_level(water: &ShallowWater, x: Real, z: Real, r0: Real, r1: Real) -> Real {
    let g = water.grid();
    let (mut sum, mut n) = (0.0f64, 0);
    for j in 0..g.nz() {
        for i in 0..g.nx() {
            let (cx, cz) = g.column_xz(i, j);
            let d = ((cx - x).powi(2) + (cz - z).powi(2)).sqrt();
            if d >= r0 && d < r1 {
                sum += water.heights()[g.index(i, j)];
                n += 1;
            }
        }
    }
    g.floor() + (sum / n as f64) as Real
}

fn tilt(rot: Rotation) -> Real {
    (rot * Vector::Y).dot(Vector::Y).clamp(-1.0, 1.0).acos()
}

fn measure(w: &World, h: EffectHandle<ShallowWater>, name: &str) -> f64 {
    w.effects[h].diagnostics().measure(name).unwrap()
}

fn all_finite(w: &World) -> bool {
    w.physics.bodies.iter().all(|(_, b)| {
        b.translation().is_finite() && b.linvel().is_finite() && b.angvel().is_finite()
    })
}

/// The flat box of the floating tests: 1.2 x 0.5 x 1.2 m, wide enough to float upright at any
/// density (a cube of relative density between 0.21 and 0.79 would turn on its edge).
const FLAT: Vector = Vector::new(0.6, 0.25, 0.6);

#[test]
fn volume_is_conserved_over_ten_thousand_wave_steps() {
    // (a) No bodies at all, a rough surface: every column a different height.
    let mut w = World::new();
    let h = w
        .effects
        .insert(ShallowWater::classic_pool().build().unwrap());
    {
        let s = w.effects[h].state_mut();
        for (k, v) in s.heights.iter_mut().enumerate() {
            *v += 0.05 * ((k * 7919 % 1000) as f64 / 1000.0 - 0.5);
        }
        s.previous.clone_from(&s.heights);
    }
    let s0 = w.effects[h].height_sum();
    let start = w.effects[h].heights().to_vec();
    for _ in 0..1250 {
        w.step(); // 8 wave steps each
    }
    let rel = (w.effects[h].height_sum() - s0).abs() / s0;
    println!("rough surface, no bodies, 1e4 wave steps: relative change of sum h {rel:.2e}");
    assert!(rel < 1e-6, "rough surface: relative change {rel:e}");
    let moved = start
        .iter()
        .zip(w.effects[h].heights())
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(moved > 0.02, "the surface did not move: {moved}");

    // (b) A volume-preserving drop, with no bodies, and (c) with two floating boxes.
    for bodies in [false, true] {
        let (mut w, h) = pool(ShallowWaterParameters::classic());
        if bodies {
            add_box(
                &mut w,
                FLAT,
                500.0,
                Vector::new(-2.0, 0.0, 0.0),
                Rotation::IDENTITY,
            );
            add_box(
                &mut w,
                FLAT,
                700.0,
                Vector::new(2.0, 0.1, 1.0),
                Rotation::IDENTITY,
            );
        }
        let before = w.effects[h].height_sum();
        w.effects[h].drop_water(0.5, -1.0, 0.6, 0.3).unwrap();
        let after = w.effects[h].height_sum();
        assert!(
            (after - before).abs() < 1e-12 * before,
            "the drop changed the volume"
        );
        assert!(measure_now(&w.effects[h]) > 0.29);
        for _ in 0..1250 {
            w.step();
        }
        let rel = (w.effects[h].height_sum() - before).abs() / before;
        println!(
            "drop (change by the drop itself {:.1e}), bodies {bodies}, 1e4 wave steps: relative \
             change of sum h {rel:.2e}",
            (after - before).abs() / before
        );
        assert!(rel < 1e-6, "drop, bodies {bodies}: relative change {rel:e}");
        let d = measure(&w, h, "relative_volume_change");
        assert!(d.abs() < 1e-6, "{d}");
    }
}

/// Largest deviation from the rest depth right now.
fn measure_now(water: &ShallowWater) -> f64 {
    let h0 = water.rest_depth() as f64;
    water
        .heights()
        .iter()
        .map(|&h| (h - h0).abs())
        .fold(0.0, f64::max)
}

/// Archimedes: a box of density rho floats with draft rho / rho_w of its height, measured from
/// the surface around it.
#[test]
fn floating_box_draft_is_archimedes() {
    for density in [250.0, 500.0, 800.0] {
        let (mut w, h) = pool(ShallowWaterParameters::classic());
        let b = add_box(
            &mut w,
            FLAT,
            density,
            Vector::new(0.3, 0.2, -0.4),
            Rotation::IDENTITY,
        );
        for _ in 0..480 {
            w.step();
        }
        let rb = &w.physics.bodies[b];
        let level = ring_level(&w.effects[h], 0.3, -0.4, 1.3, 2.2);
        let bottom = rb.translation().y - FLAT.y;
        let draft = level - bottom;
        let expected = 2.0 * FLAT.y * density / 1000.0;
        let err = (draft - expected).abs() / expected;
        println!(
            "density {density}: draft {draft:.4} m, Archimedes {expected:.4} m, error {:.2} %",
            100.0 * err
        );
        assert!(
            err < 0.05,
            "density {density}: draft {draft:.4}, expected {expected:.4} ({:.1} %)",
            100.0 * err
        );
        assert!(
            rb.linvel().length() < 0.01,
            "still moving: {:?}",
            rb.linvel()
        );
        // The CG solves converged on every wave step of the last frame.
        assert_eq!(measure(&w, h, "cg_capped"), 0.0);
        // The CG residual reached the tolerance on the mask (recurrence residual, relative).
        let tol = ShallowWaterParameters::classic().cg.tolerance as f64;
        assert!(measure(&w, h, "cg_residual") <= tol * 1.0001);
        assert!(measure(&w, h, "cg_solves") == 8.0);
    }
}

#[test]
fn tilted_floating_box_rights_itself() {
    let (mut w, h) = pool(ShallowWaterParameters::classic());
    let rot = Rotation::from_axis_angle(Vector::new(0.3, 0.0, 1.0).normalize(), 25f32.to_radians());
    let b = add_box(&mut w, FLAT, 500.0, Vector::new(0.0, 0.0, 0.0), rot);
    assert!(tilt(rot) > 24f32.to_radians());
    let mut max_tilt: Real = 0.0;
    for f in 0..600 {
        w.step();
        if f > 240 {
            max_tilt = max_tilt.max(tilt(*w.physics.bodies[b].rotation()));
        }
    }
    let end = tilt(*w.physics.bodies[b].rotation()).to_degrees();
    println!(
        "tilted 25 deg: {end:.2} deg after 10 s, at most {:.2} deg after 4 s",
        max_tilt.to_degrees()
    );
    // What remains is the edge quantisation of the footprint (up to about 0.7 degrees at 4
    // sub-rays per axis, depending on where the box stands over the columns).
    assert!(end < 1.0, "still tilted by {end:.2} degrees");
    assert!(
        max_tilt.to_degrees() < 5.0,
        "rocked up to {:.1} degrees after 4 s",
        max_tilt.to_degrees()
    );
    assert!(w.effects[h].health().is_active());
}

/// A box twice as dense as water sinks to the floor steadily, rests there, and leaves no hole
/// in the surface above it.
#[test]
fn heavy_box_sinks_without_instability() {
    let (mut w, h) = pool(ShallowWaterParameters::classic());
    let half = Vector::splat(0.25);
    let b = add_box(
        &mut w,
        half,
        2000.0,
        Vector::new(1.0, 0.3, 0.5),
        Rotation::IDENTITY,
    );
    let s0 = w.effects[h].height_sum();
    let mut max_speed: Real = 0.0;
    let mut max_dev: f64 = 0.0;
    for _ in 0..360 {
        w.step();
        assert!(all_finite(&w));
        let rb = &w.physics.bodies[b];
        max_speed = max_speed.max(rb.linvel().length());
        assert!(rb.translation().y <= 0.31, "rose to {}", rb.translation().y);
        max_dev = max_dev.max(measure(&w, h, "max_deviation"));
    }
    let rb = &w.physics.bodies[b];
    println!(
        "density 2000: rests at y {:.4} (floor + half height -0.75), max speed {max_speed:.2} \
         m/s, max deviation {max_dev:.3} m, buoyancy {:.1} N (rho g V = 1226.3 N)",
        rb.translation().y,
        measure(&w, h, "buoyancy")
    );
    // Resting on the floor slab (top at y = -1).
    assert!(
        (rb.translation().y - (-1.0 + 0.25)).abs() < 0.02,
        "y {}",
        rb.translation().y
    );
    assert!(rb.linvel().length() < 0.02);
    // Free fall through 1.3 m would reach 5 m/s; water slows it.
    assert!(max_speed < 4.0, "max speed {max_speed}");
    // Bounded by the box's height while it goes in, and calm once it lies on the floor.
    assert!(max_dev < 0.5, "waves up to {max_dev} m");
    let calm = waves_away_from(&w.effects[h], 1.0, 0.5, 0.0);
    assert!(calm < 0.01, "still {calm} m waves");
    let rel = (w.effects[h].height_sum() - s0).abs() / s0;
    assert!(rel < 1e-6);
    // No hole over the sunken box: the surface above it is the surface around it.
    let above = w.effects[h].surface_at(1.0, 0.5).unwrap();
    let around = ring_level(&w.effects[h], 1.0, 0.5, 1.0, 2.0);
    assert!(
        (above - around).abs() < 0.01,
        "surface {above} over the box, {around} around"
    );
    // Buoyancy still acts on the submerged box: the weight of 0.125 m³ of water.
    let lift = measure(&w, h, "buoyancy");
    assert!(
        (lift - 1000.0 * 9.81 * 0.125).abs() < 0.03 * 1226.0,
        "buoyancy {lift}"
    );
}

/// A box dropped into the middle of the pool sends waves that reach a probe near the wall at
/// the wave speed `sqrt(rate) dx / dt_w = 3.39 m/s`, and not before.
#[test]
fn dropped_box_sends_waves_to_a_probe_near_the_wall() {
    let (mut w, h) = pool(ShallowWaterParameters::classic());
    add_box(
        &mut w,
        Vector::splat(0.25),
        500.0,
        Vector::new(0.0, 1.0, 0.0),
        Rotation::IDENTITY,
    );
    let dt = w.physics.integration_parameters.dt;
    let probe = (4.5, 0.0);
    let mut first: Option<Real> = None;
    let mut max_dev: Real = 0.0;
    for f in 0..240 {
        w.step();
        let y = w.effects[h].surface_at(probe.0, probe.1).unwrap();
        max_dev = max_dev.max(y.abs());
        if first.is_none() && y.abs() > 1e-3 {
            first = Some((f + 1) as Real * dt);
        }
    }
    // The box's bottom falls 0.75 m to the surface (0.39 s); the wave then runs 4.25 m.
    let expected: Real = (2.0 * 0.75 / 9.81f32).sqrt() + 4.25 / 3.394;
    let t = first.expect("no wave reached the probe");
    println!(
        "probe (4.5, 0): first wave at {t:.3} s (fall + 4.25 m at 3.39 m/s: {expected:.3} s), \
         largest {:.1} mm",
        max_dev * 1e3
    );
    assert!(
        t > 0.85 * expected && t < 1.3 * expected,
        "the wave arrived at {t:.2} s, expected about {expected:.2} s"
    );
    assert!(max_dev > 5e-3, "the wave at the probe is only {max_dev} m");
}

/// Largest |surface - rest| (m) on the columns farther than `r` from world `(x, z)`.
fn waves_away_from(water: &ShallowWater, x: Real, z: Real, r: Real) -> f64 {
    let g = water.grid();
    let h0 = water.rest_depth() as f64;
    let mut m: f64 = 0.0;
    for j in 0..g.nz() {
        for i in 0..g.nx() {
            let (cx, cz) = g.column_xz(i, j);
            if (cx - x).powi(2) + (cz - z).powi(2) > r * r {
                m = m.max((water.heights()[g.index(i, j)] - h0).abs());
            }
        }
    }
    m
}

/// Stable across the classic coupling's gamma, from none to all of the virtual heights at
/// every wave step (250 times the classic 0.004): finite, bounded, decaying, the volume kept,
/// and the box at its Archimedes draft whatever gamma (buoyancy reads the surface around it).
#[test]
fn stable_across_a_sweep_of_gamma() {
    for gamma in [0.0, 1e-3, 4e-3, 0.02, 0.1, 0.3, 1.0] {
        let params = ShallowWaterParameters {
            per_step: Some(WaveCoefficients {
                gamma,
                ..WaveCoefficients::classic()
            }),
            ..ShallowWaterParameters::classic()
        };
        let (mut w, h) = pool(params);
        let b = add_box(
            &mut w,
            FLAT,
            500.0,
            Vector::new(0.0, 0.3, 0.0),
            Rotation::IDENTITY,
        );
        w.effects[h].drop_water(-2.0, 2.0, 0.5, 0.2).unwrap();
        let s0 = w.effects[h].height_sum();
        let mut max_away: f64 = 0.0;
        for _ in 0..720 {
            w.step();
            assert!(all_finite(&w), "gamma {gamma}");
            let p = w.physics.bodies[b].translation();
            max_away = max_away.max(waves_away_from(&w.effects[h], p.x, p.z, 1.2));
        }
        assert!(w.effects[h].health().is_active(), "gamma {gamma}");
        {
            let p = w.physics.bodies[b].translation();
            let end = waves_away_from(&w.effects[h], p.x, p.z, 1.2);
            let d = ring_level(&w.effects[h], p.x, p.z, 1.3, 2.2) - (p.y - FLAT.y);
            println!(
                "gamma {gamma}: largest wave {max_away:.3} m, after 12 s {end:.4} m, draft \
                 {d:.4} m, volume {:.1e}",
                (w.effects[h].height_sum() - s0).abs() / s0
            );
        }
        // Bounded: no wave higher than the drop's (0.2 m) away from the box.
        assert!(max_away < 0.25, "gamma {gamma}: waves up to {max_away} m");
        let p = w.physics.bodies[b].translation();
        let end = waves_away_from(&w.effects[h], p.x, p.z, 1.2);
        assert!(end < 0.02, "gamma {gamma}: still {end} m waves after 12 s");
        let rel = (w.effects[h].height_sum() - s0).abs() / s0;
        assert!(rel < 1e-6, "gamma {gamma}: volume {rel:e}");
        let rb = &w.physics.bodies[b];
        let draft = ring_level(&w.effects[h], p.x, p.z, 1.3, 2.2) - (p.y - FLAT.y);
        assert!(
            (draft - 0.25).abs() < 0.0125,
            "gamma {gamma}: draft {draft}"
        );
        assert!(tilt(*rb.rotation()) < 2f32.to_radians(), "gamma {gamma}");
    }
}

/// A body lifted out of the water feels no force from it, and costs nothing: no ray cast,
/// no solve. The floating box, gravity switched off, is sent up out of the water (and then a
/// second one sideways out of the pool); once clear, its linear velocity stays bitwise
/// constant.
#[test]
fn body_out_of_the_water_feels_no_force() {
    for (v, clear_x) in [
        (Vector::new(0.0, 1.5, 0.0), None),
        (Vector::new(6.0, 0.6, 0.0), Some(5.6)),
    ] {
        let (mut w, h) = pool(ShallowWaterParameters::classic());
        let b = add_box(
            &mut w,
            FLAT,
            500.0,
            Vector::new(3.5, 0.0, 0.0),
            Rotation::IDENTITY,
        );
        // No walls in the way of the sideways exit.
        for (_, c) in w.physics.colliders.iter_mut() {
            if c.shape()
                .as_cuboid()
                .is_some_and(|q| q.half_extents.y == 1.0)
            {
                c.set_enabled(false);
            }
        }
        for _ in 0..120 {
            w.step();
        }
        assert!(measure(&w, h, "buoyancy") > 0.0);
        let rb = &mut w.physics.bodies[b];
        rb.set_gravity_scale(0.0, true);
        rb.set_linvel(v, true);
        let mut clear_since = None;
        for f in 0..120 {
            w.step();
            let rb = &w.physics.bodies[b];
            let p = rb.translation();
            let top_of_water = w.effects[h].grid().floor() + measure(&w, h, "max_height") as Real;
            let clear = match clear_x {
                None => p.y - FLAT.y > top_of_water + 0.05,
                Some(x) => p.x - FLAT.x > x,
            };
            if clear && clear_since.is_none() {
                clear_since = Some((f, rb.linvel()));
            }
            // (The angular velocity of a spinning box changes by itself: rapier's torque-free
            // rotation of a non-spherical body.)
            if let Some((_, lin)) = clear_since {
                assert_eq!(rb.linvel(), lin, "pushed after leaving the water");
                assert_eq!(measure(&w, h, "buoyancy"), 0.0);
                assert_eq!(measure(&w, h, "lines_cast"), 0.0);
                assert_eq!(measure(&w, h, "colliders_touching"), 0.0);
            }
        }
        let (f, ..) = clear_since.expect("never left the water");
        assert!(f < 90, "left the water only at frame {f}");
    }
}

/// A box thrown into the pool at 20 m/s hits the floor, comes up and floats; everything
/// stays finite and the water keeps its volume.
#[test]
fn body_thrown_in_at_20_m_per_s_stays_finite() {
    let (mut w, h) = pool(ShallowWaterParameters::classic());
    let b = add_box(
        &mut w,
        Vector::splat(0.3),
        500.0,
        Vector::new(-1.0, 1.0, 0.0),
        Rotation::IDENTITY,
    );
    w.physics.bodies[b].set_linvel(Vector::new(6.0, -19.0, 0.0), true);
    let s0 = w.effects[h].height_sum();
    let mut max_dev: f64 = 0.0;
    for _ in 0..480 {
        w.step();
        assert!(all_finite(&w));
        max_dev = max_dev.max(measure(&w, h, "max_deviation"));
    }
    assert!(w.effects[h].health().is_active());
    assert!(w.effects[h].heights().iter().all(|v| v.is_finite()));
    assert!(max_dev < 1.0, "waves up to {max_dev} m");
    let rel = (w.effects[h].height_sum() - s0).abs() / s0;
    assert!(rel < 1e-6, "{rel:e}");
    let rb = &w.physics.bodies[b];
    let p = rb.translation();
    println!(
        "thrown at 20 m/s: waves up to {max_dev:.3} m, volume {:.1e}, after 8 s at {p:?}, \
         speed {:.3} m/s",
        (w.effects[h].height_sum() - s0).abs() / s0,
        rb.linvel().length()
    );
    assert!(p.x.abs() < 5.0 && p.z.abs() < 5.0, "left the pool: {p:?}");
    let level = w.effects[h]
        .surface_at(p.x.clamp(-4.8, 4.8), p.z.clamp(-4.8, 4.8))
        .unwrap();
    assert!(
        (p.y - level).abs() < 0.35,
        "not floating: y {} at level {level}",
        p.y
    );
    assert!(rb.linvel().length() < 0.5, "{:?}", rb.linvel());
}

/// Kinematic and fixed colliders push the water too: a kinematic paddle moved through the pool
/// makes waves, a fixed pillar stands in it; the volume is kept.
#[test]
fn moving_kinematic_body_makes_waves() {
    let (mut w, h) = pool(ShallowWaterParameters::classic());
    let (paddle, _) = w.physics.insert(
        RigidBodyBuilder::kinematic_position_based().translation(Vector::new(-3.0, 0.0, 0.0)),
        ColliderBuilder::cuboid(0.1, 0.5, 1.0),
    );
    w.physics.insert(
        RigidBodyBuilder::fixed().translation(Vector::new(2.0, 0.0, 2.0)),
        ColliderBuilder::cylinder(1.5, 0.3),
    );
    let s0 = w.effects[h].height_sum();
    let dt = w.physics.integration_parameters.dt;
    let mut ahead: Real = 0.0;
    for f in 0..120 {
        let x = -3.0 + 1.5 * (f + 1) as Real * dt;
        w.physics.bodies[paddle].set_next_kinematic_translation(Vector::new(x, 0.0, 0.0));
        w.step();
        ahead = ahead.max(w.effects[h].surface_at(x + 0.4, 0.0).unwrap());
        assert_eq!(measure(&w, h, "colliders_touching"), 2.0);
    }
    println!("kinematic paddle at 1.5 m/s: bow wave {ahead:.3} m");
    assert!(ahead > 0.01, "no bow wave: {ahead}");
    assert_eq!(
        measure(&w, h, "buoyancy"),
        0.0,
        "forces on non-dynamic bodies"
    );
    let rel = (w.effects[h].height_sum() - s0).abs() / s0;
    assert!(rel < 1e-6);
}

#[test]
fn bad_input_is_named() {
    let err = |b: pliant::water::ShallowWaterBuilder| match b.build() {
        Err(PliantError::BadParameter { name, .. }) => name,
        Err(PliantError::NonFinite { what, .. }) => what,
        other => panic!("{:?}", other.map(|_| ())),
    };
    assert_eq!(err(ShallowWater::builder(1, 10, 0.1)), "nx");
    assert_eq!(err(ShallowWater::builder(10, 10, -0.1)), "spacing");
    assert_eq!(
        err(ShallowWater::builder(10, 10, 0.1).rest_depth(-1.0)),
        "rest_depth"
    );
    assert_eq!(
        err(ShallowWater::builder(10, 10, 0.1).origin(Vector::new(0.0, Real::NAN, 0.0))),
        "origin"
    );
    let bad_rate = ShallowWaterParameters {
        per_step: Some(WaveCoefficients {
            rate: 0.7,
            ..WaveCoefficients::classic()
        }),
        ..ShallowWaterParameters::classic()
    };
    assert_eq!(
        err(ShallowWater::classic_pool().parameters(bad_rate)),
        "per_step.rate"
    );
    let bad_speed = ShallowWaterParameters {
        wave_speed: 0.0,
        ..Default::default()
    };
    assert_eq!(
        err(ShallowWater::classic_pool().parameters(bad_speed)),
        "wave_speed"
    );
    let bad_courant = ShallowWaterParameters {
        courant: 0.8,
        ..Default::default()
    };
    assert_eq!(
        err(ShallowWater::classic_pool().parameters(bad_courant)),
        "courant"
    );
    let mut water = ShallowWater::classic_pool().build().unwrap();
    assert!(matches!(
        water.drop_water(50.0, 0.0, 0.5, 0.1),
        Err(PliantError::BadParameter { name: "radius", .. })
    ));
    assert!(matches!(
        water.drop_water(0.0, 0.0, 0.0, 0.1),
        Err(PliantError::BadParameter { name: "radius", .. })
    ));
    assert!(matches!(
        water.push_water(0.0, 0.0, 0.5, Real::NAN),
        Err(PliantError::BadParameter { name: "speed", .. })
    ));
    assert!(matches!(
        water.drop_water(Real::NAN, 0.0, 0.5, 0.1),
        Err(PliantError::NonFinite { .. })
    ));
}

/// A non-finite height stops the water; its heights go back to the last finite ones, at rest;
/// it then pushes nothing, and the world keeps stepping.
#[test]
fn non_finite_height_stops_the_water() {
    let (mut w, h) = pool(ShallowWaterParameters::classic());
    let b = add_box(
        &mut w,
        FLAT,
        500.0,
        Vector::new(0.0, 0.0, 0.0),
        Rotation::IDENTITY,
    );
    for _ in 0..59 {
        w.step();
    }
    // The state the last stepped frame begins from: what the stop rolls back to.
    let begun = w.effects[h].heights().to_vec();
    w.step();
    w.effects[h].state_mut().heights[5050] = f64::NAN;
    let v0 = w.physics.bodies[b].linvel().y;
    w.step();
    assert!(
        matches!(w.effects[h].health(), Health::Stopped { step: 60, .. }),
        "{:?}",
        w.effects[h].health()
    );
    assert_eq!(w.effects[h].steps(), 60);
    let state = w.effects[h].state();
    assert!(state.heights.iter().all(|v| v.is_finite()));
    assert_eq!(state.heights, begun);
    assert_eq!(state.previous, state.heights, "at rest");
    assert!(measure(&w, h, "volume").is_finite());
    // In free fall now: gravity alone.
    let v1 = w.physics.bodies[b].linvel().y;
    let dt = w.physics.integration_parameters.dt;
    assert!((v1 - v0 + 9.81 * dt).abs() < 1e-4, "{v0} -> {v1}");
    for _ in 0..30 {
        w.step();
    }
    assert!(all_finite(&w));
}

/// A frame whose heights turn non-finite (an edit near `f64::MAX` that overflows in the wave
/// step) stops the water with its heights back where the frame began, finite and at rest.
#[test]
fn heights_are_finite_after_a_stop() {
    let (mut w, h) = pool(ShallowWaterParameters::classic());
    w.effects[h].drop_water(0.0, 0.0, 0.5, 0.1).unwrap();
    for _ in 0..10 {
        w.step();
    }
    let s = w.effects[h].state_mut();
    s.heights[5050] = 1.7e308;
    s.previous[5050] = -1.7e308;
    let begun = s.heights.clone();
    w.step();
    match w.effects[h].health() {
        Health::Stopped { reason, .. } => assert_eq!(reason, "the heights turned non-finite"),
        other => panic!("{other:?}"),
    }
    let state = w.effects[h].state();
    assert!(state.heights.iter().all(|v| v.is_finite()));
    assert_eq!(state.heights, begun);
    assert_eq!(state.previous, state.heights, "at rest");
    // Stopped for good: further steps change nothing.
    w.step();
    assert_eq!(w.effects[h].heights(), &begun[..]);
}

/// A parameter set out of range between steps stops the water at the next step, with the
/// reason naming it; the heights stay finite, at rest.
#[test]
fn bad_parameters_between_steps_stop_the_water() {
    let (mut w, h) = pool(ShallowWaterParameters::classic());
    w.effects[h].drop_water(0.0, 0.0, 0.5, 0.1).unwrap();
    for _ in 0..10 {
        w.step();
    }
    let before = w.effects[h].heights().to_vec();
    w.effects[h].params.courant = 0.9;
    w.step();
    match w.effects[h].health() {
        Health::Stopped { reason, step } => {
            assert!(reason.starts_with("bad parameters: "), "{reason}");
            assert!(reason.contains("courant"), "{reason}");
            assert_eq!(*step, 10);
        }
        other => panic!("{other:?}"),
    }
    assert!(w.effects[h].diagnostics().health == *w.effects[h].health());
    let state = w.effects[h].state();
    assert_eq!(state.heights, before);
    assert_eq!(state.previous, state.heights, "at rest");
}

/// The pool_ripples scene for `frames` frames: heights and body poses.
fn ripples(frames: usize) -> (Vec<f64>, Vec<Pose>) {
    let (mut w, h) = pool(ShallowWaterParameters::classic());
    let cube = Vector::splat(0.5);
    let a = add_box(
        &mut w,
        cube,
        500.0,
        Vector::new(0.0, 0.0, 0.0),
        Rotation::IDENTITY,
    );
    let b = add_box(
        &mut w,
        cube,
        500.0,
        Vector::new(-2.12, 0.0, 0.0),
        Rotation::IDENTITY,
    );
    w.effects[h].drop_water(2.0, -2.0, 0.5, 0.3).unwrap();
    w.effects[h].push_water(-2.0, 2.5, 0.4, -0.5).unwrap();
    for f in 0..frames {
        let rb = &mut w.physics.bodies[a];
        rb.reset_forces(true);
        if f > 30 {
            rb.add_force(Vector::new(150.0, 0.0, 40.0), true);
        }
        w.step();
    }
    let poses = [a, b]
        .iter()
        .map(|&x| *w.physics.bodies[x].position())
        .collect();
    (w.effects[h].heights().to_vec(), poses)
}

#[test]
fn replays_bitwise_and_across_thread_counts() {
    let frames = 150;
    let one = ripples(frames);
    assert_eq!(one, ripples(frames), "two runs differ");
    #[cfg(feature = "parallel")]
    {
        let pool = |n| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .unwrap()
        };
        let a = pool(1).install(|| ripples(frames));
        let b = pool(2).install(|| ripples(frames));
        assert_eq!(a, b, "1 and 2 threads differ");
        assert_eq!(a, one);
    }
}

/// The water surface goes into the frame (mesh sequences, previews) as one mesh of kind
/// `Water`: a vertex per column at the surface, two triangles per cell facing up.
#[test]
fn frame_has_the_water_surface() {
    use pliant::export::MeshKind;
    let (mut w, h) = pool(ShallowWaterParameters::classic());
    add_box(
        &mut w,
        FLAT,
        500.0,
        Vector::new(1.0, 0.2, 0.0),
        Rotation::IDENTITY,
    );
    w.effects[h].drop_water(-1.0, 1.0, 0.5, 0.2).unwrap();
    for _ in 0..10 {
        w.step();
    }
    let frame = pliant::export::Frame::of(&w);
    let water: Vec<_> = frame
        .meshes
        .iter()
        .filter(|m| m.kind == MeshKind::Water)
        .collect();
    assert_eq!(water.len(), 1);
    let m = water[0];
    m.validate().unwrap();
    let g = *w.effects[h].grid();
    assert_eq!(m.positions.len(), g.len());
    assert_eq!(m.triangles.len(), 2 * (g.nx() - 1) * (g.nz() - 1));
    for (k, p) in m.positions.iter().enumerate() {
        let (i, j) = g.cell(k);
        let y = g.floor() + w.effects[h].heights()[k] as Real;
        assert_eq!(*p, Vector::new(g.column_xz(i, j).0, y, g.column_xz(i, j).1));
    }
    for t in &m.triangles {
        let [a, b, c] = t.map(|v| m.positions[v as usize]);
        assert!((b - a).cross(c - a).y > 0.0, "a triangle faces down");
    }
    // The box is in the frame too, as a collider.
    assert!(frame.meshes.iter().any(|m| m.kind == MeshKind::Collider));
}

/// A body already in the water at the start feels it from the very first frame (rapier's broad
/// phase is empty before its first step; the first frame's queries scan the colliders).
#[test]
fn first_frame_sees_a_body_in_the_water() {
    let (mut w, h) = pool(ShallowWaterParameters::classic());
    let b = add_box(
        &mut w,
        FLAT,
        500.0,
        Vector::new(0.0, 0.0, 0.0),
        Rotation::IDENTITY,
    );
    w.step();
    let weight = w.physics.bodies[b].mass() * 9.81;
    let lift = measure(&w, h, "buoyancy") as Real;
    // Floating at its Archimedes draft already: buoyancy equals weight.
    assert!(
        (lift - weight).abs() < 0.02 * weight,
        "{lift} N against {weight} N"
    );
    assert!(w.physics.bodies[b].linvel().y.abs() < 0.01);
}

/// `wave_steps = 0` freezes the water: the heights do not change, and bodies still float on
/// the frozen surface.
#[test]
fn zero_wave_steps_freeze_the_water() {
    let params = ShallowWaterParameters {
        per_step: Some(WaveCoefficients {
            wave_steps: 0,
            ..WaveCoefficients::classic()
        }),
        ..ShallowWaterParameters::classic()
    };
    let (mut w, h) = pool(params);
    w.effects[h].drop_water(2.0, 2.0, 0.5, 0.2).unwrap();
    let b = add_box(
        &mut w,
        FLAT,
        500.0,
        Vector::new(-1.0, 0.1, -1.0),
        Rotation::IDENTITY,
    );
    let frozen = w.effects[h].heights().to_vec();
    for _ in 0..300 {
        w.step();
    }
    assert_eq!(w.effects[h].heights(), &frozen[..]);
    let y = w.physics.bodies[b].translation().y;
    assert!(y.abs() < 0.01, "not floating at its draft: centre at {y}");
    assert_eq!(measure(&w, h, "cg_solves"), 0.0);
}
