//! The same scenes run as a pliant body and as a rapier rigid body with the same mass, inertia,
//! restitution and friction (set on both colliders with rapier's `Average` rule, so the effective
//! coefficients are the ones named), against each other and against the analytic answer.
//!
//! `cargo test --release --test rapier_crosscheck -- --nocapture` prints the measured numbers.

use pliant::mesh::TriMesh;
use pliant::prelude::*;
use pliant::rigid::{ImpulseBody, ImpulseParameters, ShapeMatchBody, ShapeMatchParameters};
use rapier3d::prelude::{MassProperties, PhysicsWorld, SharedShape};

const G: Real = 9.81;
/// The drop and slide scenes use a small step: rapier's face-down box bounce varies by several
/// per cent with the step size (0.42 to 0.49 m of apex between 1/60 and 1/480 s) and settles
/// within 2 % of e^2 h from 1/480 s on.
const DT: Real = 1.0 / 480.0;
const HALF: Real = 0.25;

fn world(dt: Real) -> World {
    let mut w = World::new();
    w.physics.integration_parameters.dt = dt;
    w
}

/// A fixed slab whose top face is y = 0.
fn floor(w: &mut PhysicsWorld, restitution: Real, friction: Real) {
    w.insert(
        RigidBodyBuilder::fixed(),
        ColliderBuilder::cuboid(50.0, 0.5, 50.0)
            .translation(Vector::new(0.0, -0.5, 0.0))
            .restitution(restitution)
            .friction(friction),
    );
}

fn cube() -> TriMesh {
    TriMesh::cuboid(Vector::splat(HALF)).expect("cube mesh")
}

fn impulse_params(restitution: Real, friction: Real) -> ImpulseParameters {
    let mut p = ImpulseParameters::default();
    p.material.restitution = restitution;
    p.material.friction = friction;
    p.linear_damping = 0.0;
    p.angular_damping = 0.0;
    p
}

fn shape_match_params(restitution: Real, friction: Real) -> ShapeMatchParameters {
    let mut p = ShapeMatchParameters::default();
    p.material.restitution = restitution;
    p.material.friction = friction;
    p.linear_damping = 0.0;
    p
}

/// Which body is simulated, and how its centre of mass and velocity are read.
enum Body {
    Rapier(RigidBodyHandle),
    Impulse(EffectHandle<ImpulseBody>),
    ShapeMatch(EffectHandle<ShapeMatchBody>),
}

impl Body {
    fn com_vel(&self, w: &World) -> (Vector, Vector) {
        match self {
            Body::Rapier(h) => {
                let b = &w.physics.bodies[*h];
                (b.center_of_mass(), b.linvel())
            }
            Body::Impulse(h) => {
                let s = w.effects[*h].state();
                (s.center_of_mass, s.linvel)
            }
            Body::ShapeMatch(h) => {
                let b = &w.effects[*h];
                (b.center_of_mass(), b.linvel())
            }
        }
    }
}

#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Kind {
    Rapier,
    Impulse,
    ShapeMatch,
}

/// A cube of 0.5 m, density 1000, placed with its centre at `com`, moving at `v`.
fn add_cube(w: &mut World, kind: Kind, com: Vector, v: Vector, e: Real, mu: Real) -> Body {
    match kind {
        Kind::Rapier => {
            let (h, _) = w.physics.insert(
                RigidBodyBuilder::dynamic().translation(com).linvel(v),
                ColliderBuilder::cuboid(HALF, HALF, HALF)
                    .density(1000.0)
                    .restitution(e)
                    .friction(mu),
            );
            Body::Rapier(h)
        }
        Kind::Impulse => Body::Impulse(
            w.effects.insert(
                ImpulseBody::builder(cube())
                    .density(1000.0)
                    .pose(Pose::from_translation(com))
                    .linvel(v)
                    .parameters(impulse_params(e, mu))
                    .build()
                    .expect("impulse body"),
            ),
        ),
        Kind::ShapeMatch => Body::ShapeMatch(
            w.effects.insert(
                ShapeMatchBody::builder(cube())
                    .total_mass(1000.0 * (2.0 * HALF).powi(3))
                    .pose(Pose::from_translation(com))
                    .linvel(v)
                    .parameters(shape_match_params(e, mu))
                    .build()
                    .expect("shape-matching body"),
            ),
        ),
    }
}

/// Drop the cube flat, bottom 2 m above the floor, e = 0.5: the first bounce apex (bottom height).
fn bounce_apex(kind: Kind) -> Real {
    let mut w = world(DT);
    floor(&mut w.physics, 0.5, 0.2);
    let body = add_cube(
        &mut w,
        kind,
        Vector::new(0.0, 2.0 + HALF, 0.0),
        Vector::ZERO,
        0.5,
        0.2,
    );
    let mut rising = false;
    let mut apex: Real = 0.0;
    for _ in 0..(3.0 / DT) as usize {
        w.step();
        let (x, v) = body.com_vel(&w);
        if v.y > 0.0 {
            rising = true;
        }
        if rising {
            apex = apex.max(x.y - HALF);
            if v.y <= 0.0 {
                return apex;
            }
        }
    }
    panic!("{kind:?}: no bounce within 3 s");
}

/// Slide the cube at 3 m/s on the floor, mu = 0.3: the stopping distance.
fn stopping_distance(kind: Kind) -> Real {
    let mut w = world(DT);
    floor(&mut w.physics, 0.0, 0.3);
    let start = Vector::new(0.0, HALF, 0.0);
    let body = add_cube(&mut w, kind, start, Vector::new(3.0, 0.0, 0.0), 0.0, 0.3);
    for _ in 0..(3.0 / DT) as usize {
        w.step();
    }
    let (x, v) = body.com_vel(&w);
    assert!(v.length() < 1e-2, "{kind:?} still moving at {v:?}");
    x.x - start.x
}

/// Prints each simulator's result against the ideal and against rapier.
fn print_against(ideal: Real, rapier: Real, impulse: Real, shape: Real) {
    println!(
        "  rapier        {rapier:.4} m  ({:+.2} % of ideal)",
        pct(rapier, ideal)
    );
    for (name, x) in [("ImpulseBody", impulse), ("ShapeMatch", shape)] {
        println!(
            "  {name:<13} {x:.4} m  ({:+.2} % of ideal, {:+.2} % of rapier)",
            pct(x, ideal),
            pct(x, rapier)
        );
    }
}

#[test]
fn drop_bounce_apex() {
    let ideal = 0.25 * 2.0;
    let rapier = bounce_apex(Kind::Rapier);
    let impulse = bounce_apex(Kind::Impulse);
    let shape = bounce_apex(Kind::ShapeMatch);
    println!("drop 2 m, e = 0.5, dt = 1/480: ideal apex {ideal:.4} m");
    print_against(ideal, rapier, impulse, shape);
    // The README's figures, at these tolerances (measured: rapier -1.69 %, ImpulseBody
    // +0.20 %, ShapeMatchBody +0.13 % of the ideal apex).
    assert!(pct(rapier, ideal).abs() < 2.0);
    assert!(pct(impulse, ideal).abs() < 0.5);
    assert!(pct(impulse, rapier).abs() < 3.0);
    assert!(pct(shape, ideal).abs() < 0.5);
    assert!(pct(shape, rapier).abs() < 3.0);
}

#[test]
fn sliding_distance_is_coulomb() {
    let ideal = 3.0 * 3.0 / (2.0 * 0.3 * G);
    let rapier = stopping_distance(Kind::Rapier);
    let impulse = stopping_distance(Kind::Impulse);
    let shape = stopping_distance(Kind::ShapeMatch);
    println!("slide 3 m/s, mu = 0.3: ideal v^2/(2 mu g) = {ideal:.4} m");
    print_against(ideal, rapier, impulse, shape);
    // The README's figures, at these tolerances (measured: -0.05 % of the ideal for all
    // three, the two pliant bodies within 0.01 % of rapier).
    assert!(pct(rapier, ideal).abs() < 0.2);
    assert!(pct(impulse, ideal).abs() < 0.2);
    assert!(pct(impulse, rapier).abs() < 0.1);
    assert!(pct(shape, ideal).abs() < 0.2);
    assert!(pct(shape, rapier).abs() < 0.1);
}

fn pct(a: Real, b: Real) -> Real {
    100.0 * (a - b) / b
}

/// The classic tumbling launch against a floor (y = 0.01) and a wall (x = 2, facing -x).
struct Tumble {
    /// Local axis pointing down at rest, signed: 1 = +x, -1 = -x, 2 = +y, ...
    face_down: i32,
    com_height: Real,
    jitter: Real,
}

const TUMBLE_HALF: Vector = Vector::new(0.3, 0.1, 0.2);

/// Reads a body's centre of mass and orientation from the world.
type PoseReader = Box<dyn Fn(&World) -> (Vector, Rotation)>;

fn tumble_dt(kind: Kind, dt: Real) -> Tumble {
    let (e, mu) = (0.5, 0.3);
    let (lin_damp, ang_damp) = (0.0667, 1.36);
    let mut w = world(dt);
    w.physics.insert(
        RigidBodyBuilder::fixed().translation(Vector::new(0.0, 0.01, 0.0)),
        ColliderBuilder::new(SharedShape::halfspace(Vector::Y))
            .restitution(e)
            .friction(mu),
    );
    w.physics.insert(
        RigidBodyBuilder::fixed().translation(Vector::new(2.0, 0.0, 0.0)),
        ColliderBuilder::new(SharedShape::halfspace(-Vector::X))
            .restitution(e)
            .friction(mu),
    );
    let rot = Rotation::from_axis_angle(Vector::X, 80f32.to_radians());
    let start = Vector::new(0.0, 0.6, 0.0);
    let v0 = Vector::new(5.0, 2.0, 0.0);
    let mesh = TriMesh::cuboid(TUMBLE_HALF).expect("box");
    let mp = mesh.mass_properties(1000.0).expect("mass");
    let get_pose: PoseReader = match kind {
        Kind::Rapier => {
            let (h, _) = w.physics.insert(
                RigidBodyBuilder::dynamic()
                    .translation(start)
                    .rotation(rot.to_scaled_axis())
                    .linvel(v0)
                    .linear_damping(lin_damp)
                    .angular_damping(ang_damp),
                ColliderBuilder::cuboid(TUMBLE_HALF.x, TUMBLE_HALF.y, TUMBLE_HALF.z)
                    .mass_properties(MassProperties::new(
                        Vector::ZERO,
                        mp.mass,
                        mp.principal_moments(),
                    ))
                    .restitution(e)
                    .friction(mu),
            );
            Box::new(move |w: &World| {
                let b = &w.physics.bodies[h];
                (b.center_of_mass(), *b.rotation())
            })
        }
        Kind::Impulse => {
            let mut p = impulse_params(e, mu);
            p.linear_damping = lin_damp;
            p.angular_damping = ang_damp;
            let h = w.effects.insert(
                ImpulseBody::builder(mesh)
                    .density(1000.0)
                    .pose(Pose::from_parts(start, rot))
                    .linvel(v0)
                    .parameters(p)
                    .build()
                    .expect("impulse body"),
            );
            Box::new(move |w: &World| {
                let s = w.effects[h].state();
                (s.center_of_mass, s.rotation)
            })
        }
        Kind::ShapeMatch => unreachable!("the tumble cross-check is for the impulse body"),
    };
    let total = (8.0 / dt) as usize;
    let window = (2.0 / dt) as usize;
    let (mut lo, mut hi) = (Real::MAX, Real::MIN);
    for s in 0..total {
        w.step();
        if s >= total - window {
            let (c, _) = get_pose(&w);
            lo = lo.min(c.y);
            hi = hi.max(c.y);
        }
    }
    let (c, r) = get_pose(&w);
    let down = r.inverse() * -Vector::Y;
    let a = down.abs();
    let axis = if a.x >= a.y && a.x >= a.z {
        0
    } else if a.y >= a.z {
        1
    } else {
        2
    };
    let sign = if down[axis] > 0.0 { 1 } else { -1 };
    Tumble {
        face_down: sign * (axis as i32 + 1),
        com_height: c.y,
        jitter: hi - lo,
    }
}

/// The launch is chaotic, so it is run at four step sizes: the resting face must agree at each.
#[test]
fn tumbling_launch_comes_to_rest_like_rapier() {
    println!("tumbling launch v = (5, 2, 0), 80 deg about x, box 0.6 x 0.2 x 0.4, e 0.5, mu 0.3:");
    for dt in [1.0 / 60.0, 1.0 / 120.0, 1.0 / 240.0, 1.0 / 480.0] {
        let r = tumble_dt(Kind::Rapier, dt);
        let p = tumble_dt(Kind::Impulse, dt);
        println!("  dt 1/{:.0}:", 1.0 / dt);
        for (name, t) in [("rapier", &r), ("ImpulseBody", &p)] {
            println!(
                "    {name:12} face down {:+}  com height {:.4} m  jitter over last 2 s {:.3} mm",
                t.face_down,
                t.com_height,
                t.jitter * 1e3
            );
        }
        println!(
            "    com height difference {:+.2} %",
            pct(p.com_height, r.com_height)
        );
        assert_eq!(p.face_down, r.face_down, "different face down at dt {dt}");
        // The README's figures: com height within 0.2 % of rapier's (measured 0.02-0.08 %),
        // jitter over the last 2 s below 0.01 mm (measured 0.000 mm).
        assert!(pct(p.com_height, r.com_height).abs() < 0.2);
        assert!(p.jitter < 1e-5, "ImpulseBody jitter {}", p.jitter);
        assert!(r.jitter < 1e-5, "rapier jitter {}", r.jitter);
    }
}
