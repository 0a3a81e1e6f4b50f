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
#[cfg(feature = "parallel")]
#[path = "../../benches/compare/side_by_side.rs"]
mod side_by_side;

use pliant::fem::{Model, TetMesh};
use pliant::prelude::*;
use rapier3d::prelude::{SoftBodyCellModel, SoftBodySolver};

use crate::report::{Progress, Row, Sweep};

/// Frames of the FEM comparison (house) and steps of the cloth comparison (21 x 21).
const FEM_FRAMES: usize = 90;
const CLOTH_STEPS: usize = 120;
/// Frames of each coupling run (5 s: jitter over the last second, as the coupling suite).
const COUPLING_FRAMES: usize = 300;

/// Frames of each sleeping run (10 s).
const SLEEP_FRAMES: usize = 600;
/// The sleeping sweep's settings: (variant, threshold m/s, time until sleep s); `None` is the
/// reference, sleeping off.
const SLEEP_SETTINGS: [(&str, Option<(Real, Real)>); 11] = [
    ("reference", None),
    ("threshold", Some((0.002, 0.5))),
    ("threshold", Some((0.005, 0.5))),
    ("threshold", Some((0.01, 0.5))),
    ("threshold", Some((0.02, 0.5))),
    ("threshold", Some((0.05, 0.5))),
    ("threshold", Some((0.1, 0.5))),
    ("threshold", Some((0.2, 0.5))),
    ("time until sleep", Some((0.05, 0.25))),
    ("time until sleep", Some((0.05, 1.0))),
    ("time until sleep", Some((0.05, 2.0))),
];
/// Frames of each concurrency run.
#[cfg(feature = "parallel")]
const THREAD_FRAMES: usize = 120;

/// Progress steps announced.
pub const STEPS: usize = FEM_FRAMES / 30 + CLOTH_STEPS / 10 + 2 + SLEEP_SETTINGS.len() + 2;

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

/// Sleeping's accuracy and cost (issue 14): the `coupling_vs_rapier` box on the block (a 256 kg
/// box on a 256 kg, 500 kPa block, dropped from 1 cm) for 10 s at 1/60 s, once with sleeping off
/// (the reference) and once per setting of `Sleep`'s threshold and time until sleep. Error: how
/// far the box ends from where it ends with sleeping off (what sleeping froze); cost: mean ms per
/// frame of the whole world over the 10 s (a sleeping frame costs a broad-phase query).
pub fn sleep_sweep(progress: &mut Progress) -> Sweep {
    let mut reference = Vector::ZERO;
    let mut rows = Vec::new();
    let mut awake_ms = 0.0;
    for (variant, setting) in SLEEP_SETTINGS {
        let label = match setting {
            None => "sleeping off".to_string(),
            Some((v, t)) => format!("{v} m/s for {t} s"),
        };
        progress.step(&format!("sleeping, box on block: {label}"));
        let mut run = coupling::box_on_block(
            coupling::Drop::BoxOnBlock(coupling::BLOCK_MASS),
            false,
            coupling::Knobs {
                sleep: setting.is_some(),
                ..coupling::Knobs::default()
            },
        );
        let coupling::Deformable::PliantFem(h) = run.soft else {
            unreachable!("box_on_block builds a FEM block for pliant")
        };
        if let Some((threshold, time_until_sleep)) = setting {
            run.world.effects[h].params.sleep = Sleep {
                enabled: true,
                threshold,
                time_until_sleep,
            };
        }
        let (mut total, mut asleep, mut first) = (0.0f64, 0usize, None);
        for f in 0..SLEEP_FRAMES {
            let t = std::time::Instant::now();
            run.world.step();
            total += t.elapsed().as_secs_f64() * 1e3;
            if run.world.effects[h].is_asleep() {
                asleep += 1;
                first.get_or_insert(f + 1);
            }
        }
        let ms = total / SLEEP_FRAMES as f64;
        let end = run.world.physics.bodies[run.body].translation();
        let Some(_) = setting else {
            reference = end;
            awake_ms = ms;
            continue;
        };
        rows.push(Row {
            variant: variant.into(),
            knob: format!(
                "{label}{}",
                if setting == Some((0.05, 0.5)) {
                    " (default)"
                } else {
                    ""
                }
            ),
            ms,
            // Log axes: a zero is drawn at 1e-7 m.
            error: ((end - reference).length() as f64).max(1e-7),
            extra: vec![
                (
                    "asleep from (s)".into(),
                    first.map_or("never".into(), |f| format!("{:.2}", f as f64 / 60.0)),
                ),
                (
                    "frames asleep".into(),
                    format!("{:.0} %", 1e2 * asleep as f64 / SLEEP_FRAMES as f64),
                ),
            ],
        });
    }
    Sweep {
        id: "sleeping",
        title: "Sleeping: what it freezes against what it saves (box on a soft block)".into(),
        setup: format!(
            "The `coupling_vs_rapier` box on a block (256 kg box on a 256 kg block, E 500 kPa, \
             default `FemParameters`) at 1/60 s for {:.0} s, one run per setting of `Sleep` \
             (each knob varied alone from the default 0.05 m/s for 0.5 s). Error: distance \
             between the box's position at 10 s and its position with sleeping off. Cost: mean \
             ms per frame of the whole world over the run (sleeping off: {awake_ms:.3} ms).",
            SLEEP_FRAMES as f64 / 60.0
        ),
        knob: "setting".into(),
        cost_unit: "frame".into(),
        error_name: "box position against sleeping off (m)".into(),
        rows,
        notes: vec![
            "An effect asleep costs one broad-phase query per frame (`cargo bench --bench \
             sleeping`: asleep below 2 % of awake); what it costs in accuracy is the motion \
             below the threshold it stops simulating: the box's creep into the block and the \
             block's last settling."
                .into(),
            "With sleeping off the box keeps creeping into the block, about 2 mm over the \
             9 s after it would have slept: every threshold that sleeps within the first \
             seconds freezes about that much, and only thresholds below the creep's own \
             frame-to-frame motion (a few mm/s) trade it against time. A run that never \
             slept equals the reference bitwise (drawn at 1e-7 m)."
                .into(),
        ],
    }
}

/// Effects side by side (issue 14): the `side_by_side` benchmark's scene stepped with rayon
/// pools of 1 and 2 threads; the median ms per frame and whether the two runs end bitwise
/// equal (every vertex of every effect and every body). Markdown (a table: the error of a
/// concurrent run is exactly zero, which a log-log plot cannot show). Without feature
/// `parallel` there is nothing to run side by side.
#[cfg(not(feature = "parallel"))]
pub fn concurrency_section(_: &mut Progress) -> String {
    "## Effects side by side: threads\n\nBuilt without feature `parallel`: effects run one \
     after another.\n\n"
        .into()
}

/// With feature `parallel`: both runs, timed, and their end states compared.
#[cfg(feature = "parallel")]
pub fn concurrency_section(progress: &mut Progress) -> String {
    let run = |threads: usize| -> (f64, Vec<u32>) {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool");
        pool.install(|| {
            let mut w = side_by_side::scene();
            let mut ms = Vec::with_capacity(THREAD_FRAMES);
            for _ in 0..THREAD_FRAMES {
                let t = std::time::Instant::now();
                w.step();
                ms.push(t.elapsed().as_secs_f64() * 1e3);
            }
            ms.sort_by(f64::total_cmp);
            let mut bits = Vec::new();
            for (_, b) in w.physics.bodies.iter() {
                let p = b.translation();
                bits.extend([p.x, p.y, p.z].map(f32::to_bits));
            }
            let mut meshes = Vec::new();
            for (_, effect) in w.effects.iter() {
                effect.frame_meshes(&mut meshes);
            }
            for m in &meshes {
                bits.extend(
                    m.positions
                        .iter()
                        .flat_map(|p| [p.x, p.y, p.z].map(f32::to_bits)),
                );
            }
            (ms[ms.len() / 2], bits)
        })
    };
    progress.step("side by side: 1 thread");
    let (one, bits1) = run(1);
    progress.step("side by side: 2 threads");
    let (two, bits2) = run(2);
    let machine = std::thread::available_parallelism().map_or(1, |n| n.get());
    format!(
        "## Effects side by side: threads\n\n\
         The `side_by_side` benchmark's scene (four 32 x 32 cloths and two 1080-tet FEM blocks, \
         none touching another, sleeping off), {THREAD_FRAMES} frames at 1/60 s in a rayon pool \
         of 1 and of 2 threads (this machine has {machine}): independent effects of a stage \
         run side by side, each on one thread. Accuracy is unaffected by construction, and \
         checked: the two runs end bitwise equal.\n\n\
         | threads | median ms per frame | speedup | end state against 1 thread |\n\
         |---:|---:|---:|---|\n\
         | 1 | {one:.3} | 1.00x | |\n\
         | 2 | {two:.3} | {:.2}x | {} |\n\n\
         `cargo bench --bench side_by_side` measures the speedup with the machine's own \
         two-thread speedup on the same work beside it.\n\n",
        one / two,
        if bits1 == bits2 {
            "bitwise equal"
        } else {
            "DIFFERENT"
        }
    )
}
