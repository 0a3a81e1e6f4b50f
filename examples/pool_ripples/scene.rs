//! The classic "pool ripples" scene, shared by the `pool_ripples` example, the water benchmark
//! and the accuracy report: the classic 100 x 100 pool (x and z in [-5, 4.9], still surface at
//! y = 0, floor at y = -1) with walls just outside its columns, two 1 x 1 x 1 m rapier cubes of
//! density 500 floating half submerged at (0, 0, 0) and (-2.12, 0, 0), the first pushed across
//! the pool by a scripted force, and a drop of water at the start. Gravity is rapier's
//! (0, -9.81, 0).

#![allow(dead_code)]

use pliant::prelude::*;
use pliant::water::{ShallowWater, ShallowWaterParameters};

/// The scripted push on the first cube: this force (N) from `PUSH_START` to `PUSH_END` (s).
pub const PUSH: Vector = Vector::new(300.0, 0.0, 60.0);
pub const PUSH_START: Real = 1.0;
pub const PUSH_END: Real = 4.0;

/// A pool scene: the world, its water and its floating bodies.
pub struct Pool {
    pub world: World,
    pub water: EffectHandle<ShallowWater>,
    pub bodies: Vec<RigidBodyHandle>,
    /// The body the scripted force pushes, if any.
    pub pushed: Option<RigidBodyHandle>,
    frame: usize,
}

/// A fixed floor under the pool and walls just outside its columns (so they stand over no
/// column and cost the water nothing).
fn basin(world: &mut World, water: &ShallowWater) {
    let g = *water.grid();
    let lo = g.point(0, 0, 0.0);
    let hi = g.point(g.nx() - 1, g.nz() - 1, 0.0);
    let (cx, cz) = (0.5 * (lo.x + hi.x), 0.5 * (lo.z + hi.z));
    let (hx, hz) = (0.5 * (hi.x - lo.x), 0.5 * (hi.z - lo.z));
    let floor = g.floor();
    let t = 0.1;
    let gap = 0.5 * g.spacing() + 0.01;
    world.physics.insert(
        RigidBodyBuilder::fixed().translation(Vector::new(cx, floor - t, cz)),
        ColliderBuilder::cuboid(hx + gap + 2.0 * t, t, hz + gap + 2.0 * t),
    );
    let top = water.rest_depth() + 0.3;
    let y = floor + 0.5 * top;
    for (x, z, ex, ez) in [
        (lo.x - gap - t, cz, t, hz + gap + 2.0 * t),
        (hi.x + gap + t, cz, t, hz + gap + 2.0 * t),
        (cx, lo.z - gap - t, hx + gap, t),
        (cx, hi.z + gap + t, hx + gap, t),
    ] {
        world.physics.insert(
            RigidBodyBuilder::fixed().translation(Vector::new(x, y, z)),
            ColliderBuilder::cuboid(ex, 0.5 * top, ez),
        );
    }
}

fn cube(world: &mut World, at: Vector, half: Real, density: Real) -> RigidBodyHandle {
    world
        .physics
        .insert(
            RigidBodyBuilder::dynamic().translation(at),
            ColliderBuilder::cuboid(half, half, half).density(density),
        )
        .0
}

impl Pool {
    /// The classic scene with the given water parameters.
    pub fn classic(params: ShallowWaterParameters) -> Pool {
        let mut world = World::new();
        let mut water = ShallowWater::classic_pool()
            .parameters(params)
            .build()
            .expect("classic pool");
        water.drop_water(2.5, 2.0, 0.5, 0.3).expect("drop");
        basin(&mut world, &water);
        let a = cube(&mut world, Vector::new(0.0, 0.0, 0.0), 0.5, 500.0);
        let b = cube(&mut world, Vector::new(-2.12, 0.0, 0.0), 0.5, 500.0);
        let water = world.effects.insert(water);
        Pool {
            world,
            water,
            bodies: vec![a, b],
            pushed: Some(a),
            frame: 0,
        }
    }

    /// The classic pool with two flat 1.2 x 0.5 x 1.2 m boxes of density 500 instead of the
    /// cubes, let go 2 cm above the still surface, the same push and drop: a well-posed variant
    /// for convergence studies. (The classic cubes start half
    /// submerged in water that has not been pushed aside yet, and face-up on water of twice their
    /// density, an unstable balance: both amplify any difference between two runs.)
    pub fn calm(params: ShallowWaterParameters) -> Pool {
        let mut world = World::new();
        let mut water = ShallowWater::classic_pool()
            .parameters(params)
            .build()
            .expect("classic pool");
        water.drop_water(2.5, 2.0, 0.5, 0.3).expect("drop");
        basin(&mut world, &water);
        let flat = |world: &mut World, at: Vector| {
            world
                .physics
                .insert(
                    RigidBodyBuilder::dynamic().translation(at),
                    ColliderBuilder::cuboid(0.6, 0.25, 0.6).density(500.0),
                )
                .0
        };
        let a = flat(&mut world, Vector::new(0.0, 0.27, 0.0));
        let b = flat(&mut world, Vector::new(-2.12, 0.27, 0.0));
        let water = world.effects.insert(water);
        Pool {
            world,
            water,
            bodies: vec![a, b],
            pushed: Some(a),
            frame: 0,
        }
    }

    /// A large pool: `n x n` columns 0.1 m apart, 1 m deep, with ten floating boxes of
    /// assorted sizes and densities spread over it and a drop at the start; no scripted force.
    pub fn large(n: usize, params: ShallowWaterParameters) -> Pool {
        let mut world = World::new();
        let half = 0.05 * (n - 1) as Real;
        let mut water = ShallowWater::builder(n, n, 0.1)
            .origin(Vector::new(-half, -1.0, -half))
            .parameters(params)
            .build()
            .expect("large pool");
        water
            .drop_water(0.3 * half, -0.2 * half, 0.8, 0.3)
            .expect("drop");
        basin(&mut world, &water);
        let mut bodies = Vec::new();
        for k in 0..10 {
            let a = k as Real * 2.399; // golden angle: spread without overlaps
            let r = 0.75 * half * ((k as Real + 0.5) / 10.0).sqrt();
            let size = 0.35 + 0.05 * (k % 4) as Real;
            let density = 300.0 + 60.0 * k as Real;
            let at = Vector::new(r * a.cos(), 0.1, r * a.sin());
            bodies.push(cube(&mut world, at, size, density));
        }
        let water = world.effects.insert(water);
        Pool {
            world,
            water,
            bodies,
            pushed: None,
            frame: 0,
        }
    }

    /// One frame: the scripted force, then `World::step`.
    pub fn step(&mut self) {
        let dt = self.world.physics.integration_parameters.dt;
        let t = self.frame as Real * dt;
        if let Some(b) = self.pushed {
            let rb = &mut self.world.physics.bodies[b];
            rb.reset_forces(true);
            if (PUSH_START..PUSH_END).contains(&t) {
                rb.add_force(PUSH, true);
            }
        }
        self.world.step();
        self.frame += 1;
    }

    /// Frames stepped.
    pub fn frames(&self) -> usize {
        self.frame
    }
}
