//! The coupling scenes (shared by `coupling_vs_rapier` and the accuracy report): a trampoline
//! (a cloth of 21 x 21 vertices over 4 x 4 m, 4 kg, pinned at its corners 1.5 m up, catching
//! a ball or a box dropped from 1 m above it) and a box on a soft block (0.8 x 0.4 x 0.8 m,
//! E 500 kPa, nu 0.4, 256 kg, a 0.5 m box dropped from 1 cm), in pliant (default
//! `ClothParameters` / `FemParameters`, tweaked by [`Knobs`]) and with rapier 0.36's own soft
//! bodies (`SoftBodyBuilder::cloth` with `pinned_particles`, `SoftBodyBuilder::cuboid` with
//! corotational cells). [`simulate`] measures, over a run: whether the body was lost (fell
//! through or off), the deepest it went below the deformable's surface under it, its jitter
//! (the range of its height over the last second), its speed at the end and the median ms per
//! step of the whole world.

#![allow(dead_code)]

use std::time::{Duration, Instant};

use pliant::cloth::{ClothBuilder, ClothParameters};
use pliant::fem::{FemBody, FemParameters, Material, TetMesh};
use pliant::prelude::*;
use pliant::world::Sleep;
use rapier3d::prelude::{
    PhysicsWorld, SoftBodyBuilder, SoftBodyCellModel, SoftBodyHandle, SoftBodyMaterial,
};

pub const N: u32 = 21;
pub const SIZE: Real = 4.0;
pub const CLOTH_Y: Real = 1.5;
pub const CLOTH_MASS: Real = 4.0;
pub const BLOCK_HALF: Vector = Vector::new(0.4, 0.2, 0.4);
pub const BLOCK_MASS: Real = 256.0;
pub const BOX_HALF: Real = 0.25;

/// What falls onto the deformable.
#[derive(Clone, Copy)]
pub enum Drop {
    Ball,
    Box,
    BoxCorner,
    /// A 0.5 m box of this mass (kg) on the block.
    BoxOnBlock(Real),
}

impl Drop {
    pub fn name(self) -> String {
        match self {
            Drop::Ball => "1 kg ball r 0.15".into(),
            Drop::Box => "10 kg box 0.3 m".into(),
            Drop::BoxCorner => "10 kg box corner-first".into(),
            Drop::BoxOnBlock(m) => format!("box {:.1} : 1", m / BLOCK_MASS),
        }
    }

    /// Inserts the body with its lowest point `gap` above `top`; returns it and its half
    /// height (centre to lowest point).
    pub fn insert(self, w: &mut PhysicsWorld, top: Real, gap: Real) -> (RigidBodyHandle, Real) {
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

pub enum Deformable {
    PliantCloth(EffectHandle<pliant::cloth::Cloth>),
    PliantFem(EffectHandle<FemBody>),
    Rapier(SoftBodyHandle),
}

pub struct Run {
    pub world: World,
    pub body: RigidBodyHandle,
    pub low: Real,
    pub soft: Deformable,
}

pub fn ground(w: &mut PhysicsWorld) {
    w.insert(
        RigidBodyBuilder::fixed(),
        ColliderBuilder::cuboid(5.0, 0.5, 5.0).translation(Vector::new(0.0, -0.5, 0.0)),
    );
}

pub fn corners() -> [u32; 4] {
    [0, N - 1, N * (N - 1), N * N - 1]
}

/// The knobs of one run: pliant's parameters tweaked from their defaults, rapier's substeps.
#[derive(Clone, Copy)]
pub struct Knobs {
    pub cloth: fn(&mut ClothParameters),
    pub fem: fn(&mut FemParameters),
    pub rapier_substeps: usize,
    /// Whether the deformables may sleep (pliant's `Sleep`, rapier's `can_sleep`). Default
    /// `false`: rapier's soft bodies are built with `can_sleep(false)`, and pliant's effects
    /// with `Sleep::OFF` alike.
    pub sleep: bool,
}

impl Default for Knobs {
    fn default() -> Knobs {
        Knobs {
            cloth: |_| {},
            fem: |_| {},
            rapier_substeps: 4,
            sleep: false,
        }
    }
}

pub fn trampoline(drop: Drop, rapier: bool, knobs: Knobs) -> Run {
    let mut world = World::new();
    world.physics.integration_parameters.num_solver_iterations = knobs.rapier_substeps;
    ground(&mut world.physics);
    let s = SIZE / (N - 1) as Real;
    let origin = Vector::new(-SIZE / 2.0, CLOTH_Y, -SIZE / 2.0);
    let (du, dv) = (Vector::new(s, 0.0, 0.0), Vector::new(0.0, 0.0, s));
    let soft = if rapier {
        let b = SoftBodyBuilder::cloth(origin, du, dv, N as usize, N as usize)
            .mass(CLOTH_MASS)
            .pinned_particles(corners())
            .can_sleep(knobs.sleep);
        Deformable::Rapier(world.physics.insert_soft_body(b))
    } else {
        let mut params = ClothParameters {
            sleep: if knobs.sleep { Sleep::ON } else { Sleep::OFF },
            ..ClothParameters::default()
        };
        (knobs.cloth)(&mut params);
        let mut b = ClothBuilder::grid(origin, du, dv, N, N)
            .total_mass(CLOTH_MASS)
            .parameters(params);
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

pub fn box_on_block(drop: Drop, rapier: bool, knobs: Knobs) -> Run {
    let mut world = World::new();
    world.physics.integration_parameters.num_solver_iterations = knobs.rapier_substeps;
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
            .can_sleep(knobs.sleep);
        Deformable::Rapier(world.physics.insert_soft_body(b))
    } else {
        let mesh = TetMesh::cuboid(BLOCK_HALF, [8, 4, 8])
            .expect("block")
            .map_positions(|p| p + center)
            .expect("block");
        let mut params = FemParameters {
            material: Material::from_young_poisson(5.0e5, 0.4).expect("material"),
            sleep: if knobs.sleep { Sleep::ON } else { Sleep::OFF },
            ..FemParameters::default()
        };
        (knobs.fem)(&mut params);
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
    /// Whether the pliant deformable is still running (rapier's soft bodies: always).
    pub fn healthy(&self) -> bool {
        match &self.soft {
            Deformable::PliantCloth(h) => self.world.effects[*h].health().is_active(),
            Deformable::PliantFem(h) => self.world.effects[*h].health().is_active(),
            Deformable::Rapier(_) => true,
        }
    }

    /// Height of the deformable's surface under `(x, z)` (m): the cloth interpolated over its
    /// grid cell (by the rest layout), the block's highest vertex within the box's footprint.
    pub fn surface_under(&self, p: Vector) -> Option<Real> {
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

pub struct Outcome {
    pub lost: bool,
    /// The pliant deformable stopped (its instability check, or non-finite state).
    pub stopped: bool,
    pub depth: Real,
    pub jitter: Real,
    pub speed: Real,
    pub ms: f64,
}

pub fn simulate(run: Run, frames: usize) -> Outcome {
    simulate_all(vec![run], frames).pop().expect("one run")
}

/// Runs `runs` side by side, frame by frame in rotating order (so drifts in machine load hit
/// all alike), and measures each.
pub fn simulate_all(mut runs: Vec<Run>, frames: usize) -> Vec<Outcome> {
    struct Rec {
        times: Vec<Duration>,
        depth: Real,
        lost: bool,
        heights: Vec<Real>,
    }
    let mut recs: Vec<Rec> = runs
        .iter()
        .map(|_| Rec {
            times: Vec::with_capacity(frames),
            depth: 0.0,
            lost: false,
            heights: Vec::new(),
        })
        .collect();
    let m = runs.len();
    for f in 0..frames {
        for j in 0..m {
            let k = (j + f) % m;
            let (run, rec) = (&mut runs[k], &mut recs[k]);
            let last_second = (1.0 / run.world.physics.integration_parameters.dt).round() as usize;
            let t0 = Instant::now();
            run.world.step();
            rec.times.push(t0.elapsed());
            let c = run.world.physics.bodies[run.body].translation();
            if let Some(surface) = run.surface_under(c) {
                rec.depth = rec.depth.max(surface - (c.y - run.low));
                // Below the surface by more than its own size: through.
                rec.lost |= c.y < surface - run.low;
            } else {
                rec.lost = true; // off the deformable
            }
            if f + last_second >= frames {
                rec.heights.push(c.y);
            }
        }
    }
    runs.iter()
        .zip(recs)
        .map(|(run, mut rec)| {
            let jitter = rec.heights.iter().copied().fold(Real::MIN, Real::max)
                - rec.heights.iter().copied().fold(Real::MAX, Real::min);
            Outcome {
                lost: rec.lost,
                stopped: !run.healthy(),
                depth: rec.depth,
                jitter,
                speed: run.world.physics.bodies[run.body].linvel().length(),
                ms: median(&mut rec.times),
            }
        })
        .collect()
}

fn median(v: &mut [Duration]) -> f64 {
    v.sort();
    v[v.len() / 2].as_secs_f64() * 1e3
}

/// One knob family of a sweep: its name and its settings (label read from the parameters after
/// the tweak, and the knobs).
pub struct Family {
    pub name: String,
    pub settings: Vec<(String, bool, Knobs)>,
}

/// A family of cloth settings: each tweak applied to the default parameters, labelled by
/// `label` of the tweaked parameters; the no-op tweak `|_| {}` is the default.
fn cloth_family(
    name: &str,
    tweaks: &[fn(&mut ClothParameters)],
    default: usize,
    label: fn(&ClothParameters) -> String,
) -> Family {
    let settings = tweaks
        .iter()
        .enumerate()
        .map(|(i, &f)| {
            let mut p = ClothParameters::default();
            f(&mut p);
            let k = Knobs {
                cloth: f,
                ..Knobs::default()
            };
            (label(&p), i == default, k)
        })
        .collect();
    family(name, settings)
}

/// [`cloth_family`] for the FEM block.
fn fem_family(
    name: &str,
    tweaks: &[fn(&mut FemParameters)],
    default: usize,
    label: fn(&FemParameters) -> String,
) -> Family {
    let settings = tweaks
        .iter()
        .enumerate()
        .map(|(i, &f)| {
            let mut p = FemParameters::default();
            f(&mut p);
            let k = Knobs {
                fem: f,
                ..Knobs::default()
            };
            (label(&p), i == default, k)
        })
        .collect();
    family(name, settings)
}

fn cloth_iterations(p: &ClothParameters) -> u32 {
    match p.solver {
        pliant::cloth::ClothSolver::Implicit { iterations, .. }
        | pliant::cloth::ClothSolver::Pbd { iterations, .. } => iterations,
    }
}

fn set_cloth_iterations(p: &mut ClothParameters, n: u32) {
    match &mut p.solver {
        pliant::cloth::ClothSolver::Implicit { iterations, .. }
        | pliant::cloth::ClothSolver::Pbd { iterations, .. } => *iterations = n,
    }
}

fn family(name: &str, settings: Vec<(String, bool, Knobs)>) -> Family {
    Family {
        name: name.into(),
        settings,
    }
}

/// The contact knobs each side exposes, per scene: pliant's (read through the public
/// parameters, so a changed default shows up in the labels) and rapier's substeps. The
/// default setting of each family is marked.
pub fn families(trampoline_scene: bool) -> Vec<Family> {
    let d = Knobs::default();
    let mut out = Vec::new();
    if trampoline_scene {
        out.push(cloth_family(
            "pliant cloth substeps",
            &[|_| {}, |p| p.substeps *= 2, |p| p.substeps *= 4],
            0,
            |p| format!("{}", p.substeps),
        ));
        out.push(cloth_family(
            "pliant cloth iterations",
            &[
                |p| set_cloth_iterations(p, (cloth_iterations(p) / 4).max(1)),
                |p| set_cloth_iterations(p, (cloth_iterations(p) / 2).max(1)),
                |_| {},
                |p| set_cloth_iterations(p, cloth_iterations(p) * 4),
            ],
            2,
            |p| format!("{}", cloth_iterations(p)),
        ));
        out.push(cloth_family(
            "pliant cloth contact thickness",
            &[
                |p| p.contact.thickness *= 0.5,
                |_| {},
                |p| p.contact.thickness *= 2.0,
                |p| p.contact.thickness *= 4.0,
            ],
            1,
            |p| format!("{} m", p.contact.thickness),
        ));
    } else {
        out.push(fem_family(
            "pliant FEM substeps (min, auto factor)",
            &[
                |p| {
                    p.substeps = 1;
                    p.auto_substeps = p.auto_substeps.map(|f| f * 2.0);
                },
                |_| {},
                |p| {
                    p.substeps *= 2;
                    p.auto_substeps = p.auto_substeps.map(|f| f * 0.5);
                },
                |p| {
                    p.substeps *= 4;
                    p.auto_substeps = p.auto_substeps.map(|f| f * 0.25);
                },
            ],
            1,
            |p| format!("{}, {:?}", p.substeps, p.auto_substeps),
        ));
        out.push(fem_family(
            "pliant FEM contact thickness",
            &[
                |p| p.contact.thickness *= 0.5,
                |_| {},
                |p| p.contact.thickness *= 2.0,
            ],
            1,
            |p| format!("{} m", p.contact.thickness),
        ));
    }
    out.push(family(
        "rapier soft body substeps",
        [2usize, 4, 8]
            .iter()
            .map(|&n| {
                (
                    format!("{n}"),
                    n == 4,
                    Knobs {
                        rapier_substeps: n,
                        ..d
                    },
                )
            })
            .collect(),
    ));
    out
}

/// One measured setting of a coupling sweep.
pub struct KnobRow {
    pub family: String,
    pub setting: String,
    pub default: bool,
    pub outcome: Outcome,
}

/// The knob sweep of one scene: the 10 kg box on the trampoline (`trampoline_scene`) or the
/// box at 10 : 1 on the block, every setting of every family of [`families`], `frames` frames,
/// all runs interleaved.
pub fn knob_sweep(
    trampoline_scene: bool,
    frames: usize,
    progress: &mut dyn FnMut(&str),
) -> Vec<KnobRow> {
    let mut rows = Vec::new();
    let mut runs = Vec::new();
    for fam in families(trampoline_scene) {
        let rapier = fam.name.starts_with("rapier");
        for (setting, default, knobs) in fam.settings {
            runs.push(if trampoline_scene {
                trampoline(Drop::Box, rapier, knobs)
            } else {
                box_on_block(Drop::BoxOnBlock(10.0 * BLOCK_MASS), rapier, knobs)
            });
            rows.push((fam.name.clone(), setting, default));
        }
    }
    progress(&format!("{} runs interleaved, {frames} frames", runs.len()));
    simulate_all(runs, frames)
        .into_iter()
        .zip(rows)
        .map(|(outcome, (family, setting, default))| KnobRow {
            family,
            setting,
            default,
            outcome,
        })
        .collect()
}
