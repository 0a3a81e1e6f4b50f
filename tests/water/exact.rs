//! Exact footprints: the lift and torque of boxes held in the water against the exact
//! Archimedes values, at every yaw and offset over the columns; righting of a stable box; a
//! horizontal capsule comes to rest (the pool's rise by the displaced volume is checked in
//! `floating_box_draft_is_archimedes`).

use super::*;

const RHO_G: f64 = 1000.0 * 9.81;

/// The submerged volume of a box (half extents `half`) at `pose` below world y = 0 and its
/// centroid, by integrating in the box's frame: a 2D midpoint grid over two axes and the exact
/// interval along the third.
fn exact_submerged(half: Vector, pose: Pose) -> (f64, [f64; 3]) {
    let n = 1000;
    let r = pose.rotation;
    let (ex, ey, ez) = (r * Vector::X, r * Vector::Y, r * Vector::Z);
    let c = pose.translation;
    let (mut v, mut m) = (0.0f64, [0.0f64; 3]);
    let (du, dw) = (
        2.0 * half.x as f64 / n as f64,
        2.0 * half.z as f64 / n as f64,
    );
    for a in 0..n {
        let u = -half.x as f64 + (a as f64 + 0.5) * du;
        for b in 0..n {
            let w = -half.z as f64 + (b as f64 + 0.5) * dw;
            // world y = c.y + u ex.y + s ey.y + w ez.y < 0, s in [-hy, hy].
            let base = c.y as f64 + u * ex.y as f64 + w * ez.y as f64;
            let k = ey.y as f64;
            let s_max = (-base / k).clamp(-half.y as f64, half.y as f64);
            let (s0, s1) = (-half.y as f64, s_max);
            if s1 <= s0 {
                continue;
            }
            let len = s1 - s0;
            let sm = 0.5 * (s0 + s1);
            let dv = len * du * dw;
            v += dv;
            let p = [
                c.x as f64 + u * ex.x as f64 + sm * ey.x as f64 + w * ez.x as f64,
                c.y as f64 + u * ex.y as f64 + sm * ey.y as f64 + w * ez.y as f64,
                c.z as f64 + u * ex.z as f64 + sm * ey.z as f64 + w * ez.z as f64,
            ];
            for d in 0..3 {
                m[d] += dv * p[d];
            }
        }
    }
    (v, [m[0] / v, m[1] / v, m[2] / v])
}

/// The buoyancy the water pushed on `body` in its first frame (the surface flat at rest).
fn first_push(pose: Pose, half: Vector) -> (Vector, Vector, f64) {
    let (mut w, h) = pool(ShallowWaterParameters::classic());
    let b = add_box(&mut w, half, 500.0, pose.translation, pose.rotation);
    w.step();
    let p = w.effects[h].buoyancy_of(b).copied().expect("in the water");
    (p.force, p.torque, p.volume)
}

/// A box held at its exact draft: lift / (rho g V) within 0.2 % at every yaw and at offsets
/// over the columns (centred on a column, 1 mm off, a quarter and half a column off).
#[test]
fn held_box_lift_is_exact_at_every_yaw_and_offset() {
    let half = Vector::new(0.6, 0.25, 0.6);
    let mut worst: f64 = 0.0;
    for offset in [0.0, 0.001, 0.025, 0.05] {
        for step in 0..=12 {
            let yaw = (step as Real * 7.5).to_radians();
            let pose = Pose::from_parts(
                Vector::new(0.3 + offset, 0.0, -0.4 + offset),
                Rotation::from_rotation_y(yaw),
            );
            let (force, _, volume) = first_push(pose, half);
            let exact = 1.2 * 1.2 * 0.25;
            let e = force.y as f64 / (RHO_G * exact) - 1.0;
            worst = worst.max(e.abs());
            assert!((volume / exact - 1.0).abs() < 2e-3, "volume {volume}");
            assert!(
                e.abs() < 2e-3,
                "offset {offset} yaw {}: lift {:.2} N, exact {:.2} N ({:+.3} %)",
                step as Real * 7.5,
                force.y,
                RHO_G * exact,
                e * 1e2
            );
        }
    }
    println!(
        "held box, 13 yaws x 4 offsets: worst lift error {:.4} %",
        worst * 1e2
    );
}

/// The torque on a yawed, tilted box at its draft is the exact `rho g V (c_B - c) x Y`, within
/// 2 % and of the right sign (the exact value from an independent integration).
#[test]
fn held_box_torque_is_exact_with_the_right_sign() {
    let half = Vector::new(0.6, 0.25, 0.6);
    for (yaw, tilt, x) in [
        (45.0f32, 3.0f32, 0.3),
        (45.0, 3.0, 0.301),
        (20.0, 8.0, 0.33),
    ] {
        let rot = Rotation::from_rotation_y(yaw.to_radians())
            * Rotation::from_rotation_x(tilt.to_radians());
        let pose = Pose::from_parts(Vector::new(x, 0.0, -0.4), rot);
        let (v, cb) = exact_submerged(half, pose);
        let c = pose.translation;
        let arm = Vector::new(
            (cb[0] - c.x as f64) as Real,
            (cb[1] - c.y as f64) as Real,
            (cb[2] - c.z as f64) as Real,
        );
        let exact = arm.cross(Vector::Y) * (RHO_G * v) as Real;
        let (_, torque, _) = first_push(pose, half);
        let err = (torque - exact).length() / exact.length();
        println!(
            "yaw {yaw} tilt {tilt} x {x}: torque {torque:?} N m, exact {exact:?} ({:.2} %)",
            err * 1e2
        );
        assert!(
            torque.dot(exact) > 0.0,
            "wrong sign: {torque:?} vs {exact:?}"
        );
        assert!(err < 0.02, "{:.2} %", err * 1e2);
    }
}

/// A box with a positive metacentric height (the flat box at density 500) let go tilted by
/// 3 degrees at a yaw of 45 degrees rights itself to under 0.5 degrees.
#[test]
fn stable_box_rights_itself_to_half_a_degree() {
    for (yaw, x) in [(45.0f32, 0.3), (0.0, 0.0), (30.0, 0.017)] {
        let (mut w, h) = pool(ShallowWaterParameters::classic());
        let rot = Rotation::from_rotation_y(yaw.to_radians())
            * Rotation::from_rotation_x(3f32.to_radians());
        let b = add_box(&mut w, FLAT, 500.0, Vector::new(x, 0.0, -0.4), rot);
        for _ in 0..600 {
            w.step();
        }
        let end = tilt(*w.physics.bodies[b].rotation()).to_degrees();
        println!("yaw {yaw} x {x}: tilt after 10 s {end:.3} deg");
        assert!(end < 0.5, "yaw {yaw}: still tilted by {end:.2} degrees");
        assert!(w.effects[h].health().is_active());
    }
}

/// A horizontal capsule whose radius is two columns comes to rest (it used to spin forever).
#[test]
fn horizontal_capsule_comes_to_rest() {
    let (mut w, h) = pool(ShallowWaterParameters::classic());
    let (b, _) = w.physics.insert(
        RigidBodyBuilder::dynamic().translation(Vector::new(0.03, 0.05, 0.2)),
        ColliderBuilder::capsule_x(0.4, 0.2).density(500.0),
    );
    let mut spin: Real = 0.0;
    for f in 0..900 {
        w.step();
        if f > 600 {
            spin = spin.max(w.physics.bodies[b].angvel().length());
        }
    }
    let rb = &w.physics.bodies[b];
    println!(
        "capsule: angular speed at most {spin:.4} rad/s over the last 5 s, speed {:.4} m/s",
        rb.linvel().length()
    );
    assert!(spin < 0.01, "still spinning at {spin} rad/s");
    assert!(rb.linvel().length() < 0.01);
    assert!(w.effects[h].health().is_active());
}
