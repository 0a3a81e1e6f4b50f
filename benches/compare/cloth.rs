//! The cloth comparison scene (shared by `cloth_vs_rapier` and the accuracy report): a square
//! grid of `n x n` vertices over 2 x 2 m (1 kg in total) falls from 1 m onto a fixed ball of
//! radius 0.5 m at 1/60 s, in pliant (`Cloth`), rapier 0.36 (`SoftBodyBuilder::cloth`) and
//! rapier-cloth-core 0.3 (XPBD).
//!
//! Comparable material: one cloth, `K` = 200 N/m per edge and 1 kg in total at every
//! resolution. pliant's springs get `k = K`; rapier's edges are soft constraints given by a
//! natural frequency, normalised by the edge's effective mass `m/2`, so they get
//! `f = sqrt(2 K / m) / (2 pi)` with its default damping ratio 1; rapier-cloth-core gets XPBD
//! compliance `1 / K` and area masses of 0.25 kg/m². Topology and bending are each library's
//! own, so the three are different models of one cloth: each is measured against its own
//! converged reference.
//!
//! Accuracy knobs swept: pliant's implicit iterations (Chebyshev, 1 substep); rapier's
//! `num_solver_iterations` (its substeps); rapier-cloth-core's substeps x iterations. Error:
//! the RMS vertex distance over the first second (every 5 steps: the fall, the impact and the
//! first wrap; later the drape is chaotic) from the same simulator's converged reference
//! (pliant: 4 substeps x 256 iterations; rapier: 32 substeps; rapier-cloth-core: 16 substeps x
//! 16 iterations); the max edge strain at the end beside it.

#![allow(dead_code)]

use std::time::Instant;

use pliant::cloth::{
    Chebyshev, Cloth, ClothBuilder, ClothParameters, ClothSolver, DiagonalHessian,
};
use pliant::collision::ContactMaterial;
use pliant::coupling::ContactParameters;
use pliant::prelude::*;
use pliant::EffectHandle;
use rapier3d::dynamics::SpringCoefficients;
use rapier3d::pipeline::PhysicsWorld;
use rapier3d::prelude::{SoftBodyBuilder, SoftBodyHandle, SoftBodyMaterial};
use rapier_cloth_core::{
    Cloth as XCloth, ClothError, ClothMaterial, Contact as XContact, ContactKey, ContactSource,
    ContactStage, GridBuilder, Solver as XSolver, SolverSettings, Vec3 as XVec3,
};

use super::matched::{median, Curve, Point};

pub const SIZE: Real = 2.0;
pub const MASS: Real = 1.0;
pub const HEIGHT: Real = 1.0;
pub const RADIUS: Real = 0.5;
pub const SKIN: Real = 0.01;
pub const DT: Real = 1.0 / 60.0;
/// Stiffness of every edge (N/m).
pub const EDGE_K: Real = 200.0;
/// rapier's bend edges keep its default frequency.
pub const BEND_HZ: Real = 10.0;
/// The iterations of pliant's implicit solver and of rapier-cloth-core at the benchmark's
/// headline setting.
pub const ITERATIONS: u32 = 32;

pub fn ball_world() -> PhysicsWorld {
    let mut w = PhysicsWorld::new();
    w.insert(
        RigidBodyBuilder::fixed(),
        ColliderBuilder::ball(RADIUS).friction(0.5),
    );
    w
}

/// The natural frequency (Hz) of an edge of stiffness `k` between two particles of mass `m`.
pub fn frequency(k: Real, m: Real) -> Real {
    (2.0 * k / m).sqrt() / (2.0 * std::f32::consts::PI)
}

pub fn implicit(iterations: u32) -> ClothSolver {
    ClothSolver::Implicit {
        iterations,
        chebyshev: Some(Chebyshev::default()),
        hessian: DiagonalHessian::Classic,
    }
}

pub fn pliant_world(n: u32, solver: ClothSolver, substeps: u32) -> (World, EffectHandle<Cloth>) {
    let mut world = World::from_physics(ball_world());
    let m = MASS / (n * n) as Real;
    let s = SIZE / (n - 1) as Real;
    let params = ClothParameters {
        solver,
        substeps,
        stiffness: EDGE_K,
        contact: ContactParameters {
            material: ContactMaterial::default(),
            thickness: SKIN,
            resting_speed: 0.05,
        },
        ..ClothParameters::classic()
    };
    let cloth = ClothBuilder::grid(
        Vector::new(-SIZE / 2.0, HEIGHT, -SIZE / 2.0),
        Vector::new(s, 0.0, 0.0),
        Vector::new(0.0, 0.0, s),
        n,
        n,
    )
    .vertex_mass(m)
    .parameters(params)
    .build()
    .expect("grid cloth");
    let h = world.effects.insert(cloth);
    (world, h)
}

pub fn rapier_world(n: u32, substeps: usize) -> (PhysicsWorld, SoftBodyHandle) {
    let mut w = ball_world();
    w.integration_parameters.num_solver_iterations = substeps;
    let m = MASS / (n * n) as Real;
    let s = SIZE / (n - 1) as Real;
    let material = SoftBodyMaterial {
        edge_softness: SpringCoefficients::new(frequency(EDGE_K, m), 1.0),
        bend_softness: SpringCoefficients::new(BEND_HZ, 1.0),
        ..Default::default()
    };
    let cloth = SoftBodyBuilder::cloth(
        Vector::new(-SIZE / 2.0, HEIGHT, -SIZE / 2.0),
        Vector::new(s, 0.0, 0.0),
        Vector::new(0.0, 0.0, s),
        n as usize,
        n as usize,
    )
    .material(material)
    .particle_mass(m)
    .particle_radius(SKIN)
    .can_sleep(false);
    let h = w.insert_soft_body(cloth);
    (w, h)
}

/// Max `| |x_a - x_b| / L - 1 |` over the grid's horizontal and vertical neighbour edges, for
/// positions indexed `row * n + col` (pliant) or `col * n + row` (rapier: the same set of edges).
pub fn grid_strain(x: &[Vector], n: usize) -> Real {
    let rest = SIZE / (n - 1) as Real;
    let mut max: Real = 0.0;
    for r in 0..n {
        for c in 0..n {
            let i = r * n + c;
            if c + 1 < n {
                max = max.max(((x[i] - x[i + 1]).length() / rest - 1.0).abs());
            }
            if r + 1 < n {
                max = max.max(((x[i] - x[i + n]).length() / rest - 1.0).abs());
            }
        }
    }
    max
}

/// The fixed ball as rapier-cloth-core's contact source: a unilateral plane tangent to the
/// sphere under each particle that is near it, where `previous` (the solver's reference
/// positions for the stage) or the current positions are (the normal is taken from the current
/// position: rapier-cloth-core passes its reference configuration as `previous` at some
/// stages, so it is not a reliable direction).
pub struct BallSource;

impl ContactSource for BallSource {
    fn contacts(
        &mut self,
        previous: &[XVec3],
        positions: &[XVec3],
        radius: Real,
        _stage: ContactStage,
        out: &mut Vec<XContact>,
    ) -> Result<(), ClothError> {
        let reach = RADIUS + radius + 0.05;
        for (i, p) in positions.iter().enumerate() {
            let q = previous.get(i).copied().unwrap_or(*p);
            let d = p.length();
            if d.min(q.length()) < reach && d > 1e-6 {
                let normal = *p / d;
                out.push(XContact {
                    key: ContactKey {
                        particle: i as u32,
                        external: 0,
                        feature: 0,
                    },
                    normal,
                    point: normal * RADIUS,
                    surface_velocity: XVec3::ZERO,
                    friction: 0.5,
                });
            }
        }
        Ok(())
    }
}

/// rapier-cloth-core's cloth on the same grid.
pub fn xpbd_cloth(n: u32) -> XCloth {
    let mesh = GridBuilder::new(n as usize, n as usize)
        .size(SIZE, SIZE)
        .origin(XVec3::new(-SIZE / 2.0, HEIGHT, -SIZE / 2.0))
        .build()
        .expect("grid");
    let material = ClothMaterial {
        surface_density: MASS / (SIZE * SIZE),
        stretch_compliance: 1.0 / EDGE_K,
        contact_radius: SKIN,
        ..ClothMaterial::default()
    };
    XCloth::new(mesh, material).expect("cloth")
}

/// rapier-cloth-core's settings for `iterations` per call (its `max_substep` only bounds the
/// `h` it accepts; substeps are calls of `h = dt / n`, see [`xpbd_step`]).
pub fn xpbd_settings(iterations: u32) -> SolverSettings {
    SolverSettings {
        iterations: iterations as usize,
        ..SolverSettings::default()
    }
}

/// One 1/60 s step of rapier-cloth-core as `substeps` solver calls of `dt / substeps`.
pub fn xpbd_step(
    cloth: &mut XCloth,
    solver: &mut XSolver,
    settings: &SolverSettings,
    substeps: u32,
) -> Result<(), ClothError> {
    let gravity = Vector::new(0.0, -9.81, 0.0);
    let h = DT / substeps as Real;
    for _ in 0..substeps {
        solver.step_with_contacts(cloth, h, gravity, settings, &[], &mut BallSource)?;
    }
    Ok(())
}

pub fn closest(x: &[Vector]) -> Real {
    x.iter().map(|p| p.length()).fold(Real::MAX, Real::min)
}

/// One of the three simulators.
pub enum ClothSim {
    Pliant(Box<World>, EffectHandle<Cloth>),
    Rapier(Box<PhysicsWorld>, SoftBodyHandle),
    Xpbd(Box<XCloth>, Box<XSolver>, SolverSettings, u32, bool),
}

/// Which simulator, with its knob.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Setting {
    /// Implicit iterations and substeps.
    Pliant(u32, u32),
    /// Solver substeps.
    Rapier(usize),
    /// Substeps and iterations.
    Xpbd(u32, u32),
}

impl Setting {
    pub fn simulator(self) -> &'static str {
        match self {
            Setting::Pliant(..) => "pliant implicit",
            Setting::Rapier(_) => "rapier SoftBodyBuilder::cloth",
            Setting::Xpbd(..) => "rapier-cloth-core XPBD",
        }
    }

    pub fn knob(self) -> String {
        match self {
            Setting::Pliant(it, 1) => format!("{it} it"),
            Setting::Pliant(it, s) => format!("{s} substeps x {it} it"),
            Setting::Rapier(s) => format!("{s} substeps"),
            Setting::Xpbd(s, it) => format!("{s} substeps x {it} it"),
        }
    }

    pub fn build(self, n: u32) -> ClothSim {
        match self {
            Setting::Pliant(it, s) => {
                let (w, h) = pliant_world(n, implicit(it), s);
                ClothSim::Pliant(Box::new(w), h)
            }
            Setting::Rapier(s) => {
                let (w, h) = rapier_world(n, s);
                ClothSim::Rapier(Box::new(w), h)
            }
            Setting::Xpbd(s, it) => ClothSim::Xpbd(
                Box::new(xpbd_cloth(n)),
                Box::new(XSolver::new()),
                xpbd_settings(it),
                s,
                true,
            ),
        }
    }
}

impl ClothSim {
    pub fn step(&mut self) {
        match self {
            ClothSim::Pliant(w, _) => w.step(),
            ClothSim::Rapier(w, _) => w.step(),
            ClothSim::Xpbd(c, s, settings, n, ok) => {
                *ok &= xpbd_step(c, s, settings, *n).is_ok();
            }
        }
    }

    pub fn positions(&self) -> Vec<Vector> {
        match self {
            ClothSim::Pliant(w, h) => w.effects[*h].positions().to_vec(),
            ClothSim::Rapier(w, h) => w.soft_bodies[*h].particle_positions().collect(),
            ClothSim::Xpbd(c, ..) => c.positions().to_vec(),
        }
    }

    pub fn healthy(&self) -> bool {
        let finite = self.positions().iter().all(|p| p.is_finite());
        finite
            && match self {
                ClothSim::Pliant(w, h) => w.effects[*h].health().is_active(),
                ClothSim::Xpbd(.., ok) => *ok,
                ClothSim::Rapier(..) => true,
            }
    }
}

/// pliant's, rapier's and rapier-cloth-core's sweeps and references. `quick`: the headline
/// setting and one cheaper one each.
pub fn settings(quick: bool) -> Vec<(Setting, bool)> {
    let mut v = vec![
        (Setting::Pliant(256, 4), true),
        (Setting::Rapier(32), true),
        (Setting::Xpbd(16, 16), true),
    ];
    let pliant: &[u32] = if quick { &[8, 32] } else { &[4, 8, 16, 32, 64] };
    v.extend(pliant.iter().map(|&it| (Setting::Pliant(it, 1), false)));
    if !quick {
        v.push((Setting::Pliant(16, 2), false));
    }
    let rapier: &[usize] = if quick { &[2, 4] } else { &[1, 2, 4, 8, 16] };
    v.extend(rapier.iter().map(|&s| (Setting::Rapier(s), false)));
    let xpbd: &[(u32, u32)] = if quick {
        &[(1, 8), (1, 32)]
    } else {
        &[(1, 8), (1, 32), (2, 8), (4, 4), (4, 8), (8, 4), (8, 8)]
    };
    v.extend(xpbd.iter().map(|&(s, it)| (Setting::Xpbd(s, it), false)));
    v
}

/// Whether `s` is the setting of the benchmark's at-defaults table (pliant 32 it, rapier 4
/// substeps, rapier-cloth-core 1 x 32).
pub fn headline(s: Setting) -> bool {
    matches!(
        s,
        Setting::Pliant(ITERATIONS, 1) | Setting::Rapier(4) | Setting::Xpbd(1, ITERATIONS)
    )
}

/// Steps over which the trajectory error is taken (the fall, the impact and the first wrap,
/// 1 s): later the drape's folds and its slide on the ball are chaotic, and every simulator's
/// distance from its own reference grows with time whatever its setting.
pub const TRAJECTORY: usize = 60;

/// Every setting of [`settings`] on an `n x n` grid for `steps` steps, interleaved in blocks
/// of 10 steps in rotating order; returns per simulator the curve (error against its own
/// reference) and the max edge strain at the end of each point.
pub fn sweep(
    n: u32,
    steps: usize,
    quick: bool,
    progress: &mut dyn FnMut(&str),
) -> Vec<(Curve, Vec<Real>)> {
    let list = settings(quick);
    let mut sims: Vec<ClothSim> = list.iter().map(|(s, _)| s.build(n)).collect();
    let mut times: Vec<Vec<f64>> = vec![Vec::new(); list.len()];
    let mut tails: Vec<Vec<Vec<Vector>>> = vec![Vec::new(); list.len()];
    let mut alive = vec![true; list.len()];
    const BLOCK: usize = 10;
    let m = list.len();
    assert!(
        steps >= TRAJECTORY,
        "the sweep needs at least {TRAJECTORY} steps"
    );
    for b in 0..steps.div_ceil(BLOCK) {
        progress(&format!(
            "{n} x {n}: step {} of {steps}, {m} runs",
            b * BLOCK
        ));
        for j in 0..m {
            let k = (b + j) % m;
            for i in b * BLOCK..((b + 1) * BLOCK).min(steps) {
                if !alive[k] {
                    break;
                }
                let t0 = Instant::now();
                sims[k].step();
                let ms = t0.elapsed().as_secs_f64() * 1e3;
                if i >= steps / 10 {
                    times[k].push(ms);
                }
                alive[k] = sims[k].healthy();
                if (i + 1).is_multiple_of(5) && i < TRAJECTORY {
                    tails[k].push(sims[k].positions());
                }
            }
        }
    }
    let mut out = Vec::new();
    for name in [
        "pliant implicit",
        "rapier SoftBodyBuilder::cloth",
        "rapier-cloth-core XPBD",
    ] {
        let r = list
            .iter()
            .position(|(s, reference)| *reference && s.simulator() == name)
            .expect("reference");
        let mut curve = Curve::new(name);
        let mut strains = Vec::new();
        for (k, (s, reference)) in list.iter().enumerate() {
            if *reference || s.simulator() != name {
                continue;
            }
            let error = if alive[k] && alive[r] {
                let (mut sum, mut cnt) = (0.0f64, 0usize);
                for (a, b) in tails[k].iter().zip(&tails[r]) {
                    for (p, q) in a.iter().zip(b) {
                        sum += (*p - *q).length_squared() as f64;
                        cnt += 1;
                    }
                }
                (sum / cnt.max(1) as f64).sqrt()
            } else {
                f64::INFINITY
            };
            curve.points.push(Point {
                knob: if alive[k] {
                    s.knob()
                } else {
                    format!("{}: diverged", s.knob())
                },
                ms: median(&mut times[k]),
                error,
                default: headline(*s),
            });
            strains.push(grid_strain(&sims[k].positions(), n as usize));
        }
        if !alive[r] {
            curve.name = format!("{name} (reference diverged)");
        }
        out.push((curve, strains));
    }
    out
}
