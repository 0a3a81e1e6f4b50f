//! Accuracy against cost of the cloth solvers on the classic scene
//! (21 x 21 cloth over 10 x 10 m, 1 kg per vertex, k = 8000 N/m, dt = 1/30 s, pinned at two
//! corners, swinging).
//!
//! 1. The table: one step from a swinging state, solved by the implicit solver (plain, classic
//!    and degree Hessians; Chebyshev with fixed and estimated rho) and by PBD, at 4 to 128
//!    iterations: error against the converged reference (the same step solved by Newton's
//!    method in f64 to a relative residual of 1e-12), relative residual, max edge strain and
//!    ms per step (median of repeated solves).
//! 2. The Chebyshev iteration ratio: iterations to a relative residual of 1e-2, plain against
//!    Chebyshev, over eight states of the swing.
//! 3. The floors: each variant run long, its lowest relative residual and error, with the
//!    residual of the same iterate evaluated exactly (f64), and the floor of the classic
//!    absolute-position form of the iteration for comparison.
//!
//! ```text
//! cargo run --release --example cloth_accuracy
//! ```

// The sweeps and helpers are the accuracy report's (`accuracy_report/cloth.rs`).
#[path = "accuracy_report/cloth.rs"]
#[allow(dead_code)]
mod cloth;
#[path = "accuracy_report/report.rs"]
#[allow(dead_code)]
mod report;

use cloth::{cheb, error, implicit, pbd, states, step, world, DT, G};
use pliant::cloth::{Chebyshev, Cloth, ClothBuilder, ClothSolver, DiagonalHessian, SpectralRadius};
use pliant::prelude::*;

/// The relative residual of `c`'s positions as the exact (f64) gradient of the step's objective.
fn exact_relative_residual(state: &Cloth, after: &Cloth) -> f64 {
    use pliant::cloth::reference::Objective;
    use rapier3d::glamx::DVec3;
    let damp = 1.0 / (1.0 + DT * state.params.linear_damping);
    let w = state.inverse_masses();
    let x_tilde: Vec<DVec3> = state
        .positions()
        .iter()
        .zip(state.velocities())
        .zip(w)
        .map(|((x, v), &w)| {
            if w > 0.0 {
                (*x + *v * damp * DT).as_dvec3()
            } else {
                x.as_dvec3()
            }
        })
        .collect();
    let norm = |x: &[DVec3]| {
        Objective {
            rest: state.rest(),
            k: state.params.stiffness as f64,
            k_bend: 0.0,
            x_tilde: &x_tilde,
            inv_mass: w,
            h: DT as f64,
            gravity: G.as_dvec3(),
        }
        .gradient(x)
        .iter()
        .map(|g| g.length_squared())
        .sum::<f64>()
        .sqrt()
    };
    let x: Vec<DVec3> = after.positions().iter().map(|p| p.as_dvec3()).collect();
    norm(&x) / norm(&x_tilde)
}

/// The classic exercise's form of the iteration: positions stored absolutely in f32, plain
/// Jacobi-Newton with the classic diagonal and Chebyshev (rho 0.98, delay 2). Returns the lowest
/// relative residual (f64-accumulated) over `iterations`.
fn absolute_form_floor(state: &Cloth, iterations: usize) -> f64 {
    let rest = state.rest();
    let n = state.positions().len();
    let k = state.params.stiffness;
    let h = DT;
    let damp = 1.0 / (1.0 + h * state.params.linear_damping);
    let w = state.inverse_masses();
    let m: Vec<Real> = rest.masses().to_vec();
    let x_tilde: Vec<Vector> = (0..n)
        .map(|i| {
            if w[i] > 0.0 {
                state.positions()[i] + state.velocities()[i] * damp * h
            } else {
                state.positions()[i]
            }
        })
        .collect();
    let gradient = |x: &[Vector]| -> Vec<Vector> {
        let mut g: Vec<Vector> = (0..n)
            .map(|i| (x[i] - x_tilde[i]) * (m[i] / (h * h)) - G * m[i])
            .collect();
        for s in rest.springs() {
            let d = x[s.a as usize] - x[s.b as usize];
            let gs = d * (k * (1.0 - s.rest_length / d.length()));
            g[s.a as usize] += gs;
            g[s.b as usize] -= gs;
        }
        for i in 0..n {
            if w[i] <= 0.0 {
                g[i] = Vector::ZERO;
            }
        }
        g
    };
    let norm = |g: &[Vector]| {
        g.iter()
            .map(|v| v.as_dvec3().length_squared())
            .sum::<f64>()
            .sqrt()
    };
    let mut x = x_tilde.clone();
    let mut prev = x.clone();
    let mut omega: Real = 1.0;
    let rho: Real = 0.98;
    let g0 = norm(&gradient(&x));
    let mut best = 1.0f64;
    for it in 0..iterations {
        let g = gradient(&x);
        best = best.min(norm(&g) / g0);
        omega = match it {
            0 | 1 => 1.0,
            2 => 2.0 / (2.0 - rho * rho),
            _ => 4.0 / (4.0 - rho * rho * omega),
        };
        let next: Vec<Vector> = (0..n)
            .map(|i| {
                if w[i] <= 0.0 {
                    return x[i];
                }
                let y = x[i] - g[i] / (m[i] / (h * h) + 4.0 * k);
                y * omega + prev[i] * (1.0 - omega)
            })
            .collect();
        prev = std::mem::replace(&mut x, next);
    }
    best
}

fn main() {
    // 1. The report's two cloth tables: solvers over iterations, PBD's stiffness.
    let mut progress = report::Progress::new(cloth::STEPS);
    for sweep in cloth::sweeps(&mut progress) {
        print!("{}", report::markdown(&sweep, &format!("{}.png", sweep.id)));
    }
    let states = states();
    let state = &states[1]; // 20 frames into the swing
    let reference = state.reference_positions(DT, G, 1e-12);

    // 2. The Chebyshev iteration ratio to a relative residual of 1e-2.
    println!();
    println!(
        "iterations to a relative residual of 1e-2, over 8 states of the swing (frames 10..80):"
    );
    let to_tol = |c: &Cloth| {
        let h = c.residual_history();
        h.iter().position(|&r| r <= 1e-2 * h[0])
    };
    let runs: [(&str, ClothSolver); 6] = [
        (
            "plain, classic D",
            implicit(2000, None, DiagonalHessian::Classic),
        ),
        (
            "Chebyshev 0.98, delay 2 (default)",
            implicit(
                400,
                cheb(SpectralRadius::Fixed(0.98), 2),
                DiagonalHessian::Classic,
            ),
        ),
        (
            "Chebyshev 0.97, delay 2",
            implicit(
                400,
                cheb(SpectralRadius::Fixed(0.97), 2),
                DiagonalHessian::Classic,
            ),
        ),
        (
            "Chebyshev 0.995 (classic rho), delay 2",
            implicit(
                400,
                cheb(SpectralRadius::Fixed(0.995), 2),
                DiagonalHessian::Classic,
            ),
        ),
        (
            "Chebyshev estimated rho, delay 8",
            implicit(
                400,
                cheb(
                    SpectralRadius::Estimated {
                        initial: 0.98,
                        max: 0.999,
                    },
                    8,
                ),
                DiagonalHessian::Classic,
            ),
        ),
        (
            "Chebyshev adaptive rho, delay 2",
            implicit(
                400,
                cheb(
                    SpectralRadius::Adaptive {
                        initial: 0.995,
                        max: 0.999,
                    },
                    2,
                ),
                DiagonalHessian::Classic,
            ),
        ),
    ];
    let mut plain_counts: Vec<f64> = Vec::new();
    for (name, solver) in runs {
        // The estimated rho learns over steps: run the swing with it and read each state's step.
        let counts: Vec<Option<usize>> = if matches!(
            solver,
            ClothSolver::Implicit {
                chebyshev: Some(Chebyshev {
                    rho: SpectralRadius::Estimated { .. } | SpectralRadius::Adaptive { .. },
                    ..
                }),
                ..
            }
        ) {
            let mut w = world();
            let params = pliant::cloth::ClothParameters {
                solver,
                record_residuals: true,
                ..pliant::cloth::ClothParameters::classic()
            };
            let c = ClothBuilder::classic(0.0)
                .parameters(params)
                .build()
                .expect("classic");
            let h = w.effects.insert(c);
            let mut out = Vec::new();
            let mut rhos = Vec::new();
            for f in 1..=81 {
                w.step();
                if f % 10 == 1 && f > 1 {
                    out.push(to_tol(&w.effects[h]));
                    rhos.push(format!("{:.3}", w.effects[h].rho_estimate()));
                }
            }
            println!("  ({name}: rho after frames 11..81: {})", rhos.join(" "));
            out
        } else {
            states
                .iter()
                .map(|s| to_tol(&step(s, solver, true)))
                .collect()
        };
        let list: Vec<String> = counts
            .iter()
            .map(|c| c.map_or("-".into(), |n| n.to_string()))
            .collect();
        let mean = counts.iter().flatten().sum::<usize>() as f64 / counts.len() as f64;
        if plain_counts.is_empty() {
            plain_counts = counts.iter().map(|c| c.unwrap_or(2000) as f64).collect();
            println!("  {name:40} {} (mean {mean:.1})", list.join(" "));
        } else {
            let ratios: Vec<f64> = counts
                .iter()
                .zip(&plain_counts)
                .filter_map(|(c, p)| c.map(|c| p / c as f64))
                .collect();
            let mut sorted = ratios.clone();
            sorted.sort_by(f64::total_cmp);
            let min = sorted.first().copied().unwrap_or(0.0);
            let median = sorted.get(sorted.len() / 2).copied().unwrap_or(0.0);
            println!(
                "  {name:40} {} (mean {mean:.1}); ratio plain/this: min {min:.1}, median {median:.1}",
                list.join(" ")
            );
        }
    }

    // 3. Floors.
    println!();
    println!("floors (lowest relative residual reached, and the error then), one step from the state above:");
    println!("| variant | iterations | lowest rel. residual (reported) | same iterate, exact f64 residual | max error (m) |");
    println!("|---|---:|---:|---:|---:|");
    let mut start_residual = 0.0;
    let long: [(&str, ClothSolver); 3] = [
        (
            "implicit plain, classic D",
            implicit(20_000, None, DiagonalHessian::Classic),
        ),
        (
            "implicit Chebyshev 0.98",
            implicit(
                2_000,
                cheb(SpectralRadius::Fixed(0.98), 2),
                DiagonalHessian::Classic,
            ),
        ),
        (
            "implicit Chebyshev 0.98, degree D",
            implicit(
                2_000,
                cheb(SpectralRadius::Fixed(0.98), 2),
                DiagonalHessian::Degree,
            ),
        ),
    ];
    for (name, solver) in long {
        let after = step(state, solver, true);
        let h = after.residual_history();
        let lowest = h.iter().copied().fold(f64::INFINITY, f64::min) / h[0];
        let exact = exact_relative_residual(state, &after);
        let (max, _) = error(after.positions(), &reference);
        println!(
            "| {name} | {} | {lowest:.2e} | {exact:.2e} | {max:.2e} |",
            solver.iterations()
        );
        start_residual = h[0];
    }
    println!(
        "| classic absolute-position form (f32 x), Chebyshev 0.98 | 2000 | {:.2e} | - | - |",
        absolute_form_floor(state, 2000)
    );
    // The rounding of positions of this size: one unit in the last place through the stiffness
    // of the diagonal, over all free coordinates, against the starting residual.
    let extent = state
        .positions()
        .iter()
        .map(|p| p.abs().max_element())
        .fold(0.0, Real::max);
    let ulp = extent * Real::EPSILON;
    let d = 1.0 / (DT * DT) + 4.0 * state.params.stiffness;
    let free = state.inverse_masses().iter().filter(|w| **w > 0.0).count();
    let noise = (d * ulp * 0.5) as f64 * ((3 * free) as f64).sqrt();
    println!(
        "starting residual |g(x~)| = {start_residual:.1} N; positions up to {extent:.1} m carry a rounding of {ulp:.1e} m, which through D = m/h^2 + 4k = {d:.0} N/m is a gradient noise of about {noise:.2} N over the {free} free vertices: {:.1e} of the start",
        noise / start_residual
    );
    let pbd_long = step(state, pbd(20_000), false);
    let (max, _) = error(pbd_long.positions(), &reference);
    println!("| PBD alpha 0.2 (vs implicit reference) | 20000 | - | - | {max:.2e} |");
}
