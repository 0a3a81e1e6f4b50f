//! The comparison benchmarks' curves (the scenes of `benches/compare/`, smaller): each
//! simulator's accuracy knob against cost, every simulator against its own converged reference
//! (pliant, rapier 0.36's soft bodies, rapier-cloth-core), and the coupling scenes' contact
//! knobs against penetration and resting jitter (issue 11 item 8). The knobs are read from and
//! set on pliant's default parameters, so re-running the report follows changed defaults.

#[path = "../../benches/compare/cloth.rs"]
mod cloth;
#[path = "../../benches/compare/coupling.rs"]
mod coupling;
#[path = "../../benches/compare/fem.rs"]
mod fem;
#[path = "../../benches/compare/matched.rs"]
mod matched;

use pliant::fem::{Model, TetMesh};
use rapier3d::prelude::{SoftBodyCellModel, SoftBodySolver};

use crate::report::{Progress, Row, Sweep};

/// Frames of the FEM comparison (house) and steps of the cloth comparison (21 x 21).
const FEM_FRAMES: usize = 90;
const CLOTH_STEPS: usize = 120;
/// Frames of each coupling run (5 s: jitter over the last second, as the coupling suite).
const COUPLING_FRAMES: usize = 300;

/// Progress steps announced.
pub const STEPS: usize = FEM_FRAMES / 30 + CLOTH_STEPS / 10 + 2;

fn rows_of(curves: &[(matched::Curve, Vec<String>)]) -> Vec<Row> {
    let mut rows = Vec::new();
    for (c, extra) in curves {
        for (p, e) in c.points.iter().zip(extra) {
            rows.push(Row {
                variant: c.name.clone(),
                knob: format!("{}{}", p.knob, if p.default { " (default)" } else { "" }),
                ms: p.ms,
                error: p.error,
                extra: vec![("note".into(), e.clone())],
            });
        }
    }
    rows
}

fn ratio_notes(scene: &str, curves: &[&matched::Curve]) -> Vec<String> {
    let mut notes = Vec::new();
    for theirs in &curves[1..] {
        notes.extend(matched::matched_lines(scene, curves[0], theirs));
    }
    notes
}

pub fn fem_sweep(progress: &mut Progress) -> Sweep {
    let kinds = [
        fem::Kind::Pliant(Model::NeoHookean),
        fem::Kind::Rapier(SoftBodyCellModel::NeoHookean, SoftBodySolver::Constraints),
        fem::Kind::Rapier(SoftBodyCellModel::Corotational, SoftBodySolver::Constraints),
    ];
    let house = TetMesh::house();
    let curves = fem::sweep(&kinds, &house, FEM_FRAMES, false, &mut |s| {
        progress.step(&format!("compare fem (house): {s}"))
    });
    let with_extra: Vec<(matched::Curve, Vec<String>)> = curves
        .iter()
        .map(|(c, m)| {
            (
                c.clone(),
                m.iter()
                    .map(|m| format!("trajectory error {:.2e} m", m.trajectory))
                    .collect(),
            )
        })
        .collect();
    let mut notes = ratio_notes("house", &curves.iter().map(|(c, _)| c).collect::<Vec<_>>());
    notes.push(
        "Each simulator against its own converged reference of the same model (pliant: 1/16 \
         of its default auto-substep factor; rapier: 32 substeps): the models differ (rapier's \
         cells are soft constraints with its own damping), so the errors say how far each is \
         from what it converges to, not from each other. `cargo bench --bench fem_vs_rapier` \
         runs the same sweep on the house and the 4800-tet box over 180 frames."
            .into(),
    );
    Sweep {
        id: "compare_fem",
        title: "FEM against rapier's soft bodies (house drop): substeps".into(),
        setup: format!(
            "The house of the FEM benchmark (1404 tets, E 14 kPa, nu 0.4, 1 kg per vertex) \
             dropped 0.92 m onto a fixed ground at 1/60 s, {FEM_FRAMES} frames, all runs \
             interleaved frame by frame. pliant: default `FemParameters` with the \
             `auto_substeps` factor scaled x4 ... x1/4 (x1 is the default rule); rapier: \
             `num_solver_iterations` 1 ... 16 (4 is its default). Error: RMS vertex distance \
             (relative to the centre of mass, last 30 frames) from the simulator's own \
             converged reference."
        ),
        knob: "setting".into(),
        cost_unit: "frame".into(),
        error_name: "rest-shape error (m)".into(),
        rows: rows_of(&with_extra),
        notes,
    }
}

pub fn cloth_sweep(progress: &mut Progress) -> Sweep {
    let n = 21;
    let curves = cloth::sweep(n, CLOTH_STEPS, false, &mut |s| {
        progress.step(&format!("compare cloth: {s}"))
    });
    let with_extra: Vec<(matched::Curve, Vec<String>)> = curves
        .iter()
        .map(|(c, s)| {
            (
                c.clone(),
                s.iter()
                    .map(|s| format!("max edge strain {s:.4}"))
                    .collect(),
            )
        })
        .collect();
    let mut notes = ratio_notes(
        "21 x 21",
        &curves.iter().map(|(c, _)| c).collect::<Vec<_>>(),
    );
    notes.push(
        "Each simulator against its own converged reference (pliant: 4 substeps x 256 \
         implicit iterations; rapier: 32 substeps; rapier-cloth-core: 16 substeps x 16 \
         iterations): three models of one cloth (topology, bending and damping are each \
         library's own). `cargo bench --bench cloth_vs_rapier` runs the sweep on 64 x 64."
            .into(),
    );
    Sweep {
        id: "compare_cloth",
        title: "Cloth against rapier and rapier-cloth-core (21 x 21 on a ball)".into(),
        setup: format!(
            "The cloth benchmark's scene at 21 x 21 (2 x 2 m, 1 kg, edges 200 N/m) falling \
             onto a fixed ball, {CLOTH_STEPS} steps of 1/60 s, all runs interleaved in blocks \
             of 10 steps. Knobs: pliant's implicit iterations (Chebyshev), rapier's \
             substeps, rapier-cloth-core's substeps x iterations (substeps as solver calls of \
             dt / n). Error: RMS vertex distance over the first second (the fall, the impact \
             and the first wrap; the drape after it is chaotic) from the simulator's own \
             converged reference; the max edge strain at the end beside it."
        ),
        knob: "setting".into(),
        cost_unit: "step".into(),
        error_name: "error (m)".into(),
        rows: rows_of(&with_extra),
        notes,
    }
}

/// The coupling section: per scene, penetration and resting jitter against cost for each
/// contact knob (two sweeps per scene, one per measure).
pub fn coupling_sweeps(progress: &mut Progress) -> Vec<Sweep> {
    let mut out = Vec::new();
    for (id_depth, id_jitter, scene, tramp) in [
        (
            "coupling_trampoline_depth",
            "coupling_trampoline_jitter",
            "trampoline, 10 kg box dropped 1 m",
            true,
        ),
        (
            "coupling_block_depth",
            "coupling_block_jitter",
            "box 10 : 1 on a 500 kPa block",
            false,
        ),
    ] {
        let rows = coupling::knob_sweep(tramp, COUPLING_FRAMES, &mut |s| {
            progress.step(&format!("coupling {scene}: {s}"))
        });
        let to_rows = |jitter: bool| -> Vec<Row> {
            rows.iter()
                .map(|r| {
                    let o = &r.outcome;
                    Row {
                        variant: r.family.clone(),
                        knob: format!("{}{}", r.setting, if r.default { " (default)" } else { "" }),
                        ms: o.ms,
                        // Log axes: a zero is drawn at 1e-6 m.
                        error: (if jitter { o.jitter } else { o.depth } as f64).max(1e-6),
                        extra: vec![
                            (
                                "held".into(),
                                if o.lost { "NO".into() } else { "yes".into() },
                            ),
                            (
                                if jitter { "depth (m)" } else { "jitter (m)" }.into(),
                                format!("{:.4}", if jitter { o.depth } else { o.jitter }),
                            ),
                            ("speed at 5 s (m/s)".into(), format!("{:.3}", o.speed)),
                        ],
                    }
                })
                .collect()
        };
        let setup = format!(
            "The `coupling_vs_rapier` scene ({scene}) at dt 1/60 for {:.0} s, one run per \
             setting: each of pliant's contact knobs varied alone from its default parameters \
             (the values are read from the public parameters), and rapier's soft body at its \
             substeps. Cost: median ms per step of the whole world.",
            COUPLING_FRAMES as f64 / 60.0
        );
        let note = "A body that fell through or was thrown off is marked `held: NO`, a pliant \
                    body that stopped on its instability check `deformable stopped` (its \
                    vertices freeze, so the jitter of what rests on it reads 0); depth and \
                    jitter are those of the run until the end."
            .to_string();
        out.push(Sweep {
            id: id_depth,
            title: format!("Coupling: penetration against cost ({scene})"),
            setup: setup.clone(),
            knob: "setting".into(),
            cost_unit: "step".into(),
            error_name: "deepest below the surface (m)".into(),
            rows: to_rows(false),
            notes: vec![note.clone()],
        });
        out.push(Sweep {
            id: id_jitter,
            title: format!("Coupling: resting jitter against cost ({scene})"),
            setup,
            knob: "setting".into(),
            cost_unit: "step".into(),
            error_name: "jitter over the last 1 s (m)".into(),
            rows: to_rows(true),
            notes: vec![note],
        });
    }
    out
}
