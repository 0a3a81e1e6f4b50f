//! The coupling scenes side by side with rapier 0.36's own soft bodies, at rapier's default step
//! (1/60 s) and each simulator's default parameters:
//!
//! - **trampoline**: a cloth of 21 x 21 vertices over 4 x 4 m (4 kg), pinned at its four
//!   corners 1.5 m up, catches a 1 kg ball (r 0.15 m), a 10 kg box (0.3 m) and the same box
//!   corner-first, each dropped from 1 m above it. pliant: `ClothBuilder::grid` with default
//!   `ClothParameters`; rapier: `SoftBodyBuilder::cloth` with `pinned_particles`.
//! - **box on block**: a soft block 0.8 x 0.4 x 0.8 m (8 x 4 x 8 cells, E 500 kPa, nu 0.4,
//!   256 kg) on the ground, a 0.5 m box dropped onto it from 1 cm at mass ratios box : block of
//!   10 : 1, 1 : 1 and 0.1 : 1. pliant: `FemBody` with default `FemParameters` and that
//!   material; rapier: `SoftBodyBuilder::cuboid` with corotational cells.
//!
//! Per row, over 5 s: whether the body fell through or was thrown off, the deepest it went
//! below the deformable's surface under it (m), its jitter (the range of its height over the
//! last second, m), its speed at 5 s (m/s) and the median time per step (ms, the whole world:
//! rapier's step and pliant's effects, or rapier's step with its soft bodies). The verdict
//! line says, per scene, whether pliant held everything rapier held.
//!
//! `cargo bench --bench coupling_vs_rapier` (add `-- --quick` for 2 s runs).

use std::time::{Duration, Instant};

use pliant::cloth::ClothBuilder;
use pliant::fem::{FemBody, FemParameters, Material, TetMesh};
use pliant::prelude::*;
use rapier3d::prelude::{
    PhysicsWorld, SoftBodyBuilder, SoftBodyCellModel, SoftBodyHandle, SoftBodyMaterial,
};

const N: u32 = 21;
const SIZE: Real = 4.0;
const CLOTH_Y: Real = 1.5;
const CLOTH_MASS: Real = 4.0;
const BLOCK_HALF: Vector = Vector::new(0.4, 0.2, 0.4);
const BLOCK_MASS: Real = 256.0;
const BOX_HALF: Real = 0.25;

/// What falls onto the deformable.
#[derive(Clone, Copy)]
enum Drop {
    Ball,
    Box,
    BoxCorner,
    /// A 0.5 m box of this mass (kg) on the block.
    BoxOnBlock(Real),
}

impl Drop {
    fn name(self) -> String {
        match self {
            Drop::Ball => "1 kg ball r 0.15".into(),
            Drop::Box => "10 kg box 0.3 m".into(),
            Drop::BoxCorner => "10 kg box corner-first".into(),
            Drop::BoxOnBlock(m) => format!("box {:.1} : 1", m / BLOCK_MASS),
        }
    }

    /// Inserts the body with its lowest point `gap` above `top`; returns it and its half
    /// height (centre to lowest point).
    fn insert(self, w: &mut PhysicsWorld, top: Real, gap: Real) -> (RigidBodyHandle, Real) {
        let (collider, rot, low) = match self {
            Drop::Ball => (ColliderBuilder::ball(0.15).mass(1.0), Vector::ZERO, 0.15),
            Drop::Box => (
                ColliderBuilder::cuboid(0.15, 0.15, 0.15).mass(10.0),
                Vector::ZERO,
                0.15,
            ),
            Drop::BoxCorner => {
                // A cube stood on its corner: the body diagonal vertical.
                let axis = Vector::new(1.0, 0.0, -1.0).normalize();
                let angle = (1.0 / 3.0f32.sqrt()).acos();
                (
                    ColliderBuilder::cuboid(0.15, 0.15, 0.15).mass(10.0),
                    axis * angle,
                    0.15 * 3.0f32.sqrt(),
                )
            }
            Drop::BoxOnBlock(m) => (
                ColliderBuilder::cuboid(BOX_HALF, BOX_HALF, BOX_HALF).mass(m),
                Vector::ZERO,
                BOX_HALF,
            ),
        };
        let y = top + gap + low;
        let (h, _) = w.insert(
            RigidBodyBuilder::dynamic()
                .translation(Vector::new(0.05, y, -0.03))
                .rotation(rot)
                .can_sleep(false),
            collider.friction(0.6),
        );
        (h, low)
    }
}

enum Deformable {
    PliantCloth(EffectHandle<pliant::cloth::Cloth>),
    PliantFem(EffectHandle<FemBody>),
    Rapier(SoftBodyHandle),
}

struct Run {
    world: World,
    body: RigidBodyHandle,
    low: Real,
    soft: Deformable,
}

fn ground(w: &mut PhysicsWorld) {
    w.insert(
        RigidBodyBuilder::fixed(),
        ColliderBuilder::cuboid(5.0, 0.5, 5.0).translation(Vector::new(0.0, -0.5, 0.0)),
    );
}

fn corners() -> [u32; 4] {
    [0, N - 1, N * (N - 1), N * N - 1]
}

fn trampoline(drop: Drop, rapier: bool) -> Run {
    let mut world = World::new();
    ground(&mut world.physics);
    let s = SIZE / (N - 1) as Real;
    let origin = Vector::new(-SIZE / 2.0, CLOTH_Y, -SIZE / 2.0);
    let (du, dv) = (Vector::new(s, 0.0, 0.0), Vector::new(0.0, 0.0, s));
    let soft = if rapier {
        let b = SoftBodyBuilder::cloth(origin, du, dv, N as usize, N as usize)
            .mass(CLOTH_MASS)
            .pinned_particles(corners())
            .can_sleep(false);
        Deformable::Rapier(world.physics.insert_soft_body(b))
    } else {
        let mut b = ClothBuilder::grid(origin, du, dv, N, N).total_mass(CLOTH_MASS);
        for c in corners() {
            b = b.pin(c);
        }
        Deformable::PliantCloth(world.effects.insert(b.build().expect("cloth")))
    };
    let (body, low) = drop.insert(&mut world.physics, CLOTH_Y, 1.0);
    Run {
        world,
        body,
        low,
        soft,
    }
}

fn box_on_block(drop: Drop, rapier: bool) -> Run {
    let mut world = World::new();
    ground(&mut world.physics);
    let center = Vector::new(0.0, BLOCK_HALF.y, 0.0);
    let soft = if rapier {
        let b = SoftBodyBuilder::cuboid(center, BLOCK_HALF, 9, 5, 9)
            .cell_model(SoftBodyCellModel::Corotational)
            .material(SoftBodyMaterial {
                young_modulus: 5.0e5,
                poisson_ratio: 0.4,
                ..SoftBodyMaterial::default()
            })
            .mass(BLOCK_MASS)
            .can_sleep(false);
        Deformable::Rapier(world.physics.insert_soft_body(b))
    } else {
        let mesh = TetMesh::cuboid(BLOCK_HALF, [8, 4, 8])
            .expect("block")
            .map_positions(|p| p + center)
            .expect("block");
        let params = FemParameters {
            material: Material::from_young_poisson(5.0e5, 0.4).expect("material"),
            ..FemParameters::default()
        };
        let body = FemBody::builder(mesh)
            .total_mass(BLOCK_MASS)
            .parameters(params)
            .build()
            .expect("FEM block");
        Deformable::PliantFem(world.effects.insert(body))
    };
    let (body, low) = drop.insert(&mut world.physics, 2.0 * BLOCK_HALF.y, 0.01);
    Run {
        world,
        body,
        low,
        soft,
    }
}

impl Run {
    /// Height of the deformable's surface under `(x, z)` (m): the cloth interpolated over its
    /// grid cell (by the rest layout), the block's highest vertex within the box's footprint.
    fn surface_under(&self, p: Vector) -> Option<Real> {
        let positions: Vec<Vector> = match &self.soft {
            Deformable::PliantCloth(h) => self.world.effects[*h].positions().to_vec(),
            Deformable::PliantFem(h) => self.world.effects[*h].positions().to_vec(),
            Deformable::Rapier(h) => self.world.physics.soft_bodies[*h]
                .particle_positions()
                .collect(),
        };
        if matches!(self.soft, Deformable::PliantFem(_)) || positions.len() != (N * N) as usize {
            // A block: the top of its vertices within the box's footprint.
            return positions
                .iter()
                .filter(|q| (q.x - p.x).abs() < BOX_HALF && (q.z - p.z).abs() < BOX_HALF)
                .map(|q| q.y)
                .reduce(Real::max);
        }
        let s = SIZE / (N - 1) as Real;
        let (fx, fz) = ((p.x + SIZE / 2.0) / s, (p.z + SIZE / 2.0) / s);
        if !(0.0..(N - 1) as Real).contains(&fx) || !(0.0..(N - 1) as Real).contains(&fz) {
            return None;
        }
        let (i, j) = (fx.floor() as u32, fz.floor() as u32);
        let (a, b) = (fx - i as Real, fz - j as Real);
        let y = |i: u32, j: u32| positions[(j * N + i) as usize].y;
        Some(
            (1.0 - a) * (1.0 - b) * y(i, j)
                + a * (1.0 - b) * y(i + 1, j)
                + (1.0 - a) * b * y(i, j + 1)
                + a * b * y(i + 1, j + 1),
        )
    }
}

struct Outcome {
    lost: bool,
    depth: Real,
    jitter: Real,
    speed: Real,
    ms: f64,
}

fn simulate(mut run: Run, frames: usize) -> Outcome {
    let dt = run.world.physics.integration_parameters.dt;
    let last_second = (1.0 / dt).round() as usize;
    let mut times = Vec::with_capacity(frames);
    let (mut depth, mut lost): (Real, bool) = (0.0, false);
    let mut heights = Vec::new();
    for f in 0..frames {
        let t0 = Instant::now();
        run.world.step();
        times.push(t0.elapsed());
        let b = &run.world.physics.bodies[run.body];
        let c = b.translation();
        if let Some(surface) = run.surface_under(c) {
            depth = depth.max(surface - (c.y - run.low));
            // Below the surface by more than its own size: through.
            lost |= c.y < surface - run.low;
        } else {
            lost = true; // off the deformable
        }
        if f + last_second >= frames {
            heights.push(c.y);
        }
    }
    let b = &run.world.physics.bodies[run.body];
    let jitter = heights.iter().copied().fold(Real::MIN, Real::max)
        - heights.iter().copied().fold(Real::MAX, Real::min);
    Outcome {
        lost,
        depth,
        jitter,
        speed: b.linvel().length(),
        ms: median(&mut times),
    }
}

fn median(v: &mut [Duration]) -> f64 {
    v.sort();
    v[v.len() / 2].as_secs_f64() * 1e3
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let seconds = if quick { 2.0 } else { 5.0 };
    let frames = (seconds * 60.0) as usize;
    println!("coupling scenes at dt 1/60, {seconds} s, default parameters of each simulator");
    println!();
    println!(
        "| scene | body | simulator | held | deepest below surface (m) | jitter last 1 s (m) | speed at end (m/s) | ms/step |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    let mut verdicts = Vec::new();
    type Scene = fn(Drop, bool) -> Run;
    let scenes: [(&str, Scene, Vec<Drop>); 2] = [
        (
            "trampoline",
            trampoline,
            vec![Drop::Ball, Drop::Box, Drop::BoxCorner],
        ),
        (
            "box on block (E 500 kPa)",
            box_on_block,
            vec![
                Drop::BoxOnBlock(10.0 * BLOCK_MASS),
                Drop::BoxOnBlock(BLOCK_MASS),
                Drop::BoxOnBlock(0.1 * BLOCK_MASS),
            ],
        ),
    ];
    for (scene, make, drops) in scenes {
        let mut pliant_holds_all_rapier_holds = true;
        let mut pliant_as_still = true;
        for drop in drops {
            let mut held = [false; 2];
            let mut jitter = [0.0; 2];
            for (k, rapier) in [false, true].into_iter().enumerate() {
                let o = simulate(make(drop, rapier), frames);
                held[k] = !o.lost;
                jitter[k] = o.jitter;
                println!(
                    "| {scene} | {} | {} | {} | {:.4} | {:.4} | {:.3} | {:.2} |",
                    drop.name(),
                    if rapier { "rapier soft body" } else { "pliant" },
                    if o.lost { "NO" } else { "yes" },
                    o.depth,
                    o.jitter,
                    o.speed,
                    o.ms
                );
            }
            if held[1] && !held[0] {
                pliant_holds_all_rapier_holds = false;
            }
            // As still as rapier's, or within the 2 mm the coupling suite asks for.
            if jitter[0] > jitter[1].max(0.002) {
                pliant_as_still = false;
            }
        }
        verdicts.push((scene, pliant_holds_all_rapier_holds, pliant_as_still));
    }
    println!();
    for (scene, held, still) in verdicts {
        println!(
            "verdict {scene}: pliant {} every body rapier's soft bodies held; as still as rapier's or within 2 mm: {}",
            if held { "held" } else { "MISSED" },
            if still { "yes" } else { "NO" }
        );
    }
}
