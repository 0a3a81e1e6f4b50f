//! The FEM comparison scene (shared by `fem_vs_rapier` and the accuracy report): a tet body,
//! E = 14000 Pa, nu = 0.4, 1 kg per vertex, dropped with its bottom 0.92 m above a fixed ground
//! (friction 0.5, no restitution), frames of 1/60 s, in pliant (`FemBody`, default
//! `FemParameters` with that material) and in rapier 0.36 (`SoftBodyBuilder` with cells).
//!
//! Accuracy knobs swept: pliant's `auto_substeps` factor `f` (substeps `dt / (f x stable
//! substep)`, the rule a user's default follows, `f = 0.25`; the same rule on every body),
//! rapier's `num_solver_iterations` (its substeps; material fixed). Error: each simulator
//! against its own converged reference of the same model (pliant: `f / 16` of its default;
//! rapier: 32 substeps): the RMS distance of the vertices, relative to the centre of mass, over
//! the last 30 frames (the rest shape, and what still rings), and the RMS distance of the
//! absolute positions sampled every 10 frames (the trajectory).

#![allow(dead_code)]

use std::time::Instant;

use pliant::fem::{FemBody, FemParameters, Material, Model, TetMesh};
use pliant::prelude::*;
use rapier3d::prelude::{
    PhysicsWorld, SoftBodyBuilder, SoftBodyCellModel, SoftBodyHandle, SoftBodyMaterial,
    SoftBodySolver,
};

use super::matched::{median, Curve, Point};

pub const E: Real = 14000.0;
pub const NU: Real = 0.4;
pub const DROP: Real = 0.92;
pub const DT: Real = 1.0 / 60.0;
/// pliant's default `auto_substeps` factor is read from `FemParameters::default()`; the sweep
/// multiplies it by these.
pub const PLIANT_SWEEP: [Real; 5] = [4.0, 2.0, 1.0, 0.5, 0.25];
/// pliant's reference: the default factor divided by this.
pub const PLIANT_REFERENCE: Real = 16.0;
/// rapier's `num_solver_iterations` (substeps) swept; 4 is its default.
pub const RAPIER_SWEEP: [usize; 5] = [1, 2, 4, 8, 16];
pub const RAPIER_REFERENCE: usize = 32;

fn ground(w: &mut PhysicsWorld) {
    w.insert(
        RigidBodyBuilder::fixed(),
        ColliderBuilder::cuboid(20.0, 0.5, 20.0)
            .translation(Vector::new(0.0, -0.5, 0.0))
            .friction(0.5)
            .restitution(0.0),
    );
}

pub fn placed(mesh: &TetMesh) -> TetMesh {
    let (lo, _) = mesh.aabb();
    mesh.translated(Vector::new(0.0, DROP - lo.y, 0.0))
}

/// Which simulator and model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Kind {
    Pliant(Model),
    Rapier(SoftBodyCellModel, SoftBodySolver),
}

impl Kind {
    pub fn name(self) -> String {
        match self {
            Kind::Pliant(m) => format!("pliant {}", m.name()),
            Kind::Rapier(c, s) => format!(
                "rapier {} {}",
                match s {
                    SoftBodySolver::Constraints => "constraints",
                    _ => "fem",
                },
                match c {
                    SoftBodyCellModel::Corotational => "corotational",
                    SoftBodyCellModel::NeoHookean => "neo-hookean",
                    _ => "volume",
                }
            ),
        }
    }
}

/// pliant's parameters for the scene: the defaults with the scene's material and contact, and
/// the `auto_substeps` factor scaled by `scale` (1 = the default rule).
pub fn pliant_parameters(model: Model, scale: Real) -> FemParameters {
    let d = FemParameters::default();
    let mut p = FemParameters {
        material: Material::from_young_poisson(E, NU)
            .expect("material")
            .with_model(model),
        ..d
    };
    if scale != 1.0 {
        // Swept points follow the rule alone (no floor of fixed substeps); the default keeps
        // its floor, as a user's default does.
        p.substeps = 1;
        p.auto_substeps = d.auto_substeps.map(|f| f * scale);
        p.max_substeps = 4000;
    }
    p.contact.material.restitution = 0.0;
    p.contact.material.friction = 0.5;
    p
}

pub enum Sim {
    Pliant {
        world: Box<World>,
        body: EffectHandle<FemBody>,
    },
    Rapier {
        world: Box<PhysicsWorld>,
        body: SoftBodyHandle,
    },
}

impl Sim {
    pub fn pliant(mesh: &TetMesh, params: FemParameters) -> Sim {
        let mut physics = PhysicsWorld::new();
        physics.integration_parameters.dt = DT;
        ground(&mut physics);
        let mut world = World::from_physics(physics);
        let body = world.effects.insert(
            FemBody::builder(placed(mesh))
                .vertex_mass(1.0)
                .parameters(params)
                .build()
                .expect("FEM body"),
        );
        Sim::Pliant {
            world: Box::new(world),
            body,
        }
    }

    pub fn rapier(
        mesh: &TetMesh,
        cells: SoftBodyCellModel,
        solver: SoftBodySolver,
        substeps: usize,
    ) -> Sim {
        let mut world = PhysicsWorld::new();
        world.integration_parameters.dt = DT;
        world.integration_parameters.num_solver_iterations = substeps;
        ground(&mut world);
        let m = placed(mesh);
        let builder = SoftBodyBuilder::new(m.positions().to_vec())
            .cells(m.tets().to_vec())
            .surface(m.boundary_triangles())
            .particle_mass(1.0)
            .material(SoftBodyMaterial {
                young_modulus: E,
                poisson_ratio: NU,
                ..SoftBodyMaterial::default()
            })
            .cell_model(cells)
            .solver(solver)
            .particle_radius(0.01)
            .can_sleep(false);
        let body = world.insert_soft_body(builder);
        Sim::Rapier {
            world: Box::new(world),
            body,
        }
    }

    /// pliant with its `auto_substeps` factor scaled by `pliant_scale`, or rapier with
    /// `rapier_substeps` solver substeps (each ignores the other's knob).
    pub fn of(kind: Kind, mesh: &TetMesh, pliant_scale: Real, rapier_substeps: usize) -> Sim {
        match kind {
            Kind::Pliant(m) => Sim::pliant(mesh, pliant_parameters(m, pliant_scale)),
            Kind::Rapier(c, s) => Sim::rapier(mesh, c, s, rapier_substeps),
        }
    }

    pub fn step(&mut self) {
        match self {
            Sim::Pliant { world, .. } => world.step(),
            Sim::Rapier { world, .. } => world.step(),
        }
    }

    pub fn positions(&self) -> Vec<Vector> {
        match self {
            Sim::Pliant { world, body } => world.effects[*body].positions().to_vec(),
            Sim::Rapier { world, body } => world.soft_bodies[*body].particle_positions().collect(),
        }
    }

    /// (volume ratio, centre-of-mass height, healthy)
    pub fn measure(&self) -> (Real, Real, bool) {
        match self {
            Sim::Pliant { world, body } => {
                let b = &world.effects[*body];
                (
                    b.volume() / b.rest_volume(),
                    b.center_of_mass().y,
                    b.health().is_active(),
                )
            }
            Sim::Rapier { world, body } => {
                let sb = &world.soft_bodies[*body];
                let n = sb.num_particles() as Real;
                let com: Vector = sb.particle_positions().sum::<Vector>() / n;
                (sb.volume() / sb.rest_volume(), com.y, com.is_finite())
            }
        }
    }

    /// Substeps per frame (pliant: what its rule chose at the last frame).
    pub fn substeps(&self) -> u32 {
        match self {
            Sim::Pliant { world, body } => world.effects[*body].substeps(DT),
            Sim::Rapier { world, .. } => world.integration_parameters.num_solver_iterations as u32,
        }
    }
}

/// What one run records: the rest-phase shapes (relative to the centre of mass) of the last
/// 30 frames, the trajectory every 10 frames, its step times and whether it stayed healthy.
pub struct Trace {
    pub sim: Sim,
    pub shapes: Vec<Vec<Vector>>,
    pub trajectory: Vec<Vec<Vector>>,
    pub times: Vec<f64>,
    pub ok: bool,
}

impl Trace {
    pub fn new(sim: Sim) -> Trace {
        Trace {
            sim,
            shapes: Vec::new(),
            trajectory: Vec::new(),
            times: Vec::new(),
            ok: true,
        }
    }

    /// Frame `f` of `frames`: steps, times and records.
    pub fn frame(&mut self, f: usize, frames: usize) {
        if !self.ok {
            return;
        }
        let t0 = Instant::now();
        self.sim.step();
        self.times.push(t0.elapsed().as_secs_f64() * 1e3);
        let (v, y, ok) = self.sim.measure();
        self.ok &= ok && v.is_finite() && y.is_finite();
        if (f + 1).is_multiple_of(10) {
            self.trajectory.push(self.sim.positions());
        }
        if f + 30 >= frames {
            let x = self.sim.positions();
            let c = x.iter().copied().sum::<Vector>() / x.len() as Real;
            self.shapes.push(x.iter().map(|p| *p - c).collect());
        }
    }
}

fn rms(a: &[Vec<Vector>], b: &[Vec<Vector>]) -> f64 {
    let (mut s, mut n) = (0.0f64, 0usize);
    for (x, y) in a.iter().zip(b) {
        for (p, q) in x.iter().zip(y) {
            s += (*p - *q).length_squared() as f64;
            n += 1;
        }
    }
    if n == 0 || a.len() != b.len() {
        return f64::INFINITY;
    }
    (s / n as f64).sqrt()
}

/// (rest-shape error, trajectory error) of `t` against `reference` (m).
pub fn errors(t: &Trace, reference: &Trace) -> (f64, f64) {
    (
        rms(&t.shapes, &reference.shapes),
        rms(&t.trajectory, &reference.trajectory),
    )
}

/// One measured setting: the curve's point, its trajectory error and its substeps per frame.
pub struct Measured {
    pub point: Point,
    pub trajectory: f64,
    pub substeps: u32,
}

/// Every simulator's sweep on `mesh` over `frames`, all runs interleaved frame by frame in
/// rotating order (so drifts in machine load hit all alike; the references run alongside,
/// untimed in the curves). `quick`: the default and one coarser setting per simulator.
/// `progress` is told every 30 frames.
pub fn sweep(
    kinds: &[Kind],
    mesh: &TetMesh,
    frames: usize,
    quick: bool,
    progress: &mut dyn FnMut(&str),
) -> Vec<(Curve, Vec<Measured>)> {
    // (kind index, scale, rapier substeps, default, reference)
    let mut runs: Vec<(usize, Real, usize, bool, bool)> = Vec::new();
    for (k, kind) in kinds.iter().enumerate() {
        match kind {
            Kind::Pliant(_) => {
                runs.push((k, 1.0 / PLIANT_REFERENCE, 0, false, true));
                for &s in PLIANT_SWEEP
                    .iter()
                    .filter(|&&s| !quick || s == 1.0 || s == 2.0)
                {
                    runs.push((k, s, 0, s == 1.0, false));
                }
            }
            Kind::Rapier(..) => {
                runs.push((k, 1.0, RAPIER_REFERENCE, false, true));
                for &n in RAPIER_SWEEP.iter().filter(|&&n| !quick || n == 4 || n == 2) {
                    runs.push((k, 1.0, n, n == 4, false));
                }
            }
        }
    }
    let mut traces: Vec<Trace> = runs
        .iter()
        .map(|&(k, s, n, _, _)| Trace::new(Sim::of(kinds[k], mesh, s, n)))
        .collect();
    let m = traces.len();
    for f in 0..frames {
        if f.is_multiple_of(30) {
            progress(&format!("frame {f} of {frames}, {m} runs interleaved"));
        }
        for j in 0..m {
            traces[(j + f) % m].frame(f, frames);
        }
    }
    let mut out = Vec::new();
    for (k, kind) in kinds.iter().enumerate() {
        let name = kind.name();
        let r = runs
            .iter()
            .position(|run| run.0 == k && run.4)
            .expect("reference");
        assert!(traces[r].ok, "{name}: the reference run must stay healthy");
        let mut curve = Curve::new(name);
        let mut measured = Vec::new();
        for (i, &(_, scale, n, default, _)) in runs.iter().enumerate() {
            if runs[i].0 != k || runs[i].4 {
                continue;
            }
            let ms = median(&mut traces[i].times);
            let t = &traces[i];
            let substeps = t.sim.substeps();
            let knob = match kind {
                Kind::Pliant(_) => format!("{substeps} substeps (auto factor x{scale})"),
                Kind::Rapier(..) => format!("{n} substeps"),
            };
            let (shape, traj) = if t.ok {
                errors(t, &traces[r])
            } else {
                (f64::INFINITY, f64::INFINITY)
            };
            measured.push(Measured {
                point: Point {
                    knob: if t.ok {
                        knob.clone()
                    } else {
                        format!("{knob}: unstable")
                    },
                    ms,
                    error: shape,
                    default,
                },
                trajectory: traj,
                substeps,
            });
            curve
                .points
                .push(measured.last().expect("pushed").point.clone());
        }
        out.push((curve, measured));
    }
    out
}
