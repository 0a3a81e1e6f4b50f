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
/// the surface around it, and the pool rises by the volume it displaces.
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
        // The water pushed out from under it raises the pool by its displaced volume (its mass
        // over the water's density) within 2 %.
        let water = &w.effects[h];
        let area = water.grid().len() as f64 * (water.grid().spacing() as f64).powi(2);
        let rise = ring_level(water, 0.3, -0.4, 1.5, 3.5) as f64;
        let displaced = rb.mass() as f64 / 1000.0;
        let e = rise * area / displaced - 1.0;
        println!(
            "  level rise {:.3} mm, displaced volume / pool area {:.3} mm ({:+.2} %)",
            rise * 1e3,
            displaced / area * 1e3,
            e * 1e2
        );
        assert!(
            e.abs() < 0.02,
            "density {density}: level rise {:+.2} %",
            e * 1e2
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
    // The surface around the body (under it the water stands at its bottom: a cube of
    // density 500 floats on an edge, its bottom 0.42 m below its centre).
    let level = ring_level(&w.effects[h], p.x, p.z, 1.0, 2.0);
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

// ---------------------------------------------------------------------------------------------
// Physical units: the same water at any frame rate and spacing.

/// The pool of [`pool`] (x and z in `[-5, 4.9]`, floor at -1, water 1 m deep, the walls and
/// slab) with columns `spacing` metres apart, stepped at `hz`.
fn pool_at(
    spacing: Real,
    hz: Real,
    params: ShallowWaterParameters,
) -> (World, EffectHandle<ShallowWater>) {
    let (mut w, _) = pool(ShallowWaterParameters::classic());
    // Replace the classic water by one of the given spacing over the same extent.
    w.effects = EffectSet::new();
    let n = (9.9 / spacing).round() as usize + 1;
    let water = ShallowWater::builder(n, n, spacing)
        .origin(Vector::new(-5.0, -1.0, -5.0))
        .parameters(params)
        .build()
        .unwrap();
    let h = w.effects.insert(water);
    w.physics.integration_parameters.dt = 1.0 / hz;
    (w, h)
}

/// The surface's mean deviation from the still surface (world y 0) over the disc of radius
/// `r` around `(x, z)` (m), sampled every 2.5 cm (`surface_at`, bilinear between columns), so
/// the same on any grid; `r = 0` is the point.
fn probe(water: &ShallowWater, x: Real, z: Real, r: Real) -> f64 {
    let n = (r / 0.025).round() as i32;
    let (mut sum, mut count) = (0.0f64, 0);
    for a in -n..=n {
        for b in -n..=n {
            if a * a + b * b <= n * n {
                let (px, pz) = (x + 0.025 * a as Real, z + 0.025 * b as Real);
                sum += water.surface_at(px, pz).unwrap() as f64;
                count += 1;
            }
        }
    }
    sum / count as f64
}

/// What a probe saw of a box's first wave.
#[allow(dead_code)] // read through Debug in failure messages
#[derive(Debug)]
struct FirstWave {
    /// When the probe's deviation first rose above the threshold (s, interpolated between
    /// frames).
    arrival: f64,
    /// When the deviation reached its first peak (s, parabola through the three frames around
    /// it).
    peak_time: f64,
    /// The deviation at that peak (m, the parabola's top).
    peak: f64,
    /// The lowest the box's centre went (m, world y; the still surface at 0).
    plunge: f64,
}

/// Arrival threshold of the first wave at the probe (m above the still surface; about 7 % of
/// the wave's crest there).
const ARRIVAL: f64 = 2.0e-3;

/// A 1.5 x 0.5 x 1.5 m box of density 800 let go with its bottom 5 cm above the surface at
/// `(-2.5, 0)` in the pool of `spacing` stepped at `hz`, the probe of radius `r` at `(1.5, 0)`
/// (4 m from the box's centre, 3.25 m from its edge) read every frame for 2 s: the probe's
/// first wave. Arrival: the first time the probe's deviation exceeds [`ARRIVAL`], linearly
/// interpolated between the two frames around it. First peak: the first frame after the
/// arrival higher than both its neighbours, refined by the parabola through the three
/// (time and height).
fn box_wave(spacing: Real, hz: Real, r: Real) -> FirstWave {
    box_wave_with(spacing, hz, r, ShallowWaterParameters::default())
}

/// [`box_wave`] with the given parameters.
fn box_wave_with(spacing: Real, hz: Real, r: Real, params: ShallowWaterParameters) -> FirstWave {
    let (mut w, h) = pool_at(spacing, hz, params);
    let body = add_box(
        &mut w,
        Vector::new(0.75, 0.25, 0.75),
        800.0,
        Vector::new(-2.5, 0.3, 0.0),
        Rotation::IDENTITY,
    );
    let frames = (2.0 * hz).round() as usize;
    let mut series = vec![(0.0, 0.0)];
    let mut plunge = f64::INFINITY;
    for f in 0..frames {
        w.step();
        plunge = plunge.min(w.physics.bodies[body].translation().y as f64);
        let y = probe(&w.effects[h], 1.5, 0.0, r);
        series.push(((f + 1) as f64 / hz as f64, y));
    }
    assert!(w.effects[h].health().is_active());
    let k = series
        .iter()
        .position(|&(_, d)| d > ARRIVAL)
        .expect("no wave reached the probe");
    let ((t0, d0), (t1, d1)) = (series[k - 1], series[k]);
    let arrival = t0 + (t1 - t0) * (ARRIVAL - d0) / (d1 - d0);
    let m = (k..series.len() - 1)
        .find(|&m| series[m].1 >= series[m - 1].1 && series[m].1 > series[m + 1].1)
        .expect("no peak");
    let (ya, yb, yc) = (series[m - 1].1, series[m].1, series[m + 1].1);
    let s = 0.5 * (ya - yc) / (ya - 2.0 * yb + yc);
    FirstWave {
        arrival,
        peak_time: series[m].0 + s / hz as f64,
        peak: yb - 0.25 * (ya - yc) * s,
        plunge,
    }
}

/// The water in physical units is the same water at any frame rate and spacing: a dropped
/// box's first wave reaches a probe at the same time and with the same height at 30, 60 and
/// 120 Hz, on 0.1 m and on 0.05 m columns over the same pool, within 5 % of the 60 Hz, 0.1 m
/// run (default parameters: 1 to 4 wave steps per frame by the Courant rule).
///
/// The probe is the mean surface over a disc of 0.4 m radius (a small buoy; sampled every
/// 2.5 cm, the same on both grids): the box's edges also send waves a few columns long, which
/// the two grids resolve differently and which are not what is compared. A point probe is
/// printed beside it and held to 15 %.
///
/// Measured (0.4 m probe, first peak): 27.34 / 27.89 / 28.68 mm at 30 / 60 / 120 Hz on 0.1 m
/// columns, 28.91 / 28.57 / 28.33 mm on 0.05 m (at most 3.7 % off; the point probe 3.3 %), the
/// box's centre down to -0.242 / -0.228 / -0.218 m on 0.1 m. With
/// [`FrameCoupling::Held`](pliant::water::FrameCoupling::Held) (the classic coupling) the first
/// peaks are 26.14 / 27.76 / 28.69 mm and 29.44 mm on 0.05 m at 60 Hz (-5.8 %, +6.1 %), the box
/// down to -0.297 / -0.250 / -0.227 m. The spacing part is the waves': the box's path of the
/// 0.1 m, 60 Hz run replayed by a kinematic box makes a wave 10 % higher on 0.05 m columns
/// (30.9 against 28.1 mm, highest probe reading in the first 1.33 s; 7.8 % with `Held`), and the
/// dynamic box on 0.05 m plunges 2.6 cm less (-0.202 m), which makes up most of it.
#[test]
fn first_wave_is_the_same_at_any_frame_rate_and_spacing() {
    let runs = [
        (0.1, 60.0),
        (0.1, 30.0),
        (0.1, 120.0),
        (0.05, 60.0),
        (0.05, 30.0),
        (0.05, 120.0),
    ];
    let mut failures = Vec::new();
    for (r, tolerance) in [(0.4, 0.05), (0.0, 0.15)] {
        let reference = box_wave(0.1, 60.0, r);
        println!(
            "probe of radius {r} m (tolerance {:.0} %): dx, Hz, arrival (s), first peak (s), \
             first peak (mm), each against 60 Hz, 0.1 m",
            tolerance * 1e2
        );
        let mut worst: f64 = 0.0;
        for &(dx, hz) in &runs {
            let fw = box_wave(dx, hz, r);
            let rel = |a: f64, b: f64| (a - b) / b;
            let (ea, et, ep) = (
                rel(fw.arrival, reference.arrival),
                rel(fw.peak_time, reference.peak_time),
                rel(fw.peak, reference.peak),
            );
            println!(
                "  {dx:.2} m {hz:>5} Hz: {:.4} ({:+.1} %), {:.4} ({:+.1} %), {:.2} ({:+.1} %); \
                 box centre down to {:.3} m",
                fw.arrival,
                ea * 1e2,
                fw.peak_time,
                et * 1e2,
                fw.peak * 1e3,
                ep * 1e2,
                fw.plunge
            );
            assert!(fw.peak > 10.0 * ARRIVAL, "{fw:?}");
            for (what, e) in [("arrival", ea), ("peak time", et), ("peak", ep)] {
                if e.abs() > tolerance {
                    failures.push(format!(
                        "{what} at {dx} m, {hz} Hz (probe radius {r}): {:+.1} %",
                        e * 1e2
                    ));
                }
                worst = worst.max(e.abs());
            }
        }
        println!("  largest difference {:.1} %", worst * 1e2);
    }
    // Every run printed first, then held to its tolerance.
    assert!(failures.is_empty(), "{failures:#?}");
}

/// The drag is the same at any frame rate ([`FrameCoupling::Predicted`], the default): a
/// 0.4 m cube as dense as the water, fully under (its buoyancy is its weight), launched at
/// 1 m/s along x and 0.5 m/s down, slows like `exp(-k t)` with the drag's rates (`k` 1 /s
/// horizontal, 3 /s vertical, default) at 30, 60 and 120 Hz: both velocities after 0.5 s
/// within 0.1 % of it (measured 0.00 %). With `Held` the same cube keeps 2.2 / 4.2 / 7.9 % more
/// of its horizontal speed, and 5.4 / 10.6 / 20.8 % more of its vertical one, at 120 / 60 /
/// 30 Hz than the drag asks (printed, not asserted).
///
/// [`FrameCoupling::Predicted`]: pliant::water::FrameCoupling::Predicted
#[test]
fn drag_slows_a_body_the_same_at_any_frame_rate() {
    use pliant::water::FrameCoupling;
    for coupling in [FrameCoupling::Predicted, FrameCoupling::Held] {
        for hz in [30.0, 60.0, 120.0] {
            let p = ShallowWaterParameters {
                frame_coupling: coupling,
                sleep: Sleep::OFF,
                ..ShallowWaterParameters::default()
            };
            let (mut w, _) = pool_at(0.1, hz, p);
            let body = add_box(
                &mut w,
                Vector::new(0.2, 0.2, 0.2),
                1000.0,
                Vector::new(-1.0, -0.4, 0.0),
                Rotation::IDENTITY,
            );
            w.physics.bodies[body].set_linvel(Vector::new(1.0, -0.5, 0.0), true);
            let frames = (0.5 * hz).round() as usize;
            for _ in 0..frames {
                w.step();
            }
            let v = w.physics.bodies[body].linvel();
            let t = frames as f64 / hz as f64;
            let (ex, ey) = ((-t).exp(), -0.5 * (-3.0 * t).exp());
            let (rx, ry) = (v.x as f64 / ex - 1.0, v.y as f64 / ey - 1.0);
            println!(
                "{coupling:?} {hz} Hz: v after {t} s ({:.4}, {:.4}) m/s, exp(-k t) gives \
                 ({ex:.4}, {ey:.4}): {:+.2} %, {:+.2} %",
                v.x,
                v.y,
                rx * 1e2,
                ry * 1e2
            );
            if coupling == FrameCoupling::Predicted {
                assert!(
                    rx.abs() < 1e-3 && ry.abs() < 1e-3,
                    "{hz} Hz: {rx:e}, {ry:e}"
                );
            }
        }
    }
}

/// The wave speed (m/s) and the damping (1/s) are what the water does, at any frame rate and
/// spacing: a standing wave (the pool's fourth mode along x, 2.5 m from crest to trough) let go
/// at rest swings with the period `2 L / (4 c)` for the default 3 m/s, `L = nx dx` the pool's
/// length between its closed walls, and its height decays like `exp(-k t / 2)` for the
/// default `k = 2 /s` (the damped wave equation `h_tt = c^2 lap h - k h_t`). Period from the
/// first and last of its crests over 6 s (parabola through the three frames around each),
/// decay from their heights; both within 0.2 % (the damped scheme's rate carries the
/// `sqrt(damping)` that takes out its first-order frequency error: without it the period was
/// 0.9 % short at 60 Hz on 0.1 m columns).
#[test]
fn standing_wave_has_the_wave_speed_and_damping_at_any_frame_rate_and_spacing() {
    // The decay is followed down to a few millimetres a second, where a default pool would
    // fall asleep (`Sleep`, 0.05 m/s): sleeping off.
    let p = ShallowWaterParameters {
        sleep: Sleep::OFF,
        ..ShallowWaterParameters::default()
    };
    for (dx, hz) in [
        (0.1, 60.0),
        (0.1, 30.0),
        (0.1, 120.0),
        (0.05, 60.0),
        (0.05, 30.0),
    ] {
        let (mut w, h) = pool_at(dx, hz, p);
        let g = *w.effects[h].grid();
        let nx = g.nx();
        let mode = |k: usize| {
            let (i, _) = g.cell(k);
            (std::f64::consts::PI * 4.0 * (i as f64 + 0.5) / nx as f64).cos()
        };
        {
            let s = w.effects[h].state_mut();
            for k in 0..g.len() {
                s.heights[k] = 1.0 + 0.02 * mode(k);
            }
            s.previous.clone_from(&s.heights);
        }
        let norm: f64 = (0..g.len()).map(|k| mode(k) * mode(k)).sum();
        let frames = (7.5 * hz).round() as usize;
        let mut a = vec![0.02];
        for _ in 0..frames {
            w.step();
            let hs = w.effects[h].heights();
            a.push((0..g.len()).map(|k| (hs[k] - 1.0) * mode(k)).sum::<f64>() / norm);
        }
        // The crests after the start: (time, height).
        let dt = 1.0 / hz as f64;
        let crests: Vec<(f64, f64)> = (1..a.len() - 1)
            .filter(|&m| a[m] > 0.0 && a[m] >= a[m - 1] && a[m] > a[m + 1])
            .map(|m| {
                let (ya, yb, yc) = (a[m - 1], a[m], a[m + 1]);
                let s = 0.5 * (ya - yc) / (ya - 2.0 * yb + yc);
                (m as f64 * dt + s * dt, yb - 0.25 * (ya - yc) * s)
            })
            .collect();
        let (first, last) = (crests[0], crests[crests.len() - 1]);
        let swings = (crests.len() - 1) as f64;
        let period = (last.0 - first.0) / swings;
        let decay = (first.1 / last.1).ln() / (last.0 - first.0);
        // The grid's own mode: (2 / dx) sin(pi m / (2 nx)) in place of pi m / L (0.07 % here).
        let kx = 2.0 / dx as f64 * (std::f64::consts::PI * 4.0 / (2.0 * nx as f64)).sin();
        let k = p.damping as f64;
        let omega = ((p.wave_speed as f64 * kx).powi(2) - 0.25 * k * k).sqrt();
        let expected = 2.0 * std::f64::consts::PI / omega;
        println!(
            "{dx} m, {hz} Hz ({} wave steps): period {period:.4} s (expected {expected:.4}, \
             {:+.2} %), height decay {decay:.4} /s (expected {:.4}, {:+.2} %) over {swings} \
             swings",
            measure(&w, h, "wave_steps"),
            (period / expected - 1.0) * 1e2,
            0.5 * k,
            (decay / (0.5 * k) - 1.0) * 1e2
        );
        assert!(swings >= 3.0);
        assert!((period / expected - 1.0).abs() < 0.002);
        assert!((decay / (0.5 * k) - 1.0).abs() < 0.002);
    }
}

// ---------------------------------------------------------------------------------------------
// Render data without allocation per frame.

/// A pool with waves and a floating box after `frames` frames.
fn rippled(frames: usize) -> (World, EffectHandle<ShallowWater>) {
    let (mut w, h) = pool(ShallowWaterParameters::default());
    add_box(
        &mut w,
        FLAT,
        500.0,
        Vector::new(1.0, 0.3, 0.0),
        Rotation::IDENTITY,
    );
    w.effects[h].drop_water(-1.0, 1.0, 0.5, 0.2).unwrap();
    for _ in 0..frames {
        w.step();
    }
    (w, h)
}

/// The surface's triangles, heights and positions are those of `surface_mesh()`, bitwise;
/// the buffers are reused from the second call on.
#[test]
fn render_heights_positions_and_triangles_match_the_surface_mesh() {
    let (mut w, h) = rippled(20);
    let water = &w.effects[h];
    let g = *water.grid();
    let mesh = water.surface_mesh();
    let triangles = water.surface_triangles();
    assert_eq!(triangles, mesh.triangles);
    assert_eq!(triangles.len(), 2 * (g.nx() - 1) * (g.nz() - 1));
    let mut heights = vec![0.0f32; g.len()];
    water.heights_into(&mut heights);
    let mut positions = Vec::new();
    water.surface_positions_into(&mut positions);
    assert_eq!(positions, mesh.positions);
    let mut largest: f32 = 0.0;
    for (k, p) in mesh.positions.iter().enumerate() {
        assert_eq!(g.floor() + heights[k], p.y, "column {k}");
        assert_eq!(heights[k], water.heights()[k] as f32);
        largest = largest.max((p.y - 0.0).abs());
    }
    println!(
        "{} columns: heights_into and surface_positions_into equal the mesh's y bitwise \
         (waves up to {:.1} mm)",
        g.len(),
        largest * 1e3
    );
    assert!(largest > 1e-3, "no waves to compare: {largest}");
    // The next frames write into the same buffers.
    let (ptr, cap) = (positions.as_ptr(), positions.capacity());
    let hptr = heights.as_ptr();
    for _ in 0..5 {
        w.step();
        w.effects[h].surface_positions_into(&mut positions);
        w.effects[h].heights_into(&mut heights);
    }
    assert_eq!((positions.as_ptr(), positions.capacity()), (ptr, cap));
    assert_eq!(heights.as_ptr(), hptr);
    assert_eq!(positions, w.effects[h].surface_mesh().positions);
}

/// `heights_into` needs one value per column.
#[test]
#[should_panic(expected = "one value per column")]
fn heights_into_a_short_buffer_panics() {
    let water = ShallowWater::classic_pool().build().unwrap();
    water.heights_into(&mut [0.0; 10]);
}

/// Normals: still water is +y; a tilted plane has its normal at every vertex (edges and
/// corners too); on waves they are the area-weighted normals of `surface_mesh()`; the buffer
/// is reused.
#[test]
fn surface_normals_are_area_weighted_and_allocate_once() {
    let mut water = ShallowWater::classic_pool().build().unwrap();
    let mut normals = Vec::new();
    water.normals_into(&mut normals);
    assert_eq!(normals.len(), water.grid().len());
    let flat = normals
        .iter()
        .map(|n| (*n - Vector::Y).length())
        .fold(0.0, Real::max);
    println!("still water: normals within {flat:.1e} of +y");
    assert!(flat < 1e-6);

    // A plane y = floor + 1 + 0.05 x - 0.02 z (world x, z), set by hand.
    let g = *water.grid();
    for (k, h) in water.state_mut().heights.iter_mut().enumerate() {
        let (i, j) = g.cell(k);
        let (x, z) = g.column_xz(i, j);
        *h = 1.0 + 0.05 * x as f64 - 0.02 * z as f64;
    }
    let (ptr, cap) = (normals.as_ptr(), normals.capacity());
    water.normals_into(&mut normals);
    assert_eq!((normals.as_ptr(), normals.capacity()), (ptr, cap));
    let expected = Vector::new(-0.05, 1.0, 0.02).normalize();
    let tilted = normals
        .iter()
        .map(|n| (*n - expected).length())
        .fold(0.0, Real::max);
    println!("tilted plane: normals within {tilted:.1e} of {expected:?}");
    assert!(tilted < 1e-5);

    // On waves, the same as the area-weighted normals of the surface mesh.
    let (w, h) = rippled(30);
    let water = &w.effects[h];
    water.normals_into(&mut normals);
    assert_eq!((normals.as_ptr(), normals.capacity()), (ptr, cap));
    let mesh = water.surface_mesh();
    let reference = pliant::mesh::TriMesh::new(mesh.positions, mesh.triangles)
        .unwrap()
        .vertex_normals();
    let (mut diff, mut steepest): (Real, Real) = (0.0, 1.0);
    for (n, r) in normals.iter().zip(&reference) {
        diff = diff.max((*n - *r).length());
        steepest = steepest.min(n.y);
        assert!((n.length() - 1.0).abs() < 1e-5);
    }
    println!(
        "waves: normals within {diff:.1e} of TriMesh::vertex_normals, steepest {:.1} deg",
        steepest.acos().to_degrees()
    );
    assert!(diff < 1e-5);
    assert!(steepest < 0.9999, "no waves to compare");
}

#[path = "water/exact.rs"]
mod exact;

#[path = "water/pliant.rs"]
mod pliant_bodies;
