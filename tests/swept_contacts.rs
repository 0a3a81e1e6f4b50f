//! The collision layer's swept (continuous) particle tests: previous poses extrapolated from
//! velocities, swept contacts against fast and thin colliders, swept candidates, and the swept
//! particle routine against a plate faster than the particles' thickness per step.

use pliant::collision::ContactMaterial;
use pliant::coupling::{
    particle_candidates, resolve_particle_contacts, resolve_particle_contacts_swept,
    ContactParameters,
};
use pliant::prelude::*;
use rapier3d::parry::bounding_volume::Aabb;

fn world(gravity: Vector) -> World {
    let mut w = World::new();
    w.physics.gravity = gravity;
    w
}

/// Runs `f` inside the after-rigid stage of one world step.
struct Probe<F: FnMut(&mut StepContext<'_>) + Send + 'static>(F);

/// A closure is not copied: the probe is not part of snapshots.
impl<F: FnMut(&mut StepContext<'_>) + Send + 'static> pliant::world::EffectClone for Probe<F> {
    fn clone_effect(&self) -> Option<Box<dyn Effect>> {
        None
    }
}

impl<F: FnMut(&mut StepContext<'_>) + Send + Sync + 'static> Effect for Probe<F> {
    fn after_rigid(&mut self, ctx: &mut StepContext<'_>) {
        (self.0)(ctx);
    }
}

#[test]
fn previous_pose_rewinds_a_moving_body() {
    let mut w = world(Vector::ZERO);
    let (_, co) = w.physics.insert(
        RigidBodyBuilder::dynamic()
            .translation(Vector::new(1.0, 2.0, 3.0))
            .linvel(Vector::new(6.0, 0.0, -3.0))
            .angvel(Vector::new(0.0, 2.0, 0.0)),
        ColliderBuilder::cuboid(0.5, 0.1, 0.2).translation(Vector::new(0.3, 0.0, 0.0)),
    );
    let start = *w.physics.colliders[co].position();
    let out = std::sync::Arc::new(std::sync::Mutex::new(None));
    let o = out.clone();
    w.effects.insert(Probe(move |ctx: &mut StepContext<'_>| {
        *o.lock().unwrap() = ctx.colliders.previous_pose(co, ctx.dt);
    }));
    w.step();
    let back = out.lock().unwrap().expect("pose");
    // Constant velocity, no gravity: the rewound pose is the pose before the step.
    assert!(
        (back.translation - start.translation).length() < 2e-3,
        "{back:?} vs {start:?}"
    );
    assert!(back.rotation.angle_between(start.rotation) < 2e-3);
}

#[test]
fn swept_contact_catches_a_ball_that_passed_a_point() {
    // A ball of radius 0.2 at 50 m/s moves 0.83 m per frame: from in front of the point to
    // past it. The discrete test sees nothing; the swept one finds the entry on the near side.
    let mut w = world(Vector::ZERO);
    let (_, ball) = w.physics.insert(
        RigidBodyBuilder::dynamic()
            .translation(Vector::new(0.0, 0.5, 0.0))
            .linvel(Vector::new(0.0, -50.0, 0.0)),
        ColliderBuilder::ball(0.2),
    );
    let out = std::sync::Arc::new(std::sync::Mutex::new(None));
    let o = out.clone();
    w.effects.insert(Probe(move |ctx: &mut StepContext<'_>| {
        let p = Vector::ZERO;
        let discrete = ctx.colliders.contact(ball, p, 0.01);
        let swept = ctx.colliders.swept_contact(ball, p, p, ctx.dt, 0.0, 0.01);
        let mut cands = Vec::new();
        let tiny = Aabb::new(Vector::splat(-0.01), Vector::splat(0.01));
        ctx.colliders
            .swept_candidates(&tiny, 1.0, ctx.dt, InteractionGroups::all(), &mut cands);
        let mut plain = Vec::new();
        ctx.colliders
            .candidates(&tiny, InteractionGroups::all(), &mut plain);
        *o.lock().unwrap() = Some((discrete, swept, cands, plain));
    }));
    w.step();
    let (discrete, swept, cands, plain) = out.lock().unwrap().take().unwrap();
    assert!(
        discrete.is_none(),
        "the ball is past the point: {discrete:?}"
    );
    let s = swept.expect("swept hit");
    // The ball's centre moved from 0.5 to about -0.33; the point met its lower surface.
    assert!(s.toi > 0.0 && s.toi < 1.0);
    assert!(
        s.normal.y < -0.99,
        "entered through the bottom: {:?}",
        s.normal
    );
    assert!(s.velocity.y < -49.0);
    assert_eq!(cands, vec![ball], "swept candidates find it");
    assert!(
        plain.is_empty(),
        "its current bounds alone do not reach the point"
    );
}

#[test]
fn swept_particles_stay_in_front_of_a_fast_thin_plate() {
    // A 1 cm plate at 30 m/s (0.5 m per frame) sweeps through a row of resting particles.
    for swept in [true, false] {
        let mut w = world(Vector::ZERO);
        let (plate, _) = w.physics.insert(
            RigidBodyBuilder::kinematic_velocity_based()
                .translation(Vector::new(0.0, 0.3, 0.0))
                .linvel(Vector::new(0.0, -30.0, 0.0)),
            ColliderBuilder::cuboid(1.0, 0.005, 1.0),
        );
        let n = 5;
        let x0: Vec<Vector> = (0..n)
            .map(|i| Vector::new(i as Real * 0.1 - 0.2, 0.0, 0.0))
            .collect();
        let state = std::sync::Arc::new(std::sync::Mutex::new((x0.clone(), vec![Vector::ZERO; n])));
        let s = state.clone();
        let params = ContactParameters {
            material: ContactMaterial {
                restitution: 0.0,
                friction: 0.0,
                ..Default::default()
            },
            thickness: 0.01,
            resting_speed: 0.05,
        };
        w.effects.insert(Probe(move |ctx: &mut StepContext<'_>| {
            let mut guard = s.lock().unwrap();
            let (x, v) = &mut *guard;
            let previous = x.clone();
            let mut cands = Vec::new();
            particle_candidates(&ctx.colliders, x, 1.0, InteractionGroups::all(), &mut cands);
            let inv = vec![1.0; x.len()];
            if swept {
                resolve_particle_contacts_swept(
                    ctx, &cands, &previous, x, v, &inv, &params, ctx.dt, 0.0,
                );
            } else {
                resolve_particle_contacts(ctx, &cands, x, v, &inv, &params);
            }
        }));
        for _ in 0..3 {
            w.step();
        }
        let plate_y = w.physics.bodies[plate].translation().y;
        let (x, v) = state.lock().unwrap().clone();
        for (p, v) in x.iter().zip(&v) {
            if swept {
                assert!(
                    p.y < plate_y - 0.005,
                    "particle {p:?} behind the plate at {plate_y}"
                );
                assert!(
                    (v.y + 30.0).abs() < 1e-3,
                    "carried along at the plate's speed: {v:?}"
                );
            } else {
                // Without the sweep the plate passes the particles untouched.
                assert!(p.y > plate_y, "{p:?} vs {plate_y}");
            }
        }
    }
}

#[test]
fn a_one_sided_mesh_left_through_its_back_is_no_contact() {
    // An open square facing +y; a point moving up through it from below exits the "solid".
    let mut w = world(Vector::ZERO);
    let verts = vec![
        Vector::new(-1.0, 0.0, -1.0),
        Vector::new(1.0, 0.0, -1.0),
        Vector::new(1.0, 0.0, 1.0),
        Vector::new(-1.0, 0.0, 1.0),
    ];
    let co = w.physics.insert_collider(
        ColliderBuilder::trimesh(verts, vec![[0, 2, 1], [0, 3, 2]]).expect("mesh"),
        None,
    );
    let out = std::sync::Arc::new(std::sync::Mutex::new(None));
    let o = out.clone();
    w.effects.insert(Probe(move |ctx: &mut StepContext<'_>| {
        let up = ctx.colliders.swept_contact(
            co,
            Vector::new(0.0, -0.3, 0.0),
            Vector::new(0.0, 0.3, 0.0),
            ctx.dt,
            0.0,
            0.0,
        );
        let down = ctx.colliders.swept_contact(
            co,
            Vector::new(0.0, 0.3, 0.0),
            Vector::new(0.0, -0.3, 0.0),
            ctx.dt,
            0.0,
            0.0,
        );
        *o.lock().unwrap() = Some((up, down));
    }));
    w.step();
    let (up, down) = out.lock().unwrap().take().unwrap();
    assert!(up.is_none(), "leaving through the back: {up:?}");
    let d = down.expect("entering through the front");
    assert!((d.toi - 0.5).abs() < 1e-5 && d.normal.y > 0.99);
}
