//! The shared particle-contact routine: rest at the thickness, momentum balance with a dynamic
//! body, bounded reaction on a light body touched by many particles.

use pliant::collision::ContactMaterial;
use pliant::coupling::{particle_candidates, resolve_particle_contacts, ContactParameters};
use pliant::prelude::*;

/// Free particles under gravity, colliding through the shared routine.
#[derive(Clone)]
struct Dust {
    x: Vec<Vector>,
    v: Vec<Vector>,
    inv_mass: Vec<Real>,
    params: ContactParameters,
    candidates: Vec<ColliderHandle>,
}

impl Dust {
    fn grid(centre: Vector, n: usize, spacing: Real, mass: Real, v: Vector) -> Self {
        let mut x = Vec::new();
        for i in 0..n {
            for k in 0..n {
                x.push(
                    centre
                        + Vector::new(
                            (i as Real - (n - 1) as Real / 2.0) * spacing,
                            0.0,
                            (k as Real - (n - 1) as Real / 2.0) * spacing,
                        ),
                );
            }
        }
        let count = x.len();
        Dust {
            x,
            v: vec![v; count],
            inv_mass: vec![1.0 / mass; count],
            params: ContactParameters {
                material: ContactMaterial {
                    restitution: 0.0,
                    friction: 0.5,
                    ..Default::default()
                },
                thickness: 0.02,
                resting_speed: 0.05,
            },
            candidates: Vec::new(),
        }
    }

    fn momentum(&self) -> Vector {
        self.v
            .iter()
            .zip(&self.inv_mass)
            .map(|(v, w)| *v / *w)
            .sum()
    }
}

impl Effect for Dust {
    fn after_rigid(&mut self, ctx: &mut StepContext<'_>) {
        let dt = ctx.dt;
        for (x, v) in self.x.iter_mut().zip(&mut self.v) {
            *v += ctx.gravity * dt;
            *x += *v * dt;
        }
        let view = ctx.colliders;
        particle_candidates(
            &view,
            &self.x,
            0.1,
            InteractionGroups::all(),
            &mut self.candidates,
        );
        resolve_particle_contacts(
            ctx,
            &self.candidates,
            &mut self.x,
            &mut self.v,
            &self.inv_mass,
            &self.params,
        );
    }
}

#[test]
fn particles_rest_at_the_thickness_on_a_floor() {
    let mut w = World::new();
    w.physics.insert(
        RigidBodyBuilder::fixed(),
        ColliderBuilder::cuboid(10.0, 0.5, 10.0).translation(Vector::new(0.0, -0.5, 0.0)),
    );
    let h = w.effects.insert(Dust::grid(
        Vector::new(0.0, 1.0, 0.0),
        5,
        0.1,
        0.01,
        Vector::ZERO,
    ));
    for _ in 0..120 {
        w.step();
    }
    let d = &w.effects[h];
    for x in &d.x {
        assert!((x.y - 0.02).abs() < 1e-4, "particle at {}", x.y);
    }
    assert!(d.v.iter().all(|v| v.length() < 1e-3));
}

#[test]
fn momentum_balances_and_light_body_reaction_is_bounded() {
    // Gravity off: 100 particles of 0.1 kg at 2 m/s hit a 1 kg ball.
    let mut w = World::new();
    w.physics.gravity = Vector::ZERO;
    let (ball, _) = w.physics.insert(
        RigidBodyBuilder::dynamic().translation(Vector::new(0.0, 0.0, 0.0)),
        ColliderBuilder::ball(0.5).mass(1.0),
    );
    let h = w.effects.insert(Dust::grid(
        Vector::new(0.0, 0.8, 0.0),
        10,
        0.05,
        0.1,
        Vector::new(0.0, -2.0, 0.0),
    ));
    let p0 = w.effects[h].momentum();
    for _ in 0..30 {
        w.step();
    }
    let ball_v = w.physics.bodies[ball].linvel();
    let p1 = w.effects[h].momentum() + ball_v * 1.0;
    let rel = (p1 - p0).length() / p0.length();
    println!("momentum before {p0:?} after {p1:?}: relative error {rel:.2e}; ball {ball_v:?}");
    assert!(rel < 1e-4);
    // Inelastic hits (e = 0) can bring the ball at most to the particles' own speed, 2 m/s.
    // Without mass splitting the ~20 particles touching it in the first frame would each push
    // as if alone and kick it to about 3.6 m/s.
    assert!(ball_v.y < -0.5 && ball_v.y > -2.0, "{ball_v:?}");
}
