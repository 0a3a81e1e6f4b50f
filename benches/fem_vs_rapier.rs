//! pliant's explicit FEM bodies against rapier 0.36's own tet soft bodies (`SoftBodyBuilder`
//! with cells), side by side in one process: the same tet mesh, E = 14000 Pa, nu = 0.4, 1 kg per
//! vertex, dropped with its bottom 0.92 m above a fixed ground (friction 0.5, no restitution),
//! frames of 1/60 s (the scene is in `benches/compare/fem.rs`).
//!
//! - pliant: default `FemParameters` with that material, so its substeps follow the rule a
//!   user's default follows (`auto_substeps`: `dt / (0.25 x stable substep)`, at least 4), the
//!   same rule on every body; default damping (2 /s on the deformation) and smoothing.
//! - rapier: `SoftBodySolver::Constraints` with `SoftBodyCellModel::Corotational` and
//!   `NeoHookean` cells, and `SoftBodySolver::Fem` (implicit, feature `fem`); rapier's defaults
//!   otherwise (4 solver substeps, elastic damping ratio 1, particle radius 0.01 m).
//!
//! Part 1, at defaults, 300 frames: median ms per frame (the whole `step`), the largest and the
//! mean `V / V0 - 1` over the last 100 frames (mostly real compression under gravity with
//! nu = 0.4, so smaller is not better: printed, not judged), and the rest height of the centre
//! of mass.
//!
//! Part 2, at matched accuracy: each simulator's knob swept (pliant: its `auto_substeps`
//! factor x4 ... x0.25 of the default; rapier: `num_solver_iterations` 1 ... 16, material
//! fixed), all runs of a body interleaved frame by frame, 180 frames. Error: the RMS vertex
//! distance (relative to the centre of mass, last 30 frames) from each simulator's own
//! converged reference of the same model (pliant: 1/16 of the default factor; rapier: 32
//! substeps); the trajectory error (absolute positions every 10 frames) beside it. Printed: the
//! curves, and the time ratio at matched error (interpolated on the curves, log-log) at each
//! side's default error, beside the at-defaults ratio.
//! Target (issue 4): pliant at least 4x faster per frame than rapier's constraint Neo-Hookean at
//! equal error.
//!
//! Run: `cargo bench --bench fem_vs_rapier` (add `-- --quick` for 60 frames at defaults and a
//! 2-point sweep of the house over 45 frames; `-- --sweep-only` skips Part 1, `--house-only`
//! sweeps the house alone; no timing is asserted in any mode; pliant's curves must converge).

#[path = "compare/fem.rs"]
mod fem;
#[path = "compare/matched.rs"]
mod matched;

use fem::{Kind, Sim};
use matched::{matched_lines, median, rows};
use pliant::fem::{Model, TetMesh};
use pliant::prelude::*;
use rapier3d::prelude::{SoftBodyCellModel, SoftBodySolver};

struct Row {
    body: &'static str,
    kind: Kind,
    sim: Sim,
    ms: Vec<f64>,
    vol_err: Real,
    vol_sum: Real,
    heights: Vec<Real>,
    ok: bool,
}

fn rapier_kinds() -> [Kind; 4] {
    use SoftBodyCellModel::{Corotational, NeoHookean};
    use SoftBodySolver::{Constraints, Fem};
    [
        Kind::Rapier(Corotational, Constraints),
        Kind::Rapier(NeoHookean, Constraints),
        Kind::Rapier(Corotational, Fem),
        Kind::Rapier(NeoHookean, Fem),
    ]
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let sweep_only = std::env::args().any(|a| a == "--sweep-only");
    let house_only = std::env::args().any(|a| a == "--house-only");
    let frames = if quick { 60 } else { 300 };
    let boxm = TetMesh::cuboid(Vector::new(1.5, 1.2, 1.5), [10, 8, 10]).unwrap();
    let house = TetMesh::house();
    let bodies: [(&'static str, &TetMesh); 2] = [("box", &boxm), ("house", &house)];
    println!(
        "fem_vs_rapier: {frames} frames of 1/60 s, E = {} Pa, nu = {}, 1 kg per vertex, drop {} m",
        fem::E,
        fem::NU,
        fem::DROP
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
    let mut table = Vec::new();
    for (body, mesh) in bodies.into_iter().filter(|_| !sweep_only) {
        for model in Model::ALL {
            let kind = Kind::Pliant(model);
            table.push(Row::new(body, kind, Sim::of(kind, mesh, 1.0, 0)));
        }
        for kind in rapier_kinds() {
            table.push(Row::new(body, kind, Sim::of(kind, mesh, 1.0, 4)));
        }
    }
    // Interleaved: every simulator advances one frame before any advances the next; the order
    // rotates so drifts in machine load hit all alike.
    let k = table.len();
    for f in 0..frames {
        for j in 0..k {
            let r = &mut table[(j + f) % k];
            let t0 = std::time::Instant::now();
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
    println!("Part 1: at defaults");
    println!(
        "| body | simulator | substeps/frame | median ms/frame | max abs(V/V0 - 1), last 100 frames | mean V/V0 - 1, last 100 frames | rest COM height (m) |"
    );
    println!("|---|---|---|---|---|---|---|");
    for r in &mut table {
        let med = median(&mut r.ms);
        let h = r.heights.iter().sum::<Real>() / r.heights.len().max(1) as Real;
        println!(
            "| {} | {} | {}{} | {:.2} | {:.2} % | {:+.3} % | {:.3}{} |",
            r.body,
            r.kind.name(),
            r.sim.substeps(),
            if matches!(r.kind, Kind::Pliant(_)) {
                " (auto)"
            } else {
                " (rapier)"
            },
            med,
            100.0 * r.vol_err,
            100.0 * r.vol_sum / frames.min(100) as Real,
            h,
            if r.ok { "" } else { " (failed)" }
        );
    }
    let at_default = |body: &str, kind: Kind| {
        table
            .iter()
            .find(|r| r.body == body && r.kind == kind)
            .map(|r| r.ms[r.ms.len() / 2])
    };

    // Part 2: at matched accuracy.
    let sweep_frames = if quick { 45 } else { 180 };
    let kinds = [
        Kind::Pliant(Model::NeoHookean),
        Kind::Pliant(Model::Corotated),
        Kind::Rapier(SoftBodyCellModel::NeoHookean, SoftBodySolver::Constraints),
        Kind::Rapier(SoftBodyCellModel::Corotational, SoftBodySolver::Constraints),
    ];
    println!();
    println!(
        "Part 2: at matched accuracy, {sweep_frames} frames, every run of a body interleaved; error = RMS vertex distance (relative to the COM, last 30 frames) from the simulator's own converged reference"
    );
    let swept: Vec<(&str, &TetMesh)> = if quick || house_only {
        vec![("house", &house)]
    } else {
        bodies.to_vec()
    };
    let mut verdicts = Vec::new();
    for (body, mesh) in swept {
        let curves = fem::sweep(&kinds, mesh, sweep_frames, quick, &mut |s| {
            eprintln!("  {body}: {s}")
        });
        println!();
        println!("| body | simulator | knob | median ms/frame | rest-shape error (m) | trajectory error (m) |");
        println!("|---|---|---|---:|---:|---:|");
        for (c, measured) in &curves {
            for (line, m) in rows(body, c).iter().zip(measured) {
                println!("{line} {:.3e} |", m.trajectory);
            }
        }
        // Enforced (no timing): pliant's curves converge to their reference.
        matched::assert_converges(&curves[0].0);
        matched::assert_converges(&curves[1].0);
        for (ours, theirs) in [(0, 2), (1, 3), (1, 2)] {
            for l in matched_lines(body, &curves[ours].0, &curves[theirs].0) {
                println!("{l}");
            }
        }
        // The verdict: pliant Neo-Hookean against rapier's constraint Neo-Hookean at rapier's
        // default error.
        let (p, r) = (&curves[0].0, &curves[2].0);
        if let Some(rd) = r.default_point() {
            let verdict = match p.cost_at(rd.error) {
                Some((ms, _)) => {
                    let ratio = rd.ms / ms;
                    format!(
                        "{body}: pliant neo-hookean at rapier constraints neo-hookean's default error ({:.3e} m) is {ratio:.1}x faster{}",
                        rd.error,
                        if ratio >= 4.0 { ": target met" } else { ": target missed" }
                    )
                }
                None => format!(
                    "{body}: pliant neo-hookean does not reach rapier's default error ({:.3e} m) in the sweep: target missed",
                    rd.error
                ),
            };
            verdicts.push(verdict);
        }
        if let (Some(pm), Some(rm)) = (
            at_default(body, Kind::Pliant(Model::NeoHookean)),
            at_default(body, kinds[2]),
        ) {
            verdicts.push(format!(
                "{body}: at defaults (Part 1, 300-frame run) pliant neo-hookean is {:.1}x faster than rapier constraints neo-hookean",
                rm / pm
            ));
        }
    }
    println!();
    for v in verdicts {
        println!("{v}");
    }
}

impl Row {
    fn new(body: &'static str, kind: Kind, sim: Sim) -> Row {
        Row {
            body,
            kind,
            sim,
            ms: Vec::new(),
            vol_err: 0.0,
            vol_sum: 0.0,
            heights: Vec::new(),
            ok: true,
        }
    }
}
