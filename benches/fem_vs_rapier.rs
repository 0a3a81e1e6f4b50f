//! pliant's explicit FEM bodies against rapier 0.36's own tet soft bodies (`SoftBodyBuilder`
//! with cells), side by side in one process: the same tet mesh, E = 14000 Pa, nu = 0.4, 1 kg per
//! vertex, dropped with its bottom 0.92 m above a fixed ground (friction 0.5, no restitution) for
//! 300 frames of 1/60 s.
//!
//! - pliant: each model, with the fewest substeps per frame that stay stable (found by a
//!   pre-run that is not timed, starting from the CFL estimate), default smoothing and damping.
//! - rapier: `SoftBodySolver::Constraints` with `SoftBodyCellModel::Corotational` and
//!   `NeoHookean` cells, and `SoftBodySolver::Fem` (implicit, feature `fem`) with corotational
//!   cells; rapier's defaults otherwise (4 solver substeps, elastic damping ratio 1, the
//!   structural edges rapier adds along the cell edges, particle radius 0.01 m).
//!
//! - pliant Neo-Hookean once more with velocity damping 2 /s instead of its default 0.33 /s, so
//!   that it has settled in the measured frames as rapier's critically damped cells have.
//!
//! Reported per body and simulator: median ms per frame (the whole `step`), the largest volume
//! error `|V / V0 - 1|` over the last 100 frames (a body still ringing pays its amplitude here),
//! the mean of `V / V0 - 1` over those frames (the compression at rest), and the rest height of
//! the centre of mass (mean over the last 30 frames; for reference, the undeformed body's is
//! given).
//! Target (issue 4): pliant at least 4x faster per frame than rapier's constraint Neo-Hookean at
//! equal or better volume error.
//!
//! Run: `cargo bench --bench fem_vs_rapier` (add `-- --quick` for 60 frames).

use std::time::Instant;

use pliant::fem::{FemBody, FemParameters, Material, Model, TetMesh};
use pliant::prelude::*;
use rapier3d::prelude::{
    PhysicsWorld, SoftBodyBuilder, SoftBodyCellModel, SoftBodyHandle, SoftBodyMaterial,
    SoftBodySolver,
};

const E: Real = 14000.0;
const NU: Real = 0.4;
const DROP: Real = 0.92;
const DT: Real = 1.0 / 60.0;
/// pliant's velocity damping (1/s) in the "settled" variant: its default (0.33 /s, the classic
/// scene's) leaves the house ringing at a few hundredths of a percent of volume after 5 s.
const SETTLED_DAMPING: Real = 2.0;

fn ground(w: &mut PhysicsWorld) {
    w.insert(
        RigidBodyBuilder::fixed(),
        ColliderBuilder::cuboid(20.0, 0.5, 20.0)
            .translation(Vector::new(0.0, -0.5, 0.0))
            .friction(0.5)
            .restitution(0.0),
    );
}

fn placed(mesh: &TetMesh) -> TetMesh {
    let (lo, _) = mesh.aabb();
    mesh.translated(Vector::new(0.0, DROP - lo.y, 0.0))
}

enum Sim {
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
    /// `damping`: pliant's velocity damping (1/s), `None` for its default.
    fn pliant(mesh: &TetMesh, model: Model, substeps: u32, damping: Option<Real>) -> Sim {
        let mut physics = PhysicsWorld::new();
        physics.integration_parameters.dt = DT;
        ground(&mut physics);
        let mut world = World::from_physics(physics);
        let mut params = FemParameters {
            material: Material::from_young_poisson(E, NU)
                .unwrap()
                .with_model(model),
            substeps,
            ..FemParameters::classic()
        };
        params.contact.material.restitution = 0.0;
        params.contact.material.friction = 0.5;
        if let Some(c) = damping {
            params.damping = c;
        }
        let body = world.effects.insert(
            FemBody::builder(placed(mesh))
                .vertex_mass(1.0)
                .parameters(params)
                .build()
                .unwrap(),
        );
        Sim::Pliant {
            world: Box::new(world),
            body,
        }
    }

    fn rapier(mesh: &TetMesh, cells: SoftBodyCellModel, solver: SoftBodySolver) -> Sim {
        let mut world = PhysicsWorld::new();
        world.integration_parameters.dt = DT;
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

    fn step(&mut self) {
        match self {
            Sim::Pliant { world, .. } => world.step(),
            Sim::Rapier { world, .. } => world.step(),
        }
    }

    /// (volume ratio, centre-of-mass height, finite, healthy)
    fn measure(&self) -> (Real, Real, bool) {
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
}

struct Row {
    body: &'static str,
    name: String,
    substeps: String,
    sim: Sim,
    ms: Vec<f64>,
    vol_err: Real,
    vol_sum: Real,
    heights: Vec<Real>,
    ok: bool,
}

impl Row {
    fn new(body: &'static str, name: String, substeps: String, sim: Sim) -> Row {
        Row {
            body,
            name,
            substeps,
            sim,
            ms: Vec::new(),
            vol_err: 0.0,
            vol_sum: 0.0,
            heights: Vec::new(),
            ok: true,
        }
    }
}

fn stable_substeps(mesh: &TetMesh, model: Model, frames: usize) -> u32 {
    let probe = FemBody::builder(placed(mesh))
        .vertex_mass(1.0)
        .material(
            Material::from_young_poisson(E, NU)
                .unwrap()
                .with_model(model),
        )
        .build()
        .unwrap();
    let mut n = (DT / probe.stable_dt_estimate()).ceil().max(1.0) as u32;
    loop {
        let mut sim = Sim::pliant(mesh, model, n, None);
        let mut ok = true;
        for _ in 0..frames {
            sim.step();
            let (v, _, healthy) = sim.measure();
            if !healthy || !v.is_finite() || (v - 1.0).abs() > 0.5 {
                ok = false;
                break;
            }
        }
        if ok || n >= 64 {
            return n;
        }
        n += 1;
    }
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let frames = if quick { 60 } else { 300 };
    let boxm = TetMesh::cuboid(Vector::new(1.5, 1.2, 1.5), [10, 8, 10]).unwrap();
    let house = TetMesh::house();
    let bodies: [(&'static str, &TetMesh); 2] = [("box", &boxm), ("house", &house)];
    println!(
        "fem_vs_rapier: {frames} frames of 1/60 s, E = {E} Pa, nu = {NU}, 1 kg per vertex, drop {DROP} m"
    );
    for (name, m) in &bodies {
        let (lo, hi) = m.aabb();
        let com = m.positions().iter().copied().sum::<Vector>() / m.num_vertices() as Real;
        println!(
            "  {name}: {} vertices, {} tets, {:.2} x {:.2} x {:.2} m, undeformed COM {:.3} m above its bottom",
            m.num_vertices(),
            m.num_tets(),
            hi.x - lo.x,
            hi.y - lo.y,
            hi.z - lo.z,
            com.y - lo.y
        );
    }
    let mut rows = Vec::new();
    for (body, mesh) in bodies {
        for model in Model::ALL {
            let n = stable_substeps(mesh, model, frames);
            rows.push(Row::new(
                body,
                format!("pliant {}", model.name()),
                n.to_string(),
                Sim::pliant(mesh, model, n, None),
            ));
            if model == Model::NeoHookean {
                // The same body damped enough to have settled by the measured frames, as
                // rapier's critically damped cells have (damping costs nothing).
                rows.push(Row::new(
                    body,
                    format!("pliant {}, damping {SETTLED_DAMPING} /s", model.name()),
                    n.to_string(),
                    Sim::pliant(mesh, model, n, Some(SETTLED_DAMPING)),
                ));
            }
        }
        for (name, cells, solver) in [
            (
                "rapier constraints corotational",
                SoftBodyCellModel::Corotational,
                SoftBodySolver::Constraints,
            ),
            (
                "rapier constraints neo-hookean",
                SoftBodyCellModel::NeoHookean,
                SoftBodySolver::Constraints,
            ),
            (
                "rapier fem corotational",
                SoftBodyCellModel::Corotational,
                SoftBodySolver::Fem,
            ),
            (
                "rapier fem neo-hookean",
                SoftBodyCellModel::NeoHookean,
                SoftBodySolver::Fem,
            ),
        ] {
            rows.push(Row::new(
                body,
                name.to_string(),
                "4 (rapier)".to_string(),
                Sim::rapier(mesh, cells, solver),
            ));
        }
    }
    // Interleaved: every simulator advances one frame before any advances the next; the order
    // rotates so drifts in machine load hit all alike.
    let k = rows.len();
    for f in 0..frames {
        for j in 0..k {
            let r = &mut rows[(j + f) % k];
            let t0 = Instant::now();
            r.sim.step();
            r.ms.push(t0.elapsed().as_secs_f64() * 1e3);
            let (v, y, ok) = r.sim.measure();
            r.ok &= ok && v.is_finite() && y.is_finite();
            if f + 100 >= frames {
                r.vol_err = r.vol_err.max((v - 1.0).abs());
                r.vol_sum += v - 1.0;
            }
            if f + 30 >= frames {
                r.heights.push(y);
            }
        }
    }
    println!();
    println!(
        "| body | simulator | substeps/frame | median ms/frame | max volume error, last 100 frames | mean volume change, last 100 frames | rest COM height (m) |"
    );
    println!("|---|---|---|---|---|---|---|");
    for r in &mut rows {
        r.ms.sort_by(|a, b| a.total_cmp(b));
        let med = r.ms[r.ms.len() / 2];
        let h = r.heights.iter().sum::<Real>() / r.heights.len() as Real;
        println!(
            "| {} | {} | {} | {:.2} | {:.2} % | {:+.3} % | {:.3}{} |",
            r.body,
            r.name,
            r.substeps,
            med,
            100.0 * r.vol_err,
            100.0 * r.vol_sum / frames.min(100) as Real,
            h,
            if r.ok { "" } else { " (failed)" }
        );
    }
    println!();
    for body in ["box", "house"] {
        let of = |name: &str| {
            rows.iter()
                .find(|r| r.body == body && r.name == name)
                .map(|r| (r.ms[r.ms.len() / 2], r.vol_err))
        };
        let Some((rn_ms, rn_err)) = of("rapier constraints neo-hookean") else {
            continue;
        };
        let names = Model::ALL
            .iter()
            .map(|m| format!("pliant {}", m.name()))
            .chain([format!("pliant neo-hookean, damping {SETTLED_DAMPING} /s")]);
        for name in names {
            if let Some((ms, err)) = of(&name) {
                println!(
                    "{body}: {name} is {:.1}x faster than rapier constraints neo-hookean (volume error {:.2} % vs {:.2} %){}",
                    rn_ms / ms,
                    100.0 * err,
                    100.0 * rn_err,
                    if rn_ms / ms >= 4.0 && err <= rn_err { ": target met" } else { ": target missed" }
                );
            }
        }
    }
}
