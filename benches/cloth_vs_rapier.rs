//! pliant's cloth against rapier 0.36's own (`SoftBodyBuilder::cloth`, default Constraints
//! solver) and against `rapier-cloth-core` 0.3 (an engine-independent XPBD cloth), side by side
//! in one process: square grids of 21 x 21, 64 x 64 and 128 x 128
//! vertices over 2 x 2 m (1 kg in total) fall from 1 m onto a fixed ball of radius 0.5 m, 300
//! steps at 1/60 s. The simulators run in blocks of 30 steps in rotating order, so changes in
//! machine load hit all alike.
//!
//! Comparable material: one cloth, `K` = 200 N/m per edge (about 1 % strain under its own
//! weight when draped) and 1 kg in total at every resolution. pliant's springs get `k = K`;
//! rapier's edges are soft constraints given by a natural frequency, normalised by the edge's
//! effective mass `m/2`, so they get `f = sqrt(2 K / m) / (2 pi)` (67, 203 and 406 Hz for the
//! three grids) with its default damping ratio 1, same particle masses. Topology is
//! each library's own: rapier's cloth has structural, both shear diagonals and bend edges
//! (i, i + 2) at 10 Hz; pliant's has the mesh edges (structural and one diagonal, 3 per vertex,
//! the classic method, no bending springs) and its default velocity damping (the implicit
//! integration dissipates too). rapier-cloth-core: the same grid and triangles, its area-based
//! masses at 0.25 kg/m² (1 kg), XPBD edge compliance `1 / K`, its default dihedral bending and
//! damping, 32 iterations per 1/60 s step (its default is 8) and the fixed ball as a contact
//! source (a unilateral plane per particle near the sphere). Contact skin 0.01 m for all.
//!
//! Reported: median ms per step (after a 10 % warm-up), max edge strain at rest (over the grid's
//! horizontal and vertical neighbour edges, which both meshes have), lowest distance from the
//! ball's centre, and pliant's implicit 1-to-2-thread speedup (separate interleaved runs).
//!
//! Run: `cargo bench --bench cloth_vs_rapier` (add `-- --quick` for the 21 and 64 grids only,
//! `-- --threads-only` for the thread scaling alone).

use std::time::{Duration, Instant};

use pliant::cloth::{Chebyshev, ClothBuilder, ClothParameters, ClothSolver, DiagonalHessian};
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

const STEPS: usize = 300;
const SIZE: Real = 2.0;
const MASS: Real = 1.0;
const HEIGHT: Real = 1.0;
const RADIUS: Real = 0.5;
const SKIN: Real = 0.01;
/// Stiffness of every edge (N/m).
const EDGE_K: Real = 200.0;
/// rapier's bend edges keep its default frequency.
const BEND_HZ: Real = 10.0;

fn ball_world() -> PhysicsWorld {
    let mut w = PhysicsWorld::new();
    w.insert(
        RigidBodyBuilder::fixed(),
        ColliderBuilder::ball(RADIUS).friction(0.5),
    );
    w
}

/// The natural frequency (Hz) of an edge of stiffness `k` between two particles of mass `m`.
fn frequency(k: Real, m: Real) -> Real {
    (2.0 * k / m).sqrt() / (2.0 * std::f32::consts::PI)
}

fn pliant_world(n: u32, solver: ClothSolver) -> (World, EffectHandle<pliant::cloth::Cloth>) {
    let mut world = World::from_physics(ball_world());
    let m = MASS / (n * n) as Real;
    let s = SIZE / (n - 1) as Real;
    let params = ClothParameters {
        solver,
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

fn rapier_world(n: u32) -> (PhysicsWorld, SoftBodyHandle) {
    let mut w = ball_world();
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
fn grid_strain(x: &[Vector], n: usize) -> Real {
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

/// The fixed ball as rapier-cloth-core's contact source.
struct BallSource;

impl ContactSource for BallSource {
    fn contacts(
        &mut self,
        _previous: &[XVec3],
        positions: &[XVec3],
        radius: Real,
        _stage: ContactStage,
        out: &mut Vec<XContact>,
    ) -> Result<(), ClothError> {
        for (i, p) in positions.iter().enumerate() {
            let d = p.length();
            if d < RADIUS + radius + 0.05 && d > 1e-6 {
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
fn xpbd_cloth(n: u32) -> XCloth {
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

fn closest(x: &[Vector]) -> Real {
    x.iter().map(|p| p.length()).fold(Real::MAX, Real::min)
}

fn median(v: &mut [Duration]) -> f64 {
    v.sort_unstable();
    v[v.len() / 2].as_secs_f64() * 1e3
}

fn implicit() -> ClothSolver {
    ClothSolver::Implicit {
        iterations: 32,
        chebyshev: Some(Chebyshev::default()),
        hessian: DiagonalHessian::Classic,
    }
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let threads_only = std::env::args().any(|a| a == "--threads-only");
    let sizes: &[u32] = if quick { &[21, 64] } else { &[21, 64, 128] };
    let warm = STEPS / 10;
    println!(
        "cloth over a fixed ball: {STEPS} steps at 1/60 s, 2 x 2 m, 1 kg, edges k = {EDGE_K} N/m (rapier: the same as a frequency), threads: {}",
        rayon::current_num_threads()
    );
    println!(
        "| grid | solver | median ms/step | max edge strain at rest | closest to ball centre (m) | per-step ratio rapier / this |"
    );
    println!("|---|---|---:|---:|---:|---:|");
    let mut per_size: Vec<(u32, f64, f64)> = Vec::new();
    for &n in sizes.iter().filter(|_| !threads_only) {
        let (mut wi, hi) = pliant_world(n, implicit());
        let (mut wp, hp) = pliant_world(n, ClothSolver::pbd());
        let (mut wr, hr) = rapier_world(n);
        let mut xc = xpbd_cloth(n);
        let mut xs = XSolver::new();
        let settings = SolverSettings {
            iterations: 32,
            ..SolverSettings::default()
        };
        let gravity = ball_world().gravity;
        // Blocks of steps in rotating order: close enough in time that load drifts hit all
        // four alike, long enough that one simulator's threads and caches do not disturb the
        // next one's every step.
        const BLOCK: usize = 30;
        let mut times: [Vec<Duration>; 4] = Default::default();
        for b in 0..STEPS / BLOCK {
            for j in 0..4 {
                let k = (b + j) % 4;
                for i in 0..BLOCK {
                    let t0 = Instant::now();
                    match k {
                        0 => wi.step(),
                        1 => wp.step(),
                        2 => wr.step(),
                        _ => {
                            xs.step_with_contacts(
                                &mut xc,
                                1.0 / 60.0,
                                gravity,
                                &settings,
                                &[],
                                &mut BallSource,
                            )
                            .expect("rapier-cloth-core step");
                        }
                    }
                    if b * BLOCK + i >= warm {
                        times[k].push(t0.elapsed());
                    }
                }
            }
        }
        let [mut ti, mut tp, mut tr, mut tx] = times;
        let (mi, mp, mr) = (median(&mut ti), median(&mut tp), median(&mut tr));
        let mx = median(&mut tx);
        let xi = wi.effects[hi].positions().to_vec();
        let xp = wp.effects[hp].positions().to_vec();
        let xr: Vec<Vector> = wr.soft_bodies[hr].particle_positions().collect();
        let xx: Vec<Vector> = xc.positions().to_vec();
        let nn = n as usize;
        for (name, ms, x) in [
            ("pliant implicit (32 it, Chebyshev)", mi, &xi),
            ("pliant PBD (32 it)", mp, &xp),
            ("rapier SoftBodyBuilder::cloth", mr, &xr),
            ("rapier-cloth-core XPBD (32 it)", mx, &xx),
        ] {
            println!(
                "| {n} x {n} | {name} | {ms:.3} | {:.4} | {:.3} | {:.1} |",
                grid_strain(x, nn),
                closest(x),
                mr / ms
            );
        }
        per_size.push((n, mi, mr));
    }
    if let [(_, a, _), .., (n_last, b, _)] = per_size[..] {
        if per_size.len() >= 3 {
            let (_, m64, _) = per_size[1];
            println!(
                "pliant implicit: {n_last} x {n_last} step costs {:.2} x the 64 x 64 step (vertices x4)",
                b / m64
            );
        }
        let _ = a;
    }

    // Thread scaling of the implicit cloth: one and two rayon threads, interleaved.
    println!();
    println!("| grid | pliant implicit 1 thread ms/step | 2 threads ms/step | speedup |");
    println!("|---|---:|---:|---:|");
    let pool1 = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("pool");
    let pool2 = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .expect("pool");
    for &n in sizes {
        let (mut w1, h1) = pliant_world(n, implicit());
        let (mut w2, h2) = pliant_world(n, implicit());
        let (mut t1, mut t2) = (Vec::new(), Vec::new());
        for s in 0..STEPS {
            let a = |w: &mut World, h: EffectHandle<pliant::cloth::Cloth>| {
                w.step();
                w.effects[h].report().time
            };
            let (x1, x2) = if s % 2 == 0 {
                let x1 = pool1.install(|| a(&mut w1, h1));
                (x1, pool2.install(|| a(&mut w2, h2)))
            } else {
                let x2 = pool2.install(|| a(&mut w2, h2));
                (pool1.install(|| a(&mut w1, h1)), x2)
            };
            if s >= warm {
                t1.push(x1);
                t2.push(x2);
            }
        }
        assert_eq!(
            w1.effects[h1].positions(),
            w2.effects[h2].positions(),
            "1 and 2 threads must agree bitwise"
        );
        let (m1, m2) = (median(&mut t1), median(&mut t2));
        println!("| {n} x {n} | {m1:.3} | {m2:.3} | {:.2} |", m1 / m2);
    }
    println!("(thread timings are the cloth's own step time; the two runs are bitwise identical)");
}
