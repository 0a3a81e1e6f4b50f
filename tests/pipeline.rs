//! The pipeline's contract: zero dt, bad dt, momentum balance of contacts, force lifetime,
//! non-finite containment, the hand-written-loop entry, timings and determinism.

use pliant::mesh::TriMesh;
use pliant::prelude::*;
use pliant::rigid::{ImpulseBody, ImpulseParameters, ShapeMatchBody, ShapeMatchParameters};
use pliant::PliantError;
use rapier3d::prelude::*;

fn cube_body(pos: Vector, v: Vector) -> ImpulseBody {
    let p = ImpulseParameters {
        linear_damping: 0.0,
        angular_damping: 0.0,
        material: ContactMaterial {
            restitution: 0.6,
            friction: 0.4,
            ..Default::default()
        },
        ..Default::default()
    };
    ImpulseBody::builder(TriMesh::cuboid(Vector::splat(0.25)).unwrap())
        .density(1000.0)
        .pose(Pose::from_translation(pos))
        .linvel(v)
        .parameters(p)
        .build()
        .unwrap()
}

/// Reads a body's linear momentum from the world.
type Reader = Box<dyn Fn(&World) -> Vector>;

/// Gravity off: a pliant cube hits a dynamic rapier ball off-centre; the total linear momentum
/// of the two is conserved.
#[test]
fn contact_momentum_balances_with_a_dynamic_body() {
    for shape_match in [false, true] {
        let mut w = World::new();
        w.physics.gravity = Vector::ZERO;
        let (ball, _) = w.physics.insert(
            RigidBodyBuilder::dynamic().translation(Vector::new(0.0, 0.1, 0.05)),
            ColliderBuilder::ball(0.3).density(500.0).restitution(0.6),
        );
        let v0 = Vector::new(4.0, 0.0, 0.0);
        let start = Vector::new(-1.0, 0.0, 0.0);
        let (mass, momentum): (Real, Reader) = if shape_match {
            let mesh = TriMesh::cuboid_subdivided(Vector::splat(0.25), 2).unwrap();
            let params = ShapeMatchParameters {
                linear_damping: 0.0,
                material: ContactMaterial {
                    restitution: 0.6,
                    friction: 0.4,
                    ..Default::default()
                },
                ..Default::default()
            };
            let b = ShapeMatchBody::builder(mesh)
                .total_mass(125.0)
                .parameters(params)
                .pose(Pose::from_translation(start))
                .linvel(v0)
                .build()
                .unwrap();
            let h = w.effects.insert(b);
            (
                125.0,
                Box::new(move |w: &World| w.effects[h].linvel() * w.effects[h].mass()),
            )
        } else {
            let h = w.effects.insert(cube_body(start, v0));
            let m = w.effects[h].mass();
            (
                m,
                Box::new(move |w: &World| w.effects[h].state().linvel * w.effects[h].mass()),
            )
        };
        let ball_mass = w.physics.bodies[ball].mass();
        let p0 = mass * v0;
        let mut touched = false;
        for _ in 0..120 {
            w.step();
            touched |= w.physics.bodies[ball].linvel().length() > 0.0;
        }
        assert!(touched, "the cube never reached the ball");
        let p1 = momentum(&w) + w.physics.bodies[ball].linvel() * ball_mass;
        let rel = (p1 - p0).length() / p0.length();
        println!(
            "{}: momentum before {p0:?}, after {p1:?}, relative error {rel:.2e}",
            if shape_match {
                "ShapeMatchBody"
            } else {
                "ImpulseBody"
            }
        );
        assert!(rel < 1e-4, "momentum not conserved: {rel}");
        assert!(w.physics.bodies[ball].linvel().x > 0.1, "ball not pushed");
    }
}

#[test]
fn zero_dt_is_a_no_op() {
    let mut w = World::new();
    let h = w
        .effects
        .insert(cube_body(Vector::new(0.0, 2.0, 0.0), Vector::X));
    let (rb, _) = w.physics.insert(
        RigidBodyBuilder::dynamic().translation(Vector::new(3.0, 1.0, 0.0)),
        ColliderBuilder::ball(0.2),
    );
    w.physics.integration_parameters.dt = 0.0;
    let before = (*w.effects[h].state(), w.physics.bodies[rb].translation());
    for _ in 0..10 {
        w.step();
    }
    assert_eq!(
        before,
        (*w.effects[h].state(), w.physics.bodies[rb].translation())
    );
    assert_eq!(w.steps(), 0);
}

#[test]
fn bad_dt_is_a_typed_error() {
    let mut w = World::new();
    w.effects.insert(cube_body(Vector::ZERO, Vector::ZERO));
    for dt in [-0.01, Real::NAN, Real::INFINITY] {
        w.physics.integration_parameters.dt = dt;
        assert!(matches!(
            w.try_step(),
            Err(PliantError::BadParameter { name: "dt", .. })
        ));
    }
}

/// An effect that pushes once with a force, and once with a non-finite impulse.
#[derive(Clone)]
struct Pusher {
    body: RigidBodyHandle,
    frames: u32,
}

impl Effect for Pusher {
    fn name(&self) -> &'static str {
        "Pusher"
    }
    fn before_rigid(&mut self, ctx: &mut StepContext<'_>) {
        if self.frames == 0 {
            ctx.add_force(self.body, Vector::new(60.0, 0.0, 0.0));
        }
    }
    fn after_rigid(&mut self, ctx: &mut StepContext<'_>) {
        if self.frames == 1 {
            ctx.apply_impulse(self.body, Vector::new(Real::NAN, 0.0, 0.0));
        }
        self.frames += 1;
    }
}

#[test]
fn forces_last_one_step_and_user_forces_are_kept() {
    let mut w = World::new();
    w.physics.gravity = Vector::ZERO;
    let (b, _) = w.physics.insert(
        RigidBodyBuilder::dynamic(),
        ColliderBuilder::ball(0.5).mass(2.0),
    );
    // The user's own persistent force.
    w.physics.bodies[b].add_force(Vector::new(0.0, 4.0, 0.0), true);
    let h = w.effects.insert(Pusher { body: b, frames: 0 });
    let dt = w.physics.integration_parameters.dt;
    w.step();
    let v1 = w.physics.bodies[b].linvel();
    assert!((v1.x - 60.0 / 2.0 * dt).abs() < 1e-4, "{v1:?}");
    w.step();
    w.step();
    let v3 = w.physics.bodies[b].linvel();
    // The pliant force acted in the first step only; the user's force in all three.
    assert!((v3.x - v1.x).abs() < 1e-6, "{v3:?}");
    assert!((v3.y - 4.0 / 2.0 * dt * 3.0).abs() < 1e-4, "{v3:?}");
    // The NaN impulse of frame 2 was refused and counted.
    assert!(v3.is_finite());
    assert_eq!(w.effects[h].frames, 3);
    let t = w.timings();
    assert_eq!(t.effects.len(), 1);
    assert_eq!(t.effects[0].name, "Pusher");
}

#[test]
fn non_finite_ledger_entries_are_counted() {
    let mut w = World::new();
    let (b, _) = w
        .physics
        .insert(RigidBodyBuilder::dynamic(), ColliderBuilder::ball(0.5));
    w.effects.insert(Pusher { body: b, frames: 1 });
    w.step();
    assert_eq!(w.timings().effects[0].rejected, 1);
    assert!(w.physics.bodies[b].linvel().is_finite());
}

#[test]
fn injected_nan_stops_the_body_and_the_world_keeps_stepping() {
    let mut w = World::new();
    w.physics.insert(
        RigidBodyBuilder::fixed(),
        ColliderBuilder::cuboid(10.0, 0.5, 10.0).translation(Vector::new(0.0, -0.5, 0.0)),
    );
    let (ball, _) = w.physics.insert(
        RigidBodyBuilder::dynamic().translation(Vector::new(0.0, 0.3, 0.0)),
        ColliderBuilder::ball(0.3),
    );
    // A pliant cube resting on the dynamic ball, and one falling freely beside it.
    let sick = w
        .effects
        .insert(cube_body(Vector::new(0.0, 0.86, 0.0), Vector::ZERO));
    let healthy = w
        .effects
        .insert(cube_body(Vector::new(3.0, 2.0, 0.0), Vector::ZERO));
    for _ in 0..10 {
        w.step();
    }
    w.effects[sick].state_mut().linvel = Vector::new(Real::NAN, 0.0, 0.0);
    let y_before = w.effects[healthy].state().center_of_mass.y;
    for _ in 0..30 {
        w.step();
    }
    let d = w.effects[sick].diagnostics();
    assert!(!d.health.is_active(), "the NaN body is still active");
    assert!(w.effects[sick].state().center_of_mass.is_finite());
    assert!(w.effects[healthy].state().center_of_mass.y < y_before);
    for (_, b) in w.physics.bodies.iter() {
        assert!(b.translation().is_finite() && b.linvel().is_finite());
    }
    assert!(w.physics.bodies[ball].translation().is_finite());
}

/// The hand-written-loop entry gives the same result as `World::step`.
#[test]
fn own_loop_matches_world_step() {
    fn scene(w: &mut PhysicsWorld) -> RigidBodyHandle {
        w.insert(
            RigidBodyBuilder::fixed(),
            ColliderBuilder::cuboid(10.0, 0.5, 10.0).translation(Vector::new(0.0, -0.5, 0.0)),
        );
        w.insert(
            RigidBodyBuilder::dynamic().translation(Vector::new(0.3, 0.4, 0.0)),
            ColliderBuilder::cuboid(0.4, 0.4, 0.4).density(1000.0),
        )
        .0
    }
    let mut a = World::new();
    let ba = scene(&mut a.physics);
    let ha = a
        .effects
        .insert(cube_body(Vector::new(0.3, 1.5, 0.0), Vector::ZERO));

    let mut b = PhysicsWorld::new();
    let bb = scene(&mut b);
    let mut effects = EffectSet::new();
    let hb = effects.insert(cube_body(Vector::new(0.3, 1.5, 0.0), Vector::ZERO));
    for i in 0..120 {
        a.step();
        let view = RapierView::of(&mut b);
        // rapier's broad phase is empty before its first step.
        let view = if i == 0 { view.scanning() } else { view };
        effects.before_rigid(view).unwrap();
        b.step();
        effects.after_rigid(RapierView::of(&mut b)).unwrap();
    }
    assert_eq!(a.effects[ha].state(), effects[hb].state());
    assert_eq!(
        a.physics.bodies[ba].translation(),
        b.bodies[bb].translation()
    );
    // The cube landed on the dynamic box (top at y = 0.8) and rests there.
    let y = effects[hb].state().center_of_mass.y;
    assert!((y - 1.05).abs() < 0.01, "cube at {y}");
}

fn replay() -> Vec<Vector> {
    let mut w = World::new();
    w.physics.insert(
        RigidBodyBuilder::fixed(),
        ColliderBuilder::cuboid(10.0, 0.5, 10.0).translation(Vector::new(0.0, -0.5, 0.0)),
    );
    for i in 0..4 {
        w.physics.insert(
            RigidBodyBuilder::dynamic().translation(Vector::new(
                i as Real * 0.3,
                0.5 + i as Real,
                0.0,
            )),
            ColliderBuilder::ball(0.25),
        );
    }
    let mut effects = Vec::new();
    for i in 0..3 {
        effects.push(w.effects.insert(cube_body(
            Vector::new(i as Real * 0.4 - 0.4, 2.0 + i as Real, 0.1),
            Vector::new(1.0, 0.0, -0.5),
        )));
    }
    let m = ShapeMatchBody::builder(TriMesh::icosphere(0.3, 1).unwrap())
        .pose(Pose::from_translation(Vector::new(0.5, 3.0, 0.0)))
        .build()
        .unwrap();
    let sm = w.effects.insert(m);
    for _ in 0..200 {
        w.step();
    }
    let mut out: Vec<Vector> = w
        .physics
        .bodies
        .iter()
        .map(|(_, b)| b.translation())
        .collect();
    for h in effects {
        out.push(w.effects[h].state().center_of_mass);
        out.push(w.effects[h].state().angvel);
    }
    out.extend_from_slice(w.effects[sm].positions());
    out
}

#[test]
fn replays_bitwise_and_across_thread_counts() {
    let a = replay();
    let b = replay();
    assert_eq!(a, b, "two runs differ");
    #[cfg(feature = "parallel")]
    {
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap()
            .install(replay);
        let two = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap()
            .install(replay);
        assert_eq!(one, two, "1 and 2 threads differ");
        assert_eq!(one, a);
    }
}

/// Regression: the ledger's one-step forces used to be taken back out by subtraction, which
/// left `f32` rounding behind in the body's user force (a ghost force that never went away), and
/// a force queued after rapier's step was added before the user's next `reset_forces`. The
/// user's own force must come back bitwise, and a stage-3 force must act in exactly the next
/// step whatever the user does between frames.
#[test]
fn ledger_forces_leave_the_user_force_bitwise_unchanged() {
    #[derive(Clone)]
    struct Many {
        body: RigidBodyHandle,
    }
    impl Effect for Many {
        fn before_rigid(&mut self, ctx: &mut StepContext<'_>) {
            for k in 0..500 {
                let a = k as Real * 0.37;
                let f = Vector::new(
                    a.sin() * 123.4,
                    1000.0 + a.cos() * 77.7,
                    a.tan().clamp(-9.0, 9.0),
                );
                ctx.add_force_at_point(self.body, f, Vector::new(a.cos(), 0.3, a.sin()));
            }
        }
    }
    let mut w = World::new();
    w.physics.gravity = Vector::ZERO;
    let (b, _) = w.physics.insert(
        RigidBodyBuilder::dynamic(),
        ColliderBuilder::ball(0.5).mass(2.0),
    );
    let user = Vector::new(0.1, 0.2, 0.3);
    w.physics.bodies[b].add_force(user, true);
    w.effects.insert(Many { body: b });
    for _ in 0..50 {
        w.step();
        assert_eq!(w.physics.bodies[b].user_force(), user);
        assert_eq!(w.physics.bodies[b].user_torque(), Vector::ZERO);
    }
    // A force queued in stage 3 survives the user's reset between frames and acts once, in
    // the next step.
    let mut w2 = World::new();
    w2.physics.gravity = Vector::ZERO;
    let (b2, _) = w2.physics.insert(
        RigidBodyBuilder::dynamic(),
        ColliderBuilder::ball(0.5).mass(2.0),
    );
    #[derive(Clone)]
    struct Late {
        body: RigidBodyHandle,
        frames: u32,
    }
    impl Effect for Late {
        fn after_rigid(&mut self, ctx: &mut StepContext<'_>) {
            if self.frames == 0 {
                ctx.add_force(self.body, Vector::new(10.0, 0.0, 0.0));
            }
            self.frames += 1;
        }
    }
    w2.effects.insert(Late {
        body: b2,
        frames: 0,
    });
    w2.step();
    assert_eq!(w2.physics.bodies[b2].linvel(), Vector::ZERO);
    w2.physics.bodies[b2].reset_forces(true);
    w2.step();
    let dt = w2.physics.integration_parameters.dt;
    let v1 = w2.physics.bodies[b2].linvel();
    assert!((v1.x - 10.0 / 2.0 * dt).abs() < 1e-5, "{v1:?}");
    w2.step();
    assert_eq!(w2.physics.bodies[b2].linvel(), v1);
    assert_eq!(w2.physics.bodies[b2].user_force(), Vector::ZERO);
}

/// Regression: filling rapier's broad phase with `PhysicsWorld::detect_collisions` before the
/// first step froze every dynamic body (rapier 0.36.1 consumes their change flags). `World`
/// scans colliders in its first `before_rigid` instead; bodies must move from frame one, and an
/// effect querying in that stage must already see the colliders.
#[test]
fn first_frame_queries_see_colliders_and_bodies_move() {
    #[derive(Clone)]
    struct Probe {
        seen: Vec<usize>,
    }
    impl Effect for Probe {
        fn before_rigid(&mut self, ctx: &mut StepContext<'_>) {
            let mut out = Vec::new();
            let aabb = pliant::collision::points_aabb(&[Vector::ZERO], 5.0).unwrap();
            ctx.colliders
                .candidates(&aabb, InteractionGroups::all(), &mut out);
            self.seen.push(out.len());
        }
    }
    let mut w = World::new();
    let (b, _) = w.physics.insert(
        RigidBodyBuilder::dynamic().linvel(Vector::new(5.0, 2.0, 0.0)),
        ColliderBuilder::ball(0.3),
    );
    let h = w.effects.insert(Probe { seen: Vec::new() });
    for _ in 0..3 {
        w.step();
    }
    assert_eq!(w.effects[h].seen, vec![1, 1, 1]);
    let x = w.physics.bodies[b].translation();
    assert!(x.x > 0.2, "the body did not move: {x:?}");
}

/// Regression: running rapier's step on rayon's workers (to save the effects' hand-overs)
/// deadlocked when two worlds stepped at once from two threads: rapier 0.36 spawns a BVH task
/// and blocks on a channel for it, and both workers were blocked. rapier's step now stays on
/// the caller's thread; two worlds with effects step concurrently to the end.
#[test]
fn two_worlds_step_concurrently_without_deadlock() {
    use std::sync::mpsc;
    use std::time::Duration;
    let (tx, rx) = mpsc::channel();
    for t in 0..2 {
        let tx = tx.clone();
        std::thread::spawn(move || {
            let mut w = World::new();
            w.physics.insert(
                RigidBodyBuilder::fixed(),
                ColliderBuilder::cuboid(10.0, 0.5, 10.0).translation(Vector::new(0.0, -0.5, 0.0)),
            );
            for i in 0..30 {
                w.physics.insert(
                    RigidBodyBuilder::dynamic().translation(Vector::new(
                        (i % 6) as Real,
                        1.0 + (i / 6) as Real,
                        0.0,
                    )),
                    ColliderBuilder::ball(0.3),
                );
            }
            w.effects
                .insert(cube_body(Vector::new(t as Real, 4.0, 2.0), Vector::ZERO));
            for _ in 0..300 {
                w.step();
            }
            tx.send(t).unwrap();
        });
    }
    for _ in 0..2 {
        rx.recv_timeout(Duration::from_secs(120))
            .expect("a world did not finish: deadlock");
    }
}

/// An effect that pushes an impulse and a force in a stage and then stops in it (a blow-up
/// detected at the end of its frame).
#[derive(Clone)]
struct Exploding {
    body: RigidBodyHandle,
    stopped: bool,
}

impl Effect for Exploding {
    fn after_rigid(&mut self, ctx: &mut StepContext<'_>) {
        if self.stopped {
            return;
        }
        ctx.apply_impulse(self.body, Vector::new(0.0, 1000.0, 0.0));
        ctx.add_force(self.body, Vector::new(500.0, 0.0, 0.0));
        self.stopped = true;
    }

    fn diagnostics(&self) -> Diagnostics {
        Diagnostics {
            health: if self.stopped {
                Health::Stopped {
                    reason: "blew up".into(),
                    step: 0,
                }
            } else {
                Health::Active
            },
            ..Default::default()
        }
    }
}

/// The impulses and forces of the frame in which an effect stops are discarded: the body moves
/// as if the effect had not been there, and the count is in the timings.
#[test]
fn ledger_of_a_stopping_frame_is_discarded() {
    let run = |with: bool| {
        let mut w = World::new();
        let (b, _) = w.physics.insert(
            RigidBodyBuilder::dynamic().translation(Vector::new(0.0, 5.0, 0.0)),
            ColliderBuilder::ball(0.5).density(100.0),
        );
        if with {
            w.effects.insert(Exploding {
                body: b,
                stopped: false,
            });
        }
        w.step();
        let discarded = w.timings().effects.first().map_or(0, |t| t.discarded);
        w.step();
        w.step();
        (w.physics.bodies[b].linvel(), discarded)
    };
    let (plain, _) = run(false);
    let (with, discarded) = run(true);
    println!("without the effect {plain:?}, with it {with:?}; discarded {discarded}");
    assert_eq!(plain, with);
    assert_eq!(discarded, 2);
}

/// An effect that pushes a finite but absurd impulse and force (a blow-up that has not turned
/// non-finite yet).
#[derive(Clone)]
struct Absurd(RigidBodyHandle);

impl Effect for Absurd {
    fn after_rigid(&mut self, ctx: &mut StepContext<'_>) {
        ctx.apply_impulse(self.0, Vector::new(0.0, 1.0e9, 0.0));
        ctx.add_force(self.0, Vector::new(1.0e12, 0.0, 0.0));
        ctx.apply_torque_impulse(self.0, Vector::new(0.0, 0.0, 1.0e9));
        // A sane one is kept.
        ctx.apply_impulse(self.0, Vector::new(1.0, 0.0, 0.0));
    }
}

/// Finite ledger entries that would change a body's velocity by more than
/// `MAX_VELOCITY_CHANGE` are refused and counted.
#[test]
fn absurd_ledger_entries_are_refused() {
    let mut w = World::new();
    w.physics.gravity = Vector::ZERO;
    let (b, _) = w.physics.insert(
        RigidBodyBuilder::dynamic(),
        ColliderBuilder::ball(0.5).mass(2.0),
    );
    w.effects.insert(Absurd(b));
    w.step();
    assert_eq!(w.timings().effects[0].rejected, 3);
    w.step();
    let v = w.physics.bodies[b].linvel();
    println!(
        "after two frames: {v:?}, rejected {}",
        w.timings().effects[0].rejected
    );
    assert!((v - Vector::new(1.0, 0.0, 0.0)).length() < 1e-6, "{v:?}");
    assert!(w.physics.bodies[b].angvel().length() < 1e-6);
}
