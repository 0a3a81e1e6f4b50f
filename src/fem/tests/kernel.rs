//! Kernel tests: forces against finite differences and hand-computed values, the SVD form
//! against the Green form.

use super::Rng;
use crate::error::PliantError;
use crate::fem::kernel::{deformation_gradient, tet_energy, tet_forces, TetRest};
use crate::fem::*;
use crate::math::{rotation_svd, Matrix, Real, Rotation, Vector};

pub(super) fn classic(model: Model) -> Material {
    Material::from_lame(20000.0, 5000.0)
        .unwrap()
        .with_model(model)
}

fn mat_norm(m: Matrix) -> Real {
    (m.x_axis.length_squared() + m.y_axis.length_squared() + m.z_axis.length_squared()).sqrt()
}

fn unit_tet() -> [Vector; 4] {
    [Vector::ZERO, Vector::X, Vector::Y, Vector::Z]
}

#[test]
fn lame_from_young_poisson_matches_the_classic_house() {
    let m = Material::from_young_poisson(14000.0, 0.4).unwrap();
    assert!((m.lambda - 20000.0).abs() < 0.05, "{}", m.lambda);
    assert!((m.mu - 5000.0).abs() < 0.01, "{}", m.mu);
    let back = Material::from_lame(20000.0, 5000.0).unwrap();
    assert!((back.young_modulus() - 14000.0).abs() < 0.01);
    assert!((back.poisson_ratio() - 0.4).abs() < 1e-6);
    assert!(matches!(
        Material::from_young_poisson(1.0, 0.5),
        Err(PliantError::BadParameter {
            name: "poisson_ratio",
            ..
        })
    ));
    assert!(matches!(
        Material::from_lame(1.0, 0.0),
        Err(PliantError::BadParameter { name: "mu", .. })
    ));
}

#[test]
fn zero_force_and_energy_at_rest_and_under_rotation_for_every_material() {
    let rest_x = [
        Vector::new(0.1, 0.0, -0.2),
        Vector::new(1.0, 0.2, 0.0),
        Vector::new(0.0, 0.9, 0.3),
        Vector::new(0.2, 0.1, 1.1),
    ];
    let rest = TetRest::new(rest_x).unwrap();
    let rot = Rotation::from_axis_angle(Vector::new(1.0, -2.0, 0.5).normalize(), 1.3);
    for model in Model::ALL {
        let m = classic(model);
        let (f, e) = tet_forces(&m, rest_x, &rest);
        assert!(e.abs() < 1e-6, "{model:?}: energy {e}");
        // Forces scale with lambda V ~ 3000 N: 0.02 N is f32 round-off of F = I (1e-7 relative).
        assert!(f.iter().all(|f| f.length() < 0.02), "{model:?}: {f:?}");
        // A rigid rotation plus translation stores no energy either.
        let moved = rest_x.map(|p| rot * p + Vector::new(3.0, -1.0, 2.0));
        let (f, e) = tet_forces(&m, moved, &rest);
        assert!(e.abs() < 1e-2, "{model:?}: rotated energy {e}");
        assert!(
            f.iter().all(|f| f.length() < 0.5),
            "{model:?}: rotated {f:?}"
        );
    }
}

/// A random deformed tet whose principal stretches lie in `[lo, hi]`.
fn random_case(rng: &mut Rng, lo: Real, hi: Real) -> ([Vector; 4], TetRest, [Vector; 4]) {
    loop {
        let rest_x = [
            rng.vec() * 0.15,
            Vector::X + rng.vec() * 0.15,
            Vector::Y + rng.vec() * 0.15,
            Vector::Z + rng.vec() * 0.15,
        ];
        let Some(rest) = TetRest::new(rest_x) else {
            continue;
        };
        let x = rest_x.map(|p| p + rng.vec() * 0.3);
        let s = rotation_svd(deformation_gradient(x, &rest)).sigma;
        if s.min_element() >= lo && s.max_element() <= hi {
            return (rest_x, rest, x);
        }
    }
}

#[test]
fn forces_are_minus_the_energy_gradient_for_every_material() {
    let mut rng = Rng(0x1234_5678_9abc_def1);
    let h = 1.0e-3;
    for model in Model::ALL {
        let m = classic(model);
        let mut worst: Real = 0.0;
        for _ in 0..20 {
            // Above the inversion clamp, where the stress is the energy's gradient.
            let (_, rest, x) = random_case(&mut rng, 0.4, 1.8);
            let (f, _) = tet_forces(&m, x, &rest);
            let scale = f.iter().map(|f| f.length_squared()).sum::<Real>().sqrt();
            let mut err2 = 0.0;
            for corner in 0..4 {
                for axis in 0..3 {
                    let mut xp = x;
                    let mut xm = x;
                    xp[corner][axis] += h;
                    xm[corner][axis] -= h;
                    let fd = -(tet_energy(&m, xp, &rest) - tet_energy(&m, xm, &rest)) / (2.0 * h);
                    err2 += (fd - f[corner][axis]).powi(2);
                }
            }
            worst = worst.max(err2.sqrt() / scale);
        }
        assert!(worst < 1e-3, "{model:?}: relative error {worst}");
    }
}

#[test]
fn internal_forces_sum_to_zero() {
    let mut rng = Rng(42);
    for model in Model::ALL {
        let m = classic(model);
        for _ in 0..20 {
            let (_, rest, x) = random_case(&mut rng, 0.35, 2.0);
            let (f, _) = tet_forces(&m, x, &rest);
            let sum = f[0] + f[1] + f[2] + f[3];
            let scale = f.iter().map(|f| f.length()).fold(0.0, Real::max);
            assert!(
                sum.length() <= 1e-5 * scale,
                "{model:?}: {sum:?} of {scale}"
            );
            // Nor a net torque about the origin (the stress is rotation invariant).
            let torque: Vector = (0..4).map(|i| x[i].cross(f[i])).sum();
            assert!(
                torque.length() <= 1e-4 * scale,
                "{model:?}: torque {torque:?}"
            );
        }
    }
}

#[test]
fn single_tet_golden_case() {
    // Unit right tet (V = 1/6), stretched by 1.2 along x: F = diag(1.2, 1, 1).
    // G = diag(0.22, 0, 0), tr G = 0.22, S = diag(2 mu 0.22 + 0.22 lambda, 0.22 lambda, 0.22 lambda)
    // = diag(6600, 4400, 4400); P = F S = diag(7920, 4400, 4400); [f1 f2 f3] = -P / 6.
    let rest = TetRest::new(unit_tet()).unwrap();
    assert!((rest.volume - 1.0 / 6.0).abs() < 1e-7);
    let x = [
        Vector::ZERO,
        Vector::new(1.2, 0.0, 0.0),
        Vector::Y,
        Vector::Z,
    ];
    for model in Model::ALL {
        let (f, e) = tet_forces(&classic(model), x, &rest);
        let expect = [
            Vector::new(1320.0, 733.333, 733.333),
            Vector::new(-1320.0, 0.0, 0.0),
            Vector::new(0.0, -733.333, 0.0),
            Vector::new(0.0, 0.0, -733.333),
        ];
        let tol = if model == Model::StVkGreen || model == Model::StVk {
            0.01
        } else {
            Real::INFINITY
        };
        if tol.is_finite() {
            for i in 0..4 {
                assert!(
                    (f[i] - expect[i]).length() < tol,
                    "{model:?} f{i} = {:?}",
                    f[i]
                );
            }
            // psi = mu G:G + lambda/2 tr(G)^2 = 5000 * 0.0484 + 10000 * 0.0484 = 726; E = V psi.
            assert!((e - 121.0).abs() < 1e-3, "{model:?} energy {e}");
        }
    }
    // Neo-Hookean, by hand: J = 1.2, P11 = mu (1.2 - 1/1.2) + lambda ln(1.2) / 1.2,
    // P22 = P33 = lambda ln 1.2 (mu (1 - 1) = 0).
    let (f, _) = tet_forces(&classic(Model::NeoHookean), x, &rest);
    let l: Real = 1.2f32.ln();
    let p11 = 5000.0 * (1.2 - 1.0 / 1.2) + 20000.0 * l / 1.2;
    let p22 = 20000.0 * l;
    assert!((f[1].x + p11 / 6.0).abs() < 0.05, "{:?}", f[1]);
    assert!((f[2].y + p22 / 6.0).abs() < 0.05, "{:?}", f[2]);
    // Corotated: P11 = 2 mu 0.2 + lambda (J - 1) = 2000 + 4000, P22 = lambda (J - 1) 1.2 = 4800.
    let (f, _) = tet_forces(&classic(Model::Corotated), x, &rest);
    assert!((f[1].x + 6000.0 / 6.0).abs() < 0.05, "{:?}", f[1]);
    assert!((f[2].y + 4800.0 / 6.0).abs() < 0.05, "{:?}", f[2]);
}

#[test]
fn svd_stvk_equals_green_stvk_on_random_f_with_positive_determinant() {
    let mut rng = Rng(7);
    let green = classic(Model::StVkGreen);
    // Without the clamp the two forms agree for every det F > 0.
    let mut svd = classic(Model::StVk);
    svd.inversion_threshold = 0.0;
    let clamped = classic(Model::StVk);
    let (mut n, mut n_clamped) = (0, 0);
    while n < 500 {
        let f = Matrix::IDENTITY + Matrix::from_cols(rng.vec(), rng.vec(), rng.vec()) * 0.6;
        if f.determinant() <= 0.0 {
            continue;
        }
        n += 1;
        let (pg, eg) = green.stress_and_energy(f);
        let (ps, es) = svd.stress_and_energy(f);
        let rel = mat_norm(ps - pg) / mat_norm(pg);
        assert!(rel < 1e-5, "P differs by {rel} at {f:?}");
        assert!(
            (es - eg).abs() <= 1e-5 * eg.abs().max(1e-3),
            "psi {es} vs {eg}"
        );
        // With the default clamp they agree wherever every stretch is above it.
        if rotation_svd(f).sigma.min_element() > clamped.inversion_threshold {
            n_clamped += 1;
            let rel = mat_norm(clamped.stress(f) - pg) / mat_norm(pg);
            assert!(rel < 1e-5, "clamped P differs by {rel}");
        }
    }
    assert!(n_clamped > 100, "{n_clamped} samples above the clamp");
}

#[test]
fn closed_forms_equal_the_principal_stretch_forms() {
    let mut rng = Rng(11);
    let mut checked = [0usize; 3];
    for _ in 0..2000 {
        let f = Matrix::IDENTITY + Matrix::from_cols(rng.vec(), rng.vec(), rng.vec()) * 0.6;
        let models = [Model::StVk, Model::NeoHookean, Model::Corotated];
        for (k, model) in models.into_iter().enumerate() {
            let m = classic(model);
            let Some((p, psi)) = m.closed_form(f) else {
                continue;
            };
            checked[k] += 1;
            // The closed form is only used where the clamp does not act.
            assert!(rotation_svd(f).sigma.min_element() > m.inversion_threshold);
            let (ps, psis) = m.stress_and_energy_of_svd(&rotation_svd(f));
            let rel = mat_norm(p - ps) / mat_norm(ps).max(1.0);
            assert!(rel < 1e-5, "{model:?}: P differs by {rel}");
            assert!(
                (psi - psis).abs() <= 1e-5 * psis.abs().max(1.0),
                "{model:?}: {psi} vs {psis}"
            );
        }
    }
    assert!(checked.iter().all(|&n| n > 500), "{checked:?}");
    // Corotated at rest and rotated: no stress, no energy (the polar rotation is exact there).
    let m = classic(Model::Corotated);
    assert_eq!(m.closed_form(Matrix::IDENTITY), Some((Matrix::ZERO, 0.0)));
    for _ in 0..100 {
        let axis = rng.vec().normalize_or(Vector::X);
        let r = Matrix::from_axis_angle(axis, 3.0 * rng.vec().x);
        let (p, psi) = m.closed_form(r).expect("a rotation is well conditioned");
        // f32: R's entries round at ~6e-8, so P at ~1e-6 of lambda + 2 mu.
        let scale = m.lambda + 2.0 * m.mu;
        assert!(
            mat_norm(p) < 1e-5 * scale && psi.abs() < 1e-6,
            "{p:?} {psi}"
        );
    }
}

#[test]
fn inverted_element_is_pushed_back_by_the_svd_models_but_not_by_green_stvk() {
    // The unit tet with its apex pushed through the base: x3 = (0, 0, -0.5).
    let rest = TetRest::new(unit_tet()).unwrap();
    let x = [
        Vector::ZERO,
        Vector::X,
        Vector::Y,
        Vector::new(0.0, 0.0, -0.5),
    ];
    for model in [Model::StVk, Model::NeoHookean, Model::Corotated] {
        let (f, _) = tet_forces(&classic(model), x, &rest);
        assert!(
            f[3].z > 0.0,
            "{model:?} pushes the apex back up: {:?}",
            f[3]
        );
        assert!(f[3].is_finite());
    }
    // Green StVK's energy is even in the apex height: it pushes towards the mirrored rest state.
    let (f, _) = tet_forces(&classic(Model::StVkGreen), x, &rest);
    assert!(
        f[3].z < 0.0,
        "Green StVK pushes the apex further down: {:?}",
        f[3]
    );
    // Flat: all SVD models still give a finite, restoring force.
    let flat = [
        Vector::ZERO,
        Vector::X,
        Vector::Y,
        Vector::new(0.2, 0.2, 0.0),
    ];
    for model in [Model::StVk, Model::NeoHookean, Model::Corotated] {
        let (f, e) = tet_forces(&classic(model), flat, &rest);
        assert!(
            f.iter().all(|f| f.is_finite()) && e.is_finite(),
            "{model:?}"
        );
        assert!(f[3].z > 0.0, "{model:?}: {:?}", f[3]);
    }
}

/// Below the inversion clamp the Neo-Hookean stress keeps rising (the second-order
/// continuation): the unit tet squeezed along z to `c`, `c / 3`, flat and inverted pushes its
/// apex back harder each time, and along that one stretch the force is the continued energy's
/// gradient (central differences). StVK, whose stiffness at the clamp is negative there (it
/// softens), keeps the clamp's push (the stiffness is floored at zero).
#[test]
fn squeezed_below_the_clamp_the_stress_keeps_rising() {
    let rest = TetRest::new(unit_tet()).unwrap();
    let apex = |z: Real| [Vector::ZERO, Vector::X, Vector::Y, Vector::new(0.0, 0.0, z)];
    let stvk = classic(Model::StVk);
    let c = stvk.inversion_threshold;
    let at_c = tet_forces(&stvk, apex(c), &rest).0[3].z;
    for z in [c / 3.0, 0.0, -c] {
        let f = tet_forces(&stvk, apex(z), &rest).0[3].z;
        assert!(
            at_c > 0.0 && f >= at_c,
            "StVk: {f} at z {z}, {at_c} at the clamp"
        );
    }
    for model in [Model::NeoHookean] {
        let m = classic(model);
        let c = m.inversion_threshold;
        let mut last = 0.0;
        for z in [c, c / 3.0, 0.0, -c] {
            let (f, e) = tet_forces(&m, apex(z), &rest);
            assert!(f[3].is_finite() && e.is_finite(), "{model:?} at {z}");
            assert!(f[3].z > last, "{model:?}: {} at z {z} after {last}", f[3].z);
            last = f[3].z;
        }
        // At c / 3 the push is well above the clamp's own (a first-order continuation keeps it).
        let at_c = tet_forces(&m, apex(c), &rest).0[3].z;
        let below = tet_forces(&m, apex(c / 3.0), &rest).0[3].z;
        assert!(
            below > 1.5 * at_c,
            "{model:?}: {below} vs {at_c} at the clamp"
        );
        // Along the squeezed stretch the force is minus the energy's derivative.
        let (h, z) = (1.0e-3, 0.05);
        let de =
            (tet_energy(&m, apex(z + h), &rest) - tet_energy(&m, apex(z - h), &rest)) / (2.0 * h);
        let fz = tet_forces(&m, apex(z), &rest).0[3].z;
        assert!(
            (fz + de).abs() <= 2e-3 * fz.abs(),
            "{model:?}: force {fz} vs -dE/dz {}",
            -de
        );
    }
}
