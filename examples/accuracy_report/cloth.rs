//! The cloth solvers on the classic scene (21 x 21 cloth over 10 x 10 m,
//! 1 kg per vertex, k = 8000 N/m, dt = 1/30 s, pinned at two corners, swinging): the implicit
//! solver (plain and Chebyshev) and PBD over their iterations, against the step solved by
//! Newton's method in f64 to a relative residual of 1e-12; and PBD's stiffness over its
//! iterations. Shared with the `cloth_accuracy` example, which adds the Chebyshev iteration
//! ratio and the precision floors.

use std::time::Duration;

use pliant::cloth::{
    Chebyshev, Cloth, ClothBuilder, ClothParameters, ClothSolver, DiagonalHessian, SpectralRadius,
    StrainLimits,
};
use pliant::prelude::*;

use crate::report::{Progress, Row, Sweep};

pub const DT: Real = 1.0 / 30.0;
pub const G: Vector = Vector::new(0.0, -9.8, 0.0);
const ITERATIONS: [u32; 6] = [4, 8, 16, 32, 64, 128];
const PBD_ITERATIONS: [u32; 7] = [4, 8, 16, 32, 64, 128, 1024];

/// Progress steps the sweeps announce.
pub const STEPS: usize = 1 + 4 * ITERATIONS.len() + PBD_ITERATIONS.len();

pub fn world() -> World {
    let mut w = World::new();
    w.physics.gravity = G;
    w.physics.integration_parameters.dt = DT;
    w
}

/// States of the classic swing after 10, 20, ..., 80 frames (default solver).
pub fn states() -> Vec<Cloth> {
    let mut w = world();
    let h = w
        .effects
        .insert(ClothBuilder::classic(0.0).build().expect("classic"));
    let mut out = Vec::new();
    for f in 1..=80 {
        w.step();
        if f % 10 == 0 {
            out.push(w.effects[h].clone());
        }
    }
    out
}

/// One step of `state` with `solver`; returns the cloth after it.
pub fn step(state: &Cloth, solver: ClothSolver, record: bool) -> Cloth {
    let mut c = state.clone();
    c.params.solver = solver;
    c.params.record_residuals = record;
    let mut w = world();
    let h = w.effects.insert(c);
    w.step();
    w.effects.remove(h).expect("cloth")
}

pub fn implicit(
    iterations: u32,
    chebyshev: Option<Chebyshev>,
    hessian: DiagonalHessian,
) -> ClothSolver {
    ClothSolver::Implicit {
        iterations,
        chebyshev,
        hessian,
    }
}

pub fn cheb(rho: SpectralRadius, delay: u32) -> Option<Chebyshev> {
    Some(Chebyshev { rho, delay })
}

pub fn pbd(iterations: u32) -> ClothSolver {
    ClothSolver::Pbd {
        iterations,
        alpha: 0.2,
        strain_limits: StrainLimits::default(),
    }
}

/// Max and RMS distance (m) between two position lists.
pub fn error(a: &[Vector], b: &[Vector]) -> (f64, f64) {
    let mut max = 0.0f64;
    let mut sum = 0.0f64;
    for (a, b) in a.iter().zip(b) {
        let d = (a.as_dvec3() - b.as_dvec3()).length();
        max = max.max(d);
        sum += d * d;
    }
    (max, (sum / a.len() as f64).sqrt())
}

/// Median wall time of `repeats` solves of one step.
pub fn time(state: &Cloth, solver: ClothSolver, repeats: usize) -> Duration {
    let mut t: Vec<Duration> = (0..repeats)
        .map(|_| step(state, solver, false).report().time)
        .collect();
    t.sort_unstable();
    t[t.len() / 2]
}

/// The two cloth sweeps: solvers over iterations, and PBD's stiffness over iterations.
pub fn sweeps(progress: &mut Progress) -> Vec<Sweep> {
    progress.step("cloth: states of the classic swing and the f64 reference");
    let states = states();
    let state = &states[1]; // 20 frames into the swing
    let reference = state.reference_positions(DT, G, 1e-12);
    type Variant = (&'static str, fn(u32) -> ClothSolver);
    let variants: [Variant; 4] = [
        ("implicit plain, classic D", |i| {
            implicit(i, None, DiagonalHessian::Classic)
        }),
        ("implicit Chebyshev rho 0.98 (default)", |i| {
            implicit(
                i,
                cheb(SpectralRadius::Fixed(0.98), 2),
                DiagonalHessian::Classic,
            )
        }),
        ("implicit Chebyshev rho 0.995 (classic)", |i| {
            implicit(
                i,
                cheb(SpectralRadius::Fixed(0.995), 2),
                DiagonalHessian::Classic,
            )
        }),
        ("PBD alpha 0.2 (vs the implicit reference)", pbd),
    ];
    let mut rows = Vec::new();
    for (name, make) in variants {
        for its in ITERATIONS {
            progress.step(&format!("cloth: {name}, {its} iterations"));
            let solver = make(its);
            let after = step(state, solver, false);
            let (max, _) = error(after.positions(), &reference);
            let rel = match solver {
                ClothSolver::Implicit { .. } => format!("{:.2e}", after.report().relative_residual),
                ClothSolver::Pbd { .. } => "-".to_string(),
            };
            rows.push(Row {
                variant: name.into(),
                knob: its.to_string(),
                ms: time(state, solver, 15).as_secs_f64() * 1e3,
                error: max,
                extra: vec![
                    ("relative residual".into(), rel),
                    (
                        "max strain".into(),
                        format!("{:.4}", after.report().max_strain),
                    ),
                ],
            });
        }
    }
    let solvers = Sweep {
        id: "cloth",
        title: "Cloth: implicit (plain, Chebyshev) and PBD over iterations".into(),
        setup: "The classic cloth (21 x 21 over 10 x 10 m, 1 kg per vertex, k = 8000 N/m, pinned \
                at two corners) 20 frames into its swing; one step of 1/30 s. Error: the largest \
                vertex distance to the same step solved by Newton's method in f64 to a relative \
                residual of 1e-12. Cost: median of 15 solves."
            .into(),
        knob: "iterations".into(),
        cost_unit: "step".into(),
        error_name: "max vertex error (m)".into(),
        rows,
        notes: vec![
            "Chebyshev reaches a relative residual of 1e-2 in 5.4x fewer iterations than the \
             plain iteration over states of the swing (`cargo run --release --example \
             cloth_accuracy` measures it; a test asserts at least 5x)."
                .into(),
            "The floor near 5e-7 m is f32: one unit in the last place of coordinates up to 5 m. \
             Iterating on x - x~ keeps the residual falling to about 5e-5 of its start; the \
             classic absolute-position form stalls near 7e-4."
                .into(),
            "PBD converges to a different, inextensible solution: its error against the implicit \
             reference does not fall with iterations."
                .into(),
        ],
    };

    let mut rows = Vec::new();
    for its in PBD_ITERATIONS {
        progress.step(&format!("cloth: PBD stiffness, {its} iterations"));
        let mut w = world();
        let params = ClothParameters {
            solver: pbd(its),
            ..ClothParameters::classic()
        };
        let h = w.effects.insert(
            ClothBuilder::classic(0.0)
                .parameters(params)
                .build()
                .expect("classic"),
        );
        let mut t = Vec::new();
        for _ in 0..60 {
            w.step();
            t.push(w.effects[h].report().time);
        }
        t.sort_unstable();
        let (max, mean) = w.effects[h].edge_strain();
        rows.push(Row {
            variant: "PBD alpha 0.2".into(),
            knob: its.to_string(),
            ms: t[t.len() / 2].as_secs_f64() * 1e3,
            error: max as f64,
            extra: vec![("mean strain".into(), format!("{mean:.5}"))],
        });
    }
    let stiffness = Sweep {
        id: "cloth_pbd_stiffness",
        title: "Cloth: PBD's stiffness depends on its iterations".into(),
        setup: "The classic cloth swung for 2 s (60 frames of 1/30 s) with PBD alone. Error: \
                the largest edge strain |x_i - x_j| / L - 1 at the end (the implicit solver \
                gives about 0.26 with k = 8000 N/m). Cost: median ms per step."
            .into(),
        knob: "iterations".into(),
        cost_unit: "step".into(),
        error_name: "max edge strain".into(),
        rows,
        notes: vec![
            "PBD has no stiffness parameter: its cloth is as stiff as its iteration count (and \
             mesh resolution) make it."
                .into(),
        ],
    };
    vec![solvers, stiffness]
}
