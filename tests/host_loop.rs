//! pliant inside a host's own rapier loop: `EffectSet::step` in place of
//! `PhysicsPipeline::step`, the forces of stage 1 whatever the host does between the stages, and
//! `Send + Sync` for game engines' shared state.

use pliant::mesh::TriMesh;
use pliant::prelude::*;
use pliant::rigid::ImpulseBody;
use rapier3d::prelude::*;

/// A rapier scene in loose sets, as a game keeps it.
#[derive(Default)]
struct Host {
    pipeline: PhysicsPipeline,
    params: IntegrationParameters,
    islands: IslandManager,
    broad_phase: BroadPhaseBvh,
    narrow_phase: NarrowPhase,
    bodies: RigidBodySet,
    colliders: ColliderSet,
    joints: ImpulseJointSet,
    multibody_joints: MultibodyJointSet,
    soft_bodies: SoftBodySet,
    ccd: CCDSolver,
}

const GRAVITY: Vector = Vector::new(0.0, -9.81, 0.0);

impl Host {
    fn new() -> Self {
        let mut h = Host::default();
        let ground = h.bodies.insert(RigidBodyBuilder::fixed());
        h.colliders.insert_with_parent(
            ColliderBuilder::cuboid(10.0, 0.5, 10.0).translation(Vector::new(0.0, -0.5, 0.0)),
            ground,
            &mut h.bodies,
        );
        h
    }

    fn dynamic_box(&mut self, y: Real) -> RigidBodyHandle {
        let b = self
            .bodies
            .insert(RigidBodyBuilder::dynamic().translation(Vector::new(0.3, y, 0.0)));
        self.colliders.insert_with_parent(
            ColliderBuilder::cuboid(0.4, 0.4, 0.4).density(1000.0),
            b,
            &mut self.bodies,
        );
        b
    }

    fn step(&mut self, effects: &mut EffectSet) {
        effects
            .step(
                &mut self.pipeline,
                GRAVITY,
                &self.params,
                &mut self.islands,
                &mut self.broad_phase,
                &mut self.narrow_phase,
                &mut self.bodies,
                &mut self.colliders,
                &mut self.joints,
                &mut self.multibody_joints,
                &mut self.soft_bodies,
                &mut self.ccd,
                &(),
                &(),
            )
            .unwrap();
    }

    fn view(&mut self) -> RapierView<'_> {
        RapierView::new(
            GRAVITY,
            &self.params,
            &mut self.bodies,
            &self.colliders,
            &self.broad_phase,
            &self.narrow_phase,
        )
    }

    fn rapier_step(&mut self) {
        self.pipeline.step(
            GRAVITY,
            &self.params,
            &mut self.islands,
            &mut self.broad_phase,
            &mut self.narrow_phase,
            &mut self.bodies,
            &mut self.colliders,
            &mut self.joints,
            &mut self.multibody_joints,
            &mut self.soft_bodies,
            &mut self.ccd,
            &(),
            &(),
        );
    }
}

fn cube(y: Real) -> ImpulseBody {
    ImpulseBody::builder(TriMesh::cuboid(Vector::splat(0.25)).unwrap())
        .density(1000.0)
        .pose(Pose::from_translation(Vector::new(0.3, y, 0.0)))
        .build()
        .unwrap()
}

/// `EffectSet::step` gives bitwise what `World::step` gives, from the first frame on (no
/// `.scanning()` needed: the first step's empty broad phase is handled inside).
#[test]
fn one_call_step_matches_world_step() {
    let mut world = World::new();
    world.physics.insert(
        RigidBodyBuilder::fixed(),
        ColliderBuilder::cuboid(10.0, 0.5, 10.0).translation(Vector::new(0.0, -0.5, 0.0)),
    );
    let wb = world
        .physics
        .insert(
            RigidBodyBuilder::dynamic().translation(Vector::new(0.3, 0.4, 0.0)),
            ColliderBuilder::cuboid(0.4, 0.4, 0.4).density(1000.0),
        )
        .0;
    let wc = world.effects.insert(cube(1.5));

    let mut host = Host::new();
    let hb = host.dynamic_box(0.4);
    let mut effects = EffectSet::new();
    let hc = effects.insert(cube(1.5));
    for _ in 0..120 {
        world.step();
        host.step(&mut effects);
    }
    assert_eq!(world.effects[wc].state(), effects[hc].state());
    assert_eq!(
        world.physics.bodies[wb].translation(),
        host.bodies[hb].translation()
    );
    // The cube rests on the box (top at y = 0.8).
    let y = effects[hc].center_of_mass().y;
    println!("cube on the box at y = {y:.4} m");
    assert!((y - 1.05).abs() < 0.01, "cube at {y}");
}

/// An effect that pushes a constant 10 N force on one body in stage 1.
#[derive(Clone)]
struct Push(RigidBodyHandle);

impl Effect for Push {
    fn before_rigid(&mut self, ctx: &mut StepContext<'_>) {
        ctx.add_force(self.0, Vector::new(10.0, 0.0, 0.0));
    }
}

/// Stage 1 with a real dt, then no rapier step and stage 3 with dt = 0 (a paused pipeline, an
/// interpolating fixed-timestep host): the force of stage 1 is taken off, not left on the body.
#[test]
fn a_tick_without_rapier_step_leaves_no_force_behind() {
    let mut host = Host::new();
    let b = host.dynamic_box(3.0);
    host.bodies[b].add_force(Vector::new(0.0, 2.0, 0.0), true); // the host's own
    let mut effects = EffectSet::new();
    effects.insert(Push(b));
    effects.before_rigid(host.view()).unwrap();
    assert_eq!(host.bodies[b].user_force(), Vector::new(10.0, 2.0, 0.0));
    let mut paused = host.params;
    paused.dt = 0.0;
    effects
        .after_rigid(RapierView::new(
            GRAVITY,
            &paused,
            &mut host.bodies,
            &host.colliders,
            &host.broad_phase,
            &host.narrow_phase,
        ))
        .unwrap();
    assert_eq!(host.bodies[b].user_force(), Vector::new(0.0, 2.0, 0.0));

    // Stage 1 twice with no stage 3 between (a host that skipped it): no pile-up.
    effects.before_rigid(host.view()).unwrap();
    effects.before_rigid(host.view()).unwrap();
    assert_eq!(host.bodies[b].user_force(), Vector::new(10.0, 2.0, 0.0));
    host.rapier_step();
    effects.after_rigid(host.view()).unwrap();
    assert_eq!(host.bodies[b].user_force(), Vector::new(0.0, 2.0, 0.0));
}

/// Several rapier steps between the two stages: the force of stage 1 acts on each of them (it
/// stays on the body until stage 3), then comes off. Zero steps: it acts on none.
#[test]
fn forces_act_on_every_rapier_step_between_the_stages() {
    for steps in [0usize, 1, 3] {
        let mut host = Host::new();
        let b = host.dynamic_box(5.0);
        let mut effects = EffectSet::new();
        effects.insert(Push(b));
        effects.before_rigid(host.view()).unwrap();
        for _ in 0..steps {
            host.rapier_step();
        }
        effects.after_rigid(host.view()).unwrap();
        let vx = host.bodies[b].linvel().x;
        let mass = host.bodies[b].mass();
        let expected = 10.0 / mass * host.params.dt * steps as Real;
        println!("{steps} rapier steps: vx {vx:.6} m/s, expected {expected:.6}");
        assert!(
            (vx - expected).abs() < 1e-6,
            "{steps} steps: {vx} vs {expected}"
        );
        assert_eq!(host.bodies[b].user_force(), Vector::ZERO);
        // And nothing is left for the next frames.
        host.rapier_step();
        assert!((host.bodies[b].linvel().x - vx).abs() < 1e-7);
    }
}

/// Game engines keep their physics in shared state (a Bevy resource): the effect set and the
/// world must be `Send + Sync`.
#[test]
fn effect_set_and_world_are_send_and_sync() {
    fn send_sync<T: Send + Sync>() {}
    send_sync::<EffectSet>();
    send_sync::<World>();
    send_sync::<Box<dyn Effect>>();
}

/// Render normals straight from the effects, into buffers the caller keeps.
#[test]
fn cloth_and_shape_matching_normals_into_reuse_the_buffer() {
    use pliant::cloth::ClothBuilder;
    use pliant::rigid::ShapeMatchBody;
    let cloth = ClothBuilder::grid(Vector::ZERO, Vector::X * 0.1, Vector::Z * 0.1, 5, 4)
        .build()
        .unwrap();
    let mut n = Vec::new();
    cloth.normals_into(&mut n);
    assert_eq!(n.len(), 20);
    // A flat grid laid along x then z faces dv x du = +y.
    assert!(n.iter().all(|v| (*v - Vector::Y).length() < 1e-6), "{n:?}");
    let (ptr, cap) = (n.as_ptr(), n.capacity());
    cloth.normals_into(&mut n);
    assert_eq!((n.as_ptr(), n.capacity()), (ptr, cap));
    let body = ShapeMatchBody::builder(TriMesh::icosphere(0.5, 2).unwrap())
        .build()
        .unwrap();
    body.normals_into(&mut n);
    let c = body.center_of_mass();
    assert!(body
        .positions()
        .iter()
        .zip(&n)
        .all(|(p, v)| (*p - c).normalize().dot(*v) > 0.98));
}

/// Pins at run time: a falling cloth's corner pinned mid-air stops there, a pinned vertex
/// follows a kinematic target, and a vertex attached to a dynamic rapier body after build
/// pulls that body down (the pull reaches the body), then lets go when detached.
#[test]
fn pins_and_attachments_change_at_run_time() {
    use pliant::cloth::{ClothBuilder, PinTarget};
    let mut w = World::new();
    let (hanger, _) = w.physics.insert(
        RigidBodyBuilder::dynamic()
            .translation(Vector::new(3.0, 2.0, 0.0))
            .gravity_scale(0.0)
            .can_sleep(false),
        ColliderBuilder::ball(0.05).mass(1.0).sensor(true),
    );
    let c = w.effects.insert(
        ClothBuilder::grid(
            Vector::new(-0.5, 2.0, -0.5),
            Vector::X * 0.1,
            Vector::Z * 0.1,
            11,
            11,
        )
        .total_mass(1.21)
        .build()
        .unwrap(),
    );
    for _ in 0..10 {
        w.step();
    }
    // Pin a corner where it is, mid-fall.
    let corner = w.effects[c].positions()[0];
    w.effects[c].pin_here(0).unwrap();
    for _ in 0..30 {
        w.step();
    }
    let held = w.effects[c].positions()[0];
    println!("corner pinned at {corner:?}, after 0.5 s at {held:?}");
    assert!((held - corner).length() < 1e-6);
    // A kinematic target: move the pin 0.3 m along x over 30 frames.
    for f in 1..=30 {
        let target = corner + Vector::new(0.01 * f as Real, 0.0, 0.0);
        w.effects[c].set_pin(0, PinTarget::Fixed(target)).unwrap();
        w.step();
    }
    let moved = w.effects[c].positions()[0];
    assert!(
        (moved - (corner + Vector::new(0.3, 0.0, 0.0))).length() < 1e-5,
        "{moved:?}"
    );
    // Attach the far corner to the weightless body: the hanging cloth pulls it down.
    w.effects[c]
        .set_pin(
            120,
            PinTarget::Body {
                body: hanger,
                local: Vector::ZERO,
            },
        )
        .unwrap();
    for _ in 0..30 {
        w.step();
    }
    let v = w.physics.bodies[hanger].linvel();
    println!("attached body pulled to {v:?}");
    assert!(v.y < -0.1, "the pull did not reach the body: {v:?}");
    assert!(w.effects[c].release_pin(120));
    let y0 = w.physics.bodies[hanger].linvel().y;
    w.step();
    w.step();
    // Detached: no more pull on the weightless body.
    assert!((w.physics.bodies[hanger].linvel().y - y0).abs() < 0.05);
    assert!(matches!(
        w.effects[c].set_pin(999, PinTarget::Fixed(Vector::ZERO)),
        Err(pliant::PliantError::BadIndex { .. })
    ));
    assert!(w.effects[c]
        .set_pin(1, PinTarget::Fixed(Vector::splat(Real::NAN)))
        .is_err());
}
