//! Unit tests of the height-field kernels against exact identities and analytic cases.

use super::grid::{HeightGrid, Rect};
use super::kernels::*;
use super::params::{ShallowWaterParameters, WaveCoefficients, MAX_COURANT};
use crate::error::PliantError;
use crate::math::{Real, Vector};

/// A deterministic pseudo-random sequence in [0, 1).
fn noise(n: usize, seed: u64) -> Vec<f64> {
    let mut s = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    (0..n)
        .map(|_| {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        })
        .collect()
}

/// The columns `i0..=i1` by `j0..=j1`.
fn rect(i0: usize, i1: usize, j0: usize, j1: usize) -> Rect {
    Rect { i0, i1, j0, j1 }
}

fn grid(nx: usize, nz: usize) -> HeightGrid {
    HeightGrid::new(nx, nz, 0.1, Vector::new(-1.0, -1.0, -2.0)).unwrap()
}

/// The wave step written the plain way, for comparison.
fn naive_wave(g: &HeightGrid, h: &[f64], old: &[f64], rate: f64, damping: f64) -> Vec<f64> {
    (0..g.len())
        .map(|k| {
            let (i, j) = g.cell(k);
            let c = h[k];
            let lap: f64 = g
                .neighbours(i, j)
                .into_iter()
                .flatten()
                .fold(0.0, |s, nb| s + (h[nb] - c));
            c + (c - old[k]) * damping + rate * lap
        })
        .collect()
}

#[test]
fn wave_step_matches_the_formula_bitwise() {
    let g = grid(37, 23);
    let h: Vec<f64> = noise(g.len(), 1).iter().map(|v| 1.0 + 0.1 * v).collect();
    let old: Vec<f64> = noise(g.len(), 2).iter().map(|v| 1.0 + 0.1 * v).collect();
    let mut new = vec![0.0; g.len()];
    wave_step(&g, &h, &old, &mut new, 0.005, 0.996);
    assert_eq!(new, naive_wave(&g, &h, &old, 0.005, 0.996));
}

#[test]
fn wave_step_sum_identity() {
    // sum new - sum h = damping (sum h - sum old): the Laplacian term sums to zero.
    let g = grid(64, 48);
    let h: Vec<f64> = noise(g.len(), 3).iter().map(|v| 1.0 + 0.2 * v).collect();
    let old: Vec<f64> = noise(g.len(), 4).iter().map(|v| 1.0 + 0.2 * v).collect();
    let mut new = vec![0.0; g.len()];
    wave_step(&g, &h, &old, &mut new, 0.3, 0.9);
    let (sn, sh, so): (f64, f64, f64) = (new.iter().sum(), h.iter().sum(), old.iter().sum());
    assert!(((sn - sh) - 0.9 * (sh - so)).abs() < 1e-10 * sh);
}

#[cfg(feature = "parallel")]
#[test]
fn wave_step_is_the_same_on_one_and_two_threads() {
    let g = grid(300, 40);
    let h: Vec<f64> = noise(g.len(), 5);
    let old: Vec<f64> = noise(g.len(), 6);
    let run = || {
        let mut new = vec![0.0; g.len()];
        wave_step(&g, &h, &old, &mut new, 0.2, 0.99);
        new
    };
    let pool = |n| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .unwrap()
    };
    assert_eq!(pool(1).install(run), pool(2).install(run));
}

/// A 1D pulse (uniform along z) splits into two crests that travel at `sqrt(rate)` columns
/// per wave step: the lumped rate is `c^2 dt^2 / dx^2`.
#[test]
fn wave_crest_travels_at_the_speed_of_the_rate() {
    let g = grid(240, 2);
    let rate = 0.04; // 0.2 columns per step
    let (centre, sigma) = (60.0, 3.0);
    let mut h: Vec<f64> = (0..g.len())
        .map(|k| {
            let i = g.cell(k).0 as f64;
            1.0 + 0.01 * (-((i - centre) / sigma).powi(2) / 2.0).exp()
        })
        .collect();
    let mut old = h.clone();
    let mut new = h.clone();
    let steps = 400;
    for _ in 0..steps {
        wave_step(&g, &h, &old, &mut new, rate, 1.0);
        std::mem::swap(&mut old, &mut h);
        std::mem::swap(&mut h, &mut new);
    }
    let crest = (61..g.nx()).max_by(|&a, &b| h[a].total_cmp(&h[b])).unwrap() as f64;
    let expected = centre + rate.sqrt() * steps as f64;
    assert!(
        (crest - expected).abs() <= 2.0,
        "crest {crest}, expected {expected}"
    );
}

#[test]
fn masked_laplacian_is_symmetric_positive_definite() {
    let g = grid(12, 9);
    let rect = rect(0, 7, 2, 8);
    let pick = noise(rect.len(), 7);
    let mut a = MaskedLaplacian::default();
    a.rebuild(&g, &rect, |l| pick[l] < 0.7);
    let n = a.len();
    assert!(n > 20);
    let (x, y) = (noise(n, 8), noise(n, 9));
    let (mut ax, mut ay) = (vec![0.0; n], vec![0.0; n]);
    a.apply(&x, &mut ax);
    a.apply(&y, &mut ay);
    let d = |u: &[f64], v: &[f64]| u.iter().zip(v).map(|(p, q)| p * q).sum::<f64>();
    assert!((d(&x, &ay) - d(&y, &ax)).abs() < 1e-12);
    assert!(d(&x, &ax) > 0.0);
    // Columns at the grid edge have 3 (or 2) neighbours: Neumann.
    let corner = a.unknown(rect.local(0, 8));
    if let Some(k) = corner {
        assert_eq!(a.diagonal[k], 2.0);
    }
}

/// The CG residual reaches the tolerance on the mask: the true residual `|b - A x|`, computed
/// afresh, is below `tolerance |b|`, for an irregular mask touching the grid's edge.
#[test]
fn cg_residual_reaches_the_tolerance_on_the_mask() {
    let g = grid(20, 16);
    let rect = rect(0, 14, 3, 15);
    let pick = noise(rect.len(), 10);
    let mut a = MaskedLaplacian::default();
    // An L-shaped block plus scattered columns.
    a.rebuild(&g, &rect, |l| {
        let (i, j) = rect.cell(l);
        (i < 5 || j > 11) || pick[l] < 0.3
    });
    let n = a.len();
    let b: Vec<f64> = noise(n, 11).iter().map(|v| 100.0 * (v - 0.3)).collect();
    for tol in [1e-4, 1e-8, 1e-12] {
        let mut x = vec![0.0; n];
        let mut scratch = CgScratch::default();
        let rep = conjugate_gradient(&a, &b, &mut x, tol, 1000, &mut scratch);
        assert!(rep.converged, "{rep:?}");
        let mut ax = vec![0.0; n];
        a.apply(&x, &mut ax);
        let r: f64 = ax
            .iter()
            .zip(&b)
            .map(|(p, q)| (q - p).powi(2))
            .sum::<f64>()
            .sqrt();
        let bn: f64 = b.iter().map(|v| v * v).sum::<f64>().sqrt();
        // The recurrence's residual and the true one agree to rounding.
        assert!(
            r <= tol * bn * 1.01 + 1e-12 * bn,
            "tol {tol}: {} vs {}",
            r / bn,
            rep.residual
        );
        // Warm-started from its own solution, a solve needs no iteration.
        let again = conjugate_gradient(&a, &b, &mut x, tol * 1.5, 1000, &mut scratch);
        assert_eq!(again.iterations, 0);
    }
    // The cap is honoured and reported.
    let mut x = vec![0.0; n];
    let rep = conjugate_gradient(&a, &b, &mut x, 1e-14, 3, &mut CgScratch::default());
    assert_eq!(rep.iterations, 3);
    assert!(!rep.converged);
}

#[test]
fn laplacian_update_conserves_volume_and_is_the_laplacian() {
    let g = grid(10, 10);
    let rect = rect(0, 5, 4, 9);
    let mut a = MaskedLaplacian::default();
    a.rebuild(&g, &rect, |l| l % 3 != 0);
    let x = noise(a.len(), 12);
    let mut h = vec![1.0; g.len()];
    add_laplacian(&g, &a, &x, 0.25, &mut h);
    let s: f64 = h.iter().sum();
    assert!((s - g.len() as f64).abs() < 1e-12);
    // Compare with 0.25 L y at every column, y = x on the mask.
    let mut y = vec![0.0; g.len()];
    for (k, &c) in a.cells.iter().enumerate() {
        y[c] = x[k];
    }
    for k in 0..g.len() {
        let (i, j) = g.cell(k);
        let lap: f64 = g
            .neighbours(i, j)
            .into_iter()
            .flatten()
            .map(|nb| y[nb] - y[k])
            .sum();
        assert!((h[k] - (1.0 + 0.25 * lap)).abs() < 1e-14);
    }
}

/// The harmonic extension used for the surface level under a body reproduces a tilted plane
/// exactly (the discrete Laplacian of a linear field is zero).
#[test]
fn harmonic_extension_of_a_plane_is_the_plane() {
    let g = grid(16, 16);
    let plane = |i: usize, j: usize| 1.0 + 0.01 * i as f64 - 0.02 * j as f64;
    let h: Vec<f64> = (0..g.len())
        .map(|k| {
            let (i, j) = g.cell(k);
            plane(i, j)
        })
        .collect();
    let rect = rect(4, 11, 5, 12);
    let inner = |i: usize, j: usize| (5..=10).contains(&i) && (6..=11).contains(&j);
    let mut a = MaskedLaplacian::default();
    a.rebuild(&g, &rect, |l| {
        let (i, j) = rect.cell(l);
        inner(i, j)
    });
    let b: Vec<f64> = a
        .coords
        .iter()
        .map(|&(i, j)| {
            g.neighbours(i as usize, j as usize)
                .into_iter()
                .flatten()
                .filter(|&nb| {
                    let (ni, nj) = g.cell(nb);
                    !inner(ni, nj)
                })
                .map(|nb| h[nb])
                .sum()
        })
        .collect();
    let mut x = vec![1.0; a.len()];
    let rep = conjugate_gradient(&a, &b, &mut x, 1e-12, 500, &mut CgScratch::default());
    assert!(rep.converged);
    for (k, &(i, j)) in a.coords.iter().enumerate() {
        assert!((x[k] - plane(i as usize, j as usize)).abs() < 1e-10);
    }
}

#[test]
fn zero_volume_bump_sums_to_zero() {
    let g = grid(50, 40);
    let o = g.origin();
    // In the middle, and clipped by a corner of the grid.
    for (x, z) in [(o.x + 2.5, o.z + 2.0), (o.x + 0.05, o.z + 0.02)] {
        let bump = zero_volume_bump(&g, x, z, 0.6).unwrap();
        let total: f64 = bump.iter().map(|&(_, v)| v).sum();
        let cap: f64 = bump.iter().map(|&(_, v)| v.max(0.0)).sum();
        assert!(cap > 1.0);
        assert!(total.abs() < 1e-12 * cap, "{total}");
        let peak = bump.iter().map(|&(_, v)| v).fold(f64::MIN, f64::max);
        assert!(peak > 0.9 && peak <= 1.0);
    }
    // Outside the grid: nothing to disturb.
    assert!(zero_volume_bump(&g, o.x - 5.0, o.z, 0.3).is_none());
}

#[test]
fn units_round_trip() {
    let (dx, dtw) = (0.1, 1.0 / 480.0);
    let c = speed_of_rate(0.005, dx, dtw);
    assert!((c - 3.394).abs() < 1e-3, "{c}");
    assert!((rate_for_speed(c, dx, dtw) - 0.005).abs() < 1e-8);
    let depth = c * c / 9.81;
    assert!((depth - 1.174).abs() < 1e-3);
    assert!((shallow_water_speed(depth, 9.81) - c).abs() < 1e-5);
    let tau = time_of_damping(0.996, dtw);
    assert!((tau - 0.5198).abs() < 1e-3, "{tau}");
    assert!((damping_for_time(tau, dtw) - 0.996).abs() < 1e-7);
}

#[test]
fn rescaled_wave_steps_keep_the_physics() {
    let p = WaveCoefficients::classic();
    let frame = 1.0 / 60.0;
    let dx = 0.1;
    for n in [1, 2, 4, 16, 32] {
        let q = p.with_wave_steps(n);
        let (dt8, dtn) = (frame / 8.0, frame / n as Real);
        let (c8, cn) = (
            speed_of_rate(p.rate, dx, dt8),
            speed_of_rate(q.rate, dx, dtn),
        );
        assert!((c8 - cn).abs() < 1e-4 * c8);
        let (t8, tn) = (
            time_of_damping(p.damping, dt8),
            time_of_damping(q.damping, dtn),
        );
        assert!((t8 - tn).abs() < 1e-3 * t8);
        // The same push of bodies on the water: gamma / dt_w^2, like the rate.
        assert!((q.gamma / q.rate - p.gamma / p.rate).abs() < 1e-6);
        assert!(q.validate().is_ok(), "{n}: {q:?}");
    }
}

#[test]
fn bad_parameters_are_named() {
    let bad = |f: fn(&mut ShallowWaterParameters)| {
        let mut p = ShallowWaterParameters::default();
        f(&mut p);
        match p.validate() {
            Err(PliantError::BadParameter { name, .. }) => name,
            other => panic!("{other:?}"),
        }
    };
    let per_step = |p: &mut ShallowWaterParameters| {
        let mut c = WaveCoefficients::classic();
        c.rate = 0.6;
        p.per_step = Some(c);
    };
    assert_eq!(bad(per_step), "per_step.rate");
    let c = WaveCoefficients::classic();
    let named = |c: WaveCoefficients| match c.validate() {
        Err(PliantError::BadParameter { name, .. }) => name,
        other => panic!("{other:?}"),
    };
    assert_eq!(
        named(WaveCoefficients {
            rate: Real::NAN,
            ..c
        }),
        "per_step.rate"
    );
    assert_eq!(
        named(WaveCoefficients { damping: 1.1, ..c }),
        "per_step.damping"
    );
    assert_eq!(
        named(WaveCoefficients { gamma: -0.1, ..c }),
        "per_step.gamma"
    );
    assert_eq!(
        named(WaveCoefficients { gamma: 1.1, ..c }),
        "per_step.gamma"
    );
    assert_eq!(bad(|p| p.wave_speed = 0.0), "wave_speed");
    assert_eq!(bad(|p| p.wave_speed = Real::NAN), "wave_speed");
    assert_eq!(bad(|p| p.damping = -1.0), "damping");
    assert_eq!(bad(|p| p.push_rate = -1.0), "push_rate");
    assert_eq!(bad(|p| p.courant = 0.0), "courant");
    assert_eq!(bad(|p| p.courant = 0.75), "courant");
    assert_eq!(bad(|p| p.footprint_samples = 0), "footprint_samples");
    assert_eq!(bad(|p| p.cg.max_iterations = 0), "cg.max_iterations");
    assert_eq!(bad(|p| p.density = -1.0), "density");
    assert_eq!(bad(|p| p.drag.vertical = Real::INFINITY), "drag.vertical");
    assert!(matches!(
        HeightGrid::new(1, 5, 0.1, Vector::ZERO),
        Err(PliantError::BadParameter { name: "nx", .. })
    ));
    assert!(matches!(
        HeightGrid::new(5, 5, 0.0, Vector::ZERO),
        Err(PliantError::BadParameter {
            name: "spacing",
            ..
        })
    ));
    assert!(matches!(
        HeightGrid::new(5, 5, 0.1, Vector::new(Real::NAN, 0.0, 0.0)),
        Err(PliantError::NonFinite { what: "origin", .. })
    ));
}

#[test]
fn grid_lookups() {
    let g = grid(10, 8);
    // Columns at x = -1 + 0.1 i, z = -2 + 0.1 j.
    let r = g.columns_in(-0.75, -0.45, -1.95, -1.68).unwrap();
    assert_eq!((r.i0, r.i1, r.j0, r.j1), (3, 5, 1, 3));
    assert!(g.columns_in(5.0, 6.0, -2.0, 0.0).is_none());
    let clipped = g.columns_in(-3.0, 3.0, -3.0, 3.0).unwrap();
    assert_eq!(clipped, g.full_rect());
    assert_eq!(g.nearest(-0.54, -1.96), Some((5, 0)));
    assert_eq!(g.nearest(-1.2, -1.96), None);
    assert_eq!(g.neighbours(0, 0), [None, Some(1), None, Some(10)]);
    assert_eq!(g.neighbour_count(9, 4), 3);
    let grown = r.grown(4, &g);
    assert_eq!((grown.i0, grown.i1, grown.j0, grown.j1), (0, 9, 0, 7));
}

/// The physical parameters become the classic per-step numbers at the classic frame and
/// spacing; the Courant rule picks the wave steps; the classic preset is used as given.
#[test]
fn physical_parameters_give_the_per_step_numbers() {
    let classic = ShallowWaterParameters::classic();
    let (dt, dx) = (1.0 / 60.0, 0.1);
    assert_eq!(classic.coefficients(dt, dx), WaveCoefficients::classic());
    assert_eq!(
        classic.coefficients(1.0 / 30.0, 0.05),
        WaveCoefficients::classic()
    );
    // The same water in physical units, run with the classic 8 wave steps at 60 Hz.
    let physical = ShallowWaterParameters {
        per_step: None,
        min_wave_steps: 8,
        ..classic
    };
    let w = physical.coefficients(dt, dx);
    let k = WaveCoefficients::classic();
    println!("classic in physical units at 60 Hz, 0.1 m: {w:?} (classic {k:?})");
    assert_eq!(w.wave_steps, 8);
    // The rate with the damped scheme's correction, sqrt(damping).
    let corrected = k.rate * k.damping.sqrt();
    assert!((w.rate - corrected).abs() < 1e-6 * k.rate, "{w:?}");
    assert!((w.damping - k.damping).abs() < 1e-6, "{w:?}");
    assert!((w.gamma - k.gamma).abs() < 1e-6 * k.gamma, "{w:?}");

    // The Courant rule: c dt / (courant dx) rounded up, with the default speed 3 m/s and
    // Courant number 0.5 (exactly 2.0 at 30 Hz on 0.1 m columns gives 2, not 3).
    let p = ShallowWaterParameters::default();
    for (hz, dx, steps) in [
        (60.0, 0.1, 1),
        (30.0, 0.1, 2),
        (120.0, 0.1, 1),
        (60.0, 0.05, 2),
        (30.0, 0.05, 4),
        (120.0, 0.05, 1),
        (10.0, 0.1, 6),
        (10.0, 0.03, 20),
    ] {
        let w = p.coefficients(1.0 / hz, dx);
        let courant = (w.rate / w.damping.sqrt()).sqrt();
        println!("{hz} Hz, {dx} m: {w:?}, Courant {courant:.4}");
        assert_eq!(w.wave_steps, steps, "{hz} Hz, {dx} m");
        assert!(courant <= p.courant * (1.0 + 1e-6));
        let dtw = 1.0 / hz / steps as Real;
        assert!((courant - 3.0 * dtw / dx).abs() < 1e-5);
        assert!((w.damping - (-2.0 * dtw).exp()).abs() < 1e-6);
        assert!((w.gamma - (30.0 * dtw).powi(2)).abs() < 1e-5);
    }
    // A fast push asks for wave steps of its own (gamma <= 1), a minimum adds more.
    let push = ShallowWaterParameters {
        push_rate: 400.0,
        ..p
    };
    let w = push.coefficients(1.0 / 60.0, 0.1);
    assert_eq!(w.wave_steps, 7);
    assert!(w.gamma <= 1.0);
    let min = ShallowWaterParameters {
        min_wave_steps: 5,
        ..p
    };
    assert_eq!(min.coefficients(1.0 / 60.0, 0.1).wave_steps, 5);
    // A strong damping on a long frame: the damped bound `rate <= (1 + damping) / 4` holds
    // at the largest Courant number.
    let damped = ShallowWaterParameters {
        damping: 200.0,
        courant: MAX_COURANT,
        ..p
    };
    let w = damped.coefficients(0.1, 0.1);
    println!("damped: {w:?}");
    assert!(w.rate <= 0.25 * (1.0 + w.damping), "{w:?}");
    // No time, no wave step.
    assert_eq!(p.coefficients(0.0, 0.1).wave_steps, 0);
}
